"""The options that switch between the paper's text and the authors' Gazebo simulator, the
presets that combine them (docs/reference.md §9-§11), and the fidelity table that judges the
paper's landing-map trends under ``authors_gazebo`` (§8.3, §10.3), pinned with numbers."""

import json
import math
from pathlib import Path

import gymnasium as gym
import mujoco
import numpy as np
import pandas as pd
import pytest

import invland_lib  # noqa: F401  (registers the env)
from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.envs.presets import (
    DEFAULTS,
    INFERRED_OPTIONS,
    PRESETS,
    SWEEP_PRESETS,
    check_preset,
    inferred_option,
    preset_kwargs,
    resolved_options,
    sweep_preset,
)
from invland_lib.eval.sweep import apply_policy_mode, landing_rates, run_episode, sweep, sweep_tables
from invland_lib.experiments.approach import APPROACH_COLUMNS, approach_by_phi, approach_offsets
from invland_lib.learn.policies import ScriptedPolicy
from invland_lib.learn.training import ConfigError, load_config, make_env
from invland_lib.pipeline.profiles import load_profile
from invland_lib.provenance import read_parquet_provenance, sha256_file
from invland_lib.report.fidelity import PRESET as PRESET_NAME
from invland_lib.report.fidelity import TARGETS, approach_values, fidelity_table, run_summary
from invland_lib.report.index import FIDELITY_COLUMNS
from invland_lib.report.sentences import sentence
from invland_lib.sim import simulator as simulator_module
from invland_lib.sim.model import gear_mass_properties, leg_geometry, swing_hinge_axis, total_mass_properties
from invland_lib.sim.params import GRAVITY, MASS_PROPERTIES, RobotParams, WorldParams
from invland_lib.sim.sensing import TAU_DENOM_EPS, sensed_cues
from invland_lib.sim.simulator import LandingSim, Outcome, fly_scripted

SCRIPTED = ScriptedPolicy(0.236, 7.8)  # the deployed network's trigger tau and a near-cap moment (§8.2, §12)


# ------------------------------------------------------------------------------ decision clock
def test_random_phase_spreads_tau_at_the_trigger_by_one_decision_period():
    env = InvertedLandingEnv(condition=(2.5, 60.0), domain_randomization=False)  # phase "random" by default
    taus, phases = [], []
    for seed in range(60):
        info, _ = run_episode(env, SCRIPTED, seed=seed)
        taus.append(info["tau_trg_s"])
        phases.append(info["clock_phase_s"])
    spread = max(taus) - min(taus)
    assert 0.007 <= spread <= 0.0105  # one 10 ms period, in whole 1 ms steps
    assert set(np.round(np.array(phases) * 1000).astype(int)) <= set(range(10))
    assert len(set(phases)) >= 8
    # The phase comes from the episode's seed.
    assert run_episode(env, SCRIPTED, seed=7)[0]["clock_phase_s"] == phases[7]
    # Phase-locked: every run of the cell triggers at the same tau.
    locked = InvertedLandingEnv(condition=(2.5, 60.0), domain_randomization=False, decision_phase=0.0)
    assert len({run_episode(locked, SCRIPTED, seed=s)[0]["tau_trg_s"] for s in range(5)}) == 1


def test_phase_zero_reproduces_the_phase_locked_simulator_exactly():
    """Numbers recorded with the simulator before the clock options existed (same seeds)."""
    env = InvertedLandingEnv(condition=(2.3, 50.0), decision_phase=0.0)
    before = [
        (18, 0.22986261546611786, 4, False, 156.0730051237425, 0.03912045956069259, 0.384, 5.66666042804718),
        (18, 0.22986237704753876, 4, False, 127.47989022519839, 0.03811709638362659, 0.382, 5.666657119989395),
    ]
    for seed, want in zip((3, 11), before):
        info, traj = run_episode(env, SCRIPTED, seed=seed, record=True)
        got = (
            info["steps"],
            info["tau_trg_s"],
            info["pads_attached"],
            info["body_contact"],
            info["pitch_impact_deg"],
            info["total_mass_kg"],
            info["t_first_impact_s"],
            float(traj.tau_s.sum()),
        )
        assert got[:4] == want[:4] and got[5] == want[5]
        assert got[4] == pytest.approx(want[4], rel=1e-12) and got[7] == pytest.approx(want[7], rel=1e-12)
        assert got[6] == pytest.approx(want[6], abs=1e-9)
        assert info["clock_phase_s"] == 0.0 and info["obs_age_s"] == 0.0


def test_observation_age_shows_the_state_of_that_long_ago():
    """Phase 3 ms, age 6 ms: each decision sees the state 6 ms before it, i.e. exactly what a
    phase-7 ms clock without age sees one period earlier."""
    v, phi = 2.5, 60.0
    vz = v * math.sin(math.radians(phi))
    kw = {"condition": (v, phi), "domain_randomization": False}
    aged = InvertedLandingEnv(decision_phase=0.003, observation_age=0.006, **kw)
    fresh = InvertedLandingEnv(decision_phase=0.007, **kw)
    obs, info = aged.reset(seed=0)
    assert info["clock_phase_s"] == pytest.approx(0.003) and info["obs_age_s"] == pytest.approx(0.006)
    assert aged.sim.time_s == pytest.approx(0.003)  # launch ran the approach to the first decision
    # The first sample falls 3 ms before the launch: the launch state moved back along its course.
    assert obs[2] == pytest.approx(0.4 * vz + vz * 0.003, rel=1e-6)
    aged_seq, fresh_seq = [], [fresh.reset(seed=0)[0]]
    for _ in range(6):
        aged_seq.append(aged.step(np.array([-1.0, 0.0]))[0])
        fresh_seq.append(fresh.step(np.array([-1.0, 0.0]))[0])
    np.testing.assert_array_equal(np.array(aged_seq), np.array(fresh_seq[:6]))
    assert np.abs(np.array(aged_seq)[:, 2] - np.array(fresh_seq[1:])[:, 2]).min() > 0.02  # 10 ms apart
    env = InvertedLandingEnv(observation_age="random")
    ages_ms = [env.reset(seed=s)[1]["obs_age_s"] * 1000 for s in range(40)]
    assert np.allclose(ages_ms, np.round(ages_ms)) and set(np.round(ages_ms).astype(int)) <= set(range(10))
    assert len(set(np.round(ages_ms))) >= 7


# ------------------------------------------------------------------------------ approach
@pytest.mark.parametrize("mass_set", ["paper", "authors_gazebo"])
def test_velocity_hold_settles_at_the_feed_forward_deficit_over_the_gain(mass_set):
    robot = RobotParams(**MASS_PROPERTIES[mass_set])
    world = WorldParams(approach="velocity_hold", max_time_before_trigger_s=2.0)
    sim = LandingSim(robot=robot, world=world)
    sim.launch(0.3, 90.0, d_ceil_m=2.0)
    for _ in range(150):
        sim.step_decision()
    deficit_n = (robot.total_mass_kg - world.approach_ctrl_mass_kg) * GRAVITY
    predicted = deficit_n / world.approach_vz_gain_n_per_mps  # 0.106 (paper) or 0.210 m/s (authors)
    assert 0.3 - sim.velocity_mps[2] == pytest.approx(predicted, rel=0.005)
    assert predicted == pytest.approx({"paper": 0.1065, "authors_gazebo": 0.2101}[mass_set], abs=5e-4)


def test_approach_offsets_are_the_flip_state_against_the_commanded_velocity():
    """approach_offsets: vz and vx at a scripted flip minus V sin(phi) and V cos(phi), the sweep
    launch of the preset. Under authors_gazebo (the authors' controller, §10.5) the sag is the
    deficit plus the saturating integral over the gain (0.21-0.28 m/s) and the x integral pulls vx
    back a few mm/s at phi = 30 (none at 90); the inferred approach pitch, an option flown with the
    plain velocity hold, builds the excess at phi = 30; under paper the approach holds the velocity."""
    table = approach_offsets(v_values=(2.0,), phi_values=(30.0, 90.0), seeds=2)
    assert table[table.phi_deg == 90.0].vx_offset_mps.abs().max() < 1e-12, table
    assert table[table.phi_deg == 30.0].vx_offset_mps.between(-0.01, -0.002).all(), table
    assert list(table.columns) == APPROACH_COLUMNS and len(table) == 4
    env = InvertedLandingEnv(
        preset="authors_gazebo", domain_randomization=False, **sweep_preset("authors_gazebo")["env"]
    )
    o = fly_scripted(env.sim, 2.0, 30.0, tau_trigger_s=0.236, my_nmm=7.8, seed=1)
    row = table[(table.phi_deg == 30.0) & (table.seed == 1)].iloc[0]
    assert row.vz_offset_mps == o.vz_trg_mps - 2.0 * math.sin(math.radians(30.0))
    assert row.t_trigger_s == o.t_trigger_s
    assert (-table.vz_offset_mps).between(0.24, 0.29).all(), table
    # vx with the pitch option: its excess (test_approach_pitch_builds_the_authors_vx_excess), none at 90.
    pitched = approach_offsets(
        v_values=(2.0,), phi_values=(30.0, 90.0), seeds=2, options=inferred_option("approach pitch")
    )
    assert pitched[pitched.phi_deg == 90.0].vx_offset_mps.abs().max() < 1e-12
    assert pitched[pitched.phi_deg == 30.0].vx_offset_mps.between(0.04, 0.07).all(), pitched
    assert (-pitched.vz_offset_mps).between(0.19, 0.215).all(), pitched  # the deficit over the gain alone
    paper = approach_offsets(v_values=(2.0,), phi_values=(30.0,), seeds=2, preset="paper")
    assert paper.vz_offset_mps.abs().max() < 1e-4
    with pytest.raises(ValueError, match="seeds must be an integer >= 1"):
        approach_offsets(seeds=0)


def test_the_authors_approach_offsets_are_those_of_the_reference_document():
    """invland_lib.facts.AUTHORS_APPROACH_OFFSETS_MPS against docs/reference.md §10.1's table."""
    from invland_lib.facts import AUTHORS_APPROACH_OFFSETS_MPS as ref

    doc = (Path(__file__).resolve().parents[2] / "docs" / "reference.md").read_text()
    section = doc[doc.index("### §10.1") : doc.index("### §10.2")]
    vz = ref["vz_by_phi"]
    assert f"vz offset about {vz[30.0]:.2f} m/s at phi = 30, {vz[45.0]:.2f} at 45, {vz[90.0]:.2f} at 90" in section
    assert f"vx offset about +{ref['vx_by_phi'][30.0]:.2f} at 30" in section
    assert f"(mean {-ref['vz_mean']:.2f})" in section and f"(mean {ref['vx_mean']:.2f})" in section


def test_approach_by_phi_sets_ours_beside_the_authors_and_says_whether_the_trend_holds():
    """docs/reference.md §10.1: -0.24, -0.19 and -0.14 m/s at phi 30, 45, 90 (none at 60). Our sag
    (the authors' controller, §10.5) grows by about 0.03 m/s from phi = 90 to 30, less than their
    0.10, so the sentence says the trend is not reproduced; a table with the authors' own trend
    reads as reproduced."""
    table = approach_offsets(v_values=(1.5, 3.5), phi_values=(30.0, 60.0, 90.0), seeds=1)
    by = approach_by_phi(table).set_index("phi_deg")
    assert by.loc[30.0, "authors_vz_offset_mps"] == -0.24 and by.loc[90.0, "authors_vz_offset_mps"] == -0.14
    assert math.isnan(by.loc[60.0, "authors_vz_offset_mps"]) and by.loc[30.0, "authors_vx_offset_mps"] == 0.06
    assert by.loc[30.0, "vz_offset_mps"] == pytest.approx(table[table.phi_deg == 30.0].vz_offset_mps.mean())
    growth = by.loc[90.0, "vz_offset_mps"] - by.loc[30.0, "vz_offset_mps"]
    assert 0.02 < growth < 0.05  # the sag grows towards shallow phi (a longer approach: more integral)
    values = approach_values(table)
    assert values["sag_growth"] == pytest.approx(growth) and values["authors_sag_growth"] == pytest.approx(0.10)
    assert values["reproduced"] is False and (values["steep_phi_deg"], values["shallow_phi_deg"]) == (90.0, 30.0)
    assert f"the authors' sag grows by 0.10 m/s and ours by {growth:.2f}" in sentence("approach", **values)
    theirs = pd.DataFrame(
        {"phi_deg": [30.0, 45.0, 90.0], "vz_offset_mps": [-0.25, -0.19, -0.14], "vx_offset_mps": 0.05}
    )
    assert approach_values(theirs)["reproduced"] is True
    with pytest.raises(ValueError, match="lacks column"):
        approach_by_phi(table.drop(columns="vx_offset_mps"))


def test_approach_figure_draws_vz_and_vx_beside_the_authors():
    """Left panel vz, right panel vx: our mean over V (black) from approach_by_phi, the authors'
    per-angle points (§10.1: three in vz, one in vx at phi = 30) and their means as lines."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from invland_lib.facts import AUTHORS_APPROACH_OFFSETS_MPS as ref
    from invland_lib.report.fidelity import approach_figure

    table = pd.DataFrame(
        {
            "v_mps": [1.5, 1.5, 3.5, 3.5],
            "phi_deg": [30.0, 90.0, 30.0, 90.0],
            "vz_offset_mps": [-0.30, -0.10, -0.20, -0.14],
            "vx_offset_mps": [0.08, 0.0, 0.04, 0.0],
        }
    )
    fig = approach_figure(table, title="t")
    vz_ax, vx_ax = fig.axes
    for ax, axis, ours in ((vz_ax, "vz", [-0.25, -0.12]), (vx_ax, "vx", [0.06, 0.0])):
        lines = {ln.get_label(): ln for ln in ax.get_lines()}
        assert np.allclose(lines["authors_gazebo, mean over V"].get_ydata(), ours)
        authors = lines["authors' data (reference §10.1)"]
        assert list(authors.get_xdata()) == sorted(ref[f"{axis}_by_phi"])
        assert list(authors.get_ydata()) == [ref[f"{axis}_by_phi"][p] for p in sorted(ref[f"{axis}_by_phi"])]
        assert f"authors' mean {ref[f'{axis}_mean']:+.2f} m/s" in lines
        assert ax.get_ylabel().startswith(f"{axis} at the flip")
    plt.close(fig)


@pytest.mark.parametrize("phi", [30.0, 90.0])
@pytest.mark.parametrize("v", [2.0, 3.0])
def test_authors_approach_sags_within_the_published_range(v, phi):
    """docs/reference.md §10.1: vz at the flip 0.07-0.30 m/s below V sin(phi) over the authors' grid."""
    env = InvertedLandingEnv(preset="authors_gazebo", condition=(v, phi), domain_randomization=False, tau0_s=0.5)
    info, _ = run_episode(env, SCRIPTED, seed=0)
    sag = v * math.sin(math.radians(phi)) - info["vz_trg_mps"]
    assert 0.07 <= sag <= 0.30
    # The paper's approach holds the launch velocity exactly.
    paper = InvertedLandingEnv(condition=(v, phi), domain_randomization=False)
    assert run_episode(paper, SCRIPTED, seed=0)[0]["vz_trg_mps"] == pytest.approx(
        v * math.sin(math.radians(phi)), abs=2e-5
    )


# Every authors_gazebo keyword and the docs/reference.md section that reads it (the report lists them).
AUTHORS_READ = {
    "reward_variant": "§6",
    "tau_gate_s": "§9.1",
    "observation_age": "§10.3",
    "approach": "§10.5",
    "motor_cut_clock": "§10.3",
    "mass_properties": "§10.2",
    "sensing_frame": "§10.3",
    "landing_class": "§9.2",
    "ceiling_friction": "§11",
    "pad_friction": "§11",
    "large_pad": "§11.3",
    "hip_axis_rotation_rad": "§11",
    "contact": "§11.4",  # matched to the ODE engine, not to a result
}


def test_authors_gazebo_holds_read_values_only_and_flies_level():
    """docs/reference.md §10.4: the approach pitch is inferred (fitted to the vx excess), so it is in no
    preset; the preset resolves to a level approach, and its keys are exactly the read ones."""
    assert set(PRESETS["authors_gazebo"]) == set(AUTHORS_READ)
    assert resolved_options("authors_gazebo")["approach_pitch_deg"] == 0.0
    assert set(INFERRED_OPTIONS) == {"approach pitch"}
    # the inferred value itself is in no preset (the option also names the approach it was fitted with)
    assert "approach_pitch_deg" not in PRESETS["authors_gazebo"] and "approach_pitch_deg" not in PRESETS["paper"]
    env = InvertedLandingEnv(preset="authors_gazebo", condition=(2.0, 30.0), domain_randomization=False)
    env.reset(seed=0)
    assert env.sim.pitch_deg == 0.0
    pitched = InvertedLandingEnv(
        preset="authors_gazebo", condition=(2.0, 30.0), domain_randomization=False, **inferred_option("approach pitch")
    )
    pitched.reset(seed=0)
    assert pitched.sim.pitch_deg == pytest.approx(-1.02, abs=1e-6)  # nose-down
    doc = (Path(__file__).resolve().parents[2] / "docs" / "reference.md").read_text()
    for section in set(AUTHORS_READ.values()):
        assert f"\n### {section} " in doc or f"\n## {section} " in doc, section
    assert "### §11.3 Which pad is the large one (read)" in doc and "pad 1, the front-left pad" in doc
    with pytest.raises(ValueError, match="unknown inferred option 'pitch'"):
        inferred_option("pitch")


@pytest.mark.parametrize("phi", [30.0, 60.0, 90.0])
def test_approach_pitch_is_held_and_tilts_the_thrust_by_g_sin_pitch(phi):
    """docs/reference.md §10.3: a nose-down pitch, scaled by cos(phi) / cos(30 deg), held to the
    trigger (symmetric thrust has no moment about the CoM). With the thrust at the weight, vx grows
    by g sin(pitch) per second and the sensor starts at tau0 * Vz below the ceiling."""
    world = WorldParams(approach_pitch_deg=2.0, max_time_before_trigger_s=2.0)
    sim = LandingSim(world=world)
    sim.launch(2.0, phi, seed=0)
    pitch = math.radians(2.0) * math.cos(math.radians(phi)) / math.cos(math.radians(30.0))
    assert world.approach_pitch_rad(phi) == pytest.approx(pitch, abs=1e-15)
    assert sim.pitch_deg == pytest.approx(-math.degrees(pitch), abs=1e-12)  # pitch_deg is nose-up
    assert sim.ceiling_distance_m == pytest.approx(0.4 * 2.0 * math.sin(math.radians(phi)), abs=1e-12)
    vx0 = sim.velocity_mps[0]
    for _ in range(20):
        sim.step_decision()
    assert sim.pitch_deg == pytest.approx(-math.degrees(pitch), abs=1e-6)
    assert sim.velocity_mps[0] - vx0 == pytest.approx(GRAVITY * math.sin(pitch) * sim.time_s, rel=0.01, abs=1e-12)


def test_approach_pitch_builds_the_authors_vx_excess():
    """The inferred pitch option (in no preset, docs/reference.md §10.4) is the one whose thrust builds
    the authors' vx excess at phi = 30 (+0.06 m/s, §10.1) over the sweeps' launch-to-flip time there,
    within the reference's "about 1-2 deg" (§10.3); the time it assumes is the one the sweep launch
    takes. It is 1.02 deg at phi = 30 and cos(90)/cos(30) of that, 0, at phi = 90."""
    from invland_lib.facts import AUTHORS_APPROACH_OFFSETS_MPS as ref
    from invland_lib.sim.params import APPROACH_PITCH_AT_30_DEG, APPROACH_TIME_AT_30_S

    option = inferred_option("approach pitch")
    assert option == {"approach": "velocity_hold", "approach_pitch_deg": APPROACH_PITCH_AT_30_DEG}
    assert APPROACH_PITCH_AT_30_DEG == 1.02
    world = WorldParams(**option)
    assert math.degrees(world.approach_pitch_rad(30.0)) == pytest.approx(1.02, abs=1e-12)
    assert math.degrees(world.approach_pitch_rad(60.0)) == pytest.approx(1.02 / math.sqrt(3.0), abs=1e-12)
    assert abs(world.approach_pitch_rad(90.0)) < 1e-17
    table = approach_offsets(v_values=(1.5, 2.5, 3.5), phi_values=(30.0,), seeds=3, options=option)
    assert table.t_trigger_s.mean() == pytest.approx(APPROACH_TIME_AT_30_S, abs=0.01)
    assert table.vx_offset_mps.mean() == pytest.approx(ref["vx_by_phi"][30.0], abs=0.008)
    level = approach_offsets(v_values=(2.5,), phi_values=(30.0,), seeds=1, preset="paper")
    assert level.vx_offset_mps.abs().max() < 1e-12
    doc = (Path(__file__).resolve().parents[2] / "docs" / "reference.md").read_text()
    section = doc[doc.index("### §10.4") : doc.index("## §11")]
    vx, t = ref["vx_by_phi"][30.0], APPROACH_TIME_AT_30_S
    assert f"atan({vx:.2f} / (g x {t:.3f} s)), about {APPROACH_PITCH_AT_30_DEG:.1f} deg" in section
    assert f"+{vx:.2f} m/s of vx (§10.1) over the {t:.3f} s" in section


def test_the_approach_pitch_shortens_the_body_frame_tau_at_shallow_phi():
    """Body axes tilted nose-down by the pitch see Vz_body = Vz cos(p) + Vx sin(p): tau is shorter
    than the world-frame tau by that factor, most at shallow phi (docs/reference.md §10.3)."""
    pitch_30 = inferred_option("approach pitch")["approach_pitch_deg"]
    shortening = {}
    for phi in (30.0, 90.0):
        obs = {}
        for frame in ("world", "body"):
            env = InvertedLandingEnv(
                preset="authors_gazebo",
                condition=(2.0, phi),
                decision_phase=0.0,
                observation_age=0.0,
                domain_randomization=False,
                sensing_frame=frame,
                tau0_s=0.5,
                approach_pitch_deg=pitch_30,
            )
            obs[frame], _ = env.reset(seed=0)
        p = math.radians(pitch_30) * math.cos(math.radians(phi)) / math.cos(math.radians(30.0))
        vx, vz = env.sim.velocity_mps[0], env.sim.velocity_mps[2]
        predicted = (vz + TAU_DENOM_EPS) / (vz * math.cos(p) + vx * math.sin(p) + TAU_DENOM_EPS)
        assert obs["body"][0] / obs["world"][0] == pytest.approx(predicted, rel=1e-6)
        shortening[phi] = 1.0 - predicted
    assert shortening[30.0] > 0.025 and abs(shortening[90.0]) < 1e-12


def test_tau0_sets_the_launch_distance():
    for tau0 in (0.4, 0.5):
        env = InvertedLandingEnv(condition=(2.0, 45.0), decision_phase=0.0, tau0_s=tau0)
        obs, _ = env.reset(seed=0)
        assert obs[2] == pytest.approx(tau0 * 2.0 * math.sin(math.radians(45.0)), rel=1e-6)
        assert env.sim.outcome.tau0_s == pytest.approx(tau0)


# ------------------------------------------------------------------------------ mass properties
def test_authors_mass_properties_read_back_from_mujoco():
    sim = InvertedLandingEnv(mass_properties="authors_gazebo", domain_randomization=False).sim
    sim.launch(2.0, 60.0, seed=0)
    mass, com, inertia = total_mass_properties(sim.model, sim.data)
    assert mass == pytest.approx(0.0418, rel=1e-9)
    assert np.diag(inertia) == pytest.approx([39.9e-6, 42.4e-6, 55.4e-6], rel=1e-6)
    assert np.abs(inertia - np.diag(np.diag(inertia))).max() < 1e-12
    assert com - sim.data.xpos[sim.model.body("base").id] == pytest.approx([0.0, 0.0, -0.0037], abs=1e-9)


def test_authors_totals_are_what_the_base_link_bug_predicts():
    """The whole-robot values written onto the base link alone, the legs added (§10.2)."""
    gear = gear_mass_properties(RobotParams())
    mass = 0.0381 + gear.gear_mass_kg
    com = gear.gear_first_moment / mass
    about_com = np.diag([27.93e-6, 30.46e-6, 47.12e-6]) + gear.gear_inertia
    about_com -= mass * (com @ com * np.eye(3) - np.outer(com, com))
    want = MASS_PROPERTIES["authors_gazebo"]
    assert mass == pytest.approx(want["total_mass_kg"], rel=0.005)
    assert np.diag(about_com) == pytest.approx(want["total_inertia"], rel=0.005)
    assert -com[2] == pytest.approx(want["com_below_origin_m"], abs=1e-4)


def test_randomization_centres_on_the_authors_values():
    env = InvertedLandingEnv(condition=(2.0, 60.0), mass_properties="authors_gazebo")
    draws = []
    for seed in range(400):
        env.reset(seed=seed)
        draws.append((env.sim.mass_kg, env.sim.iyy))
    draws = np.array(draws)
    assert draws[:, 0].mean() == pytest.approx(0.0418, abs=1e-4)
    assert draws[:, 0].std() == pytest.approx(0.0005, rel=0.12)
    assert draws[:, 1].mean() == pytest.approx(42.4e-6, abs=3e-7)
    assert draws[:, 1].std() == pytest.approx(1.5e-6, rel=0.12)


# ------------------------------------------------------------------------------ sensing frame
@pytest.mark.parametrize("pitch_deg", [-2.0, 10.0])
def test_body_frame_tau_differs_by_the_factor_the_pitch_predicts(pitch_deg):
    world_env = InvertedLandingEnv(decision_phase=0.0, domain_randomization=False)
    body_env = InvertedLandingEnv(decision_phase=0.0, domain_randomization=False, sensing_frame="body")
    vx, vz, th = 1.2, 2.0, math.radians(pitch_deg)
    results = []
    for env in (world_env, body_env):
        sim = env.sim
        sim.launch(2.0, 60.0, seed=0)
        # Nose-up pitch is a rotation about -y: quaternion (cos th/2, 0, -sin th/2, 0).
        sim.data.qpos[3:7] = (math.cos(th / 2), 0.0, -math.sin(th / 2), 0.0)
        sim.data.qvel[0:3] = (vx, 0.0, vz)
        mujoco.mj_forward(sim.model, sim.data)
        assert sim.pitch_deg == pytest.approx(pitch_deg)
        results.append((sim.ceiling_distance_m, sensed_cues(sim)))
    (d, world), (_, body) = results
    assert world[0] == pytest.approx(d / (vz + TAU_DENOM_EPS))
    vz_body = vz * math.cos(th) - vx * math.sin(th)  # the velocity along the tilted body z axis
    vx_body = vx * math.cos(th) + vz * math.sin(th)
    assert body[0] / world[0] == pytest.approx((vz + TAU_DENOM_EPS) / (vz_body + TAU_DENOM_EPS), rel=1e-9)
    assert body[1] == pytest.approx(vx_body / d, rel=1e-9)
    assert body[2] == world[2] == pytest.approx(d)


# ------------------------------------------------------------------------------ landing classes
def _outcome(pads: int, body_box: bool = False, base_box: bool = False) -> Outcome:
    o = Outcome(v_mps=2.0, phi_deg=60.0, total_mass_kg=0.0381, total_iyy=30.46e-6, pads_attached=pads)
    o.body_contact = body_box or base_box
    o.prop_contact = body_box
    return o


@pytest.mark.parametrize(
    "pads, body_box, base_box, paper, authors",
    [
        (4, False, False, ("four", False), ("four", False)),
        (4, True, False, (None, True), ("four", True)),  # prop strike: the authors still count four legs
        (3, False, True, (None, True), ("four", False)),  # base box only: not body contact to them
        (2, False, False, ("two", False), ("two", False)),
        (1, True, False, (None, True), ("two", True)),
        (0, True, True, (None, True), (None, True)),
    ],
)
def test_landing_classes_on_constructed_outcomes(pads, body_box, base_box, paper, authors):
    o = _outcome(pads, body_box, base_box)
    assert (o.four_leg, o.two_leg) == (paper[0] == "four", paper[0] == "two")
    assert (o.four_leg_authors, o.two_leg_authors) == (authors[0] == "four", authors[0] == "two")
    assert o.body_contact == paper[1] and o.prop_contact == authors[1]


def test_rates_carry_both_classes():
    rows = [
        _outcome(p, b, c).as_dict()
        for p, b, c in [(4, True, False), (4, False, False), (3, False, True), (2, False, False)]
    ]
    trials = pd.DataFrame(rows).assign(trial=range(4), triggered=True, reward=0.5, tau_trg_s=0.23)
    trials["policy_mode"] = "mean"
    rates = landing_rates(trials)
    assert rates.loc[0, "four_leg_rate"] == 0.25  # the as_dict four_leg is the paper's
    assert rates.loc[0, "four_leg_rate_authors"] == 0.75
    assert rates.loc[0, "two_leg_rate_authors"] == 0.25 and rates.loc[0, "prop_contact_rate"] == 0.25
    assert rates.loc[0, "policy_mode"] == "mean"


def test_landing_class_option_sets_the_reported_class():
    kw = {"condition": (2.5, 90.0), "domain_randomization": False, "decision_phase": 0.0}
    paper, _ = run_episode(InvertedLandingEnv(**kw), ScriptedPolicy(0.20, 8.0), seed=0)
    authors, _ = run_episode(InvertedLandingEnv(landing_class="authors", **kw), ScriptedPolicy(0.20, 8.0), seed=0)
    assert paper["pads_attached"] == authors["pads_attached"] >= 3 and paper["body_contact"]
    assert not paper["four_leg"] and authors["four_leg"]  # the same landing, two verdicts
    assert paper["four_leg_authors"] and not authors["four_leg_paper"]


# ------------------------------------------------------------------------------ contact details
def test_contact_options_reach_the_model():
    env = InvertedLandingEnv(pad_friction=1.0, ceiling_friction=1.0, large_pad="fl", hip_axis_rotation_rad=0.786)
    m = env.sim.model
    assert m.geom("pad_fl").size[0] == pytest.approx(0.004) and m.geom("pad_rr").size[0] == pytest.approx(0.002)
    assert m.geom("pad_fr").condim[0] == 3 and m.geom("pad_fr").friction[0] == pytest.approx(1.0)
    assert m.geom("ceiling").friction[0] == pytest.approx(1.0)
    assert InvertedLandingEnv().sim.model.geom("pad_fr").condim[0] == 1  # default: frictionless pads
    # The turned hip frame puts the second hinge 15 deg from body-vertical (docs/reference.md §11).
    robot = env.sim.robot
    axis = leg_geometry(robot)[0].frame @ swing_hinge_axis(robot)
    assert math.degrees(math.acos(abs(axis[2]))) == pytest.approx(15.0, abs=0.1)
    straight = RobotParams()
    axis0 = leg_geometry(straight)[0].frame @ swing_hinge_axis(straight)
    assert math.degrees(math.acos(abs(axis0[2]))) == pytest.approx(60.0, abs=1e-6)
    jid = m.joint("hip_fl_swing").id
    assert m.jnt_axis[jid] == pytest.approx(swing_hinge_axis(robot))


def test_the_large_pad_is_caught_by_event_free_stepping(monkeypatch):
    """Chunked stepping must see the 4 mm pad's first touch at the same step as single steps."""
    robot = RobotParams(large_pad="fl", pad_friction=1.0, hip_axis_rotation_rad=0.786)
    chunked = fly_scripted(LandingSim(robot=robot), 2.2, 50.0, tau_trigger_s=0.24, my_nmm=7.8).as_dict()
    monkeypatch.setattr(simulator_module, "MAX_CHUNK_STEPS", 1)
    single = fly_scripted(LandingSim(robot=robot), 2.2, 50.0, tau_trigger_s=0.24, my_nmm=7.8).as_dict()
    for key in ("pads_attached", "pad_attach_times_s", "t_first_impact_s", "first_impact_part", "body_contact"):
        assert chunked[key] == single[key], key


def test_motor_cut_on_the_decision_clock_waits_for_a_tick():
    step_sim, tick_sim = LandingSim(), LandingSim(world=WorldParams(motor_cut_clock="decision"))
    delays = []
    for my in (7.8, 7.0, 6.0):
        step = fly_scripted(step_sim, 2.5, 60.0, tau_trigger_s=0.236, my_nmm=my)
        tick = fly_scripted(tick_sim, 2.5, 60.0, tau_trigger_s=0.236, my_nmm=my)
        delay = tick.t_motor_cut_s - step.t_motor_cut_s
        assert 0.0 <= delay < 0.010
        assert round(tick.t_motor_cut_s * 1000) % 10 == 0  # on a 100 Hz tick (phase 0)
        delays.append(delay)
    assert delays == pytest.approx([0.008, 0.005, 0.005], abs=1e-9)  # the 1 ms cut waits for the tick


# ------------------------------------------------------------------------------ presets
def test_gym_make_with_a_preset_and_overrides():
    env = gym.make("invland/InvertedLanding-v0", preset="authors_gazebo")
    rec = env.unwrapped.options_record()
    for key, value in PRESETS["authors_gazebo"].items():
        assert rec[key] == value, key
    assert rec["total_mass_kg"] == 0.0418 and rec["decision_phase"] == "random"
    json.dumps(rec)  # provenance-ready
    over = gym.make("invland/InvertedLanding-v0", preset="authors_gazebo", sensing_frame="world", tau_gate_s=None)
    assert over.unwrapped.sim.robot.sensing_frame == "world" and over.unwrapped.tau_gate_s is None
    assert over.unwrapped.sim.world.approach == "gtc"
    paper = InvertedLandingEnv().options_record()
    assert {k: paper[k] for k in DEFAULTS} == DEFAULTS  # paper = the defaults, random phase included
    with pytest.raises(ValueError, match=r"unknown preset 'gazebo'; known presets: \['authors_gazebo', 'paper'\]"):
        gym.make("invland/InvertedLanding-v0", preset="gazebo")
    with pytest.raises(ValueError, match="known presets"):
        preset_kwargs("gazebo")


def test_presets_only_use_preset_able_keywords():
    for name, kwargs in PRESETS.items():
        assert set(kwargs) <= set(DEFAULTS), name
        assert set(resolved_options(name)) == set(DEFAULTS)
        assert set(SWEEP_PRESETS[name]["env"]) <= set(DEFAULTS)
    with pytest.raises(ValueError, match=r"option\(s\) \['gear'\] not preset-able"):
        resolved_options("paper", gear="WL")
    with pytest.raises(ValueError, match=r"unknown preset-able option 'tau_gate'; did you mean 'tau_gate_s'\?"):
        resolved_options("paper", tau_gate=0.4)
    # The tables are plain data that the model checks: a bad value names its table, preset and key.
    for name, kwargs in PRESETS.items():
        assert check_preset(kwargs) == kwargs, name
    with pytest.raises(ValueError, match=r"^PRESETS\['mine'\]: tau_gate_s must be a finite number > 0, got 0$"):
        check_preset({"tau_gate_s": 0}, "PRESETS['mine']")


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"decision_phase": "sometimes"}, "decision_phase"),
        ({"decision_phase": 0.0105}, "decision_phase"),
        ({"decision_phase": 0.0025}, "decision_phase"),  # not a whole 1 ms step
        ({"observation_age": -0.001}, "observation_age"),
        ({"approach": "pid"}, "approach"),
        ({"approach_ctrl_mass_kg": 0.0}, "approach_ctrl_mass_kg"),
        ({"approach_vz_gain_n_per_mps": -0.35}, "approach_vz_gain_n_per_mps"),
        ({"approach_pitch_deg": 12.0}, "approach_pitch_deg"),
        ({"approach_pitch_deg": math.nan}, "approach_pitch_deg"),
        ({"motor_cut_clock": "50Hz"}, "motor_cut_clock"),
        ({"mass_properties": "heavy"}, "mass_properties"),
        ({"sensing_frame": "camera"}, "sensing_frame"),
        ({"landing_class": "three_leg"}, "landing_class"),
        ({"ceiling_friction": 0.0}, "ceiling_friction"),
        ({"pad_friction": -1.0}, "pad_friction"),
        ({"large_pad": "front"}, "large_pad"),
        ({"hip_axis_rotation_rad": 4.0}, "hip_axis_rotation_rad"),
        ({"tau0_s": 0.0}, "tau0_s"),
        ({"tau_gate_s": -0.4}, "tau_gate_s"),
    ],
)
def test_bad_option_values_name_the_option(kwargs, name):
    with pytest.raises(ValueError, match=name):
        InvertedLandingEnv(**kwargs)


# ------------------------------------------------------------------------------ sweeps and training
def test_sweep_tables_record_preset_policy_mode_and_both_classes(tmp_path):
    kw = dict(v_values=[2.5], phi_values=[90.0], trials=3, seed=0, workers=1)
    trials, rates, _ = sweep_tables(
        "scripted", rates_path=tmp_path / "r.parquet", trials_path=tmp_path / "t.parquet", preset="authors_gazebo", **kw
    )
    config = read_parquet_provenance(tmp_path / "r.parquet")["config"]
    assert config["preset"] == "authors_gazebo" and config["policy_mode"] == "fixed"  # scripted: no Gaussian
    assert config["env_options"]["tau0_s"] == 0.5 and config["env_options"]["approach"] == "gtc"
    assert set(trials.policy_mode) == {"fixed"} and rates.loc[0, "policy_mode"] == "fixed"
    for col in ("four_leg_rate", "four_leg_rate_paper", "four_leg_rate_authors", "two_leg_rate_authors"):
        assert col in rates.columns
    # landing_class "authors": the headline class is theirs.
    assert rates.loc[0, "four_leg_rate"] == rates.loc[0, "four_leg_rate_authors"]
    with pytest.raises(ValueError, match="policy_mode='sampled' needs a policy with Gaussian heads"):
        sweep(ScriptedPolicy(), policy_mode="sampled", progress=False, **kw)
    with pytest.raises(ValueError, match="policy_mode must be one of"):
        sweep(ScriptedPolicy(), policy_mode="greedy", progress=False, **kw)


def test_sampled_policy_mode_samples_the_sac_heads():
    from invland_lib.learn.policies import SACPolicy

    rng = np.random.default_rng(0)
    shapes = {"1": (12, 3), "2": (12, 12), "_mu": (2, 12), "_logstd": (2, 12)}
    weights = {}
    for tag, (n_out, n_in) in shapes.items():
        weights[f"W{tag}"] = rng.normal(0.0, 1.0, (n_out, n_in))
        weights[f"b{tag}"] = rng.normal(0.0, 0.5, n_out)
    policy = SACPolicy(weights=weights)
    mean, mode = apply_policy_mode(policy, "mean")
    sampled, mode_s = apply_policy_mode(policy, "sampled")
    assert (mode, mode_s) == ("mean", "sampled") and not mean.stochastic and sampled.stochastic
    obs = np.array([0.3, 2.0, 0.5], dtype=np.float32)
    assert np.array_equal(mean.act(obs, np.random.default_rng(1)), mean.act(obs))
    assert not np.array_equal(sampled.act(obs, np.random.default_rng(1)), mean.act(obs))
    # Sampled as the firmware sampled (§9.1): its normal is 12 uniforms minus 6.
    assert (mean.noise, sampled.noise) == ("normal", "sum_of_12_uniforms")
    mu, log_std = policy.heads(obs)
    want = np.tanh(mu + np.exp(log_std) * (np.random.default_rng(1).random((12, 2)).sum(axis=0) - 6.0))
    np.testing.assert_allclose(sampled.act(obs, np.random.default_rng(1)), want, rtol=1e-6)
    # In a sweep the mode reaches every trial row.
    kw = dict(v_values=[2.5], phi_values=[60.0], trials=2, seed=0, workers=1, progress=False)
    assert set(sweep(policy, preset="authors_gazebo", **kw).policy_mode) == {"sampled"}
    assert set(sweep(policy, **kw).policy_mode) == {"mean"}


def test_the_firmwares_normal_has_unit_variance_bounded_tails_and_a_lighter_kurtosis():
    """The sum of 12 uniforms minus 6 (docs/reference.md §9.1): mean 0, variance 12 x 1/12 = 1,
    never beyond +-6, and excess kurtosis -6 / (5 x 12) = -0.1 where a Gaussian has 0; beyond
    3 sigma it holds the Irwin-Hall share, about 0.10 % per side (a Gaussian's 0.135 %)."""
    from invland_lib.learn.policies import standard_normal

    n = 400_000
    z = standard_normal(np.random.default_rng(0), (n,), "sum_of_12_uniforms")
    g = standard_normal(np.random.default_rng(0), (n,), "normal")
    assert abs(z.mean()) < 5 / math.sqrt(n) and abs(z.var() - 1.0) < 0.01
    assert np.abs(z).max() < 6.0
    excess = lambda x: float(np.mean((x - x.mean()) ** 4) / x.var() ** 2 - 3.0)  # noqa: E731
    assert excess(z) == pytest.approx(-0.1, abs=0.03) and excess(g) == pytest.approx(0.0, abs=0.03)
    # P(sum of 12 uniforms < 3), the Irwin-Hall CDF: sum_k (-1)^k C(12, k) (3 - k)^12 / 12!
    tail = sum((-1) ** k * math.comb(12, k) * (3 - k) ** 12 for k in range(4)) / math.factorial(12)
    assert tail == pytest.approx(0.00101, abs=1e-5)
    assert np.mean(z > 3.0) == pytest.approx(tail, rel=0.15) and np.mean(g > 3.0) == pytest.approx(0.00135, rel=0.15)
    with pytest.raises(ValueError, match="noise must be one of"):
        standard_normal(np.random.default_rng(0), (2,), "uniform")


def test_training_config_preset_key(tmp_path):
    path = tmp_path / "cfg.yaml"
    path.write_text("name: t\nepisodes: 1\nseeds: [0]\npreset: authors_gazebo\nenv:\n  domain_randomization: false\n")
    cfg = load_config(path)
    assert cfg.preset == "authors_gazebo"
    env = make_env(cfg)
    assert env.preset == "authors_gazebo" and env.sim.world.approach == "gtc"
    assert not env.sim.randomization.enabled
    path.write_text("name: t\npreset: gazebo\n")
    with pytest.raises(ConfigError, match="preset must be one of"):
        load_config(path)
    assert load_config("quick").preset == "paper"


def test_cli_sweep_with_a_preset(tmp_path, capsys):
    from invland_lib.cli import build_parser, main

    out = tmp_path / "rates.parquet"
    argv = ["sweep", "--policy", "scripted", "--out", str(out), "--n-v", "1", "--v-min", "2.5", "--v-max", "2.5"]
    argv += ["--n-phi", "1", "--phi-min", "60", "--phi-max", "60", "--workers", "1", "--no-progress"]
    assert main([*argv, "--preset", "authors_gazebo"]) == 0
    config = read_parquet_provenance(out)["config"]
    assert config["preset"] == "authors_gazebo" and config["trials"] == 20  # the preset's trials per cell
    assert "mean_four_leg_rate_authors" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_:  # argparse refuses an unknown preset, naming --preset
        main([*argv, "--preset", "gazebo"])
    assert exit_.value.code == 2 and "argument --preset: invalid choice: 'gazebo'" in capsys.readouterr().err
    args = build_parser().parse_args(["train", "--out", str(tmp_path), "--preset", "authors_gazebo"])
    assert args.preset == "authors_gazebo"


def test_cli_train_with_a_preset_records_the_options(tmp_path):
    from invland_lib.cli import main

    out = tmp_path / "run"
    argv = ["train", "--config", "quick", "--seed", "0", "--episodes", "8", "--out", str(out), "--no-progress"]
    assert main([*argv, "--preset", "authors_gazebo"]) == 0
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["config"]["preset"] == "authors_gazebo"
    opts = prov["env_options"]
    assert opts["preset"] == "authors_gazebo" and opts["mass_properties"] == "authors_gazebo"
    assert opts["approach"] == "gtc" and opts["tau0_s"] == 0.4  # training launches at 0.4 s
    assert read_parquet_provenance(out / "episodes.parquet")["env_options"]["sensing_frame"] == "body"
    # The run directory now belongs to that preset: another one is refused, naming the key.
    assert main([*argv, "--preset", "paper"]) == 2


# ------------------------------------------------------------------------------ the fidelity table
# invland_lib.report.fidelity: the paper's Fig. 4a trends under authors_gazebo, met or not, and
# the factors of the ablation that push a missed trend away from its target.
REPO = Path(__file__).resolve().parents[2]
MET = {"mean_four_leg_rate": 0.65, "median_four_leg_rate": 0.75, "slow_steep_mean": 0.2, "all_or_nothing_share": 0.13}


def _summary(**measured: float) -> dict:
    return {**MET, **measured, "n_cells": 357, "trials_per_cell": 30}


def _effects(rows, policy: str = "authors-trained") -> pd.DataFrame:
    """An effects table of (factor, trend, left_out_delta, left_out_se) rows."""
    table = pd.DataFrame(rows, columns=["factor", "trend", "left_out_delta", "left_out_se"])
    return table.assign(alone_delta=0.0, alone_se=0.01, policy=policy)


def _why(summary: dict, effects: pd.DataFrame, trend: str) -> str:
    return fidelity_table(summary, effects).set_index("trend").loc[trend, "why"]


@pytest.mark.parametrize(
    "trend, value, met",
    [
        ("mean_four_leg_rate", 0.58, True),
        ("mean_four_leg_rate", 0.579, False),
        ("mean_four_leg_rate", 0.72, True),
        ("mean_four_leg_rate", 0.721, False),
        # the median: the claims' one tolerance, +- 0.07 around 0.75
        ("median_four_leg_rate", 0.68, True),
        ("median_four_leg_rate", 0.679, False),
        ("median_four_leg_rate", 0.82, True),
        ("median_four_leg_rate", 0.821, False),
        ("slow_steep_mean", 0.35, True),
        ("slow_steep_mean", 0.351, False),
        ("slow_steep_mean", 0.0, True),
        # the all-or-nothing share: within a factor 2 of the authors' 0.13, either side
        ("all_or_nothing_share", 0.26, True),
        ("all_or_nothing_share", 0.261, False),
        ("all_or_nothing_share", 0.065, True),
        ("all_or_nothing_share", 0.064, False),
        ("all_or_nothing_share", 0.03, False),
        ("slow_steep_mean", math.nan, False),  # a grid without slow-steep cells
    ],
)
def test_fidelity_targets_at_their_band_edges(trend, value, met):
    table = fidelity_table(_summary(**{trend: value}), _effects([])).set_index("trend")
    assert table["met"].dtype == bool and bool(table.loc[trend, "met"]) == met
    others = table.drop(index=trend)
    assert others["met"].all()  # every other trend sits at its published value
    assert list(table.index) == [t.trend for t in TARGETS] and (table["trials_per_cell"] == 30).all()


def test_fidelity_targets_are_the_published_values_with_their_tolerances():
    text = {t.trend: t.text for t in TARGETS}
    assert text == {
        "mean_four_leg_rate": "in [0.58, 0.72] (published about 0.65)",
        "median_four_leg_rate": "in [0.68, 0.82] (published about 0.75)",
        "slow_steep_mean": "in [0, 0.35] (published 0-0.35)",
        "all_or_nothing_share": "in [0.065, 0.26] (authors' data about 0.13)",
    }
    table = fidelity_table(_summary(), _effects([])).set_index("trend")
    assert table.loc["mean_four_leg_rate", "why"] == "Met: 0.65 is in [0.58, 0.72]."
    assert table.loc["all_or_nothing_share", "why"] == "Met: 0.13 is in [0.065, 0.26]."
    # one tolerance for the median: the claims' band
    from invland_lib.report.claims import CLAIMS

    rule = {c.id: c.rule for c in CLAIMS}["rate_median"]
    assert "in [0.68, 0.82]" in rule
    assert set(FIDELITY_COLUMNS) <= {"trend", *table.columns}  # what the report shows


def test_fidelity_why_names_the_factors_that_push_the_trend_away_largest_first():
    rows = [
        ("mass", "slow_steep_mean", -0.39, 0.03),
        ("landing classes", "slow_steep_mean", -0.42, 0.03),
        ("contact", "slow_steep_mean", 0.50, 0.03),  # leaving it out raises it further: not a cause
        ("timing", "slow_steep_mean", -0.05, 0.03),  # within 2 SE
        ("approach", "mean_four_leg_rate", 0.20, 0.01),
        ("mass", "mean_four_leg_rate", -0.30, 0.01),
    ]
    summary = _summary(slow_steep_mean=0.73, mean_four_leg_rate=0.40)
    why = _why(summary, _effects(rows), "slow_steep_mean")
    assert why == (
        "Not met (above the target). Leaving out “landing classes” lowers it by 0.42 ± 0.03 and “mass” by "
        "0.39 ± 0.03 (± one standard error): as the authors' simulator has them, these factors raise it."
    )
    # Below its target: a factor whose removal raises the trend is the one named.
    why = _why(summary, _effects(rows), "mean_four_leg_rate")
    assert why == (
        "Not met (below the target). Leaving out “approach” raises it by 0.20 ± 0.01 (± one standard error): "
        "as the authors' simulator has it, this factor lowers it."
    )
    # The policy trained under the preset is read first; the paper-trained one only without it.
    other = _effects([("contact", "slow_steep_mean", -0.9, 0.01)], policy="paper-trained")
    both = fidelity_table(summary, pd.concat([_effects(rows), other]))
    assert "“landing classes”" in both.iloc[2]["why"] and set(both["ablation_policy"]) == {"authors-trained"}
    alone = fidelity_table(summary, other)
    assert alone.iloc[2]["why"].startswith("Not met (above the target). Leaving out “contact” lowers it by 0.90")
    assert set(alone["ablation_policy"]) == {"paper-trained"}


def test_fidelity_why_says_when_no_single_factor_explains_a_miss():
    rows = [("mass", "slow_steep_mean", -0.05, 0.03), ("timing", "slow_steep_mean", 0.06, 0.03)]
    assert _why(_summary(slow_steep_mean=0.73), _effects(rows), "slow_steep_mean") == (
        "Not met (above the target), and no single factor explains it: leaving out any one lowers it by at most "
        "0.05 ± 0.03 (“mass”), within 2 standard errors."
    )
    assert _why(_summary(slow_steep_mean=0.73), _effects(rows[1:]), "slow_steep_mean") == (
        "Not met (above the target), and no single factor explains it: leaving out none of them lowers it."
    )
    assert _why(_summary(slow_steep_mean=0.73), _effects([]), "slow_steep_mean") == (
        "Not met (above the target); the ablation did not measure this trend."
    )


def test_fidelity_why_gives_the_median_and_share_changes_without_a_standard_error():
    rows = [
        ("landing classes", "median_four_leg_rate", -0.45, math.nan),
        ("mass", "median_four_leg_rate", -0.10, math.nan),
        ("approach", "median_four_leg_rate", 0.0, math.nan),
        ("landing classes", "all_or_nothing_share", -0.27, math.nan),
    ]
    table = fidelity_table(_summary(median_four_leg_rate=0.9, all_or_nothing_share=0.4), _effects(rows))
    why = table.set_index("trend")["why"]
    assert why["median_four_leg_rate"] == (
        "Not met (above the target). Leaving out “landing classes” lowers it by 0.45 and “mass” by 0.10 "
        "(no standard error: not a mean of cells): as the authors' simulator has them, these factors raise it."
    )
    assert why["all_or_nothing_share"].startswith("Not met (above the target). Leaving out “landing classes” lowers")
    assert "±" not in why["median_four_leg_rate"] + why["all_or_nothing_share"]


def test_fidelity_table_names_a_missing_input():
    effects = _effects([])
    with pytest.raises(ValueError, match=r"effects table lacks column\(s\) \['left_out_se'\]"):
        fidelity_table(_summary(), effects.drop(columns="left_out_se"))
    summary = _summary()
    del summary["all_or_nothing_share"]
    with pytest.raises(ValueError, match=r"summary lacks key\(s\) \['all_or_nothing_share'\]"):
        fidelity_table(summary, effects)
    with pytest.raises(ValueError, match=r"landing-rate table lacks column\(s\) \['four_leg_rate'\]"):
        run_summary(pd.DataFrame({"v_mps": [2.0], "phi_deg": [60.0], "n": [20], "two_leg_rate": [0.0]}))
    with pytest.raises(ValueError, match="none of the policies"):
        fidelity_table(_summary(), _effects([("mass", "slow_steep_mean", -0.1, 0.01)], policy="scripted"))


def test_run_summary_of_a_landing_rate_table():
    rates = pd.DataFrame(
        {
            "v_mps": [1.5, 1.5, 3.0, 3.0],
            "phi_deg": [30.0, 60.0, 30.0, 60.0],
            "n": [20, 20, 30, 30],
            "four_leg_rate": [0.0, 0.4, 1.0, 0.6],
            "two_leg_rate": [0.5, 0.5, 0.0, 0.4],
        }
    )
    s = run_summary(rates)
    assert s["mean_four_leg_rate"] == pytest.approx(0.5) and s["median_four_leg_rate"] == pytest.approx(0.5)
    assert s["slow_steep_mean"] == pytest.approx(0.4) and s["all_or_nothing_share"] == 0.5
    assert s["n_cells"] == 4 and s["trials_per_cell"] == 20


@pytest.mark.parametrize("profile", ["paper", "quick"])
def test_committed_fidelity_table_agrees_with_its_committed_inputs(profile):
    data = REPO / "data"
    effects_path = data / f"ablation_effects_{profile}.parquet"
    rates_path = data / f"landing_rates_authors_gazebo_{profile}.parquet"
    seeds_path = data / f"seed_trends_{profile}.parquet"
    committed = pd.read_parquet(data / f"fidelity_{profile}.parquet")
    seeds = pd.read_parquet(seeds_path)
    again = fidelity_table(run_summary(pd.read_parquet(rates_path)), pd.read_parquet(effects_path), seeds)
    assert list(committed["trend"]) == list(again["trend"]) == [t.trend for t in TARGETS]
    for col in ("measured", "seeds_min", "seeds_max"):
        assert committed[col].tolist() == pytest.approx(again[col].tolist(), abs=1e-12), col
    assert (
        committed[["met", "n_seeds", "seeds_met"]].values.tolist()
        == again[["met", "n_seeds", "seeds_met"]].values.tolist()
    )
    # Made from exactly these files, and the evaluated seed's row is the authors_gazebo sweep's.
    inputs = read_parquet_provenance(data / f"fidelity_{profile}.parquet")["config"]["inputs"]
    assert inputs == {f"data/{p.name}": sha256_file(p) for p in (effects_path, rates_path, seeds_path)}
    chosen = seeds[(seeds["preset"] == PRESET_NAME) & seeds["chosen"]].iloc[0]
    assert chosen[[t.trend for t in TARGETS]].tolist() == pytest.approx(committed["measured"].tolist(), abs=1e-12)
    assert len(seeds[seeds["preset"] == PRESET_NAME]) == len(load_config(load_profile(profile)["train_config"]).seeds)


# ------------------------------------------------------------------------------ training seeds
def _seed_rates(rates: list[float], tau: float = 0.23) -> pd.DataFrame:
    """Four cells: slow shallow, slow steep (the only slow-and-steep cell), fast shallow, fast steep."""
    cells = [(1.5, 30.0), (1.5, 60.0), (3.0, 30.0), (3.0, 60.0)]
    return pd.DataFrame(
        {
            "v_mps": [c[0] for c in cells],
            "phi_deg": [c[1] for c in cells],
            "n": 20,
            "four_leg_rate": rates,
            "two_leg_rate": 0.0,
            "mean_tau_trg_s": tau,
            "std_tau_trg_landed_s": [0.002, 0.003, 0.004, np.nan] if tau == 0.25 else 0.003,
        }
    )


def _seed_table():
    from invland_lib.report.fidelity import seed_trends

    return seed_trends(
        [
            # every target met but the all-or-nothing share (no cell at 0 or 1: below the two-sided band)
            ("authors_gazebo", 0, False, _seed_rates([0.6, 0.3, 0.8, 0.9])),
            ("authors_gazebo", 1, True, _seed_rates([1.0, 1.0, 1.0, 0.0], tau=0.25)),  # none met
            ("authors_gazebo", 2, False, _seed_rates([0.7, 0.9, 1.0, 0.5])),  # the median and the share
            ("paper", 3, True, _seed_rates([1.0, 0.2, 1.0, 1.0])),
        ]
    )


def test_seed_trends_are_each_runs_summary():
    from invland_lib.report.fidelity import SEED_COLUMNS

    table = _seed_table()
    assert list(table.columns) == SEED_COLUMNS and len(table) == 4
    by = table.set_index(["preset", "seed"])
    assert by.loc[("authors_gazebo", 0), "mean_four_leg_rate"] == pytest.approx(0.65)
    assert by.loc[("authors_gazebo", 0), "median_four_leg_rate"] == pytest.approx(0.7)
    assert by.loc[("authors_gazebo", 2), "slow_steep_mean"] == pytest.approx(0.9)
    assert by.loc[("authors_gazebo", 1), "all_or_nothing_share"] == 1.0
    assert by.loc[("authors_gazebo", 2), "all_or_nothing_share"] == 0.25
    assert by.loc[("paper", 3), "weakest_phi_deg"] == 60.0
    assert by.loc[("authors_gazebo", 1), "mean_tau_trg_s"] == pytest.approx(0.25)
    assert by.loc[("authors_gazebo", 1), "tau_spread_ms"] == pytest.approx(3.0)  # median of 2, 3, 4 (NaN left out)
    assert by.loc[("authors_gazebo", 0), "tau_spread_ms"] == pytest.approx(3.0)
    assert table["chosen"].tolist() == [False, True, False, True]


def test_seed_trends_reject_bad_runs():
    from invland_lib.report.fidelity import seed_trends

    rates = _seed_rates([0.5] * 4)
    with pytest.raises(ValueError, match="at least one run"):
        seed_trends([])
    with pytest.raises(ValueError, match=r"runs given twice: \[\('paper', 0\)\]"):
        seed_trends([("paper", 0, True, rates), ("paper", 0, False, rates)])
    with pytest.raises(ValueError, match="preset 'paper' needs exactly one chosen run, has 0"):
        seed_trends([("paper", 0, False, rates), ("paper", 1, False, rates)])
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['mean_tau_trg_s'\]"):
        seed_trends([("paper", 0, True, rates.drop(columns="mean_tau_trg_s"))])
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['std_tau_trg_landed_s'\]"):
        seed_trends([("paper", 0, True, rates.drop(columns="std_tau_trg_landed_s"))])


def test_seed_spread_counts_the_seeds_on_target():
    from invland_lib.report.fidelity import seed_spread

    spread = seed_spread(_seed_table()).set_index("trend")
    assert spread["n_seeds"].tolist() == [3, 3, 3, 3]
    assert spread["seeds_met"].to_dict() == {
        "mean_four_leg_rate": 1,
        "median_four_leg_rate": 2,
        "slow_steep_mean": 1,
        "all_or_nothing_share": 1,  # 0.25 is not below 0.25
    }
    assert spread.loc["mean_four_leg_rate", ["seeds_min", "seeds_max"]].tolist() == pytest.approx([0.65, 0.775])
    assert spread.loc["slow_steep_mean", ["seeds_min", "seeds_max"]].tolist() == pytest.approx([0.3, 1.0])
    assert seed_spread(_seed_table(), "paper")["n_seeds"].tolist() == [1, 1, 1, 1]
    with pytest.raises(ValueError, match="no run of preset 'nope'"):
        seed_spread(_seed_table(), "nope")


def test_the_seeds_values_read_the_spread():
    from invland_lib.report.fidelity import seeds_values

    values = seeds_values(_seed_table())
    authors, paper = values["presets"]
    assert (authors["preset"], authors["n"], authors["chosen"]) == ("authors_gazebo", 3, 1)
    first = authors["trends"][0]
    assert first["label"] == "grid mean" and first["seeds_met"] == 1
    assert (first["seeds_min"], first["seeds_max"]) == pytest.approx((0.65, 0.775))
    assert (authors["met_by_one"], authors["meet_all"], values["n_targets"]) == (4, 0, 4)
    assert (paper["preset"], paper["n"], paper["chosen"], paper["meet_all"]) == ("paper", 1, 3, 0)
    seeds = _seed_table()
    seeds.loc[seeds.seed == 2, "tau_spread_ms"] = 2.04
    values = seeds_values(seeds)
    assert values["presets"][0]["tau_spread_min_ms"] == 2.04 and values["presets"][0]["tau_spread_max_ms"] == 3.0
    assert values["authors_tau_spread_ms"] == 3.5 and values["phase_only_spread_ms"] == pytest.approx(2.8868, abs=1e-4)
    text = sentence("seeds", **values)
    assert "grid mean 0.65-0.78 (1 of 3 on target)" in text and "spreads by 2.0-3.0 ms over these seeds" in text
    seeds["tau_spread_ms"] = np.nan  # no run with two landings in any cell: no spread
    assert math.isnan(seeds_values(seeds)["presets"][0]["tau_spread_min_ms"])
    assert "Within a cell" not in sentence("seeds", **seeds_values(seeds))
    # A seed table written before the spread was measured reads the same as one without spreads.
    assert seeds_values(_seed_table().drop(columns="tau_spread_ms")) == seeds_values(seeds)


def test_landing_rates_give_the_spread_of_the_trigger_over_the_trials_that_landed():
    """std_tau_trg_landed_s: the sample standard deviation of tau at the trigger over a cell's
    four-leg trials (docs/reference.md §9.2: the authors' flip statistics are of successes only),
    NaN with fewer than two; the phase-only spread is a uniform 10 ms draw's, as §10.3 gives it."""
    from synthetic import sweep_trials

    from invland_lib.facts import PUBLISHED
    from invland_lib.report.fidelity import PHASE_ONLY_SPREAD_MS

    trials = sweep_trials([(1.5, 30.0), (2.0, 30.0)], four=[3, 1], two=[0, 0], n=4)
    trials["tau_trg_s"] = [0.230, 0.233, 0.239, 0.200, 0.240, 0.241, 0.242, 0.243]  # the 4th of cell 1 did not land
    rates = landing_rates(trials).set_index("v_mps")
    assert rates.loc[1.5, "std_tau_trg_landed_s"] == pytest.approx(np.std([0.230, 0.233, 0.239], ddof=1))
    assert math.isnan(rates.loc[2.0, "std_tau_trg_landed_s"])  # one landing only
    doc = (Path(__file__).resolve().parents[2] / "docs" / "reference.md").read_text()
    section = doc[doc.index("### §10.3") : doc.index("### §10.4")]
    assert f"a median of about {PUBLISHED['tau_spread_ms']:.1f} ms" in section
    assert f"a random 10 ms phase alone would give about {PHASE_ONLY_SPREAD_MS:.1f} ms" in section


def test_fidelity_table_carries_the_spread_over_seeds():
    effects = pd.DataFrame(columns=["factor", "trend", "left_out_delta", "left_out_se"])
    chosen = _seed_table().query("preset == 'authors_gazebo' and chosen").iloc[0]
    with_seeds = fidelity_table(chosen.to_dict(), effects, _seed_table()).set_index("trend")
    assert with_seeds.loc["median_four_leg_rate", ["n_seeds", "seeds_met"]].tolist() == [3, 2]
    assert with_seeds.loc["mean_four_leg_rate", "seeds_max"] == pytest.approx(0.775)
    assert not with_seeds["met"].any()  # the evaluated seed (1) misses all four
    without = fidelity_table(chosen.to_dict(), effects)
    assert (without["n_seeds"] == 0).all() and without["seeds_min"].isna().all()


def test_landing_classes_count_the_same_trials_three_ways():
    """docs/reference.md §9.2: the paper's class needs no body contact, the authors' counts 3 or more
    pads whatever touched, and the prop-strike class fails the authors' landings that struck a prop."""
    from invland_lib.report.fidelity import LANDING_CLASSES, landing_class_trends

    n = 10
    cells = [(1.5, 60.0), (3.0, 30.0)]
    rows = []
    for v, phi in cells:
        for k in range(n):
            strike = v == 1.5 and k < 4  # 4 of the slow cell's 10 landings struck a prop
            rows.append(
                {
                    "v_mps": v,
                    "phi_deg": phi,
                    "four_leg_authors": True,
                    "two_leg_authors": False,
                    "four_leg_paper": not strike and k < 8,
                    "two_leg_paper": False,
                    "prop_contact": strike,
                }
            )
    table = landing_class_trends(pd.DataFrame(rows)).set_index("landing_class")
    assert list(table.index) == list(LANDING_CLASSES)
    assert table.loc["authors", "mean_four_leg_rate"] == 1.0 and table.loc["authors", "all_or_nothing_share"] == 1.0
    assert table.loc["authors_no_strike", "slow_steep_mean"] == pytest.approx(0.6)
    assert table.loc["paper", "slow_steep_mean"] == pytest.approx(0.4)  # k 4..7
    assert table.loc["authors", "prop_strike_share"] == pytest.approx(4 / 20)
    assert table.loc["authors_no_strike", "prop_strike_share"] == 0.0
    assert table.loc["authors", "targets_met"] == 0  # mean 1, median 1, slow and steep 1, all cells at 1
    with pytest.raises(ValueError, match="landing_class must be one of"):
        from invland_lib.report.fidelity import class_outcomes

        class_outcomes(pd.DataFrame(rows), "mine")
    with pytest.raises(ValueError, match=r"lacks column\(s\) \['prop_contact'\]"):
        landing_class_trends(pd.DataFrame(rows).drop(columns="prop_contact"))
