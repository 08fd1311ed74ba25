"""Incline detector of Nejati & Argall, "Automated Incline Detection for Assistive Powered
Wheelchairs" (Algorithm 1), with an ADA-aware traversability verdict.

Pipeline (``docs/ramp_detector.md`` gives the details, the paper's formulas and the corrections):

1. pre-processing (Sec. III-A): block downsampling of the organized grid (the voxel grid of an
   organized cloud), distance cut ``tau``, outlier removal;
2. normals, then clustering (Algorithm 1 line 2): ``segmentation="smoothness"`` is the paper's
   region growing (neighbour-to-neighbour normal angle below the smoothness threshold);
   ``segmentation="tilt"`` (the default) groups grid neighbours whose normal is tilted from the
   up vector by an incline-like angle, which keeps a flush ramp of 2-10 deg apart from its floor;
3. ``extract_incline`` (line 4): RANSAC plane per cluster (distance threshold, normal offset,
   minimum inliers), tilt against the ground normal;
4. the ramp's rectangle (lines 6-10): landings, flush edges ``h_n``/``h_f`` with centres ``c_n``/``c_f``,
   side edges, width and length;
5. slope (lines 11-13): ``v_s = c_f - c_n``; **line 12 as printed is garbled**, so ``v_r`` is the
   horizontal projection of ``v_s`` (its geometric meaning), and ``theta_s`` the angle between
   them; the verdict uses the selected profile (``paper``: theta_max 7.13 deg, w_min 0.915 m;
   ``ada2010``: 1:12 running slope, 1:48 cross slope, 36 in clear width);
6. costmap cloud (lines 16-18): the pre-processed cloud minus the points of traversable ramps,
   except their inflated side-edge stripes.

All outputs are in the frame of the input points (the camera optical frame for a
:class:`core.frame.Frame`: x right, y down, z forward), metres and radians.

The detector is a pure function: no file I/O, printing, rendering or global state. Its RANSAC
draws from ``numpy.random.default_rng(params.ransac_seed)`` created inside each call, so the
same input gives the same output (Open3D's global-seed RANSAC is not used).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace
import math
import time

import numpy as np

from core.errors import WheelsimError
from core.traversability import PROFILES as TRAV_PROFILES, traversability

PROFILES = tuple(TRAV_PROFILES)
SEGMENTATIONS = ("tilt", "smoothness")


@dataclass(frozen=True)
class RampParams:
    """Frozen parameters of the detector (SI units: metres, radians).

    Use :meth:`paper` for the paper's values and :meth:`default` for the corrected ones.

    Attributes:
        profile: traversability profile, ``"paper"`` or ``"ada2010"``.
        segmentation: ``"smoothness"`` (the paper's neighbour-to-neighbour region growing) or
            ``"tilt"`` (incline-tilt connected components, split by similarity to the region mean).
        block_px: organized grids are downsampled by averaging ``block_px`` x ``block_px`` pixel
            blocks (the voxel grid of an organized cloud); 0 = automatic, ``round(width / 80)``
            (8 for 640 x 480: an 80 x 60 grid).
        voxel_m: voxel edge for unorganized clouds.
        max_range_m: distance cut ``tau`` (Euclidean distance from the sensor origin).
        outlier_jump_rel: a grid point is an outlier if fewer than ``outlier_min_support`` of its
            four grid neighbours lie within this fraction of its range (flying pixels).
        outlier_min_support: see ``outlier_jump_rel``; unorganized clouds use a k-NN statistical
            test with ``outlier_std`` instead.
        outlier_std: statistical outlier removal multiplier (unorganized clouds).
        normal_window: box-filter window (grid cells) that smooths the grid before the normals.
        normal_step: half-length (grid cells) of the central differences whose cross product is
            the normal (PCL's integral-image AVERAGE_3D_GRADIENT method).
        normal_knn: neighbours for PCA normals of unorganized clouds.
        max_depth_change: no normal where a stencil end's range differs from the centre's by more
            than this fraction of the range (PCL's max depth change factor).
        smoothness_rad: region-growing smoothness threshold (``segmentation="smoothness"``).
        curvature_max: PCL curvature threshold (surface variation lambda0/sum(lambda), at most
            1/3; values >= 1/3, like the paper's 2, disable it).
        incline_min_rad, incline_max_rad: normal tilt band of incline candidates
            (``segmentation="tilt"``); also ``incline_min_rad`` is the largest tilt of a level
            (landing) point.
        planes_per_cluster: planes extracted from one cluster by sequential RANSAC (the paper: 1).
        min_cluster_points: clusters with fewer downsampled points are ignored.
        plane_offset_rad: RANSAC inliers' normals must be within this angle of the plane normal
            (the paper's "offset angle for plane matching", 5 deg).
        min_inliers: minimum RANSAC inliers (the paper's 10).
        min_inlier_ratio: minimum fraction of a cluster that fits its plane.
        ransac_iters, ransac_seed: RANSAC iterations and the seed of its own generator.
        dist_thr_m, dist_thr_r2: plane distance threshold ``dist_thr_m + dist_thr_r2 * r^2`` at range r.
        plane_tilt_min_rad, plane_tilt_max_rad: a cluster's plane is an incline when its tilt
            from the up vector lies in this range (the paper states no bounds; without a minimum
            the floor itself would be reported as a ramp).
        min_length_m, min_width_m: smallest incline reported (along and across the slope).
        min_ramp_points: fewest (downsampled) points assigned to a reported incline; on grids it
            must also span at least 4 rows and 4 columns of cells (room for the normal window).
        min_rise_m: smallest height change between the incline's edges. ADA 2010 303.4 asks for
            a ramp above 13 mm; 40 mm rejects the 1-3 deg, 2.5-3.5 cm patches of Kinect v2 depth
            distortion on a flat floor (measured on ../shared/realdata/stairs_kinect2_zhao).
        min_flush_landings: with ``require_landing``, how many ends must show a flush landing
            (0: an incline whose both ends are out of view or range is reported too; long outdoor
            ramps seen from close by have neither landing in view).
        require_landing: report only inclines with at least one flush level landing (the
            paper's model: h_n and h_f are flush transitions to landings).
        landing_search_m: depth of the band searched for a landing beyond each end.
        landing_flush_m: a landing is flush when the ramp's points reach the line where its
            plane meets the landing's level to within this distance (along the run).
        theta_max_rad, w_min_m: the paper profile's limits (7.13 deg, 0.915 m).
        stripe_width_m: width of each inflated side-edge stripe kept in the costmap cloud.
        start_standoff_m: the start pose lies this far before the near edge, against the run.
    """

    profile: str = "ada2010"
    segmentation: str = "tilt"
    block_px: int = 0
    voxel_m: float = 0.03
    max_range_m: float = 5.0
    outlier_jump_rel: float = 0.05
    outlier_min_support: int = 2
    outlier_std: float = 2.0
    normal_window: int = 3
    normal_step: int = 1
    normal_knn: int = 16
    max_depth_change: float = 0.12
    smoothness_rad: float = math.radians(5.0)
    curvature_max: float = 2.0
    incline_min_rad: float = math.radians(1.0)
    incline_max_rad: float = math.radians(16.0)
    planes_per_cluster: int = 3
    min_cluster_points: int = 20
    plane_offset_rad: float = math.radians(5.0)
    min_inliers: int = 10
    min_inlier_ratio: float = 0.3
    ransac_iters: int = 24
    ransac_seed: int = 0
    dist_thr_m: float = 0.008
    dist_thr_r2: float = 0.0015
    plane_tilt_min_rad: float = math.radians(1.5)
    plane_tilt_max_rad: float = math.radians(15.0)
    min_length_m: float = 0.5
    min_width_m: float = 0.5
    min_rise_m: float = 0.04
    min_ramp_points: int = 40
    require_landing: bool = True
    min_flush_landings: int = 1
    landing_search_m: float = 0.8
    landing_flush_m: float = 0.15
    theta_max_rad: float = math.radians(7.13)
    w_min_m: float = 0.915
    stripe_width_m: float = 0.15
    start_standoff_m: float = 0.75

    def __post_init__(self) -> None:
        if self.profile not in PROFILES:
            raise WheelsimError(f"RampParams.profile: expected one of {PROFILES}, got {self.profile!r}")
        if self.segmentation not in SEGMENTATIONS:
            raise WheelsimError(f"RampParams.segmentation: expected one of {SEGMENTATIONS}, got {self.segmentation!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or isinstance(v, str):
                continue
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise WheelsimError(f"RampParams.{f.name}: expected a finite non-negative number, got {v!r}")
        if int(self.block_px) != self.block_px or self.block_px < 0:
            raise WheelsimError(f"RampParams.block_px: expected 0 (automatic) or a positive integer, got {self.block_px!r}")
        for name in ("normal_window", "normal_step", "normal_knn", "ransac_iters", "planes_per_cluster", "min_ramp_points"):
            if int(getattr(self, name)) != getattr(self, name) or getattr(self, name) < 1:
                raise WheelsimError(f"RampParams.{name}: expected a positive integer, got {getattr(self, name)!r}")
        if self.voxel_m <= 0 or self.max_range_m <= 0:
            raise WheelsimError("RampParams.voxel_m and max_range_m must be positive")
        if not self.incline_min_rad < self.incline_max_rad:
            raise WheelsimError("RampParams: expected incline_min_rad < incline_max_rad")

    @classmethod
    def paper(cls) -> "RampParams":
        """The paper's values (Sec. III): smoothness 5 deg, curvature threshold "2" (a no-op:
        PCL's curvature is at most 1/3), plane offset 5 deg, 10 inliers, tau 5 m, theta_max
        7.13 deg, w_min 0.915 m; no landing or size requirement (the paper states none)."""
        return cls(profile="paper", segmentation="smoothness", smoothness_rad=math.radians(5.0), curvature_max=2.0,
                   plane_offset_rad=math.radians(5.0), min_inliers=10, min_inlier_ratio=0.0, max_range_m=5.0,
                   theta_max_rad=math.radians(7.13), w_min_m=0.915, plane_tilt_min_rad=math.radians(1.0),
                   plane_tilt_max_rad=math.radians(20.0), min_length_m=0.0, min_width_m=0.0, min_rise_m=0.0,
                   min_ramp_points=10,
                   require_landing=False, planes_per_cluster=1)

    @classmethod
    def default(cls) -> "RampParams":
        """Corrected values: incline-tilt clustering (separates flush ramps of 2-10 deg from the
        floor), plane offset 3 deg, ends flush or out of view (no flush landing needed when
        neither end is observed: long ramps seen from close by), a minimum size, ADA 2010 profile."""
        return cls(plane_offset_rad=math.radians(3.0), min_flush_landings=0)

    def block_for(self, width: int) -> int:
        """Block size in pixels for an image ``width`` pixels wide."""
        return int(self.block_px) if self.block_px else max(1, int(round(width / 80.0)))

    def with_(self, **kw) -> "RampParams":
        return replace(self, **kw)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> "RampParams":
        names = {f.name for f in fields(cls)}
        unknown = set(d) - names
        if unknown:
            raise WheelsimError(f"RampParams: unknown fields {sorted(unknown)}")
        return cls(**d)


_ARRAY_FIELDS = {
    "corners_cam": (4, 3), "normal_cam": (3,), "centroid_cam": (3,), "near_centre_cam": (3,),
    "far_centre_cam": (3,), "slope_vec_cam": (3,), "run_vec_cam": (3,), "start_pose_cam": (3,),
    "travel_dir_cam": (3,), "left_edge_cam": (2, 3), "right_edge_cam": (2, 3),
}
_UNIT_FIELDS = {"normal_cam", "slope_vec_cam", "run_vec_cam", "travel_dir_cam"}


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
        verdict are right by construction (see :mod:`perception.ramp_geometry`)."""
        arrs = {k: np.array(kw[k], dtype=np.float64) for k in _ARRAY_FIELDS}
        if not np.isfinite(np.concatenate([a.reshape(-1) for a in arrs.values()])).all():
            return None
        obj = object.__new__(cls)
        for k, a in arrs.items():
            a.setflags(write=False)
            object.__setattr__(obj, k, a)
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
    """

    detections: tuple[RampDetection, ...]
    reason: str | None
    cleared_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3), np.float32))
    timings_s: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "detections", tuple(self.detections))
        cp = np.asarray(self.cleared_points, dtype=np.float32).reshape(-1, 3)
        object.__setattr__(self, "cleared_points", cp)
        if not self.detections and self.reason is None:
            raise WheelsimError("RampDetectionResult: a result without detections needs a reason")

    def to_dict(self, with_points: bool = False) -> dict:
        d = {"detections": [x.to_dict() for x in self.detections], "reason": self.reason,
             "timings_s": dict(self.timings_s), "n_cleared_points": int(len(self.cleared_points))}
        if with_points:
            d["cleared_points"] = self.cleared_points.tolist()
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "RampDetectionResult":
        return cls(detections=tuple(RampDetection.from_dict(x) for x in d["detections"]), reason=d["reason"],
                   cleared_points=np.asarray(d.get("cleared_points", np.zeros((0, 3))), np.float32),
                   timings_s=dict(d.get("timings_s", {})))


def verdict(slope: float, width: float, cross_slope: float, params: RampParams) -> tuple[bool, tuple[str, ...]]:
    """Traversability under ``params.profile`` and the reasons when not traversable.

    The one rule of :mod:`core.traversability`; the ``paper`` profile takes its limits from
    ``params.theta_max_rad`` / ``params.w_min_m`` (Algorithm 1 line 13, strict).
    """
    prof = TRAV_PROFILES[params.profile]
    if params.profile == "paper":
        prof = prof.with_limits(params.theta_max_rad, params.w_min_m)
    return traversability(slope, width, cross_slope, prof)


def detect_ramps(frame_or_points, params: RampParams | None = None, up_cam=None) -> RampDetectionResult:
    """Detect inclines in one frame or point cloud (Algorithm 1).

    Args:
        frame_or_points: a :class:`core.frame.Frame` (its depth image and intrinsics, and its
            ``up_cam`` unless ``up_cam`` is given), an organized (H, W, 3) array or an unorganized
            (N, 3) array of points in metres (NaN or all-zero rows are missing points).
        params: detector parameters (default: :meth:`RampParams.default`).
        up_cam: (3,) the up direction (against gravity) in the points' frame; required for arrays.

    Returns:
        The detections, or none with a reason; the costmap cloud; per-stage timings.

    Raises:
        WheelsimError: for a wrong type (not a Frame or numeric ndarray), a missing or invalid
            up vector, or wrong parameters. Degenerate data never raises.
    """
    from perception import ramp_pipeline

    t0 = time.perf_counter()
    if params is None:
        params = RampParams.default()
    if not isinstance(params, RampParams):
        raise WheelsimError(f"detect_ramps: params must be a RampParams, got {type(params).__name__}")
    prep = ramp_pipeline.prepare(frame_or_points, params, up_cam)
    return ramp_pipeline.run(prep, params, t0)
