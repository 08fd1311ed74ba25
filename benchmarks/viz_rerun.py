"""Rerun recording of sweeps: typed run records in, ``rr.log(..., recording=rec)`` out.

This is the only module that maps wheelsim's records to Rerun. Compute code (``sim/``,
``perception/``, ``planner/``, ``benchmarks/scoring.py``, ``benchmarks/sweep.py``) never imports
rerun; the sweep imports this module lazily, only when recording is on
(``tests/unit/test_no_rerun_in_compute.py`` and ``tests/integration/test_rerun.py`` check both).

Recordings
----------
* Application id ``wheelsim``. A sweep worker writes **one recording per scenario** to its own
  ``.rrd`` file (:class:`ScenarioRecorder`: a private ``rr.RecordingStream`` with a file sink;
  headless, nothing is spawned or sent over a network). Its recording id is the file's stem
  (``<scenario id>__<shard key>``, plus ``-failures`` in failures-only mode), so re-running the same
  configuration rewrites the same recording; its recording name is the scenario id.
* :func:`merge_recordings` joins the per-scenario files, in catalogue order, plus one blueprint
  (:func:`blueprint`), into the single ``.rrd`` that ``--rerun FILE.rrd`` names, with Rerun's own
  ``rerun rrd merge`` (the CLI shipped with rerun-sdk), and reads the result back to check it.
  (Plain concatenation of ``.rrd`` files does not read back in 0.41: the footer's CRC fails.)
* Why not one recording id for the whole run: every scenario has its own frames 0..n-1 on the same
  entity paths; in one recording they would be drawn on top of each other. As separate recordings
  of one application, the viewer's recording list is the scenario selector, and the one blueprint
  (blueprints belong to an application id) lays out every scenario alike.
* ``--rerun-only failures``: only frames whose outcome is not ``tp`` are logged (``fp``,
  ``tp+fp``, ``miss``, ``tn``, ``unobservable``). A scenario with no such frame writes an empty
  (0-byte) file, which marks it done for the sweep's resume and which the merge skips. Frames that
  raised inside the sweep (outcome ``error``) have no frame to show and are not recorded.
* Resolution (:class:`RecorderOptions`, set through ``$WHEELSIM_RERUN_OPTIONS`` because the sweep
  creates recorders without options): point cloud on every 4th pixel, depth image on every 2nd,
  RGB raw (LZ4-compressed by the file sink). ``cloud_stride=1,depth_stride=1`` logs everything.

Timelines: ``frame`` (sequence: the frame index within the scenario) and ``sim_time`` (duration:
simulation seconds, ``frame / 30 Hz`` in sweeps). ``log_time`` and ``log_tick`` are disabled.

Entity paths
------------
Frames: ``world`` z up (metres); ``world/camera`` is the camera optical frame (x right, y down,
z forward); ``world/chair`` the chair base (x forward, y left, z up).

Static, logged once per recording:

==================================================  ===========================================================
``world``                                           ViewCoordinates RIGHT_HAND_Z_UP
``world/scene/geoms/boxes``                         world-fixed MuJoCo box geoms (ramps, landings, walls,
                                                    stairs, obstacles), Boxes3D; the floor plane is left out
``world/scene/geoms/cylinders``                     world-fixed cylinders, Cylinders3D
``world/scene/geoms/capsules``                      world-fixed capsules, Capsules3D
``world/scene/geoms/spheres``                       world-fixed spheres and ellipsoids, Ellipsoids3D
``world/scene/geoms/meshes/<geom>``                 world-fixed mesh geoms (ramp surfaces), Mesh3D, one each
``world/scene/bodies/<body>/geoms/boxes``           geoms of a moving prop (e.g. the two-wheeled robot) in
                                                    its body frame; likewise ``.../cylinders``,
``world/scene/bodies/<body>/geoms/cylinders``       ``.../capsules``, ``.../spheres`` and
``world/scene/bodies/<body>/geoms/capsules``        ``.../meshes/<geom>``
``world/scene/bodies/<body>/geoms/spheres``
``world/scene/bodies/<body>/geoms/meshes/<geom>``
``world/truth/ramps``                               ground-truth ramp polygons (world), LineStrips3D, one per
                                                    ramp, labelled kind, slope and width
``world/truth/ramps/near_edge``                     truth near edges (world), LineStrips3D
``world/chair/geoms/boxes``                         the chair's visual geoms (group 2) in its base frame;
``world/chair/geoms/cylinders``                     Boxes3D, Cylinders3D, Capsules3D, Ellipsoids3D, Mesh3D
``world/chair/geoms/capsules``
``world/chair/geoms/spheres``
``world/chair/geoms/meshes/<geom>``
``world/chair/footprint``                           chair footprint (base frame, z = 0.01 m), LineStrips3D: the
                                                    xy bounding box of its collision geoms' (group 3) boxes
``world/camera/image``                              Pinhole of the RGB image (intrinsics, RDF, resolution)
``world/camera/depth``                              Pinhole of the (subsampled) depth image
``scenario``                                        TextDocument: the scenario (JSON) and the recorder options
==================================================  ===========================================================

Per frame (timelines ``frame`` and ``sim_time``):

==================================================  ===========================================================
``world/chair``                                     Transform3D ``T_world_base`` (FrameTruth)
``world/camera``                                    Transform3D ``T_world_cam`` (Frame, optical frame)
``world/scene/bodies/<body>``                       Transform3D of each moving prop (from ``scene.data``)
``world/camera/image/rgb``                          Image, the RGB render (raw, or JPEG with ``jpeg_quality``)
``world/camera/image/detection``                    LineStrips2D, each detection's hull projected (green:
                                                    traversable, orange: not)
``world/camera/image/truth``                        LineStrips2D, each truth ramp's polygon projected (blue)
``world/camera/depth/image``                        DepthImage, uint16 mm (``meter=1000``, 0 = no return) of
                                                    the noisy depth the detector saw, every ``depth_stride``-th px
``world/camera/depth/clean``                        the noise-free depth render likewise (``clean_depth`` only)
``world/camera/points``                             Points3D, the cloud (camera frame) on a ``cloud_stride`` grid;
                                                    green/orange where a point lies on a detected ramp (within
                                                    ``inlier_tol_m`` of its plane and inside its hull;
                                                    traversable/not), else coloured by height above the floor
                                                    (blue 0 m to yellow 1 m)
``world/camera/detection/hull``                     LineStrips3D, closed corner rectangle per detection, labelled
                                                    slope, width and verdict
``world/camera/detection/corners``                  Points3D, per detection FL, FR, NR, NL and the edge centres
                                                    c_n, c_f (labelled)
``world/camera/detection/edges``                    LineStrips3D, per detection the near edge (h_n), far edge
                                                    (h_f), left and right edge centre lines
``world/camera/detection/start_pose``               Points3D, the safe start position (first paper's Fig. 2)
``world/camera/detection/direction``                Arrows3D from the start pose along the direction of travel
``outcome/log``                                     TextLog: outcome, counts, reason, errors (INFO for tp/tn,
                                                    WARN otherwise)
``outcome/summary``                                 TextDocument (markdown): the whole scored row
``outcome/flags/tp``                                Scalars 0/1 (the row's count clipped to 1); also SeriesPoints
``outcome/flags/fp``                                Scalars 0/1
``outcome/flags/miss``                              Scalars 0/1
``outcome/visible_fraction``                        Scalars, visible share of the first truth ramp
``errors/corner_max_m``                             Scalars, metres; no value where the row has NaN (all
``errors/corner_mean_m``                            ``errors/*`` also carry a static SeriesLines/SeriesPoints
``errors/width_m``                                  style)
``errors/slope_deg``                                Scalars, degrees
``errors/heading_deg``                              Scalars, degrees
==================================================  ===========================================================

Laser, per frame, by :func:`log_laser` (the ramp sweep has no laser, so nothing in the sweep calls
it yet; a laser sweep calls it with the typed results of ``sim/laser*.py`` and
``perception/laser_*.py``):

==================================================  ===========================================================
``world/laser_cam``                                 Transform3D ``T_world_cam`` of the laser camera
``world/laser_cam/image``                           Pinhole of the laser camera
``world/laser_cam/image/rgb``                       the camera image with the stripe (LaserImage.rgb, raw)
``world/laser_cam/image/lit``                       SegmentationImage, the compositor's exact lit mask
``world/laser_cam/image/mask``                      SegmentationImage, a binarised stripe mask (when passed)
``world/laser_cam/image/stripe``                    Points2D, stripe centres (StripeProfile), class id = segment
``world/laser_cam/points``                          Points3D, triangulated points (LaserPoints, camera frame)
``world/laser/truth/<emitter>``                     Points3D, exact sheet hits (LaserTruth, world)
``world/base``                                      Transform3D ``T_world_base`` of the robot
``world/base/laser/obstacles``                      Boxes3D, each measured obstacle (base frame): distance,
                                                    depth, lateral extent, height
``world/base/laser/stairs``                         LineStrips3D, measured riser faces and treads (base frame)
``world/truth/obstacles``                           Boxes3D, truth obstacles (ObstacleTruth, world), when passed
``laser/obstacles/distance_m``                      Scalars, the nearest obstacle's measured distance
``laser/obstacles/height_m``                        Scalars, its height
``laser/obstacles/depth_m``                         Scalars, its depth
``laser/stairs/riser_m``                            Scalars, measured riser heights (one per step, same time)
``laser/stairs/tread_m``                            Scalars, measured tread depths
``laser/stairs_truth/riser_m``                      Scalars, the truth riser (StairTruth), when passed
``laser/stairs_truth/tread_m``                      Scalars, the truth tread
``laser/log``                                       TextLog, one line per stripe / obstacle / stairs result
==================================================  ===========================================================

Open a recording: ``wheelsim view FILE.rrd`` (it runs ``rerun FILE.rrd``, the viewer that comes
with rerun-sdk, where a display exists; else it prints that command); pick a scenario in the
viewer's recording list. ``docs/rerun.md`` has the same tables.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
import json
import math
import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

APP_ID = "wheelsim"
#: Environment variable with :class:`RecorderOptions` for recorders created without options (the
#: sweep's), e.g. ``WHEELSIM_RERUN_OPTIONS=cloud_stride=1,depth_stride=1``.
OPTIONS_ENV = "WHEELSIM_RERUN_OPTIONS"

#: Entity paths (see the module docstring).
WORLD = "world"
CAMERA = "world/camera"
IMAGE = "world/camera/image"
RGB = IMAGE + "/rgb"
DEPTH_CAM = CAMERA + "/depth"
DEPTH = DEPTH_CAM + "/image"
DEPTH_CLEAN = DEPTH_CAM + "/clean"
IMAGE_DETECTION = IMAGE + "/detection"
IMAGE_TRUTH = IMAGE + "/truth"
POINTS = CAMERA + "/points"
DETECTION = CAMERA + "/detection"
CHAIR = "world/chair"
TRUTH_RAMPS = "world/truth/ramps"
SCENE_GEOMS = "world/scene/geoms"
SCENE_BODIES = "world/scene/bodies"
OUTCOME = "outcome"
ERRORS = "errors"
SCENARIO = "scenario"
LASER_CAM = "world/laser_cam"
LASER_IMAGE = LASER_CAM + "/image"
LASER_LOG = "laser/log"

#: Error series: (row column, entity name).
ERROR_SERIES = (("corner_err_max_m", "corner_max_m"), ("corner_err_mean_m", "corner_mean_m"),
                ("width_err_m", "width_m"), ("slope_err_deg", "slope_deg"), ("heading_err_deg", "heading_deg"))
FAILURE_FREE = ("tp",)  # outcomes left out in failures-only mode

_GREEN = (40, 200, 70)
_ORANGE = (250, 150, 30)
_TRUTH = (60, 140, 255)
_START = (230, 40, 200)
_OUTCOME_COLOUR = {"tp": (60, 200, 80), "tn": (120, 200, 120), "fp": (230, 60, 50), "tp+fp": (240, 160, 40),
                   "miss": (200, 60, 200), "unobservable": (150, 150, 150), "error": (255, 0, 0)}
_CORNER_LABELS = ("FL", "FR", "NR", "NL")


# ------------------------------------------------------------------------------------------------
# blueprint


def blueprint() -> rrb.Blueprint:
    """The layout a recording opens with: 3D world, camera + overlays, depth, laser, outcome plots."""
    world3d = rrb.Spatial3DView(
        origin=WORLD, name="world (3D)",
        contents=["+ world/**", f"- {DEPTH}", f"- {DEPTH_CLEAN}", f"- {IMAGE_DETECTION}", f"- {IMAGE_TRUTH}",
                  "- world/laser_cam/image/**"])
    camera = rrb.Spatial2DView(origin=IMAGE, name="camera + detection (blue: truth)",
                               contents=[f"+ {RGB}", f"+ {IMAGE_DETECTION}", f"+ {IMAGE_TRUTH}"])
    depth = rrb.Spatial2DView(origin=DEPTH_CAM, name="depth (mm)", contents=[f"+ {DEPTH}", f"+ {DEPTH_CLEAN}"])
    laser = rrb.Spatial2DView(origin=LASER_IMAGE, name="laser (laser recordings only)")
    metres = rrb.TimeSeriesView(origin=ERRORS, name="errors (m)",
                                contents=[f"+ {ERRORS}/corner_max_m", f"+ {ERRORS}/corner_mean_m",
                                          f"+ {ERRORS}/width_m"])
    degrees = rrb.TimeSeriesView(origin=ERRORS, name="errors (deg)",
                                 contents=[f"+ {ERRORS}/slope_deg", f"+ {ERRORS}/heading_deg"])
    flags = rrb.TimeSeriesView(origin=OUTCOME, name="outcome (tp / fp / miss)",
                               contents=[f"+ {OUTCOME}/flags/**", f"+ {OUTCOME}/visible_fraction"])
    return rrb.Blueprint(
        rrb.Horizontal(
            world3d,
            rrb.Vertical(camera, depth, laser, row_shares=[2, 2, 1]),
            rrb.Vertical(
                rrb.Tabs(rrb.TextDocumentView(origin=f"{OUTCOME}/summary", name="frame outcome"),
                         rrb.TextDocumentView(origin=SCENARIO, name="scenario")),
                rrb.TextLogView(origin=f"{OUTCOME}/log", name="outcome log"),
                rrb.Tabs(metres, degrees, flags, rrb.TimeSeriesView(origin="laser", name="laser measurements")),
                row_shares=[2, 2, 3]),
            column_shares=[5, 3, 3]),
        collapse_panels=False,
    )


def write_blueprint(path: Path) -> Path:
    """Write :func:`blueprint` as a ``.rbl`` file for application ``wheelsim``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blueprint().save(APP_ID, str(path))
    return path


# ------------------------------------------------------------------------------------------------
# small helpers


def _transform(T: np.ndarray) -> rr.Transform3D:
    T = np.asarray(T, dtype=np.float64)
    return rr.Transform3D(translation=T[:3, 3], mat3x3=T[:3, :3])


def _strided_size(intr, k: int) -> list[int]:
    return [len(range(0, intr.width, k)), len(range(0, intr.height, k))]


def _scaled_K(intr, k: int) -> np.ndarray:
    """Intrinsics of the image ``img[::k, ::k]`` (pixel i of it is pixel k*i of the original)."""
    return np.array([[intr.fx / k, 0.0, intr.cx / k], [0.0, intr.fy / k, intr.cy / k], [0.0, 0.0, 1.0]])


def _closed(c: np.ndarray) -> np.ndarray:
    c = np.asarray(c, dtype=np.float64)
    return np.vstack([c, c[:1]])


def _finite(x) -> bool:
    try:
        return x is not None and math.isfinite(float(x))
    except (TypeError, ValueError):
        return False


def _colour_lut() -> np.ndarray:
    stops = np.array([[40, 60, 160], [30, 150, 160], [120, 200, 80], [250, 230, 40]], dtype=np.float64)
    x = np.linspace(0, len(stops) - 1, 256)
    return np.stack([np.interp(x, np.arange(len(stops)), stops[:, c]) for c in range(3)], axis=1).astype(np.uint8)


def _packed(rgb) -> np.uint32:
    """0xRRGGBBAA (opaque) of an RGB triple, the packed colour Rerun takes without conversion."""
    r, g, b = (int(x) for x in rgb[:3])
    return np.uint32((r << 24) | (g << 16) | (b << 8) | 0xFF)


_LUT = np.array([_packed(c) for c in _colour_lut()], dtype=np.uint32)


def _height_colours(z: np.ndarray, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """(N,) packed RGBA colours along a blue -> green -> yellow ramp for heights ``z`` (metres)."""
    t = (np.asarray(z, dtype=np.float32) - np.float32(lo)) * np.float32(255.0 / (hi - lo))
    return _LUT[np.clip(t, 0, 255).astype(np.uint8)]


def _project_strips(strips_cam: list[np.ndarray], intr) -> list[np.ndarray]:
    """Project 3D polylines (camera frame) into pixels, cut where they pass behind the camera."""
    out = []
    for s in strips_cam:
        s = np.asarray(s, dtype=np.float64)
        # Densify so that clipping at z > 0 keeps the visible part of a long edge.
        dense = np.concatenate([np.linspace(a, b, 16, endpoint=False) for a, b in zip(s[:-1], s[1:])] + [s[-1:]])
        ok = dense[:, 2] > 0.05
        if not ok.any():
            continue
        uv = intr.project(np.where(ok[:, None], dense, 1.0))
        run = []
        for good, p in zip(ok, uv):
            if good:
                run.append(p)
            elif len(run) > 1:
                out.append(np.array(run))
                run = []
            else:
                run = []
        if len(run) > 1:
            out.append(np.array(run))
    return out


def _geom_colours(model, geoms: np.ndarray) -> np.ndarray:
    """(N,) packed RGBA of geoms (their material's colour where they have one)."""
    mat = model.geom_matid[geoms]
    rgba = np.where((mat >= 0)[:, None], model.mat_rgba[np.maximum(mat, 0)], model.geom_rgba[geoms])
    c = np.rint(np.clip(rgba, 0, 1) * 255).astype(np.uint32)
    return (c[:, 0] << 24) | (c[:, 1] << 16) | (c[:, 2] << 8) | c[:, 3]


def _quats_xyzw(R: np.ndarray) -> np.ndarray:
    """(N, 4) unit quaternions (x, y, z, w) of (N, 3, 3) rotation matrices."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_quat() if len(R) else np.zeros((0, 4))


def log_geoms(rec: rr.RecordingStream, entity: str, model, geoms, T_ref_world: np.ndarray, data,
              static: bool = True) -> int:
    """Log MuJoCo geoms (their pose in ``data``) in the frame ``ref`` under ``entity``.

    Boxes, cylinders, capsules, spheres/ellipsoids and meshes are batched per type (meshes one
    entity each); planes and height fields are skipped. Returns the number of geoms logged.
    """
    import mujoco

    T = np.asarray(T_ref_world, dtype=np.float64)
    g = np.asarray(list(geoms), dtype=np.int64)
    if not len(g):
        return 0
    R = np.einsum("ij,njk->nik", T[:3, :3], data.geom_xmat[g].reshape(-1, 3, 3))
    p = data.geom_xpos[g] @ T[:3, :3].T + T[:3, 3]
    size = model.geom_size[g]
    col = _geom_colours(model, g)
    typ = model.geom_type[g]
    G = mujoco.mjtGeom
    n = 0
    for k in np.flatnonzero(typ == G.mjGEOM_MESH):
        mid = int(model.geom_dataid[g[k]])
        va, vn = int(model.mesh_vertadr[mid]), int(model.mesh_vertnum[mid])
        fa, fn = int(model.mesh_faceadr[mid]), int(model.mesh_facenum[mid])
        verts = model.mesh_vert[va:va + vn].astype(np.float64) @ R[k].T + p[k]
        name = model.geom(int(g[k])).name or f"geom{int(g[k])}"
        rr.log(f"{entity}/meshes/{rr.escape_entity_path_part(name)}",
               rr.Mesh3D(vertex_positions=verts, triangle_indices=model.mesh_face[fa:fa + fn].astype(np.uint32),
                         albedo_factor=int(col[k])), static=static, recording=rec)
        n += 1
    sel = typ == G.mjGEOM_BOX
    if sel.any():
        rr.log(f"{entity}/boxes", rr.Boxes3D(half_sizes=size[sel], centers=p[sel], quaternions=_quats_xyzw(R[sel]),
                                             colors=col[sel], fill_mode="solid"), static=static, recording=rec)
        n += int(sel.sum())
    sel = typ == G.mjGEOM_CYLINDER
    if sel.any():
        rr.log(f"{entity}/cylinders", rr.Cylinders3D(lengths=2 * size[sel, 1], radii=size[sel, 0], centers=p[sel],
                                                     quaternions=_quats_xyzw(R[sel]), colors=col[sel],
                                                     fill_mode="solid"), static=static, recording=rec)
        n += int(sel.sum())
    sel = typ == G.mjGEOM_CAPSULE
    if sel.any():
        # Rerun's capsule runs from its translation along its +z; MuJoCo's is centred on its position.
        rr.log(f"{entity}/capsules", rr.Capsules3D(lengths=2 * size[sel, 1], radii=size[sel, 0],
                                                   translations=p[sel] - R[sel][:, :, 2] * size[sel, 1:2],
                                                   quaternions=_quats_xyzw(R[sel]), colors=col[sel],
                                                   fill_mode="solid"), static=static, recording=rec)
        n += int(sel.sum())
    sel = (typ == G.mjGEOM_SPHERE) | (typ == G.mjGEOM_ELLIPSOID)
    if sel.any():
        hs = np.where((typ[sel] == G.mjGEOM_SPHERE)[:, None], size[sel, :1], size[sel])
        rr.log(f"{entity}/spheres", rr.Ellipsoids3D(half_sizes=hs, centers=p[sel], quaternions=_quats_xyzw(R[sel]),
                                                    colors=col[sel], fill_mode="solid"), static=static, recording=rec)
        n += int(sel.sum())
    return n


# ------------------------------------------------------------------------------------------------
# static scene


def _body_subtree(model, root: int) -> set[int]:
    out = {root}
    for b in range(model.nbody):
        p = b
        while p > 0:
            if p == root:
                out.add(b)
                break
            p = int(model.body_parentid[p])
    return out


def chair_footprint(scene) -> np.ndarray:
    """(4, 2) xy corners of the chair's footprint in its base frame: the bounding box of its
    collision geoms' (group 3) bounding boxes, at the current pose (conservative: a few cm larger
    than models/wheelchair/README.md's collision footprint, x -0.427..0.55, y +-0.333)."""
    from core.frame import invert_transform

    m, d = scene.model, scene.data
    chair = np.array(sorted(_body_subtree(m, scene.chair_body)))
    g = np.flatnonzero(np.isin(m.geom_bodyid, chair) & (m.geom_group == 3))
    if not len(g):
        return np.zeros((0, 2))
    T = invert_transform(_body_T(d, scene.chair_body))
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=np.float64)
    local = m.geom_aabb[g][:, None, :3] + signs[None] * m.geom_aabb[g][:, None, 3:]  # (n, 8, 3) geom frame
    world = np.einsum("nij,nkj->nki", d.geom_xmat[g].reshape(-1, 3, 3), local) + d.geom_xpos[g][:, None]
    P = (world.reshape(-1, 3) @ T[:3, :3].T + T[:3, 3])[:, :2]
    (x0, y0), (x1, y1) = P.min(axis=0), P.max(axis=0)
    return np.array([[x1, y1], [x1, y0], [x0, y0], [x0, y1]])


def _body_T(data, body: int) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = data.xmat[body].reshape(3, 3)
    T[:3, 3] = data.xpos[body]
    return T


def log_static_scene(rec: rr.RecordingStream, scene) -> dict[int, str]:
    """Log the scene's geometry once: world geoms, moving props (body frame), chair geoms and
    footprint (base frame), truth ramps. Returns {body id: entity} of the moving props."""
    import mujoco

    from core.frame import invert_transform

    m, d = scene.model, scene.data
    rr.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True, recording=rec)
    chair = _body_subtree(m, scene.chair_body)
    static, by_body = [], {}
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        if int(m.geom_type[g]) == mujoco.mjtGeom.mjGEOM_PLANE or b in chair:
            continue
        weld = int(m.body_weldid[b])  # 0: welded to the world (never moves)
        if weld == 0:
            static.append(g)
        else:
            by_body.setdefault(weld, []).append(g)
    log_geoms(rec, SCENE_GEOMS, m, static, np.eye(4), d)
    moving = {}
    for b, geoms in by_body.items():
        ent = f"{SCENE_BODIES}/{rr.escape_entity_path_part(m.body(b).name)}"
        log_geoms(rec, ent + "/geoms", m, geoms, invert_transform(_body_T(d, b)), d)
        moving[b] = ent
    chair_visual = [g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in chair and int(m.geom_group[g]) == 2]
    log_geoms(rec, CHAIR + "/geoms", m, chair_visual, invert_transform(_body_T(d, scene.chair_body)), d)
    fp = chair_footprint(scene)
    if len(fp):
        rr.log(CHAIR + "/footprint", rr.LineStrips3D([_closed(np.c_[fp, np.full(4, 0.01)])], colors=[(255, 255, 255)],
                                                     radii=0.01, labels=["footprint"]),
               static=True, recording=rec)
    ramps = list(scene.ramps)
    if ramps:
        rr.log(TRUTH_RAMPS, rr.LineStrips3D(
            [_closed(r.corners) for r in ramps], colors=[_TRUTH] * len(ramps), radii=0.012,
            labels=[f"truth {r.kind}: {math.degrees(r.slope):.1f} deg, {r.width:.2f} m" for r in ramps]),
            static=True, recording=rec)
        rr.log(TRUTH_RAMPS + "/near_edge", rr.LineStrips3D([r.corners[[3, 2]] for r in ramps], colors=[_TRUTH],
                                                           radii=0.02), static=True, recording=rec)
    return moving


# ------------------------------------------------------------------------------------------------
# per-frame pieces


def ramp_inlier_mask(points_cam: np.ndarray, detections, tol_m: float = 0.03) -> np.ndarray:
    """(N,) index of the first detection whose plane (within ``tol_m``) and hull (the corner
    quadrilateral, projected along its normal) contain each point; -1 for none. A display
    classification for colouring: the detector does not export its inlier set."""
    P = np.asarray(points_cam, dtype=np.float32)
    out = np.full(len(P), -1, dtype=np.int32)
    for k, d in enumerate(detections):
        n = np.asarray(d.normal_cam, dtype=np.float64)
        c = np.asarray(d.corners_cam, dtype=np.float64)
        centre = c.mean(axis=0)
        # One column per test: distance to the plane, then the inward normal of each hull edge.
        cols, offs = [n], [n @ centre]
        for a, b in zip(c, np.roll(c, -1, axis=0)):
            w = np.cross(n, b - a)
            if w @ (centre - a) < 0:
                w = -w
            cols.append(w)
            offs.append(w @ a)
        S = P @ np.asarray(cols, dtype=np.float32).T - np.asarray(offs, dtype=np.float32)
        inside = (np.abs(S[:, 0]) < tol_m) & (S[:, 1:] >= 0).all(axis=1)
        out[(out < 0) & inside] = k
    return out


def log_cloud(rec: rr.RecordingStream, frame, detections, stride: int, inlier_tol_m: float = 0.03) -> int:
    """Log ``frame``'s cloud on a ``stride`` pixel grid at :data:`POINTS`; returns the point count."""
    from core.frame import depth_to_points

    depth = frame.depth[::stride, ::stride] if stride > 1 else frame.depth
    intr = frame.intrinsics
    if stride > 1:
        from core.frame import CameraIntrinsics

        intr = CameraIntrinsics(depth.shape[1], depth.shape[0], intr.fx / stride, intr.fy / stride,
                                intr.cx / stride, intr.cy / stride)
    P = depth_to_points(depth, intr).reshape(-1, 3)
    P = P[np.isfinite(P[:, 2])]
    T = np.asarray(frame.T_world_cam)
    z = P @ T[2, :3].astype(np.float32) + np.float32(T[2, 3])
    colours = _height_colours(z)
    if detections:
        lab = ramp_inlier_mask(P, detections, inlier_tol_m)
        for k, d in enumerate(detections):
            colours[lab == k] = _packed(_GREEN if d.traversable else _ORANGE)
    rr.log(POINTS, rr.Points3D(P, colors=colours, radii=rr.Radius.ui_points(2.0)), recording=rec)
    return int(len(P))


def log_detections(rec: rr.RecordingStream, detections, intr) -> None:
    """Detected ramps in the camera frame (hull, corners and edge centres, edges, start pose and
    direction of travel) and their hulls projected into the image. An empty tuple clears the
    previous frame's (every entity is logged as an empty batch)."""
    dets = list(detections)
    cols = np.array([_packed(_GREEN if d.traversable else _ORANGE) for d in dets], dtype=np.uint32)
    labels = [f"ramp {k}: {math.degrees(d.slope_rad):.1f} deg, w {d.width_m:.2f} m, "
              f"{'traversable' if d.traversable else 'NOT traversable (' + ', '.join(d.reasons) + ')'}"
              for k, d in enumerate(dets)]
    hulls = [_closed(d.corners_cam) for d in dets]
    rr.log(DETECTION + "/hull", rr.LineStrips3D(hulls, colors=cols, radii=0.01, labels=labels), recording=rec)
    pts = np.array([p for d in dets for p in (*d.corners_cam, d.near_centre_cam, d.far_centre_cam)]).reshape(-1, 3)
    rr.log(DETECTION + "/corners", rr.Points3D(pts, colors=np.repeat(cols, 6), radii=0.03,
                                               labels=[*_CORNER_LABELS, "c_n", "c_f"] * len(dets)), recording=rec)
    edges = [e for d in dets for e in (d.corners_cam[[3, 2]], d.corners_cam[[0, 1]], d.left_edge_cam, d.right_edge_cam)]
    rr.log(DETECTION + "/edges", rr.LineStrips3D(edges, colors=np.repeat(cols, 4),
                                                 radii=np.tile(np.float32([0.02, 0.02, 0.006, 0.006]), len(dets)),
                                                 labels=["near", "far", "left", "right"] * len(dets), show_labels=False),
           recording=rec)
    starts = np.array([d.start_pose_cam for d in dets]).reshape(-1, 3)
    rr.log(DETECTION + "/start_pose", rr.Points3D(starts, colors=[_START] * len(dets), radii=0.05,
                                                  labels=["start"] * len(dets)), recording=rec)
    rr.log(DETECTION + "/direction", rr.Arrows3D(
        origins=starts, vectors=np.array([np.asarray(d.travel_dir_cam) * max(0.5, d.length_m) for d in dets]).reshape(-1, 3),
        colors=[_START] * len(dets), radii=0.02), recording=rec)
    strips, strip_cols = [], []
    for h, c in zip(hulls, cols):
        part = _project_strips([h], intr)
        strips += part
        strip_cols += [c] * len(part)
    rr.log(IMAGE_DETECTION, rr.LineStrips2D(strips, colors=np.array(strip_cols, dtype=np.uint32), radii=2.0,
                                            draw_order=20.0), recording=rec)


def log_truth_in_image(rec: rr.RecordingStream, truth, intr) -> None:
    strips = _project_strips([_closed(r.corners) for r in truth.ramps_cam], intr)
    rr.log(IMAGE_TRUTH, rr.LineStrips2D(strips, colors=[_TRUTH] * len(strips), radii=1.5, draw_order=10.0),
           recording=rec)


def outcome_text(row: dict) -> str:
    """One line: outcome, counts, reason and the errors (degrees for angles)."""
    def f(k, unit, nd=3):
        v = row.get(k)
        return f"{k}={float(v):.{nd}f}{unit}" if _finite(v) else None

    parts = [f"frame {row.get('frame_index')}: {str(row.get('outcome', '?')).upper()}",
             f"tp={row.get('tp', 0)} fp={row.get('fp', 0)} miss={row.get('miss', 0)} "
             f"detections={row.get('n_detections', 0)}"]
    if row.get("reason"):
        parts.append(f"reason={row['reason']}")
    parts += [p for p in (f("corner_err_max_m", " m"), f("slope_err_deg", " deg", 2), f("width_err_m", " m"),
                          f("heading_err_deg", " deg", 1), f("visible_fraction", "", 2)) if p]
    return "; ".join(parts)


def outcome_scalars(row: dict) -> dict[str, float]:
    """{entity path: value} of the row's scalar series (NaN errors left out)."""
    out = {f"{OUTCOME}/flags/{k}": float(min(1, int(row.get(k, 0) or 0))) for k in ("tp", "fp", "miss")}
    if _finite(row.get("visible_fraction")):
        out[f"{OUTCOME}/visible_fraction"] = float(row["visible_fraction"])
    for col, name in ERROR_SERIES:
        if _finite(row.get(col)):
            out[f"{ERRORS}/{name}"] = float(row[col])
    return out


def log_outcome(rec: rr.RecordingStream, row: dict, scalars: bool = True) -> None:
    """The scored row as text (log line and a markdown table) and, with ``scalars``, as scalar
    series (:func:`outcome_scalars`; a :class:`ScenarioRecorder` sends those as columns at close)."""
    outcome = str(row.get("outcome", "?"))
    level = "INFO" if outcome in ("tp", "tn") else ("ERROR" if outcome == "error" else "WARN")
    rr.log(f"{OUTCOME}/log", rr.TextLog(outcome_text(row), level=level,
                                        color=_OUTCOME_COLOUR.get(outcome, (200, 200, 200))), recording=rec)
    lines = [f"## {row.get('scenario_id', '')} frame {row.get('frame_index')}: **{outcome}**", "",
             "| field | value |", "|---|---|"]
    for k, v in row.items():
        if k.startswith("t_") or k == "error":
            continue
        if isinstance(v, float):
            v = "NaN" if math.isnan(v) else f"{v:.4g}"
        lines.append(f"| {k} | {v} |")
    rr.log(f"{OUTCOME}/summary", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), recording=rec)
    if scalars:
        for ent, v in outcome_scalars(row).items():
            rr.log(ent, rr.Scalars(v), recording=rec)


def _log_series_styles(rec: rr.RecordingStream) -> None:
    styles = {"corner_max_m": (230, 80, 60), "corner_mean_m": (240, 170, 60), "width_m": (80, 160, 230),
              "slope_deg": (200, 80, 200), "heading_deg": (60, 180, 120)}
    for name, col in styles.items():
        rr.log(f"{ERRORS}/{name}", rr.SeriesLines(names=name, colors=col), rr.SeriesPoints(names=name, colors=col),
               static=True, recording=rec)
    for k, col in (("tp", (60, 200, 80)), ("fp", (230, 60, 50)), ("miss", (200, 60, 200))):
        rr.log(f"{OUTCOME}/flags/{k}", rr.SeriesPoints(names=k, colors=col, markers="circle"), static=True,
               recording=rec)


# ------------------------------------------------------------------------------------------------
# laser (typed results of sim/laser.py, sim/laser_scene.py, perception/laser_*.py)


def log_laser(rec: rr.RecordingStream, capture, profile=None, points=None, obstacles=None, stairs=None,
              stairs_truth=None, mask: np.ndarray | None = None, obstacle_truth=()) -> None:
    """Log one laser frame (the caller sets the time first, e.g. with :meth:`ScenarioRecorder.set_time`).

    Args:
        rec: the recording.
        capture: a :class:`sim.laser_scene.LaserCapture` (image, lit mask, poses, exact truth).
        profile: a :class:`perception.laser_stripe.StripeProfile` (stripe centres), or None.
        points: :class:`perception.laser_geometry.LaserPoints` (triangulated, camera frame), or None.
        obstacles: :class:`perception.laser_measure.ObstacleMeasurement` (base frame), or None.
        stairs: :class:`perception.laser_measure.StairMeasurement` (base frame), or None.
        stairs_truth: :class:`sim.props.StairTruth` to log riser/tread truth next to the measurement.
        mask: (H, W) binarised stripe mask from the caller's extractor, if it has one.
        obstacle_truth: :class:`sim.props.ObstacleTruth` boxes (world) to draw.
    """
    intr = capture.intrinsics
    img = capture.image
    rr.log(LASER_CAM, _transform(capture.T_world_cam), recording=rec)
    rr.log(LASER_IMAGE, rr.Pinhole(image_from_camera=intr.K, resolution=[intr.width, intr.height],
                                   camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.3), recording=rec)
    rr.log(LASER_IMAGE + "/rgb", rr.Image(img.rgb), recording=rec)  # raw: JPEG would smear the stripe
    rr.log(LASER_IMAGE + "/lit", rr.SegmentationImage(np.asarray(img.lit, dtype=np.uint8), opacity=0.35,
                                                      draw_order=5.0), recording=rec)
    if mask is not None:
        rr.log(LASER_IMAGE + "/mask", rr.SegmentationImage((np.asarray(mask) != 0).astype(np.uint8) * 2,
                                                           opacity=0.5, draw_order=6.0), recording=rec)
    if profile is not None:
        rr.log(LASER_IMAGE + "/stripe", rr.Points2D(np.c_[profile.u, profile.v], class_ids=profile.segment,
                                                    radii=1.0, draw_order=30.0), recording=rec)
        rr.log(LASER_LOG, rr.TextLog(f"stripe: {len(profile)} centres, {profile.n_segments} segments"
                                     + (f", reason {profile.reason}" if profile.reason else ""),
                                     level="INFO" if profile.ok else "WARN"), recording=rec)
    if points is not None:
        rr.log(LASER_CAM + "/points", rr.Points3D(points.points, class_ids=points.segment, radii=0.004),
               recording=rec)
    for name, t in dict(capture.truth).items():
        P = t.points[t.hit]
        rr.log(f"world/laser/truth/{rr.escape_entity_path_part(name)}",
               rr.Points3D(P, colors=[(0, 255, 0)], radii=0.002), recording=rec)
    rr.log("world/base", _transform(capture.T_world_base), recording=rec)
    if obstacle_truth:
        rr.log("world/truth/obstacles", rr.Boxes3D(
            centers=[o.centre for o in obstacle_truth], half_sizes=[np.asarray(o.size) / 2 for o in obstacle_truth],
            quaternions=_quats_xyzw(np.array([_rz(o.yaw) for o in obstacle_truth])), colors=[_TRUTH] * len(obstacle_truth),
            labels=[o.kind for o in obstacle_truth]), recording=rec)
    if obstacles is not None:
        obs = list(obstacles.obstacles)
        rr.log("world/base/laser/obstacles", rr.Boxes3D(
            mins=[(o.distance_m, o.y_min_m, 0.0) for o in obs],
            sizes=[(max(o.depth_m, 0.005), o.y_max_m - o.y_min_m, o.height_m) for o in obs],
            colors=[_ORANGE] * len(obs),
            labels=[f"d {o.distance_m:.3f} h {o.height_m:.3f} depth {o.depth_m:.3f} m" for o in obs]), recording=rec)
        if obs:
            near = obs[0]
            for k in ("distance_m", "height_m", "depth_m"):
                rr.log(f"laser/obstacles/{k}", rr.Scalars(float(getattr(near, k))), recording=rec)
        rr.log(LASER_LOG, rr.TextLog(f"obstacles ({obstacles.method}): {len(obs)}, floor points {obstacles.n_floor}"
                                     + (f", reason {obstacles.reason}" if obstacles.reason else ""),
                                     level="INFO" if obstacles.ok else "WARN"), recording=rec)
    if stairs is not None:
        steps = list(stairs.steps)
        strips = []
        for s in steps:
            strips.append(np.array([[s.riser_x_m, -0.3, s.level_m - s.riser_m], [s.riser_x_m, -0.3, s.level_m],
                                    [s.riser_x_m, 0.3, s.level_m], [s.riser_x_m, 0.3, s.level_m - s.riser_m]]))
            if _finite(s.tread_m):
                strips.append(np.array([[s.riser_x_m, 0.0, s.level_m], [s.riser_x_m + s.tread_m, 0.0, s.level_m]]))
        rr.log("world/base/laser/stairs", rr.LineStrips3D(strips, colors=[_ORANGE], radii=0.004), recording=rec)
        for s in steps:
            rr.log("laser/stairs/riser_m", rr.Scalars(float(s.riser_m)), recording=rec)
            if _finite(s.tread_m):
                rr.log("laser/stairs/tread_m", rr.Scalars(float(s.tread_m)), recording=rec)
        if stairs_truth is not None:
            rr.log("laser/stairs_truth/riser_m", rr.Scalars(float(stairs_truth.riser)), recording=rec)
            rr.log("laser/stairs_truth/tread_m", rr.Scalars(float(stairs_truth.tread)), recording=rec)
        rr.log(LASER_LOG, rr.TextLog(
            f"stairs ({stairs.method}): {len(steps)} steps; risers "
            f"{[round(s.riser_m, 3) for s in steps]} m, treads {[round(s.tread_m, 3) for s in steps]} m"
            + (f"; truth riser {stairs_truth.riser:.3f} tread {stairs_truth.tread:.3f} m" if stairs_truth else "")
            + (f", reason {stairs.reason}" if stairs.reason else ""), level="INFO" if stairs.ok else "WARN"),
            recording=rec)


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _jpeg(rgb: np.ndarray, quality: int = 85) -> rr.EncodedImage:
    import cv2

    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(np.asarray(rgb)[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:  # pragma: no cover - OpenCV fails only on unsupported input
        raise ValueError("JPEG encoding failed")
    return rr.EncodedImage(contents=buf.tobytes(), media_type="image/jpeg")


def _depth_mm(depth: np.ndarray) -> np.ndarray:
    """uint16 millimetres, 0 where depth is missing (NaN), negative or beyond 65.5 m."""
    d = np.asarray(depth, dtype=np.float32) * np.float32(1000.0)
    d[~((d >= 0) & (d < 65535))] = 0  # NaN fails both comparisons
    return d.astype(np.uint16)


# ------------------------------------------------------------------------------------------------
# the sweep's recorder


def _batcher_config():
    """Rerun's default chunk batcher."""
    return None


@dataclass(frozen=True)
class RecorderOptions:
    """What a :class:`ScenarioRecorder` logs per frame and at what resolution.

    Attributes:
        cloud_stride: the point cloud is taken on every ``cloud_stride``-th pixel in each
            direction (4: a 160x120 grid at 640x480; 1: every pixel).
        depth_stride: the depth image is subsampled likewise (2: 320x240); it has its own
            pinhole (``world/camera/depth``) with the scaled intrinsics.
        jpeg_quality: JPEG-compress the RGB image at this quality; None logs it raw (the file
            sink's LZ4 compresses flat-shaded renders well, and encoding costs several ms a frame).
        clean_depth: also log the noise-free depth render (``world/camera/depth/clean``).
        inlier_tol_m: plane distance (m) of the ramp colouring of the cloud.
    """

    cloud_stride: int = 4
    depth_stride: int = 2
    jpeg_quality: int | None = None
    clean_depth: bool = False
    inlier_tol_m: float = 0.03

    def __post_init__(self) -> None:
        for k in ("cloud_stride", "depth_stride"):
            if int(getattr(self, k)) != getattr(self, k) or getattr(self, k) < 1:
                raise ValueError(f"RecorderOptions.{k}: expected a positive integer, got {getattr(self, k)!r}")
        if self.jpeg_quality is not None and not 1 <= self.jpeg_quality <= 100:
            raise ValueError(f"RecorderOptions.jpeg_quality: expected 1..100 or None, got {self.jpeg_quality!r}")

    @classmethod
    def from_env(cls, text: str | None = None) -> "RecorderOptions":
        """Options from ``$WHEELSIM_RERUN_OPTIONS`` (or ``text``): comma-separated ``name=value``,
        e.g. ``cloud_stride=1,depth_stride=1,jpeg_quality=90,clean_depth=1``. The sweep creates
        its recorders without options, so this is how a user asks for full resolution."""
        from core.errors import WheelsimError

        text = os.environ.get(OPTIONS_ENV, "") if text is None else text
        kw: dict = {}
        names = {f.name: f for f in fields(cls)}
        for item in filter(None, (x.strip() for x in text.split(","))):
            k, _, v = item.partition("=")
            k = k.strip()
            if k not in names or not v:
                raise WheelsimError(f"{OPTIONS_ENV}: {item!r}: expected NAME=VALUE with NAME one of {', '.join(names)}")
            try:
                if k == "clean_depth":
                    kw[k] = v.strip().lower() in ("1", "true", "yes")
                elif k == "jpeg_quality":
                    kw[k] = None if v.strip().lower() in ("none", "0", "") else int(v)
                elif k == "inlier_tol_m":
                    kw[k] = float(v)
                else:
                    kw[k] = int(v)
            except ValueError:
                raise WheelsimError(f"{OPTIONS_ENV}: {item!r}: {v!r} is not a valid value for {k}") from None
        try:
            return cls(**kw)
        except ValueError as exc:
            raise WheelsimError(f"{OPTIONS_ENV}: {exc}") from None

    def to_dict(self) -> dict:
        return asdict(self)


class ScenarioRecorder:
    """Records one scenario of a sweep into its own ``.rrd`` file (see the module docstring).

    Created in the worker process by :func:`benchmarks.sweep.run_scenario`; it never changes the
    records. The stream and its file sink start at the first logged frame (in failures-only mode a
    scenario without failures never starts one and leaves an empty file).

    Args:
        scenario: the scenario (its id names the recording; its fields go to ``scenario``).
        scene: the built :class:`sim.scene.Scene` (static geometry; moving props read per frame).
        path: the ``.rrd`` file to write.
        only_failures: log only frames whose outcome is not ``tp``.
        options: resolution and content; default :meth:`RecorderOptions.from_env`.
    """

    def __init__(self, scenario, scene, path, only_failures: bool = False, options: RecorderOptions | None = None):
        self.scenario = scenario
        self.scene = scene
        self.path = Path(path)
        self.only_failures = bool(only_failures)
        self.options = options if options is not None else RecorderOptions.from_env()
        self.recording_id = self.path.stem + ("-failures" if self.only_failures else "")
        self.rec: rr.RecordingStream | None = None
        self.logged: list[int] = []
        self.skipped = 0
        self._moving: dict[int, str] = {}
        self._series: dict[str, list[tuple[int, float, float]]] = {}  # entity -> (frame, sim_time, value)
        self._warned = False
        self.path.parent.mkdir(parents=True, exist_ok=True)

    # -- stream life cycle
    def _start(self) -> rr.RecordingStream:
        rec = rr.RecordingStream(APP_ID, recording_id=self.recording_id, batcher_config=_batcher_config())
        rec.save(self.path)
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        rec.send_recording_name(self.scenario.id)
        info = {"scenario": self.scenario.model_dump(mode="json"), "only_failures": self.only_failures,
                "options": self.options.to_dict()}
        rr.log(SCENARIO, rr.TextDocument("```json\n" + json.dumps(info, indent=1, default=str) + "\n```",
                                         media_type=rr.MediaType.MARKDOWN), static=True, recording=rec)
        intr = self.scene.intrinsics
        rr.log(IMAGE, rr.Pinhole(image_from_camera=intr.K, resolution=[intr.width, intr.height],
                                 camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.4), static=True,
               recording=rec)
        k = self.options.depth_stride
        rr.log(DEPTH_CAM, rr.Pinhole(image_from_camera=_scaled_K(intr, k), resolution=_strided_size(intr, k),
                                     camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.25), static=True,
               recording=rec)
        self._moving = log_static_scene(rec, self.scene)
        _log_series_styles(rec)
        self.rec = rec
        return rec

    def set_time(self, frame_index: int, sim_time_s: float) -> None:
        """Set the ``frame`` and ``sim_time`` timelines (starts the stream if needed)."""
        rec = self.rec or self._start()
        rec.set_time("frame", sequence=int(frame_index))
        rec.set_time("sim_time", duration=float(sim_time_s))

    def wants(self, row: dict) -> bool:
        """Whether a frame with this scored row is recorded."""
        return not (self.only_failures and row.get("outcome") in FAILURE_FREE)

    def log_frame(self, frame, result, truth, vis, row: dict, clean_depth: np.ndarray | None = None) -> bool:
        """Log one scored frame; returns whether it was logged. Never raises: a logging failure is
        reported once on stderr and in ``outcome/log``, and the sweep goes on unchanged."""
        if not self.wants(row):
            self.skipped += 1
            return False
        try:
            self._log_frame(frame, result, truth, vis, row, clean_depth)
        except Exception as exc:  # the recording is best-effort; the records must not change
            if not self._warned:
                print(f"wheelsim rerun: {self.scenario.id} frame {row.get('frame_index')}: "
                      f"logging failed: {type(exc).__name__}: {exc}", file=sys.stderr)
                self._warned = True
            if self.rec is not None:
                rr.log(f"{OUTCOME}/log", rr.TextLog(f"rerun logging failed: {type(exc).__name__}: {exc}",
                                                    level="ERROR"), recording=self.rec)
            return False
        self.logged.append(int(frame.frame_index))
        return True

    def _log_frame(self, frame, result, truth, vis, row, clean_depth) -> None:
        self.set_time(frame.frame_index, frame.timestamp)
        rec = self.rec
        intr = frame.intrinsics
        rr.log(CHAIR, _transform(truth.T_world_base), recording=rec)
        rr.log(CAMERA, _transform(frame.T_world_cam), recording=rec)
        for b, ent in self._moving.items():
            rr.log(ent, _transform(_body_T(self.scene.data, b)), recording=rec)
        o = self.options
        if frame.rgb is not None:
            img = rr.Image(frame.rgb) if o.jpeg_quality is None else _jpeg(frame.rgb, o.jpeg_quality)
            rr.log(RGB, img, recording=rec)
        k = o.depth_stride
        rr.log(DEPTH, rr.DepthImage(_depth_mm(frame.depth[::k, ::k]), meter=1000.0, colormap="turbo"), recording=rec)
        if o.clean_depth and clean_depth is not None:
            rr.log(DEPTH_CLEAN, rr.DepthImage(_depth_mm(clean_depth[::k, ::k]), meter=1000.0, colormap="turbo"),
                   recording=rec)
        dets = tuple(result.detections) if result is not None else ()
        log_cloud(rec, frame, dets, o.cloud_stride, o.inlier_tol_m)
        log_detections(rec, dets, intr)
        log_truth_in_image(rec, truth, intr)
        log_outcome(rec, row, scalars=False)
        for ent, v in outcome_scalars(row).items():
            self._series.setdefault(ent, []).append((int(frame.frame_index), float(frame.timestamp), v))

    def close(self) -> None:
        """Flush and close the file sink (an empty file when nothing was logged)."""
        if self.rec is not None:
            self._send_series()
            self.rec.flush()
            self.rec.disconnect()
            self.rec = None
        elif not self.path.exists() or self.path.stat().st_size:
            self.path.write_bytes(b"")

    def _send_series(self) -> None:
        """The buffered scalar series, one ``send_columns`` per entity (one call instead of one
        ``rr.log`` per frame and series: a tenth of the cost)."""
        for ent, vals in self._series.items():
            f, t, v = zip(*vals)
            rr.send_columns(ent, indexes=[rr.TimeColumn("frame", sequence=f), rr.TimeColumn("sim_time", duration=t)],
                            columns=rr.Scalars.columns(scalars=np.asarray(v, dtype=np.float64)), recording=self.rec)
        self._series.clear()

    def __enter__(self) -> "ScenarioRecorder":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


# ------------------------------------------------------------------------------------------------
# merge and read back


def rerun_cli() -> str:
    """Path of the ``rerun`` executable shipped with rerun-sdk in this environment."""
    cand = Path(sys.executable).with_name("rerun")
    if cand.exists():
        return str(cand)
    found = shutil.which("rerun")
    if not found:
        from core.errors import WheelsimError

        raise WheelsimError("the `rerun` command (from rerun-sdk) was not found next to Python or on PATH")
    return found


def recordings_in(path: Path) -> list:
    """The recording stores (:class:`rerun.chunk.StoreEntry`) of an ``.rrd`` file."""
    return rr.chunk.RrdReader(str(path)).recordings()


def merge_recordings(paths, out) -> Path:
    """Merge per-scenario ``.rrd`` files (in the given order) plus the blueprint into ``out``.

    Empty files (failures-only scenarios without failures) and missing paths are skipped. Uses
    ``rerun rrd merge``; the result is read back with :class:`rerun.chunk.RrdReader` and must hold
    one recording per non-empty input and one blueprint.

    Raises:
        WheelsimError: when the merge fails or the merged file does not read back as expected.
    """
    from core.errors import WheelsimError

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    inputs = [Path(p) for p in paths if p is not None and Path(p).exists() and Path(p).stat().st_size > 0]
    ids = []
    for p in inputs:
        try:
            ids += [e.recording_id for e in recordings_in(p)]
        except (RuntimeError, OSError, ValueError) as exc:
            raise WheelsimError(f"{p}: not a readable Rerun recording ({exc}); delete it and re-run the sweep") from None
    with tempfile.TemporaryDirectory(prefix="wheelsim_rrd_") as tmp:
        bp = write_blueprint(Path(tmp) / "wheelsim.rbl")
        tmp_out = out.with_name(out.name + ".tmp")
        env = dict(os.environ, RERUN_ANALYTICS="0")
        proc = subprocess.run([rerun_cli(), "rrd", "merge", str(bp), *map(str, inputs), "-o", str(tmp_out)],
                              capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            tmp_out.unlink(missing_ok=True)
            raise WheelsimError(f"rerun rrd merge failed ({proc.returncode}): {proc.stderr.strip()[-800:]}")
        reader = rr.chunk.RrdReader(str(tmp_out))
        got = [e.recording_id for e in reader.recordings()]
        if sorted(got) != sorted(ids) or len(reader.blueprints()) != 1:
            raise WheelsimError(f"{tmp_out}: merged file holds recordings {got} and {len(reader.blueprints())} "
                                f"blueprint(s); expected {ids} and 1")
        os.replace(tmp_out, out)
    return out


def read_recordings(path: Path, entities: list[str] | None = None) -> dict[str, dict[str, list[int]]]:
    """Read an ``.rrd`` file back with Rerun's own reader (:class:`rerun.chunk.RrdReader`).

    Args:
        path: the file.
        entities: only these entity paths (e.g. ``[OUTCOME + "/log"]`` to count frames cheaply,
            without the images); default all.

    Returns:
        {recording name (the scenario id; the recording id when unnamed): {entity path: sorted
        ``frame`` values at which it was logged, empty for static-only entities}}.
    """
    reader = rr.chunk.RrdReader(str(path))
    out: dict[str, dict[str, list[int]]] = {}
    for entry in reader.recordings():
        name, ents = entry.recording_id, {}
        try:
            stream = reader.store(store=entry).stream()  # lazy: chunks load on demand
        except Exception:  # an .rrd without a footer (manifest): read it front to back
            stream = reader.stream(store=entry)
        if entities is not None:
            stream = stream.filter(content=["/__properties"] + ["/" + e.lstrip("/") for e in entities])
        for chunk in stream.to_chunks():
            rb = chunk.to_record_batch()
            cols = rb.schema.names
            if chunk.entity_path == "/__properties":
                if "RecordingInfo:name" in cols:
                    name = str(rb.column("RecordingInfo:name").to_pylist()[0][0])
                continue
            frames = ents.setdefault(chunk.entity_path.lstrip("/"), set())
            if "frame" in cols:
                frames.update(int(f) for f in rb.column("frame").to_pylist() if f is not None)
        out[name] = {k: sorted(v) for k, v in ents.items()}
    return out
