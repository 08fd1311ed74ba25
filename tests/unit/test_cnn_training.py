"""Training is deterministic given seed + threads, resuming equals one run, ONNX equals torch."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")


def _toy(n: int = 8):
    g = np.random.default_rng(0)
    imgs = np.full((n, 120, 160, 3), 90, np.uint8)
    labels = []
    for i in range(n):
        x0, y0 = int(g.integers(0, 100)), int(g.integers(0, 70))
        w, h = int(g.integers(16, 50)), int(g.integers(16, 40))
        c = int(g.integers(0, 6))
        imgs[i, y0:y0 + h, x0:x0 + w] = (40 * c, 200 - 30 * c, 120)
        labels.append({"frame": i, "cls": c, "box": [x0, y0, x0 + w, y0 + h]})
    return imgs, labels


def _state(path):
    return torch.load(path, weights_only=True)


def test_same_seed_same_weights_and_resume(tmp_path):
    from benchmarks.cnn.train import train

    imgs, labels = _toy()
    kw = dict(seed=3, epochs=2, batch=4, threads=1, progress=False)
    train(imgs, labels, tmp_path / "a", **kw)
    train(imgs, labels, tmp_path / "b", **kw)
    a, b = _state(tmp_path / "a" / "detector.pt"), _state(tmp_path / "b" / "detector.pt")
    assert all(torch.equal(a[k], b[k]) for k in a)
    # Interrupted after epoch 0 (budget of 0 minutes), then resumed: the same weights.
    h = train(imgs, labels, tmp_path / "c", max_minutes=0.0, **kw)
    assert h["epochs_done"] == 1
    train(imgs, labels, tmp_path / "c", resume=True, **kw)
    c = _state(tmp_path / "c" / "detector.pt")
    assert all(torch.equal(a[k], c[k]) for k in a)
    d = train(imgs, labels, tmp_path / "d", **{**kw, "seed": 4})
    assert d["epochs_done"] == 2
    assert not all(torch.equal(a[k], v) for k, v in _state(tmp_path / "d" / "detector.pt").items())


def test_onnx_export_matches_torch(tmp_path):
    from benchmarks.cnn.train import export_onnx
    from perception.cnn.model import GridDetector

    torch.manual_seed(0)
    torch.save(GridDetector().state_dict(), tmp_path / "d.pt")
    assert export_onnx(tmp_path / "d.pt", tmp_path / "d.onnx") < 1e-4


def test_zoom_crop_maps_boxes_onto_the_pixels():
    from benchmarks.cnn.augment import zoom_crop

    img = np.zeros((3, 120, 160, 3), np.uint8)
    img[:, 50:70, 60:100] = 255
    boxes = [np.array([[60, 50, 100, 70], [0, 0, 4, 4]], np.float32) for _ in range(3)]
    ign = [np.zeros(2, bool) for _ in range(3)]
    same = zoom_crop(img, boxes, ign, np.random.default_rng(0), 0.0)
    assert same[0] is img
    out, nb, ni = zoom_crop(img, boxes, ign, np.random.default_rng(1), 1.0)
    for i in range(3):
        ys, xs = np.nonzero(out[i, :, :, 0] > 127)
        x0, y0, x1, y1 = nb[i][0]
        assert abs(xs.min() - x0) <= 1.5 and abs(xs.max() + 1 - x1) <= 1.5
        assert abs(ys.min() - y0) <= 1.5 and abs(ys.max() + 1 - y1) <= 1.5
        assert (x1 - x0) > 40 - 1e-3  # enlarged, never shrunk
    # the corner box leaves (or mostly leaves) the window in at least one draw: flagged ignored
    assert any(n[1] for n in ni) and not any(n[0] for n in ni)
