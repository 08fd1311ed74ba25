"""Reading real and exported sensor files: PCD/PLY point clouds (open3d), 16-bit depth PNGs
(OpenCV) and camera intrinsics YAML (ROS CameraInfo fields).

Every error is a :class:`core.errors.WheelsimError` naming the file and what was expected.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.errors import WheelsimError
from core.frame import CameraIntrinsics, depth_to_points


def _existing(path: str | Path) -> Path:
    p = Path(path)
    if not p.is_file():
        raise WheelsimError(f"{p}: file not found")
    return p


def _pcd_header(path: Path) -> dict:
    """WIDTH, HEIGHT, POINTS and FIELDS of a PCD header (text lines before DATA)."""
    out: dict = {}
    with open(path, "rb") as f:
        for _ in range(64):
            line = f.readline()
            if not line:
                break
            try:
                tok = line.decode("ascii", errors="strict").split()
            except UnicodeDecodeError:
                break
            if not tok or tok[0].startswith("#"):
                continue
            key = tok[0].upper()
            out[key] = tok[1:]
            if key == "DATA":
                break
    return out


def read_point_cloud(path: str | Path) -> np.ndarray:
    """Points of a PCD or PLY file, metres.

    Returns:
        (H, W, 3) float32 for an organized PCD (HEIGHT > 1, every point stored; NaN and all-zero
        points kept in place), else (N, 3) float32 (non-finite points dropped).

    Raises:
        WheelsimError: missing file, unknown suffix, or no x y z points.
    """
    import open3d as o3d

    p = _existing(path)
    suffix = p.suffix.lower()
    if suffix not in (".pcd", ".ply"):
        raise WheelsimError(f"{p}: expected a .pcd or .ply point cloud")
    header = _pcd_header(p) if suffix == ".pcd" else {}
    if suffix == ".pcd":
        fields = [x.lower() for x in header.get("FIELDS", [])]
        if not {"x", "y", "z"} <= set(fields):
            raise WheelsimError(f"{p}: expected a PCD with fields x y z, got FIELDS {' '.join(fields) or '(none)'}")
    pc = o3d.io.read_point_cloud(str(p), remove_nan_points=False, remove_infinite_points=False)
    pts = np.asarray(pc.points, dtype=np.float32)
    if pts.size == 0:
        raise WheelsimError(f"{p}: expected x y z points; open3d read none (empty or unreadable file)")
    try:
        W, H = int(header.get("WIDTH", ["0"])[0]), int(header.get("HEIGHT", ["1"])[0])
    except ValueError:
        W, H = 0, 1
    if H > 1 and W * H == len(pts):
        return pts.reshape(H, W, 3)
    return pts[np.isfinite(pts).all(axis=1)]


def read_intrinsics_yaml(path: str | Path) -> CameraIntrinsics:
    """Pinhole intrinsics from a YAML file with ROS ``sensor_msgs/CameraInfo`` fields
    (``width``, ``height``, ``K``: 9 numbers, row-major) or a ROS calibration file
    (``image_width``, ``image_height``, ``camera_matrix: {data: [9 numbers]}``)."""
    import yaml

    p = _existing(path)
    try:
        info = yaml.safe_load(p.read_text())
    except yaml.YAMLError as exc:
        raise WheelsimError(f"{p}: not valid YAML ({exc})") from None
    if not isinstance(info, dict):
        raise WheelsimError(f"{p}: expected a mapping with width, height and K")
    if "K" not in info and "camera_matrix" in info:
        cm = info.get("camera_matrix")
        info = {"width": info.get("image_width"), "height": info.get("image_height"),
                "K": cm.get("data") if isinstance(cm, dict) else cm}
    if "K" in info and not (isinstance(info["K"], (list, tuple)) and len(info["K"]) == 9):
        raise WheelsimError(f"{p}: field K: expected 9 numbers (row-major 3x3 camera matrix), got {info['K']!r}")
    return CameraIntrinsics.from_camera_info(info, source=str(p))


def read_up_from_yaml(path: str | Path) -> np.ndarray | None:
    """The ``up_cam`` vector written by :func:`core.io.write_intrinsics_yaml`, if present."""
    import yaml

    info = yaml.safe_load(_existing(path).read_text())
    if isinstance(info, dict) and "up_cam" in info:
        u = np.asarray(info["up_cam"], dtype=np.float64)
        if u.shape == (3,) and np.all(np.isfinite(u)):
            return u
        raise WheelsimError(f"{path}: field up_cam: expected 3 finite numbers, got {info['up_cam']!r}")
    return None


def read_depth_png(path: str | Path, intrinsics: CameraIntrinsics, depth_scale: float = 0.001) -> np.ndarray:
    """(H, W) float32 z-depth in metres from a 16-bit PNG (``value * depth_scale``); 0 and 65535
    (no return / saturated) become NaN.

    Raises:
        WheelsimError: missing file, not a single-channel 16-bit image, or a size that does not
            match the intrinsics.
    """
    import cv2

    p = _existing(path)
    if not (depth_scale > 0 and np.isfinite(depth_scale)):
        raise WheelsimError(f"--depth-scale: expected a positive number, got {depth_scale!r}")
    img = cv2.imread(str(p), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise WheelsimError(f"{p}: expected a 16-bit depth PNG; OpenCV could not read it")
    if img.ndim != 2 or img.dtype != np.uint16:
        raise WheelsimError(f"{p}: expected a single-channel 16-bit depth PNG, got dtype {img.dtype} shape {img.shape}")
    if img.shape != (intrinsics.height, intrinsics.width):
        raise WheelsimError(f"{p}: image is {img.shape[1]}x{img.shape[0]} but the intrinsics say "
                            f"{intrinsics.width}x{intrinsics.height}")
    d = img.astype(np.float32) * np.float32(depth_scale)
    d[(img == 0) | (img == 65535)] = np.nan
    return d


def depth_png_points(path: str | Path, intrinsics: CameraIntrinsics, depth_scale: float = 0.001) -> np.ndarray:
    """Organized (H, W, 3) optical-frame cloud of a depth PNG."""
    return depth_to_points(read_depth_png(path, intrinsics, depth_scale), intrinsics)


def write_points_pcd(path: str | Path, points: np.ndarray) -> Path:
    """Write (N, 3) points (metres) as a binary PCD (non-finite points dropped)."""
    from core.io import write_cloud

    p = Path(path)
    if p.suffix.lower() not in (".pcd", ".ply"):
        raise WheelsimError(f"{p}: expected a .pcd or .ply output file name")
    return write_cloud(p, np.asarray(points, dtype=np.float64).reshape(-1, 3))
