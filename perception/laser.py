"""Line-laser perception: one import point for the split modules.

* :mod:`perception.laser_stripe`: HSV stripe extraction, sub-pixel centres, segments.
* :mod:`perception.laser_geometry`: planes, exact triangulation, laser-plane calibration.
* :mod:`perception.laser_measure`: obstacles, stairs, and the paper's linear model (eqs. 1-2, 7-15,
  with eq. 15 corrected to ``S_n = (T_n - T_{n+1}) L / H``).

See docs/laser.md.
"""

from perception.laser_geometry import (LaserPoints, Plane, PlaneCalibration, TargetView, calibrate_laser_plane,
                                       fit_plane, pixel_rays, target_from_chessboard, target_from_circle_grid,
                                       triangulate)
from perception.laser_measure import (LinearLaserModel, Obstacle, ObstacleMeasurement, ObstacleParams, StairMeasurement,
                                      StairParams, StairStep, calibrate_linear_model, measure_obstacles,
                                      measure_obstacles_linear, measure_stairs, measure_stairs_linear)
from perception.laser_stripe import GREEN_532, RED_650, STAIR_532, StripeParams, StripeProfile, extract_stripe

__all__ = [
    "GREEN_532", "RED_650", "STAIR_532", "StripeParams", "StripeProfile", "extract_stripe",
    "LaserPoints", "Plane", "PlaneCalibration", "TargetView", "calibrate_laser_plane", "fit_plane", "pixel_rays",
    "target_from_chessboard", "target_from_circle_grid", "triangulate",
    "LinearLaserModel", "Obstacle", "ObstacleMeasurement", "ObstacleParams", "StairMeasurement", "StairParams",
    "StairStep", "calibrate_linear_model", "measure_obstacles", "measure_obstacles_linear", "measure_stairs",
    "measure_stairs_linear",
]
