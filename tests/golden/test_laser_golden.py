"""Rendered laser scenes whose outcome is known from geometry (the issue's must-show items).

Every measurement uses the laser plane *calibrated* from rendered board images (never the plane
copied from the model). Truth: analytic geometry of the props, or the exact hit points of MuJoCo
ray casts in the sheet's centre plane (sim.laser.laser_truth), never a previous run of this code.
Numbers are printed (``pytest -s``) so that the linear model's errors can be read beside the
exact ones.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks.table3_calibration import calibrate, true_plane_cam
from perception.laser import (GREEN_532, STAIR_532, extract_stripe, measure_obstacles, measure_obstacles_linear,
                              measure_stairs, measure_stairs_linear, obstacles_from_image, stairs_from_image,
                              triangulate)
from scenarios.model import ObstacleSpec, StairsSpec
from core.frame import invert_transform, transform_points
from sim.laser import LaserCamera
from sim.laser_scene import Board, build_laser_scene, capture, load_rig, stair_laser_along_flight
from sim.render import Renderer

QUIET = LaserCamera().noiseless()


def shoot(scene, emitters=("laser",), camera=QUIET, seed=0, truth_rays=6001):
    intr = scene.rig.intrinsics
    with Renderer(scene.model, intr.width, intr.height) as r:
        return capture(scene, r, np.random.default_rng(seed), camera, emitters=emitters, truth_rays=truth_rays)


@pytest.fixture(scope="module")
def wheelchair():
    rig = load_rig("wheelchair")
    return rig, calibrate(rig, "laser", seed=0, camera=QUIET)


@pytest.fixture(scope="module")
def small_robot():
    rig = load_rig("mecanum_robot")
    return rig, calibrate(rig, "laser", seed=0, camera=QUIET)


def test_calibrated_plane_matches_the_model(wheelchair, small_robot):
    for rig, cal in (wheelchair, small_robot):
        print(f"\n{rig.robot}: calibrated laser plane {cal.angle_err_deg:.4f} deg, {cal.offset_err_mm:.3f} mm from the "
              f"model's; fit RMS {1000 * cal.fit.rms:.3f} mm over {cal.fit.n_points} points in {cal.fit.n_views} views")
        assert cal.angle_err_deg < 0.05 and cal.offset_err_mm < 0.5
        assert cal.fit.n_views == 4


@pytest.mark.parametrize("robot,light", [
    ("wheelchair", "dark_indoor"),
    pytest.param("mecanum_robot", "dark_indoor", marks=pytest.mark.slow),
    pytest.param("wheelchair", "bright_indoor", marks=pytest.mark.slow),
    pytest.param("mecanum_robot", "bright_indoor", marks=pytest.mark.slow),
])
def test_exact_triangulation_within_1mm_from_03_to_15m(robot, light, wheelchair, small_robot):
    """A board facing the rig at 0.3-1.5 m (no floor, so the sheet reaches it at every range).

    Dark preset: the stripe is bright (200-240 DN of contrast) and every point is within 1 mm.
    Bright preset: the 5 mW stripe fades to 16-25 DN at 1.2-1.5 m and 8-bit quantisation limits
    its centre to a few 1/100 px, i.e. 1-2 mm with the rigs' 0.05-0.10 m baselines: within 1 mm is
    asserted to 0.9 m, within 2.5 mm beyond (measured values are printed).
    """
    rig, cal = wheelchair if robot == "wheelchair" else small_robot
    cam_x = float(rig.T_base_cam[0, 3])
    for rng_m in (0.3, 0.6, 0.9, 1.2, 1.5):
        x = cam_x + rng_m
        board = Board(centre=(x, 0.0, 0.0), normal=(-1.0, 0.0, 0.0), size=(4.0, 2.0), name="board")
        sc = build_laser_scene(rig, floor=False, lighting=light, boards=(board,), name=f"range_{rng_m}")
        cap = shoot(sc)
        prof = extract_stripe(cap.image.rgb, GREEN_532, expected_size=(rig.intrinsics.width, rig.intrinsics.height))
        pts = triangulate(prof, rig.intrinsics, cal.plane)
        d = cap.truth["laser"].polyline_distance(transform_points(cap.T_world_cam, pts.points))
        r = np.linalg.norm(pts.points, axis=1)
        print(f"\n{robot} {light} board at {rng_m:.1f} m (camera range {r.min():.2f}-{r.max():.2f} m): {len(pts)} "
              f"points, contrast {prof.peak.min():.0f}-{prof.peak.max():.0f} DN, error median {1000 * np.median(d):.3f} mm, "
              f"max {1000 * d.max():.3f} mm")
        if light == "dark_indoor" or rng_m <= 0.9:
            assert len(pts) > 600
            assert d.max() < 1e-3
        else:
            assert len(pts) > 100
            assert d.max() < 2.5e-3


def _truth_on(cap, scene, prefix):
    tr = cap.truth["laser"]
    m = tr.visible & np.isin(tr.geom, scene.geom_ids(prefix))
    return transform_points(invert_transform(cap.T_world_base), tr.points[m])


def _measure(rig, cal, cap):
    prof = extract_stripe(cap.image.rgb, GREEN_532)
    pts = triangulate(prof, rig.intrinsics, cal.plane)
    return measure_obstacles(pts, rig.T_base_cam), measure_obstacles_linear(prof, cal.linear)


def _near(m, x):
    return min(m.obstacles, key=lambda o: abs(o.distance_m - x))


def test_obstacle_distance_height_depth_within_5mm(wheelchair):
    rig, cal = wheelchair
    H, L, x0 = rig.laser_height, rig.floor_distance(), float(rig.laser.T_base_emitter[0, 3])
    sheet_z = lambda x: H * (1.0 - (x - x0) / L)  # noqa: E731 - the sheet is pitched about base y
    rows = []
    # 1. A tall box: the sheet meets its front face; height = the sheet's height there; depth 0.
    for front in (1.05, 1.35):
        sc = build_laser_scene(rig, obstacles=(ObstacleSpec(kind="box", x_m=front + 0.15, y_m=0.0,
                                                            size_m=(0.3, 0.5, 0.4)),))
        ex, lin = _measure(rig, cal, shoot(sc))
        o, ol = _near(ex, front), _near(lin, front)
        rows.append(("box", front, o, ol, (front, sheet_z(front), 0.0)))
    # 2. A low box (5 cm): the sheet passes over its front edge and lights its top, where
    #    sheet_z(x) = 0.05: height = the box's height.
    sc = build_laser_scene(rig, obstacles=(ObstacleSpec(kind="box", x_m=1.40, y_m=0.0, size_m=(0.4, 0.5, 0.05)),))
    ex, lin = _measure(rig, cal, shoot(sc))
    x_top = x0 + L * (1 - 0.05 / H)
    rows.append(("low box", x_top, _near(ex, x_top), _near(lin, x_top), (x_top, 0.05, 0.0)))
    # 3. A box yawed 30 deg: two faces lit, from the nearest corner back (depth from ray casts).
    sc = build_laser_scene(rig, obstacles=(ObstacleSpec(kind="box", x_m=1.35, y_m=0.0, yaw_deg=30.0,
                                                        size_m=(0.3, 0.3, 0.4)),))
    cap = shoot(sc)
    ex, lin = _measure(rig, cal, cap)
    a = math.radians(30.0)
    corner = 1.35 - 0.15 * math.cos(a) - 0.15 * math.sin(a)
    tp = _truth_on(cap, sc, "obstacle0")
    rows.append(("yawed box", corner, _near(ex, corner), _near(lin, corner), (corner, tp[:, 2].max(), np.ptp(tp[:, 0]))))
    # 4. A U block open towards the robot: the arms' fronts, inner sides and inner back are lit;
    #    depth = length - wall thickness.
    l, w, h = 0.4, 0.5, 0.4
    t = min(l, w) * 0.3
    sc = build_laser_scene(rig, obstacles=(ObstacleSpec(kind="u_block", x_m=1.0 + l / 2, y_m=0.0, size_m=(l, w, h)),))
    ex, lin = _measure(rig, cal, shoot(sc))
    rows.append(("U block", 1.0, _near(ex, 1.0), _near(lin, 1.0), (1.0, sheet_z(1.0), l - t)))
    print()
    for name, x, o, ol, (td, th, tdep) in rows:
        print(f"{name:>9s} @ {x:.3f} m: exact err distance {1000 * (o.distance_m - td):+6.2f} height "
              f"{1000 * (o.height_m - th):+6.2f} depth {1000 * (o.depth_m - tdep):+6.2f} mm | linear err distance "
              f"{1000 * (ol.distance_m - td):+7.1f} height {1000 * (ol.height_m - th):+6.1f} depth "
              f"{1000 * (ol.depth_m - tdep):+6.1f} mm")
        assert abs(o.distance_m - td) < 5e-3
        assert abs(o.height_m - th) < 5e-3
        assert abs(o.depth_m - tdep) < 5e-3


@pytest.mark.parametrize("preset,light,floor", [
    ("bright", "bright_indoor", (0.45, 0.45, 0.47)),
    ("dark", "dark_indoor", (0.45, 0.45, 0.47)),
    ("green floor", "bright_indoor", (0.18, 0.50, 0.20)),
])
def test_presets_still_extract_the_stripe(preset, light, floor, wheelchair):
    rig, cal = wheelchair
    sc = build_laser_scene(rig, lighting=light, floor_rgb=floor,
                           obstacles=(ObstacleSpec(kind="box", x_m=1.35, y_m=0.0, size_m=(0.3, 0.5, 0.4)),))
    errs = []
    for seed in range(3):  # with camera noise and speckle
        cap = shoot(sc, camera=LaserCamera(), seed=seed)
        prof = extract_stripe(cap.image.rgb, GREEN_532)
        assert prof.ok and prof.n_segments <= 4
        ex, _ = _measure(rig, cal, cap)
        errs.append(_near(ex, 1.2).distance_m - 1.2)
        # The floor stripe on either side is found too (the green floor is the paper's test).
        assert ex.n_floor > 100
    errs = np.array(errs)
    print(f"\n{preset}: distance error over 3 noisy frames: max |e| {1000 * np.abs(errs).max():.2f} mm, "
          f"mean {1000 * errs.mean():+.2f} mm (exposure {cap.image.exposure:.2e})")
    assert np.abs(errs).max() < 5e-3


@pytest.fixture(scope="module")
def stair_rig():
    rig = load_rig("wheelchair")
    T = stair_laser_along_flight(rig.stair_laser.T_base_emitter[:3, 3], 0.16 / 0.29, math.radians(65.0),
                                 (1.5 + 0.58, -0.2, 0.16))
    rig = rig.with_stair_laser(T, "along_flight")
    return rig, calibrate(rig, "stair_laser", seed=0, camera=QUIET, pose="along_flight")


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_stairs_counted_with_risers_and_treads_within_5mm(n, stair_rig):
    rig, cal = stair_rig
    riser, tread = 0.16, 0.29
    sc = build_laser_scene(rig, stairs=StairsSpec(steps=n, riser_m=riser, tread_m=tread, width_m=2.5),
                           stairs_origin=(1.5, 0.0, 0.0))
    cap = shoot(sc, emitters=("stair_laser",), truth_rays=0)
    prof = extract_stripe(cap.image.rgb, STAIR_532)
    pts = triangulate(prof, rig.intrinsics, cal.plane)
    m = measure_stairs(pts, rig.T_base_cam)
    lin = measure_stairs_linear(m, cal.linear)
    re, te = m.risers - riser, m.treads - tread
    print(f"\n{n} steps: counted {m.n_steps}; exact riser errors {np.round(1000 * re, 2)} mm, tread errors "
          f"{np.round(1000 * te, 2)} mm | linear (eqs. 10-15) riser errors {np.round(1000 * (lin.risers - riser), 1)} mm, "
          f"tread errors {np.round(1000 * (lin.treads - tread), 1)} mm")
    assert m.n_steps == n
    assert np.abs(re).max() < 5e-3
    assert np.abs(te).max() < 5e-3


def test_true_plane_helper_is_the_sheet(wheelchair):
    rig, _ = wheelchair
    pl = true_plane_cam(rig, "laser")
    T_ce = invert_transform(rig.T_base_cam) @ rig.laser.T_base_emitter
    assert abs(pl.signed_distance(T_ce[:3, 3][None])[0]) < 1e-12
    assert abs(pl.normal @ T_ce[:3, 2]) < 1e-12  # the central ray lies in the plane


def test_pipelines_are_the_stages_composed(wheelchair, stair_rig):
    """``obstacles_from_image`` / ``stairs_from_image`` give what the stages give one by one, and
    measure what the scene holds (a 0.4 m box 1.05 m ahead; a 3-step flight)."""
    rig, cal = wheelchair
    cap = shoot(build_laser_scene(rig, obstacles=(ObstacleSpec(kind="box", x_m=1.20, y_m=0.0, size_m=(0.3, 0.5, 0.4)),)),
                truth_rays=0)
    res = obstacles_from_image(cap.image.rgb, rig.intrinsics, cal.plane, rig.T_base_cam, linear=cal.linear)
    ex, lin = _measure(rig, cal, cap)
    assert res.exact == ex and repr(res.linear) == repr(lin)  # (repr: the linear model's y extents are NaN)
    assert res.profile.ok and len(res.points) == len(res.profile) and res.exact.ok
    assert abs(_near(res.exact, 1.05).distance_m - 1.05) < 5e-3
    assert obstacles_from_image(cap.image.rgb, rig.intrinsics, cal.plane, rig.T_base_cam).linear is None

    rig, cal = stair_rig
    cap = shoot(build_laser_scene(rig, stairs=StairsSpec(steps=3, riser_m=0.16, tread_m=0.29, width_m=2.5),
                                  stairs_origin=(1.5, 0.0, 0.0)), emitters=("stair_laser",), truth_rays=0)
    res = stairs_from_image(cap.image.rgb, rig.intrinsics, cal.plane, rig.T_base_cam, linear=cal.linear)
    m = measure_stairs(triangulate(extract_stripe(cap.image.rgb, STAIR_532), rig.intrinsics, cal.plane), rig.T_base_cam)
    assert repr(res.exact) == repr(m) and res.exact.n_steps == 3
    assert repr(res.linear) == repr(measure_stairs_linear(m, cal.linear)) and res.linear.method == "linear"
    # a black image: no stripe, and every stage says so
    black = np.zeros_like(cap.image.rgb)
    none = stairs_from_image(black, rig.intrinsics, cal.plane, rig.T_base_cam)
    assert not none.profile.ok and none.points.reason == none.profile.reason == none.exact.reason
