"""Closed-loop mecanum drive of the simulated robots (models/wheelchair, models/mecanum_robot).

A commanded body twist goes through the inverse kinematics of core/kinematics.py (eq. 16) to
four wheel speeds, which the hub velocity actuators (``<prefix>{fl,fr,rl,rr}_drive``) servo; the
rollers are passive hinges, so the twist the robot achieves comes out of the contact physics and
is measured here, never assumed.

Frames: body twists are in the base frame (x forward, y left, z up; REP-103), measured at the
base origin (on the ground between the wheels); planar poses are world x, y and the yaw of base x.
Wheel order: core.kinematics.WHEEL_ORDER (FL, FR, RL, RR), positive = rolling forward.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Iterable

import mujoco
import numpy as np

from core.kinematics import WHEEL_ORDER, BodyTwist, MecanumGeometry, Pose2D, forward_kinematics, inverse_kinematics
from core.errors import WheelsimError


def _yaw_from_quat(q: np.ndarray) -> float:
    """Yaw (rad) of a unit quaternion ``[w, x, y, z]``: the heading of the rotated x axis."""
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass(frozen=True)
class TwistMeasurement:
    """Commanded versus achieved body twist over a measurement window.

    Attributes:
        commanded: the twist sent through the IK (base frame).
        achieved: mean base-frame twist of the base over the window (from the physics).
        rim: twist implied by the mean measured wheel speeds through the forward kinematics, i.e.
            what the robot would do without slip (base frame).
        rotation_arm: L + R of the drive in m, used to put yaw rates in rim-speed units.
        window_s: length of the averaging window in s.
    """

    commanded: BodyTwist
    achieved: BodyTwist
    rim: BodyTwist
    rotation_arm: float
    window_s: float

    def _scaled(self, t: BodyTwist) -> np.ndarray:
        return np.array([t.vx, t.vy, t.wz * self.rotation_arm])

    @property
    def tracking_error(self) -> float:
        """|achieved - commanded| / |commanded|, yaw rates scaled by L + R (dimensionless)."""
        c = self._scaled(self.commanded)
        n = float(np.linalg.norm(c))
        if n == 0.0:
            raise WheelsimError("TwistMeasurement.tracking_error: the commanded twist is zero")
        return float(np.linalg.norm(self._scaled(self.achieved) - c) / n)

    @property
    def slip(self) -> float:
        """1 - |achieved| / |rim| (dimensionless): the share of wheel motion lost to slip."""
        r = float(np.linalg.norm(self._scaled(self.rim)))
        if r == 0.0:
            raise WheelsimError("TwistMeasurement.slip: the wheels did not turn")
        return 1.0 - float(np.linalg.norm(self._scaled(self.achieved))) / r

    def to_dict(self) -> dict:
        return {"commanded": self.commanded.to_dict(), "achieved": self.achieved.to_dict(),
                "rim": self.rim.to_dict(), "rotation_arm": self.rotation_arm, "window_s": self.window_s}


@dataclass(frozen=True)
class Trajectory:
    """Samples of a drive run, one row per physics step (after the step).

    Attributes:
        time: (N,) simulation time in s.
        pose: (N, 3) planar pose ``[x, y, theta]`` of the base (world; theta unwrapped, rad).
        twist: (N, 3) achieved body twist ``[vx, vy, wz]`` (base frame).
        command: (N, 3) commanded body twist during that step (base frame).
        wheel_speed: (N, 4) measured axle speeds in rad/s (WHEEL_ORDER).
        z: (N,) world z of the base origin in m.
    """

    time: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    command: np.ndarray
    wheel_speed: np.ndarray
    z: np.ndarray


class MecanumDrive:
    """Handles on one mecanum robot inside a compiled model.

    Args:
        model: compiled model holding the robot.
        prefix: name prefix the robot was attached with (``""`` for models/*/scene.xml).
        geometry: wheel layout; by default the wheel radius is read from the model's custom
            numeric ``<prefix>wheel_radius`` and L, R from the hub body positions.

    Raises:
        WheelsimError: when a required name (base, root, axles, drives) is missing, or the wheel
            radius is neither in the model nor given.
    """

    def __init__(self, model: mujoco.MjModel, prefix: str = "", geometry: MecanumGeometry | None = None):
        self.model = model
        self.prefix = prefix

        def need(kind: mujoco.mjtObj, name: str) -> int:
            i = mujoco.mj_name2id(model, kind, prefix + name)
            if i < 0:
                raise WheelsimError(f"MecanumDrive: the model has no {kind.name[6:].lower()} named "
                                    f"{prefix + name!r} (robot attached with another prefix?)")
            return i

        self.base_id = need(mujoco.mjtObj.mjOBJ_BODY, "base")
        root = need(mujoco.mjtObj.mjOBJ_JOINT, "root")
        self.root_qpos = int(model.jnt_qposadr[root])
        self.root_dof = int(model.jnt_dofadr[root])
        self.actuator_ids = np.array([need(mujoco.mjtObj.mjOBJ_ACTUATOR, f"{w}_drive") for w in WHEEL_ORDER])
        axles = [need(mujoco.mjtObj.mjOBJ_JOINT, f"{w}_axle") for w in WHEEL_ORDER]
        self.axle_dofs = np.array([model.jnt_dofadr[j] for j in axles])
        wheel_bodies = [need(mujoco.mjtObj.mjOBJ_BODY, f"{w}_wheel") for w in WHEEL_ORDER]
        if geometry is None:
            nid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_NUMERIC, prefix + "wheel_radius")
            if nid < 0:
                raise WheelsimError(f"MecanumDrive: no numeric {prefix + 'wheel_radius'!r} in the model; "
                                    "pass geometry= (e.g. core.robot.WHEELCHAIR)")
            radius = float(model.numeric_data[model.numeric_adr[nid]])
            hub = np.array([model.body_pos[b] for b in wheel_bodies])
            geometry = MecanumGeometry(radius, float(np.mean(np.abs(hub[:, 0]))), float(np.mean(np.abs(hub[:, 1]))))
        self.geometry = geometry
        lo = model.actuator_ctrlrange[self.actuator_ids, 0]
        hi = model.actuator_ctrlrange[self.actuator_ids, 1]
        limited = model.actuator_ctrllimited[self.actuator_ids].astype(bool)
        self.wheel_speed_limit = float(np.min(np.minimum(-lo, hi)[limited])) if limited.any() else math.inf

    def wheel_command(self, twist: BodyTwist) -> np.ndarray:
        """Wheel speeds (rad/s, WHEEL_ORDER) for ``twist``, scaled down uniformly to the speed limit.

        Scaling keeps the direction of the twist when one wheel would saturate (the actuator
        would otherwise clip that wheel alone and the robot would veer).
        """
        w = inverse_kinematics(self.geometry, twist)
        peak = float(np.max(np.abs(w)))
        if peak > self.wheel_speed_limit:
            w = w * (self.wheel_speed_limit / peak)
        return w

    def command(self, data: mujoco.MjData, twist: BodyTwist) -> np.ndarray:
        """Write the wheel speeds for ``twist`` into ``data.ctrl``; returns them (rad/s)."""
        w = self.wheel_command(twist)
        data.ctrl[self.actuator_ids] = w
        return w

    def wheel_speeds(self, data: mujoco.MjData) -> np.ndarray:
        """(4,) measured axle angular velocities in rad/s, WHEEL_ORDER."""
        return data.qvel[self.axle_dofs].copy()

    def body_twist(self, data: mujoco.MjData) -> BodyTwist:
        """Achieved twist of the base origin in the base frame, from the current qpos and qvel.

        The linear part is the velocity of the base origin (on the ground between the wheels)
        along base x and y; the yaw rate is the angular velocity about base z.  Read from the free
        joint (linear velocity in world axes, angular in body axes), so it is consistent with
        ``data.qvel`` right after ``mj_step`` (``cvel`` would lag one step).
        """
        q = data.qpos[self.root_qpos + 3:self.root_qpos + 7]
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, q)
        v = R.reshape(3, 3).T @ data.qvel[self.root_dof:self.root_dof + 3]
        return BodyTwist(float(v[0]), float(v[1]), float(data.qvel[self.root_dof + 5]))

    def pose2d(self, data: mujoco.MjData) -> Pose2D:
        """Planar pose (world x, y of the base origin; yaw of base x, wrapped to (-pi, pi])."""
        q = data.qpos[self.root_qpos:self.root_qpos + 7]
        return Pose2D(float(q[0]), float(q[1]), _yaw_from_quat(q[3:7]))

    def base_z(self, data: mujoco.MjData) -> float:
        """World z of the base origin in m (0 when standing on a floor at z = 0)."""
        return float(data.qpos[self.root_qpos + 2])


def drive(model: mujoco.MjModel, data: mujoco.MjData, robot: MecanumDrive,
          segments: Iterable[tuple[BodyTwist, float]]) -> Trajectory:
    """Drive a sequence of (twist, duration in s) segments and record every physics step.

    Args:
        model: compiled model.
        data: its data, in the state to start from (not reset here).
        robot: handles of the robot to drive.
        segments: commanded body twists, each held for its duration (rounded to whole steps).

    Returns:
        The recorded :class:`Trajectory`.
    """
    dt = model.opt.timestep
    rows_t, rows_p, rows_v, rows_c, rows_w, rows_z = [], [], [], [], [], []
    theta_prev, theta_acc = None, 0.0
    for twist, duration in segments:
        if not (math.isfinite(duration) and duration >= 0):
            raise WheelsimError(f"drive: segment duration must be a finite time >= 0 s, got {duration!r}")
        robot.command(data, twist)
        c = twist.as_array()
        for _ in range(int(round(duration / dt))):
            mujoco.mj_step(model, data)
            p = robot.pose2d(data)
            if theta_prev is None:
                theta_acc = p.theta
            else:
                theta_acc += (p.theta - theta_prev + math.pi) % (2 * math.pi) - math.pi
            theta_prev = p.theta
            rows_t.append(data.time)
            rows_p.append((p.x, p.y, theta_acc))
            rows_v.append(robot.body_twist(data).as_array())
            rows_c.append(c)
            rows_w.append(robot.wheel_speeds(data))
            rows_z.append(robot.base_z(data))
    return Trajectory(np.array(rows_t), np.array(rows_p).reshape(-1, 3), np.array(rows_v).reshape(-1, 3),
                      np.array(rows_c).reshape(-1, 3), np.array(rows_w).reshape(-1, 4), np.array(rows_z))


def measure_twist(model: mujoco.MjModel, data: mujoco.MjData, robot: MecanumDrive, twist: BodyTwist,
                  settle_s: float = 1.0, window_s: float = 2.0) -> TwistMeasurement:
    """Command ``twist``, let the robot reach steady motion, and average what it does.

    Args:
        model: compiled model.
        data: its data (typically reset to the ``home`` keyframe).
        robot: handles of the robot.
        twist: commanded body twist (base frame).
        settle_s: time in s to reach steady motion before averaging.
        window_s: averaging window in s (a whole number of roller passes smooths the ripple).

    Returns:
        The :class:`TwistMeasurement` (achieved = mean base-frame twist over the window).
    """
    drive(model, data, robot, [(twist, settle_s)])
    tr = drive(model, data, robot, [(twist, window_s)])
    achieved = tr.twist.mean(axis=0)
    rim = forward_kinematics(robot.geometry, tr.wheel_speed.mean(axis=0))
    return TwistMeasurement(twist, BodyTwist.from_array(achieved), BodyTwist.from_array(rim),
                            robot.geometry.rotation_arm, window_s)
