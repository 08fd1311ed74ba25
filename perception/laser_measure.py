"""Obstacle and stair measurement from triangulated laser points, and the paper's linear model.

Frames: triangulated points come in the camera optical frame; measurements are in the robot base
frame (x forward, y left, z up, z = 0 on the ground) through the camera's mount ``T_base_cam``.

Obstacles (:func:`measure_obstacles`), the second paper's quantities (Sec. 2.1, Fig. 5):
* lit points higher than ``floor_tol_m`` above the ground and inside the corridor are obstacle
  points; they are split into obstacles along the stripe wherever consecutive points are more
  than ``max_gap_m`` apart (an edge, a gap between two objects);
* **distance** = the nearest lit point ahead (smallest base x);
* **height** = the highest lit point (z): where the sheet meets the obstacle, which is the
  obstacle's top only when the top itself is lit (eq. 1's T_R);
* **depth** = far minus near lit point (eqs. 8-9's differential method: D_far - D_near);
all three on a running median of ``smooth_points`` consecutive points along the stripe.

Stairs (:func:`measure_stairs`), Sec. 2.2 and Figs. 6-8, with the diagonal stair laser: the stripe
climbs the flight as a zig-zag, diagonal on each riser (x constant) and running forward on each
visible tread (z constant). Each point is classified by the local direction of the stripe in 3D
(``dir_tol``): riser (|dx| small, |dz| not), tread/floor (|dz| small), or corner. Runs of one class
form the paper's *groups*; risers closer than ``merge_m`` in x are one riser. Step k's riser face
is at x = D_k (median x of its group) and its level h_k is the median z of the tread group lying
between D_k and D_{k+1} when that tread is visible, else the top of the riser group (the nosing,
where the stripe leaves the riser). Riser height = h_k - h_{k-1} (h_0 = the floor's level), tread
depth = D_{k+1} - D_k (the top step's tread is not bounded by a next riser and is not reported).

The paper's linear model (:class:`LinearLaserModel`), eqs. 1-2, 7-9 and 10-15: a pixel offset t
from the stripe's floor row at the laser's maximum distance L maps linearly to a height
``T = (T_max / t_m) t`` and, by similar triangles with the laser at height H, to a distance
``D = L - T L / H``. **Eq. 15 is garbled in the paper** (it divides by t_m); from eqs. 13-14,
``S_n = W_{n+1} - W_n = (T_n - T_{n+1}) L / H``. This is what :func:`measure_stairs_linear`
computes. Its sign follows eqs. 13-14 (higher steps come out nearer), which is the model's own
prediction for a downward-tilted laser; the reported tread is that value, unmodified.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from perception.laser_geometry import LaserPoints
from perception.laser_stripe import StripeProfile
from core.errors import WheelsimError

__all__ = [
    "ObstacleParams", "Obstacle", "ObstacleMeasurement", "measure_obstacles", "StairParams", "StairStep",
    "StairMeasurement", "measure_stairs", "LinearLaserModel", "calibrate_linear_model", "measure_obstacles_linear",
    "measure_stairs_linear", "to_base",
]


def _check_T(T: np.ndarray, what: str) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise WheelsimError(f"{what}: expected a finite 4x4 transform")
    return T


def to_base(points: LaserPoints, T_base_cam: np.ndarray) -> np.ndarray:
    """(N, 3) base-frame coordinates of triangulated points."""
    T = _check_T(T_base_cam, "T_base_cam")
    return points.points @ T[:3, :3].T + T[:3, 3]


# --------------------------------------------------------------------------------------------
# obstacles


@dataclass(frozen=True)
class ObstacleParams:
    """Parameters of :func:`measure_obstacles` (metres).

    Attributes:
        floor_tol_m: points at most this high are ground.
        corridor_m: half-width (|y|) of the corridor ahead that is searched.
        max_range_m: points farther ahead (base x) are ignored.
        max_gap_m: consecutive obstacle points farther apart than this start a new obstacle.
        min_points: fewest points of an obstacle.
        smooth_points: the near/far/top extremes are taken on a running median of this many
            consecutive points along the stripe (odd; 1 = raw points). With per-point noise sigma
            the minimum of ~300 raw points is ~2.8 sigma low, of the running median ~1.2 sigma;
            the price is that a sharp corner is rounded off by at most (smooth_points // 2) x
            point spacing x face slope (1.7 mm measured for 1 mm spacing and a 60 deg face).
        edge_trim: up to this many crossings are dropped at each end of every stripe segment
            when they leave the segment's line by more than ``edge_tol_m`` (predicted from the
            two crossings inside): at a depth edge the last crossing mixes the near and the far
            surface and triangulates in between, while a face that recedes smoothly keeps its end.
        edge_tol_m: see ``edge_trim``.
    """

    floor_tol_m: float = 0.012
    corridor_m: float = 1.0
    max_range_m: float = 4.0
    max_gap_m: float = 0.03
    min_points: int = 6
    smooth_points: int = 7
    edge_trim: int = 2
    edge_tol_m: float = 0.004


@dataclass(frozen=True)
class Obstacle:
    """One obstacle seen by the laser (base frame, metres).

    Attributes:
        distance_m: base x of the nearest lit point.
        height_m: highest lit point (z).
        depth_m: far minus near lit point (base x).
        y_min_m, y_max_m: lateral extent of the lit points.
        n_points: lit points on it.
        u_range: (first, last) image column of its points.
    """

    distance_m: float
    height_m: float
    depth_m: float
    y_min_m: float
    y_max_m: float
    n_points: int
    u_range: tuple[float, float]

    def to_dict(self) -> dict:
        return {"distance_m": self.distance_m, "height_m": self.height_m, "depth_m": self.depth_m,
                "y_min_m": self.y_min_m, "y_max_m": self.y_max_m, "n_points": self.n_points,
                "u_range": list(self.u_range)}


@dataclass(frozen=True)
class ObstacleMeasurement:
    """Obstacles ahead, nearest first; ``reason`` is "" when the stripe was measured (even if clear).

    Attributes:
        obstacles: obstacles sorted by distance.
        n_floor: lit ground points (a clear path is a measurement too).
        reason: "" or why there is no measurement ("no_stripe", "no_points_ahead").
        method: "exact" (ray-plane triangulation) or "linear" (the paper's eqs. 7-9).
    """

    obstacles: tuple[Obstacle, ...]
    n_floor: int
    reason: str = ""
    method: str = "exact"

    @property
    def ok(self) -> bool:
        return not self.reason

    @property
    def nearest(self) -> Obstacle | None:
        return self.obstacles[0] if self.obstacles else None

    def to_dict(self) -> dict:
        return {"obstacles": [o.to_dict() for o in self.obstacles], "n_floor": self.n_floor, "reason": self.reason,
                "method": self.method}


def _split_runs(order_key: np.ndarray, pts: np.ndarray, seg: np.ndarray, max_gap: float) -> np.ndarray:
    """Run labels along the stripe: a new run where the segment changes or the 3D gap is large."""
    if pts.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    gap = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    new = np.ones(pts.shape[0], dtype=bool)
    new[1:] = (seg[1:] != seg[:-1]) | (gap > max_gap)
    return np.cumsum(new) - 1


def _segment_ends(seg: np.ndarray, k: int, P: np.ndarray | None = None, tol: float = 0.0) -> np.ndarray:
    """Mask of segment-end points to drop (runs of equal ``seg``): up to ``k`` at each end; with
    points ``P`` only those off the line through the next two points inwards by more than ``tol``."""
    n = seg.shape[0]
    drop = np.zeros(n, dtype=bool)
    if n == 0 or k <= 0:
        return drop
    new = np.ones(n, dtype=bool)
    new[1:] = seg[1:] != seg[:-1]
    st = np.flatnonzero(new)
    en = np.r_[st[1:], n] - 1
    if P is None:
        ln = en - st + 1
        pos = np.arange(n) - np.repeat(st, ln)
        rem = np.repeat(ln, ln) - 1 - pos
        return (pos < k) | (rem < k)
    lo, hi = st.copy(), en.copy()
    for _ in range(k):
        ok = hi - lo >= 3
        # start side: compare P[lo] with 2 P[lo+1] - P[lo+2]
        a = np.where(ok, lo, 0)
        pred = 2 * P[np.minimum(a + 1, n - 1)] - P[np.minimum(a + 2, n - 1)]
        bad = ok & (np.linalg.norm(P[a] - pred, axis=1) > tol)
        drop[a[bad]] = True
        lo = np.where(bad, lo + 1, lo)
        ok = hi - lo >= 3
        b = np.where(ok, hi, 0)
        pred = 2 * P[np.maximum(b - 1, 0)] - P[np.maximum(b - 2, 0)]
        bad = ok & (np.linalg.norm(P[b] - pred, axis=1) > tol)
        drop[b[bad]] = True
        hi = np.where(bad, hi - 1, hi)
    return drop


def _running_median(x: np.ndarray, k: int) -> np.ndarray:
    if k <= 1 or x.shape[0] < k:
        return x
    h = k // 2
    xp = np.pad(x, (h, h), mode="edge")
    return np.median(np.lib.stride_tricks.sliding_window_view(xp, k), axis=1)


def measure_obstacles(points: LaserPoints, T_base_cam: np.ndarray,
                      params: ObstacleParams = ObstacleParams()) -> ObstacleMeasurement:
    """Distance, height and depth of the obstacles the laser stripe falls on (module docstring).

    Args:
        points: triangulated stripe points (camera frame), in stripe order (segment, then column).
        T_base_cam: 4x4 camera optical-frame pose in the robot base frame.
        params: thresholds.

    Returns:
        The obstacles (possibly none: a clear path), or no measurement with a reason.
    """
    T = _check_T(T_base_cam, "measure_obstacles: T_base_cam")
    if not points.ok:
        return ObstacleMeasurement((), 0, points.reason or "no_stripe")
    P = points.points @ T[:3, :3].T + T[:3, 3]
    ahead = (P[:, 0] > 0) & (P[:, 0] <= params.max_range_m) & (np.abs(P[:, 1]) <= params.corridor_m)
    if params.edge_trim > 0:
        ahead &= ~_segment_ends(points.segment, params.edge_trim, P, params.edge_tol_m)
    if not np.any(ahead):
        return ObstacleMeasurement((), 0, "no_points_ahead")
    floor = ahead & (P[:, 2] <= params.floor_tol_m)
    obs = ahead & ~floor
    idx = np.flatnonzero(obs)
    Po = P[idx]
    run = _split_runs(idx, Po, points.segment[idx], params.max_gap_m)
    out = []
    for r in np.unique(run):
        m = run == r
        if m.sum() < params.min_points:
            continue
        q = Po[m]
        uu = points.u[idx[m]]
        xs = _running_median(q[:, 0], params.smooth_points)
        zs = _running_median(q[:, 2], params.smooth_points)
        out.append(Obstacle(distance_m=float(xs.min()), height_m=float(zs.max()),
                            depth_m=float(xs.max() - xs.min()), y_min_m=float(q[:, 1].min()),
                            y_max_m=float(q[:, 1].max()), n_points=int(m.sum()),
                            u_range=(float(uu.min()), float(uu.max()))))
    out.sort(key=lambda o: o.distance_m)
    return ObstacleMeasurement(tuple(out), int(floor.sum()), "")


# --------------------------------------------------------------------------------------------
# stairs


@dataclass(frozen=True)
class StairParams:
    """Parameters of :func:`measure_stairs`.

    Attributes:
        half_window: points on each side used for the local stripe direction.
        dir_tol: |dx| (riser) or |dz| (tread) of the unit local direction below which a point
            belongs to that class.
        max_flicker: runs of at most this many points of another class between two runs of one
            class (on one stripe run) take that class (noise, not a face).
        min_group_points: fewest points of a riser or tread group.
        merge_m: risers closer than this in x (and treads closer in z) are one.
        floor_tol_m: tread groups this close to z = 0 are the floor.
        min_riser_m: smallest accepted step height (smaller: noise, not a step).
        max_gap_m: a 3D gap larger than this along the stripe ends a group (generous: on a
            face 2.5 m away, consecutive points scatter by 2-5 cm).
        face_tol_m: points of a group's run within this of its face (x for a riser, z for a
            tread), or within 3 SDs of the group's own scatter if larger, belong to it, corners
            included.
        min_tread_run_m: a tread group must run at least this far forward (x); shorter "tread"
            groups are noise on a distant riser.
    """

    half_window: int = 4
    dir_tol: float = 0.3
    max_flicker: int = 4
    min_group_points: int = 3
    merge_m: float = 0.04
    floor_tol_m: float = 0.015
    min_riser_m: float = 0.01
    max_gap_m: float = 0.08
    face_tol_m: float = 0.004
    min_tread_run_m: float = 0.01


@dataclass(frozen=True)
class StairStep:
    """One step (base frame, metres).

    Attributes:
        index: 1 for the lowest step.
        riser_x_m: base x of its riser face (D_k).
        level_m: height of its tread (h_k).
        riser_m: h_k - h_{k-1}.
        tread_m: D_{k+1} - D_k (NaN for the top step).
        level_from_tread: True when h_k came from a visible tread, False from the riser's top.
        top_pixel: (u, v) of the uppermost point of its riser group (the paper's feature point).
        n_points: points in its riser group.
    """

    index: int
    riser_x_m: float
    level_m: float
    riser_m: float
    tread_m: float
    level_from_tread: bool
    top_pixel: tuple[float, float]
    n_points: int

    def to_dict(self) -> dict:
        return {"index": self.index, "riser_x_m": self.riser_x_m, "level_m": self.level_m, "riser_m": self.riser_m,
                "tread_m": self.tread_m, "level_from_tread": self.level_from_tread,
                "top_pixel": list(self.top_pixel), "n_points": self.n_points}


@dataclass(frozen=True)
class StairMeasurement:
    """Steps of an ascending flight, lowest first; ``reason`` "" when at least one step was found.

    Attributes:
        steps: the steps.
        floor_level_m: h_0 (median z of the floor group, 0 when no floor group was seen).
        reason: "" or "no_stripe" / "no_stairs".
        method: "exact" or "linear".
    """

    steps: tuple[StairStep, ...]
    floor_level_m: float
    reason: str = ""
    method: str = "exact"

    @property
    def ok(self) -> bool:
        return not self.reason and len(self.steps) > 0

    @property
    def n_steps(self) -> int:
        return len(self.steps)

    @property
    def risers(self) -> np.ndarray:
        return np.array([s.riser_m for s in self.steps])

    @property
    def treads(self) -> np.ndarray:
        """Tread depths of all steps but the top one."""
        return np.array([s.tread_m for s in self.steps[:-1]])

    def to_dict(self) -> dict:
        return {"steps": [s.to_dict() for s in self.steps], "floor_level_m": self.floor_level_m,
                "reason": self.reason, "method": self.method}


@dataclass(frozen=True)
class _Group:
    kind: str  # "riser" | "tread"
    x: float
    z: float
    xmin: float
    xmax: float
    ztop: float
    top_uv: tuple[float, float]
    n: int


def _group_medians(vals: np.ndarray, gid: np.ndarray, starts: np.ndarray, sizes: np.ndarray) -> np.ndarray:
    """Median of ``vals`` within each contiguous group (groups are runs of equal ``gid``)."""
    sv = vals[np.lexsort((vals, gid))]
    return 0.5 * (sv[starts + (sizes - 1) // 2] + sv[starts + sizes // 2])


def _fill_short_gaps(cls: np.ndarray, run: np.ndarray, max_len: int) -> np.ndarray:
    """Relabel runs of at most ``max_len`` points whose class differs from two equal neighbours
    (same stripe run) with the neighbours' class: noise flicker inside one face."""
    n = cls.size
    if n < 3 or max_len < 1:
        return cls
    new = np.ones(n, dtype=bool)
    new[1:] = (cls[1:] != cls[:-1]) | (run[1:] != run[:-1])
    st = np.flatnonzero(new)
    if st.size < 3:
        return cls
    ln = np.diff(np.append(st, n))
    c = cls[st]
    r = run[st]
    mid = np.arange(1, st.size - 1)
    fix = (ln[mid] <= max_len) & (c[mid - 1] == c[mid + 1]) & (c[mid - 1] != 0) & (r[mid - 1] == r[mid]) & (r[mid] == r[mid + 1])
    if not np.any(fix):
        return cls
    out = cls.copy()
    lab = np.repeat(np.arange(st.size), ln)
    mark = np.zeros(st.size, dtype=bool)
    mark[mid[fix]] = True
    sel = mark[lab]
    out[sel] = c[lab[sel] - 1]
    return out


def _groups(P: np.ndarray, u: np.ndarray, v: np.ndarray, seg: np.ndarray, p: StairParams) -> list[_Group]:
    n = P.shape[0]
    if n == 0:
        return []
    run = _split_runs(np.arange(n), P, seg, p.max_gap_m)
    # Local direction within each run (clamped to the run's ends).
    rstart = np.flatnonzero(np.diff(run, prepend=-1))
    rend = np.append(rstart[1:], n) - 1
    i = np.arange(n)
    a = np.maximum(i - p.half_window, rstart[run])
    b = np.minimum(i + p.half_window, rend[run])
    d = P[b] - P[a]
    nd = np.sqrt(np.einsum("ij,ij->i", d, d))
    good = nd > 0
    dx = np.abs(d[:, 0]) / np.where(good, nd, 1.0)
    dz = np.abs(d[:, 2]) / np.where(good, nd, 1.0)
    cls = np.zeros(n, dtype=np.int8)  # 0 corner/unknown, 1 riser, 2 tread
    cls[good & (dz < p.dir_tol)] = 2
    cls[good & (dx < p.dir_tol) & (dz >= p.dir_tol)] = 1
    cls = _fill_short_gaps(cls, run, p.max_flicker)
    new = np.ones(n, dtype=bool)
    new[1:] = (cls[1:] != cls[:-1]) | (run[1:] != run[:-1])
    gid = np.cumsum(new) - 1
    starts = np.flatnonzero(new)
    sizes = np.diff(np.append(starts, n))
    gcls = cls[starts]
    keep = (gcls != 0) & (sizes >= p.min_group_points)
    if not np.any(keep):
        return []
    xm = _group_medians(P[:, 0], gid, starts, sizes)
    zm = _group_medians(P[:, 2], gid, starts, sizes)
    out = []
    X, Z = P[:, 0], P[:, 2]
    for g in np.flatnonzero(keep).tolist():
        s0, s1 = int(starts[g]), int(starts[g] + sizes[g])
        c = int(gcls[g])
        F, med = (X, float(xm[g])) if c == 1 else (Z, float(zm[g]))
        # The face tolerance grows with the group's own scatter (distant faces are noisier).
        sd = 1.2533 * float(np.abs(F[s0:s1] - med).mean())  # mean absolute deviation -> SD (normal)
        tol = max(p.face_tol_m, 3.0 * sd)
        # Give back the corner points next to the group, on the same run, that still lie on this
        # face (their local direction is mixed, but x (riser) or z (tread) is still the face's).
        r_lo, r_hi = int(rstart[run[s0]]), int(rend[run[s0]]) + 1
        # Walk outwards along the run while the points stay on the face (single stray points on a
        # distant, noisy face are stepped over: up to 2 in a row).
        a0, a1 = s0, s1
        miss = 0
        for j, val in enumerate(reversed(F[r_lo:s0].tolist())):
            if abs(val - med) > tol:
                miss += 1
                if miss > 2:
                    break
            else:
                miss = 0
                a0 = s0 - 1 - j
        miss = 0
        for j, val in enumerate(F[s1:r_hi].tolist()):
            if abs(val - med) > tol:
                miss += 1
                if miss > 2:
                    break
            else:
                miss = 0
                a1 = s1 + j + 1
        zq = Z[a0:a1]
        top = int(np.argmax(zq))
        xq = X[a0:a1]
        out.append(_Group("riser" if c == 1 else "tread", float(xm[g]), float(zm[g]), float(xq.min()),
                          float(xq.max()), float(zq[top]), (float(u[a0 + top]), float(v[a0 + top])), a1 - a0))
    return out


def measure_stairs(points: LaserPoints, T_base_cam: np.ndarray, params: StairParams = StairParams()) -> StairMeasurement:
    """Number of steps, riser height and tread depth of each step (see the module docstring).

    Args:
        points: triangulated stripe points of the stair laser (camera frame), in stripe order.
        T_base_cam: camera optical-frame pose in the robot base frame.
        params: thresholds.

    Returns:
        The steps (lowest first), or no measurement with a reason.
    """
    T = _check_T(T_base_cam, "measure_stairs: T_base_cam")
    if not points.ok:
        return StairMeasurement((), 0.0, points.reason or "no_stripe")
    P = points.points @ T[:3, :3].T + T[:3, 3]
    groups = _groups(P, points.u, points.v, points.segment, params)
    risers = sorted([g for g in groups if g.kind == "riser" and g.ztop > params.floor_tol_m], key=lambda g: g.x)
    treads = [g for g in groups if g.kind == "tread"]
    # Merge risers at the same x (one riser face seen as several groups).
    def wmean(groups, attr):
        return sum(getattr(g, attr) * g.n for g in groups) / sum(g.n for g in groups)

    merged: list[list[_Group]] = []
    for g in risers:
        if merged and abs(g.x - wmean(merged[-1], "x")) < params.merge_m:
            merged[-1].append(g)
        else:
            merged.append([g])
    if not merged:
        return StairMeasurement((), 0.0, "no_stairs")
    floor = [g for g in treads if abs(g.z) <= params.floor_tol_m]
    h0 = float(wmean(floor, "z")) if floor else 0.0
    D = [float(wmean(grp, "x")) for grp in merged]
    steps = []
    prev = h0
    for k, grp in enumerate(merged):
        x_next = D[k + 1] if k + 1 < len(D) else math.inf
        # This step's tread: between its riser and the next, and above the level below (a tread
        # group of the step below can reach to within a few mm of this riser's foot).
        on = [g for g in treads if g.z > prev + params.min_riser_m and D[k] - params.merge_m / 2 < g.x < x_next
              and g.xmin < x_next - params.merge_m / 2 and g.xmax - g.xmin >= params.min_tread_run_m]
        top_g = max(grp, key=lambda g: g.ztop)
        if on:
            level = float(wmean(on, "z"))
            from_tread = True
        else:
            level = top_g.ztop
            from_tread = False
        riser = level - prev
        if riser < params.min_riser_m:
            continue
        steps.append(StairStep(index=len(steps) + 1, riser_x_m=D[k], level_m=level, riser_m=riser,
                               tread_m=(x_next - D[k]) if math.isfinite(x_next) else math.nan,
                               level_from_tread=from_tread, top_pixel=top_g.top_uv, n_points=sum(g.n for g in grp)))
        prev = level
    if not steps:
        return StairMeasurement((), h0, "no_stairs")
    # Tread depths must refer to the steps kept.
    fixed = []
    for i, s in enumerate(steps):
        t = steps[i + 1].riser_x_m - s.riser_x_m if i + 1 < len(steps) else math.nan
        fixed.append(StairStep(s.index, s.riser_x_m, s.level_m, s.riser_m, t, s.level_from_tread, s.top_pixel, s.n_points))
    return StairMeasurement(tuple(fixed), h0, "")


# --------------------------------------------------------------------------------------------
# the paper's linear model


@dataclass(frozen=True)
class LinearLaserModel:
    """The second paper's pixel-linear laser model (eqs. 1-2, 7, 10-14).

    Attributes:
        H_m: height of the laser above the ground (H).
        L_m: horizontal distance from the laser to where its beam meets the ground (L, eq. 7's x).
        k_m_per_px: T_max / t_m, metres of height per pixel of offset.
        ref_a, ref_b: the floor stripe's row at the maximum distance, ``v_ref(u) = ref_a + ref_b u``.
        x0_m: base x of the laser (distances are reported from the base origin: x0 + D).
        rms_m: RMS height residual of the calibration.
    """

    H_m: float
    L_m: float
    k_m_per_px: float
    ref_a: float
    ref_b: float
    x0_m: float = 0.0
    rms_m: float = float("nan")

    def __post_init__(self) -> None:
        for nm in ("H_m", "L_m", "k_m_per_px", "ref_a", "ref_b", "x0_m"):
            if not math.isfinite(getattr(self, nm)):
                raise WheelsimError(f"LinearLaserModel.{nm}: expected a finite number")
        if self.H_m <= 0 or self.L_m <= 0:
            raise WheelsimError("LinearLaserModel: H_m and L_m must be positive")

    def offset_px(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """t: the pixel offset of (u, v) from the floor reference row."""
        return np.asarray(v, dtype=np.float64) - (self.ref_a + self.ref_b * np.asarray(u, dtype=np.float64))

    def height(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Eqs. 1, 10, 11: T = (T_max / t_m) t."""
        return self.k_m_per_px * self.offset_px(u, v)

    def distance(self, T: np.ndarray) -> np.ndarray:
        """Eqs. 2, 13, 14 (and eq. 7's D_x): D = L - T L / H, plus the laser's base x."""
        return self.x0_m + self.L_m - np.asarray(T, dtype=np.float64) * self.L_m / self.H_m

    def to_dict(self) -> dict:
        return {k: getattr(self, k) for k in ("H_m", "L_m", "k_m_per_px", "ref_a", "ref_b", "x0_m", "rms_m")}


def calibrate_linear_model(floor: StripeProfile, targets: list[tuple[StripeProfile, np.ndarray]], H_m: float,
                           L_m: float, x0_m: float = 0.0) -> tuple[LinearLaserModel | None, str]:
    """Fit the linear model's floor reference row and T_max / t_m (least squares).

    Args:
        floor: the stripe on the bare floor (its row per column is t = 0).
        targets: (stripe, true height (N,) of each crossing) on calibration targets at known places.
        H_m, L_m, x0_m: the laser's height, ground distance and base x (measured on the rig).

    Returns:
        (model, "") or (None, reason).
    """
    if not floor.ok or len(floor) < 2:
        return None, "no_floor_stripe"
    A = np.c_[np.ones(len(floor)), floor.u]
    (a, b), *_ = np.linalg.lstsq(A, floor.v, rcond=None)
    ts, Ts = [], []
    for prof, h in targets:
        h = np.asarray(h, dtype=np.float64)
        if h.shape != (len(prof),):
            raise WheelsimError(f"calibrate_linear_model: {len(prof)} crossings but {h.shape} heights")
        ok = np.isfinite(h)
        ts.append(prof.v[ok] - (a + b * prof.u[ok]))
        Ts.append(h[ok])
    if not ts or sum(len(t) for t in ts) < 2:
        return None, "no_target_points"
    t = np.concatenate(ts)
    T = np.concatenate(Ts)
    den = float(t @ t)
    if den <= 0:
        return None, "degenerate_targets"
    k = float(t @ T) / den
    rms = float(np.sqrt(np.mean((k * t - T) ** 2)))
    return LinearLaserModel(H_m, L_m, k, float(a), float(b), x0_m, rms), ""


def measure_obstacles_linear(profile: StripeProfile, model: LinearLaserModel,
                             params: ObstacleParams = ObstacleParams()) -> ObstacleMeasurement:
    """Obstacles by the paper's eqs. 7-9: per crossing D_z = k t, D_x = L - x D_z / H; an obstacle
    is a run of crossings with D_z > ``floor_tol_m`` along the stripe (split at segment changes and
    jumps > ``max_gap_m`` in D_x); distance = min D_x, height = max D_z, depth = max - min D_x.
    The model has no lateral coordinate, so ``y_min_m``/``y_max_m`` are NaN."""
    if not profile.ok:
        return ObstacleMeasurement((), 0, profile.reason or "no_stripe", "linear")
    Dz = model.height(profile.u, profile.v)
    Dx = model.distance(Dz)
    ahead = (Dx > 0) & (Dx <= params.max_range_m)
    if not np.any(ahead):
        return ObstacleMeasurement((), 0, "no_points_ahead", "linear")
    if params.edge_trim > 0:
        Q3 = np.c_[Dx, np.zeros_like(Dx), Dz]
        ahead &= ~_segment_ends(profile.segment, params.edge_trim, Q3, params.edge_tol_m)
    floor = ahead & (Dz <= params.floor_tol_m)
    idx = np.flatnonzero(ahead & ~floor)
    Q = np.c_[Dx[idx], np.zeros(idx.size), Dz[idx]]
    run = _split_runs(idx, Q, profile.segment[idx], params.max_gap_m)
    out = []
    for r in np.unique(run):
        m = run == r
        if m.sum() < params.min_points:
            continue
        uu = profile.u[idx[m]]
        xs = _running_median(Dx[idx[m]], params.smooth_points)
        zs = _running_median(Dz[idx[m]], params.smooth_points)
        out.append(Obstacle(float(xs.min()), float(zs.max()), float(np.ptp(xs)), math.nan,
                            math.nan, int(m.sum()), (float(uu.min()), float(uu.max()))))
    out.sort(key=lambda o: o.distance_m)
    return ObstacleMeasurement(tuple(out), int(floor.sum()), "", "linear")


def measure_stairs_linear(stairs: StairMeasurement, model: LinearLaserModel) -> StairMeasurement:
    """The paper's eqs. 10-15 applied to the uppermost pixel of each step's laser group.

    T_n = k t_n (eqs. 10-11), H_n = T_n - T_{n-1} (eq. 12, T_0 = 0 at the floor), W_n = L - T_n L / H
    (eqs. 13-14) and the corrected eq. 15, S_n = W_{n+1} - W_n = (T_n - T_{n+1}) L / H.
    The groups (which pixels belong to which step) are the exact method's, so the two differ only
    in how pixels become metres.
    """
    if not stairs.ok:
        return StairMeasurement((), 0.0, stairs.reason or "no_stairs", "linear")
    uv = np.array([s.top_pixel for s in stairs.steps])
    T = model.height(uv[:, 0], uv[:, 1])
    W = model.distance(T)
    steps = []
    prev = 0.0
    n = len(T)
    for i in range(n):
        S = (T[i] - T[i + 1]) * model.L_m / model.H_m if i + 1 < n else math.nan  # corrected eq. 15
        steps.append(StairStep(i + 1, float(W[i]), float(T[i]), float(T[i] - prev), float(S), False,
                               stairs.steps[i].top_pixel, stairs.steps[i].n_points))
        prev = float(T[i])
    return StairMeasurement(tuple(steps), 0.0, "", "linear")
