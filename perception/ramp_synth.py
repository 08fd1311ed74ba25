"""Analytic test frames for the incline detector: exact ray casting onto convex polyhedra.

This is a *test and benchmark* helper, independent of MuJoCo, so that the ramp detector's tests
have ground truth that comes from geometry alone. Every surface is a convex polyhedron given by
half-spaces ``n_i . x <= c_i`` (world frame, z up). A pixel ray ``o + t r`` (``r`` with optical
z = 1, so ``t`` is the z-depth) enters a polyhedron at ``max t`` over the faces it crosses
inwards and leaves at ``min t`` over the faces it crosses outwards (Cyrus-Beck clipping); the
nearest entry over all polyhedra is the depth, and the entering face is the label.

Geometry follows ``sim/props.py`` and ``scenarios/model.py``: the ramp frame has its origin at
the centre of the bottom edge, x along the run (bottom -> top, horizontal), y to the left, z up;
the surface is ``z = x tan(slope) + y tan(cross)`` for ``0 <= x <= run``, ``|y| <= width/2``; a
level landing is flush with the top edge. The chair looks at the near-edge centre with its
heading rotated by the offset angle from the direction of travel; its footrest tip (0.55 m ahead
of the base) is ``distance`` metres from that point; the camera sits 0.35 m behind the base
centre, 1.05 m above the ground, pitched 30 degrees down (``SensorSpec`` defaults).

Noise: :func:`gaussian_z_noise` adds N(0, sigma(z)) with sigma = 1.2 mm + 1.9 mm (z - 0.4)^2
(Nguyen et al. 2012 axial model, no incidence term), from a caller-supplied generator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from core.frame import CameraIntrinsics, Frame
from core.robot import WHEELCHAIR_DIMS
from core.traversability import PROFILES as TRAV_PROFILES

#: Per-pixel labels of a synthetic frame.
LABEL_NONE, LABEL_FLOOR, LABEL_RAMP, LABEL_RAMP_SIDE, LABEL_LANDING, LABEL_LANDING_SIDE, LABEL_OTHER = (
    -1, 0, 1, 2, 3, 4, 5)

FOOTREST_TIP_X = WHEELCHAIR_DIMS.front_x_m


@dataclass(frozen=True)
class Poly:
    """Convex polyhedron: points x with ``normals @ x <= offsets``; one label per face."""

    normals: np.ndarray  # (F, 3) outward unit normals (world)
    offsets: np.ndarray  # (F,)
    labels: tuple[int, ...]


def _rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _place(normals_local, offsets_local, labels, origin, yaw) -> Poly:
    R = _rot_z(yaw)
    n = np.asarray(normals_local, dtype=np.float64)
    n = n / np.linalg.norm(n, axis=1, keepdims=True)
    nw = n @ R.T
    c = np.asarray(offsets_local, dtype=np.float64)
    # offsets were written for unit normals in the local frame
    return Poly(nw, c + nw @ np.asarray(origin, dtype=np.float64), tuple(labels))


def box(lo, hi, origin=(0.0, 0.0, 0.0), yaw: float = 0.0, top_label: int = LABEL_OTHER,
        side_label: int = LABEL_OTHER) -> Poly:
    """Box ``lo <= x <= hi`` in a frame at ``origin`` rotated by ``yaw`` about z."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    N = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    C = [hi[0], -lo[0], hi[1], -lo[1], hi[2], -lo[2]]
    L = [side_label] * 4 + [top_label, side_label]
    return _place(N, C, L, origin, yaw)


def floor(size: float = 60.0) -> Poly:
    return box((-size, -size, -1.0), (size, size, 0.0), top_label=LABEL_FLOOR, side_label=LABEL_FLOOR)


@dataclass(frozen=True)
class RampGeom:
    """A straight ramp in the world. Angles in radians, lengths in metres."""

    slope: float
    width: float
    run: float
    yaw: float = 0.0
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)
    cross_slope: float = 0.0
    top_landing: float = 1.5
    landing_extra_width: float = 0.0
    sides: str = "open"  # "open" | "walls"
    wall_height: float = 0.9

    @property
    def rise(self) -> float:
        return self.run * math.tan(self.slope)

    def polys(self) -> list[Poly]:
        L, w, th, ph = self.run, self.width, self.slope, self.cross_slope
        o = np.asarray(self.origin, float)
        top_n = (-math.tan(th), -math.tan(ph), 1.0)
        k = 1.0 / math.sqrt(math.tan(th) ** 2 + math.tan(ph) ** 2 + 1.0)
        wedge = _place([top_n, (0, 0, -1), (-1, 0, 0), (1, 0, 0), (0, 1, 0), (0, -1, 0)],
                       [0.0 * k, o[2] + 0.02, 0.0, L, w / 2, w / 2],
                       [LABEL_RAMP, LABEL_RAMP_SIDE, LABEL_RAMP_SIDE, LABEL_RAMP_SIDE, LABEL_RAMP_SIDE,
                        LABEL_RAMP_SIDE], o, self.yaw)
        out = [wedge]
        H = self.rise
        if self.top_landing > 0:
            wl = w + self.landing_extra_width
            out.append(box((L, -wl / 2, -o[2] - 0.02), (L + self.top_landing, wl / 2, H), o, self.yaw,
                           top_label=LABEL_LANDING, side_label=LABEL_LANDING_SIDE))
        if self.sides == "walls":
            t = 0.1
            for s in (-1, 1):
                y0, y1 = sorted((s * w / 2, s * (w / 2 + t)))
                out.append(box((0.0, y0, -o[2] - 0.02), (L + self.top_landing, y1, H + self.wall_height), o,
                               self.yaw))
        return out

    def surface_point(self, x: float, y: float) -> np.ndarray:
        local = np.array([x, y, x * math.tan(self.slope) + y * math.tan(self.cross_slope)])
        return np.asarray(self.origin, float) + _rot_z(self.yaw) @ local


@dataclass(frozen=True)
class RampTruthCam:
    """Ground truth of one ramp in the camera optical frame (same contract as RampDetection)."""

    corners: np.ndarray  # (4, 3) far_left, far_right, near_right, near_left
    near_centre: np.ndarray
    far_centre: np.ndarray
    normal: np.ndarray
    run_dir: np.ndarray
    slope: float
    cross_slope: float
    width: float
    length: float
    ascending: bool


def ramp_truth_world(r: RampGeom, descending: bool) -> dict:
    L, w = r.run, r.width
    bl, br = r.surface_point(0, w / 2), r.surface_point(0, -w / 2)
    tl, tr = r.surface_point(L, w / 2), r.surface_point(L, -w / 2)
    fwd = _rot_z(r.yaw) @ np.array([1.0, 0.0, 0.0])
    if not descending:
        corners = np.stack([tl, tr, br, bl])
        near, far, run_dir = (bl + br) / 2, (tl + tr) / 2, fwd
    else:
        corners = np.stack([br, bl, tl, tr])
        near, far, run_dir = (tl + tr) / 2, (bl + br) / 2, -fwd
    n = np.cross(tr - br, bl - br)
    n /= np.linalg.norm(n)
    if n[2] < 0:
        n = -n
    return dict(corners=corners, near_centre=near, far_centre=far, normal=n, run_dir=run_dir,
                slope=r.slope, cross_slope=r.cross_slope, width=w, length=L / math.cos(r.slope),
                ascending=not descending)


def camera_pose(base_x: float, base_y: float, yaw: float, ground_z: float = 0.0, mount_x: float = -0.35,
                mount_z: float = 1.05, pitch: float = math.radians(30.0), roll: float = 0.0) -> np.ndarray:
    """T_world_cam (optical frame: x right, y down, z forward) of the chair camera."""
    Rz = _rot_z(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    # optical axes in the base frame (x fwd, y left, z up)
    z_o = np.array([cp, 0.0, -sp])
    x_o = np.array([0.0, -1.0, 0.0])
    y_o = np.cross(z_o, x_o)
    R_base_opt = np.stack([x_o, y_o, z_o], axis=1)
    if roll:
        cr, sr = math.cos(roll), math.sin(roll)
        R_roll = np.array([[cr, -sr, 0], [sr, cr, 0], [0, 0, 1.0]])  # about the optical axis
        R_base_opt = R_base_opt @ R_roll
    T = np.eye(4)
    T[:3, :3] = Rz @ R_base_opt
    T[:3, 3] = np.array([base_x, base_y, ground_z]) + Rz @ np.array([mount_x, 0.0, mount_z])
    return T


def cast(polys: list[Poly], intr: CameraIntrinsics, T_world_cam: np.ndarray, max_depth: float = 12.0):
    """Exact z-depth (H, W) float32 (NaN = no hit) and int32 labels (-1 = none)."""
    rays = intr.pixel_rays().reshape(-1, 3)
    R, o = T_world_cam[:3, :3], T_world_cam[:3, 3]
    d = rays @ R.T  # world directions, t = z-depth
    best = np.full(d.shape[0], np.inf)
    label = np.full(d.shape[0], LABEL_NONE, dtype=np.int32)
    for p in polys:
        den = d @ p.normals.T  # (P, F)
        num = p.offsets - p.normals @ o  # (F,)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num[None, :] / den
        entering = den < 0
        exiting = den > 0
        t_in = np.where(entering, t, -np.inf)
        face = np.argmax(t_in, axis=1)
        tin = t_in[np.arange(len(face)), face]
        tout = np.where(exiting, t, np.inf).min(axis=1)
        parallel_out = ((den == 0) & (num[None, :] < 0)).any(axis=1)
        hit = (tin <= tout) & (tin > 1e-6) & ~parallel_out & (tin < best)
        best[hit] = tin[hit]
        lab = np.asarray(p.labels, dtype=np.int32)[face]
        label[hit] = lab[hit]
    depth = np.where(best < max_depth, best, np.nan).astype(np.float32)
    label[~np.isfinite(depth)] = LABEL_NONE
    return depth.reshape(intr.height, intr.width), label.reshape(intr.height, intr.width)


def gaussian_z_noise(depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Depth plus N(0, sigma(z)), sigma = 1.2 mm + 1.9 mm (z - 0.4)^2 (Nguyen 2012, axial)."""
    z = np.asarray(depth, dtype=np.float32)
    sig = 0.0012 + 0.0019 * (np.maximum(z, 0.4) - 0.4) ** 2
    return (z + rng.standard_normal(z.shape, dtype=np.float32) * sig.astype(np.float32)).astype(np.float32)


DEFAULT_INTRINSICS = CameraIntrinsics.from_fovy(640, 480, math.radians(45.0))


@dataclass
class SynthFrame:
    frame: Frame
    labels: np.ndarray
    ramps: list = field(default_factory=list)  # list[RampTruthCam]
    T_world_cam: np.ndarray | None = None


def _to_cam(truth: dict, T_world_cam: np.ndarray) -> RampTruthCam:
    T = np.linalg.inv(T_world_cam)
    R, t = T[:3, :3], T[:3, 3]
    return RampTruthCam(corners=truth["corners"] @ R.T + t, near_centre=R @ truth["near_centre"] + t,
                        far_centre=R @ truth["far_centre"] + t, normal=R @ truth["normal"],
                        run_dir=R @ truth["run_dir"], slope=truth["slope"], cross_slope=truth["cross_slope"],
                        width=truth["width"], length=truth["length"], ascending=truth["ascending"])


def make_frame(polys: list[Poly], T_world_cam: np.ndarray, truths: list[dict] = (),
               intr: CameraIntrinsics = DEFAULT_INTRINSICS, rng: np.random.Generator | None = None,
               noise: bool = False, source: str = "synth") -> SynthFrame:
    depth, labels = cast(polys, intr, T_world_cam)
    if noise:
        if rng is None:
            raise ValueError("make_frame: noise needs an rng")
        depth = gaussian_z_noise(depth, rng)
    fr = Frame(depth=depth, intrinsics=intr, T_world_cam=T_world_cam, source=source)
    return SynthFrame(fr, labels, [_to_cam(t, T_world_cam) for t in truths], T_world_cam)


def ramp_scene(slope_deg: float = 4.76, width: float = 1.2, run: float | None = None, distance: float = 1.0,
               offset_deg: float = 0.0, descending: bool = False, cross_slope_deg: float = 0.0,
               sides: str = "open", yaw_deg: float = 0.0, noise: bool = False, rng: np.random.Generator | None = None,
               intr: CameraIntrinsics = DEFAULT_INTRINSICS, top_landing: float = 1.5, extra: list[Poly] = (),
               pitch_deg: float = 30.0, mount_z: float = 1.05) -> SynthFrame:
    """One ramp with a flush top landing, seen from the viewpoint (distance, offset angle).

    ``run`` defaults to the run of a 0.3 m rise (capped to 1..4 m). Descending scenes put the
    chair on a wide top landing (3 m longer and 4 m wider than the ramp) looking down the run.
    """
    th = math.radians(slope_deg)
    if run is None:
        run = min(4.0, max(1.0, 0.3 / math.tan(th)))
    yaw = math.radians(yaw_deg)
    landing = top_landing + (3.0 + distance if descending else 0.0)
    r = RampGeom(slope=th, width=width, run=run, yaw=yaw, cross_slope=math.radians(cross_slope_deg),
                 top_landing=landing, landing_extra_width=4.0 if descending else 0.0, sides=sides)
    truth = ramp_truth_world(r, descending)
    heading = math.atan2(truth["run_dir"][1], truth["run_dir"][0]) + math.radians(offset_deg)
    h = np.array([math.cos(heading), math.sin(heading)])
    target = truth["near_centre"]
    xy = target[:2] - (distance + FOOTREST_TIP_X) * h
    ground = r.rise if descending else 0.0
    T = camera_pose(xy[0], xy[1], heading, ground_z=ground, pitch=math.radians(pitch_deg), mount_z=mount_z)
    polys = [floor()] + r.polys() + list(extra)
    return make_frame(polys, T, [truth], intr, rng, noise, source=f"synth ramp {slope_deg:.2f}deg")


def flat_scene(yaw_deg: float = 0.0, noise: bool = False, rng=None, intr=DEFAULT_INTRINSICS, extra=(),
               pitch_deg: float = 30.0, roll_deg: float = 0.0) -> SynthFrame:
    T = camera_pose(0.0, 0.0, math.radians(yaw_deg), pitch=math.radians(pitch_deg), roll=math.radians(roll_deg))
    return make_frame([floor()] + list(extra), T, [], intr, rng, noise, source="synth floor")


def stairs_polys(steps: int = 4, riser: float = 0.15, tread: float = 0.3, width: float = 1.2,
                 x0: float = 1.5, yaw: float = 0.0) -> list[Poly]:
    out = []
    for i in range(1, steps + 1):
        x_lo = x0 + (i - 1) * tread
        x_hi = x0 + i * tread + (1.0 if i == steps else 0.0)
        out.append(box((x_lo, -width / 2, -0.02), (x_hi, width / 2, i * riser), yaw=yaw))
    return out


def stairs_scene(steps: int = 4, riser: float = 0.15, tread: float = 0.3, width: float = 1.2, distance: float = 1.0,
                 noise: bool = False, rng=None, intr=DEFAULT_INTRINSICS, offset_deg: float = 0.0) -> SynthFrame:
    polys = [floor()] + stairs_polys(steps, riser, tread, width, x0=0.0)
    heading = math.radians(offset_deg)
    h = np.array([math.cos(heading), math.sin(heading)])
    xy = -(distance + FOOTREST_TIP_X) * h
    T = camera_pose(xy[0], xy[1], heading)
    return make_frame(polys, T, [], intr, rng, noise, source="synth stairs")


def wall_scene(distance: float = 1.5, noise: bool = False, rng=None, intr=DEFAULT_INTRINSICS,
               lean_deg: float = 0.0, yaw_deg: float = 0.0) -> SynthFrame:
    """A 6 m wide, 3 m high wall whose foot is ``distance`` m ahead of the chair base (leaning back
    by ``lean_deg``), the chair heading rotated by ``yaw_deg`` from the wall normal."""
    lean = math.radians(lean_deg)
    front = (-math.cos(lean), 0.0, math.sin(lean))  # outward normal of the face seen by the camera
    back = (math.cos(lean), 0.0, -math.sin(lean))
    p = _place([front, back, (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)],
               [-distance * math.cos(lean), distance * math.cos(lean) + 0.3, 3.0, 3.0, 3.0, 0.02],
               [LABEL_OTHER] * 6, (0.0, 0.0, 0.0), 0.0)
    T = camera_pose(0.0, 0.0, math.radians(yaw_deg))
    return make_frame([floor(), p], T, [], intr, rng, noise, source="synth wall")


def corners_visible(sf: SynthFrame, margin_px: float = 10.0, max_range: float = 4.5) -> bool:
    """True when every ramp corner projects inside the image (with a margin), lies within
    ``max_range`` of the camera and is not hidden (the depth there matches the corner's)."""
    intr = sf.frame.intrinsics
    for tr in sf.ramps:
        c = tr.corners
        if np.any(c[:, 2] <= 0.1) or np.any(np.linalg.norm(c, axis=1) > max_range):
            return False
        uv = intr.project(c)
        if np.any(uv[:, 0] < margin_px) or np.any(uv[:, 0] > intr.width - 1 - margin_px) or \
                np.any(uv[:, 1] < margin_px) or np.any(uv[:, 1] > intr.height - 1 - margin_px):
            return False
        # not occluded: just inside each corner (towards the centroid) the ray hits the ramp
        ctr = c.mean(axis=0)
        inside = c + 0.05 * (ctr - c) / np.linalg.norm(ctr - c, axis=1, keepdims=True)
        for (u, v) in intr.project(inside):
            if sf.labels[int(round(v)), int(round(u))] != LABEL_RAMP:
                return False
    return True


#: Verdict thresholds of the two profiles; test cases keep clear of them by these margins.
_SLOPE_LIMITS_DEG = tuple(math.degrees(p.max_slope_rad) for p in TRAV_PROFILES.values())
_WIDTH_LIMITS_M = tuple(p.min_width_m for p in TRAV_PROFILES.values())


def sample_case(rng: np.random.Generator, noise: bool = False, slope_range=(2.0, 10.0), width_range=(0.8, 2.0),
                distance_range=(0.0, 2.5), offset_range=(0.0, 45.0), descending_p: float = 0.25,
                require_visible: bool = True, tries: int = 60, slope_margin_deg: float = 0.35,
                width_margin_m: float = 0.04, max_range: float = 4.0) -> tuple[SynthFrame, dict]:
    """A random flush ramp scene (ascending or descending) and its parameters.

    Slopes and widths within the margins of the profiles' thresholds are not drawn (a verdict
    there depends on the measurement error, not on the detector's logic). With
    ``require_visible`` the whole ramp is in view (:func:`corners_visible`), resampling up to
    ``tries`` times; the run is drawn from 1.0-2.5 m, and at least 1.5 m below 3 deg so that the
    rise is at least 4 cm.
    """
    for _ in range(tries):
        sl = float(rng.uniform(*slope_range))
        if any(abs(sl - t) < slope_margin_deg for t in _SLOPE_LIMITS_DEG):
            continue
        w = float(rng.uniform(*width_range))
        if any(abs(w - t) < width_margin_m for t in _WIDTH_LIMITS_M):
            continue
        run = float(rng.uniform(1.5 if sl < 3.0 else 1.0, 2.5))
        dist = float(rng.uniform(*distance_range))
        off = float(rng.uniform(*offset_range)) * (1.0 if rng.random() < 0.5 else -1.0)
        desc = bool(rng.random() < descending_p)
        case = dict(slope_deg=sl, width=w, run=run, distance=dist, offset_deg=off, descending=desc)
        sf = ramp_scene(**case, noise=False)
        if require_visible and not corners_visible(sf, max_range=max_range):
            continue
        if noise:
            sf = SynthFrame(Frame(depth=gaussian_z_noise(sf.frame.depth, rng), intrinsics=sf.frame.intrinsics,
                                  T_world_cam=sf.frame.T_world_cam, source=sf.frame.source + " noisy"),
                            sf.labels, sf.ramps, sf.T_world_cam)
        return sf, case
    raise RuntimeError("sample_case: no visible configuration found; widen the ranges")
