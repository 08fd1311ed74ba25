"""One closed-loop episode: env observations -> perception -> costmap -> A* -> follower -> twist.

The loop is the only place where the layers meet (sim does not import planner or perception):

* every new laser image: stripe extraction (GREEN_532), exact triangulation on the calibrated laser
  plane, obstacle measurement (perception.laser); obstacles become lethal boxes, lit floor
  becomes free; the nearest obstacle drives the 360 mm stop rule (planner.follower);
* every new depth frame: the ramp detector (perception.detect_ramps, corrected parameters); its
  cleared cloud marks obstacles (points > 5 cm above the floor) and free floor, non-traversable
  inclines become lethal;
* the rolling costmap (20 m x 20 m at 5 cm, centred on the chair) is inflated, A* replans when the
  path is blocked, when the follower asks, or once a second; the follower issues the twist.

Poses come from the env's ``pose`` observation (noisy localisation stand-in) and the calibrated
camera poses; truth is read from the env for scoring only (collisions, clearance, path length,
the moment an obstacle enters the 360 mm range).
"""

from __future__ import annotations

from dataclasses import replace
import math
import time

import numpy as np

from benchmarks.course.response import ResponseLog
from core.frame import Frame
from core.robot import WHEELCHAIR_DIMS
from core.seeding import seed_sequence
from perception import RampParams, detect_ramps
from perception.laser import GREEN_532, Plane, extract_stripe, measure_obstacles, triangulate
from planner.astar import AStarParams, AStarPlanner, Footprint
from planner.costmap import Costmap, CostmapParams
from planner.follower import FollowerParams, PathFollower
from planner.monitor import footprint_hits, swept_gap
from planner.tracker import ObstacleTracker, TrackerParams, blobs_from_points, clearance_to_rect, predicted_movers
from scenarios.course import Course
from sim.env import EnvConfig, load
from sim.laser import sheet_plane

#: Collision rectangle used for truth clearance (no padding): models/wheelchair boxes and wheels.
TRUTH_FOOTPRINT = Footprint.from_dims(WHEELCHAIR_DIMS, padding_m=0.0)
#: The follower's eq. 20 look-ahead check: the chair's rectangle at its exact heading plus 5 cm
#: (the localisation noise, N(0, 2 cm), and half a cell); the planner pads by 10 cm for its 45 deg heading bins.
MONITOR_FOOTPRINT = Footprint.from_dims(WHEELCHAIR_DIMS, padding_m=0.05)


def planar_T(pose) -> np.ndarray:
    """4x4 world pose of the base from a planar ``[x, y, theta]`` (flat ground)."""
    x, y, th = (float(v) for v in pose[:3])
    c, s = math.cos(th), math.sin(th)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = (x, y)
    return T


_UNIT_RECT = {}


def _rect_points(centre, half, yaw, n: int = 12) -> np.ndarray:
    """(4n, 2) points on the boundary of a rotated rectangle."""
    key = (n, float(half[0]), float(half[1]))
    P = _UNIT_RECT.get(key)
    if P is None:  # the boundary pattern of this size, built once (np.r_ / np.c_ cost more than the rest)
        u = np.linspace(-1, 1, n, endpoint=False)
        hx, hy = half
        P = np.concatenate([np.stack([u * hx, np.full(n, hy)], 1), np.stack([np.full(n, hx), -u * hy], 1),
                            np.stack([-u * hx, np.full(n, -hy)], 1), np.stack([np.full(n, -hx), u * hy], 1)])
        _UNIT_RECT[key] = P
    c, s = math.cos(yaw), math.sin(yaw)
    return P @ np.array([[c, s], [-s, c]]) + np.asarray(centre)


def obstacle_outlines(env, t: float, stairs: bool = True) -> list[np.ndarray]:
    """World boundary points (N, 2) of every static prop, the stair block (when ``stairs``) and each
    mover at time t."""
    sc = env.scene
    out = [_rect_points(c, h, y) for c, h, y in sc.obstacle_boxes]
    st = env.course.stairs
    if st is not None and stairs:
        ax = np.array([math.cos(st.yaw_rad), math.sin(st.yaw_rad)])
        c = np.array([st.x_m, st.y_m]) + ax * st.length_m / 2
        out.append(_rect_points(c, (st.length_m / 2, st.width_m / 2), st.yaw_rad))
    for m in sc.movers:
        x, y, yaw = m.path.pose(t)
        out.append(_rect_points((x, y), MOVER_HALF[m.kind], yaw))
    return out


#: Horizontal half sizes (m, along / across the heading) of the movers' geoms (sim/course_scene.py):
#: the person's torso box (0.12 x 0.2; legs at +-0.1 m, 0.06 m radius, lie inside it), the small
#: robot's chassis (0.15 m radius) with its wheels (to 0.17 m across).
MOVER_HALF = {"human": (0.12, 0.20), "two_wheel_robot": (0.15, 0.17)}


def outline_names(env) -> list[str]:
    """Names of :func:`obstacle_outlines`' entries (``stairs=False``), for the clearance log."""
    return [f"obstacle{k}" for k in range(len(env.scene.obstacle_boxes))] + [m.kind for m in env.scene.movers]


def truth_gaps(env, t: float, corridor_half_m: float) -> tuple[float, float, int]:
    """(clearance, front gap, index of the nearest outline) in m from the true pose: clearance =
    smallest distance from the footprint rectangle (wheels included, no padding) to any obstacle
    or mover outline point (2-D; the movers' horizontal geom outlines, :data:`MOVER_HALF`; the stair block is
    left out because a 2-D outline cannot tell a 6 cm step edge the footrest passes over from a
    contact; stair contacts are counted as collisions by the physics);
    front gap = distance ahead of the footprint's front to the nearest outline point inside the
    corridor |y| <= corridor_half_m (inf when none)."""
    pose = env.true_pose()
    fp = TRUTH_FOOTPRINT
    c, s = math.cos(pose[2]), math.sin(pose[2])
    outlines = obstacle_outlines(env, t, stairs=False)
    if not outlines:
        return math.inf, math.inf, -1
    # all outlines at once (one pass instead of one per outline: same values)
    P = np.concatenate(outlines)
    owner = np.repeat(np.arange(len(outlines)), [len(o) for o in outlines])
    d = P - pose[:2]
    xb, yb = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    dx = np.maximum(np.maximum(fp.rear_m - xb, xb - fp.front_m), 0.0)
    dy = np.maximum(np.abs(yb) - fp.half_width_m, 0.0)
    dist = np.hypot(dx, dy)
    k = int(np.argmin(dist))
    clear, near = float(dist[k]), int(owner[k])
    ahead = (xb > fp.front_m) & (np.abs(yb) <= corridor_half_m)
    front = float(np.min(xb[ahead] - fp.front_m)) if ahead.any() else math.inf
    return clear, front, near


def shortest_path_m(course: Course, env) -> float:
    """Geodesic length from the start to the goal circle for the footprint on the true static map
    (A*, no penalties; the lattice path minus the goal tolerance)."""
    x0, y0, x1, y1 = course.extent_m
    cm = Costmap(CostmapParams(width_m=x1 - x0, height_m=y1 - y0), (x0, y0))
    for P in obstacle_outlines(env, 0.0)[:len(env.scene.obstacle_boxes) + (course.stairs is not None)]:
        cm.fill_polygon(P, lethal=True)
    cm.inflate()
    plan = AStarPlanner(AStarParams(alpha=0.0, cost_weight=0.0, lateral_weight=0.0),
                        Footprint.from_dims(WHEELCHAIR_DIMS, 0.0)).plan(cm, np.r_[course.start[:2], course.start_yaw_rad],
                                                                        course.goal)
    length = plan.length_m if plan.found else course.straight_line_m
    return max(length - course.goal_tolerance_m, 0.0)  # the episode ends on entering the goal circle


def collision_kind(course: Course, geom_name: str) -> str:
    """What a collision partner geom is: "human", "two_wheel_robot", "obstacle", "stairs", "other"
    or "" (no collision)."""
    if not geom_name:
        return ""
    if geom_name.startswith("mover"):
        k = int(geom_name[5:].split("_")[0])
        return course.movers[k].kind
    for prefix, kind in (("stairs", "stairs"), ("obstacle", "obstacle")):
        if geom_name.startswith(prefix):
            return kind
    return "other"


class Perception:
    """The perception stack of the loop (laser obstacles, ramp detector) with its timings."""

    def __init__(self, env):
        self.T_base_laser = env.T_base_camera("laser")
        self.T_base_depth = env.T_base_camera("depth")
        T_cam_em = np.linalg.inv(self.T_base_laser) @ env.rig.laser.T_base_emitter
        o, n = sheet_plane(T_cam_em)
        off = float(n @ o)
        self.plane = Plane(n if off >= 0 else -n, abs(off))
        self.laser_intr = env.rig.intrinsics
        self.depth_intr = env._depth_cam.intrinsics
        self.ramp_params = RampParams.default()

    def laser(self, img: np.ndarray):
        """(ObstacleMeasurement, lit floor points (N, 2) base frame)."""
        prof = extract_stripe(img, GREEN_532, expected_size=(self.laser_intr.width, self.laser_intr.height))
        pts = triangulate(prof, self.laser_intr, self.plane, max_range=5.0)
        meas = measure_obstacles(pts, self.T_base_laser)
        if not pts.ok:
            return meas, np.zeros((0, 2))
        P = pts.points @ self.T_base_laser[:3, :3].T + self.T_base_laser[:3, 3]
        floor = (P[:, 2] <= 0.012) & (P[:, 0] > 0)
        return meas, P[floor, :2]

    def depth(self, depth: np.ndarray, T_world_cam: np.ndarray, t: float):
        return detect_ramps(Frame(depth=depth, intrinsics=self.depth_intr, T_world_cam=T_world_cam, timestamp=t),
                            self.ramp_params)


def obstacle_points_world(result, T_world_cam: np.ndarray, params: CostmapParams, max_range_m: float = 7.0) -> np.ndarray:
    """(N, 2) world x, y of the ramp detector's cleared-cloud points that stand between the
    costmap's obstacle heights above the floor and within ``max_range_m`` of the camera."""
    P = np.asarray(result.cleared_points, dtype=np.float64).reshape(-1, 3)
    if len(P) == 0:
        return np.zeros((0, 2))
    P = P[P[:, 2] <= max_range_m]
    W = P @ T_world_cam[:3, :3].T + T_world_cam[:3, 3]
    keep = (W[:, 2] > params.obstacle_min_height_m) & (W[:, 2] <= params.obstacle_max_height_m)
    return W[keep, :2]


def _free_goal(planner: AStarPlanner, cm: Costmap, goal: np.ndarray) -> np.ndarray:
    free = ~planner.blocked(cm).all(axis=0)
    g = cm.world_to_cell(goal)[0]
    if cm.inside(g)[0] and free[g[0], g[1]]:
        return goal
    cells = np.argwhere(free)
    if len(cells) == 0:
        return goal
    k = int(np.argmin(np.hypot(cells[:, 0] - g[0], cells[:, 1] - g[1])))
    return cm.cell_to_world(cells[k:k + 1])[0]


def run_course_episode(course: Course, run_seed: int, trial: int, *, config: EnvConfig | None = None,
                       astar: AStarParams | None = None, follower: FollowerParams | None = None,
                       max_wall_s: float | None = None, record_trajectory: bool = False,
                       tracker_params: TrackerParams | None = None, env_wrapper=None) -> dict:
    """Run ``course`` closed-loop once and score it (one row of plain scalars).

    Args:
        course: the course.
        run_seed: the run's seed; trial: trial index (the env seed is derived from both).
        config: env rates and resolutions; astar, follower: planner parameters.
        max_wall_s: stop (success False, ``end`` = "wall_limit") after this much wall time.
        record_trajectory: add ``trajectory`` (list of (t, x, y, theta, mode, true clearance m,
            nearest obstacle, tracked movers, predicted mover gap m, monitor gap m (the outline swept
            along the follow twist), ((x, y, held) of each tracked mover))) to the row.
        tracker_params: moving-obstacle tracker parameters (planner.tracker).
        env_wrapper: called on the environment once made (a recorder); it must pass steps through unchanged.

    Returns:
        A dict: course, trial, seed, success, end, course_time_s, collisions, min_clearance_m,
        path_length_m, shortest_m, spl, stops, the response columns of
        :class:`benchmarks.course.response.ResponseLog` (response_s / _compute_ms / _total_ms /
        n_response_events: the obstacle entering 360 mm -> the first avoidance command;
        n_entries_unanswered; detect_cmd_sim_ms / _compute_ms / _total_ms / n_detect_events:
        triggering sensor frame -> every avoidance command; detect_front_m_median,
        detect_clear_m_median), proc_ms_mean / proc_ms_p95 (perception per
        laser frame), ramp_ms_mean (ramp detector per depth frame), plan_ms_mean/max, replans,
        sim_s, wall_s, realtime_factor, stair_steps_climbed / stair_steps_total.
    """
    seed = int(seed_sequence(run_seed, course.id, trial).generate_state(1)[0] % (2**31))
    env = load(course, seed=seed, config=config or EnvConfig())
    if env_wrapper is not None:  # e.g. benchmarks.rosio.course_export's recorder; it must not change the episode
        env = env_wrapper(env)
    ts = env.reset()
    perc = Perception(env)
    fp = FollowerParams() if follower is None else follower
    pf = PathFollower(fp)
    planner = AStarPlanner(astar or AStarParams(max_expansions=150_000), Footprint.from_dims(WHEELCHAIR_DIMS, padding_m=0.10))
    cm = Costmap(CostmapParams())
    tracker = ObstacleTracker(tracker_params or TrackerParams())
    no_exempt: set[int] = set()  # movers the chair stopped waiting for: planned around from then on
    painted: set[int] = set()  # held movers whose last-seen disc was marked lethal
    names = outline_names(env)
    goal = np.array(course.goal, dtype=np.float64)
    plan, last_plan_t = None, -math.inf
    inflated_version = -1
    last_laser_t, last_depth_t = -1.0, -1.0
    proc, ramp_ms, plan_ms = [], [], []
    resp = ResponseLog(range_m=fp.stop_distance_m)
    min_clear, path_len, stops = math.inf, 0.0, 0
    prev_xy = env.true_pose()[:2]
    traj = []
    wall0 = time.perf_counter()
    env_wall = 0.0
    end = "running"
    while True:
        obs = ts.observation
        t = float(obs["time"])
        t_dec = time.perf_counter()
        pose = np.asarray(obs["pose"], dtype=np.float64)
        T_wb = planar_T(pose)
        cm.roll_to(pose[:2])
        cm.now = t
        obstacles = None
        if float(obs["laser_time"]) > last_laser_t:
            last_laser_t = float(obs["laser_time"])
            t0 = time.perf_counter()
            meas, floor = perc.laser(obs["laser_image"])
            cm.update_laser_obstacles(meas, T_wb, floor)
            obstacles = meas.obstacles if meas.ok else ()
            proc.append(1e3 * (time.perf_counter() - t0))
        if float(obs["depth_time"]) > last_depth_t:
            last_depth_t = float(obs["depth_time"])
            t0 = time.perf_counter()
            res = perc.depth(obs["depth"], T_wb @ perc.T_base_depth, t)
            blobs = blobs_from_points(obstacle_points_world(res, T_wb @ perc.T_base_depth, cm.params), tracker.params)
            T_bw = np.linalg.inv(T_wb)
            blobs = [replace(b, moved_in=cm.seen_free_fraction(b.points_xy, t - 0.5, t - 30.0) >= 0.3,
                             xy_sensor=T_bw[:2, :2] @ b.xy + T_bw[:2, 3]) for b in blobs]
            cm.update_ramp_cloud(res, T_wb @ perc.T_base_depth)
            tracker.update(t, blobs)
            # a mover lost from view stands where it was last seen until that place is seen free again
            gone = []
            for tr in tracker.held_tracks():
                disc = cm.disc_mask([tr.xy], [tr.radius_m])
                if tr.id not in painted:
                    cm.fill_disc([tr.xy], [tr.radius_m])
                    painted.add(tr.id)
                elif disc.any() and np.mean(cm.free_t[disc] > tr.t_last) >= 0.5:
                    gone.append(tr.id)
            tracker.release(gone)
            ramp_ms.append(1e3 * (time.perf_counter() - t0))
            # clear where a walker was and has left (only walkers: a drifting fragment of a large
            # structure, such as the stair block's edges, would erase the structure it belongs to)
            for tr in [d for d in tracker.dynamic_tracks(t) if d.walker(tracker.params)]:
                old = np.array([h[1:] for h in tr.history if t - 2.4 <= h[0] <= t - 0.4])  # round 2: 12 frames at 5 Hz
                if len(old):
                    old = old[np.linalg.norm(old - tr.xy, axis=1) > tr.radius_m + 0.35]
                    if len(old):
                        cm.clear_disc(old, np.full(len(old), tr.radius_m + 0.1))
        dyn = tracker.dynamic_tracks(t)
        movers = predicted_movers(dyn, t, tracker.params.moving_speed, tracker.params.unseen_pad_m,
                                  tracker.params.predict_min_travel_m)
        # Standing dynamic tracks are exempt from the planner's lethal mask (the chair waits for a
        # person in its way, as the paper does); walking ones are planned around like the rest.
        # Only walkers (seen crossing >= 1.5 m) are exempt: a fragment of a large structure (the
        # stair block's edges) whose centroid drifted is never planned through.
        ex = [(m[0], m[2] + 0.40) for tr, m in zip(dyn, movers)
              if tr.id not in no_exempt and not tr.held and tr.walker(tracker.params) and not np.any(m[1])]
        cm.set_exempt(cm.disc_mask([e[0] for e in ex], [e[1] for e in ex]) if ex else np.zeros_like(cm.exempt))
        if cm.version != inflated_version:  # nothing observed changed: the inflation is still valid
            cm.inflate()
            inflated_version = cm.version
        local_goal = goal
        rel = goal - pose[:2]
        if np.linalg.norm(rel) > 9.0:
            local_goal = pose[:2] + rel / np.linalg.norm(rel) * 9.0
        need = plan is None or not plan.found or t - last_plan_t >= 1.0 or planner.path_blocked(cm, plan)
        # plan while following, and while yielding without a plan: the follower resumes from a yield
        # only onto a path (fig16 trial 1 of bca7a6d stood 34 s in a yield with no plan to resume on)
        if need and (pf.mode == "follow" or (pf.mode == "yield" and (plan is None or not plan.found))):
            t0 = time.perf_counter()
            plan = planner.plan(cm, pose, _free_goal(planner, cm, local_goal))
            if plan.reason == "start_in_collision":  # clear the footprint (nav2's clear-around-robot)
                cm.mark_box_base(T_wb, TRUTH_FOOTPRINT.rear_m, TRUTH_FOOTPRINT.front_m, -TRUTH_FOOTPRINT.half_width_m,
                                 TRUTH_FOOTPRINT.half_width_m, lethal=False)
                cm.inflate()
                plan = planner.plan(cm, pose, _free_goal(planner, cm, local_goal))
            plan_ms.append(1e3 * (time.perf_counter() - t0))
            last_plan_t = t
        def collides(p):  # the whole rectangle at the exact heading, every lethal cell (movers included)
            return footprint_hits(cm, p, MONITOR_FOOTPRINT)

        path = plan.poses if plan is not None and plan.found else None
        # collision monitor / 360 mm rule on the costmap (all sensors): the chair's whole outline swept
        # along the twist the follower would issue now (turning swings the corners out)
        tw_next = pf.track(pose, path, goal).as_array() if path is not None and len(path) > 1 else np.zeros(3)
        near_gap = swept_gap(cm, pose, tw_next, TRUTH_FOOTPRINT) if np.any(tw_next) else math.inf
        t_truth = time.perf_counter()  # truth scoring is not part of the decision latency
        clear, front, near_i = truth_gaps(env, t, fp.corridor_half_m)
        min_clear = min(min_clear, clear)
        resp.observe(t, front, pf.mode == "follow")  # the obstacle entered the 360 mm range at (or before) now
        t_dec += time.perf_counter() - t_truth
        mode_before = pf.mode
        live = [tr for tr in tracker.tracks if tr.held or t - tr.t_last <= tracker.params.coast_s]
        blob_gap = (float(clearance_to_rect(pose, fp.front_x_m, fp.rear_x_m, fp.half_width_m,
                                            np.array([tr.predict(t) if tr.dynamic else tr.xy for tr in live]),
                                            np.array([tr.radius_m for tr in live])).min()) if live else math.inf)
        watch = [(m[0], m[2]) for tr, m in zip(dyn, movers) if tr.walker(tracker.params)]  # keep people in view
        cmd = pf.command(t, pose, path, goal, obstacles, collides, near_gap_m=near_gap, movers=movers,
                         blob_gap_m=blob_gap, watch=watch)
        if mode_before == "wait" and pf.mode == "avoid":  # waited long enough: plan around these movers
            no_exempt |= {tr.id for tr, m in zip(dyn, movers) if np.linalg.norm(m[0] - pose[:2]) < 2.0}
        if cmd.replan:
            plan = None
        decision_ms = 1e3 * (time.perf_counter() - t_dec)
        stops += int(cmd.avoidance_started)
        # the sensor frame the triggering decision used: laser stop rule -> laser, movers -> depth
        frame_t = (last_laser_t if cmd.mode in ("stop", "wait") and pf._watch_src == "laser" else
                   last_depth_t if cmd.mode in ("yield", "evade") else max(last_laser_t, last_depth_t))
        resp.command(t, cmd.avoidance_started, decision_ms, frame_t, front, clear)
        if record_trajectory:
            tp = env.true_pose()
            traj.append((t, float(tp[0]), float(tp[1]), float(tp[2]), cmd.mode, clear,
                         names[near_i] if near_i >= 0 else "", len(movers), cmd.min_mover_gap_m, near_gap,
                         tuple((round(float(m[0][0]), 2), round(float(m[0][1]), 2), bool(tr.held)) for tr, m in zip(dyn, movers))))
        t_env = time.perf_counter()
        ts = env.step(cmd.twist.as_array())
        env_wall += time.perf_counter() - t_env
        xy = env.true_pose()[:2]
        path_len += float(np.linalg.norm(xy - prev_xy))
        prev_xy = xy
        if ts.last():
            end = env.events[-1][1] if env.events else "last"
            break
        if max_wall_s is not None and time.perf_counter() - wall0 > max_wall_s:
            end = "wall_limit"
            break
    wall = time.perf_counter() - wall0
    sim_t = env.time
    success = end == "goal"
    shortest = shortest_path_m(course, env)
    spl = float(success) * shortest / max(path_len, shortest)
    climbed_total = course.stairs.steps * 2 if course.stairs is not None and course.climb_stairs else 0
    row = {"course": course.id, "trial": int(trial), "run_seed": int(run_seed), "env_seed": seed, "success": success,
           "end": end, "course_time_s": sim_t, "collisions": int(env.collided),
           "collision_with": env.collision_with, "collision_kind": collision_kind(course, env.collision_with),
           "min_clearance_m": min_clear,
           "path_length_m": path_len, "shortest_m": shortest, "spl": spl, "stops": stops,
           **resp.row(),
           "proc_ms_mean": float(np.mean(proc)) if proc else math.nan,
           "proc_ms_p95": float(np.percentile(proc, 95)) if proc else math.nan,
           "ramp_ms_mean": float(np.mean(ramp_ms)) if ramp_ms else math.nan,
           "plan_ms_mean": float(np.mean(plan_ms)) if plan_ms else math.nan,
           "plan_ms_max": float(np.max(plan_ms)) if plan_ms else math.nan, "replans": len(plan_ms),
           "sim_s": sim_t, "wall_s": wall, "env_wall_s": env_wall,
           "realtime_factor": sim_t / wall if wall > 0 else math.nan,
           "stair_steps_total": climbed_total, "stair_steps_climbed": 0 if climbed_total else math.nan,
           "lighting": course.lighting}
    if record_trajectory:
        row["trajectory"] = traj
    env.close()
    return row
