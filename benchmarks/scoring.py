"""Scoring ramp detections against ground truth, one frame at a time (no detector code here).

Rules (docs/scoring.md; the :class:`ScoringRules` values are recorded with every result):

* Visibility (:func:`sim.truth.visible_ramp`): a ramp is **observable** when at least
  ``min_visible_fraction`` of its area is in view (in the image, within the detector's range,
  not occluded); each corner is visible or not.
* A detection **matches** a truth ramp when every *visible* true corner is within
  ``corner_tol_m + corner_tol_per_m * range`` (its distance from the camera) of the detected corner of the same name (far-left, far-right, near-right, near-left), the width
  is within ``width_tol_m`` (checked when a left and a right corner of the same edge are visible,
  i.e. the ramp's full width is in view), the slope within ``slope_tol_rad``, the direction of
  travel within ``heading_tol_rad``, and the detection's centre lies on the true ramp (within
  ``corner_tol_m`` of its rectangle). Corners out of view cannot be judged and are not; each truth
  ramp takes at most one detection (greedy, smallest worst-corner error first).
* A **true positive** is a matched detection. A **false positive** is a detection that matches no
  truth ramp; in a negative scene (``expect_ramp`` false) every detection is one. A **miss** is an
  observable truth ramp with no match. A matched ramp's traversability verdict is compared with
  the truth under ``profile`` (``verdict_ok``), which is how steep and narrow ramps are counted.
* Frame outcome (Table I counts frames, as the paper did): ``tp`` when a ramp is matched, ``fp``
  when any detection is unmatched (a frame can be both: ``tp+fp``), ``miss``, ``tn`` (negative scene,
  nothing reported), or ``unobservable`` (nothing observable and nothing reported).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math

import numpy as np

from sim.truth import VisibleRamp


@dataclass(frozen=True)
class ScoringRules:
    """Tolerances of a match (SI units) and the profile used to check verdicts."""

    corner_tol_m: float = 0.15
    corner_tol_per_m: float = 0.03  # + this much per metre of the corner's range (noise, block size grow with it)
    slope_tol_rad: float = math.radians(2.0)
    width_tol_m: float = 0.20
    heading_tol_rad: float = math.radians(10.0)
    min_visible_fraction: float = 0.25
    profile: str = "ada2010"
    version: int = 1

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class MatchErrors:
    corner_max_m: float
    corner_mean_m: float
    corner_excess_m: float  # largest (error - tolerance at that corner's range); <= 0 when all are within
    slope_rad: float
    width_m: float
    heading_rad: float
    offset_m: float
    corners_judged: int

    def within(self, r: ScoringRules) -> bool:
        corners_ok = self.corners_judged == 0 or self.corner_excess_m <= 0.0
        width_ok = math.isnan(self.width_m) or self.width_m <= r.width_tol_m
        return (corners_ok and width_ok and self.slope_rad <= r.slope_tol_rad
                and self.heading_rad <= r.heading_tol_rad and self.offset_m <= r.corner_tol_m)


def _horizontal_angle(a: np.ndarray, b: np.ndarray, up: np.ndarray) -> float:
    a = a - (a @ up) * up
    b = b - (b @ up) * up
    na, nb = np.linalg.norm(a), np.linalg.norm(b)
    if na < 1e-9 or nb < 1e-9:
        return math.pi
    return float(math.acos(np.clip(a @ b / (na * nb), -1.0, 1.0)))


def _offset_from_rectangle(p: np.ndarray, truth) -> float:
    """Distance (in the ramp plane) from point ``p`` to the truth ramp's rectangle (0 inside)."""
    far_l, far_r, near_r, near_l = truth.corners
    a = far_l - near_l  # along the slope
    b = near_r - near_l  # across, left -> right
    q = p - near_l
    s = np.clip(q @ a / (a @ a), 0.0, 1.0)
    t = np.clip(q @ b / (b @ b), 0.0, 1.0)
    closest = near_l + s * a + t * b
    return float(np.linalg.norm(p - closest))


def match_errors(det, truth, visible: VisibleRamp, up_cam: np.ndarray, rules: ScoringRules | None = None) -> MatchErrors:
    """Errors of detection ``det`` (a :class:`perception.ramp.RampDetection`) against a truth ramp.

    ``corner_max_m``/``corner_mean_m`` cover the visible corners (all four when none is visible,
    for the record; the match then relies on the other criteria). ``width_m`` is NaN when the full
    width is not in view. ``offset_m``: how far the detection's centre lies off the true ramp.
    """
    corners = np.asarray(det.corners_cam)
    err = np.linalg.norm(corners - truth.corners, axis=1)
    cv = np.asarray(visible.corner_visible, dtype=bool)
    e = err[cv] if cv.any() else err
    r = rules or ScoringRules()
    tol = r.corner_tol_m + r.corner_tol_per_m * np.linalg.norm(truth.corners, axis=1)
    excess = (err - tol)[cv] if cv.any() else err - tol
    full_width = bool((cv[0] and cv[1]) or (cv[2] and cv[3]))
    return MatchErrors(
        corner_max_m=float(e.max()), corner_mean_m=float(e.mean()), corner_excess_m=float(excess.max()),
        slope_rad=abs(float(det.slope_rad) - truth.slope),
        width_m=abs(float(det.width_m) - truth.width) if full_width else float("nan"),
        heading_rad=_horizontal_angle(np.asarray(det.travel_dir_cam), truth.run_dir, up_cam),
        offset_m=_offset_from_rectangle(corners.mean(axis=0), truth),
        corners_judged=int(cv.sum()),
    )


@dataclass(frozen=True)
class FrameScore:
    """The score of one frame. Error fields refer to the best detection for the first ramp."""

    outcome: str
    tp: int
    fp: int
    miss: int
    n_detections: int
    n_truth: int
    observable: bool
    visible_fraction: float
    corners_judged: int
    corner_err_max_m: float
    corner_err_mean_m: float
    slope_err_deg: float
    width_err_m: float
    heading_err_deg: float
    det_traversable: float  # 1/0 for the matched (or best) detection, NaN if none
    truth_traversable: float
    verdict_ok: float
    det_ascending: float

    def to_dict(self) -> dict:
        return asdict(self)


def score_frame(detections, truths_cam, visibles, up_cam: np.ndarray, expect_ramp: bool,
                rules: ScoringRules) -> FrameScore:
    """Score one frame's detections against its ground-truth ramps (camera frame)."""
    dets = list(detections)
    nan = float("nan")
    pairs = []
    if expect_ramp:
        for ti, (t, v) in enumerate(zip(truths_cam, visibles)):
            for di, d in enumerate(dets):
                e = match_errors(d, t, v, up_cam, rules)
                pairs.append((e.corner_max_m, ti, di, e))
    pairs.sort(key=lambda x: x[0])
    used_t, used_d, matched = set(), set(), {}
    for _, ti, di, e in pairs:
        if ti in used_t or di in used_d or not e.within(rules):
            continue
        used_t.add(ti)
        used_d.add(di)
        matched[ti] = (di, e)
    tp = len(matched)
    fp = len(dets) - len(used_d)
    observable = [v.fraction >= rules.min_visible_fraction for v in visibles] if expect_ramp else []
    miss = sum(1 for ti, ob in enumerate(observable) if ob and ti not in matched)
    if tp and fp:
        outcome = "tp+fp"
    elif tp:
        outcome = "tp"
    elif fp:
        outcome = "fp"
    elif miss:
        outcome = "miss"
    elif not expect_ramp:
        outcome = "tn"
    else:
        outcome = "unobservable"
    # Errors of the matched (else best) detection against the first ramp.
    best = matched.get(0)
    if best is None:
        cands = [(e.corner_max_m, di, e) for _, ti, di, e in pairs if ti == 0]
        best = (min(cands)[1], min(cands)[2]) if cands else None
    if best is not None and truths_cam:
        di, e = best
        d, t = dets[di], truths_cam[0]
        det_trav, truth_trav = float(bool(d.traversable)), float(bool(t.traversable.get(rules.profile)))
        errs = (e.corner_max_m, e.corner_mean_m, math.degrees(e.slope_rad), e.width_m, math.degrees(e.heading_rad))
        judged = e.corners_judged
        verdict_ok = float(det_trav == truth_trav)
        asc = float(bool(d.ascending))
    else:
        det_trav = verdict_ok = asc = nan
        truth_trav = float(bool(truths_cam[0].traversable.get(rules.profile))) if truths_cam else nan
        errs = (nan,) * 5
        judged = int(np.sum(visibles[0].corner_visible)) if visibles else 0
    return FrameScore(
        outcome=outcome, tp=tp, fp=fp, miss=miss, n_detections=len(dets), n_truth=len(truths_cam) if expect_ramp else 0,
        observable=bool(observable and observable[0]), visible_fraction=float(visibles[0].fraction) if visibles else 0.0, corners_judged=judged,
        corner_err_max_m=errs[0], corner_err_mean_m=errs[1], slope_err_deg=errs[2], width_err_m=errs[3],
        heading_err_deg=errs[4], det_traversable=det_trav, truth_traversable=truth_trav, verdict_ok=verdict_ok,
        det_ascending=asc,
    )


def evaluate_frame(frame, result, truth, expect_ramp: bool, rules: ScoringRules, clean_depth=None,
                   max_range_m: float = 5.0) -> tuple[FrameScore, list]:
    """Score one frame: the runner's single entry point into Table I evaluation.

    Args:
        frame: the core.frame.Frame the detector saw.
        result: its RampDetectionResult.
        truth: sim.truth.FrameTruth of the frame (exact; scoring may use it, the detector never).
        expect_ramp: whether the scenario has a ramp to find.
        rules: the scoring rules.
        clean_depth: noiseless depth of the frame (H, W), or None.
        max_range_m: range limit for visibility.

    Returns:
        (score, visibilities) where visibilities has one record per true ramp.
    """
    from sim.truth import visible_ramp

    depth = clean_depth if clean_depth is not None else frame.depth
    vis = [visible_ramp(r, frame.intrinsics, depth, max_range_m) for r in truth.ramps_cam]
    return score_frame(result.detections, truth.ramps_cam, vis, frame.up_cam, expect_ramp, rules), vis
