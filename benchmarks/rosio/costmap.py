"""A stand-in costmap for the ROS output: the ramp detector's costmap cloud rasterised in nav2 values.

**Temporary**: a costmap built by ``planner/`` (nav2 cost convention) is meant to replace this
source; the message builder (:func:`benchmarks.rosio.messages.occupancy_grid`) already takes any
``(costs: uint8 nav2 values, resolution_m, origin)``, so only the call site changes.

Rasterisation follows nav2's obstacle layer in its simplest form: in a gravity-aligned grid frame
G (z up, z = 0 on the ground, x forward), a cell holding a point whose height lies in
[``min_obstacle_height_m``, ``max_obstacle_height_m``] is lethal (254); a cell holding only lower
points is free (0); a cell with no point is unknown (255); cells within ``inscribed_radius_m`` of
a lethal cell become inscribed (253). No ray-tracing and no temporal accumulation.

G is the base frame when tf gives ``T_base_cam`` (the ground is its z = 0); without it, G sits
under the camera with z along the up vector and the ground at the most populated 2 cm height bin
of the cloud (the floor is the largest level surface in view).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import WheelsimError

FREE, INSCRIBED, LETHAL, UNKNOWN = 0, 253, 254, 255


@dataclass(frozen=True)
class GridParams:
    """Extent and thresholds of the rasterised costmap (metres, grid frame G).

    Attributes:
        resolution_m: cell edge.
        x_range_m, y_range_m: (min, max) extent in G (x forward, y left).
        min_obstacle_height_m, max_obstacle_height_m: heights above ground that mark a cell lethal.
        inscribed_radius_m: cells this close to a lethal one become inscribed (0: none).
    """

    resolution_m: float = 0.05
    x_range_m: tuple[float, float] = (0.0, 6.0)
    y_range_m: tuple[float, float] = (-3.0, 3.0)
    min_obstacle_height_m: float = 0.05
    max_obstacle_height_m: float = 2.0
    inscribed_radius_m: float = 0.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.resolution_m) and self.resolution_m > 0):
            raise WheelsimError(f"GridParams.resolution_m: expected a positive number, got {self.resolution_m!r}")
        for name in ("x_range_m", "y_range_m"):
            lo, hi = getattr(self, name)
            if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo):
                raise WheelsimError(f"GridParams.{name}: expected (min, max) with max > min, got {(lo, hi)}")


@dataclass(frozen=True)
class Costmap:
    """A nav2-valued grid.

    Attributes:
        costs: (rows, cols) uint8, row j / column i = the cell at G (x_min + i r, y_min + j r).
        resolution_m: cell edge, metres.
        origin: 4x4 pose of cell (0, 0)'s lower corner in ``frame_id`` (columns along its x axis).
        frame_id: the frame the grid is published in (the base frame, or the sensor's).
    """

    costs: np.ndarray
    resolution_m: float
    origin: np.ndarray
    frame_id: str


def grid_frame(up: np.ndarray, points: np.ndarray, T_base_cam: np.ndarray | None = None) -> np.ndarray:
    """``T_cam_G``: pose of the grid frame G in the sensor frame (see the module docstring)."""
    if T_base_cam is not None:
        return np.linalg.inv(np.asarray(T_base_cam, dtype=np.float64))
    z = np.asarray(up, dtype=np.float64)
    z = z / np.linalg.norm(z)
    fwd = np.array([0.0, 0.0, 1.0]) - z[2] * z  # the optical axis, made horizontal
    if np.linalg.norm(fwd) < 1e-6:
        fwd = np.array([1.0, 0.0, 0.0]) - z[0] * z
    x = fwd / np.linalg.norm(fwd)
    y = np.cross(z, x)
    h = np.asarray(points, dtype=np.float64).reshape(-1, 3) @ z
    h = h[np.isfinite(h)]
    ground = 0.0
    if h.size:
        bins = np.floor(h / 0.02).astype(np.int64)
        vals, counts = np.unique(bins, return_counts=True)
        ground = (vals[np.argmax(counts)] + 0.5) * 0.02
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = ground * z
    return T


def rasterise(points: np.ndarray, T_src_G: np.ndarray, frame_id: str, params: GridParams = GridParams()) -> Costmap:
    """Rasterise a cloud (metres, in ``frame_id``) into a nav2-valued :class:`Costmap` in G."""
    r = params.resolution_m
    (x0, x1), (y0, y1) = params.x_range_m, params.y_range_m
    cols, rows = int(np.ceil((x1 - x0) / r)), int(np.ceil((y1 - y0) / r))
    costs = np.full((rows, cols), UNKNOWN, np.uint8)
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    P = P[np.isfinite(P).all(axis=1)]
    T_G_src = np.linalg.inv(np.asarray(T_src_G, dtype=np.float64))
    G = P @ T_G_src[:3, :3].T + T_G_src[:3, 3]
    i = np.floor((G[:, 0] - x0) / r).astype(np.int64)
    j = np.floor((G[:, 1] - y0) / r).astype(np.int64)
    inside = (i >= 0) & (i < cols) & (j >= 0) & (j < rows) & (G[:, 2] <= params.max_obstacle_height_m)
    i, j, z = i[inside], j[inside], G[inside, 2]
    costs[j, i] = FREE
    hit = z >= params.min_obstacle_height_m
    costs[j[hit], i[hit]] = LETHAL
    if params.inscribed_radius_m > 0 and hit.any():
        import cv2

        k = int(np.ceil(params.inscribed_radius_m / r))
        disk = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))
        near = cv2.dilate((costs == LETHAL).astype(np.uint8), disk) > 0
        costs[near & (costs != LETHAL)] = INSCRIBED
    origin = np.asarray(T_src_G, dtype=np.float64) @ _translation(x0, y0)
    return Costmap(costs, r, origin, frame_id)


def _translation(x: float, y: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, 3] = x, y
    return T
