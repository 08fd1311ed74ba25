"""Table I scoring with hand-built detections and hand-computed targets (docs/scoring.md).

Geometry: a level camera 1 m above the floor (optical y down, so world up is -y); the true ramp
starts 2 m ahead, runs along +z, spans x in [-W/2, W/2]. What the sensor "returned" is given by a
geometric rule (``observe_with``) instead of a depth image, so the targets can be worked by hand.
"""

from dataclasses import dataclass, replace
import math

import numpy as np
import pytest

from benchmarks.scoring import ScoringRules, evaluate_frame, observe_with, score_frame
from sim.props import RampTruth

UP = np.array([0.0, -1.0, 0.0])
R = ScoringRules(profile="ada2010")
ALL = lambda P: np.ones(len(P), bool)  # noqa: E731: the whole ramp returned


def _truth(width=1.2, length=2.5, slope_deg=4.76, traversable=True):
    th = math.radians(slope_deg)
    near_l, near_r = np.array([-width / 2, 1.0, 2.0]), np.array([width / 2, 1.0, 2.0])
    rise = np.array([0.0, -length * math.sin(th), length * math.cos(th)])
    corners = np.stack([near_l + rise, near_r + rise, near_r, near_l])
    return RampTruth(corners=corners, normal=np.array([0, -math.cos(th), -math.sin(th)]),
                     near_centre=(near_l + near_r) / 2, far_centre=(near_l + near_r) / 2 + rise,
                     run_dir=np.array([0.0, 0.0, 1.0]), slope=th, cross_slope=0.0, width=width, length=length,
                     ascending=True, kind="ramp", frame="cam",
                     traversable={"paper": traversable, "ada2010": traversable})


@dataclass(frozen=True)
class Det:  # the attributes of perception.ramp.RampDetection that scoring reads
    corners_cam: np.ndarray
    slope_rad: float
    width_m: float
    travel_dir_cam: np.ndarray
    start_pose_cam: np.ndarray
    traversable: bool = True
    ascending: bool = True
    profile: str = "ada2010"


def _det(t, shift=(0, 0, 0), corners=None, slope=None, width=None, heading_deg=0.0, traversable=True, start=None):
    h = math.radians(heading_deg)
    c = t.corners if corners is None else np.asarray(corners, float)
    return Det(corners_cam=c + np.asarray(shift, float), slope_rad=t.slope if slope is None else slope,
               width_m=t.width if width is None else width, travel_dir_cam=np.array([math.sin(h), 0.0, math.cos(h)]),
               start_pose_cam=(t.near_centre - 0.75 * t.run_dir + np.asarray(shift, float)) if start is None
               else np.asarray(start, float), traversable=traversable)


def _score(dets, t, returned=ALL, expect=True, rules=R):
    obs = observe_with(t, UP, rules, returned)
    return score_frame(dets, [t], [obs], UP, expect, rules, row_key="row")


def _sub(t, x0, x1, z0, z1):
    """Corners of the part of ramp ``t`` with x in [x0, x1] and near-edge-relative run in [z0, z1] (fractions)."""
    far_l, far_r, near_r, near_l = t.corners
    def p(s, u):
        near = near_l + (near_r - near_l) * u
        return near + (far_l - near_l) * s
    return np.stack([p(z1, x0), p(z1, x1), p(z0, x1), p(z0, x0)])


def test_exact_detection_is_tp_with_full_coverage():
    t = _truth()
    s = _score([_det(t)], t)
    assert (s.outcome, s.success, s.fail_reason, s.tp, s.fp, s.miss) == ("tp", True, "", 1, 0, 0)
    assert s.coverage == pytest.approx(1.0) and s.precision == pytest.approx(1.0, abs=1e-6)
    assert (s.corners_judged, s.edges_judged) == (4, 4)
    assert s.start_lateral_m == pytest.approx(0.0, abs=1e-9) and s.start_along_m == pytest.approx(-0.75)
    assert s.row_key == "row" and s.to_dict()["success"] is True


def test_issue_repro_small_patch_in_the_middle_is_not_tp():
    # 4.8 x 1.8 m ramp, no corner in view (0.3 m around each corner not returned); a 0.5 x 0.5 m patch in the middle.
    t = _truth(width=1.8, length=4.8)
    no_corners = lambda P: np.min(np.linalg.norm(P[:, None] - t.corners[None], axis=2), axis=1) > 0.3  # noqa: E731
    patch = _sub(t, (0.9 - 0.25) / 1.8, (0.9 + 0.25) / 1.8, (2.4 - 0.25) / 4.8, (2.4 + 0.25) / 4.8)
    s = _score([_det(t, corners=patch)], t, no_corners)
    assert s.corners_judged == 0
    assert not s.success and s.outcome == "fp" and s.fail_reason == "too_small"
    # 0.25 m^2 of ~8.36 m^2 observed (ground plane): about 3%.
    assert s.coverage == pytest.approx(0.25 / (1.8 * 4.8 * math.cos(t.slope) - math.pi * 0.09), abs=0.01)
    assert s.precision == pytest.approx(1.0, abs=1e-3)


def test_issue_repro_left_half_with_its_left_corners_visible_is_not_tp():
    # Returned: x < 0.5 (the right corners, at x = 0.9, out of view); detection: the left half x in [-0.9, 0].
    t = _truth(width=1.8, length=4.8)
    s = _score([_det(t, corners=_sub(t, 0.0, 0.5, 0.0, 1.0))], t, lambda P: P[:, 0] < 0.5)
    assert s.corners_judged == 2 and not s.success
    # 5 cm cells: 18 of the 28 returned cell columns (t = x + 0.9 < 1.4) lie in the left half.
    assert s.coverage == pytest.approx(18 / 28)
    assert s.fail_reason == "too_small" and "edge_off" in s.failed_checks.split("+")


def test_wrong_verdict_is_not_tp():
    steep = _truth(slope_deg=10.0, traversable=False)
    ok = _score([_det(steep, traversable=False)], steep)
    wrong = _score([_det(steep, traversable=True)], steep)
    assert ok.success and ok.verdict_ok == 1.0 and ok.truth_traversable == 0.0
    assert (wrong.success, wrong.outcome, wrong.fail_reason, wrong.verdict_ok) == (False, "fp", "wrong_verdict", 0.0)
    # ... and the other way round: a navigable ramp called not navigable.
    flat = _truth()
    assert _score([_det(flat, traversable=False)], flat).fail_reason == "wrong_verdict"


def test_verdict_read_under_the_detections_profile_when_rules_leave_it_open():
    t = replace(_truth(), traversable={"paper": False, "ada2010": True})
    rules = ScoringRules(profile=None)
    assert _score([_det(t)], t, rules=rules).success  # detection profile ada2010: traversable
    paper_det = replace(_det(t), profile="paper")
    s = _score([paper_det], t, rules=rules)
    assert (s.fail_reason, s.verdict_profile) == ("wrong_verdict", "paper")


@pytest.mark.parametrize("kw, reason", [
    ({"shift": (2.0, 0, 0)}, "misplaced"),
    ({"slope": math.radians(8.0)}, "wrong_slope"),
    ({"width": 0.9}, "wrong_width"),
    ({"heading_deg": 15.0}, "wrong_heading"),
    ({"shift": (0.3, 0, 0)}, "corner_off"),
])
def test_each_check_fails_alone(kw, reason):
    t = _truth()
    s = _score([_det(t, **kw)], t)
    assert (s.outcome, s.tp, s.fp, s.miss, s.fail_reason) == ("fp", 0, 1, 1, reason)


def test_start_pose_and_arrow_of_a_navigable_ramp():
    t = _truth()
    side = _score([_det(t, start=t.near_centre - 0.75 * t.run_dir + [0.5, 0, 0])], t)
    on_ramp = _score([_det(t, start=t.near_centre + 1.0 * t.run_dir)], t)
    too_far = _score([_det(t, start=t.near_centre - 2.0 * t.run_dir)], t)
    assert side.fail_reason == on_ramp.fail_reason == too_far.fail_reason == "bad_start"
    assert side.start_lateral_m == pytest.approx(0.5) and on_ramp.start_along_m == pytest.approx(1.0)
    # near edge out of view: the along-run position is not judged, the lateral one still is
    hidden = lambda P: P[:, 2] > 2.6  # noqa: E731
    assert _score([_det(t, start=t.near_centre + 1.0 * t.run_dir)], t, hidden).success
    assert _score([_det(t, start=t.near_centre + [0.5, 0, 0])], t, hidden).fail_reason == "bad_start"
    # a non-navigable ramp needs no start pose
    steep = _truth(slope_deg=10.0, traversable=False)
    assert _score([_det(steep, traversable=False, start=[9.0, 9.0, 9.0])], steep).success


def test_corners_out_of_view_are_not_judged_but_coverage_is():
    t = _truth()
    hidden = lambda P: P[:, 2] > 2.6  # noqa: E731: the first 0.6 m of the run not returned
    far_part = np.vstack([t.corners[:2], t.corners[2:] + [0, -0.6 * math.tan(t.slope), 0.6]])
    s = _score([_det(t, corners=far_part)], t, hidden)
    assert s.success and s.corners_judged == 2
    s_all = _score([_det(t, corners=far_part)], t)
    assert not s_all.success and s_all.fail_reason == "corner_off"


def test_corner_tolerance_grows_with_range():
    t = _truth()  # near corners ~2.3 m away (tolerance 0.219 m), far corners ~4.5 m (0.285 m)
    far_off = t.corners + np.array([[0, 0, 0.25], [0, 0, 0.25], [0, 0, 0], [0, 0, 0]])
    near_off = t.corners + np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0.25], [0, 0, 0.25]])
    assert _score([_det(t, corners=far_off)], t).success
    s = _score([_det(t, corners=near_off)], t)
    assert not s.success and s.fail_reason == "corner_off"


def test_miss_unjudgeable_and_spurious():
    t = _truth()
    s = _score([], t)
    assert (s.outcome, s.fail_reason, s.miss, s.success) == ("miss", "missed", 1, False)
    sliver = lambda P: P[:, 2] > 4.3  # noqa: E731: ~10% of the ramp returned
    u = _score([], t, sliver)
    assert (u.outcome, u.fail_reason, u.miss, u.success) == ("unjudgeable", "unjudgeable", 0, False)
    on_it = _score([_det(t)], t, sliver)
    assert (on_it.outcome, on_it.fp, on_it.success) == ("unjudgeable", 0, False)
    off_it = _score([_det(t, shift=(3.0, 0, 0))], t, sliver)
    assert (off_it.outcome, off_it.fp, off_it.fail_reason) == ("fp", 1, "spurious")


def test_negative_scene_and_tp_plus_fp():
    t = _truth()
    neg = score_frame([_det(t), _det(t, shift=(3, 0, 0))], [], [], UP, False, R)
    assert (neg.outcome, neg.tp, neg.fp, neg.fail_reason, neg.success) == ("fp", 0, 2, "spurious", False)
    assert score_frame([], [], [], UP, False, R).outcome == "tn"
    both = _score([_det(t), _det(t, shift=(3, 0, 0))], t)
    assert (both.outcome, both.tp, both.fp, both.success, both.fail_reason) == ("tp+fp", 1, 1, True, "spurious")


def test_rules_are_validated():
    from core.errors import WheelsimError

    with pytest.raises(WheelsimError, match="min_coverage"):
        ScoringRules(min_coverage=1.5)
    with pytest.raises(WheelsimError, match="profile"):
        ScoringRules(profile="ada2030")
    assert ScoringRules.from_dict(R.to_dict()) == R


def test_evaluate_frame_judges_the_noisy_depth():
    """A depth image of the ramp, ray-cast by hand; pixels dropped from the noisy depth are not observed."""
    from types import SimpleNamespace

    from core.frame import CameraIntrinsics

    t = _truth()
    intr = CameraIntrinsics(width=160, height=120, fx=120.0, fy=120.0, cx=79.5, cy=59.5)
    u, v = np.meshgrid(np.arange(160), np.arange(120))
    rays = np.stack([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, np.ones_like(u, float)], axis=-1)
    n, p0 = t.normal, t.corners[3]
    z = (p0 @ n) / (rays @ n)  # z-depth of the ramp plane along each ray
    depth = np.where(z > 0, z, np.nan).astype(np.float32)
    frame = SimpleNamespace(depth=depth, intrinsics=intr, up_cam=UP, source="t1_rXX")
    T = np.eye(4)
    T[:3, :3] = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])  # cam -> world for a level camera
    truth = SimpleNamespace(ramps_cam=(t,), T_world_cam=T)
    result = SimpleNamespace(detections=(_det(t),))
    s, obs = evaluate_frame(frame, result, truth, True, R)
    assert s.success and s.row_key == "t1_rXX" and obs[0].fraction > 0.9
    dropped = depth.copy()
    dropped[:, :80] = np.nan  # the sensor returned nothing left of the image centre
    s2, obs2 = evaluate_frame(frame.__class__(**{**vars(frame), "depth": dropped}), result, truth, True, R)
    assert obs2[0].fraction == pytest.approx(0.5, abs=0.05)
    assert s2.success and s2.coverage == pytest.approx(1.0)  # coverage of the observed part; precision still 1
    half = SimpleNamespace(detections=(_det(t, corners=_sub(t, 0.0, 0.5, 0.0, 1.0)),))
    assert evaluate_frame(frame, half, truth, True, R)[0].fail_reason == "too_small"
