"""The hardware twin (invland_lib.experiments.twin) and the robustness studies (invland_lib.experiments.robustness).

Pinned with numbers: the observation lag, the cue noise, the weaker and slower motors, the mass
draw outside the training randomization, the acceleration-limited feasible region (the paper's
three named trials in, (3.5 m/s, 90 deg) out), trial-log round trips, reproducibility, and the
08_robustness notebook end to end on tiny inputs.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.eval.stats import wilson_interval
from invland_lib.experiments.robustness import (
    MISMATCH_COLUMNS,
    MISMATCH_TRIAL_COLUMNS,
    NOISE_COLUMNS,
    mismatch_study,
    mismatch_trials,
    noise_study,
    rate_table,
)
from invland_lib.experiments.twin import (
    LATENCY_COLUMNS,
    LATENCY_SWEEP_S,
    TRAINING_IYY,
    TRAINING_IYY_STD,
    TRAINING_MASS_KG,
    TRAINING_MASS_STD_KG,
    HardwareTwinEnv,
    TwinConfig,
    approach_plan,
    default_conditions,
    feasible,
    feasible_region,
    latency_sweep,
    latency_table,
    max_speed_mps,
    twin_per_condition,
    twin_trials,
    twin_vs_sim,
)
from invland_lib.hardware.trials import load_trials, write_trials
from invland_lib.learn.policies import ScriptedPolicy
from invland_lib.sim.simulator import LandingSim

REPO = Path(__file__).resolve().parents[2]
NOMINAL = {"total_mass_kg": TRAINING_MASS_KG, "total_iyy": TRAINING_IYY}
QUIET = TwinConfig(
    latency_s=0.020, position_noise_std_m=0.0, velocity_noise_std_mps=0.0, speed_error_frac=0.0, angle_error_deg=0.0
)
NO_TRIGGER = np.array([-1.0, 1.0])


def _obs_sequence(env, condition, steps: int, seed: int = 0) -> np.ndarray:
    obs, _ = env.reset(seed=seed, options={"condition": condition, **NOMINAL})
    out = [obs]
    for _ in range(steps):
        obs, _, terminated, _, _ = env.step(NO_TRIGGER)
        assert not terminated
        out.append(obs)
    return np.array(out, dtype=float)


# ------------------------------------------------------------------------------ observations
def test_observation_lags_the_true_cue_by_exactly_the_latency():
    """Noise off: the twin's obs at step k is the clean env's obs at step k - 2 (20 ms)."""
    twin, clean = HardwareTwinEnv(QUIET), InvertedLandingEnv(domain_randomization=False, decision_phase=0.0)
    assert QUIET.latency_steps == 2 and TwinConfig().latency_steps == 1  # default: 10 ms
    t = _obs_sequence(twin, (2.5, 60.0), 10)
    c = _obs_sequence(clean, (2.5, 60.0), 10)
    np.testing.assert_array_equal(t[2:], c[:-2])
    assert np.abs(t[1:] - c[:-1]).max() > 0.01  # a one-step lag would not match
    # Before launch the robot was still accelerating: the first cues show a farther, slower robot.
    assert t[0, 2] > c[0, 2] and t[0, 0] > c[0, 0]
    # Zero latency: identical to the clean env from the start.
    t0 = _obs_sequence(
        HardwareTwinEnv(
            TwinConfig(
                latency_s=0.0,
                position_noise_std_m=0.0,
                velocity_noise_std_mps=0.0,
                speed_error_frac=0.0,
                angle_error_deg=0.0,
            )
        ),
        (2.5, 60.0),
        5,
    )
    np.testing.assert_array_equal(t0, c[:6])


def test_cue_noise_has_the_std_of_the_mocap_errors():
    """1 mm / 0.03 m/s mocap errors -> the delta-method std of tau, theta_x, D_ceil at launch."""
    v, phi = 2.5, 60.0
    cfg = TwinConfig(latency_s=0.0, speed_error_frac=0.0, angle_error_deg=0.0)
    env = HardwareTwinEnv(cfg)
    obs = np.array([env.reset(seed=s, options={"condition": (v, phi), **NOMINAL})[0] for s in range(400)], float)
    vx, vz = v * math.cos(math.radians(phi)), v * math.sin(math.radians(phi))
    d = 0.4 * vz
    sd, sv = cfg.position_noise_std_m, cfg.velocity_noise_std_mps
    tau = d / (vz + 1e-3)
    expected = np.array([tau * math.hypot(sd / d, sv / vz), vx / d * math.hypot(sv / vx, sd / d), sd])
    np.testing.assert_allclose(expected, [0.00556, 0.0347, 0.001], rtol=0.02)  # the numbers, pinned
    measured = obs.std(axis=0, ddof=1)
    # 400 samples: the sample std is within ~7% (1 sigma 3.5%) of the true one.
    np.testing.assert_allclose(measured, expected, rtol=0.12)
    bias = np.abs(obs.mean(axis=0) - [tau, vx / d, d])
    assert np.all(bias < 4 * expected / math.sqrt(len(obs)) + 1e-6)  # unbiased (first order)


# ------------------------------------------------------------------------------ dynamics
def _pitch_after_flip(sim: LandingSim, t_after_s: float = 0.1) -> float:
    sim.launch(2.5, 60.0, seed=0, **NOMINAL)
    sim.flip(8.0)
    sim.advance(int(round(t_after_s / sim.world.timestep_s)))
    return sim.pitch_deg


def test_twin_motors_are_weaker_and_slower():
    cfg = TwinConfig()
    twin = HardwareTwinEnv(cfg).sim
    assert twin.thrust_gain == pytest.approx(0.97)
    assert twin.motor_params.tau_rise_s == pytest.approx(0.05 * 1.1)
    assert twin.motor_params.tau_fall_s == pytest.approx(0.15 * 1.1)
    train = InvertedLandingEnv(domain_randomization=False).sim
    p_train, p_twin = _pitch_after_flip(train), _pitch_after_flip(twin)
    gain_only = _pitch_after_flip(LandingSim(thrust_gain=0.97))
    lag_only = _pitch_after_flip(LandingSim(motors=cfg.motors()))
    # 100 ms into an 8 N mm flip: training 18.8 deg, gain alone 17.8, lags alone 17.5, twin 16.5.
    assert p_train == pytest.approx(18.8, abs=0.5)
    assert p_twin < gain_only < p_train and p_twin < lag_only < p_train
    assert p_twin == pytest.approx(0.88 * p_train, abs=0.02 * p_train)


def test_mass_and_inertia_are_drawn_outside_the_training_randomization():
    env = HardwareTwinEnv()
    masses, iyys = [], []
    for s in range(200):
        _, info = env.reset(seed=s, options={"condition": (2.0, 45.0)})
        masses.append(info["total_mass_kg"])
        iyys.append(info["total_iyy"])
        assert env.sim.mass_kg == info["total_mass_kg"] and env.sim.iyy == info["total_iyy"]
    zm = (np.array(masses) - TRAINING_MASS_KG) / TRAINING_MASS_STD_KG
    zi = (np.array(iyys) - TRAINING_IYY) / TRAINING_IYY_STD
    for z in (zm, zi):
        assert np.all(np.abs(z) > 2.0) and np.all(np.abs(z) <= 3.0)
        assert 0.3 < np.mean(z > 0) < 0.7  # both directions occur
    # reset options override the draw
    _, info = env.reset(seed=0, options={"condition": (2.0, 45.0), **NOMINAL})
    assert info["total_mass_kg"] == TRAINING_MASS_KG and info["total_iyy"] == TRAINING_IYY


def test_tracking_error_and_commanded_condition_in_info():
    env = HardwareTwinEnv()
    flown = np.array(
        [
            [env.reset(seed=s, options={"condition": (2.5, 45.0)})[1][k] for k in ("v_mps", "phi_deg")]
            for s in range(200)
        ]
    )
    assert flown[:, 0].std() == pytest.approx(0.02 * 2.5, rel=0.2)
    assert flown[:, 1].std() == pytest.approx(1.0, rel=0.2)
    info = None
    env.reset(seed=0, options={"condition": (2.5, 45.0)})
    for _ in range(200):
        _, _, terminated, _, info = env.step(NO_TRIGGER)
        if terminated:
            break
    assert info["v_cmd_mps"] == 2.5 and info["phi_cmd_deg"] == 45.0 and info["v_mps"] != 2.5


# ------------------------------------------------------------------------------ feasibility
def test_feasible_region_matches_the_paper():
    for v, phi in ((2.25, 70.0), (2.75, 40.0), (2.50, 40.0), (1.5, 30.0)):
        assert feasible(v, phi), (v, phi)
    assert not feasible(3.5, 90.0)
    plan = approach_plan(3.5, 90.0)
    assert plan.start_height_m == pytest.approx(2.1 - 0.012 - (3.5**2 / 6 + 0.4 * 3.5))
    assert max_speed_mps(90.0) == pytest.approx(2.288, abs=1e-3)
    assert feasible(max_speed_mps(60.0) - 1e-6, 60.0) and not feasible(max_speed_mps(60.0) + 1e-3, 60.0)
    region = feasible_region()
    assert 0.4 < region.feasible.mean() < 0.8  # a sub-region, not all of it
    assert set(default_conditions()) == {(r.v_mps, r.phi_deg) for r in region[region.feasible].itertuples()}
    # A gentler robot reaches less.
    assert not feasible(2.25, 70.0, TwinConfig(max_accel_mps2=2.0))


def test_infeasible_condition_raises_naming_it():
    with pytest.raises(ValueError, match=r"V=3\.5 m/s, phi=90 deg.*infeasible"):
        HardwareTwinEnv(condition=(3.5, 90.0))
    env = HardwareTwinEnv()
    with pytest.raises(ValueError, match=r"V=3\.4 m/s, phi=80 deg"):
        env.reset(seed=0, options={"condition": (3.4, 80.0)})
    with pytest.raises(ValueError, match=r"V=3\.5 m/s, phi=90 deg"):
        twin_trials(ScriptedPolicy(), [(1.5, 30.0), (3.5, 90.0)], 1)


def test_random_conditions_are_feasible_and_config_is_validated():
    env = HardwareTwinEnv()
    for s in range(30):
        _, info = env.reset(seed=s)
        assert feasible(info["v_cmd_mps"], info["phi_cmd_deg"])
    for bad in (
        {"latency_s": 0.015},
        {"thrust_gain": 0.0},
        {"max_accel_mps2": -1.0},
        {"mass_offset_std": (3.0, 2.0)},
        {"velocity_noise_std_mps": float("nan")},
    ):
        with pytest.raises(ValueError, match=next(iter(bad))):
            TwinConfig(**bad)
    with pytest.raises(ValueError, match="obs_noise_std"):
        HardwareTwinEnv(obs_noise_std=(0.01, 0.0, 0.0))


# ------------------------------------------------------------------------------ trials
def test_twin_trials_round_trip_and_reproducible(tmp_path):
    policy = ScriptedPolicy(tau_trigger_s=0.25)
    conds = [(2.25, 70.0), (2.75, 40.0), (2.50, 40.0)]
    df = twin_trials(policy, conds, trials_per_condition=3, seed=7)
    assert len(df) == 9 and df.trial_id.is_unique
    assert list(df.columns[:5]) == ["trial_id", "V_mps", "phi_deg", "pads_attached", "body_contact"]
    assert df.source.str.startswith("hardware twin").all() and "outcome" in df
    assert set(df.outcome) <= {"four_leg", "two_leg", "failure"}
    assert df.tau_trg_s.between(0.2, 0.3).all()  # the scripted trigger, seen through the twin's sensing
    path = write_trials(df, tmp_path / "twin.csv")
    back = load_trials(path)
    pd.testing.assert_frame_equal(back[df.columns], df, check_dtype=False)
    again = twin_trials(policy, conds, trials_per_condition=3, seed=7)
    pd.testing.assert_frame_equal(again, df)
    other = twin_trials(policy, conds, trials_per_condition=3, seed=8)
    assert not other.notes.equals(df.notes)


def test_twin_per_condition_and_against_simulation():
    trials = pd.DataFrame(
        {
            "V_mps": [2.0, 2.5, 2.0, 1.5, 2.5, 2.0],
            "phi_deg": [40.0, 60.0, 40.0, 30.0, 60.0, 40.0],
            "outcome": ["four_leg", "two_leg", "two_leg", "four_leg", "failure", "four_leg"],
        }
    )
    per = twin_per_condition(trials)
    assert per[["V_mps", "phi_deg"]].values.tolist() == [[1.5, 30.0], [2.0, 40.0], [2.5, 60.0]]  # sorted
    assert per["n_trials"].tolist() == [1, 3, 2]
    assert per["twin_four_leg_rate"].tolist() == pytest.approx([1.0, 2 / 3, 0.0])
    # (2.5, 60) has one two-leg and one failure: the tie goes to the outcome flown first.
    assert per["outcome"].tolist() == ["four_leg", "four_leg", "two_leg"]
    # A 3 x 3 simulated grid; the three conditions sit on cells with rates 0.9, 0.5 and 0.2.
    grid = [(v, phi) for v in (1.5, 2.0, 2.5) for phi in (30.0, 40.0, 60.0)]
    sim = {(1.5, 30.0): 0.9, (2.0, 40.0): 0.5, (2.5, 60.0): 0.2}
    rates = pd.DataFrame(
        {
            "v_mps": [v for v, _ in grid],
            "phi_deg": [p for _, p in grid],
            "four_leg_rate": [sim.get(c, 0.0) for c in grid],
            "two_leg_rate": 0.0,
            "n": 30,
        }
    )
    matched, summary = twin_vs_sim(per, rates)
    assert matched["sim_four_leg_rate"].tolist() == [0.9, 0.5, 0.2]
    assert matched["twin_four_leg_rate"].tolist() == pytest.approx([1.0, 2 / 3, 0.0])
    assert summary["n_trials"] == 6 and summary["n_conditions"] == 3
    assert summary["twin_four_leg_rate"] == pytest.approx(3 / 6)  # over trials: (1 + 2 + 0) / 6
    assert summary["sim_four_leg_rate"] == pytest.approx(1.6 / 3)
    assert summary["correlation"] == pytest.approx(0.96312, abs=1e-5)  # Pearson of (1, 2/3, 0) and (0.9, 0.5, 0.2)
    # One condition only: no correlation to speak of.
    _, one = twin_vs_sim(twin_per_condition(trials[trials.V_mps == 2.0]), rates)
    assert one["twin_four_leg_rate"] == pytest.approx(2 / 3) and math.isnan(one["correlation"])
    with pytest.raises(ValueError, match="lacks column"):
        twin_per_condition(trials.drop(columns="outcome"))
    with pytest.raises(ValueError, match="empty"):
        twin_per_condition(trials.iloc[:0])
    with pytest.raises(ValueError, match="twin_per_condition"):
        twin_vs_sim(trials, rates)


# ------------------------------------------------------------------------------ robustness
def test_latency_sweep_flies_the_same_trials_at_each_latency():
    """0-30 ms on the 10 ms mocap grid by default; each latency is twin_trials with only the latency
    changed and the same seeds, so the default 10 ms slice is exactly the twin's own trials."""
    assert LATENCY_SWEEP_S == (0.0, 0.01, 0.02, 0.03) and TwinConfig().latency_s in LATENCY_SWEEP_S
    policy, conds = ScriptedPolicy(tau_trigger_s=0.25), [(2.75, 40.0), (2.25, 70.0)]
    sweep = latency_sweep(policy, (0.0, 0.01), conds, trials_per_condition=2, seed=3)
    assert sweep["latency_s"].tolist() == [0.0] * 4 + [0.01] * 4
    alone = twin_trials(policy, conds, trials_per_condition=2, seed=3)
    pd.testing.assert_frame_equal(
        sweep[sweep.latency_s == 0.01].drop(columns="latency_s").reset_index(drop=True), alone
    )
    # The latency moves the tau the policy saw at the trigger (its cue is older), not the trial seeds.
    zero = sweep[sweep.latency_s == 0.0].reset_index(drop=True)
    assert (zero["trial_id"] == alone["trial_id"]).all() and not np.allclose(zero["tau_trg_s"], alone["tau_trg_s"])
    with pytest.raises(ValueError, match="multiple of the 10 ms mocap period"):
        latency_sweep(policy, (0.005,), conds, 1)
    with pytest.raises(ValueError, match="repeats a value"):
        latency_sweep(policy, (0.01, 0.01), conds, 1)
    with pytest.raises(ValueError, match="latencies_s is empty"):
        latency_sweep(policy, (), conds, 1)


def _latency_trials() -> pd.DataFrame:
    """Two latencies x four trials: at 0 ms three four-leg landings and one two-leg one; at 20 ms one
    four-leg landing (phi 40), one two-leg and two failures with body contact."""
    rows = []
    for lat, outcomes, bodies in (
        (0.0, ["four_leg", "four_leg", "four_leg", "two_leg"], [False, False, False, False]),
        (0.02, ["four_leg", "two_leg", "failure", "failure"], [False, False, True, True]),
    ):
        for (v, phi), o, b in zip([(2.0, 40.0), (2.5, 40.0), (2.0, 70.0), (2.5, 70.0)], outcomes, bodies):
            rows.append({"latency_s": lat, "V_mps": v, "phi_deg": phi, "outcome": o, "body_contact": b})
    return pd.DataFrame(rows)


def test_latency_table_counts_outcomes_per_latency():
    table = latency_table(_latency_trials())
    assert list(table.columns) == LATENCY_COLUMNS and table["latency_ms"].tolist() == [0.0, 20.0]
    zero, twenty = table.iloc[0], table.iloc[1]
    assert not zero["default"] and not twenty["default"]  # the default 10 ms is not in this table
    assert zero.four_leg_rate == 0.75 and zero.n_failures == 1 and zero.two_leg_share_of_failures == 1.0
    assert zero.body_contact_share_of_failures == 0.0
    assert zero.low_phi_four_leg_rate == 1.0 and zero.steep_phi_four_leg_rate == 0.5  # phi 40 vs phi 70
    assert twenty.four_leg_rate == 0.25 and twenty.n_failures == 3 and twenty.n_conditions == 4
    assert twenty.two_leg_share_of_failures == pytest.approx(1 / 3)
    assert twenty.body_contact_share_of_failures == pytest.approx(2 / 3)
    assert twenty.low_phi_four_leg_rate == 0.5 and twenty.steep_phi_four_leg_rate == 0.0
    assert table["sim_four_leg_rate"].isna().all()  # no simulated map given
    # With a map: the rates of the nearest cells (0.9 at phi 40, 0.3 at phi 70) and the correlation.
    cells = [(v, phi) for v in (2.0, 2.5) for phi in (40.0, 70.0)]
    rates = pd.DataFrame(
        {
            "v_mps": [v for v, _ in cells],
            "phi_deg": [p for _, p in cells],
            "four_leg_rate": [0.9 if p == 40.0 else 0.3 for _, p in cells],
            "two_leg_rate": 0.0,
            "n": 20,
        }
    )
    mapped = latency_table(_latency_trials(), rates)
    assert mapped["sim_four_leg_rate"].tolist() == pytest.approx([0.6, 0.6])
    assert mapped["correlation"].iloc[0] == pytest.approx(0.57735, abs=1e-5)  # (1, 1, 1, 0) against (.9, .9, .3, .3)
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['latency_s'\]"):
        latency_table(_latency_trials().drop(columns="latency_s"))


def test_the_twin_reading_says_where_it_contradicts_the_paper():
    """Sec. III-B: failures two-leg without body contact; low angles reliable; four-leg where the map is high."""
    from invland_lib.report.index import twin_reading
    from invland_lib.report.sentences import sentence

    table = latency_table(_latency_trials())
    reading = twin_reading(table)
    assert reading["latencies_ms"] == [0.0, 20.0] and reading["n_trials"] == 4
    assert [r["four_leg_rate"] for r in reading["rates"]] == [0.75, 0.25]
    two_leg, low_angles = reading["statements"]  # no simulated map: no correlation statement
    # 0 ms: all failures two-leg (agrees); 20 ms: one of three (contradicts).
    assert two_leg["contradicted_ms"] == [20.0] and two_leg["where"] == "some"
    assert low_angles["contradicted_ms"] == [] and low_angles["where"] == "none"
    text = sentence("twin", **reading)
    assert "Its four-leg rate is 0.75 at 0 ms, 0.25 at 20 ms." in text  # the table's numbers
    assert "(failures were two-leg contacts without body or propeller collisions) at 20 ms" in text
    worse = twin_reading(table.assign(body_contact_share_of_failures=1.0, two_leg_share_of_failures=0.0))
    assert worse["statements"][0]["where"] == "every" and worse["statements"][0]["contradicted_ms"] == [0.0, 20.0]
    with pytest.raises(ValueError, match="lacks column"):
        twin_reading(table.drop(columns="default"))


def test_wilson_interval():
    lo, hi = wilson_interval(8, 10)
    assert (lo, hi) == pytest.approx((0.4902, 0.9433), abs=1e-4)
    assert wilson_interval(0, 20)[0] == 0.0 and wilson_interval(20, 20)[1] == 1.0


def test_robustness_studies_on_a_tiny_budget():
    policies = {"early": ScriptedPolicy(tau_trigger_s=0.25), "late": ScriptedPolicy(tau_trigger_s=0.2)}
    noise = noise_study(policies, [0.0, 2.0], n_episodes=6, seed=0, workers=2, progress=False)
    assert list(noise.columns) == NOISE_COLUMNS and len(noise) == 4
    mis = mismatch_study(policies, [0.0, 1.0], [0.0, -3.0], n_episodes=6, seed=0, workers=1, progress=False)
    assert list(mis.columns) == MISMATCH_COLUMNS and len(mis) == 8
    for df in (noise, mis):
        assert (df.n == 6).all()
        assert df.four_leg_rate.between(0, 1).all()
        assert (df.ci_low <= df.four_leg_rate).all() and (df.four_leg_rate <= df.ci_high).all()
        assert (df.ci_low >= 0).all() and (df.ci_high <= 1).all()
    assert set(mis.offset_std.round(6)) == {0.0, 2.0, -2.0}
    assert mis["seed"].isna().all()  # policies given alone: no training seed
    # One policy per training seed: the same approaches for every seed, and the per-episode table
    # the rate table is made from (the two zero offsets are one robot, listed under both).
    by_seed = {"early": {3: policies["early"], 4: policies["late"]}}
    trials = mismatch_trials(by_seed, [0.0, 1.0], [0.0], n_episodes=6, seed=0, workers=1, progress=False)
    assert list(trials.columns) == MISMATCH_TRIAL_COLUMNS and len(trials) == 2 * 3 * 6
    assert trials.groupby("seed")["approach"].apply(list).tolist() == [list(range(6)) * 3] * 2
    rates = rate_table(trials)
    assert rates["seed"].tolist() == [3, 3, 3, 4, 4, 4]
    late = mis[mis.policy == "late"].drop(columns=["policy", "seed"]).iloc[:3].reset_index(drop=True)  # no Iyy -3
    pd.testing.assert_frame_equal(rates[rates.seed == 4].drop(columns=["policy", "seed"]).reset_index(drop=True), late)
    # Workers do not change results; zero offsets of both parameters are the same robot.
    serial = noise_study(policies, [0.0, 2.0], n_episodes=6, seed=0, workers=1, progress=False)
    pd.testing.assert_frame_equal(serial, noise)
    zero = mis[mis.offset == 0].set_index(["policy", "parameter"]).four_leg_rate.unstack()
    assert (zero["mass"] == zero["iyy"]).all()
    with pytest.raises(ValueError, match="n_episodes"):
        noise_study(policies, [0.0], n_episodes=0)
    with pytest.raises(ValueError, match="noise_levels"):
        noise_study(policies, [-1.0], n_episodes=1)
