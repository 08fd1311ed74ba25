"""The analytic test-frame generator: its depth and ground truth agree with geometry."""

import math

import numpy as np

from perception import ramp_synth as rs


def test_floor_depth_matches_the_plane():
    sf = rs.flat_scene()
    fr = sf.frame
    pts = fr.points.reshape(-1, 3)
    ok = np.isfinite(pts).all(axis=1)
    world = pts[ok] @ fr.T_world_cam[:3, :3].T + fr.T_world_cam[:3, 3]
    assert np.abs(world[:, 2]).max() < 1e-4  # every pixel lands on z = 0
    assert (sf.labels[ok.reshape(sf.labels.shape)] == rs.LABEL_FLOOR).all()


def test_ramp_pixels_lie_on_the_ramp_plane_and_corners_match():
    sf = rs.ramp_scene(slope_deg=6.0, width=1.1, run=1.5, distance=0.8)
    tr = sf.ramps[0]
    pts = sf.frame.points
    on = sf.labels == rs.LABEL_RAMP
    p = pts[on].astype(np.float64)
    assert len(p) > 1000
    n = tr.normal
    d = n @ tr.corners[0]
    assert np.abs(p @ n - d).max() < 2e-4
    assert math.isclose(math.acos(abs(n @ sf.frame.up_cam)), math.radians(6.0), abs_tol=1e-9)
    # corners: far pair higher than near pair by rise = run tan(slope); widths as built
    up = sf.frame.up_cam
    rise = (tr.corners[0] - tr.corners[3]) @ up
    assert math.isclose(rise, 1.5 * math.tan(math.radians(6.0)), rel_tol=1e-9)
    assert math.isclose(np.linalg.norm(tr.corners[0] - tr.corners[1]), 1.1, rel_tol=1e-9)
    assert math.isclose(np.linalg.norm(tr.far_centre - tr.near_centre), tr.length, rel_tol=1e-9)
    # a head-on ascending ramp: corners clockwise from top-left in the image
    uv = sf.frame.intrinsics.project(tr.corners)
    assert uv[0, 0] < uv[1, 0] and uv[3, 0] < uv[2, 0]  # left of right
    assert uv[0, 1] < uv[3, 1] and uv[1, 1] < uv[2, 1]  # far above near
    assert rs.corners_visible(sf)


def test_descending_truth_swaps_near_and_far():
    sf = rs.ramp_scene(slope_deg=5.0, width=1.2, run=2.0, distance=0.5, descending=True)
    tr = sf.ramps[0]
    up = sf.frame.up_cam
    assert not tr.ascending
    assert (tr.far_centre - tr.near_centre) @ up < 0
    assert np.linalg.norm(tr.near_centre) < np.linalg.norm(tr.far_centre)


def test_noise_model_sigma():
    rng = np.random.default_rng(0)
    z = np.full((200, 200), 2.4, np.float32)
    dz = rs.gaussian_z_noise(z, rng) - z
    sigma = 0.0012 + 0.0019 * (2.4 - 0.4) ** 2
    assert abs(dz.std() - sigma) < 0.05 * sigma and abs(dz.mean()) < 0.01 * sigma * 10


def test_sample_case_keeps_away_from_thresholds_and_is_visible():
    rng = np.random.default_rng(3)
    for _ in range(5):
        sf, case = rs.sample_case(rng)
        assert abs(case["slope_deg"] - 4.7636) >= 0.35 and abs(case["slope_deg"] - 7.13) >= 0.35
        assert abs(case["width"] - 0.915) >= 0.039
        assert rs.corners_visible(sf)
