"""Headless rendering: a backend is found (or the skip says why), frames show the scene and the
robot, and a clip is a readable multi-frame GIF. Everything runs at small sizes (< 30 s)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from invland_lib.sim import render
from invland_lib.sim.render import RenderUnavailable
from invland_lib.sim.simulator import LandingSim

pytestmark = pytest.mark.render

W, H = 160, 120


@pytest.fixture(scope="module")
def backend() -> str:
    try:
        return render.setup_gl()
    except RenderUnavailable as err:
        pytest.skip(str(err))  # the message says what was tried and what to install


@pytest.fixture()
def sim_mid_flight() -> LandingSim:
    """The scripted landing 0.3 s after launch: flipping, some way below the ceiling."""
    sim = LandingSim()
    render._state_at(sim, 0.3, 2.5, 60.0, 0.24, 8.0)
    assert sim.triggered and not sim.done
    return sim


def test_unavailable_message_names_backends_and_packages() -> None:
    # Needs no GL: the text a user sees when nothing works.
    msg = render.unavailable_message({"egl": "EGL_NOT_INITIALIZED", "osmesa": "libOSMesa.so not found"})
    for part in ("egl", "osmesa", "EGL_NOT_INITIALIZED", "libegl1", "libegl-mesa0", "libgl1-mesa-dri", "libosmesa6"):
        assert part in msg


def test_setup_gl_is_cached_and_matches_environment(backend: str) -> None:
    import os

    assert render.setup_gl() == backend
    assert os.environ["MUJOCO_GL"] == backend
    if backend in ("egl", "osmesa"):
        assert os.environ["PYOPENGL_PLATFORM"] == backend


def test_frame_shape_and_not_blank(backend: str, sim_mid_flight: LandingSim) -> None:
    img = render.render_frame(sim_mid_flight, W, H)
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    assert img.std() > 10.0, "frame is (nearly) uniform"
    assert 10.0 < img.mean() < 245.0, f"frame too dark or too bright (mean {img.mean():.1f})"
    # The ceiling shows at the top of the side view: the top rows differ from the backdrop.
    assert abs(float(img[: H // 10].mean()) - float(img[H // 2 :].mean())) > 10.0


def test_robot_is_visible(backend: str, sim_mid_flight: LandingSim) -> None:
    import mujoco

    sim = sim_mid_flight
    fixed = render.tracking_camera(sim)  # freeze the pose so that only the robot moves
    with_robot = render.render_frame(sim, W, H, camera=fixed).astype(int)
    sim.data.qpos[0] += 3.0  # carry the robot far out of the view
    mujoco.mj_forward(sim.model, sim.data)
    without = render.render_frame(sim, W, H, camera=fixed).astype(int)
    changed = np.abs(with_robot - without).sum(axis=2) > 30
    assert changed.mean() > 0.003, "moving the robot away barely changed the frame"
    # ... and what changed is near the centre of the frame, where the camera aims.
    rows, cols = np.nonzero(changed)
    assert abs(cols.mean() - W / 2) < W / 4 and abs(rows.mean() - H / 2) < H / 3


def test_frame_does_not_leak_visual_settings(backend: str, sim_mid_flight: LandingSim) -> None:
    vis = sim_mid_flight.model.vis
    before = (vis.headlight.active, vis.headlight.ambient.copy(), vis.global_.offwidth)
    render.render_frame(sim_mid_flight, 700, 60)  # wider than the model's 640 px buffer
    assert (vis.headlight.active, vis.global_.offwidth) == (before[0], before[2])
    np.testing.assert_array_equal(vis.headlight.ambient, before[1])


def test_camera_rejects_unknown_keys(backend: str, sim_mid_flight: LandingSim) -> None:
    with pytest.raises(ValueError, match="unknown camera keys"):
        render.render_frame(sim_mid_flight, W, H, camera={"zoom": 2})


def test_tiny_clip_is_a_gif_with_frames(backend: str, tmp_path: Path) -> None:
    import imageio.v3 as iio

    sim = LandingSim()
    out = render.render_landing_clip(tmp_path / "clip.gif", width=64, height=48, fps=10, slowmo=1.0, sim=sim)
    assert out == tmp_path / "clip.gif" and out.exists()
    frames = iio.imread(out, index=None)
    assert frames.ndim == 4 and frames.shape[0] > 1 and frames.shape[1:3] == (48, 64)
    # One frame per 0.1 s of sim time plus the end state; the run is the scripted one.
    assert frames.shape[0] == pytest.approx(sim.outcome.t_end_s / 0.1 + 1, abs=1.5)
    assert sim.outcome.triggered
    assert not frames[0].std() < 1.0 and not np.array_equal(frames[0], frames[-1])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["clip.gif"], "temporary file left behind"


def test_clip_rejects_unknown_suffix(backend: str, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=".gif or .mp4"):
        render.render_landing_clip(tmp_path / "clip.avi", width=64, height=48)
