"""``wheelsim bench ramp``: speed of the incline detector on 640 x 480 frames, on one core.

Measurements, all in one run so that they share the machine's state:

1. **Hot loop**: ``detect_ramps`` on a cycle of prepared frames (noisy analytic ramp frames
   from :mod:`perception.ramp_synth`), per stage and total: median, p90, Hz (= 1 / median).
   Target: >= 530 Hz median (the paper's figure for C++ PCL on an i5).
2. **Interleaved with rendering**: each iteration renders a noisy frame of a MuJoCo ramp scene
   (``sim.scene`` + ``sim.render`` + ``sim.sensors``, EGL) and then detects on it; only the
   detector is timed, with its caches cold from the render. Target: >= 250 Hz, p90 < 4 ms.
3. **Open3D baseline**: a straightforward implementation of the same steps with Open3D on the
   same frames: voxel grid, statistical outlier removal, normals (hybrid k-d tree search),
   clustering (DBSCAN, Open3D has no region growing), ``segment_plane`` per cluster and the
   convex hull of each plane's inliers. Target: the detector >= 50x faster (median vs median).
4. **Input formats** (issue 15): the hot loop's frames as a Frame, an organized (H, W, 3) array,
   an unorganized (N, 3) cloud (~300k points, shuffled) and the Frame of the mm-rounded depth (a
   16-bit PNG), round robin; wall and CPU time. Targets: Frame >= 530 Hz, organized <= 1.2x the
   Frame, unorganized 250k points <= 100 ms.
5. ``--pcl``: the PCL reference (``benchmarks/perf/pcl_ref``: integral-image normals and
   OrganizedMultiPlaneSegmentation, built with cmake when ``libpcl-dev`` is installed; without it
   the bench says so) on the same organized frames: time ratio, slope and width errors of both
   against the ground truth. Goal: >= 2x PCL at equal or smaller error.
6. ``--consistency K``: K rendered frames of every Table I scenario in every format, counted
   against the Frame within issue 15's tolerance.

The figures are printed and written to ``runs/bench/ramp.json`` (or ``--json``) with the commit,
CPU model and load average (:mod:`benchmarks.perf._record`).

One core: OpenCV's thread pool is set to 1 and ``OMP_NUM_THREADS=1`` is set before Open3D is
imported (Open3D's RANSAC is seeded with ``o3d.utility.random.seed(0)`` for repeatability).
Benchmarks print figures; they are not tests: the exit code is 0 unless something fails to run.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time

import numpy as np

TARGET_HOT_HZ = 530.0
TARGET_INTERLEAVED_HZ = 250.0
TARGET_INTERLEAVED_P90_S = 0.004
TARGET_RATIO = 50.0
TARGET_ORGANIZED_RATIO = 1.2  # organized (H, W, 3) arrays within 1.2x of the Frame path (issue 15)
TARGET_UNORGANIZED_S = 0.100  # unorganized clouds of ~250k points (issue 15)
TARGET_PCL_RATIO = 2.0  # >= 2x PCL's organized segmentation at equal or smaller error (issue 15)


def _synth(n: int, seed: int):
    """``n`` noisy analytic ramp frames with their ground truth (SynthFrame)."""
    from perception import ramp_synth as rs

    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        out.append(rs.ramp_scene(slope_deg=float(rng.uniform(2.0, 10.0)), width=float(rng.uniform(0.8, 2.0)),
                                 run=float(rng.uniform(1.2, 2.5)), distance=float(rng.uniform(0.3, 2.0)),
                                 offset_deg=float(rng.uniform(-40.0, 40.0)), descending=bool(i % 4 == 3),
                                 noise=True, rng=rng))
    return out


def _frames(n: int, seed: int):
    return [sf.frame for sf in _synth(n, seed)]


def _stats(ts: list[float]) -> dict:
    a = np.asarray(ts)
    med = float(np.median(a))
    return {"n": int(len(a)), "median_s": med, "p90_s": float(np.quantile(a, 0.9)), "min_s": float(a.min()),
            "hz": 1.0 / med if med > 0 else math.inf}


def hot_loop(frames, params, iters: int) -> dict:
    from perception.ramp import detect_ramps

    for f in frames:  # warm-up
        detect_ramps(f, params)
    total, cpu, stages = [], [], {}
    for i in range(iters):
        f = frames[i % len(frames)]
        t, c = time.perf_counter(), time.process_time()
        r = detect_ramps(f, params)
        total.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
        for k, v in r.timings_s.items():
            stages.setdefault(k, []).append(v)
    out = _stats(total)
    # process CPU time beside the wall time: on a shared machine the wall time carries the
    # neighbours' load, the CPU time much less of it
    out.update(cpu_median_s=float(np.median(cpu)), cpu_p90_s=float(np.quantile(cpu, 0.9)))
    out["stages_median_s"] = {k: float(np.median(v)) for k, v in stages.items()}
    return out


def render_scene(seed: int):
    """The rendered bench scene (a 4.76 deg ramp seen at 15 deg, 0.8 m) and its indoor depth noise."""
    from scenarios.model import scenario_from_dict
    from sim.scene import build_scene
    from sim.sensors import DepthNoise, params_for_condition

    scenario = scenario_from_dict({
        "id": "bench_ramp", "seed": seed,
        "structure": {"kind": "ramp", "ramps": [{"slope_deg": 4.76, "run_m": 2.0, "width_m": 1.2, "top_landing_m": 1.5}]},
        "viewpoint": {"offset_angle_deg": 15.0, "distance_m": 0.8},
    }, source="bench_ramp")
    scene = build_scene(scenario)
    return scene, DepthNoise(scene.intrinsics, params_for_condition("indoor"), np.random.SeedSequence([seed, 2]))


def interleaved(params, iters: int, seed: int) -> dict:
    """Render-then-detect loop on a MuJoCo ramp scene (chair jittered per frame); also the same frame
    detected again at once (``repeat_*``): ``cpu_excess`` = interleaved / repeat CPU median is what
    interleaving costs the detector beyond its own work."""
    from perception.ramp import detect_ramps
    from sim.render import Renderer
    from sim.scene import place_chair, viewpoint_pose
    from sim.sensors import capture

    scene, noise = render_scene(seed)
    intr = scene.intrinsics
    found, rows = 0, []  # per frame: render wall, render CPU, detect wall, detect CPU, repeat wall, repeat CPU
    with Renderer(scene.model, intr.width, intr.height) as r:
        for i in range(iters + 5):
            rng = np.random.default_rng(np.random.SeedSequence([seed, 1, i]))
            place_chair(scene, *viewpoint_pose(scene, rng))
            t0, c0 = time.perf_counter(), time.process_time()
            frame = capture(scene, r, rng, noise, frame_index=i, with_rgb=False)
            t1, c1 = time.perf_counter(), time.process_time()
            res = detect_ramps(frame, params)
            t2, c2 = time.perf_counter(), time.process_time()
            detect_ramps(frame, params)  # the same frame again, nothing in between
            t3, c3 = time.perf_counter(), time.process_time()
            if i >= 5:
                rows.append((t1 - t0, c1 - c0, t2 - t1, c2 - c1, t3 - t2, c3 - c2))
                found += bool(res.detections)
    a = np.asarray(rows)
    out = _stats(list(a[:, 2]))
    med = np.median(a, axis=0)
    out.update(render_median_s=float(med[0]), render_cpu_median_s=float(med[1]), cpu_median_s=float(med[3]),
               cpu_p90_s=float(np.quantile(a[:, 3], 0.9)), repeat_median_s=float(med[4]),
               repeat_p90_s=float(np.quantile(a[:, 4], 0.9)), repeat_cpu_median_s=float(med[5]),
               cpu_excess=float(med[3] / max(med[5], 1e-12)))
    out["frames_with_detection"] = found
    return out


def open3d_baseline(frames, iters: int, voxel: float = 0.03) -> dict:
    """The same steps, done the straightforward way with Open3D (see the module docstring)."""
    import open3d as o3d

    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    ts, planes = [], 0
    for i in range(iters):
        f = frames[i % len(frames)]
        t = time.perf_counter()
        pts = f.points.reshape(-1, 3)
        pts = pts[np.isfinite(pts).all(axis=1)]
        pts = pts[np.linalg.norm(pts, axis=1) <= 5.0]
        pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(pts.astype(np.float64)))
        pc = pc.voxel_down_sample(voxel)
        pc, _ = pc.remove_statistical_outlier(nb_neighbors=20, std_ratio=2.0)
        pc.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=3 * voxel, max_nn=30))
        labels = np.asarray(pc.cluster_dbscan(eps=2 * voxel, min_points=10))
        for k in range(int(labels.max()) + 1 if labels.size else 0):
            idx = np.nonzero(labels == k)[0]
            if len(idx) < 50:
                continue
            cl = pc.select_by_index(idx)
            o3d.utility.random.seed(0)
            _, inl = cl.segment_plane(distance_threshold=0.02, ransac_n=3, num_iterations=100)
            if len(inl) >= 10:
                hull, _ = cl.select_by_index(inl).compute_convex_hull()
                planes += 1
        del f.__dict__["points"]  # keep every iteration's back-projection in the timing
        ts.append(time.perf_counter() - t)
    out = _stats(ts)
    out["planes"] = planes
    return out


def _format_inputs(f):
    """The inputs of one frame in every format the detector takes (the readers' output, no file
    I/O timed): the Frame, its organized (H, W, 3) points, its unorganized (N, 3) cloud (finite
    points, shuffled: a cloud's order is arbitrary) and the Frame of its depth rounded to mm (what
    a 16-bit depth PNG gives)."""
    from core.frame import Frame

    P = np.array(f.points)
    flat = P.reshape(-1, 3)
    Q = flat[np.isfinite(flat).all(axis=1)]
    Q = np.ascontiguousarray(Q[np.random.default_rng(0).permutation(len(Q))])
    mm = np.rint(np.nan_to_num(f.depth.astype(np.float64) * 1000.0, nan=0.0))
    q = (mm.astype(np.uint16).astype(np.float32) * np.float32(0.001))
    q[mm == 0] = np.nan
    return {"frame": (f, None), "organized": (P, f.up_cam), "unorganized": (Q, f.up_cam),
            "depth_png": (Frame(depth=q, intrinsics=f.intrinsics, T_world_cam=f.T_world_cam), None)}


def formats(frames, params, iters: int) -> dict:
    """Every input format on the hot loop's frames, round robin per iteration (so the formats
    share the machine's state): wall and CPU seconds per call, the route each took, and the
    organized / Frame ratio of the medians."""
    from perception.ramp import detect_ramps

    inputs = [_format_inputs(f) for f in frames]
    kinds = list(inputs[0])
    wall = {k: [] for k in kinds}
    cpu = {k: [] for k in kinds}
    routes = {k: set() for k in kinds}
    for inp in inputs:  # warm-up
        for k in kinds:
            detect_ramps(inp[k][0], params, up_cam=inp[k][1])
    for i in range(iters):
        inp = inputs[i % len(inputs)]
        for k in kinds:
            data, up = inp[k]
            t, c = time.perf_counter(), time.process_time()
            r = detect_ramps(data, params, up_cam=up)
            wall[k].append(time.perf_counter() - t)
            cpu[k].append(time.process_time() - c)
            routes[k].add(r.route)
    out = {}
    for k in kinds:
        st = _stats(wall[k])
        st["cpu_median_s"] = float(np.median(cpu[k]))
        st["routes"] = sorted(routes[k])
        out[k] = st
    out["unorganized"]["points_mean"] = float(np.mean([len(inp["unorganized"][0]) for inp in inputs]))
    out["organized_over_frame"] = out["organized"]["median_s"] / out["frame"]["median_s"]
    out["organized_over_frame_cpu"] = out["organized"]["cpu_median_s"] / out["frame"]["cpu_median_s"]
    return out


def pcl_compare(synth, params, reps: int) -> dict:
    """The PCL reference (benchmarks/perf/pcl_ref) and this detector on the same organized frames:
    median seconds per frame, and each one's slope and width error against the ground truth
    (its largest incline; a frame where it finds none is a miss)."""
    from benchmarks.perf import pcl_ref
    from perception.ramp import detect_ramps

    why = pcl_ref.available()
    if why is not None:
        return {"available": False, "why": why}
    exe = pcl_ref.build()
    pairs = [(np.array(sf.frame.points), sf.frame.up_cam) for sf in synth]
    ref = pcl_ref.run(exe, pairs, reps)
    ours_t, ours_cpu, rows = [], [], []
    for (P, up), sf, pr in zip(pairs, synth, ref):
        detect_ramps(P, params, up_cam=up)  # warm-up
        ts = []
        for _ in range(reps):
            t, c = time.perf_counter(), time.process_time()
            r = detect_ramps(P, params, up_cam=up)
            ts.append(time.perf_counter() - t)
            ours_cpu.append(time.process_time() - c)
        ours_t.append(float(np.median(ts)))
        tr = sf.ramps[0]
        d = r.detections[0] if r.detections else None
        pl = pr["inclines"][0] if pr["inclines"] else None
        rows.append({"truth_slope_deg": math.degrees(tr.slope), "truth_width_m": tr.width,
                     "ours_slope_err_deg": abs(math.degrees(d.slope_rad - tr.slope)) if d else None,
                     "ours_width_err_m": abs(d.width_m - tr.width) if d else None,
                     "pcl_slope_err_deg": abs(math.degrees(pl["tilt_rad"] - tr.slope)) if pl else None,
                     "pcl_width_err_m": abs(pl["width_m"] - tr.width) if pl else None,
                     "ours_s": ours_t[-1], "pcl_s": pr["median_s"]})

    def agg(key):
        v = [r[key] for r in rows if r[key] is not None]
        return {"median": float(np.median(v)) if v else None, "max": float(np.max(v)) if v else None,
                "misses": len(rows) - len(v)}

    pcl_med = float(np.median([r["pcl_s"] for r in rows]))
    pcl_cpu = float(np.median([pr["cpu_median_s"] for pr in ref]))
    ours_med, ours_cpu_med = float(np.median(ours_t)), float(np.median(ours_cpu))
    return {"available": True, "frames": rows, "pcl_median_s": pcl_med, "ours_median_s": ours_med,
            "pcl_cpu_median_s": pcl_cpu, "ours_cpu_median_s": ours_cpu_med, "speedup_vs_pcl": pcl_med / ours_med,
            "speedup_vs_pcl_cpu": pcl_cpu / ours_cpu_med,
            **{k: agg(k) for k in ("ours_slope_err_deg", "ours_width_err_m", "pcl_slope_err_deg", "pcl_width_err_m")}}


def _agree(a, b, slope_deg: float = 0.3, width_m: float = 0.03) -> bool:
    """Issue 15's tolerance: the same reason and verdicts, slopes within 0.3 deg, widths within 3 cm."""
    if a.reason != b.reason or len(a.detections) != len(b.detections):
        return False
    return all(x.traversable == y.traversable and abs(math.degrees(x.slope_rad - y.slope_rad)) <= slope_deg
               and abs(x.width_m - y.width_m) <= width_m for x, y in zip(a.detections, b.detections))


def consistency(params, frames_per_scenario: int) -> dict:
    """Rendered Table I frames (sweep seeding, noise on) in every input format against the Frame:
    how many agree within issue 15's tolerance, and the disagreements."""
    from benchmarks.rosio.export import render_frames
    from perception.ramp import detect_ramps
    from scenarios.model import catalogue_path, load_catalogue

    counts, diffs = {}, []
    for sc in load_catalogue(catalogue_path("table1")):
        for k, sf in enumerate(render_frames(sc, frames_per_scenario)):
            f = sf.frame
            inp = _format_inputs(f)
            ref = detect_ramps(f, params)
            got = {"organized": detect_ramps(inp["organized"][0], params, up_cam=f.up_cam),
                   "unorganized+intrinsics": detect_ramps(inp["unorganized"][0], params, up_cam=f.up_cam,
                                                          intrinsics=f.intrinsics),
                   "unorganized": detect_ramps(inp["unorganized"][0], params, up_cam=f.up_cam),
                   "depth_png": detect_ramps(inp["depth_png"][0], params)}
            for name, r in got.items():
                ok = _agree(r, ref)
                c = counts.setdefault(name, [0, 0])
                c[0] += ok
                c[1] += 1
                if not ok:
                    diffs.append({"scenario": sc.id, "frame": k, "format": name, "route": r.route,
                                  "frame_result": [ref.reason, [(round(math.degrees(d.slope_rad), 2), round(d.width_m, 3))
                                                                for d in ref.detections]],
                                  "format_result": [r.reason, [(round(math.degrees(d.slope_rad), 2), round(d.width_m, 3))
                                                               for d in r.detections]]})
    return {"agree": {k: {"agree": a, "frames": n} for k, (a, n) in counts.items()}, "disagreements": diffs}


def _print_formats(fm: dict) -> None:
    tgt = {"frame": f">= {TARGET_HOT_HZ:.0f} Hz", "organized": f"<= {TARGET_ORGANIZED_RATIO} x Frame",
           "unorganized": f"<= {1e3 * TARGET_UNORGANIZED_S:.0f} ms", "depth_png": "(= the Frame path)"}
    for k in ("frame", "organized", "unorganized", "depth_png"):
        v = fm[k]
        if k == "frame":
            met = v["hz"] >= TARGET_HOT_HZ
        elif k == "organized":
            met = fm["organized_over_frame"] <= TARGET_ORGANIZED_RATIO
        elif k == "unorganized":
            met = v["median_s"] <= TARGET_UNORGANIZED_S
        else:
            met = None
        extra = f" ({v['points_mean']:.0f} points)" if k == "unorganized" else ""
        verdict = "" if met is None else (": met" if met else ": NOT met")
        print(f"   {k:<12s} median {_fmt_ms(v['median_s'])} (CPU {_fmt_ms(v['cpu_median_s'])}) p90 {_fmt_ms(v['p90_s'])} "
              f"{v['hz']:6.0f} Hz  route {','.join(v['routes'])}{extra}  target {tgt[k]}{verdict}")
    print(f"   organized / Frame = {fm['organized_over_frame']:.2f} (wall), {fm['organized_over_frame_cpu']:.2f} (CPU)")


def _print_pcl(pc: dict) -> None:
    if not pc["available"]:
        print(f"   not measured: {pc['why']}")
        return

    def e(k, unit, scale=1.0):
        a = pc[k]
        if a["median"] is None:
            return f"no detection in {a['misses']} frames"
        return f"median {scale * a['median']:.2f}{unit} max {scale * a['max']:.2f}{unit}, {a['misses']} missed"

    print(f"   PCL median {_fmt_ms(pc['pcl_median_s'])} (CPU {_fmt_ms(pc['pcl_cpu_median_s'])}); this detector (organized "
          f"array) {_fmt_ms(pc['ours_median_s'])} (CPU {_fmt_ms(pc['ours_cpu_median_s'])}) => {pc['speedup_vs_pcl']:.1f}x PCL "
          f"wall, {pc['speedup_vs_pcl_cpu']:.1f}x CPU (goal >= {TARGET_PCL_RATIO:.0f}x)")
    print(f"   slope error: ours {e('ours_slope_err_deg', ' deg')}; PCL {e('pcl_slope_err_deg', ' deg')}")
    print(f"   width error: ours {e('ours_width_err_m', ' cm', 100.0)}; PCL {e('pcl_width_err_m', ' cm', 100.0)}")


def _fmt_ms(s: float) -> str:
    return f"{1e3 * s:7.3f} ms"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="wheelsim bench ramp", description=__doc__.split("\n\n")[0])
    ap.add_argument("--iters", type=int, default=600, help="hot-loop iterations (default 600)")
    ap.add_argument("--frames", type=int, default=12, help="distinct analytic frames in the hot loop (default 12)")
    ap.add_argument("--render-iters", type=int, default=200, help="render+detect iterations (default 200)")
    ap.add_argument("--baseline-iters", type=int, default=12, help="Open3D baseline iterations (default 12)")
    ap.add_argument("--no-render", action="store_true", help="skip the interleaved-with-rendering measurement")
    ap.add_argument("--preset", choices=["default", "paper"], default="default")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--format-iters", type=int, default=48, help="iterations of the input-format comparison (default 48)")
    ap.add_argument("--no-formats", action="store_true", help="skip the input-format comparison")
    ap.add_argument("--pcl", action="store_true", help="also build and time the PCL organized-segmentation reference "
                                                       "(needs libpcl-dev; says so and goes on without it)")
    ap.add_argument("--pcl-reps", type=int, default=5, help="calls per frame for the PCL comparison (default 5)")
    ap.add_argument("--consistency", type=int, default=0, metavar="K",
                    help="also render K frames of every Table I scenario and count the input formats that agree "
                         "with the Frame within issue 15's tolerance (0: skip; needs EGL)")
    ap.add_argument("--json", help="write the figures here (default runs/bench/ramp.json)")
    a = ap.parse_args(argv)
    if "open3d" not in sys.modules:
        os.environ["OMP_NUM_THREADS"] = "1"
    import cv2

    cv2.setNumThreads(1)
    from perception.ramp import RampParams

    params = RampParams.paper() if a.preset == "paper" else RampParams.default()
    synth = _synth(a.frames, a.seed)
    frames = [sf.frame for sf in synth]
    res: dict = {"preset": a.preset, "machine": {"cpus": os.cpu_count(), "load_avg": list(os.getloadavg())},
                 "omp_num_threads": os.environ.get("OMP_NUM_THREADS"), "opencv_threads": cv2.getNumThreads()}
    print(f"wheelsim bench ramp: preset {a.preset}, 640x480 frames, one core "
          f"(load average {res['machine']['load_avg'][0]:.2f} on {res['machine']['cpus']} CPUs)")
    hot = hot_loop(frames, params, a.iters)
    res["hot"] = hot
    print(f"\n1. hot loop ({a.iters} calls over {len(frames)} noisy analytic frames)")
    for k, v in hot["stages_median_s"].items():
        print(f"   {k:<10s} {_fmt_ms(v)}")
    print(f"   median {_fmt_ms(hot['median_s'])}  p90 {_fmt_ms(hot['p90_s'])}  min {_fmt_ms(hot['min_s'])}  "
          f"=> {hot['hz']:.0f} Hz (target >= {TARGET_HOT_HZ:.0f} Hz: {'met' if hot['hz'] >= TARGET_HOT_HZ else 'NOT met'}); "
          f"CPU median {_fmt_ms(hot['cpu_median_s'])} p90 {_fmt_ms(hot['cpu_p90_s'])}")
    if not a.no_render:
        try:
            il = interleaved(params, a.render_iters, a.seed)
        except Exception as exc:  # the renderer may be unavailable (no EGL)
            il = {"error": f"{type(exc).__name__}: {exc}"}
        res["interleaved"] = il
        print(f"\n2. interleaved with rendering ({a.render_iters} render+detect iterations, MuJoCo EGL, indoor noise)")
        if "error" in il:
            print(f"   not measured: {il['error']}")
        else:
            ok = il["hz"] >= TARGET_INTERLEAVED_HZ and il["p90_s"] < TARGET_INTERLEAVED_P90_S
            print(f"   render median {_fmt_ms(il['render_median_s'])}; detector median {_fmt_ms(il['median_s'])} "
                  f"p90 {_fmt_ms(il['p90_s'])} => {il['hz']:.0f} Hz; ramp found in {il['frames_with_detection']}/{il['n']} "
                  f"(target >= {TARGET_INTERLEAVED_HZ:.0f} Hz and p90 < 4 ms: {'met' if ok else 'NOT met'})")
            print(f"   detector CPU median {_fmt_ms(il['cpu_median_s'])} p90 {_fmt_ms(il['cpu_p90_s'])}; the same frame "
                  f"again at once: CPU {_fmt_ms(il['repeat_cpu_median_s'])} (cpu_excess {il['cpu_excess']:.2f})")
    base = open3d_baseline(frames, a.baseline_iters)
    res["open3d_baseline"] = base
    ratio = base["median_s"] / hot["median_s"]
    res["ratio_vs_open3d"] = ratio
    print(f"\n3. Open3D baseline ({a.baseline_iters} frames: voxel 3 cm, SOR, normals, DBSCAN, segment_plane, hull)")
    print(f"   median {_fmt_ms(base['median_s'])} => {base['hz']:.1f} Hz")
    print(f"\nratios: detector / Open3D baseline = {ratio:.0f}x (target >= {TARGET_RATIO:.0f}x: "
          f"{'met' if ratio >= TARGET_RATIO else 'NOT met'}); hot loop = {hot['hz'] / TARGET_HOT_HZ:.2f} x 530 Hz")
    if "interleaved" in res and "hz" in res["interleaved"]:
        il = res["interleaved"]
        print(f"        interleaved = {il['hz'] / TARGET_INTERLEAVED_HZ:.2f} x 250 Hz, "
              f"p90 = {il['p90_s'] / TARGET_INTERLEAVED_P90_S:.2f} x 4 ms")
    if not a.no_formats:
        fm = formats(frames, params, a.format_iters)
        res["formats"] = fm
        print(f"\n4. input formats ({a.format_iters} calls each, round robin, on the hot loop's frames)")
        _print_formats(fm)
    if a.pcl:
        print(f"\n5. PCL reference (IntegralImageNormalEstimation + OrganizedMultiPlaneSegmentation, {a.pcl_reps} calls per frame)")
        try:
            pc = pcl_compare(synth, params, a.pcl_reps)
        except Exception as exc:  # a failed build or run is reported, not raised
            pc = {"available": False, "why": f"{type(exc).__name__}: {exc}"}
        res["pcl"] = pc
        _print_pcl(pc)
    if a.consistency > 0:
        cs = consistency(params, a.consistency)
        res["consistency"] = cs
        print(f"\n6. format consistency on rendered Table I frames ({a.consistency} per scenario): agree with the Frame "
              "(same reason and verdicts, slope within 0.3 deg, width within 3 cm)")
        for k, v in cs["agree"].items():
            print(f"   {k:<24s} {v['agree']}/{v['frames']}")
        for d in cs["disagreements"]:
            print(f"   differs: {d['scenario']} #{d['frame']} {d['format']} ({d['route']}): {d['format_result']} "
                  f"vs the Frame's {d['frame_result']}")
    from benchmarks.perf import _record

    _record.write("ramp", res, a.json)
    return 0
