"""Scoring rules with hand-built detections for each outcome (targets computed by hand)."""

from dataclasses import dataclass
import math

import numpy as np
import pytest

from benchmarks.scoring import ScoringRules, score_frame
from sim.props import RampTruth
from sim.truth import VisibleRamp

UP = np.array([0.0, -1.0, 0.0])  # level camera: world up is optical -y


def _truth(width=1.2, slope_deg=4.76, traversable=True):
    # A ramp 2 m ahead, run along +z, 2.5 m long, flat in the camera frame's x (level camera at 1 m).
    th = math.radians(slope_deg)
    L = 2.5
    near_l, near_r = np.array([-width / 2, 1.0, 2.0]), np.array([width / 2, 1.0, 2.0])
    rise = np.array([0.0, -L * math.sin(th), L * math.cos(th)])
    corners = np.stack([near_l + rise, near_r + rise, near_r, near_l])
    return RampTruth(corners=corners, normal=np.array([0, -math.cos(th), -math.sin(th)]),
                     near_centre=(near_l + near_r) / 2, far_centre=(near_l + near_r) / 2 + rise,
                     run_dir=np.array([0.0, 0.0, 1.0]), slope=th, cross_slope=0.0, width=width, length=L,
                     ascending=True, kind="ramp", frame="cam",
                     traversable={"paper": traversable, "ada2010": traversable})


@dataclass(frozen=True)
class Det:  # the attributes of perception.ramp.RampDetection that scoring reads
    corners_cam: np.ndarray
    slope_rad: float
    width_m: float
    travel_dir_cam: np.ndarray
    traversable: bool = True
    ascending: bool = True


def _det(t, shift=(0, 0, 0), slope=None, width=None, heading_deg=0.0, traversable=True):
    h = math.radians(heading_deg)
    return Det(corners_cam=t.corners + np.asarray(shift, float), slope_rad=t.slope if slope is None else slope,
               width_m=t.width if width is None else width,
               travel_dir_cam=np.array([math.sin(h), 0.0, math.cos(h)]), traversable=traversable)


ALL_VISIBLE = VisibleRamp(fraction=1.0, corner_visible=np.ones(4, bool))
R = ScoringRules()


def test_true_positive():
    t = _truth()
    s = score_frame([_det(t, shift=(0.05, 0, 0.05))], [t], [ALL_VISIBLE], UP, True, R)
    assert (s.outcome, s.tp, s.fp, s.miss) == ("tp", 1, 0, 0)
    assert s.corner_err_max_m == pytest.approx(math.hypot(0.05, 0.05))
    assert s.verdict_ok == 1.0


@pytest.mark.parametrize("kw", [{"shift": (0.3, 0, 0)}, {"slope": math.radians(8.0)}, {"width": 0.9},
                                {"heading_deg": 15.0}])
def test_detection_off_in_one_criterion_is_fp_and_miss(kw):
    t = _truth()
    s = score_frame([_det(t, **kw)], [t], [ALL_VISIBLE], UP, True, R)
    assert (s.outcome, s.tp, s.fp, s.miss) == ("fp", 0, 1, 1)


def test_miss_and_unobservable():
    t = _truth()
    assert score_frame([], [t], [ALL_VISIBLE], UP, True, R).outcome == "miss"
    hidden = VisibleRamp(fraction=0.1, corner_visible=np.zeros(4, bool))
    s = score_frame([], [t], [hidden], UP, True, R)
    assert (s.outcome, s.miss) == ("unobservable", 0)


def test_corners_out_of_view_are_not_judged():
    t = _truth()
    near_hidden = VisibleRamp(fraction=0.6, corner_visible=np.array([True, True, False, False]))
    det = _det(t)
    bad_near = Det(corners_cam=np.vstack([t.corners[:2], t.corners[2:] + [0, 0, 0.6]]), slope_rad=t.slope,
                   width_m=t.width, travel_dir_cam=det.travel_dir_cam)
    assert score_frame([bad_near], [t], [near_hidden], UP, True, R).outcome == "tp"
    assert score_frame([bad_near], [t], [ALL_VISIBLE], UP, True, R).outcome == "fp"


def test_detection_off_the_ramp_is_fp_even_without_visible_corners():
    t = _truth()
    none_visible = VisibleRamp(fraction=0.5, corner_visible=np.zeros(4, bool))
    s = score_frame([_det(t, shift=(2.0, 0, 0))], [t], [none_visible], UP, True, R)
    assert (s.outcome, s.fp, s.miss) == ("fp", 1, 1)


def test_negative_scene_every_detection_is_fp():
    t = _truth()
    s = score_frame([_det(t), _det(t, shift=(3, 0, 0))], [], [], UP, False, R)
    assert (s.outcome, s.tp, s.fp) == ("fp", 0, 2)
    assert score_frame([], [], [], UP, False, R).outcome == "tn"


def test_extra_detection_gives_tp_plus_fp():
    t = _truth()
    s = score_frame([_det(t), _det(t, shift=(3, 0, 0))], [t], [ALL_VISIBLE], UP, True, R)
    assert (s.outcome, s.tp, s.fp) == ("tp+fp", 1, 1)


def test_non_traversable_flag_is_checked():
    steep = _truth(slope_deg=10.0, traversable=False)
    ok = score_frame([_det(steep, traversable=False)], [steep], [ALL_VISIBLE], UP, True, R)
    wrong = score_frame([_det(steep, traversable=True)], [steep], [ALL_VISIBLE], UP, True, R)
    assert ok.outcome == wrong.outcome == "tp"
    assert (ok.verdict_ok, wrong.verdict_ok, ok.truth_traversable) == (1.0, 0.0, 0.0)


def test_corner_tolerance_grows_with_range():
    t = _truth()  # near corners ~2.2 m away (tolerance 0.216 m), far corners ~4.6 m (0.288 m)
    det = _det(t)
    far_off = Det(corners_cam=t.corners + np.array([[0.25, 0, 0], [0.25, 0, 0], [0, 0, 0], [0, 0, 0]]),
                  slope_rad=t.slope, width_m=t.width, travel_dir_cam=det.travel_dir_cam)
    near_off = Det(corners_cam=t.corners + np.array([[0, 0, 0], [0, 0, 0], [0.25, 0, 0], [0.25, 0, 0]]),
                   slope_rad=t.slope, width_m=t.width, travel_dir_cam=det.travel_dir_cam)
    assert score_frame([far_off], [t], [ALL_VISIBLE], UP, True, R).outcome == "tp"
    assert score_frame([near_off], [t], [ALL_VISIBLE], UP, True, R).outcome == "fp"
