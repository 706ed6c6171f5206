"""The one SAC kernel (invland_lib/learn/sac_kernel.py) trains what the two kernels it replaced
trained, bit for bit: FastSAC (K = 1, two settings) and a BatchedSAC batch of 2 seeds, from
fixed seeds, leave every parameter, Adam moment and step count, ``log_ent_coef``, the replay
buffer's actions and the ``train/*`` logger values as a record made with the old kernels
(the SHA-256 of each array in tests/data/sac_kernel_reference.json; 1,000 env steps, about
40 episodes and 900 updates per run).

The record holds for the machine and library versions it was made with (BLAS and torch pick
their kernels by CPU); elsewhere the test is skipped and says why. Regenerate it only for a
deliberate change of the training maths: ``python tests/learn/test_sac_kernel.py --write``.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest
import torch as th
from sac_reference import AUTHORS, TinyEnv, all_tensors

from invland_lib.learn.batched_sac import BatchedSAC, Member, SeedStreams
from invland_lib.learn.fast_sac import FastSAC
from invland_lib.provenance import host_record, package_versions

REFERENCE = Path(__file__).resolve().parents[1] / "data" / "sac_kernel_reference.json"
STEPS = 1000
SETTINGS = {
    "authors": AUTHORS,
    "fixed-ent-coef-3-critics-tanh": dict(
        AUTHORS, ent_coef=0.1, tau=0.02, policy_kwargs=dict(net_arch=[16, 8], n_critics=3, activation_fn=th.nn.Tanh)
    ),
}


def _state(model, prefix: str, out: dict[str, np.ndarray]) -> None:
    for k, v in all_tensors(model).items():
        out[f"{prefix}/{k}"] = v.numpy()
    out[f"{prefix}/actions"] = model.replay_buffer.actions[: model.replay_buffer.pos].copy()


def record() -> dict[str, np.ndarray]:
    """Every number the runs end with, by name."""
    out: dict[str, np.ndarray] = {}
    old = th.get_num_threads()
    th.set_num_threads(1)
    try:
        for name, kw in SETTINGS.items():
            single = FastSAC("MlpPolicy", TinyEnv(), seed=21, **kw).learn(STEPS)
            assert single.fast_path_reason() is None
            _state(single, f"{name}/single", out)
            for key, value in single.logger.name_to_value.items():
                out[f"{name}/single/log/{key}"] = np.asarray(value)
            if name != "authors":  # BatchedSAC is FastSAC, bit for bit, in tests/learn/test_batched_sac.py
                continue
            members = []
            for s in (22, 23):
                members.append(Member(FastSAC("MlpPolicy", TinyEnv(), seed=s, **kw), SeedStreams.from_global()))
            BatchedSAC(members).learn(STEPS)
            for s, mem in zip((22, 23), members):
                _state(mem.model, f"{name}/batched{s}", out)
    finally:
        th.set_num_threads(old)
    return out


def _digests(arrays: dict[str, np.ndarray]) -> dict[str, str]:
    return {k: hashlib.sha256(f"{v.dtype}{v.shape}".encode() + v.tobytes()).hexdigest()[:16] for k, v in arrays.items()}


def _machine() -> dict:
    versions = package_versions()
    return {**host_record(), **{k: versions.get(k) for k in ("numpy", "torch", "stable-baselines3")}}


def test_the_kernel_trains_what_the_old_kernels_trained():
    ref = json.loads(REFERENCE.read_text())
    made_on = ref["machine"]
    here = _machine()
    if made_on != here:
        differ = sorted(k for k in made_on.keys() | here.keys() if made_on.get(k) != here.get(k))
        pytest.skip(f"the record was made on another machine or library version ({', '.join(differ)} differ)")
    arrays = record()
    assert arrays["authors/single/log/train/n_updates"] == STEPS - 100  # learning_starts 100: it trained
    got, want = _digests(arrays), ref["sha256"]
    assert got.keys() == want.keys()
    differ = [k for k in want if got[k] != want[k]]
    assert not differ, f"{len(differ)} of {len(want)} arrays differ, e.g. {differ[:3]}"


if __name__ == "__main__" and sys.argv[1:] == ["--write"]:
    REFERENCE.write_text(json.dumps({"machine": _machine(), "sha256": _digests(record())}, indent=1, sort_keys=True))
    print(f"wrote {REFERENCE}")
