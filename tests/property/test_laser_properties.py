"""Hypothesis: degenerate and bad inputs to the laser detectors never crash and never lie.

Bad sizes and types raise WheelsimError; degenerate images (no stripe, saturated, all one colour,
noise) give "no measurement" with a reason, or a well-formed profile whose every number is finite.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from perception.laser import (GREEN_532, STAIR_532, Plane, StripeProfile, extract_stripe, measure_obstacles,
                              measure_stairs, triangulate)
from core.errors import WheelsimError
from core.frame import CameraIntrinsics

SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
INTR = CameraIntrinsics(96, 64, 80.0, 80.0, 47.5, 31.5)
PLANE = Plane.from_point_normal([0.0, 0.1, 0.0], [0.0, 0.996, -0.087])


def T_base_cam() -> np.ndarray:
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = (0, -1, 0), (0, 0, -1), (1, 0, 0)
    T[:3, 3] = (0.5, 0.0, 0.35)
    return T


def check_profile(p: StripeProfile, size) -> None:
    assert p.image_size == size
    if p.ok:
        assert p.reason == ""
        for a in (p.u, p.v, p.weight, p.peak):
            assert np.all(np.isfinite(a))
        assert np.all((p.u >= 0) & (p.u <= size[0] - 1) & (p.v >= 0) & (p.v <= size[1] - 1))
        assert p.segment.min() == 0 and np.all(np.diff(p.segment) >= 0)
    else:
        assert p.reason in ("no_stripe", "saturated_image", "uniform_image") and len(p) == 0


colours = st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))


@SETTINGS
@given(colour=colours, w=st.integers(16, 120), h=st.integers(16, 90))
def test_uniform_images_have_no_stripe(colour, w, h):
    img = np.empty((h, w, 3), np.uint8)
    img[...] = colour
    for params in (GREEN_532, STAIR_532):
        p = extract_stripe(img, params)
        assert not p.ok
        check_profile(p, (w, h))


@SETTINGS
@given(seed=st.integers(0, 2**31 - 1), mean=st.integers(0, 255), sd=st.floats(0.0, 60.0))
def test_noise_images_are_well_formed(seed, mean, sd):
    rng = np.random.default_rng(seed)
    img = np.clip(rng.normal(mean, sd, (64, 96, 3)), 0, 255).astype(np.uint8)
    p = extract_stripe(img, GREEN_532, expected_size=(96, 64))
    check_profile(p, (96, 64))
    pts = triangulate(p, INTR, PLANE)
    assert np.all(np.isfinite(pts.points))
    # Each stage passes an upstream reason on unchanged; only with points does it judge for itself.
    if not p.ok:
        assert pts.reason == p.reason and len(pts) == 0
    else:
        assert pts.reason in ("", "rays_parallel_to_plane") and pts.ok == (pts.reason == "")
    m = measure_obstacles(pts, T_base_cam())
    if not pts.ok:
        assert m.reason == pts.reason and not m.obstacles and m.n_floor == 0
    else:
        assert m.reason in ("", "no_points_ahead")
        assert m.reason == "" or (not m.obstacles and m.n_floor == 0)
    assert m.ok == (m.reason == "")
    for o in m.obstacles:
        assert np.isfinite([o.distance_m, o.height_m, o.depth_m]).all() and o.depth_m >= 0
    s = measure_stairs(pts, T_base_cam())
    if not pts.ok:
        assert s.reason == pts.reason and not s.steps
    else:
        assert s.reason in ("", "no_stairs")
        assert (s.reason == "") == (s.n_steps > 0)
    assert s.ok == (s.reason == "")


@SETTINGS
@given(frac=st.floats(0.55, 1.0), seed=st.integers(0, 1000))
def test_mostly_saturated_images_are_reported(frac, seed):
    rng = np.random.default_rng(seed)
    img = np.clip(rng.normal(80, 10, (64, 96, 3)), 0, 255).astype(np.uint8)
    mask = rng.random((64, 96)) < frac
    img[mask] = 255
    p = extract_stripe(img)
    check_profile(p, (96, 64))
    if mask[::8, ::8].mean() > GREEN_532.max_saturated_fraction:
        assert p.reason == "saturated_image"


@SETTINGS
@given(row=st.floats(10.0, 53.0), slope=st.floats(-0.1, 0.1), peak=st.floats(60, 200), g=st.integers(0, 200))
def test_a_stripe_on_any_green_level_is_found_where_it_is(row, slope, peak, g):
    v = np.arange(64)[:, None]
    u = np.arange(96)[None, :]
    c = row + slope * (u - 48)
    ok = (c > 8) & (c < 55)
    prof = peak * np.exp(-0.5 * ((v - c) / 1.2) ** 2) * ok
    img = np.zeros((64, 96, 3))
    img[..., 0] = 40
    img[..., 1] = g * 0.5
    img[..., 2] = 40
    img[..., 1] += prof
    img[..., 0] += 0.08 * prof
    img[..., 2] += 0.12 * prof
    img = np.clip(np.round(img), 0, 255).astype(np.uint8)
    p = extract_stripe(img)
    check_profile(p, (96, 64))
    if img[..., 1].max() < 250:  # unclipped: the centre is where the Gaussian is
        assert p.ok
        err = p.v - (row + slope * (p.u - 48))
        assert np.abs(err).max() < 0.1


@SETTINGS
@given(w=st.integers(16, 200), h=st.integers(16, 200))
def test_image_size_not_matching_the_intrinsics_raises(w, h):
    img = np.zeros((h, w, 3), np.uint8)
    if (w, h) == (96, 64):
        return
    with pytest.raises(WheelsimError):
        extract_stripe(img, expected_size=(96, 64))
    p = StripeProfile(np.array([1.0]), np.array([1.0]), np.ones(1), np.ones(1), np.zeros(1, np.int32), (w, h))
    with pytest.raises(WheelsimError):
        triangulate(p, INTR, PLANE)


@SETTINGS
@given(shape=st.sampled_from([(10, 10), (10, 10, 4), (10, 10, 1), (5, 5, 3), (0, 10, 3)]),
       dtype=st.sampled_from([np.uint8, np.float32, np.int32]))
def test_wrong_shapes_and_types_raise(shape, dtype):
    img = np.zeros(shape, dtype)
    if len(shape) == 3 and shape[2] == 3 and dtype == np.uint8 and shape[0] >= GREEN_532.tophat_px:
        return
    with pytest.raises(WheelsimError):
        extract_stripe(img)


@SETTINGS
@given(n=st.floats(-1, 1).filter(lambda x: abs(x) > 1e-3), d=st.floats(-10, 10))
def test_plane_offset_is_non_negative_and_normal_unit(n, d):
    p = Plane(np.array([n, 0.3, -0.2]), d)
    assert p.offset >= 0 and np.linalg.norm(p.normal) == pytest.approx(1.0)
    assert Plane.from_dict(p.to_dict()).normal == pytest.approx(p.normal)


@SETTINGS
@given(seed=st.integers(0, 10_000), n=st.integers(0, 400))
def test_random_point_sets_never_crash_the_measurements(seed, n):
    from perception.laser import LaserPoints

    rng = np.random.default_rng(seed)
    P = rng.uniform(-2, 2, (n, 3))
    P[:, 2] = np.abs(P[:, 2]) + 0.1
    seg = np.sort(rng.integers(0, 5, n)).astype(np.int32)
    pts = LaserPoints(P, np.arange(n, dtype=float), np.zeros(n), seg, "" if n else "no_points")
    m = measure_obstacles(pts, T_base_cam())
    s = measure_stairs(pts, T_base_cam())
    for o in m.obstacles:
        assert np.isfinite([o.distance_m, o.height_m, o.depth_m]).all()
    for step in s.steps:
        assert np.isfinite([step.riser_x_m, step.level_m, step.riser_m]).all() and step.riser_m > 0
