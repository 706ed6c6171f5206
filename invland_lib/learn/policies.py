"""Policies behind one interface: the trained SAC actor and two baselines.

Every policy maps an observation (tau, theta_x, D_ceil) to an action (a_Trg, a_My) in [-1, 1]^2,
exactly what the environment takes, so a sweep or a plot never cares which one it runs:

* :class:`SACPolicy` — the trained actor, evaluated in numpy (3 -> 12 -> 12 -> 4, ReLU). By default
  deterministic (the mean action tanh(mu)); ``stochastic=True`` samples SAC's squashed Gaussian
  instead, with numpy's normal or (``noise="sum_of_12_uniforms"``) the authors' firmware's.
* :class:`ScriptedPolicy` — the scripted baseline: trigger once tau <= 0.2 s with My = 8 N mm.
* :class:`RandomPolicy` — uniform random actions (it triggers on ~5% of steps).
* :class:`SB3Policy` — any other SB3 model (TD3, PPO), acting through ``model.predict``.

Policies are plain picklable objects (numpy arrays, or a path that loads lazily), so sweeps can
ship them to worker processes.
"""

from __future__ import annotations

import math
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from invland_lib.envs.landing_env import TRIGGER_THRESHOLD
from invland_lib.learn.actor import actor_heads, actor_layers, actor_weights
from invland_lib.learn.pretrained import resolve_policy_spec
from invland_lib.provenance import sha256_file
from invland_lib.sim.params import MotorParams

_erfc = np.vectorize(math.erfc, otypes=[float])

#: How a sampled action draws its standard normal: numpy's Gaussian, or as the authors' firmware
#: made it, the sum of 12 uniforms on [0, 1) minus 6 (mean 0, variance 1, bounded by +-6, a
#: little lighter in the tails; docs/reference.md §9.1).
NOISES = ("normal", "sum_of_12_uniforms")
GAUSSIAN_NOISE, FIRMWARE_NOISE = NOISES


def standard_normal(rng: np.random.Generator, shape: tuple[int, ...], noise: str = GAUSSIAN_NOISE) -> np.ndarray:
    """Standard-normal draws of ``shape`` made the ``noise`` way (:data:`NOISES`)."""
    if noise == GAUSSIAN_NOISE:
        return rng.standard_normal(shape)
    if noise == FIRMWARE_NOISE:
        return rng.random((12, *shape)).sum(axis=0) - 6.0
    raise ValueError(f"noise must be one of {list(NOISES)}, got {noise!r}")


def upper_tail(z: np.ndarray, noise: str = GAUSSIAN_NOISE) -> np.ndarray:
    """P(Z >= z) for a standard normal made the ``noise`` way (:data:`NOISES`). For the firmware's
    sum of 12 uniforms minus 6 this is the Irwin-Hall distribution's, taken by its symmetry as its
    CDF at 6 - z, whose alternating sum is short and exact in the upper tail."""
    z = np.asarray(z, dtype=float)
    if noise == GAUSSIAN_NOISE:
        return 0.5 * _erfc(z / math.sqrt(2.0))
    if noise == FIRMWARE_NOISE:
        x = np.clip(6.0 - z, 0.0, 12.0)[..., None]
        k = np.arange(13)
        terms = np.where(k <= x, (-1.0) ** k * _BINOM_12 * np.clip(x - k, 0.0, None) ** 12, 0.0)
        return np.clip(terms.sum(axis=-1) / math.factorial(12), 0.0, 1.0)
    raise ValueError(f"noise must be one of {list(NOISES)}, got {noise!r}")


_BINOM_12 = np.array([math.comb(12, k) for k in range(13)], dtype=float)


class Policy(Protocol):
    name: str

    def act(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray: ...

    def describe(self) -> dict[str, Any]: ...


@dataclass
class ScriptedPolicy:
    """Trigger at the first decision with tau <= ``tau_trigger_s``, flip with ``my_nmm``."""

    tau_trigger_s: float = 0.2
    my_nmm: float = 8.0
    my_max_nmm: float = MotorParams.my_max_nmm  # the one My range (docs/reference.md §2)
    name: str = "scripted"

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tau_trigger_s) and self.tau_trigger_s > 0):
            raise ValueError(f"tau_trigger_s must be > 0, got {self.tau_trigger_s!r}")
        if not (0.0 <= self.my_nmm <= self.my_max_nmm):
            raise ValueError(f"my_nmm must be in [0, {self.my_max_nmm}], got {self.my_nmm!r}")

    def act(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        # tau falls in exact 10 ms steps on a straight approach; allow float32 rounding.
        trigger = 1.0 if obs[0] <= self.tau_trigger_s + 1e-4 else -1.0
        return np.array([trigger, 2.0 * self.my_nmm / self.my_max_nmm - 1.0], dtype=np.float32)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.name, "tau_trigger_s": self.tau_trigger_s, "my_nmm": self.my_nmm}


@dataclass
class DrawnScriptedPolicy:
    """A scripted flip whose trigger tau and My are drawn once per episode, uniformly from
    ``tau_range_s`` and ``my_range_nmm``: the cross-engine comparison's flips (docs/reference.md §11.5).

    The draw is a function of the episode's generator's seed alone (read, never advanced), so one
    trial seed gives the same flip in every engine and the policy keeps no state between calls.
    """

    tau_range_s: tuple[float, float] = (0.20, 0.26)
    my_range_nmm: tuple[float, float] = (6.0, 8.0)
    my_max_nmm: float = MotorParams.my_max_nmm
    name: str = "scripted_drawn"
    _last: tuple = field(default=(None, 0.0, 0.0), repr=False, compare=False)

    def __post_init__(self) -> None:
        lo, hi = self.tau_range_s = tuple(float(x) for x in self.tau_range_s)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo <= hi):
            raise ValueError(f"tau_range_s must be (low, high) with 0 < low <= high, got {self.tau_range_s!r}")
        lo, hi = self.my_range_nmm = tuple(float(x) for x in self.my_range_nmm)
        if not (0.0 <= lo <= hi <= self.my_max_nmm):
            raise ValueError(f"my_range_nmm must be (low, high) in [0, {self.my_max_nmm}], got {self.my_range_nmm!r}")

    def draw(self, rng: np.random.Generator) -> tuple[float, float]:
        """(tau_trigger_s, my_nmm) of the episode whose generator is ``rng``."""
        ss = rng.bit_generator.seed_seq
        key = (ss.entropy, tuple(ss.spawn_key))
        if self._last[0] != key:  # one draw per episode; the decisions after it reuse it
            u = np.random.default_rng(np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, 7))).random(2)
            (t0, t1), (m0, m1) = self.tau_range_s, self.my_range_nmm
            self._last = (key, t0 + (t1 - t0) * u[0], m0 + (m1 - m0) * u[1])
        return self._last[1], self._last[2]

    def act(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        if rng is None:
            raise ValueError("DrawnScriptedPolicy needs the episode's generator (run_episode passes it)")
        tau_s, my_nmm = self.draw(rng)
        trigger = 1.0 if obs[0] <= tau_s + 1e-4 else -1.0
        return np.array([trigger, 2.0 * my_nmm / self.my_max_nmm - 1.0], dtype=np.float32)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.name, "tau_range_s": list(self.tau_range_s), "my_range_nmm": list(self.my_range_nmm)}


@dataclass
class RandomPolicy:
    """Uniform random actions: the floor any learner must beat."""

    name: str = "random"

    def act(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        rng = rng if rng is not None else np.random.default_rng()
        return rng.uniform(-1.0, 1.0, size=2).astype(np.float32)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.name}


@dataclass
class SACPolicy:
    """The trained SB3 SAC actor in numpy. Build with :meth:`load` from a ``policy.zip``."""

    weights: dict[str, np.ndarray]
    stochastic: bool = False
    source: str = ""
    name: str = "sac"
    trigger_threshold: float = TRIGGER_THRESHOLD
    noise: str = GAUSSIAN_NOISE  # how a stochastic action draws its normal (NOISES)
    _layers: tuple = field(default=(), repr=False)

    def __post_init__(self) -> None:
        if self.noise not in NOISES:
            raise ValueError(f"noise must be one of {list(NOISES)}, got {self.noise!r}")
        self._layers = actor_layers(self.weights)

    @classmethod
    def load(cls, path: str | os.PathLike[str], stochastic: bool = False) -> SACPolicy:
        path = Path(path)  # actor_weights raises FileNotFoundError / ValueError naming the path
        return cls(weights=actor_weights(path), stochastic=stochastic, source=str(path))

    def heads(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pre-tanh means and log-stds of (a_Trg, a_My), for one obs (3,) or a batch (n, 3)."""
        return actor_heads(self._layers, obs)

    def mean_action(self, obs: np.ndarray) -> np.ndarray:
        return np.tanh(self.heads(obs)[0])

    def trigger_probability(self, obs: np.ndarray) -> np.ndarray:
        """P(sampled a_Trg >= threshold) = P(u >= atanh(threshold)), u = mu + sigma Z, with Z drawn
        the policy's :attr:`noise` way (:func:`upper_tail`)."""
        mu, log_std = self.heads(obs)
        z = (math.atanh(self.trigger_threshold) - mu[..., 0]) / np.exp(log_std[..., 0])
        return upper_tail(z, self.noise)

    def act(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        mu, log_std = self.heads(obs)
        if self.stochastic:
            rng = rng if rng is not None else np.random.default_rng()
            mu = mu + np.exp(log_std) * standard_normal(rng, mu.shape, self.noise)
        return np.tanh(mu).astype(np.float32)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.name, "source": self.source, "stochastic": self.stochastic, "noise": self.noise}


#: SB3 algorithms by the package their policy class lives in (a zip's ``data["policy_class"]``).
SB3_ALGOS = {"sac": "SAC", "td3": "TD3", "ppo": "PPO"}


def sb3_algo(path: str | os.PathLike[str]) -> str:
    """The SB3 algorithm (``"sac"``, ``"td3"``, ``"ppo"``) that wrote the model zip at ``path``."""
    import json
    import zipfile

    try:
        with zipfile.ZipFile(path) as zf:
            module = json.loads(zf.read("data"))["policy_class"]["__module__"]
    except (zipfile.BadZipFile, KeyError, ValueError) as err:
        raise ValueError(f"{path} is not an SB3 model zip ({type(err).__name__}: {err})") from err
    algo = module.split(".")[1] if module.startswith("stable_baselines3.") else ""
    if algo not in SB3_ALGOS:
        raise ValueError(f"{path} was written by {module!r}; a policy zip of one of {sorted(SB3_ALGOS)} is needed")
    return algo


@dataclass
class SB3Policy:
    """Any other SB3 model (TD3, PPO) as a policy: its deterministic action, ``model.predict``.

    The model loads lazily in each process and is not pickled (sweeps ship the path to their
    workers). Having no numpy Gaussian of its own, it acts on the mean only (policy mode "fixed").
    """

    path: str
    algo: str
    name: str = "sb3"
    _model: Any = field(default=None, repr=False, compare=False)

    def __getstate__(self) -> dict[str, Any]:
        return {**self.__dict__, "_model": None}

    def _loaded(self) -> Any:
        if self._model is None:
            import stable_baselines3

            self._model = getattr(stable_baselines3, SB3_ALGOS[self.algo]).load(self.path, device="cpu")
        return self._model

    def act(self, obs: np.ndarray, rng: np.random.Generator | None = None) -> np.ndarray:
        action, _ = self._loaded().predict(np.asarray(obs, dtype=np.float32), deterministic=True)
        return np.asarray(action, dtype=np.float32)

    def describe(self) -> dict[str, Any]:
        return {"policy": self.name, "algo": self.algo, "source": self.path}


def make_policy(spec: str | os.PathLike[str], stochastic: bool = False) -> Policy:
    """``"scripted"``, ``"random"``, a shipped policy (``"pretrained"``, ``"pretrained:<name>"``,
    :mod:`invland_lib.learn.pretrained`) or a path to a trained ``policy.zip``: SAC's becomes the
    numpy :class:`SACPolicy`, another SB3 algorithm's (TD3, PPO) an :class:`SB3Policy`."""
    if str(spec) == "scripted":
        return ScriptedPolicy()
    if str(spec) == "random":
        return RandomPolicy()
    path = Path(resolve_policy_spec(spec))
    if not path.exists():
        raise FileNotFoundError(f"policy not found: {path} (or use 'pretrained', 'scripted' or 'random')")
    algo = sb3_algo(path) if zipfile.is_zipfile(path) else "sac"  # not a zip: SACPolicy.load says so
    if algo != "sac":
        if stochastic:
            raise ValueError(f"{path} is a {algo.upper()} model: it acts on its mean only")
        return SB3Policy(str(path), algo)
    return SACPolicy.load(path, stochastic=stochastic)


def policy_sha256(spec: str | os.PathLike[str]) -> str:
    """What a result made with policy ``spec`` depends on: the SHA-256 of its ``policy.zip`` (a
    shipped policy's included), or the spec itself for a policy with no file (``"scripted"``)."""
    path = Path(resolve_policy_spec(spec))
    return sha256_file(path) if path.is_file() else str(spec)
