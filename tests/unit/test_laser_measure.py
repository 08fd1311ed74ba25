"""Obstacle and stair measurement from synthetic triangulated points; the paper's linear model."""

from __future__ import annotations

import math

import numpy as np
import pytest

from perception.laser.geometry import LaserPoints
from perception.laser.linear import LinearLaserModel, calibrate_linear_model, measure_obstacles_linear, \
    measure_stairs_linear
from perception.laser.obstacles import ObstacleParams, measure_obstacles
from perception.laser.stairs import StairMeasurement, StairStep, measure_stairs
from perception.laser.stripe import StripeProfile
from core.errors import WheelsimError


def T_base_cam() -> np.ndarray:
    """Camera 0.35 m high at x = 0.58 looking along base +x, pitched 10 deg down (optical frame)."""
    p = math.radians(10.0)
    z = np.array([math.cos(p), 0.0, -math.sin(p)])
    x = np.array([0.0, -1.0, 0.0])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = x, np.cross(z, x), z
    T[:3, 3] = (0.58, 0.0, 0.35)
    return T


def to_points(Pb: np.ndarray, seg=None) -> LaserPoints:
    T = T_base_cam()
    Pc = (Pb - T[:3, 3]) @ T[:3, :3]
    n = Pb.shape[0]
    u = np.arange(n, dtype=float)
    return LaserPoints(Pc, u, np.zeros(n), np.zeros(n, np.int32) if seg is None else np.asarray(seg, np.int32))


def test_box_face_distance_height_depth():
    y = np.linspace(0.6, -0.6, 601)  # stripe from left to right (image columns)
    face = np.abs(y) <= 0.25
    P = np.c_[np.where(face, 1.30, 1.58), y, np.where(face, 0.18, 0.0)]
    seg = np.where(y > 0.25, 0, np.where(face, 1, 2))  # the image splits the stripe at the jumps
    m = measure_obstacles(to_points(P, seg), T_base_cam())
    assert m.ok and len(m.obstacles) == 1 and m.n_floor == int((~face).sum())
    o = m.nearest
    assert o.distance_m == pytest.approx(1.30, abs=1e-9)
    assert o.height_m == pytest.approx(0.18, abs=1e-9)
    assert o.depth_m == pytest.approx(0.0, abs=1e-9)
    assert o.y_min_m == pytest.approx(-0.25, abs=2e-3) and o.y_max_m == pytest.approx(0.25, abs=2e-3)


def test_mixed_pixel_at_a_depth_edge_is_dropped():
    y = np.linspace(0.3, -0.3, 301)
    P = np.c_[np.full_like(y, 1.3), y, np.full_like(y, 0.1)]
    P[-1] = (1.32, P[-1, 1], 0.095)  # the last crossing mixes the face and the floor behind it
    m = measure_obstacles(to_points(P), T_base_cam())
    assert m.nearest.depth_m < 1e-9
    raw = measure_obstacles(to_points(P), T_base_cam(), ObstacleParams(edge_trim=0, smooth_points=1))
    assert raw.nearest.depth_m == pytest.approx(0.02)


def test_yawed_box_depth_is_far_minus_near():
    # Two faces of a box yawed 30 deg: the nearest corner at x = 1.2, y = 0, faces going back.
    y = np.linspace(0.5, -0.5, 1001)
    a = math.radians(30.0)
    left = (y > 0) & (y <= 0.2 * math.cos(a))
    right = (y <= 0) & (y >= -0.15 * math.sin(math.radians(60.0)))
    x = np.full_like(y, 1.58)
    x[left] = 1.2 + y[left] * math.tan(a)
    x[right] = 1.2 - y[right] * math.tan(math.radians(60.0))
    z = np.where(left | right, 0.1, 0.0)
    far = max(1.2 + 0.2 * math.cos(a) * math.tan(a), 1.2 + 0.15 * math.sin(math.radians(60.0)) * math.tan(math.radians(60.0)))
    raw = measure_obstacles(to_points(np.c_[x, y, z]), T_base_cam(), ObstacleParams(smooth_points=1)).nearest
    assert raw.distance_m == pytest.approx(1.2, abs=1e-9)
    assert raw.depth_m == pytest.approx(far - 1.2, abs=2e-3)  # 1 mm samples on a 60 deg face
    # The running median (7 points at 1 mm) rounds the sharp corner off, by at most 3 points x 1 mm
    # x the steeper face's slope tan(60 deg) = 5.2 mm (here the median lands on 1 point: 1.7 mm).
    o = measure_obstacles(to_points(np.c_[x, y, z]), T_base_cam()).nearest
    assert 1.2 <= o.distance_m <= 1.2 + 0.003 * math.tan(math.radians(60.0))
    assert o.distance_m == pytest.approx(1.2 + 0.001 * math.tan(math.radians(60.0)), abs=1e-6)
    assert o.depth_m == pytest.approx(far - o.distance_m, abs=4e-3)


def test_two_obstacles_are_separated_and_sorted():
    y = np.linspace(0.6, -0.6, 601)
    a = (y > 0.2) & (y < 0.4)
    b = (y < -0.1) & (y > -0.3)
    x = np.where(a, 1.1, np.where(b, 1.4, 1.58))
    z = np.where(a | b, 0.05, 0.0)
    m = measure_obstacles(to_points(np.c_[x, y, z]), T_base_cam())
    assert [round(o.distance_m, 3) for o in m.obstacles] == [1.1, 1.4]


def test_clear_path_and_no_stripe():
    y = np.linspace(0.6, -0.6, 101)
    m = measure_obstacles(to_points(np.c_[np.full_like(y, 1.58), y, np.zeros_like(y)]), T_base_cam())
    assert m.ok and m.obstacles == () and m.nearest is None
    empty = LaserPoints(np.zeros((0, 3)), np.zeros(0), np.zeros(0), np.zeros(0, np.int32), "no_stripe")
    assert measure_obstacles(empty, T_base_cam()).reason == "no_stripe"
    with pytest.raises(WheelsimError):
        measure_obstacles(empty, np.eye(3))


def test_noise_does_not_bias_the_distance():
    rng = np.random.default_rng(0)
    y = np.linspace(0.3, -0.3, 301)
    P = np.c_[np.full_like(y, 1.3), y, np.full_like(y, 0.1)]
    P[:, 0] += rng.normal(0, 0.001, y.size)
    raw = measure_obstacles(to_points(P), T_base_cam(), ObstacleParams(smooth_points=1)).nearest.distance_m
    smooth = measure_obstacles(to_points(P), T_base_cam()).nearest.distance_m
    assert 1.3 - raw > 0.002  # the minimum of 301 noisy samples is ~ 2.8 sigma low
    assert abs(smooth - 1.3) < 0.0015  # ~ 1.2 sigma with the 7-point running median


def stair_path(n: int, riser: float, tread: float, first: float, spacing: float = 0.002, slope_y: float = 0.4):
    """The diagonal stair laser's zig-zag: floor, then riser / tread per step (base frame)."""
    pts = []
    y = -0.3
    x = first - 0.3
    for xx in np.arange(x, first, spacing):  # floor
        pts.append((xx, y, 0.0))
    for k in range(n):
        x0 = first + k * tread
        for zz in np.arange(k * riser, (k + 1) * riser, spacing):  # riser k+1 (diagonal in y-z)
            pts.append((x0, y + slope_y * (zz - k * riser), zz))
        y += slope_y * riser
        top = (k + 1) * riser
        end = x0 + (tread if k < n - 1 else 0.4)
        for xx in np.arange(x0, end, spacing):  # tread k+1
            pts.append((xx, y, top))
    return np.array(pts)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_stairs_are_counted_and_measured(n):
    riser, tread = 0.16, 0.29
    m = measure_stairs(to_points(stair_path(n, riser, tread, 1.5)), T_base_cam())
    assert m.ok and m.n_steps == n
    assert np.abs(m.risers - riser).max() < 1e-3
    assert np.abs(m.treads - tread).max() < 1e-3
    assert [s.riser_x_m for s in m.steps] == pytest.approx([1.5 + k * tread for k in range(n)], abs=1e-3)


def test_stairs_without_visible_treads_use_the_riser_tops():
    P = stair_path(4, 0.15, 0.30, 1.5)
    keep = ~((P[:, 2] > 0.2) & (np.abs(P[:, 2] - np.round(P[:, 2] / 0.15) * 0.15) < 1e-9) & (P[:, 2] > 0))
    m = measure_stairs(to_points(P[keep]), T_base_cam())
    assert m.n_steps == 4
    assert not m.steps[-1].level_from_tread
    assert np.abs(m.risers - 0.15).max() < 3e-3


def test_flat_floor_is_no_stairs():
    y = np.linspace(-0.3, 0.3, 200)
    m = measure_stairs(to_points(np.c_[1.2 + 0.5 * y, y, np.zeros_like(y)]), T_base_cam())
    assert not m.ok and m.reason == "no_stairs"


# --------------------------------------------------------------------------------------------
# the linear model


def test_linear_model_equations_by_hand():
    lm = LinearLaserModel(H_m=0.25, L_m=1.0, k_m_per_px=0.002, ref_a=300.0, ref_b=0.0, x0_m=0.58)
    # eq. 1: T = (T_max / t_m) t with t = 350 - 300 = 50 px -> 0.1 m; eq. 2: D = L - T L / H = 0.6 m.
    T = lm.height(np.array([10.0]), np.array([350.0]))
    assert T[0] == pytest.approx(0.1)
    assert lm.distance(T)[0] == pytest.approx(0.58 + 0.6)
    with pytest.raises(WheelsimError):
        LinearLaserModel(H_m=0.0, L_m=1.0, k_m_per_px=1.0, ref_a=0.0, ref_b=0.0)


def test_eq15_correction():
    # Two steps whose uppermost pixels are 40 and 80 px below the reference row.
    lm = LinearLaserModel(H_m=0.45, L_m=0.8, k_m_per_px=0.002, ref_a=100.0, ref_b=0.0)
    steps = tuple(StairStep(i + 1, 0.0, 0.0, 0.0, 0.0, False, (50.0, 100.0 + 40.0 * (i + 1)), 10) for i in range(2))
    lin = measure_stairs_linear(StairMeasurement(steps, 0.0), lm)
    T1, T2 = 0.08, 0.16
    W1, W2 = 0.8 - T1 * 0.8 / 0.45, 0.8 - T2 * 0.8 / 0.45  # eqs. 13-14
    assert lin.steps[0].riser_m == pytest.approx(T1)  # eq. 12 with T_0 = 0
    assert lin.steps[1].riser_m == pytest.approx(T2 - T1)
    assert lin.steps[0].tread_m == pytest.approx(W2 - W1)  # eq. 15 from eqs. 13-14
    assert lin.steps[0].tread_m == pytest.approx((T1 - T2) * 0.8 / 0.45)
    garbled = (T1 - T2) * 0.8 / 40.0  # the paper's printed (T_n - T_{n+1}) L / t_m with t_m = 40 px
    assert abs(lin.steps[0].tread_m - garbled) > 0.1


def test_linear_calibration_recovers_k_and_the_reference_row():
    u = np.arange(100, 500, 5, dtype=float)
    floor = StripeProfile(u, 300.0 + 0.01 * u, np.ones(u.size), np.ones(u.size), np.zeros(u.size, np.int32), (640, 480))
    targets = []
    for t in (20.0, 45.0, 80.0):
        v = 300.0 + 0.01 * u + t
        p = StripeProfile(u, v, np.ones(u.size), np.ones(u.size), np.zeros(u.size, np.int32), (640, 480))
        targets.append((p, np.full(u.size, 0.0015 * t)))
    lm, why = calibrate_linear_model(floor, targets, 0.25, 1.0, 0.58)
    assert why == "" and lm.k_m_per_px == pytest.approx(0.0015) and lm.ref_b == pytest.approx(0.01)
    assert lm.rms_m < 1e-12
    m = measure_obstacles_linear(targets[2][0], lm)
    o = m.nearest
    assert o.height_m == pytest.approx(0.12) and o.distance_m == pytest.approx(0.58 + 1.0 - 0.12 / 0.25)
    none, why = calibrate_linear_model(StripeProfile(np.zeros(0), np.zeros(0), np.zeros(0), np.zeros(0),
                                                     np.zeros(0, np.int32), (640, 480)), [], 0.25, 1.0)
    assert none is None and why == "no_floor_stripe"
