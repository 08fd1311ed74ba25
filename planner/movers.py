"""The follower's checks against tracked movers (eq. 20 rollouts, evasion candidates, the gaze heading),
split from :mod:`planner.follower` (a mixin of :class:`planner.follower.PathFollower`; it reads
``self.params``, a :class:`planner.follower.FollowerParams`, and ``self._watch``)."""

from __future__ import annotations

import math

import numpy as np

from core.kinematics import state_transition


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


class MoverChecks:
    """Mover gap, evasion and gaze methods of the path follower."""

    def mover_gap(self, pose: np.ndarray, twist, movers, horizon_s: float | None = None) -> float:
        """Smallest predicted gap (m) between the footprint driven by ``twist`` (3,) for
        ``horizon_s`` (default ``dyn_horizon_s``; eq. 20) and the movers
        ``[(xy (2,), velocity (2,), radius m), ...]``."""
        if not movers:
            return math.inf
        p = self.params
        horizon = p.dyn_horizon_s if horizon_s is None else horizon_s
        tw = np.asarray(twist, dtype=np.float64)
        C = np.array([m[0] for m in movers], dtype=np.float64)
        V = np.array([m[1] for m in movers], dtype=np.float64)
        R = np.array([m[2] for m in movers], dtype=np.float64)
        tk = np.arange(0.0, horizon + 1e-9, p.dyn_dt_s)
        # eq. 20 from the current pose for every look-ahead time at once (the loop over times,
        # vectorised: state_transition(pose, tw * tk, 1) == state_transition(pose, tw, tk)).
        Q = state_transition(np.asarray(pose, dtype=np.float64)[None, :], tw[None, :] * tk[:, None], 1.0)
        Q[0] = pose
        D = (C[None, :, :] + V[None, :, :] * tk[:, None, None]) - Q[:, None, :2]  # (T, N, 2) world
        c, s = np.cos(Q[:, 2])[:, None], np.sin(Q[:, 2])[:, None]
        xb, yb = c * D[..., 0] + s * D[..., 1], -s * D[..., 0] + c * D[..., 1]
        dx = np.maximum(np.maximum(p.rear_x_m - xb, xb - p.front_x_m), 0.0)
        dy = np.maximum(np.abs(yb) - p.half_width_m, 0.0)
        return float(np.maximum(np.hypot(dx, dy) - R[None, :], 0.0).min())  # as tracker.clearance_to_rect, per time

    def _evasion(self, pose, movers, collides) -> tuple[np.ndarray, float]:
        """Stop when that keeps ``dyn_margin_m``; else the candidate twist with the largest predicted
        mover gap that stays off the costmap's obstacles (eq. 20 checks at 0.5 and 1 s)."""
        p = self.params
        # 16 directions at the evasion speed, then at v_max (the faster one only when it keeps 5 cm
        # more): a person walking at 0.5 m/s outruns a chair backing away at 0.4 m/s along its path
        # (fig16 trial 2 of 14b816d); crossing out of its path, or faster, keeps clear
        if p.evade_fast:
            ang = np.arange(16) * (2 * math.pi / 16)
            cands = [(0.0, 0.0)] + [(e * math.cos(a), e * math.sin(a)) for e in (p.evade_speed, p.v_max) for a in ang]
        else:  # round 4's candidates, in its order (ties keep the first)
            e = p.evade_speed
            d = e / math.sqrt(2)
            cands = [(0.0, 0.0), (-e, 0.0), (0.0, e), (0.0, -e), (-d, d), (-d, -d), (d, d), (d, -d), (e, 0.0)]
        best, best_gap = np.zeros(3), self.mover_gap(pose, np.zeros(3), movers)
        if best_gap >= self.params.dyn_margin_m:  # standing still is safe: yield
            return best, best_gap
        # a footprint already on lethal cells (a mover's painted disc, depth noise under the chair)
        # would reject every candidate and leave the chair standing in a mover's way (fig16 trial 2
        # of dd1166a: it yielded 5 s while the person walked into it): then the costmap does not veto
        # (candidates that stay off lethal cells first; only when none helps, any)
        stuck = p.evade_fast and collides is not None and collides(np.asarray(pose, dtype=np.float64))
        for veto in ((True, False) if stuck else (True,)):
            for vx, vy in cands[1:]:
                tw = np.array([vx, vy, 0.0])
                if veto and collides is not None and any(collides(state_transition(pose, tw, h)) for h in (0.5, 1.0)):
                    continue
                g = self.mover_gap(pose, tw, movers)
                if g > best_gap + 0.05:
                    best, best_gap = tw, g
            if np.any(best):
                break
        return best, best_gap

    def _gaze(self, pose: np.ndarray, heading: float) -> tuple[float, bool]:
        """(heading target, gazing): ``heading`` turned just enough that the nearest watched walker
        within ``look_m`` that it would leave out of view stays within ``look_half_fov_rad`` of it
        (module docstring)."""
        p = self.params
        best = None
        for xy, r in (self._watch if p.gaze else ()):  # the nearest walker that the heading target would leave out of view
            g = self._gap_to(pose, xy, r)
            d = xy - pose[:2]
            b = math.atan2(d[1], d[0])
            rel = _wrap(b - heading)
            if g <= p.look_m and p.look_half_fov_rad < abs(rel) <= p.gaze_bearing_max_rad and (best is None or g < best[0]):
                best = (g, b, rel)
        if best is None:
            return heading, False
        turn = _wrap(best[1] - math.copysign(p.look_half_fov_rad, best[2]) - heading)
        # never far off the plan's heading: the laser and the cameras must still see ahead (fig16
        # trial 0 of 4dcb156 drove into the stair block facing a phantom walker behind it)
        return _wrap(heading + float(np.clip(turn, -p.gaze_turn_max_rad, p.gaze_turn_max_rad))), True

    def _gap_to(self, pose, xy, r) -> float:
        p = self.params
        d = np.asarray(xy, dtype=np.float64) - pose[:2]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        xb, yb = c * d[0] + s * d[1], -s * d[0] + c * d[1]
        dx = max(p.rear_x_m - xb, xb - p.front_x_m, 0.0)
        dy = max(abs(yb) - p.half_width_m, 0.0)
        return max(math.hypot(dx, dy) - r, 0.0)
