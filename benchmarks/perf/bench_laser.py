"""``wheelsim bench laser``: per-frame time of the line-laser perception on a 640x480 frame.

Prints, on the same rendered frame (the wheelchair in front of a 4-step flight, both lasers on):
  stair pipeline        stripe extraction + triangulation + stair grouping/measurement
                        (the issue's target: median <= 1 ms on one core)
  obstacle pipeline     stripe extraction + triangulation + obstacle measurement
  render + composite    the same frame's MuJoCo renders (RGB, depth, segmentation) and the laser
                        compositing, for scale
Single-threaded: OpenCV is set to one thread and the environment asks BLAS for one.
The paper reports 45 ms (small robot) and 50 ms (wheelchair) for its whole pipeline.
"""

from __future__ import annotations

import argparse
import math
import os
import platform

import numpy as np

from benchmarks.perf._record import times


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="wheelsim bench laser")
    ap.add_argument("--repeats", type=int, default=500, help="timed repetitions of each pipeline")
    ap.add_argument("--renders", type=int, default=10, help="timed renders of the frame")
    ap.add_argument("--robot", default="wheelchair", choices=["wheelchair", "mecanum_robot"])
    args = ap.parse_args(argv)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    import cv2

    cv2.setNumThreads(1)
    from benchmarks.table3_calibration import ROBOT_SETUP, true_plane_cam
    from perception.laser import triangulate
    from perception.laser import measure_obstacles, measure_stairs
    from perception.laser import GREEN_532, STAIR_532, extract_stripe
    from scenarios.model import StairsSpec
    from sim.laser import LaserCamera
    from sim.laser_scene import build_laser_scene, capture, load_rig, stair_laser_along_flight
    from sim.render import Renderer

    rig = load_rig(args.robot)
    s = ROBOT_SETUP[args.robot]["stairs"]
    riser, tread, first = float(np.mean(s["riser"])), float(np.mean(s["tread"])), float(np.mean(s["first"]))
    aim = (first + 2 * tread, -0.2 * s["width"] / 2.5, riser)
    rig = rig.with_stair_laser(stair_laser_along_flight(rig.stair_laser.T_base_emitter[:3, 3], riser / tread,
                                                        math.radians(65.0), aim), "along_flight")
    scene = build_laser_scene(rig, stairs=StairsSpec(steps=4, riser_m=riser, tread_m=tread, width_m=s["width"]),
                              stairs_origin=(first, 0.0, 0.0))
    intr = rig.intrinsics
    rng = np.random.default_rng(0)
    with Renderer(scene.model, intr.width, intr.height) as r:
        cap_s = capture(scene, r, rng, LaserCamera(), emitters=("stair_laser",), truth_rays=0)
        cap_o = capture(scene, r, rng, LaserCamera(), emitters=("laser",), truth_rays=0)
        t_render = times(lambda: capture(scene, r, rng, LaserCamera(), emitters=("laser", "stair_laser"), truth_rays=0),
                          args.renders)
    plane_s = true_plane_cam(rig, "stair_laser")
    plane_o = true_plane_cam(rig, "laser")
    img_s, img_o = cap_s.image.rgb, cap_o.image.rgb

    def stair_pipe():
        p = extract_stripe(img_s, STAIR_532, expected_size=(intr.width, intr.height))
        return measure_stairs(triangulate(p, intr, plane_s), rig.T_base_cam)

    def obstacle_pipe():
        p = extract_stripe(img_o, GREEN_532, expected_size=(intr.width, intr.height))
        return measure_obstacles(triangulate(p, intr, plane_o), rig.T_base_cam)

    st = stair_pipe()
    t_st = times(stair_pipe, args.repeats)
    t_ext = times(lambda: extract_stripe(img_s, STAIR_532), args.repeats)
    t_ob = times(obstacle_pipe, args.repeats)
    print(f"wheelsim bench laser: {args.robot}, {intr.width}x{intr.height}, {platform.processor() or platform.machine()}, "
          f"python {platform.python_version()}, 1 thread")
    print(f"  frame: {st.n_steps} steps measured (truth 4; riser {riser:.3f} m, tread {tread:.3f} m)")
    print(f"  load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (wall times grow with it; CPU times less)")
    for name, t in (("stair pipeline (extract+triangulate+stairs)", t_st), ("  of which stripe extraction", t_ext),
                    ("obstacle pipeline (extract+triangulate+obstacles)", t_ob)):
        print(f"  {name:<50s} wall median {1e3 * np.median(t[:, 0]):7.3f} ms  p90 {1e3 * np.percentile(t[:, 0], 90):7.3f} ms"
              f"   CPU median {1e3 * np.median(t[:, 1]):7.3f} ms")
    print(f"  {'render (rgb+depth+seg) + laser compositing':<50s} wall median {1e3 * np.median(t_render[:, 0]):7.1f} ms  "
          f"p90 {1e3 * np.percentile(t_render[:, 0], 90):7.1f} ms")
    ok = np.median(t_st[:, 1]) <= 1e-3
    print(f"  target: stair pipeline median <= 1 ms (CPU time): {'met' if ok else 'NOT met'}")
    return 0
