"""Tests for invland_lib.hardware.export: C header and ONNX against the SB3 SAC actor."""

from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from invland_lib.hardware import export
from invland_lib.learn.actor import actor_heads, actor_layers

ATOL = 1e-5
N_OBS = 2000
NEAR_THRESHOLD = 1e-5

DRIVER_C = r"""
#include <stdio.h>
#include "invland_policy.h"

int main(int argc, char **argv)
{
    FILE *fin;
    long n, i;
    if (argc != 2) return 2;
    fin = fopen(argv[1], "r");
    if (!fin) return 3;
    if (fscanf(fin, "%ld", &n) != 1) return 4;
    for (i = 0; i < n; ++i) {
        float obs[INVLAND_POLICY_N_OBS], out[INVLAND_POLICY_N_OUT], my = -1.0f;
        int k, trig;
        for (k = 0; k < INVLAND_POLICY_N_OBS; ++k) {
            if (fscanf(fin, "%f", &obs[k]) != 1) return 5;
        }
        invland_policy_forward(obs, out);
        trig = invland_policy_decide(obs, &my);
        for (k = 0; k < INVLAND_POLICY_N_OUT; ++k) printf("%.9g ", out[k]);
        printf("%d %.9g\n", trig, my);
    }
    fclose(fin);
    return 0;
}
"""


class _TinyEnv(gym.Env):
    """Box obs (3,), Box[-1, 1]^2 actions; only the spaces matter for building SAC."""

    def __init__(self) -> None:
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(3, dtype=np.float32), {}

    def step(self, action):
        return np.zeros(3, dtype=np.float32), 0.0, True, False, {}


def _make_sac(net_arch=(12, 12), seed: int = 0):
    from stable_baselines3 import SAC

    return SAC(
        "MlpPolicy",
        _TinyEnv(),
        policy_kwargs=dict(net_arch=list(net_arch)),
        buffer_size=100,
        seed=seed,
        device="cpu",
    )


def _random_obs(n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    obs = np.column_stack([rng.uniform(0.0, 1.0, n), rng.uniform(-5.0, 15.0, n), rng.uniform(0.0, 2.0, n)])
    return obs.astype(np.float32)


def _torch_outputs(actor, obs: np.ndarray) -> np.ndarray:
    with torch.no_grad():
        mu, log_std, _ = actor.get_action_dist_params(torch.as_tensor(obs))
    return torch.cat([mu, log_std], dim=-1).numpy().astype(np.float64)


def _numpy_outputs(model, obs: np.ndarray) -> np.ndarray:
    """The bundle's one numpy actor (invland_lib.learn.actor), which policies and plots also use."""
    return np.concatenate(actor_heads(actor_layers(export.actor_weights(model)), obs), axis=1)


def test_numpy_actor_is_sb3s(trained, obs):
    """The numpy reference the C and ONNX exports are checked against is SB3's own actor."""
    model, _ = trained
    np.testing.assert_allclose(_numpy_outputs(model, obs), _torch_outputs(model.policy.actor, obs), atol=1e-5)


@pytest.fixture(scope="module")
def obs() -> np.ndarray:
    return _random_obs(N_OBS, seed=123)


@pytest.fixture(scope="module")
def trained(tmp_path_factory, obs):
    """A seeded SAC whose actor weights are scaled so outputs are far from trivial, saved to zip.

    The trigger bias is shifted so about half the sample has tanh(mu_Trg) above the threshold,
    and one log-std head is shifted so about half of it is clamped by SB3's cap so the clamp is exercised.
    """
    model = _make_sac()
    actor = model.policy.actor
    with torch.no_grad():
        for p in actor.parameters():
            p.mul_(2.0)
        ref = _torch_outputs(actor, obs)
        actor.mu.bias[0] += float(math.atanh(export.DEFAULT_TRIGGER_THRESHOLD) - np.median(ref[:, 0]))
        actor.log_std.bias[1] += float(export.LOG_STD_MAX - np.median(ref[:, 3]))
    path = tmp_path_factory.mktemp("ckpt") / "sac_policy.zip"
    model.save(path)
    return model, path


def _reference_decide(ref: np.ndarray, obs: np.ndarray, threshold: float, gate_s: float | None):
    """Independent Python reference of the firmware decision (docs/reference.md §5)."""
    a_trg = np.tanh(ref[:, 0])
    trig = a_trg >= threshold
    if gate_s is not None and gate_s > 0:
        trig &= obs[:, 0].astype(np.float64) <= gate_s
    my_nmm = (np.tanh(ref[:, 1]) + 1.0) / 2.0 * 8.0
    near = np.abs(a_trg - threshold) < NEAR_THRESHOLD
    return trig, my_nmm, near


def _compile_and_run(header: Path, obs: np.ndarray, work: Path) -> np.ndarray:
    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("gcc not found on PATH: cannot compile the exported C header")
    work.mkdir(parents=True, exist_ok=True)
    shutil.copy(header, work / "invland_policy.h")
    (work / "driver.c").write_text(DRIVER_C)
    exe = work / "driver"
    cc = subprocess.run(
        [
            gcc,
            "-O2",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            "-o",
            str(exe),
            str(work / "driver.c"),
            "-lm",
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert cc.returncode == 0, f"gcc failed:\n{cc.stderr}"
    obs_file = work / "obs.txt"
    with open(obs_file, "w") as fh:
        fh.write(f"{len(obs)}\n")
        for row in obs:
            fh.write(" ".join(f"{float(v):.9g}" for v in row) + "\n")
    run = subprocess.run([str(exe), str(obs_file)], capture_output=True, text=True, check=False, timeout=30)
    assert run.returncode == 0, f"driver failed ({run.returncode}): {run.stderr}"
    res = np.loadtxt(run.stdout.splitlines(), dtype=np.float64, ndmin=2)
    assert res.shape == (len(obs), 6)
    return res


def test_actor_weights_shapes(trained):
    model, path = trained
    w = export.actor_weights(model)
    assert {k: v.shape for k, v in w.items()} == {
        "W1": (12, 3),
        "b1": (12,),
        "W2": (12, 12),
        "b2": (12,),
        "W_mu": (2, 12),
        "b_mu": (2,),
        "W_logstd": (2, 12),
        "b_logstd": (2,),
    }
    assert all(v.dtype == np.float32 for v in w.values())
    # Same weights from the saved zip, from the policy and from the actor.
    for src in (path, str(path), model.policy, model.policy.actor):
        w2 = export.actor_weights(src)
        for k in w:
            np.testing.assert_array_equal(w[k], w2[k])


def test_c_header_matches_torch(trained, obs, tmp_path):
    model, path = trained
    paths = export.export_policy(path, tmp_path / "out", provenance={"note": "unit test */ x"})
    header = paths["c_header"]
    assert header == tmp_path / "out" / "invland_policy.h"
    text = header.read_text()
    assert "source_checkpoint" in text and str(path) in text and "git_commit" in text and "code_digest" in text
    assert "unit test * / x" in text  # comment terminator neutralised
    # Only the two outputs remain in the directory (atomic writes leave no temp files).
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["invland_policy.h", "invland_policy.onnx"]

    res = _compile_and_run(header, obs, tmp_path / "c")
    ref = _numpy_outputs(model, obs)
    err = np.abs(res[:, :4] - ref).max()
    print(f"max |C - torch| = {err:.3g}")
    assert err <= ATOL
    assert np.abs(ref[:, :2]).max() > 1.0  # outputs are not trivially small
    assert (ref[:, 3] == export.LOG_STD_MAX).any()  # clamp exercised

    trig_ref, my_ref, near = _reference_decide(ref, obs, export.DEFAULT_TRIGGER_THRESHOLD, 0.4)
    trig_c = res[:, 4].astype(bool)
    keep = ~near
    assert keep.sum() > 0.99 * len(obs)
    np.testing.assert_array_equal(trig_c[keep], trig_ref[keep])
    assert 50 < trig_ref.sum() < len(obs) - 50  # both outcomes occur
    np.testing.assert_allclose(res[:, 5], my_ref, atol=1e-4)
    assert res[:, 5].min() >= 0.0 and res[:, 5].max() <= 8.0
    # The gate matters: some obs would trigger on the head alone but have tau > 0.4.
    assert ((np.tanh(ref[:, 0]) >= export.DEFAULT_TRIGGER_THRESHOLD) & (obs[:, 0] > 0.4)).any()


@pytest.mark.parametrize("gate_s, threshold", [(None, export.DEFAULT_TRIGGER_THRESHOLD), (0.3, 0.5)])
def test_c_header_gate_and_threshold_options(trained, obs, tmp_path, gate_s, threshold):
    model, _ = trained
    header = export.write_c_header(
        export.actor_weights(model), tmp_path / "invland_policy.h", threshold=threshold, tau_gate_s=gate_s
    )
    res = _compile_and_run(header, obs, tmp_path / "c")
    ref = _numpy_outputs(model, obs)
    trig_ref, _, near = _reference_decide(ref, obs, threshold, gate_s)
    np.testing.assert_array_equal(res[~near, 4].astype(bool), trig_ref[~near])


def test_onnx_matches_torch(trained, obs, tmp_path):
    import onnx
    import onnxruntime as ort

    model, path = trained
    onnx_path = export.write_onnx(path, tmp_path / "policy.onnx", provenance={"source": str(path)})
    proto = onnx.load(str(onnx_path))
    onnx.checker.check_model(proto)
    assert {p.key: p.value for p in proto.metadata_props}["source"] == str(path)
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    ref = _numpy_outputs(model, obs)
    out = sess.run(["out"], {"obs": obs})[0]
    assert out.shape == (len(obs), 4)
    err = np.abs(out.astype(np.float64) - ref).max()
    print(f"max |ONNX - torch| = {err:.3g}")
    assert err <= ATOL
    # Dynamic batch axis: a single observation works too.
    one = sess.run(["out"], {"obs": obs[:1]})[0]
    np.testing.assert_allclose(one, out[:1], atol=ATOL)


def test_corrupt_checkpoint_raises(tmp_path):
    bad = tmp_path / "x.zip"
    bad.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(ValueError, match="corrupt"):
        export.actor_weights(bad)
    with pytest.raises(ValueError, match="corrupt"):
        export.export_policy(bad, tmp_path / "out")
    # A valid zip that is not an SB3 checkpoint is also reported as corrupt.
    import zipfile

    notsb3 = tmp_path / "y.zip"
    with zipfile.ZipFile(notsb3, "w") as zf:
        zf.writestr("hello.txt", "not a model")
    with pytest.raises(ValueError, match="corrupt"):
        export.actor_weights(notsb3)


def test_missing_checkpoint_raises(tmp_path):
    missing = tmp_path / "nope" / "missing.zip"
    with pytest.raises(FileNotFoundError, match="missing.zip"):
        export.actor_weights(missing)
    with pytest.raises(FileNotFoundError, match="missing.zip"):
        export.export_policy(missing, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_architecture_mismatch_raises():
    with pytest.raises(ValueError, match=r"architecture mismatch.*3 -> 16 -> 16"):
        export.actor_weights(_make_sac(net_arch=(16, 16)))


def test_c_generator_general_sizes(tmp_path):
    """The generator reads layer sizes from the weights (here 3 -> 5 -> 7 -> 4 -> (2, 2))."""
    rng = np.random.default_rng(1)
    sizes = [3, 5, 7, 4]
    w: dict[str, np.ndarray] = {}
    for i in range(1, len(sizes)):
        w[f"W{i}"] = rng.normal(size=(sizes[i], sizes[i - 1])).astype(np.float32)
        w[f"b{i}"] = rng.normal(size=sizes[i]).astype(np.float32)
    for key in ("mu", "logstd"):
        w[f"W_{key}"] = rng.normal(size=(2, sizes[-1])).astype(np.float32)
        w[f"b_{key}"] = rng.normal(size=2).astype(np.float32)
    header = export.write_c_header(w, tmp_path / "g.h")
    x = _random_obs(200, seed=5)
    res = _compile_and_run(header, x, tmp_path / "c")
    ref = np.concatenate(actor_heads(actor_layers(w), x), axis=1)  # the bundle's one numpy actor
    np.testing.assert_allclose(res[:, :4], ref, atol=1e-4, rtol=1e-5)
