"""Course catalogue, randomiser and scripted movers."""

import math

import numpy as np
import pytest

from core.errors import WheelsimError
from scenarios.course import Course, load_courses, randomise_course
from sim.moving import ScriptedPath


def test_catalogue_paper_course_first():
    courses = load_courses()
    fig16 = courses[0]
    assert fig16.id == "fig16"
    assert [o.kind for o in fig16.obstacles] == ["box"]
    assert {m.kind for m in fig16.movers} == {"human", "two_wheel_robot"}
    assert fig16.stairs is not None and fig16.stairs.steps >= 1
    assert fig16.straight_line_m == pytest.approx(17.0)


def test_randomise_is_seeded():
    base = load_courses()[0]
    a, b, c = randomise_course(base, 1), randomise_course(base, 1), randomise_course(base, 2)
    assert a == b and a != c
    assert a.id == "fig16.r1" and a.goal == base.goal and a.stairs == base.stairs
    dx = a.obstacles[0].x_m - base.obstacles[0].x_m
    assert abs(dx) <= 0.6 and dx != 0.0


def test_validation_names_field(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("courses:\n  - id: x\n    goal: [50.0, 0.0]\n")
    with pytest.raises(WheelsimError, match="goal"):
        load_courses(p)
    p.write_text("courses:\n  - id: x\n    goal: [1.0, 0.0]\n    movers: [{kind: human, waypoints: [[0, 0]]}]\n")
    with pytest.raises(WheelsimError, match="movers.0.waypoints"):
        load_courses(p)


def test_scripted_path_ping_pong():
    p = ScriptedPath(np.array([[0.0, 0.0], [2.0, 0.0]]), speed_mps=1.0, start_delay_s=1.0, pause_s=0.5)
    assert p.pose(0.5)[:2] == (0.0, 0.0)
    assert p.pose(2.0)[:2] == pytest.approx((1.0, 0.0))
    assert p.pose(3.2)[:2] == pytest.approx((2.0, 0.0))  # pausing at the end
    x, y, heading = p.pose(4.0)  # walking back: 0.5 s after the pause
    assert (x, y) == pytest.approx((1.5, 0.0)) and abs(heading) == pytest.approx(math.pi)
    assert np.linalg.norm(p.velocity(2.0)) == pytest.approx(1.0)
    assert p.pose(1.0 + 5.0)[:2] == pytest.approx((0.0, 0.0))  # one period later
    with pytest.raises(WheelsimError, match="speed"):
        ScriptedPath(np.zeros((2, 2)), speed_mps=0.0)
