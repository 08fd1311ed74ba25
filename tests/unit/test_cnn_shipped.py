"""The shipped weights (models/cnn) still reach the shipped metrics on the small fixed test set,
ONNX and torch agree on a real frame, and detect-obstacles' exit codes."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from perception.cnn.infer import MODEL_DIR


@pytest.fixture(scope="module")
def manifest():
    path = MODEL_DIR / "manifest.json"
    assert path.is_file(), "models/cnn/manifest.json missing: run `wheelsim train-cnn --ship`"
    return json.loads(path.read_text())


def test_manifest_records_how_the_weights_were_made(manifest):
    for key in ("classes", "input_size", "data", "training", "commit", "metrics"):
        assert key in manifest
    assert manifest["training"]["epochs_done"] >= 1 and manifest["data"]["train_images"] > 0
    assert sum(f.stat().st_size for f in MODEL_DIR.iterdir()) < 5e6


def _chain_cpu_s(stage: dict | None) -> float:
    """Training CPU seconds of a manifest's stage and every stage before it."""
    if not stage or not stage.get("training"):
        return 0.0
    return sum(h["cpu_s"] for h in stage["training"]["history"]) + _chain_cpu_s(stage.get("previous_stage"))


def test_training_budget_of_the_shipped_chain(manifest):
    # issue 13: under 20 minutes of training on this 2-core machine, every stage counted
    cpu = _chain_cpu_s(manifest)
    assert 0.0 < cpu < 1200.0, f"shipped weights took {cpu:.0f} s of training CPU in all stages"


@pytest.fixture(scope="module")
def fixed_set():
    """The small fixed test set (benchmarks.cnn.evaluate.FIXED_TEST), rendered afresh once."""
    from benchmarks.cnn.data import generate
    from benchmarks.cnn.evaluate import FIXED_TEST

    return generate(FIXED_TEST["seed"], FIXED_TEST["split"], FIXED_TEST["n"], None, progress=False)


def test_shipped_weights_reach_the_shipped_metrics(manifest, fixed_set):
    from dataclasses import replace

    from benchmarks.cnn.evaluate import evaluate_set
    from perception.cnn.infer import Detector

    det = Detector()
    got = evaluate_set(det, *fixed_set, det.classes)
    want = manifest["metrics"]["fixed_test"]
    assert got["objects"] == want["objects"]
    assert got["mAP50"] >= want["mAP50"] - 0.01
    assert got["accuracy"] >= want["accuracy"] - 0.01
    # The check can fail: the same weights keeping only near-certain boxes fall below the
    # shipped figures (v9: mAP@0.5 0.64, accuracy 0.68 on these 84 objects).
    det.params = replace(det.params, score_threshold=0.95)
    weak = evaluate_set(det, *fixed_set, det.classes)
    assert weak["mAP50"] < want["mAP50"] - 0.01 and weak["accuracy"] < want["accuracy"] - 0.01


@pytest.fixture(scope="module")
def frame_png(tmp_path_factory):
    from sim.cnn_scenes import FrameConfig, Placement, PoolScene

    cfg = FrameConfig("wheelchair", (Placement("box", 1.4, 0.1, 0.2, (0.3, 0.45, 0.45), (0.7, 0.5, 0.3)),))
    with PoolScene(640, 480) as pool:
        rgb = pool.render(cfg, np.random.default_rng(0)).rgb
    p = tmp_path_factory.mktemp("cnn") / "frame.png"
    cv2.imwrite(str(p), rgb[..., ::-1])
    return p, rgb


def test_onnx_and_torch_backends_agree(frame_png):
    from perception.cnn.infer import Detector, preprocess

    _, rgb = frame_png
    a, b = Detector(backend="onnx"), Detector(backend="torch")
    x = preprocess(rgb, a.params.input_size)
    np.testing.assert_allclose(a.raw(x), b.raw(x), atol=1e-4)
    assert a.detect(rgb) == a.detect(rgb)


def test_detect_obstacles_cli(frame_png, tmp_path, capsys):
    from benchmarks.cli import main

    p, _ = frame_png
    assert main(["detect-obstacles", str(p), "--robot", "wheelchair"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["robot"] == "wheelchair" and out["image_size"] == [640, 480]
    for o in out["obstacles"]:
        assert o["cls"] in ("box", "shoe", "human", "stairs", "robot", "wall") and len(o["box"]) == 4
    empty = tmp_path / "empty.png"
    empty.write_bytes(b"")
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"not a png at all")
    grey = tmp_path / "grey.png"
    cv2.imwrite(str(grey), np.zeros((48, 64), np.uint8))
    deep = tmp_path / "deep.png"
    cv2.imwrite(str(deep), np.zeros((48, 64, 3), np.uint16))
    tiny = tmp_path / "tiny.png"
    cv2.imwrite(str(tiny), np.zeros((4, 4, 3), np.uint8))
    for bad in (tmp_path / "missing.png", empty, junk, grey, deep, tiny, tmp_path):
        assert main(["detect-obstacles", str(bad)]) == 2
        assert "error" in capsys.readouterr().err
