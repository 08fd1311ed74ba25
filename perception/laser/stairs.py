"""Stair measurement from triangulated points of the diagonal stair laser: :func:`measure_stairs`.

Frames: triangulated points come in the camera optical frame; measurements are in the robot base
frame (x forward, y left, z up, z = 0 on the ground) through the camera's mount ``T_base_cam``.

Stairs (:func:`measure_stairs`), Sec. 2.2 and Figs. 6-8, with the diagonal stair laser: the stripe
climbs the flight as a zig-zag, diagonal on each riser (x constant) and running forward on each
visible tread (z constant). Each point is classified by the local direction of the stripe in 3D
(``dir_tol``): riser (|dx| small, |dz| not), tread/floor (|dz| small), or corner. Runs of one class
form the paper's *groups*; risers closer than ``merge_m`` in x are one riser. Step k's riser face
is at x = D_k (median x of its group) and its level h_k is the median z of the tread group lying
between D_k and D_{k+1} when that tread is visible, else the top of the riser group (the nosing,
where the stripe leaves the riser). Riser height = h_k - h_{k-1} (h_0 = the floor's level), tread
depth = D_{k+1} - D_k (the top step's tread is not bounded by a next riser and is not reported).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from perception.laser.geometry import LaserPoints, check_transform, split_runs

__all__ = ["StairParams", "StairStep", "StairMeasurement", "measure_stairs"]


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
    run = split_runs(np.arange(n), P, seg, p.max_gap_m)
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
    T = check_transform(T_base_cam, "measure_stairs: T_base_cam")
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
