"""Clustering of the incline detector (Algorithm 1, line 2): :func:`cluster`.

``segmentation="smoothness"`` is the paper's region growing (neighbour-to-neighbour normal angle
below the smoothness threshold; the edge-weighted graph of the grid's neighbour pairs is built
with numpy slicing and labelled with ``scipy.sparse.csgraph.connected_components``);
``segmentation="tilt"`` (the default) takes the connected components
(``cv2.connectedComponentsWithStats``, 8-connectivity) of the cells whose normal is tilted from
the up vector by an incline-like angle.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from dataclasses import replace

from perception.ramp import kernels
from perception.ramp.incline import height_fit
from perception.ramp.params import RampParams
from perception.ramp.preprocess import Prepared

_K3 = np.ones((3, 3), np.uint8)


def _cross(a, b) -> np.ndarray:
    """np.cross of two 3-vectors (the same products and differences) without its ~20 us of
    axis handling."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
#: A floor reference closer to the prior than this is not applied: the two agree within the fit's
#: own precision (on the synthetic frames of tests/unit/test_ramp_level.py the fit lies 0.002-0.004
#: deg from the true up, a bias of the block means), and every threshold it serves is >= 1 deg; so
#: a frame with an exact up vector is measured against that vector, bit for bit as before.
LEVEL_MIN_CORRECTION_RAD = math.radians(0.05)


def level_reference(prep: Prepared, params: RampParams) -> Prepared:
    """Measure inclines against the floor seen in the cloud, with the given up vector as a prior.

    The given up vector comes from the chair's IMU and mount calibration, a few tenths of a
    degree off (docs/state_estimation.md); the level and incline tests use 1-1.5 deg thresholds,
    so such an error tilts the whole floor into or out of them. The floor is taken as the
    largest connected surface whose normals lie within ``level_band_rad`` of the prior and
    which holds at least ``level_min_share`` of the points with a normal; its plane (weighted
    least squares on its points, ``1 / thr(r)^2`` as RANSAC's range-dependent threshold, refit once
    without the points beyond 2.5 thresholds: a gentle ramp's foot or a step blended into it) gives
    the up vector when it lies within ``level_max_correction_rad`` of the prior. Otherwise (no
    floor in view, or a floor the prior contradicts: a ramp filling the view, a sloped yard)
    the prior is kept, and so it is when the two agree within ``LEVEL_MIN_CORRECTION_RAD``.
    Returns ``prep`` with ``up`` and ``cos_up`` replaced, or ``prep`` itself.
    """
    if prep.reason is not None or params.level_max_correction_rad <= 0 or prep.cos_up is None:
        return prep
    cand = prep.nvalid & (prep.cos_up >= np.float32(math.cos(params.level_band_rad)))
    need = max(params.min_cluster_points, params.level_min_share * np.count_nonzero(prep.nvalid))
    if np.count_nonzero(cand) < need:
        return prep
    lab, n = prep.components(cand)
    size, sel = kernels.largest_component(lab, cand, n)
    if size < need:
        return prep
    u0 = prep.up.astype(np.float64)
    g = _cross(u0, [1.0, 0.0, 0.0] if abs(u0[0]) < 0.9 else [0.0, 1.0, 0.0])
    g /= math.sqrt(float(g @ g))  # = np.linalg.norm (x.dot(x), then sqrt)
    l = _cross(u0, g)
    X = np.take(prep.P3, sel, axis=1).astype(np.float64)
    r = prep.rng[sel].astype(np.float64)
    thr = params.dist_thr_m + params.dist_thr_r2 * r * r
    wt = 1.0 / thr**2
    nf, d = height_fit(X, g, l, u0, wt / (kernels.np_sum(wt) / len(wt)))  # (np_sum: wt.sum(), bit for bit)
    keep = np.abs(nf @ X - d) < 2.5 * thr
    n_keep = np.count_nonzero(keep)
    if n_keep < need:
        return prep
    if n_keep < len(keep):  # (keeping every point, the refit is the same fit: skipped)
        wk = wt[keep]
        nf, d = height_fit(X[:, keep], g, l, u0, wk / (kernels.np_sum(wk) / len(wk)))
    if not LEVEL_MIN_CORRECTION_RAD <= math.acos(min(1.0, float(nf @ u0))) <= params.level_max_correction_rad:
        return prep
    N3 = prep.N3
    up32 = nf.astype(np.float32)
    cos_up = up32[0] * N3[0] + up32[1] * N3[1] + up32[2] * N3[2]
    return replace(prep, up=nf, cos_up=cos_up)


def cluster(prep: Prepared, params: RampParams) -> list[np.ndarray]:
    """Flat index arrays of the clusters, largest first (only clusters >= min_cluster_points)."""
    if params.segmentation == "smoothness":
        return _cluster_smoothness(prep, params)
    return _cluster_tilt(prep, params)


def _cluster_smoothness(prep: Prepared, params: RampParams) -> list[np.ndarray]:
    """The paper's region growing: neighbours join when their normals differ by less than the
    smoothness threshold (PCL RegionGrowing compares each neighbour with the point it grows from).

    With the curvature test disabled (the paper's value), PCL's result is the connected
    components of the graph of such neighbour pairs; with it enabled, high-curvature points join
    a region but do not grow it: only pairs with two low-curvature ends link regions, and each
    high-curvature point is attached to one low-curvature neighbour's region.
    """
    i, j = prep.neighbour_pairs()
    M = len(prep.valid)
    N3 = prep.N3
    dots = N3[0][i] * N3[0][j] + N3[1][i] * N3[1][j] + N3[2][i] * N3[2][j]
    ok = dots >= math.cos(params.smoothness_rad)
    i, j = i[ok], j[ok]
    if prep.curv is not None and params.curvature_max < 1.0 / 3.0:
        low = prep.curv <= params.curvature_max
        both = low[i] & low[j]
        g = coo_matrix((np.ones(int(both.sum()), np.int8), (i[both], j[both])), shape=(M, M))
        _, lab = connected_components(g, directed=False)
        one = low[i] ^ low[j]
        hi = np.where(low[i[one]], j[one], i[one])
        src = np.where(low[i[one]], i[one], j[one])
        lab[hi] = lab[src]
    else:
        g = coo_matrix((np.ones(len(i), np.int8), (i, j)), shape=(M, M))
        _, lab = connected_components(g, directed=False)
    lab = np.where(prep.nvalid, lab, -1)
    return _groups(lab, params.min_cluster_points)


def _groups(lab: np.ndarray, min_size: int) -> list[np.ndarray]:
    sel = np.nonzero(lab >= 0)[0]
    if len(sel) == 0:
        return []
    l = lab[sel]
    order = np.argsort(l, kind="stable")
    l, sel = l[order], sel[order]
    parts = np.split(sel, np.nonzero(np.diff(l))[0] + 1)
    parts = [p for p in parts if len(p) >= min_size]
    parts.sort(key=len, reverse=True)
    return parts


def _cluster_tilt(prep: Prepared, params: RampParams) -> list[np.ndarray]:
    """Incline-tilt clustering: connected components of the points whose normal is tilted from
    up by ``incline_min_rad`` .. ``incline_max_rad``, the mask first eroded by one cell (grids).

    Why not neighbour-to-neighbour: across a flush crease the estimated normals turn gradually
    (they average over the normal window), so neighbours differ by a fraction of a degree and
    any smoothness threshold links ramp and floor. The tilt against the known up vector does
    not drift: the floor stays below ``incline_min_rad``, a 2 deg ramp above it. The erosion
    removes the one- or two-cell strips of blended normals along creases and side faces, so
    the seeds that reach RANSAC are interiors of surfaces; the ramp's full extent is recovered
    later from the plane (:mod:`perception.ramp.rectangle`). Several inclines in one component (e.g.
    touching ramps of different heading) are separated by sequential RANSAC in
    :func:`perception.ramp.incline.extract_inclines`.
    """
    c = prep.cos_up
    band = prep.nvalid & (c <= np.float32(math.cos(params.incline_min_rad))) & (
        c >= np.float32(math.cos(params.incline_max_rad)))
    if prep.shape is None:
        lab, n = prep.components(band)
        return _groups(np.where(band, lab, 0) - 1, params.min_cluster_points)
    m = band.reshape(prep.shape).view(np.uint8)
    m = cv2.erode(m, _K3, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8, ltype=cv2.CV_32S)
    out = []
    w = prep.shape[1]
    for k in np.nonzero(stats[1:, cv2.CC_STAT_AREA] >= params.min_cluster_points)[0] + 1:
        x0, y0, bw, bh = stats[k, :4]
        yy, xx = np.nonzero(lab[y0:y0 + bh, x0:x0 + bw] == k)
        out.append((yy + y0) * w + (xx + x0))
    out.sort(key=len, reverse=True)
    return out
