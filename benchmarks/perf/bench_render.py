"""``wheelsim bench render``: frames per second of the RGB-D sensor at 640x480.

Prints, measured in the same run on the same scene (an indoor Table I ramp):
  raw depth render      MuJoCo EGL depth render alone (the baseline)
  depth+noise+cloud     depth render, the full noise model, organized point cloud
  rgbd+noise+cloud      the same plus the RGB render (dark-surface dropout uses it)
and the ratios to the baseline (target: depth+noise+cloud >= 0.8 of raw).
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np


def _rate(fn, n: int) -> tuple[float, float]:
    fn()  # warm-up
    times = []
    for _ in range(n):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    t = np.asarray(times)
    return 1.0 / np.median(t), float(np.percentile(t, 90) * 1e3)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="wheelsim bench render")
    ap.add_argument("--frames", type=int, default=150)
    ap.add_argument("--condition", default="indoor")
    ap.add_argument("--json", default=None, help="where to write the figures (default runs/bench/render.json)")
    args = ap.parse_args(argv)

    from scenarios.model import catalogue_path, load_catalogue
    from core.frame import depth_to_points
    from sim.render import Renderer
    from sim.scene import CAMERA, build_scene, place_chair, viewpoint_pose
    from sim.sensors import DepthNoise, params_for_condition

    scenario = load_catalogue(catalogue_path("table1"))[3]
    scene = build_scene(scenario)
    place_chair(scene, *viewpoint_pose(scene))
    intr = scene.intrinsics
    noise = DepthNoise(intr, params_for_condition(args.condition), seed=0)
    rng = np.random.default_rng(0)
    with Renderer(scene.model, intr.width, intr.height) as r:
        def raw():
            r.depth(scene.data, CAMERA)

        def depth_pipeline():
            depth_to_points(noise(r.depth(scene.data, CAMERA), rng), intr)

        def rgbd_pipeline():
            rgb = r.rgb(scene.data, CAMERA)
            depth_to_points(noise(r.depth(scene.data, CAMERA), rng, rgb=rgb), intr)

        clean = r.depth(scene.data, CAMERA)

        def noise_only():
            noise(clean, rng)

        # Interleave the measurements so that load changes on the machine hit all of them alike.
        res = {k: [] for k in ("raw", "depth", "rgbd", "noise")}
        fns = {"raw": raw, "depth": depth_pipeline, "rgbd": rgbd_pipeline, "noise": noise_only}
        for _ in range(3):
            for k, f in fns.items():
                res[k].append(_rate(f, max(1, args.frames // 3)))
    med = {k: float(np.median([x[0] for x in v])) for k, v in res.items()}
    print(f"machine: {platform.processor() or platform.machine()}, {__import__('os').cpu_count()} cores; "
          f"640x480, scene {scenario.id}, condition {args.condition}")
    print(f"raw depth render        {med['raw']:7.1f} frames/s   (baseline)")
    print(f"depth+noise+cloud       {med['depth']:7.1f} frames/s   ratio {med['depth'] / med['raw']:.2f} (target >= 0.80)")
    print(f"rgbd+noise+cloud        {med['rgbd']:7.1f} frames/s   ratio {med['rgbd'] / med['raw']:.2f}")
    print(f"noise model alone       {1e3 / med['noise']:7.2f} ms/frame")
    from benchmarks.perf._record import write

    write("render", {"fps": med, "ratio_depth_pipeline": med["depth"] / med["raw"],
                     "ratio_rgbd_pipeline": med["rgbd"] / med["raw"], "scene": scenario.id,
                     "condition": args.condition, "frames": args.frames}, args.json)
    return 0
