"""The static scene as a record: what a viewer or an exporter needs to draw it, without the simulator.

``sim.scene_geometry.scene_geometry(scene)`` translates a compiled MuJoCo scene into a
:class:`SceneGeometry` once per scenario; ``sim.scene_geometry.body_poses(scene, geometry)`` gives the
per-frame poses of the bodies that move (a :class:`BodyPoses`, carried in
``FrameRecord.extras[BODY_POSES]``). Consumers (``benchmarks/viz``) read these records only.

Frames: world z up, metres. A geom's pose ``T_world_geom`` is taken at the state the record was
made in (the scene as built, before any frame); a geom attached to a moving body (``body`` not
``"world"``) keeps its pose relative to that body, ``inv(T_world_body) @ T_world_geom``, with the
body's reference pose from :attr:`SceneGeometry.bodies`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from core.errors import WheelsimError

#: Geom types, with MuJoCo's meaning of ``size``: plane (half x, half y, grid spacing), sphere
#: (radius, -, -), capsule and cylinder (radius, half length along z, -), ellipsoid (semi-axes), box
#: (half sizes), mesh (unused: the vertices say it), hfield (unused: ``hfield_size`` says it).
GEOM_TYPES = ("plane", "hfield", "sphere", "capsule", "ellipsoid", "cylinder", "box", "mesh")
#: ``GeomRecord.body`` of geoms fixed in the world.
WORLD = "world"
#: Key of :class:`BodyPoses` in ``benchmarks.sinks.FrameRecord.extras``.
BODY_POSES = "body_poses"


def _pose(value, what: str) -> np.ndarray:
    T = np.array(value, dtype=np.float64)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise WheelsimError(f"{what}: expected a finite (4, 4) homogeneous transform, got shape {T.shape}")
    return T


def _vec(value, n: int, what: str) -> np.ndarray:
    v = np.array(value, dtype=np.float64).reshape(-1)
    if v.shape != (n,) or not np.isfinite(v).all():
        raise WheelsimError(f"{what}: expected {n} finite numbers, got {np.shape(value)}")
    return v


def _freeze(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class GeomRecord:
    """One geom of the scene.

    Attributes:
        name: the geom's name (unique within a :class:`SceneGeometry`; unnamed geoms get ``geom<id>``).
        type: one of :data:`GEOM_TYPES`.
        size: (3,) float64, metres, MuJoCo's meaning per type (see :data:`GEOM_TYPES`).
        T_world_geom: (4, 4) float64, the geom frame in the world at the record's reference state.
        rgba: (4,) float64 in 0..1 (the material's colour where the geom has a material).
        group: MuJoCo visibility group (the models use 2 for visual, 3 for collision geoms).
        body: name of the rigid body the geom moves with (the robot's base for every robot geom),
            or :data:`WORLD` when it is fixed in the world.
        mesh_vertices: (V, 3) float32 vertices in the geom frame (type ``mesh`` only), else None.
        mesh_faces: (F, 3) int32 vertex indices of the triangles (type ``mesh`` only), else None.
        hfield_size: (4,) float64 (radius x, radius y, elevation z, base z) in metres (type
            ``hfield`` only), else None.
        hfield_heights: (nrow, ncol) float32 elevations in 0..1, scaled by ``hfield_size[2]``; row i
            runs along the geom's y, column j along its x (type ``hfield`` only), else None.
    """

    name: str
    type: str
    size: np.ndarray
    T_world_geom: np.ndarray
    rgba: np.ndarray
    group: int = 0
    body: str = WORLD
    mesh_vertices: np.ndarray | None = None
    mesh_faces: np.ndarray | None = None
    hfield_size: np.ndarray | None = None
    hfield_heights: np.ndarray | None = None

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        if not isinstance(self.name, str) or not self.name:
            raise WheelsimError(f"GeomRecord.name: expected a non-empty string, got {self.name!r}")
        what = f"GeomRecord {self.name!r}"
        if self.type not in GEOM_TYPES:
            raise WheelsimError(f"{what}.type: expected one of {', '.join(GEOM_TYPES)}, got {self.type!r}")
        size, T, rgba = (np.array(v, dtype=np.float64) for v in (self.size, self.T_world_geom, self.rgba))
        # One finiteness test for the three (this runs for every geom of every scene).
        if size.shape != (3,) or T.shape != (4, 4) or rgba.shape != (4,) or not (
                np.isfinite(size).all() and np.isfinite(T).all() and np.isfinite(rgba).all()):
            raise WheelsimError(f"{what}: expected finite size (3,), T_world_geom (4, 4) and rgba (4,); got shapes "
                                f"{size.shape}, {T.shape}, {rgba.shape}")
        if rgba.min() < 0 or rgba.max() > 1:
            raise WheelsimError(f"{what}.rgba: expected values in 0..1, got {rgba.tolist()}")
        for k, v in (("size", size), ("T_world_geom", T), ("rgba", rgba)):
            set_(k, _freeze(v))
        set_("group", int(self.group))
        if not isinstance(self.body, str) or not self.body:
            raise WheelsimError(f"{what}.body: expected a body name or {WORLD!r}, got {self.body!r}")
        is_mesh, is_hf = self.type == "mesh", self.type == "hfield"
        if is_mesh != (self.mesh_vertices is not None) or is_mesh != (self.mesh_faces is not None):
            raise WheelsimError(f"{what}: mesh_vertices and mesh_faces are required for a mesh and only for one")
        if is_hf != (self.hfield_size is not None) or is_hf != (self.hfield_heights is not None):
            raise WheelsimError(f"{what}: hfield_size and hfield_heights are required for an hfield and only for one")
        if is_mesh:
            V = np.array(self.mesh_vertices, dtype=np.float32)
            F = np.array(self.mesh_faces, dtype=np.int64)
            if V.ndim != 2 or V.shape[1] != 3 or not len(V) or not np.isfinite(V).all():
                raise WheelsimError(f"{what}.mesh_vertices: expected finite (V, 3) vertices, got shape {V.shape}")
            if F.ndim != 2 or F.shape[1] != 3 or (F.size and (F.min() < 0 or F.max() >= len(V))):
                raise WheelsimError(f"{what}.mesh_faces: expected (F, 3) indices into {len(V)} vertices")
            set_("mesh_vertices", _freeze(V))
            set_("mesh_faces", _freeze(F.astype(np.int32)))
        if is_hf:
            set_("hfield_size", _freeze(_vec(self.hfield_size, 4, f"{what}.hfield_size")))
            H = np.array(self.hfield_heights, dtype=np.float32)
            if H.ndim != 2 or min(H.shape) < 2 or not np.isfinite(H).all():
                raise WheelsimError(f"{what}.hfield_heights: expected finite (nrow >= 2, ncol >= 2) elevations, "
                                    f"got shape {H.shape}")
            set_("hfield_heights", _freeze(H))

    def local_aabb(self) -> tuple[np.ndarray, np.ndarray]:
        """(centre, half sizes), each (3,), of the geom's axis-aligned box in its own frame (metres).

        Planes are unbounded: their half z is 0 and their x/y half sizes are ``size[:2]``.
        """
        s = self.size
        if self.type == "mesh":
            lo, hi = self.mesh_vertices.min(axis=0).astype(np.float64), self.mesh_vertices.max(axis=0).astype(np.float64)
            return (lo + hi) / 2, (hi - lo) / 2
        if self.type == "hfield":
            rx, ry, ez, bz = self.hfield_size
            return np.array([0.0, 0.0, (ez - bz) / 2]), np.array([rx, ry, (ez + bz) / 2])
        half = {"sphere": [s[0]] * 3, "ellipsoid": s, "box": s, "cylinder": [s[0], s[0], s[1]],
                "capsule": [s[0], s[0], s[1] + s[0]], "plane": [s[0], s[1], 0.0]}[self.type]
        return np.zeros(3), np.asarray(half, dtype=np.float64)

    def to_dict(self) -> dict:
        out = {"name": self.name, "type": self.type, "size": self.size.tolist(), "T_world_geom": self.T_world_geom.tolist(),
               "rgba": self.rgba.tolist(), "group": self.group, "body": self.body}
        for k in ("mesh_vertices", "mesh_faces", "hfield_size", "hfield_heights"):
            v = getattr(self, k)
            out[k] = None if v is None else v.tolist()
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "GeomRecord":
        return cls(**d)


@dataclass(frozen=True, eq=False)
class BodyRecord:
    """A rigid body that geoms are attached to (the robot's base, a moving prop).

    Attributes:
        name: the body's name.
        T_world_body: (4, 4) float64, its pose at the record's reference state.
        moving: whether it moves during a scenario (its per-frame pose comes as :class:`BodyPoses`;
            the robot's base pose comes with each frame's truth instead).
    """

    name: str
    T_world_body: np.ndarray
    moving: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name or self.name == WORLD:
            raise WheelsimError(f"BodyRecord.name: expected a body name other than {WORLD!r}, got {self.name!r}")
        object.__setattr__(self, "T_world_body", _freeze(_pose(self.T_world_body, f"BodyRecord {self.name!r}.T_world_body")))
        object.__setattr__(self, "moving", bool(self.moving))

    def to_dict(self) -> dict:
        return {"name": self.name, "T_world_body": self.T_world_body.tolist(), "moving": self.moving}


@dataclass(frozen=True, eq=False)
class SceneGeometry:
    """The static scene of one scenario.

    Attributes:
        geoms: every geom, floor plane included (consumers choose what to draw).
        camera: name of the camera whose frames the scenario produces (e.g. ``chair/rgbd_cam``).
        bodies: the bodies named by the geoms' ``body`` (all but :data:`WORLD`).
        robot_body: name of the robot's base body (its pose per frame is ``FrameTruth.T_world_base``),
            or ``""`` when the scene has no robot.
        robot_footprint_xy: (4, 2) float64 corners (x, y) of the robot's footprint in its base frame
            (x forward, y left; metres; order front-left, front-right, rear-right, rear-left), the
            xy bounding box of its collision geoms; (0, 2) when unknown.
    """

    geoms: tuple[GeomRecord, ...]
    camera: str
    bodies: tuple[BodyRecord, ...] = ()
    robot_body: str = ""
    robot_footprint_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def __post_init__(self) -> None:
        object.__setattr__(self, "geoms", tuple(self.geoms))
        object.__setattr__(self, "bodies", tuple(self.bodies))
        for g in self.geoms:
            if not isinstance(g, GeomRecord):
                raise WheelsimError(f"SceneGeometry.geoms: expected GeomRecord items, got {type(g).__name__}")
        names = [g.name for g in self.geoms]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise WheelsimError(f"SceneGeometry.geoms: geom names must be unique; repeated: {', '.join(dup[:5])}")
        known = {b.name for b in self.bodies}
        missing = sorted({g.body for g in self.geoms if g.body != WORLD} - known)
        if missing:
            raise WheelsimError(f"SceneGeometry.bodies: no BodyRecord for {', '.join(missing)} (named by geoms)")
        if self.robot_body and self.robot_body not in known:
            raise WheelsimError(f"SceneGeometry.robot_body: {self.robot_body!r} is not one of the bodies")
        fp = np.array(self.robot_footprint_xy, dtype=np.float64).reshape(-1, 2)
        if len(fp) not in (0, 4) or not np.isfinite(fp).all():
            raise WheelsimError(f"SceneGeometry.robot_footprint_xy: expected (4, 2) finite corners or none, "
                                f"got shape {np.shape(self.robot_footprint_xy)}")
        object.__setattr__(self, "robot_footprint_xy", _freeze(fp))

    def body(self, name: str) -> BodyRecord:
        """The :class:`BodyRecord` called ``name``."""
        for b in self.bodies:
            if b.name == name:
                return b
        raise WheelsimError(f"SceneGeometry: no body {name!r}; expected one of {', '.join(b.name for b in self.bodies)}")

    def to_dict(self) -> dict:
        return {"geoms": [g.to_dict() for g in self.geoms], "camera": self.camera,
                "bodies": [b.to_dict() for b in self.bodies], "robot_body": self.robot_body,
                "robot_footprint_xy": self.robot_footprint_xy.tolist()}

    @classmethod
    def from_dict(cls, d: dict) -> "SceneGeometry":
        return cls(geoms=tuple(GeomRecord.from_dict(g) for g in d["geoms"]), camera=d["camera"],
                   bodies=tuple(BodyRecord(**b) for b in d.get("bodies", ())), robot_body=d.get("robot_body", ""),
                   robot_footprint_xy=d.get("robot_footprint_xy", np.zeros((0, 2))))


@dataclass(frozen=True, eq=False)
class BodyPoses:
    """Poses of the moving bodies at one frame.

    Attributes:
        names: body names (those of :attr:`SceneGeometry.bodies` with ``moving``).
        T_world_body: (N, 4, 4) float64, each body's pose in the world.
    """

    names: tuple[str, ...]
    T_world_body: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(str(n) for n in self.names))
        T = np.array(self.T_world_body, dtype=np.float64).reshape(-1, 4, 4) if len(self.names) else np.zeros((0, 4, 4))
        if len(T) != len(self.names) or not np.isfinite(T).all():
            raise WheelsimError(f"BodyPoses.T_world_body: expected ({len(self.names)}, 4, 4) finite transforms, "
                                f"got shape {np.shape(self.T_world_body)}")
        object.__setattr__(self, "T_world_body", _freeze(T))

    def items(self) -> list[tuple[str, np.ndarray]]:
        """[(name, (4, 4) pose)] in order."""
        return list(zip(self.names, self.T_world_body))
