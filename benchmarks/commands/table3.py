"""``wheelsim table3``: the second paper's Tables 3-4 measurement rows (line lasers), by simulation."""

from __future__ import annotations

import os
from pathlib import Path
import sys
import time

from benchmarks.commands._options import add_backend_arguments
from core.errors import WheelsimError


def register(sub) -> None:
    p = sub.add_parser("table3", help="measure the second paper's Table 3-4 rows (line-laser obstacles and stairs)",
                       description="Calibrate each robot's laser planes from board images, then measure static, "
                                   "U/T-shaped and moving obstacles and stair flights (the tasks of "
                                   "scenarios/catalogue/table3.yaml) through the shared runner; write table3.md, "
                                   "records.parquet, timings.parquet, error_vs_distance.png and manifest.json.")
    p.add_argument("--out", default="runs/table3", help="run directory (resumable; default runs/table3)")
    p.add_argument("--catalogue", default=None, help="task catalogue YAML (default: the built-in table3)")
    p.add_argument("--seed", type=int, default=0, help="run seed")
    p.add_argument("--trials", type=int, default=None, help="trials per distance (default: the catalogue's, 3)")
    p.add_argument("--seeds", type=int, default=None, help="randomised static-obstacle trials per robot")
    p.add_argument("--flights", type=int, default=None, help="random stair flights per robot and stair-laser pose")
    p.add_argument("--robot", action="append", choices=["mecanum_robot", "wheelchair"], default=None,
                   help="robot(s) to run (default both)")
    p.add_argument("--quick", action="store_true", help="1 trial, 4 seeds, 4 flights (a smoke run)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: all cores)")
    p.add_argument("--no-progress", action="store_true")
    add_backend_arguments(p)
    p.set_defaults(func=run)


def tasks_from_args(args) -> tuple:
    from scenarios.laser import load_laser_catalogue

    q = (1, 4, 4) if args.quick else (None, None, None)
    trials = args.trials if args.trials is not None else q[0]
    seeds = args.seeds if args.seeds is not None else q[1]
    flights = args.flights if args.flights is not None else q[2]
    for name, v, lo in (("--trials", trials, 1), ("--seeds", seeds, 0), ("--flights", flights, 0)):
        if v is not None and not lo <= v <= 10000:
            raise WheelsimError(f"{name}: expected a count in {lo}..10000, got {v}")
    tasks = load_laser_catalogue(args.catalogue) if args.catalogue else load_laser_catalogue()
    robots = set(args.robot) if args.robot else {"mecanum_robot", "wheelchair"}
    out = []
    for t in tasks:
        if t.robot not in robots:
            continue
        t = t.scaled(trials=trials)
        if t.kind == "static_seeds":
            t = t.scaled(count=seeds)
        elif t.kind == "stairs":
            t = t.scaled(count=flights)
        out.append(t)
    if not out:
        raise WheelsimError("table3: no task left for the robots chosen")
    return tuple(out)


def run(args) -> int:
    from benchmarks.runner import RunReport
    from benchmarks.table3 import run_table3
    from benchmarks.table3_report import write_table3_report

    tasks = tasks_from_args(args)
    workers = args.workers or os.cpu_count() or 1
    if workers < 1:
        raise WheelsimError(f"--workers: expected a positive count, got {workers}")
    t0 = time.perf_counter()
    rep = RunReport()
    df = run_table3(Path(args.out), tasks, seed=args.seed, workers=workers, progress=not args.no_progress, report=rep,
                    backend=args.backend, address=args.address)
    wall = time.perf_counter() - t0
    res = write_table3_report(Path(args.out), df, args.seed, " ".join(sys.argv[2:]), wall, tasks)
    files = res["files"]
    print(files["markdown"].read_text().split("## Notes")[0].rstrip())
    print(f"\nreport: {files['markdown']}  records: {files['records']}  plot: {files['plot']}  "
          f"({wall:.0f} s, {len(rep.computed)} tasks computed, {len(rep.cached)} from the cache, {workers} workers)")
    if res["summary"].get("errors"):
        print(f"warning: {res['summary']['errors']} frame(s) raised; see the 'error' column of {files['records']}",
              file=sys.stderr)
    if rep.setup_failures:
        print(f"error: {len(rep.setup_failures)} task(s) could not be set up (not cached; rerun to retry): "
              + "; ".join(f"{k}: {v[:200]}" for k, v in rep.setup_failures.items()), file=sys.stderr)
        return 1
    return 0
