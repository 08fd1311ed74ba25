"""Laser-plane geometry: planes, exact triangulation, plane fitting; points along the stripe in the base frame.

All points are in the camera optical frame (x right, y down, z forward; metres unless a caller
works in millimetres throughout, as the real recordings do). A plane is ``n . X = d`` with
``|n| = 1`` and ``d >= 0`` (``d`` is the camera centre's distance to the plane).

Exact triangulation (:func:`triangulate`): the camera ray of a stripe centre (u, v) is
``r = ((u - cx)/fx, (v - cy)/fy, 1)`` (after undistortion when distortion coefficients are
given); its intersection with the calibrated laser plane is ``X = d / (n . r) * r``.

Along the stripe (shared by the obstacle and stair measurements): :func:`to_base` maps
triangulated points into the robot base frame through the camera mount ``T_base_cam``, and
:func:`split_runs` cuts the stripe into runs at segment changes and 3D gaps.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from core.errors import WheelsimError
from core.frame import CameraIntrinsics, invert_transform
from perception.laser.stripe import StripeProfile

__all__ = ["Plane", "LaserPoints", "pixel_rays", "intersect_rays", "triangulate", "fit_plane", "to_base", "split_runs"]


@dataclass(frozen=True)
class Plane:
    """A plane ``normal . X = offset`` (unit normal, offset >= 0), in the frame named by ``frame``.

    Attributes:
        normal: (3,) unit normal.
        offset: distance from the frame's origin to the plane (same unit as the points).
        frame: "cam" (optical frame) unless stated otherwise.
    """

    normal: np.ndarray
    offset: float
    frame: str = "cam"

    def __post_init__(self) -> None:
        n = np.asarray(self.normal, dtype=np.float64).reshape(-1)
        if n.shape != (3,) or not np.all(np.isfinite(n)) or not np.isfinite(self.offset):
            raise WheelsimError("Plane: expected a finite (3,) normal and a finite offset")
        norm = float(np.linalg.norm(n))
        if norm < 1e-12:
            raise WheelsimError("Plane: the normal must not be zero")
        n = n / norm
        d = float(self.offset) / norm
        if d < 0:
            n, d = -n, -d
        object.__setattr__(self, "normal", n)
        object.__setattr__(self, "offset", d)

    @classmethod
    def from_point_normal(cls, point, normal, frame: str = "cam") -> "Plane":
        n = np.asarray(normal, dtype=np.float64)
        return cls(n, float(n @ np.asarray(point, dtype=np.float64)), frame)

    @classmethod
    def from_abcd(cls, a: float, b: float, c: float, d: float, frame: str = "cam") -> "Plane":
        """From ``a x + b y + c z = d``."""
        return cls(np.array([a, b, c], dtype=np.float64), float(d), frame)

    def signed_distance(self, points: np.ndarray) -> np.ndarray:
        return np.asarray(points, dtype=np.float64) @ self.normal - self.offset

    def transformed(self, T_new_old: np.ndarray, frame: str) -> "Plane":
        """The same plane in another frame (``T_new_old`` maps old coordinates into new)."""
        R, t = np.asarray(T_new_old)[:3, :3], np.asarray(T_new_old)[:3, 3]
        n = R @ self.normal
        return Plane(n, self.offset + float(n @ t), frame)

    def angle_to(self, other: "Plane") -> float:
        """Angle (radians) between the two planes' normals (0..pi/2)."""
        c = abs(float(self.normal @ other.normal))
        return float(np.arccos(min(1.0, c)))

    def to_dict(self) -> dict:
        return {"normal": self.normal.tolist(), "offset": self.offset, "frame": self.frame}

    @classmethod
    def from_dict(cls, d: dict) -> "Plane":
        return cls(np.asarray(d["normal"], dtype=np.float64), float(d["offset"]), d.get("frame", "cam"))


@dataclass(frozen=True)
class LaserPoints:
    """Triangulated stripe points.

    Attributes:
        points: (N, 3) float64 in the camera optical frame.
        u, v: (N,) pixel coordinates they came from.
        segment: (N,) int32 stripe segment of each point.
        reason: "" when there are points, else why not.
    """

    points: np.ndarray
    u: np.ndarray
    v: np.ndarray
    segment: np.ndarray
    reason: str = ""

    def __post_init__(self) -> None:
        p = self.points
        if not isinstance(p, np.ndarray) or p.ndim != 2 or p.shape[1] != 3:
            raise WheelsimError("LaserPoints.points: expected an (N, 3) array")
        n = p.shape[0]
        for name in ("u", "v", "segment"):
            a = getattr(self, name)
            if not isinstance(a, np.ndarray) or a.shape != (n,):
                raise WheelsimError(f"LaserPoints.{name}: expected shape ({n},)")
        if n and not np.all(np.isfinite(p)):
            raise WheelsimError("LaserPoints.points: NaN or inf not allowed")
        if n == 0 and not self.reason:
            object.__setattr__(self, "reason", "no_points")

    @property
    def ok(self) -> bool:
        return self.points.shape[0] > 0 and not self.reason

    def __len__(self) -> int:
        return int(self.points.shape[0])

    def select(self, keep: np.ndarray) -> "LaserPoints":
        keep = np.asarray(keep, dtype=bool)
        return LaserPoints(self.points[keep], self.u[keep], self.v[keep], self.segment[keep],
                           "" if keep.any() else (self.reason or "no_points"))


def check_intrinsics(intr: CameraIntrinsics, size: tuple[int, int], what: str) -> None:
    """Raise unless ``intr`` is CameraIntrinsics of an image of ``size`` (width, height)."""
    if not isinstance(intr, CameraIntrinsics):
        raise WheelsimError(f"{what}: expected CameraIntrinsics, got {type(intr).__name__}")
    if (intr.width, intr.height) != tuple(size):
        raise WheelsimError(f"{what}: the stripe came from a {size[0]}x{size[1]} image but the intrinsics are "
                            f"{intr.width}x{intr.height}")


def pixel_rays(u: np.ndarray, v: np.ndarray, intr: CameraIntrinsics,
               distortion: np.ndarray | None = None) -> np.ndarray:
    """(N, 3) camera rays with z = 1 for pixels (u, v); undistorted when ``distortion`` is given.

    Args:
        u, v: (N,) pixel coordinates.
        intr: pinhole intrinsics.
        distortion: OpenCV coefficients (k1, k2, p1, p2[, k3...]) or None.
    """
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    if distortion is None or not np.any(np.asarray(distortion)):
        x = (u - intr.cx) / intr.fx
        y = (v - intr.cy) / intr.fy
    else:
        pts = np.stack([u, v], axis=1).reshape(-1, 1, 2)
        und = cv2.undistortPoints(pts, intr.K, np.asarray(distortion, dtype=np.float64),
                                  criteria=(cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)).reshape(-1, 2)
        x, y = und[:, 0], und[:, 1]
    return np.stack([x, y, np.ones_like(x)], axis=1)


def intersect_rays(rays: np.ndarray, plane: Plane, min_cos: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """Intersections of rays from the origin with a plane: (points (N, 3), valid (N,) bool).

    A ray is invalid when it is parallel to the plane or meets it behind the camera.
    """
    denom = rays @ plane.normal
    ok = np.abs(denom) > min_cos * np.linalg.norm(rays, axis=1)
    t = np.where(ok, plane.offset / np.where(ok, denom, 1.0), np.nan)
    ok &= t > 0
    return rays * t[:, None], ok


def triangulate(profile: StripeProfile, intr: CameraIntrinsics, plane: Plane,
                distortion: np.ndarray | None = None, max_range: float = np.inf) -> LaserPoints:
    """Exact triangulation: each stripe centre's camera ray intersected with the laser plane.

    Args:
        profile: stripe centres.
        intr: intrinsics of the image the profile came from.
        plane: laser plane in the camera optical frame.
        distortion: OpenCV distortion coefficients, or None for an ideal pinhole.
        max_range: points farther than this from the camera (plane units) are dropped.

    Returns:
        The 3D points (camera frame); empty with a reason when the profile is empty or every ray is
        parallel to the plane.

    Raises:
        WheelsimError: if the profile's image size differs from the intrinsics.
    """
    check_intrinsics(intr, profile.image_size, "triangulate")
    if not profile.ok:
        z = np.zeros(0)
        return LaserPoints(np.zeros((0, 3)), z, z.copy(), np.zeros(0, dtype=np.int32), profile.reason or "no_stripe")
    rays = pixel_rays(profile.u, profile.v, intr, distortion)
    pts, ok = intersect_rays(rays, plane)
    ok &= np.linalg.norm(np.where(ok[:, None], pts, 0.0), axis=1) <= max_range
    if not np.any(ok):
        z = np.zeros(0)
        return LaserPoints(np.zeros((0, 3)), z, z.copy(), np.zeros(0, dtype=np.int32), "rays_parallel_to_plane")
    return LaserPoints(pts[ok], profile.u[ok], profile.v[ok], profile.segment[ok], "")


def fit_plane(points: np.ndarray, frame: str = "cam") -> tuple[Plane, float, float]:
    """Total-least-squares plane through (N, 3) points.

    Returns:
        (plane, rms residual, collinearity ratio s2/s1 of the singular values: near 0 means the
        points are (nearly) on one line and the plane is undetermined).
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 3:
        raise WheelsimError(f"fit_plane: expected at least 3 points of shape (N, 3), got {p.shape}")
    c = p.mean(axis=0)
    _, s, vt = np.linalg.svd(p - c, full_matrices=False)
    n = vt[2]
    plane = Plane.from_point_normal(c, n, frame)
    rms = float(s[2] / np.sqrt(p.shape[0]))
    ratio = float(s[1] / s[0]) if s[0] > 0 else 0.0
    return plane, rms, ratio


def check_transform(T: np.ndarray, what: str) -> np.ndarray:
    """``T`` as a float64 4x4 array; raises naming ``what`` unless it is a finite 4x4 transform."""
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise WheelsimError(f"{what}: expected a finite 4x4 transform")
    return T


def to_base(points: LaserPoints, T_base_cam: np.ndarray) -> np.ndarray:
    """(N, 3) base-frame coordinates of triangulated points."""
    T = check_transform(T_base_cam, "T_base_cam")
    return points.points @ T[:3, :3].T + T[:3, 3]


def split_runs(order_key: np.ndarray, pts: np.ndarray, seg: np.ndarray, max_gap: float) -> np.ndarray:
    """Run labels along the stripe: a new run where the segment changes or the 3D gap is large."""
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    gap = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    new = np.ones(pts.shape[0], dtype=bool)
    new[1:] = (seg[1:] != seg[:-1]) | (gap > max_gap)
    return np.cumsum(new) - 1


def emitter_plane(T_base_cam: np.ndarray, T_base_emitter: np.ndarray) -> Plane:
    """A line laser's sheet in the camera frame from the mount geometry: the plane through the
    emitter's origin containing its x (fan) and z (beam) axes, i.e. with normal along its y axis."""
    T_ce = invert_transform(np.asarray(T_base_cam, dtype=np.float64)) @ np.asarray(T_base_emitter, dtype=np.float64)
    return Plane.from_point_normal(T_ce[:3, 3], T_ce[:3, 1], "cam")
