"""Line-laser rigs for Table 3: per-robot geometry, lighting presets, the calibration of each laser
plane from rendered board images (and of the paper's linear model), and the measurement pipeline
(calibrated planes + parameters) that :mod:`benchmarks.table3` runs on every frame.

Every measurement uses the *calibrated* plane, never the plane copied from the model; the
calibration's own error against the model's plane is recorded.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import time

import numpy as np

from core.frame import invert_transform
from core.seeding import rng
from perception.laser import (GREEN_532, STAIR_532, LinearLaserModel, ObstacleParams, Plane, PlaneCalibration,
                              StairParams, StripeParams, TargetView, calibrate_laser_plane, calibrate_linear_model,
                              emitter_plane, extract_stripe, measure_obstacles_linear, measure_stairs_linear,
                              obstacles_from_image, stairs_from_image)

LIGHTING = {"bright": ("bright_indoor", (0.45, 0.45, 0.47)), "dark": ("dark_indoor", (0.45, 0.45, 0.47)),
            "green_floor": ("bright_indoor", (0.18, 0.50, 0.20))}

#: Per robot: static-obstacle grid (front-face base x, m), calibration board distances (m),
#: stair flights (riser, tread, first-riser distance ranges, m), dynamic obstacle distance.
ROBOT_SETUP = {
    "wheelchair": {
        "static": (1.00, 1.10, 1.20, 1.30, 1.40, 1.50), "static_range": (0.95, 1.52), "floor_tol": 0.012,
        "box": (0.30, 0.50, 0.40), "ut": (1.10, 1.30, 1.45), "ut_size": (0.40, 0.50, 0.40),
        "dynamic_x": 1.25, "robot_size": (0.20, 0.20, 0.15), "dynamic_speed": 0.10,
        "cal_laser": (1.00, 1.15, 1.30, 1.45), "cal_stair": (1.3, 1.7, 2.1, 2.5),
        "stairs": {"riser": (0.13, 0.18), "tread": (0.26, 0.32), "first": (1.45, 1.75), "width": 2.5},
    },
    "mecanum_robot": {
        # The laser is 0.06 m high and meets the floor 0.5 m ahead (x = 0.65): beyond x ~ 0.5 the
        # sheet is within a centimetre of the floor, so the grid stops at 0.48.
        "static": (0.28, 0.32, 0.36, 0.40, 0.44, 0.48), "static_range": (0.27, 0.49), "floor_tol": 0.006,
        "box": (0.10, 0.20, 0.15), "ut": (0.30, 0.38, 0.46), "ut_size": (0.15, 0.20, 0.12),
        # The two-wheeled robot's chassis starts 0.04 m above the floor; the sheet is 0.047 m high at
        # 0.26, where the camera's view is only +-0.06 m wide: it moves 0.02 m/s (0.1 m in 5 s).
        "dynamic_x": 0.26, "robot_size": (0.10, 0.10, 0.10), "dynamic_speed": 0.02,
        "cal_laser": (0.30, 0.36, 0.42, 0.48), "cal_stair": (0.40, 0.50, 0.60, 0.70),
        "stairs": {"riser": (0.025, 0.04), "tread": (0.10, 0.13), "first": (0.40, 0.50), "width": 1.2},
    },
}




def frame_rng(seed: int, *key) -> np.random.Generator:
    """The run's generator for (experiment, robot, ..., index): ``core.seeding.rng`` on the key parts as text."""
    return rng(seed, *(str(k) for k in key))


@dataclass(frozen=True)
class LaserCalibration:
    """One laser's calibration.

    Attributes:
        robot, emitter: which laser.
        plane: the calibrated plane (camera frame), used by every measurement.
        fit: the plane fit (residuals, points).
        true_plane: the model's plane (camera frame), for the report only.
        angle_err_deg, offset_err_mm: calibrated vs true plane.
        linear: the paper's linear model, or None (reason in ``linear_reason``).
    """

    robot: str
    emitter: str
    plane: Plane
    fit: PlaneCalibration
    true_plane: Plane
    angle_err_deg: float
    offset_err_mm: float
    linear: LinearLaserModel | None
    linear_reason: str = ""
    pose: str = "model"


def true_plane_cam(rig, emitter: str) -> Plane:
    """The emitter's centre plane in the camera frame (from the rig geometry)."""
    return emitter_plane(rig.T_base_cam, rig.emitter(emitter).T_base_emitter)


def _render_capture(scene, rng, camera, emitters, truth_rays=6001):
    from sim.laser_scene import capture
    from sim.render import Renderer

    intr = scene.rig.intrinsics
    with Renderer(scene.model, intr.width, intr.height) as r:
        return capture(scene, r, rng, camera, emitters=emitters, truth_rays=truth_rays)


def calibration_boards(rig, emitter: str, setup: dict):
    """Board poses for calibrating ``emitter`` (yawed and leaning, so the fit is well conditioned)."""
    from sim.laser_scene import Board

    dists = setup["cal_laser"] if emitter == "laser" else setup["cal_stair"]
    yaws = (-20.0, 0.0, 20.0, 0.0)
    leans = (0.0, 12.0, 0.0, -12.0)
    cam_z = float(rig.T_base_cam[2, 3])
    out = []
    for k, x in enumerate(dists):
        yaw, lean = math.radians(yaws[k % 4]), math.radians(leans[k % 4])
        n = np.array([-math.cos(yaw) * math.cos(lean), -math.sin(yaw) * math.cos(lean), math.sin(lean)])
        if emitter == "laser":
            size = (2.0 * x, 0.8 * cam_z + 0.2)
            zc = size[1] / 2 + 0.002
        else:
            size = (2.5 * x, 2.2 * cam_z + 0.6 * x)
            zc = size[1] / 2 + 0.002
        out.append(Board(centre=(x, 0.0, zc), normal=tuple(n), size=size, rgb=(0.82, 0.82, 0.80), name=f"board{k}"))
    return out


def calibrate(rig, emitter: str, seed: int, camera=None, lighting: str = "bright_indoor",
              pose: str = "model") -> LaserCalibration:
    """Calibrate one laser of ``rig`` from rendered board images (and the linear model)."""
    import cv2

    from sim.laser import LaserCamera
    from sim.laser_scene import build_laser_scene

    cam = camera or LaserCamera()
    setup = ROBOT_SETUP[rig.robot]
    params = GREEN_532 if emitter == "laser" else STAIR_532
    intr = rig.intrinsics
    T_cb = invert_transform(rig.T_base_cam)
    views, lin_targets = [], []
    for k, board in enumerate(calibration_boards(rig, emitter, setup)):
        sc = build_laser_scene(rig, lighting=lighting, boards=(board,), name=f"cal_{rig.robot}_{emitter}_{k}")
        cap = _render_capture(sc, frame_rng(seed, "cal", rig.robot, emitter, pose, k), cam, (emitter,), truth_rays=0)
        gid = sc.model.geom(board.name).id
        region = cv2.erode((cap.segmentation == gid).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)
        prof = extract_stripe(cap.image.rgb, params, expected_size=(intr.width, intr.height))
        c, n = board.plane_world()
        target = Plane.from_point_normal(T_cb[:3, :3] @ c + T_cb[:3, 3], T_cb[:3, :3] @ n, "cam")
        views.append(TargetView(prof, target, region, board.name))
        if prof.ok:
            from perception.laser import intersect_rays, pixel_rays

            ui = np.clip(np.round(prof.u).astype(int), 0, intr.width - 1)
            vi = np.clip(np.round(prof.v).astype(int), 0, intr.height - 1)
            keep = region[vi, ui]
            sub = prof.select(keep)
            if sub.ok:
                pts, ok = intersect_rays(pixel_rays(sub.u, sub.v, intr), target)
                zb = (pts @ rig.T_base_cam[:3, :3].T + rig.T_base_cam[:3, 3])[:, 2]
                lin_targets.append((sub, np.where(ok, zb, np.nan)))
    fit = calibrate_laser_plane(views, intr, inlier_threshold=0.003, rng=frame_rng(seed, "ransac", rig.robot, emitter))
    tp = true_plane_cam(rig, emitter)
    if not fit.ok:
        raise RuntimeError(f"calibration of {rig.robot}/{emitter} failed: {fit.reason}")
    # Linear model: the floor reference row from a bare-floor image.
    sc = build_laser_scene(rig, lighting=lighting, name=f"cal_{rig.robot}_{emitter}_floor")
    cap = _render_capture(sc, frame_rng(seed, "cal_floor", rig.robot, emitter, pose), cam, (emitter,), truth_rays=0)
    floor = extract_stripe(cap.image.rgb, params)
    T_be = rig.emitter(emitter).T_base_emitter
    lin, why = calibrate_linear_model(floor, lin_targets, H_m=float(T_be[2, 3]), L_m=rig.floor_distance(emitter),
                                      x0_m=float(T_be[0, 3]))
    return LaserCalibration(rig.robot, emitter, fit.plane, fit, tp, math.degrees(fit.plane.angle_to(tp)),
                            1000.0 * abs(fit.plane.offset - tp.offset), lin, why, pose)


@dataclass
class Pipeline:
    """The measurement pipeline of one robot (calibrated planes + linear models): the stages of
    ``perception.laser.pipeline`` with the calibrated planes, timed (the paper's linear model, which
    reuses the same stripe, outside the timing)."""

    rig: object
    laser: LaserCalibration
    stair: LaserCalibration | None = None
    obstacle_params: ObstacleParams = ObstacleParams()
    stair_params: StairParams = StairParams()

    def obstacles(self, rgb: np.ndarray, params: StripeParams = GREEN_532):
        t0 = time.perf_counter()
        r = obstacles_from_image(rgb, self.rig.intrinsics, self.laser.plane, self.rig.T_base_cam, stripe=params,
                                 params=self.obstacle_params)
        dt = time.perf_counter() - t0
        lin = (measure_obstacles_linear(r.profile, self.laser.linear, self.obstacle_params)
               if self.laser.linear is not None else None)
        return r.profile, r.points, r.exact, lin, dt

    def stairs(self, rgb: np.ndarray):
        t0 = time.perf_counter()
        r = stairs_from_image(rgb, self.rig.intrinsics, self.stair.plane, self.rig.T_base_cam, stripe=STAIR_532,
                              params=self.stair_params)
        dt = time.perf_counter() - t0
        lin = measure_stairs_linear(r.exact, self.stair.linear) if self.stair.linear is not None else None
        return r.profile, r.points, r.exact, lin, dt


def build_pipelines(robots, seed: int, camera=None, with_stairs: bool = True) -> dict:
    """Load each robot's rig and calibrate its lasers (model pose and along-flight stair pose)."""
    from sim.laser_scene import load_rig, stair_laser_along_flight

    out = {}
    for robot in robots:
        rig = load_rig(robot)
        lcal = calibrate(rig, "laser", seed, camera)
        op = ObstacleParams(floor_tol_m=ROBOT_SETUP[robot]["floor_tol"])
        pipes = {"model": Pipeline(rig, lcal, obstacle_params=op)}
        if with_stairs:
            pipes["model"].stair = calibrate(rig, "stair_laser", seed, camera)
            s = ROBOT_SETUP[robot]["stairs"]
            slope = float(np.mean(s["riser"]) / np.mean(s["tread"]))
            pos = rig.stair_laser.T_base_emitter[:3, 3]
            aim = (float(np.mean(s["first"])) + 2.0 * float(np.mean(s["tread"])), -0.2 * s["width"] / 2.5,
                   float(np.mean(s["riser"])))
            ang = math.radians(65.0)
            rig2 = rig.with_stair_laser(stair_laser_along_flight(pos, slope, ang, aim), "along_flight")
            p2 = Pipeline(rig2, lcal, obstacle_params=op)
            p2.stair = calibrate(rig2, "stair_laser", seed, camera, pose="along_flight")
            pipes["along_flight"] = p2
        out[robot] = pipes
    return out
