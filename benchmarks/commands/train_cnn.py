"""``wheelsim train-cnn``: render the seeded data set, train the grid detector on the CPU, export
ONNX, evaluate on the validation split and the small fixed test set, write the manifest.

Deterministic given --seed, --data-seed and --threads; --resume continues from the last
epoch's checkpoint in --out; --ship copies the weights and manifest into models/cnn/.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import platform
import shutil
import time

from core.errors import WheelsimError

MODEL_DIR = Path(__file__).resolve().parents[2] / "models" / "cnn"



def register(sub) -> None:
    p = sub.add_parser("train-cnn", help="train the CNN obstacle detector from simulated renders (CPU)",
                       description=__doc__)
    p.add_argument("--out", default="runs/cnn/train", help="checkpoints, weights and manifest (default runs/cnn/train)")
    p.add_argument("--data-dir", default="runs/cnn/data", help="rendered data cache (default runs/cnn/data)")
    p.add_argument("--seed", type=int, default=0, help="training seed (weights, batch order, augmentation)")
    p.add_argument("--data-seed", type=int, default=0, help="scene seed of the rendered data")
    p.add_argument("--train", type=int, default=12000, help="training images (the shipped v6: 12000)")
    p.add_argument("--val", type=int, default=300, help="validation images")
    p.add_argument("--epochs", type=int, default=6)
    p.add_argument("--batch", type=int, default=32)
    p.add_argument("--lr", type=float, default=3e-3)
    p.add_argument("--threads", type=int, default=1, help="torch threads (the result depends on it)")
    p.add_argument("--workers", type=int, default=2, help="render processes for the data (the data do not depend on it)")
    p.add_argument("--arch", type=int, default=2, choices=(1, 2), help="network version (perception.cnn.model)")
    p.add_argument("--no-photometric", action="store_true", help="train without the camera-chain augmentation")
    p.add_argument("--zoom", type=float, default=0.0, help="probability of the scale augmentation per image "
                   "(a window of 1/1-1/1.5 of the frame enlarged to it; default 0 = off)")
    p.add_argument("--max-minutes", type=float, default=None, help="stop after the epoch that passes this wall time")
    p.add_argument("--resume", action="store_true", help="continue from OUT/ckpt.pt")
    p.add_argument("--init", default=None, help="start from this state dict (a second stage); its manifest's "
                   "training record is kept in the new manifest as 'previous_stage'")
    p.add_argument("--ship", action="store_true", help="copy the weights and manifest into models/cnn/")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=run)


def _previous(init: str | None) -> dict | None:
    """The manifest beside an --init state dict (its data, training record and metrics), if any."""
    if not init:
        return None
    man = Path(init).with_name("manifest.json")
    if not man.is_file():
        return {"weights": str(init)}
    m = json.loads(man.read_text())
    return {"weights": str(init), "training": m.get("training"), "metrics": m.get("metrics"),
            "commit": m.get("commit"), "previous_stage": m.get("previous_stage")}


def run(args) -> int:
    for name in ("train", "val", "epochs", "batch", "threads"):
        if getattr(args, name) < 1:
            raise WheelsimError(f"--{name}: expected a positive integer, got {getattr(args, name)}")
    if not 0.0 <= args.zoom <= 1.0:
        raise WheelsimError(f"--zoom: expected a probability in [0, 1], got {args.zoom}")
    os.environ.setdefault("MUJOCO_GL", "egl")
    import numpy as np

    from benchmarks.cnn.data import DATA_VERSION, HEIGHT, RENDER_SCALE, WIDTH, generate
    from benchmarks.cnn.evaluate import FIXED_TEST, evaluate_set, fixed_test_metrics
    from benchmarks.cnn.train import MIN_TRAIN_PX, export_onnx, train
    from benchmarks.machine import git_commit
    from perception.cnn.infer import Detector
    from perception.cnn.records import CLASSES

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    prog = not args.no_progress
    t0 = time.perf_counter()
    tr_x, tr_y = generate(args.data_seed, "train", args.train, Path(args.data_dir), progress=prog, workers=args.workers)
    va_x, va_y = generate(args.data_seed, "val", args.val, Path(args.data_dir), progress=prog, workers=args.workers)
    t_data = time.perf_counter() - t0
    t1 = time.perf_counter()
    res = train(tr_x, tr_y, out, seed=args.seed, epochs=args.epochs, batch=args.batch, lr=args.lr, threads=args.threads,
                n_classes=len(CLASSES), resume=args.resume, progress=prog, max_minutes=args.max_minutes,
                init=Path(args.init) if args.init else None, arch=args.arch, input_gain=args.arch >= 2,
                photometric=not args.no_photometric, zoom=args.zoom)
    t_train = time.perf_counter() - t1
    diff = export_onnx(out / "detector.pt", out / "detector.onnx", len(CLASSES), 16, (WIDTH, HEIGHT), args.arch)
    manifest = {
        "classes": list(CLASSES), "input_size": [WIDTH, HEIGHT], "width": 16, "params": res["params"],
        "arch": args.arch, "input_gain": args.arch >= 2,
        "data": {"seed": args.data_seed, "version": DATA_VERSION, "render_scale": RENDER_SCALE,
                 "train_images": args.train, "val_images": args.val,
                 "train_objects": len(tr_y), "val_objects": len(va_y),
                 "splits": "core.seeding.rng(seed, 'cnn', split, index); test split = held-out sizes, hues, texture"},
        "training": {"seed": args.seed, "epochs": args.epochs, "epochs_done": res["epochs_done"], "batch": args.batch,
                     "lr": args.lr, "threads": args.threads, "photometric": not args.no_photometric, "zoom": args.zoom,
                     "min_train_px": MIN_TRAIN_PX, "history": res["history"], "wall_s": t_train,
                     "data_wall_s": t_data},
        "commit": git_commit(), "onnx_max_abs_diff": diff,
        "previous_stage": _previous(args.init),
        "versions": {"torch": __import__("torch").__version__, "onnxruntime": __import__("onnxruntime").__version__,
                     "numpy": np.__version__},
        "machine": {"cpu": platform.processor() or platform.machine(), "load_average": os.getloadavg()},
    }
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    det = Detector(out, "onnx")
    val = evaluate_set(det, va_x, va_y, det.classes)
    manifest["metrics"] = {"val": {k: val[k] for k in ("images", "objects", "mAP50", "accuracy", "recall", "precision")},
                           "fixed_test": {**fixed_test_metrics(det), "set": FIXED_TEST}}
    (out / "manifest.json").write_text(json.dumps(manifest, indent=1))
    print(f"train-cnn: {res['epochs_done']}/{args.epochs} epochs in {t_train / 60:.1f} min (data {t_data / 60:.1f} min); "
          f"val mAP@0.5 {val['mAP50']:.3f}, accuracy {val['accuracy']:.3f}; "
          f"fixed test mAP@0.5 {manifest['metrics']['fixed_test']['mAP50']:.3f}; ONNX |diff| {diff:.1e}")
    print("  val recall: " + ", ".join(f"{c} {v:.2f}" for c, v in val["recall"].items()))
    if args.ship:
        MODEL_DIR.mkdir(parents=True, exist_ok=True)
        for f in ("detector.pt", "detector.onnx", "manifest.json"):
            shutil.copy2(out / f, MODEL_DIR / f)
        print(f"  shipped to {MODEL_DIR}")
    return 0
