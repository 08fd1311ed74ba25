"""Detection metrics: VOC mAP, greedy matching, per-class precision/recall, confusion matrix."""

from __future__ import annotations

import math

import numpy as np

from perception.cnn.records import iou_matrix


def mean_average_precision(preds: list[list[tuple[int, float, tuple]]], truths: list[list[tuple[int, tuple]]],
                           n_classes: int, iou: float = 0.5) -> tuple[float, np.ndarray]:
    """VOC-style mAP (all-point interpolated AP per class, mean over classes with truths).

    Args:
        preds: per image, (class, score, box) predictions.
        truths: per image, (class, box) ground truths.
        n_classes: number of classes.
        iou: IoU for a true positive (each truth matched once, greedily by score).

    Returns:
        (mAP, AP per class (NaN for classes without truths)).
    """


    aps = np.full(n_classes, np.nan)
    for c in range(n_classes):
        scores, tps = [], []
        n_true = 0
        for P, T in zip(preds, truths):
            tb = np.array([t[1] for t in T if t[0] == c], dtype=np.float64).reshape(-1, 4)
            n_true += tb.shape[0]
            pc = sorted((p for p in P if p[0] == c), key=lambda p: -p[1])
            used = np.zeros(tb.shape[0], dtype=bool)
            if pc and tb.shape[0]:
                M = iou_matrix(np.array([p[2] for p in pc]), tb)
            for k, p in enumerate(pc):
                ok = False
                if tb.shape[0]:
                    m = np.where(used, -1.0, M[k])
                    j = int(np.argmax(m))
                    if m[j] >= iou:
                        used[j] = True
                        ok = True
                scores.append(p[1])
                tps.append(ok)
        if n_true == 0:
            continue
        order = np.argsort(-np.asarray(scores), kind="stable")
        tp = np.asarray(tps, dtype=np.float64)[order]
        ctp, cfp = np.cumsum(tp), np.cumsum(1 - tp)
        rec = ctp / n_true
        prec = ctp / np.maximum(ctp + cfp, 1e-12)
        mrec = np.concatenate([[0.0], rec, [1.0]])
        mpre = np.concatenate([[0.0], prec, [0.0]])
        mpre = np.maximum.accumulate(mpre[::-1])[::-1]
        i = np.flatnonzero(mrec[1:] != mrec[:-1])
        aps[c] = float(np.sum((mrec[i + 1] - mrec[i]) * mpre[i + 1]))
    valid = aps[np.isfinite(aps)]
    return (float(valid.mean()) if valid.size else math.nan), aps


def match_frame(pred: list[tuple[int, float, tuple]], truth: list[tuple[int, tuple]], iou: float = 0.5) -> list[tuple[int, int]]:
    """Class-agnostic greedy matching of one frame: (truth index, prediction index or -1) per truth.

    Predictions are taken best score first; each takes the unmatched truth it overlaps most if
    that IoU >= ``iou``. The class of a matched pair then decides right or wrong (the confusion
    matrix); unmatched truths are misses, unmatched predictions false alarms.
    """
    out = {t: -1 for t in range(len(truth))}
    if not pred or not truth:
        return list(out.items())
    M = iou_matrix(np.array([p[2] for p in pred]), np.array([t[1] for t in truth]))
    used = np.zeros(len(truth), dtype=bool)
    for k in np.argsort([-p[1] for p in pred], kind="stable"):
        m = np.where(used, -1.0, M[k])
        j = int(np.argmax(m))
        if m[j] >= iou:
            used[j] = True
            out[j] = int(k)
    return list(out.items())


def confusion(preds: list[list[tuple[int, float, tuple]]], truths: list[list[tuple[int, tuple]]], n_classes: int,
              iou: float = 0.5) -> np.ndarray:
    """(C + 1, C + 1) counts: row = true class (C = background), column = predicted (C = missed).

    A truth matched by a prediction counts at [true, predicted]; an unmatched truth at [true, C];
    an unmatched prediction at [C, predicted].
    """
    M = np.zeros((n_classes + 1, n_classes + 1), dtype=np.int64)
    for P, T in zip(preds, truths):
        pairs = match_frame(P, T, iou)
        hit = set()
        for t, k in pairs:
            if k < 0:
                M[T[t][0], n_classes] += 1
            else:
                M[T[t][0], P[k][0]] += 1
                hit.add(k)
        for k, p in enumerate(P):
            if k not in hit:
                M[n_classes, p[0]] += 1
    return M


def precision_recall(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-class precision (right / all predictions of the class) and recall (right / all truths)."""
    C = M.shape[0] - 1
    tp = np.diag(M)[:C].astype(np.float64)
    npred = M[:, :C].sum(axis=0)
    ntrue = M[:C, :].sum(axis=1)
    prec = np.where(npred > 0, tp / np.maximum(npred, 1), np.nan)
    rec = np.where(ntrue > 0, tp / np.maximum(ntrue, 1), np.nan)
    return prec, rec
