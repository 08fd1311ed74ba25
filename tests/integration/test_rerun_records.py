"""The Rerun sink consumes records only: hand-made SceneGeometry and FrameRecords, no simulator.

Read back with ``rerun.chunk.RrdReader`` directly (``tests/integration/rerun_read.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math
import os
from pathlib import Path
import pickle
import subprocess
import sys

import numpy as np
import pytest
import rerun as rr

from benchmarks.sinks import FrameRecord, RecordSink
from benchmarks.viz import RecorderOptions, RerunSink, log_laser, schema as S
from benchmarks.viz.convert import hfield_mesh, project_strips
from core.errors import WheelsimError
from core.frame import CameraIntrinsics, Frame
from core.scene_geometry import BODY_POSES, BodyPoses, BodyRecord, GeomRecord, SceneGeometry
from tests.integration.rerun_read import DOC, documented, entity_rows, read_rrd

REPO = Path(__file__).resolve().parents[2]
H, W = 48, 64


@dataclass(frozen=True)
class Ramp:
    """A truth ramp as the sink reads it (sim.props.RampTruth has these fields)."""

    corners: np.ndarray
    kind: str = "ramp"
    slope: float = math.radians(5.0)
    width: float = 1.0


@dataclass(frozen=True)
class Truth:
    """A frame's truth as the sink reads it (sim.truth.FrameTruth has these fields)."""

    T_world_base: np.ndarray
    ramps_cam: tuple
    ramps_world: tuple


@dataclass(frozen=True)
class Scenario:
    id: str

    def to_dict(self) -> dict:
        return {"id": self.id}


def pose(x=0.0, y=0.0, z=0.0, yaw=0.0) -> np.ndarray:
    T = np.eye(4)
    c, s = math.cos(yaw), math.sin(yaw)
    T[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    T[:3, 3] = x, y, z
    return T


def geometry() -> SceneGeometry:
    """Floor, a ramp box and surface mesh, a rough height field, a moving cylinder prop, a robot."""
    tetra = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], np.float32)
    g = [GeomRecord("floor", "plane", [5, 5, 0.1], np.eye(4), [0.5, 0.5, 0.5, 1]),
         GeomRecord("ramp0_box", "box", [1, 0.5, 0.1], pose(2, 0, 0.1), [0.8, 0.7, 0.6, 1]),
         GeomRecord("ramp0_surface", "mesh", [0, 0, 0], pose(3, 0), [0.7, 0.7, 0.7, 1], mesh_vertices=tetra,
                    mesh_faces=[[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]),
         GeomRecord("ramp0_rough", "hfield", [0, 0, 0], pose(4, 0), [0.6, 0.6, 0.6, 1],
                    hfield_size=[1.0, 0.5, 0.02, 0.001], hfield_heights=np.random.default_rng(0).random((5, 7))),
         GeomRecord("robot_body", "cylinder", [0.2, 0.1, 0], pose(6, 1, 0.1), [0.2, 0.2, 0.9, 1], body="robot"),
         GeomRecord("chair_box", "box", [0.3, 0.3, 0.2], pose(-1, 0, 0.3), [0.1, 0.1, 0.1, 1], group=2,
                    body="chair/base"),
         GeomRecord("chair_wheel", "capsule", [0.05, 0.2, 0], pose(-1, 0, 0.1), [0.1, 0.1, 0.1, 1], group=2,
                    body="chair/base"),
         GeomRecord("chair_collision", "box", [0.5, 0.35, 0.3], pose(-1, 0, 0.3), [1, 0, 0, 0.2], group=3,
                    body="chair/base")]
    bodies = (BodyRecord("chair/base", pose(-1, 0, 0), moving=False), BodyRecord("robot", pose(6, 1)))
    fp = np.array([[0.5, 0.35], [0.5, -0.35], [-0.5, -0.35], [-0.5, 0.35]])
    return SceneGeometry(geoms=tuple(g), camera="chair/rgbd_cam", bodies=bodies, robot_body="chair/base",
                         robot_footprint_xy=fp)


class Detection:
    """A detection record with the fields the sink reads (perception.RampDetection has them)."""

    def __init__(self, corners: np.ndarray, traversable: bool = True):
        self.corners_cam = corners
        self.near_centre_cam = corners[2:].mean(axis=0)
        self.far_centre_cam = corners[:2].mean(axis=0)
        self.left_edge_cam = corners[[3, 0]]
        self.right_edge_cam = corners[[2, 1]]
        self.start_pose_cam = self.near_centre_cam - [0, 0, 0.5]
        self.travel_dir_cam = np.array([0.0, 0.0, 1.0])
        self.slope_rad, self.width_m, self.length_m = math.radians(5), 1.0, 2.0
        self.traversable, self.reasons = traversable, () if traversable else ("too_steep",)


@dataclass(frozen=True)
class Result:
    detections: tuple
    reason: str | None = None


def records(n: int = 3) -> list[FrameRecord]:
    intr = CameraIntrinsics.from_fovy(W, H, math.radians(50))
    corners = np.array([[-0.5, 0.8, 4.0], [0.5, 0.8, 4.0], [0.5, 0.8, 2.0], [-0.5, 0.8, 2.0]])
    out = []
    for i in range(n):
        depth = np.full((H, W), 2.0 + i, np.float32)
        depth[:5] = np.nan
        T_world_cam = pose(-1 + 0.1 * i, 0, 1.0)
        frame = Frame(depth=depth, intrinsics=intr, T_world_cam=T_world_cam, timestamp=i / 30,
                      rgb=np.full((H, W, 3), 40 * i, np.uint8), frame_index=i, source="handmade")
        truth = Truth(T_world_base=pose(-1 + 0.1 * i), ramps_cam=(Ramp(corners),),
                      ramps_world=(Ramp(corners + [3, 0, 0]),))
        result = Result((Detection(corners, traversable=i != 1),)) if i != 2 else Result((), "too_few_points")
        row = {"scenario_id": "handmade", "frame_index": i, "outcome": ["tp", "fp", "miss"][i % 3],
               "tp": int(i == 0), "fp": int(i == 1), "miss": int(i == 2), "n_detections": len(result.detections),
               "corner_err_max_m": 0.05 * (i + 1) if i != 2 else float("nan"), "slope_err_deg": 0.5,
               "visible_fraction": 0.9, "reason": result.reason or ""}
        extras = {BODY_POSES: BodyPoses(("robot",), [pose(6 + 0.5 * i, 1)])}
        out.append(FrameRecord("handmade", i, frame, None, truth, result, row, extras))
    return out


def write(tmp_path: Path, only_failures: bool = False, recs=None) -> tuple[RerunSink, Path]:
    sink = RerunSink(tmp_path / "rerun", only_failures=only_failures, options=RecorderOptions(cloud_stride=2, hfields=True))
    sink.open(Scenario("handmade"), geometry(), "k123")
    for r in recs if recs is not None else records():
        sink.frame(r)
    sink.close()
    (path,) = sink.outputs("handmade", "k123")
    return sink, path


def test_a_sink_given_records_writes_the_expected_entities(tmp_path):
    sink, path = write(tmp_path)
    assert isinstance(sink, RecordSink) and path.name == "handmade__k123__all.rrd" and path.stat().st_size > 0
    recs = read_rrd(path)
    assert list(recs) == ["handmade"] and recs["handmade"]["id"] == "handmade__k123__all"
    ents = recs["handmade"]["entities"]
    static = {S.WORLD, S.SCENE_GEOMS + "/boxes", S.SCENE_GEOMS + "/meshes/ramp0_surface",
              S.SCENE_GEOMS + "/hfields/ramp0_rough", S.SCENE_BODIES + "/robot/geoms/cylinders", S.CHAIR + "/geoms/boxes",
              S.CHAIR + "/geoms/capsules", S.CHAIR + "/footprint", S.TRUTH_RAMPS, S.TRUTH_RAMPS + "/near_edge",
              S.IMAGE, S.DEPTH_CAM, S.SCENARIO}
    per_frame = {S.CHAIR, S.CAMERA, S.SCENE_BODIES + "/robot", S.RGB, S.DEPTH, S.POINTS, S.IMAGE_DETECTION,
                 S.IMAGE_TRUTH, S.OUTCOME_LOG, S.OUTCOME + "/summary", *(S.DETECTION + "/" + k for k in
                 ("hull", "corners", "edges", "start_pose", "direction")), *(S.OUTCOME + "/flags/" + k for k in S.FLAGS),
                 S.OUTCOME + "/visible_fraction", "errors/slope_deg"}
    for p in static:
        assert ents.get(p, (False,))[0], f"static {p} missing: {ents.get(p)}"
    for p in per_frame:
        assert ents.get(p) == (False, [0, 1, 2]), f"{p}: {ents.get(p)}"
    assert ents["errors/corner_max_m"] == (False, [0, 1])  # NaN on frame 2: no value
    # Planes are left out; collision geoms of the robot are not drawn (its footprint is).
    assert not any("floor" in p for p in ents)
    assert len(entity_rows(path, "handmade", S.CHAIR + "/geoms/boxes")[None]["Boxes3D:half_sizes"]) == 1
    for p in ents:
        assert f"``{documented(p)}``" in S.__doc__ and f"`{documented(p)}`" in DOC, f"{p} is not documented"


def test_logged_values_are_the_records(tmp_path):
    _, path = write(tmp_path)
    recs = records()
    get = lambda e: entity_rows(path, "handmade", e)  # noqa: E731
    robot = get(S.SCENE_BODIES + "/robot")
    for i, r in enumerate(recs):
        assert np.allclose(robot[i]["Transform3D:translation"][0], r.extras[BODY_POSES].T_world_body[0][:3, 3])
    # The prop's geom is in its body frame: world pose = T_world_body @ T_body_geom.
    cyl = get(S.SCENE_BODIES + "/robot/geoms/cylinders")[None]
    assert np.allclose(cyl["Cylinders3D:centers"][0], [0, 0, 0.1]) and np.allclose(cyl["Cylinders3D:lengths"], [0.2])
    # The chair's geoms are in its base frame; the capsule runs from its translation along its +z.
    cap = get(S.CHAIR + "/geoms/capsules")[None]
    assert np.allclose(cap["Capsules3D:translations"][0], [0, 0, 0.1 - 0.2])
    corners = get(S.DETECTION + "/corners")
    assert np.allclose(np.asarray(corners[0]["Points3D:positions"])[:4], recs[0].result.detections[0].corners_cam)
    assert len(corners[2]["Points3D:positions"]) == 0  # no detection: the previous frame's are cleared
    hf = get(S.SCENE_GEOMS + "/hfields/ramp0_rough")[None]
    g = geometry().geoms[3]
    V, F = hfield_mesh(g.hfield_size, g.hfield_heights)
    assert np.allclose(hf["Mesh3D:vertex_positions"], V + [4, 0, 0], atol=1e-5)
    assert len(hf["Mesh3D:triangle_indices"]) == 2 * 4 * 6 == len(F)
    pts = get(S.POINTS)
    assert len(pts[0]["Points3D:positions"]) == len(range(0, H, 2)) * len(range(0, W, 2)) - len(range(0, 5, 2)) * 32


def test_failures_only_skips_true_positives_and_writes_an_empty_file_without_failures(tmp_path):
    sink, path = write(tmp_path, only_failures=True)
    assert path.name.endswith("__failures.rrd") and sink.skipped == 1
    rec = read_rrd(path)["handmade"]
    assert rec["id"].endswith("-failures") and rec["entities"][S.RGB] == (False, [1, 2])
    sink2, path2 = write(tmp_path / "b", only_failures=True, recs=records()[:1])
    assert path2.exists() and path2.stat().st_size == 0 and sink2.logged == []


def test_height_fields_are_drawn_only_when_asked(tmp_path):
    sink = RerunSink(tmp_path)  # default options
    sink.open(Scenario("handmade"), geometry(), "k")
    assert sink.frame(records()[0])
    sink.close()
    ents = read_rrd(sink.outputs("handmade", "k")[0])["handmade"]["entities"]
    assert S.SCENE_GEOMS + "/meshes/ramp0_surface" in ents and not any("/hfields/" in p for p in ents)


def test_the_sink_pickles_with_plain_options_until_open(tmp_path):
    sink = RerunSink(tmp_path, only_failures=True, options=RecorderOptions(depth_stride=1))
    copy = pickle.loads(pickle.dumps(sink))
    assert (copy.out_dir, copy.only_failures, copy.options) == (sink.out_dir, True, RecorderOptions(depth_stride=1))
    sink.open(Scenario("handmade"), geometry(), "k")
    with pytest.raises(WheelsimError, match="open sink"):
        pickle.dumps(sink)
    with pytest.raises(WheelsimError, match="still open"):
        sink.open(Scenario("other"), geometry(), "k")
    sink.close()
    pickle.dumps(sink)
    with pytest.raises(WheelsimError, match="before open"):
        sink.frame(records()[0])
    with pytest.raises(WheelsimError, match="SceneGeometry"):
        sink.open(Scenario("x"), {"geoms": []}, "k")


def test_the_visualisation_runs_without_the_simulator(tmp_path):
    """In a fresh interpreter: write a recording from records; mujoco and sim are never loaded."""
    code = (
        "import sys\n"
        "from tests.integration.test_rerun_records import write\n"
        "from pathlib import Path\n"
        f"sink, path = write(Path({str(tmp_path)!r}))\n"
        "assert path.stat().st_size > 0\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('mujoco', 'dm_control', 'sim'))\n"
        "print('LOADED', bad)\n"
    )
    env = dict(os.environ, RERUN_ANALYTICS="0")
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr[-2000:]
    assert "LOADED []" in p.stdout


def test_a_logging_failure_is_reported_and_does_not_raise(tmp_path, capsys):
    bad = records()[0]
    bad = FrameRecord(bad.scenario_id, 0, bad.frame, None, bad.truth, Result(("not a detection",)), bad.row)
    sink = RerunSink(tmp_path)
    sink.open(Scenario("handmade"), geometry(), "k")
    assert sink.frame(bad) is False and sink.frame(records()[1]) is True
    sink.close()
    assert "logging failed" in capsys.readouterr().err


def test_recorder_options_are_parsed_and_checked():
    assert RecorderOptions.parse("") == RecorderOptions()
    o = RecorderOptions.parse("cloud_stride=1, depth_stride=1,jpeg_quality=90,clean_depth=yes,hfields=1")
    assert (o.cloud_stride, o.depth_stride, o.jpeg_quality, o.clean_depth, o.hfields) == (1, 1, 90, True, True)
    for bad in ("cloud_stride=0", "nonsense=1", "depth_stride=x", "jpeg_quality=101", "cloud_stride",
                "clean_depth=maybe", "inlier_tol_m=0.03"):
        with pytest.raises(WheelsimError, match="--rerun-options"):
            RecorderOptions.parse(bad, "--rerun-options")
    with pytest.raises(WheelsimError, match="cloud_stride"):
        RecorderOptions(cloud_stride=2.5)


def test_projection_cuts_edges_behind_the_camera():
    intr = CameraIntrinsics.from_fovy(640, 480, math.radians(45))
    strips = project_strips([np.array([[0, 0, 2.0], [0, 0, -2.0]])], intr)
    assert len(strips) == 1 and np.allclose(strips[0][0], [intr.cx, intr.cy])
    assert project_strips([np.array([[0, 0, -1.0], [1, 0, -2.0]])], intr) == []


def test_laser_results_are_logged(tmp_path):
    """The typed laser results of sim/laser*.py and perception/laser_*.py, logged by log_laser."""
    laser = pytest.importorskip("sim.laser")
    laser_scene = pytest.importorskip("sim.laser_scene")
    from perception.laser import LaserPoints
    from perception.laser import Obstacle, ObstacleMeasurement, StairMeasurement, StairStep
    from perception.laser import StripeProfile
    from sim.props import ObstacleTruth, StairTruth

    intr = CameraIntrinsics.from_fovy(W, H, math.radians(50))
    img = laser.LaserImage(rgb=np.zeros((H, W, 3), np.uint8), laser=np.zeros((H, W), np.float32),
                           lit=np.zeros((H, W), bool), exposure=1e-3, surface=np.zeros((H, W, 3), np.float32))
    truth = laser.LaserTruth(points=np.array([[1.0, 0, 0], [np.nan, np.nan, np.nan]]), angle=np.zeros(2),
                             geom=np.array([3, -1]), visible=np.array([True, False]), pixel=np.zeros((2, 2)))
    cap = laser_scene.LaserCapture(image=img, depth=np.ones((H, W), np.float32), segmentation=np.zeros((H, W), np.int32),
                                   intrinsics=intr, T_world_cam=np.eye(4), T_world_base=np.eye(4),
                                   truth={"laser": truth}, emitters=("laser",))
    u = np.arange(10, 20, dtype=np.float64)
    prof = StripeProfile(u, np.full(10, 30.0), np.ones(10), np.ones(10), np.zeros(10, np.int32), (W, H))
    pts = LaserPoints(np.c_[u / 100, np.zeros(10), np.ones(10)], u, np.full(10, 30.0), np.zeros(10, np.int32))
    obs = ObstacleMeasurement((Obstacle(0.8, 0.2, 0.1, -0.2, 0.2, 10, (10.0, 19.0)),), n_floor=5)
    stairs = StairMeasurement((StairStep(1, 0.9, 0.15, 0.15, 0.28, True, (12.0, 20.0), 8),), floor_level_m=0.0)
    st = StairTruth(steps=3, riser=0.16, tread=0.28, width=1.0, ascending=True, step_edges=np.zeros((3, 3)), yaw=0.0)
    ob = ObstacleTruth(kind="box", centre=np.array([1.0, 0, 0.1]), yaw=0.0, size=np.array([0.2, 0.4, 0.2]))
    rec = rr.RecordingStream("wheelsim", recording_id="laser-test")
    path = tmp_path / "laser.rrd"
    rec.save(str(path))
    rec.set_time("frame", sequence=0)
    rec.set_time("sim_time", duration=0.0)
    log_laser(rec, cap, profile=prof, points=pts, obstacles=obs, stairs=stairs, stairs_truth=st,
              mask=np.ones((H, W), bool), obstacle_truth=(ob,))
    rec.flush()
    rec.disconnect()
    ents = read_rrd(path)[None]["entities"]
    for p in ents:
        assert f"``{documented(p)}``" in S.__doc__ and f"`{documented(p)}`" in DOC, f"{p} is not documented"
    for p in (S.LASER_CAM, S.LASER_IMAGE, S.LASER_IMAGE + "/rgb", S.LASER_IMAGE + "/lit", S.LASER_IMAGE + "/mask",
              S.LASER_IMAGE + "/stripe", S.LASER_CAM + "/points", S.LASER_TRUTH + "/laser", S.LASER_BASE,
              S.LASER_BASE + "/laser/obstacles", S.LASER_BASE + "/laser/stairs", S.TRUTH_OBSTACLES,
              "laser/obstacles/distance_m", "laser/obstacles/height_m", "laser/obstacles/depth_m",
              "laser/stairs/riser_m", "laser/stairs/tread_m", "laser/stairs_truth/riser_m",
              "laser/stairs_truth/tread_m", S.LASER_LOG):
        assert ents.get(p) == (False, [0]), p
