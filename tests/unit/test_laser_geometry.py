"""Exact triangulation, plane fitting and laser-plane calibration on synthetic geometry."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from perception.laser.calibration import TargetView, calibrate_laser_plane, target_from_chessboard
from perception.laser.geometry import LaserPoints, Plane, fit_plane, pixel_rays, triangulate
from perception.laser.stripe import StripeProfile
from core.errors import WheelsimError
from core.frame import CameraIntrinsics

INTR = CameraIntrinsics(640, 480, 579.4, 579.4, 319.5, 239.5)


def profile_of(uv: np.ndarray, size=(640, 480), seg=None) -> StripeProfile:
    n = uv.shape[0]
    return StripeProfile(uv[:, 0].astype(float), uv[:, 1].astype(float), np.ones(n), np.ones(n),
                         np.zeros(n, np.int32) if seg is None else seg.astype(np.int32), size)


def laser_plane() -> Plane:
    # A sheet 0.1 m below the camera, tilted 4 deg towards it (camera optical frame, y down).
    n = np.array([0.0, np.cos(np.radians(4.0)), -np.sin(np.radians(4.0))])
    return Plane.from_point_normal([0.0, 0.1, 0.0], n)


def points_on(plane: Plane, targets_z, xs) -> np.ndarray:
    """Points of the plane at depths z and lateral x (solve for y)."""
    out = []
    for z in targets_z:
        for x in xs:
            y = (plane.offset - plane.normal[0] * x - plane.normal[2] * z) / plane.normal[1]
            out.append((x, y, z))
    return np.array(out)


def test_plane_is_normalised_and_transforms():
    p = Plane(np.array([0.0, 0.0, -2.0]), -4.0)
    assert np.allclose(p.normal, [0, 0, 1]) and p.offset == pytest.approx(2.0)
    T = np.eye(4)
    T[:3, 3] = [0, 0, 1.0]
    q = p.transformed(T, "other")
    assert q.offset == pytest.approx(3.0) and q.frame == "other"
    assert p.angle_to(Plane(np.array([0, 1e-3, 1.0]), 2.0)) == pytest.approx(1e-3, rel=1e-3)
    assert Plane.from_dict(p.to_dict()).offset == p.offset
    with pytest.raises(WheelsimError):
        Plane(np.zeros(3), 1.0)
    with pytest.raises(WheelsimError):
        Plane(np.array([np.nan, 0, 1]), 1.0)


def test_triangulation_is_exact_for_ideal_pixels():
    pl = laser_plane()
    P = points_on(pl, [0.3, 0.7, 1.1, 1.5], np.linspace(-0.3, 0.3, 7))
    uv = INTR.project(P)
    lp = triangulate(profile_of(uv), INTR, pl)
    assert lp.ok and np.abs(lp.points - P).max() < 1e-9


def test_triangulation_with_distortion_round_trips():
    pl = laser_plane()
    P = points_on(pl, [0.4, 1.0], np.linspace(-0.2, 0.2, 5))
    dist = np.array([-0.30, 0.12, 0.001, -0.0005, 0.0])
    uv, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), INTR.K, dist)
    lp = triangulate(profile_of(uv.reshape(-1, 2)), INTR, pl, distortion=dist)
    assert np.abs(lp.points - P).max() < 1e-6


def test_triangulation_rejects_parallel_rays_and_wrong_sizes():
    # The plane z = 0 contains the camera centre's ... use a plane parallel to every ray: x = 0
    # through the centre is degenerate; a plane behind the camera gives no valid points.
    behind = Plane.from_point_normal([0, 0, -1.0], [0, 0, 1])
    lp = triangulate(profile_of(np.array([[320.0, 240.0], [100.0, 50.0]])), INTR, behind)
    assert not lp.ok and lp.reason == "rays_parallel_to_plane"
    with pytest.raises(WheelsimError, match="intrinsics"):
        triangulate(profile_of(np.array([[1.0, 1.0]]), size=(320, 240)), INTR, laser_plane())
    empty = profile_of(np.zeros((0, 2)))
    assert triangulate(empty, INTR, laser_plane()).reason == "no_stripe"


def test_fit_plane_and_collinearity():
    rng = np.random.default_rng(0)
    pl = laser_plane()
    P = points_on(pl, np.linspace(0.3, 1.5, 9), np.linspace(-0.3, 0.3, 9))
    P = P + rng.normal(0, 1e-4, P.shape)
    f, rms, ratio = fit_plane(P)
    assert f.angle_to(pl) < 2e-4 and abs(f.offset - pl.offset) < 1e-4 and rms < 2e-4 and ratio > 0.1
    line = np.outer(np.linspace(0, 1, 10), [1.0, 2.0, 3.0])
    assert fit_plane(line)[2] < 1e-9
    with pytest.raises(WheelsimError):
        fit_plane(np.zeros((2, 3)))


def _view(pl: Plane, target: Plane, n=60, noise_px=0.0, rng=None):
    """Stripe pixels of the laser plane ``pl`` on the target plane ``target``."""
    d = np.cross(pl.normal, target.normal)
    d /= np.linalg.norm(d)
    # A point on both planes: least-norm solution of the 2x3 system.
    A = np.stack([pl.normal, target.normal])
    p0 = np.linalg.lstsq(A, np.array([pl.offset, target.offset]), rcond=None)[0]
    P = p0 + np.outer(np.linspace(-0.25, 0.25, n), d)
    uv = INTR.project(P)
    if noise_px:
        uv = uv + rng.normal(0, noise_px, uv.shape)
    return TargetView(profile_of(uv), target)


def test_calibration_recovers_the_plane_from_target_views():
    rng = np.random.default_rng(1)
    pl = laser_plane()
    targets = [Plane.from_point_normal([0, 0, z], [np.sin(a), 0.1, -np.cos(a)])
               for z, a in ((0.5, 0.3), (0.8, -0.2), (1.1, 0.0), (1.4, 0.25))]
    views = [_view(pl, t, noise_px=0.05, rng=rng) for t in targets]
    cal = calibrate_laser_plane(views, INTR, inlier_threshold=0.003, rng=rng)
    assert cal.ok and cal.n_views == 4
    assert np.degrees(cal.plane.angle_to(pl)) < 0.05
    assert abs(cal.plane.offset - pl.offset) < 5e-4
    # Without noise: exact.
    exact = calibrate_laser_plane([_view(pl, t) for t in targets], INTR)
    assert exact.plane.angle_to(pl) < 1e-9 and abs(exact.plane.offset - pl.offset) < 1e-9


def test_calibration_degenerate_cases():
    pl = laser_plane()
    one = [_view(pl, Plane.from_point_normal([0, 0, 1.0], [0, 0, -1]))]
    assert calibrate_laser_plane(one, INTR).reason == "collinear_points"
    assert calibrate_laser_plane([], INTR).reason == "no_views"
    empty = TargetView(profile_of(np.zeros((0, 2))), Plane.from_point_normal([0, 0, 1.0], [0, 0, 1]))
    assert calibrate_laser_plane([empty], INTR).reason == "too_few_points"
    with pytest.raises(WheelsimError):
        calibrate_laser_plane(one, INTR, inlier_threshold=0.001)  # RANSAC without an rng


def test_chessboard_target_pose():
    # Draw a 7 x 6 checkerboard of 25 x 40 mm rectangles, image it with a known pose.
    sq = (25.0, 40.0)
    cols, rows = 7, 6
    ppm = 8  # texture pixels per mm
    tex = np.full((int(rows * sq[1] * ppm) + 200, int(cols * sq[0] * ppm) + 200), 255, np.uint8)
    for r in range(rows):
        for c in range(cols):
            if (r + c) % 2 == 0:
                x0, y0 = 100 + int(c * sq[0] * ppm), 100 + int(r * sq[1] * ppm)
                tex[y0:y0 + int(sq[1] * ppm), x0:x0 + int(sq[0] * ppm)] = 0
    intr = CameraIntrinsics(1280, 720, 1300.0, 1300.0, 640.0, 360.0)
    rvec = np.array([0.25, -0.15, 0.05])
    tvec = np.array([-90.0, -110.0, 600.0])
    # texture pixel (x, y) -> board mm (x/ppm - 100/ppm - sq0, ...): inner corner (0,0) at the
    # first inner crossing.
    R, _ = cv2.Rodrigues(rvec)
    origin = np.array([100 / ppm + sq[0], 100 / ppm + sq[1]])
    M = np.array([[1 / ppm, 0, -origin[0]], [0, 1 / ppm, -origin[1]], [0, 0, 1]])  # tex px -> board mm (z=0)
    Hb = intr.K @ np.c_[R[:, :2], tvec]
    img = cv2.warpPerspective(tex, Hb @ M, (intr.width, intr.height), flags=cv2.INTER_AREA, borderValue=200)
    plane, region, rms, why = target_from_chessboard(img, intr, None, (cols - 1, rows - 1), sq)
    assert why == "" and rms < 0.5
    true = Plane.from_point_normal(tvec, R[:, 2])
    assert np.degrees(plane.angle_to(true)) < 0.5 and abs(plane.offset - true.offset) < 2.0
    assert region.sum() > 1000
    none, _, _, why = target_from_chessboard(np.full((200, 200), 128, np.uint8), intr, None, (6, 5), sq)
    assert none is None and why == "board_not_found"


def test_pixel_rays_and_laser_points_validation():
    r = pixel_rays(np.array([319.5]), np.array([239.5]), INTR)
    assert np.allclose(r, [[0, 0, 1]])
    with pytest.raises(WheelsimError):
        LaserPoints(np.zeros((2, 2)), np.zeros(2), np.zeros(2), np.zeros(2, np.int32))
    with pytest.raises(WheelsimError):
        LaserPoints(np.full((1, 3), np.nan), np.zeros(1), np.zeros(1), np.zeros(1, np.int32))
