"""Compose a closed-loop course (:class:`scenarios.course.Course`) with ``mujoco.MjSpec``.

World frame: z up, the course's coordinates. Contents: floor, lighting, the static props of
:mod:`sim.props`, a stair block (flight up, landing, flight down, all terrain boxes), one mocap body
per mover (sim/moving.py scripts them; their geoms are in the terrain groups so every camera and
every laser ray cast sees them) and the wheelchair (models/wheelchair, prefix ``chair/``) on its
free joint, driven through its wheel servos by :class:`sim.mecanum.MecanumDrive`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math
from pathlib import Path

import mujoco
import numpy as np

from core.errors import WheelsimError
from scenarios.course import Course, StairBlockSpec
from sim import props
from sim.moving import ScriptedPath, path_from_spec

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
CHAIR_PREFIX = "chair/"


@dataclass
class Mover:
    """One scripted obstacle in a compiled course."""

    name: str
    kind: str
    path: ScriptedPath
    mocap_id: int
    geom_ids: np.ndarray
    radius_m: float


@dataclass
class CourseScene:
    """A compiled course: model, data, handles and ground truth (world frame)."""

    course: Course
    spec: mujoco.MjSpec
    model: mujoco.MjModel
    data: mujoco.MjData
    movers: list = field(default_factory=list)
    obstacle_geoms: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    stair_geoms: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    chair_geoms: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int32))
    obstacle_boxes: list = field(default_factory=list)  # (centre (2,), half sizes (2,), yaw) of static props

    def set_movers(self, t: float) -> None:
        """Put every mover at its scripted pose for sim time ``t`` (writes mocap_pos/quat)."""
        for m in self.movers:
            x, y, yaw = m.path.pose(t)
            self.data.mocap_pos[m.mocap_id] = (x, y, 0.0)
            self.data.mocap_quat[m.mocap_id] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def _stair_block(spec: mujoco.MjSpec, s: StairBlockSpec) -> None:
    R = props._rot_z(s.yaw_rad)
    o = np.array([s.x_m, s.y_m, 0.0])
    n, t, h = s.steps, s.tread_m, s.riser_m
    top = n * h
    pieces = []
    for i in range(1, n + 1):  # up: step i spans x in [(i-1) t, i t] at height i h
        pieces.append(((i - 0.5) * t, t / 2, i * h))
    pieces.append((n * t + s.landing_m / 2, s.landing_m / 2, top))
    x0 = n * t + s.landing_m
    for i in range(1, n + 1):  # down
        pieces.append((x0 + (i - 0.5) * t, t / 2, top - i * h))
    for k, (xc, hx, z) in enumerate(pieces):
        if z <= 0:
            continue
        c = o + R @ np.array([xc, 0.0, 0.0])
        props.add_box(spec, spec.worldbody, f"stairs_{k}", [c[0], c[1], z / 2], [hx, s.width_m / 2, z / 2],
                      yaw=s.yaw_rad, rgb=s.colour)


def _add_mover(spec: mujoco.MjSpec, name: str, kind: str, x: float, y: float) -> float:
    body = spec.worldbody.add_body(name=name, pos=[x, y, 0.0], mocap=True)
    if kind == "human":
        mat = props._material(spec, f"mat_{name}", (0.25, 0.3, 0.55))
        for side in (-1, 1):  # legs, torso, head as in sim.props' static person (1.74 m)
            props._terrain_geom(body, f"{name}_leg{side:+d}", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                                fromto=[0, side * 0.1, 0.06, 0, side * 0.1, 0.85], size=[0.06], material=mat)
        props._terrain_geom(body, f"{name}_torso", type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0, 0, 1.2],
                            size=[0.12, 0.2, 0.32], material=mat)
        props._terrain_geom(body, f"{name}_head", type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[0, 0, 1.63],
                            size=[0.11], material=mat)
        return 0.25
    mat = props._material(spec, f"mat_{name}", (0.8, 0.2, 0.15))
    props._terrain_geom(body, f"{name}_chassis", type=mujoco.mjtGeom.mjGEOM_CYLINDER, pos=[0, 0, 0.145],
                        size=[0.15, 0.105], material=mat)
    for side in (-1, 1):
        props._terrain_geom(body, f"{name}_wheel{side:+d}", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                            pos=[0, side * 0.16, 0.035], size=[0.035, 0.01],
                            quat=[math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0],
                            material=props._material(spec, "mat_tyre", (0.05, 0.05, 0.05)))
    return 0.17


def build_course_scene(course: Course) -> CourseScene:
    """Compose and compile ``course``; the chair stands at the start pose (home keyframe pose).

    Raises:
        WheelsimError: when the model does not compile (the message names the course).
    """
    spec = props.new_spec(course.id, 640, 480, extent=20.0)
    spec.option.timestep = 0.002
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = 10
    props.add_floor(spec, course.floor_colour, size=40.0)
    props.apply_lighting(spec, course.lighting)
    boxes = []
    for k, o in enumerate(course.obstacles):
        props.add_obstacle(spec, f"obstacle{k}", o)
        boxes.append((np.array([o.x_m, o.y_m]), np.array(o.size_m[:2]) / 2, math.radians(o.yaw_deg)))
    if course.stairs is not None:
        _stair_block(spec, course.stairs)
    radii = []
    for k, m in enumerate(course.movers):
        x, y = m.waypoints[0]
        radii.append(_add_mover(spec, f"mover{k}", m.kind, x, y))
    chair = mujoco.MjSpec.from_file(str(MODELS_DIR / "wheelchair" / "wheelchair.xml"))
    frame = spec.worldbody.add_frame(pos=[course.start[0], course.start[1], 0.0],
                                     quat=[math.cos(course.start_yaw_rad / 2), 0, 0, math.sin(course.start_yaw_rad / 2)])
    frame.attach_body(chair.body("base"), CHAIR_PREFIX, "")
    try:
        model = spec.compile()
    except Exception as exc:  # noqa: BLE001 - the compiler's message is what the user needs
        raise WheelsimError(f"course {course.id!r}: model does not compile: {exc}") from None
    data = mujoco.MjData(model)

    def geoms(prefix: str) -> np.ndarray:
        return np.array([g for g in range(model.ngeom) if (model.geom(g).name or "").startswith(prefix)], np.int32)

    chair_body = model.body(CHAIR_PREFIX + "base").id
    chair_geoms = np.array([g for g in range(model.ngeom)
                            if model.body_rootid[model.geom_bodyid[g]] == chair_body], np.int32)
    movers = []
    for k, m in enumerate(course.movers):
        b = model.body(f"mover{k}")
        movers.append(Mover(f"mover{k}", m.kind, path_from_spec(m), int(model.body_mocapid[b.id]),
                            geoms(f"mover{k}_"), radii[k]))
    scene = CourseScene(course, spec, model, data, movers, geoms("obstacle"), geoms("stairs_"), chair_geoms, boxes)
    scene.set_movers(0.0)
    mujoco.mj_forward(model, data)
    return scene
