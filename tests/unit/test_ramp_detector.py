"""The incline detector on analytic frames whose ground truth comes from geometry.

Must-show items of issue 3 covered here: accuracy on noiseless frames (slope 0.3 deg, width
3 cm, corners 5 cm, ADA verdict under both profiles), slope within 1 deg in >= 95 % of noisy
frames, the record contract (corner order, vectors, start pose, edges), the costmap cloud,
several ramps per frame, ascending and descending ramps, cross slope, determinism.
The large samples are ``@pytest.mark.slow``; the default suite runs smaller ones.
"""

import math

import numpy as np
import pytest

from perception import ramp_synth as rs
from perception.ramp import RampParams, detect_ramps, verdict

DEFAULT = RampParams.default()


def _check_case(sf, res, errors: dict) -> list[str]:
    tr = sf.ramps[0]
    bad = []
    if len(res.detections) != 1:
        return [f"{len(res.detections)} detections ({res.reason})"]
    d = res.detections[0]
    se = abs(math.degrees(d.slope_rad - tr.slope))
    we = abs(d.width_m - tr.width)
    ce = float(np.linalg.norm(d.corners_cam - tr.corners, axis=1).max())
    errors.setdefault("slope_deg", []).append(se)
    errors.setdefault("width_m", []).append(we)
    errors.setdefault("corner_m", []).append(ce)
    if se > 0.3:
        bad.append(f"slope error {se:.3f} deg")
    if we > 0.03:
        bad.append(f"width error {we:.3f} m")
    if ce > 0.05:
        bad.append(f"corner error {ce:.3f} m")
    if d.ascending != tr.ascending:
        bad.append("ascending flag")
    for prof in ("paper", "ada2010"):
        want = verdict(tr.slope, tr.width, tr.cross_slope, RampParams(profile=prof))
        got = verdict(d.slope_rad, d.width_m, d.cross_slope_rad, RampParams(profile=prof))
        if want != got:
            bad.append(f"{prof} verdict {got} != {want}")
    return bad


def _accuracy(n: int, seed: int):
    rng = np.random.default_rng(seed)
    errors, failures = {}, []
    for _ in range(n):
        sf, case = rs.sample_case(rng)
        bad = _check_case(sf, detect_ramps(sf.frame, DEFAULT), errors)
        if bad:
            failures.append((case, bad))
    return errors, failures


def _report(name, errors, failures, n):
    print(f"\n{name}: {n} frames, {len(failures)} outside tolerance; max slope error "
          f"{max(errors['slope_deg']):.3f} deg, max width error {max(errors['width_m']):.4f} m, "
          f"max corner error {max(errors['corner_m']):.4f} m, p95 corner {np.quantile(errors['corner_m'], 0.95):.4f} m")


def test_noiseless_accuracy_sample():
    errors, failures = _accuracy(16, seed=11)
    _report("noiseless", errors, failures, 16)
    assert not failures, failures


@pytest.mark.slow
def test_noiseless_accuracy_large():
    n = 200
    errors, failures = _accuracy(n, seed=2024)
    _report("noiseless (slow)", errors, failures, n)
    # every frame within tolerance but for at most 2 % (reported above, listed on failure)
    assert len(failures) <= 0.02 * n, failures


def _noisy_slopes(n: int, seed: int):
    rng = np.random.default_rng(seed)
    errs, missed = [], 0
    for _ in range(n):
        sf, _ = rs.sample_case(rng, noise=True)
        res = detect_ramps(sf.frame, DEFAULT)
        if not res.detections:
            missed += 1
            errs.append(math.inf)
            continue
        errs.append(abs(math.degrees(res.detections[0].slope_rad - sf.ramps[0].slope)))
    return np.array(errs), missed


def test_noisy_slope_within_1_deg_sample():
    errs, missed = _noisy_slopes(12, seed=5)
    assert (errs < 1.0).mean() >= 0.9, errs


@pytest.mark.slow
def test_noisy_slope_within_1_deg_in_95_percent():
    errs, missed = _noisy_slopes(200, seed=77)
    frac = float((errs < 1.0).mean())
    fin = errs[np.isfinite(errs)]
    print(f"\nnoisy (sigma = 1.2 mm + 1.9 mm (z-0.4)^2): {len(errs)} frames, missed {missed}, "
          f"slope within 1 deg in {100 * frac:.1f}%, median error {np.median(fin):.3f} deg, p95 {np.quantile(fin, 0.95):.3f} deg")
    assert frac >= 0.95


@pytest.fixture(scope="module")
def head_on():
    sf = rs.ramp_scene(slope_deg=4.0, width=1.2, run=2.0, distance=1.0)
    return sf, detect_ramps(sf.frame, DEFAULT)


def test_record_contract(head_on):
    sf, res = head_on
    d, tr = res.detections[0], sf.ramps[0]
    up = sf.frame.up_cam
    assert res.reason is None and d.traversable and d.reasons == ()
    # corners [far_left, far_right, near_right, near_left] as in the truth
    assert np.linalg.norm(d.corners_cam - tr.corners, axis=1).max() < 0.02
    assert d.normal_cam @ up > 0.99
    assert np.allclose(d.near_centre_cam, d.corners_cam[2:].mean(0), atol=1e-9)
    assert np.allclose(d.far_centre_cam, d.corners_cam[:2].mean(0), atol=1e-9)
    vs = d.far_centre_cam - d.near_centre_cam
    assert np.allclose(d.slope_vec_cam, vs / np.linalg.norm(vs))
    assert abs(d.run_vec_cam @ up) < 1e-9  # horizontal
    assert math.isclose(d.slope_rad, math.acos(d.slope_vec_cam @ d.run_vec_cam), abs_tol=1e-6)
    assert math.isclose(d.length_m, np.linalg.norm(vs))
    assert np.allclose(d.travel_dir_cam, d.run_vec_cam)
    # start pose: standoff metres before the near edge centre, on its level
    back = d.near_centre_cam - d.start_pose_cam
    assert math.isclose(back @ d.run_vec_cam, DEFAULT.start_standoff_m, rel_tol=1e-9)
    assert abs(back @ up) < 1e-9
    # edges: [near, far] ends; left is to the left of the direction of travel
    assert np.allclose(d.left_edge_cam, d.corners_cam[[3, 0]]) and np.allclose(d.right_edge_cam, d.corners_cam[[2, 1]])
    left = np.cross(up, d.run_vec_cam)
    assert (d.left_edge_cam.mean(0) - d.right_edge_cam.mean(0)) @ left > 1.0
    assert d.ascending and d.near_flush and d.far_flush
    assert set(res.timings_s) >= {"prep", "normals", "cluster", "incline", "geometry", "costmap", "total"}


def test_costmap_cloud_keeps_side_stripes(head_on):
    sf, res = head_on
    d = res.detections[0]
    cl = res.cleared_points.astype(np.float64)
    assert cl.dtype == np.float64 and res.cleared_points.dtype == np.float32 and cl.shape[1] == 3
    # points of the cloud in the ramp's plan: interior removed, side stripes kept
    up = sf.frame.up_cam
    t = d.run_vec_cam
    b = np.cross(up, t)
    q = (cl - d.near_centre_cam) @ b
    s = (cl - d.near_centre_cam) @ t
    dist = np.abs((cl - d.centroid_cam) @ d.normal_cam)
    on_ramp = (dist < 0.02) & (s > 0.2) & (s < (d.far_centre_cam - d.near_centre_cam) @ t - 0.2)
    half = d.width_m / 2
    interior = on_ramp & (np.abs(q) < half - DEFAULT.stripe_width_m - 0.05)
    stripes = on_ramp & (np.abs(q) > half - DEFAULT.stripe_width_m + 0.03) & (np.abs(q) < half - 0.02)
    assert interior.sum() == 0
    assert (stripes & (q > 0)).sum() > 10 and (stripes & (q < 0)).sum() > 10
    # the floor around is kept
    assert (np.abs((cl @ up) - (d.near_centre_cam @ up)) < 0.01).sum() > 500


def test_non_traversable_ramp_is_reported_and_not_cleared():
    sf = rs.ramp_scene(slope_deg=9.0, width=0.8, run=1.5, distance=1.0)
    res = detect_ramps(sf.frame, DEFAULT)
    d = res.detections[0]
    assert not d.traversable and set(d.reasons) == {"too_steep", "too_narrow"}
    paper = detect_ramps(sf.frame, DEFAULT.with_(profile="paper")).detections[0]
    assert set(paper.reasons) == {"too_steep", "too_narrow"}
    # nothing removed from the costmap cloud (the whole pre-processed cloud): it is an obstacle
    from perception.ramp.preprocess import prepare

    assert len(res.cleared_points) == int(prepare(sf.frame, DEFAULT, None).valid.sum())
    traversable = detect_ramps(rs.ramp_scene(slope_deg=4.0, width=1.2, run=1.5, distance=1.0).frame, DEFAULT)
    assert traversable.detections[0].traversable
    n_all = int(prepare(rs.ramp_scene(slope_deg=4.0, width=1.2, run=1.5, distance=1.0).frame, DEFAULT, None).valid.sum())
    assert len(traversable.cleared_points) < n_all - 0.5 * traversable.detections[0].n_inliers


def test_descending_ramp():
    sf = rs.ramp_scene(slope_deg=5.5, width=1.3, run=2.0, distance=0.5, descending=True)
    res = detect_ramps(sf.frame, DEFAULT)
    d, tr = res.detections[0], sf.ramps[0]
    assert not d.ascending
    assert (d.far_centre_cam - d.near_centre_cam) @ sf.frame.up_cam < -0.1
    assert np.linalg.norm(d.corners_cam - tr.corners, axis=1).max() < 0.05
    assert abs(math.degrees(d.slope_rad) - 5.5) < 0.3 and d.reasons == ("too_steep",)


def test_two_ramps_in_one_frame():
    a = rs.RampGeom(slope=math.radians(4.0), width=1.0, run=2.0, origin=(0.0, 0.9, 0.0))
    b = rs.RampGeom(slope=math.radians(8.0), width=1.0, run=1.2, origin=(0.0, -0.9, 0.0))
    T = rs.camera_pose(-1.6, 0.0, 0.0)
    sf = rs.make_frame([rs.floor()] + a.polys() + b.polys(), T, [rs.ramp_truth_world(a, False), rs.ramp_truth_world(b, False)])
    res = detect_ramps(sf.frame, DEFAULT)
    assert len(res.detections) == 2
    got = sorted(round(math.degrees(d.slope_rad), 1) for d in res.detections)
    assert got == [4.0, 8.0]
    for d in res.detections:
        tr = min(sf.ramps, key=lambda t: np.linalg.norm(t.near_centre - d.near_centre_cam))
        assert np.linalg.norm(d.corners_cam - tr.corners, axis=1).max() < 0.05


@pytest.mark.parametrize("cross_deg,slope_deg", [(2.0, 8.0), (0.5, 5.0)])
def test_cross_slope_is_measured(cross_deg, slope_deg):
    sf = rs.ramp_scene(slope_deg=slope_deg, width=1.2, run=2.0, distance=1.0, cross_slope_deg=cross_deg)
    d = detect_ramps(sf.frame, DEFAULT).detections[0]
    assert abs(math.degrees(d.cross_slope_rad) - cross_deg) < 0.15
    assert abs(math.degrees(d.slope_rad) - slope_deg) < 0.15
    assert ("cross_slope" in d.reasons) == (cross_deg > math.degrees(math.atan(1 / 48)))


def test_offset_90_degrees():
    sf = rs.ramp_scene(slope_deg=6.0, width=1.2, run=1.5, distance=1.0, offset_deg=90.0)
    res = detect_ramps(sf.frame, DEFAULT)
    assert len(res.detections) == 1
    d = res.detections[0]
    assert abs(math.degrees(d.slope_rad) - 6.0) < 0.3 and abs(d.width_m - 1.2) < 0.05


def test_deterministic(head_on):
    sf, res = head_on
    again = detect_ramps(sf.frame, DEFAULT)
    a, b = res.to_dict(), again.to_dict()
    a.pop("timings_s"), b.pop("timings_s")
    assert a == b


def test_input_forms_agree(head_on):
    sf, res = head_on
    d = res.detections[0]
    org = detect_ramps(sf.frame.points, DEFAULT, up_cam=sf.frame.up_cam).detections[0]
    assert abs(org.slope_rad - d.slope_rad) < math.radians(0.1) and abs(org.width_m - d.width_m) < 0.02
    assert np.linalg.norm(org.corners_cam - d.corners_cam, axis=1).max() < 0.03
    flat = sf.frame.points.reshape(-1, 3)
    flat = flat[np.isfinite(flat).all(axis=1)]
    un = detect_ramps(flat, DEFAULT, up_cam=sf.frame.up_cam)
    assert len(un.detections) == 1
    u = un.detections[0]
    assert abs(math.degrees(u.slope_rad - d.slope_rad)) < 0.3 and abs(u.width_m - d.width_m) < 0.06
    assert np.linalg.norm(u.corners_cam - sf.ramps[0].corners, axis=1).max() < 0.1


def test_paper_pipeline_with_curvature_on_every_input_form():
    """The smoothness region growing (with PCL's curvature test enabled) on a Frame, an organized
    array and an unorganized cloud: at 5 deg a flush 8 deg ramp merges with the floor; at 1 deg it
    separates and the paper's single-plane RANSAC measures it."""
    sf = rs.ramp_scene(slope_deg=8.0, width=1.2, run=1.5, distance=1.0)
    flat = sf.frame.points.reshape(-1, 3)
    flat = flat[np.isfinite(flat).all(axis=1)]
    forms = [(sf.frame, None), (sf.frame.points, sf.frame.up_cam), (flat, sf.frame.up_cam)]
    merged = RampParams.paper().with_(curvature_max=0.02)
    fine = merged.with_(smoothness_rad=math.radians(1.0))
    for data, up in forms:
        assert not detect_ramps(data, merged, up_cam=up).detections
        d = detect_ramps(data, fine, up_cam=up).detections
        assert len(d) >= 1 and abs(math.degrees(d[0].slope_rad) - 8.0) < 0.3 and abs(d[0].width_m - 1.2) < 0.05
