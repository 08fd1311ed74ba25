"""The second paper's Tables 3-4 measurement rows, by simulation with the green line lasers.

What is run (``run_table3``), for the small mecanum robot and the wheelchair (their MJCF rigs):

1. **Calibration** of each laser plane from images of flat boards at several known poses
   (perception.laser.calibrate_laser_plane, Zhou & Zhang style), and of the paper's
   linear model (floor reference row + T_max/t_m). Every measurement below uses the *calibrated*
   plane, never the plane copied from the model; the calibration's own error against the true
   plane is reported.
2. **Static obstacle**: a 0.4 m tall box whose front face is at a grid of distances (base x),
   3 trials per distance (the paper's protocol) in each lighting preset (bright, dark, green
   floor), and ``seeds`` randomised trials (distance, lateral offset, yaw, colour) in the bright
   preset. Error = measured distance - front-face x.
3. **U- and T-shaped obstacles** (sim.props u_block / t_block), 3 trials per distance.
4. **Dynamic obstacle**: the two-wheeled robot (a cylinder) moving sideways at a constant distance
   (wheelchair: 0.2 m cylinder at 0.1 m/s; small robot: 0.1 m at 0.02 m/s, which keeps it in its
   narrow view), 6 frames 1 s apart (the paper's Fig. 22), 3 trials. Error against the cylinder's
   nearest point.
5. **Stair recognition**: random flights of 2-5 steps; recognised = step count right and every
   riser and tread within 1 cm (the paper's criterion). Two stair-laser poses: the MJCF site's
   (``model``) and a sheet aimed along the flight (``along_flight``,
   sim.laser_scene.stair_laser_along_flight), because the model pose's stripe drifts sideways
   out of the camera's view after about three steps (measured: see the report).
6. **Processing time per frame**: stripe extraction + triangulation + obstacle and stair
   measurement, median over all frames, one process.

The tasks are catalogued (``scenarios/catalogue/table3.yaml``, :mod:`scenarios.laser`) and run
through the shared runner (:mod:`benchmarks.runner`: workers, shards, resume, error rows); every
frame is a record (one row, with ``row_key``, ``outcome``, ``success`` and ``abs_error_m`` for the
gate) in ``records.parquet``; :mod:`benchmarks.table3_report` writes ``table3.md`` with the
paper's values beside the measured ones. The CNN rows are not measured here.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
import json
import math
import time

import numpy as np

from benchmarks.runner import SetupFailure, error_rows
from core.frame import invert_transform, transform_points
from core.seeding import rng
from perception.laser import (GREEN_532, STAIR_532, LinearLaserModel, ObstacleParams, Plane, PlaneCalibration,
                              StairParams, StripeParams, TargetView, calibrate_laser_plane, calibrate_linear_model,
                              emitter_plane, extract_stripe, measure_obstacles, measure_obstacles_linear,
                              measure_stairs, measure_stairs_linear, triangulate)
from scenarios.laser import LaserTask

#: The paper's values (seed 001, Tables 3 and 4). Units as printed.
PAPER = {
    "static_max_cm": 0.8, "static_sd_cm": 0.12, "ut_avg_cm": 0.42, "dynamic_avg_cm": 0.11,
    "cnn_small": "88% (44/50)", "cnn_wheelchair": "75% (15/20)", "stair_rate_wheelchair": "80% (4/5 steps)",
    "time_small_ms": 45.0, "time_wheelchair_ms": 50.0,
}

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


#: A measured obstacle distance within this of the truth is a success (the gate's per-frame outcome);
#: chosen at the paper's order of magnitude (its largest static error is 0.8 cm).
SUCCESS_TOL_M = 0.01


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
    """The measurement pipeline of one robot (calibrated planes + linear models), with timing."""

    rig: object
    laser: LaserCalibration
    stair: LaserCalibration | None = None
    obstacle_params: ObstacleParams = ObstacleParams()
    stair_params: StairParams = StairParams()
    times: list = field(default_factory=list)

    def obstacles(self, rgb: np.ndarray, params: StripeParams = GREEN_532):
        t0 = time.perf_counter()
        prof = extract_stripe(rgb, params, expected_size=(self.rig.intrinsics.width, self.rig.intrinsics.height))
        pts = triangulate(prof, self.rig.intrinsics, self.laser.plane)
        ex = measure_obstacles(pts, self.rig.T_base_cam, self.obstacle_params)
        dt = time.perf_counter() - t0
        self.times.append(dt)
        lin = (measure_obstacles_linear(prof, self.laser.linear, self.obstacle_params)
               if self.laser.linear is not None else None)
        return prof, pts, ex, lin, dt

    def stairs(self, rgb: np.ndarray):
        t0 = time.perf_counter()
        prof = extract_stripe(rgb, STAIR_532, expected_size=(self.rig.intrinsics.width, self.rig.intrinsics.height))
        pts = triangulate(prof, self.rig.intrinsics, self.stair.plane)
        ex = measure_stairs(pts, self.rig.T_base_cam, self.stair_params)
        dt = time.perf_counter() - t0
        self.times.append(dt)
        lin = measure_stairs_linear(ex, self.stair.linear) if self.stair.linear is not None else None
        return prof, pts, ex, lin, dt


def _truth_on(cap, scene, prefix: str, emitter: str = "laser") -> tuple[float, float, float, int]:
    """(distance, height, depth, n) of the visible truth hits on geoms named ``prefix*`` (base frame)."""
    tr = cap.truth[emitter]
    ids = scene.geom_ids(prefix)
    m = tr.visible & np.isin(tr.geom, ids)
    if not m.any():
        return math.nan, math.nan, math.nan, 0
    P = transform_points(invert_transform(cap.T_world_base), tr.points[m])
    return float(P[:, 0].min()), float(P[:, 2].max()), float(np.ptp(P[:, 0])), int(m.sum())


def _obstacle_record(kind, robot, preset, trial, x_front, cap, scene, pipe: Pipeline, prefix="obstacle0", extra=None):
    prof, pts, ex, lin, dt = pipe.obstacles(cap.image.rgb)
    td, th, tdep, tn = _truth_on(cap, scene, prefix)
    rec = {"experiment": kind, "robot": robot, "preset": preset, "trial": trial, "true_distance_m": x_front,
           "truth_hit_distance_m": td, "truth_height_m": th, "truth_depth_m": tdep, "truth_hits": tn,
           "n_stripe": len(prof), "reason": ex.reason, "t_pipeline_s": dt, "exposure": cap.image.exposure}
    # Exact: the obstacle nearest the true front face (the pipeline may also see others).
    def pick(m):
        if m is None or not m.ok or not m.obstacles:
            return None
        return min(m.obstacles, key=lambda o: abs(o.distance_m - x_front))
    for tag, m in (("exact", ex), ("linear", lin)):
        o = pick(m)
        rec[f"{tag}_found"] = o is not None
        rec[f"{tag}_distance_m"] = o.distance_m if o else math.nan
        rec[f"{tag}_height_m"] = o.height_m if o else math.nan
        rec[f"{tag}_depth_m"] = o.depth_m if o else math.nan
        rec[f"{tag}_error_m"] = (o.distance_m - x_front) if o else math.nan
    if pts.ok:
        d = cap.truth["laser"].polyline_distance(transform_points(cap.T_world_cam, pts.points))
        rec["point_err_median_m"] = float(np.median(d))
        rec["point_err_p95_m"] = float(np.percentile(d, 95))
    if extra:
        rec.update(extra)
    return rec


def run_static(pipe: Pipeline, seed: int, trials: int, preset: str = "bright", camera=None, distances=None):
    """A box at each grid distance, ``trials`` frames each, in one lighting preset."""
    from scenarios.model import ObstacleSpec
    from sim.laser_scene import build_laser_scene

    rig = pipe.rig
    s = ROBOT_SETUP[rig.robot]
    l, w, h = s["box"]
    recs = []
    light, floor = LIGHTING[preset]
    for x in distances or s["static"]:
        o = ObstacleSpec(kind="box", x_m=x + l / 2, y_m=0.0, size_m=(l, w, h), colour=(0.6, 0.45, 0.3))
        sc = build_laser_scene(rig, lighting=light, floor_rgb=floor, obstacles=(o,), name=f"static_{x}")
        for t in range(trials):
            cap = _render_capture(sc, frame_rng(seed, "static", rig.robot, preset, x, t), camera, ("laser",))
            recs.append(_obstacle_record("static", rig.robot, preset, t, x, cap, sc, pipe))
    return recs


def run_static_seeds(pipe: Pipeline, seed: int, seeds: int, camera=None):
    """``seeds`` boxes at random distance, lateral offset, yaw and colour (bright preset)."""
    from scenarios.model import ObstacleSpec
    from sim.laser_scene import build_laser_scene

    rig = pipe.rig
    s = ROBOT_SETUP[rig.robot]
    l, w, h = s["box"]
    recs = []
    lo, hi = s["static_range"]
    for k in range(seeds):
        g = frame_rng(seed, "static_seed", rig.robot, k)
        x = float(g.uniform(lo, hi))
        y = float(g.uniform(-0.3, 0.3) * w)
        yaw = float(g.uniform(-5.0, 5.0))
        colour = tuple(float(c) for c in g.uniform(0.2, 0.9, size=3))
        # Front-face x of a yawed box: the nearest corner.
        xc = x + l / 2 * math.cos(math.radians(yaw)) + w / 2 * abs(math.sin(math.radians(yaw)))
        o = ObstacleSpec(kind="box", x_m=xc, y_m=y, yaw_deg=yaw, size_m=(l, w, h), colour=colour)
        sc = build_laser_scene(rig, obstacles=(o,), name=f"seed_{k}")
        cap = _render_capture(sc, g, camera, ("laser",))
        # The nearest lit point is on the front face; its truth is the truth hits' nearest.
        td, _, _, _ = _truth_on(cap, sc, "obstacle0")
        recs.append(_obstacle_record("static_seeds", rig.robot, "bright", k, td if math.isfinite(td) else x, cap, sc,
                                     pipe, extra={"yaw_deg": yaw, "y_m": y}))
    return recs


def run_ut(pipe: Pipeline, seed: int, trials: int, camera=None, kinds=("u_block", "t_block"), distances=None):
    from scenarios.model import ObstacleSpec
    from sim.laser_scene import build_laser_scene

    rig = pipe.rig
    s = ROBOT_SETUP[rig.robot]
    l, w, h = s["ut_size"]
    recs = []
    for kind in kinds:
        for x in distances or s["ut"]:
            o = ObstacleSpec(kind=kind, x_m=x + l / 2, y_m=0.0, size_m=(l, w, h), colour=(0.7, 0.7, 0.65))
            sc = build_laser_scene(rig, obstacles=(o,), name=f"{kind}_{x}")
            for t in range(trials):
                cap = _render_capture(sc, frame_rng(seed, kind, rig.robot, x, t), camera, ("laser",))
                recs.append(_obstacle_record(kind, rig.robot, "bright", t, x, cap, sc, pipe))
    return recs


def run_dynamic(pipe: Pipeline, seed: int, trials: int, frames: int = 6, camera=None):
    from scenarios.model import ObstacleSpec
    from sim.laser_scene import build_laser_scene

    rig = pipe.rig
    s = ROBOT_SETUP[rig.robot]
    speed = s["dynamic_speed"]
    l, w, h = s["robot_size"]
    xc = s["dynamic_x"] + l / 2
    recs = []
    for t in range(trials):
        y0 = -0.5 * speed * (frames - 1)
        o = ObstacleSpec(kind="two_wheel_robot", x_m=xc, y_m=y0, size_m=(l, w, h), colour=(0.3, 0.35, 0.8),
                         velocity_mps=(0.0, speed))
        sc = build_laser_scene(rig, obstacles=(o,), name=f"dynamic_{t}")
        body = sc.obstacles[0].body
        for f in range(frames):
            sc.set_body_xy(body, 0.0, speed * f)
            cap = _render_capture(sc, frame_rng(seed, "dynamic", rig.robot, t, f), camera, ("laser",))
            recs.append(_obstacle_record("dynamic", rig.robot, "bright", t, xc - l / 2, cap, sc, pipe,
                                         extra={"frame": f, "y_m": y0 + speed * f}))
    return recs


def run_stairs(pipe: Pipeline, seed: int, flights: int, pose: str, camera=None):
    from scenarios.model import StairsSpec
    from sim.laser_scene import build_laser_scene

    rig = pipe.rig
    s = ROBOT_SETUP[rig.robot]["stairs"]
    recs = []
    for k in range(flights):
        g = frame_rng(seed, "stairs", rig.robot, pose, k)
        n = int(g.integers(2, 6))
        riser = float(g.uniform(*s["riser"]))
        tread = float(g.uniform(*s["tread"]))
        first = float(g.uniform(*s["first"]))
        spec = StairsSpec(steps=n, riser_m=riser, tread_m=tread, width_m=s["width"], colour=(0.55, 0.5, 0.45))
        sc = build_laser_scene(rig, stairs=spec, stairs_origin=(first, 0.0, 0.0), name=f"stairs_{k}")
        cap = _render_capture(sc, g, camera, ("stair_laser",), truth_rays=0)
        prof, pts, ex, lin, dt = pipe.stairs(cap.image.rgb)
        rec = {"experiment": "stairs", "robot": rig.robot, "preset": "bright", "pose": pose, "trial": k,
               "true_steps": n, "true_riser_m": riser, "true_tread_m": tread, "first_riser_m": first,
               "n_stripe": len(prof), "reason": ex.reason, "t_pipeline_s": dt, "exposure": cap.image.exposure}
        for tag, m in (("exact", ex), ("linear", lin)):
            if m is None or not m.ok:
                rec.update({f"{tag}_steps": 0, f"{tag}_max_riser_err_m": math.nan, f"{tag}_max_tread_err_m": math.nan,
                            f"{tag}_recognised": False})
                continue
            re = np.abs(m.risers - riser)
            te = np.abs(m.treads - tread) if m.n_steps > 1 else np.zeros(0)
            rec[f"{tag}_steps"] = m.n_steps
            rec[f"{tag}_max_riser_err_m"] = float(re.max()) if re.size else math.nan
            rec[f"{tag}_max_tread_err_m"] = float(te.max()) if te.size else 0.0
            rec[f"{tag}_recognised"] = bool(m.n_steps == n and re.max() <= 0.01 and (te.size == 0 or te.max() <= 0.01))
            rec[f"{tag}_risers_m"] = json.dumps([round(float(v), 5) for v in m.risers])
            rec[f"{tag}_treads_m"] = json.dumps([round(float(v), 5) for v in m.treads])
        recs.append(rec)
    return recs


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




@lru_cache(maxsize=8)
def _pipelines_for(robot: str, seed: int) -> dict:
    """The calibrated pipelines of one robot, once per worker process (deterministic given the seed)."""
    return build_pipelines((robot,), seed)[robot]


def _calibration_rows(pipes: dict) -> list[dict]:
    cals = [pipes["model"].laser] + [p.stair for p in pipes.values()]
    rows = []
    for c in cals:
        rows.append({"experiment": "calibration", "robot": c.robot, "emitter": c.emitter, "pose": c.pose,
                     "angle_err_deg": c.angle_err_deg, "offset_err_mm": c.offset_err_mm, "rms_mm": 1000 * c.fit.rms,
                     "points": c.fit.n_points, "views": c.fit.n_views,
                     "linear_k_mm_per_px": 1000 * c.linear.k_m_per_px if c.linear else math.nan,
                     "linear_rms_mm": 1000 * c.linear.rms_m if c.linear else math.nan,
                     "outcome": "ok", "success": True, "abs_error_m": c.offset_err_mm / 1000.0})
    return rows


def _judge(rec: dict) -> dict:
    """The gate's per-frame columns: ``outcome``, ``success``, ``abs_error_m`` (exact triangulation)."""
    if rec["experiment"] == "stairs":
        ok = bool(rec["exact_recognised"])
        return {"outcome": "recognised" if ok else ("miscounted" if rec["exact_steps"] else "missed"),
                "success": ok, "abs_error_m": float(rec["exact_max_riser_err_m"])}
    err = rec["exact_error_m"]
    if not rec["exact_found"]:
        return {"outcome": "missed", "success": False, "abs_error_m": math.nan}
    ok = abs(err) <= SUCCESS_TOL_M
    return {"outcome": "ok" if ok else "off", "success": bool(ok), "abs_error_m": abs(float(err))}


#: Wall-clock columns: kept out of records.parquet (identical across runs) and written to timings.parquet.
TIMING_COLUMNS = ("t_pipeline_s", "wall_detect_ms", "cpu_detect_ms", "wall_laser_ms", "cpu_laser_ms")


@dataclass(frozen=True)
class Table3Experiment:
    """The Table 3-4 line-laser experiment for the shared runner (picklable)."""

    laser_tasks: tuple[LaserTask, ...]
    run_seed: int = 0
    name: str = "table3"

    def tasks(self) -> tuple[LaserTask, ...]:
        return self.laser_tasks

    def n_rows(self, t: LaserTask) -> int:
        s = ROBOT_SETUP[t.robot]
        if t.kind == "calibration":
            return 3
        if t.kind == "static":
            return len(t.distances_m or s["static"]) * t.trials
        if t.kind in ("u_block", "t_block"):
            return len(t.distances_m or s["ut"]) * t.trials
        if t.kind == "dynamic":
            return t.trials * t.frames
        if t.kind == "cnn":
            from benchmarks.cnn.cases import TABLE3_MIX, TABLE4_MIX

            return sum(n for _, n, _ in (TABLE3_MIX if t.robot == "mecanum_robot" else TABLE4_MIX))
        return t.count

    def key_payload(self, t: LaserTask) -> dict:
        return {"experiment": self.name, "task": t.model_dump(mode="json"), "setup": ROBOT_SETUP[t.robot],
                "lighting": LIGHTING, "tol_m": SUCCESS_TOL_M}

    def task_columns(self, t: LaserTask) -> dict:
        # The gate tests each row; rows too small to test alone are pooled per robot.
        return {"row_key": f"{t.robot}:{t.row}", "pool_key": t.robot, "task_kind": t.kind, "task_robot": t.robot}

    def run_task(self, t: LaserTask, sinks=(), key: str = "") -> list[dict]:
        if t.kind == "cnn":
            return _cnn_rows(t, self.run_seed, self.n_rows(t))
        try:
            pipes = _pipelines_for(t.robot, self.run_seed)
        except Exception as exc:
            raise SetupFailure(f"{t.id}: calibration failed: {type(exc).__name__}: {exc}") from exc
        seed, p = self.run_seed, pipes["model"]
        try:
            if t.kind == "calibration":
                recs = _calibration_rows(pipes)
            elif t.kind == "static":
                recs = run_static(p, seed, t.trials, t.preset, distances=t.distances_m)
            elif t.kind == "static_seeds":
                recs = run_static_seeds(p, seed, t.count)
            elif t.kind in ("u_block", "t_block"):
                recs = run_ut(p, seed, t.trials, kinds=(t.kind,), distances=t.distances_m)
            elif t.kind == "dynamic":
                recs = run_dynamic(p, seed, t.trials, frames=t.frames)
            else:
                recs = run_stairs(pipes[t.pose], seed, t.count, t.pose)
        except Exception as exc:  # a measurement that raises: error rows (persisted, like a frame error)
            return error_rows(t.id, self.n_rows(t), exc)
        rows = []
        for i, rec in enumerate(recs):
            judged = {} if t.kind == "calibration" else _judge(rec)
            rows.append({"scenario_id": t.id, "frame_index": i, **rec, **judged, "error": ""})
        return rows


def _cnn_rows(t: LaserTask, seed: int, n: int) -> list[dict]:
    """The CNN classification cases (benchmarks/cnn/cases.py) as frames: success = right class."""
    try:
        from benchmarks.cnn.rows import case_records
        from perception.cnn.infer import Detector

        det = Detector()
    except Exception as exc:
        raise SetupFailure(f"{t.id}: CNN detector unavailable: {type(exc).__name__}: {exc}") from exc
    try:
        recs = case_records(seed, t.robot, detector=det)
    except Exception as exc:
        return error_rows(t.id, n, exc)
    rows = []
    for i, r in enumerate(recs):
        outcome = "correct" if r["correct"] else ("wrong_class" if r["pred_cls"] is not None else "not_found")
        rows.append({"scenario_id": t.id, "frame_index": i, "experiment": "cnn", **r,
                     "pred_cls": "" if r["pred_cls"] is None else str(r["pred_cls"]), "outcome": outcome,
                     "success": bool(r["correct"]), "abs_error_m": math.nan, "error": ""})
    return rows


def run_table3(out, tasks: tuple[LaserTask, ...], seed: int = 0, workers: int = 1, progress: bool = True,
               report=None, backend: str = "local", address: str | None = None):
    """Run (or resume) the tasks through the shared runner; returns the rows (timings included)."""
    from benchmarks.runner import run

    return run(Table3Experiment(tuple(tasks), seed), out, workers=workers, progress=progress, report=report,
               backend=backend, address=address)
