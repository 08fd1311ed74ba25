"""Small conversions from wheelsim's arrays to what Rerun takes (poses, colours, projections, images)."""

from __future__ import annotations

import math

import numpy as np
import rerun as rr


def transform(T: np.ndarray) -> rr.Transform3D:
    """A 4x4 ``T_parent_child`` as a Rerun transform of the child entity."""
    T = np.asarray(T, dtype=np.float64)
    return rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3])


def closed(c: np.ndarray) -> np.ndarray:
    """The polyline ``c`` with its first point repeated at the end."""
    c = np.asarray(c, dtype=np.float64)
    return np.vstack([c, c[:1]])


def finite(x) -> bool:
    """Whether ``x`` is a finite number (None, strings and NaN are not)."""
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def packed(rgb) -> np.uint32:
    """0xRRGGBBAA (opaque) of an RGB triple, the packed colour Rerun takes without conversion."""
    r, g, b = (int(x) for x in rgb[:3])
    return np.uint32((r << 24) | (g << 16) | (b << 8) | 0xFF)


def packed_rgba(rgba: np.ndarray) -> np.ndarray:
    """(N,) packed 0xRRGGBBAA of (N, 4) colours in 0..1."""
    c = np.rint(np.clip(np.asarray(rgba, dtype=np.float64).reshape(-1, 4), 0, 1) * 255).astype(np.uint32)
    return (c[:, 0] << 24) | (c[:, 1] << 16) | (c[:, 2] << 8) | c[:, 3]


def _colour_lut() -> np.ndarray:
    stops = np.array([[40, 60, 160], [30, 150, 160], [120, 200, 80], [250, 230, 40]], dtype=np.float64)
    x = np.linspace(0, len(stops) - 1, 256)
    return np.stack([np.interp(x, np.arange(len(stops)), stops[:, c]) for c in range(3)], axis=1).astype(np.uint8)


_LUT = np.array([packed(c) for c in _colour_lut()], dtype=np.uint32)


def height_colours(z: np.ndarray, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """(N,) packed RGBA colours along a blue -> green -> yellow ramp for heights ``z`` (metres)."""
    t = (np.asarray(z, dtype=np.float32) - np.float32(lo)) * np.float32(255.0 / (hi - lo))
    return _LUT[np.clip(t, 0, 255).astype(np.uint8)]


def quats_xyzw(R: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (x, y, z, w) of (N, 3, 3) rotation matrices."""
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=np.float64).reshape(-1, 3, 3)
    return Rotation.from_matrix(R).as_quat() if len(R) else np.zeros((0, 4))


def rot_z(yaw: float) -> np.ndarray:
    """(3, 3) rotation about z by ``yaw`` radians."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def strided_size(intr, k: int) -> list[int]:
    """[width, height] of ``img[::k, ::k]``."""
    return [len(range(0, intr.width, k)), len(range(0, intr.height, k))]


def scaled_K(intr, k: int) -> np.ndarray:
    """Intrinsics of the image ``img[::k, ::k]`` (pixel i of it is pixel k*i of the original)."""
    return np.array([[intr.fx / k, 0.0, intr.cx / k], [0.0, intr.fy / k, intr.cy / k], [0.0, 0.0, 1.0]])


def project_strips(strips_cam: list[np.ndarray], intr) -> list[np.ndarray]:
    """Project 3D polylines (camera frame) into pixels, cut where they pass behind the camera."""
    out = []
    for s in strips_cam:
        s = np.asarray(s, dtype=np.float64)
        # Densify so that clipping at z > 0 keeps the visible part of a long edge.
        dense = np.concatenate([np.linspace(a, b, 16, endpoint=False) for a, b in zip(s[:-1], s[1:])] + [s[-1:]])
        ok = dense[:, 2] > 0.05
        if not ok.any():
            continue
        uv = intr.project(np.where(ok[:, None], dense, 1.0))
        run = []
        for good, p in zip(ok, uv):
            if good:
                run.append(p)
            elif len(run) > 1:
                out.append(np.array(run))
                run = []
            else:
                run = []
        if len(run) > 1:
            out.append(np.array(run))
    return out


def depth_mm(depth: np.ndarray) -> np.ndarray:
    """uint16 millimetres, 0 where depth is missing (NaN), negative or beyond 65.5 m."""
    d = np.asarray(depth, dtype=np.float32) * np.float32(1000.0)
    d[~((d >= 0) & (d < 65535))] = 0  # NaN fails both comparisons
    return d.astype(np.uint16)


def jpeg(rgb: np.ndarray, quality: int = 85) -> rr.EncodedImage:
    """The RGB image JPEG-encoded with OpenCV at ``quality``."""
    import cv2

    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(np.asarray(rgb)[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:  # pragma: no cover - OpenCV fails only on unsupported input
        raise ValueError("JPEG encoding failed")
    return rr.EncodedImage(contents=buf.tobytes(), media_type="image/jpeg")


def hfield_mesh(size: np.ndarray, heights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (nrow*ncol, 3) in the geom frame, triangles (2*(nrow-1)*(ncol-1), 3)) of a MuJoCo
    height field: vertex (i, j) at x = (2j/(ncol-1) - 1) rx, y = (2i/(nrow-1) - 1) ry, z = h_ij ez."""
    rx, ry, ez = (float(v) for v in np.asarray(size)[:3])
    nrow, ncol = heights.shape
    y, x = np.meshgrid(np.linspace(-ry, ry, nrow), np.linspace(-rx, rx, ncol), indexing="ij")
    V = np.stack([x, y, np.asarray(heights, dtype=np.float64) * ez], axis=-1).reshape(-1, 3)
    idx = np.arange(nrow * ncol).reshape(nrow, ncol)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)]).astype(np.uint32)
    return V, F
