"""Pre-processing of the incline detector (Sec. III-A): :func:`prepare` and its record :class:`Prepared`.

Every input from a pinhole depth camera (a Frame; an organized (H, W, 3) array or an
unorganized (N, 3) cloud in the camera's optical frame, whose depth image and intrinsics
:mod:`perception.ramp.pinhole` recovers) is processed as a depth image on its pixel grid, which
is what makes the detector fast and the formats agree: the grid *is* the neighbourhood
structure, so no k-d tree is built, and each stage is a handful of whole-array numpy/OpenCV
operations on an 80 x 60 grid (for VGA).

* Downsampling: the mean depth of the pixels with a return in each ``block_px`` x ``block_px``
  pixel block (``cv2.resize(INTER_AREA)`` for the complete blocks, a gather of the pixels present
  for the others; for even blocks >= 4 px over every other row of the block, half the memory
  traffic); a block is missing only when fewer than ``MIN_CELL_SHARE`` of its pixels return. This is PCL's
  VoxelGrid (centroid of the points present per cell) for an organized cloud whose cells are
  pixel blocks, the point placed on the block-centre ray.
* Distance cut ``tau`` on the Euclidean range; outliers: a cell survives when at least
  ``outlier_min_support`` of its 4 grid neighbours lie within ``outlier_jump_rel`` of its range
  (isolated and flying points fail).

Other inputs (``ROUTES``): block means of the points of organized arrays in another frame; for
other clouds a voxel grid and statistical outlier removal over k-NN (scipy cKDTree), slow.

:class:`Prepared` also carries the cloud's topology (connected components and neighbour pairs on
the grid or the k-NN graph) and the full-resolution pixels around grid cells, which the later
stages (:mod:`perception.ramp.normals`, ``segment``, ``incline``, ``rectangle``) read.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from core.errors import WheelsimError
from core.frame import CameraIntrinsics, Frame
from perception.ramp import kernels
from perception.ramp.params import RampParams
from perception.ramp.pinhole import grid_intrinsics, lattice_intrinsics, pad_top, splat_depth, virtual_intrinsics

MIN_POINTS = 30  # fewer usable downsampled points than this: "too_few_points"


@dataclass
class Prepared:
    """Pre-processed cloud as flat arrays of length M (M = h * w for grids), in the input's frame.

    :func:`prepare` fills the points (``P3``, ``valid``, ``rng``, ``shape``, ``src``, ``rays`` or
    ``cloud64``); :func:`perception.ramp.normals.estimate_normals` adds the normals (``N3``,
    ``nvalid``, ``cos_up``, ``curv``, and for clouds the k-NN graph). ``reason`` is set (and the
    arrays left None) when the input is degenerate.
    """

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
    rays: tuple | None = None  # depth grids: the block-centre ray factors (x~ (w,), y~ (h,)) float32
    cloud64: np.ndarray | None = None  # unorganized clouds: (M, 3) float64 points (for the k-NN normals)
    route: str = ""  # how the input reached this record (ROUTES)

    @property
    def has_pixels(self) -> bool:
        return self.src is not None

    def pixels_around(self, cells: np.ndarray, st: int | None = None) -> np.ndarray:
        """Full-resolution points around grid cells of a points source (``src[0] == "points"``; a depth
        source goes through :meth:`pixel_dots` without building points): (len(cells), K, 3) float64, NaN where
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
        inside = inside.reshape(len(cells), -1)
        lin = (rows_c[:, :, None] * W + cols_c[:, None, :]).reshape(len(cells), -1)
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
        z = d[rows[:, :, None], cols[:, None, :]].astype(np.float64)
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
    nu = np.linalg.norm(u) if u.shape == (3,) else 0.0
    if u.shape != (3,) or not np.all(np.isfinite(u)) or nu < 1e-9:
        raise WheelsimError(f"detect_ramps: up_cam must be a finite non-zero 3-vector, got {up!r}")
    return u / nu


#: How an input reaches the detector (``Prepared.route``, ``RampDetectionResult.route``): a Frame;
#: an organized pinhole array; a cloud with given / recovered / virtual intrinsics (all as depth
#: images, perception.ramp.pinhole); an organized array in another frame; any other cloud.
ROUTES = ("depth", "grid_pinhole", "cloud_intrinsics", "cloud_lattice", "cloud_virtual", "grid_points", "cloud_voxel")


def _routed(prep: Prepared, route: str) -> Prepared:
    prep.route = route
    return prep


def prepare(obj, params: RampParams, up_cam, intrinsics=None) -> Prepared:
    """Pre-process a Frame or an array of points (stage 1: downsampling, distance cut, outliers).
    Inputs of a pinhole camera become its depth image first (:mod:`perception.ramp.pinhole`).

    Args:
        obj: a :class:`core.frame.Frame`, an organized (H, W, 3) or an unorganized (N, 3) array
            of points (metres; NaN or all-zero rows are missing).
        params: the detector's parameters (block size / voxel, ``max_range_m``, outlier tests).
        up_cam: (3,) up direction in the points' frame (a Frame's own ``up_cam`` when None).
        intrinsics: optional :class:`core.frame.CameraIntrinsics` of an array's points (in its
            optical frame); without them they are recovered from the points where possible.

    Returns:
        The pre-processed cloud without normals, or one with a ``reason`` ("empty_cloud",
        "all_nan", "too_few_points", "bad_shape") when the data is degenerate.

    Raises:
        WheelsimError: for a wrong type or dtype, or a missing or invalid up vector.
    """
    if intrinsics is not None and not isinstance(intrinsics, CameraIntrinsics):
        raise WheelsimError(f"detect_ramps: intrinsics must be a core.frame.CameraIntrinsics, got {type(intrinsics).__name__}")
    if isinstance(obj, Frame):
        up = _unit_up(obj.up_cam if up_cam is None else up_cam, "a Frame")
        return _routed(_grid_from_depth(obj.depth, obj.intrinsics, params, up), "depth")
    if not isinstance(obj, np.ndarray):
        raise WheelsimError(
            f"detect_ramps: expected a core.frame.Frame or a numpy array (H, W, 3) or (N, 3), got {type(obj).__name__}")
    if obj.dtype == object or not (np.issubdtype(obj.dtype, np.number) or obj.dtype == bool) \
            or np.issubdtype(obj.dtype, np.complexfloating):
        raise WheelsimError(f"detect_ramps: expected a real numeric array of points, got dtype {obj.dtype}")
    up = _unit_up(up_cam, "an array of points")
    if obj.ndim == 3 and obj.shape[2] == 3 and intrinsics is None:
        intr = grid_intrinsics(obj) if obj.shape[0] * obj.shape[1] > 0 else None
        if intr is None:
            return _routed(_grid_from_points(obj, params, up), "grid_points")
        # the depth image: z of the pixels (NaN, inf or <= 0 as in a Frame's depth); x and y are
        # those of the fitted camera. A float32 array's z is used in place (a strided view: the
        # kernels and the gathers read it as it is, only the rows OpenCV reads are copied)
        z = obj[:, :, 2] if obj.dtype == np.float32 else np.array(obj[:, :, 2], dtype=np.float32)
        return _routed(_grid_from_depth(z, intr, params, up), "grid_pinhole")
    if not ((obj.ndim == 2 and obj.shape[1] == 3) or (obj.ndim == 3 and obj.shape[2] == 3)):
        return Prepared(reason="bad_shape", up=up)
    n = obj.size // 3
    if n == 0:
        return Prepared(reason="empty_cloud", up=up)
    # (3, N) float64 rows: per-coordinate passes over contiguous memory (a reduction along an
    # axis of length 3 costs ~10x more); NaN fails every comparison, so |c| < 1e6 also means finite
    Qt = np.asarray(obj.reshape(n, 3).T, dtype=np.float64, order="C")
    with np.errstate(invalid="ignore"):
        a = np.abs(Qt)
        fin = (a[0] < 1e6) & (a[1] < 1e6) & (a[2] < 1e6) & ((a[0] > 0) | (a[1] > 0) | (a[2] > 0))
    if not fin.any():
        return Prepared(reason="all_nan", up=up)
    Q = Qt if fin.all() else np.compress(fin, Qt, axis=1)
    route, mean = "cloud_intrinsics", False
    intr = intrinsics
    if intr is None and Q.shape[1] >= MIN_POINTS:
        route, intr = "cloud_lattice", lattice_intrinsics(Q)
        if intr is None:
            route, mean, intr = "cloud_virtual", True, virtual_intrinsics(Q)
        if intr is not None:
            intr = pad_top(intr, params.block_for(intr.width))
    if intr is None:
        return _routed(_cloud(Q.T, params, up), "cloud_voxel")
    return _routed(_grid_from_depth(splat_depth(Q, intr, mean), intr, params, up), route)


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


@lru_cache(maxsize=64)  # ~20 kB each; a stream of recovered cameras (one per cloud) keeps its own
def _rays(w: int, h: int, s: int, fx: float, fy: float, cx: float, cy: float, row_c: float):
    """Block-centre ray factors x~ (w,), y~ (h,) and |ray| (h, w) (read-only, cached); the
    block's pixel-centre offset is (s - 1) / 2 along rows and ``row_c`` along columns."""
    xs = (np.arange(w, dtype=np.float32) * s + np.float32((s - 1) / 2.0 - cx)) / np.float32(fx)
    ys = (np.arange(h, dtype=np.float32) * s + np.float32(row_c - cy)) / np.float32(fy)
    ray = np.sqrt(xs[None, :] ** 2 + ys[:, None] ** 2 + np.float32(1.0))
    for a in (xs, ys, ray):
        a.setflags(write=False)
    return xs, ys, ray


#: A cell needs at least this share of its (sampled) pixels with a return to be a point: PCL's
#: VoxelGrid minimum points per voxel, as a share, so a cell astride a hole is not placed off
#: its own surface by the few pixels at one side of it (the point sits on the block-centre ray).
MIN_CELL_SHARE = 0.5


def _present_mean(src: np.ndarray, w: int, h: int, rb: int, s: int) -> np.ndarray:
    """(h, w) mean depth of the pixels *with a return* in each block of ``rb`` rows x ``s``
    columns of ``src`` (PCL VoxelGrid's centroid over the points present), NaN where fewer than
    ``MIN_CELL_SHARE`` of them have one.

    One ``cv2.resize(INTER_AREA)`` pass gives every complete block's mean (a block with a missing
    pixel comes out NaN); only those blocks are then averaged over their pixels present, gathered
    from a (h, rb, w, s) view of ``src``: hand-written because a second full-image pass (the
    presence mask's mean) costs more than the gather when most blocks are complete.
    """
    db = cv2.resize(src, (w, h), interpolation=cv2.INTER_AREA)
    with np.errstate(invalid="ignore"):
        holed = ~(db > np.float32(0.0))  # NaN: a pixel missing; <= 0: no return in the mix
    if holed.any():
        ci, cj = np.nonzero(holed)
        # the blocks with a hole, averaged over their pixels present in one pass (kernels.py)
        kernels.present_mean_holes(src, db, ci, cj, rb, s, MIN_CELL_SHARE * rb * s - 1e-9)
    return db


def _grid_from_depth(depth, intr, params: RampParams, up) -> Prepared:
    H, W = depth.shape
    s = params.block_for(W)
    h, w = H // s, W // s
    if h < 3 or w < 3:
        return Prepared(reason="too_few_points", up=up)
    d = depth[: h * s, : w * s]  # a view: OpenCV and the gathers take row strides
    if d.dtype != np.float32:
        d = np.ascontiguousarray(d, dtype=np.float32)

    def rows(a):  # OpenCV takes row strides, not element strides (the z of an (H, W, 3) array)
        return a if a.strides[1] == 4 else np.ascontiguousarray(a)

    # Block means over every other row of each block when blocks are >= 4 px (32 of 64 pixels
    # at 8 px: half the memory traffic of the full mean, noise / 5.7 instead of / 8).
    # Pixel u has centre u (OpenCV convention); block j covers u in [j s, j s + s - 1].
    if s >= 4 and s % 2 == 0:
        db = _present_mean(rows(d[::2]), w, h, s // 2, s)
        row_c = (s - 2) / 2.0  # mean of the sampled rows 0, 2, ..., s - 2 of a block
    else:
        db = _present_mean(rows(d), w, h, s, s) if s > 1 else np.array(d)
        row_c = (s - 1) / 2.0
    xs, ys, ray = _rays(w, h, s, float(intr.fx), float(intr.fy), float(intr.cx), float(intr.cy), row_c)
    # range, distance cut, outliers (_outliers_ok) and the points in one pass (kernels.grid_cells)
    n0, n1, valid, rr, P3 = kernels.grid_cells(db, ray, xs, ys, np.float32(params.max_range_m),
                                               np.float32(params.outlier_jump_rel), int(params.outlier_min_support))
    if n0 == 0:
        return Prepared(reason="all_nan" if not np.isfinite(d).any() else "too_few_points", up=up)
    if n1 < MIN_POINTS:
        return Prepared(reason="too_few_points", up=up)
    M = h * w
    return Prepared(reason=None, up=up, P3=P3.reshape(3, M), valid=valid.reshape(-1), rng=rr.reshape(-1),
                    shape=(h, w), src=("depth", d, intr, s), rays=(xs, ys))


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
        # The centroid of the points present per block (as for depth images, _present_mean).
        mean = cv2.resize(np.where(bad[..., None], np.float32(0.0), P), (w, h), interpolation=cv2.INTER_AREA)
        share = cv2.resize((~bad).view(np.uint8).astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
        P = np.full((h, w, 3), np.nan, np.float32)
        np.divide(mean, share[..., None], out=P, where=(share >= np.float32(MIN_CELL_SHARE - 1e-6))[..., None])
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
    M = h * w
    return Prepared(reason=None, up=up, P3=P3.reshape(3, M), valid=valid.reshape(-1), rng=rr.reshape(-1),
                    shape=(h, w), src=("points", full, s))


def _cloud(pts: np.ndarray, params: RampParams, up) -> Prepared:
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
    k = int(min(params.normal_knn, len(Q) - 1))
    dist, _ = cKDTree(Q).query(Q, k=k + 1)
    # Statistical outlier removal (PCL's StatisticalOutlierRemoval): mean k-NN distance.
    md = dist[:, 1:].mean(axis=1)
    Q = Q[md <= md.mean() + params.outlier_std * md.std()]
    if len(Q) < MIN_POINTS:
        return Prepared(reason="too_few_points", up=up)
    return Prepared(reason=None, up=up, P3=np.ascontiguousarray(Q.T, dtype=np.float32), valid=np.ones(len(Q), bool),
                    rng=np.sqrt((Q * Q).sum(axis=1)).astype(np.float32), shape=None, cloud64=Q)
