"""SAC training speed: plain Stable-Baselines3 SAC vs invland_lib.learn.fast_sac.FastSAC.

Both run in this process, on the same environment, with the authors' settings (net_arch
[12, 12] ReLU, gamma 0.999, learning rate 2e-3, everything else SB3 defaults: one gradient
step per env step, batch 256, learning_starts 100). Each model first collects its
learning_starts random steps (untimed), then N more env steps (each with one gradient step)
are timed. Printed: env steps/s, ms per step, and how those ms split into train(), the env's
own step() and the rest (action selection, VecEnv/Monitor, replay buffer, callbacks).

    python benchmarks/bench_sac.py                      # invland env if importable, else surrogate
    python benchmarks/bench_sac.py --env surrogate --steps 3000
    python benchmarks/bench_sac.py --variants all       # also the single tricks

"sac" is SB3 exactly as constructed (torch's default thread count, 2 here); "sac_1thread"
is SB3 after torch.set_num_threads(1), which is what FastSAC does during learn(). With 2
threads SB3 collapses whenever anything else runs on the machine (OpenMP waits): on a busy
2-core box it fell from ~200 to under 40 steps/s, so compare against both.

Then (``--batch-seeds``, default 5; 0 skips it) several seeds, two ways, measured side by side:
5 sequential single-seed FastSAC runs (one after the other, as ``invland train --no-batch``)
and the same 5 seeds batched in one process with one stacked update per env step
(invland_lib.learn.batched_sac.BatchedSAC, as ``invland train --seeds ...``; seed k computes
what its single-seed run computes). Both are timed after their learning_starts warm-up, on
``--batch-steps`` env steps per seed, ``--repeats`` times interleaved. Reported: seed-steps/s
(env steps summed over the seeds per wall second: the rate at which training the whole set
progresses), per-seed env steps/s, and the batched / sequential ratio; the rows, with the
load average of the machine and provenance, go to ``--out`` (data/bench_sac.parquet).

The surrogate env: obs Box(3,) float32, action Box([-1, 1]^2), an episode ends when
action[0] > 0.905 (terminated, reward in [0, 1]) or after 40 steps (truncated, reward 0),
about 17 steps per episode under random actions, and ~0.3 ms of small-array NumPy work per
step (calibrated at start; the measured cost is printed).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from gymnasium import spaces

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
if ROOT not in sys.path:
    sys.path.insert(0, ROOT)

from stable_baselines3 import SAC  # noqa: E402

from invland_lib.learn.batched_sac import BatchedSAC, Member, SeedStreams  # noqa: E402
from invland_lib.learn.fast_sac import FastSAC  # noqa: E402
from invland_lib.provenance import provenance, write_parquet_atomic  # noqa: E402

AUTHORS = dict(learning_rate=2e-3, gamma=0.999, policy_kwargs=dict(net_arch=[12, 12]))


class SurrogateLandingEnv(gym.Env):
    """Stand-in with the invland env's shapes, episode lengths and per-step cost."""

    metadata: dict = {"render_modes": []}

    def __init__(self, n_substeps: int = 40, max_steps: int = 40, trigger: float = 0.905):
        self.observation_space = spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.n_substeps, self.max_steps, self.trigger = n_substeps, max_steps, trigger
        self._M = np.array([[0.999, 0.01, 0.0], [-0.01, 0.999, 0.0], [0.0, 0.0, 1.0]])
        self._x = np.zeros(3)
        self._t = 0

    def _work(self) -> float:
        # the cost: a small-array integrator, like a physics step (many cheap NumPy calls), on a
        # scratch state so that the dynamics below do not depend on n_substeps
        y, M = self._x.copy(), self._M
        for _ in range(self.n_substeps):
            y = M @ y + 1e-3 * np.cos(y)
            y = np.clip(y, -10.0, 10.0)
        return float(y[0])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._t = 0
        self._x = self.np_random.uniform(-1.0, 1.0, 3)
        return self._x.astype(np.float32), {}

    def step(self, action):
        self._t += 1
        self._work()
        self._x = self._M @ self._x + 0.02 * np.array([np.sin(self._t), float(action[1]), 1.0])
        obs = self._x.astype(np.float32)
        terminated = bool(action[0] > self.trigger)
        truncated = not terminated and self._t >= self.max_steps
        reward = float(np.clip(1.0 - 0.5 * abs(obs[0] - action[1]), 0.0, 1.0)) if terminated else 0.0
        return obs, reward, terminated, truncated, {}


def calibrate_substeps(target_ms: float) -> int:
    env = SurrogateLandingEnv(n_substeps=1)
    env.reset(seed=0)
    n = 2000
    t0 = time.perf_counter()
    for _ in range(n):
        env._work()
    per = (time.perf_counter() - t0) / n * 1e3
    return max(1, round(target_ms / per))


class TimedEnv(gym.Wrapper):
    """Accumulates the wall time spent inside the wrapped env's step/reset."""

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.seconds = 0.0

    def step(self, action):
        t0 = time.perf_counter()
        out = self.env.step(action)
        self.seconds += time.perf_counter() - t0
        return out

    def reset(self, **kwargs):
        t0 = time.perf_counter()
        out = self.env.reset(**kwargs)
        self.seconds += time.perf_counter() - t0
        return out


def make_env(kind: str, n_substeps: int) -> gym.Env:
    if kind == "invland":
        import invland_lib  # noqa: F401  (registers the env)

        return gym.make("invland/InvertedLanding-v0")
    return SurrogateLandingEnv(n_substeps=n_substeps)


# name -> (class, extra kwargs, torch threads to set before, description)
VARIANTS = {
    "sac": (SAC, {}, None, "SB3 SAC, defaults (torch threads as found)"),
    "sac_1thread": (SAC, {}, 1, "SB3 SAC, torch.set_num_threads(1)"),
    "fast_collect_only": (FastSAC, dict(fast_train=False), None, "FastSAC, SB3 train() (1 thread)"),
    "fast_train_only": (FastSAC, dict(fast_collect=False), None, "FastSAC, SB3 rollout loop (1 thread)"),
    "fast_sac": (FastSAC, {}, None, "FastSAC (default)"),
}


def _timed(obj, name: str = "train") -> list[float]:
    """Wrap method ``name`` of ``obj`` so the seconds spent in it add up in the returned cell."""
    spent = [0.0]
    inner = getattr(obj, name)

    def timed(*a, **k):
        t0 = time.perf_counter()
        inner(*a, **k)
        spent[0] += time.perf_counter() - t0

    setattr(obj, name, timed)
    return spent


def run(variant: str, env_kind: str, n_substeps: int, steps: int, seed: int, extra: dict) -> dict:
    cls, kwargs, threads, _ = VARIANTS[variant]
    env = TimedEnv(make_env(env_kind, n_substeps))
    old_threads = th.get_num_threads()
    if threads is not None:
        th.set_num_threads(threads)
    try:
        model = cls("MlpPolicy", env, seed=seed, verbose=0, **AUTHORS, **extra, **kwargs)
        model.learn(model.learning_starts)  # random warm-up, untimed
        train_s = _timed(model)
        env.seconds = 0.0
        t0 = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        wall = time.perf_counter() - t0
        n_updates = model._n_updates
    finally:
        th.set_num_threads(old_threads)
    return dict(
        variant=variant, steps_per_s=steps / wall, ms=wall / steps * 1e3, train_ms=train_s[0] / steps * 1e3,
        env_ms=env.seconds / steps * 1e3, other_ms=(wall - train_s[0] - env.seconds) / steps * 1e3,
        updates=n_updates, episodes=model._episode_num,
    )  # fmt: skip


def run_sequential(env_kind: str, n_substeps: int, steps: int, seeds: list[int]) -> dict:
    """Each seed a single-seed FastSAC run, one after the other; only the post-warm-up steps are timed.

    Also returned: the seconds of that time spent in the env's step/reset and in ``train()``.
    """
    wall = env_s = update_s = 0.0
    for seed in seeds:
        env = TimedEnv(make_env(env_kind, n_substeps))
        model = FastSAC("MlpPolicy", env, seed=seed, verbose=0, **AUTHORS)
        model.learn(model.learning_starts)  # random warm-up, untimed
        env.seconds = 0.0
        spent = _timed(model)
        t0 = time.perf_counter()
        model.learn(steps, reset_num_timesteps=False)
        wall += time.perf_counter() - t0
        env_s += env.seconds
        update_s += spent[0]
        assert model._n_updates == steps
    return dict(mode="sequential", wall_s=wall, env_s=env_s, update_s=update_s)


def run_batched(env_kind: str, n_substeps: int, steps: int, seeds: list[int]) -> dict:
    """The same seeds in one BatchedSAC; the warm-up is untimed, then ``steps`` lockstep env steps.

    Also returned: the seconds spent in the K envs' step/reset and in the batched update.
    """
    members, envs = [], []
    for seed in seeds:
        env = TimedEnv(make_env(env_kind, n_substeps))
        envs.append(env)
        model = FastSAC("MlpPolicy", env, seed=seed, verbose=0, **AUTHORS)
        members.append(Member(model, SeedStreams.from_global()))
    warm = members[0].model.learning_starts
    BatchedSAC(members).learn(warm)  # random warm-up, untimed
    engine = BatchedSAC([Member(m.model, m.streams, reset=False) for m in members])
    spent = _timed(engine, "_train")
    for env in envs:
        env.seconds = 0.0
    t0 = time.perf_counter()
    engine.learn(warm + steps)
    wall = time.perf_counter() - t0
    assert all(m.model._n_updates == steps for m in members)
    return dict(mode="batched", wall_s=wall, env_s=sum(e.seconds for e in envs), update_s=spent[0])


def batched_vs_sequential(env_kind: str, n_sub: int, steps: int, n_seeds: int, repeats: int, out: str) -> float:
    seeds = list(range(n_seeds))
    print(f"\n{n_seeds} seeds, {steps} timed env steps each (after warm-up): sequential FastSAC vs batched")
    print(f"{'mode':12s} {'seed-steps/s':>12s} {'per-seed/s':>10s} {'wall s':>8s} {'load avg':>9s}")
    rows = []
    th.set_num_threads(1)
    for rep in range(repeats):
        for fn in (run_sequential, run_batched):
            load0 = os.getloadavg()[0]
            r = fn(env_kind, n_sub, steps, seeds)
            load = (load0 + os.getloadavg()[0]) / 2
            r.update(repeat=rep, env=env_kind, n_seeds=n_seeds, steps_per_seed=steps,
                     seed_steps_per_s=n_seeds * steps / r["wall_s"], load_avg_1min=load)  # fmt: skip
            # per-seed env steps/s: how fast one seed's run advances while it runs
            per_seed_wall = r["wall_s"] / n_seeds if r["mode"] == "sequential" else r["wall_s"]
            r["per_seed_steps_per_s"] = steps / per_seed_wall
            rows.append(r)
            print(f"{r['mode']:12s} {r['seed_steps_per_s']:12.1f} {r['per_seed_steps_per_s']:10.1f} "
                  f"{r['wall_s']:8.2f} {r['load_avg_1min']:9.2f}", flush=True)  # fmt: skip
    import pandas as pd

    df = pd.DataFrame(rows)
    best = df.groupby("mode")["seed_steps_per_s"].max()
    ratio = float(best["batched"] / best["sequential"])
    paired = (
        df[df["mode"] == "batched"].set_index("repeat")["seed_steps_per_s"]
        / df[df["mode"] == "sequential"].set_index("repeat")["seed_steps_per_s"]
    )
    df["ratio_best"] = ratio
    df["ratio_median_paired"] = float(paired.median())
    print(f"batched / sequential (seed-steps/s): best of {repeats} {ratio:.2f}x ({best['batched']:.0f} vs "
          f"{best['sequential']:.0f}); per repeat {', '.join(f'{x:.2f}' for x in paired)}x; "
          f"load average {df['load_avg_1min'].mean():.1f} on {os.cpu_count()} cpus")  # fmt: skip
    # Where the time goes (medians over repeats): the K envs are stepped one after the other in
    # both modes, so only the update can shrink; with a free update the ratio would be `bound`.
    med = df.groupby("mode")[["wall_s", "env_s", "update_s"]].median()
    seq, bat = med.loc["sequential"], med.loc["batched"]
    n_steps = n_seeds * steps
    split = {
        "env_ms_per_seed_step": float(bat["env_s"] / n_steps * 1e3),
        "update_ms_single": float(seq["update_s"] / n_steps * 1e3),
        "update_ms_batched": float(bat["update_s"] / steps * 1e3),
        "other_ms_per_seed_step": float((bat["wall_s"] - bat["env_s"] - bat["update_s"]) / n_steps * 1e3),
        "ratio_bound_free_update": float(seq["wall_s"] / (bat["wall_s"] - bat["update_s"])),
    }
    for key, value in split.items():
        df[key] = value
    print(f"batched step of {n_seeds} seeds: env {n_seeds} x {split['env_ms_per_seed_step']:.3f} ms, update "
          f"{split['update_ms_batched']:.3f} ms (one seed's update alone: {split['update_ms_single']:.3f} ms), "
          f"rest {n_seeds} x {split['other_ms_per_seed_step']:.3f} ms; with a free update the ratio would be "
          f"{split['ratio_bound_free_update']:.2f}x")  # fmt: skip
    if out:
        prov = provenance(AUTHORS | {"policy_kwargs": str(AUTHORS["policy_kwargs"])}, seeds, kind="bench_sac",
                          env=env_kind, n_substeps=n_sub, torch_threads=1)  # fmt: skip
        write_parquet_atomic(df, Path(out), prov)
        print(f"wrote {out}")
    return ratio


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--env", choices=["auto", "surrogate", "invland"], default="auto")
    ap.add_argument("--steps", type=int, default=3000, help="timed env steps after learning_starts")
    ap.add_argument(
        "--variants", default="sac,sac_1thread,fast_sac", help=f"comma list of {list(VARIANTS)}, 'all' or 'none'"
    )
    ap.add_argument("--env-ms", type=float, default=0.3, help="surrogate: target NumPy work per step [ms]")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=1, help="run the variant list this many times (interleaved)")
    ap.add_argument("--batch-seeds", type=int, default=5, help="seeds for batched vs sequential (0: skip)")
    ap.add_argument("--batch-steps", type=int, default=1000, help="timed env steps per seed, batched vs sequential")
    ap.add_argument("--out", default=os.path.join(ROOT, "data", "bench_sac.parquet"), help="table ('' for none)")
    args = ap.parse_args(argv)

    env_kind = args.env
    if env_kind == "auto":
        try:
            make_env("invland", 0).close()
            env_kind = "invland"
        except Exception as e:  # noqa: BLE001
            print(f"invland env not usable ({type(e).__name__}: {e}); using the surrogate")
            env_kind = "surrogate"
    n_sub = calibrate_substeps(args.env_ms) if env_kind == "surrogate" else 0
    if args.batch_seeds < 0 or args.batch_steps < 1 or args.repeats < 1:
        ap.error("--batch-seeds must be >= 0, --batch-steps and --repeats >= 1")
    variants = [] if args.variants == "none" else (
        list(VARIANTS) if args.variants == "all" else [v.strip() for v in args.variants.split(",")]
    )  # fmt: skip
    for v in variants:
        if v not in VARIANTS:
            ap.error(f"unknown variant {v!r}")

    print(f"env={env_kind}" + (f" (surrogate, {n_sub} substeps)" if n_sub else "")
          + f"  steps={args.steps}  torch {th.__version__}, {th.get_num_threads()} threads found, "
          f"{os.cpu_count()} cpus")  # fmt: skip
    for v in variants:
        print(f"  {v:18s} {VARIANTS[v][3]}")
    print(
        f"{'variant':18s} {'steps/s':>8s} {'ms/step':>8s} {'train':>7s} {'env':>6s} {'other':>6s} "
        f"{'updates':>8s} {'episodes':>8s}"
    )
    results: dict[str, list[dict]] = {v: [] for v in variants}
    for _ in range(args.repeats):
        for v in variants:
            r = run(v, env_kind, n_sub, args.steps, args.seed, {})
            results[v].append(r)
            print(f"{v:18s} {r['steps_per_s']:8.1f} {r['ms']:8.3f} {r['train_ms']:7.3f} {r['env_ms']:6.3f} "
                  f"{r['other_ms']:6.3f} {r['updates']:8d} {r['episodes']:8d}", flush=True)  # fmt: skip
    best = {v: max(r["steps_per_s"] for r in rs) for v, rs in results.items()}
    print()
    for ref in ("sac", "sac_1thread"):
        if ref in best and "fast_sac" in best:
            print(f"FastSAC / {ref} speed ratio: {best['fast_sac'] / best[ref]:.2f}x "
                  f"({best['fast_sac']:.0f} vs {best[ref]:.0f} env steps/s, best of {args.repeats})")  # fmt: skip
    if args.batch_seeds:
        batched_vs_sequential(env_kind, n_sub, args.batch_steps, args.batch_seeds, args.repeats, args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
