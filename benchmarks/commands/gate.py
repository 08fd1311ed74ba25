"""``wheelsim gate``: judge a candidate run against a stored baseline.

Exit codes: 0 no regression; 1 a regression (accuracy, errors or speed); 2 an unusable input
(bad arguments, corrupt or incomparable runs, a baseline too small to detect the promised drop).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def _fraction(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {text!r}") from None
    if not (math.isfinite(v) and 0.0 < v < 1.0):
        raise argparse.ArgumentTypeError(f"expected a number in (0, 1), got {text!r}")
    return v


def _nonneg(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got {text!r}") from None
    if not (math.isfinite(v) and v >= 0.0):
        raise argparse.ArgumentTypeError(f"expected a non-negative number, got {text!r}")
    return v


def register(sub) -> None:
    p = sub.add_parser("gate", help="compare a candidate run with a baseline; exit 1 on a regression, 2 on unusable input",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--baseline", help="baseline JSON (benchmarks/baselines/*.json)")
    p.add_argument("--candidate", help="run directory written by `wheelsim table1` (or table3)")
    p.add_argument("--write-baseline", nargs="*", metavar="PATH", default=None,
                   help="RUN OUT.json: write run RUN as a baseline to OUT.json (with no paths: write --candidate "
                        "to --baseline)")
    p.add_argument("--alpha", type=_fraction, default=0.05, help="family-wise significance level, in (0, 1)")
    p.add_argument("--min-detectable-drop", type=_fraction, default=0.20,
                   help="TP-rate drop (fraction) every row (or its pool) must be able to detect (default 0.20)")
    p.add_argument("--speed-tol", type=_nonneg, default=0.25,
                   help="allowed rise of the detector/reference time ratio (default 0.25 = 25%%)")
    p.add_argument("--allow-underpowered", action="store_true",
                   help="smoke tests on small runs: list rows the baseline cannot judge as NOT JUDGED instead of "
                        "refusing (exit 2); the powered units are still tested")
    p.add_argument("--all", action="store_true", help="print every unit, not only those that changed")
    p.set_defaults(func=run)


def run(args) -> int:
    from benchmarks.gate import GateRules, compare, format_checks, format_plan, load_baseline, load_run, write_baseline
    from core.errors import WheelsimError

    if args.write_baseline is not None:
        paths = args.write_baseline
        if len(paths) == 0 and args.baseline and args.candidate:
            src, dst = args.candidate, args.baseline
        elif len(paths) == 2:
            src, dst = paths
        else:
            raise WheelsimError("--write-baseline: expected RUN OUT.json (or no paths with --candidate and --baseline)")
        out = write_baseline(Path(src), Path(dst))
        print(f"baseline written: {out}")
        return 0
    if not args.baseline or not args.candidate:
        raise WheelsimError("expected --baseline BASELINE.json and --candidate RUN_DIR (or --write-baseline RUN OUT.json)")
    rules = GateRules(alpha=args.alpha, min_detectable_drop=args.min_detectable_drop, speed_tol=args.speed_tol)
    base = load_baseline(Path(args.baseline))
    cand = load_run(Path(args.candidate))
    plan, checks, notes = compare(base, cand, rules, allow_underpowered=args.allow_underpowered)
    for n in notes:
        print(n)
    print(format_plan(plan, rules, only_uncovered=not args.all))
    print()
    print(format_checks(checks, only_interesting=not args.all))
    bad = [c for c in checks if c.regressed]
    if bad:
        print(f"GATE FAILED: {len(bad)} regression(s): " + "; ".join(f"{c.scope} {c.metric}" for c in bad))
        return 1
    judged = f"; {len(plan.uncovered)} row(s) NOT JUDGED" if plan.uncovered else ""
    print(f"gate passed: no regression ({len(plan.tested())} unit(s) tested at level {plan.level:.4g}{judged})")
    return 0
