"""Translate a compiled MuJoCo scene into the simulator-free records of :mod:`core.scene_geometry`.

:func:`scene_geometry` once per scenario (the static scene), :func:`body_poses` per frame (the moving
props). Consumers such as the Rerun sink (``benchmarks/viz``) draw from these records and never
touch ``MjModel``/``MjData``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from core.frame import invert_transform
from core.scene_geometry import WORLD, BodyPoses, BodyRecord, GeomRecord, SceneGeometry
from sim.scene import CAMERA

_TYPE_NAMES = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane", int(mujoco.mjtGeom.mjGEOM_HFIELD): "hfield",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere", int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid", int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_MESH): "mesh",
}
#: MuJoCo geom group of the robot models' collision geoms (their footprint).
COLLISION_GROUP = 3


def _subtree(model: mujoco.MjModel, root: int) -> set[int]:
    """Body ids of ``root`` and everything below it."""
    out = {root}
    for b in range(root + 1, model.nbody):  # MuJoCo numbers children after their parents
        if int(model.body_parentid[b]) in out:
            out.add(b)
    return out


def _body_T(data: mujoco.MjData, body: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = data.xmat[body].reshape(3, 3)
    T[:3, 3] = data.xpos[body]
    return T


def _geom_record(model: mujoco.MjModel, g: int, T_world_geom: np.ndarray, rgba: np.ndarray, body: str) -> GeomRecord:
    typ = _TYPE_NAMES.get(int(model.geom_type[g]))
    if typ is None:  # pragma: no cover - sdf and future types: not produced by wheelsim's models
        raise ValueError(f"geom {g}: type {int(model.geom_type[g])} has no record")
    kw = {}
    if typ == "mesh":
        mid = int(model.geom_dataid[g])
        va, vn = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
        fa, fn = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
        kw = {"mesh_vertices": model.mesh_vert[va:va + vn], "mesh_faces": model.mesh_face[fa:fa + fn]}
    elif typ == "hfield":
        hid = int(model.geom_dataid[g])
        nrow, ncol, adr = int(model.hfield_nrow[hid]), int(model.hfield_ncol[hid]), int(model.hfield_adr[hid])
        kw = {"hfield_size": model.hfield_size[hid],
              "hfield_heights": model.hfield_data[adr:adr + nrow * ncol].reshape(nrow, ncol)}
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
    return GeomRecord(name=name, type=typ, size=model.geom_size[g], T_world_geom=T_world_geom, rgba=rgba,
                      group=int(model.geom_group[g]), body=body, **kw)


def _footprint(model: mujoco.MjModel, data: mujoco.MjData, robot: set[int], base: int) -> np.ndarray:
    """(4, 2) xy corners (front-left, front-right, rear-right, rear-left) of the robot's footprint in
    its base frame: the bounding box of its collision geoms' (group 3) bounding boxes (a few cm larger
    than models/wheelchair/README.md's collision footprint, x -0.427..0.55, y +-0.333)."""
    g = np.flatnonzero(np.isin(model.geom_bodyid, sorted(robot)) & (model.geom_group == COLLISION_GROUP))
    if not len(g):
        return np.zeros((0, 2))
    T = invert_transform(_body_T(data, base))
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    local = model.geom_aabb[g][:, None, :3] + signs[None] * model.geom_aabb[g][:, None, 3:]  # (n, 8, 3) geom frame
    world = np.einsum("nij,nkj->nki", data.geom_xmat[g].reshape(-1, 3, 3), local) + data.geom_xpos[g][:, None]
    P = (world.reshape(-1, 3) @ T[:3, :3].T + T[:3, 3])[:, :2]
    (x0, y0), (x1, y1) = P.min(axis=0), P.max(axis=0)
    return np.array([[x1, y1], [x1, y0], [x0, y0], [x0, y1]])


def scene_geometry(scene, camera: str = CAMERA) -> SceneGeometry:
    """The static scene of a :class:`sim.scene.Scene` as a :class:`SceneGeometry`.

    Args:
        scene: the built scene (``model``, ``data``, ``chair_body``: the robot's base body id, 0 or
            less for none).
        camera: name of the scenario's camera.

    Poses are read from ``scene.data`` as it is (``build_scene`` leaves it forwarded); nothing in the
    scene is changed. Geoms of the robot's subtree (wheels and rollers included) move with its base
    body; other geoms move with the body they are welded to, or are fixed (``body == "world"``).
    """
    m, d = scene.model, scene.data
    base = int(getattr(scene, "chair_body", -1))
    robot = _subtree(m, base) if base > 0 else set()
    base_name = m.body(base).name if base > 0 else ""
    # Vectorised per-geom values (this runs once per scenario, for ~140 geoms).
    T = np.zeros((m.ngeom, 4, 4))
    T[:, :3, :3] = d.geom_xmat.reshape(-1, 3, 3)
    T[:, :3, 3] = d.geom_xpos
    T[:, 3, 3] = 1.0
    mat = m.geom_matid
    rgba = np.clip(np.where((mat >= 0)[:, None], m.mat_rgba[np.maximum(mat, 0)], m.geom_rgba), 0.0, 1.0)
    owner = np.where(np.isin(m.geom_bodyid, sorted(robot)), base, m.body_weldid[m.geom_bodyid])  # 0: the world
    names = {int(b): m.body(int(b)).name for b in np.unique(owner) if b}
    names[0] = WORLD
    geoms = [_geom_record(m, g, T[g], rgba[g], names[int(owner[g])]) for g in range(m.ngeom)]
    bodies = {b: BodyRecord(name=n, T_world_body=_body_T(d, b), moving=b != base) for b, n in names.items() if b}
    if base > 0 and base not in bodies:
        bodies[base] = BodyRecord(name=base_name, T_world_body=_body_T(d, base), moving=False)
    return SceneGeometry(geoms=tuple(geoms), camera=camera, bodies=tuple(bodies[k] for k in sorted(bodies)),
                         robot_body=base_name,
                         robot_footprint_xy=_footprint(m, d, robot, base) if base > 0 else np.zeros((0, 2)))


def body_poses(scene, geometry: SceneGeometry) -> BodyPoses:
    """Current poses (from ``scene.data``) of the moving bodies of ``geometry``."""
    names = tuple(b.name for b in geometry.bodies if b.moving)
    m, d = scene.model, scene.data
    return BodyPoses(names=names, T_world_body=np.array([_body_T(d, m.body(n).id) for n in names]).reshape(-1, 4, 4))
