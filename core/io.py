"""Writing frames to files: PCD/PLY point clouds (open3d), depth and RGB PNGs, intrinsics YAML."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import yaml

from core.errors import WheelsimError
from core.frame import Frame


def write_cloud(path: str | Path, points: np.ndarray, colours: np.ndarray | None = None) -> Path:
    """Write an (N, 3) or organized (H, W, 3) cloud as PCD or PLY (by suffix); NaN points dropped.

    Args:
        path: ``*.pcd`` or ``*.ply``.
        points: metres, in whatever frame the caller names (wheelsim writes the optical frame).
        colours: optional matching (…, 3) uint8 RGB.
    """
    import open3d as o3d

    path = Path(path)
    if path.suffix.lower() not in (".pcd", ".ply"):
        raise WheelsimError(f"{path}: expected a .pcd or .ply file name")
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    keep = np.all(np.isfinite(p), axis=1)
    pc = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(p[keep]))
    if colours is not None:
        c = np.asarray(colours).reshape(-1, 3)[keep]
        pc.colors = o3d.utility.Vector3dVector(c.astype(np.float64) / 255.0)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not o3d.io.write_point_cloud(str(path), pc, write_ascii=False):
        raise WheelsimError(f"{path}: open3d could not write the point cloud")
    return path


def write_depth_png(path: str | Path, depth: np.ndarray, scale: float = 1000.0) -> Path:
    """16-bit PNG of depth * scale (default millimetres, the ROS/OpenNI convention); 0 = missing."""
    d = np.nan_to_num(np.asarray(depth, dtype=np.float64) * scale, nan=0.0)
    d = np.clip(np.rint(d), 0, 65535).astype(np.uint16)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), d)
    return path


def write_intrinsics_yaml(path: str | Path, frame: Frame) -> Path:
    """Intrinsics as ROS CameraInfo fields, plus T_world_cam and the up vector (camera frame)."""
    info = frame.intrinsics.to_camera_info()
    info["T_world_cam"] = np.asarray(frame.T_world_cam).tolist()
    info["up_cam"] = [float(x) for x in frame.up_cam]
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(info, sort_keys=False))
    return path


def write_frame(directory: str | Path, frame: Frame, stem: str = "frame") -> dict[str, Path]:
    """Write a frame as ``stem.pcd``, ``stem.ply``, ``stem_depth.png``, ``stem_rgb.png``, ``stem_camera.yaml``."""
    d = Path(directory)
    out = {
        "pcd": write_cloud(d / f"{stem}.pcd", frame.points, frame.rgb),
        "ply": write_cloud(d / f"{stem}.ply", frame.points, frame.rgb),
        "depth_png": write_depth_png(d / f"{stem}_depth.png", frame.depth),
        "camera_yaml": write_intrinsics_yaml(d / f"{stem}_camera.yaml", frame),
    }
    if frame.rgb is not None:
        out["rgb_png"] = d / f"{stem}_rgb.png"
        cv2.imwrite(str(out["rgb_png"]), frame.rgb[..., ::-1])
    return out
