"""The notebooks' tables from the workflow's steps (invland_lib.pipeline.steps) on tiny inputs, and
every notebook run end to end on them with papermill (the notebooks are views: they read and draw).

Kernel choice: the tests do not rely on whatever ``python3`` kernel happens to be installed. A
module fixture writes a kernelspec named ``invland-test`` into a temporary directory, with
``argv[0] = sys.executable``, and puts that directory first on ``JUPYTER_PATH``; every notebook
runs with ``kernel_name="invland-test"``, so it runs in exactly the interpreter running pytest
(the project's venv), with ``cwd`` = the repository root.

Inputs are made here, so nothing outside the temporary directory is needed: a fake two-seed
training log (600 episodes each), an untrained [12, 12] SB3 SAC policy saved without training
(it never triggers: a useful edge case for the NaN paths), 2 x 2 sweep cells with 2 trials each. The
steps read a tiny profile (``TINY``, patched into ``pipeline.load_profile``).
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

papermill = pytest.importorskip("papermill")
from papermill.exceptions import PapermillExecutionError  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
NOTEBOOKS = REPO / "notebooks"
KERNEL = "invland-test"
PROFILE = "quick"

pytestmark = pytest.mark.slow


# ------------------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def kernel(tmp_path_factory):
    """A kernelspec pointing at this interpreter, found through JUPYTER_PATH."""
    root = tmp_path_factory.mktemp("jupyter")
    spec_dir = root / "kernels" / KERNEL
    spec_dir.mkdir(parents=True)
    (spec_dir / "kernel.json").write_text(
        json.dumps(
            {
                "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
                "display_name": "invland tests",
                "language": "python",
            }
        )
    )
    mp = pytest.MonkeyPatch()
    paths = [str(root)] + [p for p in os.environ.get("JUPYTER_PATH", "").split(os.pathsep) if p]
    mp.setenv("JUPYTER_PATH", os.pathsep.join(paths))
    from jupyter_client.kernelspec import KernelSpecManager

    spec = KernelSpecManager().get_kernel_spec(KERNEL)
    assert spec.argv[0] == sys.executable
    yield KERNEL
    mp.undo()


@pytest.fixture(scope="module")
def work(tmp_path_factory):
    root = tmp_path_factory.mktemp("nb")
    dirs = {name: root / name for name in ("data", "figures", "reports", "out")}
    for d in dirs.values():
        d.mkdir()
    dirs["root"] = root
    return dirs


@pytest.fixture(scope="module")
def runs_dir(work):
    """Two fake training runs, seed_0/ and seed_1/, of 600 episodes each."""
    from invland_lib.learn.training import LOG_COLUMNS
    from invland_lib.provenance import provenance, write_parquet_atomic

    rng = np.random.default_rng(0)
    n = 600
    for seed in (0, 1):
        ep = np.arange(1, n + 1)
        reward = np.clip(0.9 / (1 + np.exp(-(ep - 250 - 50 * seed) / 60)) + rng.normal(0, 0.05, n), 0, 1)
        triggered = rng.random(n) < 0.9
        four = triggered & (rng.random(n) < reward)
        df = pd.DataFrame(
            {
                "episode": ep,
                "steps": 17,
                "total_steps": 17 * ep,
                "reward": reward,
                "r_d": 0.5,
                "r_tau": 0.5,
                "r_theta": 0.5,
                "r_legs": four.astype(float),
                "triggered": triggered,
                "pads_attached": 4 * four,
                "body_contact": False,
                "four_leg": four,
                "two_leg": triggered & ~four,
                "tau_trg_s": np.where(triggered, rng.uniform(0.18, 0.26, n), np.nan),
                "theta_x_trg_per_s": 3.0,
                "d_ceil_trg_m": 0.4,
                "my_nmm": np.where(triggered, rng.uniform(6.5, 8.0, n), np.nan),
                "pitch_impact_deg": 120.0,
                "v_mps": rng.uniform(1.5, 3.5, n),
                "phi_deg": rng.uniform(30, 90, n),
                "surface_angle_deg": 180.0,
                "total_mass_kg": 0.0381,
                "total_iyy": 30.46e-6,
                "end_reason": "settled",
                "wall_s": 0.01 * ep,
            }
        )
        df.insert(1, "seed", seed)
        assert list(df.columns) == LOG_COLUMNS[:1] + ["seed"] + LOG_COLUMNS[1:]
        write_parquet_atomic(
            df,
            work["root"] / "runs" / f"seed_{seed}" / "episodes.parquet",
            provenance({"name": "fake"}, [seed], kind="training_log"),
        )
    return work["root"] / "runs"


@pytest.fixture(scope="module")
def policy_path(untrained_sac):
    """An untrained SB3 SAC policy with the paper's [12, 12] ReLU network, saved as policy.zip."""
    return untrained_sac("quick", seed=0, algo="sac")[0]


def run(name: str, work, kernel: str, **params) -> Path:
    out = work["out"] / f"{name}.{len(list(work['out'].iterdir()))}.ipynb"
    papermill.execute_notebook(
        str(NOTEBOOKS / f"{name}.ipynb"),
        str(out),
        parameters=params,
        kernel_name=kernel,
        progress_bar=False,
        cwd=str(REPO),
    )
    return out


def outputs(executed: Path) -> str:
    """What an executed notebook's cells printed and displayed, as text (not its source)."""
    cells = json.loads(executed.read_text())["cells"]
    outs = [o for c in cells for o in c.get("outputs", [])]
    return "".join("".join(o.get("text", "")) + "".join(o.get("data", {}).get("text/markdown", "")) for o in outs)


def assert_figure(figures: Path, stem: str) -> None:
    from PIL import Image

    for ext in ("png", "pdf"):
        path = figures / f"{stem}.{ext}"
        assert path.is_file() and path.stat().st_size > 1000, path
    with Image.open(figures / f"{stem}.png") as im:
        assert f"profile {PROFILE}" in im.text.get("Description", "")
    assert (figures / f"{stem}.pdf").read_bytes().startswith(b"%PDF")


DIRS = lambda work: {"data_dir": str(work["data"]), "figures_dir": str(work["figures"])}  # noqa: E731
FIGS = lambda work: {"figures_dir": str(work["figures"])}  # noqa: E731
# What the steps read from the profile: tiny versions of profiles.yaml's sections.
TINY = {
    "robustness": {"n_episodes": 4},
    "per_condition": {"n_v": 2, "n_phi": 2, "runs": [0], "eval_landings": 2, "max_episodes": 1, "results": ""},
    "ablation": {"n_v": 2, "n_phi": 2, "trials": 2, "seed": 0},
    "twin": {"latencies_ms": [0, 10, 20, 30], "trials_per_condition": 1},
    "engines": {"n_v": 2, "n_phi": 2, "trials": 2, "heldout_v": [1.8], "heldout_phi": [75.0], "heldout_trials": 2},
}


def data(work, stem: str) -> str:
    """``work/data/<stem>_<profile>.<ext>`` (``stem`` with its extension)."""
    from invland_lib.pipeline.steps import profiled

    return str(work["data"] / profiled(stem, PROFILE))


@pytest.fixture(scope="module")
def tiny(work, legs_results):
    """The pipeline's steps read TINY (and the fake leg study) as the quick profile."""
    from invland_lib.pipeline import steps as pipeline

    mp = pytest.MonkeyPatch()
    mp.setattr(pipeline, "load_profile", lambda name: {**TINY, "legs": {"results": str(legs_results)}})
    yield
    mp.undo()


@pytest.fixture(scope="module")
def manifest(work, runs_dir, policy_path):
    """A train manifest of the fake runs (seeds 0 and 1 with DR, the same without; the untrained policy as
    each one's policy.zip) and the chosen policy's record."""
    import shutil

    runs = []
    for no_dr, base in ((False, runs_dir), (True, work["root"] / "runs" / "no_dr")):
        for s in (0, 1):
            (base / f"seed_{s}").mkdir(parents=True, exist_ok=True)
            shutil.copy2(policy_path, base / f"seed_{s}" / "policy.zip")
            runs.append({"seed": s, "dir": str(base / f"seed_{s}"), "no_dr": no_dr})
    path = work["root"] / "paper.trained.json"
    path.write_text(json.dumps({"runs": runs}))
    chosen = work["root"] / "paper.chosen.json"
    chosen.write_text(json.dumps({"policy": str(policy_path), "seed": 0}))
    return {"trained": str(path), "chosen": str(chosen)}


@pytest.fixture(scope="module")
def nb01(work, kernel, runs_dir, manifest):
    from invland_lib.pipeline import steps as pipeline

    pipeline.convergence(manifest["trained"], data(work, "reward_convergence.parquet"), PROFILE)
    table = data(work, "reward_convergence.parquet")
    return run(
        "01_reward_convergence", work, kernel, runs_dir=str(runs_dir), table=table, profile=PROFILE, **FIGS(work)
    )


@pytest.fixture(scope="module")
def nb03(work, kernel, policy_path):
    params = dict(
        policy=str(policy_path),
        profile=PROFILE,
        v_min=2.0,
        v_max=3.0,
        n_v=2,
        phi_min=40.0,
        phi_max=70.0,
        n_phi=2,
        trials=2,
        seed=0,
        workers=1,
        **DIRS(work),
    )
    first = run("03_landing_rates", work, kernel, **params)
    return first, params


@pytest.fixture(scope="module")
def nb04(work, kernel, nb03, manifest, tiny):
    from invland_lib.pipeline import steps as pipeline

    rates = data(work, "landing_rates.parquet")
    pipeline.experiment_comparison(rates, data(work, "experiment_comparison.parquet"), PROFILE)
    twin = {
        k: data(work, f"twin_{k}.{ext}")
        for k, ext in (("trials", "csv"), ("comparison", "parquet"), ("latency", "parquet"))
    }
    pipeline.twin(PROFILE, manifest["chosen"], rates, **twin)
    return run(
        "04_experiment_comparison",
        work,
        kernel,
        rates_path=rates,
        comparison=data(work, "experiment_comparison.parquet"),
        twin_trials=twin["trials"],
        twin_comparison=twin["comparison"],
        twin_latency=twin["latency"],
        profile=PROFILE,
        **FIGS(work),
    )


@pytest.fixture(scope="module")
def nb06(work, kernel, manifest):
    from invland_lib.pipeline import steps as pipeline

    paths = {
        "region": data(work, "policy_region.parquet"),
        "trajectories": data(work, "policy_region_trajectories.parquet"),
    }
    pipeline.policy_region(PROFILE, manifest["chosen"], **paths)
    return run("06_policy_region", work, kernel, profile=PROFILE, **paths, **FIGS(work))


@pytest.fixture(scope="module")
def legs_results(work):
    """A fake landing-gear study: results.parquet and sweep_rates.parquet, 2 gears x 2 seeds x 2 x 2 cells.

    WL lands 0.9 (seed 0) and 0.8 (seed 1) everywhere; NL lands 0.5 and 0.3, except 1.0 in the
    fast cells (V = 3.0) of both seeds, so NL leads the fast region and WL the whole grid.
    """
    from invland_lib.provenance import provenance, write_parquet_atomic

    rows, results = [], []
    for gear, seed_rates in (("NL", (0.5, 0.3)), ("WL", (0.9, 0.8))):
        for seed, base in enumerate(seed_rates):
            tid = f"sac/paper/{gear}/seed{seed}/sweep"
            results.append(
                {
                    "task_id": tid,
                    "kind": "sweep",
                    "method": "sac",
                    "preset": "paper",
                    "gear": gear,
                    "seed": seed,
                    "out_dir": "/nonexistent",
                    "status": "done",
                    "error": "",
                }
            )
            for v in (2.0, 3.0):
                for phi in (40.0, 70.0):
                    rate = 1.0 if (gear, v) == ("NL", 3.0) else base
                    rows.append(
                        {
                            "task_id": tid,
                            "preset": "paper",
                            "gear": gear,
                            "seed": seed,
                            "v_mps": v,
                            "phi_deg": phi,
                            "n": 10,
                            "four_leg_rate": rate,
                            "two_leg_rate": 1 - rate,
                        }
                    )
    spec = {
        "name": "legs_tiny",
        "description": "fake",
        "sac": {"config": "quick", "episodes": 30},
        "sweep": {"trials": 10},
    }
    prov = provenance(spec, [0, 1], kind="study", study="legs_tiny")
    root = work["root"] / "legs_tiny"
    write_parquet_atomic(pd.DataFrame(results), root / "results.parquet", prov)
    write_parquet_atomic(pd.DataFrame(rows), root / "sweep_rates.parquet", prov)
    return root / "results.parquet"


# ------------------------------------------------------------------------------ tests
def test_no_notebook_but_03_flies_trains_or_writes_a_table():
    """The notebooks are views: no cell writes a table or flies (notebook 03 may sweep once, when its
    table is missing: one library call)."""
    writes = ("write_parquet_atomic", "to_parquet", "write_trials", "to_csv")
    flies = ("run_episode", "run_ablation", "noise_trials", "mismatch_trials", "per_condition_grid", "latency_sweep")
    flies += ("runs_table", "heldout_table", "post_impact_traces", "approach_offsets(", "reach_limit(", "train_many")
    for path in sorted(NOTEBOOKS.glob("*.ipynb")):
        nb = json.loads(path.read_text())
        code = "\n".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "code")
        assert [w for w in writes + flies if w in code] == [], path.stem
        # 03's sweep, when its table is missing, is one library call (which writes its tables)
        assert code.count("sweep_tables(") == (1 if path.stem == "03_landing_rates" else 0), path.stem


def test_01_reward_convergence(nb01, work):
    assert_figure(work["figures"], f"fig3_reward_convergence_{PROFILE}")
    table = pd.read_parquet(work["data"] / f"reward_convergence_{PROFILE}.parquet")
    assert list(table["run"]) == ["0", "1", "mean", "paper"]
    assert (table["window"].dropna() == 150).all()  # 600-episode runs: a quarter of the run
    assert table.loc[table.run == "0", "episodes_to_0p8"].notna().all()
    assert table.loc[table.run == "paper", "reward_at_3000"].item() == pytest.approx(0.81)


def test_03_landing_rates_and_reuse(nb03, work, kernel):
    _, params = nb03
    for stem in (f"fig4a_landing_rates_{PROFILE}", f"fig4a_panels_{PROFILE}"):
        assert_figure(work["figures"], stem)
    trials = pd.read_parquet(work["data"] / f"landing_trials_{PROFILE}.parquet")
    rates = pd.read_parquet(work["data"] / f"landing_rates_{PROFILE}.parquet")
    assert len(trials) == 2 * 2 * 2 and len(rates) == 4
    assert rates["four_leg_rate"].between(0, 1).all()
    # Same inputs again: the sweep is skipped and the tables are left as they were.
    stamp = (work["data"] / f"landing_rates_{PROFILE}.parquet").stat().st_mtime_ns
    again = run("03_landing_rates", work, kernel, **params)
    assert "reusing" in again.read_text()
    assert (work["data"] / f"landing_rates_{PROFILE}.parquet").stat().st_mtime_ns == stamp


def test_04_experiment_comparison(nb04, work):
    assert_figure(work["figures"], f"fig4b_experiment_comparison_{PROFILE}")
    comp = pd.read_parquet(work["data"] / f"experiment_comparison_{PROFILE}.parquet")
    assert set(comp["outcome"]) == {"four_leg", "two_leg"} and len(comp) == 3
    # The policy flown once per feasible condition of the hardware twin, logged in the trial schema.
    from invland_lib.hardware.trials import load_trials

    assert_figure(work["figures"], f"fig4b_twin_{PROFILE}")
    twin = load_trials(work["data"] / f"twin_trials_{PROFILE}.csv")
    assert len(twin) == 38 and twin["source"].str.contains("hardware twin").all()
    matched = pd.read_parquet(work["data"] / f"twin_comparison_{PROFILE}.parquet")
    assert len(matched) == 38 and matched["twin_four_leg_rate"].between(0, 1).all()
    # The latency sweep (0-30 ms): the default 10 ms row is the twin trials' own, the same seeds at each.
    lat = pd.read_parquet(work["data"] / f"twin_latency_{PROFILE}.parquet")
    assert lat["latency_ms"].tolist() == [0.0, 10.0, 20.0, 30.0] and lat["default"].tolist() == [0, 1, 0, 0]
    assert (lat["n_trials"] == 38).all() and lat["sim_four_leg_rate"].between(0, 1).all()
    assert lat.loc[1, "four_leg_rate"] == pytest.approx(twin["outcome"].eq("four_leg").mean())


def test_06_policy_region(nb06, work):
    assert_figure(work["figures"], f"fig6_policy_region_{PROFILE}")
    traj = pd.read_parquet(work["data"] / f"policy_region_trajectories_{PROFILE}.parquet")
    assert set(traj["label"]) == {"2.25 m/s, 70 deg", "2.75 m/s, 40 deg", "2.5 m/s, 40 deg"}
    region = pd.read_parquet(work["data"] / f"policy_region_{PROFILE}.parquet")
    assert set(region["d_ceil_m"]) == {0.3, 0.5, 0.8} and region["p_trigger"].between(0, 1).all()


def test_07_summary_and_html(nb01, nb03, nb04, nb06, work, kernel):
    from invland_lib.pipeline import steps as pipeline
    from invland_lib.report.fidelity import seed_trends

    # Two seeds under the paper preset: the sweep of notebook 03 (chosen) and one landing every trial.
    rates_p, trials_p = (work["data"] / f"landing_{k}_{PROFILE}.parquet" for k in ("rates", "trials"))
    rates1_p, trials1_p = work["data"] / "seed1_rates.parquet", work["data"] / "seed1_trials.parquet"
    pd.read_parquet(rates_p).assign(four_leg_rate=1.0, two_leg_rate=0.0).to_parquet(rates1_p)
    pd.read_parquet(trials_p).assign(four_leg=True, two_leg=False).to_parquet(trials1_p)
    seeds = seed_trends([("paper", 0, True, pd.read_parquet(rates_p)), ("paper", 1, False, pd.read_parquet(rates1_p))])
    seeds_p = work["data"] / f"seed_trends_{PROFILE}.parquet"
    seeds.assign(rates_path=[str(rates_p), str(rates1_p)], trials_path=[str(trials_p), str(trials1_p)]).to_parquet(
        seeds_p
    )
    out_paths = {k: data(work, f"{k}.parquet") for k in ("claims", "claims_authors_gazebo", "seed_cells")}
    pipeline.claims(
        PROFILE,
        str(seeds_p),
        out_paths["claims"],
        out_paths["claims_authors_gazebo"],
        out_paths["seed_cells"],
        data=str(work["data"]),
    )
    out = run("07_summary", work, kernel, profile=PROFILE, data_dir=str(work["data"]))
    claims = pd.read_parquet(work["data"] / f"claims_{PROFILE}.parquet")
    # What the tiny inputs must give: two 600-episode runs whose reward rises past 0.8 near episode
    # 400-500 and ends near 0.88, and an untrained policy that never triggers, so every simulated
    # four-leg rate (2 x 2 cells, V 2.0 and 3.0 m/s, phi 40 and 70 deg) is 0.
    expected = {
        "reward_3000": "not tested",  # runs shorter than 3000 episodes
        "convergence": "holds",  # both seeds reach 0.8 before episode 600
        "final_reward": "holds",  # both final means in [0.82, 0.90]
        "tau_trg": "not tested",  # no sweep trial triggered
        "my": "not tested",
        "rate_mean": "does not hold",  # 0
        "rate_median": "does not hold",  # 0
        "slow_steep": "holds",  # the (2.0, 70) cell: 0 <= 0.35
        "slow_shallow": "does not hold",  # the (2.0, 40) cell: 0
        "fast": "does not hold",  # the V = 3.0 cells: 0
        "velocity_dominant": "not tested",  # every rate 0: no rank correlation with V or phi
        "low_angles_robust": "does not hold",  # at V <= 2.5: the phi 40 cell (0) does not exceed the phi 70 cell (0)
        "phi30": "not tested",  # the grid has no phi = 30 column
        "two_leg_failures": "does not hold",  # every failure is a no-contact trial
        "fig6_trials": "does not hold",  # only the two-leg trial agrees with a 0 rate
        "pgpe_rollouts": "not tested",
    }
    assert claims.set_index("id")["verdict"].to_dict() == expected
    # Under authors_gazebo there is no table: every claim is not tested.
    authors = pd.read_parquet(out_paths["claims_authors_gazebo"])
    assert len(authors) == len(expected) and (authors["verdict"] == "not tested").all()
    # The sweep's claims again for each seed: the chosen one's verdict, and the all-landing seed's.
    over = claims.set_index("id")["over_seeds"]
    assert over["slow_steep"] == "0 to 1 over 2 seeds: holds 1, does not hold 1"
    assert over["fast"] == "0 to 1 over 2 seeds: holds 1, does not hold 1"
    assert over["rate_mean"] == "0 to 1 over 2 seeds: does not hold 2"  # 0 and 1, both far from 0.65
    assert over["tau_trg"] == "not tested 2 (of 2 seeds)"  # no trial triggered
    assert over["convergence"] == "" and over["fig6_trials"] == ""
    # ... judged from the committable table of every seed's cells that the step wrote
    cells = pd.read_parquet(work["data"] / f"seed_cells_{PROFILE}.parquet")
    assert len(cells) == 2 * 4 and sorted(set(cells["seed"])) == [0, 1] and cells["chosen"].sum() == 4
    # The index page (the workflow's index step, pipeline.index) links the figures and shows the verdicts.
    from invland_lib.report.index import write_index

    figures = sorted(work["figures"].glob(f"*_{PROFILE}.png"))
    write_index(work["reports"], [("Claims", "07_summary.html", "")], claims, {"profile": PROFILE}, figures)
    index = (work["reports"] / "index.html").read_text()
    assert "fig3_reward_convergence_quick.png" in index and "v-not-tested" in index
    # The executed notebook renders to HTML.
    from nbconvert import HTMLExporter

    body, _ = HTMLExporter().from_filename(str(out))
    assert "Claims" in body


def test_08_robustness(work, kernel, manifest, tiny):
    """Both arms (the untrained policy as each: it never triggers) at every level, 4 approaches each."""
    from invland_lib.pipeline import steps as pipeline

    paths = {k: data(work, f"{n}.parquet") for k, n in (("rates", "robustness"), ("trials", "robustness_trials"))}
    paths["effects"] = data(work, "robustness_effects.parquet")
    pipeline.robustness(PROFILE, manifest["trained"], workers=1, **paths)
    rates = pd.read_parquet(paths["rates"])
    # 2 arms x 2 seeds x (5 noise levels + 9 mass + 9 Iyy offsets), 4 approaches per level
    assert len(rates) == 2 * 2 * (5 + 9 + 9) and (rates["n"] == 4).all()
    effects = pd.read_parquet(paths["effects"])
    assert set(effects["study"]) == {"noise", "mismatch"} and effects["effect"].abs().max() == 0  # never triggers
    pooled = effects[effects.parameter == "pooled"].set_index("study")
    assert (pooled.n_seeds_dr == 2).all() and (pooled.n_resamples == 2000).all() and (pooled.n_approaches == 4).all()
    assert rates.groupby("policy")["seed"].nunique().to_dict() == {"with DR": 2, "without DR": 2}
    assert len(pd.read_parquet(paths["trials"])) == 4 * len(rates)
    run("08_robustness", work, kernel, profile=PROFILE, rates=paths["rates"], effects=paths["effects"], **FIGS(work))
    assert_figure(work["figures"], f"fig_robustness_{PROFILE}")


def test_10_per_condition_baseline(work, kernel, runs_dir, manifest, nb01, nb03, tiny):
    """EPHE and PGPE at 2 x 2 cells, one run each of one episode (6 rollouts), against the fake SAC logs."""
    from invland_lib.pipeline import steps as pipeline

    data10 = work["root"] / "data10"  # its own data dir: notebook 07's test judges the other tables only
    paths = {
        "table": str(data10 / "per_condition_quick.parquet"),
        "efficiency": str(data10 / "efficiency_quick.parquet"),
    }
    pipeline.per_condition(PROFILE, manifest["trained"], workers=1, **paths)
    params = dict(profile=PROFILE, runs_dir=str(runs_dir), sac_rates=data(work, "landing_rates.parquet"), **paths)
    out = run("10_per_condition_baseline", work, kernel, **params, **FIGS(work))
    for stem in ("fig_per_condition_rollouts", "fig_efficiency", "fig_per_condition_four_leg"):
        assert_figure(work["figures"], f"{stem}_{PROFILE}")
    table = pd.read_parquet(paths["table"])
    assert len(table) == 2 * 4 and sorted(set(table["method"])) == ["ephe", "pgpe"]
    assert (table["rollouts_to_convergence"] == 6).all() and (table["rollouts_total"] == 24).all()
    assert table["four_leg_rate"].isin([0.0, 0.5, 1.0]).all()  # 2 evaluation landings
    eff = pd.read_parquet(paths["efficiency"])
    # 3 SAC counts (convergence, coverage, the paper's 3000) x 2 methods x (3 named grids + the measured 2 x 2)
    assert len(eff) == 24 and "2x2, 1 run(s) per cell (measured)" in set(eff["grid"])
    assert (eff["sac_window"] == 150).all()  # 600-episode runs: a quarter of the run, as in notebook 01
    claim = eff[
        (eff.sac_source == "convergence") & (eff.method == "ephe") & (eff.grid == "21x17, 3 runs per cell (authors)")
    ]
    assert claim["rollouts"].item() == 6 * 21 * 17 * 3
    # the fake logs' trailing reward reaches 0.8 in both seeds (notebook 01's test: convergence holds)
    conv01 = pd.read_parquet(work["data"] / f"reward_convergence_{PROFILE}.parquet").set_index("run")
    assert claim["sac_rollouts"].item() == pytest.approx(conv01.loc["mean", "episodes_to_0p8"])
    assert claim["ratio_sac_to_per_condition"].item() == pytest.approx(claim["sac_rollouts"].item() / 6426)
    cover = eff[(eff.sac_source == "coverage") & (eff.method == "ephe")]
    assert np.allclose(cover["level"], table.loc[table.method == "ephe", "four_leg_rate"].mean())
    fixed = eff[eff.sac_source == "paper"]
    assert (fixed["sac_rollouts"] == 3000).all()
    assert np.allclose(fixed["ratio_sac_to_per_condition"], 3000 / fixed["rollouts"])
    assert "6,426 rollouts" in out.read_text()  # PGPE's and EPHE's totals over the authors' grid
    # The same runs read back from a study's results table give the same efficiency table.
    from invland_lib.provenance import write_parquet_atomic

    study = work["root"] / "study10" / "results.parquet"
    results = table.assign(kind=table["method"], status="done", task_id=[f"t{i}" for i in range(len(table))])
    write_parquet_atomic(results, study, {"config": {"name": "tiny"}})
    mp = pytest.MonkeyPatch()
    mp.setattr(
        pipeline,
        "load_profile",
        lambda name: {**TINY, "per_condition": {**TINY["per_condition"], "results": str(study)}},
    )
    again = {k: str(work["root"] / "study10" / f"{k}.parquet") for k in ("table", "efficiency")}
    pipeline.per_condition(PROFILE, manifest["trained"], workers=1, **again)
    mp.undo()
    pd.testing.assert_frame_equal(pd.read_parquet(again["efficiency"]), eff)


def test_11_leg_designs(work, kernel, legs_results, tiny):
    from invland_lib.pipeline import steps as pipeline

    path = data(work, "leg_designs.parquet")
    pipeline.leg_designs(PROFILE, path)
    out = run("11_leg_designs", work, kernel, results=str(legs_results), table=path, profile=PROFILE, **FIGS(work))
    for stem in (f"fig_leg_designs_maps_{PROFILE}", f"fig_leg_designs_means_{PROFILE}"):
        assert_figure(work["figures"], stem)
    table = pd.read_parquet(path).set_index(["region", "gear"])
    assert table.loc[("grid", "WL"), "mean"] == pytest.approx(0.85)
    assert table.loc[("grid", "NL"), "mean"] == pytest.approx(0.70)  # seeds (0.5 + 1) / 2 and (0.3 + 1) / 2
    assert table.loc[("grid", "NL"), ["seed_min", "seed_max"]].tolist() == pytest.approx([0.65, 0.75])
    assert table.loc[("fast", "NL"), "mean"] == 1.0 and table.loc[("fast", "WL"), "mean"] == pytest.approx(0.85)
    assert table.loc[("slow_shallow", "WL"), "cells"] == 1  # (2.0, 40): V <= 2.0 and 37 <= phi <= 53
    assert table.loc[("slow_shallow", "NL"), "mean"] == pytest.approx(0.4)
    assert "Study **legs_tiny**" in out.read_text() and "30 episodes per run" in out.read_text()
    assert "V >= 2.6 m/s: NL (1.00, seeds 1.00), then WL (0.85), apart from the seeds" in outputs(out)  # both 1.00


def test_09_fidelity(work, kernel, policy_path, tiny):
    """The ablation step on 2 x 2 cells with 2 trials: the scripted policy for run (a), the untrained
    SAC policy (it never triggers) for run (b); a made-up table of trends over seeds."""
    from invland_lib.pipeline import steps as pipeline
    from invland_lib.provenance import provenance, write_parquet_atomic
    from invland_lib.report.fidelity import seed_trends

    cells = pd.DataFrame({"v_mps": [1.5, 1.5, 3.0, 3.0], "phi_deg": [30.0, 60.0] * 2, "n": 20})
    seeds = seed_trends(
        [
            (
                preset,
                s,
                s == 0,
                cells.assign(four_leg_rate=r, two_leg_rate=0.0, mean_tau_trg_s=0.23, std_tau_trg_landed_s=0.003),
            )
            for preset in ("paper", "authors_gazebo")
            for s, r in enumerate(([0.6, 0.3, 0.8, 0.9], [1.0, 1.0, 1.0, 0.0]))
        ]
    )
    seeds_path = write_parquet_atomic(
        seeds, work["data"] / f"seed_trends_{PROFILE}.parquet", provenance({}, [0, 1], profile=PROFILE)
    )
    # A made-up authors_gazebo sweep for its landing classes: 4 cells x 20 trials, all four-leg, and every
    # other trial of the slow and steep cell (1.5 m/s, 60 deg) after a prop strike.
    sweep = pd.DataFrame(
        [
            {
                "v_mps": v,
                "phi_deg": phi,
                "trial": i,
                "four_leg": True,
                "two_leg": False,
                "four_leg_authors": True,
                "two_leg_authors": False,
                "four_leg_paper": not (v == 1.5 and phi == 60.0 and i % 2 == 0),
                "two_leg_paper": False,
                "prop_contact": v == 1.5 and phi == 60.0 and i % 2 == 0,
            }
            for v in (1.5, 3.0)
            for phi in (30.0, 60.0)
            for i in range(20)
        ]
    )
    trials_path = write_parquet_atomic(
        sweep, work["data"] / f"landing_trials_authors_gazebo_{PROFILE}.parquet", provenance({}, [5], profile=PROFILE)
    )
    chosen = {}
    for label, spec in (("paper", "scripted"), ("authors", str(policy_path))):
        chosen[label] = work["root"] / f"{label}_09.chosen.json"
        chosen[label].write_text(json.dumps({"policy": spec}))
    stems = ("ablation", "ablation_trends", "ablation_effects", "ablation_sensitivity", "reach_limit")
    outs = dict(
        zip(("cells", "trends", "effects", "sensitivity", "reach"), (data(work, f"{s}.parquet") for s in stems))
    )
    pipeline.ablation(PROFILE, str(chosen["paper"]), str(chosen["authors"]), workers=1, **outs)
    pipeline.approach_offsets(PROFILE, data(work, "approach_offsets.parquet"), workers=1)
    pipeline.landing_classes(str(trials_path), data(work, "landing_classes.parquet"), PROFILE)
    out = run("09_fidelity", work, kernel, profile=PROFILE, seed_trends=str(seeds_path), **DIRS(work))
    from invland_lib.experiments.ablation import variant_names

    for stem in (
        f"fig_ablation_maps_{PROFILE}",
        f"fig_ablation_maps_trained_{PROFILE}",
        f"fig_reach_limit_{PROFILE}",
        f"fig_approach_offsets_{PROFILE}",
        f"fig_seed_trends_{PROFILE}",
    ):
        assert_figure(work["figures"], stem)
    cells = pd.read_parquet(outs["cells"])
    names = variant_names()
    assert len(cells) == 2 * len(names) * 4 and (cells["n"] == 2).all()
    assert list(dict.fromkeys(cells["variant"])) == names
    assert set(cells["policy"]) == {"paper-trained", "authors-trained"}
    assert (cells.loc[cells.policy == "authors-trained", "four_leg_rate"] == 0).all()  # never triggers
    trends = pd.read_parquet(outs["trends"])
    assert len(trends) == 2 * len(names) and trends["all_or_nothing_share"].between(0, 1).all()
    # The inferred approach pitch as a sensitivity of both presets, per policy (7 trends each).
    sens = pd.read_parquet(outs["sensitivity"])
    assert set(sens["option"]) == {"approach pitch"} and len(sens) == 2 * 7
    pitch = sens[(sens.policy == "paper-trained") & (sens.trend == "mean_four_leg_rate")].iloc[0]
    assert f"changes mean_four_leg_rate by {pitch.on_paper_delta:+.2f}" in outputs(out)  # the table's number
    reach = pd.read_parquet(outs["reach"])
    assert set(reach["preset"]) == {"paper", "authors_gazebo"} and len(reach) == 2 * 4
    # Under the authors' controller the slow, shallow approach sags most (docs/reference.md §10.5): at
    # 1.5 m/s, 30 deg no flip reaches the ceiling; every other condition reaches at tau 0.2-0.35 s.
    never = reach["status"] == "never reaches"
    assert reach.loc[never, ["preset", "v_mps", "phi_deg"]].values.tolist() == [["authors_gazebo", 1.5, 30.0]]
    assert reach.loc[never, "reach_limit_tau_s"].isna().all()
    assert reach.loc[~never, "reach_limit_tau_s"].between(0.2, 0.35).all()
    # The approach at the flip (no policy): the full grid.
    from invland_lib.experiments.approach import APPROACH_PHI_DEG, APPROACH_V_MPS
    from invland_lib.provenance import read_parquet_provenance

    approach = pd.read_parquet(data(work, "approach_offsets.parquet"))
    assert len(approach) == len(APPROACH_V_MPS) * len(APPROACH_PHI_DEG) * 5
    # the deficit over the gain (0.210 m/s) plus the controller's integral, up to 0.071 m/s (§10.5)
    assert (-approach["vz_offset_mps"]).between(0.21, 0.30).all()
    assert read_parquet_provenance(data(work, "approach_offsets.parquet"))["kind"] == "approach_offsets"
    from invland_lib.report.fidelity import approach_values, seeds_values
    from invland_lib.report.sentences import sentence

    assert sentence("approach", **approach_values(approach)) in outputs(out)
    assert sentence("seeds", **seeds_values(seeds)) in outputs(out)
    # The landing classes: the slow and steep cell lands 0.5 with prop strikes as failures; no recount.
    classes = pd.read_parquet(data(work, "landing_classes.parquet")).set_index("landing_class")
    assert (
        classes.loc["authors", "slow_steep_mean"] == 1.0 and classes.loc["authors_no_strike", "slow_steep_mean"] == 0.5
    )
    assert (
        classes.loc["authors", "prop_strike_share"] == 10 / 80
        and classes.loc["authors_no_strike", "prop_strike_share"] == 0
    )
    prov = read_parquet_provenance(data(work, "landing_classes.parquet"))
    assert prov["kind"] == "landing_classes" and prov["config"]["trials_seeds"] == [5]
    assert "**Skipped**" not in outputs(out)  # every table was there to draw


def test_12_engines(work, kernel, tiny):
    """Both engines (and calibrated MuJoCo, when the committed table has it) on 2 x 2 cells, 2
    trials, one held-out cell; a second run of the step reads every trial table back."""
    pytest.importorskip("invland_lib.sim.engines.ode_engine", reason="the ODE engine needs libode")
    from invland_lib.pipeline import steps as pipeline

    paths = {k: data(work, f"engines_{k}.parquet") for k in ("traces", "events")}
    pipeline.engines(PROFILE, data(work, "engines_summary.parquet"), workers=1, data=str(work["data"]), **paths)
    out = run("12_engines", work, kernel, profile=PROFILE, **DIRS(work))
    for stem in ("scripted_maps", "scripted_difference", "traces", "third_pad", "policy_maps"):
        assert_figure(work["figures"], f"fig_engines_{stem}_{PROFILE}")
    trials = pd.read_parquet(work["data"] / f"engines_scripted_trials_{PROFILE}.parquet")
    assert {"mujoco", "ode"} <= set(trials["run"]) and len(trials) == 8 * trials["run"].nunique()
    assert not trials["diverged"].any()
    summary = pd.read_parquet(work["data"] / f"engines_summary_{PROFILE}.parquet")
    held = summary[summary["flights"] == "heldout_scripted"].set_index("run")
    assert {"ode_perturbed", "mujoco"} <= set(held.index)
    assert 0.0 <= held.loc["ode_perturbed", "per_landing_agreement"] <= 1.0
    policy = summary[summary["flights"] == "pretrained:authors_gazebo"].set_index("run")
    assert policy.loc["ode", "n_cells"] == 4
    events = pd.read_parquet(paths["events"])
    assert len(events) == 3 * 2 and set(events["run"]) == {"mujoco", "ode"}  # three conditions, two engines
    assert "**Traces skipped**" not in outputs(out)
    mtime = (work["data"] / f"engines_policy_trials_{PROFILE}.parquet").stat().st_mtime
    pipeline.engines(PROFILE, data(work, "engines_summary.parquet"), workers=1, data=str(work["data"]), **paths)
    assert (work["data"] / f"engines_policy_trials_{PROFILE}.parquet").stat().st_mtime == mtime  # read back


@pytest.fixture(scope="module")
def surfaces_inputs(work):
    """A fake surfaces table (2 policies x 3 angles x 2 x 2 cells) and a fake leg search (2 presets, 1 searched)."""
    from invland_lib.provenance import provenance, write_parquet_atomic

    rows = []
    for pol, by_angle in (
        ("surfaces", {90.0: 0.9, 135.0: 0.8, 180.0: 0.4}),
        ("paper", {90.0: 0.1, 135.0: 0.2, 180.0: 0.9}),
    ):
        for a, rate in by_angle.items():
            for v in (2.0, 3.0):
                for phi in (40.0, 70.0):
                    rows.append(
                        {
                            "policy": pol, "surface_angle_deg": a, "v_mps": v, "phi_deg": phi, "n": 10,
                            "four_leg_rate": rate, "two_leg_rate": 1 - rate, "trigger_rate": 1.0,
                            "mean_tau_trg_s": 0.2 + a / 1e4, "mean_my_nmm": 6.0 + a / 100,
                        }
                    )  # fmt: skip
    table = work["root"] / "surfaces_tiny.parquet"
    write_parquet_atomic(pd.DataFrame(rows), table, provenance({"policies": {"surfaces": "ab" * 32}}, [0]))
    search = pd.DataFrame(
        {
            "rank": [1, 2, 3], "trial": [2, 0, 1], "label": ["S2", "NL", "WS"], "preset": [False, True, True],
            "leg_angle_deg": [12.0, 30.0, 60.0], "leg_length_m": [0.06, 0.075, 0.0375],
            "hip_stiffness_nm_per_rad": [0.05, 0.08, 0.08], "objective": [0.7, 0.6, 0.3],
            "four_leg_90deg": [0.5, 0.4, 0.2], "four_leg_135deg": [0.7, 0.6, 0.3], "four_leg_180deg": [0.9, 0.8, 0.1],
        }
    )  # fmt: skip
    spec = {"name": "search_tiny", "search": {"target_surface_deg": 135}, "train": {"episodes": 30}}
    results = work["root"] / "search_tiny" / "results.parquet"
    write_parquet_atomic(search, results, provenance(spec, [0], kind="leg_search", optuna="5.1.0"))
    return {"surfaces_table": str(table), "leg_search_results": str(results)}


def test_13_surfaces(work, kernel, surfaces_inputs):
    out = run("13_surfaces", work, kernel, profile=PROFILE, **surfaces_inputs, **DIRS(work))
    for stem in ("fig_surfaces_maps", "fig_surfaces_trigger", "fig_leg_search"):
        assert_figure(work["figures"], f"{stem}_{PROFILE}")
    nb = out.read_text()
    assert "100% of the 4 cells land on four legs at a rate >= 0.5 at 135 deg" in nb
    assert "lands on four legs in 40% of trials at 180 deg and 90% at 90 deg (100% of cells at >= 0.5)" in nb
    assert "the ceiling-only policy goes from 90% to 10%" in nb
    assert "its trigger moves from tau = 0.218 s, My = 7.80 N mm to tau = 0.209 s, My = 6.90 N mm." in nb
    assert "best searched design, S2 (legs at 12 deg, 60 mm" in nb and "above the best preset NL (60%)" in nb
    with pytest.raises(PapermillExecutionError, match="map_angles"):
        run("13_surfaces", work, kernel, profile=PROFILE, map_angles=[90.0, 120.0], **surfaces_inputs, **DIRS(work))


@pytest.mark.parametrize(
    "name, params, message",
    [
        ("03_landing_rates", {"trials": -1}, "trials must be an integer >= 1"),
        ("06_policy_region", {"region": "/nonexistent/r.parquet"}, "region '/nonexistent/r.parquet' does not exist"),
        ("01_reward_convergence", {"profile": "no_such_profile"}, "unknown profile"),
        # A train config is not a pipeline profile.
        (
            "03_landing_rates",
            {"profile": "sb3_defaults"},
            "unknown profile 'sb3_defaults'; choose one of ['paper', 'quick']",
        ),
        (
            "04_experiment_comparison",
            {"twin_trials": "data/summary_quick.parquet"},
            "give twin_trials and twin_latency",
        ),
        ("08_robustness", {"effects": "/nonexistent/e.parquet"}, "effects '/nonexistent/e.parquet' does not exist"),
        ("10_per_condition_baseline", {"runs_dir": "."}, "holds no seed_*/episodes.parquet"),
        ("10_per_condition_baseline", {"runs_dir": "", "sac_logs": ""}, "give runs_dir (SAC's training runs) or"),
        ("11_leg_designs", {"results": "/nonexistent/results.parquet"}, "does not exist"),
        ("09_fidelity", {"data_dir": "docs"}, "holds no ablation_trends_*.parquet"),
        ("12_engines", {"data_dir": "docs"}, "holds no engines_summary_*.parquet"),
        ("07_summary", {"presets": ["nope"]}, "unknown presets[0] 'nope'"),
        ("13_surfaces", {"surfaces_table": "/nonexistent/s.parquet"}, "surfaces_table '/nonexistent/s.parquet' does"),
    ],
)
def test_bad_parameter_fails_in_first_cell(name, params, message, work, kernel, policy_path, runs_dir):
    committed = "data/efficiency_quick.parquet"  # a committed table: any existing file passes the other checks
    base = {
        "03_landing_rates": {"policy": str(policy_path)},
        "08_robustness": {"rates": committed},
        "01_reward_convergence": {"runs_dir": str(runs_dir)},
        "10_per_condition_baseline": {"table": committed, "efficiency": committed, "sac_rates": ""},
    }.get(name, {})
    with pytest.raises(PapermillExecutionError) as err:
        run(name, work, kernel, **{**base, **FIGS(work), **params})
    assert err.value.ename == "ValueError"
    assert message in err.value.evalue
    assert "Validate parameters" in err.value.source
