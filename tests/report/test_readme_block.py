"""README's "What was measured" block is generated from committed tables, and must agree with them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from synthetic import sweep_trials

from invland_lib.eval.sweep import landing_rates
from invland_lib.provenance import code_digest, provenance, read_parquet_provenance, write_parquet_atomic
from invland_lib.report import claims as claims_module
from invland_lib.report import summary as tables

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def results():
    from invland_lib.report import readme

    return readme


# ------------------------------------------------------------------------------ the committed README
def test_readme_block_agrees_with_the_committed_tables(results):
    profile, body = results.readme_block((REPO / "README.md").read_text())
    for name in (f"summary_{profile}.parquet", f"claims_{profile}.parquet"):
        prov = read_parquet_provenance(REPO / "data" / name)
        assert prov is not None and len(prov["code_digest"]) == 16, name
    problems = results.check_readme(REPO / "README.md", REPO / "data")
    assert problems == [], "\n".join(problems) + "\nrun `make results` after `make reproduce` or `make bench`"
    assert results.numbers(body) == results.numbers(results.render_block(REPO / "data", profile))


def test_readme_first_screen_holds_the_generated_quickstart_and_claims_tables(results):
    """What it is, the demo map and clip, the quickstart table and the claims table, in about 60 lines."""
    text = (REPO / "README.md").read_text()
    lines = text.splitlines()
    end = next(i for i, ln in enumerate(lines) if ln == results.CL_END)
    assert end < 65, f"the claims table ends on line {end + 1}"
    first = "\n".join(lines[: end + 1])
    assert "figures/demo/landing_rates.png" in first and "figures/demo/landing.gif" in first
    assert results.QS_BEGIN in first and "| claim | source | paper | here | verdict |" in first
    profile, _ = results.readme_block(text)
    claims = pd.read_parquet(REPO / "data" / f"claims_{profile}.parquet")
    assert results.claims_block(text) == results.render_claims(REPO / "data", profile)
    rows = [ln for ln in results.claims_block(text).splitlines() if ln.startswith("| ") and "---" not in ln][1:]
    assert len(rows) == len(claims)
    for row, r in zip(rows, claims.to_dict("records")):
        cells = [c.strip() for c in row.strip("|").split(" | ")]
        assert cells[1] == r["source_kind"] and cells[4].split(" (")[0] == r["verdict"]
    assert "[docs/pipeline.md](docs/pipeline.md)" in text and "### The pipeline" not in text


def test_a_claims_table_changed_by_hand_is_caught(results, tmp_path):
    text = (REPO / "README.md").read_text()
    block = results.claims_block(text)
    row = next(ln for ln in block.splitlines() if "| does not hold" in ln)
    readme = tmp_path / "README.md"
    readme.write_text(text.replace(row, row.replace("| does not hold", "| holds")))
    problems = results.check_readme(readme, REPO / "data")
    assert problems and "claims table differs" in problems[0]


def test_a_long_measured_text_is_cut_for_the_readme(results):
    tau = "0.230 s (landing sweep); end of training 0.226-0.230 s (mean 0.228, 2 runs); more text, more"
    assert results._short(tau) == "0.230 s (landing sweep) …"
    long = (
        "PGPE 1.4% (SAC 1376 / 96390 rollouts, from 30 measured runs, most at the episode cap, "
        + "x" * 40
        + ") over 21x17"
    )
    assert results._short(long) == "PGPE 1.4% over 21x17"
    assert results._short("a | b") == "a \\| b"


def test_a_number_changed_by_hand_is_caught(results, tmp_path):
    text = (REPO / "README.md").read_text()
    profile, body = results.readme_block(text)
    line = next(ln for ln in body.splitlines() if ln.startswith("| scripted baseline"))
    number = results.numbers(line)[-1]  # the share of cells where the learned policy is at least as good
    tampered = line[::-1].replace(number[::-1], str(int(number) - 1)[::-1], 1)[::-1]
    readme = tmp_path / "README.md"
    readme.write_text(text.replace(line, tampered))
    problems = results.check_readme(readme, REPO / "data")
    assert problems and f"README says {int(number) - 1}, the tables give {number}" in problems[0]


# ------------------------------------------------------------------------------ summary from tables
def table_rows(text: str) -> dict[str, list[str]]:
    """The Markdown table rows of a block: first cell -> the other cells (the last such row wins)."""
    out = {}
    for line in text.splitlines():
        if line.startswith("| ") and not line.startswith("|---"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            out[cells[0]] = cells[1:]
    return out


def _trials(counts_four: list[int], counts_two: list[int], n: int) -> pd.DataFrame:
    return sweep_trials([(1.5, 30.0), (1.5, 90.0), (3.5, 30.0), (3.5, 90.0)], counts_four, counts_two, n)


@pytest.fixture
def data(tmp_path):
    """A data directory with every table write_summary needs, for a 2 x 2 grid of 4 trials."""
    rng = np.random.default_rng(0)
    n = 3000
    logs = pd.concat(
        [
            pd.DataFrame(
                {
                    "seed": s,
                    "episode": np.arange(1, n + 1),
                    "reward": np.clip(np.linspace(0.0, 1.0, n) + rng.normal(0, 0.05, n), 0, 1),
                    "triggered": True,
                    "tau_trg_s": 0.225,
                    "my_nmm": 7.95,
                }
            )
            for s in (0, 1)
        ],
        ignore_index=True,
    )
    prov = provenance({"training_config": {"name": "quick"}}, [0, 1])
    write_parquet_atomic(tables.reward_convergence_table(logs), tmp_path / "reward_convergence_quick.parquet", prov)
    learned = _trials([4, 2, 0, 1], [0, 1, 3, 2], 4)  # rates 1, 0.5, 0, 0.25; 9 failures, 6 two-leg
    scripted = _trials([2, 2, 1, 0], [0, 0, 0, 0], 4)  # rates 0.5, 0.5, 0.25, 0
    sweep_prov = provenance({"domain_randomization": True}, [0])
    write_parquet_atomic(learned, tmp_path / "landing_trials_quick.parquet", sweep_prov)
    write_parquet_atomic(landing_rates(learned), tmp_path / "landing_rates_quick.parquet", sweep_prov)
    scripted_prov = provenance(
        {"domain_randomization": True}, [0], policy_describe={"tau_trigger_s": 0.2, "my_nmm": 8.0}
    )
    write_parquet_atomic(landing_rates(scripted), tmp_path / "landing_rates_scripted_quick.parquet", scripted_prov)
    timings = {"total_s": 600.0, "train_s": 300.0, "steps": 16, "steps_run": 9, "train_steps_run": 3}
    (tmp_path / "reproduce_timings_quick.json").write_text(json.dumps({"timings": timings, "provenance": prov}))
    claims = claims_module.claims(tables.measure_from_data(tmp_path, "quick"))
    write_parquet_atomic(claims, tmp_path / "claims_quick.parquet", provenance(kind="claims"))
    return tmp_path


def test_summary_values_come_from_the_tables(results, data):
    path = results.write_summary(data, "quick")
    values, prov = results.read_table(path)
    assert prov["code_digest"] == code_digest() and prov["kind"] == "summary"
    assert prov["config"]["inputs"]  # the hashes of the tables it was made from
    assert values["map.mean"] == pytest.approx((1 + 0.5 + 0 + 0.25) / 4)
    assert values["map.median"] == pytest.approx(0.375)
    assert values["map.two_leg_share_of_failures"] == pytest.approx(6 / 9)
    assert values["scripted.mean"] == pytest.approx(0.3125)
    assert values["scripted.share_cells_learned_at_least_as_good"] == pytest.approx(0.75)
    assert values["scripted.tau_trigger_s"] == 0.2 and values["scripted.my_nmm"] == 8.0
    assert values["conv.n_seeds"] == 2 and values["conv.seed1.final_tau_trg_s"] == pytest.approx(0.225)
    assert "twin.n_trials" not in values and "robust.noise.effect" not in values
    # The block's numbers are the summary's, as the template formats them, one table row per figure.
    rows = table_rows(results.render_block(data, "quick"))
    assert rows["scripted baseline (trigger at tau <= 0.20 s, 8 N mm), four-leg rate"][1] == (
        f"{100 * values['scripted.mean']:.0f}%; the chosen policy does at least as well in "
        f"{100 * values['scripted.share_cells_learned_at_least_as_good']:.0f}% of the cells"
    )
    assert rows["two-leg contacts, share of the failures"][1] == f"{100 * values['map.two_leg_share_of_failures']:.0f}%"
    assert rows["four-leg rate, grid mean"][1:] == [f"{values['map.mean']:.2f}", "0.65 (about; authors' data)"]
    assert rows["four-leg rate, grid median"][1] == f"{values['map.median']:.2f}"
    assert not any(k.startswith("FastSAC training") for k in rows)  # no bench table
    assert values["time.total_s"] == 600.0 and values["time.steps_run"] == 9.0 and values["time.train_steps_run"] == 3.0
    assert rows["the last `make reproduce PROFILE=quick`"][0] == (
        "10.0 minutes on 2 cores, running 9 of its 16 steps; training, with the steps beside it, 5.0 minutes"
    ) or rows["the last `make reproduce PROFILE=quick`"][0].startswith("10.0 minutes on")


def test_the_block_round_trips_through_the_readme(results, data, tmp_path):
    results.write_summary(data, "quick")
    readme = tmp_path / "README.md"
    readme.write_text(
        "# t\n\n## What was measured\n\n<!-- results:begin profile=quick -->\nold\n<!-- results:end -->\n\nrest\n"
    )
    results.write_readme_block(readme, data, "auto")
    assert results.check_readme(readme, data) == []
    text = readme.read_text()
    assert text.startswith("# t\n") and text.endswith("<!-- results:end -->\n\nrest\n") and "\nold\n" not in text
    with pytest.raises(results.ResultsError, match="markers"):
        results.replace_block("no block here", "quick", "x")


def test_bench_figures_come_from_the_bench_table(results, data):
    results.write_summary(data, "quick")
    figures = {
        "episodes": 3000.0,
        "fast_sac.steps_per_s": 719.0,
        "fast_sac.wall_s": 85.0,
        "sb3.steps_per_s": 157.0,
        "sb3.wall_s": 350.0,
        "sweep.episodes": 10710.0,
        "sweep.wall_s": 70.0,
        "sweep.workers": 2.0,
    }
    frame = pd.DataFrame({"key": list(figures), "value": list(figures.values())})
    write_parquet_atomic(frame, data / "bench_pipeline.parquet", provenance(kind="bench_pipeline"))
    rows = table_rows(results.render_block(data, "quick"))
    # each figure of the bench table, and SB3's wall time over FastSAC's (350 / 85 = 4.1)
    speed = rows["FastSAC training (authors' settings, one gradient step per env step)"][0]
    assert (
        speed
        == "719 env steps/s against 157 for plain SB3 SAC (4.1x): 3000 episodes in 85 s against 350 s for the same seed"
    )
    assert rows["the full 10,710-landing sweep"][0] == "70 s on 2 workers"
    sim = {"machinery_cost_ratio": 1.27, "machinery_cost_ratio_min": 1.1, "machinery_cost_ratio_max": 1.5}
    sim.update(repeats=3.0, sim_episodes_per_s=101.0)
    frame_sim = pd.DataFrame({"key": list(sim), "value": list(sim.values())})
    write_parquet_atomic(frame_sim, data / "bench_sim.parquet", provenance(kind="bench_sim"))
    with pytest.raises(results.ResultsError, match="bench_sim.parquet has no figure 'env_episodes_per_s'"):
        results.render_block(data, "quick")
    sim["env_episodes_per_s"] = 80.0
    frame_sim = pd.DataFrame({"key": list(sim), "value": list(sim.values())})
    write_parquet_atomic(frame_sim, data / "bench_sim.parquet", provenance(kind="bench_sim"))
    rows = table_rows(results.render_block(data, "quick"))
    machinery = rows["the episode machinery over raw `mj_step` on the same states"]
    assert machinery[:2] == ["1.27x (median of 3 interleaved runs, 1.10-1.50x)", "<= 1.30x: met"]
    assert (
        rows["scripted landings per second on one core"][0]
        == "101 (80 as Gymnasium episodes with a policy in the loop)"
    )
    write_parquet_atomic(frame, data / "bench_pipeline.parquet")  # no provenance: refused
    with pytest.raises(results.ResultsError, match="no provenance"):
        results.render_block(data, "quick")


def test_learned_and_scripted_maps_must_cover_the_same_cells(results):
    a = pd.DataFrame({"v_mps": [1.5, 2.0], "phi_deg": [30.0, 30.0], "four_leg_rate": [1.0, 0.0]})
    b = pd.DataFrame({"v_mps": [1.5, 2.5], "phi_deg": [30.0, 30.0], "four_leg_rate": [0.0, 0.0]})
    with pytest.raises(results.ResultsError, match="different"):
        tables.cells_at_least_as_good(a, b)


def test_the_robustness_line_comes_from_the_effects_table(results, data):
    """The summary keeps the pooled rows of robustness_effects_<profile>.parquet; the README states a
    direction only where the interval excludes 0, with the seeds' own rates beside it."""
    from invland_lib.experiments.robustness import EFFECT_COLUMNS

    base = {"perturbed": True, "dr_rate": 0.7, "no_dr_rate": 0.6, "n_seeds_dr": 2, "n_seeds_no_dr": 2,
            "n_approaches": 100, "n_resamples": 2000, "offset": float("nan"), "parameter": "pooled"}  # fmt: skip
    rows = [
        base | {"study": "noise", "effect": 0.05, "ci_low": -0.01, "ci_high": 0.11, "verdict": "no difference resolved",
                "dr_seed_min": 0.68, "dr_seed_max": 0.74, "no_dr_seed_min": 0.61, "no_dr_seed_max": 0.66},
        base | {"study": "mismatch", "effect": -0.04, "ci_low": -0.07, "ci_high": -0.01, "verdict": "DR worse",
                "dr_seed_min": 0.70, "dr_seed_max": 0.71, "no_dr_seed_min": 0.72, "no_dr_seed_max": 0.77},
    ]  # fmt: skip
    effects = pd.DataFrame(rows, columns=EFFECT_COLUMNS)
    write_parquet_atomic(effects, data / "robustness_effects_quick.parquet", provenance(kind="robustness"))
    values, _ = results.read_table(results.write_summary(data, "quick"))
    assert values["robust.noise.effect"] == 0.05 and values["robust.mismatch.ci_high"] == -0.01
    given = results.robustness_values(values)
    noise, mismatch = given["noise"], given["mismatch"]
    # the verdict is recomputed from the interval: a direction only where it excludes 0
    assert noise["verdict"] == "no difference resolved" and mismatch["verdict"] == "DR worse"
    assert noise["spread"] == pytest.approx(0.06) and noise["spread_larger"]  # 0.74 - 0.68 > 0.05
    assert mismatch["spread"] == pytest.approx(0.05) and mismatch["spread_larger"]
    assert noise["n_seeds_dr"] == 2 and noise["n_approaches"] == 100 and not noise["one_seed"]
    line = next(ln for ln in results.render_block(data, "quick").splitlines() if ln.startswith("- **Robustness**"))
    assert "+0.050 (95 % interval -0.010 to +0.110)" in line and "-0.040 (95 % interval -0.070 to -0.010)" in line
    assert "DR better" not in line
    # A summary from before the seed-level comparison states no direction.
    old = {"robust.noise.dr_minus_no_dr": 0.105, "robust.noise.half_width": 0.069}
    assert results.robustness_values(old) is None and "no direction is stated" in results._robustness(old)


# ------------------------------------------------------------------------------ speed targets
def _key_value(path: Path, values: dict[str, float], kind: str) -> None:
    frame = pd.DataFrame({"key": list(values), "value": list(values.values())})
    write_parquet_atomic(frame, path, provenance(kind=kind))


def test_speed_targets_are_judged_at_their_goals(results, tmp_path):
    """Each target is met at its goal and not just past it; a table not yet written is "not measured"."""
    t = results.speed_targets(tmp_path)
    assert len(t) == len(results.SPEED_TARGETS) and t["met"].isna().all()
    bench = pd.DataFrame([{"mode": "batched", "ratio_best": 3.0, "n_seeds": 5}])
    write_parquet_atomic(bench, tmp_path / "bench_sac.parquet", provenance(kind="bench_sac"))
    _key_value(tmp_path / "bench_sim.parquet", {"machinery_cost_ratio": 1.301}, "bench_sim")
    _key_value(tmp_path / "summary_quick.parquet", {"time.total_s": 180.0}, "summary")
    _key_value(tmp_path / "summary_paper.parquet", {"time.total_s": 481.0, "time.train_s": 239.0}, "summary")
    t = results.speed_targets(tmp_path).set_index("source")
    got = {(r.source, r.field): (r.measured, r.met) for r in t.reset_index().itertuples()}
    assert got[("bench_sac.parquet", "ratio_best")] == (3.0, True)
    assert got[("bench_sim.parquet", "machinery_cost_ratio")] == (1.301, False)
    assert got[("summary_quick.parquet", "time.total_s")] == (180.0, True)
    assert got[("summary_paper.parquet", "time.total_s")] == (481.0, False)
    assert got[("summary_paper.parquet", "time.train_s")] == (239.0, True)
    rows = table_rows(results._speed(tmp_path, {}, {}, "quick"))
    # 1.301 shown at two digits, still judged exactly
    assert rows["the episode machinery over raw `mj_step` on the same states"][1] == "<= 1.30x: not met"
    assert rows["make reproduce PROFILE=paper (both presets)"][:2] == ["8.0 min", "<= 8.0 min: not met"]
    assert rows["make reproduce, quick profile (both presets)"][:2] == ["3.0 min", "<= 3.0 min: met"]
    # A run that reused steps does not time the pipeline: its wall times are not judged.
    partial = {"time.total_s": 300.0, "time.train_s": 0.0, "time.steps": 34.0, "time.steps_run": 22.0}
    _key_value(tmp_path / "summary_paper.parquet", partial, "summary")
    paper = results.speed_targets(tmp_path)
    paper = paper[paper["source"] == "summary_paper.parquet"]
    assert paper["met"].isna().all() and (paper["why_not"] == "the last run reused 12 of its 34 steps").all()
    rows = table_rows(results._speed(tmp_path, {}, {}, "quick"))
    assert (
        rows["make reproduce PROFILE=paper (both presets)"][0]
        == "not measured (the last run reused 12 of its 34 steps)"
    )
    assert sum(r[0] == "not measured (the last run reused 12 of its 34 steps)" for r in rows.values()) == 2


def test_the_batched_step_split_in_the_readme_comes_from_bench_sac(results, tmp_path):
    row = {"mode": "batched", "ratio_best": 1.6, "n_seeds": 5, "env_ms_per_seed_step": 0.287,
           "update_ms_batched": 1.506, "update_ms_single": 0.561, "other_ms_per_seed_step": 0.04,
           "ratio_bound_free_update": 3.09}  # fmt: skip
    write_parquet_atomic(pd.DataFrame([row]), tmp_path / "bench_sac.parquet", provenance(kind="bench_sac"))
    rows = table_rows(results._speed(tmp_path, {}, {}, "quick"))
    batched = next(v for k, v in rows.items() if k.startswith("batched training"))
    assert batched[:2] == ["1.60x", ">= 3.00x: not met"]
    split = rows["where a batched training step's time goes"][0]
    assert all(x in split for x in ("5 x 0.287 ms", "update 1.506 ms", "alone 0.561 ms", "5 x 0.040 ms", "give 3.09x"))


def test_the_committed_speed_table_is_in_the_readme(results):
    profile, _ = results.readme_block((REPO / "README.md").read_text())
    s, prov, _ = results._summary_and_claims(REPO / "data", profile)
    table = results._speed(REPO / "data", s, prov, profile)
    assert table.count("\n| ") >= 6 and table in (REPO / "README.md").read_text()


def test_the_trends_over_training_seeds_come_from_the_seed_table(results, data):
    from invland_lib.report.fidelity import seed_trends

    cells = pd.DataFrame({"v_mps": [1.5, 1.5, 3.0, 3.0], "phi_deg": [30.0, 60.0] * 2, "n": 20})
    runs = [
        (
            preset,
            s,
            s == 0,
            cells.assign(four_leg_rate=r, two_leg_rate=0.0, mean_tau_trg_s=0.23, std_tau_trg_landed_s=0.003),
        )
        for preset, rs in (("paper", ([0.6, 0.3, 0.8, 0.9], [1.0, 1.0, 1.0, 0.0])), ("authors_gazebo", ([0.5] * 4,)))
        for s, r in enumerate(rs)
    ]
    write_parquet_atomic(seed_trends(runs), data / "seed_trends_quick.parquet", provenance(kind="seed_trends"))
    values, _ = results.read_table(results.write_summary(data, "quick"))
    assert values["seeds.paper.n"] == 2 and values["seeds.authors_gazebo.n"] == 1
    assert values["seeds.paper.mean_four_leg_rate.min"] == pytest.approx(0.65)
    assert values["seeds.paper.all_or_nothing_share.max"] == 1.0
    assert values["seeds.paper.mean_four_leg_rate.max"] == pytest.approx(0.75)
    assert (
        values["seeds.authors_gazebo.mean_four_leg_rate.min"] == values["seeds.authors_gazebo.mean_four_leg_rate.max"]
    )
    assert values["seeds.paper.chosen_seed"] == 0 and values["seeds.authors_gazebo.chosen_seed"] == 0
    body = results.render_block(data, "quick")
    rows = table_rows(body)  # the paper preset's rows (the authors_gazebo map is not in this data)
    assert rows["four-leg rate, grid mean"][0] == "0.65-0.75" and rows["cells exactly 0 or 1"][0] == "0%-100%"
    assert "| `paper` preset | every seed | the chosen seed (0) |" in body


def test_the_claims_line_leads_with_the_seeds_and_names_sources_and_conclusions(results, data):
    """Over seeds first, then the chosen seed with the rule that chose it; no hypothetical recount."""
    from invland_lib.report.claims import seed_verdicts, with_over_seeds

    results.write_summary(data, "quick")
    rates = pd.read_parquet(data / "landing_rates_quick.parquet")
    all_land = rates.assign(four_leg_rate=1.0, two_leg_rate=0.0)
    verdicts = seed_verdicts([(0, True, rates, None), (1, False, all_land, None)])
    claims = with_over_seeds(claims_module.claims(tables.measure_from_data(data, "quick")), verdicts)
    write_parquet_atomic(claims, data / "claims_quick.parquet", provenance(kind="claims"))
    authors = with_over_seeds(claims_module.claims(tables.sweep_measures(all_land)), verdicts.iloc[:0])
    write_parquet_atomic(authors, data / "claims_authors_gazebo_quick.parquet", provenance(kind="claims"))
    values = results.claims_values(claims, "quick", {"authors_gazebo": authors})
    kinds = claims["source_kind"].value_counts()
    assert values["sources"] == [{"n": int(kinds[k]), "kind": k} for k in claims_module.SOURCE_KINDS]
    assert values["head"] == claims_module.seed_headline(claims)
    assert values["head"]["claims"] == 11 and values["head"]["n_seeds"] == 2
    assert sum(c["n"] for c in values["counts"]) == len(claims)
    assert values["failing"] == claims.loc[claims.verdict == "does not hold", "id"].tolist()
    over = claims.set_index("id")["over_seeds"]
    paper, gazebo = values["conclusions"]
    assert paper["preset"] == "paper" and paper["readings"][0] == {
        "id": "velocity_dominant",
        "reading": over["velocity_dominant"],
    }
    # no seeds judged under authors_gazebo: its conclusions carry the chosen seed's verdict
    assert gazebo["readings"][0]["reading"] == "not tested"  # constant rates: no rank correlation
    assert values["pulls"] == ["phi30", "slow_shallow"]
    line = next(ln for ln in results.render_block(data, "quick").splitlines() if ln.startswith("- **Claims**"))
    head = values["head"]
    seeds_at = line.index(f"of the 11 claims judged for every seed, {head['every']} hold for every seed")
    assert seeds_at < line.index("The chosen seed (the seed with the highest final training reward)")
    # an old recount table in data/ is not read
    pd.DataFrame({"loss": [0.1]}).to_parquet(data / "fidelity_whatif_quick.parquet")
    body = results.render_block(data, "quick")
    assert "lost at random" not in body and "Recount" not in body and "whatif" not in body


def test_the_transfer_line_calls_the_twin_simulated_and_gives_its_latency_sweep(results):
    s = {
        "twin.n_trials": 114.0,
        "twin.n_conditions": 38.0,
        "twin.four_leg_rate": 0.32,
        "twin.sim_four_leg_rate": 0.71,
        "twin.correlation": 0.63,
        "twin.body_contact_share_of_failures": 0.87,
    }
    values = results.transfer_values(s)
    assert values["measured"] and values["per_condition"] == 3.0 and values["mostly_body"] and values["sweep"] == []
    line = results._transfer(s)
    assert line.startswith("- **Transfer** (a simulated hardware twin, `invland_lib.experiments.twin`, not real")
    assert "3 trials at each of 38 feasible conditions): 32% four-leg landings against 71%" in line
    sweep = {
        "twin.sweep.n": 2.0,
        "twin.sweep.0.latency_ms": 0.0,
        "twin.sweep.0.four_leg_rate": 0.58,
        "twin.sweep.0.body_contact_share_of_failures": 0.54,
        "twin.sweep.1.latency_ms": 30.0,
        "twin.sweep.1.four_leg_rate": 0.0,
        "twin.sweep.1.body_contact_share_of_failures": 1.0,
    }
    values = results.transfer_values({**s, **sweep})
    assert [r["latency_ms"] for r in values["sweep"]] == [0.0, 30.0] and values["mostly_body_everywhere"]
    assert "30 ms: 0% four-leg, 100% of failures body contacts" in results._transfer({**s, **sweep})
    calm = {**s, "twin.body_contact_share_of_failures": 0.2}
    assert not results.transfer_values(calm)["mostly_body"]
    assert "20% of the twin's failures are body contacts." in results._transfer(calm)


def test_the_quickstart_table_comes_from_the_bench_and_summary_tables(results, tmp_path):
    """README's quickstart times: set-up, demo and fast tests from bench_quickstart, the profiles'
    wall times only from a run that ran every step."""
    from invland_lib.provenance import provenance, write_parquet_atomic

    def kv(name, values):
        table = pd.DataFrame({"key": list(values), "value": list(values.values())})
        write_parquet_atomic(table, tmp_path / name, provenance({}))

    assert "not measured yet" in results.render_quickstart(tmp_path)
    kv("bench_quickstart.parquet", {"setup_s": 150.0, "venv_mb": 2050.0, "demo_s": 37.4, "fast_tests_s": 250.0})
    kv("summary_quick.parquet", {"time.total_s": 556.0, "time.steps": 22.0, "time.steps_run": 22.0})
    kv("summary_paper.parquet", {"time.total_s": 1986.0, "time.steps": 34.0, "time.steps_run": 22.0})
    table = results.render_quickstart(tmp_path)
    assert "| set up | `make setup` | 2.5 min, a 2.0 GB `.venv` |" in table
    assert "| `make demo` | 37 s |" in table and "| `make test` | 4.2 min |" in table
    assert "profile quick | `make reproduce` | 9.3 min |" in table
    paper = "not measured yet (its last run, 33.1 min, reused 12 of its 34 steps)"
    assert f"profile paper | `make reproduce PROFILE=paper` | {paper} |" in table
    cores = read_parquet_provenance(tmp_path / "bench_quickstart.parquet")["host"]["cpus"]
    assert f"On {cores} cores; the times come from" in table  # the bench's host
    # the workflow's own timings record, when present, is read before the summary
    (tmp_path / "reproduce_timings_paper.json").write_text(
        json.dumps({"timings": {"total_s": 2520.0, "steps": 34, "steps_run": 34, "train_s": 900.0}})
    )
    assert "profile paper | `make reproduce PROFILE=paper` | 42.0 min |" in results.render_quickstart(tmp_path)
    (tmp_path / "reproduce_timings_paper.json").write_text("{}")
    with pytest.raises(results.ResultsError, match="reproduce_timings_paper.json is not a timings record"):
        results.render_quickstart(tmp_path)
    (tmp_path / "reproduce_timings_paper.json").unlink()
    (tmp_path / "summary_paper.parquet").unlink()
    assert "profile paper | `make reproduce PROFILE=paper` | not measured yet |" in results.render_quickstart(tmp_path)
    readme = tmp_path / "README.md"
    readme.write_text(f"x\n{results.QS_BEGIN}\nold\n{results.QS_END}\ny\n")
    assert results.quickstart_block(results.replace_quickstart(readme.read_text(), table)) == table


def test_auto_picks_the_profile_summarised_last(results, tmp_path):
    from invland_lib.provenance import write_parquet_atomic

    assert results.choose_profile(tmp_path) == "quick"
    for name, date in (("paper", "2026-12-17T00:00:00Z"), ("quick", "2026-12-18T00:00:00Z")):
        write_parquet_atomic(
            pd.DataFrame({"key": ["x"], "value": [1.0]}), tmp_path / f"summary_{name}.parquet", {"date_utc": date}
        )
    assert results.choose_profile(tmp_path) == "quick" and results.choose_profile(tmp_path, "paper") == "paper"
