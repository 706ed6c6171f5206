"""`make results`: README's "What was measured" block, generated from small committed tables.

Every figure in the block comes from a table under ``data/`` that carries its provenance (in
the parquet metadata, :func:`invland_lib.provenance.read_parquet_provenance`); the paper's own
numbers come from :mod:`invland_lib.facts` (docs/reference.md §8):

* ``summary_<profile>.parquet``: key/value rows that ``make reproduce`` writes at its end
  (:func:`write_summary`) from the pipeline's large tables (training convergence, the learned and
  the scripted landing-rate maps, the hardware twin, robustness, wall times) and from the two
  committed reference training logs (``convergence_*_3000ep.parquet``);
* ``claims_<profile>.parquet``: the paper's claims with verdicts (notebook 07_summary);
* ``bench_pipeline.parquet``, ``bench_sim.parquet`` and ``bench_sac.parquet``: what ``make bench``
  measured; with the summaries' wall times they give the speed targets (:data:`SPEED_TARGETS`),
  which ``--targets`` prints beside what was measured (the last step of ``make bench``).

The block sits between ``<!-- results:begin profile=... -->`` and ``<!-- results:end -->`` in
README.md. ``--check`` exits 1 when the README's block is not what the tables give (the test
suite does the same). The profile shown is ``paper`` when its summary exists, else ``quick``.

Usage: ``python scripts/results.py [--profile auto|quick|paper] [--check] [--targets]``.
"""

from __future__ import annotations

import argparse
import difflib
import json
import math
import re
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from invland_lib.facts import CONVERGENCE_LEVEL, PAPER_FIG3, PUBLISHED, REGIONS
from invland_lib.provenance import provenance, read_parquet_provenance, sha256_file, write_parquet_atomic

REPO = Path(__file__).resolve().parent.parent
DATA = REPO / "data"
README = REPO / "README.md"
BEGIN = "<!-- results:begin"
END = "<!-- results:end -->"
BLOCK_RE = re.compile(r"<!-- results:begin profile=(?P<profile>\w+) -->\n(?P<body>.*?)<!-- results:end -->", re.S)
REFERENCE_LOGS = {"fast_sac": "convergence_paper_3000ep.parquet", "sb3": "convergence_sb3_defaults_3000ep.parquet"}
BENCH_TABLES = ("bench_pipeline.parquet", "bench_sim.parquet")
QS_BEGIN, QS_END = "<!-- quickstart:begin -->", "<!-- quickstart:end -->"
CL_BEGIN, CL_END = "<!-- claims:begin -->", "<!-- claims:end -->"
NUMBER_RE = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


class ResultsError(ValueError):
    """A table the block needs is missing or unreadable; the message names it."""


# ------------------------------------------------------------------------------ summary tables
def summary_inputs(data: Path, profile: str) -> list[Path]:
    """The tables :func:`write_summary` reads for ``profile`` (present or not)."""
    p = profile
    names = [
        f"reward_convergence_{p}.parquet",
        f"landing_rates_{p}.parquet",
        f"landing_trials_{p}.parquet",
        f"landing_rates_scripted_{p}.parquet",
        f"landing_rates_authors_gazebo_{p}.parquet",
        f"seed_trends_{p}.parquet",
        f"twin_comparison_{p}.parquet",
        f"twin_trials_{p}.csv",
        f"twin_latency_{p}.parquet",
        f"robustness_effects_{p}.parquet",
        f"reproduce_timings_{p}.json",
        *REFERENCE_LOGS.values(),
    ]
    return [Path(data) / n for n in names]


def _need(path: Path) -> pd.DataFrame:
    if not path.is_file():
        raise ResultsError(f"{path} is missing: run `make reproduce` (it writes it)")
    return pd.read_parquet(path)


def cells_at_least_as_good(learned: pd.DataFrame, scripted: pd.DataFrame) -> float:
    """Share of the (V, phi) cells where the learned four-leg rate >= the scripted one.

    Both tables must cover the same cells (the same sweep grid); otherwise an error names them.
    """
    keys = ["v_mps", "phi_deg"]
    merged = learned[keys + ["four_leg_rate"]].merge(scripted[keys + ["four_leg_rate"]], on=keys, how="outer")
    if merged.isna().any().any() or len(merged) != len(learned):
        raise ResultsError("the learned and scripted landing-rate tables cover different (V, phi) cells")
    return float((merged["four_leg_rate_x"] >= merged["four_leg_rate_y"] - 1e-12).mean())


def build_summary(data: Path, profile: str) -> dict[str, float]:
    """The summary figures of one profile's run, from its tables in ``data`` (key -> value)."""
    from invland_lib.analysis.evaluation import all_or_nothing_share, summarize_rates
    from invland_lib.learn.training import episodes_to_reach

    data = Path(data)
    out: dict[str, float] = {}
    conv = _need(data / f"reward_convergence_{profile}.parquet")
    seeds = conv[~conv["run"].isin(["mean", "paper"])]
    out["conv.n_seeds"] = len(seeds)
    out["conv.n_episodes"] = int(seeds["n_episodes"].min())
    out["conv.window"] = int(seeds["window"].iloc[0])
    for r in seeds.itertuples():
        k = f"conv.seed{int(r.seed)}"
        out[f"{k}.episodes_to_0p8"] = math.nan if pd.isna(r.episodes_to_0p8) else float(r.episodes_to_0p8)
        out[f"{k}.reward_at_3000"] = float(r.reward_at_3000)
        out[f"{k}.final_reward"] = float(r.final_reward)
        out[f"{k}.final_tau_trg_s"] = float(r.final_tau_trg_s)
        out[f"{k}.final_my_nmm"] = float(r.final_my_nmm)

    rates = _need(data / f"landing_rates_{profile}.parquet")
    trials = _need(data / f"landing_trials_{profile}.parquet")
    scripted = _need(data / f"landing_rates_scripted_{profile}.parquet")
    s = summarize_rates(rates)
    out["map.n_v"] = rates["v_mps"].nunique()
    out["map.n_phi"] = rates["phi_deg"].nunique()
    out["map.trials_per_cell"] = int(rates["n"].min())
    out["map.mean"] = s["mean_four_leg_rate"]
    out["map.median"] = s["median_four_leg_rate"]
    out["map.fast_mean"] = s["fast_mean"]
    out["map.slow_steep_mean"] = s["slow_steep_mean"]
    out["map.weakest_phi_deg"] = s["weakest_phi_deg"]
    authors_path = data / f"landing_rates_authors_gazebo_{profile}.parquet"
    if authors_path.is_file():  # the same figures under the authors_gazebo preset, with its own policy
        authors = pd.read_parquet(authors_path)
        a = summarize_rates(authors)
        out["authors.trials_per_cell"] = int(authors["n"].min())
        out["authors.mean"] = a["mean_four_leg_rate"]
        out["authors.median"] = a["median_four_leg_rate"]
        out["authors.fast_mean"] = a["fast_mean"]
        out["authors.slow_steep_mean"] = a["slow_steep_mean"]
        out["authors.weakest_phi_deg"] = a["weakest_phi_deg"]
        out["authors.all_or_nothing_share"] = all_or_nothing_share(authors)
    out["map.all_or_nothing_share"] = all_or_nothing_share(rates)
    seeds_path = data / f"seed_trends_{profile}.parquet"
    if seeds_path.is_file():  # every trained seed swept under its own preset (the workflow, workflow/)
        seeds = pd.read_parquet(seeds_path)
        for preset, grp in seeds.groupby("preset", sort=False):
            out[f"seeds.{preset}.n"] = len(grp)
            for trend in SEED_TRENDS:
                out[f"seeds.{preset}.{trend}.min"] = float(grp[trend].min())
                out[f"seeds.{preset}.{trend}.max"] = float(grp[trend].max())
    failures = trials[~trials["four_leg"].astype(bool)]
    out["map.two_leg_share_of_failures"] = float(failures["two_leg"].astype(bool).mean()) if len(failures) else math.nan
    out["map.domain_randomization"] = float(
        bool(
            (read_parquet_provenance(data / f"landing_rates_{profile}.parquet") or {})
            .get("config", {})
            .get("domain_randomization", True)
        )
    )
    out["scripted.mean"] = float(scripted["four_leg_rate"].mean())
    out["scripted.share_cells_learned_at_least_as_good"] = cells_at_least_as_good(rates, scripted)
    described = (read_parquet_provenance(data / f"landing_rates_scripted_{profile}.parquet") or {}).get(
        "policy_describe", {}
    )
    out["scripted.tau_trigger_s"] = float(described.get("tau_trigger_s", math.nan))
    out["scripted.my_nmm"] = float(described.get("my_nmm", math.nan))

    twin_path, twin_csv = data / f"twin_comparison_{profile}.parquet", data / f"twin_trials_{profile}.csv"
    if twin_path.is_file() and twin_csv.is_file():
        from invland_lib.hardware.trials import load_trials

        twin = pd.read_parquet(twin_path)
        logs = load_trials(twin_csv)
        fail = logs[logs["outcome"] != "four_leg"]
        out["twin.n_trials"] = len(logs)
        out["twin.n_conditions"] = len(twin)
        out["twin.four_leg_rate"] = float(logs["outcome"].eq("four_leg").mean())
        out["twin.sim_four_leg_rate"] = float(twin["sim_four_leg_rate"].mean())
        out["twin.correlation"] = float(twin["twin_four_leg_rate"].corr(twin["sim_four_leg_rate"]))
        out["twin.body_contact_share_of_failures"] = float(fail["body_contact"].mean()) if len(fail) else math.nan
    # The twin's latency sweep (notebook 04, invland_lib.hardware.twin.latency_table), one entry per latency.
    sweep_path = data / f"twin_latency_{profile}.parquet"
    if sweep_path.is_file():
        sweep = pd.read_parquet(sweep_path).sort_values("latency_ms").reset_index(drop=True)
        out["twin.sweep.n"] = float(len(sweep))
        for i, r in sweep.iterrows():
            for key in ("latency_ms", "four_leg_rate", "body_contact_share_of_failures"):
                out[f"twin.sweep.{i}.{key}"] = float(r[key])

    # The robustness study's pooled DR-minus-no-DR effects (notebook 08, robustness.dr_effects).
    robust_path = data / f"robustness_effects_{profile}.parquet"
    if robust_path.is_file():
        from invland_lib.analysis.robustness import EFFECT_NUMBERS

        effects = pd.read_parquet(robust_path)
        for r in effects[effects["parameter"] == "pooled"].itertuples():
            for key in EFFECT_NUMBERS:
                out[f"robust.{r.study}.{key}"] = float(getattr(r, key))

    timings_path = data / f"reproduce_timings_{profile}.json"
    if timings_path.is_file():
        stored = json.loads(timings_path.read_text())
        timings = stored.get("timings", stored)
        for key in ("total_s", "train_s", "notebooks_s", "steps", "steps_run", "train_steps_run"):
            if key in timings:
                out[f"time.{key}"] = float(timings[key])

    for algo, name in REFERENCE_LOGS.items():
        path = data / name
        if path.is_file():
            log = pd.read_parquet(path, columns=["seed", "episode", "reward"])
            for seed, grp in log.sort_values(["seed", "episode"]).groupby("seed"):
                reach = episodes_to_reach(grp["reward"].to_numpy(), level=CONVERGENCE_LEVEL)
                out[f"ref.{algo}.seed{int(seed)}.episodes_to_0p8"] = math.nan if reach is None else float(reach)
    return {k: float(v) for k, v in out.items()}


def summary_key(data: Path, profile: str) -> dict[str, Any]:
    """What the summary depends on: the hashes of its input tables and of this script."""
    return {
        "inputs": {_rel(p): sha256_file(p) if p.is_file() else None for p in summary_inputs(data, profile)},
        "script_sha256": sha256_file(Path(__file__)),
    }


def write_summary(data: Path, profile: str) -> Path:
    """Write ``data/summary_<profile>.parquet`` (columns key, value); its provenance config is
    :func:`summary_key` (the hashes of the tables it came from and of this script)."""
    data = Path(data)
    values = build_summary(data, profile)
    conv_prov = read_parquet_provenance(data / f"reward_convergence_{profile}.parquet") or {}
    rates_prov = read_parquet_provenance(data / f"landing_rates_{profile}.parquet") or {}
    prov = provenance(
        summary_key(data, profile),
        conv_prov.get("seeds"),
        kind="summary",
        profile=profile,
        training_config=conv_prov.get("config", {}).get("training_config"),
        sweep_config=rates_prov.get("config"),
    )
    frame = pd.DataFrame({"key": list(values), "value": list(values.values())})
    return write_parquet_atomic(frame, data / f"summary_{profile}.parquet", prov)


def _rel(path: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(REPO))
    except ValueError:
        return Path(path).name


class Figures(dict):
    """The figures of one key/value table; a missing key is an error naming the table."""

    def __init__(self, values: Mapping[str, float], path: Path):
        super().__init__(values)
        self.path = path

    def __missing__(self, key: str) -> float:
        raise ResultsError(f"{self.path} has no figure {key!r}: regenerate it (`make reproduce` or `make bench`)")


def read_table(path: Path) -> tuple[dict[str, float], dict[str, Any]]:
    """A key/value table and its provenance; an error names a missing or corrupt file."""
    if not path.is_file():
        raise ResultsError(f"{path} is missing")
    try:
        frame = pd.read_parquet(path)
        prov = read_parquet_provenance(path)
    except Exception as err:  # pyarrow raises several kinds for a damaged file
        raise ResultsError(f"{path} is not a readable parquet table: {err}") from None
    if prov is None:
        raise ResultsError(f"{path} has no provenance in its metadata")
    if list(frame.columns[:2]) != ["key", "value"]:
        raise ResultsError(f"{path} must have columns key, value; has {list(frame.columns)}")
    return Figures(zip(frame["key"], frame["value"].astype(float)), path), prov


# ------------------------------------------------------------------------------ the README block
def _f(x: float, digits: int = 2) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.{digits}f}"


def _pct(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{100 * x:.0f}%"


def _ep(x: float) -> str:
    return "never" if not math.isfinite(x) else f"{x:.0f}"


def _range(values: list[float], digits: int = 3) -> str:
    vals = [v for v in values if math.isfinite(v)]
    if not vals:
        return "n/a"
    if len(vals) == 1:
        return _f(vals[0], digits)
    return f"{_f(min(vals), digits)}-{_f(max(vals), digits)}"


def _list(items: list[str]) -> str:
    from invland_lib.analysis.fidelity import join_and

    return join_and(items)


def _per_seed(s: Mapping[str, float], prefix: str, field: str) -> list[float]:
    keys = sorted((k for k in s if k.startswith(prefix) and k.endswith("." + field)), key=_seed_of)
    return [s[k] for k in keys]


def _seed_of(key: str) -> int:
    return int(re.search(r"\.seed(\d+)\.", key).group(1))


def _stamp(prov: Mapping[str, Any]) -> str:
    commit = str(prov.get("git_commit", "unknown"))[:7]
    dirty = " with uncommitted changes" if prov.get("git_dirty") else ""
    date = str(prov.get("date_utc", ""))[:10]
    return f"code digest `{prov.get('code_digest', 'unknown')}`, commit `{commit}`{dirty}, {date}"


def _learning(s: Mapping[str, float], prov: Mapping[str, Any]) -> str:
    n_ep, win = s["conv.n_episodes"], int(s["conv.window"])
    at3000 = _per_seed(s, "conv.seed", "reward_at_3000")
    final = _per_seed(s, "conv.seed", "final_reward")
    reach = _per_seed(s, "conv.seed", "episodes_to_0p8")
    taus = _per_seed(s, "conv.seed", "final_tau_trg_s")
    mys = _per_seed(s, "conv.seed", "final_my_nmm")
    cfg = (prov.get("training_config") or {}).get("name", "?")
    lines = [f"- **Learning** ({int(s['conv.n_seeds'])} seeds x {n_ep:.0f} episodes of the `{cfg}` training config):"]
    lo, hi = PUBLISHED["final_reward_band"]
    if all(math.isfinite(x) for x in at3000):
        # At 3000 episodes the final window is this one: the paper's final band goes here.
        longer = f"; its longer runs ended at {lo:.2f}-{hi:.2f}" if n_ep <= 3000 else ""
        lines.append(
            f"  - mean reward over episodes {3001 - win}-3000: {_range(at3000)} per seed, mean "
            f"{_f(float(np.mean(at3000)), 3)} (the authors' data for Fig. 3: {PAPER_FIG3[3000]:.2f} at episode "
            f"3000{longer});"
        )
    lines.append(
        f"  - the trailing {win}-episode mean reaches {CONVERGENCE_LEVEL:g} at episodes "
        f"{_list([_ep(x) for x in reach])} ({sum(1 for x in reach if math.isfinite(x) and x <= 1500)} of "
        f"{len(reach)} seeds by episode 1500; the paper's mean curve is {PAPER_FIG3[1500]:.2f} at 1500);"
    )
    if n_ep > 3000 or not all(math.isfinite(x) for x in at3000):
        lines.append(
            f"  - final mean reward (last {win} of {n_ep:.0f}): {_range(final)} (the authors' data: "
            f"{lo:.2f}-{hi:.2f} per run);"
        )
    (tlo, thi), (mlo, mhi) = PUBLISHED["tau_trg_band_s"], PUBLISHED["my_band_nmm"]
    lines.append(
        f"  - learned actions over the last {win} episodes: trigger tau {_range(taus)} s and My "
        f"{_range(mys, 2)} N mm (the authors' data: {tlo:.2f}-{thi:.2f} s and {mlo:.1f}-{mhi:.1f} N mm)."
    )
    return "\n".join(lines)


# The trends of data/seed_trends_<profile>.parquet the README gives a range for, with their words.
SEED_TRENDS = {
    "mean_four_leg_rate": "mean",
    "median_four_leg_rate": "median",
    "slow_steep_mean": "slow and steep",
    "all_or_nothing_share": "cells exactly 0 or 1",
}


def _seeds(s: Mapping[str, float]) -> str:
    """The trends' range over every seed trained under each preset ("" without them)."""
    # paper first, then the other presets by name
    presets = sorted(
        {k.split(".")[1] for k in s if k.startswith("seeds.") and k.endswith(".n")}, key=lambda p: (p != "paper", p)
    )
    if not presets:
        return ""
    parts = []
    for preset in presets:
        items = []
        for trend, words in SEED_TRENDS.items():
            lo, hi = s[f"seeds.{preset}.{trend}.min"], s[f"seeds.{preset}.{trend}.max"]
            rng = f"{_pct(lo)}-{_pct(hi)}" if trend == "all_or_nothing_share" else f"{_f(lo)}-{_f(hi)}"
            items.append(f"{words} {rng}")
        n = int(s[f"seeds.{preset}.n"])
        parts.append(f"`{preset}` ({n} seed{'' if n == 1 else 's'}) " + ", ".join(items))
    return (
        " Over every seed trained under each preset, each swept under its own (`data/seed_trends_<profile>.parquet`): "
        + "; ".join(parts)
        + "."
    )


def _landing(s: Mapping[str, float]) -> str:
    """The landing-rate map: the ranges over every trained seed first, then the chosen seed's map."""
    from invland_lib.analysis.claims import CHOSEN_SEED_RULE

    dr = "on" if s.get("map.domain_randomization", 1.0) else "off"
    text = (
        f"- **Landing-rate map** ({s['map.n_v']:.0f} x {s['map.n_phi']:.0f} grid, {s['map.trials_per_cell']:.0f} "
        f"trials per cell, domain randomization {dr}; the authors' data: mean about {PUBLISHED['rate_mean']:.2f}, "
        f"median {PUBLISHED['rate_median']:.2f}; paper Fig. 4a: slow and steep ({REGIONS['slow_steep'].label}) "
        f"{PUBLISHED['slow_steep_band'][0]:g}-{PUBLISHED['slow_steep_band'][1]:g})."
    )
    text += _seeds(s)
    text += (
        f" The chosen seed ({CHOSEN_SEED_RULE}): four-leg rate mean {_f(s['map.mean'])}, median "
        f"{_f(s['map.median'])}; {REGIONS['fast'].label}: {_f(s['map.fast_mean'])}; slow and steep "
        f"{_f(s['map.slow_steep_mean'])}; {_pct(s['map.two_leg_share_of_failures'])} of failures are two-leg "
        f"contacts; the weakest column is phi = {s['map.weakest_phi_deg']:g} deg (the authors' data: "
        f"{PUBLISHED['weakest_phi_deg']:g} deg); {_pct(s['map.all_or_nothing_share'])} of the cells are exactly 0 or 1."
    )
    if "authors.mean" in s:
        text += (
            f" Under the `authors_gazebo` preset, its chosen seed (sampled actions, the authors' landing classes, "
            f"{s['authors.trials_per_cell']:.0f} trials per cell): mean {_f(s['authors.mean'])}, median "
            f"{_f(s['authors.median'])}, fast {_f(s['authors.fast_mean'])}, slow and steep "
            f"{_f(s['authors.slow_steep_mean'])}, weakest column phi = {s['authors.weakest_phi_deg']:g} deg, "
            f"{_pct(s['authors.all_or_nothing_share'])} of the cells exactly 0 or 1."
        )
    text += (
        f" The scripted baseline (trigger at tau <= {_f(s['scripted.tau_trigger_s'])} s, "
        f"{s['scripted.my_nmm']:g} N mm) lands on four legs in {_pct(s['scripted.mean'])} of the same cells' "
        f"trials; the chosen policy does at least as well in "
        f"{_pct(s['scripted.share_cells_learned_at_least_as_good'])} of the cells."
    )
    return text


#: Each verdict in words, for one claim and for several.
VERDICT_WORDS = {
    "holds": ("holds", "hold"),
    "partly": ("holds partly", "hold partly"),
    "does not hold": ("does not hold", "do not hold"),
    "not tested": ("not tested", "not tested"),
}


def _verdict_counts(claims: pd.DataFrame) -> list[str]:
    """["8 hold", "5 hold partly", ...]: how many claims get each verdict."""
    counts = claims["verdict"].value_counts()
    return [f"{int(counts[v])} {w[int(counts[v] != 1)]}" for v, w in VERDICT_WORDS.items() if v in counts]


def _sources(claims: pd.DataFrame) -> str:
    """ "sources: 7 paper text, 2 paper figure, 7 authors' data"."""
    from invland_lib.analysis.claims import SOURCE_KINDS

    kinds = claims["source_kind"].value_counts()
    return "sources: " + ", ".join(f"{int(kinds.get(k, 0))} {k}" for k in SOURCE_KINDS)


#: The paper's two stated conclusions (docs/reference.md §8.3), which the claims line names apart.
CONCLUSIONS = ("velocity_dominant", "low_angles_robust")


def _claims(claims: pd.DataFrame, profile: str, others: Mapping[str, pd.DataFrame] | None = None) -> str:
    """The claims: their sources, then their verdicts over training seeds, then the chosen seed's;
    the paper's two conclusions under each preset (``others``: preset -> its claims table)."""
    from invland_lib.analysis.claims import CHOSEN_SEED_RULE, SWEEP_CLAIMS, seed_headline, tensions

    parts = _verdict_counts(claims)
    failing = claims.loc[claims["verdict"] == "does not hold", "id"].tolist()
    text = f"- **Claims** (`data/claims_{profile}.parquet`, listed in `reports/{profile}/index.html`): "
    text += f"{len(claims)} claims"
    if "source_kind" in claims.columns:
        text += f" ({_sources(claims)})"
    head = seed_headline(claims)
    if head["claims"]:
        text += (
            f". Over the training seeds (up to {head['n_seeds']} per preset), of the {head['claims']} claims judged "
            f"for every seed, {head['every']} hold for every seed, {head['some']} for some and {head['none']} for none"
        )
        if head["pending"]:
            text += f" ({head['pending']} of the {len(SWEEP_CLAIMS)} a landing sweep decides not yet)"
    text += f". The chosen seed ({CHOSEN_SEED_RULE}): {', '.join(parts)}"
    text += f" (does not hold: {', '.join(f'`{c}`' for c in failing)})." if failing else "."
    by_id = claims.set_index("id")
    tables = {"paper": by_id, **{p: t.set_index("id") for p, t in (others or {}).items()}}
    said = []
    for preset, t in tables.items():
        items = [
            f"`{c}` {t.loc[c, 'over_seeds'] or t.loc[c, 'verdict']}"
            for c in CONCLUSIONS
            if c in t.index and "over_seeds" in t.columns
        ]
        if items:
            said.append(f"under `{preset}`, {'; '.join(items)}")
    if said:
        text += " The paper's two stated conclusions (Sec. III-A, IV): " + "; ".join(said) + "."
    if "source" in claims.columns:
        pulls = sorted({f"`{t['claim']}`" for t in tensions(claims)})
        if pulls:
            text += (
                f" {_list(pulls)} (readings of the authors' data) pull against `low_angles_robust` (the text); "
                f"`reports/{profile}/index.html` gives both verdicts."
            )
    return text


def _transfer(s: Mapping[str, float]) -> str:
    if "twin.n_trials" not in s:
        return "- **Transfer**: not measured in this run (notebook 04 flies the hardware twin when given a policy)."
    per = s["twin.n_trials"] / max(s["twin.n_conditions"], 1)
    text = (
        f"- **Transfer** (a simulated hardware twin, `invland_lib.hardware.twin`, not real flights: the policy flown "
        f"once per trial, with no further training, on a perturbed copy of the simulator, {per:.0f} trials at each of "
        f"{s['twin.n_conditions']:.0f} feasible conditions): {_pct(s['twin.four_leg_rate'])} four-leg landings "
        f"against {_pct(s['twin.sim_four_leg_rate'])} in simulation at the same conditions (per-condition "
        f"correlation {_f(s['twin.correlation'])}); {_pct(s['twin.body_contact_share_of_failures'])} of the twin's "
        "failures are body contacts"
    )
    body = s["twin.body_contact_share_of_failures"]
    # The paper's flights: failures were two-leg contacts "without body or propeller collisions" (Sec. III-B).
    text += (
        ", against the paper's real flights, whose failures were two-leg contacts without body or propeller "
        "collisions (Sec. III-B)."
        if math.isfinite(body) and body > 0.5
        else "."
    )
    n = int(s.get("twin.sweep.n", 0))
    if n:
        rows = [
            [s[f"twin.sweep.{i}.{k}"] for k in ("latency_ms", "four_leg_rate", "body_contact_share_of_failures")]
            for i in range(n)
        ]
        listed = ", ".join(
            f"{lat:g} ms: {_pct(four)} four-leg, {_pct(body)} of failures body contacts" for lat, four, body in rows
        )
        mostly_body = all(body > 0.5 for _, _, body in rows if math.isfinite(body))
        text += f" Over the mocap latencies it is flown at: {listed}" + (
            "; most failures are body contacts at every latency." if mostly_body else "."
        )
    return text


def _robustness(s: Mapping[str, float]) -> str:
    from invland_lib.analysis.robustness import EFFECT_NUMBERS, dr_verdict, effect_values
    from invland_lib.analysis.sentences import sentence

    if "robust.noise.effect" not in s:
        if "robust.noise.dr_minus_no_dr" in s:  # a summary from before the no-DR arm had every seed
            return (
                "- **Robustness**: this run compared one policy per arm, so no direction is stated; "
                "`make reproduce` compares every training seed of both arms."
            )
        return "- **Robustness**: not measured in this run."

    def one(name: str) -> dict[str, Any]:
        row = {key: s[f"robust.{name}.{key}"] for key in EFFECT_NUMBERS}
        row["verdict"] = dr_verdict(row["effect"], row["ci_low"], row["ci_high"])
        return effect_values(row)

    return "- **Robustness** (`08_robustness`): " + sentence(
        "robustness", noise=one("noise"), mismatch=one("mismatch"), worst=[]
    )


def _reference(s: Mapping[str, float]) -> str:
    fast = _per_seed(s, "ref.fast_sac.seed", "episodes_to_0p8")
    sb3 = _per_seed(s, "ref.sb3.seed", "episodes_to_0p8")
    if not fast or not sb3:
        return ""
    n = len(sb3)
    return (
        f"- **Sample efficiency** (the committed reference logs, 3000 episodes each, made at the commits their "
        f"provenance names): plain SB3 SAC reached {CONVERGENCE_LEVEL:g} at episodes {_list([_ep(x) for x in sb3])} "
        f"on seeds {_list([str(i) for i in range(n)])} (`data/{REFERENCE_LOGS['sb3']}`), FastSAC at "
        f"{_list([_ep(x) for x in fast[:n]])} (`data/{REFERENCE_LOGS['fast_sac']}`); FastSAC runs the same SAC "
        f"update, only with less overhead per step."
    )


def _bench(data: Path) -> str:
    lines = []
    path = data / "bench_pipeline.parquet"
    if path.is_file():
        b, prov = read_table(path)
        text = f"- **Speed** (`make bench`, `data/bench_pipeline.parquet`, {_stamp(prov)}): "
        if "sb3.wall_s" in b:
            text += (
                f"FastSAC trains at {b['fast_sac.steps_per_s']:.0f} env steps/s against {b['sb3.steps_per_s']:.0f} "
                f"for plain SB3 SAC ({b['sb3.wall_s'] / b['fast_sac.wall_s']:.1f}x; authors' settings, one gradient "
                f"step per env step); {b['episodes']:.0f} episodes took {b['fast_sac.wall_s']:.0f} s with FastSAC "
                f"and {b['sb3.wall_s']:.0f} s with plain SB3 for the same seed. "
            )
        else:
            text += (
                f"FastSAC trains at {b['fast_sac.steps_per_s']:.0f} env steps/s; {b['episodes']:.0f} episodes took "
                f"{b['fast_sac.wall_s']:.0f} s. "
            )
        text += (
            f"The full {b['sweep.episodes']:,.0f}-landing sweep took {b['sweep.wall_s']:.0f} s on "
            f"{b['sweep.workers']:.0f} workers."
        )
        lines.append(text)
    else:
        lines.append("- **Speed**: not measured in this tree (`make bench` writes `data/bench_pipeline.parquet`).")
    path = data / "bench_sim.parquet"
    if path.is_file():
        b, prov = read_table(path)
        lines.append(
            f"- **Simulator** (`make bench`, `data/bench_sim.parquet`, {_stamp(prov)}): the episode machinery costs "
            f"{b['machinery_cost_ratio_min']:.2f}-{b['machinery_cost_ratio_max']:.2f}x raw `mj_step` over the same "
            f"states (median {b['machinery_cost_ratio']:.2f}x of {b['repeats']:.0f} interleaved runs), and a core "
            f"flies {b['sim_episodes_per_s']:.0f} scripted landings per second ({b['env_episodes_per_s']:.0f} as "
            f"Gymnasium episodes with a policy in the loop)."
            + (
                f" On the same landings the ODE engine (docs/reference.md §11.2) flies {b['ode_landings_per_s']:.1f} "
                f"per second against MuJoCo's {b['mujoco_landings_per_s']:.0f} ({b['ode_ms_per_step']:.2f} ms per "
                "physics step)."
                if "ode_landings_per_s" in b
                else ""
            )
        )
    else:
        lines.append("- **Simulator**: not measured in this tree (`make bench` writes `data/bench_sim.parquet`).")
    return "\n".join(lines)


# The project's speed targets (benchmark targets on 2 cores, never test assertions): what is
# measured, where it is read, the comparison and the goal.
SPEED_TARGETS: tuple[dict[str, Any], ...] = (
    {"target": "batched training: 5 seeds in one process vs 5 sequential FastSAC runs (per-seed throughput)",
     "source": "bench_sac.parquet", "field": "ratio_best", "op": ">=", "goal": 3.0, "unit": "x"},
    {"target": "episode machinery over raw mj_step on the same states",
     "source": "bench_sim.parquet", "field": "machinery_cost_ratio", "op": "<=", "goal": 1.3, "unit": "x"},
    {"target": "paper profile training (5 seeds x 7000 episodes per preset, both presets, and the 5 no-DR seeds; "
     "the baselines and the scripted map run beside it)",
     "source": "summary_paper.parquet", "field": "time.train_s", "op": "<=", "goal": 240.0, "unit": "s"},
    {"target": "make reproduce, quick profile (both presets)",
     "source": "summary_quick.parquet", "field": "time.total_s", "op": "<=", "goal": 180.0, "unit": "s"},
    {"target": "make reproduce PROFILE=paper (both presets)",
     "source": "summary_paper.parquet", "field": "time.total_s", "op": "<=", "goal": 480.0, "unit": "s"},
)  # fmt: skip


def _speed_figure(data: Path, source: str, field: str) -> tuple[float, str]:
    """One measured figure of a speed target and, when it is NaN, why ("" when its table is absent).

    A wall time (``time.*`` of a summary) counts only from a run that ran every step: one that
    reused some says nothing about the time of the whole pipeline."""
    path = Path(data) / source
    if not path.is_file():
        return math.nan, ""
    frame = pd.read_parquet(path)
    if "key" in frame.columns and list(frame.columns[:2]) == ["key", "value"]:
        values = dict(zip(frame["key"], frame["value"]))
        steps, run = values.get("time.steps", math.nan), values.get("time.steps_run", math.nan)
        if field.startswith("time.") and math.isfinite(steps) and math.isfinite(run) and run < steps:
            return math.nan, f"the last run reused {steps - run:.0f} of its {steps:.0f} steps"
        return float(values.get(field, math.nan)), ""
    if field not in frame.columns:
        raise ResultsError(f"{path} has no column {field!r}")
    return float(frame[field].iloc[0]), ""


def speed_targets(data: Path) -> pd.DataFrame:
    """Each speed target with its measured figure and whether it is met (NaN, None: not measured,
    for the reason in ``why_not``)."""
    rows = []
    for t in SPEED_TARGETS:
        x, why_not = _speed_figure(data, t["source"], t["field"])
        met = None if math.isnan(x) else bool(x >= t["goal"] if t["op"] == ">=" else x <= t["goal"])
        rows.append({**t, "measured": x, "met": met, "why_not": why_not})
    return pd.DataFrame(rows)


def _fmt_speed(x: float, unit: str) -> str:
    if unit == "s":
        return f"{x / 60:.1f} min" if x >= 60 else f"{x:.0f} s"
    return f"{x:.2f}x"


def _targets_line(data: Path) -> str:
    t = speed_targets(data)
    measured = t[t["met"].notna()]
    if measured.empty:
        return ""
    parts = [
        f"{r.target}: {_fmt_speed(r.measured, r.unit)} against {r.op} {_fmt_speed(r.goal, r.unit)} "
        f"({'met' if r.met else 'not met'})"
        for r in measured.itertuples()
    ]
    text = f"- **Speed targets** ({int(measured['met'].sum())} of {len(measured)} met): " + "; ".join(parts) + "."
    unmeasured = t[t["met"].isna() & (t["why_not"] != "")]
    if len(unmeasured):
        text += " Not measured: " + "; ".join(f"{r.target} ({r.why_not})" for r in unmeasured.itertuples()) + "."
    path = Path(data) / "bench_sac.parquet"
    if path.is_file():
        b = pd.read_parquet(path).iloc[0]
        if "ratio_bound_free_update" in b:
            k = int(b["n_seeds"])
            text += (
                f" Where a batched step's time goes (`data/bench_sac.parquet`): the {k} envs, stepped one after "
                f"the other, {k} x {b['env_ms_per_seed_step']:.3f} ms; the stacked update "
                f"{b['update_ms_batched']:.3f} ms (one seed's update alone {b['update_ms_single']:.3f} ms); the "
                f"rest {k} x {b['other_ms_per_seed_step']:.3f} ms. Even a free update would give "
                f"{b['ratio_bound_free_update']:.2f}x: the envs bound the ratio."
            )
    return text


def print_speed_targets(data: Path) -> None:
    t = speed_targets(data)
    print(f"{'target':95s} {'measured':>10s} {'goal':>10s}  met")
    for r in t.itertuples():
        shown = "-" if r.met is None else _fmt_speed(r.measured, r.unit)
        verdict = "not measured" if r.met is None else ("yes" if r.met else "no")
        print(f"{r.target:95s} {shown:>10s} {r.op + ' ' + _fmt_speed(r.goal, r.unit):>10s}  {verdict}")


def _summary_and_claims(data: Path, profile: str) -> tuple[dict[str, float], dict[str, Any], pd.DataFrame]:
    """``profile``'s summary (values, provenance) and claims table; a missing claims table is an error."""
    s, prov = read_table(data / f"summary_{profile}.parquet")
    claims_path = data / f"claims_{profile}.parquet"
    if not claims_path.is_file():
        raise ResultsError(f"{claims_path} is missing: run `make reproduce PROFILE={profile}`")
    return s, prov, pd.read_parquet(claims_path)


def render_block(data: Path, profile: str) -> str:
    """The block's body (between the markers) from the tables in ``data``."""
    data = Path(data)
    s, prov, claims = _summary_and_claims(data, profile)
    others = {
        preset: pd.read_parquet(path)
        for preset in ("authors_gazebo",)
        if (path := data / f"claims_{preset}_{profile}.parquet").is_file()
    }
    head = (
        f"<!-- Generated by `make results` (scripts/results.py) from data/summary_{profile}.parquet, "
        f"data/claims[_authors_gazebo]_{profile}.parquet and data/bench_*.parquet: edit those, not this block. -->\n"
        f"Profile `{profile}` (`make reproduce PROFILE={profile}`), {_stamp(prov)}; `make reproduce` rewrites "
        f"this block from your own run, `make bench` re-measures the speeds."
    )
    parts = [head, "", _learning(s, prov), _landing(s), _claims(claims, profile, others), _transfer(s), _robustness(s)]
    ref = _reference(s)
    if ref:
        parts.append(ref)
    parts.append(_bench(data))
    targets = _targets_line(data)
    if targets:
        parts.append(targets)
    if "time.total_s" in s:
        cores = prov.get("host", {}).get("cpus", "?")
        minutes = s["time.total_s"] / 60
        text = f"- **Wall time**: the last `make reproduce PROFILE={profile}` run took {minutes:.1f} minutes"
        text += f" on {cores} cores"
        if "time.steps_run" in s:
            text += f", running {s['time.steps_run']:.0f} of its {s['time.steps']:.0f} steps (the others were reused)"
            if s["time.train_steps_run"] > 0:
                text += (
                    f"; training, with the steps that run beside it, took {s['time.train_s'] / 60:.1f} minutes of it"
                )
        else:  # timings of an older pipeline, without step counts
            if s.get("time.train_s", 0.0) >= 60:
                text += f" (training {s['time.train_s'] / 60:.1f} minutes)"
            text += ", reusing what earlier runs had made"
        parts.append(text + ".")
    return "\n".join(parts) + "\n"


def choose_profile(data: Path, profile: str = "auto") -> str:
    """``profile``, or for ``auto`` the profile whose summary was written last (the last run's)."""
    if profile != "auto":
        return profile
    dated = []
    for name in ("paper", "quick"):
        path = Path(data) / f"summary_{name}.parquet"
        if path.is_file():
            dated.append(((read_parquet_provenance(path) or {}).get("date_utc", ""), name))
    return max(dated)[1] if dated else "quick"


def replace_block(text: str, profile: str, body: str) -> str:
    """README text with its results block replaced by ``body`` (an error if there are no markers)."""
    block = f"{BEGIN} profile={profile} -->\n{body}{END}"
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ResultsError(f"README has no {BEGIN} profile=... --> ... {END} markers")
    return text[:start] + block + text[end + len(END) :]


def readme_block(text: str) -> tuple[str, str]:
    """(profile, body) of the results block in README text."""
    m = BLOCK_RE.search(text)
    if not m:
        raise ResultsError(f"README has no {BEGIN} profile=... --> ... {END} block")
    return m.group("profile"), m.group("body")


def numbers(text: str) -> list[str]:
    """The numbers in a text, in order (what the README test compares)."""
    return NUMBER_RE.findall(text)


# ------------------------------------------------------------------------------ the quickstart table
def _minutes(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 90 else f"{seconds / 60:.1f} min"


def recorded_run(data: Path, profile: str) -> dict[str, float] | None:
    """The wall times of ``profile``'s last ``make reproduce``: ``data/reproduce_timings_<profile>.json``
    (the workflow's timings step) when present, else the ``time.*`` figures of its committed summary;
    None when neither records one."""
    data = Path(data)
    timings = data / f"reproduce_timings_{profile}.json"
    if timings.is_file():
        try:
            return {k: float(v) for k, v in json.loads(timings.read_text())["timings"].items()}
        except (ValueError, KeyError, TypeError) as err:
            raise ResultsError(f"{timings} is not a timings record ({err}): rerun `make reproduce`") from None
    path = data / f"summary_{profile}.parquet"
    s = read_table(path)[0] if path.is_file() else {}
    times = {k.removeprefix("time."): v for k, v in s.items() if k.startswith("time.")}
    return times if "total_s" in times else None


def _run_cell(times: Mapping[str, float] | None) -> str:
    """A profile's wall time, counted only from a run that ran every step."""
    if times is None:
        return "not measured yet"
    total = _minutes(times["total_s"])
    if "steps" not in times or times.get("steps_run") == times["steps"]:
        return total
    reused = times["steps"] - times["steps_run"]
    return f"not measured yet (its last run, {total}, reused {reused:.0f} of its {times['steps']:.0f} steps)"


def render_quickstart(data: Path) -> str:
    """The README's quickstart table, from ``data/bench_quickstart.parquet`` (set-up, the demo, the
    fast tests: ``benchmarks/bench_quickstart.py``) and each profile's recorded wall time
    (:func:`recorded_run`, counted only from a run that ran every step)."""
    data = Path(data)
    rows = ["| step | command | measured here |", "|---|---|---|"]
    bench = data / "bench_quickstart.parquet"
    q, prov = read_table(bench) if bench.is_file() else ({}, {})
    na = "not measured yet (`make bench`)"
    setup = _minutes(q["setup_s"]) if "setup_s" in q else na
    if "venv_mb" in q:
        setup += f", a {q['venv_mb'] / 1000:.1f} GB `.venv`"
    rows.append(f"| set up | `make setup` | {setup} |")
    demo = _minutes(q["demo_s"]) if "demo_s" in q else na
    tests = _minutes(q["fast_tests_s"]) if "fast_tests_s" in q else na
    rows.append(f"| a map and a landing of the shipped policy | `make demo` | {demo} |")
    rows.append(f"| the fast tests | `make test` | {tests} |")
    for profile in ("quick", "paper"):
        command = "`make reproduce`" if profile == "quick" else "`make reproduce PROFILE=paper`"
        rows.append(f"| every figure, profile {profile} | {command} | {_run_cell(recorded_run(data, profile))} |")
    cores = (prov.get("host") or {}).get("cpus")
    note = f"On {cores} cores; the" if cores else "The"
    note += (
        " times come from `data/bench_quickstart.parquet` and each profile's last run"
        " (`data/reproduce_timings_<profile>.json`, or its summary)."
    )
    return "\n".join(rows) + "\n\n" + note + "\n"


# ------------------------------------------------------------------------------ the claims table
def _short(text: str, limit: int = 90) -> str:
    """A claims-table cell for the README: the measured text up to its first "; " when it is long,
    then without its parentheses when still long (the report shows it whole)."""
    text = str(text)
    if len(text) > limit and "; " in text:
        text = text.split("; ")[0] + " …"
    if len(text) > limit:
        text = re.sub(r"\s*\([^()]*\)", "", text)
    return text.replace("|", "\\|")


def render_claims(data: Path, profile: str) -> str:
    """README's claims block: a few sentences of what was measured, then one row per claim of
    ``data/claims_<profile>.parquet`` (claim, its source's kind, the paper's value, the chosen seed's,
    its verdict and, for the claims a landing sweep decides, how many training seeds it holds for)."""
    from invland_lib.analysis.claims import CHOSEN_SEED_RULE

    data = Path(data)
    s, prov, claims = _summary_and_claims(data, profile)
    trained = f"{s['conv.n_seeds']:.0f} seeds x {s['conv.n_episodes']:.0f} episodes"
    grid = f"{s['map.n_v']:.0f} x {s['map.n_phi']:.0f} cells of {s['map.trials_per_cell']:.0f} trials each"
    commit = str(prov.get("git_commit", "unknown"))[:7]
    lines = [
        f"<!-- Generated by `make results` (scripts/results.py) from data/claims_{profile}.parquet and "
        f"data/summary_{profile}.parquet: edit those, not this block. -->",
        f"Profile `{profile}` (commit `{commit}`, {str(prov.get('date_utc', ''))[:10]}): SAC trained for {trained} "
        f"under each preset, each policy's landing-rate map swept over {grid}, and the results judged against "
        f"the paper's {len(claims)} claims ({_sources(claims)}). For the chosen seed ({CHOSEN_SEED_RULE}), "
        f"{', '.join(_verdict_counts(claims))}. *here* is that seed's value; `reports/{profile}/index.html` "
        "gives each claim's rule and every seed's verdict, and *What was measured* below gives the details.",
        "",
        "| claim | source | paper | here | verdict |",
        "|---|---|---|---|---|",
    ]
    for r in claims.to_dict("records"):
        verdict = str(r["verdict"])
        if int(r.get("seeds_n", 0) or 0) > 0:
            verdict += f" (seeds: {int(r['seeds_holds'])} of {int(r['seeds_n'])} hold)"
        cells = [_short(r["claim"], 200), r["source_kind"], _short(r["paper"]), _short(r["measured"]), verdict]
        lines.append("| " + " | ".join(str(c).replace("\n", " ") for c in cells) + " |")
    return "\n".join(lines) + "\n"


def _marked(text: str, begin: str, end: str) -> str | None:
    start, stop = text.find(begin), text.find(end)
    return text[start + len(begin) + 1 : stop] if 0 <= start < stop else None


def _replace_marked(text: str, begin: str, end: str, body: str) -> str:
    start, stop = text.find(begin), text.find(end)
    if not 0 <= start < stop:
        return text
    return text[:start] + f"{begin}\n{body}" + text[stop:]


def quickstart_block(text: str) -> str | None:
    """The body of README's quickstart block, or None when it has none."""
    return _marked(text, QS_BEGIN, QS_END)


def replace_quickstart(text: str, body: str) -> str:
    return _replace_marked(text, QS_BEGIN, QS_END, body)


def claims_block(text: str) -> str | None:
    """The body of README's claims block, or None when it has none."""
    return _marked(text, CL_BEGIN, CL_END)


def check_readme(readme: Path, data: Path) -> list[str]:
    """Differences between README's blocks and those the tables give ([] when they agree)."""
    text = Path(readme).read_text()
    quick = quickstart_block(text)
    if quick is not None and quick != render_quickstart(data):
        return ["README's quickstart table differs from the one the tables give (make results rewrites it)"]
    profile, body = readme_block(text)
    claims = claims_block(text)
    if claims is not None and claims != render_claims(data, profile):
        return [f"README's claims table differs from the one data/claims_{profile}.parquet gives (make results)"]
    expected = render_block(data, profile)
    if body == expected:
        return []
    problems = []
    got, want = numbers(body), numbers(expected)
    for i, (a, b) in enumerate(zip(got, want)):
        if a != b:
            problems.append(f"number {i + 1} of the block: README says {a}, the tables give {b}")
    if len(got) != len(want):
        problems.append(f"README's block has {len(got)} numbers, the tables give {len(want)}")
    diff = difflib.unified_diff(body.splitlines(), expected.splitlines(), "README", "tables", lineterm="", n=0)
    return problems + ["\n".join(diff)]


def write_readme_block(readme: Path, data: Path, profile: str = "auto") -> Path:
    """Rewrite README's block from the tables (the profile: ``auto`` = the one summarised last)."""
    from invland_lib.provenance import write_text_atomic

    profile = choose_profile(data, profile)
    text = Path(readme).read_text()
    new = replace_quickstart(replace_block(text, profile, render_block(data, profile)), render_quickstart(data))
    new = _replace_marked(new, CL_BEGIN, CL_END, render_claims(data, profile))
    if new != text:
        write_text_atomic(readme, new)
    return Path(readme)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--profile", default="auto", help="auto (the profile summarised last), quick, paper")
    parser.add_argument("--check", action="store_true", help="exit 1 if README's block disagrees with the tables")
    parser.add_argument("--targets", action="store_true", help="print the speed targets beside what was measured")
    parser.add_argument("--summary", metavar="PROFILE", help="write data/summary_PROFILE.parquet (a workflow step)")
    parser.add_argument("--readme", default=str(README))
    parser.add_argument("--data", default=str(DATA))
    args = parser.parse_args(argv)
    try:
        if args.targets:
            print_speed_targets(Path(args.data))
            return 0
        if args.summary:
            print(f"wrote {write_summary(Path(args.data), args.summary)}")
            return 0
        if args.check:
            problems = check_readme(Path(args.readme), Path(args.data))
            for p in problems:
                print(p)
            return 1 if problems else 0
        write_readme_block(Path(args.readme), Path(args.data), args.profile)
    except ResultsError as err:
        print(f"results: {err}", file=sys.stderr)
        return 2
    print(f"wrote the results block of {args.readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
