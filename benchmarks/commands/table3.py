"""``wheelsim table3``: the second paper's Tables 3-4 measurement rows (line lasers), by simulation."""

from __future__ import annotations

from pathlib import Path
import sys
import time

from core.errors import WheelsimError


def register(sub) -> None:
    p = sub.add_parser("table3", help="measure the second paper's Table 3-4 rows (line-laser obstacles and stairs)",
                       description="Calibrate each robot's laser planes from board images, then measure static, "
                                   "U/T-shaped and moving obstacles and stair flights; write table3.md, "
                                   "records.parquet, error_vs_distance.png and summary.json.")
    p.add_argument("--out", default="runs/table3", help="output directory (default runs/table3)")
    p.add_argument("--seed", type=int, default=0, help="run seed")
    p.add_argument("--trials", type=int, default=3, help="trials per distance (the paper: 3)")
    p.add_argument("--seeds", type=int, default=20, help="randomised static-obstacle trials per robot")
    p.add_argument("--flights", type=int, default=20, help="random stair flights per robot and stair-laser pose")
    p.add_argument("--robot", action="append", choices=["mecanum_robot", "wheelchair"], default=None,
                   help="robot(s) to run (default both)")
    p.add_argument("--quick", action="store_true", help="1 trial, 4 seeds, 4 flights (a smoke run)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=run)


def run(args) -> int:
    from benchmarks.table3 import run_table3

    trials, seeds, flights = (1, 4, 4) if args.quick else (args.trials, args.seeds, args.flights)
    for name, v in (("--trials", trials), ("--seeds", seeds), ("--flights", flights)):
        if v < 0 or (name == "--trials" and v < 1):
            raise WheelsimError(f"{name}: expected a non-negative count (trials >= 1), got {v}")
    robots = tuple(args.robot) if args.robot else ("mecanum_robot", "wheelchair")
    t0 = time.perf_counter()
    res = run_table3(Path(args.out), seed=args.seed, trials=trials, seeds=seeds, flights=flights, robots=robots,
                     progress=not args.no_progress, args_text=" ".join(sys.argv[2:]))
    files = res["files"]
    print(files["markdown"].read_text().split("## Notes")[0].rstrip())
    print(f"\nreport: {files['markdown']}  records: {files['records']}  plot: {files['plot']}  "
          f"({time.perf_counter() - t0:.0f} s)")
    return 0
