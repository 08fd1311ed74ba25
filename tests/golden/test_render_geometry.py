"""Rendered geometry against exact ground truth (expected values from geometry, not earlier runs)."""

import math

import cv2
import numpy as np
import pytest

from scenarios.model import scenario_from_dict
from sim.render import Renderer
from sim.scene import CAMERA, build_scene, place_chair, viewpoint_pose
from sim.sensors import capture
from sim.truth import frame_truth


def _ramp_frame(slope, width, offset, distance=1.2, direction="ascending"):
    s = scenario_from_dict({
        "id": "golden", "structure": {"kind": "ramp", "ramps": [
            {"slope_deg": slope, "run_m": 2.0, "width_m": width, "top_landing_m": 0.0, "direction": direction}]},
        "viewpoint": {"offset_angle_deg": offset, "distance_m": distance, "jitter_xy_m": 0, "jitter_yaw_deg": 0},
        "sensor": {"pitch_deg": 30},
    })
    scene = build_scene(s)
    place_chair(scene, *viewpoint_pose(scene))
    with Renderer(scene.model, 640, 480) as r:
        frame = capture(scene, r, np.random.default_rng(0), None, with_segmentation=True)
    truth = frame_truth(scene, frame.T_world_cam)
    mask = frame.segmentation == scene.model.geom("ramp0_surface").id
    return scene, frame, truth.ramps_cam[0], mask


@pytest.mark.parametrize("slope,width,offset", [(2.0, 0.9, 0), (4.76, 1.2, 10), (7.13, 1.5, 20), (10.0, 1.0, 0)])
def test_plane_fit_matches_scenario(slope, width, offset):
    scene, frame, rt, mask = _ramp_frame(slope, width, offset)
    pts = frame.points[mask & np.isfinite(frame.depth)].astype(np.float64)
    assert len(pts) > 2000
    c = pts.mean(axis=0)
    n = np.linalg.svd(pts - c, full_matrices=False)[2][2]
    n = n if n @ frame.up_cam > 0 else -n
    fitted_slope = math.degrees(math.acos(np.clip(n @ frame.up_cam, -1, 1)))
    assert abs(fitted_slope - slope) < 0.2
    # width: extent across the run direction (in the ramp plane)
    lateral = np.cross(n, rt.run_dir)
    lateral /= np.linalg.norm(lateral)
    extent = np.ptp(pts @ lateral)
    assert abs(extent - width) < 0.02


@pytest.mark.parametrize("offset", [0, 15])
def test_projected_corners_land_on_rendered_corners(offset):
    scene, frame, rt, mask = _ramp_frame(4.76, 1.2, offset, distance=1.4)
    uv = frame.intrinsics.project(rt.corners)
    assert np.all((uv >= 0) & (uv < [640, 480])), "all four corners must be in view for this test"
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    contour = max(contours, key=cv2.contourArea)
    quad = cv2.approxPolyDP(contour, 3.0, True).reshape(-1, 2).astype(float)
    assert len(quad) == 4
    for corner in uv:
        # Rendered pixel centres of a filled polygon sit up to ~1 px inside its true corner.
        assert np.min(np.linalg.norm(quad - corner, axis=1)) < 2.0


def test_corner_order_and_descending_truth():
    _, _, rt, _ = _ramp_frame(4.76, 1.2, 0)
    far_l, far_r, near_r, near_l = rt.corners
    assert far_l[0] < far_r[0] and near_l[0] < near_r[0]  # left has smaller x (x right)
    assert near_l[2] < far_l[2]  # near edge closer along the optical axis
    assert rt.ascending
    assert np.isclose(np.linalg.norm(far_l - far_r), 1.2) and np.isclose(np.linalg.norm(near_l - far_l), rt.length)
    _, frame, rd, _ = _ramp_frame(4.76, 1.2, 0, direction="descending")
    assert not rd.ascending
    # descending: the far edge is lower (along world up) than the near edge, by the rise
    rise = (rd.near_centre - rd.far_centre) @ frame.up_cam
    assert rise == pytest.approx(2.0 * math.tan(math.radians(4.76)), abs=1e-6)


def test_camera_convention_and_ground_plane():
    scene, frame, rt, mask = _ramp_frame(4.76, 1.2, 0)
    floor = frame.segmentation == scene.model.geom("floor").id
    pts = frame.points[floor & np.isfinite(frame.depth)].astype(np.float64)
    # every floor point is ~camera height below the camera along the up vector
    h = -(pts @ frame.up_cam)
    assert np.allclose(h, frame.T_world_cam[2, 3], atol=2e-3)
    # MuJoCo camera -> optical frame: the image bottom is nearer (y down, z forward)
    d = frame.depth
    assert np.nanmean(d[-20:]) < np.nanmean(d[240:260])
    assert CAMERA == "chair/rgbd_cam"
