"""Episode reward for the inverted-landing task, as pure functions.

The paper (Habas, Langelaan, Cheng, ICRA 2023; "Reward Function Design") scores an episode
once, at the step where the flip is triggered; every other step gets 0. The score is a
weighted sum of four terms, each in [0, 1]:

    r = 0.05 r_d + 0.1 r_tau + 0.2 r_theta + 0.65 r_legs

* ``r_d``      -- Eq. r_d: closeness to the ceiling (least distance in the episode).
* ``r_tau``    -- Eq. r_tau: time-to-contact at the trigger near 0.2 s.
* ``r_theta``  -- Eq. r_theta: body pitch at first impact (fore-legs first).
* ``r_legs``   -- Eq. r_legs: how many foot pads stuck, cut to a third on body contact.

The paper leaves c0, c1 unstated; docs/reference.md §6 gives the authors' value
c0 = c1 = 15 and a second leg table from the authors' code, offered here as the
``"authors_code"`` variant (the paper's table is the default).

Only ``math`` is used: the environment calls this once per episode, so there is nothing to
vectorise, and keeping MuJoCo/Gymnasium out lets the reward be tested on its own.
Units are SI (metres, seconds) except angles, which are in degrees as in the paper.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass
from typing import Final

__all__ = [
    "C0_DEFAULT",
    "C1_DEFAULT",
    "TAU_TARGET_S",
    "THETA_FULL_DEG",
    "BODY_CONTACT_DIVISOR",
    "W_DISTANCE",
    "W_TAU",
    "W_THETA",
    "W_LEGS",
    "REWARD_VARIANTS",
    "RewardTerms",
    "r_distance",
    "r_tau",
    "r_theta",
    "r_legs",
    "episode_reward",
]

# Normalising/clipping constants of Eq. r_d and Eq. r_tau (docs/reference.md §6: authors used 15).
C0_DEFAULT: Final[float] = 15.0
C1_DEFAULT: Final[float] = 15.0

# Eq. r_tau is centred on a 0.2 s time-to-contact at the trigger.
TAU_TARGET_S: Final[float] = 0.2

# Eq. r_theta saturates at 120 deg of impact pitch.
THETA_FULL_DEG: Final[float] = 120.0

# Penalty on r_legs when the body or a propeller touched the ceiling (paper, after Eq. r_legs).
BODY_CONTACT_DIVISOR: Final[float] = 3.0

# Weights of the total reward (paper, below Eq. r_legs). They sum to 1, so the total is in
# [0, 1] whenever every term is.
W_DISTANCE: Final[float] = 0.05
W_TAU: Final[float] = 0.1
W_THETA: Final[float] = 0.2
W_LEGS: Final[float] = 0.65

REWARD_VARIANTS: Final[tuple[str, ...]] = ("paper", "authors_code")

N_PADS_MAX: Final[int] = 4

# Leg tables indexed by the number of attached pads (0..4), before the body-contact penalty.
# "paper": Eq. r_legs as printed.
# "authors_code": docs/reference.md §6 -- in the authors' code two pads earned 0.4 of the 0.65 leg
# weight, i.e. r_legs = 0.4 / 0.65 of full, and a single pad earned nothing.
_LEG_TABLES: Final[dict[str, tuple[float, ...]]] = {
    "paper": (0.0, 0.5, 0.5, 1.0, 1.0),
    "authors_code": (0.0, 0.0, 0.4 / 0.65, 1.0, 1.0),
}


# --------------------------------------------------------------------------- validation


def _finite_float(value: float, name: str) -> float:
    """Return ``value`` as a float, or raise ValueError naming ``name`` if not finite."""
    # bool is an int subclass; a flag passed where a measurement belongs is a caller bug.
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {out!r}")
    return out


def _positive_constant(value: float, name: str) -> float:
    out = _finite_float(value, name)
    if out <= 0.0:
        raise ValueError(f"{name} must be > 0, got {out!r}")
    return out


def _check_variant(variant: str) -> str:
    if variant not in REWARD_VARIANTS:
        valid = ", ".join(repr(v) for v in REWARD_VARIANTS)
        raise ValueError(f"variant must be one of {valid}; got {variant!r}")
    return variant


def _check_n_pads(n_pads: int) -> int:
    # Integral covers numpy integer scalars; floats such as 3.0 are refused so that a
    # fractional pad count from a bad contact tally cannot slip through.
    if isinstance(n_pads, bool) or not isinstance(n_pads, numbers.Integral):
        raise ValueError(f"n_pads must be an integer in 0..{N_PADS_MAX}, got {n_pads!r}")
    out = int(n_pads)
    if not 0 <= out <= N_PADS_MAX:
        raise ValueError(f"n_pads must be in 0..{N_PADS_MAX}, got {out}")
    return out


def _check_body_contact(body_contact: bool) -> bool:
    # Accept Python/numpy booleans and the integers 0/1 that contact counters often return.
    if isinstance(body_contact, numbers.Integral) and int(body_contact) in (0, 1):
        return bool(body_contact)
    if getattr(getattr(body_contact, "dtype", None), "kind", None) == "b":  # numpy.bool_
        return bool(body_contact)
    raise ValueError(f"body_contact must be a bool, got {body_contact!r}")


def _inverse_clip(x_abs: float, c: float) -> float:
    """clip(1/x, 0, c) / c for x >= 0, written as min(1, 1/(c x)).

    The two are equal for x > 0; the second form never divides by zero, so x = 0 (the
    limit 1/x -> inf, clipped to c) gives exactly 1.0 without a warning.
    """
    cx = c * x_abs
    if cx <= 1.0:
        return 1.0
    return 1.0 / cx


# --------------------------------------------------------------------------- the four terms


def r_distance(d_min_m: float, c0: float = C0_DEFAULT) -> float:
    """Distance term, Eq. r_d: ``clip(1/|d_min|, 0, c0) / c0``.

    Args:
        d_min_m: least distance from the quadrotor to the ceiling over the episode [m]. It may
            be negative if the contact model lets the body penetrate; the equation uses
            ``|d_min|``, so the sign does not matter.
        c0: clip level and normaliser (docs/reference.md §6: 15, i.e. full reward within 1/15 m).

    Returns:
        A value in (0, 1]; 1.0 at ``d_min = 0``.

    Raises:
        ValueError: ``d_min_m`` not finite, or ``c0`` not finite and > 0.
    """
    d = _finite_float(d_min_m, "d_min_m")
    c = _positive_constant(c0, "c0")
    return _inverse_clip(abs(d), c)


def r_tau(tau_trg_s: float, c1: float = C1_DEFAULT) -> float:
    """Trigger-timing term, Eq. r_tau: ``clip(1/|tau_trg - 0.2|, 0, c1) / c1``.

    Args:
        tau_trg_s: time-to-contact observed at the step the flip was triggered [s].
        c1: clip level and normaliser (docs/reference.md §6: 15, i.e. full reward for
            ``|tau_trg - 0.2| <= 1/15 s``).

    Returns:
        A value in (0, 1]; 1.0 at ``tau_trg = 0.2``.

    Raises:
        ValueError: ``tau_trg_s`` not finite, or ``c1`` not finite and > 0.
    """
    tau = _finite_float(tau_trg_s, "tau_trg_s")
    c = _positive_constant(c1, "c1")
    return _inverse_clip(abs(tau - TAU_TARGET_S), c)


def r_theta(theta_impact_deg: float) -> float:
    """Impact-angle term, Eq. r_theta: ``|theta| / 120 deg`` below 120 deg, else 1.

    The paper states the cases up to ``|theta| = 180 deg``; beyond that (a body that
    over-rotated) the term stays at 1.0 so the reward remains bounded.

    Args:
        theta_impact_deg: body pitch at first impact with the ceiling [deg]; either sign.

    Returns:
        A value in [0, 1].

    Raises:
        ValueError: ``theta_impact_deg`` not finite.
    """
    theta = _finite_float(theta_impact_deg, "theta_impact_deg")
    return min(abs(theta) / THETA_FULL_DEG, 1.0)


def r_legs(n_pads: int, body_contact: bool, variant: str = "paper") -> float:
    """Leg-contact term, Eq. r_legs, with the body-contact penalty ``r_legs / 3``.

    Variants (see ``REWARD_VARIANTS``):
        ``"paper"``: 1.0 for 3 or 4 pads, 0.5 for 1 or 2, 0 for none (Eq. r_legs).
        ``"authors_code"``: 1.0 for 3 or 4 pads, 0.4/0.65 for 2, 0 for 1 or none
        (docs/reference.md §6).

    In both, the value is divided by 3 when the body or a propeller touched the ceiling, to
    discourage landings that could damage the robot.

    Args:
        n_pads: number of foot pads attached to the ceiling, an integer in 0..4.
        body_contact: True if the body or a propeller touched the ceiling.
        variant: which leg table to use.

    Returns:
        A value in [0, 1].

    Raises:
        ValueError: ``n_pads`` not an integer in 0..4, ``body_contact`` not boolean, or
            ``variant`` unknown.
    """
    pads = _check_n_pads(n_pads)
    contact = _check_body_contact(body_contact)
    table = _LEG_TABLES[_check_variant(variant)]
    value = table[pads]
    if contact:
        value /= BODY_CONTACT_DIVISOR
    return value


# --------------------------------------------------------------------------- total


@dataclass(frozen=True)
class RewardTerms:
    """The four terms of one episode's reward and their weighted total, all in [0, 1]."""

    r_d: float
    r_tau: float
    r_theta: float
    r_legs: float
    total: float

    def as_dict(self) -> dict[str, float]:
        """Plain dict, e.g. for logging one row per episode."""
        return asdict(self)


def episode_reward(
    d_min_m: float,
    tau_trg_s: float,
    theta_impact_deg: float,
    n_pads: int,
    body_contact: bool,
    variant: str = "paper",
    c0: float = C0_DEFAULT,
    c1: float = C1_DEFAULT,
) -> RewardTerms:
    """Reward given at the trigger step: ``0.05 r_d + 0.1 r_tau + 0.2 r_theta + 0.65 r_legs``.

    Combines Eq. r_d, Eq. r_tau, Eq. r_theta and Eq. r_legs with the paper's weights
    (docs/reference.md §6). Arguments are those of the term functions.

    Raises:
        ValueError: any argument invalid, as in the term functions.
    """
    rd = r_distance(d_min_m, c0)
    rt = r_tau(tau_trg_s, c1)
    rth = r_theta(theta_impact_deg)
    rl = r_legs(n_pads, body_contact, variant)
    total = W_DISTANCE * rd + W_TAU * rt + W_THETA * rth + W_LEGS * rl
    # Weights sum to 1, so this only trims float rounding (an ulp above 1 for all-ones terms).
    total = min(max(total, 0.0), 1.0)
    return RewardTerms(r_d=rd, r_tau=rt, r_theta=rth, r_legs=rl, total=total)
