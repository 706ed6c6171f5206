"""Landing on tilted surfaces in numbers (invland_lib.experiments.surfaces): sweeps per surface angle,
the trigger by surface, the sentence's values; and the surfaces train config's per-episode draw."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from invland_lib.eval.sweep import landing_rates, sweep
from invland_lib.experiments import surfaces
from invland_lib.learn.policies import ScriptedPolicy
from invland_lib.learn.training import load_config, make_env
from invland_lib.report.sentences import sentence


def test_at_180_deg_the_surface_sweep_is_the_plain_sweep_and_a_tilt_changes_it():
    trials = surfaces.surface_trials({"scripted": ScriptedPolicy()}, [135, 180], [2.0, 3.0], [60.0, 90.0], 2, seed=3)
    assert sorted(trials["surface_angle_deg"].unique()) == [135.0, 180.0] and len(trials) == 16
    plain = landing_rates(sweep(ScriptedPolicy(), [2.0, 3.0], [60.0, 90.0], 2, seed=3, workers=1, progress=False))
    rates = surfaces.surface_rates(trials)
    ceiling = (
        rates[rates.surface_angle_deg == 180.0].drop(columns=["policy", "surface_angle_deg"]).reset_index(drop=True)
    )
    pd.testing.assert_frame_equal(ceiling, plain)  # bit-identical: same seeds, same plane
    tilted = rates[rates.surface_angle_deg == 135.0]
    # same approaches relative to the plane, so the same trigger; what follows the flip differs
    assert np.allclose(tilted["mean_tau_trg_s"].to_numpy(), ceiling["mean_tau_trg_s"].to_numpy(), atol=1e-9)
    assert not np.array_equal(tilted["mean_reward"].to_numpy(), ceiling["mean_reward"].to_numpy())
    with pytest.raises(ValueError, match="angles lists a surface twice"):
        surfaces.surface_trials({"s": ScriptedPolicy()}, [135, 135.0], [2.0], [60.0], 1)
    with pytest.raises(ValueError, match="surface_angle_deg must be in"):
        surfaces.surface_trials({"s": ScriptedPolicy()}, [190], [2.0], [60.0], 1)


def _rates(policy: str, angle: float, four: list[float], trig: list[float], tau: list[float], my: list[float]):
    return pd.DataFrame(
        {
            "policy": policy,
            "surface_angle_deg": angle,
            "v_mps": [2.0, 3.0],
            "phi_deg": 60.0,
            "n": 10,
            "four_leg_rate": four,
            "trigger_rate": trig,
            "mean_tau_trg_s": tau,
            "mean_my_nmm": my,
        }
    )


def test_the_trigger_by_surface_weights_cells_by_their_triggered_trials():
    rates = pd.concat(
        [
            _rates("surfaces", 90.0, [0.5, 0.4], [1.0, 0.5], [0.20, 0.30], [5.0, 8.0]),
            _rates("surfaces", 180.0, [1.0, 1.0], [1.0, 0.0], [0.25, math.nan], [6.0, math.nan]),
            _rates("paper", 90.0, [0.1, 0.0], [1.0, 1.0], [0.2, 0.2], [7.0, 7.0]),
            _rates("paper", 180.0, [0.9, 0.7], [1.0, 1.0], [0.2, 0.2], [7.0, 7.0]),
        ]
    )
    s = surfaces.trigger_by_surface(rates).set_index(["policy", "surface_angle_deg"])
    row = s.loc[("surfaces", 90.0)]
    assert row["tau_trg_s"] == pytest.approx((10 * 0.20 + 5 * 0.30) / 15, abs=1e-12)
    assert row["my_nmm"] == pytest.approx((10 * 5.0 + 5 * 8.0) / 15, abs=1e-12)
    assert (row["mean_four_leg_rate"], row["share_cells_landing"], row["trigger_rate"]) == (0.45, 0.5, 0.75)
    assert s.loc[("surfaces", 180.0), "tau_trg_s"] == 0.25  # a cell that never triggered has no weight
    values = surfaces.surfaces_values(s.reset_index())
    assert (values["ceiling_deg"], values["steepest_deg"]) == (180.0, 90.0)
    assert (values["rate_at_ceiling"], values["rate_at_steepest"], values["share_landing_at_steepest"]) == (
        1.0,
        0.45,
        0.5,
    )
    assert (values["ceiling_rate_at_ceiling"], values["ceiling_rate_at_steepest"]) == pytest.approx((0.8, 0.05))
    assert not values["trigger_same"] and values["tau_at"]["steepest"] == pytest.approx(0.2333, abs=1e-4)
    text = sentence("surfaces", **values)
    assert "lands on four legs in 100% of trials at 180 deg and 45% at 90 deg (50% of cells at >= 0.5)" in text
    assert "its trigger moves from tau = 0.250 s, My = 6.00 N mm to tau = 0.233 s, My = 6.00 N mm." in text
    with pytest.raises(ValueError, match="lack column"):
        surfaces.trigger_by_surface(rates.drop(columns="mean_my_nmm"))


def test_the_surfaces_config_draws_each_episodes_surface_from_90_to_180_deg():
    config = load_config("surfaces_quick")
    assert config.env["surface_angle_range_deg"] == [90.0, 180.0] and config.episodes == 3000
    env = make_env(config)
    drawn = []
    for k in range(8):
        env.reset(seed=k)
        drawn.append(env.sim.surface_angle_deg)
    env.reset(seed=7)
    again = env.sim.surface_angle_deg
    assert again == drawn[7]  # seeded
    assert 90.0 <= min(drawn) and max(drawn) <= 180.0 and np.ptp(drawn) > 30.0


@pytest.mark.slow
def test_the_training_log_records_each_episodes_surface(tmp_path):
    from invland_lib.learn.training import read_log, train

    config = load_config("surfaces_quick").replace(episodes=4, checkpoint_every=2)
    train(config, 0, tmp_path / "run", progress=False)
    log = read_log(tmp_path / "run")
    assert len(log) == 4 and log["surface_angle_deg"].between(90.0, 180.0).all()
    assert log["surface_angle_deg"].nunique() == 4  # a draw per episode
