"""Moving-obstacle tracking from successive detections: blobs -> tracks with a velocity estimate.

The chair's sensors look forward and the course's people and small robot do not react to it, so
the loop must predict where a mover goes, not only where it was seen. Each depth frame's obstacle
points (the ramp detector's cleared cloud above the floor, in the world frame) are binned on a
coarse grid and split into connected blobs (:func:`blobs_from_points`, OpenCV connected
components); each blob is a :class:`Detection` (centre, radius). :class:`ObstacleTracker`
associates detections to tracks by nearest neighbour inside a gate (greedy, nearest pair first),
fits a constant velocity by least squares over the last ``window_s`` of positions, and marks a
track *dynamic* (sticky) once it has moved farther than ``min_travel_m`` from where it was first
seen at more than ``moving_speed`` m/s (the centroid of a static box drifts as the chair's view
of it changes, but by less than the box's half size), or once its detections have stood where the
floor had been seen empty (``Detection.moved_in``, ``moved_in_frames`` times). Tracks not seen for
``coast_s`` are predicted at constant velocity until then (a mover that left the camera's field of
view beside the chair is still avoided); after that a static track is dropped, but a dynamic one
is *held*: kept standing where it was last seen (a person who stopped where no sensor looks is
still there) until the owner releases it because that place was seen free again
(:meth:`ObstacleTracker.release`), it is seen again, or ``hold_s`` passed.

Frames: world x, y (m), velocities m/s, times s (sim time of the detections).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import cv2
import numpy as np

from core.errors import WheelsimError


@dataclass(frozen=True)
class TrackerParams:
    """Association and classification parameters (SI).

    Attributes:
        cell_m: blob grid cell (m).
        min_cells: blobs with fewer occupied cells are noise.
        max_radius_m: blobs larger than this (walls, stair blocks) are structure, not tracked.
        gate_m: largest distance between a track's prediction and a detection to associate them.
        window_s: velocity fit window (s).
        min_obs: observations before a velocity is trusted.
        min_obs_s: ... and the time they must span (s). Counts alone change meaning with the
            sensor rate: at the depth camera's 10 Hz three frames span 0.2 s, at round 2's 5 Hz
            0.4 s; the time spans here are round 2's, so the classification does not depend on the rate.
        moving_speed: speed (m/s) above which a track counts as moving.
        min_travel_m: distance from the first-seen position a moving track must cover to be dynamic
            (more than a static box's centroid drifts while the chair's view of it changes).
        min_sensor_travel_m: when the detections carry their base-frame centre, the track must
            also have moved this far relative to the chair: an artefact tied to the sensor (a band
            of floor noise at one range) sweeps across the world as the chair turns but stays
            put in the chair's frame; a person walking past moves in both.
        moved_in_frames: a track whose detections stood this often where the floor had been seen
            empty is dynamic (the costmap's free-space memory: a static object never does that)...
        moved_in_s: ... over at least this time span (s) between the first and the latest such detection.
        unseen_pad_m: added to a mover's radius in the prediction: the depth camera sees only the
            near face of a person or a robot, so the blob's centre lies short of the body's by
            about half its depth and its radius misses the far half (an adult's torso is about
            0.25-0.3 m deep, a small delivery robot of the course's size 0.3 m: half is ~0.15 m).
        standing_s: a dynamic track that stayed within 0.3 m for this long is static again (and
            from then on only the travel test can make it dynamic).
        coast_s: a track not seen for this long is dropped (static) or held (dynamic).
        hold_s: a held dynamic track not seen for this long is dropped (a bound, not a
            prediction: normally the owner releases it once its place is seen free).
        walker_m: a dynamic track is a *walker* once it has been seen this far (m) from where it
            was first seen (a person or robot crossing the site, not a fragment of a large
            structure whose centroid drifts as the chair's view of it changes); only walkers are
            held when lost.
        predict_min_travel_m: :func:`predicted_movers` gives a track a velocity only once it
            travelled this far (0: round 4's behaviour, the default; 0.6 was tried in round 5 and
            is not the default, docs/closed_loop.md).
        max_speed: velocity estimates are clipped to this (m/s; a person walks <= 2 m/s).
        inherit_m, inherit_s: a new track born within ``inherit_m`` of where a dynamic track was
            last seen, at most ``inherit_s`` ago, is dynamic from the start (the same mover, lost
            for a while outside the field of view).
    """

    cell_m: float = 0.10
    min_cells: int = 2
    max_radius_m: float = 0.6
    gate_m: float = 0.6
    window_s: float = 1.2
    min_obs: int = 3
    min_obs_s: float = 0.4
    moving_speed: float = 0.15
    min_travel_m: float = 0.60
    min_sensor_travel_m: float = 0.30
    moved_in_frames: int = 2
    moved_in_s: float = 0.2
    coast_s: float = 2.5
    max_speed: float = 2.0
    inherit_m: float = 1.0
    inherit_s: float = 15.0
    standing_s: float = 8.0
    unseen_pad_m: float = 0.15
    hold_s: float = 60.0
    walker_m: float = 1.5
    predict_min_travel_m: float = 0.0


@dataclass(frozen=True)
class Detection:
    """One obstacle blob: world centre (2,) in m, radius (m) of the cells it covers, its points
    (M, 2) m (at most 400, evenly subsampled), and ``moved_in``: it stands where the floor was seen empty before
    (set by the owner, e.g. from :meth:`planner.costmap.Costmap.seen_free_fraction`); ``xy_sensor``: the
    centre (2,) in the chair's base frame at the detection, when the owner gives it (see
    :attr:`TrackerParams.min_sensor_travel_m`)."""

    xy: np.ndarray
    radius_m: float
    points_xy: np.ndarray | None = None
    moved_in: bool = False
    xy_sensor: np.ndarray | None = None


@dataclass
class Track:
    """One tracked obstacle (world frame).

    Attributes:
        id: track number (creation order).
        history: (t, x, y) of its associated detections, oldest first (s, m, m).
        radius_m: largest radius seen (m).
        velocity: (2,) least-squares velocity over the window (m/s; zero until ``min_obs``).
        dynamic: it has been seen moving (sticky).
        moved_in: detections that stood where the floor had been seen empty.
        demoted: it stood still for ``standing_s`` after being dynamic.
        held: a dynamic track not seen for ``coast_s``: standing where it was last seen.
        travel_m: farthest distance (m) it was seen from where it was first seen.
    """

    id: int
    history: list = field(default_factory=list)
    radius_m: float = 0.0
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    dynamic: bool = False
    moved_in: int = 0
    demoted: bool = False
    held: bool = False
    sensor_first: np.ndarray | None = None
    moved_in_t0: float | None = None
    origin: np.ndarray | None = None
    travel_m: float = 0.0

    def walker(self, params: "TrackerParams") -> bool:
        """Dynamic and seen at least ``params.walker_m`` from where it was first seen."""
        return self.dynamic and self.travel_m >= params.walker_m
    sensor_last: np.ndarray | None = None

    @property
    def t_last(self) -> float:
        return self.history[-1][0]

    @property
    def xy(self) -> np.ndarray:
        return np.array(self.history[-1][1:])

    @property
    def speed(self) -> float:
        return float(np.linalg.norm(self.velocity))

    def predict(self, t: float) -> np.ndarray:
        """(2,) constant-velocity position at time ``t`` (s)."""
        return self.xy + self.velocity * (t - self.t_last)


def blobs_from_points(xy: np.ndarray, params: TrackerParams = TrackerParams()) -> list[Detection]:
    """Connected blobs of world points (N, 2) on a ``cell_m`` grid (8-connected), as detections."""
    P = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    P = P[np.all(np.isfinite(P), axis=1)]
    if len(P) == 0:
        return []
    c = params.cell_m
    ij = np.floor(P / c).astype(np.int64)
    lo = ij.min(axis=0)
    ij -= lo
    shape = ij.max(axis=0) + 1
    if shape[0] * shape[1] > 4_000_000:
        raise WheelsimError(f"blobs_from_points: xy spans {shape * c} m; expected points within ~200 m")
    grid = np.zeros((int(shape[1]), int(shape[0])), np.uint8)  # rows = y, cols = x
    grid[ij[:, 1], ij[:, 0]] = 1
    n, labels, stats, _ = cv2.connectedComponentsWithStats(grid, connectivity=8)
    point_label = labels[ij[:, 1], ij[:, 0]]
    out = []
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] < params.min_cells:
            continue
        rows, cols = np.nonzero(labels == k)
        pts = (np.c_[cols, rows] + lo + 0.5) * c
        centre = pts.mean(axis=0)
        r = float(np.max(np.linalg.norm(pts - centre, axis=1))) + 0.5 * c
        if r > params.max_radius_m:
            continue
        mine = P[point_label == k]
        out.append(Detection(centre, r, mine[::max(1, len(mine) // 400)]))
    return out


class ObstacleTracker:
    """Nearest-neighbour tracker with least-squares velocities (see the module docstring)."""

    def __init__(self, params: TrackerParams = TrackerParams()):
        self.params = params
        self.tracks: list[Track] = []
        self._next = 0
        self._lost: list[tuple[float, np.ndarray]] = []  # (t_last, xy) of dropped dynamic tracks

    def update(self, t: float, detections: list[Detection]) -> None:
        """Associate the detections of one frame taken at sim time ``t`` (s)."""
        p = self.params
        for tr in self.tracks:  # lost dynamic tracks stand where they were last seen
            if tr.walker(p) and not tr.held and t - tr.t_last > p.coast_s:
                tr.held, tr.velocity = True, np.zeros(2)
        gone = [tr for tr in self.tracks if (tr.held and t - tr.t_last > p.hold_s)
                or (tr.dynamic and not tr.held and t - tr.t_last > p.coast_s)]
        self._lost += [(tr.t_last, tr.xy) for tr in gone]
        self._lost = [(tl, xy) for tl, xy in self._lost if t - tl <= p.inherit_s]
        self.tracks = [tr for tr in self.tracks if (t - tr.t_last <= p.hold_s if tr.held else t - tr.t_last <= p.coast_s)]
        pairs = []
        for i, tr in enumerate(self.tracks):
            pred = tr.predict(t)
            for j, d in enumerate(detections):
                dist = float(np.linalg.norm(d.xy - pred))
                if dist <= p.gate_m + 0.5 * tr.radius_m:
                    pairs.append((dist, i, j))
        used_t, used_d = set(), set()
        for dist, i, j in sorted(pairs):
            if i in used_t or j in used_d:
                continue
            used_t.add(i)
            used_d.add(j)
            self._add(self.tracks[i], t, detections[j])
        for j, d in enumerate(detections):
            if j not in used_d:
                tr = Track(self._next)
                self._next += 1
                # the same mover, lost for a while: near where a dropped one was last seen, or a held one stands
                near_held = [h.id for h in self.tracks if h.held and np.linalg.norm(d.xy - h.xy) <= p.inherit_m]
                tr.dynamic = bool(near_held) or any(np.linalg.norm(d.xy - xy) <= p.inherit_m for _, xy in self._lost)
                if near_held:  # it carries on the held one's travel (still a walker)
                    h0 = next(h for h in self.tracks if h.id == near_held[0])
                    tr.origin, tr.travel_m = h0.origin, h0.travel_m
                    self.tracks = [h for h in self.tracks if h.id not in near_held]
                self._add(tr, t, d)
                self.tracks.append(tr)

    def release(self, ids) -> None:
        """Drop the held tracks ``ids`` (their place was seen free again: the mover has gone)."""
        ids = set(ids)
        self._lost += [(tr.t_last, tr.xy) for tr in self.tracks if tr.id in ids and tr.held]
        self.tracks = [tr for tr in self.tracks if not (tr.held and tr.id in ids)]

    def held_tracks(self) -> list[Track]:
        """Dynamic tracks lost for more than ``coast_s``, standing where they were last seen."""
        return [tr for tr in self.tracks if tr.held]

    def _add(self, tr: Track, t: float, d: Detection) -> None:
        p = self.params
        tr.held = False
        tr.history.append((float(t), float(d.xy[0]), float(d.xy[1])))
        if tr.origin is None:
            tr.origin = np.array(d.xy, dtype=np.float64)
        tr.travel_m = max(tr.travel_m, float(np.linalg.norm(np.asarray(d.xy) - tr.origin)))
        tr.radius_m = max(tr.radius_m, d.radius_m)
        H = np.array([h for h in tr.history if h[0] >= t - p.window_s])
        if len(H) >= p.min_obs and H[-1, 0] - H[0, 0] >= max(p.min_obs_s, 1e-6) - 1e-9:
            A = np.c_[H[:, 0] - H[-1, 0], np.ones(len(H))]
            sol, *_ = np.linalg.lstsq(A, H[:, 1:], rcond=None)
            v = sol[0]
            s = float(np.linalg.norm(v))
            tr.velocity = v * min(1.0, p.max_speed / s) if s > 0 else v
        else:
            tr.velocity = np.zeros(2)
        first = np.array(tr.history[0][1:])
        if d.xy_sensor is not None:
            tr.sensor_last = np.asarray(d.xy_sensor, dtype=np.float64)
            if tr.sensor_first is None:
                tr.sensor_first = tr.sensor_last
        rel_ok = (tr.sensor_first is None or d.xy_sensor is None
                  or np.linalg.norm(tr.sensor_last - tr.sensor_first) > p.min_sensor_travel_m)
        if tr.speed > p.moving_speed and np.linalg.norm(tr.xy - first) > p.min_travel_m and rel_ok:
            tr.dynamic = True
        tr.moved_in += int(d.moved_in)
        if d.moved_in and tr.moved_in_t0 is None:
            tr.moved_in_t0 = float(t)
        if (tr.moved_in >= p.moved_in_frames and t - tr.moved_in_t0 >= p.moved_in_s - 1e-9) and not tr.demoted:
            tr.dynamic = True
        if tr.dynamic and t - tr.history[0][0] >= p.standing_s:
            recent = np.array([h[1:] for h in tr.history if h[0] >= t - p.standing_s])
            if np.max(np.linalg.norm(recent - tr.xy, axis=1)) < 0.3:
                tr.dynamic, tr.demoted = False, True
                tr.history = tr.history[-1:]  # the travel test restarts from here
                tr.sensor_first = tr.sensor_last
        keep_s = max(p.standing_s, p.window_s) + 1.0  # in time, not frames (64 frames were 6.4 s at 10 Hz:
        if tr.history[0][0] < t - keep_s:              # too short for the standing_s test)
            tr.history = [h for h in tr.history if h[0] >= t - keep_s]

    def dynamic_tracks(self, t: float) -> list[Track]:
        """Live tracks that have been seen moving (the ones to predict and wait for), held ones included."""
        return [tr for tr in self.tracks if tr.dynamic and (tr.held or t - tr.t_last <= self.params.coast_s)]


def predicted_movers(tracks: list[Track], t: float, moving_speed: float,
                     unseen_pad_m: float = 0.0, min_travel_m: float = 0.0) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """(xy now (2,), velocity (2,), radius m) of each track, extrapolated to ``t``; a track slower
    than ``moving_speed``, or one that has not been seen ``min_travel_m`` from where it was first
    seen (:attr:`Track.travel_m`), is given zero velocity (it is standing: the stop rule handles
    it; a blob that is dynamic only because it stood where the floor had been seen empty, such as
    a fragment of the depth camera's noise or of a box's edge, jitters by a few centimetres
    between frames, and its fitted velocity is that jitter, not a motion to predict). The radius
    is the largest blob radius seen plus ``unseen_pad_m`` (:attr:`TrackerParams.unseen_pad_m`)."""
    out = []
    for tr in tracks:
        moving = tr.speed > moving_speed and tr.travel_m >= min_travel_m
        v = tr.velocity if moving else np.zeros(2)
        out.append((tr.predict(t) if moving else tr.xy, v.copy(), tr.radius_m + unseen_pad_m))
    return out


def clearance_to_rect(pose: np.ndarray, front_m: float, rear_m: float, half_width_m: float,
                      centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Gap (m, >= 0) from a base-frame rectangle at world ``pose`` (x, y, theta) to discs (N, 2), (N,)."""
    C = np.asarray(centres, dtype=np.float64).reshape(-1, 2) - np.asarray(pose[:2])
    c, s = math.cos(pose[2]), math.sin(pose[2])
    xb, yb = c * C[:, 0] + s * C[:, 1], -s * C[:, 0] + c * C[:, 1]
    dx = np.maximum(np.maximum(rear_m - xb, xb - front_m), 0.0)
    dy = np.maximum(np.abs(yb) - half_width_m, 0.0)
    return np.maximum(np.hypot(dx, dy) - np.asarray(radii, dtype=np.float64), 0.0)
