"""Tables of invland_lib.report.summary, on small inputs whose answers are known."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from invland_lib.eval.sweep import nearest_cell_rates
from invland_lib.experiments.policy_region import policy_region_grid, trigger_boundary_tau
from invland_lib.facts import PAPER_FIG3, PUBLISHED
from invland_lib.provenance import write_parquet_atomic
from invland_lib.report.claims import claims
from invland_lib.report.summary import measure_from_data, reward_convergence_table


def step_logs(steps: dict[int, int], n: int) -> pd.DataFrame:
    """Reward 0 before episode ``steps[seed]`` and 1 from it on; every episode triggers."""
    frames = []
    for seed, at in steps.items():
        ep = np.arange(1, n + 1)
        frames.append(
            pd.DataFrame(
                {
                    "seed": seed,
                    "episode": ep,
                    "reward": (ep >= at).astype(float),
                    "triggered": True,
                    "tau_trg_s": 0.2 + 0.01 * seed,
                    "my_nmm": 7.5,
                }
            )
        )
    return pd.concat(frames, ignore_index=True)


def test_reward_convergence_table():
    table = reward_convergence_table(step_logs({0: 1001, 1: 2001}, 4000), window=500)
    assert list(table["run"]) == ["0", "1", "mean", "paper"]
    by = table.set_index("run")
    # A step from 0 to 1 at episode s: the 500-episode mean reaches 0.8 at s + 399.
    assert by.loc["0", "episodes_to_0p8"] == 1400 and by.loc["1", "episodes_to_0p8"] == 2400
    assert by.loc["mean", "episodes_to_0p8"] == 1900
    assert by.loc["0", "reward_at_1500"] == 1.0 and by.loc["1", "reward_at_2000"] == 0.0
    assert by.loc["1", "reward_at_2500"] == pytest.approx(1.0)
    assert math.isnan(by.loc["0", "reward_at_6000"]) and math.isnan(by.loc["mean", "reward_at_6000"])
    assert by.loc["mean", "final_tau_trg_s"] == pytest.approx(0.205)
    assert by.loc["paper", "reward_at_3000"] == PAPER_FIG3[3000]
    assert by.loc["paper", "final_tau_trg_s"] == PUBLISHED["tau_trg_mean_s"]
    assert by.loc["paper", "final_my_nmm"] == PUBLISHED["my_mean_nmm"]


def grid_rates(v=(2.0, 2.5, 3.0), phi=(30.0, 60.0, 90.0), fn=lambda v, p: 0.5) -> pd.DataFrame:
    rows = [{"v_mps": a, "phi_deg": b, "four_leg_rate": fn(a, b), "two_leg_rate": 0.1, "n": 10} for a in v for b in phi]
    return pd.DataFrame(rows)


def test_nearest_cell_rates_inside_and_outside():
    rates = grid_rates(fn=lambda v, p: v / 10 + p / 1000)
    trials = pd.DataFrame(
        {"trial_id": ["a", "b", "c"], "V_mps": [2.6, 3.24, 3.26], "phi_deg": [50.0, 90.0, 90.0], "outcome": "four_leg"}
    )
    out = nearest_cell_rates(rates, trials).set_index("trial_id")
    assert out.loc["a", ["cell_v_mps", "cell_phi_deg"]].tolist() == [2.5, 60.0]
    assert out.loc["a", "sim_four_leg_rate"] == pytest.approx(0.25 + 0.06)
    assert out.loc["b", "inside_grid"] and out.loc["b", "sim_n"] == 10  # within half a step of the edge
    assert not out.loc["c", "inside_grid"] and math.isnan(out.loc["c", "sim_four_leg_rate"])


class LinearTrigger:
    """A policy whose mean trigger action is 1 - 2 tau, threshold 0.45: it triggers for tau <= 0.275 s."""

    trigger_threshold = 0.45

    def mean_action(self, obs):
        obs = np.asarray(obs, float)
        return np.stack([1.0 - 2.0 * obs[:, 0], np.ones(len(obs))], axis=1)

    def trigger_probability(self, obs):
        return (self.mean_action(obs)[:, 0] >= self.trigger_threshold).astype(float)


def test_policy_region_grid_and_boundary():
    region = policy_region_grid(LinearTrigger(), [0.3, 0.8], (0.0, 0.5), (0.0, 10.0), n_tau=11, n_theta=3)
    assert len(region) == 2 * 3 * 11
    assert list(region.columns) == ["d_ceil_m", "theta_x_per_s", "tau_s", "p_trigger", "mean_trg", "threshold"]
    assert set(region["threshold"]) == {0.45}
    row = region[(region.d_ceil_m == 0.8) & (region.theta_x_per_s == 5.0) & np.isclose(region.tau_s, 0.2)]
    assert row["mean_trg"].item() == pytest.approx(0.6) and row["p_trigger"].item() == 1.0
    boundary = trigger_boundary_tau(region)
    assert len(boundary) == 6 and np.allclose(boundary["boundary_tau_s"], 0.25)  # the grid point below 0.275
    never = trigger_boundary_tau(region.assign(mean_trg=0.0))
    assert never["boundary_tau_s"].isna().all()


def test_measure_from_data_feeds_the_claims(tmp_path):
    prov = {"config": {}}
    write_parquet_atomic(
        reward_convergence_table(step_logs({0: 1001, 1: 2001}, 4000)), tmp_path / "reward_convergence_t.parquet", prov
    )
    v = np.round(np.linspace(1.5, 3.5, 5), 3)
    phi = np.array([30.0, 45.0, 60.0, 75.0, 90.0])
    # four-leg rate: 0 at phi = 30 (the weakest column at every speed), else V / 4.
    write_parquet_atomic(
        grid_rates(v, phi, lambda a, b: 0.0 if b == 30 else a / 4), tmp_path / "landing_rates_t.parquet", prov
    )
    measured = measure_from_data(tmp_path, "t")
    assert measured["episodes_to_0p8"] == [1400, 2400] and measured["run_lengths"] == [4000, 4000]
    assert measured["weakest_phi"] == 30.0 and measured["phi30_weakest_share"] == 1.0
    assert measured["fast_mean"] == pytest.approx((4 * 3.0 / 4 + 4 * 3.5 / 4) / 10)  # V 3.0, 3.5; phi 30 is 0
    assert measured["slow_shallow_mean"] == pytest.approx((1.5 / 4 + 2.0 / 4) / 2)  # V 1.5, 2.0 at phi 45
    assert "tau_trg_mean" not in measured and "experiment_trials" not in measured
    table = claims(measured).set_index("id")["verdict"]
    assert table["convergence"] == "holds" and table["phi30"] == "holds" and table["tau_trg"] == "not tested"


def test_measure_from_data_reads_the_rollout_ratio(tmp_path):
    """PGPE's row is the judged one, EPHE's beside it; the 2 x 2 of choices and the cap share come along."""
    from invland_lib.experiments.efficiency import efficiency_tables

    cells = {"v_mps": [2.0, 2.0, 3.0, 3.0], "phi_deg": [40.0, 70.0, 40.0, 70.0], "run": 0, "four_leg_rate": 0.5}
    results = pd.concat(
        [
            # EPHE: two runs converge after 60 rollouts, two stop at the cap of 90
            pd.DataFrame(
                {
                    "method": "ephe",
                    **cells,
                    "converged": [True, False, True, False],
                    "rollouts_to_convergence": [60, 90, 60, 90],
                    "rollouts_total": [78, 108, 78, 108],
                }
            ),
            # PGPE: every run stops at the cap
            pd.DataFrame(
                {"method": "pgpe", **cells, "converged": False, "rollouts_to_convergence": 90, "rollouts_total": 108}
            ),
        ],
        ignore_index=True,
    )
    # SAC's reward steps from 0 to 1 at episode 1001: the trailing 500-episode mean reaches 0.8 at episode 1400.
    ep = np.arange(1, 2001)
    log = pd.DataFrame({"seed": 0, "episode": ep, "reward": (ep > 1000).astype(float), "four_leg": ep > 1000})
    table = efficiency_tables(results, log)
    assert set(table["sac_source"]) == {"convergence", "coverage", "paper"}
    write_parquet_atomic(table, tmp_path / "efficiency_t.parquet", {"config": {}})
    m = measure_from_data(tmp_path, "t")
    # 21 x 17 cells x 3 runs x 90 rollouts per run (PGPE), 75 (EPHE)
    assert m["pgpe_rollouts"]["per_condition_rollouts"] == 21 * 17 * 3 * 90
    assert m["pgpe_rollout_ratio"] == pytest.approx(1400 / (21 * 17 * 3 * 90))
    assert m["pgpe_rollouts"]["capped_share"] == 1.0 and m["ephe_rollouts"]["capped_share"] == 0.5
    assert m["ephe_rollout_ratio"] == pytest.approx(1400 / (21 * 17 * 3 * 75))
    choices = {(r["method"], r["runs_per_cell"], r["sac_source"]): r["ratio"] for r in m["rollout_ratio_choices"]}
    assert len(choices) == 8
    assert choices[("pgpe", 1, "paper")] == pytest.approx(3000 / (21 * 17 * 90))  # 9.3 %
    assert choices[("ephe", 3, "convergence")] == pytest.approx(m["ephe_rollout_ratio"])
    row = claims(m).set_index("id").loc["pgpe_rollouts"]
    assert row["verdict"] == "does not hold"  # PGPE 1.5 % < 4.67 %
    assert "PGPE 1.5% (SAC 1400 / 96390 rollouts, from 4 measured runs, 100% of them" in row["measured"]
    assert "beside it, EPHE 1.7% (SAC 1400 / 80325 rollouts" in row["measured"]
    assert "1/cell, the paper's 3000: 9.3% (holds)" in row["measured"]  # 9.34 % >= 9.33 %
    never = efficiency_tables(results, log.assign(reward=0.5))
    write_parquet_atomic(never, tmp_path / "efficiency_t.parquet", {"config": {}})
    m = measure_from_data(tmp_path, "t")
    assert "pgpe_rollout_ratio" not in m and m["pgpe_rollout_ratio_min"] == pytest.approx(2000 / (21 * 17 * 3 * 90))


def test_the_readme_summary_is_built_on_the_claims_measures():
    """One computation: the committed summary's convergence and map figures are measure_from_data's
    values of the committed tables (the trial tables are not committed; the map figures need only
    the per-cell rates)."""
    from invland_lib.report.summary import MAP_FIGURES

    data = Path(__file__).resolve().parents[2] / "data"
    for profile in ("quick", "paper"):
        m = measure_from_data(data, profile)
        s = pd.read_parquet(data / f"summary_{profile}.parquet").set_index("key")["value"].to_dict()
        for name, key in MAP_FIGURES.items():
            assert s[f"map.{name}"] == pytest.approx(m[key], rel=1e-12), (profile, name)
        rows = m["seed_convergence"]
        assert [s[f"conv.seed{r['seed']}.final_reward"] for r in rows] == m["final_rewards"]
        assert s["conv.n_seeds"] == len(rows) >= 2 and s["conv.window"] == rows[0]["window"]
