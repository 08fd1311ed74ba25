"""``wheelsim detect-ramp FILE``: run the incline detector on a real or exported file, print JSON.

Inputs: a PCD or PLY point cloud (organized PCDs keep their grid), or a 16-bit depth PNG with
``--intrinsics`` (a YAML file with ROS CameraInfo fields). ``--up x,y,z`` is the up direction
(against gravity) in the file's frame; it may be omitted when the intrinsics YAML carries
``up_cam`` (as ``wheelsim demo`` writes it). ``--out`` writes the costmap cloud (Algorithm 1,
line 18) as PCD or PLY. Vectors in the JSON are in the file's frame, metres; angles are given
in radians (``*_rad``) and, for reading, in degrees (``*_deg``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from core.errors import WheelsimError


def register(sub) -> None:
    p = sub.add_parser("detect-ramp", help="detect ramps in a PCD/PLY cloud or a depth PNG and print JSON",
                       description=__doc__.split("\n\n")[1] if __doc__ else None)
    p.add_argument("file", help="FILE.pcd, FILE.ply or DEPTH.png")
    p.add_argument("--up", help="up direction x,y,z in the file's frame (e.g. 0,-1,0 for a level optical frame)")
    p.add_argument("--intrinsics", help="camera YAML (ROS CameraInfo fields width, height, K); needed for PNGs")
    p.add_argument("--depth-scale", type=float, default=0.001, help="metres per PNG unit (default 0.001: mm)")
    p.add_argument("--out", help="write the costmap cloud (ramps cleared except their side stripes) here")
    p.add_argument("--preset", choices=["default", "paper"], default="default", help="parameter preset")
    p.add_argument("--profile", choices=["paper", "ada2010"], help="traversability profile (default: the preset's)")
    p.set_defaults(func=run)


def _parse_up(text: str) -> np.ndarray:
    try:
        v = np.array([float(x) for x in text.split(",")])
    except ValueError:
        raise WheelsimError(f"--up: expected three numbers x,y,z, got {text!r}") from None
    if v.shape != (3,) or not np.all(np.isfinite(v)) or np.linalg.norm(v) == 0:
        raise WheelsimError(f"--up: expected three finite numbers x,y,z, not all zero, got {text!r}")
    return v / np.linalg.norm(v)


def load_input(path: str, intrinsics: str | None, depth_scale: float):
    """(Frame or points array, up vector from the YAML or None)."""
    from core.frame import Frame
    from core.io_readers import read_depth_png, read_intrinsics_yaml, read_point_cloud, read_up_from_yaml

    p = Path(path)
    yaml_up = read_up_from_yaml(intrinsics) if intrinsics else None
    suffix = p.suffix.lower()
    if suffix in (".pcd", ".ply"):
        return read_point_cloud(p), yaml_up
    if suffix == ".png":
        if not intrinsics:
            raise WheelsimError(f"{p}: a depth PNG needs --intrinsics cam.yaml (ROS CameraInfo fields width, height, K)")
        intr = read_intrinsics_yaml(intrinsics)
        depth = read_depth_png(p, intr, depth_scale)
        return Frame(depth=depth, intrinsics=intr, T_world_cam=np.eye(4), source=str(p)), yaml_up
    raise WheelsimError(f"{p}: expected a .pcd, .ply or .png file")


def detection_json(det) -> dict:
    d = det.to_dict()
    d["slope_deg"] = math.degrees(det.slope_rad)
    d["cross_slope_deg"] = math.degrees(det.cross_slope_rad)
    return d


def run(args) -> int:
    from perception.ramp import RampParams, detect_ramps

    data, yaml_up = load_input(args.file, args.intrinsics, args.depth_scale)
    if args.up:
        up = _parse_up(args.up)
    elif yaml_up is not None:
        up = yaml_up / np.linalg.norm(yaml_up)
    else:
        raise WheelsimError("--up x,y,z is required (the up direction in the file's frame)")
    params = RampParams.paper() if args.preset == "paper" else RampParams.default()
    if args.profile:
        params = params.with_(profile=args.profile)
    res = detect_ramps(data, params, up_cam=up)
    n_points = int(np.isfinite(data.depth).sum()) if hasattr(data, "depth") else int(
        np.isfinite(np.asarray(data).reshape(-1, 3)).all(axis=1).sum())
    out = {
        "file": str(args.file), "n_points": n_points, "up": up.tolist(), "preset": args.preset,
        "profile": params.profile, "reason": res.reason, "n_detections": len(res.detections),
        "detections": [detection_json(d) for d in res.detections],
        "n_cleared_points": int(len(res.cleared_points)), "timings_s": res.timings_s,
    }
    if args.out:
        from core.io_readers import write_points_pcd

        out["out"] = str(write_points_pcd(args.out, res.cleared_points))
    print(json.dumps(out, indent=1))
    return 0
