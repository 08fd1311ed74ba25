"""The second paper's Tables 3-4 measurement rows, by simulation with the green line lasers.

What is run (``run_table3``), for the small mecanum robot and the wheelchair (their MJCF rigs):

1. **Calibration** of each laser plane from images of flat boards at several known poses
   (perception.laser_geometry.calibrate_laser_plane, Zhou & Zhang style), and of the paper's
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

Every frame is a record (one row) in ``records.parquet``; ``table3.md`` puts the paper's values
beside the measured ones, ``error_vs_distance.png`` plots the static errors. The CNN rows of the
tables are not measured here (a later issue).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json
import math
from pathlib import Path
import time
import zlib

import numpy as np

from perception.laser import Plane, PlaneCalibration, TargetView, calibrate_laser_plane, triangulate
from perception.laser import (LinearLaserModel, ObstacleParams, StairParams, calibrate_linear_model,
                              measure_obstacles, measure_obstacles_linear, measure_stairs,
                              measure_stairs_linear)
from perception.laser import GREEN_532, STAIR_532, StripeParams, extract_stripe
from core.frame import invert_transform, transform_points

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


def frame_rng(seed: int, *key) -> np.random.Generator:
    """Generator from (run seed, string/int key parts) via SeedSequence (order-independent runs)."""
    parts = [int(seed)] + [zlib.crc32(str(k).encode()) for k in key]
    return np.random.default_rng(np.random.SeedSequence(parts))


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
    T_ce = invert_transform(rig.T_base_cam) @ rig.emitter(emitter).T_base_emitter
    return Plane.from_point_normal(T_ce[:3, 3], T_ce[:3, 1], "cam")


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


def run_static(pipe: Pipeline, seed: int, trials: int, seeds: int, presets=("bright", "dark", "green_floor"), camera=None):
    from scenarios.model import ObstacleSpec
    from sim.laser_scene import build_laser_scene

    rig = pipe.rig
    s = ROBOT_SETUP[rig.robot]
    l, w, h = s["box"]
    recs = []
    for preset in presets:
        light, floor = LIGHTING[preset]
        for x in s["static"]:
            o = ObstacleSpec(kind="box", x_m=x + l / 2, y_m=0.0, size_m=(l, w, h), colour=(0.6, 0.45, 0.3))
            sc = build_laser_scene(rig, lighting=light, floor_rgb=floor, obstacles=(o,), name=f"static_{x}")
            for t in range(trials):
                cap = _render_capture(sc, frame_rng(seed, "static", rig.robot, preset, x, t), camera, ("laser",))
                recs.append(_obstacle_record("static", rig.robot, preset, t, x, cap, sc, pipe))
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


def run_ut(pipe: Pipeline, seed: int, trials: int, camera=None):
    from scenarios.model import ObstacleSpec
    from sim.laser_scene import build_laser_scene

    rig = pipe.rig
    s = ROBOT_SETUP[rig.robot]
    l, w, h = s["ut_size"]
    recs = []
    for kind in ("u_block", "t_block"):
        for x in s["ut"]:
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


# --------------------------------------------------------------------------------------------
# report


def _cm(x: float) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{100 * x:.2f} cm"


def summarise(df, cals: list[LaserCalibration]) -> dict:
    """The numbers of the table (metres unless named otherwise)."""
    import pandas as pd

    out: dict = {}
    for robot in sorted(df["robot"].unique()):
        r = {}
        d = df[df["robot"] == robot]
        for tag in ("exact", "linear"):
            st = d[(d["experiment"] == "static") & (d["preset"] == "bright")]
            if len(st):
                per_trial_max = st.groupby("trial")[f"{tag}_error_m"].apply(lambda e: np.nanmax(np.abs(e)) if e.notna().any() else np.nan)
                r[f"static_max_{tag}"] = float(per_trial_max.mean())
                r[f"static_sd_{tag}"] = float(st[f"{tag}_error_m"].std(ddof=1))
                r[f"static_found_{tag}"] = float(st[f"{tag}_found"].mean())
            for preset in LIGHTING:
                sp = d[(d["experiment"] == "static") & (d["preset"] == preset)]
                if len(sp):
                    r[f"preset_{preset}_max_{tag}"] = float(np.nanmax(np.abs(sp[f"{tag}_error_m"]))) if sp[f"{tag}_error_m"].notna().any() else math.nan
                    r[f"preset_{preset}_mean_{tag}"] = float(np.nanmean(np.abs(sp[f"{tag}_error_m"]))) if sp[f"{tag}_error_m"].notna().any() else math.nan
                    r[f"preset_{preset}_found_{tag}"] = float(sp[f"{tag}_found"].mean())
            ss = d[d["experiment"] == "static_seeds"]
            if len(ss):
                e = ss[f"{tag}_error_m"]
                r[f"seeds_max_{tag}"] = float(np.nanmax(np.abs(e))) if e.notna().any() else math.nan
                r[f"seeds_sd_{tag}"] = float(e.std(ddof=1))
                r[f"seeds_found_{tag}"] = float(ss[f"{tag}_found"].mean())
                r["seeds_n"] = int(len(ss))
            ut = d[d["experiment"].isin(["u_block", "t_block"])]
            if len(ut):
                r[f"ut_avg_{tag}"] = float(np.nanmean(np.abs(ut[f"{tag}_error_m"])))
                r[f"ut_found_{tag}"] = float(ut[f"{tag}_found"].mean())
            dy = d[d["experiment"] == "dynamic"]
            if len(dy):
                r[f"dynamic_avg_{tag}"] = float(np.nanmean(np.abs(dy[f"{tag}_error_m"])))
                r[f"dynamic_found_{tag}"] = float(dy[f"{tag}_found"].mean())
            stq = d[d["experiment"] == "stairs"]
            for pose in sorted(stq["pose"].dropna().unique()) if len(stq) else []:
                sp = stq[stq["pose"] == pose]
                r[f"stairs_{pose}_rate_{tag}"] = float(sp[f"{tag}_recognised"].mean())
                r[f"stairs_{pose}_n"] = int(len(sp))
                r[f"stairs_{pose}_count_ok_{tag}"] = float((sp[f"{tag}_steps"] == sp["true_steps"]).mean())
                r[f"stairs_{pose}_riser_err_med_{tag}"] = float(np.nanmedian(sp[f"{tag}_max_riser_err_m"]))
                r[f"stairs_{pose}_tread_err_med_{tag}"] = float(np.nanmedian(sp[f"{tag}_max_tread_err_m"]))
        r["time_median_ms"] = float(1000 * d["t_pipeline_s"].median())
        pt = d["point_err_median_m"].dropna() if "point_err_median_m" in d else pd.Series(dtype=float)
        r["point_err_median_m"] = float(pt.median()) if len(pt) else math.nan
        out[robot] = r
    out["calibration"] = [{"robot": c.robot, "emitter": c.emitter, "pose": c.pose, "angle_err_deg": c.angle_err_deg,
                           "offset_err_mm": c.offset_err_mm, "rms_mm": 1000 * c.fit.rms, "points": c.fit.n_points,
                           "views": c.fit.n_views,
                           "linear_k_mm_per_px": 1000 * c.linear.k_m_per_px if c.linear else math.nan,
                           "linear_rms_mm": 1000 * c.linear.rms_m if c.linear else math.nan} for c in cals]
    return out


def render_markdown(summary: dict, args_text: str) -> str:
    robots = [r for r in ("mecanum_robot", "wheelchair") if r in summary]
    names = {"mecanum_robot": "small robot", "wheelchair": "wheelchair"}
    head = "| Metric | Paper | " + " | ".join(f"{names[r]}: exact | {names[r]}: linear (eqs. 1-2, 7-15)" for r in robots) + " |"
    sep = "|" + "---|" * (2 + 2 * len(robots))
    rows = [head, sep]

    def row(label, paper, key, fmt=_cm, extra=None):
        cells = []
        for r in robots:
            for tag in ("exact", "linear"):
                v = summary[r].get(f"{key}_{tag}") if key else None
                cells.append(fmt(v) if v is not None else "n/a")
        if extra:
            cells = extra
        rows.append(f"| {label} | {paper} | " + " | ".join(cells) + " |")

    pct = lambda v: "n/a" if v is None or not math.isfinite(v) else f"{100 * v:.0f}%"  # noqa: E731
    row("Static obstacle error, max (mean over 3 trials of the largest error across distances)",
        "0.8 cm max (3 trials)", "static_max")
    row("Static obstacle error, SD over the 3 trials", "SD 0.12 cm", "static_sd")
    n_seeds = summary[robots[0]].get("seeds_n", 0) if robots else 0
    row(f"Static obstacle error, max over {n_seeds} random seeds", "-", "seeds_max")
    row(f"Static obstacle error, SD over {n_seeds} random seeds", "-", "seeds_sd")
    for preset in LIGHTING:
        row(f"Static, {preset.replace('_', ' ')} preset: max error (3 trials)", "robust to illumination, green floor" if preset != "bright" else "-",
            f"preset_{preset}_max")
        row(f"Static, {preset.replace('_', ' ')} preset: obstacle found", "-", f"preset_{preset}_found", fmt=pct)
    row("U-/T-shaped obstacle error, mean |error| (3 trials)", "0.42 cm avg (3 trials)", "ut_avg")
    row("Dynamic obstacle error, mean |error| (3 trials x 6 frames)", "0.11 cm avg (constant distance)", "dynamic_avg")
    row("Obstacle classification (CNN)", "88% (44/50) small robot; 75% (15/20) wheelchair", None,
        extra=["not yet measured"] * (2 * len(robots)))
    for pose in ("model", "along_flight"):
        row(f"Stair recognition rate, stair laser pose `{pose}` (count right, every riser and tread within 1 cm)",
            "80% (4/5 steps), wheelchair", f"stairs_{pose}_rate", fmt=pct)
        row(f"Stair step count right, pose `{pose}`", "-", f"stairs_{pose}_count_ok", fmt=pct)
    cells = []
    for r in robots:
        cells += [f"{summary[r]['time_median_ms']:.2f} ms", "(same stripe)"]
    rows.append(f"| Processing time per frame (extraction + triangulation + obstacles/stairs, median, 1 process) | "
                f"45 ms small robot; 50 ms wheelchair | " + " | ".join(cells) + " |")
    cal = ["", "## Laser-plane calibration (calibrated plane vs the model's plane)", "",
           "| robot | laser | pose | angle error | offset error | fit RMS | points | views | linear T_max/t_m | linear height RMS |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for c in summary["calibration"]:
        cal.append(f"| {c['robot']} | {c['emitter']} | {c['pose']} | {c['angle_err_deg']:.4f} deg | {c['offset_err_mm']:.3f} mm | "
                   f"{c['rms_mm']:.3f} mm | {c['points']} | {c['views']} | {c['linear_k_mm_per_px']:.4f} mm/px | {c['linear_rms_mm']:.2f} mm |")
    notes = [
        "", "## Notes", "",
        "* Error = measured - true distance of the obstacle's front (base x, the robot's forward axis).",
        "  'exact' = camera ray intersected with the calibrated laser plane; 'linear' = the paper's eqs. 1-2 / 7-9",
        "  (obstacles) and 10-15 (stairs, eq. 15 corrected to S_n = (T_n - T_{n+1}) L / H), with its floor reference row",
        "  and T_max/t_m fitted on the same calibration images and H, L from the rig.",
        "* Every random draw (noise, speckle, scene jitter) comes from SeedSequence(run seed, experiment, robot, index).",
        "* The CNN classification rows belong to a later issue and are not measured.",
        f"* Command: `wheelsim table3 {args_text}`",
    ]
    return "\n".join(["# Tables 3-4: line-laser measurement rows (simulation)", ""] + rows + cal + notes) + "\n"


def plot_errors(df, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    robots = [r for r in ("mecanum_robot", "wheelchair") if r in set(df["robot"])]
    fig, axes = plt.subplots(1, max(1, len(robots)), figsize=(6 * max(1, len(robots)), 4), squeeze=False)
    for ax, robot in zip(axes[0], robots):
        d = df[(df["robot"] == robot) & (df["experiment"].isin(["static", "static_seeds"]))]
        for tag, mk in (("exact", "o"), ("linear", "x")):
            for preset, col in (("bright", "C0"), ("dark", "C1"), ("green_floor", "C2")):
                s = d[(d["preset"] == preset) & (d["experiment"] == "static")]
                if len(s):
                    ax.plot(100 * s["true_distance_m"], 100 * s[f"{tag}_error_m"], mk, color=col, alpha=0.7,
                            label=f"{tag}, {preset} (3 trials)")
            s = d[d["experiment"] == "static_seeds"]
            if len(s):
                ax.plot(100 * s["true_distance_m"], 100 * s[f"{tag}_error_m"], mk, color="0.5", alpha=0.5,
                        label=f"{tag}, random seeds")
        ax.axhline(0.8, color="r", lw=0.8, ls="--", label="paper max 0.8 cm")
        ax.axhline(-0.8, color="r", lw=0.8, ls="--")
        ax.set_xlabel("true distance to the obstacle front (cm, base x)")
        ax.set_ylabel("distance error (cm)")
        ax.set_title(robot)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def run_table3(out: Path, seed: int = 0, trials: int = 3, seeds: int = 20, flights: int = 20,
               robots=("mecanum_robot", "wheelchair"), progress: bool = True, args_text: str = "") -> dict:
    """Run every experiment and write table3.md, records.parquet, error_vs_distance.png, summary.json."""
    import pandas as pd

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    say = print if progress else (lambda *a, **k: None)
    pipes = build_pipelines(robots, seed)
    cals = []
    for robot in robots:
        for pose, p in pipes[robot].items():
            if pose == "model":
                cals.append(p.laser)
            cals.append(p.stair)
    say(f"calibrated {len(cals)} lasers in {time.perf_counter() - t0:.0f} s")
    recs = []
    for robot in robots:
        p = pipes[robot]["model"]
        for name, fn in (("static", lambda: run_static(p, seed, trials, seeds)), ("U/T", lambda: run_ut(p, seed, trials)),
                         ("dynamic", lambda: run_dynamic(p, seed, trials))):
            t1 = time.perf_counter()
            recs += fn()
            say(f"{robot}: {name} done in {time.perf_counter() - t1:.0f} s")
        for pose, pp in pipes[robot].items():
            t1 = time.perf_counter()
            recs += run_stairs(pp, seed, flights, pose)
            say(f"{robot}: stairs ({pose}) done in {time.perf_counter() - t1:.0f} s")
    df = pd.DataFrame.from_records(recs)
    summary = summarise(df, cals)
    files = {"records": out / "records.parquet", "markdown": out / "table3.md", "plot": out / "error_vs_distance.png",
             "summary": out / "summary.json"}
    df.to_parquet(files["records"], index=False)
    files["markdown"].write_text(render_markdown(summary, args_text))
    plot_errors(df, files["plot"])
    manifest = {"seed": seed, "trials": trials, "seeds": seeds, "flights": flights, "robots": list(robots),
                "wall_s": time.perf_counter() - t0, "frames": int(len(df)), "summary": summary,
                "rigs": {r: pipes[r]["model"].rig.source for r in robots}}
    try:
        import mujoco
        manifest["mujoco"] = mujoco.__version__
    except Exception:  # noqa: BLE001
        pass
    files["summary"].write_text(json.dumps(manifest, indent=2, default=float))
    return {"files": files, "summary": summary, "df": df}
