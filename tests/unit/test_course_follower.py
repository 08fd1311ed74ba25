"""planner.follower: the 360 mm stop rule, wait for dynamic obstacles, lateral avoidance, IK wheel speeds."""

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
