"""The incline detector's entry point, :func:`detect_ramps` (Algorithm 1): the stages in order.

prepare (:mod:`~perception.ramp.preprocess`) -> normals (:mod:`~perception.ramp.normals`) ->
cluster (:mod:`~perception.ramp.segment`) -> inclines (:mod:`~perception.ramp.incline`) ->
rectangle and verdict per incline (:mod:`~perception.ramp.rectangle`) -> costmap cloud
(lines 16-18: the pre-processed cloud minus the points of traversable ramps, except their
side-edge stripes).
"""

from __future__ import annotations

import time

import numpy as np

from core.errors import WheelsimError
from perception.ramp.incline import Context, extract_inclines
from perception.ramp.normals import estimate_normals
from perception.ramp.params import RampParams
from perception.ramp.preprocess import Prepared, prepare
from perception.ramp.records import RampDetectionResult, RampRejection
from perception.ramp.rectangle import build_detection
from perception.ramp.segment import cluster, level_reference


def detect_ramps(frame_or_points, params: RampParams | None = None, up_cam=None,
                 intrinsics=None) -> RampDetectionResult:
    """Detect inclines in one frame or point cloud (Algorithm 1).

    Args:
        frame_or_points: a :class:`core.frame.Frame` (its depth image and intrinsics, and its
            ``up_cam`` unless ``up_cam`` is given), an organized (H, W, 3) array or an unorganized
            (N, 3) array of points in metres (NaN or all-zero rows are missing points).
        params: detector parameters (default: :meth:`RampParams.default`).
        up_cam: (3,) the up direction (against gravity) in the points' frame; required for arrays.
        intrinsics: optional :class:`core.frame.CameraIntrinsics` of an array's points (optical
            frame); without them an array from a pinhole camera has them recovered from its
            points (:mod:`perception.ramp.pinhole`), so every format of a frame takes the
            Frame's path.

    Returns:
        The detections, or none with a reason; the inclines rejected and why; the costmap
        cloud; per-stage timings; the input's route.

    Raises:
        WheelsimError: for a wrong type (not a Frame or numeric ndarray), a missing or invalid
            up vector, or wrong parameters. Degenerate data never raises.
    """
    t0 = time.perf_counter()
    if params is None:
        params = RampParams.default()
    if not isinstance(params, RampParams):
        raise WheelsimError(f"detect_ramps: params must be a RampParams, got {type(params).__name__}")
    prep = prepare(frame_or_points, params, up_cam, intrinsics)
    t1 = time.perf_counter()
    prep = estimate_normals(prep, params)
    timings = {"prep": t1 - t0, "normals": time.perf_counter() - t1}
    return _run(prep, params, t0, timings)


def _run(prep: Prepared, params: RampParams, t0: float, timings: dict) -> RampDetectionResult:
    """Clusters, inclines, rectangles and the costmap cloud of a prepared cloud with normals."""
    if prep.reason is not None:
        timings["total"] = time.perf_counter() - t0
        return RampDetectionResult((), prep.reason, np.zeros((0, 3), np.float32), timings, (), prep.route)
    t = time.perf_counter()
    prep = level_reference(prep, params)
    clusters = cluster(prep, params)
    timings["cluster"] = time.perf_counter() - t
    t = time.perf_counter()
    ctx = Context(prep, params)
    inclines = []
    for c in clusters:
        inclines.extend(extract_inclines(ctx, c))
    timings["incline"] = time.perf_counter() - t
    t = time.perf_counter()
    dets, why, rejected = [], [], []
    M = len(prep.valid)
    removed = np.zeros(M, bool)
    taken = None
    for pl in inclines:
        if taken is not None and np.count_nonzero(taken[pl.inliers]) > 0.5 * len(pl.inliers):
            rejected.append(_rejection(prep, pl, pl.inliers, "same_surface"))
            continue  # the same surface as an earlier detection
        det, ramp_idx, keep_idx, reason = build_detection(ctx, pl, taken)
        if det is None:
            why.append(reason)
            rejected.append(_rejection(prep, pl, ramp_idx if len(ramp_idx) else pl.inliers, reason))
            continue
        if taken is None:
            taken = np.zeros(M, bool)
        taken[ramp_idx] = True
        dets.append(det)
        if det.traversable:
            removed[ramp_idx] = True
            removed[keep_idx] = False
    timings["geometry"] = time.perf_counter() - t
    t = time.perf_counter()
    keep = prep.valid & ~removed if dets else prep.valid
    cleared = np.compress(keep, prep.P3, axis=1).T
    timings["costmap"] = time.perf_counter() - t
    reason = None
    if not dets:
        if not inclines:
            reason = "no_incline_cluster"
        elif "no_landing" in why:
            reason = "no_landing"
        else:
            reason = why[0] if why else "no_incline_cluster"
    timings["total"] = time.perf_counter() - t0
    return RampDetectionResult(tuple(dets), reason, cleared, timings, tuple(rejected), prep.route)


def _rejection(prep: Prepared, pl, idx: np.ndarray, reason: str) -> RampRejection:
    """The report of an incline plane that gave no detection (its RANSAC plane, the points examined)."""
    return RampRejection._from_detector(reason, pl.tilt, pl.n, prep.points(idx).mean(axis=0), len(idx))
