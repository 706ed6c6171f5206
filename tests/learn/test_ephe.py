"""EPHE (docs/reference.md §13), PGPE on the same problem, and the rollout comparison with SAC (§8.6)."""

import math

import numpy as np
import pandas as pd
import pytest

from invland_lib.envs.presets import preset_kwargs
from invland_lib.experiments.efficiency import (
    GRIDS,
    efficiency_table,
    grid_mean_four_leg,
    per_condition_rollouts,
    sac_episodes_to_reach,
)
from invland_lib.learn.percondition import ephe, pgpe, problem, run_condition
from invland_lib.learn.percondition.ephe import ephe_update, run_ephe, sample_truncated_normal
from invland_lib.learn.percondition.pgpe import PGPESettings, run_pgpe
from invland_lib.learn.percondition.problem import EPHESettings, ephe_reward, fly, make_condition_env

# ----------------------------------------------------------------------------- the reward


def test_reward_of_a_perfect_landing_is_one():
    # d_min 0 -> 1/0.001 = 1000, clipped to 10 -> 0.1; pitch 90 deg -> 0.3; 4 pads, no body -> 0.6
    assert ephe_reward(0.0, 90.0, 4, False) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "d_min_m, expected",
    [
        (0.099, 0.1),  # 1/0.1 = 10: exactly at the clip
        (0.199, 0.05),  # 1/0.2 = 5 -> 5/10 x 0.1
        (0.999, 0.01),  # 1/1 = 1 -> 0.1 x 0.1
        (math.inf, 0.0),  # never measured
    ],
)
def test_reward_distance_term(d_min_m, expected):
    assert ephe_reward(d_min_m, math.nan, 0, False) == pytest.approx(expected)


@pytest.mark.parametrize(
    "pitch, expected",
    [(45.0, 0.15), (-45.0, 0.15), (90.0, 0.3), (180.0, 0.3), (math.nan, 0.0), (0.0, 0.0)],
)
def test_reward_pitch_term_uses_magnitude_and_saturates_at_90(pitch, expected):
    assert ephe_reward(math.inf, pitch, 0, False) == pytest.approx(expected)


@pytest.mark.parametrize(
    "pads, body, expected",
    [(4, False, 0.6), (3, False, 0.6), (4, True, 0.3), (3, True, 0.3), (2, False, 0.2), (2, True, 0.1)]
    + [(1, False, 0.0), (1, True, 0.0), (0, False, 0.0), (0, True, 0.0)],
)
def test_reward_pad_term(pads, body, expected):
    assert ephe_reward(math.inf, math.nan, pads, body) == pytest.approx(expected)


@pytest.mark.parametrize("bad", [5, -1, 2.0, True])
def test_reward_rejects_a_bad_pad_count(bad):
    with pytest.raises(ValueError, match="n_pads"):
        ephe_reward(0.1, 45.0, bad, False)


def test_reward_rejects_nan_distance():
    with pytest.raises(ValueError, match="d_min_m"):
        ephe_reward(math.nan, 45.0, 4, False)


# ----------------------------------------------------------------------------- the update


def test_one_update_matches_a_hand_computation():
    theta = np.array([[0.20, 5.0], [0.22, 6.0], [0.25, 8.0], [0.18, 4.0], [0.24, 7.0], [0.30, 9.0]])
    rewards = np.array([0.2, 0.9, 0.5, 0.1, 0.6, 0.0])
    old_mean = np.array([0.22, 6.0])
    mean, std = ephe_update(theta, rewards, old_mean, elite=3)
    # best 3: rollouts 1 (0.9), 4 (0.6), 2 (0.5); sum of weights 2.0, denominator 2.001
    assert mean[0] == pytest.approx((0.9 * 0.22 + 0.6 * 0.24 + 0.5 * 0.25) / 2.001)  # 0.467 / 2.001
    assert mean[1] == pytest.approx((0.9 * 6 + 0.6 * 7 + 0.5 * 8) / 2.001)  # 13.6 / 2.001
    assert mean == pytest.approx([0.2333833, 6.7966017], rel=1e-6)
    # spread about the mean the samples were drawn from (0.22 s, 6 N mm)
    assert std[0] == pytest.approx(math.sqrt((0.9 * 0.0**2 + 0.6 * 0.02**2 + 0.5 * 0.03**2) / 2.001))
    assert std[1] == pytest.approx(math.sqrt((0.9 * 0.0 + 0.6 * 1.0 + 0.5 * 4.0) / 2.001))
    assert std == pytest.approx([0.0185695, 1.1398905], rel=1e-5)


def test_update_input_errors():
    theta = np.zeros((6, 2))
    with pytest.raises(ValueError, match="theta"):
        ephe_update(np.zeros((5, 2)), np.ones(6), np.zeros(2))
    with pytest.raises(ValueError, match="elite"):
        ephe_update(theta, np.ones(6), np.zeros(2), elite=7)
    with pytest.raises(ValueError, match="rewards"):
        ephe_update(theta, np.array([1, 1, 1, 1, 1, -0.1]), np.zeros(2))


def test_truncated_normal_is_seeded_and_stays_in_bounds():
    args = (np.array([0.05, 9.5]), np.array([0.05, 1.5]), np.array([0.0, 0.0]), np.array([0.6, 10.0]), 500)
    a = sample_truncated_normal(np.random.default_rng(3), *args)
    b = sample_truncated_normal(np.random.default_rng(3), *args)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (500, 2)
    assert np.all(a >= 0.0) and np.all(a <= [0.6, 10.0])


def test_truncated_normal_at_a_bound_is_a_half_normal():
    draws = sample_truncated_normal(np.random.default_rng(0), [0.0], [1.0], [0.0], [100.0], 20_000)
    assert draws.mean() == pytest.approx(math.sqrt(2 / math.pi), abs=0.02)  # half-normal mean


def test_truncated_normal_zero_std_and_errors():
    np.testing.assert_array_equal(sample_truncated_normal(np.random.default_rng(0), [0.2], [0.0], [0], [1], 3), 0.2)
    with pytest.raises(ValueError, match="mean"):
        sample_truncated_normal(np.random.default_rng(0), [1.5], [0.1], [0], [1], 3)
    with pytest.raises(ValueError, match="std"):
        sample_truncated_normal(np.random.default_rng(0), [0.5], [-0.1], [0], [1], 3)


def test_settings_errors():
    with pytest.raises(ValueError, match="elite"):
        EPHESettings(elite=7)
    with pytest.raises(ValueError, match="max_episodes"):
        EPHESettings(max_episodes=0)
    with pytest.raises(ValueError, match="popsize"):
        PGPESettings(popsize=5)


# ------------------------------------------------------------------------------ the runner


def _peaked_fly(env, tau_trigger_s, my_nmm, seed):
    """A stand-in rollout whose reward peaks at tau = 0.23 s, My = 7 N mm (no simulation)."""
    r = math.exp(-(((tau_trigger_s - 0.23) / 0.02) ** 2) - ((my_nmm - 7.0) / 1.0) ** 2)
    return {"ephe_reward": r, "pads_attached": 4 if r > 0.5 else 0, "four_leg": r > 0.5}


def _peaked_ephe(monkeypatch):
    """EPHE's training and evaluation rollouts (``problem.evaluate``) both flown by :func:`_peaked_fly`."""
    monkeypatch.setattr(ephe, "fly", _peaked_fly)
    monkeypatch.setattr(problem, "fly", _peaked_fly)


def test_ephe_converges_by_the_authors_rule(monkeypatch):
    _peaked_ephe(monkeypatch)
    res = run_ephe((2.5, 60.0), run=1, seed=4)
    assert res.converged and res.episodes < 15
    assert res.tau_std_final_s < 0.005 and res.my_std_final_nmm < 0.05
    assert res.rollouts_to_convergence == 6 * res.episodes
    assert res.rollouts_total == 6 * (res.episodes + 3)  # then 3 episodes with the final distribution
    assert res.tau0_s == 0.22  # run 1 starts at the second threshold
    assert 3.0 <= res.my0_nmm <= 8.0
    phases = res.rollouts.phase.value_counts().to_dict()
    assert phases == {"train": 6 * res.episodes, "final": 18, "eval": 20}


def test_ephe_stops_after_15_episodes_when_stds_stay_large(monkeypatch):
    _peaked_ephe(monkeypatch)
    res = run_ephe((2.5, 60.0), run=0, seed=0, settings=EPHESettings(std_stop=(1e-12, 1e-12)))
    assert not res.converged
    assert (res.episodes, res.rollouts_to_convergence, res.rollouts_total) == (15, 90, 108)


def test_ephe_in_the_environment_is_reproducible():
    settings = EPHESettings(max_episodes=1, final_episodes=1, eval_landings=3)
    a = run_condition((2.5, 60.0), "ephe", run=2, seed=11, settings=settings)
    b = run_condition((2.5, 60.0), "ephe", run=2, seed=11, settings=settings)
    pd.testing.assert_frame_equal(a.rollouts, b.rollouts)
    assert a.summary() == b.summary()
    assert (a.rollouts_to_convergence, a.rollouts_total, a.eval_landings) == (6, 12, 3)
    assert a.tau0_s == 0.24
    assert a.four_leg_rate in (0.0, 1 / 3, 2 / 3, 1.0)
    assert a.rollouts.reward.between(0.0, 1.0).all()


def test_env_options_pass_through_and_randomization_is_on():
    env = make_condition_env((2.0, 45.0), preset_kwargs("paper", gear="WS"))
    assert env.condition == (2.0, 45.0)
    assert env.sim.robot.gear.name == "WS"
    assert env.sim.randomization.enabled


def test_a_moment_above_the_range_is_flown_at_its_top():
    env = make_condition_env((2.5, 60.0))
    info = fly(env, 0.22, 9.5, seed=1)
    assert info["triggered"] and info["my_nmm"] == pytest.approx(env.my_max_nmm)
    assert info["ephe_reward"] == pytest.approx(
        ephe_reward(info["d_min_m"], info["pitch_impact_deg"], info["pads_attached"], info["body_contact"])
    )


def test_unknown_method():
    with pytest.raises(ValueError, match="unknown method"):
        run_condition((2.5, 60.0), "cma")


def test_pgpe_budget_record_and_seeding(monkeypatch):
    monkeypatch.setattr(pgpe, "fly", _peaked_fly)
    settings = PGPESettings(max_generations=4, protocol=EPHESettings(eval_landings=5))
    a = run_pgpe((2.5, 60.0), run=0, seed=2, settings=settings)
    b = run_pgpe((2.5, 60.0), run=0, seed=2, settings=settings)
    pd.testing.assert_frame_equal(a.rollouts, b.rollouts)
    assert a.method == "pgpe" and not a.converged
    assert (a.episodes, a.rollouts_to_convergence, a.rollouts_total) == (4, 24, 42)
    assert a.rollouts.tau_s.between(0.0, 0.6).all() and a.rollouts.my_nmm.between(0.0, 10.0).all()
    assert len(a.rollouts[a.rollouts.phase == "eval"]) == 5


def test_pgpe_stops_when_both_stds_are_below_the_thresholds(monkeypatch):
    monkeypatch.setattr(pgpe, "fly", _peaked_fly)
    # thresholds above the start stds (0.05 s, 1.5 N mm): the rule fires after the first generation
    settings = PGPESettings(protocol=EPHESettings(std_stop=(1.0, 10.0), final_episodes=0, eval_landings=1))
    res = run_pgpe((2.5, 60.0), settings=settings)
    assert res.converged and res.episodes == 1 and res.rollouts_to_convergence == res.rollouts_total == 6


# ------------------------------------------------------------------------ against SAC


def _results(rollouts=(54, 90), rates=(0.5, 1.0), method="ephe"):
    return pd.DataFrame(
        {
            "method": method,
            "v_mps": [2.0, 3.0][: len(rollouts)],
            "phi_deg": 60.0,
            "run": 0,
            "rollouts_to_convergence": list(rollouts),
            "rollouts_total": [r + 18 for r in rollouts],
            "four_leg_rate": list(rates),
        }
    )


def _sac_log():
    # seed 0 lands on four legs from episode 101 on, seed 1 from episode 201 on
    starts = {0: 100, 1: 200}
    return pd.DataFrame([{"seed": s, "episode": e, "four_leg": e > starts[s]} for s in starts for e in range(1, 301)])


def test_per_condition_rollouts_extrapolate_from_the_mean_run():
    res = per_condition_rollouts(_results(), n_cells=357, runs_per_cell=3)
    assert res["rollouts_per_run"] == 72.0  # (54 + 90) / 2
    assert res["rollouts"] == 72.0 * 357 * 3
    assert res["extrapolated"] and res["measured_runs"] == 2
    assert res["grid_mean_four_leg"] == 0.75
    exact = per_condition_rollouts(_results(), n_cells=2, runs_per_cell=1, count="rollouts_total")
    assert exact["rollouts"] == (54 + 18) + (90 + 18) and not exact["extrapolated"]


def test_grid_mean_averages_runs_within_a_cell_first():
    df = pd.concat([_results(rates=(0.0, 1.0)), _results(rollouts=(54,), rates=(1.0,))])
    # cell V=2.0: runs 0.0 and 1.0 -> 0.5; cell V=3.0: 1.0 -> grid mean 0.75
    assert grid_mean_four_leg(df) == 0.75


def test_sac_episodes_to_reach_per_seed():
    reach = sac_episodes_to_reach(_sac_log(), level=0.5, window=10)
    # the 10-episode window first holds 5 landings when it ends at episode 105 (205 for seed 1)
    assert reach.to_dict() == {0: 105.0, 1: 205.0}
    assert sac_episodes_to_reach(_sac_log(), level=1.01, window=10).isna().all()


def test_efficiency_table_ratio():
    table = efficiency_table(_results(), _sac_log(), level=0.5, window=10)
    assert list(table.grid) == list(GRIDS)
    full = table.set_index("grid").loc["21x17, 3 runs per cell (authors)"]
    assert full.sac_rollouts == 155.0  # mean of 105 and 205
    assert full.rollouts == 72.0 * 1071
    assert full.ratio_sac_to_per_condition == pytest.approx(155.0 / (72.0 * 1071))
    coarse = table.set_index("grid").loc["6x5, 1 run per cell"]
    assert coarse.ratio_sac_to_per_condition == pytest.approx(155.0 / (72.0 * 30))
    # by default SAC must reach the per-condition method's own grid mean (0.75 here)
    auto = efficiency_table(_results(), _sac_log(), window=10)
    assert (auto.level == 0.75).all() and (auto.sac_rollouts == (108.0 + 208.0) / 2).all()


def test_efficiency_with_a_fixed_sac_count():
    table = efficiency_table(_results(), None, sac_rollouts=3000)
    one_run = table.set_index("grid").loc["21x17, 1 run per cell"]
    assert one_run.ratio_sac_to_per_condition == pytest.approx(3000 / (72.0 * 357))
    assert one_run.sac_seeds == 0


def test_efficiency_input_errors():
    with pytest.raises(ValueError, match="sac_rollouts"):
        efficiency_table(_results(), None)
    with pytest.raises(ValueError, match="lack column"):
        efficiency_table(_results().drop(columns="run"), _sac_log())
    with pytest.raises(ValueError, match="mix methods"):
        per_condition_rollouts(pd.concat([_results(), _results(method="pgpe")]), 10, 1)
    with pytest.raises(ValueError, match="count"):
        per_condition_rollouts(_results(), 10, 1, count="episodes")
    with pytest.raises(ValueError, match="runs_per_cell"):
        per_condition_rollouts(_results(), 10, 0)
    with pytest.raises(ValueError, match="SAC log"):
        sac_episodes_to_reach(_sac_log().drop(columns="four_leg"), 0.5)


def test_efficiency_tables_and_values():
    from invland_lib.experiments.efficiency import CLAIM_GRID, efficiency_tables, efficiency_values
    from invland_lib.report.sentences import sentence

    results = _results()
    ep = np.arange(1, 2001)
    # SAC's reward steps to 1 at episode 1001 (trailing 500-episode mean >= 0.8 at 1400); it never lands four legs.
    log = pd.DataFrame({"seed": 0, "episode": ep, "reward": (ep > 1000).astype(float), "four_leg": False})
    table = efficiency_tables(results, log)
    conv = table[(table.sac_source == "convergence") & (table.grid == CLAIM_GRID)]
    assert (conv["sac_rollouts"] == 1400).all() and (conv["level"] == 0.8).all()
    cover = table[table.sac_source == "coverage"]
    assert cover["ratio_sac_to_per_condition"].isna().all() and (cover["sac_run_episodes"] == 2000).all()
    assert (table[table.sac_source == "paper"]["sac_rollouts"] == 3000).all()
    method = results["method"].iloc[0]
    values = efficiency_values(table, method=method)
    assert values["reached"] and values["sac_rollouts"] == 1400 and values["sac_seeds_reached"] == 1
    assert values["ratio_sac_to_per_condition"] == pytest.approx(1400 / values["rollouts"])
    assert values["paper_ratio"] == 0.14
    text = sentence("efficiency", **values)
    assert "mean reward reached 0.8 after 1,400 episodes (mean of the 1 of 1 seeds that got there)" in text
    assert text.endswith("(the paper: about 14%).")
    none = efficiency_values(table, method=method, source="coverage")
    assert not none["reached"] and none["bound"] == pytest.approx(2000 / none["rollouts"])
    text = sentence("efficiency", **none, with_paper=False, sac_only=True)
    assert text.startswith("no SAC seed's trailing 500-episode four-leg rate reached") and text.endswith(".")
    with pytest.raises(ValueError, match="source must be"):
        efficiency_values(table, method=method, source="paper")


def test_capped_share_counts_the_runs_stopped_at_the_episode_cap():
    from invland_lib.experiments.efficiency import capped_share

    runs = _results().assign(converged=[True, False])
    assert capped_share(runs) == 0.5
    assert per_condition_rollouts(runs, 357, 3)["capped_share"] == 0.5
    assert math.isnan(capped_share(_results()))  # no converged column


def test_ratio_choices_give_the_2x2_and_its_direction():
    """runs per cell (1 or 3) x SAC's count (its own 1400 episodes or the paper's 3000): per-condition
    72 rollouts per run over 357 cells, so 1400 / (72 x 357) = 5.4 %, ... 3000 / (72 x 357) = 11.7 %."""
    from invland_lib.experiments.efficiency import (
        RATIO_CHOICE_COLUMNS,
        direction_of,
        efficiency_tables,
        ratio_choice_values,
        ratio_choices,
    )
    from invland_lib.report.sentences import sentence

    results = pd.concat([_results().assign(converged=[True, False]), _results(method="pgpe").assign(converged=False)])
    ep = np.arange(1, 2001)
    log = pd.DataFrame({"seed": 0, "episode": ep, "reward": (ep > 1000).astype(float), "four_leg": False})
    table = efficiency_tables(results, log)
    ch = ratio_choices(table)
    assert list(ch.columns) == RATIO_CHOICE_COLUMNS and len(ch) == 8
    assert list(ch["method"].drop_duplicates()) == ["pgpe", "ephe"]  # the claim's method first
    pg = ch[ch.method == "pgpe"].set_index(["runs_per_cell", "sac_source"])
    assert pg.loc[(1, "convergence"), "ratio"] == pytest.approx(1400 / (72 * 357))  # 5.45 %
    assert pg.loc[(3, "convergence"), "ratio"] == pytest.approx(1400 / (72 * 1071))  # 1.82 %
    assert pg.loc[(1, "paper"), "ratio"] == pytest.approx(3000 / (72 * 357))  # 11.7 %
    assert pg.loc[(3, "paper"), "ratio"] == pytest.approx(3000 / (72 * 1071))  # 3.89 %
    assert (pg["direction"] == "SAC more efficient than claimed").all()
    assert pg["claim_choice"].tolist() == [False, False, True, False]
    assert (pg["capped_share"] == 1.0).all() and (ch[ch.method == "ephe"]["capped_share"] == 0.5).all()
    assert direction_of(0.2) == "SAC less efficient than claimed" and direction_of(0.14) == "as claimed"
    assert direction_of(math.nan) == ""
    values = ratio_choice_values(ch)
    assert [m["method"] for m in values["methods"]] == ["pgpe", "ephe"]
    pgpe = values["methods"][0]
    assert pgpe["directions"] == ["SAC more efficient than claimed"] and pgpe["capped_share"] == 1.0
    assert [c["ratio"] for c in pgpe["choices"]] == pytest.approx(list(pg["ratio"]))
    text = sentence("ratio_choices", **values)
    assert text.startswith("PGPE (paper: about 14%): 1 run per cell with SAC's own episodes to convergence: 5.4%;")
    assert "3 runs per cell with the paper's 3000 episodes: 3.9%. Direction: SAC more efficient than claimed." in text
    with pytest.raises(ValueError, match="0 rows for 'pgpe', grid '21x17, 1 run per cell'"):
        ratio_choices(table[table.grid != "21x17, 1 run per cell"])
    with pytest.raises(ValueError, match="lacks column"):
        ratio_choices(table.drop(columns="sac_rollouts"))


def test_per_condition_grid_matches_the_study_seeding_and_reads_back_from_a_study():
    from invland_lib.experiments.efficiency import (
        RESULT_COLUMNS,
        condition_seed,
        per_condition_from_study,
        per_condition_grid,
    )

    grid = per_condition_grid([2.5], [45.0, 60.0], methods=["ephe"], runs=[1], eval_landings=1, max_episodes=1)
    assert list(grid.columns) == list(RESULT_COLUMNS) and len(grid) == 2
    assert grid["seed"].tolist() == [condition_seed(1, 0), condition_seed(1, 1)]
    assert (grid["tau0_s"] == 0.22).all() and (grid["rollouts_to_convergence"] == 6).all()  # run 1: tau_0 = 0.22 s
    one = run_condition((2.5, 60.0), method="ephe", run=1, seed=condition_seed(1, 1),
                        settings=EPHESettings(eval_landings=1, max_episodes=1))  # fmt: skip
    assert grid["my0_nmm"].iloc[1] == one.my0_nmm and grid["four_leg_rate"].iloc[1] == one.four_leg_rate
    study = grid.assign(kind="ephe", status=["done", "failed"], task_id=["a", "b"])
    back = per_condition_from_study(study)
    assert len(back) == 1 and back["phi_deg"].item() == 45.0
    with pytest.raises(ValueError, match="no finished per-condition"):
        per_condition_from_study(study.assign(status="failed"))
    with pytest.raises(ValueError, match="not a study results table"):
        per_condition_from_study(grid)
    with pytest.raises(ValueError, match="unknown method 'ppo'"):
        per_condition_grid([2.5], [45.0], methods=["ppo"])
    with pytest.raises(ValueError, match="runs must hold non-negative integers"):
        per_condition_grid([2.5], [45.0], runs=[-1])
    with pytest.raises(ValueError, match="phi_values is empty"):
        per_condition_grid([2.5], [])
