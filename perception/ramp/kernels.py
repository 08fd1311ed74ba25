"""One-pass numba kernels of the incline detector's per-point steps (issue 15's speed target).

Written by hand for speed: the detector is bound by numpy's per-call overhead (a few
microseconds a call on arrays of 4,800 grid cells, or a few hundred pixels), and these steps were
chains of 5-20 element-wise numpy calls each allocating a temporary. Each kernel repeats the
replaced operations element by element in the same precision and order (float32 where the
numpy code computed in float32, float64 where it did), without fast-math (no contraction into
fused multiply-adds), so the results are the same bytes (tests/unit/test_ramp_kernels.py compares
each kernel with the numpy steps it replaces). Reductions whose result depends on the summation
order (means, matrix products) stay in numpy. Compiled on first use and cached on disk
(``perception/ramp/__pycache__``).
"""

from __future__ import annotations

import math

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
def plan_bands(G, dpl, q0, q1, lo_a, lo_b, hi_a, hi_b, cand, h_lo_end, h_hi_end, tol):
    """The plane's signed distance ``d = G[3] - dpl`` (float32), the cells within the inliers'
    lateral extent (``q0 <= q <= q1``) and the landing candidates beyond each end: cells with
    ``lo_a <= s < lo_b`` (low end) or ``hi_a < s <= hi_b`` (high end), inside that extent, in
    ``cand`` and within ``tol`` of that end's plane height (ascending indices, as np.nonzero).
    All thresholds float32, as the numpy code compared them."""
    M = G.shape[1]
    d = np.empty(M, np.float32)
    inq = np.empty(M, np.bool_)
    lo = np.empty(M, np.int64)
    hi = np.empty(M, np.int64)
    nlo = 0
    nhi = 0
    for i in range(M):
        s = G[0, i]
        q = G[1, i]
        h = G[2, i]
        d[i] = G[3, i] - dpl
        iq = (q >= q0) and (q <= q1)
        inq[i] = iq
        if iq and cand[i]:
            if s < lo_b and s >= lo_a and abs(h - h_lo_end) < tol:
                lo[nlo] = i
                nlo += 1
            if s > hi_a and s <= hi_b and abs(h - h_hi_end) < tol:
                hi[nhi] = i
                nhi += 1
    return d, inq, lo[:nlo].copy(), hi[:nhi].copy()


@numba.njit(cache=True, nogil=True)
def assign_mask(G, d, thr, valid, level, taken, use_taken, has_lo, s0, h_lo, has_hi, s1, h_hi, out):
    """The ramp's candidate cells (``rectangle.build_detection``'s mask ``A``) into ``out``
    (uint8, 1 = in): valid, ``|d| < thr``; without a landing at an end, no level normal beyond
    that end (``s < s0`` / ``s > s1``); with one, closer to the plane than to the landing's level;
    not ``taken``. Float32 throughout."""
    M = d.shape[0]
    for i in range(M):
        ad = abs(d[i])
        ok = valid[i] and ad < thr[i]
        if ok:
            s = G[0, i]
            h = G[2, i]
            if has_lo:
                ok = ad < abs(h - h_lo)
            elif level[i] and s < s0:
                ok = False
        if ok:
            if has_hi:
                ok = ad < abs(G[2, i] - h_hi)
            elif level[i] and G[0, i] > s1:
                ok = False
        if ok and use_taken and taken[i]:
            ok = False
        out[i] = 1 if ok else 0


@numba.njit(cache=True, nogil=True)
def count_beyond(s, inq, valid, inR, lo, hi):
    """Cells within the inliers' lateral extent, valid, not the ramp's, with ``lo <= s <= hi``."""
    n = 0
    for i in range(s.shape[0]):
        if inq[i] and valid[i] and not inR[i] and s[i] >= lo and s[i] <= hi:
            n += 1
    return n


@numba.njit(cache=True, nogil=True)
def side_refine(d, cells, w, s, st, cx, cy, fx, fy, Wm, dpl, thr_c, sign, qc,
                has_lo, h_lo, has_hi, h_hi, s_ext, q_ext):
    """Full-resolution refinement of the side extremes on a depth image (``rectangle._side_extremes``
    with ``Prepared.pixel_dots``): for each cell, the pixels of its 3 x 3 block neighbourhood
    (every ``st``-th pixel) on the plane (``|n.p - dpl| < thr_c``) and closer to it than to a
    landing's level; the one farthest out (``(q - qc) sign`` largest and > 0, the first in
    row-major order on ties, as np.argmax) replaces the cell's extreme in ``s_ext``, ``q_ext``.
    ``Wm`` rows: l, n, up, g (float64); each pixel's dot ``w . p = z (w0 x~ + w1 y~ + w2)``.
    Returns the (len(cells),) bool of the cells refined."""
    H = d.shape[0]
    Wd = d.shape[1]
    n = cells.shape[0]
    m = (3 * s - 1) // st + 1
    hit = np.zeros(n, np.bool_)
    for k in range(n):
        ci = cells[k] // w
        cj = cells[k] - ci * w
        best = -np.inf
        bs = 0.0
        bq = 0.0
        for a in range(m):
            r = ci * s - s + a * st
            rin = r >= 0 and r < H
            rc = min(max(r, 0), H - 1)
            yt = (rc - cy) / fy
            for b in range(m):
                c = cj * s - s + b * st
                cin = c >= 0 and c < Wd
                if not (rin and cin):
                    continue  # NaN in the numpy code: no comparison holds
                z = np.float64(d[rc, c])
                xt = (c - cx) / fx
                dq = z * (Wm[0, 0] * xt + Wm[0, 1] * yt + Wm[0, 2])
                dd = abs(z * (Wm[1, 0] * xt + Wm[1, 1] * yt + Wm[1, 2]) - dpl)
                if not dd < thr_c[k]:
                    continue
                if has_lo or has_hi:
                    dh = z * (Wm[2, 0] * xt + Wm[2, 1] * yt + Wm[2, 2])
                    if has_lo and not dd < abs(dh - h_lo):
                        continue
                    if has_hi and not dd < abs(dh - h_hi):
                        continue
                val = (dq - qc) * sign[k]
                if val > 0 and val > best:
                    best = val
                    bq = dq
                    bs = z * (Wm[3, 0] * xt + Wm[3, 1] * yt + Wm[3, 2])
        if best > -np.inf:
            hit[k] = True
            s_ext[k] = bs
            q_ext[k] = bq
    return hit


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
def ransac_hypotheses(X, table, up):
    """RANSAC's plane hypotheses (``incline._ransac``): for each column of ``table`` (3 uniform
    fractions) the points ``floor(fraction * k)`` of ``X`` (3, k), the unit normal of their
    triangle (cross product of the two edges; degenerate triangles, |normal| <= 1e-12, dropped)
    turned to face ``up``, and its offset ``n . A``. Float64, numpy's order of operations (the
    3-term sums as ``(x0 + x1) + x2``, as numpy's reduction over the first axis). The facing
    test ``up . n < 0`` is a plain sum of products where numpy's matmul may fuse them: the two can
    differ only for a plane within rounding of vertical, whose sign does not matter (the inlier
    tests use ``|n . x - d|`` and ``|n . N|``; such a plane is no incline). Returns
    (H (3, n), off (n,))."""
    k = X.shape[1]
    it = table.shape[1]
    H = np.empty((3, it))
    off = np.empty(it)
    n = 0
    for t in range(it):
        ia = np.int64(table[0, t] * k)
        ib = np.int64(table[1, t] * k)
        ic = np.int64(table[2, t] * k)
        a0, a1, a2 = X[0, ia], X[1, ia], X[2, ia]
        e10, e11, e12 = X[0, ib] - a0, X[1, ib] - a1, X[2, ib] - a2
        e20, e21, e22 = X[0, ic] - a0, X[1, ic] - a1, X[2, ic] - a2
        h0 = e11 * e22 - e12 * e21
        h1 = e12 * e20 - e10 * e22
        h2 = e10 * e21 - e11 * e20
        hn = np.sqrt(h0 * h0 + h1 * h1 + h2 * h2)
        if not hn > 1e-12:
            continue
        h0 /= hn
        h1 /= hn
        h2 /= hn
        if up[0] * h0 + up[1] * h1 + up[2] * h2 < 0:
            h0, h1, h2 = -h0, -h1, -h2
        H[0, n], H[1, n], H[2, n] = h0, h1, h2
        off[n] = h0 * a0 + h1 * a1 + h2 * a2
        n += 1
    return H[:, :n].copy(), off[:n].copy()


@numba.njit(cache=True, nogil=True)
def ramp_cells(lab, seed, nl, min_count, w):
    """The ramp's cells of ``rectangle.build_detection``: the components (labels ``lab``, 1..nl)
    holding at least ``min_count`` of the ``seed`` cells, their cells in ascending order, and
    the spans of their grid rows and columns (a grid ``w`` wide). Returns (number of components
    kept, cells, row span, column span)."""
    cnt = np.zeros(nl + 1, np.int64)
    for i in seed:
        cnt[lab[i]] += 1
    cnt[0] = 0
    keep = np.zeros(nl + 1, np.bool_)
    nk = 0
    for k in range(nl + 1):
        if cnt[k] >= min_count:
            keep[k] = True
            nk += 1
    n = 0
    for i in range(lab.shape[0]):
        if keep[lab[i]]:
            n += 1
    R = np.empty(n, np.int64)
    n = 0
    r0, r1, c0, c1 = 1 << 40, -1, 1 << 40, -1
    for i in range(lab.shape[0]):
        if keep[lab[i]]:
            R[n] = i
            n += 1
            r = i // w
            c = i - r * w
            r0, r1, c0, c1 = min(r0, r), max(r1, r), min(c0, c), max(c1, c)
    return nk, R, r1 - r0, c1 - c0


@numba.njit(cache=True, nogil=True)
def ramp_points(R, G, thr, has_lo, h_lo, has_hi, h_hi, min_rel):
    """The ramp's plan coordinates ``s, q, h`` (rows of ``G`` at ``R``), thresholds, and the
    cells away from the landings (more than two thresholds above the low landing's level and
    below the high one's; all cells when fewer than ``min_rel`` are). Float32 as the numpy code."""
    n = R.shape[0]
    sR = np.empty(n, np.float32)
    qR = np.empty(n, np.float32)
    hR = np.empty(n, np.float32)
    thrR = np.empty(n, np.float32)
    rel = np.empty(n, np.bool_)
    nrel = 0
    for k in range(n):
        i = R[k]
        sR[k] = G[0, i]
        qR[k] = G[1, i]
        h = G[2, i]
        hR[k] = h
        t2 = np.float32(2.0) * thr[i]
        thrR[k] = thr[i]
        ok = True
        if has_lo:
            ok = h - h_lo > t2
        if ok and has_hi:
            ok = h_hi - h > t2
        rel[k] = ok
        nrel += ok
    if nrel < min_rel:
        rel[:] = True
    return sR, qR, hR, thrR, rel


@numba.njit(cache=True, nogil=True)
def landing_outer(sel, s_all, h_all, d_all, far_low):
    """Order statistics of a landing band's candidates (``rectangle._landing``): the outer half
    along the run (``s <=`` the candidates' upper median of ``s`` when ``far_low``, else ``>=``),
    in ascending index order; whether its heights lie at one level (interquartile range <= 5 cm,
    float32); the upper median height and the upper medians of ``|d|`` and of the heights'
    deviation from it. Returns (outer, level, med, med |d|, med |h - med|)."""
    cut = np.partition(s_all[sel], len(sel) // 2)[len(sel) // 2]  # order statistics: exact values
    n = 0
    for k in range(len(sel)):
        v = s_all[sel[k]]
        if (v <= cut) if far_low else (v >= cut):
            n += 1
    outer = np.empty(n, np.int64)
    n = 0
    for k in range(len(sel)):
        v = s_all[sel[k]]
        if (v <= cut) if far_low else (v >= cut):
            outer[n] = sel[k]
            n += 1
    hs = np.sort(h_all[outer])
    med = hs[n // 2]
    flat = not (hs[(3 * n) // 4] - hs[n // 4] > np.float32(0.05))
    ad = np.partition(np.abs(d_all[outer]), n // 2)[n // 2]
    ah = np.partition(np.abs(hs - med), n // 2)[n // 2]
    return outer, flat, med, ad, ah


@numba.njit(cache=True, nogil=True)
def side_bins(s, q, nb, scale, qspan, qlo):
    """Per-bin side extremes of ``rectangle._side_extremes``: bins ``min(int((s - s.min()) scale),
    nb - 1)`` along the slope; for each bin of >= 3 points (ascending) the point of smallest and of
    largest key ``bin qspan + (q - qlo)`` (float64 of the float32 difference, as the numpy code
    sorted them). Returns (first, last, unique): ``unique`` is False when a bin's smallest or
    largest key is shared by two points, where np.argsort's order (not stable) decides and the
    caller must use it."""
    m = s.shape[0]
    lo = s[0]
    for i in range(m):
        lo = min(lo, s[i])
    cnt = np.zeros(nb, np.int64)
    kmin = np.full(nb, np.inf)
    kmax = np.full(nb, -np.inf)
    imin = np.zeros(nb, np.int64)
    imax = np.zeros(nb, np.int64)
    unique = True
    for i in range(m):
        b = min(np.int64((s[i] - lo) * scale), nb - 1)
        key = np.float64(b) * qspan + np.float64(q[i] - qlo)
        cnt[b] += 1
        if key < kmin[b]:
            kmin[b] = key
            imin[b] = i
        elif key == kmin[b]:
            unique = False
        if key > kmax[b]:
            kmax[b] = key
            imax[b] = i
        elif key == kmax[b]:
            unique = False
    n = 0
    for b in range(nb):
        if cnt[b] >= 3:
            n += 1
    first = np.empty(n, np.int64)
    last = np.empty(n, np.int64)
    n = 0
    for b in range(nb):
        if cnt[b] >= 3:
            first[n] = imin[b]
            last[n] = imax[b]
            n += 1
    return first, last, unique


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


@numba.njit(cache=True, nogil=True)
def largest_component(lab, mask, n):
    """The cells (ascending) and size of the largest of the components 1..n of ``lab`` counted
    over ``mask`` (the first of equal sizes, as np.argmax of the counts)."""
    cnt = np.zeros(n + 1, np.int64)
    for i in range(lab.shape[0]):
        if mask[i]:
            cnt[lab[i]] += 1
    cnt[0] = 0
    k = 0
    for j in range(n + 1):
        if cnt[j] > cnt[k]:
            k = j
    sel = np.empty(cnt[k], np.int64)
    m = 0
    if cnt[k] > 0:
        for i in range(lab.shape[0]):
            if lab[i] == k:
                sel[m] = i
                m += 1
    return cnt[k], sel[:m]


@numba.njit(cache=True, nogil=True)
def spacing(s_all, valid, cells, h, w):
    """``rectangle._spacing`` on a grid: for each cell the largest |s| offset to a valid one of its
    4 grid neighbours (indices clipped to the grid, as the numpy code), 0 when none."""
    out = np.zeros(cells.shape[0])
    M = h * w
    for k in range(cells.shape[0]):
        i = cells[k]
        best = np.float32(0.0)
        first = True
        for o in (-w, w, -1, 1):
            j = min(max(i + o, 0), M - 1)
            v = abs(s_all[j] - s_all[i]) if valid[j] else np.float32(0.0)
            if first or v > best:
                best = v
                first = False
        out[k] = best
    return out


@numba.njit(cache=True, nogil=True)
def gather_f64(P3, N3, thr, idx):
    """Points, normals (3, k) and thresholds (k,) at ``idx``, as float64 (RANSAC's working copy)."""
    k = idx.shape[0]
    X = np.empty((3, k))
    N = np.empty((3, k))
    t = np.empty(k)
    for j in range(k):
        i = idx[j]
        for c in range(3):
            X[c, j] = P3[c, i]
            N[c, j] = N3[c, i]
        t[j] = thr[i]
    return X, N, t


@numba.njit(cache=True, nogil=True)
def theil_sen_skew(s_ext, q_ext, usable, nk):
    """``rectangle``'s side skew: the Theil-Sen slope (median of the slopes between pairs of usable
    extremes on the same side, pairs more than 0.1 m apart along s) of the two sides (extremes
    ``[:nk]`` and ``[nk:]``), a side counting with >= 4 usable extremes spanning >= 0.4 m; the
    angle ``atan`` of it, 0 with fewer than 3 slopes. Float64, as the pure-Python version it
    replaces (the same products, quotients, sort and libm atan)."""
    slopes = np.empty(2 * nk * nk)
    m = 0
    for side in range(2):
        a0 = side * nk
        cnt = 0
        smin, smax = np.inf, -np.inf
        for i in range(a0, a0 + nk):
            if usable[i]:
                cnt += 1
                smin = min(smin, s_ext[i])
                smax = max(smax, s_ext[i])
        if cnt < 4 or smax - smin < 0.4:
            continue
        for i in range(a0, a0 + nk):
            if not usable[i]:
                continue
            for j in range(i + 1, a0 + nk):
                if not usable[j]:
                    continue
                ds = s_ext[j] - s_ext[i]
                if abs(ds) > 0.1:
                    slopes[m] = (q_ext[j] - q_ext[i]) / ds
                    m += 1
    if m < 3:
        return 0.0
    v = np.sort(slopes[:m])
    k = v[m // 2] if m % 2 else 0.5 * (v[m // 2 - 1] + v[m // 2])
    return math.atan(k)


@numba.njit(cache=True, nogil=True)
def _pairwise_block(a, lo, n):
    """numpy's pairwise sum of a block of ``n <= 128`` elements ``a[lo:lo + n]`` (8 accumulators,
    a -0.0 start below 8 elements)."""
    if n < 8:
        res = -0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    while i < n - (n % 8):
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@numba.njit(cache=True, nogil=True)
def _pairwise_sum(a, lo, n):
    """numpy's pairwise summation of ``a[lo:lo + n]`` (float64, contiguous): above 128 elements
    the halves (split at a multiple of 8) summed separately and added, blocks as
    ``_pairwise_block``; so ``0.0 + _pairwise_sum(a, 0, len(a))`` is ``a.sum()`` bit for bit
    (tests/unit/test_ramp_kernels.py checks it against numpy). The recursion is unrolled onto a
    stack (numba's on-disk cache does not take recursive functions)."""
    if n <= 128:
        return _pairwise_block(a, lo, n)
    st_lo = np.empty(64, np.int64)
    st_n = np.empty(64, np.int64)
    st_stage = np.empty(64, np.int64)
    st_val = np.empty(64)
    st_lo[0], st_n[0], st_stage[0] = lo, n, 0
    sp = 1
    ret = 0.0
    while sp > 0:
        top = sp - 1
        l, m = st_lo[top], st_n[top]
        if m <= 128:
            ret = _pairwise_block(a, l, m)
            sp -= 1
            continue
        n2 = m // 2
        n2 -= n2 % 8
        if st_stage[top] == 0:  # the left half first
            st_stage[top] = 1
            st_lo[sp], st_n[sp], st_stage[sp] = l, n2, 0
            sp += 1
        elif st_stage[top] == 1:  # its sum kept, then the right half
            st_val[top] = ret
            st_stage[top] = 2
            st_lo[sp], st_n[sp], st_stage[sp] = l + n2, m - n2, 0
            sp += 1
        else:
            ret = st_val[top] + ret
            sp -= 1
    return ret


@numba.njit(cache=True, nogil=True)
def np_sum(a):
    """``a.sum()`` of a contiguous float64 array, as numpy computes it."""
    return 0.0 + _pairwise_sum(a, 0, a.shape[0])


@numba.njit(cache=True, nogil=True)
def hinge_fit(sR, hR, thrR, tan_t, dpl, n_g, n_up, s_end, high, steps, min_chi2):
    """:func:`perception.ramp.hinge.hinge_level` in one pass: the end zone's points, the weighted
    squared residuals of the plane and of the hinge at ``steps`` crease positions (np.linspace's
    points, the stop dropped), each summed as numpy sums (``np_sum``), the best crease and the
    tests. Returns (found, level)."""
    m = sR.shape[0]
    k = 0
    for i in range(m):  # the first extreme, as np.argmax / np.argmin
        if (sR[i] > sR[k]) if high else (sR[i] < sR[k]):
            k = i
    L = min(1.0, 3.0 * np.float64(thrR[k]) / max(tan_t, 1e-6))
    lim = np.float32(s_end - L) if high else np.float32(s_end + L)
    nz = 0
    for i in range(m):
        if (sR[i] > lim) if high else (sR[i] < lim):
            nz += 1
    if nz < 12:
        return False, 0.0
    sz = np.empty(nz)
    hz = np.empty(nz)
    w = np.empty(nz)
    j = 0
    for i in range(m):
        if (sR[i] > lim) if high else (sR[i] < lim):
            sz[j] = np.float64(sR[i])
            hz[j] = np.float64(hR[i])
            t = np.float64(thrR[i])
            w[j] = 1.0 / (t * t)
            j += 1
    start = s_end - L if high else s_end + L
    step = (s_end - start) / steps
    term = np.empty(nz)
    best_b, best = 0, np.inf
    cb = 0.0
    for b in range(steps):
        c = np.float64(b) * step + start
        for i in range(nz):
            S = min(sz[i], c) if high else max(sz[i], c)
            e = hz[i] - (dpl - n_g * S) / n_up
            term[i] = (e * e) * w[i]
        sse = np_sum(term)
        if b == 0 or sse < best:  # the first minimum, as np.argmin
            best, best_b, cb = sse, b, c
    for i in range(nz):
        e = hz[i] - (dpl - n_g * sz[i]) / n_up
        term[i] = (e * e) * w[i]
    sse0 = np_sum(term)
    beyond = 0
    for i in range(nz):
        if (sz[i] > cb) if high else (sz[i] < cb):
            beyond += 1
    if beyond < 6 or 4.0 * (sse0 - best) < min_chi2:
        return False, 0.0
    return True, (dpl - n_g * cb) / n_up
