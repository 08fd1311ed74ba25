"""A re-posable laser scene for rendering many labelled CNN training / test images fast.

Why: compiling a scene is cheap, but every new model needs a new OpenGL context (0.3-0.4 s
measured on this machine), which would dominate a data set of thousands of images. A
:class:`PoolScene` therefore compiles once a scene holding a fixed pool of object *slots* (a
few boxes, shoes, humans, small robots, walls, U/T blocks, a five-step flight of stairs and
some unlabelled floor mats), all made by :mod:`sim.props`, and per frame moves, scales, tints
and textures them by writing the compiled model's fields (``geom_pos/quat/size``,
``body_pos/quat``, ``mat_rgba/texid``, lights, the camera pose). Unused slots are parked
under the floor behind the camera. The image is made by :func:`sim.laser_scene.capture`
(render + laser compositing + camera noise), and the labels come from the segmentation render
(geom ids of each slot).

World frame = robot base frame (the robot stands at the origin looking along +x).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
import math

import mujoco
import numpy as np

from core.errors import WheelsimError
from core.frame import R_MJCAM_OPTICAL, CameraIntrinsics
from scenarios.model import ObstacleSpec, StairsSpec
from sim import props
from sim.laser import LaserCamera
from sim.laser_scene import LaserRig, LaserScene, capture, load_rig
from sim.render import Renderer

__all__ = ["CLASSES", "KIND_CLASS", "TEXTURES", "Placement", "FrameConfig", "LabelledObject", "CnnFrame",
           "PoolScene", "low_res_rig"]

#: The detector's classes. "box" covers boxes and the U/T blocks (rigid block obstacles the
#: laser measures the same way), "wall" covers upright and leaning walls, "robot" the small
#: two-wheeled robot of the paper's dynamic tests.
CLASSES = ("box", "shoe", "human", "stairs", "robot", "wall")
KIND_CLASS = {"box": "box", "u_block": "box", "t_block": "box", "shoe": "shoe", "human": "human",
              "stairs": "stairs", "two_wheel_robot": "robot", "wall": "wall", "sloped_wall": "wall"}
#: Surface textures (grey patterns tinted by the object colour); "flat" = no texture.
TEXTURES = ("flat", "checker", "dots", "gradient")
#: Slots per kind in the pool.
SLOTS = {"box": 3, "u_block": 1, "t_block": 1, "shoe": 2, "human": 2, "two_wheel_robot": 2, "wall": 1,
         "sloped_wall": 1, "stairs": 1, "mat": 3}
#: Template sizes: a placement's ``scale`` multiplies these (boxes and walls are unit cubes, so
#: their scale is their size in metres).
_TEMPLATE = {"box": (1.0, 1.0, 1.0), "u_block": (1.0, 1.0, 1.0), "t_block": (1.0, 1.0, 1.0),
             "wall": (1.0, 1.0, 1.0), "sloped_wall": (1.0, 1.0, 1.0), "shoe": (0.28, 0.1, 0.105),
             "human": (0.3, 0.46, 1.74), "two_wheel_robot": (0.2, 0.2, 0.15), "mat": (1.0, 1.0, 0.004)}
_STAIR_TEMPLATE = StairsSpec(steps=5, riser_m=0.2, tread_m=0.5, width_m=2.0)
_PARK = np.array([-40.0, 0.0, -20.0])
#: Uniform-scale kinds (their parts are capsules/cylinders/spheres, scaled alike in every axis).
_UNIFORM = {"human", "two_wheel_robot", "shoe"}


@dataclass(frozen=True)
class Placement:
    """One object in a frame (base frame = world frame, metres, radians).

    Attributes:
        kind: an ObstacleSpec kind, "stairs" or "mat" (an unlabelled floor mat, a distractor).
        x_m, y_m: position of its reference point on the floor (centre; stairs: first nosing).
        yaw_rad: heading about +z.
        scale: (sx, sy, sz) multiplying the template size (stairs: tread/0.5, width/2, riser/0.2).
        colour: RGB 0..1 of its surfaces (shoe soles and tyres stay dark).
        texture: one of :data:`TEXTURES`.
        steps: stairs only, 1..5.
    """

    kind: str
    x_m: float
    y_m: float
    yaw_rad: float = 0.0
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    colour: tuple[float, float, float] = (0.6, 0.45, 0.3)
    texture: str = "flat"
    steps: int = 3

    def __post_init__(self) -> None:
        if self.kind not in SLOTS:
            raise WheelsimError(f"Placement.kind: expected one of {', '.join(SLOTS)}, got {self.kind!r}")
        if self.texture not in TEXTURES:
            raise WheelsimError(f"Placement.texture: expected one of {', '.join(TEXTURES)}, got {self.texture!r}")
        if min(self.scale) <= 0:
            raise WheelsimError("Placement.scale: expected positive factors")


@dataclass(frozen=True)
class FrameConfig:
    """Everything random about one frame.

    Attributes:
        robot: "wheelchair" or "mecanum_robot" (whose camera and lasers are used).
        placements: the objects (at most :data:`SLOTS` of each kind).
        lighting: a :data:`sim.props.LIGHTING` preset; light_gain: multiplies its intensities.
        floor_rgb: floor colour; floor_texture: one of :data:`TEXTURES`.
        cam_dz_m, cam_dpitch_rad: camera height and pitch-down offsets from the rig's mount.
        emitters: lasers that are on ((), ("laser",), ("laser", "stair_laser"), ...).
        noise: camera noise on.
    """

    robot: str
    placements: tuple[Placement, ...]
    lighting: str = "bright_indoor"
    light_gain: float = 1.0
    floor_rgb: tuple[float, float, float] = (0.45, 0.45, 0.47)
    floor_texture: str = "flat"
    cam_dz_m: float = 0.0
    cam_dpitch_rad: float = 0.0
    emitters: tuple[str, ...] = ("laser",)
    noise: bool = True


@dataclass(frozen=True)
class LabelledObject:
    """The label of one visible object.

    Attributes:
        cls: class name (:data:`CLASSES`); kind: the prop kind it came from; slot: placement index.
        box: (x0, y0, x1, y1) pixel box of its visible pixels (x1, y1 exclusive), image coordinates.
        visible_px: visible pixels; occlusion: 1 - visible / visible-when-alone (NaN if not computed).
        truncated: the box touches the image border.
        distance_m: horizontal distance from the camera to the object's reference point.
    """

    cls: str
    kind: str
    slot: int
    box: tuple[int, int, int, int]
    visible_px: int
    occlusion: float
    truncated: bool
    distance_m: float


@dataclass(frozen=True)
class CnnFrame:
    """A rendered frame: the camera image and its labels. ``capture`` is the laser capture
    (depth, segmentation, exact truth) for the laser experiments."""

    rgb: np.ndarray
    objects: tuple[LabelledObject, ...]
    config: FrameConfig
    capture: object = field(repr=False, default=None)


def low_res_rig(robot: str, width: int, height: int) -> LaserRig:
    """The robot's laser rig with its camera at ``width`` x ``height`` (same field of view)."""
    rig = load_rig(robot)
    return replace(rig, intrinsics=CameraIntrinsics.from_fovy(width, height, rig.intrinsics.fovy_rad))


def _yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _add_textures(spec: mujoco.MjSpec) -> None:
    T = mujoco.mjtTexture.mjTEXTURE_2D
    B = mujoco.mjtBuiltin
    spec.add_texture(name="tex_checker", type=T, builtin=B.mjBUILTIN_CHECKER, rgb1=[1, 1, 1], rgb2=[0.5, 0.5, 0.5],
                     width=64, height=64)
    spec.add_texture(name="tex_dots", type=T, builtin=B.mjBUILTIN_FLAT, rgb1=[1, 1, 1], rgb2=[1, 1, 1],
                     mark=mujoco.mjtMark.mjMARK_RANDOM, random=0.25, markrgb=[0.35, 0.35, 0.35], width=64, height=64)
    spec.add_texture(name="tex_gradient", type=T, builtin=B.mjBUILTIN_GRADIENT, rgb1=[1, 1, 1], rgb2=[0.45, 0.45, 0.45],
                     width=64, height=64)


class PoolScene:
    """The compiled pool scene and one renderer for it (see the module docstring).

    Args:
        width, height: image size of the rendered frames.
        robot: rig whose lasers and camera are used until a frame names another.
    """

    def __init__(self, width: int, height: int, robot: str = "wheelchair"):
        self.width, self.height = int(width), int(height)
        self.rigs = {r: low_res_rig(r, self.width, self.height) for r in ("wheelchair", "mecanum_robot")}
        obstacles, self._slot_names = [], []
        for kind, n in SLOTS.items():
            for j in range(n):
                name = f"{kind}{j}"
                self._slot_names.append((kind, name))
                if kind in ("stairs",):
                    continue
                okind = "box" if kind == "mat" else kind
                obstacles.append(ObstacleSpec(kind=okind, x_m=0.0, y_m=0.0, size_m=_TEMPLATE[kind],
                                              lean_deg=20.0 if kind == "sloped_wall" else 0.0))
        # Obstacles are named obstacle{k} in pool order (as build_laser_scene does).
        scene = self._build(robot, obstacles)
        self.scene: LaserScene = scene
        m = scene.model
        self._tex = {"flat": -1, "checker": m.texture("tex_checker").id, "dots": m.texture("tex_dots").id,
                     "gradient": m.texture("tex_gradient").id}
        self._cam = m.camera("laser_cam").id
        # Per slot: geom ids, their template pos/quat/size/rbound/aabb, and the body (robot slots).
        self._slots: dict[str, dict] = {}
        k = 0
        for kind, name in self._slot_names:
            prefix = "stairs" if kind == "stairs" else f"obstacle{k}"
            if kind != "stairs":
                k += 1
            gids = [g for g in range(m.ngeom) if (m.geom(g).name or "") == prefix
                    or (m.geom(g).name or "").startswith(prefix + "_")]
            body = None
            if kind == "two_wheel_robot":
                body = m.body(f"{prefix}_body").id
            self._slots[name] = {
                "kind": kind, "geoms": np.array(gids, dtype=np.int32), "body": body,
                "pos": m.geom_pos[gids].copy(), "quat": m.geom_quat[gids].copy(), "size": m.geom_size[gids].copy(),
                "rbound": m.geom_rbound[gids].copy(), "aabb": m.geom_aabb[gids].copy(),
                "type": m.geom_type[gids].copy(), "mat": m.geom_matid[gids].copy(),
                "dark": np.array(["_sole" in m.geom(g).name or "_wheel" in m.geom(g).name for g in gids]),
            }
        self._floor_mat = m.geom_matid[m.geom("floor").id]
        for s in self._slots.values():
            m.mat_texuniform[s["mat"]] = 1
            m.mat_texrepeat[s["mat"]] = (6.0, 6.0)
        m.mat_texuniform[self._floor_mat] = 1
        m.mat_texrepeat[self._floor_mat] = (2.0, 2.0)
        self.renderer = Renderer(m, self.width, self.height)

    def _build(self, robot: str, obstacles: list) -> LaserScene:
        """Compose the pool like :func:`sim.laser_scene.build_laser_scene` (which has no hook for
        the textures), camera pose set per frame."""
        rig = self.rigs[robot]
        spec = props.new_spec("cnn_pool", self.width, self.height, extent=5.0)
        props.add_floor(spec, (0.45, 0.45, 0.47))
        props.apply_lighting(spec, "bright_indoor")
        _add_textures(spec)
        obst = [props.add_obstacle(spec, f"obstacle{k}", o) for k, o in enumerate(obstacles)]
        st = [props.add_stairs(spec, "stairs", _STAIR_TEMPLATE, np.zeros(3))]
        intr = rig.intrinsics
        spec.worldbody.add_camera(name="laser_cam", pos=[0, 0, 1], quat=[1, 0, 0, 0], fovy=math.degrees(intr.fovy_rad),
                                  resolution=[intr.width, intr.height])
        model = spec.compile()
        data = mujoco.MjData(model)
        return LaserScene(model, data, spec, rig, np.eye(4), "bright_indoor", obst, st, [])

    def close(self) -> None:
        self.renderer.close()

    def __enter__(self) -> "PoolScene":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---------------------------------------------------------------------------------------
    def _park_all(self) -> None:
        m = self.scene.model
        for s in self._slots.values():
            if s["body"] is not None:
                m.body_pos[s["body"]] = _PARK
            else:
                m.geom_pos[s["geoms"]] = s["pos"] + _PARK

    def _place(self, name: str, p: Placement) -> None:
        m = self.scene.model
        s = self._slots[name]
        S = np.asarray(p.scale, dtype=np.float64)
        if s["kind"] in _UNIFORM:
            S = np.full(3, float(np.cbrt(np.prod(S))))
        su = float(np.cbrt(np.prod(S)))
        c, sn = math.cos(p.yaw_rad), math.sin(p.yaw_rad)
        R = np.array([[c, -sn, 0], [sn, c, 0], [0, 0, 1]])
        qy = _yaw_quat(p.yaw_rad)
        g = s["geoms"]
        pos = s["pos"] * S
        is_box = s["type"] == int(mujoco.mjtGeom.mjGEOM_BOX)
        size = np.where(is_box[:, None], s["size"] * S, s["size"] * su)
        if s["body"] is not None:
            m.body_pos[s["body"]] = (p.x_m, p.y_m, 0.0)
            m.body_quat[s["body"]] = qy
            m.geom_pos[g] = pos
            m.geom_quat[g] = s["quat"]
        else:
            m.geom_pos[g] = pos @ R.T + np.array([p.x_m, p.y_m, 0.0])
            q = np.empty(4)
            for i, gi in enumerate(g):
                mujoco.mju_mulQuat(q, qy, s["quat"][i])
                m.geom_quat[gi] = q
        m.geom_size[g] = size
        m.geom_rbound[g] = s["rbound"] * float(S.max())
        aabb = s["aabb"].copy()
        aabb[:, :3] *= S
        aabb[:, 3:] = np.where(is_box[:, None], aabb[:, 3:] * S, aabb[:, 3:] * float(S.max()))
        m.geom_aabb[g] = aabb
        # Stairs: steps beyond the count are parked.
        if s["kind"] == "stairs":
            for i, gi in enumerate(g):
                step = int((m.geom(gi).name or "").rsplit("step", 1)[-1] or 0)
                if step > p.steps:
                    m.geom_pos[gi] = _PARK
        dark = np.array([0.08, 0.08, 0.08, 1.0])
        tex = self._tex[p.texture]
        for i, mid in enumerate(s["mat"]):
            if mid < 0:
                continue
            m.mat_rgba[mid] = dark if s["dark"][i] else (*p.colour, 1.0)
            m.mat_texid[mid, int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = -1 if s["dark"][i] else tex

    def _apply(self, cfg: FrameConfig, only: int | None = None) -> dict[int, str]:
        """Write the frame's placements (or only placement ``only``) into the model."""
        self._park_all()
        used: dict[str, int] = {}
        slot_of: dict[int, str] = {}
        for i, p in enumerate(cfg.placements):
            j = used.get(p.kind, 0)
            if j >= SLOTS[p.kind]:
                raise WheelsimError(f"FrameConfig: more than {SLOTS[p.kind]} objects of kind {p.kind!r}")
            used[p.kind] = j + 1
            slot_of[i] = f"{p.kind}{j}"
            if only is None or only == i:
                self._place(slot_of[i], p)
        return slot_of

    def _setup(self, cfg: FrameConfig) -> None:
        sc, m = self.scene, self.scene.model
        if cfg.lighting not in props.LIGHTING:
            raise WheelsimError(f"FrameConfig.lighting: expected one of {', '.join(props.LIGHTING)}")
        if cfg.robot not in self.rigs:
            raise WheelsimError(f"FrameConfig.robot: expected wheelchair or mecanum_robot, got {cfg.robot!r}")
        pr = props.LIGHTING[cfg.lighting]
        gk = float(cfg.light_gain)
        m.vis.headlight.ambient[:] = pr["head"][0] * gk
        m.vis.headlight.diffuse[:] = pr["head"][1] * gk
        d, diff, amb = pr["lights"][0]
        d = np.asarray(d, dtype=np.float64)
        m.light_dir[0] = d / np.linalg.norm(d)
        m.light_diffuse[0] = diff * gk
        m.light_ambient[0] = amb * gk
        m.mat_rgba[self._floor_mat] = (*cfg.floor_rgb, 1.0)
        m.mat_texid[self._floor_mat, int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = self._tex[cfg.floor_texture]
        rig = self.rigs[cfg.robot]
        T = rig.T_base_cam.copy()
        cp, sp = math.cos(cfg.cam_dpitch_rad), math.sin(cfg.cam_dpitch_rad)
        Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
        T[:3, :3] = Ry @ T[:3, :3]
        T[2, 3] += cfg.cam_dz_m
        sc.rig = replace(rig, T_base_cam=T)
        sc.lighting = cfg.lighting
        q = np.zeros(4)
        mujoco.mju_mat2Quat(q, (T[:3, :3] @ R_MJCAM_OPTICAL).reshape(-1))
        m.cam_pos[self._cam] = T[:3, 3]
        m.cam_quat[self._cam] = q

    def render(self, cfg: FrameConfig, rng: np.random.Generator, occlusion: bool = False, min_px: int = 12,
               truth_rays: int = 0) -> CnnFrame:
        """Render one frame and label every object with at least ``min_px`` visible pixels.

        Args:
            cfg: the frame's configuration.
            rng: camera noise and speckle draws.
            occlusion: also render each object alone to measure how much of it is hidden.
            min_px: fewest visible pixels for a label.
            truth_rays: rays per laser fan for the exact laser truth (0 = none).
        """
        self._setup(cfg)
        sc = self.scene
        slot_of = self._apply(cfg)
        mujoco.mj_forward(sc.model, sc.data)
        cap = capture(sc, self.renderer, rng, LaserCamera(noise=cfg.noise), emitters=tuple(cfg.emitters),
                      truth_rays=truth_rays)
        seg = cap.segmentation
        cam_xy = sc.rig.T_base_cam[:2, 3]
        objs = []
        for i, p in enumerate(cfg.placements):
            if p.kind == "mat":
                continue
            mask = np.isin(seg, self._slots[slot_of[i]]["geoms"])
            n = int(mask.sum())
            if n < min_px:
                continue
            rows = np.flatnonzero(mask.any(axis=1))
            cols = np.flatnonzero(mask.any(axis=0))
            box = (int(cols[0]), int(rows[0]), int(cols[-1]) + 1, int(rows[-1]) + 1)
            trunc = box[0] == 0 or box[1] == 0 or box[2] == self.width or box[3] == self.height
            objs.append([KIND_CLASS[p.kind], p.kind, i, box, n, math.nan, trunc,
                         float(math.hypot(p.x_m - cam_xy[0], p.y_m - cam_xy[1]))])
        if occlusion and len(cfg.placements) > 1:
            for o in objs:
                self._apply(cfg, only=o[2])
                mujoco.mj_forward(sc.model, sc.data)
                alone = int(np.isin(self.renderer.segmentation(sc.data, sc.camera),
                                    self._slots[slot_of[o[2]]]["geoms"]).sum())
                o[5] = float(max(0.0, 1.0 - o[4] / max(alone, 1)))
            self._apply(cfg)
            mujoco.mj_forward(sc.model, sc.data)
        elif occlusion:
            for o in objs:
                o[5] = 0.0
        return CnnFrame(cap.image.rgb, tuple(LabelledObject(*o) for o in objs), cfg, cap)

    def slot_geoms(self, cfg: FrameConfig, index: int) -> np.ndarray:
        """Geom ids of placement ``index`` of ``cfg`` (for truth look-ups in laser captures)."""
        return self._slots[self._apply(cfg)[index]]["geoms"]
