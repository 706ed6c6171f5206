"""Does the authors' simulator give the paper's landing map? The four target trends, judged.

Under the ``authors_gazebo`` preset (the authors' Gazebo settings, docs/reference.md §9-§11), with
a policy trained under it and at least the authors' trials per cell, the landing map should show
the published Fig. 4a trends (docs/reference.md §8.3, §10.3). :data:`TARGETS` holds the four
target bands; :func:`fidelity_table` judges a sweep's summary (:func:`run_summary`) against them
and, for each trend that misses its band, reads the ablation (:func:`invland_lib.analysis.ablation.
factor_effects`) for the factors that push it away: a factor whose removal from ``authors_gazebo``
moves the trend towards its target is one that, as the authors' simulator has it, moves the trend
away. Every sentence is generated from the two tables.

No parameter is tuned here: the settings are the authors' values as the presets hold them.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.analysis.ablation import MOVES_SE, TARGET
from invland_lib.analysis.claims import RATE_MEAN, RATE_MEDIAN, RATE_TOL_HOLDS, Band, around
from invland_lib.analysis.evaluation import all_or_nothing_share, summarize_rates
from invland_lib.envs.presets import sweep_preset
from invland_lib.facts import PUBLISHED, REGIONS

PRESET = TARGET  # authors_gazebo, the ablation's target preset
#: The ablation's policy whose leave-one-out effects explain a miss: the one trained under the
#: preset, else the one trained under ``paper`` (the policy labels notebook 09_fidelity writes).
POLICY_ORDER = ("authors-trained", "paper-trained")
#: The trials per cell a sweep needs for the targets to apply: the authors' 20 (docs/reference.md §9.2).
MIN_TRIALS_PER_CELL = int(sweep_preset(PRESET)["trials"])
#: How many factors a "why" names at most (the largest first).
MAX_FACTORS_NAMED = 3

# The bundle's tolerances around the published values (not published numbers themselves).
#: Grid median: wider than the mean's (the claims' "holds" band, RATE_TOL_HOLDS), since a median of
#: cell rates moves in whole-trial steps (1/20 at the authors' trials per cell, docs/reference.md §9.2).
MEDIAN_TOL = 0.10
#: All-or-nothing share: fewer than this, about twice the authors' 13 % (docs/reference.md §10.3).
ALL_OR_NOTHING_MAX = 0.25


@dataclass(frozen=True)
class Target:
    """One published trend as a band of measured values, with where its number comes from."""

    trend: str  # the key in run_summary() and the "trend" of the ablation's effects table
    label: str
    band: Band
    published: str  # the published value, as the target column shows it

    @property
    def text(self) -> str:
        return f"{self.band.text()} ({self.published})"


_SLOW_STEEP_BAND = PUBLISHED["slow_steep_band"]
#: The four target trends, defined once (centres and bands from :data:`invland_lib.facts.PUBLISHED`):
TARGETS: tuple[Target, ...] = (
    # docs/reference.md §8.3: grid mean about 0.65 (authors' data for Fig. 4a), +- the claims' tolerance.
    Target("mean_four_leg_rate", "grid mean", around(RATE_MEAN, RATE_TOL_HOLDS), f"published about {RATE_MEAN:g}"),
    # docs/reference.md §8.3: grid median about 0.75.
    Target("median_four_leg_rate", "grid median", around(RATE_MEDIAN, MEDIAN_TOL), f"published about {RATE_MEDIAN:g}"),
    # docs/reference.md §8.3: slow and steep approaches mostly fail, 0-0.35 (only the top counts).
    Target(
        "slow_steep_mean",
        f"slow and steep ({REGIONS['slow_steep'].label})",
        Band(hi=float(_SLOW_STEEP_BAND[1])),
        f"published {_SLOW_STEEP_BAND[0]:g}-{_SLOW_STEEP_BAND[1]:g}",
    ),
    # docs/reference.md §10.3: about 13 % of the authors' cells are exactly 0 or 1.
    Target(
        "all_or_nothing_share",
        "share of cells at exactly 0 or 1",
        Band(hi=ALL_OR_NOTHING_MAX, hi_open=True),
        f"authors' data about {PUBLISHED['all_or_nothing_share']:g}",
    ),
)

COLUMNS = ["trend", "label", "target", "measured", "met", "why", "n_cells", "trials_per_cell", "ablation_policy"]
SUMMARY_KEYS = (*(t.trend for t in TARGETS), "n_cells", "trials_per_cell")
EFFECT_COLUMNS = ("factor", "trend", "left_out_delta", "left_out_se")


def run_summary(rates: pd.DataFrame) -> dict[str, float]:
    """The figures :func:`fidelity_table` judges, of a landing-rate table (one row per cell, the
    sweep's landing class in ``four_leg_rate``): :func:`~invland_lib.analysis.evaluation.summarize_rates`,
    the :func:`~invland_lib.analysis.evaluation.all_or_nothing_share`, the cells and trials per cell."""
    missing = [c for c in ("v_mps", "phi_deg", "n", "four_leg_rate", "two_leg_rate") if c not in rates.columns]
    if missing:
        raise ValueError(f"landing-rate table lacks column(s) {missing}")
    return {
        **summarize_rates(rates),
        "all_or_nothing_share": all_or_nothing_share(rates),
        "n_cells": int(len(rates)),
        "trials_per_cell": int(rates["n"].min()),
    }


def _effects_of_policy(effects: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """The effects rows of the first policy of :data:`POLICY_ORDER` present (all rows if the table
    has no ``policy`` column, or no rows), and that policy's label ("" then)."""
    if "policy" not in effects.columns or effects.empty:
        return effects, ""
    for policy in POLICY_ORDER:
        rows = effects[effects["policy"] == policy]
        if len(rows):
            return rows, policy
    raise ValueError(f"effects table has none of the policies {list(POLICY_ORDER)} in its 'policy' column")


def _direction(x: float, band: Band) -> int:
    """+1 when ``x`` lies above ``band``, -1 below (``x`` is outside it)."""
    return 1 if x >= band.hi else -1


def _has_se(se: float) -> bool:
    return bool(np.isfinite(se))


def _beyond_noise(delta: float, se: float) -> bool:
    """A change that counts: beyond MOVES_SE standard errors, or any change where there is no SE."""
    return abs(delta) > MOVES_SE * se if _has_se(se) else delta != 0.0


def _amount(delta: float, se: float) -> str:
    return f"{abs(delta):.2f} ± {se:.2f}" if _has_se(se) else f"{abs(delta):.2f}"


def _why(target: Target, x: float, rows: pd.DataFrame) -> str:
    """The generated reason for one trend (module docstring); ``rows``: its effects rows."""
    if not math.isfinite(x):
        return f"Not measured: the grid has no cell for the {target.label}."
    if x in target.band:
        return f"Met: {x:.2f} is {target.band.text()}."
    up = _direction(x, target.band)
    side = "above" if up > 0 else "below"
    verb = "lowers" if up > 0 else "raises"
    if rows.empty:
        return f"Not met ({side} the target); the ablation did not measure this trend."
    # Leaving a factor out moves the trend towards the target when its change has the opposite sign.
    toward = rows[(-up * rows["left_out_delta"]) > 0].reset_index(drop=True)
    toward = toward.sort_values("left_out_delta", key=lambda d: -d.abs(), kind="stable")  # largest first
    beyond = [_beyond_noise(d, s) for d, s in zip(toward["left_out_delta"], toward["left_out_se"])]
    movers = toward[np.array(beyond, dtype=bool)]
    no_se = not any(_has_se(s) for s in rows["left_out_se"])
    se_note = " (no standard error: not a mean of cells)" if no_se else " (± one standard error)"
    if movers.empty:
        if toward.empty:
            return f"Not met ({side} the target), and no single factor explains it: leaving out none of them {verb} it."
        top = toward.iloc[0]
        return (
            f"Not met ({side} the target), and no single factor explains it: leaving out any one {verb} it by at "
            f"most {_amount(top.left_out_delta, top.left_out_se)} (“{top.factor}”), within {MOVES_SE:g} "
            "standard errors."
        )
    named = list(movers.head(MAX_FACTORS_NAMED).itertuples())
    # "Leaving out “a” lowers it by x, “b” by y and “c” by z"
    items = [f"“{r.factor}” by {_amount(r.left_out_delta, r.left_out_se)}" for r in named]
    items[0] = items[0].replace(" by ", f" {verb} it by ", 1)
    them, these = ("it", "this factor") if len(named) == 1 else ("them", "these factors")
    cause = ("raise" if up > 0 else "lower") + ("s" if len(named) == 1 else "")
    return (
        f"Not met ({side} the target). Leaving out {_and(items)}{se_note}: as the authors' simulator has "
        f"{them}, {these} {cause} it."
    )


def _and(items: list[str]) -> str:
    """ "a", "a and b", "a, b and c"."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def fidelity_table(summary: Mapping[str, Any], effects: pd.DataFrame) -> pd.DataFrame:
    """One row per :data:`TARGETS` trend: :data:`COLUMNS`.

    ``summary`` is :func:`run_summary` of the ``authors_gazebo`` sweep of the policy trained under
    it; ``effects`` the ablation's :func:`~invland_lib.analysis.ablation.factor_effects` table (with
    an optional ``policy`` column: the rows of the first of :data:`POLICY_ORDER` present are read,
    named in ``ablation_policy``). ``met`` says whether ``measured`` lies in the target band;
    ``why`` is a generated sentence: "Met: ..." or, for a miss, the factors (up to
    :data:`MAX_FACTORS_NAMED`, largest first) whose leave-one-out change moves the trend towards
    its target by more than :data:`~invland_lib.analysis.ablation.MOVES_SE` standard errors (any
    change, without a standard error, for the median and the all-or-nothing share), or that no
    single factor explains it.
    """
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    if missing:
        raise ValueError(f"summary lacks key(s) {missing}; pass run_summary() of the {PRESET} landing rates")
    missing = [c for c in EFFECT_COLUMNS if c not in effects.columns]
    if missing:
        raise ValueError(f"effects table lacks column(s) {missing}; pass the ablation's factor_effects table")
    rows_of_policy, policy = _effects_of_policy(effects)
    rows = []
    for target in TARGETS:
        x = float(summary[target.trend])
        met = bool(math.isfinite(x) and x in target.band)
        rows.append(
            {
                "trend": target.trend,
                "label": target.label,
                "target": target.text,
                "measured": x,
                "met": met,
                "why": _why(target, x, rows_of_policy[rows_of_policy["trend"] == target.trend]),
                "n_cells": int(summary["n_cells"]),
                "trials_per_cell": int(summary["trials_per_cell"]),
                "ablation_policy": policy,
            }
        )
    return pd.DataFrame(rows, columns=COLUMNS)
