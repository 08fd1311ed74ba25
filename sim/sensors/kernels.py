"""One-pass (numba) kernels for the full-resolution steps of the depth stages.

Written by hand for speed: each stage's numpy / OpenCV version makes 5-10 passes over the
640x480 frame, each allocating (and page-faulting) a fresh 1.2 MB array; these make one. (A
single gather pass is no faster than ``cv2.remap``: the lateral stage keeps OpenCV.) They
reproduce the OpenCV / numpy steps they replace bit for bit (float32 throughout, the same
operations in the same order, no fused multiply-add: numba does not contract without fastmath):

* ``cv2.resize(small, (W, H), INTER_NEAREST)`` by an exact factor k reads ``small[v // k, u // k]``;
* ``cv2.multiply(a, b, scale=s)`` is ``(s * a) * b`` in float32; ``cv2.add`` and ``cv2.divide``
  of a scalar by an array are plain IEEE float32 ``+`` and ``/`` (x / 0 = inf).

tests/unit/test_sensor_kernels.py checks each against the numpy / OpenCV steps it replaces, byte
for byte; the stages fall back to those steps where a kernel's preconditions fail (image sides not
multiples of 4).
"""

from __future__ import annotations

import numba
import numpy as np


def fits(shape: tuple[int, ...]) -> bool:
    """True when the kernels apply: sides multiples of 4 (the 2x and 4x grids divide exactly)."""
    return len(shape) == 2 and shape[0] % 4 == 0 and shape[1] % 4 == 0 and shape[0] > 0 and shape[1] > 0


@numba.njit(cache=True, nogil=True, error_model="numpy")
def distort(z0, dd, fb, no_return):
    """``z f b / (f b + z dd)`` where ``z > no_return`` and the denominator is positive, else 0
    (``distortion_field``'s steps: ``den = cv2.multiply(z, dd); den += fb; np.divide(z * fb, den)``).
    Branch-free rows (a select, not a jump) so that LLVM vectorises the loop."""
    H, W = z0.shape
    out = np.empty((H, W), np.float32)
    for v in range(H):
        _distort_row(z0[v], dd[v], out[v], fb, no_return)
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _distort_row(zr, dr, orow, fb, no_return):
    """One row of :func:`distort` (``orow`` may be ``zr``: each pixel reads only itself)."""
    zero = np.float32(0.0)
    for u in range(zr.shape[0]):
        z = zr[u]
        den = z * dr[u]
        den = den + fb
        r = (z * fb) / den
        orow[u] = r if (z > no_return) & (den > zero) else zero


@numba.njit(cache=True, nogil=True, error_model="numpy")
def add_scaled_noise(z0, noise, sig_s, scale, no_return):
    """``cv2.add(z0, cv2.multiply(noise, upsample4(sig_s), scale=scale))``, 0 where ``z0 <= no_return``
    (``scale`` 1 gives ``cv2.multiply(noise, sig)``: (1 * a) * b = a * b exactly). The 4x grid's
    row is expanded once per 4 image rows; branch-free rows so that LLVM vectorises the loop."""
    H, W = z0.shape
    out = np.empty((H, W), np.float32)
    zero = np.float32(0.0)
    sig = np.empty(W, np.float32)
    for v in range(H):
        if v % 4 == 0:
            sr = sig_s[v >> 2]
            for u in range(W):
                sig[u] = sr[u >> 2]
        zr, nr, orow = z0[v], noise[v], out[v]
        for u in range(W):
            z = zr[u]
            r = z + (scale * nr[u]) * sig[u]
            orow[u] = zero if z <= no_return else r
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def quantise(z0, fbq, no_return):
    """Disparity in steps: ``fbq / rint(fbq / z)``, with the NaN bit pattern OR-ed in where
    ``z <= no_return`` or the rounded disparity is not positive (``disparity_quantise``'s steps)."""
    H, W = z0.shape
    out = np.empty((H, W), np.float32)
    bits = out.view(np.uint32)
    nan_bits = np.uint32(0x7FC00000)
    for v in range(H):
        for u in range(W):
            z = z0[v, u]
            disp = np.rint(fbq / z)
            out[v, u] = fbq / disp
            if z <= no_return or disp <= 0:
                bits[v, u] = bits[v, u] | nan_bits
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def settle(depth, full, use_full, half, use_half):
    """``depth * ~(full | upsample2(half))`` (``DepthSample.settled``'s steps; multiplying by the
    mask's 0 / 1 as numpy does, so -0.0 and NaN come out alike). ``full`` (H, W) bool and ``half``
    (H/2, W/2) uint8 0/1 are read only when ``use_full`` / ``use_half`` (else pass any (1, W) /
    (1, W/2) array). The 2x grid's row is expanded once per 2 image rows."""
    H, W = depth.shape
    out = np.empty((H, W), np.float32)
    one = np.float32(1.0)
    hrow = np.zeros(W, np.uint8)
    for v in range(H):
        if use_half and v % 2 == 0:
            hs = half[v >> 1]
            for u in range(W):
                hrow[u] = hs[u >> 1]
        fv, dv, ov = full[v if use_full else 0], depth[v], out[v]
        for u in range(W):
            bad = (use_full and fv[u]) | (hrow[u] != 0)
            ov[u] = dv[u] * (one - np.float32(bad))
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def box_bank(values, W, r, inv_area):
    """``float32(S * inv_area)`` at every index ``i`` of the flat bank ``values``, ``S`` the float64
    sum of the (2r+1) x (2r+1) box around ``i`` when the bank is read as rows of ``W`` (``i +
    a W + b``, |a|, |b| <= r); 0 within ``r W + r`` of either end. Each sum is made afresh from its
    terms (no running sum: an inexact term cannot spread to other sums). Where every term is a
    multiple of ``q`` and all partial sums stay below ``2^53 q``, every float64 step is exact and
    ``S`` is the box's exact sum, whatever the order: then this is what ``cv2.blur`` (float64 sums,
    times 1 / area, rounded to float32) gives at interior pixels (NoiseBank.box_normals)."""
    n = values.size
    s1 = np.zeros(n, np.float64)
    for i in range(r, n - r):
        acc = 0.0
        for d in range(-r, r + 1):
            acc += np.float64(values[i + d])
        s1[i] = acc
    out = np.zeros(n, np.float32)
    for i in range(r * W + r, n - r * W - r):
        acc = 0.0
        for a in range(-r, r + 1):
            acc += s1[i + a * W]
        out[i] = np.float32(acc * inv_area)
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")
def _noise_row(z, sig, sig_s, noise_row, scale, v, no_return):
    """:func:`add_scaled_noise` on image row ``v`` held in the buffer ``z`` (in place): ``sig``
    is the row's sigma buffer, re-expanded from the 4x grid ``sig_s`` every 4th row."""
    W = z.size
    if v % 4 == 0:
        sr = sig_s[v >> 2]
        for u in range(W):
            sig[u] = sr[u >> 2]
    zero = np.float32(0.0)
    for u in range(W):
        a = z[u]
        r = a + (scale * noise_row[u]) * sig[u]
        z[u] = zero if a <= no_return else r


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _chain(z0, use_d, dd, fb, use1, f1, s1, sc1, use2, f2, s2, sc2, use_q, fbq, no_return):
    """:func:`distort`, then up to two :func:`add_scaled_noise`, then :func:`quantise` (each when
    its ``use_*`` flag is set), in one pass over the image: row by row, each step a branch-free
    loop over a row buffer that stays in L1 (so LLVM vectorises it as in the separate kernels).
    Each step is a function of its own pixel only, so this gives the bytes of the separate passes.
    Unused slots take any 2-D float32 array."""
    H, W = z0.shape
    out = np.empty((H, W), np.float32)
    z = np.empty(W, np.float32)
    sig1 = np.empty(W, np.float32)
    sig2 = np.empty(W, np.float32)
    bits = out.view(np.uint32)
    nan_bits = np.uint32(0x7FC00000)
    for v in range(H):
        zr = z0[v]
        for u in range(W):
            z[u] = zr[u]
        if use_d:
            _distort_row(z, dd[v], z, fb, no_return)
        if use1:
            _noise_row(z, sig1, s1, f1[v], sc1, v, no_return)
        if use2:
            _noise_row(z, sig2, s2, f2[v], sc2, v, no_return)
        orow = out[v]
        if use_q:
            for u in range(W):
                a = z[u]
                disp = np.rint(fbq / a)
                orow[u] = fbq / disp
                if a <= no_return or disp <= 0:
                    bits[v, u] = bits[v, u] | nan_bits
        else:
            for u in range(W):
                orow[u] = z[u]
    return out


_UNUSED = np.zeros((1, 1), np.float32)


def chain_accepts(ops: tuple, kind: str) -> bool:
    """True when an op of ``kind`` ("distort" or "noise") can join the pending ``ops`` in the one
    pass of :func:`apply_chain` (a distortion first, then at most two noises)."""
    if kind == "distort":
        return not ops
    return kind == "noise" and sum(op[0] == "noise" for op in ops) < 2


def apply_chain(z0: np.ndarray, ops: tuple, no_return: np.float32, fbq: np.float32 | None = None) -> np.ndarray:
    """The pending element-wise ops (``("distort", dd, fb)``, ``("noise", field, sig_s, scale)``;
    in :func:`chain_accepts` order) on ``z0``, then the disparity quantisation when ``fbq`` is
    given, in one pass: the bytes of :func:`distort`, :func:`add_scaled_noise` and :func:`quantise`."""
    d = [op for op in ops if op[0] == "distort"]
    n = [op for op in ops if op[0] == "noise"]
    dd, fb = (d[0][1], d[0][2]) if d else (_UNUSED, np.float32(0.0))
    f1, s1, sc1 = n[0][1:] if n else (_UNUSED, _UNUSED, np.float32(0.0))
    f2, s2, sc2 = n[1][1:] if len(n) > 1 else (_UNUSED, _UNUSED, np.float32(0.0))
    return _chain(z0, bool(d), dd, np.float32(fb), bool(n), f1, s1, np.float32(sc1), len(n) > 1, f2, s2,
                  np.float32(sc2), fbq is not None, np.float32(0.0 if fbq is None else fbq), np.float32(no_return))


@numba.njit(cache=True, nogil=True, error_model="numpy")
def clean_grids(depth):
    """``z0 = np.fmax(depth, 0)`` (0 where NaN or not positive: numpy's fmax gives +0.0 for -0.0
    too) and its 2x grid ``z0[::2, ::2]`` (contiguous) in one pass."""
    H, W = depth.shape
    z0 = np.empty((H, W), np.float32)
    zh = np.empty(((H + 1) // 2, (W + 1) // 2), np.float32)
    zero = np.float32(0.0)
    for v in range(H):
        dr, zr = depth[v], z0[v]
        for u in range(W):
            a = dr[u]
            zr[u] = a if a > zero else zero
        if v % 2 == 0:
            hr = zh[v >> 1]
            for u in range(0, W, 2):
                hr[u >> 1] = zr[u]
    return z0, zh
