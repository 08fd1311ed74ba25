"""Judging one detection against one truth ramp (the paper's "correctly classified", Sec. IV-A).

The paper counts a ramp as correctly classified when the algorithm "estimated the four corners of
the ramp and the ramp edges, and returns a safe starting point and direction arrow". Here, for the
part of the ramp the sensor returned (:mod:`benchmarks.eval.table1.observe`), in this order (the
first failed check is the pair's reason; docs/scoring.md):

``misplaced``     less than ``min_precision`` of the detection's ground-plane area lies on the ramp
``too_small``     it covers less than ``min_coverage`` of the observed ramp area
``corner_off``    a corner in view is farther than the range-dependent tolerance from its match
``edge_off``      an edge in view (its observed samples) is farther than the tolerance from the
                  detected edge of the same name
``wrong_slope``   running slope off by more than ``slope_tol_rad``
``wrong_width``   width off by more than ``width_tol_m`` (judged when both side edges are in view)
``wrong_heading`` the direction arrow off by more than ``heading_tol_rad`` (horizontal angle)
``wrong_verdict`` traversable / not traversable differs from the truth under the profile
``bad_start``     navigable ramp: the start pose is off the centre line, or (near edge in view) not
                  before the near edge within ``start_before_max_m``
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import cv2
import numpy as np

from benchmarks.eval.table1.config import ScoringRules
from benchmarks.eval.table1.observe import EDGES, ObservedRamp

CHECKS = ("misplaced", "too_small", "corner_off", "edge_off", "wrong_slope", "wrong_width", "wrong_heading",
          "wrong_verdict", "bad_start")


@dataclass(frozen=True)
class PairJudgement:
    """Errors of one detection against one truth ramp and the checks it failed.

    Attributes:
        coverage: share of the observed ramp area inside the detection (ground plane, 0..1).
        precision: share of the detection's ground-plane area on the true ramp rectangle (0..1).
        iou_obs: diagnostic: detection vs observed area, intersection over union.
        corners_judged: corners in view; corner_err_max_m: worst error among them (m, NaN if none);
            corner_excess_m: worst (error - tolerance) among them (<= 0 passes; NaN if none).
        edges_judged: edges in view; edge_err_max_m: worst distance (m) of an observed edge sample
            from the detected edge of the same name (NaN if none); edge_excess_m as for corners.
        slope_err_rad, heading_err_rad: absolute errors (radians).
        width_err_m: absolute width error (m), NaN when both side edges are not in view.
        truth_traversable, det_traversable: verdicts (truth under ``profile``).
        start_judged: whether the start pose was judged (navigable ramp, navigable verdict).
        start_lateral_m: start pose distance from the true centre line (m, NaN if not judged).
        start_along_m: start pose position along the run from the true near edge (m, negative =
            before it; NaN unless the near edge is in view).
        profile: the profile the truth's verdict was read under.
        failed: the failed checks, in :data:`CHECKS` order (empty = a match).
    """

    coverage: float
    precision: float
    iou_obs: float
    corners_judged: int
    corner_err_max_m: float
    corner_excess_m: float
    edges_judged: int
    edge_err_max_m: float
    edge_excess_m: float
    slope_err_rad: float
    heading_err_rad: float
    width_err_m: float
    truth_traversable: bool
    det_traversable: bool
    start_judged: bool
    start_lateral_m: float
    start_along_m: float
    profile: str
    failed: tuple[str, ...]

    @property
    def passed(self) -> bool:
        return not self.failed

    @property
    def reason(self) -> str:
        """The first failed check ('' for a match)."""
        return self.failed[0] if self.failed else ""


def _hull(pts: np.ndarray) -> np.ndarray:
    return cv2.convexHull(np.asarray(pts, dtype=np.float32).reshape(-1, 1, 2)).reshape(-1, 2).astype(np.float64)


def _inside_convex(poly: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """(N,) bool: points (N, 2) inside or on the convex polygon ``poly`` (M, 2), either winding.

    Hand-written (a few numpy lines over all edges at once) because a per-point
    ``cv2.pointPolygonTest`` loop is thousands of Python calls per pair."""
    if len(pts) == 0:
        return np.zeros(0, dtype=bool)
    a, b = poly, np.roll(poly, -1, axis=0)
    cross = ((b[:, 0] - a[:, 0])[None] * (pts[:, 1][:, None] - a[:, 1][None])
             - (b[:, 1] - a[:, 1])[None] * (pts[:, 0][:, None] - a[:, 0][None]))
    eps = 1e-9
    return (cross >= -eps).all(axis=1) | (cross <= eps).all(axis=1)


def _area(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _seg_dist(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distances of points (N, 2) from the segment a-b."""
    ab = b - a
    L2 = float(ab @ ab)
    u = np.clip(((p - a) @ ab) / L2, 0.0, 1.0) if L2 > 1e-18 else np.zeros(len(p))
    return np.linalg.norm(p - (a[None] + u[:, None] * ab[None]), axis=1)


def _horizontal_angle(a: np.ndarray, b: np.ndarray, up: np.ndarray) -> float:
    a = a - (a @ up) * up
    b = b - (b @ up) * up
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        return math.pi
    return float(math.acos(np.clip(a @ b / (na * nb), -1.0, 1.0)))


def judge_pair(det, truth, obs: ObservedRamp, up_cam: np.ndarray, rules: ScoringRules) -> PairJudgement:
    """Judge detection ``det`` (a :class:`perception.ramp.RampDetection`) against ``truth``
    (``sim.props.RampTruth``, camera frame) given what the sensor returned of it (``obs``)."""
    nan = float("nan")
    up = np.asarray(up_cam, dtype=np.float64)
    up = up / np.linalg.norm(up)
    gf = obs.frame
    det_corners = np.asarray(det.corners_cam, dtype=np.float64)
    det_st = gf.to_st(det_corners)
    hull = _hull(det_st)
    det_area = _area(hull) if len(hull) >= 3 else 0.0
    rect = _hull(obs.rect_st)
    if det_area > 1e-9:
        inter, _ = cv2.intersectConvexConvex(hull.astype(np.float32), rect.astype(np.float32))
        precision = float(inter) / det_area
        inside = _inside_convex(hull, obs.cells_st)
    else:
        precision = 0.0
        inside = np.zeros(len(obs.cells_st), dtype=bool)
    n_obs = len(obs.cells_st)
    coverage = float(inside.mean()) if n_obs else 0.0
    inter_obs = float(inside.sum()) * obs.cell_area_m2
    union = det_area + obs.area_m2 - inter_obs
    iou = inter_obs / union if union > 1e-12 else 0.0

    # Corners in view.
    cv = np.asarray(obs.corner_visible, dtype=bool)
    err = np.linalg.norm(det_corners - np.asarray(truth.corners, dtype=np.float64), axis=1)
    tol = rules.corner_tol(obs.corner_range_m)
    c_max = float(err[cv].max()) if cv.any() else nan
    c_exc = float((err - tol)[cv].max()) if cv.any() else nan
    # Edges in view: observed samples of the true edge against the detected edge of the same name.
    ev = obs.edge_visible(rules)
    e_max, e_exc = nan, nan
    for k, (name, i, j) in enumerate(EDGES):
        if not ev[k] or len(obs.edge_st[k]) == 0:
            continue
        d = float(_seg_dist(obs.edge_st[k], det_st[i], det_st[j]).max())
        t_edge = float(rules.corner_tol(max(obs.corner_range_m[i], obs.corner_range_m[j])))
        e_max = d if math.isnan(e_max) else max(e_max, d)
        e_exc = d - t_edge if math.isnan(e_exc) else max(e_exc, d - t_edge)
    slope_err = abs(float(det.slope_rad) - float(truth.slope))
    width_judged = bool(ev[2] and ev[3])
    width_err = abs(float(det.width_m) - float(truth.width)) if width_judged else nan
    heading_err = _horizontal_angle(np.asarray(det.travel_dir_cam, dtype=np.float64),
                                    np.asarray(truth.run_dir, dtype=np.float64), up)
    profile = rules.profile or getattr(det, "profile", None) or "ada2010"
    truth_trav = bool(truth.traversable.get(profile))
    det_trav = bool(det.traversable)
    # Start pose (navigable ramp, navigable verdict): on the centre line, before the near edge.
    start_judged = truth_trav and det_trav
    lat = along = nan
    start_ok = True
    if start_judged:
        st = gf.to_st(np.asarray(det.start_pose_cam, dtype=np.float64))[0]
        lat = abs(float(st[1]) - float(obs.rect_st[:, 1].mean()))
        start_ok = lat <= rules.start_lateral_tol_m
        if ev[0]:
            along = float(st[0]) - float(obs.rect_st[[2, 3], 0].mean())
            start_ok = start_ok and -rules.start_before_max_m <= along <= rules.start_after_tol_m

    failed = []
    if precision < rules.min_precision:
        failed.append("misplaced")
    if coverage < rules.min_coverage:
        failed.append("too_small")
    if cv.any() and c_exc > 0.0:
        failed.append("corner_off")
    if not math.isnan(e_exc) and e_exc > 0.0:
        failed.append("edge_off")
    if slope_err > rules.slope_tol_rad:
        failed.append("wrong_slope")
    if width_judged and width_err > rules.width_tol_m:
        failed.append("wrong_width")
    if heading_err > rules.heading_tol_rad:
        failed.append("wrong_heading")
    if det_trav != truth_trav:
        failed.append("wrong_verdict")
    if not start_ok:
        failed.append("bad_start")
    return PairJudgement(
        coverage=coverage, precision=precision, iou_obs=iou, corners_judged=int(cv.sum()), corner_err_max_m=c_max,
        corner_excess_m=c_exc, edges_judged=int(ev.sum()), edge_err_max_m=e_max, edge_excess_m=e_exc,
        slope_err_rad=slope_err, heading_err_rad=heading_err, width_err_m=width_err, truth_traversable=truth_trav,
        det_traversable=det_trav, start_judged=start_judged, start_lateral_m=lat, start_along_m=along,
        profile=profile, failed=tuple(failed),
    )
