"""Headless rendering of a landing: single frames, slow-motion clips and a still for the README.

Rendering is off the training path; nothing else in the package imports this module.

Backends: MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when ``mujoco`` is first imported,
and PyOpenGL picks its platform from ``PYOPENGL_PLATFORM`` when it is first imported. A backend
that is missing can crash or wedge the process that tries it, so :func:`setup_gl` tries each
candidate in a throw-away subprocess and only then binds the one that worked here. Usage::

    from invland_lib.sim.render import setup_gl, render_frame, render_landing_clip
    setup_gl()                      # "egl" on a machine with Mesa's EGL, else "osmesa"
    img = render_frame(sim)         # uint8 (480, 640, 3), side view of the robot
    render_landing_clip("landing.gif")

or from a shell: ``python -m invland_lib.render frame|clip|robot OUT``.

Why a naive render of the model (model.py) is almost black, and what is done about it here
without changing the model:

* the model has one spotlight, so MuJoCo's headlight ("auto") is off: it is switched on, softly,
  while rendering (``model.vis.headlight``, restored afterwards);
* the free camera's default pose looks down onto the back of the ceiling plane: the camera sits
  beside the flight path looking along +y and slightly up, so the underside of the ceiling shows
  at the top of the frame;
* the background is black: a light backdrop wall is added to the scene (not the model) behind the
  robot so that its thin dark legs stand out; the spotlight's shadows, which fall far from the
  robot and read as a second robot, are switched off.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import textwrap
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from invland_lib.provenance import atomic_path

if TYPE_CHECKING:  # mujoco is imported lazily so that setup_gl can run before it
    import mujoco

    from invland_lib.sim.simulator import LandingSim

BACKENDS = ("egl", "osmesa")  # tried in this order when MUJOCO_GL is not set
# Where each backend comes from on Debian/Ubuntu, for the error message.
DEBIAN_PACKAGES = {
    "egl": "libegl1 libegl-mesa0 libgl1-mesa-dri",
    "osmesa": "libosmesa6",
    "glfw": "a display (X11/Wayland) plus libglfw3",
    "glx": "a display (X11) plus libglx-mesa0",
}
PROBE_TIMEOUT_S = 90.0

# The probe: build a one-geom model, render 16x16 pixels, close. Any failure shows on stderr.
_PROBE_SCRIPT = textwrap.dedent("""
    import mujoco
    m = mujoco.MjModel.from_xml_string(
        '<mujoco><worldbody><light pos="0 0 1"/><geom type="sphere" size=".1"/></worldbody></mujoco>')
    r = mujoco.Renderer(m, 16, 16)
    try:
        r.update_scene(mujoco.MjData(m))
        img = r.render()
        assert img.shape == (16, 16, 3), img.shape
    finally:
        r.close()
    print("ok")
""")


class RenderUnavailable(RuntimeError):
    """No headless OpenGL backend works in this environment (the message says what was tried)."""


_cached: str | RenderUnavailable | None = None  # the bound backend, or why there is none


def _gl_env(backend: str) -> dict[str, str]:
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend in ("egl", "osmesa"):
        env["PYOPENGL_PLATFORM"] = backend
    else:
        env.pop("PYOPENGL_PLATFORM", None)  # glfw/glx: let PyOpenGL pick its default
    return env


def probe_backend(backend: str, timeout_s: float = PROBE_TIMEOUT_S) -> str | None:
    """Try ``backend`` in a fresh interpreter; None if it rendered, else the reason it did not."""
    try:
        proc = subprocess.run(
            [sys.executable, "-c", _PROBE_SCRIPT],
            env=_gl_env(backend),
            capture_output=True,
            text=True,
            timeout=timeout_s,
        )
    except subprocess.TimeoutExpired:
        return f"timed out after {timeout_s:.0f} s"
    if proc.returncode == 0 and proc.stdout.strip().endswith("ok"):
        return None
    lines = [ln.strip() for ln in (proc.stderr or proc.stdout).splitlines() if ln.strip()]
    return lines[-1] if lines else f"exit code {proc.returncode}"


def unavailable_message(failures: dict[str, str]) -> str:
    """The RenderUnavailable text: what was tried, why each failed, what would provide it."""
    tried = "; ".join(f"{b}: {why}" for b, why in failures.items())
    hints = "; ".join(f"{b} needs {DEBIAN_PACKAGES.get(b, 'a working OpenGL driver')}" for b in failures)
    return (
        f"no headless OpenGL backend works (tried {tried}). On Debian/Ubuntu: {hints} "
        f"(e.g. apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri, or libosmesa6 and "
        f"MUJOCO_GL=osmesa)."
    )


def _bind(backend: str) -> None:
    """Make this process use ``backend`` for every mujoco.Renderer created from now on."""
    # Set in os.environ too, so that subprocesses (e.g. vector-env workers) inherit the choice.
    os.environ["MUJOCO_GL"] = backend
    if backend in ("egl", "osmesa"):
        os.environ["PYOPENGL_PLATFORM"] = backend
    if "mujoco" not in sys.modules:
        return  # mujoco will read MUJOCO_GL when it is imported
    # mujoco is usually imported already (sim.py needs it) and has chosen its GL context class
    # from the MUJOCO_GL it saw then (glfw when unset): swap in the chosen backend's class. This
    # is only safe while PyOpenGL has not yet been initialised for another platform.
    from mujoco.rendering.classic import gl_context

    if getattr(gl_context, "_MUJOCO_GL", None) == backend:
        return
    platform = getattr(sys.modules.get("OpenGL.platform"), "PLATFORM", None)
    if platform is not None and backend in ("egl", "osmesa") and backend not in type(platform).__name__.lower():
        raise RenderUnavailable(
            f"PyOpenGL was already initialised for {type(platform).__name__} in this process, so "
            f"MUJOCO_GL={backend} cannot be used; set MUJOCO_GL={backend} and "
            f"PYOPENGL_PLATFORM={backend} before importing mujoco or OpenGL"
        )
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        from mujoco.glfw import GLContext
    gl_context.GLContext = GLContext
    gl_context._MUJOCO_GL = backend


def setup_gl(preferred: str | None = None) -> str:
    """Choose and bind a headless OpenGL backend for mujoco; return its name.

    An existing ``MUJOCO_GL`` is honoured as the only candidate (it is still probed, so a broken
    setting gives a clear error). Otherwise ``preferred`` (if given) is tried first, then "egl",
    then "osmesa"; ``PYOPENGL_PLATFORM`` is set to match. Each candidate is test-rendered in a
    subprocess so that a failing backend cannot poison this process. The result (or the failure)
    is cached: the backend cannot change once a context exists.

    Raises:
        RenderUnavailable: no candidate works; the message lists each attempt, its error and
            the Debian packages that provide it.
    """
    global _cached
    if isinstance(_cached, RenderUnavailable):
        raise _cached
    if isinstance(_cached, str):
        return _cached
    env_choice = os.environ.get("MUJOCO_GL", "").strip().lower()
    if env_choice:
        candidates = [env_choice]
    else:
        first = [preferred.strip().lower()] if preferred else []
        candidates = first + [b for b in BACKENDS if b not in first]
    failures: dict[str, str] = {}
    for backend in candidates:
        reason = probe_backend(backend)
        if reason is None:
            try:
                _bind(backend)
            except RenderUnavailable as err:
                failures[backend] = str(err)
                continue
            _cached = backend
            return backend
        failures[backend] = reason
    if env_choice:
        msg = (
            unavailable_message(failures) + f" MUJOCO_GL={env_choice} was set, so no other backend "
            f"was tried; unset it to try {', '.join(BACKENDS)}."
        )
    else:
        msg = unavailable_message(failures)
    _cached = RenderUnavailable(msg)
    raise _cached


# ------------------------------------------------------------------------------------ the view
# Side view: the camera looks along +y (azimuth 90), so +x (the flight direction) is to the right
# and the x-z plane of the flip faces the camera. A few degrees of upward tilt show the underside
# of the ceiling as a textured band at the top of the frame.
SIDE_AZIMUTH_DEG = 90.0
SIDE_ELEVATION_DEG = 5.0
MIN_DISTANCE_M = 0.5  # closest the tracking camera comes: the robot is ~0.16 m across
ROBOT_HALF_SPAN_M = 0.09  # robot extent around its CoM, for framing
CEILING_HEADROOM_M = 0.09  # how much ceiling (in height at the robot's depth) shows above it
BACKDROP_Y_M = 0.15  # a light wall just behind the robot (scene-only): the ceiling band ends near its depth
BACKDROP_RGBA = (0.78, 0.8, 0.84, 1.0)


def tracking_camera(sim: LandingSim) -> dict[str, Any]:
    """Free-camera pose that frames the robot and the ceiling above it, following the robot.

    The camera looks at the middle of the span from just below the robot to just above the
    ceiling and backs off far enough to fit it, but never closer than MIN_DISTANCE_M, so the
    robot grows in the frame as it nears the ceiling.
    """
    ceiling = sim.world.ceiling_height_m
    x, _, z = sim.data.qpos[0:3]
    fovy = math.radians(float(sim.model.vis.global_.fovy))
    top = ceiling + CEILING_HEADROOM_M
    bottom = min(z - 1.6 * ROBOT_HALF_SPAN_M, ceiling - 2.4 * ROBOT_HALF_SPAN_M)
    span = top - bottom
    distance = max(MIN_DISTANCE_M, span / (2 * math.tan(fovy / 2)) * 1.05)
    # Centre vertically so that the ceiling line sits near the top of the frame at the robot's depth.
    half_h = distance * math.tan(fovy / 2)
    lookat_z = top - half_h
    return {
        "lookat": (float(x), 0.0, float(lookat_z)),
        "distance": float(distance),
        "azimuth": SIDE_AZIMUTH_DEG,
        "elevation": SIDE_ELEVATION_DEG,
    }


CAMERA_KEYS = frozenset({"lookat", "distance", "azimuth", "elevation", "backdrop", "backdrop_y"})


def _make_camera(pose: dict[str, Any]) -> mujoco.MjvCamera:
    import mujoco

    unknown = set(pose) - CAMERA_KEYS
    if unknown:
        raise ValueError(f"unknown camera keys {sorted(unknown)}; use {sorted(CAMERA_KEYS)}")
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = np.asarray(pose["lookat"], dtype=float)
    cam.distance = float(pose["distance"])
    cam.azimuth = float(pose["azimuth"])
    cam.elevation = float(pose["elevation"])
    return cam


class _Viewer:
    """One offscreen Renderer plus the visual settings the model lacks; close() restores them."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int):
        import mujoco

        setup_gl()
        self.model = model
        vis = model.vis
        hl = vis.headlight
        self._saved = (
            hl.active,
            hl.ambient.copy(),
            hl.diffuse.copy(),
            hl.specular.copy(),
            vis.global_.offwidth,
            vis.global_.offheight,
        )
        # The offscreen buffer is sized from these when the context is made: grow it if needed.
        vis.global_.offwidth = max(vis.global_.offwidth, width)
        vis.global_.offheight = max(vis.global_.offheight, height)
        # Headlight "auto" (2) is off when the model has a light, and the model's one spotlight
        # lights the ceiling but leaves the robot's dark parts black: force a soft headlight.
        hl.active = 1
        hl.ambient[:] = (0.35, 0.35, 0.35)
        hl.diffuse[:] = (0.55, 0.55, 0.55)
        hl.specular[:] = (0.15, 0.15, 0.15)
        self.option = mujoco.MjvOption()
        try:
            self.renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception:
            self._restore()
            raise

    def _restore(self) -> None:
        vis = self.model.vis
        hl = vis.headlight
        hl.active, hl.ambient[:], hl.diffuse[:], hl.specular[:] = self._saved[:4]
        vis.global_.offwidth, vis.global_.offheight = self._saved[4:]

    def render(self, data: mujoco.MjData, pose: dict[str, Any]) -> np.ndarray:
        import mujoco

        self.renderer.update_scene(data, camera=_make_camera(pose), scene_option=self.option)
        scene = self.renderer.scene
        # The model's spotlight shadows land on the ceiling and backdrop far from the robot and
        # read as a second robot: leave them out.
        scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = 0
        if pose.get("backdrop", True) and scene.ngeom < scene.maxgeom:
            # A thin wall parallel to the x-z plane behind the robot, centred on the view.
            x = float(pose["lookat"][0])
            mujoco.mjv_initGeom(
                scene.geoms[scene.ngeom],
                mujoco.mjtGeom.mjGEOM_BOX,
                np.array([8.0, 0.01, 4.0]),
                np.array([x, float(pose.get("backdrop_y", BACKDROP_Y_M)), 1.0]),
                np.eye(3).ravel(),
                np.array(BACKDROP_RGBA, dtype=np.float32),
            )
            scene.ngeom += 1
        return self.renderer.render().copy()

    def close(self) -> None:
        try:
            self.renderer.close()  # explicit: osmesa raises at interpreter exit otherwise
        finally:
            self._restore()


@contextmanager
def _viewer(model: mujoco.MjModel, width: int, height: int) -> Iterator[_Viewer]:
    v = _Viewer(model, width, height)
    try:
        yield v
    finally:
        v.close()


def _pose(sim: LandingSim, camera: dict | None) -> dict[str, Any]:
    pose = tracking_camera(sim)
    pose.update(camera or {})
    return pose


def render_frame(sim: LandingSim, width: int = 640, height: int = 480, camera: dict | None = None) -> np.ndarray:
    """One RGB frame (uint8, height x width x 3) of the sim's current state.

    The default view is the side view of :func:`tracking_camera`. ``camera`` overrides any of its
    keys: ``lookat`` (x, y, z), ``distance`` (m), ``azimuth`` and ``elevation`` (deg, MuJoCo's
    free camera: elevation > 0 looks up), ``backdrop`` (bool, the light wall behind the robot) and
    ``backdrop_y`` (m, where that wall stands).
    Give all four pose keys for a fixed camera that does not follow the robot.
    """
    with _viewer(sim.model, width, height) as v:
        return v.render(sim.data, _pose(sim, camera))


# ------------------------------------------------------------------------------------- clips
def _mp4_writer_available() -> bool:
    import importlib.util

    return importlib.util.find_spec("imageio_ffmpeg") is not None


def _write_atomic(path: Path, frames: list[np.ndarray], fps: float) -> None:
    """Write frames to ``path`` via a temporary file in the same directory and os.replace."""
    import imageio.v3 as iio

    with atomic_path(path, suffix=path.suffix) as tmp:
        if path.suffix.lower() == ".mp4":
            iio.imwrite(tmp, np.stack(frames), plugin="FFMPEG", fps=fps, codec="libx264", macro_block_size=1)
        elif path.suffix.lower() == ".gif":
            # Pillow's GIF writer: duration per frame in ms, loop=0 loops forever.
            iio.imwrite(tmp, np.stack(frames), extension=".gif", duration=1000.0 / fps, loop=0)
        else:
            iio.imwrite(tmp, frames[0] if len(frames) == 1 else np.stack(frames), extension=path.suffix)


def _launch_scripted(
    sim: LandingSim, v_mps: float, phi_deg: float, tau_trigger_s: float, my_nmm: float, seed: int | None = None
) -> int | None:
    """Launch the run fly_scripted flies and return the physics step it flips at (None: never).

    fly_scripted owns the trigger rule (its 100 Hz check and tolerance); rather than copy it, fly
    it once, note when it flipped, and launch again with the same inertia, so the caller can
    replay exactly that run while stopping wherever it likes (stepping is deterministic).
    """
    from invland_lib.sim.simulator import fly_scripted

    mass, iyy = sim.draw_inertia(np.random.default_rng(seed))
    o = fly_scripted(sim, v_mps, phi_deg, tau_trigger_s, my_nmm, total_mass_kg=mass, total_iyy=iyy)
    sim.launch(v_mps, phi_deg, total_mass_kg=mass, total_iyy=iyy)
    return int(round(o.t_trigger_s / sim.model.opt.timestep)) if o.triggered else None


def _advance_to(sim: LandingSim, step: int, trigger_step: int | None, my_nmm: float) -> None:
    """Advance a replay to physics step ``step`` (or the run's end), flipping at ``trigger_step``."""
    dt = sim.model.opt.timestep
    while not sim.done:
        now = int(round(sim.time_s / dt))
        if trigger_step is not None and not sim.triggered and now >= trigger_step:
            sim.flip(my_nmm)
        if now >= step:
            return
        target = step if (sim.triggered or trigger_step is None) else min(step, trigger_step)
        sim.advance(target - now)


def _clip_path(path: str | os.PathLike) -> Path:
    """The clip's path as it will be written: ``.gif``, or ``.mp4`` (a ``.gif`` beside it, with a
    warning, when imageio-ffmpeg is missing); any other suffix is a ValueError."""
    path = Path(path)
    if path.suffix.lower() == ".mp4" and not _mp4_writer_available():
        warnings.warn(
            f"imageio's ffmpeg plugin (imageio-ffmpeg) is not installed; writing a GIF instead of {path}", stacklevel=3
        )
        return path.with_suffix(".gif")
    if path.suffix.lower() not in (".gif", ".mp4"):
        raise ValueError(f"clip path must end in .gif or .mp4, got {path}")
    return path


def render_landing_clip(
    path: str | os.PathLike,
    v_mps: float = 2.5,
    phi_deg: float = 60.0,
    tau_trigger_s: float = 0.24,
    my_nmm: float = 8.0,
    fps: float = 30,
    slowmo: float = 4.0,
    width: int = 480,
    height: int = 360,
    sim: LandingSim | None = None,
    seed: int | None = None,
) -> Path:
    """Fly the scripted landing of :func:`~invland_lib.sim.simulator.fly_scripted` and write a clip of it.

    The flight is the very run ``fly_scripted(sim, v_mps, phi_deg, tau_trigger_s, my_nmm)`` flies
    (same trigger step, same outcome); with a ``sim`` passed in, its outcome is left in
    ``sim.outcome``. ``seed`` only matters when the sim's domain randomization is on. The clip
    itself is :func:`render_replay_clip`'s (frames, formats, atomic write).
    """
    from invland_lib.sim.simulator import LandingSim

    if not (fps > 0 and slowmo > 0):
        raise ValueError(f"fps and slowmo must be > 0, got fps={fps!r}, slowmo={slowmo!r}")
    path = _clip_path(path)
    sim = sim or LandingSim()
    trigger_step = _launch_scripted(sim, v_mps, phi_deg, tau_trigger_s, my_nmm, seed)
    return render_replay_clip(path, sim, trigger_step, my_nmm, fps, slowmo, width, height)


def render_replay_clip(
    path: str | os.PathLike,
    sim: LandingSim,
    trigger_step: int | None,
    my_nmm: float,
    fps: float = 30,
    slowmo: float = 4.0,
    width: int = 480,
    height: int = 360,
) -> Path:
    """Write a clip of a run replayed from its launch: ``sim`` just launched, the flip with
    ``my_nmm`` at physics step ``trigger_step`` (None: never), then the run to its end by the rules.

    Any flight can be replayed so (a policy's too: launch it again as it was launched and give the
    step its trigger fell on); stepping is deterministic and does not depend on how it is split,
    so the replay's outcome is the flight's. A frame is captured every ``1 / (fps * slowmo)`` s of
    sim time from launch to the run's end (plus the final state), so the clip plays ``slowmo``
    times slower than real time at ``fps``.

    The format follows the suffix: ``.gif`` (Pillow, always available) or ``.mp4`` when imageio's
    ffmpeg plugin (``imageio-ffmpeg``) is installed. Without it an ``.mp4`` request writes a GIF
    instead, next to it (same name, ``.gif`` suffix), with a warning. GIF stores frame delays in
    1/100 s, so 30 fps plays at 33 fps. The file is written atomically (temp file + os.replace).
    Returns the path actually written.
    """
    from tqdm.auto import tqdm

    if not (fps > 0 and slowmo > 0):
        raise ValueError(f"fps and slowmo must be > 0, got fps={fps!r}, slowmo={slowmo!r}")
    if sim.done or sim.outcome is None:
        raise ValueError("render_replay_clip needs a sim that has just been launched (sim.launch)")
    path = _clip_path(path)
    dt = sim.model.opt.timestep
    frame_dt = 1.0 / (fps * slowmo)  # sim seconds between frames
    # The longest a run can last, for the progress bar (most end sooner; the total is fixed up).
    max_t = max(sim.world.max_time_after_trigger_total_s, sim.world.max_time_before_trigger_s)
    expected = int(max_t / frame_dt) + 2
    t0 = sim.time_s  # the launch may have run up to its first decision already
    frames: list[np.ndarray] = []
    with (
        _viewer(sim.model, width, height) as v,
        tqdm(total=expected, desc="render", unit="frame", disable=expected < 60, leave=False) as bar,
    ):
        while True:
            frames.append(v.render(sim.data, _pose(sim, None)))
            bar.update(1)
            if sim.done:
                break
            _advance_to(sim, int(round((t0 + len(frames) * frame_dt) / dt)), trigger_step, my_nmm)
        bar.total = len(frames)
        bar.refresh()
    _write_atomic(path, frames, fps)
    return path


# ------------------------------------------------------------------------------------ stills
# A three-quarter view from slightly below, in front and to the left of the hanging robot: the
# legs reaching up to the ceiling, the pads, the base and the rotor discs all read clearly, and the
# ceiling/backdrop corner says which way is up.
ROBOT_PICTURE_CAMERA = {"distance": 0.27, "azimuth": 70.0, "elevation": 20.0, "backdrop": True, "backdrop_y": 1.0}
# A clean four-leg landing (4 pads, no body contact) with the scripted policy.
ROBOT_PICTURE_FLIGHT = {"v_mps": 2.5, "phi_deg": 60.0, "tau_trigger_s": 0.21, "my_nmm": 8.0}


def save_robot_picture(
    path: str | os.PathLike = "figures/robot.png", width: int = 640, height: int = 480, sim: LandingSim | None = None
) -> Path:
    """A still of the robot hanging inverted from the ceiling after a scripted four-leg landing.

    Writes a PNG (atomically) and returns its path.
    """
    from invland_lib.sim.simulator import LandingSim, fly_scripted

    sim = sim or LandingSim()
    fly_scripted(sim, **ROBOT_PICTURE_FLIGHT)
    x, y, z = sim.data.qpos[0:3]
    # Aim between the body and the pads (the legs reach ~6 cm up to the ceiling).
    pose = dict(ROBOT_PICTURE_CAMERA, lookat=(float(x), float(y), float(z) + 0.03))
    img = render_frame(sim, width, height, camera=pose)
    path = Path(path)
    _write_atomic(path, [img], fps=1)
    return path


# --------------------------------------------------------------------------------------- CLI
def _state_at(sim: LandingSim, t_s: float, v_mps: float, phi_deg: float, tau_trigger_s: float, my_nmm: float) -> None:
    """Fly the scripted landing up to sim time ``t_s`` (or the run's end)."""
    trigger_step = _launch_scripted(sim, v_mps, phi_deg, tau_trigger_s, my_nmm)
    _advance_to(sim, int(round(t_s / sim.model.opt.timestep)), trigger_step, my_nmm)


def main(argv: list[str] | None = None) -> int:
    import time

    from invland_lib.sim.simulator import LandingSim

    p = argparse.ArgumentParser(prog="python -m invland_lib.render", description=__doc__.splitlines()[0])
    p.add_argument(
        "what",
        choices=("frame", "clip", "robot"),
        help="frame: one PNG at --at s; clip: GIF/MP4 of the landing; robot: the README still",
    )
    p.add_argument("out", type=Path)
    p.add_argument("--v", type=float, default=2.5, help="launch speed, m/s")
    p.add_argument("--phi", type=float, default=60.0, help="launch angle, deg")
    p.add_argument("--tau", type=float, default=0.24, help="trigger at this true tau, s")
    p.add_argument("--my", type=float, default=8.0, help="flip moment, N mm")
    p.add_argument("--at", type=float, default=0.30, help="frame: sim time after launch, s")
    p.add_argument("--fps", type=float, default=30.0)
    p.add_argument("--slowmo", type=float, default=4.0)
    p.add_argument("--width", type=int, default=None)
    p.add_argument("--height", type=int, default=None)
    a = p.parse_args(argv)
    try:
        backend = setup_gl()
    except RenderUnavailable as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    if a.what == "frame":
        sim = LandingSim()
        _state_at(sim, a.at, a.v, a.phi, a.tau, a.my)
        out = a.out
        _write_atomic(out, [render_frame(sim, a.width or 640, a.height or 480)], fps=1)
    elif a.what == "clip":
        out = render_landing_clip(a.out, a.v, a.phi, a.tau, a.my, a.fps, a.slowmo, a.width or 480, a.height or 360)
    else:
        out = save_robot_picture(a.out, a.width or 640, a.height or 480)
    print(f"wrote {out} ({backend}, {time.perf_counter() - t0:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
