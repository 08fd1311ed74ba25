"""Mecanum inverse kinematics (seed paper 001, eq. 16) and planar state transition (eq. 20).

Pure numpy, no MuJoCo.  Conventions (tested in tests/unit/test_kinematics.py and, against the
simulated wheelchair, in tests/unit/test_mecanum.py):

* Base frame (ROS REP-103): x forward, y left, z up.  A body twist is ``(vx, vy, wz)``: m/s along
  base x and y, rad/s about base z (counter-clockwise seen from above is positive).
* World frame: z up; a planar pose is ``(x, y, theta)`` in m, m, rad, theta the yaw of base x
  from world x (counter-clockwise positive).
* Wheel order: ``WHEEL_ORDER = ("fl", "fr", "rl", "rr")`` (front-left, front-right, rear-left,
  rear-right), the paper's omega_1 .. omega_4 (its rotation column -, +, -, + fixes that order).
  A wheel speed is the axle's angular velocity in rad/s, positive when it rolls the robot
  forward (every axle of models/*/ turns about base +y).
* Rollers: 45 deg, X configuration seen from above (the upper rollers form an X; the roller in
  contact with the ground points along (1, -1) on FL and RR, along (1, 1) on FR and RL).  For
  that layout the rotation term is ``L + R = half wheelbase + half track``.

Eq. 16 as printed in the seed text is not usable verbatim: it multiplies the twist by
``sin(theta) +- cos(theta)`` entries whose signs are inconsistent, and at theta = 0 its rows 2
and 4 coincide, so the 4x3 matrix has rank 2 (a strafe combined with a turn would command zero
wheel speed).  Its rotation column (-(L+R), +(L+R), -(L+R), +(L+R)) and its 1/r factor are right.
This module implements the standard X-configuration rows, which eq. 16 reduces to for a body
twist, in :func:`ik_matrix`, and the world-frame form (the body twist obtained by rotating a
world velocity by -theta, which is what eq. 16's theta terms are for) in :func:`ik_matrix_world`.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from core.errors import WheelsimError

#: Order of the four wheels in every wheel-speed vector.
WHEEL_ORDER: tuple[str, str, str, str] = ("fl", "fr", "rl", "rr")


def _finite_positive(name: str, value: float) -> None:
    if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
        raise WheelsimError(f"MecanumGeometry.{name}: expected a finite positive length in metres, got {value!r}")


@dataclass(frozen=True)
class MecanumGeometry:
    """Wheel layout of a four-wheel mecanum base with 45 deg rollers in X configuration.

    Attributes:
        wheel_radius: effective rolling radius r in m.
        half_wheelbase: L in eq. 16: base-x distance from the base origin to each axle, m.
        half_track: R in eq. 16: base-y distance from the base origin to each wheel centre, m.
    """

    wheel_radius: float
    half_wheelbase: float
    half_track: float

    def __post_init__(self) -> None:
        for name in ("wheel_radius", "half_wheelbase", "half_track"):
            _finite_positive(name, getattr(self, name))

    @property
    def rotation_arm(self) -> float:
        """L + R in m: wheel rim speed per unit yaw rate (m/s per rad/s)."""
        return self.half_wheelbase + self.half_track

    def to_dict(self) -> dict:
        return {"wheel_radius": self.wheel_radius, "half_wheelbase": self.half_wheelbase,
                "half_track": self.half_track}

    @classmethod
    def from_dict(cls, d: dict) -> "MecanumGeometry":
        return cls(float(d["wheel_radius"]), float(d["half_wheelbase"]), float(d["half_track"]))




@dataclass(frozen=True)
class BodyTwist:
    """Planar velocity of the base, in the base frame.

    Attributes:
        vx: forward velocity along base x, m/s.
        vy: lateral velocity along base y (left positive), m/s.
        wz: yaw rate about base z (counter-clockwise positive), rad/s.
    """

    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0

    def __post_init__(self) -> None:
        for name in ("vx", "vy", "wz"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise WheelsimError(f"BodyTwist.{name}: expected a finite number, got {v!r}")

    def as_array(self) -> np.ndarray:
        """(3,) float64 ``[vx, vy, wz]`` (m/s, m/s, rad/s)."""
        return np.array([self.vx, self.vy, self.wz], dtype=np.float64)

    @classmethod
    def from_array(cls, a) -> "BodyTwist":
        a = np.asarray(a, dtype=np.float64).reshape(-1)
        if a.shape != (3,):
            raise WheelsimError(f"BodyTwist.from_array: expected 3 values (vx, vy, wz), got shape {a.shape}")
        return cls(float(a[0]), float(a[1]), float(a[2]))

    def to_dict(self) -> dict:
        return {"vx": self.vx, "vy": self.vy, "wz": self.wz}

    @classmethod
    def from_dict(cls, d: dict) -> "BodyTwist":
        return cls(float(d["vx"]), float(d["vy"]), float(d["wz"]))


@dataclass(frozen=True)
class Pose2D:
    """Planar pose of the base in the world frame.

    Attributes:
        x: world x of the base origin, m.
        y: world y of the base origin, m.
        theta: yaw of base x from world x, rad (counter-clockwise positive, not wrapped).
    """

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "theta"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise WheelsimError(f"Pose2D.{name}: expected a finite number, got {v!r}")

    def as_array(self) -> np.ndarray:
        """(3,) float64 ``[x, y, theta]`` (m, m, rad)."""
        return np.array([self.x, self.y, self.theta], dtype=np.float64)

    @classmethod
    def from_array(cls, a) -> "Pose2D":
        a = np.asarray(a, dtype=np.float64).reshape(-1)
        if a.shape != (3,):
            raise WheelsimError(f"Pose2D.from_array: expected 3 values (x, y, theta), got shape {a.shape}")
        return cls(float(a[0]), float(a[1]), float(a[2]))


def _as_vectors(value, n: int, what: str) -> np.ndarray:
    """(..., n) float64 array from a BodyTwist/Pose2D or array-like; raises on bad shape or NaN."""
    if isinstance(value, (BodyTwist, Pose2D)):
        value = value.as_array()
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0 or a.shape[-1] != n:
        raise WheelsimError(f"{what}: expected an array whose last axis has {n} entries, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise WheelsimError(f"{what}: contains NaN or infinite values")
    return a


def ik_matrix(geometry: MecanumGeometry) -> np.ndarray:
    """Eq. 16 for a body twist: wheel speeds = J @ [vx, vy, wz].

    Rows in WHEEL_ORDER (FL, FR, RL, RR)::

        FL: ( vx - vy - (L+R) wz ) / r
        FR: ( vx + vy + (L+R) wz ) / r
        RL: ( vx + vy - (L+R) wz ) / r
        RR: ( vx - vy + (L+R) wz ) / r

    Derivation: the contact roller's axis a carries the only transmitted velocity component, so
    ``r * omega = (v + wz z x p) . a / (x . a)`` at wheel position p; X configuration has
    a ~ (1, -1) on FL and RR, a ~ (1, 1) on FR and RL.

    Args:
        geometry: wheel layout.

    Returns:
        (4, 3) float64, rad/s per (m/s, m/s, rad/s).
    """
    k = geometry.rotation_arm
    J = np.array([[1.0, -1.0, -k],
                  [1.0, 1.0, k],
                  [1.0, 1.0, -k],
                  [1.0, -1.0, k]])
    return J / geometry.wheel_radius


def ik_matrix_world(geometry: MecanumGeometry, theta: float) -> np.ndarray:
    """Eq. 16 with the twist given in the world frame (the role of theta in the printed equation).

    ``wheel speeds = J_w(theta) @ [vx_w, vy_w, wz]`` with ``J_w = J @ diag(R(-theta), 1)``, i.e.
    FL row ``[cos+sin, sin-cos, -(L+R)] / r``, FR ``[cos-sin, sin+cos, L+R] / r``, RL
    ``[cos-sin, sin+cos, -(L+R)] / r``, RR ``[cos+sin, sin-cos, L+R] / r``.

    Args:
        geometry: wheel layout.
        theta: yaw of base x from world x, rad.

    Returns:
        (4, 3) float64, rad/s per (m/s world x, m/s world y, rad/s).
    """
    c, s = math.cos(theta), math.sin(theta)
    R_base_world = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    return ik_matrix(geometry) @ R_base_world


def inverse_kinematics(geometry: MecanumGeometry, twist) -> np.ndarray:
    """Wheel speeds that realise a body twist (eq. 16, body frame).

    Args:
        geometry: wheel layout.
        twist: a BodyTwist, or an array of shape (3,) or (N, 3): ``[vx, vy, wz]`` in m/s, m/s,
            rad/s, base frame.

    Returns:
        Wheel angular velocities in rad/s, WHEEL_ORDER, shape (4,) or (N, 4); positive rolls
        forward.

    Raises:
        WheelsimError: when the twist has the wrong shape or non-finite values.
    """
    t = _as_vectors(twist, 3, "inverse_kinematics twist")
    return t @ ik_matrix(geometry).T


def forward_kinematics(geometry: MecanumGeometry, wheel_speeds) -> np.ndarray:
    """Body twist from four wheel speeds (least-squares inverse of eq. 16, exact when consistent).

    Args:
        geometry: wheel layout.
        wheel_speeds: (4,) or (N, 4) rad/s in WHEEL_ORDER.

    Returns:
        ``[vx, vy, wz]`` (m/s, m/s, rad/s, base frame), shape (3,) or (N, 3).

    Raises:
        WheelsimError: when the input has the wrong shape or non-finite values.
    """
    w = _as_vectors(wheel_speeds, 4, "forward_kinematics wheel_speeds")
    r, k = geometry.wheel_radius, geometry.rotation_arm
    # Closed-form pseudo-inverse of ik_matrix (its columns are orthogonal).
    J_pinv = (r / 4.0) * np.array([[1.0, 1.0, 1.0, 1.0],
                                   [-1.0, 1.0, 1.0, -1.0],
                                   [-1.0 / k, 1.0 / k, -1.0 / k, 1.0 / k]])
    return w @ J_pinv.T


def state_transition(pose, twist, dt: float) -> np.ndarray:
    """One step of eq. 20: forward-Euler update of a planar pose under a body twist.

    ``x' = x + dt (vx cos theta - vy sin theta)``, ``y' = y + dt (vx sin theta + vy cos theta)``,
    ``theta' = theta + dt wz``.

    Args:
        pose: Pose2D or array (3,) / (N, 3) ``[x, y, theta]`` (m, m, rad, world frame).
        twist: BodyTwist or array broadcastable with ``pose``: ``[vx, vy, wz]`` (base frame).
        dt: time step in s (> 0).

    Returns:
        The next pose as an array of the broadcast shape, ``[x, y, theta]``.

    Raises:
        WheelsimError: on a bad shape, a non-finite value or a non-positive dt.
    """
    if not (math.isfinite(dt) and dt > 0):
        raise WheelsimError(f"state_transition dt: expected a finite positive time step in s, got {dt!r}")
    p = _as_vectors(pose, 3, "state_transition pose")
    t = _as_vectors(twist, 3, "state_transition twist")
    th = p[..., 2]
    c, s = np.cos(th), np.sin(th)
    dx = t[..., 0] * c - t[..., 1] * s
    dy = t[..., 0] * s + t[..., 1] * c
    dth = t[..., 2] + np.zeros_like(th)
    return p + dt * np.stack([dx, dy, dth], axis=-1)


def integrate(pose0, twists, dt: float) -> np.ndarray:
    """Apply eq. 20 along a sequence of body twists.

    Args:
        pose0: start pose (Pose2D or (3,) array), world frame.
        twists: (N, 3) body twists, one per step of length ``dt`` s.
        dt: step in s.

    Returns:
        (N + 1, 3) poses ``[x, y, theta]``, the first being ``pose0``.
    """
    t = _as_vectors(twists, 3, "integrate twists")
    if t.ndim != 2:
        raise WheelsimError(f"integrate twists: expected shape (N, 3), got {t.shape}")
    out = np.empty((t.shape[0] + 1, 3))
    out[0] = _as_vectors(pose0, 3, "integrate pose0")
    for i in range(t.shape[0]):
        out[i + 1] = state_transition(out[i], t[i], dt)
    return out
