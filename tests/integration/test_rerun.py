"""Rerun recording end to end: a tiny sweep recorded to .rrd and read back with Rerun's own reader.

Read-back uses ``rerun.chunk.RrdReader`` directly (rerun-sdk 0.41), not the module's helpers, so a
bug in the helpers cannot hide a bug in the recording.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import rerun as rr

from benchmarks import viz_rerun as V
from benchmarks.cli import main
from scenarios.model import catalogue_path, load_catalogue
from core.errors import WheelsimError

REPO = Path(__file__).resolve().parents[2]
# t1_r04: true positives; neg_stairs_up: a negative scene (never a true positive); t1_r02: mixed
# in the current detector. The test checks there is at least one TP and one non-TP frame.
IDS = ["t1_r04_indoor_asc_30_0.8", "neg_stairs_up", "t1_r02_indoor_asc_10_0.5"]
FRAMES = 3

PER_FRAME = [V.CHAIR, V.CAMERA, V.RGB, V.DEPTH, V.POINTS, V.DETECTION + "/hull", V.DETECTION + "/corners",
             V.DETECTION + "/edges", V.DETECTION + "/start_pose", V.DETECTION + "/direction", V.IMAGE_DETECTION,
             V.IMAGE_TRUTH, V.OUTCOME + "/log", V.OUTCOME + "/summary", V.OUTCOME + "/flags/tp",
             V.OUTCOME + "/flags/fp", V.OUTCOME + "/flags/miss"]
STATIC = [V.WORLD, V.IMAGE, V.DEPTH_CAM, V.SCENARIO, V.CHAIR + "/footprint", V.CHAIR + "/geoms/boxes",
          V.SCENE_GEOMS + "/boxes"]


DOC = (REPO / "docs" / "rerun.md").read_text()


def _documented(path: str) -> str:
    """The documented form of an entity path (per-geom and per-body names as placeholders)."""
    parts = path.split("/")
    if "meshes" in parts:
        parts[parts.index("meshes") + 1:] = ["<geom>"]
    if path.startswith(V.SCENE_BODIES + "/"):
        parts[3] = "<body>"
    if path.startswith("world/laser/truth/"):
        parts[3:] = ["<emitter>"]
    return "/".join(parts)


def _yaml(tmp_path: Path) -> Path:
    import yaml

    cat = {s.id: s for n in ("table1", "negatives") for s in load_catalogue(catalogue_path(n))}
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump({"scenarios": [cat[i].model_copy(update={"frames": FRAMES}).model_dump(mode="json")
                                               for i in IDS]}))
    return p


def _read(path: Path) -> dict[str, dict]:
    """{recording name: {"id": recording id, "entities": {path: (static, sorted frames)}}}."""
    reader = rr.chunk.RrdReader(str(path))
    out = {}
    for entry in reader.recordings():
        assert entry.application_id == "wheelsim"
        name, ents = None, {}
        for chunk in reader.stream(store=entry).to_chunks():
            rb = chunk.to_record_batch()
            if chunk.entity_path == "/__properties":
                if "RecordingInfo:name" in rb.schema.names:
                    name = rb.column("RecordingInfo:name").to_pylist()[0][0]
                continue
            static, frames = ents.get(chunk.entity_path.lstrip("/"), (True, set()))
            if chunk.is_static:
                assert "frame" not in rb.schema.names
            else:
                assert {"frame", "sim_time"} <= set(chunk.timeline_names), chunk.entity_path
                frames = frames | set(rb.column("frame").to_pylist())
                static = False
            ents[chunk.entity_path.lstrip("/")] = (static, frames)
        out[name] = {"id": entry.recording_id, "entities": {k: (s, sorted(f)) for k, (s, f) in ents.items()}}
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """The tiny sweep recorded twice: every frame, and failures only."""
    tmp = tmp_path_factory.mktemp("rerun")
    cat = _yaml(tmp)
    common = ["table1", "--catalogue", str(cat), "--frames-scale", "1", "--workers", "1", "--no-progress"]
    assert main(common + ["--out", str(tmp / "all"), "--rerun", str(tmp / "all.rrd")]) == 0
    assert main(common + ["--out", str(tmp / "fail"), "--rerun", str(tmp / "fail.rrd"), "--rerun-only", "failures"]) == 0
    return tmp


def test_every_frame_of_every_scenario_is_recorded_with_the_documented_paths(recorded):
    recs = _read(recorded / "all.rrd")
    assert sorted(recs) == sorted(IDS)
    blueprints = rr.chunk.RrdReader(str(recorded / "all.rrd")).blueprints()
    assert len(blueprints) == 1 and blueprints[0].application_id == "wheelsim"
    for sid, rec in recs.items():
        ents = rec["entities"]
        for p in PER_FRAME:
            assert p in ents, f"{sid}: {p} missing"
            assert ents[p] == (False, list(range(FRAMES))), f"{sid}: {p} logged at {ents[p]}"
        for p in STATIC:
            assert p in ents and ents[p][0], f"{sid}: static {p} missing"
        # Every logged path is documented in the module docstring and in docs/rerun.md.
        for p in ents:
            assert f"``{_documented(p)}``" in V.__doc__, f"{p} is not in the module docstring"
            assert f"`{_documented(p)}`" in DOC, f"{p} is not in docs/rerun.md"
    # The module's reader agrees with Rerun's, also when filtered to one entity.
    mine = V.read_recordings(recorded / "all.rrd")
    assert {k: {p: f for p, (_, f) in r["entities"].items()} for k, r in recs.items()} == mine
    assert V.read_recordings(recorded / "all.rrd", [V.OUTCOME + "/log"]) == {
        k: {V.OUTCOME + "/log": list(range(FRAMES))} for k in IDS}
    # The ramp scenes have their truth polygon; the negative stairs scene none.
    assert "world/truth/ramps" in recs[IDS[0]]["entities"]
    assert "world/truth/ramps" not in recs["neg_stairs_up"]["entities"]
    df = pd.read_parquet(recorded / "all" / "records.parquet")
    errs = recs[IDS[0]]["entities"].get("errors/corner_max_m", (True, []))[1]
    assert errs == sorted(df[(df.scenario_id == IDS[0]) & df.corner_err_max_m.notna()].frame_index.tolist())


def test_failures_only_records_exactly_the_frames_that_were_not_true_positives(recorded):
    df = pd.read_parquet(recorded / "fail" / "records.parquet")
    assert (df.outcome == "tp").any() and (df.outcome != "tp").any(), \
        f"the tiny sweep must have TP and non-TP frames to test this; got {df.outcome.tolist()}"
    recs = _read(recorded / "fail.rrd")
    got = {(sid, f) for sid, r in recs.items() for f in r["entities"].get(V.RGB, (True, []))[1]}
    want = {(r.scenario_id, int(r.frame_index)) for r in df.itertuples() if r.outcome != "tp"}
    assert got == want
    # Same records as the full recording (recording never changes results).
    pd.testing.assert_frame_equal(df, pd.read_parquet(recorded / "all" / "records.parquet"))
    # A scenario with only true positives leaves an empty per-scenario file, not a recording.
    all_tp = [s for s in IDS if (df[df.scenario_id == s].outcome == "tp").all()]
    for s in all_tp:
        assert s not in recs
        files = list((recorded / "fail" / "rerun").glob(f"{s}__*.rrd"))
        assert len(files) == 1 and files[0].stat().st_size == 0
    assert all(r["id"].endswith("-failures") for r in recs.values())


def _rows(path: Path, recording: str, entity: str) -> dict[int, dict]:
    """{frame: {component column: value}} of one entity of one recording, read back with Rerun."""
    reader = rr.chunk.RrdReader(str(path))
    out = {}
    for entry in reader.recordings():
        chunks = reader.stream(store=entry).to_chunks()
        names = [c.to_record_batch().column("RecordingInfo:name").to_pylist()[0][0] for c in chunks
                 if c.entity_path == "/__properties" and "RecordingInfo:name" in c.to_record_batch().schema.names]
        if names != [recording]:
            continue
        for c in chunks:
            if c.entity_path != "/" + entity:
                continue
            d = c.to_record_batch().to_pydict()
            for i in range(c.num_rows):
                out[d["frame"][i] if "frame" in d else None] = {k: v[i] for k, v in d.items()}
    return out


def test_recorded_values_are_the_sweeps_frames(recorded):
    """What was logged is what the sweep computed, in the documented frames and units."""
    import argparse

    from benchmarks.commands.table1 import add_sweep_arguments, config_from_args
    from benchmarks.sweep import run_scenario
    from scipy.spatial.transform import Rotation
    from core.frame import depth_to_points, transform_points

    ap = argparse.ArgumentParser()
    add_sweep_arguments(ap)
    cfg = config_from_args(ap.parse_args(["--catalogue", str(recorded / "tiny.yaml"), "--frames-scale", "1",
                                          "--workers", "1"]))
    s = cfg.scenarios[0]
    rows, kept = run_scenario(s, cfg, keep_frames=True)
    path = recorded / "all.rrd"
    get = lambda ent: _rows(path, s.id, ent)  # noqa: E731
    cam, chair, pts, depth, rgb, corners = (get(e) for e in (V.CAMERA, V.CHAIR, V.POINTS, V.DEPTH, V.RGB,
                                                              V.DETECTION + "/corners"))
    opts = V.RecorderOptions()
    for i, (frame, result, truth, _) in enumerate(kept):
        T = np.eye(4)
        T[:3, :3] = np.asarray(cam[i]["Transform3D:mat3x3"][0]).reshape(3, 3, order="F")  # Rerun stores columns
        T[:3, 3] = cam[i]["Transform3D:translation"][0]
        assert np.allclose(T, frame.T_world_cam, atol=1e-6)
        assert np.allclose(chair[i]["Transform3D:translation"][0], truth.T_world_base[:3, 3], atol=1e-6)
        P = np.asarray(pts[i]["Points3D:positions"], dtype=np.float32)
        k = opts.cloud_stride
        want = depth_to_points(frame.depth[::k, ::k], type(frame.intrinsics)(
            *(np.shape(frame.depth[::k, ::k])[::-1]), frame.intrinsics.fx / k, frame.intrinsics.fy / k,
            frame.intrinsics.cx / k, frame.intrinsics.cy / k)).reshape(-1, 3)
        want = want[np.isfinite(want[:, 2])]
        assert P.shape == want.shape and np.allclose(P, want, atol=1e-5)
        # The cloud's pixels are the full image's pixels (0, k, 2k, ...): same rays as frame.points.
        full = frame.points[::k, ::k].reshape(-1, 3)
        assert np.allclose(P, full[np.isfinite(full[:, 2])], atol=1e-5)
        d = np.frombuffer(bytes(depth[i]["DepthImage:buffer"][0]), np.uint16).reshape(
            len(range(0, frame.intrinsics.height, opts.depth_stride)), -1) / 1000.0
        sub = frame.depth[::opts.depth_stride, ::opts.depth_stride]
        assert np.all(d[~np.isfinite(sub)] == 0) and np.allclose(d[np.isfinite(sub)], sub[np.isfinite(sub)], atol=1e-3)
        assert bytes(rgb[i]["Image:buffer"][0]) == frame.rgb.tobytes()
        C = np.asarray(corners[i]["Points3D:positions"]).reshape(-1, 6, 3)
        assert len(C) == len(result.detections)
        for c, det in zip(C, result.detections):
            assert np.allclose(c[:4], det.corners_cam, atol=1e-5)
            assert np.allclose(c[4:], [det.near_centre_cam, det.far_centre_cam], atol=1e-5)
        # Ramp-coloured points, mapped to the world with the logged transform, lie on the true ramp.
        cols = np.asarray(pts[i]["Points3D:colors"], dtype=np.uint32)
        ramp = np.isin(cols, [V._packed(V._GREEN), V._packed(V._ORANGE)])
        if result.detections and truth.ramps_world and rows[i]["outcome"] == "tp":
            assert ramp.sum() > 100
            r = truth.ramps_world[0]
            W = transform_points(T, P[ramp])
            off = np.abs((W - r.corners[0]) @ r.normal)
            assert np.median(off) < 0.02, np.median(off)
    # Chair capsules (rollers): Rerun's capsule runs from its translation along its +z.
    from core.frame import invert_transform
    from sim.scene import build_scene

    scene = build_scene(s)
    caps = _rows(path, s.id, V.CHAIR + "/geoms/capsules")[None]
    T_base_world = invert_transform(V._body_T(scene.data, scene.chair_body))
    m, dd = scene.model, scene.data
    import mujoco

    chair = V._body_subtree(m, scene.chair_body)
    ids = [g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in chair and int(m.geom_group[g]) == 2
           and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
    assert len(ids) == len(caps["Capsules3D:lengths"]) > 0
    for g, t, q, L in zip(ids, caps["Capsules3D:translations"], caps["Capsules3D:quaternions"],
                          caps["Capsules3D:lengths"]):
        a = np.asarray(t) + Rotation.from_quat(q).as_matrix() @ [0, 0, L]
        R = dd.geom_xmat[g].reshape(3, 3)
        ends = [dd.geom_xpos[g] + sgn * m.geom_size[g][1] * R[:, 2] for sgn in (-1, 1)]
        ends = transform_points(T_base_world, np.array(ends))
        assert np.allclose([t, a], ends, atol=1e-5)


def test_view_prints_where_the_recording_is_without_a_display(recorded, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(recorded / "all.rrd")]) == 0
    out = capsys.readouterr().out
    assert "no display" in out and str(recorded / "all.rrd") in out and "3 recording(s), 9 frame(s)" in out
    assert f"{V.rerun_cli()} {recorded / 'all.rrd'}" in out
    # A run directory: its per-scenario files, opened with the blueprint.
    assert main(["view", str(recorded / "all")]) == 0
    out = capsys.readouterr().out
    assert out.count("__") >= len(IDS) and "wheelsim.rbl" in out
    assert (recorded / "all" / "rerun" / "wheelsim.rbl").stat().st_size > 0
    assert main(["view", str(recorded / "nowhere")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_view_starts_the_viewer_where_a_display_exists(recorded, monkeypatch, capsys):
    import benchmarks.commands.view as view

    calls = []
    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(view.subprocess, "call", lambda cmd, env=None: calls.append((cmd, env)) or 0)
    assert main(["view", str(recorded / "all.rrd")]) == 0
    assert calls and calls[0][0] == [V.rerun_cli(), str(recorded / "all.rrd")]
    assert calls[0][1]["RERUN_ANALYTICS"] == "0"


def test_merge_skips_empty_files_and_rejects_a_broken_one(tmp_path):
    assert V.merge_recordings([], tmp_path / "none.rrd").exists()
    assert rr.chunk.RrdReader(str(tmp_path / "none.rrd")).recordings() == []
    empty = tmp_path / "empty.rrd"
    empty.write_bytes(b"")
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"not a recording")
    assert V.merge_recordings([empty], tmp_path / "m.rrd").exists()
    with pytest.raises(WheelsimError, match="bad.rrd"):
        V.merge_recordings([empty, bad], tmp_path / "m2.rrd")
    assert not (tmp_path / "m2.rrd").exists()


def test_recording_off_never_imports_rerun():
    code = (
        "import sys, yaml\n"
        "from pathlib import Path\n"
        "from benchmarks.sweep import SweepConfig, run_sweep\n"
        "from scenarios.model import catalogue_path, load_catalogue\n"
        "s = load_catalogue(catalogue_path('table1'))[3].model_copy(update={'frames': 1})\n"
        "import tempfile\n"
        "run_sweep(SweepConfig(scenarios=(s,), workers=1, min_frames=1), Path(tempfile.mkdtemp()), progress=False)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rerun', 'rerun_bindings', 'benchmarks.viz_rerun')"
        " or m == 'benchmarks.viz_rerun')\n"
        "print('LOADED', bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    env = dict(os.environ, MUJOCO_GL="egl", RERUN_ANALYTICS="0")
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr[-2000:]
    assert "LOADED []" in p.stdout


# ------------------------------------------------------------------------------------------------
# pieces


def test_recorder_options_from_env():
    assert V.RecorderOptions.from_env("") == V.RecorderOptions()
    o = V.RecorderOptions.from_env("cloud_stride=1, depth_stride=1,jpeg_quality=90,clean_depth=yes")
    assert (o.cloud_stride, o.depth_stride, o.jpeg_quality, o.clean_depth) == (1, 1, 90, True)
    for bad in ("cloud_stride=0", "nonsense=1", "depth_stride=x", "jpeg_quality=101", "cloud_stride"):
        with pytest.raises(WheelsimError):
            V.RecorderOptions.from_env(bad)


def test_ramp_inlier_mask_is_the_plane_band_inside_the_hull():
    from perception.ramp import RampDetection

    # A 1 m x 2 m level rectangle at y = 1 (camera frame, y down: the normal "up" is -y).
    corners = np.array([[-0.5, 1.0, 4.0], [0.5, 1.0, 4.0], [0.5, 1.0, 2.0], [-0.5, 1.0, 2.0]])
    d = RampDetection(
        corners_cam=corners, normal_cam=[0, -1, 0], centroid_cam=[0, 1, 3], near_centre_cam=[0, 1, 2],
        far_centre_cam=[0, 1, 4], slope_vec_cam=[0, 0, 1], run_vec_cam=[0, 0, 1], slope_rad=0.0, ascending=True,
        cross_slope_rad=0.0, width_m=1.0, length_m=2.0, traversable=True, reasons=(), start_pose_cam=[0, 1, 1.25],
        travel_dir_cam=[0, 0, 1], left_edge_cam=corners[[3, 0]], right_edge_cam=corners[[2, 1]], n_inliers=100)
    P = np.array([[0, 1, 3], [0.4, 1.02, 2.1], [0.6, 1, 3], [0, 1, 4.2], [0, 1.05, 3], [0, 0.98, 3.9]], np.float32)
    assert V.ramp_inlier_mask(P, [d], tol_m=0.03).tolist() == [0, 0, -1, -1, -1, 0]
    # Reversed corner order (the opposite winding) gives the same answer.
    d2 = RampDetection.from_dict({**d.to_dict(), "corners_cam": corners[::-1].tolist()})
    assert V.ramp_inlier_mask(P, [d2], tol_m=0.03).tolist() == [0, 0, -1, -1, -1, 0]


def test_projection_cuts_edges_behind_the_camera():
    from core.frame import CameraIntrinsics

    intr = CameraIntrinsics.from_fovy(640, 480, math.radians(45))
    strips = V._project_strips([np.array([[0, 0, 2.0], [0, 0, -2.0]])], intr)
    assert len(strips) == 1 and np.allclose(strips[0][0], [intr.cx, intr.cy])
    assert V._project_strips([np.array([[0, 0, -1.0], [1, 0, -2.0]])], intr) == []


def test_laser_results_are_logged(tmp_path):
    """The typed laser results of sim/laser*.py and perception/laser_*.py, logged by log_laser."""
    laser = pytest.importorskip("sim.laser")
    laser_scene = pytest.importorskip("sim.laser_scene")
    from perception.laser import LaserPoints
    from perception.laser import Obstacle, ObstacleMeasurement, StairMeasurement, StairStep
    from perception.laser import StripeProfile
    from core.frame import CameraIntrinsics
    from sim.props import ObstacleTruth, StairTruth

    H, W = 48, 64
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
    V.log_laser(rec, cap, profile=prof, points=pts, obstacles=obs, stairs=stairs, stairs_truth=st,
                mask=np.ones((H, W), bool), obstacle_truth=(ob,))
    rec.flush()
    rec.disconnect()
    ents = _read(path)[None]["entities"]
    for p in ents:
        assert f"``{_documented(p)}``" in V.__doc__ and f"`{_documented(p)}`" in DOC, f"{p} is not documented"
    for p in (V.LASER_CAM, V.LASER_IMAGE, V.LASER_IMAGE + "/rgb", V.LASER_IMAGE + "/lit", V.LASER_IMAGE + "/mask",
              V.LASER_IMAGE + "/stripe", V.LASER_CAM + "/points", "world/laser/truth/laser", "world/base",
              "world/base/laser/obstacles", "world/base/laser/stairs", "world/truth/obstacles",
              "laser/obstacles/distance_m", "laser/obstacles/height_m", "laser/obstacles/depth_m",
              "laser/stairs/riser_m", "laser/stairs/tread_m", "laser/stairs_truth/riser_m", V.LASER_LOG):
        assert ents.get(p) == (False, [0]), p
