"""Plane stages: RANSAC hypotheses and working copy, components, numpy's summation, the hinge fit (numba; see :mod:`perception.ramp.kernels` for why and how they stay exact)."""

from __future__ import annotations

import numba
import numpy as np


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
