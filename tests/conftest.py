"""Fixtures the test modules share.

Tiers: tests marked ``slow`` (the whole workflow, learning, the notebooks, long sweeps) run with
``make test-slow`` (and ``make test-all``); ``make test`` runs the others.
"""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def package_copy(tmp_path):
    """A copy of the ``invland_lib`` package directory (caches left out), to edit in a test."""
    import shutil

    dst = tmp_path / "invland_lib"
    shutil.copytree(REPO / "invland_lib", dst, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return dst


@pytest.fixture(scope="module")
def one_torch_thread():
    """torch on one thread while a module's tests run: SB3 SAC with 2 threads crawls on a busy
    2-core machine (OpenMP spinning)."""
    import torch as th

    old = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(old)


@pytest.fixture(scope="session")
def untrained_sac(tmp_path_factory):
    """``untrained_sac(config="quick", seed=0, algo=None, scale=1.0) -> (policy.zip path, model)``.

    An untrained SAC policy of a train config (the paper's [12, 12] ReLU network), built with
    :func:`invland_lib.learn.training.build_model` on the config's environment and saved; ``algo``
    overrides the config's (``"sac"``: SB3's), ``scale`` multiplies the actor's weights so that
    its outputs are not all about 0. Each combination is built once per session.
    """
    made: dict[tuple, tuple[Path, object]] = {}

    def make(config: str = "quick", seed: int = 0, algo: str | None = None, scale: float = 1.0):
        key = (config, seed, algo, scale)
        if key not in made:
            import torch

            from invland_lib.envs.landing_env import InvertedLandingEnv
            from invland_lib.learn.training import build_model, load_config

            cfg = load_config(config)
            cfg = cfg if algo is None else cfg.replace(algo=algo)
            env = InvertedLandingEnv(**cfg.env)
            model = build_model(cfg, env, seed=seed)
            if scale != 1.0:
                with torch.no_grad():
                    for p in model.policy.actor.parameters():
                        p.mul_(scale)
            path = tmp_path_factory.mktemp(f"policy_{config}_{seed}_{algo}") / "policy.zip"
            model.save(path)
            env.close()
            made[key] = (path, model)
        return made[key]

    return make
