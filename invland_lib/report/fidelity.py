"""Does the authors' simulator give the paper's landing map? The four target trends, judged.

Under the ``authors_gazebo`` preset (the authors' Gazebo settings, docs/reference.md §9-§11), with
a policy trained under it and at least the authors' trials per cell, the landing map should show
the published Fig. 4a trends (docs/reference.md §8.3, §10.3). :data:`TARGETS` holds the four
target bands; :func:`fidelity_table` judges a sweep's summary (:func:`run_summary`) against them
and, for each trend that misses its band, reads the ablation (:func:`invland_lib.experiments.ablation.
factor_effects`) for the factors that push it away: a factor whose removal from ``authors_gazebo``
moves the trend towards its target is one that, as the authors' simulator has it, moves the trend
away. Every sentence is generated from the two tables.

The approach comes first in that simulator:
:func:`invland_lib.experiments.approach.approach_offsets` measures how far vz and vx at the flip
fall from the commanded velocity under ``authors_gazebo``, and ``approach_by_phi`` sets them beside
the authors' per-cell data (docs/reference.md §10.1).

The preset holds only values read from the authors' code or data, plus the contact settings
matched to their engine (docs/reference.md §11); none of them is fitted to the trends. The one value
this bundle inferred from a result, the approach pitch (fitted to the authors' vx excess with a time
measured in this simulator, docs/reference.md §10.4), is in no preset: the primary run flies without
it, and the ablation reports it as a sensitivity (:func:`invland_lib.experiments.ablation.sensitivity_effects`).
:func:`landing_class_trends` gives the trends under each landing class, the paper's, the authors'
and the authors' with prop strikes as failures.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.envs.presets import sweep_preset
from invland_lib.eval.sweep import all_or_nothing_share, summarize_rates
from invland_lib.experiments.ablation import MOVES_SE, TARGET
from invland_lib.experiments.approach import APPROACH_TREND_TOL_MPS, approach_by_phi
from invland_lib.facts import AUTHORS_APPROACH_OFFSETS_MPS, PUBLISHED, REGIONS
from invland_lib.report.claims import RATE_MEAN, RATE_MEAN_HOLDS, RATE_MEDIAN, RATE_MEDIAN_HOLDS, Band
from invland_lib.report.sentences import join_and
from invland_lib.sim.params import WorldParams

PRESET = TARGET  # authors_gazebo, the ablation's target preset
#: The ablation's policy whose leave-one-out effects explain a miss: the one trained under the
#: preset, else the one trained under ``paper`` (the policy labels notebook 09_fidelity writes).
POLICY_ORDER = ("authors-trained", "paper-trained")
#: The trials per cell a sweep needs for the targets to apply: the authors' 20 (docs/reference.md §9.2).
MIN_TRIALS_PER_CELL = int(sweep_preset(PRESET)["trials"])
#: The pipeline profile whose training the targets ask for (the paper's SAC settings and episodes).
TARGET_PROFILE = "paper"
#: How many factors a "why" names at most (the largest first).
MAX_FACTORS_NAMED = 3

# The bundle's tolerance around a published value (not a published number itself).
#: All-or-nothing share: within this factor of the authors' 13 %, either side (docs/reference.md §10.3).
ALL_OR_NOTHING_FACTOR = 2.0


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

    def met(self, x: float) -> bool:
        """Whether a measured value meets the target (a NaN, not measured, does not)."""
        return bool(math.isfinite(x) and x in self.band)


_SLOW_STEEP_BAND = PUBLISHED["slow_steep_band"]
_ALL_OR_NOTHING = float(PUBLISHED["all_or_nothing_share"])
#: The four target trends, defined once (centres and bands from :data:`invland_lib.facts.PUBLISHED`;
#: the mean's and median's are the claims' "holds" bands, so one tolerance serves both tables):
TARGETS: tuple[Target, ...] = (
    # docs/reference.md §8.3: grid mean about 0.65 (authors' data for Fig. 4a).
    Target("mean_four_leg_rate", "grid mean", RATE_MEAN_HOLDS, f"published about {RATE_MEAN:g}"),
    # docs/reference.md §8.3: grid median about 0.75.
    Target("median_four_leg_rate", "grid median", RATE_MEDIAN_HOLDS, f"published about {RATE_MEDIAN:g}"),
    # docs/reference.md §8.3: slow and steep approaches mostly fail, 0-0.35.
    Target(
        "slow_steep_mean",
        f"slow and steep ({REGIONS['slow_steep'].label})",
        Band(float(_SLOW_STEEP_BAND[0]), float(_SLOW_STEEP_BAND[1])),
        f"published {_SLOW_STEEP_BAND[0]:g}-{_SLOW_STEEP_BAND[1]:g}",
    ),
    # docs/reference.md §10.3: about 13 % of the authors' cells are exactly 0 or 1.
    Target(
        "all_or_nothing_share",
        "share of cells at exactly 0 or 1",
        Band(round(_ALL_OR_NOTHING / ALL_OR_NOTHING_FACTOR, 6), round(_ALL_OR_NOTHING * ALL_OR_NOTHING_FACTOR, 6)),
        f"authors' data about {_ALL_OR_NOTHING:g}",
    ),
)

COLUMNS = [
    "trend",
    "label",
    "target",
    "measured",
    "met",
    "why",
    "n_cells",
    "trials_per_cell",
    "ablation_policy",
    "n_seeds",
    "seeds_met",
    "seeds_min",
    "seeds_max",
]
SUMMARY_KEYS = (*(t.trend for t in TARGETS), "n_cells", "trials_per_cell")
EFFECT_COLUMNS = ("factor", "trend", "left_out_delta", "left_out_se")


def run_summary(rates: pd.DataFrame) -> dict[str, float]:
    """The figures :func:`fidelity_table` judges, of a landing-rate table (one row per cell, the
    sweep's landing class in ``four_leg_rate``): :func:`~invland_lib.eval.sweep.summarize_rates`,
    the :func:`~invland_lib.eval.sweep.all_or_nothing_share`, the cells and trials per cell."""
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
        f"Not met ({side} the target). Leaving out {join_and(items)}{se_note}: as the authors' simulator has "
        f"{them}, {these} {cause} it."
    )


def fidelity_table(
    summary: Mapping[str, Any], effects: pd.DataFrame, seeds: pd.DataFrame | None = None
) -> pd.DataFrame:
    """One row per :data:`TARGETS` trend: :data:`COLUMNS`.

    ``summary`` is :func:`run_summary` of the ``authors_gazebo`` sweep of the policy trained under
    it; ``effects`` the ablation's :func:`~invland_lib.experiments.ablation.factor_effects` table (with
    an optional ``policy`` column: the rows of the first of :data:`POLICY_ORDER` present are read,
    named in ``ablation_policy``). ``met`` says whether ``measured`` lies in the target band;
    ``why`` is a generated sentence: "Met: ..." or, for a miss, the factors (up to
    :data:`MAX_FACTORS_NAMED`, largest first) whose leave-one-out change moves the trend towards
    its target by more than :data:`~invland_lib.experiments.ablation.MOVES_SE` standard errors (any
    change, without a standard error, for the median and the all-or-nothing share), or that no
    single factor explains it.

    ``seeds``, a :func:`seed_trends` table, adds each trend's spread over the policies trained
    under the preset (:func:`seed_spread`: ``n_seeds``, ``seeds_met``, ``seeds_min``,
    ``seeds_max``); without it ``n_seeds`` is 0 and the rest empty.
    """
    missing = [k for k in SUMMARY_KEYS if k not in summary]
    if missing:
        raise ValueError(f"summary lacks key(s) {missing}; pass run_summary() of the {PRESET} landing rates")
    missing = [c for c in EFFECT_COLUMNS if c not in effects.columns]
    if missing:
        raise ValueError(f"effects table lacks column(s) {missing}; pass the ablation's factor_effects table")
    rows_of_policy, policy = _effects_of_policy(effects)
    no_spread = {"n_seeds": 0, "seeds_met": 0, "seeds_min": math.nan, "seeds_max": math.nan}
    spread = seed_spread(seeds).set_index("trend") if seeds is not None else None
    rows = []
    for target in TARGETS:
        x = float(summary[target.trend])
        met = target.met(x)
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
                **(no_spread if spread is None else spread.loc[target.trend].to_dict()),
            }
        )
    table = pd.DataFrame(rows, columns=COLUMNS)
    return table.astype({"n_seeds": int, "seeds_met": int})


# ------------------------------------------------------------------------------ landing classes
#: The landing classes a sweep's trials can be counted under (docs/reference.md §9.2): the paper's
#: (3-4 pads, no body contact), the authors' (3 or more pads, whatever else touched) and, as one more
#: class beside them, the authors' with a prop strike counted as a failure (name -> label).
LANDING_CLASSES: dict[str, str] = {
    "paper": "the paper's: 3-4 pads, no body contact",
    "authors": "the authors': 3 or more pads, whatever else touched",
    "authors_no_strike": "the authors', with a prop strike counted as a failure",
}
CLASS_COLUMNS = ["landing_class", "label", *(t.trend for t in TARGETS), "targets_met", "prop_strike_share"]


def class_outcomes(trials: pd.DataFrame, landing_class: str) -> tuple[np.ndarray, np.ndarray]:
    """The four-leg and two-leg landings of each trial under one of :data:`LANDING_CLASSES`."""
    if landing_class not in LANDING_CLASSES:
        raise ValueError(f"landing_class must be one of {list(LANDING_CLASSES)}, got {landing_class!r}")
    base = "paper" if landing_class == "paper" else "authors"
    need = [f"four_leg_{base}", f"two_leg_{base}", "prop_contact"]
    missing = [c for c in need if c not in trials.columns]
    if missing:
        raise ValueError(f"trials table lacks column(s) {missing}; pass a sweep's landing_trials table")
    four, two = (trials[f"{k}_{base}"].to_numpy(bool) for k in ("four_leg", "two_leg"))
    if landing_class == "authors_no_strike":
        clean = ~trials["prop_contact"].to_numpy(bool)
        four, two = four & clean, two & clean
    return four, two


def landing_class_trends(trials: pd.DataFrame) -> pd.DataFrame:
    """The :data:`TARGETS` trends of one sweep's trials under each of :data:`LANDING_CLASSES`, with
    how many targets each class meets and the share of its four-leg landings that came with a prop
    strike (0 for the prop-strike class by construction). Columns: :data:`CLASS_COLUMNS`."""
    if trials.empty:
        raise ValueError("trials table has no trials")
    keys = ["v_mps", "phi_deg"]
    rows = []
    for name, label in LANDING_CLASSES.items():
        four, two = class_outcomes(trials, name)
        per = trials[keys].assign(four_leg_rate=four.astype(float), two_leg_rate=two.astype(float), n=1)
        rates = per.groupby(keys, sort=True).agg(
            n=("n", "size"), four_leg_rate=("four_leg_rate", "mean"), two_leg_rate=("two_leg_rate", "mean")
        )
        summary = run_summary(rates.reset_index())
        strike = trials["prop_contact"].to_numpy(bool)
        rows.append(
            {
                "landing_class": name,
                "label": label,
                **{t.trend: float(summary[t.trend]) for t in TARGETS},
                "targets_met": sum(t.met(float(summary[t.trend])) for t in TARGETS),
                "prop_strike_share": float((four & strike).sum() / four.sum()) if four.any() else math.nan,
            }
        )
    return pd.DataFrame(rows, columns=CLASS_COLUMNS)


# ------------------------------------------------------------------------------ the approach


def approach_values(offsets: pd.DataFrame) -> dict[str, Any]:
    """What the ``approach`` sentence says (:func:`invland_lib.report.sentences.sentence`), from an
    :func:`approach_offsets` table: the mean offsets beside the authors' (docs/reference.md §10.1),
    per phi where their data have one, and the growth of the sag from the steepest to the shallowest
    such phi, ours and theirs, with ``reproduced`` (within :data:`APPROACH_TREND_TOL_MPS`; None with
    fewer than two such angles)."""
    by = approach_by_phi(offsets)
    ref = AUTHORS_APPROACH_OFFSETS_MPS
    at = by.set_index("phi_deg")
    known = [p for p in sorted(ref["vz_by_phi"]) if p in at.index]
    values: dict[str, Any] = {
        "preset": PRESET,
        "vz_mean": float(offsets["vz_offset_mps"].mean()),
        "vx_mean": float(offsets["vx_offset_mps"].mean()),
        "authors_vz_mean": float(ref["vz_mean"]),
        "authors_vx_mean": float(ref["vx_mean"]),
        "by_phi": [
            {"phi_deg": p, "vz": float(at.loc[p, "vz_offset_mps"]), "authors_vz": float(ref["vz_by_phi"][p])}
            for p in known
        ],
        "reproduced": None,
    }
    if len(known) >= 2:
        lo, hi = known[0], known[-1]
        ours = float(at.loc[hi, "vz_offset_mps"] - at.loc[lo, "vz_offset_mps"])  # sag growth, 90 -> 30
        theirs = float(ref["vz_by_phi"][hi] - ref["vz_by_phi"][lo])
        values.update(
            steep_phi_deg=hi,
            shallow_phi_deg=lo,
            sag_growth=ours,
            authors_sag_growth=theirs,
            reproduced=abs(ours - theirs) <= APPROACH_TREND_TOL_MPS,
        )
    return values


def approach_figure(offsets: pd.DataFrame, title: str | None = None):
    """The velocity at the flip against phi, off the commanded V sin(phi) (vz, left) and V cos(phi)
    (vx, right): ours per V (lines) and their mean (black), with the authors' per-angle values and
    means (red; docs/reference.md §10.1)."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10.4, 4.2), layout="constrained")
    cmap = plt.get_cmap("viridis")
    v_all = sorted(offsets["v_mps"].unique())
    by = approach_by_phi(offsets)
    ref = AUTHORS_APPROACH_OFFSETS_MPS
    panels = (("vz", "V sin φ"), ("vx", "V cos φ"))
    for ax, (axis, commanded) in zip(axes, panels):
        column = f"{axis}_offset_mps"
        for i, v in enumerate(v_all):
            grp = offsets[offsets["v_mps"] == v].groupby("phi_deg")[column].mean()
            colour = cmap(0.9 * i / max(1, len(v_all) - 1))
            ax.plot(grp.index, grp.to_numpy(), "-", color=colour, lw=1.2, label=f"V {v:g} m/s")
        ax.plot(by["phi_deg"], by[column], "k-o", lw=2, ms=4, label=f"{PRESET}, mean over V")
        phis = sorted(ref[f"{axis}_by_phi"])
        values = [ref[f"{axis}_by_phi"][p] for p in phis]
        ax.plot(phis, values, "r--s", lw=1.5, label="authors' data (reference §10.1)")
        mean = ref[f"{axis}_mean"]
        ax.axhline(mean, color="r", ls=":", lw=1, label=f"authors' mean {mean:+.2f} m/s")
        ax.axhline(0.0, color="0.5", lw=0.8)
        ax.set_xlabel("flight angle φ (deg)")
        ax.set_ylabel(f"{axis} at the flip − {commanded} (m/s)")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


# --------------------------------------------------------------- the trends over training seeds
#: One row per trained run of :func:`seed_trends`: its preset, training seed, whether it is the
#: policy the pipeline evaluates (the highest final reward), and the figures of :func:`run_summary`.
SEED_COLUMNS = ["preset", "seed", "chosen", *SUMMARY_KEYS, "weakest_phi_deg", "mean_tau_trg_s", "tau_spread_ms"]
#: The decision period (10 ms) and the spread of tau at the trigger that a decision clock at a
#: uniformly random phase gives by itself: the standard deviation of a uniform draw over one period
#: (docs/reference.md §10.3).
DECISION_PERIOD_MS = 1e3 * WorldParams().decision_dt_s
PHASE_ONLY_SPREAD_MS = DECISION_PERIOD_MS / math.sqrt(12.0)
#: The columns :func:`seed_spread` adds per target trend (and :func:`fidelity_table` with seeds).
SPREAD_COLUMNS = ["n_seeds", "seeds_met", "seeds_min", "seeds_max"]


def seed_trends(runs: Iterable[tuple[str, int, bool, pd.DataFrame]]) -> pd.DataFrame:
    """The target trends of every trained run, each swept under the preset it was trained in.

    ``runs`` holds ``(preset, seed, chosen, rates)``, ``rates`` a landing-rate table of that run's
    policy (:func:`run_summary`'s columns, plus ``mean_tau_trg_s`` and ``std_tau_trg_landed_s``).
    ``tau_spread_ms`` is the median over cells of ``std_tau_trg_landed_s``, in ms: how far the
    trigger moves between the trials of one cell that landed (docs/reference.md §10.3: about
    3.5 ms in the authors' data, :data:`PHASE_ONLY_SPREAD_MS` from the clock's phase alone).
    How far the trends move
    between training seeds says how much of a miss is the one policy the pipeline chose (the
    phi = 30 column depends on its trigger timing, docs/reference.md §12) and how much is the
    simulator. Columns: :data:`SEED_COLUMNS`, in the order given.
    """
    rows = []
    for preset, seed, chosen, rates in runs:
        lacking = [c for c in ("mean_tau_trg_s", "std_tau_trg_landed_s") if c not in rates.columns]
        if lacking:
            raise ValueError(f"landing-rate table of {preset} seed {seed} lacks column(s) {lacking}")
        summary = run_summary(rates)
        rows.append(
            {
                "preset": str(preset),
                "seed": int(seed),
                "chosen": bool(chosen),
                **{k: summary[k] for k in SUMMARY_KEYS},
                "weakest_phi_deg": float(summary["weakest_phi_deg"]),
                "mean_tau_trg_s": float(rates["mean_tau_trg_s"].mean()),
                "tau_spread_ms": 1e3 * float(rates["std_tau_trg_landed_s"].median()),
            }
        )
    if not rows:
        raise ValueError("seed_trends needs at least one run")
    table = pd.DataFrame(rows, columns=SEED_COLUMNS)
    twice = table[table.duplicated(["preset", "seed"], keep=False)]
    if len(twice):
        raise ValueError(f"runs given twice: {sorted(set(zip(twice.preset, twice.seed)))}")
    for preset, grp in table.groupby("preset", sort=False):
        if int(grp["chosen"].sum()) != 1:
            raise ValueError(f"preset {preset!r} needs exactly one chosen run, has {int(grp['chosen'].sum())}")
    return table


def seed_spread(seeds: pd.DataFrame, preset: str = PRESET) -> pd.DataFrame:
    """Per :data:`TARGETS` trend, over the runs of ``preset`` in a :func:`seed_trends` table: how many
    runs, how many of them meet the target, and the least and largest value. Columns: ``trend`` and
    :data:`SPREAD_COLUMNS`."""
    missing = [c for c in ("preset", *(t.trend for t in TARGETS)) if c not in seeds.columns]
    if missing:
        raise ValueError(f"seed table lacks column(s) {missing}; pass seed_trends()")
    runs = seeds[seeds["preset"] == preset]
    if runs.empty:
        raise ValueError(f"seed table has no run of preset {preset!r}; it has {sorted(set(seeds['preset']))}")
    rows = []
    for target in TARGETS:
        x = runs[target.trend].to_numpy(float)
        rows.append(
            {
                "trend": target.trend,
                "n_seeds": len(x),
                "seeds_met": sum(target.met(v) for v in x),
                "seeds_min": float(np.nanmin(x)),
                "seeds_max": float(np.nanmax(x)),
            }
        )
    return pd.DataFrame(rows, columns=["trend", *SPREAD_COLUMNS])


def seeds_values(seeds: pd.DataFrame) -> dict[str, Any]:
    """What the ``seeds`` sentence says, from a :func:`seed_trends` table: per preset, its runs, the
    chosen seed, each target's range over seeds and how many seeds meet it (:func:`seed_spread`),
    how many targets some seed meets and how many seeds meet all, and the spread of the trigger's
    tau within a cell beside the authors' and a random-phase clock's (NaN when no run has one)."""
    presets = []
    for preset in seeds["preset"].drop_duplicates():
        spread = seed_spread(seeds, preset).set_index("trend")
        runs = seeds[seeds["preset"] == preset]
        spread_ms = runs["tau_spread_ms"].to_numpy(float) if "tau_spread_ms" in runs.columns else np.array([])
        finite = spread_ms[np.isfinite(spread_ms)]
        presets.append(
            {
                "preset": str(preset),
                "n": len(runs),
                "chosen": int(runs.loc[runs["chosen"], "seed"].iloc[0]),
                "trends": [
                    {"label": t.label, **{k: spread.loc[t.trend, k] for k in ("seeds_min", "seeds_max", "seeds_met")}}
                    for t in TARGETS
                ],
                "met_by_one": sum(int(spread.loc[t.trend, "seeds_met"]) > 0 for t in TARGETS),
                "meet_all": sum(all(t.met(r[t.trend]) for t in TARGETS) for _, r in runs.iterrows()),
                "tau_spread_min_ms": float(finite.min()) if finite.size else math.nan,
                "tau_spread_max_ms": float(finite.max()) if finite.size else math.nan,
            }
        )
    return {
        "presets": presets,
        "n_targets": len(TARGETS),
        "authors_tau_spread_ms": float(PUBLISHED["tau_spread_ms"]),
        "decision_period_ms": DECISION_PERIOD_MS,
        "phase_only_spread_ms": PHASE_ONLY_SPREAD_MS,
    }


def target_panels(panel_width_in: float = 3.0):
    """A figure with one panel per :data:`TARGETS` trend, each with its target band shaded (clipped
    to [0, 1]); returns the figure and its ``(axes, target)`` pairs."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(TARGETS), figsize=(panel_width_in * len(TARGETS), 3.4), layout="constrained")
    pairs = list(zip(np.atleast_1d(axes), TARGETS))
    for ax, target in pairs:
        lo = max(0.0, target.band.lo) if math.isfinite(target.band.lo) else 0.0
        hi = min(1.0, target.band.hi) if math.isfinite(target.band.hi) else 1.0
        ax.axhspan(lo, hi, color="tab:green", alpha=0.15, label="target band")
        ax.set_title(f"{target.label}\n{target.text}", fontsize=8)
    return fig, pairs


def seed_trends_figure(seeds: pd.DataFrame, title: str | None = None):
    """One panel per target trend: each trained run's value (dots, the evaluated one ringed) per
    preset, over the target band (shaded)."""
    presets = list(seeds["preset"].drop_duplicates())
    fig, pairs = target_panels()
    for ax, target in pairs:
        for i, preset in enumerate(presets):
            runs = seeds[seeds["preset"] == preset]
            jitter = np.linspace(-0.12, 0.12, len(runs)) if len(runs) > 1 else np.zeros(1)
            ax.plot(i + jitter, runs[target.trend], "o", color=f"C{i}", ms=6, alpha=0.8)
            pick = runs["chosen"].to_numpy(bool)
            ax.plot(i + jitter[pick], runs[target.trend][pick], "o", mfc="none", mec="k", ms=11, mew=1.5)
        ax.set_xticks(range(len(presets)), presets, fontsize=8)
        ax.set_xlim(-0.6, len(presets) - 0.4)
        ax.set_ylim(-0.04, 1.04)  # room for the markers at exactly 0 and 1
        ax.grid(True, axis="y", alpha=0.3)
    pairs[0][0].set_ylabel("rate / share")
    pairs[0][0].legend(fontsize=7, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
