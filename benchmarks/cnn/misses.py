"""Per-class error analysis of a detector on a labelled split: why each object is missed.

    python -m benchmarks.cnn.misses [--model DIR] [--split val] [--n 300] [--out runs/cnn/misses]

Every labelled object gets one cause (the evaluation's class-agnostic greedy matching at
IoU >= 0.5, :func:`benchmarks.cnn.metrics.match_frame`, decides the first two):

* ``hit``: matched by a box of its class;
* ``wrong_class``: matched by a box of another class (which one: ``confused_with``);
* ``taken``: a box overlaps it at IoU >= 0.5 but was matched to another object (one box for
  two objects: a merge or a duplicate label);
* ``loc``: the best box overlaps it at 0.1 <= IoU < 0.5 (localisation; ``loc_same_class``
  says whether that box had the right class, ``area_ratio`` box / label area);
* ``low_score``: no box at the detector's threshold, but one at IoU >= 0.5 with a score in
  [LOW, threshold) (the same network, threshold LOW);
* ``no_box``: nothing at IoU >= 0.1 even at threshold LOW.

The causes are broken down per class by visible pixels at the input, distance, truncation
(box touches the border), occlusion (hidden fraction; needs labels rendered with
``occlusion=True``), rig and lighting; false alarms are split into duplicates (IoU >= 0.3 with
an object that another box matched) and background. Pure functions of (predictions, labels);
the command renders/loads the split through :func:`benchmarks.cnn.data.generate`.
"""

from __future__ import annotations

import argparse
from collections import Counter, defaultdict
import json
import math
from pathlib import Path

import numpy as np

from benchmarks.cnn.evaluate import DIST_BINS, OCC_BINS, SIZE_BINS, truths_of
from benchmarks.cnn.metrics import match_frame
from perception.cnn.records import iou_matrix

CAUSES = ("hit", "wrong_class", "taken", "loc", "low_score", "no_box")
#: The low threshold of the second pass (a box between it and the detector's is "low_score").
LOW = 0.05


def _bin(v: float, edges: tuple[float, ...], unit: str) -> str:
    if not math.isfinite(v):
        return "n/a"
    for a, b in zip(edges[:-1], edges[1:]):
        if a <= v < b:
            return f"{a:g}-{b:g}{unit}" if b < 1e9 else f">={a:g}{unit}"
    return f">={edges[-1]:g}{unit}"


def object_causes(preds: list[list[tuple]], preds_low: list[list[tuple]], labels: list[dict], n: int) -> list[dict]:
    """One record per label (in label order) with its cause (module docstring)."""
    truths = truths_of(labels, n)
    idx_of: dict[int, list[int]] = defaultdict(list)
    for i, r in enumerate(labels):
        idx_of[r["frame"]].append(i)
    out: list[dict] = [{} for _ in labels]
    for f in range(n):
        T, P, PL = truths[f], preds[f], preds_low[f]
        if not T:
            continue
        pairs = dict(match_frame(P, T, 0.5))
        M = iou_matrix(np.array([p[2] for p in P]).reshape(-1, 4), np.array([t[1] for t in T])) if P else np.zeros((0, len(T)))
        ML = iou_matrix(np.array([p[2] for p in PL]).reshape(-1, 4), np.array([t[1] for t in T])) if PL else np.zeros((0, len(T)))
        for t, (c, box) in enumerate(T):
            k = pairs[t]
            rec: dict = {"cls": c}
            if k >= 0:
                rec["cause"] = "hit" if P[k][0] == c else "wrong_class"
                if P[k][0] != c:
                    rec["confused_with"] = int(P[k][0])
            elif M.shape[0] and M[:, t].max() >= 0.5:
                rec["cause"] = "taken"
            elif M.shape[0] and M[:, t].max() >= 0.1:
                j = int(np.argmax(M[:, t]))
                a_t = max((box[2] - box[0]) * (box[3] - box[1]), 1e-9)
                pb = P[j][2]
                rec.update(cause="loc", loc_same_class=bool(P[j][0] == c), iou=float(M[j, t]),
                           area_ratio=float((pb[2] - pb[0]) * (pb[3] - pb[1]) / a_t))
            elif ML.shape[0] and ML[:, t].max() >= 0.5:
                j = int(np.argmax(ML[:, t]))
                rec.update(cause="low_score", low_same_class=bool(PL[j][0] == c), low_score=float(PL[j][1]))
            else:
                rec["cause"] = "no_box"
            out[idx_of[f][t]] = rec
    return out


def false_alarms(preds: list[list[tuple]], labels: list[dict], n: int) -> Counter:
    """Unmatched boxes: 'duplicate' (IoU >= 0.3 with an object another box matched) or 'background'."""
    truths = truths_of(labels, n)
    cnt: Counter = Counter()
    for f in range(n):
        P, T = preds[f], truths[f]
        pairs = match_frame(P, T, 0.5)
        used = {k for _, k in pairs if k >= 0}
        matched_t = [t for t, k in pairs if k >= 0]
        for k, p in enumerate(P):
            if k in used:
                continue
            dup = bool(matched_t) and float(iou_matrix(np.array([p[2]]), np.array([T[t][1] for t in matched_t])).max()) >= 0.3
            cnt["duplicate" if dup else "background"] += 1
    return cnt


def breakdown(recs: list[dict], labels: list[dict], classes: tuple[str, ...]) -> dict:
    """Per class: cause counts overall and by size, distance, truncation, occlusion, rig, lighting."""
    keys = {
        "size": lambda r: _bin(float(r.get("visible_px", math.nan)), SIZE_BINS, " px"),
        "distance": lambda r: _bin(float(r["distance_m"]), DIST_BINS, " m"),
        "truncated": lambda r: "truncated" if r.get("truncated") else "inside",
        "occlusion": lambda r: _bin(float(r.get("occlusion", math.nan)), OCC_BINS, ""),
        "robot": lambda r: r["robot"],
        "lighting": lambda r: r["lighting"],
    }
    out: dict = {}
    for ci, c in enumerate(classes):
        sel = [(rec, lab) for rec, lab in zip(recs, labels) if lab["cls"] == ci]
        d: dict = {"n": len(sel), "causes": dict(Counter(rec["cause"] for rec, _ in sel)),
                   "confused_with": {classes[k]: v for k, v in Counter(rec["confused_with"] for rec, _ in sel
                                                                        if "confused_with" in rec).items()},
                   "loc_same_class": sum(1 for rec, _ in sel if rec.get("loc_same_class")),
                   "loc_area_ratio_median": float(np.median([rec["area_ratio"] for rec, _ in sel if "area_ratio" in rec]))
                   if any("area_ratio" in rec for rec, _ in sel) else math.nan,
                   "low_same_class": sum(1 for rec, _ in sel if rec.get("low_same_class"))}
        for name, fn in keys.items():
            g: dict = defaultdict(Counter)
            for rec, lab in sel:
                g[fn(lab)][rec["cause"]] += 1
            d["by_" + name] = {k: dict(v) for k, v in sorted(g.items())}
        out[c] = d
    return out


def _fmt_causes(c: dict, n: int) -> str:
    return " ".join(f"{k} {c.get(k, 0)}" for k in CAUSES if c.get(k, 0)) + f" (n {n}, recall {c.get('hit', 0) / max(n, 1):.0%})"


def report(res: dict) -> str:
    lines = [f"objects {res['objects']}, images {res['images']}; false alarms: {res['false_alarms']}"]
    for c, d in res["classes"].items():
        lines.append(f"\n## {c}: {_fmt_causes(d['causes'], d['n'])}")
        lines.append(f"   confused with {d['confused_with']}; loc boxes of the right class {d['loc_same_class']}, "
                     f"median area ratio {d['loc_area_ratio_median']:.2f}; low-score boxes of the right class {d['low_same_class']}")
        for name in ("size", "distance", "truncated", "occlusion", "robot", "lighting"):
            parts = [f"{k}: " + _fmt_causes(v, sum(v.values())) for k, v in d["by_" + name].items()]
            lines.append(f"   by {name}: " + " | ".join(parts))
    return "\n".join(lines)


def analyse(detector, images: np.ndarray, labels: list[dict]) -> dict:
    """Run ``detector`` at its threshold and at :data:`LOW`; the causes and their breakdowns."""
    from dataclasses import replace

    from benchmarks.cnn.evaluate import predict_set

    n = images.shape[0]
    preds, _ = predict_set(detector, images)
    keep = detector.params
    detector.params = replace(keep, score_threshold=LOW)
    try:
        preds_low, _ = predict_set(detector, images)
    finally:
        detector.params = keep
    recs = object_causes(preds, preds_low, labels, n)
    return {"images": n, "objects": len(labels), "false_alarms": dict(false_alarms(preds, labels, n)),
            "classes": breakdown(recs, labels, detector.classes), "objects_causes": recs}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.cnn.misses", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=None, help="model folder (default models/cnn)")
    ap.add_argument("--split", default="val")
    ap.add_argument("--n", type=int, default=300)
    ap.add_argument("--data-seed", type=int, default=0)
    ap.add_argument("--data-dir", default="runs/cnn/data")
    ap.add_argument("--no-occlusion", action="store_true", help="labels without the occlusion renders")
    ap.add_argument("--out", default="runs/cnn/misses")
    a = ap.parse_args(argv)
    from benchmarks.cnn.data import generate
    from perception.cnn.infer import MODEL_DIR, Detector

    det = Detector(a.model or MODEL_DIR)
    imgs, labels = generate(a.data_seed, a.split, a.n, Path(a.data_dir), occlusion=not a.no_occlusion, progress=False)
    res = analyse(det, imgs, labels)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "misses.json").write_text(json.dumps(res, indent=1))
    text = report(res)
    (out / "misses.txt").write_text(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
