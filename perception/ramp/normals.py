"""Normals of the pre-processed cloud (Algorithm 1, line 2's input): :func:`estimate_normals`.

* Depth image (a Frame): a plane ``n . X = 1`` seen by a pinhole camera has *inverse depth linear
  in the pixel coordinates*, ``1/z = a x~ + b y~ + c`` with ``x~ = (u - cx)/fx``,
  ``y~ = (v - cy)/fy`` and ``n = (a, b, c)``. So the inverse depth is box-filtered
  (``cv2.boxFilter``, unnormalised, with a validity count so holes do not bias it), its central
  differences ``normal_step`` cells either side give ``a`` and ``b``, and ``c`` follows: exact on
  planes, one channel, no cross products or eigen-decompositions.
* Organized point arrays (any frame): PCL's integral-image AVERAGE_3D_GRADIENT method,
  box-filtered x, y, z and the cross product of the row and column central differences.
* Both: PCL's max-depth-change factor drops normals whose stencil crosses a depth discontinuity
  (one dilation and one erosion with the stencil's cross-shaped kernel); optional PCL curvature
  (surface variation) over the normal window.
* Unorganized clouds: PCA normals over the k nearest neighbours (scipy cKDTree); the k-NN graph
  is also the cloud's neighbourhood for the segmentation (``Prepared.knn``).
"""

from __future__ import annotations

from dataclasses import replace
from functools import lru_cache

import cv2
import numpy as np
from scipy.spatial import cKDTree

from perception.ramp import kernels
from perception.ramp.params import RampParams
from perception.ramp.preprocess import Prepared


def estimate_normals(prep: Prepared, params: RampParams) -> Prepared:
    """Unit normals facing the sensor, their validity, ``N . up`` and (when enabled) the curvature.

    Args:
        prep: the pre-processed cloud (:func:`perception.ramp.preprocess.prepare`).
        params: the detector's parameters (normal window and step, k, max depth change, curvature).

    Returns:
        A copy of ``prep`` with ``N3``, ``nvalid``, ``cos_up`` and ``curv`` filled in (clouds: also
        the k-NN graph ``knn``, ``knn_ok``, ``link``); ``prep`` itself when it has a reason.
    """
    if prep.reason is not None:
        return prep
    if prep.shape is None:
        return _normals_cloud(prep, params)
    h, w = prep.shape
    P3 = prep.P3.reshape(3, h, w)
    valid = prep.valid.reshape(h, w)
    rr = prep.rng.reshape(h, w)
    if prep.src[0] == "depth":
        _, _, intr, s = prep.src
        xs, ys = prep.rays
        N3, nvalid = _normals_inverse_depth(P3[2], valid, rr, xs, ys, s, intr, params)
    else:
        N3, nvalid = _normals_gradient(P3, valid, rr, params)
    return _finish_grid(prep, P3, valid, N3, nvalid, params)


def _finish_grid(prep: Prepared, P3, valid, N3, nvalid, params: RampParams) -> Prepared:
    h, w = valid.shape
    M = h * w
    up = prep.up
    N3f = N3.reshape(3, M)
    cos_up = np.float32(up[0]) * N3f[0] + np.float32(up[1]) * N3f[1] + np.float32(up[2]) * N3f[2]
    nvalid = nvalid.reshape(-1)
    curv = None
    if params.curvature_max < 1.0 / 3.0:
        curv = _grid_curvature(P3, valid, N3, params).reshape(-1)
        nvalid &= curv <= params.curvature_max
    return replace(prep, N3=N3f, nvalid=nvalid, cos_up=cos_up, curv=curv)



def _box(a: np.ndarray, k: int) -> np.ndarray:
    return cv2.boxFilter(a, -1, (k, k), normalize=False, borderType=cv2.BORDER_CONSTANT)


def _depth_change_ok(rr: np.ndarray, g: int, lim_rel: float) -> np.ndarray:
    """(h-2g, w-2g) mask: the 4 stencil ends' ranges (g cells away along rows and columns)
    within ``lim_rel * g`` of the centre's range; ``rr`` holds 0 where invalid. A dilation and
    an erosion with the stencil's cross give the largest and smallest of them."""
    h, w = rr.shape
    kern = _stencil_kernel(g)
    hi = cv2.dilate(rr, kern, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    lo = cv2.erode(rr, kern, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    lim = rr * np.float32(lim_rel * g)
    ok = ((hi - rr) <= lim) & ((rr - lo) <= lim)
    return ok[g:h - g, g:w - g]


@lru_cache(maxsize=8)
def _stencil_kernel(g: int) -> np.ndarray:
    """Cross-shaped kernel: the centre and the 4 cells ``g`` away along rows and columns."""
    k = np.zeros((2 * g + 1, 2 * g + 1), np.uint8)
    k[g, g] = k[0, g] = k[-1, g] = k[g, 0] = k[g, -1] = 1
    k.setflags(write=False)
    return k


def _normals_inverse_depth(z, valid, rr, xs, ys, s, intr, params: RampParams):
    """Normals from the box-filtered inverse depth (see the module docstring)."""
    h, w = valid.shape
    k, g = int(params.normal_window), int(params.normal_step)
    N3 = np.zeros((3, h, w), np.float32)
    nvalid = np.zeros((h, w), bool)
    if h <= 2 * g or w <= 2 * g:
        return N3, nvalid
    V = valid.astype(np.float32)
    inv = np.divide(np.float32(1.0), z, out=np.zeros_like(z), where=valid)
    C = _box(V, k)
    # the rest in one pass (kernels.inverse_depth_normals): the mean inverse depth, its central
    # differences, the stencil's window and max-depth-change tests, the unit normals
    kernels.inverse_depth_normals(C, _box(inv, k), valid, rr, xs, ys, np.float32(0.5 * k * k),
                                  np.float32(intr.fx / (2 * g * s)), np.float32(intr.fy / (2 * g * s)), g,
                                  np.float32(params.max_depth_change * g), N3, nvalid)
    return N3, nvalid


def _normals_gradient(P3, valid, rr, params: RampParams):
    """PCL AVERAGE_3D_GRADIENT normals on a box-filtered organized cloud (any frame)."""
    _, h, w = P3.shape
    k, g = int(params.normal_window), int(params.normal_step)
    N3 = np.zeros((3, h, w), np.float32)
    nvalid = np.zeros((h, w), bool)
    if h <= 2 * g or w <= 2 * g:
        return N3, nvalid
    C = _box(valid.astype(np.float32), k)
    ok = C >= np.float32(0.5 * k * k)
    Cm = np.maximum(C, np.float32(1.0))
    M = [_box(np.ascontiguousarray(P3[i]), k) / Cm for i in range(3)]
    ic = (slice(g, h - g), slice(g, w - g))
    tx = [m[g:h - g, 2 * g:] - m[g:h - g, : w - 2 * g] for m in M]
    ty = [m[2 * g:, g:w - g] - m[: h - 2 * g, g:w - g] for m in M]
    n = [ty[1] * tx[2] - ty[2] * tx[1], ty[2] * tx[0] - ty[0] * tx[2], ty[0] * tx[1] - ty[1] * tx[0]]
    nn = np.sqrt(n[0] ** 2 + n[1] ** 2 + n[2] ** 2)
    facing = n[0] * M[0][ic] + n[1] * M[1][ic] + n[2] * M[2][ic]
    good = ok[ic] & ok[g:h - g, 2 * g:] & ok[g:h - g, : w - 2 * g] & ok[2 * g:, g:w - g] & ok[: h - 2 * g, g:w - g]
    good &= valid[ic] & (nn > 0)
    good &= _depth_change_ok(rr, g, params.max_depth_change)
    sgn = np.where(facing > 0, np.float32(-1.0), np.float32(1.0))
    inv_n = np.where(good, sgn / np.where(good, nn, np.float32(1.0)), np.float32(0.0))
    for i in range(3):
        N3[i][ic] = n[i] * inv_n
    nvalid[ic] = good
    return N3, nvalid


def _grid_curvature(P3, valid, N3, params: RampParams) -> np.ndarray:
    """PCL-style surface variation n^T Cov n / tr(Cov) over the normal window (when enabled)."""
    k = int(params.normal_window)
    C = np.maximum(_box(valid.astype(np.float32), k), np.float32(1.0))
    x, y, z = (np.ascontiguousarray(P3[i]) for i in range(3))
    m = [_box(a, k) / C for a in (x, y, z)]
    mom = {key: _box(np.ascontiguousarray(a), k) / C for key, a in (
        ("xx", x * x), ("yy", y * y), ("zz", z * z), ("xy", x * y), ("xz", x * z), ("yz", y * z))}
    nx, ny, nz = N3[0], N3[1], N3[2]
    e2 = (nx * nx * mom["xx"] + ny * ny * mom["yy"] + nz * nz * mom["zz"]
          + 2 * (nx * ny * mom["xy"] + nx * nz * mom["xz"] + ny * nz * mom["yz"]))
    nm = nx * m[0] + ny * m[1] + nz * m[2]
    lam0 = np.maximum(e2 - nm * nm, 0.0)
    tr = np.maximum(mom["xx"] + mom["yy"] + mom["zz"] - (m[0] ** 2 + m[1] ** 2 + m[2] ** 2), 1e-12)
    return (lam0 / tr).astype(np.float32)



def _normals_cloud(prep: Prepared, params: RampParams) -> Prepared:
    """PCA normals over the k nearest neighbours of an unorganized cloud, facing the sensor; the
    k-NN graph within 2.5 median neighbour distances links the cloud for the segmentation."""
    Q = prep.cloud64
    k = int(min(params.normal_knn, len(Q) - 1))
    dist, idx = cKDTree(Q).query(Q, k=k + 1)
    D = Q[idx] - Q[idx].mean(axis=1)[:, None, :]
    evals, evecs = np.linalg.eigh(np.einsum("mki,mkj->mij", D, D) / (k + 1))
    n = evecs[:, :, 0]
    n[(n * Q).sum(axis=1) > 0] *= -1
    curv = evals[:, 0] / np.maximum(evals.sum(axis=1), 1e-18)
    nvalid = np.ones(len(Q), bool)
    if params.curvature_max < 1.0 / 3.0:
        nvalid &= curv <= params.curvature_max
    link = 2.5 * max(float(np.median(dist[:, 1])), 1e-9)
    N3 = np.ascontiguousarray(n.T, dtype=np.float32)
    return replace(prep, N3=N3, nvalid=nvalid, cos_up=(prep.up.astype(np.float32) @ N3), curv=curv.astype(np.float32),
                   knn=idx[:, 1:], knn_ok=dist[:, 1:] <= link, link=link)
