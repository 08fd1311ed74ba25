"""The line-laser pipelines, image in, measurement out: :func:`obstacles_from_image` and
:func:`stairs_from_image`.

Each is the composition of the stages of this package, in order: stripe extraction
(:mod:`~perception.laser.stripe`), exact triangulation on the calibrated laser plane
(:mod:`~perception.laser.geometry`), the measurement in the robot base frame
(:mod:`~perception.laser.obstacles` or :mod:`~perception.laser.stairs`) and, when a calibrated
:class:`~perception.laser.linear.LinearLaserModel` is given, the paper's linear model beside it
(:mod:`~perception.laser.linear`). Pure: no rendering, files, printing or global state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.frame import CameraIntrinsics
from perception.laser.geometry import LaserPoints, Plane, triangulate
from perception.laser.linear import LinearLaserModel, measure_obstacles_linear, measure_stairs_linear
from perception.laser.obstacles import ObstacleMeasurement, ObstacleParams, measure_obstacles
from perception.laser.stairs import StairMeasurement, StairParams, measure_stairs
from perception.laser.stripe import GREEN_532, STAIR_532, StripeParams, StripeProfile, extract_stripe

__all__ = ["LaserObstacleResult", "LaserStairResult", "obstacles_from_image", "stairs_from_image"]


@dataclass(frozen=True)
class LaserObstacleResult:
    """Output of :func:`obstacles_from_image`.

    Attributes:
        profile: the stripe centres found in the image (pixels).
        points: the triangulated stripe points (camera optical frame, plane units).
        exact: obstacles from the triangulated points (robot base frame, metres).
        linear: obstacles by the paper's linear model (eqs. 7-9), or None without a model.
    """

    profile: StripeProfile
    points: LaserPoints
    exact: ObstacleMeasurement
    linear: ObstacleMeasurement | None = None


@dataclass(frozen=True)
class LaserStairResult:
    """Output of :func:`stairs_from_image`.

    Attributes:
        profile: the stripe centres found in the image (pixels).
        points: the triangulated stripe points (camera optical frame, plane units).
        exact: the steps from the triangulated points (robot base frame, metres).
        linear: the steps by the paper's linear model (eqs. 10-15, on the exact method's groups),
            or None without a model.
    """

    profile: StripeProfile
    points: LaserPoints
    exact: StairMeasurement
    linear: StairMeasurement | None = None


def obstacles_from_image(image: np.ndarray, intr: CameraIntrinsics, plane: Plane, T_base_cam: np.ndarray, *,
                         stripe: StripeParams = GREEN_532, params: ObstacleParams = ObstacleParams(),
                         linear: LinearLaserModel | None = None,
                         distortion: np.ndarray | None = None) -> LaserObstacleResult:
    """Obstacles ahead (distance, height, depth) from one RGB image of the obstacle laser.

    Args:
        image: (H, W, 3) uint8 RGB, the size of ``intr``.
        intr: camera intrinsics.
        plane: the calibrated laser plane in the camera optical frame.
        T_base_cam: 4x4 camera optical-frame pose in the robot base frame.
        stripe: stripe extraction thresholds.
        params: obstacle measurement thresholds (shared by the linear model).
        linear: a calibrated linear model, to measure by the paper's method too.
        distortion: OpenCV distortion coefficients, or None for an ideal pinhole.

    Returns:
        Every stage's output; degenerate images give measurements with a reason, never raise.

    Raises:
        WheelsimError: for a wrong image type or shape, mismatched intrinsics or a bad transform.
    """
    prof = extract_stripe(image, stripe, expected_size=(intr.width, intr.height))
    pts = triangulate(prof, intr, plane, distortion)
    exact = measure_obstacles(pts, T_base_cam, params)
    lin = measure_obstacles_linear(prof, linear, params) if linear is not None else None
    return LaserObstacleResult(prof, pts, exact, lin)


def stairs_from_image(image: np.ndarray, intr: CameraIntrinsics, plane: Plane, T_base_cam: np.ndarray, *,
                      stripe: StripeParams = STAIR_532, params: StairParams = StairParams(),
                      linear: LinearLaserModel | None = None,
                      distortion: np.ndarray | None = None) -> LaserStairResult:
    """Steps of an ascending flight (count, riser, tread) from one RGB image of the stair laser.

    Args:
        image: (H, W, 3) uint8 RGB, the size of ``intr``.
        intr: camera intrinsics.
        plane: the calibrated stair-laser plane in the camera optical frame.
        T_base_cam: 4x4 camera optical-frame pose in the robot base frame.
        stripe: stripe extraction thresholds.
        params: stair measurement thresholds.
        linear: a calibrated linear model, to measure by the paper's method too.
        distortion: OpenCV distortion coefficients, or None for an ideal pinhole.

    Returns:
        Every stage's output; degenerate images give measurements with a reason, never raise.

    Raises:
        WheelsimError: for a wrong image type or shape, mismatched intrinsics or a bad transform.
    """
    prof = extract_stripe(image, stripe, expected_size=(intr.width, intr.height))
    pts = triangulate(prof, intr, plane, distortion)
    exact = measure_stairs(pts, T_base_cam, params)
    lin = measure_stairs_linear(exact, linear) if linear is not None else None
    return LaserStairResult(prof, pts, exact, lin)
