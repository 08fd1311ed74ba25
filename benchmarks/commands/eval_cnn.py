"""``wheelsim eval-cnn``: every CNN figure -- the Table 3/4 rows beside the paper, the large held-out
set (per-class precision/recall, confusion, mAP@0.5, accuracy by lighting/distance/occlusion),
box gating on cluttered scenes, processing time. Writes summary.json, cnn.md, cases.parquet and
gating.parquet into --out."""

from __future__ import annotations

from pathlib import Path

from core.errors import WheelsimError


def register(sub) -> None:
    p = sub.add_parser("eval-cnn", help="evaluate the CNN obstacle detector and the gated laser pipeline",
                       description=__doc__)
    p.add_argument("--out", default="runs/cnn/eval", help="report directory (default runs/cnn/eval)")
    p.add_argument("--model", default=None, help="model folder (default models/cnn)")
    p.add_argument("--data-dir", default="runs/cnn/data", help="rendered data cache")
    p.add_argument("--data-seed", type=int, default=0, help="scene seed of the held-out set")
    p.add_argument("--seed", type=int, default=0, help="seed of the table cases and cluttered scenes")
    p.add_argument("--test", type=int, default=700, help="held-out images (>= 1000 objects at the default)")
    p.add_argument("--clutter", type=int, default=15, help="cluttered frames per robot for the gating figures")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.test < 1 or args.clutter < 1:
        raise WheelsimError("--test and --clutter: expected positive counts")
    from benchmarks.cnn.report import run_eval

    s = run_eval(Path(args.out), args.model, args.data_seed, args.seed, args.test, args.clutter, Path(args.data_dir),
                 progress=not args.no_progress)
    print((Path(args.out) / "cnn.md").read_text())
    print(f"report: {Path(args.out) / 'cnn.md'}  summary: {Path(args.out) / 'summary.json'}  ({s['wall_s']:.0f} s)")
    return 0
