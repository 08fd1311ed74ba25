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

from dataclasses import dataclass
from functools import lru_cache
import json
import math

import numpy as np

from benchmarks.runner import SetupFailure, error_rows
from core.frame import invert_transform, transform_points
from benchmarks.table3_calibration import (LIGHTING, ROBOT_SETUP, Pipeline, _render_capture, build_pipelines,
                                           frame_rng)
from scenarios.laser import LaserTask

#: The paper's values (seed 001, Tables 3 and 4). Units as printed.
PAPER = {
    "static_max_cm": 0.8, "static_sd_cm": 0.12, "ut_avg_cm": 0.42, "dynamic_avg_cm": 0.11,
    "cnn_small": "88% (44/50)", "cnn_wheelchair": "75% (15/20)", "stair_rate_wheelchair": "80% (4/5 steps)",
    "time_small_ms": 45.0, "time_wheelchair_ms": 50.0,
}

#: A measured obstacle distance within this of the truth is a success (the gate's per-frame outcome);
#: chosen at the paper's order of magnitude (its largest static error is 0.8 cm).
SUCCESS_TOL_M = 0.01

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
