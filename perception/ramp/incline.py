"""Inclines of the clusters (Algorithm 1, line 4): :func:`extract_inclines`.

Per cluster, a RANSAC plane (a range-dependent distance threshold, the normals within the plane
offset angle, a minimum inlier count and ratio), kept when its tilt from the up vector is
incline-like; with ``planes_per_cluster`` > 1, again on the largest connected remainder
(sequential RANSAC). RANSAC's minimal samples come from a constant table drawn from
``default_rng(params.ransac_seed)``: deterministic, no global random state.

Also the least-squares plane fits the later stages share (:func:`plane_fit`, :func:`height_fit`)
and the per-call :class:`Context` (thresholds and masks).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math

import numpy as np

from perception.ramp import kernels
from perception.ramp.params import RampParams
from perception.ramp.preprocess import Prepared

def plane_fit(X: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares plane of (3, k) points: unit normal (up-facing) and offset d (n . x = d)."""
    c = X.mean(axis=1)
    D = X - c[:, None]
    _, V = np.linalg.eigh(D @ D.T)
    n = V[:, 0]
    if float(n @ up) < 0:
        n = -n
    return n, float(n @ c)


def height_fit(X: np.ndarray, g: np.ndarray, l: np.ndarray, up: np.ndarray,
                wt: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Plane of (3, k) points as heights over the plan, ``h = a s + b q + c`` in the frame
    (g, l, up): weighted least squares in the height (weights ``wt``, e.g. 1 / sigma^2 of the
    depth noise, so that far, noisy points do not tilt the plane); for inclines under 20 deg the
    same plane as the orthogonal fit on exact data. Normal equations solved by Cramer's rule:
    one matrix product instead of an eigen-decomposition's per-call overhead. Returns (unit
    up-facing normal, d)."""
    # A = [s; q; 1]: the first two rows of the projection written in place (np.stack and
    # ones_like cost more than the product here); the same values, the same matrix products
    A = np.empty((3, X.shape[1]))
    np.matmul(np.array([g, l, up]), X, out=A)  # (3, k): s, q, h
    h_ = A[2].copy()
    A[2] = 1.0
    Aw = A * wt if wt is not None else A
    M = Aw @ A.T
    r = Aw @ h_
    (m00, m01, m02), (_, m11, m12), (_, _, m22) = M.tolist()
    r0, r1, r2 = r.tolist()
    det = m00 * (m11 * m22 - m12 * m12) - m01 * (m01 * m22 - m12 * m02) + m02 * (m01 * m12 - m11 * m02)
    if abs(det) < 1e-12 * max(1.0, abs(m00 * m11 * m22)):
        return plane_fit(X, up)
    a = (r0 * (m11 * m22 - m12 * m12) - m01 * (r1 * m22 - m12 * r2) + m02 * (r1 * m12 - m11 * r2)) / det
    b = (m00 * (r1 * m22 - m12 * r2) - r0 * (m01 * m22 - m12 * m02) + m02 * (m01 * r2 - r1 * m02)) / det
    c = (m00 * (m11 * r2 - r1 * m12) - m01 * (m01 * r2 - r1 * m02) + r0 * (m01 * m12 - m11 * m02)) / det
    # h - a s - b q = c  ->  n ~ up - a g - b l
    nv = up - a * g - b * l
    k = 1.0 / math.sqrt(float(nv @ nv))
    return nv * k, c * k


@dataclass
class InclinePlane:
    """A RANSAC incline of one cluster: ``n . x = d`` in the input's frame."""

    n: np.ndarray  # (3,) unit, up-facing
    d: float  # n . x = d
    inliers: np.ndarray  # global indices (of the scored subsample)
    tilt: float


@lru_cache(maxsize=16)
def _border(shape: tuple[int, int]) -> np.ndarray:
    b = np.zeros(shape, bool)
    b[0], b[-1], b[:, 0], b[:, -1] = True, True, True, True
    b = b.reshape(-1)
    b.setflags(write=False)
    return b


@lru_cache(maxsize=8)
def _ransac_table(seed: int, iters: int) -> np.ndarray:
    """(3, iters) uniform fractions in [0, 1) from ``default_rng(seed)``: RANSAC's minimal
    samples are ``floor(fraction * n)``. A constant table per (seed, iters), so every call is
    deterministic without a generator's construction cost and without global random state."""
    t = np.random.default_rng(seed).random((3, iters))
    t.setflags(write=False)
    return t


class Context:
    """Per-call state shared by the clusters: thresholds and masks."""

    def __init__(self, prep: Prepared, params: RampParams):
        self.prep, self.params = prep, params
        self.up = prep.up
        self.up32 = prep.up.astype(np.float32)
        # thr = a + b r^2 (range-dependent distance threshold); level normals; no wall-like normal;
        # landing candidates: valid, no wall-like normal (one pass: kernels.context_masks)
        self.thr, self.level, self.not_wall, self.cand = kernels.context_masks(
            prep.rng, prep.nvalid, prep.cos_up, prep.valid, np.float32(params.dist_thr_m),
            np.float32(params.dist_thr_r2), np.float32(math.cos(params.incline_min_rad)),
            np.float32(math.cos(params.incline_max_rad)))
        self.border = _border(prep.shape) if prep.shape is not None else None
        self.table = _ransac_table(int(params.ransac_seed), int(params.ransac_iters))


def extract_inclines(ctx: Context, idx: np.ndarray) -> list[InclinePlane]:
    """Incline planes of one cluster (line 4): RANSAC, then (``planes_per_cluster`` > 1) again
    on the largest connected remainder, as PCL users extract several planes in sequence."""
    p = ctx.params
    out = []
    rem = idx
    for it in range(int(p.planes_per_cluster)):
        res = _ransac(ctx, rem)
        if res is None:
            break
        pl, n, d = res
        if pl is not None:
            out.append(pl)
        if it + 1 >= p.planes_per_cluster:
            break
        prep = ctx.prep
        X = np.take(prep.P3, rem, axis=1)
        N = np.take(prep.N3, rem, axis=1)
        inl = (np.abs(n.astype(np.float32) @ X - np.float32(d)) < ctx.thr[rem]) & (
            np.abs(n.astype(np.float32) @ N) >= np.float32(math.cos(p.plane_offset_rad)))
        rest = rem[~inl]
        if len(rest) < max(p.min_cluster_points, 0.25 * len(rem)):
            break
        mask = np.zeros(len(prep.valid), bool)
        mask[rest] = True
        lab, nl = prep.components(mask)
        if nl == 0:
            break
        # the largest component (rest is ascending, so its cells are rest[lab[rest] == k])
        size, rem = kernels.largest_component(lab, mask, nl)
        if size < p.min_cluster_points:
            break
    return out


def _ransac(ctx: Context, idx: np.ndarray):
    """RANSAC plane of a point set: (InclinePlane, or None when it is not an incline; n; d), or None.

    Works on at most 512 evenly spaced points of the set. Inliers lie within the range-dependent
    distance threshold and have normals within ``plane_offset_rad`` of the plane's; the best of
    ``ransac_iters`` hypotheses is kept (and, in the paper's pipeline, refined by least squares
    on its inliers: PCL's ``setOptimizeCoefficients``). The minimum-inlier and inlier-ratio tests
    use the subsample, scaled to the whole set.
    """
    p, prep = ctx.params, ctx.prep
    n_all = len(idx)
    if n_all < max(3, p.min_inliers):
        return None
    step = max(1, n_all // 512)
    sub = idx[::step]
    X, N, thr = kernels.gather_f64(prep.P3, prep.N3, ctx.thr, sub)  # (3, k), (3, k), (k,) float64
    k = X.shape[1]
    cos_off = math.cos(p.plane_offset_rad)
    H, off = kernels.ransac_hypotheses(X, ctx.table, ctx.up)  # the 24 planes in one pass
    if H.shape[1] == 0:
        return None
    score = ((np.abs(H.T @ X - off[:, None]) < thr) & (np.abs(H.T @ N) >= cos_off)).sum(axis=1)
    b = int(np.argmax(score))
    n, d = H[:, b], float(off[b])
    inl = (np.abs(n @ X - d) < thr) & (np.abs(n @ N) >= cos_off)
    if p.segmentation == "smoothness":
        # the paper's PCL pipeline refines the model on its inliers (setOptimizeCoefficients);
        # the default refits later on the ramp's assigned points instead (build_detection)
        if inl.sum() < 3:
            return None
        n, d = plane_fit(np.compress(inl, X, axis=1), ctx.up)
        inl = (np.abs(n @ X - d) < thr) & (np.abs(n @ N) >= cos_off)
    n_in = int(inl.sum()) * step
    tilt = math.acos(min(1.0, max(-1.0, float(n @ ctx.up))))
    if n_in < p.min_inliers or n_in < p.min_inlier_ratio * n_all or not (
            p.plane_tilt_min_rad <= tilt <= p.plane_tilt_max_rad):
        return None, n, d
    return InclinePlane(n, d, sub[inl], tilt), n, d

