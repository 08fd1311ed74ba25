"""Closed-loop courses: the typed model of ``scenarios/catalogue/courses.yaml`` and its randomiser.

A course is a flat site (world z up, metres, degrees only here in YAML) with a start pose, a goal,
static obstacles (the :class:`scenarios.model.ObstacleSpec` props), people and small robots on
scripted piecewise-linear paths (:class:`MoverSpec`, simulated by :mod:`sim.moving`) and a stair
block (:class:`StairBlockSpec`: a flight up, a landing, a flight down), like the paper's Fig. 16
(start, a box, a human, stairs up and down, goal).

:func:`randomise_course` draws a variant from a seed (obstacle placement, the human's path and
speed, the lighting) for the sweep; the same (course, seed) always gives the same variant.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Literal

import yaml
from pydantic import Field, ValidationError, model_validator

from core.errors import WheelsimError
from core.seeding import rng as seeded_rng
from scenarios.model import CATALOGUE_DIR, Colour, Lighting, ObstacleSpec, _format_validation, _Model

XY = tuple[float, float]


class MoverSpec(_Model):
    """An obstacle that moves on a scripted path.

    Attributes:
        kind: "human" (walking person, 0.46 m wide, 1.74 m tall) or "two_wheel_robot" (0.3 m
            diameter, 0.25 m tall).
        waypoints: world (x, y) points in m, walked in order, then back (ping-pong) when ``loop``.
        speed_mps: walking speed along the path (human preferred speed ~1.3 m/s; the paper's
            course human walks slowly towards the chair: 0.5-1.0 m/s is used).
        start_delay_s: time standing at the first waypoint before walking.
        pause_s: time standing at each end of the path.
        loop: ping-pong between the ends forever; False stops at the last waypoint.
    """

    kind: Literal["human", "two_wheel_robot"]
    waypoints: tuple[XY, ...] = Field(min_length=2)
    speed_mps: float = Field(0.8, gt=0.0, le=2.5)
    start_delay_s: float = Field(0.0, ge=0.0, le=600.0)
    pause_s: float = Field(0.0, ge=0.0, le=600.0)
    loop: bool = True


class StairBlockSpec(_Model):
    """A stair block: ``steps`` up along ``yaw_deg`` from (x_m, y_m), a landing, ``steps`` down.

    Attributes:
        x_m, y_m: world position of the first (lowest) nosing line's centre.
        steps: steps of each flight; riser_m, tread_m: each step's rise and depth.
        landing_m: length of the level top between the flights.
        width_m: width across the direction of travel.
        yaw_deg: world heading of the ascent.
    """

    x_m: float
    y_m: float
    steps: int = Field(3, ge=1, le=10)
    riser_m: float = Field(0.06, gt=0.01, le=0.25)
    tread_m: float = Field(0.30, gt=0.1, le=1.0)
    landing_m: float = Field(1.2, ge=0.2, le=5.0)
    width_m: float = Field(1.4, gt=0.3, le=5.0)
    yaw_deg: float = 0.0
    colour: Colour = (0.55, 0.5, 0.45)

    @property
    def yaw_rad(self) -> float:
        return math.radians(self.yaw_deg)

    @property
    def length_m(self) -> float:
        """Footprint length along the ascent (both flights and the landing)."""
        return 2 * self.steps * self.tread_m + self.landing_m


class Course(_Model):
    """One closed-loop course.

    Attributes:
        id: name (letters, digits, ``_.-``).
        start: chair base (x, y) in m and heading in degrees.
        goal: (x, y) in m; reached when the base origin is within ``goal_tolerance_m``.
        time_limit_s: the episode ends (not a success) after this much sim time.
        obstacles: static props; movers: scripted moving obstacles; stairs: optional stair block.
        climb_stairs: True asks the chair to climb the block (needs a stair-climbing model; see
            docs/closed_loop.md); False plans around it.
        lighting, floor_colour: rendering; seed: the course's own seed (randomisation draws).
        extent_m: (x_min, y_min, x_max, y_max) of the site; leaving it ends the episode.
    """

    id: str = Field(pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    start: tuple[float, float, float] = (0.0, 0.0, 0.0)
    goal: XY
    goal_tolerance_m: float = Field(0.4, gt=0.05, le=2.0)
    time_limit_s: float = Field(240.0, gt=1.0, le=3600.0)
    obstacles: tuple[ObstacleSpec, ...] = ()
    movers: tuple[MoverSpec, ...] = ()
    stairs: StairBlockSpec | None = None
    climb_stairs: bool = False
    lighting: Lighting = "outdoor_day"
    floor_colour: Colour = (0.45, 0.45, 0.47)
    extent_m: tuple[float, float, float, float] = (-3.0, -6.0, 22.0, 6.0)
    seed: int = Field(0, ge=0)

    @model_validator(mode="after")
    def _check(self) -> "Course":
        x0, y0, x1, y1 = self.extent_m
        if not (x0 < x1 and y0 < y1):
            raise ValueError("extent_m: expected x_min < x_max and y_min < y_max")
        for name, (x, y) in (("start", self.start[:2]), ("goal", self.goal)):
            if not (x0 <= x <= x1 and y0 <= y <= y1):
                raise ValueError(f"{name}: ({x}, {y}) lies outside extent_m {self.extent_m}")
        return self

    @property
    def start_yaw_rad(self) -> float:
        return math.radians(self.start[2])

    @property
    def straight_line_m(self) -> float:
        return math.hypot(self.goal[0] - self.start[0], self.goal[1] - self.start[1])


class CourseCatalogue(_Model):
    courses: tuple[Course, ...] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self) -> "CourseCatalogue":
        ids = [c.id for c in self.courses]
        if len(set(ids)) != len(ids):
            raise ValueError(f"duplicate course ids in {ids}")
        return self


COURSES_YAML = CATALOGUE_DIR / "courses.yaml"


def load_courses(path: str | Path = COURSES_YAML) -> tuple[Course, ...]:
    """The courses of a YAML catalogue ``{courses: [...]}`` (the paper's course first).

    Raises:
        WheelsimError: unreadable file, bad YAML, or a field that fails validation (named).
    """
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise WheelsimError(f"{path}: cannot read course catalogue ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise WheelsimError(f"{path}: not valid YAML: {exc}") from None
    if not isinstance(data, dict) or "courses" not in data:
        raise WheelsimError(f"{path}: expected a mapping with a top-level 'courses' list")
    try:
        return CourseCatalogue.model_validate(data).courses
    except ValidationError as exc:
        raise WheelsimError(_format_validation(exc, str(path))) from None


def course_by_id(course_id: str, path: str | Path = COURSES_YAML) -> Course:
    for c in load_courses(path):
        if c.id == course_id:
            return c
    raise WheelsimError(f"{path}: no course {course_id!r}; expected one of "
                        f"{', '.join(c.id for c in load_courses(path))}")


LIGHTINGS: tuple[str, ...] = ("bright_indoor", "dark_indoor", "outdoor_day", "outdoor_evening")


def randomise_course(base: Course, seed: int, jitter_m: float = 0.6) -> Course:
    """A seeded variant of ``base`` for the sweep.

    Draws (all from ``core.seeding.rng(seed, base.id, "randomise")``): each static obstacle moved
    by up to ``jitter_m`` in x and y and turned by up to 45 deg; each mover's path shifted by up to
    ``jitter_m`` along x, its speed scaled by 0.7-1.3 and its start delayed by 0-5 s; the lighting
    drawn from the four presets. Start, goal and stairs stay.
    """
    r = seeded_rng(seed, base.id, "randomise")
    obstacles = []
    for o in base.obstacles:
        dx, dy = r.uniform(-jitter_m, jitter_m, 2)
        obstacles.append(o.model_copy(update={"x_m": o.x_m + float(dx), "y_m": o.y_m + float(dy),
                                              "yaw_deg": o.yaw_deg + float(r.uniform(-45, 45))}))
    movers = []
    for m in base.movers:
        dx = float(r.uniform(-jitter_m, jitter_m))
        wps = tuple((x + dx, y) for x, y in m.waypoints)
        movers.append(m.model_copy(update={"waypoints": wps, "speed_mps": m.speed_mps * float(r.uniform(0.7, 1.3)),
                                           "start_delay_s": m.start_delay_s + float(r.uniform(0.0, 5.0))}))
    lighting = LIGHTINGS[int(r.integers(len(LIGHTINGS)))]
    return base.model_copy(update={"id": f"{base.id}.r{seed}", "obstacles": tuple(obstacles), "movers": tuple(movers),
                                   "lighting": lighting, "seed": int(seed)})
