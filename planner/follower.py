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

Moving obstacles (beyond the paper's rule, issue 14): the owner passes the tracked movers
(:mod:`planner.tracker`: position, constant-velocity estimate, radius). Each command's twist is
rolled out ``dyn_horizon_s`` ahead with eq. 20 against the movers' predicted positions; when the
footprint would come within ``dyn_margin_m`` of one, the chair *yields* (stops and waits, mode
``yield``) if standing still is safe, or *evades* (mode ``evade``: the candidate twist among
reverse, strafe and diagonal moves that keeps the largest predicted clearance and does not hit the
costmap) when the mover is coming at it. It resumes once the follow twist is clear by
``dyn_margin_m + dyn_hysteresis_m``. A stop-rule stop in front of a tracked mover waits up to
``wait_dynamic_s`` (a person standing in the route) before it is avoided like a static obstacle.

Keep walkers in view (opt-in, ``FollowerParams.gaze``; issue 14, fig16 trial 2 of 3ec33c8): the cameras and the laser look forward
only (depth camera about +-29 deg), so a person the tracker lost beside the route is *held* where
it was last seen (:mod:`planner.tracker`), with no velocity, and when it walks again nothing sees
it come (trial 2: it walked into the chair's right side). The owner passes the walkers
(``watch``: tracked or held people and robots seen crossing the site); while one lies within
``look_m`` of the footprint, the heading target is turned just far enough that it stays within
``look_half_fov_rad`` of the heading (the mecanum base translates along the plan whatever its
heading), at most ``gaze_speed`` while the heading is off the plan's; a yielding chair turns in
place towards it. The tracker then sees a walker start to move, with a velocity, and the
yield / evade rules above apply.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import math

import numpy as np

from core.kinematics import BodyTwist, MecanumGeometry, inverse_kinematics, state_transition
from core.robot import WHEELCHAIR, WHEELCHAIR_DIMS
from planner.movers import MoverChecks, _wrap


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
        rear_x_m, half_width_m: the rest of the footprint rectangle (models/wheelchair, wheels included).
        dyn_horizon_s, dyn_dt_s: rollout horizon and step of the moving-obstacle check.
        dyn_margin_m: smallest predicted gap between the footprint and a mover that is accepted.
        dyn_hysteresis_m: extra gap needed to resume after a yield or an evasion.
        evade_speed: speed of the evasion candidates (m/s; 16 directions, then the same at ``v_max``).
        wait_dynamic_s: longest wait in front of a tracked mover before avoiding it as static.
        standing_horizon_s, standing_margin_m: the same check against standing movers (beside
            the chair, where the forward stop rule does not look).
        blocked_s: a follow twist zeroed by the eq. 20 check this long turns into a stop-rule stop.
        idle_s: no plan this long starts a sideways avoidance (then a replan).
        near_blob_m, near_blob_speed: within ``near_blob_m`` of any tracked small object (a
            person or robot standing beside the route may start to move where no sensor looks:
            the cameras and the laser look forward only) the translation speed is capped at
            ``near_blob_speed``.
        gaze: keep walkers in view (module docstring); off by default: on fig16's three trials
            with it (and ``evade_fast``, commit 79347ff) 0/3 reached the goal against 1/3 without
            (docs/closed_loop.md, round 5).
        evade_fast: evasion candidates in 16 directions at ``evade_speed`` and at ``v_max``, and
            a chair already on lethal cells may take a candidate the costmap vetoes when no
            other helps; off: round 4's 8 directions at ``evade_speed`` (the default, as ``gaze``).
        look_m, look_half_fov_rad, gaze_speed: keep walkers in view (module docstring): a walker
            within ``look_m`` (gap to the footprint) is kept within ``look_half_fov_rad`` of the
            heading (the depth camera's half field of view is 28.9 deg: fovy 45 deg at 4:3; 20 deg
            keeps a person's width inside it); translation at most ``gaze_speed`` meanwhile.
        gaze_turn_max_rad, gaze_bearing_max_rad: the gaze turns the heading at most
            ``gaze_turn_max_rad`` (46 deg) off the plan's (the laser and the cameras must still see
            where the chair goes), and only for walkers within ``gaze_bearing_max_rad`` (109 deg) of
            the plan's heading (one behind the chair cannot be watched while driving on).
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
    rear_x_m: float = WHEELCHAIR_DIMS.rear_x_m
    half_width_m: float = max(WHEELCHAIR_DIMS.half_width_m, WHEELCHAIR.half_track + 0.05)
    dyn_horizon_s: float = 3.0
    dyn_dt_s: float = 0.25
    dyn_margin_m: float = 0.40
    dyn_hysteresis_m: float = 0.15
    evade_speed: float = 0.4
    wait_dynamic_s: float = 15.0
    standing_horizon_s: float = 0.5
    standing_margin_m: float = 0.15
    blocked_s: float = 0.5
    idle_s: float = 1.5
    near_blob_m: float = 1.0
    near_blob_speed: float = 0.4
    gaze: bool = False
    evade_fast: bool = False
    look_m: float = 2.5
    look_half_fov_rad: float = 0.35
    gaze_speed: float = 0.4
    gaze_turn_max_rad: float = 0.8
    gaze_bearing_max_rad: float = 1.9


@dataclass(frozen=True)
class Command:
    """One follower output.

    Attributes:
        twist: body twist to send (base frame).
        wheel_speeds: (4,) rad/s for ``twist`` through the X-configuration IK (FL, FR, RL, RR).
        mode: "follow", "stop", "wait", "avoid", "yield", "evade" or "idle".
        replan: the owner should plan again now (after an avoidance, or when the path ran out).
        avoidance_started: this command is the first of a stop-and-avoid episode.
        min_mover_gap_m: predicted smallest gap (m) to a tracked mover over the horizon for the
            issued twist (inf without movers).
    """

    twist: BodyTwist
    wheel_speeds: np.ndarray
    mode: str
    replan: bool = False
    avoidance_started: bool = False
    min_mover_gap_m: float = math.inf


def _moving(movers) -> list:
    return [m for m in movers or () if np.any(np.asarray(m[1]) != 0)]


@dataclass
class PathFollower(MoverChecks):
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
    _wait_max: float = math.nan
    _blocked_since: float = math.nan
    _idle_since: float = math.nan
    _watch: list = field(default_factory=list)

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
        seg = (np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(path[i:, :2], axis=0).T)))) if len(path) - i > 1
               else np.zeros(1))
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
        heading, gazing = self._gaze(pose, float(target[2]))
        if gazing and np.linalg.norm(v) > p.gaze_speed:  # the cameras do not look along the travel
            v = v * p.gaze_speed / np.linalg.norm(v)
        wz = float(np.clip(p.k_theta * _wrap(heading - float(pose[2])), -p.w_max, p.w_max))
        tw = np.array([v[0], v[1], wz])
        if collides is not None:
            for _ in range(4):
                if not collides(state_transition(pose, tw, p.horizon_s)):
                    break
                tw = tw * 0.5
            else:
                tw = np.zeros(3)
        return BodyTwist.from_array(tw)

    def _dynamic(self, t, pose, path, goal_xy, collides, movers) -> Command | None:
        """Yield / evade / resume decisions for tracked movers; None when they do not apply."""
        p = self.params
        if self.mode in ("yield", "evade"):
            tw = self.track(pose, path, goal_xy, collides).as_array() if path is not None and len(path) else np.zeros(3)
            gap = self.mover_gap(pose, tw, _moving(movers))
            if path is not None and len(path) and gap >= p.dyn_margin_m + p.dyn_hysteresis_m:
                self.mode = "follow"
                return self._cmd(BodyTwist(), "yield", replan=True, min_mover_gap_m=gap)
            ev, g = self._evasion(pose, movers, collides)
            self.mode = "evade" if np.any(ev) else "yield"
            if self.mode == "yield":  # standing: turn towards a walker out of view (module docstring)
                heading, gazing = self._gaze(pose, float(pose[2]))
                turn = np.array([0.0, 0.0, float(np.clip(p.k_theta * _wrap(heading - float(pose[2])), -p.w_max, p.w_max))])
                if gazing and (collides is None or not collides(state_transition(pose, turn, p.horizon_s))) \
                        and self.mover_gap(pose, turn, movers) >= p.dyn_margin_m:
                    ev = turn
            return self._cmd(BodyTwist.from_array(ev), self.mode, min_mover_gap_m=g)
        if not movers:
            return None
        if self.mode in ("stop", "wait", "avoid"):
            held = BodyTwist(0.0, self._avoid_dir * p.avoid_speed, 0.0) if self.mode == "avoid" else BodyTwist()
            # standing still, only an approaching mover can close the gap; strafing, any can
            near = movers if self.mode == "avoid" else _moving(movers)
            if near and self.mover_gap(pose, held.as_array(), near) < p.dyn_margin_m:
                ev, g = self._evasion(pose, movers, collides)
                self.mode = "evade" if np.any(ev) else "yield"
                return self._cmd(BodyTwist.from_array(ev), self.mode, min_mover_gap_m=g)
        return None

    def command(self, t: float, pose: np.ndarray, path: np.ndarray | None, goal_xy, obstacles=None,
                collides=None, near_gap_m: float = math.inf, movers=None, blob_gap_m: float = math.inf,
                watch=None) -> Command:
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
            movers: tracked moving obstacles ``[(xy (2,), velocity (2,), radius m), ...]`` in the
                world frame at time ``t`` (:func:`planner.tracker.predicted_movers`), or None.
            blob_gap_m: gap (m) from the footprint to the nearest tracked small object, moving or
                not (below ``near_blob_m`` the speed is capped at ``near_blob_speed``).
            watch: walkers to keep in view ``[(xy (2,), radius m), ...]`` (world; tracked or held,
                module docstring); None keeps the last list.
        """
        p = self.params
        if watch is not None:
            self._watch = [(np.asarray(xy, dtype=np.float64), float(r)) for xy, r in watch]
        dyn = self._dynamic(t, pose, path, goal_xy, collides, movers)
        if dyn is not None:
            return dyn
        gap, nearest = self._nearest_gap(obstacles) if obstacles is not None else (math.nan, None)
        if self.mode == "follow":
            if gap <= p.stop_distance_m or near_gap_m <= p.stop_distance_m:
                self.mode, self._t_mode = "stop", t
                self._watch_d = gap if gap <= p.stop_distance_m else near_gap_m
                self._watch_src = "laser" if gap <= p.stop_distance_m else "map"
                centre_y = 0.5 * (nearest.y_min_m + nearest.y_max_m) if self._watch_src == "laser" else 0.0
                self._avoid_dir = -1.0 if centre_y > 0 else 1.0  # strafe away from its side
                near_mover = bool(movers) and self.mover_gap(pose, np.zeros(3), movers) <= p.stop_distance_m + 0.3
                self._wait_max = p.wait_dynamic_s if near_mover else p.wait_max_s
                if near_mover:  # a tracked mover stands in the route: wait for it (the paper's rule)
                    self.mode = "wait"
                return self._cmd(BodyTwist(), "stop", avoidance_started=True)
            if path is None or len(path) == 0:
                if math.isnan(self._idle_since):
                    self._idle_since = t
                if t - self._idle_since >= p.idle_s:  # no plan for a while: strafe clear and replan
                    self._idle_since = math.nan
                    self.mode, self._t_mode, self._avoid_start = "avoid", t, pose[:2].copy()
                    self._clear_since, self._watch_src = math.nan, "map"
                    self._avoid_dir = 1.0 if self._avoid_dir <= 0 else -1.0
                return self._cmd(BodyTwist(), "idle", replan=True)
            self._idle_since = math.nan
            tw = self.track(pose, path, goal_xy, collides)
            if not np.any(tw.as_array()) and np.any(self.track(pose, path, goal_xy).as_array()):
                if math.isnan(self._blocked_since):
                    self._blocked_since = t
                if t - self._blocked_since >= p.blocked_s:  # the look-ahead stays in collision: stop rule
                    self._blocked_since = math.nan
                    self.mode, self._t_mode, self._watch_src, self._watch_d = "stop", t, "map", near_gap_m
                    self._avoid_dir = 1.0
                    self._wait_max = p.wait_max_s
                    return self._cmd(BodyTwist(), "stop", avoidance_started=True)
            else:
                self._blocked_since = math.nan
            if near_gap_m < p.slow_gap_m:
                k = max((near_gap_m - p.stop_distance_m) / (p.slow_gap_m - p.stop_distance_m), 0.3)
                tw = BodyTwist(tw.vx * k, tw.vy * k, tw.wz)
            v = math.hypot(tw.vx, tw.vy)
            if blob_gap_m < p.near_blob_m and v > p.near_blob_speed:
                tw = BodyTwist(tw.vx * p.near_blob_speed / v, tw.vy * p.near_blob_speed / v, tw.wz)
            if movers:  # standing movers: mostly the stop rule's (stop at 360 mm, wait); beside the chair, here
                g = self.mover_gap(pose, tw.as_array(), _moving(movers))
                standing = [m for m in movers if not np.any(np.asarray(m[1]) != 0)]
                g_st = self.mover_gap(pose, tw.as_array(), standing, p.standing_horizon_s)
                if g < p.dyn_margin_m or g_st < p.standing_margin_m:
                    ev, g2 = self._evasion(pose, movers, collides)
                    self.mode = "evade" if np.any(ev) else "yield"
                    self._t_mode = t
                    return self._cmd(BodyTwist.from_array(ev), self.mode, avoidance_started=True, min_mover_gap_m=g2)
                return self._cmd(tw, "follow", min_mover_gap_m=g)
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
            wait_max = p.wait_max_s if math.isnan(self._wait_max) else self._wait_max
            if t - self._t_mode > wait_max:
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
