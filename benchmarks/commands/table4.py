"""``wheelsim table4``: the second paper's Table 4 (closed-loop course) by simulation."""

from __future__ import annotations

from pathlib import Path

from core.errors import WheelsimError


def register(sub) -> None:
    p = sub.add_parser("table4", help="run the paper's course closed-loop (perception -> A* -> follower) and write table4.md",
                       description="Trials of the catalogued course (scenarios/catalogue/courses.yaml, default fig16) "
                                   "with the laser and ramp detectors in the loop; optionally a randomised sweep. "
                                   "Writes table4.md, episodes.csv and summary.json; episodes go through the shared runner "
                                   "(cached in <out>/shards, resumable).")
    p.add_argument("--out", default="runs/table4", help="output directory (default runs/table4)")
    p.add_argument("--course", default="fig16", help="course id (default fig16)")
    p.add_argument("--trials", type=int, default=3, help="trials of the course (the paper: 3)")
    p.add_argument("--sweep", type=int, default=0, help="randomised variants to run as well (issue: >= 50)")
    p.add_argument("--seed", type=int, default=0, help="run seed")
    p.add_argument("--max-wall-s", type=float, default=None,
                   help="stop an episode after this much wall time (not cached: retried on the next run)")
    p.add_argument("--workers", type=int, default=1, help="episode worker processes (default 1)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=run)


def run(args) -> int:
    from benchmarks.course.table4 import run_table4
    from scenarios.course import course_by_id

    if args.trials < 1 or args.sweep < 0 or args.workers < 1:
        raise WheelsimError(f"--trials, --workers: expected >= 1 and --sweep >= 0, got {args.trials}, {args.workers} "
                            f"and {args.sweep}")
    course_by_id(args.course)  # a wrong id fails here, with the catalogue's ids
    res = run_table4(Path(args.out), args.course, args.trials, args.seed, args.sweep, args.max_wall_s,
                     progress=not args.no_progress, workers=args.workers)
    # the command that regenerates the figures (docs quote figures with their command)
    cmd = (f"wheelsim table4 --out {args.out} --course {args.course} --trials {args.trials} --sweep {args.sweep} "
           f"--seed {args.seed} --workers {args.workers}" + (f" --max-wall-s {args.max_wall_s:g}" if args.max_wall_s else ""))
    md = res["markdown"].read_text().split("\n")
    md.insert(1, f"\nCommand: `{cmd}` (episodes are read from the cache in `{args.out}/shards` where present).")
    stairs = course_by_id(args.course).stairs
    if stairs is not None:  # the stair row: measured on the variant in isolation, said so
        k = md.index("## Per trial") if "## Per trial" in md else len(md)
        md[k:k] = [*_isolated_climb(stairs), ""]
    res["markdown"].write_text("\n".join(md))
    print(res["markdown"].read_text().split("## Per trial")[0].rstrip())
    print(f"\nreport: {res['markdown']}")
    return 0


def _isolated_climb(stairs) -> list[str]:
    """The stair-climbing variant driven at this course's stair block on its own
    (models/wheelchair_stairs/climb.py, MuJoCo state only): markdown lines. Not a loop result:
    the variant's wheels have no rollers (it drives straight only, so it cannot follow the
    holonomic planner's twists) and the loop's sensors ride on models/wheelchair."""
    import importlib.util

    from benchmarks.machine import REPO
    path = REPO / "models" / "wheelchair_stairs" / "climb.py"
    spec = importlib.util.spec_from_file_location("wheelchair_stairs_climb", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    r = mod.run(riser=stairs.riser_m, tread=stairs.tread_m, steps=stairs.steps, landing=stairs.landing_m, t_end=20.0)
    if "error" in r:
        return ["## Stairs (the variant in isolation, not in the loop)", "", f"climb.py: {r['error']}"]
    down = (f"back on the floor beyond the block after {r['time_to_floor_beyond_block_s']:.2f} s"
            if r["back_on_floor_beyond_block"] else "not back on the floor beyond the block within 20 s")
    return ["## Stairs (the variant in isolation, not in the loop)", "",
            f"`python models/wheelchair_stairs/climb.py --riser {stairs.riser_m:g} --tread {stairs.tread_m:g} "
            f"--steps {stairs.steps} --landing {stairs.landing_m:g}` (shafts at {r['shaft_speed_rad_s']:g} rad/s, "
            f"physics state only): front clusters up {r['front_clusters_highest_step']}/{stairs.steps} steps, rear "
            f"clusters up {r['rear_clusters_highest_step']}/{stairs.steps}, {down}; seat tilt <= "
            f"{r['seat_tilt_max_deg']:.1f} deg. Table 4's stair row stays \"not run in the loop\": the variant's "
            f"wheels have no rollers (it drives straight only, it cannot follow the planner's holonomic twists) "
            f"and the loop's sensors ride on models/wheelchair, which plans around the block."]
