"""planner.follower: the 360 mm stop rule, wait for dynamic obstacles, lateral avoidance, IK wheel speeds."""

import math

import numpy as np
import pytest

from core.kinematics import inverse_kinematics
from core.robot import WHEELCHAIR
from perception.laser import Obstacle
from planner.follower import FollowerParams, PathFollower

PATH = np.c_[np.linspace(0, 5, 101), np.zeros(101), np.zeros(101)]


def _obs(gap_m: float, y0: float = -0.2, y1: float = 0.3) -> tuple:
    return (Obstacle(distance_m=FollowerParams().front_x_m + gap_m, height_m=0.5, depth_m=0.2, y_min_m=y0,
                     y_max_m=y1, n_points=40, u_range=(0.0, 1.0)),)


def test_follows_and_issues_ik_wheel_speeds():
    pf = PathFollower()
    cmd = pf.command(0.0, np.zeros(3), PATH, (5.0, 0.0), obstacles=())
    assert cmd.mode == "follow" and cmd.twist.vx == pytest.approx(0.8) and abs(cmd.twist.vy) < 1e-9
    np.testing.assert_allclose(cmd.wheel_speeds, inverse_kinematics(WHEELCHAIR, cmd.twist))


def test_stop_at_360_mm_then_avoid_a_static_obstacle_sideways():
    pf = PathFollower()
    assert pf.command(0.0, np.zeros(3), PATH, (5.0, 0.0), _obs(0.40)).mode == "follow"
    stop = pf.command(0.1, np.zeros(3), PATH, (5.0, 0.0), _obs(0.36))
    assert stop.mode == "stop" and stop.avoidance_started and stop.twist.vx == 0.0
    assert pf.command(0.3, np.zeros(3), PATH, (5.0, 0.0), _obs(0.36)).mode == "stop"
    pf.command(0.6, np.zeros(3), PATH, (5.0, 0.0), _obs(0.36))  # watched 0.5 s, unchanged: static
    avoid = pf.command(0.7, np.zeros(3), PATH, (5.0, 0.0), _obs(0.36))
    assert avoid.mode == "avoid" and avoid.twist.vx == 0.0 and avoid.twist.vy < 0  # obstacle's centre is left
    pose = np.array([0.0, -0.7, 0.0])
    pf.command(0.8, pose, PATH, (5.0, 0.0), ())  # corridor clear here
    done = pf.command(1.5, pose + [0.0, -0.2, 0.0], PATH, (5.0, 0.0), ())
    assert done.replan and pf.mode == "follow"


def test_waits_for_a_dynamic_obstacle():
    pf = PathFollower()
    pf.command(0.0, np.zeros(3), PATH, (5.0, 0.0), _obs(0.30))
    assert pf.command(0.1, np.zeros(3), PATH, (5.0, 0.0), _obs(0.15)).mode == "stop"  # it came closer
    assert pf.mode == "wait"
    assert pf.command(0.5, np.zeros(3), PATH, (5.0, 0.0), _obs(0.2)).mode == "wait"
    resume = pf.command(0.9, np.zeros(3), PATH, (5.0, 0.0), ())
    assert resume.replan and pf.mode == "follow"


def test_collision_monitor_slows_and_stops():
    pf = PathFollower()
    slow = pf.command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), near_gap_m=0.68)
    assert 0.2 < slow.twist.vx < 0.8
    assert pf.command(0.1, np.zeros(3), PATH, (5.0, 0.0), (), near_gap_m=0.3).mode == "stop"


def _mover(xy, v, r=0.25):
    return [(np.asarray(xy, float), np.asarray(v, float), r)]


def test_yields_to_a_crossing_mover_and_resumes_after_it_passed():
    pf = PathFollower()
    crossing = _mover((2.0, -1.5), (0.0, 0.6))  # will cross the route ~1.5-2 m ahead
    cmd = pf.command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), movers=crossing)
    assert cmd.mode == "yield" and cmd.avoidance_started and cmd.twist.vx == 0.0 and cmd.twist.vy == 0.0
    gone = _mover((2.0, 3.0), (0.0, 0.6))
    resume = pf.command(0.1, np.zeros(3), PATH, (5.0, 0.0), (), movers=gone)
    assert resume.replan and pf.mode == "follow"
    assert pf.command(0.2, np.zeros(3), PATH, (5.0, 0.0), (), movers=gone).mode == "follow"


def test_evades_a_mover_walking_into_the_stopped_chair():
    pf = PathFollower()
    head_on = _mover((2.5, 0.0), (-0.6, 0.0))  # coming straight at the chair: standing still is not safe
    cmd = pf.command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), movers=head_on)
    assert cmd.mode == "evade" and cmd.avoidance_started
    assert cmd.min_mover_gap_m > pf.mover_gap(np.zeros(3), np.zeros(3), head_on)
    # with the costmap blocking everything but going right, it goes right (vy < 0)
    cmd2 = PathFollower().command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), movers=head_on,
                                  collides=lambda p: p[1] > -0.05)
    assert cmd2.mode == "evade" and cmd2.twist.vy < 0


def test_waits_for_a_standing_person_at_360_mm():
    pf = PathFollower()
    person = _mover((FollowerParams().front_x_m + 0.35 + 0.12, 0.0), (0.0, 0.0), 0.12)
    stop = pf.command(0.0, np.zeros(3), PATH, (5.0, 0.0), _obs(0.35), movers=person)
    assert stop.avoidance_started and pf.mode == "wait"
    for t in np.arange(0.1, 8.0, 0.5):  # longer than wait_max_s: a tracked person is waited for
        assert pf.command(float(t), np.zeros(3), PATH, (5.0, 0.0), _obs(0.35), movers=person).mode == "wait"
    assert pf.command(8.1, np.zeros(3), PATH, (5.0, 0.0), (), movers=[]).replan and pf.mode == "follow"


def test_mover_gap_equals_the_per_time_rollout():
    """The vectorised eq. 20 rollout gives the gap of the plain loop over look-ahead times."""
    from core.kinematics import state_transition
    from planner.tracker import clearance_to_rect

    pf, p = PathFollower(), FollowerParams()
    rng = np.random.default_rng(5)
    for _ in range(20):
        pose = np.r_[rng.uniform(-1, 1, 2), rng.uniform(-np.pi, np.pi)]
        tw = np.r_[rng.uniform(-0.8, 0.8, 2), rng.uniform(-0.6, 0.6)]
        movers = [(rng.uniform(-3, 3, 2), rng.uniform(-0.8, 0.8, 2), float(rng.uniform(0.1, 0.3))) for _ in range(3)]
        C = np.array([m[0] for m in movers]); V = np.array([m[1] for m in movers]); R = np.array([m[2] for m in movers])
        ref = min(float(clearance_to_rect(state_transition(pose, tw, tk) if tk > 0 else pose, p.front_x_m, p.rear_x_m,
                                          p.half_width_m, C + V * tk, R).min())
                  for tk in np.arange(0.0, p.dyn_horizon_s + 1e-9, p.dyn_dt_s))
        assert pf.mover_gap(pose, tw, movers) == pytest.approx(ref, abs=1e-9)


def test_slows_down_beside_a_tracked_object():
    """Within near_blob_m of a tracked small object the speed is capped (it may start to move)."""
    p = FollowerParams()
    far = PathFollower().command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), blob_gap_m=2.0)
    near = PathFollower().command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), blob_gap_m=0.5 * p.near_blob_m)
    assert far.twist.vx == pytest.approx(p.v_max)
    assert np.hypot(near.twist.vx, near.twist.vy) == pytest.approx(p.near_blob_speed)


def test_gaze_keeps_a_walker_beside_the_route_in_view():
    p = FollowerParams(gaze=True)
    right = [(np.array([1.0, -1.2]), 0.3)]  # beside the route, ~50 deg right of the heading, out of view
    cmd = PathFollower(p).command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), watch=right)
    assert cmd.mode == "follow" and cmd.twist.wz < 0 and cmd.twist.vx > 0  # turns towards it, drives on
    assert math.hypot(cmd.twist.vx, cmd.twist.vy) <= p.gaze_speed + 1e-9
    # facing it already (within the half field of view): no turn beyond the plan's heading
    facing = np.array([0.0, 0.0, -0.87 + 0.9 * p.look_half_fov_rad])
    tw = PathFollower(p).command(0.0, facing, PATH, (5.0, 0.0), (), watch=right).twist
    assert tw.wz > 0  # back towards the plan's heading (0), the walker stays in view
    # far away, or ahead in view: plain following at full speed
    far = [(np.array([1.0, -4.0]), 0.3), (np.array([3.0, 0.2]), 0.3)]
    free = PathFollower(p).command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), watch=far)
    assert free.twist.vx == pytest.approx(p.v_max) and abs(free.twist.wz) < 1e-9


def test_gaze_stays_near_the_plan_heading_and_ignores_walkers_behind():
    p = FollowerParams(gaze=True)
    pf = PathFollower(p)
    pf.command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), watch=[(np.array([0.0, -1.5]), 0.3)])  # 90 deg right
    heading, gazing = pf._gaze(np.zeros(3), 0.0)
    assert gazing and -p.gaze_turn_max_rad - 1e-9 <= heading < -p.look_half_fov_rad
    pf.command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), watch=[(np.array([-1.5, -0.3]), 0.3)])  # behind
    assert pf._gaze(np.zeros(3), 0.0) == (0.0, False)


def test_gaze_and_fast_evasion_are_off_by_default():
    right = [(np.array([1.0, -1.2]), 0.3)]
    cmd = PathFollower().command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), watch=right)
    assert cmd.mode == "follow" and abs(cmd.twist.wz) < 1e-9 and cmd.twist.vx == pytest.approx(FollowerParams().v_max)
    head_on = _mover((2.5, 0.0), (-0.6, 0.0))
    slow = PathFollower().command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), movers=head_on)
    fast = PathFollower(FollowerParams(evade_fast=True)).command(0.0, np.zeros(3), PATH, (5.0, 0.0), (), movers=head_on)
    assert math.hypot(slow.twist.vx, slow.twist.vy) == pytest.approx(FollowerParams().evade_speed)
    assert fast.mode == "evade" and fast.min_mover_gap_m >= slow.min_mover_gap_m
