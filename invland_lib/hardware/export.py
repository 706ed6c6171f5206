"""Export a trained SAC actor for on-board use: a self-contained C99 header and an ONNX file.

The deployed policy of the paper is tiny (docs/reference.md §7: network [12, 12], ReLU; actor
3 -> 12 -> 12 -> (2 means, 2 log-stds), "small enough to run on the Crazyflie's MCU"). This
module turns a Stable-Baselines3 SAC checkpoint into

* a C header with the weights as ``static const float`` arrays and two ``static inline``
  functions (only ``<math.h>`` is needed):

  - ``void invland_policy_forward(const float obs[3], float out[4])``: the actor's pre-tanh
    outputs ``{mu_Trg, mu_My, log_std_Trg, log_std_My}`` (log-stds clamped to SB3's
    [-20, 2], as SB3's ``Actor.get_action_dist_params`` does);
  - ``int invland_policy_decide(const float obs[3], float *my_nmm)``: the firmware decision
    with the deterministic (mean) action. Returns 1 when the flip triggers, i.e.
    ``tanh(mu_Trg) >= threshold`` (docs/reference.md §5: authors'
    ``atanh(a_Trg) >= 1.5``, threshold ``tanh(1.5)``) and, when the gate is enabled,
    ``tau <= tau_gate`` (docs/reference.md §5: the authors' firmware also required tau <= 0.4 s).
    ``*my_nmm`` receives ``(tanh(mu_My) + 1) / 2 * my_max_nmm`` (docs/reference.md §5: a_My mapped from
    [-1, 1] to My in [0, 8] N mm);

* an ONNX graph mapping ``obs`` (batch, 3) to ``out`` (batch, 4) with the same four numbers.

Observation order is (tau [s], theta_x [1/s], D_ceil [m]) (docs/reference.md §4; there is
no observation normalisation. Units are SI except where a name says otherwise (``my_nmm``).
"""

from __future__ import annotations

import math
import os
import re
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import jinja2
import numpy as np

from invland_lib.envs.landing_env import TRIGGER_THRESHOLD
from invland_lib.extras import require
from invland_lib.learn.actor import (
    LOG_STD_MAX,
    LOG_STD_MIN,
    actor_weights,
    layer_sizes,
    load_sac,
)
from invland_lib.provenance import atomic_path, provenance, sha256_file

#: docs/reference.md §5: the authors trigger when atanh(a_Trg) >= 1.5.
DEFAULT_TRIGGER_THRESHOLD: float = TRIGGER_THRESHOLD  # tanh(1.5) = 0.9051482536448664
#: docs/reference.md §5: the authors' firmware also required tau <= 0.4 s.
DEFAULT_TAU_GATE_S: float = 0.4
#: docs/reference.md §2: flip moment My in [0, 8] N mm.
DEFAULT_MY_MAX_NMM: float = 8.0

DEFAULT_ONNX_OPSET: int = 17

__all__ = [
    "DEFAULT_MY_MAX_NMM",
    "DEFAULT_TAU_GATE_S",
    "DEFAULT_TRIGGER_THRESHOLD",
    "actor_weights",
    "export_policy",
    "load_sac",
    "write_c_header",
    "write_onnx",
]


# --------------------------------------------------------------------------------------------
# Atomic writes and provenance
# --------------------------------------------------------------------------------------------


def default_provenance(checkpoint_path: str | os.PathLike[str] | None = None) -> dict[str, str]:
    """Source checkpoint (+ sha256), git commit, code digest, UTC date and library versions, as strings."""
    record = provenance()
    prov: dict[str, str] = {}
    if checkpoint_path is not None:
        p = Path(checkpoint_path)
        prov["source_checkpoint"] = str(p)
        if p.is_file():
            prov["source_sha256"] = sha256_file(p)
    prov["git_commit"] = str(record["git_commit"])
    prov["code_digest"] = str(record["code_digest"])
    prov["date_utc"] = record["date_utc"]
    for name in ("invland", "torch", "stable-baselines3", "numpy"):
        prov[f"{name.replace('-', '_')}_version"] = record["versions"][name]
    return prov


def _comment_safe(text: Any) -> str:
    """Make a value safe inside a C block comment (no ``*/``, no newlines)."""
    return re.sub(r"\s+", " ", str(text)).replace("*/", "* /").replace("/*", "/ *")


# --------------------------------------------------------------------------------------------
# C header
# --------------------------------------------------------------------------------------------


def _c_float(x: float) -> str:
    """A C float literal that round-trips float32 exactly (``%.9g``)."""
    v = float(np.float32(x))
    if not math.isfinite(v):
        raise ValueError(f"cannot write non-finite value {v} as a C literal")
    s = f"{v:.9g}"
    if not any(c in s for c in ".eE"):
        s += ".0"
    return s + "f"


def _c_double(x: float) -> str:
    """A C double literal that round-trips exactly (``%.17g``)."""
    v = float(x)
    if not math.isfinite(v):
        raise ValueError(f"cannot write non-finite value {v} as a C literal")
    s = f"{v:.17g}"
    if not any(c in s for c in ".eE"):
        s += ".0"
    return f"({s})" if v < 0 else s


def _c_array(name: str, arr: np.ndarray, shape_doc: str) -> dict[str, Any]:
    """One ``static const float`` array of the header: its name, comment, length and body lines."""
    items = [_c_float(v) for v in np.asarray(arr, dtype=np.float32).ravel()]
    per_line = 6
    body = "\n".join("    " + ", ".join(items[k : k + per_line]) + "," for k in range(0, len(items), per_line))
    return {"name": name, "doc": shape_doc, "n": len(items), "body": body}


#: The header's text (Jinja2, in ``hardware/templates/``); the numbers arrive formatted.
HEADER_TEMPLATE = "invland_policy.h.j2"


def _template(name: str) -> jinja2.Template:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("invland_lib.hardware", "templates"),
        keep_trailing_newline=True,
        undefined=jinja2.StrictUndefined,
        autoescape=False,  # C source, not HTML
    )
    return env.get_template(name)


def write_c_header(
    weights: Mapping[str, np.ndarray],
    path: str | os.PathLike[str],
    threshold: float = DEFAULT_TRIGGER_THRESHOLD,
    tau_gate_s: float | None = DEFAULT_TAU_GATE_S,
    my_max_nmm: float = DEFAULT_MY_MAX_NMM,
    provenance: Mapping[str, Any] | None = None,
) -> Path:
    """Write a self-contained C99 header implementing the actor and the trigger decision.

    ``weights`` is :func:`actor_weights`' output (any layer sizes; the generator reads them from
    the arrays). ``threshold`` applies to the squashed trigger action, tanh(mu_Trg) (docs/reference.md §5
    "Policy and actions": tanh(1.5) by default). ``tau_gate_s``: the firmware's additional
    ``tau <= tau_gate_s`` condition (0.4 s, docs/reference.md §5); ``None`` or ``<= 0`` disables it.
    ``my_max_nmm``: top of the My range in N mm (docs/reference.md §5: 8). ``provenance`` entries go into a
    comment block at the top. The file is written atomically. Returns the path.

    Generated API (all ``static inline``, only ``<math.h>``)::

        void invland_policy_forward(const float obs[INVLAND_POLICY_N_OBS],
                                    float out[INVLAND_POLICY_N_OUT]);
        int  invland_policy_decide(const float obs[INVLAND_POLICY_N_OBS], float *my_nmm);
    """
    path = Path(path)
    sizes = layer_sizes(weights)
    n_obs, hidden, n_act = sizes[0], sizes[1:-1], sizes[-1]
    if n_act < 2:
        raise ValueError(f"need at least 2 action heads (a_Trg, a_My), got {n_act}")
    if not (0.0 < float(threshold) < 1.0):
        raise ValueError(f"threshold must lie in (0, 1) (it applies to tanh(mu_Trg)), got {threshold}")
    if not (math.isfinite(my_max_nmm) and my_max_nmm > 0):
        raise ValueError(f"my_max_nmm must be positive, got {my_max_nmm}")
    gate_on = tau_gate_s is not None and float(tau_gate_s) > 0.0
    gate_val = float(tau_gate_s) if gate_on else 0.0
    n_out = 2 * n_act
    max_width = max((n_obs, *hidden))
    n_hidden = len(hidden)

    prov = dict(provenance) if provenance is not None else {}
    prov_lines = "\n".join(f" *   {_comment_safe(k)}: {_comment_safe(v)}" for k, v in prov.items())
    arrays = []
    for i in range(1, n_hidden + 1):
        W = np.asarray(weights[f"W{i}"])
        arrays.append(_c_array(f"INVLAND_POLICY_W{i}", W, f"hidden layer {i} weight [{W.shape[0]}][{W.shape[1]}]"))
        arrays.append(_c_array(f"INVLAND_POLICY_B{i}", weights[f"b{i}"], f"hidden layer {i} bias [{W.shape[0]}]"))
    for key, cname, doc in (("mu", "MU", "mean head"), ("logstd", "LOGSTD", "log-std head")):
        W = np.asarray(weights[f"W_{key}"])
        arrays.append(_c_array(f"INVLAND_POLICY_W_{cname}", W, f"{doc} weight [{W.shape[0]}][{W.shape[1]}]"))
        arrays.append(_c_array(f"INVLAND_POLICY_B_{cname}", weights[f"b_{key}"], f"{doc} bias [{W.shape[0]}]"))

    # Forward pass, unrolled over layers (sizes from the weights), loops inside each layer.
    calls = []
    src, dst = "x0", "x1"
    width_in = n_obs
    for i in range(1, n_hidden + 1):
        calls.append(
            f"    invland_policy__dense(INVLAND_POLICY_W{i}, INVLAND_POLICY_B{i}, {src}, {dst}, "
            f"{hidden[i - 1]}, {width_in}, 1);"
        )
        width_in = hidden[i - 1]
        src, dst = dst, src
    calls.append(
        f"    invland_policy__dense(INVLAND_POLICY_W_MU, INVLAND_POLICY_B_MU, {src}, out, {n_act}, {width_in}, 0);"
    )
    calls.append(
        f"    invland_policy__dense(INVLAND_POLICY_W_LOGSTD, INVLAND_POLICY_B_LOGSTD, {src}, out + {n_act}, "
        f"{n_act}, {width_in}, 0);"
    )
    text = _template(HEADER_TEMPLATE).render(
        prov_lines=prov_lines or " *   (none given)",
        arch=" -> ".join(map(str, sizes[:-1])) + f" -> ({n_act} means, {n_act} log-stds)",
        log_std_min_g=f"{LOG_STD_MIN:g}",
        log_std_max_g=f"{LOG_STD_MAX:g}",
        gate_on=gate_on,
        threshold_repr=repr(float(threshold)),
        gate_repr=repr(gate_val),
        my_max_repr=repr(float(my_max_nmm)),
        n_obs=n_obs,
        n_act=n_act,
        n_out=n_out,
        n_hidden=n_hidden,
        max_width=max_width,
        threshold_c=_c_double(threshold),
        gate_c=_c_double(gate_val),
        my_max_c=_c_float(my_max_nmm),
        log_std_min_c=_c_float(LOG_STD_MIN),
        log_std_max_c=_c_float(LOG_STD_MAX),
        arrays=arrays,
        calls="\n".join(calls),
    )
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="ascii")
    return path


# --------------------------------------------------------------------------------------------
# ONNX
# --------------------------------------------------------------------------------------------


def _torch_module_from_weights(weights: Mapping[str, np.ndarray]) -> Any:
    """A float32 torch module obs (batch, n_obs) -> (batch, 2 n_act) = [mu..., log_std...]."""
    import torch

    sizes = layer_sizes(weights)
    n_hidden = len(sizes) - 2

    class _ActorExport(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            mods: list[torch.nn.Module] = []
            for i in range(1, n_hidden + 1):
                W = torch.as_tensor(np.asarray(weights[f"W{i}"], dtype=np.float32))
                lin = torch.nn.Linear(W.shape[1], W.shape[0])
                with torch.no_grad():
                    lin.weight.copy_(W)
                    lin.bias.copy_(torch.as_tensor(np.asarray(weights[f"b{i}"], dtype=np.float32)))
                mods += [lin, torch.nn.ReLU()]
            self.latent_pi = torch.nn.Sequential(*mods)
            heads = []
            for key in ("mu", "logstd"):
                W = torch.as_tensor(np.asarray(weights[f"W_{key}"], dtype=np.float32))
                lin = torch.nn.Linear(W.shape[1], W.shape[0])
                with torch.no_grad():
                    lin.weight.copy_(W)
                    lin.bias.copy_(torch.as_tensor(np.asarray(weights[f"b_{key}"], dtype=np.float32)))
                heads.append(lin)
            self.mu, self.log_std = heads

        def forward(self, obs: torch.Tensor) -> torch.Tensor:
            h = self.latent_pi(obs)
            log_std = torch.clamp(self.log_std(h), LOG_STD_MIN, LOG_STD_MAX)
            return torch.cat([self.mu(h), log_std], dim=-1)

    return _ActorExport().eval()


def write_onnx(
    model_or_policy: Any,
    path: str | os.PathLike[str],
    *,
    opset: int = DEFAULT_ONNX_OPSET,
    provenance: Mapping[str, Any] | None = None,
    check_arch: bool = True,
) -> Path:
    """Export the actor to ONNX: input ``obs`` (batch, 3) float32 -> output ``out`` (batch, 4).

    ``out`` = [mu_Trg, mu_My, log_std_Trg, log_std_My] (pre-tanh, log-stds clamped like SB3),
    matching ``invland_policy_forward`` in the C header (docs/reference.md §7: actor 3 -> 12 ->
    12 -> (2, 2)). ``model_or_policy``: anything :func:`actor_weights` takes, or its output dict.
    Uses the TorchScript exporter (``dynamo=False``; the dynamo exporter needs onnxscript), a
    dynamic batch axis, and the given opset. Provenance goes into the model's metadata_props.
    Written atomically; returns the path.
    """
    import torch

    onnx = require("onnx", "the ONNX export")
    path = Path(path)
    if isinstance(model_or_policy, Mapping):
        weights = {k: np.asarray(v, dtype=np.float32) for k, v in model_or_policy.items()}
    else:
        weights = actor_weights(model_or_policy, check_arch=check_arch)
    n_obs = layer_sizes(weights)[0]
    module = _torch_module_from_weights(weights)
    dummy = torch.zeros(1, n_obs, dtype=torch.float32)
    with atomic_path(path) as tmp:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            torch.onnx.export(
                module,
                (dummy,),
                str(tmp),
                input_names=["obs"],
                output_names=["out"],
                dynamic_axes={"obs": {0: "batch"}, "out": {0: "batch"}},
                opset_version=opset,
                dynamo=False,
            )
        proto = onnx.load(str(tmp))
        proto.doc_string = (
            "invland SAC actor: obs (batch, 3) = (tau [s], theta_x [1/s], D_ceil [m]) -> out (batch, 4) "
            "= (mu_Trg, mu_My, log_std_Trg, log_std_My), pre-tanh"
        )
        for k, v in (provenance or {}).items():
            entry = proto.metadata_props.add()
            entry.key, entry.value = str(k), str(v)
        onnx.checker.check_model(proto)
        onnx.save(proto, str(tmp))
    return path


# --------------------------------------------------------------------------------------------
# One-call export
# --------------------------------------------------------------------------------------------


def export_policy(
    checkpoint_path: str | os.PathLike[str],
    out_dir: str | os.PathLike[str],
    *,
    stem: str = "invland_policy",
    threshold: float = DEFAULT_TRIGGER_THRESHOLD,
    tau_gate_s: float | None = DEFAULT_TAU_GATE_S,
    my_max_nmm: float = DEFAULT_MY_MAX_NMM,
    provenance: Mapping[str, Any] | None = None,
    opset: int = DEFAULT_ONNX_OPSET,
) -> dict[str, Path]:
    """Export a SAC checkpoint to ``<out_dir>/<stem>.h`` and ``<out_dir>/<stem>.onnx``.

    Loads the checkpoint once (errors as in :func:`load_sac`), checks the architecture (docs/reference.md §7
    "Training"), and writes both files atomically. ``provenance`` entries are added to (and
    override) :func:`default_provenance` (checkpoint path and sha256, git commit, UTC date,
    versions); the decision parameters are recorded as well. Returns
    ``{"c_header": Path, "onnx": Path}``.
    """
    ckpt = Path(checkpoint_path)
    model = load_sac(ckpt)
    weights = actor_weights(model)
    prov: dict[str, Any] = default_provenance(ckpt)
    prov.update(
        {
            "trigger_threshold": repr(float(threshold)),
            "tau_gate_s": "disabled" if tau_gate_s is None or float(tau_gate_s) <= 0 else repr(float(tau_gate_s)),
            "my_max_nmm": repr(float(my_max_nmm)),
        }
    )
    if provenance:
        prov.update(provenance)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    header = write_c_header(
        weights,
        out / f"{stem}.h",
        threshold=threshold,
        tau_gate_s=tau_gate_s,
        my_max_nmm=my_max_nmm,
        provenance=prov,
    )
    onnx_path = write_onnx(weights, out / f"{stem}.onnx", opset=opset, provenance=prov)
    return {"c_header": header, "onnx": onnx_path}
