"""Pin the episode reward (paper Eq. r_d, r_tau, r_theta, r_legs; docs/reference.md §6) to numbers."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from invland_lib.envs import reward
from invland_lib.envs.reward import (
    REWARD_VARIANTS,
    RewardTerms,
    episode_reward,
    r_distance,
    r_legs,
    r_tau,
    r_theta,
)

TWO_PADS_AUTHORS = 0.4 / 0.65  # docs/reference.md §1: two pads earned 0.4 of the 0.65 leg weight


# --------------------------------------------------------------------------- r_d


@pytest.mark.parametrize(
    ("d_min", "expected"),
    [
        (0.0, 1.0),  # touching the ceiling: 1/0 -> clipped at c0 -> 1
        (-0.0, 1.0),
        (1.0 / 15.0, 1.0),  # clip boundary
        (0.05, 1.0),  # inside the clipped region
        (0.1, 10.0 / 15.0),
        (-0.1, 10.0 / 15.0),  # penetration: |d_min| is used
        (0.5, 2.0 / 15.0),
        (1.0, 1.0 / 15.0),
        (2.0, 0.5 / 15.0),
    ],
)
def test_r_distance_values(d_min: float, expected: float) -> None:
    assert r_distance(d_min) == pytest.approx(expected, rel=1e-12)


def test_r_distance_zero_is_exact_and_warning_free() -> None:
    with np.errstate(all="raise"):
        assert r_distance(0.0) == 1.0
        assert r_distance(np.float64(0.0)) == 1.0
        assert r_distance(1e-320) == 1.0  # subnormal: 1/x would overflow


def test_r_distance_custom_c0() -> None:
    # c0 = 5: full reward within 0.2 m, 1/(5 * 0.4) = 0.5 at 0.4 m.
    assert r_distance(0.2, c0=5.0) == pytest.approx(1.0)
    assert r_distance(0.4, c0=5.0) == pytest.approx(0.5)


# --------------------------------------------------------------------------- r_tau


@pytest.mark.parametrize(
    ("tau", "expected"),
    [
        (0.2, 1.0),
        (0.2 + 1.0 / 15.0, 1.0),  # clip boundary, upper side
        (0.2 - 1.0 / 15.0, 1.0),  # clip boundary, lower side
        (0.15, 1.0),  # the paper's favoured range [0.15, 0.25] is fully rewarded
        (0.25, 1.0),
        (0.3, (1.0 / 0.1) / 15.0),  # 0.6667
        (0.1, (1.0 / 0.1) / 15.0),
        (0.0, (1.0 / 0.2) / 15.0),  # 1/3
        (1.2, 1.0 / 15.0),
    ],
)
def test_r_tau_values(tau: float, expected: float) -> None:
    assert r_tau(tau) == pytest.approx(expected, rel=1e-9)


def test_r_tau_exact_points() -> None:
    with np.errstate(all="raise"):
        assert r_tau(0.2) == 1.0
    assert r_tau(0.3) == pytest.approx(0.6667, abs=1e-4)


def test_r_tau_just_outside_boundary_drops_below_one() -> None:
    eps = 1e-6
    assert r_tau(0.2 + 1.0 / 15.0 + eps) < 1.0
    assert r_tau(0.2 - 1.0 / 15.0 - eps) < 1.0
    assert r_tau(0.2 + 1.0 / 15.0 + eps) == pytest.approx(1.0, abs=1e-4)


def test_r_tau_custom_c1() -> None:
    assert r_tau(0.3, c1=10.0) == 1.0
    assert r_tau(0.4, c1=10.0) == pytest.approx(0.5)


# --------------------------------------------------------------------------- r_theta


@pytest.mark.parametrize(
    ("theta", "expected"),
    [
        (0.0, 0.0),
        (60.0, 0.5),
        (-60.0, 0.5),
        (90.0, 0.75),
        (119.0, 119.0 / 120.0),
        (120.0, 1.0),
        (-120.0, 1.0),
        (150.0, 1.0),
        (180.0, 1.0),
        (-180.0, 1.0),
        (270.0, 1.0),  # past the paper's 180 deg: clamped
        (-360.0, 1.0),
    ],
)
def test_r_theta_values(theta: float, expected: float) -> None:
    assert r_theta(theta) == pytest.approx(expected, rel=1e-12, abs=1e-15)


# --------------------------------------------------------------------------- r_legs

PAPER_TABLE = {0: 0.0, 1: 0.5, 2: 0.5, 3: 1.0, 4: 1.0}
AUTHORS_TABLE = {0: 0.0, 1: 0.0, 2: TWO_PADS_AUTHORS, 3: 1.0, 4: 1.0}


@pytest.mark.parametrize("body_contact", [False, True])
@pytest.mark.parametrize("n_pads", [0, 1, 2, 3, 4])
@pytest.mark.parametrize(("variant", "table"), [("paper", PAPER_TABLE), ("authors_code", AUTHORS_TABLE)])
def test_r_legs_table(variant: str, table: dict[int, float], n_pads: int, body_contact: bool) -> None:
    expected = table[n_pads] / (3.0 if body_contact else 1.0)
    assert r_legs(n_pads, body_contact, variant) == pytest.approx(expected, rel=1e-12)


def test_r_legs_named_cases() -> None:
    assert r_legs(4, True) == pytest.approx(1.0 / 3.0)
    assert r_legs(4, False) == 1.0
    assert r_legs(2, True) == pytest.approx(0.5 / 3.0)
    assert r_legs(0, True) == 0.0
    assert r_legs(2, False, "authors_code") == pytest.approx(0.6153846, abs=1e-6)
    assert r_legs(1, False, "authors_code") == 0.0
    assert r_legs(3, True, "authors_code") == pytest.approx(1.0 / 3.0)


def test_r_legs_default_variant_is_paper() -> None:
    assert r_legs(1, False) == 0.5


def test_r_legs_accepts_numpy_scalars() -> None:
    assert r_legs(np.int64(3), np.bool_(False)) == 1.0
    assert r_legs(np.int32(4), np.bool_(True)) == pytest.approx(1.0 / 3.0)
    assert r_legs(2, 1) == pytest.approx(0.5 / 3.0)  # 0/1 from a contact counter


@pytest.mark.parametrize("variant", REWARD_VARIANTS)
@pytest.mark.parametrize("body_contact", [False, True])
def test_r_legs_monotone_in_pads(variant: str, body_contact: bool) -> None:
    values = [r_legs(n, body_contact, variant) for n in range(5)]
    assert all(a <= b for a, b in zip(values, values[1:], strict=False))
    assert values[0] == 0.0
    assert values[4] == pytest.approx(1.0 / (3.0 if body_contact else 1.0))


# --------------------------------------------------------------------------- total


def test_weights_sum_to_one() -> None:
    weights = (reward.W_DISTANCE, reward.W_TAU, reward.W_THETA, reward.W_LEGS)
    assert weights == (0.05, 0.1, 0.2, 0.65)
    assert math.fsum(weights) == pytest.approx(1.0, abs=1e-15)


def test_variants_constant() -> None:
    assert REWARD_VARIANTS == ("paper", "authors_code")


def test_perfect_episode_totals_one() -> None:
    terms = episode_reward(0.0, 0.2, 150.0, 4, False)
    assert terms == RewardTerms(r_d=1.0, r_tau=1.0, r_theta=1.0, r_legs=1.0, total=1.0)


def test_total_hand_computed_two_leg_landing() -> None:
    # d=0.1 -> 10/15; tau=0.3 -> 10/15; theta=60 -> 0.5; 2 pads -> 0.5 (paper).
    terms = episode_reward(0.1, 0.3, 60.0, 2, False)
    expected = 0.05 * (2 / 3) + 0.1 * (2 / 3) + 0.2 * 0.5 + 0.65 * 0.5
    assert expected == pytest.approx(0.525)
    assert terms.r_d == pytest.approx(2 / 3)
    assert terms.r_tau == pytest.approx(2 / 3)
    assert terms.r_theta == pytest.approx(0.5)
    assert terms.r_legs == pytest.approx(0.5)
    assert terms.total == pytest.approx(0.525)


def test_total_hand_computed_body_contact() -> None:
    # 4 pads but body hit: r_legs = 1/3; other terms perfect.
    terms = episode_reward(0.0, 0.2, 120.0, 4, True)
    assert terms.total == pytest.approx(0.35 + 0.65 / 3.0)  # 0.566667


def test_total_hand_computed_authors_variant() -> None:
    # d=1 -> 1/15; tau=0 -> 1/3; theta=-90 -> 0.75; 2 pads authors -> 0.4/0.65.
    terms = episode_reward(1.0, 0.0, -90.0, 2, False, variant="authors_code")
    expected = 0.05 / 15.0 + 0.1 / 3.0 + 0.2 * 0.75 + 0.4  # 0.65 * 0.4/0.65 = 0.4
    assert terms.total == pytest.approx(expected)  # 0.586667


def test_total_failed_episode() -> None:
    # Never triggered near the ceiling, no pads, flat impact.
    terms = episode_reward(2.0, 1.2, 0.0, 0, False)
    assert terms.r_legs == 0.0
    assert terms.total == pytest.approx(0.05 * (0.5 / 15.0) + 0.1 / 15.0)


def test_reward_terms_frozen_and_as_dict() -> None:
    terms = episode_reward(0.1, 0.3, 60.0, 2, False)
    d = terms.as_dict()
    assert list(d) == ["r_d", "r_tau", "r_theta", "r_legs", "total"]
    assert d["total"] == terms.total
    assert all(type(v) is float for v in d.values())
    with pytest.raises(dataclasses.FrozenInstanceError):
        terms.total = 0.0  # type: ignore[misc]


def test_custom_constants_pass_through() -> None:
    terms = episode_reward(0.4, 0.4, 0.0, 0, False, c0=5.0, c1=10.0)
    assert terms.r_d == pytest.approx(0.5)
    assert terms.r_tau == pytest.approx(0.5)


# --------------------------------------------------------------------------- errors


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize(
    ("call", "name"),
    [
        (lambda x: r_distance(x), "d_min_m"),
        (lambda x: r_tau(x), "tau_trg_s"),
        (lambda x: r_theta(x), "theta_impact_deg"),
        (lambda x: r_distance(0.1, c0=x), "c0"),
        (lambda x: r_tau(0.1, c1=x), "c1"),
        (lambda x: episode_reward(x, 0.2, 90.0, 4, False), "d_min_m"),
        (lambda x: episode_reward(0.1, x, 90.0, 4, False), "tau_trg_s"),
        (lambda x: episode_reward(0.1, 0.2, x, 4, False), "theta_impact_deg"),
        (lambda x: episode_reward(0.1, 0.2, 90.0, 4, False, c0=x), "c0"),
        (lambda x: episode_reward(0.1, 0.2, 90.0, 4, False, c1=x), "c1"),
    ],
)
def test_non_finite_floats_rejected(call, name: str, bad: float) -> None:  # noqa: ANN001
    with pytest.raises(ValueError, match=name):
        call(bad)


@pytest.mark.parametrize("bad", [0.0, -1.0, -15.0])
def test_non_positive_constants_rejected(bad: float) -> None:
    with pytest.raises(ValueError, match="c0"):
        r_distance(0.1, c0=bad)
    with pytest.raises(ValueError, match="c1"):
        r_tau(0.1, c1=bad)


@pytest.mark.parametrize("bad", [-1, 5, 100, 2.0, 2.5, True, "3", None])
def test_bad_n_pads_rejected(bad: object) -> None:
    with pytest.raises(ValueError, match="n_pads"):
        r_legs(bad, False)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="n_pads"):
        episode_reward(0.1, 0.2, 90.0, bad, False)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", [2, -1, "yes", None, 0.5])
def test_bad_body_contact_rejected(bad: object) -> None:
    with pytest.raises(ValueError, match="body_contact"):
        r_legs(3, bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("bad", ["Paper", "authors", "", "code"])
def test_unknown_variant_rejected_and_lists_valid(bad: str) -> None:
    with pytest.raises(ValueError, match="variant") as info:
        r_legs(3, False, bad)
    assert "'paper'" in str(info.value) and "'authors_code'" in str(info.value)
    with pytest.raises(ValueError, match="variant"):
        episode_reward(0.1, 0.2, 90.0, 3, False, variant=bad)


def test_non_numeric_float_argument_rejected() -> None:
    with pytest.raises(ValueError, match="d_min_m"):
        r_distance("0.1")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="theta_impact_deg"):
        r_theta(True)  # type: ignore[arg-type]


# --------------------------------------------------------------------------- properties

d_mins = st.floats(min_value=-1.0, max_value=5.0, allow_nan=False, allow_infinity=False)
taus = st.floats(min_value=0.0, max_value=10.0, allow_nan=False, allow_infinity=False)
thetas = st.floats(min_value=-360.0, max_value=360.0, allow_nan=False, allow_infinity=False)
pads = st.integers(min_value=0, max_value=4)
contacts = st.booleans()
variants = st.sampled_from(REWARD_VARIANTS)

FAST = settings(max_examples=200, deadline=None)


@FAST
@given(d=d_mins, tau=taus, theta=thetas, n=pads, contact=contacts, variant=variants)
def test_property_all_terms_and_total_in_unit_interval(
    d: float, tau: float, theta: float, n: int, contact: bool, variant: str
) -> None:
    terms = episode_reward(d, tau, theta, n, contact, variant=variant)
    for value in terms.as_dict().values():
        assert not math.isnan(value)
        assert 0.0 <= value <= 1.0
    recomputed = 0.05 * terms.r_d + 0.1 * terms.r_tau + 0.2 * terms.r_theta + 0.65 * terms.r_legs
    assert terms.total == pytest.approx(recomputed, abs=1e-12)


@FAST
@given(a=d_mins, b=d_mins)
def test_property_r_distance_non_increasing_in_abs_distance(a: float, b: float) -> None:
    near, far = sorted((a, b), key=abs)
    assert r_distance(near) >= r_distance(far)


@FAST
@given(a=taus, b=taus)
def test_property_r_tau_non_increasing_away_from_target(a: float, b: float) -> None:
    near, far = sorted((a, b), key=lambda t: abs(t - 0.2))
    assert r_tau(near) >= r_tau(far)


@FAST
@given(a=thetas, b=thetas)
def test_property_r_theta_non_decreasing_in_abs_angle(a: float, b: float) -> None:
    small, large = sorted((a, b), key=abs)
    assert r_theta(small) <= r_theta(large)


@FAST
@given(a=pads, b=pads, contact=contacts, variant=variants)
def test_property_more_pads_never_lower_r_legs(a: int, b: int, contact: bool, variant: str) -> None:
    fewer, more = sorted((a, b))
    assert r_legs(fewer, contact, variant) <= r_legs(more, contact, variant)


@FAST
@given(n=pads, variant=variants)
def test_property_body_contact_divides_by_three(n: int, variant: str) -> None:
    assert r_legs(n, True, variant) == pytest.approx(r_legs(n, False, variant) / 3.0)
