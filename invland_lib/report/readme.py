"""`make results`: README's "What was measured" block, generated from small committed tables.

Every figure in the block comes from a table under ``data/`` that carries its provenance (in
the parquet metadata, :func:`invland_lib.provenance.read_parquet_provenance`); the paper's own
numbers come from :mod:`invland_lib.facts` (docs/reference.md §8):

* ``summary_<profile>.parquet``: key/value rows that ``make reproduce`` writes at its end
  (:func:`invland_lib.report.summary.write_summary`, the claims' own measures and a few more) from
  the pipeline's large tables (training convergence, the learned and the scripted landing-rate maps,
  the hardware twin, robustness, wall times) and from the two committed reference training logs
  (``convergence_*_3000ep.parquet``);
* ``claims_<profile>.parquet``: the paper's claims with verdicts (notebook 07_summary);
* ``bench_pipeline.parquet``, ``bench_sim.parquet`` and ``bench_sac.parquet``: what ``make bench``
  measured; with the summaries' wall times they give the speed targets (:data:`SPEED_TARGETS`),
  which ``--targets`` prints beside what was measured (the last step of ``make bench``).

The block sits between ``<!-- results:begin profile=... -->`` and ``<!-- results:end -->`` in
README.md. ``--check`` exits 1 when the README's block is not what the tables give (the test
suite does the same). The profile shown is ``paper`` when its summary exists, else ``quick``.

Usage: ``python -m invland_lib.report.readme [--profile auto|quick|paper] [--check] [--targets]``.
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

import pandas as pd

from invland_lib.facts import CONVERGENCE_LEVEL, PAPER_FIG3, PUBLISHED, REGIONS
from invland_lib.provenance import read_parquet_provenance
from invland_lib.report.summary import REFERENCE_LOGS, ResultsError, write_summary

REPO = Path(__file__).resolve().parents[2]  # the repository: README.md and data/ sit here
DATA = REPO / "data"
README = REPO / "README.md"
BEGIN = "<!-- results:begin"
END = "<!-- results:end -->"
BLOCK_RE = re.compile(r"<!-- results:begin profile=(?P<profile>\w+) -->\n(?P<body>.*?)<!-- results:end -->", re.S)
BENCH_TABLES = ("bench_pipeline.parquet", "bench_sim.parquet")
QS_BEGIN, QS_END = "<!-- quickstart:begin -->", "<!-- quickstart:end -->"
CL_BEGIN, CL_END = "<!-- claims:begin -->", "<!-- claims:end -->"
NUMBER_RE = re.compile(r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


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
# Every sentence is a block of invland_lib/report/templates/sentences.md.j2 (report.sentences), filled
# from the summary (``s``, the key/value table), the claims table or a bench table; the functions below
# only gather those values.
def _per_seed(s: Mapping[str, float], prefix: str, field: str) -> list[float]:
    keys = sorted((k for k in s if k.startswith(prefix) and k.endswith("." + field)), key=_seed_of)
    return [s[k] for k in keys]


def _seed_of(key: str) -> int:
    return int(re.search(r"\.seed(\d+)\.", key).group(1))


def _stamp(prov: Mapping[str, Any]) -> dict[str, Any]:
    """A table's provenance as the blocks show it (code digest, short commit, dirty, date)."""
    return {
        "digest": prov.get("code_digest", "unknown"),
        "commit": str(prov.get("git_commit", "unknown"))[:7],
        "dirty": bool(prov.get("git_dirty")),
        "date": str(prov.get("date_utc", ""))[:10],
    }


def _sentence(topic: str, **values: Any) -> str:
    from invland_lib.report.sentences import sentence

    return sentence(topic, **values)


#: The landing-rate map's rows of the figures table: the summary key (``map.<key>``,
#: ``authors.<key>``), the seed-trend key (``seeds.<preset>.<trend>``, None: not kept per seed),
#: the words, how the value shows (report.sentences' ``shown`` filter) and the published value
#: with where it comes from (docs/reference.md §8.3, §10.3).
MAP_ROWS: tuple[dict[str, Any], ...] = (
    {"key": "mean", "trend": "mean_four_leg_rate", "words": "four-leg rate, grid mean", "kind": "f",
     "paper": PUBLISHED["rate_mean"], "source": "about; authors' data"},
    {"key": "median", "trend": "median_four_leg_rate", "words": "four-leg rate, grid median", "kind": "f",
     "paper": PUBLISHED["rate_median"], "source": "authors' data"},
    {"key": "slow_steep_mean", "trend": "slow_steep_mean", "words": f"slow and steep ({REGIONS['slow_steep'].label})",
     "kind": "f", "paper": PUBLISHED["slow_steep_band"], "source": "paper Fig. 4a"},
    {"key": "fast_mean", "trend": None, "words": f"fast ({REGIONS['fast'].label})", "kind": "f",
     "paper": PUBLISHED["fast_band"], "source": "paper Fig. 4a"},
    {"key": "all_or_nothing_share", "trend": "all_or_nothing_share", "words": "cells exactly 0 or 1", "kind": "pct",
     "paper": PUBLISHED["all_or_nothing_share"], "source": "authors' data"},
    {"key": "weakest_phi_deg", "trend": None, "words": "weakest column, phi (deg)", "kind": "g",
     "paper": PUBLISHED["weakest_phi_deg"], "source": "authors' data"},
)  # fmt: skip


def _map_rows(s: Mapping[str, float], prefix: str, preset: str) -> list[dict[str, Any]]:
    """:data:`MAP_ROWS` with the chosen seed's value (``<prefix>.<key>``) and, where the summary
    keeps it, the range over every seed trained under ``preset`` (``span``, else None)."""
    rows = []
    for r in MAP_ROWS:
        here = s.get(f"{prefix}.{r['key']}")
        if here is None:
            continue
        trend = f"seeds.{preset}.{r['trend']}" if r["trend"] else ""
        span = (s[f"{trend}.min"], s[f"{trend}.max"]) if f"{trend}.min" in s else None
        rows.append({**r, "here": here, "span": span})
    return rows


def _chosen_seed(s: Mapping[str, float], preset: str) -> int | str:
    """The seed the summary names chosen for ``preset`` ("?" when its seed table was not there)."""
    key = f"seeds.{preset}.chosen_seed"
    return int(s[key]) if key in s else "?"


def _figures(s: Mapping[str, float], prov: Mapping[str, Any]) -> str:
    """The learning and landing figures: one table, every seed's range first, the chosen seed second
    (the seed the seed table marks chosen, ``seeds.paper.chosen_seed``)."""
    from invland_lib.report.claims import CHOSEN_SEED_RULE

    chosen_seed = _chosen_seed(s, "paper")
    chosen: dict[str, Any] = {"seed": chosen_seed}
    for field in ("reward_at_3000", "episodes_to_0p8", "final_reward", "final_tau_trg_s", "final_my_nmm"):
        chosen[field] = s.get(f"conv.seed{chosen_seed}.{field}", math.nan)
    at3000 = _per_seed(s, "conv.seed", "reward_at_3000")
    fast = _per_seed(s, "ref.fast_sac.seed", "episodes_to_0p8")
    sb3 = _per_seed(s, "ref.sb3.seed", "episodes_to_0p8")
    return _sentence(
        "readme_figures",
        s=s,
        main="paper",
        config=(prov.get("training_config") or {}).get("name", "?"),
        chosen_rule=CHOSEN_SEED_RULE,
        chosen=chosen,
        first_episode=3001 - int(s["conv.window"]),
        at3000=at3000 if all(math.isfinite(x) for x in at3000) else None,
        reach=_per_seed(s, "conv.seed", "episodes_to_0p8"),
        final=_per_seed(s, "conv.seed", "final_reward"),
        taus=_per_seed(s, "conv.seed", "final_tau_trg_s"),
        mys=_per_seed(s, "conv.seed", "final_my_nmm"),
        map_rows=_map_rows(s, "map", "paper"),
        authors_rows=[r for r in _map_rows(s, "authors", "authors_gazebo") if r["key"] != "fast_mean"],
        authors_seed=_chosen_seed(s, "authors_gazebo"),
        sb3=sb3,
        fast=fast[: len(sb3)],
        logs=REFERENCE_LOGS,
        level=CONVERGENCE_LEVEL,
        fig3=PAPER_FIG3,
        published=PUBLISHED,
    )


#: Each verdict in words, for one claim and for several.
VERDICT_WORDS = {
    "holds": ("holds", "hold"),
    "partly": ("holds partly", "hold partly"),
    "does not hold": ("does not hold", "do not hold"),
    "not tested": ("not tested", "not tested"),
}


def _verdict_counts(claims: pd.DataFrame) -> list[dict[str, Any]]:
    """How many claims get each verdict, with the verdict's words for that count."""
    counts = claims["verdict"].value_counts()
    return [{"n": int(counts[v]), "words": w[int(counts[v] != 1)]} for v, w in VERDICT_WORDS.items() if v in counts]


def _sources(claims: pd.DataFrame) -> list[dict[str, Any]]:
    """How many claims come from each kind of source."""
    from invland_lib.report.claims import SOURCE_KINDS

    kinds = claims["source_kind"].value_counts()
    return [{"n": int(kinds.get(k, 0)), "kind": k} for k in SOURCE_KINDS]


#: The paper's two stated conclusions (docs/reference.md §8.3), which the claims line names apart.
CONCLUSIONS = ("velocity_dominant", "low_angles_robust")


def _claims(claims: pd.DataFrame, profile: str, others: Mapping[str, pd.DataFrame] | None = None) -> str:
    return _sentence("readme_claims", **claims_values(claims, profile, others))


def claims_values(
    claims: pd.DataFrame, profile: str, others: Mapping[str, pd.DataFrame] | None = None
) -> dict[str, Any]:
    """What the claims line says: the claims' sources, their verdicts over training seeds
    (:func:`~invland_lib.report.claims.seed_headline`), the chosen seed's verdict counts and the
    claims that do not hold, the paper's two conclusions under each preset (``others``: preset -> its
    claims table) and the readings of the authors' data that pull against the text."""
    from invland_lib.report.claims import CHOSEN_SEED_RULE, SWEEP_CLAIMS, seed_headline, tensions

    tables = {"paper": claims, **dict(others or {})}
    conclusions = []
    for preset, t in tables.items():
        by = t.set_index("id")
        items = [
            {"id": c, "reading": by.loc[c, "over_seeds"] or by.loc[c, "verdict"]}
            for c in CONCLUSIONS
            if c in by.index and "over_seeds" in by.columns
        ]
        if items:
            conclusions.append({"preset": preset, "readings": items})
    return {
        "profile": profile,
        "n": len(claims),
        "sources": _sources(claims) if "source_kind" in claims.columns else [],
        "head": seed_headline(claims),
        "n_sweep_claims": len(SWEEP_CLAIMS),
        "chosen_rule": CHOSEN_SEED_RULE,
        "counts": _verdict_counts(claims),
        "failing": claims.loc[claims["verdict"] == "does not hold", "id"].tolist(),
        "conclusions": conclusions,
        "pulls": sorted({t["claim"] for t in tensions(claims)}) if "source" in claims.columns else [],
    }


def _transfer(s: Mapping[str, float]) -> str:
    return _sentence("readme_transfer", **transfer_values(s))


def transfer_values(s: Mapping[str, float]) -> dict[str, Any]:
    """What the transfer line says, from the summary's ``twin.*`` figures: whether the twin was
    flown, its trials per condition, whether most of its failures are body contacts (which the
    paper's real flights did not have, Sec. III-B), and its latency sweep."""
    n = int(s.get("twin.sweep.n", 0))
    sweep = [
        {k: s[f"twin.sweep.{i}.{k}"] for k in ("latency_ms", "four_leg_rate", "body_contact_share_of_failures")}
        for i in range(n)
    ]
    measured = "twin.n_trials" in s
    body = s["twin.body_contact_share_of_failures"] if measured else math.nan
    return {
        "s": s,
        "measured": measured,
        "per_condition": s["twin.n_trials"] / max(s["twin.n_conditions"], 1) if measured else math.nan,
        # The paper's flights: failures were two-leg contacts "without body or propeller collisions" (Sec. III-B).
        "mostly_body": math.isfinite(body) and body > 0.5,
        "sweep": sweep,
        "mostly_body_everywhere": all(
            r["body_contact_share_of_failures"] > 0.5
            for r in sweep
            if math.isfinite(r["body_contact_share_of_failures"])
        ),
    }


def robustness_values(s: Mapping[str, float]) -> dict[str, Any] | None:
    """The summary's pooled DR-minus-no-DR rows (``robust.<study>.*``) as the ``robustness`` sentence
    takes them (:func:`~invland_lib.experiments.robustness.effect_values`, the verdict recomputed from the
    interval), or None when the summary has none."""
    from invland_lib.experiments.robustness import EFFECT_NUMBERS, dr_verdict, effect_values

    if "robust.noise.effect" not in s:
        return None

    def one(name: str) -> dict[str, Any]:
        row = {key: s[f"robust.{name}.{key}"] for key in EFFECT_NUMBERS}
        row["verdict"] = dr_verdict(row["effect"], row["ci_low"], row["ci_high"])
        return effect_values(row)

    return {"noise": one("noise"), "mismatch": one("mismatch"), "worst": []}


def _robustness(s: Mapping[str, float]) -> str:
    values = robustness_values(s)
    if values is None:
        # a summary from before the no-DR arm had every seed names no direction
        return _sentence("readme_robustness", measured=False, old="robust.noise.dr_minus_no_dr" in s)
    return _sentence("readme_robustness", measured=True, effects=_sentence("robustness", **values))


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


def _speed(data: Path, s: Mapping[str, float], prov: Mapping[str, Any], profile: str) -> str:
    """The speed table: what ``make bench`` measured (``bench_pipeline``, ``bench_sim``,
    ``bench_sac``), every speed target beside its goal and the last run's wall time."""
    data = Path(data)
    benches: dict[str, Any] = {}
    stamps: dict[str, str] = {}
    for name, short in (("bench_pipeline.parquet", "pipeline"), ("bench_sim.parquet", "sim")):
        path = data / name
        if path.is_file():
            benches[short], table_prov = read_table(path)
            st = _stamp(table_prov)
            dirty = ", uncommitted changes" if st["dirty"] else ""
            stamps[short] = f"`data/{name}` (commit `{st['commit']}`{dirty}, {st['date']})"
    rows = [
        {**r, "shown": _fmt_speed(r["measured"], r["unit"]) if r["met"] is not None else "",
         "goal_shown": _fmt_speed(r["goal"], r["unit"])}
        for r in speed_targets(data).to_dict("records")
    ]  # fmt: skip
    sac_path = data / "bench_sac.parquet"
    sac = pd.read_parquet(sac_path).iloc[0].to_dict() if sac_path.is_file() else {}
    return _sentence(
        "readme_speed",
        p=benches.get("pipeline"),
        m=benches.get("sim"),
        stamps=stamps,
        machinery=next((r for r in rows if r["source"] == "bench_sim.parquet" and r["met"] is not None), None),
        measured=[r for r in rows if r["met"] is not None and r["source"] != "bench_sim.parquet"],
        unmeasured=[r for r in rows if r["met"] is None and r["why_not"]],
        sac=sac if "ratio_bound_free_update" in sac else None,
        wall="time.total_s" in s,
        s=s,
        profile=profile,
        cores=prov.get("host", {}).get("cpus", "?"),
    )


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
        f"<!-- Generated by `make results` (invland_lib/report/readme.py) from data/summary_{profile}.parquet, "
        f"data/claims[_authors_gazebo]_{profile}.parquet and data/bench_*.parquet: edit those, not this block. -->\n"
        + _sentence("readme_head", profile=profile, stamp=_stamp(prov))
    )
    parts = [head, "", _claims(claims, profile, others), _transfer(s), _robustness(s), ""]
    parts += [_figures(s, prov), _speed(data, s, prov, profile)]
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
    from invland_lib.report.claims import CHOSEN_SEED_RULE

    data = Path(data)
    s, prov, claims = _summary_and_claims(data, profile)
    lead = _sentence(
        "claims_lead",
        s=s,
        profile=profile,
        stamp=_stamp(prov),
        n=len(claims),
        sources=_sources(claims),
        counts=_verdict_counts(claims),
        chosen_rule=CHOSEN_SEED_RULE,
    )
    lines = [
        f"<!-- Generated by `make results` (invland_lib/report/readme.py) from data/claims_{profile}.parquet and "
        f"data/summary_{profile}.parquet: edit those, not this block. -->",
        lead,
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
