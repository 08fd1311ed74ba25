"""Grid stages: block means with holes, cells, inverse-depth normals, per-call masks (numba; see :mod:`perception.ramp.kernels` for why and how they stay exact)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, nogil=True)
def present_mean_holes(src, db, ci, cj, rb, s, need):
    """Mean of the pixels with a return (> 0; NaN fails) of the ``rb`` x ``s`` blocks (ci, cj)
    of ``src``, written into ``db`` (NaN where fewer than ``need`` return).

    The sum is taken in float64 over at most a few dozen float32 depths of one block: every
    partial sum is exact there (24-bit significands within a few binades need < 40 bits), so the
    order of summation does not matter and the result is numpy's ``sum(dtype=float64)``."""
    for k in range(len(ci)):
        r0 = ci[k] * rb
        c0 = cj[k] * s
        cnt = 0
        tot = 0.0
        for a in range(rb):
            for b in range(s):
                v = src[r0 + a, c0 + b]
                if v > np.float32(0.0):
                    cnt += 1
                    tot += np.float64(v)
        if cnt >= need:
            db[ci[k], cj[k]] = np.float32(tot / max(cnt, 1))
        else:
            db[ci[k], cj[k]] = np.float32(np.nan)


@numba.njit(cache=True, nogil=True)
def grid_cells(db, ray, xs, ys, max_r, rel, min_support):
    """The grid of a depth image's block means ``db`` (``preprocess._grid_from_depth`` after the
    block means): range ``rr = db ray``, valid where ``0.05 < rr <= max_r``; with
    ``min_support`` > 0 a cell stays valid when at least that many of its 4 grid neighbours are
    valid and within ``rel`` of its range (both directions of a pair tested against each end's
    own tolerance, as ``preprocess._outliers_ok``); then range and points zeroed where invalid.
    Float32 throughout. Returns (cells valid before the outlier test, valid after, valid (h, w),
    rr (h, w), P3 (3, h, w))."""
    h, w = db.shape
    rr = np.empty((h, w), np.float32)
    v0 = np.empty((h, w), np.bool_)
    n0 = 0
    for i in range(h):
        for j in range(w):
            r = db[i, j] * ray[i, j]
            rr[i, j] = r
            ok = r > np.float32(0.05) and r <= max_r
            v0[i, j] = ok
            n0 += ok
    valid = np.empty((h, w), np.bool_)
    n1 = 0
    for i in range(h):
        for j in range(w):
            ok = v0[i, j]
            if ok and min_support > 0:
                r = rr[i, j]
                tol = r * rel
                sup = 0
                if j > 0 and v0[i, j - 1] and abs(r - rr[i, j - 1]) <= tol:
                    sup += 1
                if j + 1 < w and v0[i, j + 1] and abs(rr[i, j + 1] - r) <= tol:
                    sup += 1
                if i > 0 and v0[i - 1, j] and abs(r - rr[i - 1, j]) <= tol:
                    sup += 1
                if i + 1 < h and v0[i + 1, j] and abs(rr[i + 1, j] - r) <= tol:
                    sup += 1
                ok = sup >= min_support
            valid[i, j] = ok
            n1 += ok
    P3 = np.empty((3, h, w), np.float32)
    for i in range(h):
        for j in range(w):
            z = np.float32(0.0)
            if valid[i, j]:
                z = db[i, j]
            else:
                rr[i, j] = np.float32(0.0)
            P3[0, i, j] = z * xs[j]  # 0 * x~ (-0.0 left of the centre, as numpy's product)
            P3[1, i, j] = z * ys[i]
            P3[2, i, j] = z
    return n0, n1, valid, rr, P3


@numba.njit(cache=True, nogil=True)
def inverse_depth_normals(Cs, Bs, valid, rr, xs, ys, k2half, fa, fb, g, lim_rel, N3, nvalid):
    """``normals._normals_inverse_depth`` after its two box filters (``Cs``: the window's valid
    count, ``Bs``: its sum of inverse depths): the mean inverse depth, its central differences
    ``g`` cells either side (``fa``, ``fb``: the scale to ``d(1/z)/dx~``, ``d(1/z)/dy~``), the
    normal ``-(a, b, c) / |(a, b, c)|`` where the cell's and its 4 stencil ends' windows are half
    full (``Cs >= k2half``) and valid and no stencil end jumps in range by more than
    ``lim_rel`` (the max-depth-change test); written into the interior of ``N3`` / ``nvalid``.
    Float32 throughout, the numpy code's order of operations."""
    h, w = valid.shape
    Wm = np.empty((h, w), np.float32)
    ok0 = np.empty((h, w), np.bool_)
    for i in range(h):
        for j in range(w):
            c = Cs[i, j]
            Wm[i, j] = Bs[i, j] / max(c, np.float32(1.0))
            ok0[i, j] = c >= k2half and valid[i, j]
    for i in range(g, h - g):
        for j in range(g, w - g):
            r = rr[i, j]
            lim = r * lim_rel
            r1 = rr[i - g, j]
            r2 = rr[i + g, j]
            r3 = rr[i, j - g]
            r4 = rr[i, j + g]
            hi = max(max(max(max(r, r1), r2), r3), r4)
            lo = min(min(min(min(r, r1), r2), r3), r4)
            a = (Wm[i, j + g] - Wm[i, j - g]) * fa
            b = (Wm[i + g, j] - Wm[i - g, j]) * fb
            c = Wm[i, j] - a * xs[j] - b * ys[i]
            nn2 = a * a + b * b + c * c
            good = (ok0[i, j] and ok0[i - g, j] and ok0[i + g, j] and ok0[i, j - g] and ok0[i, j + g]
                    and nn2 > np.float32(0.0) and (hi - r) <= lim and (r - lo) <= lim)
            inv_n = np.float32(0.0)
            if good:
                inv_n = np.float32(-1.0) / np.sqrt(nn2)
            N3[0, i, j] = a * inv_n
            N3[1, i, j] = b * inv_n
            N3[2, i, j] = c * inv_n
            nvalid[i, j] = good


@numba.njit(cache=True, nogil=True)
def context_masks(rng, nvalid, cos_up, valid, a, b, cos_lo, cos_hi):
    """``incline.Context``'s per-cell arrays: the distance threshold ``a + b r^2`` (as numpy
    evaluates ``a + b * r * r`` in float32), level normals (``cos_up >= cos_lo``), wall-free cells
    (no normal tilted beyond ``cos_hi``) and the landing candidates (valid and wall-free)."""
    M = rng.shape[0]
    thr = np.empty(M, np.float32)
    level = np.empty(M, np.bool_)
    not_wall = np.empty(M, np.bool_)
    cand = np.empty(M, np.bool_)
    for i in range(M):
        r = rng[i]
        thr[i] = a + b * r * r
        nv = nvalid[i]
        c = cos_up[i]
        level[i] = nv and c >= cos_lo
        nw = not (nv and c < cos_hi)
        not_wall[i] = nw
        cand[i] = valid[i] and nw
    return thr, level, not_wall, cand
