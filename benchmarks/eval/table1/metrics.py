"""The score of one frame: outcome, the reason for every non-TP, and the errors the match used.

Frame outcomes (Table I counts frames, as the paper did):

``tp``          a truth ramp matched (every check of :mod:`benchmarks.eval.table1.match` passed)
``tp+fp``       a match and also a detection that matched nothing (counted in TP# and FP#)
``fp``          a detection matched nothing (in a negative scene, any detection)
``miss``        a judgeable ramp and no matching detection, nothing spurious
``tn``          negative scene, nothing reported
``unjudgeable`` the sensor returned less than ``min_visible_fraction`` of the ramp and nothing was
                reported off it: never a TP, never a miss; its own outcome
(``error``      the frame raised: written by the runner, not here)

``fail_reason`` (every non-TP frame has one): ``missed`` (nothing reported), ``spurious`` (a
detection on no ramp), ``unjudgeable``, or the first failed check of the detection that overlaps
the ramp most (``misplaced``, ``too_small``, ``corner_off``, ``edge_off``, ``wrong_slope``,
``wrong_width``, ``wrong_heading``, ``wrong_verdict``, ``bad_start``); ``failed_checks`` lists
all of that detection's failed checks joined by ``+``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
import math

import numpy as np

from benchmarks.eval.table1.config import ScoringRules
from benchmarks.eval.table1.match import CHECKS, PairJudgement, judge_pair

OUTCOMES = ("tp", "tp+fp", "fp", "miss", "tn", "unjudgeable")
REASONS = ("", "missed", "spurious", "unjudgeable") + CHECKS
#: Columns of :class:`FrameScore` the match decides with; the other numeric columns are diagnostic.
USED_IN_MATCH = ("visible_fraction", "coverage", "precision", "corners_judged", "corner_excess_m", "edges_judged",
                 "edge_excess_m", "slope_err_deg", "width_err_m", "heading_err_deg", "verdict_ok",
                 "start_lateral_m", "start_along_m")
DIAGNOSTIC = ("iou_obs", "corner_err_max_m", "edge_err_max_m", "det_traversable", "truth_traversable",
              "det_ascending")


@dataclass(frozen=True)
class FrameScore:
    """The score of one frame. Error fields: the matched (else the most overlapping) detection
    against the first truth ramp; NaN where nothing was judged.

    Attributes:
        outcome: one of :data:`OUTCOMES`. success: True for a TP frame (``tp`` or ``tp+fp``).
        fail_reason: one of :data:`REASONS` ('' for tp and tn). failed_checks: '+'-joined.
        row_key: grouping key of the Table I row (the scenario id).
        tp, fp, miss: counts; n_detections, n_truth: sizes.
        observable: the first ramp is judgeable. visible_fraction: its returned share of area.
        corners_judged, edges_judged: corners / edges in view (0-4).
        coverage, precision: ground-plane shares (0..1), see :class:`PairJudgement`.
        iou_obs: diagnostic IoU of detection and observed area.
        corner_err_max_m, corner_excess_m, edge_err_max_m, edge_excess_m: metres (excess <= 0 passes).
        slope_err_deg, heading_err_deg: degrees; width_err_m: metres (NaN: side edges not in view).
        start_lateral_m, start_along_m: start pose errors (metres; NaN when not judged).
        det_traversable, truth_traversable, verdict_ok: 1.0/0.0 (NaN without a detection).
        verdict_profile: profile the truth's verdict was read under.
        det_ascending: diagnostic, 1.0/0.0.
    """

    outcome: str
    success: bool
    fail_reason: str
    failed_checks: str
    row_key: str
    tp: int
    fp: int
    miss: int
    n_detections: int
    n_truth: int
    observable: bool
    visible_fraction: float
    corners_judged: int
    edges_judged: int
    coverage: float
    precision: float
    iou_obs: float
    corner_err_max_m: float
    corner_excess_m: float
    edge_err_max_m: float
    edge_excess_m: float
    slope_err_deg: float
    width_err_m: float
    heading_err_deg: float
    start_lateral_m: float
    start_along_m: float
    det_traversable: float
    truth_traversable: float
    verdict_ok: float
    verdict_profile: str
    det_ascending: float

    def __post_init__(self) -> None:
        if self.outcome not in OUTCOMES:
            raise ValueError(f"FrameScore.outcome: expected one of {OUTCOMES}, got {self.outcome!r}")
        if self.fail_reason not in REASONS:
            raise ValueError(f"FrameScore.fail_reason: expected one of {REASONS}, got {self.fail_reason!r}")
        if self.success != (self.outcome in ("tp", "tp+fp")):
            raise ValueError("FrameScore.success must be True exactly for tp and tp+fp frames")

    def to_dict(self) -> dict:
        return asdict(self)


def _overlap(j: PairJudgement) -> float:
    return j.coverage * j.precision


def score_frame(detections, truths_cam, observed, up_cam: np.ndarray, expect_ramp: bool, rules: ScoringRules,
                row_key: str = "") -> FrameScore:
    """Score one frame.

    Args:
        detections: the frame's RampDetection records.
        truths_cam: ``sim.props.RampTruth`` per true ramp (camera frame).
        observed: :class:`benchmarks.eval.table1.observe.ObservedRamp` per true ramp.
        up_cam: (3,) the exact up direction in the camera frame.
        expect_ramp: False in a negative scene (any detection is a false positive).
        rules: the scoring rules.
        row_key: the Table I row this frame belongs to.
    """
    dets = list(detections)
    truths = list(truths_cam) if expect_ramp else []
    obs = list(observed)[: len(truths)]
    nan = float("nan")
    judgeable = [o.fraction >= rules.min_visible_fraction for o in obs]
    J = {(ti, di): judge_pair(d, t, o, up_cam, rules)
         for ti, (t, o) in enumerate(zip(truths, obs)) for di, d in enumerate(dets)}
    cands = sorted(((-_overlap(j), ti, di) for (ti, di), j in J.items() if j.passed and judgeable[ti]))
    used_t, used_d, matched = set(), set(), {}
    for _, ti, di in cands:
        if ti in used_t or di in used_d:
            continue
        used_t.add(ti)
        used_d.add(di)
        matched[ti] = di
    tp = len(matched)
    # A detection that lies on a ramp too little of which was returned cannot be judged: neither TP nor FP.
    ignored = {di for di in range(len(dets)) if di not in used_d and any(
        not judgeable[ti] and J[ti, di].precision >= rules.min_precision for ti in range(len(truths)))}
    fp = len(dets) - len(used_d) - len(ignored)
    miss = sum(1 for ti in range(len(truths)) if judgeable[ti] and ti not in matched)

    # The pair the error columns describe: the match of ramp 0, else its most overlapping detection.
    best, di0 = None, None
    if truths and dets:
        di0 = matched.get(0)
        if di0 is None:
            di0 = max(range(len(dets)), key=lambda di: (_overlap(J[0, di]), -len(J[0, di].failed)))
        best = J[0, di0]
    any_judgeable = any(judgeable)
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
        outcome = "unjudgeable"
    if outcome in ("tp", "tn"):
        reason, checks = "", ""
    elif outcome == "tp+fp":
        reason, checks = "spurious", "spurious"
    elif outcome == "unjudgeable":
        reason, checks = "unjudgeable", "unjudgeable"
    elif outcome == "miss" and not dets:
        reason, checks = "missed", "missed"
    elif best is not None and judgeable[0] and best.failed:
        reason, checks = best.reason, "+".join(best.failed)
    elif not any_judgeable or not truths:
        reason, checks = "spurious", "spurious"
    else:
        # ramp 0 judgeable but its best detection passed (taken by another ramp) or another ramp missed.
        reason, checks = "missed", "missed"

    if best is not None:
        e = best
        vals = dict(corners_judged=e.corners_judged, edges_judged=e.edges_judged, coverage=e.coverage,
                    precision=e.precision, iou_obs=e.iou_obs, corner_err_max_m=e.corner_err_max_m,
                    corner_excess_m=e.corner_excess_m, edge_err_max_m=e.edge_err_max_m, edge_excess_m=e.edge_excess_m,
                    slope_err_deg=math.degrees(e.slope_err_rad), width_err_m=e.width_err_m,
                    heading_err_deg=math.degrees(e.heading_err_rad), start_lateral_m=e.start_lateral_m,
                    start_along_m=e.start_along_m, det_traversable=float(e.det_traversable),
                    truth_traversable=float(e.truth_traversable),
                    verdict_ok=float(e.det_traversable == e.truth_traversable), verdict_profile=e.profile,
                    det_ascending=float(bool(dets[di0].ascending)))
    else:
        prof = rules.profile or "ada2010"
        vals = dict(corners_judged=int(np.sum(obs[0].corner_visible)) if obs else 0,
                    edges_judged=int(np.sum(obs[0].edge_visible(rules))) if obs else 0,
                    coverage=nan, precision=nan, iou_obs=nan, corner_err_max_m=nan, corner_excess_m=nan,
                    edge_err_max_m=nan, edge_excess_m=nan, slope_err_deg=nan, width_err_m=nan, heading_err_deg=nan,
                    start_lateral_m=nan, start_along_m=nan, det_traversable=nan,
                    truth_traversable=float(bool(truths[0].traversable.get(prof))) if truths else nan,
                    verdict_ok=nan, verdict_profile=prof, det_ascending=nan)
    return FrameScore(
        outcome=outcome, success=outcome in ("tp", "tp+fp"), fail_reason=reason, failed_checks=checks,
        row_key=str(row_key), tp=tp, fp=fp, miss=miss, n_detections=len(dets), n_truth=len(truths),
        observable=bool(judgeable and judgeable[0]), visible_fraction=float(obs[0].fraction) if obs else 0.0, **vals,
    )
