"""What the modelled factors leave: two recounts of the ``authors_gazebo`` sweep's trials.

The fidelity table (:mod:`invland_lib.analysis.fidelity`) judges the four target trends of the
landing map under ``authors_gazebo`` and names the modelled factors that move them. Two facts of
the authors' analysis cannot be modelled, because the reference gives no value for them, but the
trials of a sweep can be recounted to show how far each would go:

* **lost rollouts** (docs/reference.md §9.2, read): a rollout that crashed or ran out of wall-clock
  time was restarted and still counted as a failure, in a fixed denominator of 20. How often that
  happened is not known. Here a share ``loss`` of the trials is failed at random, whatever the cell,
  and the trends are judged again (the mean over :data:`DRAWS` seeded draws).
* **prop strikes** (§9.2, read): the authors' classes count a trial with 3 or more pads as four-leg
  whatever else touched the ceiling. Where our robot still brings 3 pads up after its props strike
  the ceiling, the recount ``prop strikes as failures`` counts that trial as a failure.

Neither recount is applied to any preset or claim: they are what-ifs that bound how much of a miss
each could explain. Columns of :func:`whatif_table`: :data:`COLUMNS`.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from invland_lib.analysis.fidelity import PRESET, TARGETS, Target, join_and, run_summary, target_panels
from invland_lib.facts import REGIONS

#: The shares of trials lost at random, 0-30 % in steps of 2.5 %.
LOSSES: tuple[float, ...] = tuple(round(0.025 * i, 3) for i in range(13))
#: Draws per loss: the spread of a trend over draws is ``value_sd``.
DRAWS = 40
AS_COUNTED, STRIKES_FAIL = "as counted", "prop strikes as failures"
COUNTINGS = (AS_COUNTED, STRIKES_FAIL)
COLUMNS = ["counting", "loss", "trend", "value", "value_sd", "met", "draws", "strike_share", "slow_steep_strike_share"]
TRIAL_COLUMNS = ("v_mps", "phi_deg", "four_leg", "two_leg", "prop_contact")


def _check_trials(trials: pd.DataFrame) -> None:
    missing = [c for c in TRIAL_COLUMNS if c not in trials.columns]
    if missing:
        raise ValueError(f"trials table lacks column(s) {missing}; pass a sweep's landing_trials table")
    if trials.empty:
        raise ValueError("trials table has no trials")


def strike_landings(trials: pd.DataFrame) -> dict[str, float]:
    """How many four-leg trials (the sweep's landing class) came with a prop strike: their share
    of all four-leg trials, and of those in the slow and steep cells (``REGIONS['slow_steep']``)."""
    _check_trials(trials)
    four = trials["four_leg"].to_numpy(bool)
    strike = trials["prop_contact"].to_numpy(bool)
    slow_steep = REGIONS["slow_steep"].mask(trials["v_mps"], trials["phi_deg"])

    def share(mask: np.ndarray) -> float:
        return float((four & strike & mask).sum() / (four & mask).sum()) if (four & mask).any() else math.nan

    return {"share": share(np.ones_like(four)), "slow_steep_share": share(slow_steep)}


def whatif_table(trials: pd.DataFrame, losses=LOSSES, draws: int = DRAWS, seed: int = 0) -> pd.DataFrame:
    """Every :data:`TARGETS` trend for each counting of :data:`COUNTINGS` and each share of trials
    lost at random (module docstring).

    A lost trial is a failure of both landing classes. Each draw loses a fresh random set of trials
    (the same set for both countings); ``value`` is the trend's mean over ``draws`` draws,
    ``value_sd`` their standard deviation (0 at no loss, which needs no draw), and ``met`` whether
    ``value`` meets the target. ``strike_share`` and ``slow_steep_strike_share`` repeat
    :func:`strike_landings` of the trials on every row. Seeded: the same ``seed`` gives the same table.
    """
    _check_trials(trials)
    strikes = strike_landings(trials)
    losses = [float(x) for x in losses]
    bad = [x for x in losses if not 0.0 <= x < 1.0]
    if bad or not losses:
        raise ValueError(f"losses must be shares in [0, 1), got {bad or losses}")
    if isinstance(draws, bool) or not isinstance(draws, int) or draws < 1:
        raise ValueError(f"draws must be an integer >= 1, got {draws!r}")
    codes, cells = pd.MultiIndex.from_frame(trials[["v_mps", "phi_deg"]]).factorize()
    n = np.bincount(codes, minlength=len(cells))
    four = trials["four_leg"].to_numpy(bool)
    two = trials["two_leg"].to_numpy(bool)
    strike = trials["prop_contact"].to_numpy(bool)
    success = {AS_COUNTED: (four, two), STRIKES_FAIL: (four & ~strike, two)}
    grid = pd.DataFrame({"v_mps": cells.get_level_values(0), "phi_deg": cells.get_level_values(1), "n": n})

    def summary(kept: np.ndarray, counting: str) -> dict[str, float]:
        four_k, two_k = (s & kept for s in success[counting])
        rates = grid.assign(
            four_leg_rate=np.bincount(codes, four_k, len(cells)) / n,
            two_leg_rate=np.bincount(codes, two_k, len(cells)) / n,
        )
        return run_summary(rates)

    rows = []
    for i, loss in enumerate(losses):
        rng = np.random.default_rng([seed, i])
        k = 1 if loss == 0.0 else draws
        kept = [np.ones(len(trials), bool)] if loss == 0.0 else [rng.random(len(trials)) >= loss for _ in range(k)]
        for counting in COUNTINGS:
            summaries = [summary(m, counting) for m in kept]
            for target in TARGETS:
                x = np.array([s[target.trend] for s in summaries], float)
                value = float(x.mean())
                rows.append(
                    {
                        "counting": counting,
                        "loss": loss,
                        "trend": target.trend,
                        "value": value,
                        "value_sd": float(x.std()),
                        "met": target.met(value),
                        "draws": k,
                        "strike_share": strikes["share"],
                        "slow_steep_strike_share": strikes["slow_steep_share"],
                    }
                )
    return pd.DataFrame(rows, columns=COLUMNS)


def _check_table(table: pd.DataFrame) -> None:
    missing = [c for c in COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"what-if table lacks column(s) {missing}; pass whatif_table()")


def met_losses(table: pd.DataFrame, trend: str, counting: str = AS_COUNTED) -> list[float]:
    """The losses of ``table`` at which ``trend`` meets its target under ``counting``, ascending."""
    _check_table(table)
    rows = table[(table["trend"] == trend) & (table["counting"] == counting) & table["met"].astype(bool)]
    return sorted(float(x) for x in rows["loss"])


def _pct(x: float) -> str:
    return f"{100 * x:.1f} %"


def _spans(met: list[float], grid: list[float]) -> str:
    """Met losses as runs over the grid: "at 5.0-10.0 %", "from 2.5 % up to the 30.0 % tried",
    "at no loss up to 30.0 %"."""
    if not met:
        return f"at no loss up to {_pct(grid[-1])}"
    runs: list[list[float]] = []
    for x in met:
        if runs and grid.index(x) == grid.index(runs[-1][-1]) + 1:
            runs[-1].append(x)
        else:
            runs.append([x])
    words = []
    for run in runs:
        if run[-1] == grid[-1] and len(run) > 1:
            words.append(f"from {_pct(run[0])} up to the {_pct(grid[-1])} tried")
        elif len(run) == 1:
            words.append(f"at {_pct(run[0])}")
        else:
            words.append(f"at {100 * run[0]:.1f}-{_pct(run[-1])}")
    return " and ".join(words)


def _value(table: pd.DataFrame, counting: str, loss: float, trend: str) -> float:
    row = table[(table["counting"] == counting) & (table["loss"] == loss) & (table["trend"] == trend)]
    return float(row["value"].iloc[0]) if len(row) else math.nan


def _fmt(target: Target, x: float) -> str:
    return _pct(x) if target.trend == "all_or_nothing_share" else f"{x:.2f}"


def missed_targets(table: pd.DataFrame) -> list[Target]:
    """The :data:`TARGETS` trends that miss their target as counted (no trial lost)."""
    _check_table(table)
    if not (table["loss"] == 0.0).any():
        raise ValueError("what-if table lacks the loss 0 (the trends as counted)")
    return [t for t in TARGETS if not t.met(_value(table, AS_COUNTED, 0.0, t.trend))]


def all_met_losses(table: pd.DataFrame, counting: str, trends: list[str] | None = None) -> list[float]:
    """The losses at which every trend of ``trends`` (default: all :data:`TARGETS`) meets its target
    under ``counting``, ascending."""
    trends = [t.trend for t in TARGETS] if trends is None else trends
    sets = [set(met_losses(table, t, counting)) for t in trends]
    return sorted(set.intersection(*sets)) if sets else []


def describe_whatif(table: pd.DataFrame) -> str:
    """The two recounts of a :func:`whatif_table` in one generated paragraph (module docstring)."""
    missed = missed_targets(table)
    grid = sorted(float(x) for x in table["loss"].unique())
    parts = [
        f"Two facts of the authors' analysis (docs/reference.md §9.2) have no value the bundle could model, so "
        f"the {PRESET} trials are recounted instead; neither recount is applied to a preset or a claim."
    ]
    if not missed:
        parts.append("As counted, all four trends meet their targets, so the recounts have nothing to explain.")
        return " ".join(parts)
    reachable = [t for t in missed if met_losses(table, t.trend)]
    spans = [f"the {t.label} {_spans(met_losses(table, t.trend), grid)}" for t in reachable]
    text = (
        "Lost rollouts: the authors counted a rollout that crashed or ran out of wall-clock time as a failure, "
        "and the reference does not say how often that happened. If a share of our trials failed that way, at "
        "random and whatever the cell, "
    )
    text += f"{join_and(spans)} would be on target" if spans else "no trend that misses would come on target"
    never = [t.label for t in missed if t not in reachable]
    if never:
        text += f"; the {join_and(never)} would not, at any loss up to {_pct(grid[-1])}"
    if len(reachable) > 1:
        joint = all_met_losses(table, AS_COUNTED, [t.trend for t in reachable])
        text += f"; those {len(reachable)} together {_spans(joint, grid)}"
    parts.append(text + ".")
    share, slow_steep_share = (float(table[c].iloc[0]) for c in ("strike_share", "slow_steep_strike_share"))
    if math.isfinite(share):
        slow_steep = (
            f", and {_pct(slow_steep_share)} of those in the slow and steep cells"
            if math.isfinite(slow_steep_share)
            else ""
        )
        parts.append(
            f"Prop strikes: {_pct(share)} of our four-leg trials came with a prop strike{slow_steep}. "
            "The authors' classes count such a trial as four-leg, so where their map fails, their robot "
            "cannot have brought 3 pads up after a strike as often as ours does."
        )
    at0 = {t.trend: _value(table, STRIKES_FAIL, 0.0, t.trend) for t in TARGETS}
    if all(math.isfinite(x) for x in at0.values()):
        items = [
            f"the {t.label} {_fmt(t, at0[t.trend])} ({'on' if t.met(at0[t.trend]) else 'off'} target)" for t in TARGETS
        ]
        parts.append(f"Counted as failures, with no trial lost, they would give {join_and(items)}.")
        both = {c: all_met_losses(table, c) for c in COUNTINGS}
        if any(both.values()):
            parts.append(
                "All four trends would be on target "
                + join_and([f"{_spans(m, grid)} with {c}" for c, m in both.items() if m])
                + "."
            )
        else:
            stuck = [t.label for t in TARGETS if not met_losses(table, t.trend, STRIKES_FAIL)]
            parts.append(
                f"No loss up to {_pct(grid[-1])} puts all four trends on target under either counting"
                + (
                    f": with prop strikes as failures, the {join_and(stuck)} "
                    f"{'stays' if len(stuck) == 1 else 'stay'} off target at every loss."
                    if stuck
                    else ": each meets its target at some loss, but not all four at one."
                )
            )
    return " ".join(parts)


def whatif_figure(table: pd.DataFrame, title: str | None = None):
    """One panel per target trend: its value against the share of trials lost at random, for each
    counting (lines, with one standard deviation over draws shaded), over the target band."""
    _check_table(table)
    fig, pairs = target_panels(3.1)
    for ax, target in pairs:
        for i, counting in enumerate(COUNTINGS):
            rows = table[(table["counting"] == counting) & (table["trend"] == target.trend)].sort_values("loss")
            x, y, sd = 100 * rows["loss"].to_numpy(), rows["value"].to_numpy(), rows["value_sd"].to_numpy()
            ax.plot(x, y, "-o", ms=3, color=f"C{i}", label=counting)
            ax.fill_between(x, y - sd, y + sd, color=f"C{i}", alpha=0.2, lw=0)
        ax.set_ylim(-0.02, 1.02)
        ax.set_xlabel("trials lost at random (%)")
        ax.grid(True, alpha=0.3)
    pairs[0][0].set_ylabel("rate / share")
    pairs[0][0].legend(fontsize=7, loc="lower left")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
