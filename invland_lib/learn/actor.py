"""The SAC actor outside torch: read its weights from an SB3 checkpoint, run it in numpy.

This is the one inference implementation of the bundle. :class:`~invland_lib.learn.policies.SACPolicy`,
the C/ONNX export, the policy-region figure and the equivalence tests all call :func:`actor_heads`.

The network is the paper's (docs/reference.md §7): 3 -> 12 -> 12 -> (2 means, 2 log-stds), ReLU,
with SB3's clamp of the log-std head to [-20, 2]. Observation order (tau [s], theta_x [1/s],
D_ceil [m]); no observation normalisation.
"""

from __future__ import annotations

import os
import warnings
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: docs/reference.md §7: actor 3 -> 12 -> 12 -> (2 means, 2 log-stds), ReLU.
EXPECTED_N_OBS: int = 3
EXPECTED_HIDDEN: tuple[int, ...] = (12, 12)
EXPECTED_N_ACT: int = 2

#: Clamp SB3's SAC actor applies to its log-std head (stable_baselines3.sac.policies).
LOG_STD_MIN: float = -20.0
LOG_STD_MAX: float = 2.0


def load_sac(checkpoint_path: str | os.PathLike[str]) -> Any:
    """Load an SB3 SAC checkpoint (.zip) on the CPU.

    Raises ``FileNotFoundError`` (naming the path) when it does not exist and ``ValueError``
    ("checkpoint is corrupt ...") when it is not a loadable SB3 SAC zip.
    """
    from stable_baselines3 import SAC

    path = Path(checkpoint_path)
    if not path.is_file():
        raise FileNotFoundError(f"SAC checkpoint not found: {path}")
    if not zipfile.is_zipfile(path):
        raise ValueError(f"checkpoint is corrupt: {path} is not a zip archive (expected an SB3 .zip)")
    # The learning-rate schedules are pickled callables that may not unpickle elsewhere; the
    # actor does not need them.
    custom_objects = {"learning_rate": 0.0, "lr_schedule": lambda _progress: 0.0}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return SAC.load(path, device="cpu", custom_objects=custom_objects)
    except Exception as exc:  # SB3 raises many types for broken archives
        raise ValueError(
            f"checkpoint is corrupt: {path} could not be loaded as an SB3 SAC model ({type(exc).__name__}: {exc})"
        ) from exc


def _resolve_actor(model_or_policy: Any) -> Any:
    """Return the SB3 SAC ``Actor`` of a SAC model, SACPolicy, Actor or checkpoint path."""
    obj = model_or_policy
    if isinstance(obj, (str, os.PathLike)):
        obj = load_sac(obj)
    if hasattr(obj, "policy") and hasattr(obj.policy, "actor"):
        obj = obj.policy
    if hasattr(obj, "actor") and hasattr(obj.actor, "latent_pi"):
        obj = obj.actor
    if not (hasattr(obj, "latent_pi") and hasattr(obj, "mu") and hasattr(obj, "log_std")):
        raise TypeError(
            "expected an SB3 SAC model, SACPolicy, SAC Actor or a path to a SAC .zip, "
            f"got {type(model_or_policy).__name__}"
        )
    return obj


def _check_spaces(actor: Any) -> None:
    """Check the actor's spaces against docs/reference.md §4-§5 (obs (3,), action Box[-1, 1]^2)."""
    import gymnasium as gym

    obs_space = getattr(actor, "observation_space", None)
    act_space = getattr(actor, "action_space", None)
    if obs_space is not None and tuple(obs_space.shape) != (EXPECTED_N_OBS,):
        raise ValueError(
            f"architecture mismatch: observation space shape {tuple(obs_space.shape)}, "
            f"expected ({EXPECTED_N_OBS},) = (tau, theta_x, D_ceil)"
        )
    if act_space is not None:
        if not isinstance(act_space, gym.spaces.Box) or tuple(act_space.shape) != (EXPECTED_N_ACT,):
            raise ValueError(f"architecture mismatch: action space {act_space}, expected Box[-1, 1]^{EXPECTED_N_ACT}")
        if not (np.allclose(act_space.low, -1.0) and np.allclose(act_space.high, 1.0)):
            raise ValueError(
                f"architecture mismatch: action bounds low={act_space.low}, high={act_space.high}; "
                "expected [-1, 1] (the exported mapping assumes unscaled actions)"
            )


def actor_weights(model_or_policy: Any, *, check_arch: bool = True) -> dict[str, np.ndarray]:
    """Extract the SAC actor's weights as float32 numpy arrays.

    Accepts a ``stable_baselines3.SAC`` instance, its ``SACPolicy``, its ``Actor``, or a path to
    a saved ``.zip`` (see :func:`load_sac` for the errors). Returns keys ``W1, b1, W2, b2, ...``
    (one pair per hidden layer, weight shape (out, in) as in ``torch.nn.Linear``) and
    ``W_mu, b_mu, W_logstd, b_logstd``.

    With ``check_arch`` (default) the network must be the one of docs/reference.md §7: 3 -> 12 -> 12 ->
    (2 means, 2 log-stds) with ReLU, no gSDE, flatten features; otherwise ``ValueError`` names
    the mismatch. Layer structure (Linear/ReLU alternation, no gSDE) is always checked.
    """
    import torch
    from stable_baselines3.common.torch_layers import FlattenExtractor

    actor = _resolve_actor(model_or_policy)
    if getattr(actor, "use_sde", False):
        raise ValueError("architecture mismatch: actor uses gSDE (use_sde=True); expected plain SAC")
    fe = getattr(actor, "features_extractor", None)
    if fe is not None and not isinstance(fe, FlattenExtractor):
        raise ValueError(f"architecture mismatch: features extractor {type(fe).__name__}, expected FlattenExtractor")

    layers = list(actor.latent_pi)
    if len(layers) % 2 != 0 or len(layers) == 0:
        raise ValueError(f"architecture mismatch: latent_pi has {len(layers)} modules, expected Linear/ReLU pairs")
    weights: dict[str, np.ndarray] = {}
    for k in range(0, len(layers), 2):
        lin, act = layers[k], layers[k + 1]
        if not isinstance(lin, torch.nn.Linear):
            raise ValueError(f"architecture mismatch: latent_pi[{k}] is {type(lin).__name__}, expected Linear")
        if not isinstance(act, torch.nn.ReLU):
            raise ValueError(f"architecture mismatch: latent_pi[{k + 1}] is {type(act).__name__}, expected ReLU")
        i = k // 2 + 1
        weights[f"W{i}"] = lin.weight.detach().cpu().numpy().astype(np.float32).copy()
        weights[f"b{i}"] = lin.bias.detach().cpu().numpy().astype(np.float32).copy()
    for head, key in ((actor.mu, "mu"), (actor.log_std, "logstd")):
        if not isinstance(head, torch.nn.Linear):
            raise ValueError(f"architecture mismatch: actor.{key} is {type(head).__name__}, expected Linear")
        weights[f"W_{key}"] = head.weight.detach().cpu().numpy().astype(np.float32).copy()
        weights[f"b_{key}"] = head.bias.detach().cpu().numpy().astype(np.float32).copy()

    sizes = layer_sizes(weights)  # validates chaining
    if check_arch:
        expected = (EXPECTED_N_OBS, *EXPECTED_HIDDEN, EXPECTED_N_ACT)
        if sizes != expected:
            raise ValueError(
                "architecture mismatch: actor is "
                + " -> ".join(map(str, sizes[:-1]))
                + f" -> ({sizes[-1]}, {sizes[-1]}), expected "
                + " -> ".join(map(str, expected[:-1]))
                + f" -> ({expected[-1]}, {expected[-1]}) (docs/reference.md §7: net_arch [12, 12])"
            )
        _check_spaces(actor)
    for name, arr in weights.items():
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"actor weight {name} contains non-finite values")
    return weights


def n_hidden(weights: Mapping[str, np.ndarray]) -> int:
    n = 0
    while f"W{n + 1}" in weights:
        n += 1
    if n == 0:
        raise ValueError("weights have no hidden layers (expected keys W1, b1, ...)")
    return n


def layer_sizes(weights: Mapping[str, np.ndarray]) -> tuple[int, ...]:
    """(n_obs, hidden..., n_act) read from the weights; checks shapes chain together."""
    n_layers = n_hidden(weights)
    sizes = [int(np.asarray(weights["W1"]).shape[1])]
    for i in range(1, n_layers + 1):
        W, b = np.asarray(weights[f"W{i}"]), np.asarray(weights[f"b{i}"])
        if W.ndim != 2 or W.shape[1] != sizes[-1] or b.shape != (W.shape[0],):
            raise ValueError(f"weight shapes do not chain at layer {i}: W{i} {W.shape}, b{i} {b.shape}")
        sizes.append(int(W.shape[0]))
    for key in ("mu", "logstd"):
        W, b = np.asarray(weights[f"W_{key}"]), np.asarray(weights[f"b_{key}"])
        if W.ndim != 2 or W.shape[1] != sizes[-1] or b.shape != (W.shape[0],):
            raise ValueError(f"weight shapes do not chain at head {key}: W {W.shape}, b {b.shape}")
    n_act = int(np.asarray(weights["W_mu"]).shape[0])
    if np.asarray(weights["W_logstd"]).shape[0] != n_act:
        raise ValueError("mean and log-std heads have different sizes")
    return (*sizes, n_act)


def actor_layers(weights: Mapping[str, np.ndarray]) -> tuple[list[tuple[np.ndarray, np.ndarray]], tuple, tuple]:
    """(hidden layers, mean head, log-std head) of ``weights`` as float64 (W, b) pairs."""
    layer_sizes(weights)  # validates the keys and that the shapes chain
    w = {k: np.asarray(v, dtype=np.float64) for k, v in weights.items()}
    hidden = [(w[f"W{i}"], w[f"b{i}"]) for i in range(1, n_hidden(w) + 1)]
    return hidden, (w["W_mu"], w["b_mu"]), (w["W_logstd"], w["b_logstd"])


def actor_heads(
    layers: tuple[list[tuple[np.ndarray, np.ndarray]], tuple, tuple], obs: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pre-tanh means and clamped log-stds of (a_Trg, a_My) for one obs (3,) or a batch (n, 3).

    ``layers`` is what :func:`actor_layers` returns. float64 throughout: the float32 C and ONNX
    exports are checked against it.
    """
    hidden, (W_mu, b_mu), (W_ls, b_ls) = layers
    h = np.asarray(obs, dtype=np.float64)
    for W, b in hidden:
        h = np.maximum(h @ W.T + b, 0.0)
    # np.minimum/np.maximum: np.clip's result, without its dispatch cost at every decision
    return h @ W_mu.T + b_mu, np.minimum(np.maximum(h @ W_ls.T + b_ls, LOG_STD_MIN), LOG_STD_MAX)
