"""Path follower for the holonomic chair, with the paper's 360 mm stop rule and an avoidance manoeuvre.

Tracking (our choice: holonomic pure pursuit): the target is the first plan pose at least
``lookahead_m`` along the path beyond the pose nearest the chair; the body twist translates
straight at it (base-frame velocity from the world offset rotated by -theta, at most ``v_max`` and
slowing to the goal) and turns towards the plan's heading there (P gain ``k_theta``). Before a twist
is issued, eq. 20 (``core.kinematics.state_transition``) predicts the pose ``horizon_s`` ahead;
if that pose is in collision on the costmap the twist is scaled down (halved until free or
zero). Wheel speeds for the twist come from the X-configuration IK (eq. 16,
``core.kinematics.inverse_kinematics``): :attr:`Command.wheel_speeds`.

Stop and avoid (seed paper 001, Sec. 4: "the robot stopped and generated an avoidance path when
the distance to an obstacle was 360 mm or less"): when the laser's nearest obstacle is within
``stop_distance_m`` of the footprint's front the follower stops (mode ``stop``) and watches the
obstacle for ``watch_s``: if its distance changes by more than ``moving_tol_m`` it is treated as
dynamic and the chair waits (``wait``) until it is gone (the paper's chair "stops for dynamic
obstacles ... and resumes motion once they are no longer detected"); otherwise it strafes
sideways (``avoid``: the mecanum base moves laterally without turning) away from the obstacle's
side until the laser corridor is clear plus ``avoid_margin_m``, after which the owner replans
(:attr:`Command.replan`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from core.kinematics import BodyTwist, MecanumGeometry, inverse_kinematics, state_transition
from core.robot import WHEELCHAIR, WHEELCHAIR_DIMS


@dataclass(frozen=True)
class FollowerParams:
    """Tracking and stop-rule parameters (SI).

    Attributes:
        lookahead_m: pure-pursuit look-ahead along the path.
        v_max: largest translation speed (m/s); w_max: largest yaw rate (rad/s).
        k_theta: heading gain (1/s).
        goal_slow_m: within this distance of the goal the speed ramps down linearly.
        horizon_s: eq. 20 prediction horizon of the collision check.
        stop_distance_m: the paper's 360 mm, from the footprint's front (footrest tip) to the obstacle.
        front_x_m: base-x of the footprint's front (models/wheelchair: 0.55 m).
        watch_s: how long a stopped chair watches the obstacle before deciding static / dynamic.
        moving_tol_m: distance change over ``watch_s`` that marks the obstacle as dynamic.
        wait_max_s: a dynamic obstacle that stays longer than this is avoided like a static one.
        avoid_speed: lateral speed of the avoidance manoeuvre (m/s).
        avoid_margin_m: extra sideways travel after the corridor is clear.
        avoid_max_m: give up the manoeuvre (and replan) after this sideways travel.
        corridor_half_m: half-width of the chair's swept corridor (|y| in the base frame) that must
            be free of laser obstacles.
        slow_gap_m: below this costmap gap the speed is scaled down linearly (to 30 % at the stop distance).
    """

    lookahead_m: float = 0.6
    v_max: float = 0.8
    w_max: float = 0.6
    k_theta: float = 1.5
    goal_slow_m: float = 1.0
    horizon_s: float = 0.5
    stop_distance_m: float = 0.36
    front_x_m: float = WHEELCHAIR_DIMS.front_x_m
    watch_s: float = 0.4
    moving_tol_m: float = 0.10
    wait_max_s: float = 5.0
    avoid_speed: float = 0.3
    avoid_margin_m: float = 0.15
    avoid_max_m: float = 1.5
    corridor_half_m: float = 0.45
    slow_gap_m: float = 1.0


@dataclass(frozen=True)
class Command:
    """One follower output.

    Attributes:
        twist: body twist to send (base frame).
        wheel_speeds: (4,) rad/s for ``twist`` through the X-configuration IK (FL, FR, RL, RR).
        mode: "follow", "stop", "wait", "avoid" or "idle".
        replan: the owner should plan again now (after an avoidance, or when the path ran out).
        avoidance_started: this command is the first of a stop-and-avoid episode.
    """

    twist: BodyTwist
    wheel_speeds: np.ndarray
    mode: str
    replan: bool = False
    avoidance_started: bool = False


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@dataclass
class PathFollower:
    """Stateful follower (one per episode)."""

    params: FollowerParams = field(default_factory=FollowerParams)
    geometry: MecanumGeometry = WHEELCHAIR
    mode: str = "follow"
    _t_mode: float = 0.0
    _watch_d: float = math.nan
    _avoid_dir: float = 0.0
    _avoid_start: np.ndarray | None = None
    _clear_since: float = math.nan
    _watch_src: str = "laser"

    def _cmd(self, tw: BodyTwist, mode: str, **kw) -> Command:
        return Command(tw, inverse_kinematics(self.geometry, tw), mode, **kw)

    def _nearest_gap(self, obstacles) -> tuple[float, object]:
        """Gap (m) from the footprint's front to the nearest laser obstacle inside the corridor."""
        best, best_o = math.inf, None
        for o in obstacles or ():
            if o.y_max_m < -self.params.corridor_half_m or o.y_min_m > self.params.corridor_half_m:
                continue
            gap = o.distance_m - self.params.front_x_m
            if gap < best:
                best, best_o = gap, o
        return best, best_o

    def track(self, pose: np.ndarray, path: np.ndarray, goal_xy, collides=None) -> BodyTwist:
        """Pure-pursuit twist towards ``path`` ((N, 3) world poses) for the pose ``[x, y, theta]``."""
        p = self.params
        if path is None or len(path) == 0:
            return BodyTwist()
        d = np.hypot(path[:, 0] - pose[0], path[:, 1] - pose[1])
        i = int(np.argmin(d))
        seg = np.r_[0.0, np.cumsum(np.hypot(*np.diff(path[i:, :2], axis=0).T))] if len(path) - i > 1 else np.zeros(1)
        j = i + int(np.searchsorted(seg, p.lookahead_m))
        j = min(j, len(path) - 1)
        target = path[j]
        off = target[:2] - pose[:2]
        c, s = math.cos(pose[2]), math.sin(pose[2])
        v_base = np.array([c * off[0] + s * off[1], -s * off[0] + c * off[1]])
        dist_goal = math.hypot(goal_xy[0] - pose[0], goal_xy[1] - pose[1])
        speed = p.v_max * min(1.0, max(dist_goal / p.goal_slow_m, 0.25))
        n = float(np.linalg.norm(v_base))
        v = v_base / n * min(speed, n / 0.3 if n < 0.3 else speed) if n > 1e-9 else np.zeros(2)
        wz = float(np.clip(p.k_theta * _wrap(float(target[2]) - float(pose[2])), -p.w_max, p.w_max))
        tw = np.array([v[0], v[1], wz])
        if collides is not None:
            for _ in range(4):
                if not collides(state_transition(pose, tw, p.horizon_s)):
                    break
                tw = tw * 0.5
            else:
                tw = np.zeros(3)
        return BodyTwist.from_array(tw)

    def command(self, t: float, pose: np.ndarray, path: np.ndarray | None, goal_xy, obstacles=None,
                collides=None, near_gap_m: float = math.inf) -> Command:
        """The twist for sim time ``t`` (s), estimated ``pose``, current ``path`` and laser obstacles.

        Args:
            t: time in s.
            pose: (3,) estimated world pose ``[x, y, theta]``.
            path: (N, 3) plan poses, or None.
            goal_xy: (2,) goal.
            obstacles: the laser's obstacles (``ObstacleMeasurement.obstacles``, base frame), or None
                when no new laser frame arrived (the last decision stands).
            collides: optional predicate on a world pose (3,) for the eq. 20 look-ahead check.
            near_gap_m: free travel (m) of the footprint towards the direction of travel before it
                meets a costmap obstacle (all sensors; a collision monitor,
                :meth:`planner.costmap.Costmap.gap_along`): within ``stop_distance_m`` it stops the
                chair like the laser rule, below ``slow_gap_m`` it scales speed down.
        """
        p = self.params
        gap, nearest = self._nearest_gap(obstacles) if obstacles is not None else (math.nan, None)
        if self.mode == "follow":
            if gap <= p.stop_distance_m or near_gap_m <= p.stop_distance_m:
                self.mode, self._t_mode = "stop", t
                self._watch_d = gap if gap <= p.stop_distance_m else near_gap_m
                self._watch_src = "laser" if gap <= p.stop_distance_m else "map"
                centre_y = 0.5 * (nearest.y_min_m + nearest.y_max_m) if self._watch_src == "laser" else 0.0
                self._avoid_dir = -1.0 if centre_y > 0 else 1.0  # strafe away from its side
                return self._cmd(BodyTwist(), "stop", avoidance_started=True)
            if path is None or len(path) == 0:
                return self._cmd(BodyTwist(), "idle", replan=True)
            tw = self.track(pose, path, goal_xy, collides)
            if near_gap_m < p.slow_gap_m:
                k = max((near_gap_m - p.stop_distance_m) / (p.slow_gap_m - p.stop_distance_m), 0.3)
                tw = BodyTwist(tw.vx * k, tw.vy * k, tw.wz)
            return self._cmd(tw, "follow")
        if self.mode == "stop":
            now = gap if self._watch_src == "laser" else near_gap_m
            if (obstacles is not None or self._watch_src == "map") and abs(now - self._watch_d) > p.moving_tol_m:
                self.mode, self._t_mode = "wait", t
            elif t - self._t_mode >= p.watch_s:
                self.mode, self._t_mode, self._avoid_start = "avoid", t, pose[:2].copy()
                self._clear_since = math.nan
            return self._cmd(BodyTwist(), "stop")
        if self.mode == "wait":
            if obstacles is not None and not gap <= p.stop_distance_m + 0.1 and near_gap_m > p.stop_distance_m + 0.1:
                self.mode = "follow"
                return self._cmd(BodyTwist(), "wait", replan=True)
            if t - self._t_mode > p.wait_max_s:
                self.mode, self._t_mode, self._avoid_start = "avoid", t, pose[:2].copy()
                self._clear_since = math.nan
            return self._cmd(BodyTwist(), "wait")
        # avoid: strafe until the corridor is clear, then a margin, then replan
        moved = float(np.linalg.norm(pose[:2] - self._avoid_start))
        if obstacles is not None or self._watch_src == "map":
            if math.isinf(gap) and near_gap_m > p.stop_distance_m and math.isnan(self._clear_since):
                self._clear_since = moved
        done = (not math.isnan(self._clear_since) and moved - self._clear_since >= p.avoid_margin_m) \
            or moved >= p.avoid_max_m
        if done:
            self.mode = "follow"
            return self._cmd(BodyTwist(), "avoid", replan=True)
        tw = BodyTwist(0.0, self._avoid_dir * p.avoid_speed, 0.0)
        if collides is not None and collides(state_transition(pose, tw.as_array(), p.horizon_s)):
            self._avoid_dir = -self._avoid_dir  # blocked on this side: try the other
            tw = BodyTwist(0.0, self._avoid_dir * p.avoid_speed, 0.0)
        return self._cmd(tw, "avoid")
