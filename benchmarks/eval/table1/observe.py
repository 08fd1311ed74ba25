"""What the sensor returned of a true ramp: the observed part, on the ground plane.

A Table I match compares the detection with the part of the ramp the detector could have seen,
not with the whole ramp (its near edge is below the field of view at 0-0.5 m) and not with what
a noiseless camera would have seen (dropouts and the range limit are part of the frame). The ramp
surface is sampled on cells of ``rules.cell_m``; a sample is **returned** when it projects into
the image, lies within ``max_range_m`` of the camera and the frame's (noisy) depth at its pixel
agrees with its depth to within ``observe_tol_m + observe_tol_rel * z``.

Ground-plane coordinates of a truth ramp (metres): origin at its near-left corner, ``s`` along
the horizontal direction of travel, ``t`` horizontal from its left side to its right side.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from benchmarks.eval.table1.config import ScoringRules

#: Edge names and their corner indices into [far_left, far_right, near_right, near_left].
EDGES = (("near", 3, 2), ("far", 0, 1), ("left", 3, 0), ("right", 2, 1))
EDGE_SAMPLES = 24


@dataclass(frozen=True)
class GroundFrame:
    """Ground-plane coordinates of one truth ramp (camera frame vectors, metres)."""

    origin: np.ndarray  # (3,) the true near-left corner
    e_s: np.ndarray  # (3,) unit horizontal direction of travel
    e_t: np.ndarray  # (3,) unit horizontal direction from the left side to the right side

    def to_st(self, p: np.ndarray) -> np.ndarray:
        """(N, 3) camera-frame points -> (N, 2) ground coordinates (s, t)."""
        q = np.asarray(p, dtype=np.float64).reshape(-1, 3) - self.origin
        return np.stack([q @ self.e_s, q @ self.e_t], axis=1)


def ground_frame(truth, up_cam: np.ndarray) -> GroundFrame:
    """The ground frame of ``truth`` (a ``sim.props.RampTruth`` in the camera frame)."""
    up = np.asarray(up_cam, dtype=np.float64)
    up = up / np.linalg.norm(up)

    def horiz(v):
        v = np.asarray(v, dtype=np.float64) - (np.asarray(v, dtype=np.float64) @ up) * up
        return v / max(float(np.linalg.norm(v)), 1e-12)

    far_l, far_r, near_r, near_l = np.asarray(truth.corners, dtype=np.float64)
    e_s = horiz(truth.run_dir)
    e_t = horiz(near_r - near_l)
    e_t = horiz(e_t - (e_t @ e_s) * e_s)  # exactly orthogonal to e_s
    return GroundFrame(origin=near_l, e_s=e_s, e_t=e_t)


@dataclass(frozen=True)
class ObservedRamp:
    """The part of one truth ramp the sensor returned (ground-plane coordinates of ``frame``).

    Attributes:
        fraction: returned share of the ramp's area (0..1); the ramp is judgeable when it is at
            least ``rules.min_visible_fraction``.
        corner_visible: (4,) bool per corner [far_left, far_right, near_right, near_left].
        edge_fraction: (4,) returned share of each edge [near, far, left, right].
        cells_st: (K, 2) ground coordinates (m) of the returned surface samples.
        cell_area_m2: ground-plane area of one sample cell.
        edge_st: per edge, (k, 2) ground coordinates of the true edge where it was returned
            (samples ``corner_inset_m`` inside the edge decide whether it was).
        rect_st: (4, 2) ground coordinates of the true corners.
        corner_range_m: (4,) distance of each true corner from the camera.
        frame: the ground frame.
    """

    fraction: float
    corner_visible: np.ndarray
    edge_fraction: np.ndarray
    cells_st: np.ndarray
    cell_area_m2: float
    edge_st: tuple
    rect_st: np.ndarray
    corner_range_m: np.ndarray
    frame: GroundFrame

    @property
    def area_m2(self) -> float:
        """Returned area on the ground plane (m^2)."""
        return float(len(self.cells_st) * self.cell_area_m2)

    def edge_visible(self, rules: ScoringRules) -> np.ndarray:
        """(4,) bool: which edges [near, far, left, right] are in view."""
        return self.edge_fraction >= rules.edge_visible_min

    def to_dict(self) -> dict:
        return {"fraction": self.fraction, "corner_visible": self.corner_visible.tolist(),
                "edge_fraction": self.edge_fraction.tolist(), "area_m2": self.area_m2}


def returned(P: np.ndarray, intr, depth: np.ndarray, max_range_m: float, tol_m: float, tol_rel: float) -> np.ndarray:
    """(N,) bool: whether each camera-frame point (N, 3) was returned by the depth image."""
    P = np.asarray(P, dtype=np.float64).reshape(-1, 3)
    z = P[:, 2]
    ok = (z > 0.05) & (np.linalg.norm(P, axis=1) <= max_range_m)
    uv = np.full((len(P), 2), -1.0)
    if ok.any():
        uv[ok] = intr.project(P[ok])
    ok &= (uv[:, 0] >= 0) & (uv[:, 0] <= intr.width - 1) & (uv[:, 1] >= 0) & (uv[:, 1] <= intr.height - 1)
    u = np.clip(np.rint(uv[:, 0]).astype(int), 0, intr.width - 1)
    v = np.clip(np.rint(uv[:, 1]).astype(int), 0, intr.height - 1)
    d = np.asarray(depth)[v, u]
    with np.errstate(invalid="ignore"):
        ok &= np.isfinite(d) & (np.abs(d - z) < tol_m + tol_rel * z)
    return ok


def _bilinear(corners: np.ndarray, s: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Points on the ramp surface: s in [0, 1] near -> far, t in [0, 1] left -> right."""
    far_l, far_r, near_r, near_l = corners
    near = near_l[None] * (1 - t[:, None]) + near_r[None] * t[:, None]
    far = far_l[None] * (1 - t[:, None]) + far_r[None] * t[:, None]
    return near * (1 - s[:, None]) + far * s[:, None]


def observe_ramp(truth, intr, depth: np.ndarray, up_cam: np.ndarray, max_range_m: float,
                 rules: ScoringRules) -> ObservedRamp:
    """What ``depth`` (the frame the detector saw, (H, W) metres, NaN missing) returned of ``truth``."""
    return observe_with(truth, up_cam, rules, lambda P: returned(P, intr, depth, max_range_m, rules.observe_tol_m,
                                                                 rules.observe_tol_rel))


def observe_with(truth, up_cam: np.ndarray, rules: ScoringRules, is_returned) -> ObservedRamp:
    """The observed part of ``truth`` given a test ``is_returned((N, 3) camera points) -> (N,) bool``
    (:func:`observe_ramp` uses the frame's depth; unit tests pass a geometric rule)."""
    corners = np.asarray(truth.corners, dtype=np.float64)
    gf = ground_frame(truth, up_cam)
    n_s = max(2, int(math.ceil(float(truth.length) / rules.cell_m)))
    n_t = max(2, int(math.ceil(float(truth.width) / rules.cell_m)))
    S, T = np.meshgrid((np.arange(n_s) + 0.5) / n_s, (np.arange(n_t) + 0.5) / n_t, indexing="ij")
    P = _bilinear(corners, S.ravel(), T.ravel())
    ok = np.asarray(is_returned(P), dtype=bool)
    rect_st = gf.to_st(corners)
    ground_area = abs(_polygon_area(rect_st))
    # Corners: a point corner_inset_m inside each corner, along the diagonal (samples the ramp, not its edge).
    centre = corners.mean(axis=0)
    diag = centre - corners
    inner = corners + rules.corner_inset_m * diag / np.linalg.norm(diag, axis=1, keepdims=True)
    cv = np.array(is_returned(inner), dtype=bool)
    cv.setflags(write=False)
    # Edges: samples along each edge, pulled corner_inset_m towards the ramp's inside.
    u = (np.arange(EDGE_SAMPLES) + 0.5) / EDGE_SAMPLES
    ins_s = min(0.5, rules.corner_inset_m / max(float(truth.length), 1e-9))
    ins_t = min(0.5, rules.corner_inset_m / max(float(truth.width), 1e-9))
    edge_params = {"near": (np.full_like(u, ins_s), u), "far": (np.full_like(u, 1 - ins_s), u),
                   "left": (u, np.full_like(u, ins_t)), "right": (u, np.full_like(u, 1 - ins_t))}
    on_edge = {"near": (np.zeros_like(u), u), "far": (np.ones_like(u), u), "left": (u, np.zeros_like(u)),
               "right": (u, np.ones_like(u))}
    efrac, est = [], []
    for name, _, _ in EDGES:
        e_ok = np.asarray(is_returned(_bilinear(corners, *edge_params[name])), dtype=bool)
        efrac.append(float(e_ok.mean()))
        est.append(gf.to_st(_bilinear(corners, *on_edge[name])[e_ok]))  # the true edge where it was returned
    return ObservedRamp(
        fraction=float(ok.mean()), corner_visible=cv, edge_fraction=np.asarray(efrac),
        cells_st=gf.to_st(P[ok]), cell_area_m2=ground_area / (n_s * n_t), edge_st=tuple(est), rect_st=rect_st,
        corner_range_m=np.linalg.norm(corners, axis=1), frame=gf,
    )


def _polygon_area(poly: np.ndarray) -> float:
    """Signed shoelace area of a (N, 2) polygon (positive counter-clockwise)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
