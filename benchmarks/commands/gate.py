"""``wheelsim gate``: fail (exit 1) when a candidate run regresses against a stored baseline."""

from __future__ import annotations

import json
from pathlib import Path


def register(sub) -> None:
    p = sub.add_parser("gate", help="compare a candidate run with a baseline; exit 1 on a regression")
    p.add_argument("--baseline", required=True, help="baseline JSON (benchmarks/baselines/*.json)")
    p.add_argument("--candidate", required=True, help="run directory written by `wheelsim table1`")
    p.add_argument("--write-baseline", action="store_true",
                   help="write the candidate run as the new baseline instead of comparing")
    p.add_argument("--alpha", type=float, default=0.05, help="significance level of the paired tests")
    p.add_argument("--all", action="store_true", help="print every row, not only those that changed")
    p.set_defaults(func=run)


def run(args) -> int:
    from benchmarks.gate import GateRules, _load_records, compare, format_checks, frame_table, load_baseline, write_baseline

    if args.write_baseline:
        path = write_baseline(Path(args.baseline), Path(args.candidate))
        print(f"baseline written: {path}")
        return 0
    base, base_cfg = load_baseline(Path(args.baseline))
    cand = frame_table(_load_records(Path(args.candidate)))
    man_path = Path(args.candidate) / "manifest.json"
    if man_path.exists() and base_cfg:
        man = json.loads(man_path.read_text())
        for k in ("run_seed", "frames_scale", "scoring_rules"):
            if base_cfg.get(k) != man.get(k):
                print(f"note: {k} differs from the baseline ({base_cfg.get(k)} vs {man.get(k)}); "
                      "only frames present in both are compared")
    checks = compare(base, cand, GateRules(alpha=args.alpha))
    print(format_checks(checks, only_interesting=not args.all))
    bad = [c for c in checks if c.regressed]
    if bad:
        print(f"GATE FAILED: {len(bad)} regression(s)")
        return 1
    print("gate passed: no regression")
    return 0
