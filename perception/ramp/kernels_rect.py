"""The rectangle stage: landing bands, assignment, the ramp's cells and points, sides, skew (numba; see :mod:`perception.ramp.kernels` for why and how they stay exact)."""

from __future__ import annotations

import math

import numba
import numpy as np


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
