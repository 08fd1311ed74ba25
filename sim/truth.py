"""Exact ground truth of one frame, in the frame of the sensor that produced it."""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from sim.frame import invert_transform
from sim.props import ObstacleTruth, RampTruth, StairTruth


@dataclass(frozen=True)
class FrameTruth:
    """Ground truth for a frame.

    Attributes:
        ramps_cam: ramps in the camera optical frame (x right, y down, z forward).
        ramps_world: the same ramps in the world frame.
        stairs: stair flights (world frame).
        obstacles: obstacles (world frame).
        T_world_cam: the camera pose the truth was expressed for.
        T_world_base: the chair base pose.
    """

    ramps_cam: tuple[RampTruth, ...]
    ramps_world: tuple[RampTruth, ...]
    stairs: tuple[StairTruth, ...]
    obstacles: tuple[ObstacleTruth, ...]
    T_world_cam: np.ndarray
    T_world_base: np.ndarray

    def to_dict(self) -> dict:
        return {
            "ramps_cam": [r.to_dict() for r in self.ramps_cam],
            "ramps_world": [r.to_dict() for r in self.ramps_world],
            "stairs": [s.to_dict() for s in self.stairs],
            "obstacles": [o.to_dict() for o in self.obstacles],
            "T_world_cam": self.T_world_cam.tolist(),
            "T_world_base": self.T_world_base.tolist(),
        }

    def summary(self) -> str:
        """One paragraph, human-readable, degrees for angles."""
        base = self.T_world_base[:3, 3]
        yaw = math.degrees(math.atan2(self.T_world_base[1, 0], self.T_world_base[0, 0]))
        parts = [f"Chair base at ({base[0]:.2f}, {base[1]:.2f}, {base[2]:.2f}) m, heading {yaw:.1f} deg; "
                 f"camera at height {self.T_world_cam[2, 3]:.2f} m."]
        for k, (rc, rw) in enumerate(zip(self.ramps_cam, self.ramps_world)):
            trav = ", ".join(f"{p}: {'traversable' if v else 'not traversable'}" for p, v in rw.traversable.items())
            parts.append(
                f"Ramp {k} ({rw.kind}, {'ascending' if rw.ascending else 'descending'} as seen from the chair): "
                f"slope {math.degrees(rw.slope):.2f} deg, width {rw.width:.3f} m, length {rw.length:.3f} m, "
                f"cross slope {math.degrees(rw.cross_slope):.2f} deg; near-edge centre {np.linalg.norm(rc.near_centre):.2f} m "
                f"from the camera; corners (camera frame, m, far-left, far-right, near-right, near-left) "
                f"{np.round(rc.corners, 3).tolist()}; {trav}."
            )
        for s in self.stairs:
            parts.append(f"Stairs: {s.steps} steps, riser {s.riser:.3f} m, tread {s.tread:.3f} m, width {s.width:.2f} m.")
        for o in self.obstacles:
            parts.append(f"Obstacle {o.kind} at ({o.centre[0]:.2f}, {o.centre[1]:.2f}) m, size {np.round(o.size, 3).tolist()} m.")
        if not (self.ramps_cam or self.stairs or self.obstacles):
            parts.append("No ramps, stairs or obstacles.")
        return " ".join(parts)


def frame_truth(scene, T_world_cam: np.ndarray) -> FrameTruth:
    """Ground truth of ``scene`` (a :class:`sim.scene.Scene`) for a camera at ``T_world_cam``."""
    T_cam_world = invert_transform(T_world_cam)
    T_world_base = np.eye(4)
    T_world_base[:3, :3] = scene.data.xmat[scene.chair_body].reshape(3, 3)
    T_world_base[:3, 3] = scene.data.xpos[scene.chair_body]
    return FrameTruth(
        ramps_cam=tuple(r.transformed(T_cam_world, "cam") for r in scene.ramps),
        ramps_world=tuple(scene.ramps),
        stairs=tuple(scene.stairs),
        obstacles=tuple(scene.obstacles),
        T_world_cam=np.array(T_world_cam),
        T_world_base=T_world_base,
    )
