"""Training the grid detector from scratch on the CPU: targets, loss, augmentation, checkpoints.

Targets (per stride-8 cell, anchor-free): a cell is positive for a labelled box when its centre
lies inside the box and within the box's central region (|dx| <= max(1.5 cells, 0.3 w), same in
y; the cell holding the box centre always counts); a cell claimed by two boxes takes the smaller.
Positive cells learn objectness 1, the class and the distances (l, t, r, b) to the box edges.

Labels too small or hidden to learn from (:data:`MIN_TRAIN_PX`) are ignored: no positive, and
no background either around them.

Loss (the paper's eqs. 3-6 have the same three parts: coordinates, confidence, class):
* coordinates: 1 - GIoU of the decoded box (the paper's squared error on x, y, w, h is scale
  dependent: a 2-pixel error matters for a shoe and not for a wall; GIoU is not);
* confidence: binary cross-entropy over every cell (the paper's squared error on C);
* class: cross-entropy on positive cells (the paper's squared error on p(c)).
Each summed and divided by the number of positive cells.

Augmentation (:mod:`benchmarks.cnn.augment`): flip and a photometric camera chain (colour
jitter, defocus, Bayer mosaic/demosaic, sensor noise, JPEG); then the run-time input auto-gain
(:func:`perception.cnn.infer.to_input`), so training and inference see the same transform.

Determinism: ``torch.manual_seed(seed)`` before the weights, the epoch's batch order and
augmentation from ``core.seeding.rng(seed, "cnn_train", epoch)``, deterministic torch kernels,
a fixed thread count: the same seed and thread count give the same weights. A checkpoint is
written after every epoch and ``resume=True`` continues from it (same result as one run).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import time

import numpy as np

from core.seeding import rng as seeded_rng

STRIDE = 8


def build_targets(boxes: list[np.ndarray], classes: list[np.ndarray], grid: tuple[int, int],
                  ignore: list[np.ndarray] | None = None) -> tuple[np.ndarray, ...]:
    """Per-image cell targets: obj (B, Hc, Wc) float32, cls (B, Hc, Wc) int64 (-1 = none),
    ltrb (B, 4, Hc, Wc) float32 in cell units, the matched boxes (B, 4, Hc, Wc) in pixels and
    the objectness weight (B, Hc, Wc) float32.

    ``ignore`` (per image, one flag per box): boxes too small or too hidden to learn from (see
    :data:`MIN_TRAIN_PX`); they are no positives, and the cells holding their centre and the
    cells inside them that no other box claims get objectness weight 0 (neither object nor
    background: a detection there is not punished)."""
    hc, wc = grid
    B = len(boxes)
    wobj = np.ones((B, hc, wc), np.float32)
    obj = np.zeros((B, hc, wc), np.float32)
    cls = np.full((B, hc, wc), -1, np.int64)
    ltrb = np.zeros((B, 4, hc, wc), np.float32)
    gbox = np.zeros((B, 4, hc, wc), np.float32)
    cy, cx = np.meshgrid((np.arange(hc) + 0.5) * STRIDE, (np.arange(wc) + 0.5) * STRIDE, indexing="ij")
    for b in range(B):
        bx = np.asarray(boxes[b], np.float32).reshape(-1, 4)
        if bx.shape[0] == 0:
            continue
        area = (bx[:, 2] - bx[:, 0]) * (bx[:, 3] - bx[:, 1])
        best = np.full((hc, wc), np.inf, np.float32)
        ign = np.zeros(bx.shape[0], bool) if ignore is None else np.asarray(ignore[b], bool).reshape(-1)
        for k in np.flatnonzero(ign):
            x0, y0, x1, y1 = bx[k]
            m = (cx > x0 - STRIDE / 2) & (cx < x1 + STRIDE / 2) & (cy > y0 - STRIDE / 2) & (cy < y1 + STRIDE / 2)
            m[min(int(0.5 * (y0 + y1) // STRIDE), hc - 1), min(int(0.5 * (x0 + x1) // STRIDE), wc - 1)] = True
            wobj[b][m] = 0.0
        for k in np.argsort(-area):  # large first, smaller ones overwrite
            if ign[k]:
                continue
            x0, y0, x1, y1 = bx[k]
            mx, my = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
            rx, ry = max(1.5 * STRIDE, 0.3 * (x1 - x0)), max(1.5 * STRIDE, 0.3 * (y1 - y0))
            m = (cx > x0) & (cx < x1) & (cy > y0) & (cy < y1) & (np.abs(cx - mx) <= rx) & (np.abs(cy - my) <= ry)
            ci, cj = min(int(my // STRIDE), hc - 1), min(int(mx // STRIDE), wc - 1)
            m[ci, cj] = True
            m &= area[k] <= best
            best[m] = area[k]
            obj[b][m] = 1.0
            cls[b][m] = int(classes[b][k])
            for q, v in enumerate(((cx - x0), (cy - y0), (x1 - cx), (y1 - cy))):
                ltrb[b, q][m] = np.maximum(v[m], 0.25 * STRIDE) / STRIDE
            gbox[b, :, m] = bx[k]
            wobj[b][m] = 1.0
    return obj, cls, ltrb, gbox, wobj


def detection_loss(out, obj_t, cls_t, gbox_t, wobj_t=None):
    """(total, parts dict) of the loss (module docstring) for raw outputs (B, 5 + C, Hc, Wc);
    ``wobj_t``: per-cell objectness weights (0 = ignored cell; default all 1)."""
    import torch
    import torch.nn.functional as F

    B, _, hc, wc = out.shape
    pos = obj_t > 0.5
    npos = max(1.0, float(pos.sum()))
    l_obj = F.binary_cross_entropy_with_logits(out[:, 0], obj_t, weight=wobj_t, reduction="sum") / npos
    if not bool(pos.any()):
        z = out.sum() * 0.0
        return l_obj + z, {"obj": float(l_obj.detach()), "box": 0.0, "cls": 0.0}
    logits = out[:, 5:].permute(0, 2, 3, 1)[pos]
    l_cls = F.cross_entropy(logits, cls_t[pos], reduction="sum") / npos
    cy, cx = torch.meshgrid((torch.arange(hc) + 0.5) * STRIDE, (torch.arange(wc) + 0.5) * STRIDE, indexing="ij")
    d = torch.exp(out[:, 1:5].clamp(-8.0, 4.0)) * STRIDE
    px0, py0 = cx - d[:, 0], cy - d[:, 1]
    px1, py1 = cx + d[:, 2], cy + d[:, 3]
    pb = torch.stack([px0, py0, px1, py1], dim=1).permute(0, 2, 3, 1)[pos]
    gb = gbox_t.permute(0, 2, 3, 1)[pos]
    iw = (torch.minimum(pb[:, 2], gb[:, 2]) - torch.maximum(pb[:, 0], gb[:, 0])).clamp(min=0)
    ih = (torch.minimum(pb[:, 3], gb[:, 3]) - torch.maximum(pb[:, 1], gb[:, 1])).clamp(min=0)
    inter = iw * ih
    ap = (pb[:, 2] - pb[:, 0]) * (pb[:, 3] - pb[:, 1])
    ag = (gb[:, 2] - gb[:, 0]) * (gb[:, 3] - gb[:, 1])
    union = ap + ag - inter + 1e-6
    cw = torch.maximum(pb[:, 2], gb[:, 2]) - torch.minimum(pb[:, 0], gb[:, 0])
    ch = torch.maximum(pb[:, 3], gb[:, 3]) - torch.minimum(pb[:, 1], gb[:, 1])
    carea = cw * ch + 1e-6
    giou = inter / union - (carea - union) / carea
    l_box = (1.0 - giou).sum() / npos
    total = l_obj + l_cls + 2.0 * l_box
    return total, {"obj": float(l_obj.detach()), "box": float(l_box.detach()), "cls": float(l_cls.detach())}


#: Labels with fewer visible pixels than this at the network input (160 x 120), or a box side
#: under MIN_TRAIN_SIDE px, are ignored in training (no positive, no background): version 1
#: trained on every label of >= 12 px, objects of 2 x 6 px a stride-8 cell cannot resolve,
#: which taught the network to fire on texture specks (222 false "box" alarms on the test set).
MIN_TRAIN_PX, MIN_TRAIN_SIDE = 24, 3


def _group(labels: list[dict], n: int) -> tuple[list[np.ndarray], list[np.ndarray], list[np.ndarray]]:
    boxes = [[] for _ in range(n)]
    classes = [[] for _ in range(n)]
    ignore = [[] for _ in range(n)]
    for r in labels:
        boxes[r["frame"]].append(r["box"])
        classes[r["frame"]].append(r["cls"])
        x0, y0, x1, y1 = r["box"]
        ignore[r["frame"]].append(r.get("visible_px", MIN_TRAIN_PX) < MIN_TRAIN_PX or min(x1 - x0, y1 - y0) < MIN_TRAIN_SIDE)
    return ([np.asarray(b, np.float32).reshape(-1, 4) for b in boxes],
            [np.asarray(c, np.int64) for c in classes], [np.asarray(f, bool) for f in ignore])


def train(images: np.ndarray, labels: list[dict], out_dir: Path, seed: int = 0, epochs: int = 20, batch: int = 32,
          lr: float = 3e-3, threads: int = 2, width: int = 16, n_classes: int = 6, resume: bool = False,
          progress: bool = True, max_minutes: float | None = None, init: Path | None = None, arch: int = 2,
          input_gain: bool = True, photometric: bool = True, zoom: float = 0.0) -> dict:
    """Train a :class:`perception.cnn.model.GridDetector`; checkpoint every epoch to ``out_dir/ckpt.pt``.

    ``init``: a state dict to start from instead of fresh weights (a second training stage).
    ``arch``: network version (:class:`perception.cnn.model.GridDetector`); ``input_gain``: the
    run-time input auto-gain (:func:`perception.cnn.infer.to_input`) applied to the batches too;
    ``photometric``: the camera-chain augmentation of :mod:`benchmarks.cnn.augment`;
    ``zoom``: probability of the scale augmentation (:func:`benchmarks.cnn.augment.zoom_crop`).

    Returns the history (per-epoch losses, wall and CPU time) and writes ``out_dir/detector.pt``.
    """
    import torch

    from benchmarks.cnn.augment import augment_batch, zoom_crop
    from perception.cnn.infer import to_input
    from perception.cnn.model import GridDetector

    torch.set_num_threads(int(threads))
    torch.use_deterministic_algorithms(True)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    net = GridDetector(n_classes, width, arch)
    init_missing: list[str] = []
    if init is not None:
        # A version-1 state dict initialises a version-2 network: the shared layers load, the new
        # context branch keeps its fresh weights (its last BatchNorm starts at zero, so the
        # network starts as the version-1 one).
        res = net.load_state_dict(torch.load(init, map_location="cpu", weights_only=True), strict=False)
        if res.unexpected_keys or any(not k.startswith(("s32.", "ctx.")) for k in res.missing_keys):
            raise ValueError(f"init {init}: state dict does not fit arch {arch} "
                             f"(missing {res.missing_keys[:4]}, unexpected {res.unexpected_keys[:4]})")
        init_missing = list(res.missing_keys)
    # channels-last (NHWC) tensors: oneDNN's convolutions take 11-24% less CPU in training on this
    # CPU (fwd + bwd of a batch of 32: 256-286 vs 321-336 ms in two runs, 1 thread); same network.
    net = net.to(memory_format=torch.channels_last)
    opt = torch.optim.AdamW(net.parameters(), lr=lr, weight_decay=5e-4)
    n = images.shape[0]
    steps = epochs * math.ceil(n / batch)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=lr, total_steps=steps, pct_start=0.15)
    history: list[dict] = []
    start = 0
    ckpt = out_dir / "ckpt.pt"
    if resume and ckpt.exists():
        st = torch.load(ckpt, map_location="cpu", weights_only=True)
        net.load_state_dict(st["model"])
        opt.load_state_dict(st["opt"])
        sched.load_state_dict(st["sched"])
        start = int(st["epoch"]) + 1
        history = json.loads(st["history"])
    boxes, classes, ignore = _group(labels, n)
    H, W = images.shape[1:3]
    grid = (math.ceil(H / STRIDE), math.ceil(W / STRIDE))
    t_start = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=epochs * math.ceil(n / batch), initial=start * math.ceil(n / batch), desc="train-cnn", unit="batch")
    for ep in range(start, epochs):
        net.train()
        g = seeded_rng(seed, "cnn_train", ep)
        order = g.permutation(n)
        sums = {"loss": 0.0, "obj": 0.0, "box": 0.0, "cls": 0.0}
        nb = 0
        t_ep, c_ep = time.perf_counter(), time.process_time()
        for s in range(0, n, batch):
            ids = order[s:s + batch]
            xz, bz, iz = zoom_crop(images[ids], [boxes[i] for i in ids], [ignore[i] for i in ids], g, zoom)
            xb, bb = augment_batch(xz, bz, g, photometric)
            x = torch.from_numpy(to_input(xb, input_gain)).contiguous(memory_format=torch.channels_last)
            obj_t, cls_t, _, gbox_t, w_t = build_targets(bb, [classes[i] for i in ids], grid, iz)
            out = net(x)
            loss, parts = detection_loss(out, torch.from_numpy(obj_t), torch.from_numpy(cls_t), torch.from_numpy(gbox_t),
                                         torch.from_numpy(w_t))
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
            opt.step()
            sched.step()
            sums["loss"] += float(loss.detach())
            for k, v in parts.items():
                sums[k] += v
            nb += 1
            if bar is not None:
                bar.update(1)
                bar.set_postfix(epoch=ep, loss=f"{sums['loss'] / nb:.3f}")
        rec = {"epoch": ep, **{k: v / max(nb, 1) for k, v in sums.items()}, "wall_s": time.perf_counter() - t_ep,
               "cpu_s": time.process_time() - c_ep}
        history.append(rec)
        torch.save({"model": net.state_dict(), "opt": opt.state_dict(), "sched": sched.state_dict(), "epoch": ep,
                    "history": json.dumps(history)}, ckpt)
        if max_minutes is not None and (time.perf_counter() - t_start) > 60 * max_minutes and ep < epochs - 1:
            if bar is not None:
                bar.write(f"stopping after epoch {ep}: time budget of {max_minutes} min used (resume to continue)")
            break
    if bar is not None:
        bar.close()
    torch.save({k: v.contiguous() for k, v in net.state_dict().items()}, out_dir / "detector.pt")
    return {"history": history, "epochs_done": len(history), "params": int(sum(p.numel() for p in net.parameters())),
            "init_missing_keys": init_missing}


def export_onnx(state_path: Path, onnx_path: Path, n_classes: int = 6, width: int = 16,
                input_size: tuple[int, int] = (160, 120), arch: int = 2) -> float:
    """Export the state dict to ONNX (legacy TorchScript exporter, one file, fixed batch 1);
    returns the largest |torch - onnxruntime| output difference on a random input."""
    import onnxruntime as ort
    import torch

    from perception.cnn.model import load_state

    net = load_state(str(state_path), n_classes, width, arch)
    x = torch.rand(1, 3, input_size[1], input_size[0], generator=torch.Generator().manual_seed(0))
    torch.onnx.export(net, (x,), str(onnx_path), dynamo=False, opset_version=17, input_names=["image"],
                      output_names=["grid"])
    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    with torch.no_grad():
        ref = net(x).numpy()
    got = sess.run(None, {"image": x.numpy()})[0]
    return float(np.abs(ref - got).max())
