"""Records, parameters and the traversability verdict of the incline detector (hand-computed)."""

import math

import numpy as np
import pytest

from core.traversability import PROFILES as TRAV
from perception.ramp import (RampDetection,
                             RampDetectionResult, RampParams, verdict)
from core.errors import WheelsimError


def _det(**kw) -> RampDetection:
    c = np.array([[-0.5, -0.2, 3.0], [0.5, -0.2, 3.0], [0.5, 0.5, 1.5], [-0.5, 0.5, 1.5]])
    n = np.array([0.0, -0.9987, -0.0499])
    n /= np.linalg.norm(n)
    vs = (c[:2].mean(0) - c[2:].mean(0))
    vs /= np.linalg.norm(vs)
    base = dict(corners_cam=c, normal_cam=n, centroid_cam=c.mean(0), near_centre_cam=c[2:].mean(0),
                far_centre_cam=c[:2].mean(0), slope_vec_cam=vs, run_vec_cam=np.array([0.0, 0.0, 1.0]),
                slope_rad=0.05, ascending=True, cross_slope_rad=0.0, width_m=1.0, length_m=1.66,
                traversable=True, reasons=(), start_pose_cam=np.array([0.0, 0.5, 0.75]),
                travel_dir_cam=np.array([0.0, 0.0, 1.0]), left_edge_cam=c[[3, 0]], right_edge_cam=c[[2, 1]],
                n_inliers=100)
    base.update(kw)
    return RampDetection(**base)


def test_presets_carry_the_papers_values():
    p = RampParams.paper()
    assert p.profile == "paper" and p.segmentation == "smoothness"
    assert math.isclose(math.degrees(p.smoothness_rad), 5.0)
    assert math.isclose(math.degrees(p.plane_offset_rad), 5.0)
    assert p.min_inliers == 10 and p.max_range_m == 5.0
    assert math.isclose(math.degrees(p.theta_max_rad), 7.13) and p.w_min_m == 0.915
    assert p.curvature_max == 2.0 and p.planes_per_cluster == 1 and not p.require_landing
    d = RampParams.default()
    assert d.profile == "ada2010" and d.segmentation == "tilt" and d.require_landing


def test_params_reject_bad_values():
    with pytest.raises(WheelsimError, match="profile"):
        RampParams(profile="uk")
    with pytest.raises(WheelsimError, match="segmentation"):
        RampParams(segmentation="magic")
    with pytest.raises(WheelsimError, match="max_range_m"):
        RampParams(max_range_m=float("nan"))
    with pytest.raises(WheelsimError, match="normal_window"):
        RampParams(normal_window=2.5)
    with pytest.raises(WheelsimError, match="incline_min_rad"):
        RampParams(incline_min_rad=0.5, incline_max_rad=0.1)
    with pytest.raises(WheelsimError, match="unknown"):
        RampParams.from_dict({"nope": 1})


def test_params_round_trip_and_auto_block():
    p = RampParams.default()
    assert RampParams.from_dict(p.to_dict()) == p
    assert p.block_for(640) == 8 and p.block_for(512) == 6 and p.block_for(1280) == 16 and p.block_for(40) == 1
    assert p.with_(block_px=3).block_for(640) == 3


def test_ada_constants():
    assert math.isclose(math.tan(TRAV['ada2010'].max_slope_rad), 1 / 12)
    assert math.isclose(math.tan(TRAV['ada2010'].max_cross_slope_rad), 1 / 48)
    assert math.isclose(TRAV['ada2010'].min_width_m, 0.9144)


@pytest.mark.parametrize("slope_deg,width,cross_deg,paper,ada", [
    (4.0, 1.2, 0.0, (), ()),
    (5.0, 1.2, 0.0, (), ("too_steep",)),           # 1:11.4: paper ok (< 7.13), ADA not (> 1:12)
    (7.2, 1.2, 0.0, ("too_steep",), ("too_steep",)),
    (4.0, 0.90, 0.0, ("too_narrow",), ("too_narrow",)),
    (4.0, 0.9150, 0.0, ("too_narrow",), ()),       # paper: w > w_min strictly; ADA: >= 36 in
    (4.0, 1.2, 1.5, (), ("cross_slope",)),         # the paper has no cross-slope limit
    (9.0, 0.7, 2.0, ("too_steep", "too_narrow"), ("too_steep", "too_narrow", "cross_slope")),
])
def test_verdict(slope_deg, width, cross_deg, paper, ada):
    for prof, want in (("paper", paper), ("ada2010", ada)):
        ok, reasons = verdict(math.radians(slope_deg), width, math.radians(cross_deg), RampParams(profile=prof))
        assert reasons == want and ok == (not want)


def test_verdict_at_the_ada_limits_is_inclusive():
    ok, _ = verdict(math.atan(1 / 12), 0.9144, math.atan(1 / 48), RampParams(profile="ada2010"))
    assert ok
    ok, _ = verdict(math.radians(7.13), 1.0, 0.0, RampParams(profile="paper"))
    assert not ok  # theta_s < theta_max strictly (Algorithm 1, line 13)


def test_detection_round_trip_and_immutability():
    d = _det()
    back = RampDetection.from_dict(d.to_dict())
    for k, v in d.to_dict().items():
        w = back.to_dict()[k]
        assert (np.allclose(v, w) if isinstance(v, list) and v and not isinstance(v[0], str) else v == w), k
    with pytest.raises(ValueError):
        d.corners_cam[0, 0] = 1.0


def test_detection_validation():
    with pytest.raises(WheelsimError, match="shape"):
        _det(corners_cam=np.zeros((3, 3)))
    with pytest.raises(WheelsimError, match="NaN"):
        _det(centroid_cam=np.array([np.nan, 0, 0]))
    with pytest.raises(WheelsimError, match="unit"):
        _det(normal_cam=np.array([0.0, -2.0, 0.0]))
    with pytest.raises(WheelsimError, match="traversable"):
        _det(traversable=True, reasons=("too_steep",))
    with pytest.raises(WheelsimError, match="slope_rad"):
        _det(slope_rad=-0.1)


def test_result_round_trip_and_reason_rule():
    r = RampDetectionResult((_det(),), None, np.zeros((5, 3), np.float32), {"total": 0.001})
    back = RampDetectionResult.from_dict(r.to_dict(with_points=True))
    assert len(back.detections) == 1 and back.cleared_points.shape == (5, 3)
    assert back.cleared_points.dtype == np.float32
    with pytest.raises(WheelsimError, match="reason"):
        RampDetectionResult((), None)
    assert RampDetectionResult((), "empty_cloud").cleared_points.shape == (0, 3)
