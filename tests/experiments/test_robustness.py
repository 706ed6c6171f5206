"""The DR-versus-no-DR comparison of the robustness study (invland_lib.experiments.robustness).

Pinned with numbers on synthetic trial tables: the cluster bootstrap (docs/reference.md §7.1)
recovers a known effect inside its interval and states its direction, resolves none where there
is none, is wider than the independent-binomial formula when approaches are clusters (each
re-flown at every level), is reproducible from its seed, and names bad designs.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from invland_lib.eval.stats import WILSON_Z, cluster_bootstrap
from invland_lib.experiments.robustness import (
    DR_NAME,
    EFFECT_COLUMNS,
    NO_DR_NAME,
    dr_effects,
    dr_values,
    dr_verdict,
    effect_values,
    worst_levels,
)
from invland_lib.report.sentences import sentence


def _trials(effect=0.1, seeds=(0, 1, 2), n_app=400, levels=(0.0, 1.0, 2.0), offsets=(-0.03, 0.0, 0.03), gen=0):
    """A noise-study trial table: approach k lands with probability p_k (0.2-0.7, shared by every
    policy and level), plus the seed's offset, plus ``effect`` for the DR arm at levels above 0."""
    rng = np.random.default_rng(gen)
    p_app = rng.uniform(0.2, 0.7, n_app)
    v, phi = rng.uniform(1.5, 3.5, n_app), rng.uniform(30.0, 90.0, n_app)
    rows = []
    for arm, d in ((DR_NAME, effect), (NO_DR_NAME, 0.0)):
        for s, off in zip(seeds, offsets):
            for lv in levels:
                hit = rng.random(n_app) < p_app + off + (d if lv > 0 else 0.0)
                rows += [(arm, s, lv, k, v[k], phi[k], bool(hit[k])) for k in range(n_app)]
    return pd.DataFrame(rows, columns=["policy", "seed", "noise_level", "approach", "v_mps", "phi_deg", "four_leg"])


def test_the_bootstrap_recovers_a_known_effect_within_its_interval():
    effects = dr_effects(_trials(effect=0.1), "noise")
    assert list(effects.columns) == EFFECT_COLUMNS
    assert effects["parameter"].tolist() == ["noise", "noise", "noise", "pooled"]
    assert effects["perturbed"].tolist() == [False, True, True, True]
    pooled = effects.iloc[-1]
    # The true effect 0.1 (the seed offsets are the same in both arms) lies inside the interval,
    # which excludes 0: a direction is stated.
    assert pooled.effect == pytest.approx(0.109167, abs=1e-6)
    assert (pooled.ci_low, pooled.ci_high) == pytest.approx((0.062906, 0.157521), abs=1e-6)
    assert pooled.ci_low < 0.1 < pooled.ci_high and pooled.verdict == "DR better"
    # Level 0 is not perturbed: no effect by construction, none resolved.
    assert effects.iloc[0].ci_low < 0 < effects.iloc[0].ci_high
    assert effects.iloc[0].verdict == "no difference resolved"
    # The seeds' own rates: three seeds per arm, 400 approaches, and their range.
    assert (pooled.n_seeds_dr, pooled.n_seeds_no_dr, pooled.n_approaches, pooled.n_resamples) == (3, 3, 400, 2000)
    assert (pooled.dr_seed_min, pooled.dr_seed_max) == pytest.approx((0.545, 0.58375))
    assert pooled.dr_rate - pooled.no_dr_rate == pytest.approx(pooled.effect)
    # The mirrored effect is "DR worse"; no effect is "no difference resolved".
    assert dr_effects(_trials(effect=-0.1), "noise").iloc[-1].verdict == "DR worse"
    null = dr_effects(_trials(effect=0.0), "noise").iloc[-1]
    assert null.ci_low < 0 < null.ci_high and null.verdict == "no difference resolved"


def test_clustered_approaches_give_a_wider_interval_than_the_independent_formula():
    """Each approach's outcome is the same at every level (what re-flying one approach set makes
    likely): 9 perturbed levels carry the information of one, so the interval is about sqrt(9) = 3
    times the independent-binomial one, which counts 9 x 300 episodes per arm."""
    rng = np.random.default_rng(4)
    n_app, n_levels = 300, 10
    dr = np.broadcast_to(rng.random(n_app) < 0.5, (1, n_levels, n_app)).astype(float)
    no_dr = np.broadcast_to(rng.random(n_app) < 0.5, (1, n_levels, n_app)).astype(float)
    perturbed = np.arange(n_levels) > 0
    effect, low, high = cluster_bootstrap(dr, no_dr, perturbed)
    n = n_app * int(perturbed.sum())
    independent = WILSON_Z * math.sqrt(0.25 / n + 0.25 / n)  # the old pooled_difference's half-width
    assert independent == pytest.approx(0.026672, abs=1e-6)
    half = (high[-1] - low[-1]) / 2
    assert half == pytest.approx(0.078333, abs=1e-6)
    assert half / independent == pytest.approx(2.937, abs=0.001)
    assert effect[-1] == pytest.approx(-0.053333, abs=1e-6)
    assert (low[-1], high[-1]) == pytest.approx((-0.133333, 0.023333), abs=1e-6)
    # Here the independent formula calls the effect resolved; the clusters do not.
    assert abs(effect[-1]) > independent and low[-1] < 0 < high[-1]


def test_the_bootstrap_by_hand_and_with_one_seed_per_arm():
    # One seed, two approaches, one level: DR lands on both, no-DR on the first only.
    dr, no_dr = np.ones((1, 1, 2)), np.array([[[1.0, 0.0]]])
    effect, low, high = cluster_bootstrap(dr, no_dr, [True], n_resamples=4000, seed=1)
    # Effect 0.5; a resample holds the second approach 0, 1 or 2 times: effect 0, 0.5, 1.
    assert effect.tolist() == [0.5, 0.5] and (low[-1], high[-1]) == (0.0, 1.0)
    row = dr_effects(_trials(seeds=(0,), offsets=(0.0,)), "noise").iloc[-1]
    assert row.n_seeds_dr == 1 and row.dr_seed_min == row.dr_seed_max
    assert effect_values(row.to_dict())["one_seed"]  # the sentence then says the interval holds no seed spread
    # No perturbed level: nothing pooled, nothing stated.
    effect, low, high = cluster_bootstrap(dr, no_dr, [False])
    assert math.isnan(effect[-1]) and math.isnan(low[-1])
    assert dr_verdict(effect[-1], low[-1], high[-1]) == "not measured (no perturbed level)"


def test_the_same_seed_gives_the_same_output():
    trials = _trials()
    first = dr_effects(trials, "noise", seed=3)
    pd.testing.assert_frame_equal(first, dr_effects(trials, "noise", seed=3))
    # The row order of the table does not matter (the levels are listed in the order they first
    # appear); another generator seed moves the bounds a little.
    shuffled = dr_effects(trials.sample(frac=1.0, random_state=1), "noise", seed=3)
    pd.testing.assert_frame_equal(first, shuffled.sort_values("offset", na_position="last", ignore_index=True))
    other = dr_effects(trials, "noise", seed=4)
    assert (other.effect == first.effect).all() and not (other.ci_low == first.ci_low).all()
    assert (other.ci_low - first.ci_low).abs().max() < 0.01


def test_bad_designs_are_named():
    trials = _trials(n_app=20)
    with pytest.raises(ValueError, match="the 'without DR' arm has no seeds in the noise table"):
        dr_effects(trials[trials.policy == DR_NAME], "noise")
    with pytest.raises(ValueError, match="the no_dr arm has no seeds"):
        cluster_bootstrap(np.ones((2, 3, 5)), np.ones((0, 3, 5)), [True] * 3)
    # One approach missing from one seed's level: the arms did not fly the same approaches.
    gap = trials.drop(index=trials[(trials.policy == NO_DR_NAME) & (trials.approach == 7)].index[0])
    with pytest.raises(ValueError, match="mismatched approaches"):
        dr_effects(gap, "noise")
    # Approach 3 flown at another V by the no-DR arm.
    moved = trials.copy()
    moved.loc[(moved.policy == NO_DR_NAME) & (moved.approach == 3), "v_mps"] = 9.0
    with pytest.raises(ValueError, match=r"approach\(es\) \[3\] were flown at different \(V, phi\)"):
        dr_effects(moved, "noise")
    with pytest.raises(ValueError, match="the arms flew different designs"):
        cluster_bootstrap(np.ones((2, 3, 5)), np.ones((2, 3, 4)), [True] * 3)
    with pytest.raises(ValueError, match="pooled must hold one flag per level"):
        cluster_bootstrap(np.ones((2, 3, 5)), np.ones((2, 3, 5)), [True])
    with pytest.raises(ValueError, match="outcomes 0 or 1"):
        cluster_bootstrap(np.full((1, 1, 2), 0.5), np.ones((1, 1, 2)), [True])
    with pytest.raises(ValueError, match="a policy without a training seed"):
        dr_effects(trials.astype({"seed": "Int64"}).assign(seed=pd.NA), "noise")
    with pytest.raises(ValueError, match="study must be one of"):
        dr_effects(trials, "weather")


def test_worst_levels_and_the_answer_values():
    mismatch = pd.DataFrame(
        {
            "policy": [DR_NAME] * 6 + [NO_DR_NAME] * 6,
            "seed": [0] * 3 + [1] * 3 + [0] * 3 + [1] * 3,
            "parameter": ["mass", "mass", "iyy"] * 4,
            "offset_std": [0.0, 6.0, -6.0] * 4,
            "four_leg_rate": [0.9, 0.5, 0.6, 0.9, 0.7, 0.6, 0.85, 0.6, 0.2, 0.85, 0.6, 0.4],
        }
    )
    # Seed means: with DR mass +6 0.60 (the lowest), without DR iyy -6 0.30.
    worst = [(w["policy"], w["parameter"], w["offset_std"]) for w in worst_levels(mismatch)]
    assert worst == [(DR_NAME, "mass", 6.0), (NO_DR_NAME, "iyy", -6.0)]
    assert [w["four_leg_rate"] for w in worst_levels(mismatch)] == pytest.approx([0.6, 0.3])
    noise = dr_effects(_trials(effect=0.0), "noise")
    mis = dr_effects(_trials(effect=0.1).rename(columns={"noise_level": "offset"}).assign(parameter="mass"), "mismatch")
    effects = pd.concat([noise, mis], ignore_index=True)
    values = dr_values(effects, mismatch)
    pooled = effects[effects.parameter == "pooled"].set_index("study")
    m = values["mismatch"]
    assert m["effect"] == pooled.loc["mismatch", "effect"] and m["verdict"] == "DR better"
    assert m["spread"] == pytest.approx(
        max(m["dr_seed_max"] - m["dr_seed_min"], m["no_dr_seed_max"] - m["no_dr_seed_min"])
    )
    assert not m["spread_larger"] and not m["one_seed"] and values["noise"]["verdict"] == "no difference resolved"
    text = sentence("robustness", **values)
    assert f"under mass/inertia mismatch: {m['effect']:+.3f} (95 % interval {m['ci_low']:+.3f}" in text
    assert text.endswith("worst level: with DR 0.60 at mass +6 std; without DR 0.30 at iyy -6 std.")
    with pytest.raises(ValueError, match=r"no pooled row for \['mismatch'\]"):
        dr_values(noise)
