"""The second paper's pixel-linear laser model (:class:`LinearLaserModel`): calibration and measurement.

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

from core.errors import WheelsimError
from perception.laser.geometry import split_runs
from perception.laser.obstacles import Obstacle, ObstacleMeasurement, ObstacleParams, running_median, segment_ends
from perception.laser.stairs import StairMeasurement, StairStep
from perception.laser.stripe import StripeProfile

__all__ = ["LinearLaserModel", "calibrate_linear_model", "measure_obstacles_linear", "measure_stairs_linear"]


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
        ahead &= ~segment_ends(profile.segment, params.edge_trim, Q3, params.edge_tol_m)
    floor = ahead & (Dz <= params.floor_tol_m)
    idx = np.flatnonzero(ahead & ~floor)
    Q = np.c_[Dx[idx], np.zeros(idx.size), Dz[idx]]
    run = split_runs(idx, Q, profile.segment[idx], params.max_gap_m)
    out = []
    for r in np.unique(run):
        m = run == r
        if m.sum() < params.min_points:
            continue
        uu = profile.u[idx[m]]
        xs = running_median(Dx[idx[m]], params.smooth_points)
        zs = running_median(Dz[idx[m]], params.smooth_points)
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
