"""The ramp's rectangle (Algorithm 1, lines 6-17): :func:`build_detection` turns one incline plane
into a :class:`RampDetection` (landings, edges, sides, slope vectors, verdict, costmap stripes).

Coordinates. For an incline plane ``n . x = d`` (``n`` unit, pointing up) the horizontal uphill
direction is ``g = -normalize(n - (n.up) up)``. The rectangle is expressed in a horizontal frame
``(t, b, up)``: ``t`` is the direction of travel (``g`` turned by the side edges' measured skew,
so that a cross-sloped ramp keeps its true running direction), ``b = up x t`` points left. Every
point has plan coordinates ``s = p.t``, ``q = p.b`` and height ``h = p.up`` (relative to the
sensor origin), and the plane's height over the plan is ``h(s, q) = (d - n_t s - n_b q) / n_up``.

Landings and edges (lines 9-10). The outer half of a band beyond each end of the incline is a
landing when it lies at one level and that level explains it better than the ramp's plane. The
ramp's points are those near the plane, closer to it than to either landing, without a level
normal and connected to the RANSAC inliers. A landing is *flush* when the ramp's points reach
the line where the plane meets the landing's level; the edge is then exactly that line (the
intersection of the two planes, taken where the ramp's centre line crosses it); otherwise the
edge is the extent of the ramp's points. This is the paper's ``get_horizontal_near/far`` made
precise: the hull of a sampled incline stops up to one sample short of the crease and the
normals blur across it, the plane intersection does not.

Sides (lines 6-8, 16). The ramp's points are binned along the slope; each bin's leftmost and
rightmost point is refined on the full-resolution pixels around it (pixels on the plane and
closer to it than to a landing), and the two parallel side lines through these extremes (one
common slope, least squares) give the skew and the width. The corners are the intersections of
the side lines with the two edges, lifted onto the plane. ``extract_hull`` + ``extract_rectangle``
are implicit: the extremes of the points along the rectangle's own axes are those of their hull.
"""

from __future__ import annotations

import math

import numpy as np

from perception.ramp import kernels
from perception.ramp.hinge import hinge_level
from perception.ramp.incline import Context, InclinePlane, height_fit
from perception.ramp.params import verdict
from perception.ramp.preprocess import Prepared
from perception.ramp.records import RampDetection

#: Skews of the side edges below this are treated as zero: the plane's gradient is then a more
#: precise travel direction than a line fit through sampled edges, and the cross slope such a
#: skew could hide is below tan(theta) sin(2 deg) (< 0.35 deg for theta <= 10 deg, << 1:48).
SKEW_SNAP_RAD = math.radians(2.0)
MAX_SKEW_RAD = math.radians(35.0)
#: A landing's points must lie at least this much farther (median) from the ramp's plane than
#: twice their spread about the landing's level.
LANDING_MIN_OFFSET_M = 0.004
#: Side bins along the slope: about this long, at most MAX_BINS.
BIN_M, MAX_BINS = 0.15, 10
#: Fraction of the ramp's points ignored at each end of an extent (a few stray mixed or flying
#: points; small enough to stay within the last row of cells).
EXTENT_TRIM = 0.003


def _cross(a, b) -> np.ndarray:
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _unit(a) -> np.ndarray:
    return a / math.sqrt(float(a @ a))



def _med(a: np.ndarray) -> float:
    """Median (the upper one for even sizes) without np.median's overhead."""
    k = len(a) // 2
    return float(np.partition(a, k)[k])


def _kth(a: np.ndarray, frac: float, largest: bool) -> float:
    k = min(int(frac * len(a)), len(a) - 1)
    if largest:
        k = len(a) - 1 - k
    return float(np.partition(a, k)[k])



def _spacing(prep: Prepared, idx: list[int], s_all: np.ndarray) -> list[float]:
    """Sample spacing along the run at points ``idx``: the largest |s| offset to a valid grid
    neighbour (unorganized clouds: the k-NN linking radius)."""
    if prep.shape is None:
        return [float(prep.link) if prep.link else 0.05] * len(idx)
    h, w = prep.shape
    return kernels.spacing(s_all, prep.valid, np.asarray(idx, np.int64), h, w).tolist()


def _landing(ctx: Context, sel: np.ndarray, s_all, h_all, d_all, side: float,
             tan_t: float, n_ramp: np.ndarray) -> float | None:
    """Height of a level landing among the candidates ``sel`` (beyond one end of the incline), or None.

    Candidates (:func:`perception.ramp.kernels.plan_bands`) are the band's points without a
    wall-like normal whose height is within a tolerance of the plane's height at the incline's
    end (a flush landing lies there; the floor beside a narrow upper landing, or a lower floor,
    does not). The outer half of the candidates
    along the run (farther from the incline) is a landing when it lies at one height
    (interquartile range under 5 cm) and that level explains it at least twice as well as the
    ramp's plane does, with a margin of ``LANDING_MIN_OFFSET_M`` (median residuals), or when
    40 % of its normals are level and its heights do not rise along the run: so a band that is still the ramp (whose rows can share one
    height exactly) is no landing. Normals are
    not required: far landings are often too thin in the image for the normal window, and near
    the crease their normals blend with the ramp's.
    """
    k = len(sel)
    if k < 12:
        return None
    # the outer half, its level test (interquartile range), median height and residual medians
    outer, flat, med, med_d, med_h = kernels.landing_outer(sel, s_all, h_all, d_all, side > 0)
    med = float(med)
    if not flat:  # not one level surface
        return None
    # its heights must not rise along the run like the ramp's (rows of a ramp seen head-on
    # are level lines: a few rows can look like one level)
    so = s_all[outer].astype(np.float64)
    ho = h_all[outer].astype(np.float64)
    so -= kernels.np_sum(so) / len(so)  # = so.mean() (numpy's own summation, kernels.np_sum)
    vs = float(so @ so)
    rise = abs(float(so @ (ho - kernels.np_sum(ho) / len(ho))) / vs) if vs > 0 else math.inf
    if rise > 0.5 * tan_t:
        return None
    if float(med_d) <= 2.0 * float(med_h) + LANDING_MIN_OFFSET_M:
        # too close to the plane to tell by distance (a sliver of landing in view, or a
        # shallow ramp): accept when some of it has level normals, which a ramp has not, and
        # either most of its normals are level or its heights are flat along the run
        n_lvl = np.count_nonzero(ctx.level[outer])
        if n_lvl < 6 or (n_lvl < 0.4 * np.count_nonzero(ctx.prep.nvalid[outer]) and rise > 0.15 * tan_t):
            return None
    # A ramp meets its landing at a crease: the landing's own level normals must not lie as
    # close to the ramp's normal as to up (a floor tilted against the given up vector, with a
    # noise patch on it, is no ramp).
    lv = outer[ctx.level[outer]]
    if len(lv) >= 6:
        m = np.take(ctx.prep.N3, lv, axis=1).mean(axis=1, dtype=np.float64)
        m /= math.sqrt(float(m @ m))
        if float(m @ n_ramp) >= float(m @ ctx.up):
            return None
    return med


def build_detection(ctx: Context, pl: InclinePlane, taken: np.ndarray | None):
    """Rectangle, edges, slope and verdict of one incline (lines 6-17).

    Returns:
        (detection or None, indices of the ramp's points, indices kept as side stripes, reason).
    """
    p, prep, up = ctx.params, ctx.prep, ctx.up
    n, dpl = pl.n, pl.d
    n_up = float(n @ up)
    g = _unit(-(n - n_up * up))
    l = _cross(up, g)
    P3 = prep.P3
    if p.segmentation == "tilt" and len(pl.inliers) >= 10:
        # least squares on the RANSAC inliers first (the landing tests compare distances to the
        # plane; a 3-point hypothesis can be a few tenths of a degree off)
        wt = 1.0 / ctx.thr[pl.inliers].astype(np.float64) ** 2
        n, dpl = height_fit(np.take(P3, pl.inliers, axis=1).astype(np.float64), g, l, up, wt / (kernels.np_sum(wt) / len(wt)))
        n_up = float(n @ up)
        if not math.cos(p.plane_tilt_max_rad) <= n_up <= math.cos(p.plane_tilt_min_rad):
            return None, pl.inliers, pl.inliers[:0], "not_incline"
        pl = InclinePlane(n, dpl, pl.inliers, math.acos(min(1.0, n_up)))
        g = _unit(-(n - n_up * up))
        l = _cross(up, g)
    G = np.array([g, l, up, n], dtype=np.float32) @ P3  # (4, M): s, q, h, n.p
    s_all, q_all, h_all = G[0], G[1], G[2]
    seed = pl.inliers
    Gs = np.take(G, seed, axis=1)
    (s0, q0), (s1, q1) = Gs[:2].min(axis=1).tolist(), Gs[:2].max(axis=1).tolist()
    n_g = float(n @ g)  # = -sin(tilt)
    thr = ctx.thr
    S, F = p.landing_search_m, p.landing_flush_m
    # a flush landing meets the plane within ~F (+ the normals' blur) of the inliers' ends
    tan_t = math.tan(pl.tilt)
    tol = 0.02 + (F + 0.15) * tan_t
    h_at = lambda s_: (dpl - n_g * s_) / n_up  # noqa: E731  (plane height along g)
    f32 = np.float32
    # one pass: the distance to the plane, the inliers' lateral extent and each end's landing band
    d_all, inq, sel_lo, sel_hi = kernels.plan_bands(
        G, f32(dpl), f32(q0), f32(q1), f32(s0 - S), f32(s0), f32(s1), f32(s1 + S), ctx.cand,
        f32(h_at(s0)), f32(h_at(s1)), f32(tol))
    h_low = _landing(ctx, sel_lo, s_all, h_all, d_all, 1.0, tan_t, n)
    h_up = _landing(ctx, sel_hi, s_all, h_all, d_all, -1.0, tan_t, n)
    # Assignment: near the plane, closer to it than to a landing, connected to the inliers;
    # beyond an end without a landing found, points with a level normal are not the ramp's (they
    # would spill onto an unseen landing, which is within the threshold of the plane near it).
    A = np.empty(len(d_all), np.uint8)
    kernels.assign_mask(G, d_all, thr, prep.valid, ctx.level, taken if taken is not None else prep.valid,
                        taken is not None, h_low is not None, f32(s0), f32(h_low if h_low is not None else 0.0),
                        h_up is not None, f32(s1), f32(h_up if h_up is not None else 0.0), A)
    lab, nl = prep.components(A.view(bool))
    # the components holding >= 5 % of the seeds (at least 3): their cells and grid spans
    nkeep, R, row_span, col_span = kernels.ramp_cells(lab, seed, nl, max(3, 0.05 * len(seed)),
                                                      prep.shape[1] if prep.shape is not None else 1)
    if nkeep == 0:
        return None, seed, seed[:0], "too_small"
    if len(R) < max(p.min_inliers, p.min_ramp_points, 3):
        return None, seed, seed[:0], "too_small"
    if prep.shape is not None and p.min_ramp_points > p.min_inliers:
        if row_span < 3 or col_span < 3:
            return None, seed, seed[:0], "too_small"
    # The ramp's points; "rel" = away from the landings (where the ramp is told apart reliably).
    XR = np.take(P3, R, axis=1)
    sR, qR, hR, thrR, rel = kernels.ramp_points(R, G, thr, h_low is not None, f32(h_low or 0.0), h_up is not None,
                                                f32(h_up or 0.0), max(20, 0.3 * len(R)))
    # Flush transitions (line 9): the ramp's points reach the level's crossing with the plane;
    # a landing a step above or below the ramp's end is not flush.
    trim = EXTENT_TRIM
    kk = min(int(trim * len(sR)), len(sR) - 1)
    part = np.argpartition(sR, (kk, len(sR) - 1 - kk))
    k_lo, k_hi = int(part[kk]), int(part[len(sR) - 1 - kk])
    sR_lo, sR_hi = float(sR[k_lo]), float(sR[k_hi])
    s_of_h = lambda h: (dpl - n_up * h) / n_g  # noqa: E731  (the plane crosses level h, along g)
    sp_lo, sp_hi = _spacing(prep, [R[k_lo], R[k_hi]], s_all)  # (the first frame's s: same spacing)
    low_flush = h_low is not None and abs(sR_lo - s_of_h(h_low)) <= F + sp_lo
    up_flush = h_up is not None and abs(sR_hi - s_of_h(h_up)) <= F + sp_hi
    if p.require_landing:
        if int(low_flush) + int(up_flush) < p.min_flush_landings:
            return None, R, R[:0], "no_landing"
        # an end that is not flush must be unobserved (out of view or range), not a step, a
        # riser or an obstacle: the paper's ramp runs between landings
        inR = np.zeros(len(prep.valid), bool)
        inR[R] = True
        for flush, lo_, hi_ in ((low_flush, sR_lo - S, sR_lo - 0.05), (up_flush, sR_hi + 0.05, sR_hi + S)):
            if not flush and kernels.count_beyond(s_all, inq, prep.valid, inR, f32(lo_), f32(hi_)) >= 12:
                return None, R, R[:0], "blocked_end"
    # An end without a flush landing in the band beyond the inliers may still run onto one inside
    # the ramp's own points: a level surface is within the distance threshold of the plane for
    # thr / tan(tilt) past the crease (0.3-0.5 m at 4 m range), so those points joined the ramp.
    # The crease is where a hinge (plane, then level) explains the end's heights best; it places
    # that edge (not the landing tests above: an end must still be flush or unobserved).
    if not low_flush:
        hc = hinge_level(sR, hR, thrR, tan_t, dpl, n_g, n_up, sR_lo, False)
        if hc is not None:
            h_low, low_flush = hc, True
    if not up_flush:
        hc = hinge_level(sR, hR, thrR, tan_t, dpl, n_g, n_up, sR_hi, True)
        if hc is not None:
            h_up, up_flush = hc, True
    # Sides: per-bin extremes refined on full-resolution pixels; the skew of the side lines.
    Rrel = R[rel]
    hl, hu = (h_low if h_low is not None else None), (h_up if h_up is not None else None)
    ext = _side_extremes(ctx, sR[rel], qR[rel], Rrel, g, l, n, dpl, hl, hu)
    skew = ext[6] if ext is not None else 0.0  # the sides' Theil-Sen skew (kernels.theil_sen_skew)
    if abs(skew) < SKEW_SNAP_RAD or abs(skew) > MAX_SKEW_RAD:
        skew = 0.0
    cs, sn = math.cos(skew), math.sin(skew)
    t = cs * g + sn * l
    b = _cross(up, t)
    if ext is not None and sum(ext[2]) + sum(ext[5]) >= 2:
        # side positions in the rotated frame: median of the usable extremes
        q1s = [-sn * s_ + cs * q_ for s_, q_, ok in zip(*ext[:3]) if ok] or \
              [-sn * s_ + cs * q_ for s_, q_ in zip(*ext[:2])]
        q2s = [-sn * s_ + cs * q_ for s_, q_, ok in zip(*ext[3:6]) if ok] or \
              [-sn * s_ + cs * q_ for s_, q_ in zip(*ext[3:5])]
        q_min, q_max = _pymed(q1s), _pymed(q2s)
    else:
        qp_ = (-sn * sR + cs * qR)[rel]
        q_min, q_max = _kth(qp_, trim, False), _kth(qp_, trim, True)
    width = q_max - q_min
    qc = 0.5 * (q_min + q_max)
    n_t, n_b = float(n @ t), float(n @ b)
    if abs(n_t) < 1e-9:
        return None, R, R[:0], "degenerate"
    sp = cs * sR + sn * qR if skew else sR
    s_lo = (dpl - n_b * qc - n_up * h_low) / n_t if low_flush else _kth(sp, trim, False)
    s_hi = (dpl - n_b * qc - n_up * h_up) / n_t if up_flush else _kth(sp, trim, True)
    if s_hi - s_lo < max(p.min_length_m * math.cos(pl.tilt), 1e-3) or width < max(p.min_width_m, 1e-3):
        return None, R, R[:0], "too_small"

    # the six points of the rectangle (edge centres and corners), lifted onto the plane at once
    S6 = np.array([s_lo, s_hi, s_lo, s_lo, s_hi, s_hi])
    Q6 = np.array([qc, qc, q_min, q_max, q_min, q_max])
    pts = np.stack([S6, Q6, (dpl - n_t * S6 - n_b * Q6) / n_up], axis=1) @ np.array([t, b, up])
    c_lo, c_hi = pts[0], pts[1]
    # near = the edge closer to the sensor; left as seen from c_n looking at c_f (+b along +t)
    if float(c_lo @ c_lo) <= float(c_hi @ c_hi):
        near, far, fwd, nf, ff = c_lo, c_hi, 1.0, low_flush, up_flush
        corners = pts[[5, 4, 2, 3]]  # far_left (s_hi, q_max), far_right, near_right (s_lo, q_min), near_left
    else:
        near, far, fwd, nf, ff = c_hi, c_lo, -1.0, up_flush, low_flush
        corners = pts[[2, 3, 5, 4]]  # travelling along -t: left is -b (q_min)
    vs = far - near
    if abs(float(vs @ up)) < p.min_rise_m:
        return None, R, R[:0], "too_small"
    length = math.sqrt(float(vs @ vs))
    vs = vs / length
    vu = float(vs @ up)
    vh = vs - vu * up
    hn = math.sqrt(float(vh @ vh))
    vr = vh / hn
    # Line 12 as printed is garbled; v_r is the horizontal projection of v_s, and line 13's
    # theta_s = arccos(v_s . v_r) is the angle between them (atan2 for precision).
    theta_s = math.atan2(abs(vu), hn)
    cross = math.atan(abs(n_b) / n_up)
    ok, reasons = verdict(theta_s, width, cross, p)
    qp = -sn * sR + cs * qR if skew else qR
    sw = np.float32(p.stripe_width_m)
    stripe = (np.abs(qp - np.float32(q_min)) < sw) | (np.abs(qp - np.float32(q_max)) < sw)
    det = RampDetection._from_detector(
        corners_cam=corners, normal_cam=n, centroid_cam=XR.mean(axis=1, dtype=np.float64),
        near_centre_cam=near, far_centre_cam=far, slope_vec_cam=vs, run_vec_cam=vr, slope_rad=theta_s,
        ascending=vu > 0, cross_slope_rad=cross, width_m=width, length_m=length,
        traversable=ok, reasons=reasons, start_pose_cam=near - p.start_standoff_m * vr, travel_dir_cam=vr,
        left_edge_cam=corners[[3, 0]], right_edge_cam=corners[[2, 1]],
        n_inliers=len(R), profile=p.profile, near_flush=bool(nf), far_flush=bool(ff))
    if det is None:
        return None, R, R[:0], "degenerate"
    return det, R, R[stripe], None


def _pymed(v: list[float]) -> float:
    v = sorted(v)
    m = len(v)
    return v[m // 2] if m % 2 else 0.5 * (v[m // 2 - 1] + v[m // 2])


def _side_extremes(ctx: Context, s, q, idx, g, l, n, dpl, h_low, h_up):
    """Per-bin side extremes along the slope: ([s], [q], [usable]) for the min and max sides.

    Bins of about ``BIN_M`` along ``s`` holding >= 3 points; a bin's extreme point is refined on
    the full-resolution pixels of the 3 x 3 blocks around it (pixels on the plane and closer to
    it than to a landing), which removes the block quantisation and the bias of blocks that mix
    the ramp with what lies beyond its edge. An extreme is unusable when its cell lies on the
    image border (the side is cut by the field of view there, not by the ramp's edge).
    """
    m = len(s)
    if m < 9:
        return None
    lo, hi = float(s.min()), float(s.max())
    nb = int(min(MAX_BINS, max(3, (hi - lo) / BIN_M)))
    span = max(hi - lo, 1e-9)
    qlo = float(q.min())
    qspan = float(q.max()) - qlo + 1.0
    # each bin's extremes in one pass; where a bin's extreme key is shared, argsort's order
    # decides, as before
    first, last, unique = kernels.side_bins(s, q, nb, np.float32(nb / span), qspan, np.float32(qlo))
    if not unique:
        bi = np.minimum(((s - lo) * np.float32(nb / span)).astype(np.int64), nb - 1)
        order = np.argsort(bi * qspan + (q - np.float32(qlo)))
        starts = np.searchsorted(bi[order], np.arange(nb + 1))
        okb = (starts[1:] - starts[:-1]) >= 3
        first = order[starts[:-1][okb]]
        last = order[starts[1:][okb] - 1]
    if len(first) < 1:
        return None
    cells = np.concatenate([idx[first], idx[last]])
    nk = len(first)
    s_ext = np.concatenate([s[first], s[last]]).astype(np.float64)
    q_ext = np.concatenate([q[first], q[last]]).astype(np.float64)
    prep = ctx.prep
    if prep.has_pixels and prep.src[0] == "depth":
        # one pass over the pixels of a depth image (kernels.side_refine: the steps below, fused)
        qc = 0.5 * (_med(q[first]) + _med(q[last]))
        _, dimg, intr, bs = prep.src
        sign = np.ones(2 * nk)
        sign[:nk] = -1.0
        kernels.side_refine(dimg, cells, prep.shape[1], bs, max(1, bs // 4), float(intr.cx), float(intr.cy),
                            float(intr.fx), float(intr.fy), np.array([l, n, ctx.up, g]), float(dpl),
                            ctx.thr[cells].astype(np.float64), sign, qc, h_low is not None,
                            0.0 if h_low is None else float(h_low), h_up is not None,
                            0.0 if h_up is None else float(h_up), s_ext, q_ext)
    elif prep.has_pixels:
        qc = 0.5 * (_med(q[first]) + _med(q[last]))
        thr_c = ctx.thr[cells].astype(np.float64)[:, None]  # the cell's threshold for its pixels
        sign = np.ones((2 * nk, 1))
        sign[:nk] = -1.0
        dots = prep.pixel_dots(cells, np.array([l, n, ctx.up, g]))  # (4, 2 nk, K): q, n.p, h, s
        dq, dd, dh = dots[0], np.abs(dots[1] - dpl), dots[2]
        on = dd < thr_c  # NaN (missing pixels) compares False
        if h_low is not None:
            on &= dd < np.abs(dh - h_low)
        if h_up is not None:
            on &= dd < np.abs(dh - h_up)
        val = (dq - qc) * sign
        val = np.where(on & (val > 0), val, -np.inf)
        j = np.argmax(val, axis=1)
        rows = np.arange(2 * nk)
        hit = np.isfinite(val[rows, j])
        s_ext[hit] = dots[3][rows, j][hit]
        q_ext[hit] = dq[rows, j][hit]
    if ctx.border is not None:
        usable = ~ctx.border[cells]
    else:
        usable = np.ones(len(cells), bool)
    return (s_ext[:nk].tolist(), q_ext[:nk].tolist(), usable[:nk].tolist(),
            s_ext[nk:].tolist(), q_ext[nk:].tolist(), usable[nk:].tolist(),
            kernels.theil_sen_skew(s_ext, q_ext, usable, nk))


def _skew(ext) -> float:
    """Common slope angle of the two side lines: the Theil-Sen estimate (median of the slopes
    between pairs of usable extremes on the same side, pairs at least 0.1 m apart along s),
    robust to a few wrong extremes. A side counts when it has at least 4 usable extremes spanning
    at least 0.4 m along s (less cannot tell a skew from a wrong extreme); one such side is enough
    (an oblique view often has only one side in the image: the other is cut by the field of
    view, whose extremes are unusable), 0 when neither qualifies. Pure Python: a dozen points a
    side. The detector runs the same steps in :func:`perception.ramp.kernels.theil_sen_skew`
    (``_side_extremes``' last element); this is their reference (tests/unit/test_ramp_kernels.py)."""
    slopes = []
    for s_, q_, ok in (ext[:3], ext[3:6]):
        pts = [(a, b) for a, b, k in zip(s_, q_, ok) if k]
        if len(pts) < 4 or max(a for a, _ in pts) - min(a for a, _ in pts) < 0.4:
            continue
        for i, (si, qi) in enumerate(pts):
            for sj, qj in pts[i + 1:]:
                ds = sj - si
                if abs(ds) > 0.1:
                    slopes.append((qj - qi) / ds)
    if len(slopes) < 3:
        return 0.0
    slopes.sort()
    m = len(slopes)
    k = slopes[m // 2] if m % 2 else 0.5 * (slopes[m // 2 - 1] + slopes[m // 2])
    return math.atan(k)
