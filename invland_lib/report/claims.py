"""The paper's claims, judged against what this bundle measured.

* :data:`CLAIMS`: one :class:`Claim` per published result (docs/reference.md §8.1-§8.6, §8.8). Every
  published number a claim is judged against comes from :data:`invland_lib.facts.PUBLISHED` or
  :data:`invland_lib.facts.REGIONS`; the tolerances around them (how far off still counts as
  "holds" or "partly") are this module's constants, and every band is two-sided around the
  published value. A claim's rule text is written from the same :class:`Band` objects its judge
  uses, so the two cannot disagree.
* Every claim has a :class:`Source`: the paper's text (with its section), a paper figure (a value
  read from the figure) or the authors' data (with its docs/reference.md entry). The two
  conclusions the paper states in words (``velocity_dominant``, ``low_angles_robust``) are
  claims of their own; ``phi30`` and ``slow_shallow`` are readings of the authors' per-cell data,
  and :func:`tensions` says where such a reading pulls against the text.
* :func:`claims`: the claims table for a ``measured`` dict (see
  :func:`invland_lib.report.summary.measure_from_data`, or :func:`load_measured` for a JSON file).
* :data:`VERDICTS`: "holds", "partly", "does not hold", "not tested".
* :func:`seed_verdicts` and :func:`over_seeds`: the claims one landing sweep decides
  (:data:`SWEEP_CLAIMS`), judged again for the sweep of every trained seed, so a verdict can be
  read against the spread between training seeds; :func:`seed_verdicts_of_cells` does the same
  from one committed table of every seed's cells (:func:`invland_lib.report.summary.seed_cells`).
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.eval.regions import (
    DOMINANT_FAST_V_MPS,
    DOMINANT_SLOW_V_MPS,
    ROBUST_LOW_PHI_MAX_DEG,
    ROBUST_STEEP_PHI_MIN_DEG,
    ROBUST_V_MAX_MPS,
)
from invland_lib.eval.stats import is_finite_number
from invland_lib.experiments.efficiency import BESIDE_METHOD, CHOICE_SAC_SOURCES, CLAIM_GRID, CLAIM_METHOD
from invland_lib.facts import (
    CONVERGENCE_LEVEL,
    PUBLISHED,
    REGIONS,
)
from invland_lib.report.summary import sweep_measures

VERDICTS = ("holds", "partly", "does not hold", "not tested")

# ------------------------------------------------------------------------------ tolerances
# The bundle's judging rules, not published numbers: how far from the paper's value a measurement
# may fall and still count as "holds" or "partly".
#: Grid mean/median four-leg rate (docs/reference.md §8.3): within this of the paper's value.
RATE_TOL_HOLDS = 0.07
RATE_TOL_PARTLY = 0.15
#: Region bands of Fig. 4a (docs/reference.md §8.3): the "partly" band is the band widened by this.
REGION_TOL_PARTLY = 0.15
#: Reward at episode 3000 (docs/reference.md §8.1): within this of the paper's value, either side.
REWARD_TOL_HOLDS = 0.05
REWARD_TOL_PARTLY = 0.15
#: Final per-run reward (docs/reference.md §8.1): the published band widened by this.
FINAL_TOL_HOLDS = 0.02
FINAL_TOL_PARTLY = 0.06
#: Flip moment (docs/reference.md §8.2): "partly" from this share of the moment cap up.
MY_PARTLY_SHARE_OF_CAP = 0.75
#: phi = 30 column (docs/reference.md §8.3): share of speeds at which it must be the row's lowest cell.
WEAKEST_SHARE_HOLDS = 0.75
WEAKEST_SHARE_PARTLY = 0.5
#: "Mostly two-leg" failures (docs/reference.md §8.3): more than this share; "partly" from the second.
TWO_LEG_SHARE_HOLDS = 0.5
TWO_LEG_SHARE_PARTLY = 0.30
#: The Fig. 6 trials (docs/reference.md §8.4): a simulated cell is "high" when its four-leg rate is at least this.
EXPERIMENT_HIGH_RATE = 0.5
#: Velocity dominant (docs/reference.md §8.3, paper Sec. IV): by how much the fast rows' mean rate
#: (eval.regions.DOMINANT_FAST_V_MPS) must exceed the slow rows' (DOMINANT_SLOW_V_MPS).
DOMINANT_MIN_GAIN = 0.2
#: Rollout ratio (docs/reference.md §8.6): "holds" within this factor of the paper's ratio, "partly" within the second.
RATIO_FACTOR_HOLDS = 1.5
RATIO_FACTOR_PARTLY = 3.0


def _r(x: float) -> float:
    """Round away float noise, so that 0.65 - 0.07 is 0.58 (bands are given to a few decimals)."""
    return round(float(x), 9)


@dataclass(frozen=True)
class Band:
    """An interval of measured values: ``lo <= x <= hi`` (``lo < x`` when ``lo_open``, ``x < hi``
    when ``hi_open``).

    An infinite end leaves that side open. :meth:`text` writes the band as the rule texts show it.
    """

    lo: float = -math.inf
    hi: float = math.inf
    lo_open: bool = False
    hi_open: bool = False

    def __contains__(self, x: float) -> bool:
        x = float(x)
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return above and below

    def text(self, unit: str = "") -> str:
        lower = f"{'>' if self.lo_open else '>='} {self.lo:g}{unit}"
        if math.isinf(self.hi):
            return lower
        if math.isinf(self.lo):
            return f"{'<' if self.hi_open else '<='} {self.hi:g}{unit}"
        return f"in {'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}{')' if self.hi_open else ']'}{unit}"


def around(center: float, tol: float) -> Band:
    """``[center - tol, center + tol]``."""
    return Band(_r(center - tol), _r(center + tol))


def widened(band: tuple[float, float], tol: float) -> Band:
    """A published ``(lo, hi)`` band widened by ``tol`` on both sides."""
    return Band(_r(band[0] - tol), _r(band[1] + tol))


def verdict_of(x: float, holds: Band, partly: Band) -> str:
    """ "holds" if ``x`` is in ``holds``, else "partly" if in ``partly``, else "does not hold"."""
    if x in holds:
        return "holds"
    if x in partly:
        return "partly"
    return "does not hold"


def band_rule(what: str, holds: Band, partly: Band, unit: str = "") -> str:
    """The rule text of a band judge: "holds if <what> is <holds>; partly if <partly>; else ..."."""
    return f"holds if {what} is {holds.text(unit)}; partly if {partly.text(unit)}; else does not hold"


# ------------------------------------------------------------------------------ sources
PAPER_TEXT, PAPER_FIGURE, AUTHORS_DATA = "paper text", "paper figure", "authors' data"
#: Where a claim comes from: the paper's words, a value read off one of its figures, or the
#: authors' data (their repository, bhabas/sar_simulation, docs/reference.md).
SOURCE_KINDS = (PAPER_TEXT, PAPER_FIGURE, AUTHORS_DATA)


@dataclass(frozen=True)
class Source:
    """Where a claim comes from: ``kind`` (one of :data:`SOURCE_KINDS`), ``where`` (the paper's
    section or figure, or what of the authors' data) and ``ref``, its docs/reference.md entry."""

    kind: str
    where: str
    ref: str

    def __post_init__(self):
        if self.kind not in SOURCE_KINDS:
            raise ValueError(f"source kind must be one of {SOURCE_KINDS}, got {self.kind!r}")
        if not self.ref.startswith("§"):
            raise ValueError(f"source ref must be a docs/reference.md entry such as '§8.3', got {self.ref!r}")

    @property
    def text(self) -> str:
        return f"{self.kind}, {self.where} (docs/reference.md {self.ref})"


# ------------------------------------------------------------------------------ claims
@dataclass(frozen=True)
class Claim:
    """One published claim: what it says, the paper's number, and how a measurement is judged.

    ``judge(measured)`` returns ``(measured_text, verdict)``; it runs only when every key in
    ``keys`` is present and not NaN/None (otherwise the verdict is "not tested"); ``"a|b"``
    means either key will do. ``source`` says where the claim comes from; ``against`` names the
    claims of the paper's text that a reading of the authors' data pulls against (:func:`tensions`).
    """

    id: str
    claim: str
    paper: str
    keys: tuple[str, ...]
    rule: str
    judge: Callable[[Mapping[str, Any]], tuple[str, str]] | None
    source: Source
    against: tuple[str, ...] = ()


def _values(x: Any) -> list[float]:
    seq = x if isinstance(x, (list, tuple, np.ndarray, pd.Series)) else [x]
    return [float(v) for v in seq if is_finite_number(v)]


def _fmt_range(vals: Sequence[float], digits: int = 2, unit: str = "") -> str:
    if len(vals) == 1:
        return f"{vals[0]:.{digits}f}{unit}"
    return f"{min(vals):.{digits}f}-{max(vals):.{digits}f}{unit} (mean {np.mean(vals):.{digits}f}, {len(vals)} runs)"


def _band_claim(
    id: str,
    claim: str,
    paper: str,
    key: str,
    what: str,
    holds: Band,
    partly: Band,
    source: Source,
    digits: int = 2,
    unit: str = "",
    against: tuple[str, ...] = (),
) -> Claim:
    """A claim judged by where one measured number falls; rule and judge share the bands."""

    def judge(m: Mapping[str, Any]) -> tuple[str, str]:
        x = float(m[key])
        return f"{x:.{digits}f}{unit}", verdict_of(x, holds, partly)

    return Claim(id, claim, paper, (key,), band_rule(what, holds, partly, unit), judge, source, against)


# --- reward convergence, docs/reference.md §8.1
CONVERGENCE_EPISODES = int(PUBLISHED["convergence_episodes"])


def _judge_convergence(m: Mapping[str, Any]) -> tuple[str, str]:
    eps = list(m["episodes_to_0p8"])
    lengths = list(m.get("run_lengths") or [None] * len(eps))
    by_limit = sum(1 for e in eps if is_finite_number(e) and float(e) <= CONVERGENCE_EPISODES)
    # A run that never reached the level but stopped before the limit cannot tell.
    unknown = sum(
        1 for e, n in zip(eps, lengths) if not is_finite_number(e) and n is not None and n < CONVERGENCE_EPISODES
    )
    text = ", ".join(str(int(e)) if is_finite_number(e) else "never" for e in eps)
    text = f"episode reaching {CONVERGENCE_LEVEL:g}: {text}"
    if lengths and lengths[0] is not None:
        text += (
            f" (runs of {min(lengths)}-{max(lengths)} episodes)"
            if min(lengths) != max(lengths)
            else f" (runs of {lengths[0]} episodes)"
        )
    if by_limit == len(eps):
        return text, "holds"
    if by_limit == 0 and unknown == len(eps):
        return text, "not tested"
    if by_limit >= 1 or all(is_finite_number(e) for e in eps):
        return text, "partly"
    return text, "does not hold"


FINAL_BAND = tuple(PUBLISHED["final_reward_band"])
FINAL_HOLDS = widened(FINAL_BAND, FINAL_TOL_HOLDS)
FINAL_PARTLY = widened(FINAL_BAND, FINAL_TOL_PARTLY)


def _judge_final(m: Mapping[str, Any]) -> tuple[str, str]:
    vals = _values(m["final_rewards"]) if _present(m.get("final_rewards")) else _values(m["final_reward"])
    if not vals:
        return "", "not tested"
    if all(v in FINAL_HOLDS for v in vals):
        return _fmt_range(vals), "holds"
    return _fmt_range(vals), "partly" if float(np.mean(vals)) in FINAL_PARTLY else "does not hold"


# --- learned actions, docs/reference.md §8.2 (the moment cap: §2, §5)
TAU_HOLDS = Band(*PUBLISHED["tau_trg_band_s"])
TAU_PARTLY = Band(*PUBLISHED["trigger_region_tau_band_s"])  # the tau window of the Fig. 6 region, §8.5
MY_CAP_NMM = float(PUBLISHED["my_cap_nmm"])
MY_HOLDS = Band(*PUBLISHED["my_band_nmm"])
MY_PARTLY = Band(_r(MY_PARTLY_SHARE_OF_CAP * MY_CAP_NMM), MY_CAP_NMM)


def _actions_text(m: Mapping[str, Any], x: float, per_seed_key: str, digits: int, unit: str) -> str:
    text = f"{x:.{digits}f}{unit}" + (f" ({m['actions_source']})" if m.get("actions_source") else "")
    if _values(m.get(per_seed_key) or []):
        text += f"; end of training {_fmt_range(_values(m[per_seed_key]), digits, unit)}"
    return text


def _judge_tau(m: Mapping[str, Any]) -> tuple[str, str]:
    """The sweep's mean tau at the trigger judged; the policy region's trigger boundary (Fig. 6,
    docs/reference.md §8.5) measures the same timing, so it is shown beside it and not judged again."""
    x = float(m["tau_trg_mean"])
    text = _actions_text(m, x, "tau_trg_per_seed", 3, " s")
    if is_finite_number(m.get("trigger_boundary_tau_median")):
        text += f"; policy-region trigger boundary {float(m['trigger_boundary_tau_median']):.3f} s (shown, not judged)"
    return text, verdict_of(x, TAU_HOLDS, TAU_PARTLY)


def _judge_my(m: Mapping[str, Any]) -> tuple[str, str]:
    x = float(m["my_mean"])
    return _actions_text(m, x, "my_per_seed", 2, " N mm"), verdict_of(x, MY_HOLDS, MY_PARTLY)


# --- landing-rate map, docs/reference.md §8.3
WEAKEST_PHI_DEG = float(PUBLISHED["weakest_phi_deg"])


def _judge_weakest(m: Mapping[str, Any]) -> tuple[str, str]:
    phi = float(m["weakest_phi"])
    share = m.get("phi30_weakest_share")
    text = f"weakest column phi = {phi:g} deg"
    if is_finite_number(share):
        text += f"; phi = {WEAKEST_PHI_DEG:g} is the lowest (or tied) cell at {100 * float(share):.0f}% of speeds"
    is_weakest = math.isclose(phi, WEAKEST_PHI_DEG, abs_tol=1e-6)
    if is_weakest and (not is_finite_number(share) or float(share) >= WEAKEST_SHARE_HOLDS):
        return text, "holds"
    if is_weakest or (is_finite_number(share) and float(share) >= WEAKEST_SHARE_PARTLY):
        return text, "partly"
    return text, "does not hold"


# --- the trials named in Fig. 6, docs/reference.md §8.4
def _judge_fig6_trials(m: Mapping[str, Any]) -> tuple[str, str]:
    trials = list(m["experiment_trials"])
    if not trials:
        return "", "not tested"
    good = [(t["outcome"] == "four_leg") == (float(t["sim_four_leg_rate"]) >= EXPERIMENT_HIGH_RATE) for t in trials]
    text = "; ".join(
        f"{t['V_mps']:g} m/s {t['phi_deg']:g} deg: {t['outcome'].replace('_', '-')} vs sim "
        f"{float(t['sim_four_leg_rate']):.2f}"
        for t in trials
    )
    four = [float(t["sim_four_leg_rate"]) for t in trials if t["outcome"] == "four_leg"]
    other = [float(t["sim_four_leg_rate"]) for t in trials if t["outcome"] != "four_leg"]
    ordered = bool(four) and bool(other) and min(four) > max(other)
    if all(good):
        return text, "holds"
    if ordered or sum(good) * 2 >= len(good):
        return text, "partly"
    return text, "does not hold"


def _region_claim(id: str, claim: str, band_key: str, source: Source, against: tuple[str, ...] = ()) -> Claim:
    """A Fig. 4a region trend: the mean four-leg rate of the region's cells against its published
    band (two-sided); "partly" is the band widened by :data:`REGION_TOL_PARTLY`, within [0, 1]."""
    lo, hi = PUBLISHED[band_key]
    label = REGIONS[id].label
    holds = Band(float(lo), float(hi))
    partly = Band(max(0.0, _r(lo - REGION_TOL_PARTLY)), min(1.0, _r(hi + REGION_TOL_PARTLY)))
    return _band_claim(
        id,
        claim.format(label=label),
        f"four-leg rate {lo:g}-{hi:g} ({label})",
        f"{id}_mean",
        f"the mean four-leg rate of the cells with {label}",
        holds,
        partly,
        source,
        against=against,
    )


# --- the paper's two stated conclusions, docs/reference.md §8.3 (paper Sec. III-A, Sec. IV)
def _judge_velocity_dominant(m: Mapping[str, Any]) -> tuple[str, str]:
    """Paper Sec. IV: "flight velocity was the dominant factor in landing success". Over the grid's
    cells, the four-leg rate must rank with V more strongly than with phi (Spearman, in magnitude),
    and the cells at V >= 3.0 m/s must land at least 0.2 more often, on average, than those at
    V <= 2.0 m/s. Both: holds; one: partly; neither: does not hold."""
    rho_v, rho_phi, gain = float(m["rate_v_spearman"]), float(m["rate_phi_spearman"]), float(m["fast_minus_slow"])
    ranks = abs(rho_v) > abs(rho_phi)
    gains = gain >= DOMINANT_MIN_GAIN
    text = (
        f"Spearman with V {rho_v:+.2f}, with phi {rho_phi:+.2f}; mean at V >= {DOMINANT_FAST_V_MPS:g} minus "
        f"mean at V <= {DOMINANT_SLOW_V_MPS:g} m/s: {gain:+.2f}"
    )
    return text, "holds" if ranks and gains else "partly" if ranks or gains else "does not hold"


def _judge_low_angles(m: Mapping[str, Any]) -> tuple[str, str]:
    """Paper Sec. III-A: "in cases with a primarily vertical flight, a large flight velocity ... was
    needed to achieve reliable inverted landing success. However, a large increase in robustness can
    be observed in flight trajectories with a lower flight angle"; Sec. IV: "low flight angles
    exhibited the greatest robustness". Among the cells at V <= 2.5 m/s, the mean four-leg rate at
    phi <= 52.5 deg must exceed the mean at phi >= 67.5 deg: holds if it does, else does not hold."""
    d = float(m["low_minus_steep_at_low_v"])
    text = (
        f"at V <= {ROBUST_V_MAX_MPS:g} m/s, mean at phi <= {ROBUST_LOW_PHI_MAX_DEG:g} minus mean at "
        f"phi >= {ROBUST_STEEP_PHI_MIN_DEG:g} deg: {d:+.2f}"
    )
    return text, "holds" if d > 0 else "does not hold"


# --- rollout ratio, docs/reference.md §8.6, §13 (in percent)
RATIO_PCT = 100 * float(PUBLISHED["rollout_ratio"])
RATIO_HOLDS = Band(round(RATIO_PCT / RATIO_FACTOR_HOLDS, 2), round(RATIO_PCT * RATIO_FACTOR_HOLDS, 2))
RATIO_PARTLY = Band(round(RATIO_PCT / RATIO_FACTOR_PARTLY, 2), round(RATIO_PCT * RATIO_FACTOR_PARTLY, 2))


def _ratio_text(m: Mapping[str, Any], method: str) -> tuple[float | None, str]:
    """One method's ratio in percent (None if not measured; a lower bound gives None too) and its text."""
    d = m.get(f"{method}_rollouts") or {}
    name = method.upper()
    if _present(m.get(f"{method}_rollout_ratio")):
        x = 100 * float(m[f"{method}_rollout_ratio"])
        pc = d.get("per_condition_rollouts")
        counts = f" (SAC {d['sac_rollouts']:.0f} / {pc:.0f} rollouts" if is_finite_number(pc) else ""
        if counts and d.get("measured_runs") is not None:
            counts += f", from {d['measured_runs']} measured runs"
        if counts and is_finite_number(d.get("capped_share")):
            counts += f", {100 * float(d['capped_share']):.0f}% of them stopped at the episode cap"
        return x, f"{name} {x:.1f}%" + (counts + ")" if counts else "")
    if _present(m.get(f"{method}_rollout_ratio_min")):
        return (
            None,
            f"{name} > {100 * float(m[f'{method}_rollout_ratio_min']):.1f}% (no SAC seed converged within its run)",
        )
    return None, f"{name} not measured"


#: The short names of SAC's counts in the 2 x 2 (docs/reference.md §13).
_SAC_COUNT_NAMES = {"convergence": "SAC's own count", "paper": "the paper's 3000"}


def _choices_text(m: Mapping[str, Any], method: str) -> str:
    """The 2 x 2 of unstated choices (runs per cell x SAC's count) for ``method``: each ratio and verdict."""
    rows = [r for r in (m.get("rollout_ratio_choices") or []) if r.get("method") == method]
    if not rows:
        return ""
    bits = []
    for r in sorted(rows, key=lambda r: (r["runs_per_cell"], CHOICE_SAC_SOURCES.index(r["sac_source"]))):
        if not is_finite_number(r.get("ratio")):
            continue
        x = 100 * float(r["ratio"])
        bits.append(
            f"{r['runs_per_cell']}/cell, {_SAC_COUNT_NAMES[r['sac_source']]}: {x:.1f}% "
            f"({verdict_of(x, RATIO_HOLDS, RATIO_PARTLY)})"
        )
    return f"; over the unstated choices, {method.upper()} " + ", ".join(bits) if bits else ""


def _judge_ratio(m: Mapping[str, Any]) -> tuple[str, str]:
    """PGPE's ratio, the method the paper names (docs/reference.md §8.6), judged; EPHE's beside it."""
    d = m.get(f"{CLAIM_METHOD}_rollouts") or {}
    x, text = _ratio_text(m, CLAIM_METHOD)
    where = f" over {CLAIM_GRID}"
    if x is not None and d.get("sac_seeds"):
        where += f"; SAC: mean of the {d['sac_seeds_reached']} of {d['sac_seeds']} seeds that converged"
    _, beside = _ratio_text(m, BESIDE_METHOD)
    text = f"{text}{where}; beside it, {beside}{_choices_text(m, CLAIM_METHOD)}"
    if x is not None:
        direction = "SAC more efficient than claimed" if x < RATIO_PCT else "SAC less efficient than claimed"
        return f"{text}; direction at the claim's choice: {direction}", verdict_of(x, RATIO_HOLDS, RATIO_PARTLY)
    low = m.get(f"{CLAIM_METHOD}_rollout_ratio_min")
    if _present(low):
        return text, "does not hold" if 100 * float(low) > RATIO_PARTLY.hi else "not tested"
    return text, "not tested"


def ratio_choice_verdicts(choices: pd.DataFrame) -> pd.DataFrame:
    """:func:`~invland_lib.experiments.efficiency.ratio_choices` with ``ratio_pct`` and the ``verdict`` the
    claim's bands give each of the 2 x 2 choices (docs/reference.md §8.6; NaN ratio: "not tested")."""
    if "ratio" not in choices.columns:
        raise ValueError("pass the table efficiency.ratio_choices() returns (it lacks 'ratio')")
    pct = 100 * choices["ratio"].astype(float)
    verdicts = [verdict_of(x, RATIO_HOLDS, RATIO_PARTLY) if math.isfinite(x) else "not tested" for x in pct]
    return choices.assign(ratio_pct=pct, verdict=verdicts)


REWARD_AT = float(PUBLISHED["reward_at_3000"])
RATE_MEAN, RATE_MEDIAN = float(PUBLISHED["rate_mean"]), float(PUBLISHED["rate_median"])
#: The grid mean's and median's "holds" bands: one tolerance for both, here and in the fidelity targets.
RATE_MEAN_HOLDS = around(RATE_MEAN, RATE_TOL_HOLDS)
RATE_MEDIAN_HOLDS = around(RATE_MEDIAN, RATE_TOL_HOLDS)

#: The claim of the paper's text that the phi = 30 and slow_shallow readings pull against.
LOW_ANGLES = "low_angles_robust"

CLAIMS: tuple[Claim, ...] = (
    _band_claim(
        "reward_3000",
        f"Mean training reward reaches about {REWARD_AT:g} by episode {CONVERGENCE_EPISODES} (Fig. 3)",
        f"{REWARD_AT:g} at episode {CONVERGENCE_EPISODES} (5-run mean)",
        "reward_at_3000",
        f"the mean over seeds of the trailing-mean reward at episode {CONVERGENCE_EPISODES}",
        around(REWARD_AT, REWARD_TOL_HOLDS),
        around(REWARD_AT, REWARD_TOL_PARTLY),
        Source(AUTHORS_DATA, "the mean curve of Fig. 3, per episode", "§8.1"),
    ),
    Claim(
        "convergence",
        f"Policy convergence typically within {CONVERGENCE_EPISODES} episodes",
        f"<= {CONVERGENCE_EPISODES} episodes",
        ("episodes_to_0p8",),
        f"holds if every seed's trailing mean reaches {CONVERGENCE_LEVEL:g} by episode {CONVERGENCE_EPISODES}; "
        "partly if some do, or all do later; not tested if none did and every run was shorter than "
        f"{CONVERGENCE_EPISODES} episodes; else does not hold",
        _judge_convergence,
        Source(PAPER_TEXT, "Sec. III-A and the Fig. 3 caption", "§8.1"),
    ),
    Claim(
        "final_reward",
        f"Final per-run mean reward {FINAL_BAND[0]:g}-{FINAL_BAND[1]:g}",
        f"{FINAL_BAND[0]:g}-{FINAL_BAND[1]:g}",
        ("final_reward|final_rewards",),
        f"holds if every run's final trailing mean is {FINAL_HOLDS.text()}; partly if their mean is "
        f"{FINAL_PARTLY.text()}; else does not hold",
        _judge_final,
        Source(AUTHORS_DATA, "the final reward of each training run", "§8.1"),
    ),
    Claim(
        "tau_trg",
        f"Learned trigger time to contact {TAU_HOLDS.lo:g}-{TAU_HOLDS.hi:g} s",
        f"{TAU_HOLDS.lo:g}-{TAU_HOLDS.hi:g} s (mean {PUBLISHED['tau_trg_mean_s']:g})",
        ("tau_trg_mean",),
        band_rule("the mean tau at trigger over triggered sweep trials", TAU_HOLDS, TAU_PARTLY, " s")
        + " (the partly band is the tau window of the paper's Fig. 6 policy region; its trigger boundary is "
        "shown beside the sweep's tau, not judged again)",
        _judge_tau,
        Source(AUTHORS_DATA, "tau at the flip per trial; Fig. 6 for the partly band", "§8.2, §8.5"),
    ),
    Claim(
        "my",
        "Learned flip moment driven to the cap",
        f"{MY_HOLDS.lo:g}-{MY_HOLDS.hi:g} N mm (mean {PUBLISHED['my_mean_nmm']:g}; cap {MY_CAP_NMM:g})",
        ("my_mean",),
        band_rule("the mean My at trigger", MY_HOLDS, MY_PARTLY, " N mm"),
        _judge_my,
        Source(PAPER_TEXT, "Sec. III-A (the band: the authors' data)", "§8.2"),
    ),
    _band_claim(
        "rate_mean",
        "Four-leg landing rate over the (V, phi) grid: mean",
        f"about {RATE_MEAN:g}",
        "rate_mean",
        "the grid mean",
        RATE_MEAN_HOLDS,
        around(RATE_MEAN, RATE_TOL_PARTLY),
        Source(AUTHORS_DATA, "the per-cell rates behind Fig. 4a", "§8.3"),
    ),
    _band_claim(
        "rate_median",
        "Four-leg landing rate over the (V, phi) grid: median",
        f"about {RATE_MEDIAN:g}",
        "rate_median",
        "the grid median",
        RATE_MEDIAN_HOLDS,
        around(RATE_MEDIAN, RATE_TOL_PARTLY),
        Source(AUTHORS_DATA, "the per-cell rates behind Fig. 4a", "§8.3"),
    ),
    Claim(
        "velocity_dominant",
        "Flight velocity is the dominant factor in landing success",
        "“flight velocity was the dominant factor in landing success”",
        ("fast_minus_slow", "rate_v_spearman", "rate_phi_spearman"),
        "holds if, over the grid's cells, the four-leg rate's Spearman correlation with V is larger in magnitude "
        f"than with phi and the mean rate at V >= {DOMINANT_FAST_V_MPS:g} m/s exceeds the mean at "
        f"V <= {DOMINANT_SLOW_V_MPS:g} m/s by >= {DOMINANT_MIN_GAIN:g}; partly if one of the two; else does not hold",
        _judge_velocity_dominant,
        Source(PAPER_TEXT, "Sec. IV", "§8.3"),
    ),
    Claim(
        LOW_ANGLES,
        "Near-vertical flight needs speed; low flight angles are the most robust",
        "“low flight angles exhibited the greatest robustness”",
        ("low_minus_steep_at_low_v",),
        f"holds if, among the cells at V <= {ROBUST_V_MAX_MPS:g} m/s, the mean four-leg rate at "
        f"phi <= {ROBUST_LOW_PHI_MAX_DEG:g} deg exceeds the mean at phi >= {ROBUST_STEEP_PHI_MIN_DEG:g} deg; "
        "else does not hold",
        _judge_low_angles,
        Source(PAPER_TEXT, "Sec. III-A and Sec. IV", "§8.3"),
    ),
    _region_claim(
        "slow_steep",
        "Slow and steep approaches ({label}) mostly fail",
        "slow_steep_band",
        Source(PAPER_FIGURE, "Fig. 4a", "§8.3"),
    ),
    _region_claim(
        "slow_shallow",
        "At low speed, landings are best at middle angles ({label})",
        "slow_shallow_band",
        Source(AUTHORS_DATA, "a reading of the per-cell rates behind Fig. 4a", "§8.3, §8.8"),
        against=(LOW_ANGLES,),
    ),
    _region_claim(
        "fast", "Fast approaches ({label}) mostly land", "fast_band", Source(PAPER_FIGURE, "Fig. 4a", "§8.3")
    ),
    Claim(
        "phi30",
        f"phi = {WEAKEST_PHI_DEG:g} deg is the weakest column at every speed",
        f"weakest column: phi = {WEAKEST_PHI_DEG:g} deg",
        ("weakest_phi",),
        f"holds if the column with the lowest mean four-leg rate is phi = {WEAKEST_PHI_DEG:g} and, when known, "
        f"phi = {WEAKEST_PHI_DEG:g} is the lowest (or tied) cell at >= {100 * WEAKEST_SHARE_HOLDS:g}% of speeds; "
        f"partly if only one of the two (share >= {100 * WEAKEST_SHARE_PARTLY:g}%); else does not hold",
        _judge_weakest,
        Source(AUTHORS_DATA, "a reading of the per-cell rates behind Fig. 4a", "§8.3, §8.8, §12"),
        against=(LOW_ANGLES,),
    ),
    _band_claim(
        "two_leg_failures",
        "Failed landings are mostly two-leg contacts without enough swing",
        "most failures are two-leg contacts",
        "two_leg_share_of_failures",
        "the share of two-leg landings among the non-four-leg sweep trials",
        Band(TWO_LEG_SHARE_HOLDS, 1.0, lo_open=True),
        Band(TWO_LEG_SHARE_PARTLY, 1.0),
        Source(PAPER_TEXT, "Sec. III-A", "§8.3"),
    ),
    Claim(
        "fig6_trials",
        "The three real trials named in Fig. 6 land as the simulated map at their cells predicts",
        "(a) 2.25 m/s 70 deg two-leg; (b) 2.75 m/s 40 deg and (c) 2.50 m/s 40 deg four-leg",
        ("experiment_trials",),
        f"a trial agrees when its outcome is four-leg and the nearest simulated cell's four-leg rate is "
        f">= {EXPERIMENT_HIGH_RATE:g}, or it is not four-leg and the rate is < {EXPERIMENT_HIGH_RATE:g}; holds if "
        "all agree; partly if at least half agree or every four-leg trial's cell rate exceeds every other "
        "trial's; else does not hold (Fig. 4b's markers are not in the reference, so they are not judged)",
        _judge_fig6_trials,
        Source(PAPER_TEXT, "the Fig. 6 caption and Sec. III-B", "§8.4"),
    ),
    Claim(
        "pgpe_rollouts",
        f"Deep RL needed about {RATIO_PCT:g}% of the rollouts of per-condition PGPE",
        f"about {RATIO_PCT:g}%",
        (f"{CLAIM_METHOD}_rollout_ratio|{CLAIM_METHOD}_rollout_ratio_min|{BESIDE_METHOD}_rollout_ratio",),
        band_rule(
            f"100 x SAC's rollouts / {CLAIM_METHOD.upper()}'s over the {CLAIM_GRID} grid ({CLAIM_METHOD.upper()}'s: "
            "the measured mean rollouts to convergence per run, times the grid's runs; SAC's: the mean over seeds "
            f"of the episode at which its trailing-mean reward reached {CONVERGENCE_LEVEL:g}, its convergence as "
            f"the paper counts about {CONVERGENCE_EPISODES} episodes)",
            RATIO_HOLDS,
            RATIO_PARTLY,
            "%",
        )
        + f"; when no SAC seed converged, does not hold if even its run length gives > {RATIO_PARTLY.hi:g}%, "
        f"else not tested; {CLAIM_METHOD.upper()} not measured is not tested. {BESIDE_METHOD.upper()} (the method "
        "the authors' code ran) is shown beside, not judged, and so is the ratio for each of the 2 x 2 choices the "
        "paper leaves open (1 or 3 runs per cell; SAC's own count or the paper's 3000 episodes)",
        _judge_ratio,
        Source(PAPER_TEXT, "Sec. III-A", "§8.6"),
    ),
)
CLAIM_IDS = tuple(c.id for c in CLAIMS)


COLUMNS = ["claim", "paper", "source", "source_kind", "measured", "verdict", "rule", "id"]


def claims(measured: Mapping[str, Any]) -> pd.DataFrame:
    """Judge each of the paper's claims (:data:`CLAIMS`) against ``measured``.

    Returns :data:`COLUMNS` (``claim, paper, source, source_kind, measured, verdict, rule, id``)
    with verdict one of :data:`VERDICTS` and ``source_kind`` one of :data:`SOURCE_KINDS`. A claim
    whose keys are missing (or None/NaN) is "not tested". Keys of ``measured`` (all optional;
    :func:`invland_lib.report.summary.measure_from_data` fills them from a profile's tables):

    ==============================  ===========================================================
    key                             meaning
    ==============================  ===========================================================
    ``reward_at_3000``              mean over seeds of the trailing-mean reward at episode 3000
    ``episodes_to_0p8``             list, per seed: first episode whose trailing mean >= 0.8
                                    (None = never)
    ``run_lengths``                 list, per seed: episodes trained (tells "never" from "too short")
    ``final_rewards``               list, per seed: mean reward of the last window
    ``final_reward``                their mean (used when ``final_rewards`` is absent; may be a list)
    ``per_seed``                    list of dicts with ``episodes`` (fills ``run_lengths``)
    ``tau_trg_mean``                mean tau at trigger (over the triggered sweep trials), s
    ``tau_trg_per_seed``            list: mean tau at trigger in each run's last window (shown only)
    ``my_mean``                     mean My at trigger, N mm
    ``my_per_seed``                 list: mean My in each run's last window (shown only)
    ``actions_source``              where tau_trg_mean / my_mean come from, e.g. "landing sweep"
    ``rate_mean``, ``rate_median``  mean and median four-leg rate over the grid's cells
    ``slow_steep_mean``             mean four-leg rate of the cells in ``REGIONS["slow_steep"]``
    ``slow_shallow_mean``           mean four-leg rate of the cells in ``REGIONS["slow_shallow"]``
    ``fast_mean``                   mean four-leg rate of the cells in ``REGIONS["fast"]``
    ``weakest_phi``                 phi of the column with the lowest mean four-leg rate, deg
    ``phi30_weakest_share``         share of speeds at which the phi = 30 cell is the row's lowest
    ``two_leg_share_of_failures``   share of non-four-leg sweep trials that were two-leg landings
    ``rate_v_spearman``             Spearman correlation over the cells of the four-leg rate with V
    ``rate_phi_spearman``           the same with phi
    ``fast_minus_slow``             mean four-leg rate at V >= 3.0 minus the mean at V <= 2.0 m/s
    ``low_minus_steep_at_low_v``    at V <= 2.5 m/s: mean rate at phi <= 52.5 minus at phi >= 67.5 deg
    ``experiment_trials``           list of {trial_id, V_mps, phi_deg, outcome, sim_four_leg_rate}
    ``trigger_boundary_tau_median`` median over (D_ceil, theta_x) of the largest triggering tau, s
                                    (shown beside ``tau_trg``, not judged)
    ``pgpe_rollout_ratio``          SAC (to convergence) / PGPE rollouts over the claim's grid (``CLAIM_GRID``)
    ``pgpe_rollout_ratio_min``      its lower bound (SAC's run length) when no SAC seed converged
    ``pgpe_rollouts``               dict: ``per_condition_rollouts``, ``sac_rollouts``, ``level``,
                                    ``measured_runs``, ``capped_share`` (shown in the text only)
    ``ephe_rollout_ratio``,         the same for EPHE (``BESIDE_METHOD``), shown beside PGPE's,
    ``ephe_rollout_ratio_min``,     not judged
    ``ephe_rollouts``
    ``rollout_ratio_choices``       list of {method, runs_per_cell, sac_source, ratio}: the 2 x 2 of
                                    :func:`~invland_lib.experiments.efficiency.ratio_choices` (shown only)
    ==============================  ===========================================================
    """
    measured = dict(measured)
    if not _present(measured.get("run_lengths")) and isinstance(measured.get("per_seed"), list):
        lengths = [s.get("episodes") for s in measured["per_seed"] if isinstance(s, dict)]
        if lengths and all(isinstance(n, int) for n in lengths):
            measured["run_lengths"] = lengths
    rows = []
    for c in CLAIMS:
        present = all(any(_present(measured.get(alt)) for alt in k.split("|")) for k in c.keys)
        if c.judge is None or not present:
            text, verdict = "", "not tested"
        else:
            text, verdict = c.judge(measured)
        if verdict not in VERDICTS:
            raise RuntimeError(f"claim {c.id!r} gave verdict {verdict!r}, not one of {VERDICTS}")
        rows.append(
            {
                "claim": c.claim,
                "paper": c.paper,
                "source": c.source.text,
                "source_kind": c.source.kind,
                "measured": text,
                "verdict": verdict,
                "rule": c.rule,
                "id": c.id,
            }
        )
    return pd.DataFrame(rows, columns=COLUMNS)


#: The claims whose measured values come from one landing sweep alone (its rates and trials,
#: :func:`invland_lib.report.summary.sweep_measures`): :func:`seed_verdicts` judges them again for
#: every trained seed's sweep.
SWEEP_CLAIMS = (
    "tau_trg",
    "my",
    "rate_mean",
    "rate_median",
    "velocity_dominant",
    LOW_ANGLES,
    "slow_steep",
    "slow_shallow",
    "fast",
    "phi30",
    "two_leg_failures",
)
SEED_VERDICT_COLUMNS = ["id", "seed", "chosen", "value", "measured", "verdict"]
#: The rule that picks the one policy per preset that the claims table judges (the pipeline's).
CHOSEN_SEED_RULE = "the seed with the highest final training reward"


def seed_verdicts(runs: Iterable[tuple[int, bool, pd.DataFrame, pd.DataFrame | None]]) -> pd.DataFrame:
    """The :data:`SWEEP_CLAIMS` judged for each trained seed's own sweep.

    ``runs`` holds ``(seed, chosen, rates, trials)``: a seed's landing-rate and trial tables under
    one preset (``trials`` may be None: the per-cell rates then give the trigger and failure
    figures, :func:`invland_lib.report.summary.sweep_measures`), ``chosen`` marking the policy
    the claims table judges. Columns :data:`SEED_VERDICT_COLUMNS`, one row per claim and seed;
    ``value`` is the claim's first measured number (its first key), whose range over the seeds
    :func:`over_seeds` gives.
    """
    rows = []
    by_id = {c.id: c for c in CLAIMS}
    for seed, chosen, rates, trials in runs:
        measures = sweep_measures(rates, trials)
        table = claims(measures)
        for r in table[table["id"].isin(SWEEP_CLAIMS)].itertuples():
            key = by_id[r.id].keys[0].split("|")[0]  # the claim's first number: its range over seeds
            value = float(measures[key]) if is_finite_number(measures.get(key)) else math.nan
            rows.append(
                {
                    "id": r.id,
                    "seed": int(seed),
                    "chosen": bool(chosen),
                    "value": value,
                    "measured": r.measured,
                    "verdict": r.verdict,
                }
            )
    if not rows:
        raise ValueError("seed_verdicts needs at least one run")
    table = pd.DataFrame(rows, columns=SEED_VERDICT_COLUMNS)
    twice = sorted({int(x) for x in table.loc[table.duplicated(["id", "seed"]), "seed"]})
    if twice:
        raise ValueError(f"a seed is given twice: {twice}")
    return table


def seed_verdicts_of_cells(cells: pd.DataFrame, preset: str) -> pd.DataFrame | None:
    """:func:`seed_verdicts` of the seeds of ``preset`` in a table of every seed's cells
    (:func:`invland_lib.report.summary.seed_cells`); None when the table has no seed of it."""
    missing = [c for c in ("preset", "seed", "chosen") if c not in cells.columns]
    if missing:
        raise ValueError(f"seed cells table lacks column(s) {missing}; pass tables.seed_cells()")
    runs = cells[cells["preset"] == preset]
    if runs.empty:
        return None
    return seed_verdicts(
        (int(seed), bool(grp["chosen"].iloc[0]), grp.reset_index(drop=True), None)
        for seed, grp in runs.groupby("seed", sort=True)
    )


def over_seeds(verdicts: pd.DataFrame) -> dict[str, str]:
    """Per claim id of a :func:`seed_verdicts` table, the range of its value and how its verdicts
    fall over the seeds, e.g. "0.71-0.77 over 5 seeds: holds 1, partly 4"."""
    out = {}
    for claim_id, grp in verdicts.groupby("id", sort=False):
        counts = grp["verdict"].value_counts()
        parts = ", ".join(f"{v} {int(counts[v])}" for v in VERDICTS if v in counts)
        n = f"{len(grp)} seed{'' if len(grp) == 1 else 's'}"
        values = grp["value"].dropna().to_numpy(float) if "value" in grp.columns else np.array([])
        if values.size:
            lo, hi = f"{values.min():.3g}", f"{values.max():.3g}"
            out[str(claim_id)] = f"{lo if lo == hi else f'{lo} to {hi}'} over {n}: {parts}"
        else:
            out[str(claim_id)] = f"{parts} (of {n})"
    return out


def tensions(table: pd.DataFrame) -> list[dict[str, str]]:
    """Where a reading of the authors' data pulls against a claim of the paper's text: one entry
    per pair of a :func:`claims` table (``claim``, ``against``, and each one's source and verdict),
    whatever the verdicts. The phi = 30 and slow_shallow readings put the weakest or not the best
    cells at the lowest angles, which the text calls the most robust (docs/reference.md §8.8)."""
    rows = table.set_index("id")
    out = []
    for c in CLAIMS:
        for other in c.against:
            if c.id in rows.index and other in rows.index:
                out.append(
                    {
                        "claim": c.id,
                        "claim_source": str(rows.loc[c.id, "source"]),
                        "claim_verdict": str(rows.loc[c.id, "verdict"]),
                        "against": other,
                        "against_source": str(rows.loc[other, "source"]),
                        "against_verdict": str(rows.loc[other, "verdict"]),
                    }
                )
    return out


def with_over_seeds(table: pd.DataFrame, verdicts: pd.DataFrame | None) -> pd.DataFrame:
    """``table`` (of :func:`claims`) with the claims' spread over training seeds: ``over_seeds``
    (:func:`over_seeds` of ``verdicts`` for the :data:`SWEEP_CLAIMS`, "" for the other claims and
    without ``verdicts``), ``seeds_n`` (the seeds judged, 0 for those) and ``seeds_holds`` (how
    many of them hold)."""
    have = verdicts is not None and len(verdicts) > 0
    spread = over_seeds(verdicts) if have else {}
    by = verdicts.groupby("id")["verdict"] if have else None
    n = {str(k): len(g) for k, g in by} if by is not None else {}
    holds = {str(k): int((g == "holds").sum()) for k, g in by} if by is not None else {}
    ids = list(table["id"])
    return table.assign(
        over_seeds=[spread.get(i, "") for i in ids],
        seeds_n=[n.get(i, 0) for i in ids],
        seeds_holds=[holds.get(i, 0) for i in ids],
    )


def seed_headline(table: pd.DataFrame) -> dict[str, int]:
    """Of the claims a :func:`with_over_seeds` table judged over seeds: how many hold for every
    seed, for some and for none, the most seeds any was judged for (``n_seeds``) and how many of
    the :data:`SWEEP_CLAIMS` were not judged over seeds (``pending``, 0 when none was)."""
    if "seeds_n" not in table.columns:
        return {"claims": 0, "every": 0, "some": 0, "none": 0, "n_seeds": 0, "pending": 0}
    judged = table[table["seeds_n"] > 0]
    n, k = judged["seeds_n"].to_numpy(int), judged["seeds_holds"].to_numpy(int)
    return {
        "pending": len(SWEEP_CLAIMS) - len(judged) if len(judged) else 0,
        "claims": len(judged),
        "every": int(((k == n) & (n > 0)).sum()),
        "some": int(((k > 0) & (k < n)).sum()),
        "none": int((k == 0).sum()),
        "n_seeds": int(n.max()) if len(n) else 0,
    }


def _present(x: Any) -> bool:
    if x is None:
        return False
    if isinstance(x, (list, tuple, np.ndarray, pd.Series)):
        return len(x) > 0
    if isinstance(x, (int, float, np.floating, np.integer)):
        return math.isfinite(float(x))
    return True


def load_measured(path: str | os.PathLike[str]) -> dict[str, Any]:
    """A ``measured`` dict from a JSON file (an object of the keys documented in :func:`claims`)."""
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"measured_json not found: {p}")
    try:
        obj = json.loads(p.read_text())
    except json.JSONDecodeError as err:
        raise ValueError(f"measured_json {p} is not valid JSON: {err}") from None
    if not isinstance(obj, dict):
        raise ValueError(f"measured_json {p} must hold a JSON object, got {type(obj).__name__}")
    return obj
