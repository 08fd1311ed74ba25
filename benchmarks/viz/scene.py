"""The static scene, from a :class:`core.scene_geometry.SceneGeometry` record (no simulator state)."""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from benchmarks.viz.convert import closed, hfield_mesh, packed_rgba, quats_xyzw, transform
from benchmarks.viz.schema import CHAIR, SCENE_BODIES, SCENE_GEOMS, TRUTH, TRUTH_RAMPS, VISUAL_GROUP, WORLD
from core.frame import invert_transform
from core.scene_geometry import WORLD as FIXED
from core.scene_geometry import GeomRecord, SceneGeometry


def log_geoms(rec: rr.RecordingStream, entity: str, geoms: list[GeomRecord], T_ref_world: np.ndarray,
              static: bool = True, hfields: bool = True) -> int:
    """Log geoms in the frame ``ref`` under ``entity``; returns the number logged.

    Boxes, cylinders, capsules and spheres/ellipsoids are batched per type; meshes and (with
    ``hfields``) height fields are one Mesh3D entity each (``meshes/<geom>``, ``hfields/<geom>``);
    planes are left out.
    """
    geoms = [g for g in geoms if g.type != "plane" and (hfields or g.type != "hfield")]
    if not geoms:
        return 0
    T = np.asarray(T_ref_world, dtype=np.float64)
    G = np.einsum("ij,njk->nik", T, np.array([g.T_world_geom for g in geoms]))  # (n, 4, 4) T_ref_geom
    R, p = G[:, :3, :3], G[:, :3, 3]
    size = np.array([g.size for g in geoms])
    col = packed_rgba(np.array([g.rgba for g in geoms]))
    typ = np.array([g.type for g in geoms])
    n = 0
    for k in np.flatnonzero((typ == "mesh") | (typ == "hfield")):
        g = geoms[k]
        if g.type == "mesh":
            V, F, part = g.mesh_vertices.astype(np.float64), g.mesh_faces.astype(np.uint32), "meshes"
        else:
            (V, F), part = hfield_mesh(g.hfield_size, g.hfield_heights), "hfields"
        rr.log(f"{entity}/{part}/{rr.escape_entity_path_part(g.name)}",
               rr.Mesh3D(vertex_positions=V @ R[k].T + p[k], triangle_indices=F, albedo_factor=int(col[k])),
               static=static, recording=rec)
        n += 1
    sel = typ == "box"
    if sel.any():
        rr.log(f"{entity}/boxes", rr.Boxes3D(half_sizes=size[sel], centers=p[sel], quaternions=quats_xyzw(R[sel]),
                                             colors=col[sel], fill_mode="solid"), static=static, recording=rec)
        n += int(sel.sum())
    sel = typ == "cylinder"
    if sel.any():
        rr.log(f"{entity}/cylinders", rr.Cylinders3D(lengths=2 * size[sel, 1], radii=size[sel, 0], centers=p[sel],
                                                     quaternions=quats_xyzw(R[sel]), colors=col[sel],
                                                     fill_mode="solid"), static=static, recording=rec)
        n += int(sel.sum())
    sel = typ == "capsule"
    if sel.any():
        # Rerun's capsule runs from its translation along its +z; MuJoCo's is centred on its position.
        rr.log(f"{entity}/capsules", rr.Capsules3D(lengths=2 * size[sel, 1], radii=size[sel, 0],
                                                   translations=p[sel] - R[sel][:, :, 2] * size[sel, 1:2],
                                                   quaternions=quats_xyzw(R[sel]), colors=col[sel],
                                                   fill_mode="solid"), static=static, recording=rec)
        n += int(sel.sum())
    sel = (typ == "sphere") | (typ == "ellipsoid")
    if sel.any():
        hs = np.where((typ[sel] == "sphere")[:, None], size[sel, :1], size[sel])
        rr.log(f"{entity}/spheres", rr.Ellipsoids3D(half_sizes=hs, centers=p[sel], quaternions=quats_xyzw(R[sel]),
                                                    colors=col[sel], fill_mode="solid"), static=static, recording=rec)
        n += int(sel.sum())
    return n


def body_entity(name: str) -> str:
    """Entity path of a moving body's frame."""
    return f"{SCENE_BODIES}/{rr.escape_entity_path_part(name)}"


def log_scene(rec: rr.RecordingStream, geometry: SceneGeometry, hfields: bool = True) -> dict[str, str]:
    """Log the scene once (static): world-fixed geoms, moving props (body frame), the robot's visual
    geoms and footprint (base frame); height fields only with ``hfields``. Returns {body name:
    entity} of the moving props."""
    rr.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=rec)
    by_body: dict[str, list[GeomRecord]] = {}
    for g in geometry.geoms:
        by_body.setdefault(g.body, []).append(g)
    log_geoms(rec, SCENE_GEOMS, by_body.get(FIXED, []), np.eye(4), hfields=hfields)
    moving = {}
    for b in geometry.bodies:
        geoms = by_body.get(b.name, [])
        T_body_world = invert_transform(b.T_world_body)
        if b.name == geometry.robot_body:
            log_geoms(rec, CHAIR + "/geoms", [g for g in geoms if g.group == VISUAL_GROUP], T_body_world,
                      hfields=hfields)
        elif b.moving:
            moving[b.name] = body_entity(b.name)
            log_geoms(rec, moving[b.name] + "/geoms", geoms, T_body_world, hfields=hfields)
        else:  # a welded body that does not move: its geoms are world-fixed in effect
            log_geoms(rec, body_entity(b.name) + "/geoms", geoms, T_body_world, hfields=hfields)
            rr.log(body_entity(b.name), transform(b.T_world_body), static=True, recording=rec)
    fp = geometry.robot_footprint_xy
    if len(fp):
        rr.log(CHAIR + "/footprint", rr.LineStrips3D([closed(np.c_[fp, np.full(len(fp), 0.01)])],
                                                     colors=[(255, 255, 255)], radii=0.01, labels=["footprint"]),
               static=True, recording=rec)
    return moving


def log_truth_ramps(rec: rr.RecordingStream, ramps_world) -> None:
    """Ground-truth ramp polygons and near edges (world frame), static. ``ramps_world``: records with
    ``corners`` (4, 3) [FL, FR, NR, NL], ``kind``, ``slope`` (rad) and ``width`` (m)."""
    ramps = list(ramps_world)
    if not ramps:
        return
    rr.log(TRUTH_RAMPS, rr.LineStrips3D(
        [closed(r.corners) for r in ramps], colors=[TRUTH] * len(ramps), radii=0.012,
        labels=[f"truth {r.kind}: {math.degrees(r.slope):.1f} deg, {r.width:.2f} m" for r in ramps]),
        static=True, recording=rec)
    rr.log(TRUTH_RAMPS + "/near_edge", rr.LineStrips3D([np.asarray(r.corners)[[3, 2]] for r in ramps],
                                                       colors=[TRUTH], radii=0.02), static=True, recording=rec)
