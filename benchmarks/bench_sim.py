"""Simulator benchmark (`make bench`): episode machinery against raw mj_step, and episodes/s.

1. Fly N scripted landings (random V, phi; trigger at tau <= 0.21 s, My = 8 N mm) and time them.
2. Fly the same landings again while recording every stretch of stepping the simulator does: the
   full physics state and the model fields it changes (motor lag constants, Velcro anchors) at
   the stretch's start, and its number of steps. Consecutive ``mj_step`` calls with nothing
   changed between them (the simulator steps one at a time inside a stretch, to
   check its state rules after every step) are one stretch.
3. Replay those stretches alone: restore each state, time only ``mj_step(m, d, k)``. That is raw
   stepping on the same model, over the very same states, in the same process.

The ratio (1) / (3) is what the episode machinery (event checks, Velcro, bookkeeping) costs on
top of the physics (its target is printed by ``python -m invland_lib.report.readme --targets``). Also printed:
episodes per second on one core, for the simulator alone and for whole Gymnasium episodes with a
policy in the loop. Target: >= 100.
Then what the pads' optional ball joints (``RobotParams(pad_ball_joints=True)``) cost: the time
of a third of the same landings with them over without them.
Last, the two engines side by side (docs/reference.md §11.2): the first ``--engine-episodes`` of the
same landings flown with ``engine="mujoco"`` and ``engine="ode"``, landings per second of each, the
ratio, and ODE's time per physics step, apart for steps without and with contacts (with contacts
it solves twice).

The figures go to ``data/bench_sim.parquet`` (columns key, value; provenance in the file's
metadata), which ``invland_lib.report.readme`` turns into README's simulator line.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd

import invland_lib.sim.engines.mujoco_engine as engine_module
from invland_lib.envs.landing_env import InvertedLandingEnv
from invland_lib.eval.sweep import run_episode
from invland_lib.learn.policies import ScriptedPolicy
from invland_lib.provenance import provenance, write_parquet_atomic
from invland_lib.sim.params import RobotParams
from invland_lib.sim.simulator import LandingSim, fly_scripted

OUT = Path(__file__).resolve().parent.parent / "data" / "bench_sim.parquet"
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION


class _RecordingMujoco:
    """Stands in for the ``mujoco`` module inside sim.py and records each stretch of stepping."""

    def __init__(self, sim: LandingSim, calls: list):
        self._sim, self._calls = sim, calls
        self._end_state: np.ndarray | None = None  # the state the last recorded call left

    def __getattr__(self, name):
        return getattr(mujoco, name)

    def mj_step(self, m, d, nstep=1):
        state = np.empty(mujoco.mj_stateSize(m, STATE_SPEC))
        mujoco.mj_getState(m, d, state, STATE_SPEC)
        dynprm, eq_data = m.actuator_dynprm[:, 0].copy(), m.eq_data.copy()
        last = self._calls[-1] if self._calls else None
        if (
            last is not None
            and np.array_equal(state, self._end_state)
            and np.array_equal(dynprm, last[2])
            and np.array_equal(eq_data, last[3])
        ):
            self._calls[-1] = (last[0], last[1] + nstep, last[2], last[3])  # nothing changed: same stretch
        else:
            self._calls.append((state, nstep, dynprm, eq_data))
        mujoco.mj_step(m, d, nstep)
        self._end_state = np.empty_like(state)
        mujoco.mj_getState(m, d, self._end_state, STATE_SPEC)


def conditions(n: int, seed: int) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    return [(float(rng.uniform(1.5, 3.5)), float(rng.uniform(30.0, 90.0))) for _ in range(n)]


def _timed(step, free: list, touching: list):
    """``step``, adding its time and count to ``touching`` when it had contacts, else to ``free``."""

    def timed_step() -> int:
        t = time.perf_counter()
        n = step()
        acc = touching if n else free
        acc[0] += time.perf_counter() - t
        acc[1] += 1
        return n

    return timed_step


def compare_engines(conds: list[tuple[float, float]]) -> dict[str, float]:
    """The same scripted landings in both engines: landings/s, ms per step, and what they gave."""
    out: dict[str, float] = {"engine_episodes": float(len(conds))}
    for name in ("mujoco", "ode"):
        sim = LandingSim(engine=name)
        fly_scripted(sim, 2.5, 60.0, tau_trigger_s=0.21)  # warm up
        free, touching = [0.0, 0], [0.0, 0]
        if name == "ode":  # time each step apart, by whether it had contacts (and so two solves)
            sim.engine.step = _timed(sim.engine.step, free, touching)
        steps, four, diverged = 0, 0, 0
        t0 = time.perf_counter()
        for v, phi in conds:
            o = fly_scripted(sim, v, phi, tau_trigger_s=0.21)
            steps += int(round(o.t_end_s / sim.world.timestep_s))
            four += o.four_leg
            diverged += o.diverged
        wall = time.perf_counter() - t0
        out[f"{name}_landings_per_s"] = len(conds) / wall
        out[f"{name}_ms_per_step"] = 1e3 * wall / steps
        out[f"{name}_four_leg_rate"] = four / len(conds)
        out[f"{name}_diverged"] = float(diverged)
        if name == "ode":
            out["ode_ms_per_free_step"] = 1e3 * free[0] / max(free[1], 1)
            out["ode_ms_per_contact_step"] = 1e3 * touching[0] / max(touching[1], 1)
            out["ode_contact_step_share"] = touching[1] / max(free[1] + touching[1], 1)
    out["ode_time_ratio"] = out["mujoco_landings_per_s"] / out["ode_landings_per_s"]
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=3, help="interleaved repeats; medians are reported")
    parser.add_argument("--out", type=str, default=str(OUT), help="the figures table (parquet with provenance)")
    parser.add_argument("--json", type=str, default="", help="also write the figures to this JSON file")
    parser.add_argument("--engine-episodes", type=int, default=60, help="landings per engine in the engine comparison")
    args = parser.parse_args()
    conds = conditions(args.episodes, args.seed)
    sim = LandingSim()
    fly_scripted(sim, 2.5, 60.0, tau_trigger_s=0.21)  # warm up

    # 2. record the calls (once: the runs are deterministic)
    calls: list = []
    engine_module.mujoco = _RecordingMujoco(sim, calls)
    try:
        for v, phi in conds:
            fly_scripted(sim, v, phi, tau_trigger_s=0.21)
    finally:
        engine_module.mujoco = mujoco
    recorded_steps = sum(c[1] for c in calls)
    m, d = sim.model, sim.data

    # 1 and 3, interleaved and repeated: this machine's speed drifts, so take medians.
    episode_times, raw_times = [], []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        steps = 0
        four = 0
        for v, phi in conds:
            out = fly_scripted(sim, v, phi, tau_trigger_s=0.21)
            steps += int(round(out.t_end_s / sim.world.timestep_s))
            four += out.four_leg
        episode_times.append(time.perf_counter() - t0)
        t_raw = 0.0
        for state, nstep, dynprm, eq_data in calls:
            m.actuator_dynprm[:, 0] = dynprm
            m.eq_data[:] = eq_data
            mujoco.mj_setState(m, d, state, STATE_SPEC)
            t = time.perf_counter()
            mujoco.mj_step(m, d, nstep)
            t_raw += time.perf_counter() - t
        raw_times.append(t_raw)
    t_episodes = float(np.median(episode_times))
    t_raw = float(np.median(raw_times))

    # whole Gymnasium episodes with a policy in the loop
    env = InvertedLandingEnv()
    policy = ScriptedPolicy(tau_trigger_s=0.21)
    t0 = time.perf_counter()
    for k in range(args.episodes):
        run_episode(env, policy, seed=k)
    t_env = time.perf_counter() - t0

    # the pads' optional ball joints: the same landings with and without them, interleaved
    ball_sim = LandingSim(robot=RobotParams(pad_ball_joints=True))
    fly_scripted(ball_sim, 2.5, 60.0, tau_trigger_s=0.21)  # warm up
    ball_ratios = []
    for _ in range(args.repeats):
        pair = []
        for s in (sim, ball_sim):
            t0 = time.perf_counter()
            for v, phi in conds[: max(1, len(conds) // 3)]:
                fly_scripted(s, v, phi, tau_trigger_s=0.21)
            pair.append(time.perf_counter() - t0)
        ball_ratios.append(pair[1] / pair[0])

    engines = compare_engines(conds[: max(1, args.engine_episodes)])

    figures = {
        "episodes": args.episodes,
        "physics_steps": steps,
        "recorded_steps": recorded_steps,
        "stepping_stretches": len(calls),
        "episode_steps_per_s": steps / t_episodes,
        "raw_mj_step_steps_per_s": recorded_steps / t_raw,
        "machinery_cost_ratio": t_episodes / t_raw * recorded_steps / steps,
        "machinery_cost_ratio_per_repeat": [e / r * recorded_steps / steps for e, r in zip(episode_times, raw_times)],
        "sim_episodes_per_s": args.episodes / t_episodes,
        "env_episodes_per_s": args.episodes / t_env,
        "scripted_four_leg_rate": four / args.episodes,
        "pad_ball_joints_time_ratio": float(np.median(ball_ratios)),
        **engines,
    }
    print(f"simulator benchmark, {args.episodes} scripted landings (1 core), median of {args.repeats} interleaved runs")
    print(f"  physics steps/s in whole episodes : {figures['episode_steps_per_s']:10.0f}")
    print(
        f"  raw mj_step, same model and states: {figures['raw_mj_step_steps_per_s']:10.0f}"
        f"  ({len(calls)} stretches, {recorded_steps / len(calls):.1f} steps per stretch)"
    )
    print(
        f"  episode machinery cost            : {figures['machinery_cost_ratio']:10.2f} x raw stepping"
        f" (per repeat {', '.join(f'{x:.2f}' for x in figures['machinery_cost_ratio_per_repeat'])})"
    )
    print(f"  landing episodes/s, simulator     : {figures['sim_episodes_per_s']:10.1f}  (target >= 100)")
    print(f"  landing episodes/s, env + policy  : {figures['env_episodes_per_s']:10.1f}")
    print(f"  pad ball joints on / off          : {figures['pad_ball_joints_time_ratio']:10.2f} x the landing time")
    print(f"  engines, {engines['engine_episodes']:.0f} scripted landings each (1 core):")
    print(
        f"    landings/s  mujoco {engines['mujoco_landings_per_s']:8.1f}   ode {engines['ode_landings_per_s']:8.2f}"
        f"   (ode takes {engines['ode_time_ratio']:.1f} x as long)"
    )
    print(
        f"    ms per physics step  mujoco {engines['mujoco_ms_per_step']:.4f}   ode {engines['ode_ms_per_step']:.3f}"
        f" (without contacts {engines['ode_ms_per_free_step']:.3f}, with {engines['ode_ms_per_contact_step']:.3f})"
    )
    print(
        f"    four-leg rate  mujoco {engines['mujoco_four_leg_rate']:.2f}   ode {engines['ode_four_leg_rate']:.2f};"
        f" diverged {engines['mujoco_diverged']:.0f} and {engines['ode_diverged']:.0f}"
    )
    per_repeat = figures["machinery_cost_ratio_per_repeat"]
    flat = {k: float(v) for k, v in figures.items() if k != "machinery_cost_ratio_per_repeat"}
    flat.update(
        repeats=float(args.repeats),
        machinery_cost_ratio_min=float(min(per_repeat)),
        machinery_cost_ratio_max=float(max(per_repeat)),
    )
    prov = provenance(
        {
            "episodes": args.episodes,
            "repeats": args.repeats,
            "tau_trigger_s": 0.21,
            "engine_episodes": args.engine_episodes,
        },
        [args.seed],
        kind="bench_sim",
    )
    out = write_parquet_atomic(pd.DataFrame({"key": list(flat), "value": list(flat.values())}), args.out, prov)
    print(f"wrote {out}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)


if __name__ == "__main__":
    main()
