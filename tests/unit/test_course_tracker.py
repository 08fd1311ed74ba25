"""planner.tracker: blobs from points, nearest-neighbour tracks, velocity, dynamic vs static."""

import numpy as np
import pytest

from planner.tracker import (Detection, ObstacleTracker, TrackerParams, blobs_from_points, clearance_to_rect,
                             predicted_movers)


def _disc(c, r=0.2, n=200, seed=0):
    rng = np.random.default_rng(seed)
    a, rr = rng.uniform(0, 2 * np.pi, n), r * np.sqrt(rng.uniform(0, 1, n))
    return np.c_[c[0] + rr * np.cos(a), c[1] + rr * np.sin(a)]


def test_blobs_split_and_measure():
    P = np.r_[_disc((1.0, 0.0)), _disc((3.0, 1.0), seed=1)]
    blobs = sorted(blobs_from_points(P), key=lambda d: d.xy[0])
    assert len(blobs) == 2
    np.testing.assert_allclose(blobs[0].xy, (1.0, 0.0), atol=0.06)
    np.testing.assert_allclose(blobs[1].xy, (3.0, 1.0), atol=0.06)
    assert 0.15 < blobs[0].radius_m < 0.35
    wall = np.c_[np.linspace(0, 4, 400), np.zeros(400)]  # structure: larger than max_radius_m
    assert blobs_from_points(wall) == []
    assert blobs_from_points(np.zeros((0, 2))) == []


def test_walking_person_is_dynamic_with_its_velocity_and_a_box_is_not():
    tr = ObstacleTracker()
    v = np.array([-0.5, 0.3])
    for k in range(12):  # 5 Hz for 2.2 s
        t = 0.2 * k
        tr.update(t, [Detection(np.array([5.0, -1.0]) + v * t, 0.25),
                      Detection(np.array([2.0, 2.0]) + 0.02 * np.sin(k), 0.3)])  # box seen with jitter
    dyn = tr.dynamic_tracks(2.2)
    assert len(dyn) == 1
    np.testing.assert_allclose(dyn[0].velocity, v, atol=1e-6)
    np.testing.assert_allclose(dyn[0].predict(3.2), np.array([5.0, -1.0]) + v * 3.2, atol=1e-6)
    (xy, vel, r), = predicted_movers(dyn, 2.4, TrackerParams().moving_speed)
    np.testing.assert_allclose(xy, np.array([5.0, -1.0]) + v * 2.4, atol=1e-6)
    assert r == pytest.approx(0.25)


def _walk(tr, n=20):
    for k in range(n):  # 0.5 m/s along -x, a detection every 0.2 s
        tr.update(0.2 * k, [Detection(np.array([3.0 - 0.1 * k, 0.0]), 0.2)])
    return 0.2 * (n - 1), np.array([3.0 - 0.1 * (n - 1), 0.0])


def test_a_lost_walker_is_held_standing_and_a_reborn_track_inherits_dynamic():
    p = TrackerParams()
    tr = ObstacleTracker(p)
    t1, last = _walk(tr)  # 1.9 m walked: a walker
    assert tr.dynamic_tracks(t1) and tr.dynamic_tracks(t1)[0].walker(p)
    tr.update(t1 + p.coast_s / 2, [])
    assert tr.dynamic_tracks(t1 + p.coast_s / 2)  # coasting: still predicted
    tr.update(t1 + p.coast_s + 0.5, [])
    held = tr.dynamic_tracks(t1 + p.coast_s + 0.5)  # lost: held standing where it was last seen
    assert len(held) == 1 and held[0].held and not np.any(held[0].velocity)
    np.testing.assert_allclose(held[0].xy, last)
    assert [h.id for h in tr.held_tracks()] == [held[0].id]
    tr.update(t1 + 20.0, [])
    assert tr.held_tracks()  # still there (a person standing still), until released or hold_s
    tr.update(t1 + p.hold_s + 1.0, [])
    assert not tr.dynamic_tracks(t1 + p.hold_s + 1.0)  # bounded by hold_s

    tr = ObstacleTracker(p)
    t1, last = _walk(tr)
    tr.update(t1 + 4.0, [])
    tr.update(t1 + 4.2, [Detection(last + [-0.6, 0.5], 0.2)])  # near where the held walker stands: the same one
    dyn = tr.dynamic_tracks(t1 + 4.2)
    assert len(dyn) == 1 and not dyn[0].held and dyn[0].id != 0 and dyn[0].walker(p)
    tr = ObstacleTracker(p)
    t1, last = _walk(tr)
    tr.update(t1 + 4.0, [])
    tr.release([h.id for h in tr.held_tracks()])  # its place was seen free: gone
    assert not tr.dynamic_tracks(t1 + 4.0)
    tr.update(t1 + 5.0, [Detection(last + [-0.6, 0.5], 0.2)])  # a released mover is still inherited from
    assert tr.dynamic_tracks(t1 + 5.0)


def test_a_lost_dynamic_non_walker_is_dropped_not_held():
    p = TrackerParams()
    tr = ObstacleTracker(p)
    t1, last = _walk(tr, 10)  # 0.9 m: dynamic, but not a walker (could be a drifting fragment)
    d = tr.dynamic_tracks(t1)
    assert d and not d[0].walker(p)
    tr.update(t1 + p.coast_s + 0.5, [])
    assert not tr.dynamic_tracks(t1 + p.coast_s + 0.5) and not tr.held_tracks()
    tr.update(t1 + 4.0, [Detection(last + [-0.6, 0.5], 0.2)])  # reborn nearby: inherits dynamic
    assert tr.dynamic_tracks(t1 + 4.0)


def test_clearance_to_rect():
    g = clearance_to_rect(np.array([0.0, 0.0, np.pi / 2]), 0.5, -0.5, 0.3, np.array([[0.0, 1.0], [1.0, 0.0]]),
                          np.array([0.2, 0.1]))
    np.testing.assert_allclose(g, [0.3, 0.6])


def test_an_obstacle_standing_where_the_floor_was_seen_empty_is_dynamic():
    from planner.costmap import Costmap, CostmapParams

    cm = Costmap(CostmapParams(width_m=6.0, height_m=6.0), origin_xy=(0.0, 0.0))
    cm.now = 1.0
    g = np.linspace(2.4, 3.6, 60)
    cm.mark_free(np.array(np.meshgrid(g, g)).reshape(2, -1).T)  # a floor patch seen at t = 1 s
    cm.now = 5.0
    det = blobs_from_points(_disc((3.0, 3.0), 0.2))[0]
    assert cm.seen_free_fraction(det.points_xy, 4.5, -25.0) > 0.9
    cm.now = 2.0
    cm.mark_lethal([(3.0, 3.25)])  # seen occupied since: it and the cells next to it do not count
    assert cm.seen_free_fraction([(3.0, 3.2)], 4.5, -25.0) == 0.0
    assert cm.seen_free_fraction(det.points_xy, 0.5, -25.0) == 0.0  # seen free only after the window
    tr = ObstacleTracker()
    for k in range(3):  # standing still, but where the floor had been empty: it walked in
        tr.update(5.0 + 0.2 * k, [Detection(det.xy, det.radius_m, det.points_xy, moved_in=True)])
    assert tr.dynamic_tracks(5.4)
    box = ObstacleTracker()
    for k in range(3):
        box.update(5.0 + 0.2 * k, [Detection(det.xy, det.radius_m, det.points_xy, moved_in=False)])
    assert not box.dynamic_tracks(5.4)


def test_a_dynamic_track_that_stands_still_long_becomes_static():
    p = TrackerParams()
    tr = ObstacleTracker(p)
    for k in range(6):
        tr.update(0.2 * k, [Detection(np.array([3.0 - 0.2 * k, 0.0]), 0.2, moved_in=True)])
    assert tr.dynamic_tracks(1.0)
    t = 1.0
    while t < 1.0 + p.standing_s + 0.5:
        t += 0.2
        tr.update(t, [Detection(np.array([2.0, 0.0]), 0.2, moved_in=True)])
    assert not tr.dynamic_tracks(t)


def test_predicted_movers_give_no_velocity_to_a_track_that_has_not_travelled():
    from planner.tracker import Track
    jitter = Track(0, history=[(0.0, 1.0, 0.0), (0.5, 1.1, 0.0)], velocity=np.array([0.3, 0.0]), dynamic=True,
                   travel_m=0.1)
    walker = Track(1, history=[(0.0, 1.0, 0.0), (0.5, 1.1, 0.0)], velocity=np.array([0.3, 0.0]), dynamic=True,
                   travel_m=0.8)
    (xy0, v0, _), (xy1, v1, _) = predicted_movers([jitter, walker], 1.5, 0.15, 0.0, min_travel_m=0.6)
    assert np.all(v0 == 0) and np.allclose(xy0, [1.1, 0.0])
    assert np.allclose(v1, [0.3, 0.0]) and np.allclose(xy1, [1.4, 0.0])
