"""The landing surface at any inclination, and its frame (docs/reference.md §3.1).

``surface_angle_deg`` (``WorldParams``) is the plane's inclination: 0 a floor, 90 a wall, 180 the
paper's ceiling. Gravity is world -z for every surface. The surface is the paper's ceiling turned
about the world y axis by ``alpha = 180 deg - surface_angle_deg`` about the point ``(0, 0, h)``
(h = ``ceiling_height_m``), and so is everything given relative to it:

* the surface frame S: z along the plane's normal, pointing into the surface; x along the plane, in
  the world x-z plane; y = world y. At 180 deg S is the world frame.
* in S the surface is the plane z = h, faced from below, exactly as the ceiling is in the world:
  the approach (V, phi from the plane), the cues (distance along the normal, tau over the normal
  speed, theta_x along the plane), the episode rules and the robot's pitch are the paper's, read in S.
* into the surface (S +z) is world (sin alpha, 0, cos alpha): up at 180 deg, +x at 90, down at 0.
  S +x is world (cos alpha, 0, -sin alpha): forward at 180, down the wall at 90, backward at 0.

The flip direction: the policy's moment stays the paper's one-signed, nose-up My about the body y
axis, and the surface frame is chosen so that nose-up swings the legs toward the surface. The turn
is about +y with the plane leaning toward the robot's nose, so a robot level in the world is pitched
nose-up by alpha against the surface (turns about +y are nose-down, simulator.py), and a nose-up turn
by exactly ``surface_angle_deg`` lays its legs on the plane: none on a floor, 90 deg at a wall, 180
on the ceiling. One sign therefore covers the whole range; a plane leaning the other way is a plane
of this family mirrored in x, flown the other way round, so a two-signed action would only double
the search (docs/reference.md §3.1).

The engines simulate in the world (gravity -z, the plane turned) and report the robot's state in S
(engines/base.py); :class:`SurfaceFrame` converts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

CEILING_ANGLE_DEG = 180.0
SURFACE_ANGLE_RANGE_DEG = (0.0, 180.0)


def check_surface_angle(value) -> float:
    """``value`` as a float in [0, 180] deg, or a ValueError naming it."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"surface_angle_deg must be a number, got {value!r}")
    lo, hi = SURFACE_ANGLE_RANGE_DEG
    if not (math.isfinite(value) and lo <= value <= hi):
        raise ValueError(
            f"surface_angle_deg must be in [{lo:g}, {hi:g}] deg (0 floor, 90 wall, 180 ceiling), got {value!r}"
        )
    return float(value)


def _cos_sin_deg(deg: float) -> tuple[float, float]:
    """cos and sin of an angle in degrees, exact at multiples of 90 (a wall's normal has no z)."""
    quarter = deg / 90.0
    if quarter == round(quarter):
        return ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0))[int(round(quarter)) % 4]
    rad = math.radians(deg)
    return math.cos(rad), math.sin(rad)


@dataclass(frozen=True)
class SurfaceFrame:
    """The surface frame S of a plane at ``angle_deg``, the plane z_S = ``height_m`` (module docstring)."""

    angle_deg: float = CEILING_ANGLE_DEG
    height_m: float = 2.1
    # cos and sin of alpha and of alpha / 2, kept: from_world runs after every physics step
    _trig: tuple[float, float, float, float] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "angle_deg", check_surface_angle(self.angle_deg))
        alpha = CEILING_ANGLE_DEG - self.angle_deg
        object.__setattr__(self, "_trig", (*_cos_sin_deg(alpha), *_cos_sin_deg(alpha / 2.0)))

    @property
    def alpha_deg(self) -> float:
        """The turn about world +y from the ceiling to this surface, deg (0 for the ceiling)."""
        return CEILING_ANGLE_DEG - self.angle_deg

    @property
    def alpha_rad(self) -> float:
        return math.radians(self.alpha_deg)

    @property
    def is_ceiling(self) -> bool:
        """The paper's ceiling: S is the world frame and nothing needs converting."""
        return self.alpha_deg == 0.0

    @property
    def cos_sin(self) -> tuple[float, float]:
        """(cos alpha, sin alpha)."""
        return self._trig[0], self._trig[1]

    @property
    def half_cos_sin(self) -> tuple[float, float]:
        """(cos alpha/2, sin alpha/2): the turn's quaternion is (c, 0, s, 0)."""
        return self._trig[2], self._trig[3]

    @property
    def rotation(self) -> np.ndarray:
        """World from S (3x3): a turn by alpha about world +y."""
        c, s = self.cos_sin
        return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])

    @property
    def quat(self) -> tuple[float, float, float, float]:
        """(w, x, y, z) of :attr:`rotation`."""
        c, s = self.half_cos_sin
        return (c, 0.0, s, 0.0)

    @property
    def pivot_m(self) -> np.ndarray:
        """The point the ceiling turns about, on the plane: (0, 0, h), the same in S and the world."""
        return np.array([0.0, 0.0, self.height_m])

    @property
    def normal_world(self) -> np.ndarray:
        """Unit normal into the surface, in the world (S +z)."""
        return self.rotation[:, 2].copy()

    @property
    def up_in_surface(self) -> tuple[float, float]:
        """(x, z) of world up in S: the components of a velocity in S that make its world Vz."""
        c, s = self.cos_sin
        return (-s, c)

    def to_world(self, qpos: np.ndarray, lin_vel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A free body's pose (x, y, z, w, qx, qy, qz) and linear velocity from S to the world."""
        q = np.asarray(qpos, dtype=float)
        rot = self.rotation
        pos = self.pivot_m + rot @ (q[0:3] - self.pivot_m)
        quat = quat_mul(self.quat, q[3:7])
        return np.concatenate([pos, quat]), rot @ np.asarray(lin_vel, dtype=float)

    def from_world(self, qpos_w: np.ndarray, qvel_w: np.ndarray, qpos_out: np.ndarray, qvel_out: np.ndarray) -> None:
        """The inverse of :meth:`to_world` for a free joint's state, written into ``qpos_out`` (7) and
        ``qvel_out`` (6: the linear velocity turned, the body-axes angular velocity as it is).

        Python floats: called after every physics step on a tilted surface."""
        c, s, hc, hs = self._trig
        hs = -hs  # the inverse turn
        h = self.height_m
        x, y, z, w, qx, qy, qz = qpos_w.tolist()
        vx, vy, vz, wx, wy, wz = qvel_w.tolist()
        dz = z - h
        qpos_out[:] = (
            c * x - s * dz,
            y,
            h + s * x + c * dz,
            hc * w - hs * qy,
            hc * qx + hs * qz,
            hc * qy + hs * w,
            hc * qz - hs * qx,
        )
        qvel_out[:] = (c * vx - s * vz, vy, s * vx + c * vz, wx, wy, wz)


def quat_mul(a, b) -> np.ndarray:
    """The Hamilton product a b of two (w, x, y, z) quaternions."""
    a1, b1, c1, d1 = (float(v) for v in a)
    a2, b2, c2, d2 = (float(v) for v in b)
    return np.array(
        [
            a1 * a2 - b1 * b2 - c1 * c2 - d1 * d2,
            a1 * b2 + b1 * a2 + c1 * d2 - d1 * c2,
            a1 * c2 - b1 * d2 + c1 * a2 + d1 * b2,
            a1 * d2 + b1 * c2 - c1 * b2 + d1 * a2,
        ]
    )


__all__ = ["CEILING_ANGLE_DEG", "quat_mul", "SURFACE_ANGLE_RANGE_DEG", "SurfaceFrame", "check_surface_angle"]
