"""The landing simulator: launch, approach, flip, Velcro and the episode rules.

It knows physics only: no observations' noise, no rewards, no policy. Usage::

    sim = LandingSim()
    sim.launch(v_mps=2.5, phi_deg=60.0, seed=0)
    while not sim.done and not sim.triggered:
        if sim.true_tau_s <= 0.21:
            sim.flip(my_nmm=8.0)
        else:
            sim.step_decision()
    outcome = sim.finish()

Rules (docs/reference.md §3):

* launch: level (or nose-down by ``approach_pitch_deg``, docs/reference.md §10.3), at
  time-to-contact ``tau0_s`` = 0.4 s of the sensor (the authors' sweeps used 0.5 s,
  docs/reference.md §10.1), velocity (V cos phi, 0, V sin phi). With
  ``approach="constant_velocity"`` thrust balances gravity, so the approach is at constant
  velocity; with ``"velocity_hold"`` a controller holds the launch velocity with a thrust
  feed-forward that may be short of the weight, so Vz sags (docs/reference.md §10.1); with
  ``"gtc"`` the authors' geometric tracking controller flies it, integral term and attitude law
  included (:mod:`invland_lib.sim.controller`, docs/reference.md §10.5).
* decision clock (docs/reference.md §10.3): decisions fall every 10 ms from ``decision_phase``
  after the launch (``launch`` runs the approach up to the first one), and the sensor sample a
  decision acts on is ``observation_age`` old (``sensor_reading``). Both are whole physics steps,
  fixed or drawn per run; 0 and 0 are the phase-locked clock of the paper's description.
* ``flip(my_nmm)``: collective thrust zero, the front pair makes a nose-up moment ``My``; once
  the body has pitched past 90 deg all motors are commanded off (each thrust decays with the
  0.15 s lag).
* the 90-degree motor cut is checked every physics step, or with ``motor_cut_clock="decision"``
  only at the 100 Hz ticks (docs/reference.md §10.3).
* a pad whose sphere touches the ceiling is pinned there for good (a ``connect`` constraint at
  the pad's centre: the authors' "fixed joint on contact"). A pad that never touched never holds.
* before a flip the run ends at 0.7 s, at any ceiling contact, or on falling away
  (Vz <= -0.5 m/s below 1.5 m); after a flip, at 1.0 s in all, 0.5 s after the first impact, or
  on falling away.
* a run whose physics breaks down (the engine's check: MuJoCo's warning of a NaN, Inf or huge
  position, velocity or acceleration, after which MuJoCo silently resets the state; a non-finite
  or absurd state in ODE) ends at once with ``end_reason`` "diverged": such a run is no landing of
  any class, and sweeps count it (docs/reference.md §11.1).

Surface (docs/reference.md §3.1): ``WorldParams.surface_angle_deg`` (or ``launch(surface_angle_deg=)``)
turns the landing plane from the ceiling (180 deg) to any inclination down to a floor (0 deg),
gravity staying world -z. Every rule above is then read in the surface frame, in which the plane
is the ceiling: V and phi from the plane, distances and tau along its normal, falling away as
moving off it along the normal; the robot launches level in the world. Only the 90-degree cut
reads the pitch against the world's level (the robot's own rule); on the ceiling the two are one.
``position_m``, ``velocity_mps`` and ``pitch_deg`` are in the surface frame.

Physics: an engine below (:mod:`invland_lib.sim.engines`, ``LandingSim(engine="mujoco" | "ode")``)
owns the state, the stepping, the contacts, the pins and the rotor forces; everything above is
the same for both.

Speed: every rule is checked after every physics step, but most steps need only a few reads:
d_min, the settled and falling-away rules, and whether there is a contact at all (``ncon``); only
a contact makes the touch sensors worth reading, and then only those of parts that could still
touch for the first time. The work of the 100 Hz loops and the 90-degree cut (whose pitch takes a
quaternion to compute) wait for the end of a stretch of steps: the next tick that has work, or,
while flipping, the first step at which the cut could happen (the pitch against the fastest
possible spin). Such a stretch runs in a bare loop, one engine step a call. Every outcome, d_min
included, is therefore the same bit for bit as with ``max_chunk_steps=1`` (every check after
every step; tests/sim/test_stepping.py compares the two), and it does not depend on how callers
split their ``advance`` calls. ``make bench`` measures the cost against raw stepping.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from invland_lib.sim.controller import ApproachController
from invland_lib.sim.engines import IMPACT_PARTS, Engine, make_engine
from invland_lib.sim.model import nominal_totals
from invland_lib.sim.motors import Mixer, lag_time_constants
from invland_lib.sim.params import GRAVITY, GtcGains, MotorParams, Randomization, RobotParams, WorldParams
from invland_lib.sim.surface import SurfaceFrame, check_surface_angle

# Bound used to prove a stretch of steps free of the 90-degree cut (conservative on purpose).
MAX_ANGULAR_ACCEL = 600.0  # rad/s^2, about twice the largest My / Iyy (times the thrust gain, when above 1)
MAX_CHUNK_STEPS = 50  # the default cap on a stretch of bare steps (LandingSim(max_chunk_steps=...))
# Four pinned pads and the robot at rest: nothing can change before the rule's end, so the run
# ends there (end_reason "settled"). Speeds below these count as rest.
SETTLED_SPEED_MPS = 0.02
SETTLED_RATE_RADPS = 0.2
DIVERGED = "diverged"  # the end_reason of a run whose physics broke down


@dataclass
class Outcome:
    """What happened in one landing run. Times are from launch, in s; angles in degrees."""

    v_mps: float
    phi_deg: float
    total_mass_kg: float
    total_iyy: float
    triggered: bool = False
    t_trigger_s: float = math.nan
    my_nmm: float = math.nan
    # True state at the trigger (sensing turns these into observations).
    d_ceil_trg_m: float = math.nan
    vz_trg_mps: float = math.nan
    vx_trg_mps: float = math.nan
    t_motor_cut_s: float = math.nan
    t_first_impact_s: float = math.nan
    pitch_first_impact_deg: float = math.nan
    first_impact_part: str = ""
    pads_attached: int = 0
    pad_attach_times_s: list[float] = field(default_factory=lambda: [math.nan] * 4)
    body_contact: bool = False  # either box (body/propeller or lower base) touched the ceiling
    t_body_contact_s: float = math.nan
    prop_contact: bool = False  # the body/propeller box touched (the authors' "body contact", §9.2)
    d_min_m: float = math.inf  # least CoM-to-ceiling distance, over the launch state and every physics step
    end_reason: str = ""
    t_end_s: float = math.nan
    # The run's decision clock (docs/reference.md §10.3) and launch distance.
    clock_phase_s: float = 0.0
    obs_age_s: float = 0.0
    tau0_s: float = math.nan

    @property
    def diverged(self) -> bool:
        """The physics broke down and the run was ended there: no landing of any class."""
        return self.end_reason == DIVERGED

    @property
    def four_leg(self) -> bool:
        """A landing on 3 or 4 pads without body contact (the paper's "four-leg" class)."""
        return self.pads_attached >= 3 and not self.body_contact and not self.diverged

    @property
    def two_leg(self) -> bool:
        """1 or 2 pads without body contact (the paper's "two-leg" class)."""
        return 1 <= self.pads_attached <= 2 and not self.body_contact and not self.diverged

    @property
    def four_leg_authors(self) -> bool:
        """3 or more pads, whatever else touched (the authors' analysis, docs/reference.md §9.2)."""
        return self.pads_attached >= 3 and not self.diverged

    @property
    def two_leg_authors(self) -> bool:
        """1 or 2 pads, whatever else touched (the authors' analysis, docs/reference.md §9.2)."""
        return 1 <= self.pads_attached <= 2 and not self.diverged

    def as_dict(self) -> dict:
        # Every field is a number, a string or the pad-time list (copied below), so a shallow
        # copy is what dataclasses.asdict gives, without its recursive deep copy per episode.
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["pad_attach_times_s"] = list(self.pad_attach_times_s)
        out["four_leg"] = self.four_leg
        out["two_leg"] = self.two_leg
        out["four_leg_authors"] = self.four_leg_authors
        out["two_leg_authors"] = self.two_leg_authors
        out["diverged"] = self.diverged
        return out


def _time_to_cover(gap: float, speed: float, accel: float) -> float:
    """Shortest time in which a point at ``speed`` with acceleration <= ``accel`` closes ``gap``."""
    if gap <= 0:
        return 0.0
    return (-speed + math.sqrt(speed * speed + 2.0 * accel * gap)) / accel


def _check_launch(v_mps: float, phi_deg: float) -> None:
    for name, value in (("v_mps", v_mps), ("phi_deg", phi_deg)):
        if not isinstance(value, (int, float, np.floating)) or not math.isfinite(value):
            raise ValueError(f"{name} must be a finite number, got {value!r}")
    if v_mps <= 0:
        raise ValueError(f"v_mps must be > 0, got {v_mps!r}")
    if not 0 < phi_deg <= 90:
        raise ValueError(f"phi_deg must be in (0, 90] degrees (a collision course with the surface), got {phi_deg!r}")


class LandingSim:
    """One robot, one landing surface (the ceiling by default); reusable across runs (``launch`` resets it)."""

    def __init__(
        self,
        robot: RobotParams | None = None,
        motors: MotorParams | None = None,
        world: WorldParams | None = None,
        randomization: Randomization | None = None,
        thrust_gain: float = 1.0,
        max_chunk_steps: int = MAX_CHUNK_STEPS,
        engine: str = "mujoco",
    ):
        """``engine``: the physics below (``"mujoco"`` or ``"ode"``, :mod:`invland_lib.sim.engines`);
        everything else here is the same for both.

        ``thrust_gain`` scales every motor's real thrust against its command (1 = exact).

        It models a robot whose motors are weaker or stronger than identified: the approach
        controller still holds the velocity (it hovers on feedback), but a flip command gives
        ``thrust_gain`` times the moment asked for. The training simulator uses 1.

        ``max_chunk_steps`` caps a stretch of bare steps (see the module docstring); 1 runs the
        full checks, the 100 Hz loops' included, after every step. It changes only the speed, never an outcome.
        """
        if not (isinstance(thrust_gain, (int, float)) and math.isfinite(thrust_gain) and 0.2 <= thrust_gain <= 2.0):
            raise ValueError(f"thrust_gain must be in [0.2, 2], got {thrust_gain!r}")
        self.thrust_gain = float(thrust_gain)
        # A stronger motor flips harder, so the cut's bound scales with it (tests/sim/test_stepping.py
        # measures the peak pitch acceleration before any impact against it).
        self._max_angular_accel = MAX_ANGULAR_ACCEL * max(1.0, self.thrust_gain)
        self.max_chunk_steps = max_chunk_steps
        self.robot = robot or RobotParams()
        self.motor_params = motors or MotorParams()
        self.world = world or WorldParams()
        self.randomization = randomization or Randomization(enabled=False)
        self.engine: Engine = make_engine(engine, self.robot, self.motor_params, self.world, self.thrust_gain)
        self._use_surface(self.engine.surface)
        self.mixer = Mixer(self.robot, self.motor_params)
        self.nominal_mass_kg, self._nominal_inertia = nominal_totals(self.robot)
        self.nominal_iyy = self._nominal_inertia[1]
        # Decision clock of the current run, in physics steps (docs/reference.md §10.3).
        self._phase_steps = 0
        self._age_steps = 0
        self._sample: tuple[float, np.ndarray, np.ndarray] | None = None
        self._vz_hold = 0.0
        # The authors' approach controller, for approach="gtc" (docs/reference.md §10.5).
        self._gtc = ApproachController(
            replace(GtcGains(), kd_z=self.world.approach_vz_gain_n_per_mps), self.world.approach_ctrl_mass_kg
        )
        self._gtc_last_s = 0.0
        # touch readings, in IMPACT_PARTS order: body, base, 4 pads, 4 leg rods
        self._sd = self.engine.touch  # a view: read each step without re-wrapping
        self._watch: tuple[int, ...] = ()  # touch sensors still worth reading (see _news)
        self._dt = self.engine.dt
        self._h = self.world.ceiling_height_m
        self._sensor_z = self.robot.sensor_height_m
        self.outcome: Outcome | None = None
        self._done = True

    # --------------------------------------------------------------------------------- surface
    @property
    def surface(self) -> SurfaceFrame:
        """The landing surface of the current run (docs/reference.md §3.1)."""
        return self._surface

    @property
    def surface_angle_deg(self) -> float:
        return self._surface.angle_deg

    def _use_surface(self, frame: SurfaceFrame) -> None:
        """Land on ``frame`` from the next launch: the engine's plane and the pitch readings."""
        if not frame.is_ceiling and self.robot.sensing_frame == "body":
            raise ValueError(
                f"sensing_frame='body' is the authors' ceiling sensor (docs/reference.md §10.3): its body "
                f"axes look at the surface only on the ceiling (180 deg), not at {frame.angle_deg:g} deg; "
                f"use sensing_frame='world' (the cues along the surface's normal, docs/reference.md §3.1)"
            )
        if frame != self.engine.surface:
            self.engine.set_surface(frame)
        self._surface = frame
        self._alpha = frame.alpha_rad
        self._on_ceiling = frame.is_ceiling
        self._up = frame.up_in_surface
        if self._on_ceiling:  # the surface's pitch and the world's are one: the paper's readings
            self._surface_pitch_rad = self._cut_pitch_rad = self._pitch_rad
        else:
            self._surface_pitch_rad, self._cut_pitch_rad = self._unwrapped_pitch_rad, self._world_pitch_rad

    # ----------------------------------------------------------------------------------- state
    @property
    def engine_name(self) -> str:
        return self.engine.name

    @property
    def model(self):
        """The MuJoCo model (MuJoCo engine only: rendering and MuJoCo-level tests)."""
        return self._mujoco("model")

    @property
    def data(self):
        """The MuJoCo data (MuJoCo engine only: rendering and MuJoCo-level tests)."""
        return self._mujoco("data")

    def _mujoco(self, what: str):
        if self.engine.name != "mujoco":
            raise AttributeError(f"LandingSim.{what} is MuJoCo's; this simulator runs engine {self.engine.name!r}")
        return getattr(self.engine, what)

    @property
    def time_s(self) -> float:
        return float(self.engine.time)

    @property
    def max_chunk_steps(self) -> int:
        """The longest stretch of bare steps (the full checks run once per stretch); 1 turns it off."""
        return self._max_chunk

    @max_chunk_steps.setter
    def max_chunk_steps(self, value: int) -> None:
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"max_chunk_steps must be an integer >= 1, got {value!r}")
        self._max_chunk = int(value)

    @property
    def done(self) -> bool:
        return self._done

    @property
    def triggered(self) -> bool:
        return self.outcome is not None and self.outcome.triggered

    @property
    def position_m(self) -> np.ndarray:
        return self.engine.qpos[0:3].copy()

    @property
    def velocity_mps(self) -> np.ndarray:
        return self.engine.qvel[0:3].copy()

    @property
    def pitch_deg(self) -> float:
        """Nose-up pitch against the surface, from the body z axis in the surface frame's x-z plane
        (continuous through 90): 0 with the legs away from the surface, 180 with them on it. On the
        ceiling it lies in (-180, 180]; on another surface, within 180 deg of the world-level
        robot's alpha = 180 deg - surface angle (docs/reference.md §3.1)."""
        return math.degrees(self._surface_pitch_rad())

    def _pitch_rad(self) -> float:
        """atan2 of the body z axis in the surface frame's x-z plane, in (-pi, pi]."""
        w, x, y, z = self.engine.qpos[3:7].tolist()  # Python floats: cheaper scalar maths, same bits
        zx = 2.0 * (x * z + w * y)
        zz = 1.0 - 2.0 * (x * x + y * y)
        return math.atan2(-zx, zz)

    def _world_pitch_rad(self) -> float:
        """Nose-up pitch against the world's level, in [-pi, pi] (the turn about y shifts it by alpha)."""
        return math.remainder(self._pitch_rad() - self._alpha, 2.0 * math.pi)

    def _unwrapped_pitch_rad(self) -> float:
        """The surface pitch, unwrapped about the world-level robot's alpha (see :attr:`pitch_deg`)."""
        return self._world_pitch_rad() + self._alpha

    @property
    def ceiling_distance_m(self) -> float:
        """D_ceil: the sensor's distance to the surface along its normal (the ceiling height minus
        the sensor's height on the ceiling; the sensor 12 mm above the CoM, docs/reference.md §3.1)."""
        z0, w, x, y, z = self.engine.qpos[2:7].tolist()
        zz = 1.0 - 2.0 * (x * x + y * y)
        return self._h - (z0 + self._sensor_z * zz)

    @property
    def true_tau_s(self) -> float:
        """True time to contact D_ceil / Vz, Vz the speed along the surface's normal (inf when not closing)."""
        vz = self.engine.qvel[2]
        return self.ceiling_distance_m / vz if vz > 0 else math.inf

    @property
    def motor_thrusts_n(self) -> np.ndarray:
        return self.engine.thrust.copy()

    def body_velocity_mps(self) -> np.ndarray:
        """The base's linear velocity in body axes (x forward, z up through the props)."""
        rot = self.engine.rotation()  # world-from-body
        return rot.T @ self.engine.qvel[0:3]

    def sensor_reading(self, frame: str = "world") -> tuple[float, np.ndarray]:
        """(D_ceil m, linear velocity in ``frame``: "world" or "body") of the sample the current
        decision uses.

        With no observation age that is the state now; otherwise the last 100 Hz sensor sample,
        taken ``observation_age`` before this decision (docs/reference.md §10.3).
        """
        if frame not in ("world", "body"):
            raise ValueError(f"frame must be 'world' or 'body', got {frame!r}")
        if self._age_steps == 0 or self._sample is None:
            v = self.body_velocity_mps() if frame == "body" else self.engine.qvel[0:3].copy()
            return self.ceiling_distance_m, v
        d, v_world, v_body = self._sample
        return d, (v_body if frame == "body" else v_world).copy()

    def _take_sample(self) -> None:
        self._sample = (self.ceiling_distance_m, self.engine.qvel[0:3].copy(), self.body_velocity_mps())

    # ------------------------------------------------------------------------------ launching
    def draw_inertia(self, rng: np.random.Generator) -> tuple[float, float]:
        """Total mass and Iyy for one run (docs/reference.md §7 domain randomization), nominal when off."""
        r = self.randomization
        if not r.enabled:
            return self.nominal_mass_kg, self.nominal_iyy
        z = np.clip(rng.standard_normal(2), -r.clip_std, r.clip_std)
        return self.nominal_mass_kg + r.mass_std_kg * z[0], self.nominal_iyy + r.iyy_std * z[1]

    def launch(
        self,
        v_mps: float,
        phi_deg: float,
        seed: int | None = None,
        rng: np.random.Generator | None = None,
        total_mass_kg: float | None = None,
        total_iyy: float | None = None,
        d_ceil_m: float | None = None,
        surface_angle_deg: float | None = None,
    ) -> None:
        """Start a run: level (or at the approach pitch, §10.3), on a collision course at tau0
        (docs/reference.md §3, §10.1).

        ``d_ceil_m`` starts the sensor at that distance below the ceiling instead of tau0 * Vz
        (a run-up controller that steers to a point while its velocity is slightly off). The
        random draws come in this order: mass and Iyy (if randomized), then the decision phase
        and the observation age (if "random"). The run is then advanced to its first decision,
        ``decision_phase`` after the launch (no time at all with a phase-locked clock).

        ``surface_angle_deg`` lands on that surface from this run on (default: the current one,
        ``WorldParams.surface_angle_deg`` at first). V and phi are then relative to it, and the robot
        starts level in the world: gravity is world -z (docs/reference.md §3.1).
        """
        _check_launch(v_mps, phi_deg)
        if surface_angle_deg is not None and check_surface_angle(surface_angle_deg) != self._surface.angle_deg:
            self._use_surface(SurfaceFrame(surface_angle_deg, self._h))
        if d_ceil_m is not None and not (math.isfinite(d_ceil_m) and 0.0 < d_ceil_m < self._h):
            raise ValueError(f"d_ceil_m must be in (0, {self._h}) m, got {d_ceil_m!r}")
        if rng is None:
            rng = np.random.default_rng(seed)
        mass, iyy = self.draw_inertia(rng)
        if total_mass_kg is not None:
            mass = total_mass_kg
        if total_iyy is not None:
            iyy = total_iyy
        for name, value in (("total_mass_kg", mass), ("total_iyy", iyy)):
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"{name} must be a positive finite number, got {value!r}")
        w = self.world
        self._phase_steps = w.clock_steps("decision_phase", rng)
        self._age_steps = w.clock_steps("observation_age", rng)
        phi = math.radians(phi_deg)
        vx, vz = v_mps * math.cos(phi), v_mps * math.sin(phi)
        start_d = w.tau0_s * vz if d_ceil_m is None else d_ceil_m
        # Level in the world, or tilted nose-down by the approach pitch (docs/reference.md §10.3): a
        # turn about +y takes the body z axis toward +x. Against a surface turned by alpha from the
        # ceiling that is a turn by pitch - alpha (docs/reference.md §3.1). The sensor still starts
        # start_d from the surface.
        tilt = w.approach_pitch_rad(phi_deg) - self._alpha
        qpos = (0.0, 0.0, self._h - start_d - self._sensor_z * math.cos(tilt), *_pitch_quat(tilt))
        hover = np.full(4, mass * GRAVITY / 4 / self.thrust_gain)  # the approach holds velocity
        # velocity_hold: the motors still carry the weight they hovered with
        self.engine.reset(mass, iyy, np.array(qpos), np.array((vx, 0.0, vz)), hover)
        self._vz_hold = vz if self._on_ceiling else self._up[0] * vx + self._up[1] * vz  # world Vz
        if w.approach == "gtc":
            c, s = self._surface.cos_sin  # world from S: a turn by alpha about +y
            self._gtc.reset(c * vx + s * vz, -s * vx + c * vz)
            self._gtc_last_s = 0.0
        self._command(hover if w.approach == "constant_velocity" else self._approach_thrust())
        self.mass_kg, self.iyy = mass, iyy
        dt = self._dt
        self.outcome = Outcome(
            v_mps=float(v_mps),
            phi_deg=float(phi_deg),
            total_mass_kg=float(mass),
            total_iyy=float(iyy),
            clock_phase_s=self._phase_steps * dt,
            obs_age_s=self._age_steps * dt,
            tau0_s=float(start_d / vz),
        )
        self.outcome.d_min_m = self._h - self.engine.qpos[2]
        self._attached = [False] * 4
        self._flipping = False
        self._impact = False
        self._done = False
        self._sample = None
        self._watch = self._watched()
        if self._age_steps:
            lead = self._age_steps - self._phase_steps  # steps from the first decision's sample to the launch
            if lead >= 0:
                # Sampled at or before the launch: the robot on the course it was placed on (the
                # same velocity, lower by the distance it covers in that time).
                self._take_sample()
                self._sample = (self._sample[0] + vz * lead * dt, self._sample[1], self._sample[2])
        if self._phase_steps:
            self.advance(self._phase_steps)

    def _approach_thrust(self) -> np.ndarray:
        """Rotor commands of the approach controller: ``"velocity_hold"`` holds the world Vz against
        gravity on any surface (docs/reference.md §10.1, §3.1); ``"gtc"`` is the authors' geometric
        tracking controller (:mod:`invland_lib.sim.controller`, docs/reference.md §10.5), fed the
        world position and velocity and the world pitch."""
        w = self.world
        v = self.engine.qvel
        if w.approach == "gtc":
            pos, vel = self._surface.to_world(self.engine.qpos, v[0:3])
            now = float(self.engine.time)
            out = self._gtc.update(
                pos[0], pos[2], vel[0], vel[2], -self._world_pitch_rad(), float(v[4]), now - self._gtc_last_s
            )
            self._gtc_last_s = now
            return self.mixer.mix(out.thrust_n, 0.0, out.tau_y_nm, 0.0)
        vz = v[2] if self._on_ceiling else self._up[0] * v[0] + self._up[1] * v[2]
        force = w.approach_ctrl_mass_kg * GRAVITY + w.approach_vz_gain_n_per_mps * (self._vz_hold - vz)
        return self.mixer.mix(max(float(force), 0.0))

    def _steps_to_tick(self, now: int) -> int:
        """Steps from step ``now`` to the next 100 Hz decision or (before the trigger) sensor sample."""
        per = self.world.steps_per_decision
        k = per - (now - self._phase_steps) % per
        if self._age_steps and not self.outcome.triggered:
            k = min(k, per - (now - self._phase_steps + self._age_steps) % per)
        return k

    def _on_tick(self, now: int) -> bool:
        """Work of the 100 Hz loops at step ``now``; True when it is a decision tick."""
        per = self.world.steps_per_decision
        o = self.outcome
        if self._age_steps and not o.triggered and (now - self._phase_steps + self._age_steps) % per == 0:
            self._take_sample()
        decision = (now - self._phase_steps) % per == 0
        if decision and not o.triggered and self.world.approach != "constant_velocity":
            self._command(self._approach_thrust())
        return decision

    def _command(self, thrust_n: np.ndarray) -> None:
        """Set motor commands and the lag's time constant for this constant-command interval."""
        self.engine.set_motor_command(thrust_n, lag_time_constants(thrust_n, self.engine.thrust, self.motor_params))

    # ------------------------------------------------------------------------------- actions
    def flip(self, my_nmm: float) -> None:
        """Trigger the flip now with a nose-up moment ``my_nmm`` (N mm, in [0, 8], docs/reference.md §2)."""
        if self._done:
            raise RuntimeError("flip() called on a finished run; call launch() first")
        if self.triggered:
            raise RuntimeError("flip() called twice in one run")
        if not isinstance(my_nmm, (int, float, np.floating)) or not math.isfinite(my_nmm) or my_nmm < 0:
            raise ValueError(f"my_nmm must be a finite number >= 0, got {my_nmm!r}")
        o = self.outcome
        o.triggered = True
        o.t_trigger_s = self.time_s
        o.my_nmm = float(my_nmm)
        o.d_ceil_trg_m = self.ceiling_distance_m
        o.vz_trg_mps = float(self.engine.qvel[2])
        o.vx_trg_mps = float(self.engine.qvel[0])
        self._command(self.mixer.flip(float(my_nmm)))
        self._flipping = True

    def step_decision(self) -> None:
        """Advance one decision period (10 physics steps at 100 Hz), or to the run's end."""
        self.advance(self.world.steps_per_decision)

    def finish(self) -> Outcome:
        """Run to the end by the rules and return the outcome."""
        while not self._done:
            self.advance(MAX_CHUNK_STEPS * 20)
        return self.outcome

    # ------------------------------------------------------------------------------ stepping
    def _time_limit_s(self) -> float:
        o, w = self.outcome, self.world
        if not o.triggered:
            return w.max_time_before_trigger_s
        limit = w.max_time_after_trigger_total_s
        if self._impact:
            limit = min(limit, o.t_first_impact_s + w.max_time_after_impact_s)
        return limit

    def _cut_free_steps(self) -> int:
        """Steps that certainly hold no 90-degree cut (capped at ``max_chunk_steps``).

        While the flip runs in free flight, the pitch's gap to 90 deg cannot close faster than the
        pitch rate plus MAX_ANGULAR_ACCEL (times a thrust gain above 1) allow; the cut is looked for
        only after the last of those steps. Once anything has touched, the ceiling's moments have
        no such bound, and a stretch is one step. Contacts need no bound: every step looks for them (see :meth:`_news`).
        """
        k = self._max_chunk
        if self._flipping:
            if self._impact:  # contact moments have no such bound: look after every step
                return 1
            left = math.pi / 2 - self._cut_pitch_rad()
            if left <= 0:
                return 1
            rate = abs(float(self.engine.qvel[4]))
            k = min(k, int(_time_to_cover(left, rate, self._max_angular_accel) / self._dt))
        return max(1, k)

    def _news(self) -> bool:
        """Whether the touch sensors show anything :meth:`_contacts` would record or act on.

        Called after a step with contacts. Before the first impact any touch is news; after it,
        only those of the parts in ``_watch``: the boxes until the body (and the prop box until
        it) touched, and the pads not pinned yet. Pinned pads touch at every step and change
        nothing, so reading only the watched sensors keeps the check to a few scalar reads.
        """
        sd = self._sd
        for j in self._watch:
            if sd[j] > 0:
                return True
        return False

    def advance(self, n_steps: int) -> None:
        """Advance up to ``n_steps`` physics steps, handling events; stops early at the end.

        Every rule (d_min, a new contact, falling away, settled) is evaluated after every
        physics step, so the outcome is the same, bit for bit, as stepping one at a time
        (``max_chunk_steps=1``; tests/sim/test_stepping.py compares the two). Only the work of the
        100 Hz loops and the 90-degree cut wait for a stretch's last step: a stretch ends at the
        next tick that has work, and while flipping, before the cut could first happen.
        """
        if self._done:
            return
        eng, dt = self.engine, self._dt
        o, w, h = self.outcome, self.world, self._h
        q, v = eng.qpos, eng.qvel
        cut_every_step = w.motor_cut_clock == "step"
        hold = w.approach != "constant_velocity"  # an approach controller runs at the ticks
        fall_vz, fall_z = w.fall_vz_mps, w.fall_height_m
        step, on_tick = eng.step, self._on_tick
        cut_free_steps, bare_run = self._cut_free_steps, self._bare_run

        def tick_work() -> bool:
            # Sensor samples and the velocity hold run until the trigger; a decision-clocked motor
            # cut only matters during the flip. Without any of them, ticks change nothing.
            if not o.triggered:
                return bool(self._age_steps) or hold
            return self._flipping and not cut_every_step

        ticks = tick_work()  # changes only with the motor cut below (a flip starts between calls)
        end_step = int(round(self._time_limit_s() / dt))
        left = n_steps
        while left > 0:
            now = int(round(eng.time / dt))
            steps_to_limit = end_step - now
            if steps_to_limit <= 0:
                self._end("timeout" if not self._impact else "settled")
                return
            k = min(left, steps_to_limit, cut_free_steps())
            if ticks:  # a 100 Hz loop has work to do: the stretch ends at its next tick
                k = min(k, self._steps_to_tick(now))
            news = False
            if k > 1:
                taken, news = bare_run(k - 1)
                if self._done:
                    return
                if news:  # a contact ends the stretch at that step, already taken: its rules below
                    k = taken
            contact = True if news else step()  # news is of a contact in the step just taken
            if eng.diverged():  # the state may have been reset mid-stretch: nothing below is real
                self._end(DIVERGED, (now + k) * dt)
                return
            left -= k
            z = q[2]
            dist = h - z
            if dist < o.d_min_m:
                o.d_min_m = dist
            tick = on_tick(now + k)
            if self._flipping and (cut_every_step or tick) and self._cut_past_90():
                ticks = tick_work()
            if contact and self._news():
                self._contacts()
                if self._done:
                    return
                end_step = int(round(self._time_limit_s() / dt))
            if o.pads_attached == 4 and self._at_rest():
                self._end("settled")
                return
            if z < fall_z and v[2] <= fall_vz:
                self._end("fell")
                return

    def _bare_run(self, n: int) -> tuple[int, bool]:
        """Take up to ``n`` steps that hold no tick work and no cut, one engine step each, with
        every rule after every step; returns the steps taken and whether a contact ended them.

        This is the inner loop of :meth:`advance` for the steps before a stretch's last: the
        same rules in the same order, stripped to the few reads they need, so it costs little
        next to the physics step itself. A step with news of a contact ends it early, with
        d_min kept: advance treats that step as the stretch's last and runs the rest of its rules
        (the cut, the contacts, settled and falling away), as for any stretch's last step.
        """
        eng, o = self.engine, self.outcome
        step, q, v = eng.step, eng.qpos, eng.qvel
        h, d_min = self._h, o.d_min_m
        fall_vz, fall_z = self.world.fall_vz_mps, self.world.fall_height_m
        check_rest = o.pads_attached == 4
        news = self._news
        # The highest point stands for the least distance: h - z, rounded, never rises as z does,
        # so min(h - z) over the steps is h - max(z), to the last bit, at one subtraction.
        z_top = -math.inf
        self._step0 = int(round(eng.time / self._dt))  # for the end time of a run that diverges here
        for j in range(1, n + 1):
            contact = step()
            z = q[2]
            if z > z_top:
                z_top = z
            if contact and news():
                # The first contact moments act in the step that finds them, so the cut's bound
                # may not have covered it: advance looks for the cut at this step too (and first
                # whether the state is still sound).
                o.d_min_m = min(d_min, h - z_top)
                return j, True
            if check_rest and self._at_rest():
                o.d_min_m = min(d_min, h - z_top)
                self._end_unless_diverged("settled", j)
                return j, False
            if z < fall_z and v[2] <= fall_vz:
                o.d_min_m = min(d_min, h - z_top)
                self._end_unless_diverged("fell", j)
                return j, False
        o.d_min_m = min(d_min, h - z_top) if n else d_min
        return n, False

    def _cut_past_90(self) -> bool:
        """The 90-degree motor cut: once the body has pitched past 90 deg against the world's level
        (its z axis below the horizon: the robot's own rule, whatever the surface, docs/reference.md
        §3.1), all motors off."""
        if self._cut_pitch_rad() < math.pi / 2:
            return False
        self._flipping = False
        self.outcome.t_motor_cut_s = float(self.engine.time)
        self._command(np.zeros(4))
        return True

    def _contacts(self) -> None:
        """Record impacts, pin touching pads, end a pre-flip run on contact; update ``_watch``."""
        sd, o = self._sd, self.outcome
        # Contacts (and touch sensors) were found at the positions before the step just taken.
        t = float(self.engine.time) - self._dt
        if not self._impact:
            self._impact = True
            o.t_first_impact_s = t
            o.pitch_first_impact_deg = self.pitch_deg
            o.first_impact_part = IMPACT_PARTS[int(np.argmax(sd > 0))]
        if (sd[0] > 0 or sd[1] > 0) and not o.body_contact:
            o.body_contact = True
            o.t_body_contact_s = t
        if sd[0] > 0:
            o.prop_contact = True
        for i in range(4):
            if not self._attached[i] and sd[2 + i] > 0:
                self._pin(i)
        if not o.triggered:
            self._end("contact_before_trigger")
        self._watch = self._watched()

    def _watched(self) -> tuple[int, ...]:
        """The touch sensors whose reading would still be news (see :meth:`_news`)."""
        if not self._impact:
            return tuple(range(self._sd.size))  # any touch at all
        o = self.outcome
        boxes = ((0,) if not o.prop_contact else ()) + ((1,) if not o.body_contact else ())
        return boxes + tuple(2 + i for i in range(4) if not self._attached[i])

    def _at_rest(self) -> bool:
        v = self.engine.qvel
        return (
            abs(v[0]) + abs(v[1]) + abs(v[2]) < SETTLED_SPEED_MPS
            and abs(v[3]) + abs(v[4]) + abs(v[5]) < SETTLED_RATE_RADPS
        )

    def _pin(self, i: int) -> None:
        """Velcro: pin pad i's centre to the ceiling where it is now (the engine's pin)."""
        self.engine.pin(i)
        self._attached[i] = True
        self.outcome.pads_attached += 1
        self.outcome.pad_attach_times_s[i] = float(self.engine.time) - self._dt

    def _diverged(self) -> bool:
        """Whether the physics broke down since the launch (the engine's check)."""
        return self.engine.diverged()

    def _end_unless_diverged(self, reason: str, steps: int) -> None:
        """End with ``reason`` after ``steps`` bare steps, or as diverged if the state broke down
        (a reset state can look settled or falling)."""
        if self.engine.diverged():
            self._end(DIVERGED, (self._step0 + steps) * self._dt)
        else:
            self._end(reason)

    def _end(self, reason: str, t_end_s: float | None = None) -> None:
        """End the run. ``t_end_s``: when a diverged run ended, counted in steps (the clock of a
        state MuJoCo has reset is no longer the run's)."""
        self.outcome.end_reason = reason
        self.outcome.t_end_s = float(self.engine.time) if t_end_s is None else float(t_end_s)
        self._done = True


def _pitch_quat(pitch_rad: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) of a turn by ``pitch_rad`` about +y (nose-down for a positive angle)."""
    return (math.cos(pitch_rad / 2), 0.0, math.sin(pitch_rad / 2), 0.0)


def fly_scripted(
    sim: LandingSim,
    v_mps: float,
    phi_deg: float,
    tau_trigger_s: float = 0.2,
    my_nmm: float = 8.0,
    seed: int | None = None,
    **launch_kwargs,
) -> Outcome:
    """Launch, flip once the true tau falls to ``tau_trigger_s`` (checked at 100 Hz), finish."""
    sim.launch(v_mps, phi_deg, seed=seed, **launch_kwargs)
    while not sim.done:
        if sim.true_tau_s <= tau_trigger_s + 1e-4:  # tau falls in 10 ms steps; leg sway adds ~1e-6 s
            sim.flip(my_nmm)
            break
        sim.step_decision()
    return sim.finish()
