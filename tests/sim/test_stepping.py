"""Stretches of bare steps against one-step stepping, exact d_min, and the pads' optional ball joints."""

import collections
import math

import mujoco
import numpy as np
import pytest

import invland_lib.sim.engines.mujoco_engine as mujoco_engine
import invland_lib.sim.simulator as sim_module
from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.envs.presets import PRESETS, preset_kwargs
from invland_lib.eval.sweep import run_episode
from invland_lib.learn.policies import ScriptedPolicy
from invland_lib.sim.params import Randomization, RobotParams
from invland_lib.sim.simulator import LandingSim, fly_scripted


def random_landings(n: int, seed: int) -> list[tuple[float, float, float, float, int]]:
    """``n`` seeded scripted landings: (V m/s, phi deg, trigger tau s, My N mm, episode seed)."""
    rng = np.random.default_rng(seed)
    return [
        (
            float(rng.uniform(1.5, 3.5)),
            float(rng.uniform(30.0, 90.0)),
            float(rng.uniform(0.15, 0.3)),
            float(rng.uniform(4.0, 8.0)),
            int(rng.integers(2**31 - 1)),
        )
        for _ in range(n)
    ]


def same(a, b) -> bool:
    """Exact equality of nested records, with NaN equal to NaN."""
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return isinstance(b, (list, tuple)) and len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


@pytest.mark.slow
@pytest.mark.parametrize("preset", sorted(PRESETS))
def test_event_free_stretches_change_no_outcome(preset):
    """200 random landings per preset (domain randomization on), once in stretches of bare steps
    and once with the full checks after every step (``max_chunk_steps=1``): every outcome field and
    every ``info`` entry (pads, body contact, end reason, trigger, impact pitch, d_min, the reward
    terms, the end time) must be equal, bit for bit."""
    kwargs = preset_kwargs(preset, domain_randomization=True)
    chunked, one_step = InvertedLandingEnv(**kwargs), InvertedLandingEnv(**kwargs)
    one_step.sim.max_chunk_steps = 1
    stretches = 0
    count_stretches = chunked.sim._cut_free_steps

    def counting() -> int:
        nonlocal stretches
        stretches += 1
        return count_stretches()

    chunked.sim._cut_free_steps = counting
    steps, kinds, differ = 0, collections.Counter(), []
    for i, (v, phi, tau, my, seed) in enumerate(random_landings(200, seed=11)):
        policy = ScriptedPolicy(tau_trigger_s=tau, my_nmm=my)
        a, _ = run_episode(chunked, policy, condition=(v, phi), seed=seed)
        b, _ = run_episode(one_step, policy, condition=(v, phi), seed=seed)
        if not same(a, b):
            differ.append((i, {k: (a[k], b.get(k)) for k in a if not same(a[k], b.get(k))}))
        out = a["outcome"]
        steps += int(round(out["t_end_s"] / chunked.sim.world.timestep_s))
        kinds[(out["pads_attached"], out["body_contact"], out["end_reason"])] += 1
    assert differ == [], f"{len(differ)} of 200 landings differ; first: {differ[:3]}"
    # The comparison means something: the landings span the outcomes, and the chunked runs
    # took the stretches' bare loop for most steps.
    assert len(kinds) >= 4, kinds
    assert sum(n for (pads, _, _), n in kinds.items() if pads == 4) >= 10, kinds
    assert sum(n for (_, body, _), n in kinds.items() if body) >= 10, kinds
    assert sum(n for (_, _, end), n in kinds.items() if end == "fell") >= 10, kinds
    assert stretches < steps / 3, (stretches, steps)


@pytest.mark.parametrize("gear", [None, "WL", "XNS"])
@pytest.mark.parametrize("thrust_gain", [0.2, 2.0])
def test_stretches_change_no_outcome_at_the_thrust_gain_limits_and_on_other_gears(gear, thrust_gain):
    """The 90-degree cut's bound holds at the thrust gain's ends and on other landing gears: 40
    seeded landings each, in stretches and with the full checks after every step, equal bit for
    bit (a gain of 2 flips about twice as hard as 1)."""
    import dataclasses

    from invland_lib.sim.params import gear_preset

    robot = RobotParams() if gear is None else dataclasses.replace(RobotParams(), gear=gear_preset(gear))
    kwargs = dict(robot=robot, randomization=Randomization(enabled=True), thrust_gain=thrust_gain)
    chunked, one_step = LandingSim(**kwargs), LandingSim(max_chunk_steps=1, **kwargs)
    cut = 0
    for v, phi, tau, my, seed in random_landings(40, seed=23):
        a = fly_scripted(chunked, v, phi, tau_trigger_s=tau, my_nmm=my, seed=seed).as_dict()
        b = fly_scripted(one_step, v, phi, tau_trigger_s=tau, my_nmm=my, seed=seed).as_dict()
        assert same(a, b), {k: (a[k], b[k]) for k in a if not same(a[k], b[k])}
        cut += not math.isnan(a["t_motor_cut_s"])
    # A gain of 2 makes the cut, so its timing was compared; at 0.2 the flip is too weak to reach 90 deg.
    assert cut >= 10 if thrust_gain > 1 else cut == 0


@pytest.mark.parametrize("thrust_gain", [1.0, 2.0])
def test_the_cut_bound_holds_with_margin_before_any_impact(thrust_gain):
    """The pitch acceleration of every step of the flip before the first impact, over 60 landings
    on the default gear and on XNS (the lightest), stays under half to nine tenths of the bound the
    90-degree cut's stretches rely on: MAX_ANGULAR_ACCEL, scaled by a thrust gain above 1."""
    import dataclasses

    from invland_lib.sim.params import gear_preset

    peak = 0.0
    for robot in (RobotParams(), dataclasses.replace(RobotParams(), gear=gear_preset("XNS"))):
        sim = LandingSim(
            robot=robot, randomization=Randomization(enabled=True), thrust_gain=thrust_gain, max_chunk_steps=1
        )
        for v, phi, tau, my, seed in random_landings(30, seed=7):
            sim.launch(v, phi, seed=seed)
            while not sim.done and sim.true_tau_s > tau + 1e-4:
                sim.step_decision()
            if sim.done:
                continue
            sim.flip(my)
            rate = float(sim.data.qvel[4])
            while not sim.done and sim.outcome.t_motor_cut_s != sim.outcome.t_motor_cut_s:  # NaN until the cut
                sim.advance(1)
                if not math.isnan(sim.outcome.t_first_impact_s):
                    break
                peak = max(peak, abs(float(sim.data.qvel[4]) - rate) / sim.world.timestep_s)
                rate = float(sim.data.qvel[4])
    bound = sim_module.MAX_ANGULAR_ACCEL * max(1.0, thrust_gain)
    assert sim._max_angular_accel == bound
    assert 0.3 * bound < peak < 0.9 * bound, (peak, bound)


class _HeightRecorder:
    """Stands in for ``mujoco`` inside the simulator module; records the CoM height after every
    step, and whether the step was taken inside a stretch (not its last step)."""

    def __init__(self):
        self.z: list[float] = []
        self.inside: list[bool] = []
        self.in_stretch = False

    def __getattr__(self, name):
        return getattr(mujoco, name)

    def mj_step(self, m, d, nstep=1):
        for _ in range(nstep):
            mujoco.mj_step(m, d)
            self.z.append(float(d.qpos[2]))
            self.inside.append(self.in_stretch)


def test_d_min_is_the_least_distance_over_every_physics_step(monkeypatch):
    """d_min against an independent record of every step's CoM height: equal in all 40 landings,
    although in many of them the highest step lies inside a stretch, where reading
    the height at the stretches' ends only would give a larger d_min."""
    recorder = _HeightRecorder()
    monkeypatch.setattr(mujoco_engine, "mujoco", recorder)  # the engine steps MuJoCo
    sim = LandingSim(randomization=Randomization(enabled=True))
    h = sim.world.ceiling_height_m
    run = sim._bare_run

    def marked_run(n: int) -> tuple[int, bool]:
        recorder.in_stretch = True
        try:
            return run(n)
        finally:
            recorder.in_stretch = False

    sim._bare_run = marked_run
    missed_by_ends = 0
    for v, phi, tau, my, seed in random_landings(40, seed=5):
        recorder.z.clear()
        recorder.inside.clear()
        sim.launch(v, phi, seed=seed)
        z0 = float(sim.data.qpos[2])
        while not sim.done:
            if sim.true_tau_s <= tau:
                sim.flip(my)
                break
            sim.step_decision()
        out = sim.finish()
        assert out.d_min_m == h - max([z0, *recorder.z])
        at_ends = [z0, *(z for z, inside in zip(recorder.z, recorder.inside) if not inside)]
        missed_by_ends += h - max(at_ends) > out.d_min_m
    assert missed_by_ends >= 10


def test_outcome_does_not_depend_on_how_advance_calls_split_the_steps():
    """30 landings flown by fly_scripted (10-step decisions, then one long run to the end) and
    again with each decision split 3 + 7 and the flight after the trigger fed 13 steps at a time:
    the same outcome record, bit for bit."""
    sim = LandingSim(randomization=Randomization(enabled=True))
    for v, phi, tau, my, seed in random_landings(30, seed=2):
        reference = fly_scripted(sim, v, phi, tau_trigger_s=tau, my_nmm=my, seed=seed).as_dict()
        sim.launch(v, phi, seed=seed)
        while not sim.done:
            if sim.true_tau_s <= tau + 1e-4:  # fly_scripted's trigger test
                sim.flip(my)
                break
            sim.advance(3)
            sim.advance(7)
        while not sim.done:
            sim.advance(13)
        assert same(sim.outcome.as_dict(), reference)


@pytest.mark.parametrize("bad", [0, -3, 2.5, True, "10"])
def test_bad_max_chunk_steps_names_itself(bad):
    with pytest.raises(ValueError, match="max_chunk_steps"):
        LandingSim(max_chunk_steps=bad)


def test_pad_ball_joints_change_no_outcome_over_60_landings():
    """The claim of RobotParams.pad_ball_joints and the README: 60 seeded random landings (domain
    randomization on), with and without the pads' ball joints, give the same pads attached,
    body contact, four-leg class, first-impact part and end reason each; the impact pitch
    differs by less than 0.1 deg (the joint's armature changes the dynamics a little)."""
    plain = LandingSim(randomization=Randomization(enabled=True))
    ball = LandingSim(robot=RobotParams(pad_ball_joints=True), randomization=Randomization(enabled=True))
    assert ball.model.nv == plain.model.nv + 12  # the option is really on: three DOFs per pad
    keys = ("pads_attached", "body_contact", "four_leg", "first_impact_part", "end_reason")
    differ, pitch_gaps, kinds = [], [], collections.Counter()
    for i, (v, phi, tau, my, seed) in enumerate(random_landings(60, seed=0)):
        a = fly_scripted(plain, v, phi, tau_trigger_s=tau, my_nmm=my, seed=seed).as_dict()
        b = fly_scripted(ball, v, phi, tau_trigger_s=tau, my_nmm=my, seed=seed).as_dict()
        if any(a[k] != b[k] for k in keys):
            differ.append((i, {k: (a[k], b[k]) for k in keys if a[k] != b[k]}))
        if not math.isnan(a["pitch_first_impact_deg"]):
            pitch_gaps.append(abs(a["pitch_first_impact_deg"] - b["pitch_first_impact_deg"]))
        kinds[(a["pads_attached"], a["body_contact"])] += 1
    assert differ == []
    assert max(pitch_gaps) < 0.1
    assert len(pitch_gaps) >= 40 and kinds[(4, False)] >= 5 and kinds[(4, True)] >= 5, kinds
