"""``wheelsim demo``: build a demo ramp scene, render one frame, write it as PCD/PLY/PNG + truth."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def register(sub) -> None:
    p = sub.add_parser("demo", help="render one demo ramp frame and write PCD/PLY/PNG plus its ground truth")
    p.add_argument("--out", default="out/demo", help="output directory (default out/demo)")
    p.add_argument("--seed", type=int, default=0, help="noise seed")
    p.add_argument("--slope-deg", type=float, default=4.76, help="ramp slope (default 1:12 = 4.76 deg)")
    p.add_argument("--offset-deg", type=float, default=20.0, help="viewpoint offset angle")
    p.add_argument("--distance", type=float, default=1.0, help="footrest tip to near edge (m)")
    p.add_argument("--condition", default="indoor", choices=["indoor", "outdoor_evening", "outdoor_noon", "snow_noon"])
    p.add_argument("--no-noise", action="store_true", help="write the exact depth")
    p.set_defaults(func=run)


def run(args) -> int:
    from scenarios.model import scenario_from_dict
    from core.io import write_frame
    from sim.render import Renderer
    from sim.scene import build_scene, place_chair, viewpoint_pose
    from sim.sensors import DepthNoise, capture, params_for_condition
    from sim.truth import frame_truth

    scenario = scenario_from_dict({
        "id": "demo_ramp",
        "structure": {"kind": "ramp", "ramps": [{"slope_deg": args.slope_deg, "run_m": 2.5, "width_m": 1.2,
                                                 "top_landing_m": 1.5}]},
        "viewpoint": {"offset_angle_deg": args.offset_deg, "distance_m": args.distance},
        "condition": args.condition, "seed": args.seed,
    }, source="demo")
    scene = build_scene(scenario)
    place_chair(scene, *viewpoint_pose(scene))
    intr = scene.intrinsics
    rng = np.random.default_rng(np.random.SeedSequence([args.seed, 1]))
    noise = None if args.no_noise else DepthNoise(intr, params_for_condition(args.condition), np.random.SeedSequence([args.seed, 2]))
    with Renderer(scene.model, intr.width, intr.height) as r:
        frame = capture(scene, r, rng, noise)
    out = Path(args.out)
    files = write_frame(out, frame)
    truth = frame_truth(scene, frame.T_world_cam)
    (out / "truth.json").write_text(json.dumps(truth.to_dict(), indent=1))
    (out / "scene.xml").write_text(scene.xml())
    summary = truth.summary()
    valid = float(np.isfinite(frame.depth).mean())
    summary += f" Depth valid in {100 * valid:.1f}% of pixels ({'exact' if noise is None else args.condition + ' noise'})."
    (out / "summary.txt").write_text(summary + "\n")
    print(summary)
    for k, v in files.items():
        print(f"  {k}: {v}")
    return 0
