"""Tables of measured results, the paper's claims judged against them, and ``reports/index.html``.

* :func:`reward_convergence_table` — per seed: episodes to a trailing mean of 0.8, the trailing
  mean at the paper's Fig. 3 episodes, the final mean; plus a ``mean`` row and a ``paper`` row.
* :func:`measure_from_data` — the ``measured`` dict for :func:`claims`, from the tables that the
  notebooks write into ``data/`` for one profile.
* :func:`claims` — one row per claim of the paper (docs/reference.md §8, with the
  paper's number, ours, a verdict and the rule that gave it.
* :func:`write_index` — the self-contained HTML landing page of a reproduction.
"""

from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.analysis.plots import choose_window, trailing_mean_rewards, trigger_fields
from invland_lib.facts import CONVERGENCE_LEVEL, PAPER_FIG3, REGIONS
from invland_lib.learn.training import episodes_to_reach
from invland_lib.provenance import write_text_atomic

VERDICTS = ("holds", "partly", "does not hold", "not tested")
CHECKPOINT_EPISODES = tuple(sorted(PAPER_FIG3))


# ------------------------------------------------------------------------------ tables
def reward_convergence_table(
    logs: pd.DataFrame,
    window: int = 500,
    level: float = CONVERGENCE_LEVEL,
    episodes: Sequence[int] = CHECKPOINT_EPISODES,
) -> pd.DataFrame:
    """One row per seed, then ``mean`` (of the seeds) and ``paper`` (docs/reference.md §8.1 Fig. 3).

    Columns: ``run`` ("0", "1", ..., "mean", "paper"), ``seed`` (nullable int), ``n_episodes``,
    ``window`` (the trailing-mean window, :func:`invland_lib.analysis.plots.choose_window`),
    ``episodes_to_0p8`` (first episode whose trailing mean reaches ``level``; NA if never; the
    ``mean`` row holds the mean over seeds that reached it), ``reward_at_<e>`` (trailing mean
    ending at episode e; NaN when the run is shorter than e or than one window),
    ``final_reward`` (mean of the last window), ``final_tau_trg_s`` and ``final_my_nmm``
    (mean over the triggered episodes of the last window).
    """
    win = choose_window(logs, window)
    wide = trailing_mean_rewards(logs, win)
    rows = []
    for seed, grp in logs.sort_values(["seed", "episode"]).groupby("seed", sort=True):
        rewards = grp["reward"].to_numpy(dtype=float)
        last = grp.tail(win)
        trig = last[last["triggered"].astype(bool)] if "triggered" in last else last
        reach = episodes_to_reach(rewards, level=level, window=win)
        row: dict[str, Any] = {
            "run": str(seed),
            "seed": int(seed),
            "n_episodes": int(len(grp)),
            "window": win,
            "episodes_to_0p8": reach,
        }
        col = wide[seed]
        for e in episodes:
            row[f"reward_at_{e}"] = float(col.get(e, np.nan)) if e in col.index else math.nan
        row["final_reward"] = float(last["reward"].mean())
        row["final_tau_trg_s"] = float(trig["tau_trg_s"].mean()) if "tau_trg_s" in trig and len(trig) else math.nan
        row["final_my_nmm"] = float(trig["my_nmm"].mean()) if "my_nmm" in trig and len(trig) else math.nan
        rows.append(row)
    table = pd.DataFrame(rows)
    value_cols = [c for c in table.columns if c.startswith(("reward_at_", "final_"))]
    reached = table["episodes_to_0p8"].dropna()
    mean_row = {
        "run": "mean",
        "seed": None,
        "n_episodes": int(table["n_episodes"].min()),
        "window": win,
        "episodes_to_0p8": float(reached.mean()) if len(reached) else None,
        **{c: float(table[c].mean()) for c in value_cols},
    }
    # A checkpoint counts in the mean only when every seed has reached it.
    for e in episodes:
        if table[f"reward_at_{e}"].isna().any():
            mean_row[f"reward_at_{e}"] = math.nan
    paper_row = {
        "run": "paper",
        "seed": None,
        "n_episodes": None,
        "window": None,
        "episodes_to_0p8": None,
        **{f"reward_at_{e}": PAPER_FIG3.get(e, math.nan) for e in episodes},
        "final_reward": math.nan,
        "final_tau_trg_s": 0.24,
        "final_my_nmm": 7.9,
    }
    table = pd.concat([table, pd.DataFrame([mean_row, paper_row])], ignore_index=True)
    table["seed"] = table["seed"].astype("Int64")
    table["n_episodes"] = table["n_episodes"].astype("Int64")
    table["window"] = table["window"].astype("Int64")
    table["episodes_to_0p8"] = pd.to_numeric(table["episodes_to_0p8"], errors="coerce").astype("Float64")
    return table


def nearest_cell_rates(rates: pd.DataFrame, trials_df: pd.DataFrame) -> pd.DataFrame:
    """Each real trial with the simulated rates of its nearest (V, phi) cell.

    A trial outside the simulated grid (beyond half a grid step from its edge) gets NaN rates.
    """
    v = np.unique(rates["v_mps"].to_numpy(float))
    phi = np.unique(rates["phi_deg"].to_numpy(float))
    dv = float(np.min(np.diff(v))) if v.size > 1 else 0.1
    dphi = float(np.min(np.diff(phi))) if phi.size > 1 else 2.0
    indexed = rates.set_index(["v_mps", "phi_deg"])
    out = []
    for _, trial in trials_df.iterrows():
        tv, tp = float(trial["V_mps"]), float(trial["phi_deg"])
        cv, cp = float(v[np.argmin(np.abs(v - tv))]), float(phi[np.argmin(np.abs(phi - tp))])
        inside = (v[0] - dv / 2 <= tv <= v[-1] + dv / 2) and (phi[0] - dphi / 2 <= tp <= phi[-1] + dphi / 2)
        row = {
            "trial_id": trial.get("trial_id", ""),
            "V_mps": tv,
            "phi_deg": tp,
            "outcome": trial["outcome"],
            "cell_v_mps": cv,
            "cell_phi_deg": cp,
            "inside_grid": bool(inside),
        }
        for col in ("four_leg_rate", "two_leg_rate", "n"):
            val = indexed[col].get((cv, cp), math.nan) if col in indexed else math.nan
            row[f"sim_{col}"] = float(val) if inside and val is not None else math.nan
        out.append(row)
    return pd.DataFrame(out)


def policy_region_grid(
    policy,
    d_ceil_values: Iterable[float],
    tau_range: tuple[float, float] = (0.0, 0.5),
    theta_x_range: tuple[float, float] = (0.0, 15.0),
    n_tau: int = 51,
    n_theta: int = 61,
) -> pd.DataFrame:
    """The trigger head on a (D_ceil, theta_x, tau) grid: one row per point.

    Columns ``d_ceil_m, theta_x_per_s, tau_s, p_trigger`` (probability that one step's sampled
    a_Trg crosses the threshold), ``mean_trg`` (the mean action tanh(mu_Trg)) and ``threshold``.
    """
    d = np.asarray([float(x) for x in d_ceil_values])
    th = np.linspace(float(theta_x_range[0]), float(theta_x_range[1]), n_theta)
    ta = np.linspace(float(tau_range[0]), float(tau_range[1]), n_tau)
    D, TH, TA = np.meshgrid(d, th, ta, indexing="ij")
    obs = np.stack([TA.ravel(), TH.ravel(), D.ravel()], axis=1)
    prob, mean_trg, threshold = trigger_fields(policy, obs)
    return pd.DataFrame(
        {
            "d_ceil_m": D.ravel(),
            "theta_x_per_s": TH.ravel(),
            "tau_s": TA.ravel(),
            "p_trigger": prob,
            "mean_trg": mean_trg,
            "threshold": threshold,
        }
    )


def trigger_boundary_tau(region: pd.DataFrame) -> pd.DataFrame:
    """Per (D_ceil, theta_x) column of a policy-region grid: the largest tau at which the mean
    trigger action reaches the threshold (where an approach, tau falling, first triggers).

    ``region`` has columns ``d_ceil_m, theta_x_per_s, tau_s, mean_trg, threshold``. Columns with
    no trigger get NaN.
    """
    rows = []
    for (d, th), grp in region.groupby(["d_ceil_m", "theta_x_per_s"], sort=True):
        hit = grp[grp["mean_trg"] >= grp["threshold"]]
        rows.append(
            {"d_ceil_m": d, "theta_x_per_s": th, "boundary_tau_s": float(hit["tau_s"].max()) if len(hit) else math.nan}
        )
    return pd.DataFrame(rows)


def _finite(x: Any) -> bool:
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def measure_from_data(data_dir: str | os.PathLike[str], profile: str) -> dict[str, Any]:
    """The ``measured`` dict for :func:`claims`, from ``data_dir/*_<profile>.parquet``.

    Reads whichever of these exist (a missing file leaves its keys out, so those claims come out
    "not tested"): ``reward_convergence_``, ``landing_rates_``, ``landing_trials_``,
    ``experiment_comparison_`` and ``policy_region_<profile>.parquet``.
    """
    d = Path(data_dir)
    m: dict[str, Any] = {}

    def path(name: str) -> Path:
        return d / f"{name}_{profile}.parquet"

    if path("reward_convergence").exists():
        t = pd.read_parquet(path("reward_convergence"))
        seeds = t[~t["run"].isin(["mean", "paper"])]
        mean = t[t["run"] == "mean"]
        m["episodes_to_0p8"] = [None if pd.isna(e) else int(e) for e in seeds["episodes_to_0p8"]]
        m["run_lengths"] = [int(n) for n in seeds["n_episodes"]]
        m["final_rewards"] = [float(x) for x in seeds["final_reward"]]
        m["final_reward"] = float(np.mean(m["final_rewards"]))
        if len(mean) and _finite(mean["reward_at_3000"].iloc[0]):
            m["reward_at_3000"] = float(mean["reward_at_3000"].iloc[0])
        taus = [float(x) for x in seeds["final_tau_trg_s"] if _finite(x)]
        mys = [float(x) for x in seeds["final_my_nmm"] if _finite(x)]
        if taus:
            m["tau_trg_per_seed"] = taus
        if mys:
            m["my_per_seed"] = mys
    if path("landing_rates").exists():
        from invland_lib.analysis.evaluation import summarize_rates

        rates = pd.read_parquet(path("landing_rates"))
        s = summarize_rates(rates)
        m["rate_mean"] = s["mean_four_leg_rate"]
        m["rate_median"] = s["median_four_leg_rate"]
        for key in ("slow_steep_mean", "fast_mean"):
            if _finite(s[key]):
                m[key] = s[key]
        shallow = rates[REGIONS["slow_shallow"].mask(rates.v_mps, rates.phi_deg)]["four_leg_rate"]
        if len(shallow):
            m["slow_shallow_mean"] = float(shallow.mean())
        phis = np.unique(rates["phi_deg"].to_numpy(float))
        if phis.size > 1 and np.isclose(phis.min(), 30.0):
            m["weakest_phi"] = s["weakest_phi_deg"]
            wide = rates.pivot_table(index="v_mps", columns="phi_deg", values="four_leg_rate")
            col30 = wide.columns[np.isclose(wide.columns.to_numpy(float), 30.0)][0]
            m["phi30_weakest_share"] = float((wide[col30] <= wide.min(axis=1) + 1e-12).mean())
        m["n_cells"] = int(len(rates))
    if path("landing_trials").exists():
        trials = pd.read_parquet(path("landing_trials"))
        trig = trials[trials["triggered"].astype(bool)]
        if len(trig):
            m["tau_trg_mean"] = float(trig["tau_trg_s"].mean())
            m["my_mean"] = float(trig["my_nmm"].mean())
            m["actions_source"] = "landing sweep"
        failures = trials[~trials["four_leg"].astype(bool)]
        if len(failures):
            m["two_leg_share_of_failures"] = float(failures["two_leg"].astype(bool).mean())
        m["n_trials"] = int(len(trials))
    if path("experiment_comparison").exists():
        e = pd.read_parquet(path("experiment_comparison"))
        m["experiment_trials"] = [
            {
                "trial_id": str(r.trial_id),
                "V_mps": float(r.V_mps),
                "phi_deg": float(r.phi_deg),
                "outcome": str(r.outcome),
                "sim_four_leg_rate": float(r.sim_four_leg_rate),
            }
            for r in e.itertuples()
            if _finite(r.sim_four_leg_rate)
        ]
        if not m["experiment_trials"]:
            del m["experiment_trials"]
    if path("policy_region").exists():
        b = trigger_boundary_tau(pd.read_parquet(path("policy_region")))["boundary_tau_s"].dropna()
        if len(b):
            m["trigger_boundary_tau_median"] = float(b.median())
    return m


# ------------------------------------------------------------------------------ claims
@dataclass(frozen=True)
class Claim:
    """One published claim: what it says, the paper's number, and how a measurement is judged.

    ``judge(measured)`` returns ``(measured_text, verdict)``; it runs only when every key in
    ``keys`` is present and not NaN/None (otherwise the verdict is "not tested"); ``"a|b"``
    means either key will do.
    """

    id: str
    claim: str
    paper: str
    keys: tuple[str, ...]
    rule: str
    judge: Callable[[Mapping[str, Any]], tuple[str, str]] | None


def _band(x: float, holds: tuple[float, float], partly: tuple[float, float]) -> str:
    if holds[0] <= x <= holds[1]:
        return "holds"
    if partly[0] <= x <= partly[1]:
        return "partly"
    return "does not hold"


def _values(x: Any) -> list[float]:
    seq = x if isinstance(x, (list, tuple, np.ndarray, pd.Series)) else [x]
    return [float(v) for v in seq if _finite(v)]


def _fmt_range(vals: Sequence[float], digits: int = 2, unit: str = "") -> str:
    if len(vals) == 1:
        return f"{vals[0]:.{digits}f}{unit}"
    return f"{min(vals):.{digits}f}-{max(vals):.{digits}f}{unit} (mean {np.mean(vals):.{digits}f}, {len(vals)} runs)"


def _simple(
    key: str, holds: tuple[float, float], partly: tuple[float, float], digits: int = 2, unit: str = ""
) -> Callable[[Mapping[str, Any]], tuple[str, str]]:
    def judge(m: Mapping[str, Any]) -> tuple[str, str]:
        x = float(m[key])
        return f"{x:.{digits}f}{unit}", _band(x, holds, partly)

    return judge


def _judge_convergence(m: Mapping[str, Any]) -> tuple[str, str]:
    eps = list(m["episodes_to_0p8"])
    lengths = list(m.get("run_lengths") or [None] * len(eps))
    by3000 = sum(1 for e in eps if _finite(e) and float(e) <= 3000)
    # A run that never reached 0.8 but stopped before episode 3000 cannot tell.
    unknown = sum(1 for e, n in zip(eps, lengths) if not _finite(e) and n is not None and n < 3000)
    text = ", ".join(str(int(e)) if _finite(e) else "never" for e in eps)
    text = f"episode reaching {CONVERGENCE_LEVEL:g}: {text}"
    if lengths and lengths[0] is not None:
        text += (
            f" (runs of {min(lengths)}-{max(lengths)} episodes)"
            if min(lengths) != max(lengths)
            else f" (runs of {lengths[0]} episodes)"
        )
    if by3000 == len(eps):
        return text, "holds"
    if unknown == len(eps) - by3000 and by3000 == 0:
        return text, "not tested"
    if by3000 >= 1 or all(_finite(e) for e in eps):
        return text, "partly"
    return text, "does not hold"


def _judge_final(m: Mapping[str, Any]) -> tuple[str, str]:
    vals = _values(m["final_rewards"]) if _present(m.get("final_rewards")) else _values(m["final_reward"])
    if not vals:
        return "", "not tested"
    if all(0.82 <= v <= 0.90 for v in vals):
        return _fmt_range(vals), "holds"
    return _fmt_range(vals), "partly" if 0.78 <= float(np.mean(vals)) <= 0.94 else "does not hold"


def _judge_tau(m: Mapping[str, Any]) -> tuple[str, str]:
    x = float(m["tau_trg_mean"])
    text = f"{x:.3f} s" + (f" ({m['actions_source']})" if m.get("actions_source") else "")
    if _values(m.get("tau_trg_per_seed") or []):
        text += f"; end of training {_fmt_range(_values(m['tau_trg_per_seed']), 3, ' s')}"
    return text, _band(x, (0.21, 0.26), (0.15, 0.30))


def _judge_my(m: Mapping[str, Any]) -> tuple[str, str]:
    x = float(m["my_mean"])
    text = f"{x:.2f} N mm" + (f" ({m['actions_source']})" if m.get("actions_source") else "")
    if _values(m.get("my_per_seed") or []):
        text += f"; end of training {_fmt_range(_values(m['my_per_seed']), 2, ' N mm')}"
    return text, _band(x, (7.1, 8.0), (6.0, 8.0))


def _judge_weakest(m: Mapping[str, Any]) -> tuple[str, str]:
    phi = float(m["weakest_phi"])
    share = m.get("phi30_weakest_share")
    text = f"weakest column phi = {phi:g} deg"
    if _finite(share):
        text += f"; phi = 30 is the lowest (or tied) cell at {100 * float(share):.0f}% of speeds"
    is30 = math.isclose(phi, 30.0, abs_tol=1e-6)
    if is30 and (not _finite(share) or float(share) >= 0.75):
        return text, "holds"
    if is30 or (_finite(share) and float(share) >= 0.5):
        return text, "partly"
    return text, "does not hold"


def _judge_experiments(m: Mapping[str, Any]) -> tuple[str, str]:
    trials = list(m["experiment_trials"])
    if not trials:
        return "", "not tested"
    good = [(t["outcome"] == "four_leg") == (float(t["sim_four_leg_rate"]) >= 0.5) for t in trials]
    parts = [
        f"{t['V_mps']:g} m/s {t['phi_deg']:g} deg: {t['outcome'].replace('_', '-')} vs sim "
        f"{float(t['sim_four_leg_rate']):.2f}"
        for t in trials
    ]
    text = "; ".join(parts)
    four = [float(t["sim_four_leg_rate"]) for t in trials if t["outcome"] == "four_leg"]
    other = [float(t["sim_four_leg_rate"]) for t in trials if t["outcome"] != "four_leg"]
    ordered = bool(four) and bool(other) and min(four) > max(other)
    if all(good):
        return text, "holds"
    if ordered or sum(good) * 2 >= len(good):
        return text, "partly"
    return text, "does not hold"


CLAIMS: tuple[Claim, ...] = (
    Claim(
        "reward_3000",
        "Mean training reward reaches about 0.81 by episode 3000 (Fig. 3)",
        "0.81 at episode 3000 (5-run mean)",
        ("reward_at_3000",),
        "holds if the mean over seeds of the trailing-mean reward at episode 3000 is >= 0.76; "
        "partly if >= 0.66; else does not hold",
        _simple("reward_at_3000", (0.76, math.inf), (0.66, math.inf)),
    ),
    Claim(
        "convergence",
        "Policy convergence typically within 3000 episodes",
        "<= 3000 episodes",
        ("episodes_to_0p8",),
        f"holds if every seed's trailing mean reaches {CONVERGENCE_LEVEL:g} by episode 3000; partly if some "
        "do, or all do later; not tested if none did and every run that never did was shorter than 3000 "
        "episodes; else does not hold",
        _judge_convergence,
    ),
    Claim(
        "final_reward",
        "Final per-run mean reward 0.84-0.88",
        "0.84-0.88",
        ("final_reward|final_rewards",),
        "holds if every run's final trailing mean is in [0.82, 0.90]; partly if their mean is in "
        "[0.78, 0.94]; else does not hold",
        _judge_final,
    ),
    Claim(
        "tau_trg",
        "Learned trigger time to contact 0.21-0.26 s",
        "0.21-0.26 s (mean 0.24)",
        ("tau_trg_mean",),
        "holds if the mean tau at trigger over triggered sweep trials is in [0.21, 0.26] s; partly if in "
        "[0.15, 0.30] s; else does not hold",
        _judge_tau,
    ),
    Claim(
        "my",
        "Learned flip moment driven to the cap",
        "7.1-8.0 N mm (mean 7.9; cap 8)",
        ("my_mean",),
        "holds if the mean My at trigger is in [7.1, 8.0] N mm; partly if in [6.0, 8.0]; else does not hold",
        _judge_my,
    ),
    Claim(
        "rate_mean",
        "Four-leg landing rate over the (V, phi) grid: mean",
        "about 0.65",
        ("rate_mean",),
        "holds if the grid mean is within 0.07 of 0.65; partly if within 0.15; else does not hold",
        _simple("rate_mean", (0.58, 0.72), (0.50, 0.80)),
    ),
    Claim(
        "rate_median",
        "Four-leg landing rate over the (V, phi) grid: median",
        "about 0.75",
        ("rate_median",),
        "holds if the grid median is within 0.07 of 0.75; partly if within 0.15; else does not hold",
        _simple("rate_median", (0.68, 0.82), (0.60, 0.90)),
    ),
    Claim(
        "slow_steep",
        "Slow and steep approaches (V <= 2.0 m/s, phi >= 60 deg) mostly fail",
        "four-leg rate 0-0.35",
        ("slow_steep_mean",),
        "holds if the mean four-leg rate of those cells is <= 0.35; partly if <= 0.50; else does not hold",
        _simple("slow_steep_mean", (0.0, 0.35), (0.0, 0.50)),
    ),
    Claim(
        "slow_shallow",
        "At low speed, landings are best near phi 37-53 deg",
        "four-leg rate 0.75-0.95 (V <= 2.0, phi 37-53)",
        ("slow_shallow_mean",),
        "holds if the mean four-leg rate of cells with V <= 2.0 and 37 <= phi <= 53 is >= 0.75; partly if "
        ">= 0.60; else does not hold",
        _simple("slow_shallow_mean", (0.75, 1.0), (0.60, 1.0)),
    ),
    Claim(
        "fast",
        "Fast approaches (V >= 2.6 m/s) mostly land",
        "four-leg rate mostly 0.7-1.0",
        ("fast_mean",),
        "holds if the mean four-leg rate of cells with V >= 2.6 is >= 0.70; partly if >= 0.55; else does not hold",
        _simple("fast_mean", (0.70, 1.0), (0.55, 1.0)),
    ),
    Claim(
        "phi30",
        "phi = 30 deg is the weakest column at every speed",
        "weakest column: phi = 30 deg",
        ("weakest_phi",),
        "holds if the column with the lowest mean four-leg rate is phi = 30 and, when known, phi = 30 is "
        "the lowest (or tied) cell at >= 75% of speeds; partly if only one of the two (share >= 50%); "
        "else does not hold",
        _judge_weakest,
    ),
    Claim(
        "two_leg_failures",
        "Failed landings are mostly two-leg contacts without enough swing",
        "most failures are two-leg contacts",
        ("two_leg_share_of_failures",),
        "holds if > 50% of the non-four-leg sweep trials are two-leg landings; partly if >= 30%; else does not hold",
        _simple("two_leg_share_of_failures", (0.5 + 1e-9, 1.0), (0.30, 1.0)),
    ),
    Claim(
        "experiments",
        "Real trials match the simulated map (2.25 m/s 70 deg: two-leg; 2.75 and 2.50 m/s 40 deg: four-leg)",
        "high-rate regions gave four-leg, low-rate regions two-leg landings",
        ("experiment_trials",),
        "a trial agrees when its outcome is four-leg and the nearest simulated cell's four-leg rate is >= 0.5, "
        "or it is not four-leg and the rate is < 0.5; holds if all agree; partly if at least half agree or "
        "every four-leg trial's cell rate exceeds every other trial's; else does not hold",
        _judge_experiments,
    ),
    Claim(
        "trigger_region",
        "Trigger region of the policy in (theta_x, tau, D_ceil) (Fig. 6)",
        "tau 0.15-0.30 s",
        ("trigger_boundary_tau_median",),
        "per (D_ceil, theta_x) column of the policy-region grid, take the largest tau where the mean "
        "tanh(mu_Trg) reaches the threshold; holds if the median over columns is in [0.15, 0.30] s; partly "
        "if in [0.10, 0.35] s; else does not hold",
        _simple("trigger_boundary_tau_median", (0.15, 0.30), (0.10, 0.35), digits=3, unit=" s"),
    ),
    Claim(
        "pgpe_rollouts",
        "Deep RL needed about 14% of the rollouts of per-condition PGPE",
        "about 14%",
        ("pgpe_rollout_ratio",),
        "always not tested: the bundle does not re-run the earlier PGPE/EPHE method",
        None,
    ),
)


def claims(measured: Mapping[str, Any]) -> pd.DataFrame:
    """Judge each of the paper's claims (:data:`CLAIMS`) against ``measured``.

    Returns columns ``claim, paper, measured, verdict, rule, id`` with verdict one of
    "holds", "partly", "does not hold", "not tested". A claim whose keys are missing (or
    None/NaN) is "not tested". Keys of ``measured`` (all optional; :func:`measure_from_data`
    fills them from a profile's tables):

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
    ``slow_steep_mean``             mean four-leg rate of cells with V <= 2.0, phi >= 60
    ``slow_shallow_mean``           mean four-leg rate of cells with V <= 2.0, 37 <= phi <= 53
    ``fast_mean``                   mean four-leg rate of cells with V >= 2.6
    ``weakest_phi``                 phi of the column with the lowest mean four-leg rate, deg
    ``phi30_weakest_share``         share of speeds at which the phi = 30 cell is the row's lowest
    ``two_leg_share_of_failures``   share of non-four-leg sweep trials that were two-leg landings
    ``experiment_trials``           list of {trial_id, V_mps, phi_deg, outcome, sim_four_leg_rate}
    ``trigger_boundary_tau_median`` median over (D_ceil, theta_x) of the largest triggering tau, s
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
        assert verdict in VERDICTS, verdict
        rows.append(
            {"claim": c.claim, "paper": c.paper, "measured": text, "verdict": verdict, "rule": c.rule, "id": c.id}
        )
    return pd.DataFrame(rows, columns=["claim", "paper", "measured", "verdict", "rule", "id"])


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


# ------------------------------------------------------------------------------ index.html
_CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; max-width: 70rem; margin: 2rem auto;
       padding: 0 1rem; color: #222; line-height: 1.45; }
h1 { font-size: 1.6rem; margin-bottom: .2rem; } h2 { font-size: 1.2rem; margin-top: 2rem;
     border-bottom: 1px solid #ddd; padding-bottom: .2rem; }
table { border-collapse: collapse; width: 100%; font-size: .9rem; }
th, td { border: 1px solid #ddd; padding: .35rem .5rem; text-align: left; vertical-align: top; }
th { background: #f4f4f4; } td.rule { color: #666; font-size: .8rem; }
.verdict { font-weight: 600; white-space: nowrap; padding: .1rem .4rem; border-radius: .25rem; }
.v-holds { background: #d4edda; color: #155724; } .v-partly { background: #fff3cd; color: #856404; }
.v-does-not-hold { background: #f8d7da; color: #721c24; } .v-not-tested { background: #e2e3e5; color: #383d41; }
.figs { display: flex; flex-wrap: wrap; gap: 1rem; } .figs figure { margin: 0; width: 20rem; }
.figs img { width: 100%; border: 1px solid #ddd; } figcaption { font-size: .8rem; color: #555; }
code { background: #f4f4f4; padding: 0 .2rem; } .muted { color: #666; font-size: .85rem; }
"""


def _e(x: Any) -> str:
    return html.escape("" if x is None else str(x))


def _rel(target: Path, base: Path) -> str:
    return Path(os.path.relpath(Path(target).resolve(), Path(base).resolve())).as_posix()


def write_index(
    reports_dir: str | os.PathLike[str],
    notebooks: Iterable[tuple[str, str, str]],
    claims_df: pd.DataFrame | None,
    provenance: Mapping[str, Any],
    figures: Iterable[str | os.PathLike[str]] | None = None,
    title: str = "invland: inverted landing by deep RL, reproduced",
) -> Path:
    """Write ``reports_dir/index.html`` atomically: notebooks, claims, figures, provenance.

    ``notebooks`` holds ``(title, html_filename, description)`` with file names relative to
    ``reports_dir`` (linked whether or not they exist yet). ``figures`` are image paths,
    linked relative to ``reports_dir`` (PNG/SVG/JPG as thumbnails, anything else as a link).
    The page needs no network: plain HTML with inline CSS.
    """
    out = Path(reports_dir)
    out.mkdir(parents=True, exist_ok=True)
    prov = dict(provenance or {})
    parts = [
        f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>{_e(title)}</title>",
        f"<meta name='viewport' content='width=device-width, initial-scale=1'><style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
        "<p class='muted'>Replication of Habas, Langelaan, Cheng, <em>Inverted Landing in a Small Aerial Robot "
        "via Deep Reinforcement Learning for Triggering and Control of Rotational Maneuvers</em>, ICRA 2023 "
        "(arXiv:2209.11043).</p>",
    ]

    parts.append("<h2>Notebooks</h2><ul>")
    for nb_title, filename, desc in notebooks:
        # Always linked: the page is often written before the last notebook is rendered.
        parts.append(f"<li><a href='{_e(filename)}'>{_e(nb_title)}</a> — {_e(desc)}</li>")
    parts.append("</ul>")

    parts.append("<h2>Claims</h2>")
    if claims_df is None or claims_df.empty:
        parts.append("<p class='muted'>No claims table.</p>")
    else:
        counts = claims_df["verdict"].value_counts()
        parts.append(
            "<p>"
            + ", ".join(
                f"<span class='verdict v-{v.replace(' ', '-')}'>{_e(v)}</span> {int(counts.get(v, 0))}"
                for v in VERDICTS
            )
            + "</p>"
        )
        parts.append(
            "<table><thead><tr><th>claim</th><th>paper</th><th>measured</th><th>verdict</th>"
            "<th>rule</th></tr></thead><tbody>"
        )
        for row in claims_df.itertuples():
            v = str(row.verdict)
            rule = getattr(row, "rule", "")
            parts.append(
                f"<tr><td>{_e(row.claim)}</td><td>{_e(row.paper)}</td><td>{_e(row.measured)}</td>"
                f"<td><span class='verdict v-{_e(v.replace(' ', '-'))}'>{_e(v)}</span></td>"
                f"<td class='rule'>{_e(rule)}</td></tr>"
            )
        parts.append("</tbody></table>")

    figs = [Path(f) for f in (figures or [])]
    if figs:
        parts.append("<h2>Figures</h2><div class='figs'>")
        for f in figs:
            rel = _rel(f, out)
            pdf = f.with_suffix(".pdf")
            extra = f" · <a href='{_e(_rel(pdf, out))}'>PDF</a>" if f.suffix.lower() != ".pdf" and pdf.exists() else ""
            if f.suffix.lower() in (".png", ".svg", ".jpg", ".jpeg"):
                parts.append(
                    f"<figure><a href='{_e(rel)}'><img src='{_e(rel)}' alt='{_e(f.stem)}' loading='lazy'>"
                    f"</a><figcaption>{_e(f.stem)}{extra}</figcaption></figure>"
                )
            else:
                parts.append(f"<figure><a href='{_e(rel)}'>{_e(f.name)}</a></figure>")
        parts.append("</div>")

    parts.append("<h2>Provenance</h2><table><tbody>")
    commit = prov.get("git_commit", "unknown")
    dirty = prov.get("git_dirty")
    rows = [
        ("date (UTC)", prov.get("date_utc", "")),
        ("git commit", f"{commit}{' (uncommitted changes)' if dirty else ''}"),
        (
            "profile",
            prov.get(
                "profile", (prov.get("config") or {}).get("profile", "") if isinstance(prov.get("config"), dict) else ""
            ),
        ),
        ("seeds", prov.get("seeds", "")),
    ]
    host = prov.get("host")
    if isinstance(host, dict):
        rows.append(("host", ", ".join(f"{k} {v}" for k, v in host.items())))
    for k, v in rows:
        parts.append(f"<tr><th>{_e(k)}</th><td><code>{_e(v)}</code></td></tr>")
    versions = prov.get("versions") or {}
    if versions:
        parts.append(
            "<tr><th>versions</th><td>"
            + ", ".join(f"{_e(k)} <code>{_e(v)}</code>" for k, v in versions.items())
            + "</td></tr>"
        )
    parts.append("</tbody></table></body></html>\n")
    path = out / "index.html"
    write_text_atomic(path, "\n".join(parts))
    return path
