"""Result records of the incline detector: :class:`RampDetection` (one incline) and
:class:`RampDetectionResult` (the output of :func:`perception.ramp.detect_ramps`).

Frozen, validated on construction (shapes, finiteness, unit vectors, the verdict's consistency),
with ``to_dict`` / ``from_dict`` for JSON. All vectors are in the frame of the detector's input
points (the camera optical frame for a :class:`core.frame.Frame`), metres and radians.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
import math

import numpy as np

from core.errors import WheelsimError
from perception.ramp.params import PROFILES


_ARRAY_FIELDS = {
    "corners_cam": (4, 3), "normal_cam": (3,), "centroid_cam": (3,), "near_centre_cam": (3,),
    "far_centre_cam": (3,), "slope_vec_cam": (3,), "run_vec_cam": (3,), "start_pose_cam": (3,),
    "travel_dir_cam": (3,), "left_edge_cam": (2, 3), "right_edge_cam": (2, 3),
}
_UNIT_FIELDS = {"normal_cam", "slope_vec_cam", "run_vec_cam", "travel_dir_cam"}
_ARRAY_SLOTS, _ARRAY_SIZE = {}, 0  # field: (offset, size, shape) in RampDetection._from_detector's buffer
for _k, _s in _ARRAY_FIELDS.items():
    _ARRAY_SLOTS[_k] = (_ARRAY_SIZE, int(np.prod(_s)), _s)
    _ARRAY_SIZE += int(np.prod(_s))


@dataclass(frozen=True)
class RampDetection:
    """One detected incline (all vectors in the input's frame: the optical frame for a Frame).

    Attributes:
        corners_cam: (4, 3) metres, [far_left, far_right, near_right, near_left]; "near" is the
            level-transition edge closer to the sensor, left/right as seen standing at the near
            edge centre looking at the far edge centre (clockwise from top-left in the image for
            a ramp seen head-on).
        normal_cam: (3,) unit plane normal pointing up (against gravity).
        centroid_cam: (3,) metres, centroid of the ramp's points.
        near_centre_cam, far_centre_cam: (3,) metres, c_n and c_f.
        slope_vec_cam: (3,) unit v_s, from c_n to c_f.
        run_vec_cam: (3,) unit v_r, horizontal projection of v_s.
        slope_rad: theta_s, the angle between v_s and v_r (running slope, positive).
        ascending: True when the far edge is higher than the near edge.
        cross_slope_rad: slope across the direction of travel (absolute value).
        width_m: horizontal distance between the side edges.
        length_m: |c_f - c_n| (along the slope).
        traversable: verdict under ``profile``; reasons: why not ("too_steep", "too_narrow",
            "cross_slope"), empty when traversable.
        start_pose_cam: (3,) metres, safe start position ``start_standoff_m`` before c_n.
        travel_dir_cam: (3,) unit horizontal direction of travel (= v_r).
        left_edge_cam, right_edge_cam: (2, 3) metres, [near, far] ends of the side-edge centre lines.
        n_inliers: number of (downsampled) points assigned to the ramp.
        profile: the profile the verdict used.
        near_flush, far_flush: whether a flush level landing was found at that edge (else the edge
            is the extent of the ramp's points).
    """

    corners_cam: np.ndarray
    normal_cam: np.ndarray
    centroid_cam: np.ndarray
    near_centre_cam: np.ndarray
    far_centre_cam: np.ndarray
    slope_vec_cam: np.ndarray
    run_vec_cam: np.ndarray
    slope_rad: float
    ascending: bool
    cross_slope_rad: float
    width_m: float
    length_m: float
    traversable: bool
    reasons: tuple[str, ...]
    start_pose_cam: np.ndarray
    travel_dir_cam: np.ndarray
    left_edge_cam: np.ndarray
    right_edge_cam: np.ndarray
    n_inliers: int
    profile: str = "ada2010"
    near_flush: bool = True
    far_flush: bool = True

    def __post_init__(self) -> None:
        arrs = []
        for name, shape in _ARRAY_FIELDS.items():
            a = np.array(getattr(self, name), dtype=np.float64)
            if a.shape != shape:
                raise WheelsimError(f"RampDetection.{name}: expected shape {shape}, got {a.shape}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
            arrs.append(a.reshape(-1))
        if not np.isfinite(np.concatenate(arrs)).all():
            bad = [n for n in _ARRAY_FIELDS if not np.isfinite(getattr(self, n)).all()]
            raise WheelsimError(f"RampDetection: NaN or inf not allowed in {bad}")
        for name in _UNIT_FIELDS:
            v = getattr(self, name)
            nv = math.sqrt(float(v @ v))
            if abs(nv - 1.0) > 1e-6:
                raise WheelsimError(f"RampDetection.{name}: expected a unit vector, norm {nv}")
        for name in ("slope_rad", "cross_slope_rad", "width_m", "length_m"):
            v = float(getattr(self, name))
            if not math.isfinite(v) or v < 0:
                raise WheelsimError(f"RampDetection.{name}: expected a finite non-negative number, got {v!r}")
            object.__setattr__(self, name, v)
        object.__setattr__(self, "reasons", tuple(str(r) for r in self.reasons))
        object.__setattr__(self, "n_inliers", int(self.n_inliers))
        object.__setattr__(self, "traversable", bool(self.traversable))
        object.__setattr__(self, "ascending", bool(self.ascending))
        if self.traversable == bool(self.reasons):
            raise WheelsimError("RampDetection: traversable must be True exactly when reasons is empty")
        if self.profile not in PROFILES:
            raise WheelsimError(f"RampDetection.profile: expected one of {PROFILES}")

    @classmethod
    def _from_detector(cls, **kw) -> "RampDetection | None":
        """Fast construction for the detector's own output: the arrays are copied read-only and
        checked for finiteness in one pass (None if any is not finite); shapes, units and the
        verdict are right by construction (see :mod:`perception.ramp.rectangle`)."""
        # one float64 buffer holds every array (read-only views of it): one allocation and one
        # finiteness pass instead of eleven copies and a concatenation
        buf = np.empty(_ARRAY_SIZE)
        for k, (o, n, shape) in _ARRAY_SLOTS.items():
            buf[o:o + n] = np.reshape(kw[k], -1)
        if not np.isfinite(buf).all():
            return None
        buf.setflags(write=False)
        obj = object.__new__(cls)
        for k, (o, n, shape) in _ARRAY_SLOTS.items():
            object.__setattr__(obj, k, buf[o:o + n].reshape(shape))
        for k in ("slope_rad", "cross_slope_rad", "width_m", "length_m"):
            object.__setattr__(obj, k, float(kw[k]))
        for k in ("ascending", "traversable", "near_flush", "far_flush"):
            object.__setattr__(obj, k, bool(kw[k]))
        object.__setattr__(obj, "reasons", tuple(kw["reasons"]))
        object.__setattr__(obj, "n_inliers", int(kw["n_inliers"]))
        object.__setattr__(obj, "profile", kw["profile"])
        return obj

    def to_dict(self) -> dict:
        d = {}
        for f in fields(self):
            v = getattr(self, f.name)
            d[f.name] = v.tolist() if isinstance(v, np.ndarray) else (list(v) if isinstance(v, tuple) else v)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RampDetection":
        kw = dict(d)
        kw["reasons"] = tuple(kw.get("reasons", ()))
        return cls(**kw)


#: Why an incline plane found by RANSAC gave no detection (``RampRejection.reason``).
REJECTION_REASONS = ("not_incline", "too_small", "no_landing", "blocked_end", "degenerate", "same_surface")


@dataclass(frozen=True)
class RampRejection:
    """An incline plane that the rectangle stage rejected: reported, never dropped silently.

    Attributes:
        reason: one of :data:`REJECTION_REASONS` ("blocked_end": an end meets a step or an
            obstacle, not a flush landing; "no_landing": no level landing at either end;
            "too_small": under the minimum size, rise or point count; "not_incline": the refitted
            plane's tilt is outside the incline range; "degenerate": no usable rectangle;
            "same_surface": mostly the points of an earlier detection).
        tilt_rad: the incline plane's tilt from up (its RANSAC fit).
        normal_cam: (3,) unit normal of that plane, pointing up, in the input's frame.
        centroid_cam: (3,) metres, centroid of the points the stage examined.
        n_points: number of those (downsampled) points.
    """

    reason: str
    tilt_rad: float
    normal_cam: np.ndarray
    centroid_cam: np.ndarray
    n_points: int

    def __post_init__(self) -> None:
        if self.reason not in REJECTION_REASONS:
            raise WheelsimError(f"RampRejection.reason: expected one of {REJECTION_REASONS}, got {self.reason!r}")
        for name in ("normal_cam", "centroid_cam"):
            a = np.array(getattr(self, name), dtype=np.float64)
            if a.shape != (3,) or not np.isfinite(a).all():
                raise WheelsimError(f"RampRejection.{name}: expected 3 finite numbers, got {a!r}")
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "tilt_rad", float(self.tilt_rad))
        object.__setattr__(self, "n_points", int(self.n_points))

    @classmethod
    def _from_detector(cls, reason: str, tilt_rad, normal_cam, centroid_cam, n_points) -> "RampRejection":
        """The detector's own rejections without the generic checks' overhead (one buffer, one
        finiteness test); anything the checks would refuse goes through them (and raises)."""
        buf = np.empty(6)
        buf[:3] = normal_cam
        buf[3:] = centroid_cam
        if reason not in REJECTION_REASONS or not np.isfinite(buf).all() or np.shape(normal_cam) != (3,) \
                or np.shape(centroid_cam) != (3,):
            return cls(reason, tilt_rad, normal_cam, centroid_cam, n_points)
        buf.setflags(write=False)
        obj = object.__new__(cls)
        object.__setattr__(obj, "reason", reason)
        object.__setattr__(obj, "tilt_rad", float(tilt_rad))
        object.__setattr__(obj, "normal_cam", buf[:3])
        object.__setattr__(obj, "centroid_cam", buf[3:])
        object.__setattr__(obj, "n_points", int(n_points))
        return obj

    def to_dict(self) -> dict:
        return {"reason": self.reason, "tilt_rad": self.tilt_rad, "tilt_deg": math.degrees(self.tilt_rad),
                "normal_cam": self.normal_cam.tolist(), "centroid_cam": self.centroid_cam.tolist(),
                "n_points": self.n_points}

    @classmethod
    def from_dict(cls, d: dict) -> "RampRejection":
        return cls(d["reason"], d["tilt_rad"], d["normal_cam"], d["centroid_cam"], d["n_points"])


@dataclass(frozen=True)
class RampDetectionResult:
    """Output of :func:`detect_ramps`.

    Attributes:
        detections: the inclines found (traversable or not), largest first.
        reason: why nothing was found ("empty_cloud", "all_nan", "too_few_points",
            "no_incline_cluster", "no_landing", "too_small", "bad_shape"), else None.
        cleared_points: (N, 3) float32, the pre-processed cloud with traversable ramps removed
            except their side-edge stripes (Algorithm 1 line 18), in the input's frame.
        timings_s: seconds per stage ("prep", "normals", "cluster", "incline", "geometry",
            "costmap", "total").
        rejected: the incline planes that gave no detection, each with its reason (inclines
            that fail the traversability verdict are detections with ``traversable`` False and
            their ``reasons``).
        route: how the input reached the detector (``perception.ramp.preprocess.ROUTES``: "depth",
            "grid_pinhole", "cloud_lattice", ...); "" when not recorded.
    """

    detections: tuple[RampDetection, ...]
    reason: str | None
    cleared_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    timings_s: dict = field(default_factory=dict)
    rejected: tuple[RampRejection, ...] = ()
    route: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "detections", tuple(self.detections))
        object.__setattr__(self, "rejected", tuple(self.rejected))
        cp = np.asarray(self.cleared_points, dtype=np.float32).reshape(-1, 3)
        object.__setattr__(self, "cleared_points", cp)
        if not self.detections and self.reason is None:
            raise WheelsimError("RampDetectionResult: a result without detections needs a reason")

    def to_dict(self, with_points: bool = False) -> dict:
        d = {"detections": [x.to_dict() for x in self.detections], "reason": self.reason,
             "timings_s": dict(self.timings_s), "n_cleared_points": int(len(self.cleared_points)),
             "rejected": [x.to_dict() for x in self.rejected], "route": self.route}
        if with_points:
            d["cleared_points"] = self.cleared_points.tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RampDetectionResult":
        return cls(detections=tuple(RampDetection.from_dict(x) for x in d["detections"]), reason=d["reason"],
                   cleared_points=np.asarray(d.get("cleared_points", np.zeros((0, 3))), np.float32),
                   timings_s=dict(d.get("timings_s", {})),
                   rejected=tuple(RampRejection.from_dict(x) for x in d.get("rejected", ())), route=d.get("route", ""))
