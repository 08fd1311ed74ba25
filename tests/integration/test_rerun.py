"""Rerun recording end to end: a tiny sweep recorded to .rrd and read back with Rerun's own reader.

Read-back uses ``rerun.chunk.RrdReader`` directly (rerun-sdk 0.41), not the package's helpers, so a
bug in the helpers cannot hide a bug in the recording. The sink fed with hand-made records (no
simulator at all) is tested in ``test_rerun_records.py``.
"""

from __future__ import annotations

import os
from pathlib import Path
import stat
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import rerun as rr

from benchmarks.cli import main
from benchmarks.viz import schema as S
from benchmarks.viz.rrd import merge_recordings, read_recordings, rerun_cli
from core.errors import WheelsimError
from scenarios.model import catalogue_path, load_catalogue
from tests.integration.rerun_read import DOC, documented, entity_rows, read_rrd

REPO = Path(__file__).resolve().parents[2]
# t1_r04: true positives; neg_stairs_up: a negative scene (never a true positive); t1_r02: mixed
# in the current detector. The test checks there is at least one TP and one non-TP frame.
IDS = ["t1_r04_indoor_asc_30_0.8", "neg_stairs_up", "t1_r02_indoor_asc_10_0.5"]
FRAMES = 3

PER_FRAME = [S.CHAIR, S.CAMERA, S.RGB, S.DEPTH, S.POINTS, S.DETECTION + "/hull", S.DETECTION + "/corners",
             S.DETECTION + "/edges", S.DETECTION + "/start_pose", S.DETECTION + "/direction", S.IMAGE_DETECTION,
             S.IMAGE_TRUTH, S.OUTCOME_LOG, S.OUTCOME + "/summary", S.OUTCOME + "/flags/tp",
             S.OUTCOME + "/flags/fp", S.OUTCOME + "/flags/miss"]
STATIC = [S.WORLD, S.IMAGE, S.DEPTH_CAM, S.SCENARIO, S.CHAIR + "/footprint", S.CHAIR + "/geoms/boxes",
          S.SCENE_GEOMS + "/boxes"]

def _yaml(tmp_path: Path) -> Path:
    import yaml

    cat = {s.id: s for n in ("table1", "negatives") for s in load_catalogue(catalogue_path(n))}
    p = tmp_path / "tiny.yaml"
    p.write_text(yaml.safe_dump({"scenarios": [cat[i].model_copy(update={"frames": FRAMES}).model_dump(mode="json")
                                               for i in IDS]}))
    return p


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
    recs = read_rrd(recorded / "all.rrd")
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
        # Every logged path is documented in the schema's docstring and in docs/rerun.md.
        for p in ents:
            assert f"``{documented(p)}``" in S.__doc__, f"{p} is not in the schema docstring"
            assert f"`{documented(p)}`" in DOC, f"{p} is not in docs/rerun.md"
    # The package's reader agrees with Rerun's, also when filtered to one entity.
    mine = read_recordings(recorded / "all.rrd")
    assert {k: {p: f for p, (_, f) in r["entities"].items()} for k, r in recs.items()} == mine
    assert read_recordings(recorded / "all.rrd", [S.OUTCOME_LOG]) == {k: {S.OUTCOME_LOG: list(range(FRAMES))}
                                                                      for k in IDS}
    # The ramp scenes have their truth polygon (and, outdoors, a rough surface); the stairs scene none.
    assert "world/truth/ramps" in recs[IDS[0]]["entities"]
    assert "world/truth/ramps" not in recs["neg_stairs_up"]["entities"]
    df = pd.read_parquet(recorded / "all" / "records.parquet")
    errs = recs[IDS[0]]["entities"].get("errors/corner_max_m", (True, []))[1]
    assert errs == sorted(df[(df.scenario_id == IDS[0]) & df.corner_err_max_m.notna()].frame_index.tolist())


def test_failures_only_records_exactly_the_frames_that_were_not_true_positives(recorded):
    df = pd.read_parquet(recorded / "fail" / "records.parquet")
    assert (df.outcome == "tp").any() and (df.outcome != "tp").any(), \
        f"the tiny sweep must have TP and non-TP frames to test this; got {df.outcome.tolist()}"
    recs = read_rrd(recorded / "fail.rrd")
    got = {(sid, f) for sid, r in recs.items() for f in r["entities"].get(S.RGB, (True, []))[1]}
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


def test_recorded_values_are_the_sweeps_frames(recorded):
    """What was logged is what the sweep computed, in the documented frames and units."""
    import mujoco
    from scipy.spatial.transform import Rotation

    from benchmarks.sweep import SweepConfig, run_scenario
    from core.frame import CameraIntrinsics, depth_to_points, invert_transform, transform_points
    from sim.scene import build_scene

    cfg = SweepConfig(scenarios=tuple(load_catalogue(recorded / "tiny.yaml")), frames_scale=1.0, workers=1)
    s = cfg.scenarios[0]
    rows, kept = run_scenario(s, cfg, keep_frames=True)
    path = recorded / "all.rrd"
    get = lambda ent: entity_rows(path, s.id, ent)  # noqa: E731
    cam, chair, pts, depth, rgb, corners = (get(e) for e in (S.CAMERA, S.CHAIR, S.POINTS, S.DEPTH, S.RGB,
                                                              S.DETECTION + "/corners"))
    cloud_stride, depth_stride = 4, 2  # RecorderOptions() defaults, what the sweep records with
    for i, (frame, result, truth, _) in enumerate(kept):
        T = np.eye(4)
        T[:3, :3] = np.asarray(cam[i]["Transform3D:mat3x3"][0]).reshape(3, 3, order="F")  # Rerun stores columns
        T[:3, 3] = cam[i]["Transform3D:translation"][0]
        assert np.allclose(T, frame.T_world_cam, atol=1e-6)
        assert np.allclose(chair[i]["Transform3D:translation"][0], truth.T_world_base[:3, 3], atol=1e-6)
        P = np.asarray(pts[i]["Points3D:positions"], dtype=np.float32)
        k, intr = cloud_stride, frame.intrinsics
        sub = frame.depth[::k, ::k]
        want = depth_to_points(sub, CameraIntrinsics(sub.shape[1], sub.shape[0], intr.fx / k, intr.fy / k,
                                                     intr.cx / k, intr.cy / k)).reshape(-1, 3)
        want = want[np.isfinite(want[:, 2])]
        assert P.shape == want.shape and np.allclose(P, want, atol=1e-5)
        # The cloud's pixels are the full image's pixels (0, k, 2k, ...): same rays as frame.points.
        full = frame.points[::k, ::k].reshape(-1, 3)
        assert np.allclose(P, full[np.isfinite(full[:, 2])], atol=1e-5)
        d = np.frombuffer(bytes(depth[i]["DepthImage:buffer"][0]), np.uint16).reshape(
            len(range(0, intr.height, depth_stride)), -1) / 1000.0
        sub = frame.depth[::depth_stride, ::depth_stride]
        assert np.all(d[~np.isfinite(sub)] == 0) and np.allclose(d[np.isfinite(sub)], sub[np.isfinite(sub)], atol=1e-3)
        assert bytes(rgb[i]["Image:buffer"][0]) == frame.rgb.tobytes()
        C = np.asarray(corners[i]["Points3D:positions"]).reshape(-1, 6, 3)
        assert len(C) == len(result.detections)
        for c, det in zip(C, result.detections):
            assert np.allclose(c[:4], det.corners_cam, atol=1e-5)
            assert np.allclose(c[4:], [det.near_centre_cam, det.far_centre_cam], atol=1e-5)
    assert any(len(r.detections) for _, r, _, _ in kept), "the first scenario must have detections to check"
    # Chair capsules (rollers), in the base frame: Rerun's capsule runs from its translation along +z.
    scene = build_scene(s)
    m, dd = scene.model, scene.data
    caps = entity_rows(path, s.id, S.CHAIR + "/geoms/capsules")[None]
    T_base_world = np.eye(4)
    T_base_world[:3, :3], T_base_world[:3, 3] = dd.xmat[scene.chair_body].reshape(3, 3), dd.xpos[scene.chair_body]
    T_base_world = invert_transform(T_base_world)
    chair_bodies = {b for b in range(m.nbody) if b == scene.chair_body or int(m.body_rootid[b]) == scene.chair_body}
    ids = [g for g in range(m.ngeom) if int(m.geom_bodyid[g]) in chair_bodies and int(m.geom_group[g]) == 2
           and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_CAPSULE]
    assert len(ids) == len(caps["Capsules3D:lengths"]) > 0
    for g, t, q, L in zip(ids, caps["Capsules3D:translations"], caps["Capsules3D:quaternions"],
                          caps["Capsules3D:lengths"]):
        a = np.asarray(t) + Rotation.from_quat(q).as_matrix() @ [0, 0, L]
        R = dd.geom_xmat[g].reshape(3, 3)
        ends = transform_points(T_base_world, np.array([dd.geom_xpos[g] + sgn * m.geom_size[g][1] * R[:, 2]
                                                        for sgn in (-1, 1)]))
        assert np.allclose([t, a], ends, atol=1e-5)


def test_view_prints_where_the_recording_is_without_a_display(recorded, monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["view", str(recorded / "all.rrd")]) == 0
    out = capsys.readouterr().out
    assert "no display" in out and str(recorded / "all.rrd") in out and "3 recording(s), 9 frame(s)" in out
    assert f"{rerun_cli()} {recorded / 'all.rrd'}" in out
    # A run directory: its per-scenario files; nothing is written into it.
    before = sorted(p.relative_to(recorded) for p in (recorded / "all").rglob("*"))
    assert main(["view", str(recorded / "all")]) == 0
    out = capsys.readouterr().out
    assert out.count("__") >= len(IDS) and "blueprint" in out
    assert sorted(p.relative_to(recorded) for p in (recorded / "all").rglob("*")) == before
    assert main(["view", str(recorded / "nowhere")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_view_print_reads_a_read_only_run_directory(recorded, tmp_path, capsys):
    import shutil

    ro = tmp_path / "ro"
    shutil.copytree(recorded / "fail", ro)
    modes = []
    for p in [ro, *ro.rglob("*")]:
        modes.append((p, p.stat().st_mode))
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    try:
        assert main(["view", "--print", str(ro)]) == 0
        assert "--print given" in capsys.readouterr().out
    finally:
        for p, mode in reversed(modes):
            p.chmod(mode)


def test_view_of_a_file_that_is_not_a_recording_is_a_clear_error(tmp_path, capsys):
    bad = tmp_path / "garbage.rrd"
    bad.write_bytes(b"this is not a Rerun recording\n" * 10)
    assert main(["view", "--print", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "garbage.rrd" in err and "not a readable Rerun recording" in err and "Traceback" not in err
    run_dir = tmp_path / "run"
    (run_dir / "rerun").mkdir(parents=True)
    (run_dir / "rerun" / "x__k__all.rrd").write_bytes(os.urandom(4096))
    assert main(["view", str(run_dir)]) == 2
    assert "x__k__all.rrd" in capsys.readouterr().err
    assert main(["view", str(tmp_path / "notes.txt")]) == 2  # no such file
    (tmp_path / "notes.txt").write_text("hello")
    assert main(["view", str(tmp_path / "notes.txt")]) == 2
    assert "expected a .rrd file" in capsys.readouterr().err


def test_view_starts_the_viewer_where_a_display_exists(recorded, monkeypatch):
    import benchmarks.commands.view as view

    calls = []

    def fake_call(cmd, env=None):
        calls.append((cmd, env, [Path(c).exists() for c in cmd]))
        return 0

    monkeypatch.setenv("DISPLAY", ":0")
    monkeypatch.setattr(view.subprocess, "call", fake_call)
    assert main(["view", str(recorded / "all.rrd")]) == 0
    assert calls[0][0] == [rerun_cli(), str(recorded / "all.rrd")]
    assert calls[0][1]["RERUN_ANALYTICS"] == "0"
    # A run directory: the blueprint comes first, from a temporary folder outside the run directory.
    assert main(["view", str(recorded / "all")]) == 0
    cmd, _, existed = calls[1]
    bp = Path(cmd[1])
    assert bp.suffix == ".rbl" and existed[1] and not bp.exists() and recorded not in bp.parents
    assert len(cmd) == 2 + len(IDS)


def test_merge_skips_empty_files_and_rejects_a_broken_one(tmp_path):
    assert merge_recordings([], tmp_path / "none.rrd").exists()
    assert rr.chunk.RrdReader(str(tmp_path / "none.rrd")).recordings() == []
    empty = tmp_path / "empty.rrd"
    empty.write_bytes(b"")
    bad = tmp_path / "bad.rrd"
    bad.write_bytes(b"not a recording")
    assert merge_recordings([empty], tmp_path / "m.rrd").exists()
    with pytest.raises(WheelsimError, match="bad.rrd"):
        merge_recordings([empty, bad], tmp_path / "m2.rrd")
    assert not (tmp_path / "m2.rrd").exists()


def test_recording_off_never_imports_rerun():
    code = (
        "import sys\n"
        "from pathlib import Path\n"
        "from benchmarks.sweep import SweepConfig, run_sweep\n"
        "from scenarios.model import catalogue_path, load_catalogue\n"
        "s = load_catalogue(catalogue_path('table1'))[3].model_copy(update={'frames': 1})\n"
        "import tempfile\n"
        "run_sweep(SweepConfig(scenarios=(s,), workers=1, min_frames=1), Path(tempfile.mkdtemp()), progress=False)\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in ('rerun', 'rerun_bindings')"
        " or m.startswith('benchmarks.viz'))\n"
        "print('LOADED', bad)\n"
        "sys.exit(1 if bad else 0)\n"
    )
    env = dict(os.environ, MUJOCO_GL="egl", RERUN_ANALYTICS="0")
    p = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stdout + p.stderr[-2000:]
    assert "LOADED []" in p.stdout
