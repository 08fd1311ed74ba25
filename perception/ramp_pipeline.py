"""Stages 1-2 of the incline detector: pre-processing, normals, clustering; and the orchestration.

Organized input (a Frame, or an (H, W, 3) array) is processed on its pixel grid, which is what
makes the detector fast: the grid *is* the neighbourhood structure, so no k-d tree is built, and
each stage is a handful of whole-array numpy/OpenCV operations on an 80 x 60 grid (for VGA).

* Downsampling: the mean of each ``block_px`` x ``block_px`` pixel block by
  ``cv2.resize(INTER_AREA)`` (one SIMD pass; for even blocks >= 4 px over every other row of
  the block, half the memory traffic; a block with a missing pixel becomes missing, since NaN
  propagates through the mean). This is PCL's VoxelGrid (centroid per cell) for an organized
  cloud whose cells are pixel blocks.
* Distance cut ``tau`` on the Euclidean range; outliers: a cell survives when at least
  ``outlier_min_support`` of its 4 grid neighbours lie within ``outlier_jump_rel`` of its range
  (isolated and flying points fail).
* Normals of a depth image (a Frame): a plane ``n . X = 1`` seen by a pinhole camera has
  *inverse depth linear in the pixel coordinates*, ``1/z = a x~ + b y~ + c`` with
  ``x~ = (u - cx)/fx``, ``y~ = (v - cy)/fy`` and ``n = (a, b, c)``. So the inverse depth is
  box-filtered (``cv2.boxFilter``, unnormalised, with a validity count so holes do not bias it),
  its central differences ``normal_step`` cells either side give ``a`` and ``b``, and ``c``
  follows: exact on planes, one channel, no cross products or eigen-decompositions.
  Organized point arrays (any frame) use PCL's integral-image AVERAGE_3D_GRADIENT method instead:
  box-filtered x, y, z and the cross product of the row and column central differences.
  PCL's max-depth-change factor drops normals whose stencil crosses a depth discontinuity (one
  dilation and one erosion with the stencil's cross-shaped kernel).
* Connected components: ``cv2.connectedComponentsWithStats`` (8-connectivity) on a mask; the
  edge-weighted region growing of ``segmentation="smoothness"`` builds the grid's neighbour pairs
  with numpy slicing and labels them with ``scipy.sparse.csgraph.connected_components``.

Unorganized input ((N, 3)) goes through the textbook path: voxel grid (centroid per voxel),
statistical outlier removal and PCA normals over k nearest neighbours (scipy cKDTree), and
connected components over the k-NN graph. It is slower and meant for files, not for streams.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import math
import time

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from perception.ramp import RampDetectionResult, RampParams
from core.errors import WheelsimError

MIN_POINTS = 30  # fewer usable downsampled points than this: "too_few_points"
_K3 = np.ones((3, 3), np.uint8)


@dataclass
class Prepared:
    """Pre-processed cloud as flat arrays of length M (M = h * w for grids)."""

    reason: str | None
    up: np.ndarray
    P3: np.ndarray | None = None  # (3, M) float32 points, zeros where invalid
    valid: np.ndarray | None = None  # (M,) bool
    rng: np.ndarray | None = None  # (M,) float32 range |p| (0 where invalid)
    N3: np.ndarray | None = None  # (3, M) float32 unit normals facing the sensor (0 where none)
    nvalid: np.ndarray | None = None  # (M,) bool
    cos_up: np.ndarray | None = None  # (M,) float32 N . up
    curv: np.ndarray | None = None  # (M,) float32 surface variation, when computed
    shape: tuple[int, int] | None = None  # grid (h, w); None for an unorganized cloud
    knn: np.ndarray | None = None  # (M, k) neighbour indices (unorganized)
    knn_ok: np.ndarray | None = None  # (M, k) bool: neighbour within the linking radius
    link: float = 0.0  # linking radius (unorganized)
    src: tuple | None = None  # full-resolution source: ("depth", d, intr, s) or ("points", P, s)
    t_prep: float = 0.0
    t_normals: float = 0.0

    @property
    def has_pixels(self) -> bool:
        return self.src is not None

    def pixels_around(self, cells: np.ndarray, st: int | None = None) -> np.ndarray:
        """Full-resolution points around grid cells: (len(cells), K, 3) float64, NaN where
        missing or outside the image; K pixels of the 3 x 3 blocks around each cell (every
        ``max(1, s // 4)``-th pixel along rows and columns). The regular layout lets callers
        reduce per cell (argmax along axis 1) without sorting."""
        h, w = self.shape
        s = self.src[-1]
        st = st or max(1, s // 4)
        H, W = h * s, w * s
        ci, cj = np.divmod(np.asarray(cells, np.int64), w)
        o = np.arange(-s, 2 * s, st)
        rows = ci[:, None] * s + o[None, :]  # (n, m)
        cols = cj[:, None] * s + o[None, :]
        inside = ((rows >= 0) & (rows < H))[:, :, None] & ((cols >= 0) & (cols < W))[:, None, :]
        rows_c = np.minimum(np.maximum(rows, 0), H - 1)
        cols_c = np.minimum(np.maximum(cols, 0), W - 1)
        lin = (rows_c[:, :, None] * W + cols_c[:, None, :]).reshape(len(cells), -1)
        inside = inside.reshape(len(cells), -1)
        if self.src[0] == "depth":
            _, d, intr, _ = self.src
            z = np.where(inside, d.reshape(-1)[lin], np.nan).astype(np.float64)
            P = np.empty(lin.shape + (3,))
            xt = (cols_c - intr.cx) / intr.fx  # (n, m)
            yt = (rows_c - intr.cy) / intr.fy
            m = len(o)
            P[..., 0] = np.broadcast_to(xt[:, None, :], (len(cells), m, m)).reshape(len(cells), -1) * z
            P[..., 1] = np.broadcast_to(yt[:, :, None], (len(cells), m, m)).reshape(len(cells), -1) * z
            P[..., 2] = z
        else:
            P = self.src[1].reshape(-1, 3)[lin].astype(np.float64)
            P[~inside] = np.nan
        return P

    def pixel_dots(self, cells: np.ndarray, W: np.ndarray) -> np.ndarray:
        """Dot products ``W @ p`` (W: (k, 3)) of the full-resolution points around ``cells``
        (every ``max(1, s // 4)``-th pixel of their 3 x 3 block neighbourhoods):
        (k, len(cells), K) float64, NaN where missing.
        For a depth image this never builds the points: ``w . p = z (w0 x~ + w1 y~ + w2)``."""
        if self.src[0] != "depth":
            P = self.pixels_around(cells, max(1, self.src[-1] // 4))
            return np.moveaxis(P @ W.T, 2, 0)
        h, w = self.shape
        _, d, intr, s = self.src
        st = max(1, s // 4)
        H, Wd = h * s, w * s
        ci, cj = np.divmod(np.asarray(cells, np.int64), w)
        o = np.arange(-s, 2 * s, st)
        m = len(o)
        rows = ci[:, None] * s + o[None, :]
        cols = cj[:, None] * s + o[None, :]
        inside = ((rows >= 0) & (rows < H))[:, :, None] & ((cols >= 0) & (cols < Wd))[:, None, :]
        rows = np.minimum(np.maximum(rows, 0), H - 1)
        cols = np.minimum(np.maximum(cols, 0), Wd - 1)
        z = d.reshape(-1)[(rows[:, :, None] * Wd + cols[:, None, :])].astype(np.float64)
        z[~inside] = np.nan
        xt = ((cols - intr.cx) / intr.fx)[:, None, :]  # (n, 1, m)
        yt = ((rows - intr.cy) / intr.fy)[:, :, None]  # (n, m, 1)
        out = np.empty((len(W), len(cells), m * m))
        for k, (w0, w1, w2) in enumerate(W.tolist()):
            out[k] = (z * (w0 * xt + w1 * yt + w2)).reshape(len(cells), -1)
        return out

    def points(self, idx: np.ndarray) -> np.ndarray:
        """(len(idx), 3) float64 points."""
        return np.take(self.P3, idx, axis=1).T.astype(np.float64)

    def normals(self, idx: np.ndarray) -> np.ndarray:
        return np.take(self.N3, idx, axis=1).T.astype(np.float64)

    # -- topology -----------------------------------------------------------------------------
    def components(self, mask: np.ndarray) -> tuple[np.ndarray, int]:
        """Connected components of ``mask`` (M,): labels (M,) int32 (0 = outside, 1..n), n."""
        if self.shape is not None:
            n, lab = cv2.connectedComponents(mask.reshape(self.shape).view(np.uint8), connectivity=8,
                                             ltype=cv2.CV_32S)
            return lab.reshape(-1), n - 1
        idx = np.nonzero(mask)[0]
        if len(idx) == 0:
            return np.zeros(len(mask), np.int32), 0
        e_ok = self.knn_ok[idx] & mask[self.knn[idx]]
        rows = np.repeat(np.arange(len(idx)), self.knn.shape[1])[e_ok.ravel()]
        pos = np.full(len(mask), -1, np.int64)
        pos[idx] = np.arange(len(idx))
        cols = pos[self.knn[idx].ravel()[e_ok.ravel()]]
        g = coo_matrix((np.ones(len(rows), np.int8), (rows, cols)), shape=(len(idx), len(idx)))
        n, l = connected_components(g, directed=False)
        lab = np.zeros(len(mask), np.int32)
        lab[idx] = l + 1
        return lab, n

    def neighbour_pairs(self) -> tuple[np.ndarray, np.ndarray]:
        """All neighbour pairs (i, j) of valid-normal points (8-neighbours on grids)."""
        if self.shape is not None:
            h, w = self.shape
            ids = np.arange(h * w).reshape(h, w)
            I, J = [], []
            for a, b in (((slice(None), slice(0, -1)), (slice(None), slice(1, None))),
                         ((slice(0, -1), slice(None)), (slice(1, None), slice(None))),
                         ((slice(0, -1), slice(0, -1)), (slice(1, None), slice(1, None))),
                         ((slice(0, -1), slice(1, None)), (slice(1, None), slice(0, -1)))):
                I.append(ids[a].ravel())
                J.append(ids[b].ravel())
            i, j = np.concatenate(I), np.concatenate(J)
        else:
            k = self.knn.shape[1]
            i = np.repeat(np.arange(len(self.knn)), k)[self.knn_ok.ravel()]
            j = self.knn.ravel()[self.knn_ok.ravel()]
        ok = self.nvalid[i] & self.nvalid[j]
        return i[ok], j[ok]


# --------------------------------------------------------------------------------------------
# input handling


def _unit_up(up, source: str) -> np.ndarray:
    if up is None:
        raise WheelsimError(f"detect_ramps: {source} needs up_cam, the (3,) up direction in the points' frame")
    try:
        u = np.asarray(up, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError):
        raise WheelsimError(f"detect_ramps: up_cam must be 3 numbers, got {up!r}") from None
    if u.shape != (3,) or not np.all(np.isfinite(u)) or np.linalg.norm(u) < 1e-9:
        raise WheelsimError(f"detect_ramps: up_cam must be a finite non-zero 3-vector, got {up!r}")
    return u / np.linalg.norm(u)


def prepare(obj, params: RampParams, up_cam) -> Prepared:
    """Pre-process a Frame or an array into a :class:`Prepared` (raises only for wrong types)."""
    from core.frame import Frame

    t0 = time.perf_counter()
    if isinstance(obj, Frame):
        up = _unit_up(obj.up_cam if up_cam is None else up_cam, "a Frame")
        prep = _grid_from_depth(obj.depth, obj.intrinsics, params, up)
    elif isinstance(obj, np.ndarray):
        if obj.dtype == object or not (np.issubdtype(obj.dtype, np.number) or obj.dtype == bool) \
                or np.issubdtype(obj.dtype, np.complexfloating):
            raise WheelsimError(f"detect_ramps: expected a real numeric array of points, got dtype {obj.dtype}")
        up = _unit_up(up_cam, "an array of points")
        if obj.ndim == 3 and obj.shape[2] == 3:
            prep = _grid_from_points(obj, params, up)
        elif obj.ndim == 2 and obj.shape[1] == 3:
            prep = _cloud(obj, params, up)
        else:
            prep = Prepared(reason="bad_shape", up=up)
    else:
        raise WheelsimError(
            f"detect_ramps: expected a core.frame.Frame or a numpy array (H, W, 3) or (N, 3), got {type(obj).__name__}")
    prep.t_prep = time.perf_counter() - t0 - prep.t_normals
    return prep


def _outliers_ok(rr: np.ndarray, valid: np.ndarray, rel: float, min_support: int) -> np.ndarray:
    """Cells with at least ``min_support`` of their 4 grid neighbours within ``rel`` of their
    range (invalid cells never support: isolated points and flying pixels fail)."""
    h, w = rr.shape
    r = np.where(valid, rr, np.float32(np.nan))
    tol = r * np.float32(rel)
    sup = np.zeros((h, w), np.uint8)
    with np.errstate(invalid="ignore"):
        dh = np.abs(r[:, 1:] - r[:, :-1])
        sup[:, :-1] += dh <= tol[:, :-1]
        sup[:, 1:] += dh <= tol[:, 1:]
        dv = np.abs(r[1:] - r[:-1])
        sup[:-1] += dv <= tol[:-1]
        sup[1:] += dv <= tol[1:]
    return sup >= min_support


@lru_cache(maxsize=16)
def _rays(w: int, h: int, s: int, fx: float, fy: float, cx: float, cy: float, row_c: float):
    """Block-centre ray factors x~ (w,), y~ (h,) and |ray| (h, w) (read-only, cached); the
    block's pixel-centre offset is (s - 1) / 2 along rows and ``row_c`` along columns."""
    xs = (np.arange(w, dtype=np.float32) * s + np.float32((s - 1) / 2.0 - cx)) / np.float32(fx)
    ys = (np.arange(h, dtype=np.float32) * s + np.float32(row_c - cy)) / np.float32(fy)
    ray = np.sqrt(xs[None, :] ** 2 + ys[:, None] ** 2 + np.float32(1.0))
    for a in (xs, ys, ray):
        a.setflags(write=False)
    return xs, ys, ray


def _grid_from_depth(depth, intr, params: RampParams, up) -> Prepared:
    H, W = depth.shape
    s = params.block_for(W)
    h, w = H // s, W // s
    if h < 3 or w < 3:
        return Prepared(reason="too_few_points", up=up)
    d = depth[: h * s, : w * s]
    if d.dtype != np.float32 or not d.flags.c_contiguous:
        d = np.ascontiguousarray(d, dtype=np.float32)
    # Block means over every other row of each block when blocks are >= 4 px (32 of 64 pixels
    # at 8 px: half the memory traffic of the full mean, noise / 5.7 instead of / 8).
    # Pixel u has centre u (OpenCV convention); block j covers u in [j s, j s + s - 1].
    if s >= 4 and s % 2 == 0:
        db = cv2.resize(d[::2], (w, h), interpolation=cv2.INTER_AREA)
        row_c = (s - 2) / 2.0  # mean of the sampled rows 0, 2, ..., s - 2 of a block
    else:
        db = cv2.resize(d, (w, h), interpolation=cv2.INTER_AREA) if s > 1 else d.copy()
        row_c = (s - 1) / 2.0
    xs, ys, ray = _rays(w, h, s, float(intr.fx), float(intr.fy), float(intr.cx), float(intr.cy), row_c)
    rr = db * ray
    with np.errstate(invalid="ignore"):
        valid = (rr > np.float32(0.05)) & (rr <= np.float32(params.max_range_m))
    nvalid_pts = int(np.count_nonzero(valid))
    if nvalid_pts == 0:
        return Prepared(reason="all_nan" if not np.isfinite(db).any() else "too_few_points", up=up)
    if params.outlier_min_support > 0:
        valid &= _outliers_ok(rr, valid, params.outlier_jump_rel, params.outlier_min_support)
    if int(np.count_nonzero(valid)) < MIN_POINTS:
        return Prepared(reason="too_few_points", up=up)
    rr = np.where(valid, rr, np.float32(0.0))
    z = np.where(valid, db, np.float32(0.0))
    P3 = np.empty((3, h, w), np.float32)
    np.multiply(z, xs[None, :], out=P3[0])
    np.multiply(z, ys[:, None], out=P3[1])
    P3[2] = z
    t1 = time.perf_counter()
    N3, nvalid = _normals_inverse_depth(z, valid, rr, xs, ys, s, intr, params)
    prep = _finish_grid(P3, valid, rr, N3, nvalid, params, up)
    prep.src = ("depth", d, intr, s)
    prep.t_normals = time.perf_counter() - t1
    return prep


def _finish_grid(P3, valid, rr, N3, nvalid, params: RampParams, up) -> Prepared:
    h, w = valid.shape
    M = h * w
    N3f = N3.reshape(3, M)
    cos_up = np.float32(up[0]) * N3f[0] + np.float32(up[1]) * N3f[1] + np.float32(up[2]) * N3f[2]
    prep = Prepared(reason=None, up=up, P3=P3.reshape(3, M), valid=valid.reshape(-1),
                    rng=np.where(valid, rr, np.float32(0.0)).reshape(-1), N3=N3f, nvalid=nvalid.reshape(-1),
                    cos_up=cos_up, shape=(h, w))
    if params.curvature_max < 1.0 / 3.0:
        prep.curv = _grid_curvature(P3, valid, N3, params).reshape(-1)
        prep.nvalid &= prep.curv <= params.curvature_max
    return prep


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
    Wm = _box(inv, k) / np.maximum(C, np.float32(1.0))
    # a cell has a normal when its window and the 4 stencil ends' windows are half full
    # (an erosion with the stencil's cross), and no stencil end jumps in range
    ok = cv2.erode(((C >= np.float32(0.5 * k * k)) & valid).view(np.uint8), _stencil_kernel(g),
                   borderType=cv2.BORDER_CONSTANT, borderValue=0)
    ic = (slice(g, h - g), slice(g, w - g))
    # a = d(1/z)/d(x~) = fx d(1/z)/du ; central difference over 2 g cells = 2 g s pixels
    a = (Wm[g:h - g, 2 * g:] - Wm[g:h - g, : w - 2 * g]) * np.float32(intr.fx / (2 * g * s))
    b = (Wm[2 * g:, g:w - g] - Wm[: h - 2 * g, g:w - g]) * np.float32(intr.fy / (2 * g * s))
    c = Wm[ic] - a * xs[None, g:w - g] - b * ys[g:h - g, None]
    nn2 = a * a + b * b + c * c
    good = ok[ic].view(bool) & (nn2 > 0) & _depth_change_ok(rr, g, params.max_depth_change)
    # The plane a X + b Y + c Z = 1 has normal (a, b, c) pointing away from the sensor: negate.
    inv_n = np.divide(np.float32(-1.0), np.sqrt(nn2), out=np.zeros_like(nn2), where=good)
    N3[0][ic] = a * inv_n
    N3[1][ic] = b * inv_n
    N3[2][ic] = c * inv_n
    nvalid[ic] = good
    return N3, nvalid


def _grid_from_points(pts, params: RampParams, up) -> Prepared:
    H, W = pts.shape[:2]
    s = params.block_for(W)
    if H * W == 0:
        return Prepared(reason="empty_cloud", up=up)
    h, w = H // s, W // s
    if h < 3 or w < 3:
        return Prepared(reason="too_few_points", up=up)
    with np.errstate(over="ignore", invalid="ignore"):
        P = np.array(pts[: h * s, : w * s], dtype=np.float32, copy=True)
        bad = ~np.isfinite(P).all(axis=2) | ~(P != 0).any(axis=2) | ~(np.abs(P) < 1e6).all(axis=2)
    if bad.all():
        return Prepared(reason="all_nan", up=up)
    P[bad] = np.nan
    full = P
    if s > 1:
        P = cv2.resize(P, (w, h), interpolation=cv2.INTER_AREA)
    rr = np.sqrt((P * P).sum(axis=2))
    with np.errstate(invalid="ignore"):
        valid = (rr > 0.05) & (rr <= params.max_range_m)
    if not valid.any():
        return Prepared(reason="too_few_points", up=up)
    if params.outlier_min_support > 0:
        valid &= _outliers_ok(rr, valid, params.outlier_jump_rel, params.outlier_min_support)
    if int(valid.sum()) < MIN_POINTS:
        return Prepared(reason="too_few_points", up=up)
    rr = np.where(valid, rr, np.float32(0.0))
    P[~valid] = 0.0
    P3 = np.ascontiguousarray(np.moveaxis(P, 2, 0))
    t1 = time.perf_counter()
    N3, nvalid = _normals_gradient(P3, valid, rr, params)
    prep = _finish_grid(P3, valid, rr, N3, nvalid, params, up)
    prep.src = ("points", full, s)
    prep.t_normals = time.perf_counter() - t1
    return prep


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


def _cloud(pts: np.ndarray, params: RampParams, up) -> Prepared:
    from scipy.spatial import cKDTree

    if pts.shape[0] == 0:
        return Prepared(reason="empty_cloud", up=up)
    with np.errstate(over="ignore", invalid="ignore"):
        P = np.asarray(pts, dtype=np.float64)
        fin = np.isfinite(P).all(axis=1) & (P != 0).any(axis=1) & (np.abs(P) < 1e6).all(axis=1)
    if not fin.any():
        return Prepared(reason="all_nan", up=up)
    P = P[fin]
    r = np.sqrt((P * P).sum(axis=1))
    P = P[(r > 0.05) & (r <= params.max_range_m)]
    if len(P) < MIN_POINTS:
        return Prepared(reason="too_few_points", up=up)
    # Voxel grid: centroid per occupied voxel.
    key = np.floor(P / params.voxel_m).astype(np.int64)
    key -= key.min(axis=0)
    dims = key.max(axis=0) + 1
    lin = (key[:, 0] * dims[1] + key[:, 1]) * dims[2] + key[:, 2]
    _, inv, cnt = np.unique(lin, return_inverse=True, return_counts=True)
    Q = np.stack([np.bincount(inv, weights=P[:, i]) for i in range(3)], axis=1) / cnt[:, None]
    if len(Q) < MIN_POINTS:
        return Prepared(reason="too_few_points", up=up)
    t1 = time.perf_counter()
    k = int(min(params.normal_knn, len(Q) - 1))
    dist, _ = cKDTree(Q).query(Q, k=k + 1)
    # Statistical outlier removal (PCL's StatisticalOutlierRemoval): mean k-NN distance.
    md = dist[:, 1:].mean(axis=1)
    Q = Q[md <= md.mean() + params.outlier_std * md.std()]
    if len(Q) < MIN_POINTS:
        return Prepared(reason="too_few_points", up=up)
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
    prep = Prepared(reason=None, up=up, P3=np.ascontiguousarray(Q.T, dtype=np.float32), valid=np.ones(len(Q), bool),
                    rng=np.sqrt((Q * Q).sum(axis=1)).astype(np.float32), N3=N3, nvalid=nvalid,
                    cos_up=(up.astype(np.float32) @ N3), curv=curv.astype(np.float32), shape=None,
                    knn=idx[:, 1:], knn_ok=dist[:, 1:] <= link, link=link)
    prep.t_normals = time.perf_counter() - t1
    return prep


# --------------------------------------------------------------------------------------------
# clustering (Algorithm 1, line 2)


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
    later from the plane (``ramp_geometry``). Several inclines in one component (e.g. touching
    ramps of different heading) are separated by sequential RANSAC in ``extract_incline``.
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


# --------------------------------------------------------------------------------------------
# orchestration


def run(prep: Prepared, params: RampParams, t0: float) -> RampDetectionResult:
    from perception import ramp_geometry

    timings = {"prep": prep.t_prep, "normals": prep.t_normals}
    if prep.reason is not None:
        timings["total"] = time.perf_counter() - t0
        return RampDetectionResult((), prep.reason, np.zeros((0, 3), np.float32), timings)
    t = time.perf_counter()
    clusters = cluster(prep, params)
    timings["cluster"] = time.perf_counter() - t
    t = time.perf_counter()
    ctx = ramp_geometry.Context(prep, params)
    inclines = []
    for c in clusters:
        inclines.extend(ramp_geometry.extract_inclines(ctx, c))
    timings["incline"] = time.perf_counter() - t
    t = time.perf_counter()
    dets, why = [], []
    M = len(prep.valid)
    removed = np.zeros(M, bool)
    taken = None
    for pl in inclines:
        if taken is not None and np.count_nonzero(taken[pl.inliers]) > 0.5 * len(pl.inliers):
            continue  # the same surface as an earlier detection
        det, ramp_idx, keep_idx, reason = ramp_geometry.build_detection(ctx, pl, taken)
        if det is None:
            why.append(reason)
            continue
        if taken is None:
            taken = np.zeros(M, bool)
        taken[ramp_idx] = True
        dets.append(det)
        if det.traversable:
            removed[ramp_idx] = True
            removed[keep_idx] = False
    timings["geometry"] = time.perf_counter() - t
    t = time.perf_counter()
    keep = prep.valid & ~removed if dets else prep.valid
    cleared = np.compress(keep, prep.P3, axis=1).T
    timings["costmap"] = time.perf_counter() - t
    reason = None
    if not dets:
        if not inclines:
            reason = "no_incline_cluster"
        elif "no_landing" in why:
            reason = "no_landing"
        else:
            reason = why[0] if why else "no_incline_cluster"
    timings["total"] = time.perf_counter() - t0
    return RampDetectionResult(tuple(dets), reason, cleared, timings)
