"""The numba kernels of the incline detector (perception/ramp/kernels.py) give the same bytes as
the numpy / OpenCV steps they replaced (written out here as the reference), on random grids with
missing cells, NaN pixels and values at the thresholds."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from perception.ramp import kernels
from perception.ramp.preprocess import _outliers_ok


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape
    assert a.tobytes() == b.tobytes()


def _depth(rng, H=96, W=128, holes=0.2):
    d = rng.uniform(0.4, 6.0, (H, W)).astype(np.float32)
    d[rng.random((H, W)) < holes] = np.nan
    d[rng.random((H, W)) < 0.05] = 0.0
    return d


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_present_mean_holes(seed):
    rng = np.random.default_rng(seed)
    d = _depth(rng)
    d[:, :40][rng.random((d.shape[0], 40)) < 0.6] = np.nan  # blocks with fewer than half present
    src = d[::2]  # a strided view, as the detector passes it
    rb, s = 4, 8
    h, w = src.shape[0] // rb, src.shape[1] // s
    db = cv2.resize(src, (w, h), interpolation=cv2.INTER_AREA)
    with np.errstate(invalid="ignore"):
        ci, cj = np.nonzero(~(db > np.float32(0.0)))
    ref = db.copy()
    vals = src[: h * rb, : w * s].reshape(h, rb, w, s)[ci, :, cj, :].reshape(len(ci), rb * s)
    with np.errstate(invalid="ignore"):
        ok = vals > np.float32(0.0)
    cnt = ok.sum(axis=1)
    total = np.where(ok, vals, np.float32(0.0)).sum(axis=1, dtype=np.float64)
    good = cnt >= 0.5 * rb * s - 1e-9
    ref[ci, cj] = np.where(good, total / np.maximum(cnt, 1), np.nan).astype(np.float32)
    got = db.copy()
    kernels.present_mean_holes(src, got, ci, cj, rb, s, 0.5 * rb * s - 1e-9)
    assert len(ci) > 10 and good.any() and (~good).any()
    _same(got, ref)


@pytest.mark.parametrize("seed", [0, 1])
def test_grid_cells(seed):
    rng = np.random.default_rng(seed)
    h, w = 60, 80
    db = rng.uniform(0.02, 6.0, (h, w)).astype(np.float32)
    db[rng.random((h, w)) < 0.1] = np.nan
    db[10:20, 10:20] = 2.0  # equal ranges: exactly at the tolerance of their neighbours
    db[30, 40] = 2.0 * 1.05
    ray = rng.uniform(1.0, 1.3, (h, w)).astype(np.float32)
    xs = np.linspace(-0.5, 0.5, w, dtype=np.float32)
    ys = np.linspace(-0.4, 0.4, h, dtype=np.float32)
    for support in (0, 2):
        rr = db * ray
        with np.errstate(invalid="ignore"):
            valid = (rr > np.float32(0.05)) & (rr <= np.float32(5.0))
        n0 = int(valid.sum())
        if support:
            valid &= _outliers_ok(rr, valid, 0.05, support)
        rr = np.where(valid, rr, np.float32(0.0))
        z = np.where(valid, db, np.float32(0.0))
        P3 = np.empty((3, h, w), np.float32)
        np.multiply(z, xs[None, :], out=P3[0])
        np.multiply(z, ys[:, None], out=P3[1])
        P3[2] = z
        k0, k1, v, r, P = kernels.grid_cells(db, ray, xs, ys, np.float32(5.0), np.float32(0.05), support)
        assert (k0, k1) == (n0, int(valid.sum()))
        _same(v, valid)
        _same(r, rr)
        _same(P, P3)


def _normals_reference(z, valid, rr, xs, ys, s, fx, fy, k, g, mdc):
    """perception/ramp/normals.py's inverse-depth normals before the kernel (numpy + OpenCV)."""
    box = lambda a: cv2.boxFilter(a, -1, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)  # noqa: E731
    h, w = valid.shape
    N3 = np.zeros((3, h, w), np.float32)
    nvalid = np.zeros((h, w), bool)
    kern = np.zeros((2 * g + 1, 2 * g + 1), np.uint8)
    kern[g, g] = kern[0, g] = kern[-1, g] = kern[g, 0] = kern[g, -1] = 1
    V = valid.astype(np.float32)
    inv = np.divide(np.float32(1.0), z, out=np.zeros_like(z), where=valid)
    C = box(V)
    Wm = box(inv) / np.maximum(C, np.float32(1.0))
    ok = cv2.erode(((C >= np.float32(0.5 * k * k)) & valid).view(np.uint8), kern,
                   borderType=cv2.BORDER_CONSTANT, borderValue=0)
    ic = (slice(g, h - g), slice(g, w - g))
    a = (Wm[g:h - g, 2 * g:] - Wm[g:h - g, : w - 2 * g]) * np.float32(fx / (2 * g * s))
    b = (Wm[2 * g:, g:w - g] - Wm[: h - 2 * g, g:w - g]) * np.float32(fy / (2 * g * s))
    c = Wm[ic] - a * xs[None, g:w - g] - b * ys[g:h - g, None]
    nn2 = a * a + b * b + c * c
    hi = cv2.dilate(rr, kern, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    lo = cv2.erode(rr, kern, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    lim = rr * np.float32(mdc * g)
    dok = (((hi - rr) <= lim) & ((rr - lo) <= lim))[g:h - g, g:w - g]
    good = ok[ic].view(bool) & (nn2 > 0) & dok
    inv_n = np.divide(np.float32(-1.0), np.sqrt(nn2), out=np.zeros_like(nn2), where=good)
    N3[0][ic] = a * inv_n
    N3[1][ic] = b * inv_n
    N3[2][ic] = c * inv_n
    nvalid[ic] = good
    return C, box(inv), N3, nvalid


@pytest.mark.parametrize("seed", [0, 1])
def test_inverse_depth_normals(seed):
    rng = np.random.default_rng(seed)
    h, w, s, k, g = 60, 80, 8, 3, 2
    xs = np.linspace(-0.5, 0.5, w, dtype=np.float32)
    ys = np.linspace(-0.4, 0.4, h, dtype=np.float32)
    # a plane with noise, holes and a step (the depth-change test must drop cells there)
    z = (1.0 / (0.1 * xs[None, :] + 0.6 * ys[:, None] + 0.5)).astype(np.float32)
    z *= rng.normal(1.0, 0.002, (h, w)).astype(np.float32)
    z[:, 50:] += np.float32(0.4)
    valid = rng.random((h, w)) > 0.1
    z = np.where(valid, z, np.float32(0.0))
    rr = np.where(valid, z * np.float32(1.1), np.float32(0.0)).astype(np.float32)
    C, B, N_ref, v_ref = _normals_reference(z, valid, rr, xs, ys, s, 600.0, 600.0, k, g, 0.12)
    N3 = np.zeros((3, h, w), np.float32)
    nv = np.zeros((h, w), bool)
    kernels.inverse_depth_normals(C, B, valid, rr, xs, ys, np.float32(0.5 * k * k), np.float32(600.0 / (2 * g * s)),
                                  np.float32(600.0 / (2 * g * s)), g, np.float32(0.12 * g), N3, nv)
    assert v_ref.sum() > 1000 and (~v_ref[g:-g, g:-g]).sum() > 100
    _same(nv, v_ref)
    _same(N3, N_ref)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_plan_bands_assign_mask_count_beyond(seed):
    rng = np.random.default_rng(seed)
    M = 4800
    G = rng.uniform(-2, 2, (4, M)).astype(np.float32)
    G[:, :50] = np.float32(0.5)  # values exactly at the thresholds
    thr = rng.uniform(0.005, 0.05, M).astype(np.float32)
    valid, level, cand, taken = (rng.random(M) < p for p in (0.9, 0.3, 0.8, 0.1))
    f32 = np.float32
    dpl, q0, q1, s0, s1, S, tol = 0.3, -0.5, 0.8, 0.5, 1.2, 0.8, 0.5
    hl_end, hu_end = 0.1, 0.5
    d, inq, lo, hi = kernels.plan_bands(G, f32(dpl), f32(q0), f32(q1), f32(s0 - S), f32(s0), f32(s1), f32(s1 + S),
                                        cand, f32(hl_end), f32(hu_end), f32(tol))
    s_all, q_all, h_all = G[0], G[1], G[2]
    d_ref = G[3] - f32(dpl)
    inq_ref = (q_all >= f32(q0)) & (q_all <= f32(q1))
    lo_ref = np.nonzero(inq_ref & (s_all < f32(s0)) & (s_all >= f32(s0 - S)) & cand
                        & (np.abs(h_all - f32(hl_end)) < f32(tol)))[0]
    hi_ref = np.nonzero(inq_ref & (s_all > f32(s1)) & (s_all <= f32(s1 + S)) & cand
                        & (np.abs(h_all - f32(hu_end)) < f32(tol)))[0]
    _same(d, d_ref)
    _same(inq, inq_ref)
    _same(lo, lo_ref)
    _same(hi, hi_ref)
    assert len(lo) > 10 and len(hi) > 10
    absd = np.abs(d_ref)
    for h_low, h_up, tk in ((None, None, None), (0.1, None, taken), (None, 0.5, None), (0.1, 0.5, taken)):
        A = valid & (absd < thr)
        if h_low is None:
            A &= ~(level & (s_all < f32(s0)))
        if h_up is None:
            A &= ~(level & (s_all > f32(s1)))
        if tk is not None:
            A &= ~tk
        if h_low is not None:
            A &= absd < np.abs(h_all - f32(h_low))
        if h_up is not None:
            A &= absd < np.abs(h_all - f32(h_up))
        out = np.empty(M, np.uint8)
        kernels.assign_mask(G, d, thr, valid, level, tk if tk is not None else valid, tk is not None,
                            h_low is not None, f32(s0), f32(h_low or 0.0), h_up is not None, f32(s1),
                            f32(h_up or 0.0), out)
        _same(out.view(bool), A)
    inR = rng.random(M) < 0.3
    for lo_, hi_ in ((-1.0, 0.45), (0.5, 1.3)):
        ref = np.count_nonzero(inq & valid & ~inR & (s_all >= f32(lo_)) & (s_all <= f32(hi_)))
        assert kernels.count_beyond(s_all, inq, valid, inR, f32(lo_), f32(hi_)) == ref


def test_side_refine_matches_pixel_dots():
    """The fused side refinement against Prepared.pixel_dots and the numpy reduction it replaced."""
    from core.frame import CameraIntrinsics
    from perception.ramp.preprocess import Prepared

    rng = np.random.default_rng(3)
    s, h, w = 8, 12, 16
    H, W = h * s, w * s
    d = rng.uniform(0.8, 3.0, (H, W)).astype(np.float32)
    d[rng.random((H, W)) < 0.15] = np.nan
    intr = CameraIntrinsics(width=W, height=H, fx=110.0, fy=112.0, cx=63.5, cy=47.5)
    prep = Prepared(reason=None, up=np.array([0.0, -1.0, 0.0]), shape=(h, w), src=("depth", d, intr, s))
    cells = np.array([0, 5, w - 1, w + 3, 5 * w + 7, h * w - 1, (h - 1) * w + 2, 3 * w], np.int64)
    l, n, up, g = (v / np.linalg.norm(v) for v in rng.normal(size=(4, 3)))
    Wm = np.array([l, n, up, g])
    n_c = len(cells)
    sign = np.where(np.arange(n_c) < n_c // 2, -1.0, 1.0)
    for dpl, thr, h_low, h_up in ((0.1, 0.8, None, None), (0.1, 0.8, -0.3, None), (0.0, 0.5, 0.2, -0.4)):
        thr_c = np.full(n_c, thr)
        qc = 0.05
        dots = prep.pixel_dots(cells, Wm)
        dq, dd, dh = dots[0], np.abs(dots[1] - dpl), dots[2]
        on = dd < thr_c[:, None]
        if h_low is not None:
            on &= dd < np.abs(dh - h_low)
        if h_up is not None:
            on &= dd < np.abs(dh - h_up)
        val = (dq - qc) * sign[:, None]
        val = np.where(on & (val > 0), val, -np.inf)
        j = np.argmax(val, axis=1)
        rows = np.arange(n_c)
        hit = np.isfinite(val[rows, j])
        s_ref, q_ref = np.zeros(n_c), np.zeros(n_c)
        s_ref[hit] = dots[3][rows, j][hit]
        q_ref[hit] = dq[rows, j][hit]
        s_got, q_got = np.zeros(n_c), np.zeros(n_c)
        got_hit = kernels.side_refine(d, cells, w, s, max(1, s // 4), intr.cx, intr.cy, intr.fx, intr.fy, Wm, dpl,
                                      thr_c, sign, qc, h_low is not None, h_low or 0.0, h_up is not None,
                                      h_up or 0.0, s_got, q_got)
        assert hit.any()
        _same(got_hit, hit)
        _same(s_got, s_ref)
        _same(q_got, q_ref)


@pytest.mark.parametrize("k", [3, 40, 512])
def test_ransac_hypotheses(k):
    rng = np.random.default_rng(k)
    X = rng.normal(size=(3, k)) * np.array([[1.0], [0.2], [3.0]])
    X[:, 1] = X[:, 0]  # a degenerate triangle where the table picks 0 and 1
    table = rng.random((3, 24))
    table[:, 0] = [0.0, 1.0 / k, 0.5]
    up = np.array([0.0, -math.cos(0.3), math.sin(0.3)])
    tri = (table * k).astype(np.int64)
    A, B, C = X[:, tri[0]], X[:, tri[1]], X[:, tri[2]]
    e1, e2 = B - A, C - A
    Hr = np.stack([e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]])
    hn = np.sqrt((Hr * Hr).sum(axis=0))
    good = hn > 1e-12
    Hr = Hr[:, good] / hn[good]
    Hr *= np.where(up @ Hr < 0, -1.0, 1.0)
    off = (Hr * A[:, good]).sum(axis=0)
    H, o = kernels.ransac_hypotheses(X, table, up)
    _same(H, Hr)
    _same(o, off)


@pytest.mark.parametrize("seed", [0, 1])
def test_ramp_cells_points_and_largest_component(seed):
    rng = np.random.default_rng(seed)
    h, w = 60, 80
    mask = (rng.random((h, w)) < 0.55).astype(np.uint8)
    n, lab = cv2.connectedComponents(mask, connectivity=8, ltype=cv2.CV_32S)
    nl, lab = n - 1, lab.reshape(-1)
    seed_cells = np.sort(rng.choice(h * w, 300, replace=False))
    min_count = max(3, 0.05 * len(seed_cells))
    cnt = np.bincount(lab[seed_cells], minlength=nl + 1)
    cnt[0] = 0
    keep = np.nonzero(cnt >= min_count)[0]
    R_ref = np.nonzero(np.isin(lab, keep))[0]
    nk, R, rs, cs = kernels.ramp_cells(lab, seed_cells, nl, min_count, w)
    assert nk == len(keep) > 0
    _same(R, R_ref)
    rr_, cc_ = np.divmod(R_ref, w)
    assert (rs, cs) == (rr_.max() - rr_.min(), cc_.max() - cc_.min())
    # the floor's / remainder's largest component
    m = mask.reshape(-1).astype(bool)
    c2 = np.bincount(lab[m], minlength=nl + 1)
    c2[0] = 0
    k = int(np.argmax(c2))
    size, sel = kernels.largest_component(lab, m, nl)
    assert size == c2[k]
    _same(sel, np.nonzero(lab == k)[0])
    # the ramp's points and the cells away from the landings
    G = rng.uniform(-1, 1, (4, h * w)).astype(np.float32)
    thr = rng.uniform(0.01, 0.2, h * w).astype(np.float32)
    for h_low, h_up, min_rel in ((None, None, 20), (-0.5, None, 20), (-0.5, 0.4, 20), (-0.5, 0.4, 10 ** 6)):
        GR = np.take(G, R_ref, axis=1)
        rel = np.ones(len(R_ref), bool)
        thrR = thr[R_ref]
        if h_low is not None:
            rel &= GR[2] - np.float32(h_low) > 2 * thrR
        if h_up is not None:
            rel &= np.float32(h_up) - GR[2] > 2 * thrR
        if np.count_nonzero(rel) < min_rel:
            rel[:] = True
        got = kernels.ramp_points(R_ref, G, thr, h_low is not None, np.float32(h_low or 0.0), h_up is not None,
                                  np.float32(h_up or 0.0), min_rel)
        for a, b in zip(got, (GR[0], GR[1], GR[2], thrR, rel)):
            _same(a, b)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_landing_outer(seed):
    rng = np.random.default_rng(seed)
    M = 500
    s_all = rng.uniform(0, 1, M).astype(np.float32)
    s_all[:40] = np.float32(0.5)  # ties at the cut
    h_all = rng.normal(0.1, 0.02 if seed else 0.2, M).astype(np.float32)
    d_all = rng.normal(0, 0.01, M).astype(np.float32)
    sel = np.sort(rng.choice(M, 101, replace=False))
    for far_low in (True, False):
        sb = s_all[sel]
        cut = np.partition(sb, len(sel) // 2)[len(sel) // 2]
        outer = sel[sb <= cut] if far_low else sel[sb >= cut]
        hs = np.sort(h_all[outer])
        m = len(hs)
        med = hs[m // 2]
        flat = not (hs[(3 * m) // 4] - hs[m // 4] > 0.05)
        md = np.partition(np.abs(d_all[outer]), m // 2)[m // 2]
        mh = np.partition(np.abs(hs - np.float32(med)), m // 2)[m // 2]
        o, f, me, a, b = kernels.landing_outer(sel, s_all, h_all, d_all, far_low)
        _same(o, outer)
        assert (f, float(me), float(a), float(b)) == (flat, float(med), float(md), float(mh))


@pytest.mark.parametrize("seed", [0, 1])
def test_side_bins(seed):
    rng = np.random.default_rng(seed)
    n = 400
    s = rng.uniform(-0.3, 1.7, n).astype(np.float32)
    q = rng.uniform(-0.6, 0.6, n).astype(np.float32)
    lo, hi = float(s.min()), float(s.max())
    nb = int(min(10, max(3, (hi - lo) / 0.15)))
    span = max(hi - lo, 1e-9)
    qlo = float(q.min())
    qspan = float(q.max()) - qlo + 1.0
    bi = np.minimum(((s - lo) * np.float32(nb / span)).astype(np.int64), nb - 1)
    order = np.argsort(bi * qspan + (q - np.float32(qlo)))
    starts = np.searchsorted(bi[order], np.arange(nb + 1))
    okb = (starts[1:] - starts[:-1]) >= 3
    first, last, unique = kernels.side_bins(s, q, nb, np.float32(nb / span), qspan, np.float32(qlo))
    assert unique
    _same(first, order[starts[:-1][okb]])
    _same(last, order[starts[1:][okb] - 1])
    q2 = q.copy()
    b0 = np.nonzero(bi == bi[order[0]])[0]
    q2[b0[:2]] = q2[order[0]]  # two points of one bin share its smallest key: flagged
    assert not kernels.side_bins(s, q2, nb, np.float32(nb / span), qspan, np.float32(qlo))[2]


def test_context_masks_spacing_gather():
    rng = np.random.default_rng(5)
    h, w = 60, 80
    M = h * w
    r = rng.uniform(0, 5, M).astype(np.float32)
    nvalid, valid = rng.random(M) < 0.8, rng.random(M) < 0.9
    cos_up = rng.uniform(0.9, 1.0, M).astype(np.float32)
    a, b, clo, chi = np.float32(0.008), np.float32(0.0015), np.float32(math.cos(0.026)), np.float32(math.cos(0.28))
    cos_up[:20] = clo  # at the thresholds
    cos_up[20:40] = chi
    thr, level, not_wall, cand = kernels.context_masks(r, nvalid, cos_up, valid, a, b, clo, chi)
    _same(thr, a + b * r * r)
    _same(level, nvalid & (cos_up >= clo))
    nw = ~(nvalid & (cos_up < chi))
    _same(not_wall, nw)
    _same(cand, valid & nw)
    s_all = rng.normal(size=M).astype(np.float32)
    idx = np.array([0, 5, w - 1, M - 1, M - w, 3 * w + 7], np.int64)
    i = idx[:, None]
    nb = np.minimum(np.maximum(i + np.array([[-w, w, -1, 1]]), 0), M - 1)
    ref = np.where(valid[nb], np.abs(s_all[nb] - s_all[i]), 0.0).max(axis=1)
    _same(kernels.spacing(s_all, valid, idx, h, w), ref.astype(np.float64))
    P3 = rng.normal(size=(3, M)).astype(np.float32)
    N3 = rng.normal(size=(3, M)).astype(np.float32)
    sub = np.arange(M)[::7]
    X, N, t = kernels.gather_f64(P3, N3, thr, sub)
    _same(X, np.take(P3, sub, axis=1).astype(np.float64))
    _same(N, np.take(N3, sub, axis=1).astype(np.float64))
    _same(t, thr[sub].astype(np.float64))


def test_theil_sen_skew_matches_the_python_reference():
    from perception.ramp.rectangle import _skew

    rng = np.random.default_rng(7)
    hits = 0
    for trial in range(300):
        nk = int(rng.integers(1, 11))
        s_ext = np.sort(rng.uniform(0, rng.uniform(0.2, 2.0), 2 * nk))
        q_ext = rng.normal(0, 0.5, 2 * nk) + rng.normal(0, 0.3) * s_ext
        usable = rng.random(2 * nk) < 0.8
        ext = (s_ext[:nk].tolist(), q_ext[:nk].tolist(), usable[:nk].tolist(),
               s_ext[nk:].tolist(), q_ext[nk:].tolist(), usable[nk:].tolist())
        ref = _skew(ext)
        got = kernels.theil_sen_skew(s_ext, q_ext, usable, nk)
        assert got == ref or (got != got and ref != ref)
        hits += ref != 0.0
    assert hits > 50


def test_np_sum_is_numpys_sum():
    rng = np.random.default_rng(11)
    for n in list(range(0, 300)) + [511, 512, 513, 1000, 4097, 20000]:
        a = rng.normal(size=n) * 10.0 ** rng.uniform(-4, 4, n)
        assert kernels.np_sum(a) == a.sum()


def _hinge_reference(sR, hR, thrR, tan_t, dpl, n_g, n_up, s_end, high, steps=12, min_chi2=9.0):
    """perception/ramp/hinge.py's numpy version before the kernel."""
    k = int(np.argmax(sR)) if high else int(np.argmin(sR))
    L = min(1.0, 3.0 * float(thrR[k]) / max(tan_t, 1e-6))
    z = sR > np.float32(s_end - L) if high else sR < np.float32(s_end + L)
    if np.count_nonzero(z) < 12:
        return None
    sz = sR[z].astype(np.float64)
    hz = hR[z].astype(np.float64)
    w = 1.0 / thrR[z].astype(np.float64) ** 2
    c = np.linspace(s_end - L, s_end, steps + 1)[:-1] if high else np.linspace(s_end + L, s_end, steps + 1)[:-1]
    S = np.minimum(sz[None, :], c[:, None]) if high else np.maximum(sz[None, :], c[:, None])
    sse = (((hz[None, :] - (dpl - n_g * S) / n_up) ** 2) * w).sum(axis=1)
    sse0 = float((((hz - (dpl - n_g * sz) / n_up) ** 2) * w).sum())
    b = int(np.argmin(sse))
    beyond = np.count_nonzero(sz > c[b]) if high else np.count_nonzero(sz < c[b])
    if beyond < 6 or 4.0 * (sse0 - float(sse[b])) < min_chi2:
        return None
    return (dpl - n_g * float(c[b])) / n_up


def test_hinge_fit_matches_the_numpy_steps():
    rng = np.random.default_rng(13)
    found = 0
    for trial in range(120):
        n = int(rng.integers(20, 600))
        tilt = rng.uniform(0.03, 0.15)
        n_g, n_up = -math.sin(tilt), math.cos(tilt)
        dpl = rng.uniform(-1.2, -0.8)
        sR = rng.uniform(0.5, 3.0, n).astype(np.float32)
        s_c = rng.uniform(2.2, 3.2)  # a crease near the high end in some trials, beyond it in others
        h = (dpl - n_g * np.minimum(sR.astype(np.float64), s_c)) / n_up
        thrR = (0.008 + 0.0015 * sR ** 2).astype(np.float32)
        hR = (h + rng.normal(0, 0.002, n)).astype(np.float32)
        for high in (True, False):
            s_end = float(sR.max() if high else sR.min())
            ref = _hinge_reference(sR, hR, thrR, math.tan(tilt), dpl, n_g, n_up, s_end, high)
            ok, lvl = kernels.hinge_fit(sR, hR, thrR, math.tan(tilt), dpl, n_g, n_up, s_end, high, 12, 9.0)
            assert (lvl if ok else None) == ref
            found += ref is not None
    assert found > 10
