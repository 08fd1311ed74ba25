"""One-pass (numba) kernels of the line-laser image's full-frame steps, the same bytes as numpy's.

Written by hand for speed: these run on every pixel of every laser frame (20 Hz in the closed
loop). :func:`surface_normals` replaces ``sim.laser._surface_normals``' numpy steps (two
``np.diff``, six ``concatenate``, two ``copyto`` and three ``einsum`` over (H, W, 3) float64
arrays, ~12 full-frame temporaries) with one pass; :func:`srgb_encode` replaces the sRGB
``np.power`` of ``LaserCamera.encode`` (float64 or float32) by the 8-bit thresholds of numpy's own
formula; :func:`finite_points` is ``np.isfinite(P).all(axis=-1)`` without the slow short-axis
reduction. All give
numpy's bytes: the same float64 operations in the same order (no fused multiply-add: numba does
not contract without fastmath; numpy's ``einsum`` over a length-3 axis sums ``(a0 b0 + a2 b2) +
a1 b1``, measured: its two-accumulator loop), checked by tests/unit/test_laser_kernels.py against the numpy code on rendered frames
and random data.
"""

from __future__ import annotations

import functools

import numba
import numpy as np


def surface_normals(P: np.ndarray):
    """(du, dv, n, True) of ``sim.laser._surface_normals`` for a C-contiguous (H, W, 3) float64
    ``P`` (:func:`_normals`; (.., False) when ``P`` holds an infinity). The outputs are allocated
    by numpy, not inside the kernel: numpy asks for huge pages on large arrays, numba's allocator
    does not, and the 4 KB page faults of three fresh 7 MB arrays cost more than the pass itself
    (measured 14 ms against 0.4 ms at 640x480)."""
    H, W = P.shape[0], P.shape[1]
    du, dv, n = (np.empty((H, W, 3), np.float64) for _ in range(3))
    return du, dv, n, _normals(P, du, dv, n)


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _one_sided(P, v, u, sv, su, has_fwd, has_bwd):
    """The one-sided difference at (v, u) along (sv, su): the forward one unless the backward one
    is smaller, or the forward one is missing and the backward one finite (NaN outside the image)."""
    nan = np.nan
    if has_fwd:
        f0 = P[v + sv, u + su, 0] - P[v, u, 0]
        f1 = P[v + sv, u + su, 1] - P[v, u, 1]
        f2 = P[v + sv, u + su, 2] - P[v, u, 2]
        nf = (f0 * f0 + f2 * f2) + f1 * f1
    else:
        f0 = f1 = f2 = nf = nan
    if has_bwd:
        b0 = P[v, u, 0] - P[v - sv, u - su, 0]
        b1 = P[v, u, 1] - P[v - sv, u - su, 1]
        b2 = P[v, u, 2] - P[v - sv, u - su, 2]
        nb = (b0 * b0 + b2 * b2) + b1 * b1
    else:
        b0 = b1 = b2 = nb = nan
    ub = (not nf <= nb) & np.isfinite(nb)  # selects, not jumps: the side is data-dependent
    return (b0 if ub else f0), (b1 if ub else f1), (b2 if ub else f2)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _normals(P, du, dv, n):
    """Fill (du, dv, n) as ``sim.laser._surface_normals`` does; per pixel the one-sided difference
    with the smaller squared norm along u and along v (the forward one unless the backward one is smaller, or the forward one is missing and the
    backward one finite), and the unit normal du x dv (NaN where it has no length). False when
    ``P`` holds an infinity (the caller then takes numpy's steps)."""
    H, W = P.shape[0], P.shape[1]
    nan = np.nan
    inf = np.inf
    for v in range(H):
        for u in range(W):
            if abs(P[v, u, 0]) == inf or abs(P[v, u, 1]) == inf or abs(P[v, u, 2]) == inf:
                return False  # NaN payloads of inf - inf: left to numpy's steps
            a0, a1, a2 = _one_sided(P, v, u, 0, 1, u + 1 < W, u > 0)  # along u
            du[v, u, 0], du[v, u, 1], du[v, u, 2] = a0, a1, a2
            f0, f1, f2 = _one_sided(P, v, u, 1, 0, v + 1 < H, v > 0)  # along v
            dv[v, u, 0], dv[v, u, 1], dv[v, u, 2] = f0, f1, f2
            c0 = a1 * f2 - a2 * f1
            c1 = a2 * f0 - a0 * f2
            c2 = a0 * f1 - a1 * f0
            nn = np.sqrt((c0 * c0 + c2 * c2) + c1 * c1)
            nn = nn if nn > 0 else nan
            n[v, u, 0], n[v, u, 1], n[v, u, 2] = c0 / nn, c1 / nn, c2 / nn
    return True


def _srgb_numpy(x: np.ndarray) -> np.ndarray:
    """``LaserCamera.encode``'s sRGB steps on clipped values (the reference the thresholds come from)."""
    y = np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)
    return np.round(y * 255.0).astype(np.uint8)


#: Cells of the [0, 1] grid that index the thresholds (fine enough for one threshold per cell at most).
_CELLS = 1 << 13


_BITS = {np.dtype(np.float64): np.int64, np.dtype(np.float32): np.int32}


@functools.lru_cache(maxsize=2)
def srgb_tables(dtype=np.float64) -> tuple[np.ndarray, np.ndarray]:
    """(thresholds, per-cell start) of the 8-bit sRGB code of ``dtype`` (float64 or float32) values:
    ``thr[k - 1]`` is the smallest ``x`` in [0, 1] that numpy's formula (:func:`_srgb_numpy`, in
    that dtype) codes as ``k`` or more (found by bisection on the bit patterns, which order like
    the non-negative values); ``start[c]`` the code of the cell ``[c / C, (c + 1) / C)``'s lower
    end. The formula is checked monotone over +-4096 values around every threshold (numpy's
    ``power`` is within a few ulps of the true function, so farther values cannot land on the
    other side of a code boundary)."""
    dt = np.dtype(dtype)
    ib = _BITS[dt]
    lo_bits = np.array([0.0], dt).view(ib)[0]
    hi_bits = np.array([1.0], dt).view(ib)[0]

    def code(bits):
        return _srgb_numpy(np.asarray(bits, ib).view(dt))

    thr = np.empty(255, dt)
    for k in range(1, 256):
        lo, hi = int(lo_bits), int(hi_bits)  # code(lo) < k <= code(hi)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if code([mid])[0] >= k:
                hi = mid
            else:
                lo = mid
        thr[k - 1] = np.array([hi], ib).view(dt)[0]
        w = np.arange(hi - 4096, hi + 4096, dtype=ib)
        w = w[(w >= lo_bits) & (w <= hi_bits)]
        want = np.searchsorted(thr[:k], w.view(dt), side="right")  # code from the thresholds found so far
        if not np.array_equal(np.minimum(code(w).astype(np.int64), k), want):
            raise AssertionError(f"sRGB code not monotone near its threshold {k}: the table would not be exact")
    if code([hi_bits])[0] != 255 or code([lo_bits])[0] != 0:
        raise AssertionError("sRGB code of 0 / 1 is not 0 / 255")
    edges = (np.arange(_CELLS, dtype=np.float64) / _CELLS).astype(dt)  # exact: multiples of 2^-13
    start = np.searchsorted(thr, edges, side="right").astype(np.int32)
    ends = np.searchsorted(thr, np.append(edges[1:], dt.type(1.0)), side="left")
    if np.any(ends - start > 1):
        raise AssertionError("sRGB table: a cell holds more than one threshold")
    for a in (thr, start):
        a.setflags(write=False)
    return thr, start


@numba.njit(cache=True, nogil=True)
def _encode(x, thr, start, out):
    """Codes of ``x`` (any shape, flattened) into ``out``; False (``out`` partly written) at a NaN."""
    xs = x.ravel()
    os_ = out.ravel()
    C = start.size
    zero, one = thr.dtype.type(0.0), thr.dtype.type(1.0)
    for i in range(xs.size):
        a = xs[i]
        if a != a:
            return False
        a = min(max(a, zero), one)
        c = min(np.int64(a * C), C - 1)  # exact: C is a power of two
        k = start[c]
        if k < 255 and a >= thr[k]:
            k += 1
        os_[i] = k
    return True


def srgb_encode(lin: np.ndarray) -> np.ndarray | None:
    """``np.round(srgb(np.clip(lin, 0, 1)) * 255).astype(np.uint8)`` for a float64 or float32
    array (numpy's steps in that dtype), or None where it does not apply (another dtype, a NaN:
    the caller keeps numpy's steps)."""
    if not isinstance(lin, np.ndarray) or lin.dtype not in _BITS:
        return None
    x = np.ascontiguousarray(lin)
    out = np.empty(x.shape, np.uint8)
    thr, start = srgb_tables(x.dtype.type)
    return out if _encode(x, thr, start, out) else None


def finite_points(P: np.ndarray) -> np.ndarray:
    """``np.isfinite(P).all(axis=-1)`` of an (..., 3) array, the same bools: three element-wise
    passes instead of numpy's reduction over a length-3 axis (~8 ms at 640x480, ~10x this)."""
    f = np.isfinite(P[..., 0])
    f &= np.isfinite(P[..., 1])
    f &= np.isfinite(P[..., 2])
    return f


def sheet_band(P: np.ndarray, O: np.ndarray, s: np.ndarray, dsdu: np.ndarray, dsdv: np.ndarray, finite: np.ndarray,
               waist_m: float, divergence_rad: float, psf_sigma_px: float):
    """(r, sig_eff, band) of one emitter in ``sim.laser.composite_laser``, its numpy steps' bytes:
    ``r = sqrt(einsum(rel, rel))`` (rel = P - O), the footprint-widened profile ``sig_eff =
    sqrt((0.5 half_width(r))^2 + nan_to_num(dsdu^2 + dsdv^2) (1/12 + psf^2))`` and the band
    ``finite & (|s| < 4 sig_eff)``, in one pass instead of ~15 full-frame float64 passes.
    ``s``, ``dsdu``, ``dsdv`` stay numpy's (matrix products, whose summation order is BLAS's)."""
    H, W = s.shape
    r = np.empty((H, W), np.float64)
    se = np.empty((H, W), np.float64)
    band = np.empty((H, W), np.bool_)
    _band(np.ascontiguousarray(P), float(O[0]), float(O[1]), float(O[2]), np.ascontiguousarray(s),
          np.ascontiguousarray(dsdu), np.ascontiguousarray(dsdv), np.ascontiguousarray(finite),
          float(waist_m) ** 2, float(divergence_rad), 1.0 / 12.0 + float(psf_sigma_px) ** 2, r, se, band)
    return r, se, band


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _band(P, o0, o1, o2, s, dsdu, dsdv, finite, w2, div, c, r_out, se_out, band_out):
    """The per-pixel steps of :func:`sheet_band`, in numpy's order of operations (``einsum`` over
    the 3-axis: ``(a0^2 + a2^2) + a1^2``; ``r * 0.5 * div`` left to right; ``nan_to_num``: NaN -> 0,
    +-inf -> +-max float)."""
    H, W = s.shape
    big = np.finfo(np.float64).max
    for v in range(H):
        for u in range(W):
            a0 = P[v, u, 0] - o0
            a1 = P[v, u, 1] - o1
            a2 = P[v, u, 2] - o2
            r = np.sqrt((a0 * a0 + a2 * a2) + a1 * a1)
            t = (r * 0.5) * div
            sig = 0.5 * np.sqrt(w2 + t * t)
            du, dv = dsdu[v, u], dsdv[v, u]
            f = du * du + dv * dv
            if f != f:
                f = 0.0
            elif f == np.inf:
                f = big
            elif f == -np.inf:
                f = -big
            se = np.sqrt(sig * sig + f * c)
            r_out[v, u] = r
            se_out[v, u] = se
            band_out[v, u] = finite[v, u] and abs(s[v, u]) < 4.0 * se
