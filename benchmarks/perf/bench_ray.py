"""``wheelsim bench ray``: sweep throughput of the runner's backends at 1 and 2 workers.

The same small Table I sweep (4 scenarios x 3 frames, into fresh directories) with the local
process pool and with a local Ray node, each at 1 and 2 workers; frames per second and the
ratio to the 1-worker local pool (measured in the same run, so machine load cancels in part).
Run it inside a loopback-only network namespace (``unshare -n``) so Ray never leaves the machine:
``unshare -n sh -c 'ip link set lo up && .venv/bin/wheelsim bench ray'``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import platform
import subprocess
import tempfile
import time

IDS = ["t1_r04_indoor_asc_30_0.8", "t1_r19_van_0_1.8", "t1_r10_outdoor_asc_0_0.5", "neg_stairs_up"]


def _machine() -> dict:
    cpu = ""
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                                cwd=Path(__file__).resolve().parents[2]).stdout.strip()
    except OSError:
        commit = ""
    return {"commit": commit, "cpu": cpu or platform.processor(), "cores": os.cpu_count(),
            "loadavg": os.getloadavg()}


def main(argv: list[str]) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="wheelsim bench ray")
    ap.add_argument("--json", default="runs/bench/ray.json", help="where to write the figures")
    args = ap.parse_args(argv)
    from benchmarks.runner import run as run_experiment
    from benchmarks.sweep import SweepConfig
    from scenarios.model import catalogue_path, load_catalogue

    cat = {s.id: s for c in ("table1", "negatives") for s in load_catalogue(catalogue_path(c))}
    scen = tuple(cat[i].model_copy(update={"frames": 3}) for i in IDS if i in cat)
    n = sum(3 for _ in scen)
    figures = {}
    with tempfile.TemporaryDirectory() as tmp:
        for backend in ("local", "ray"):
            for workers in (1, 2):
                cfg = SweepConfig(scenarios=scen, frames_scale=1.0, workers=workers)
                t0 = time.perf_counter()
                run_experiment(cfg, Path(tmp) / f"{backend}{workers}", workers=workers, backend=backend,
                               progress=False)
                figures[f"{backend}_{workers}"] = n / (time.perf_counter() - t0)
    base = figures["local_1"]
    print(f"sweep of {len(scen)} scenarios x 3 frames (fresh run directories; Ray start-up included)")
    for k, v in figures.items():
        print(f"  {k:8s} {v:6.2f} frames/s   x{v / base:.2f} of local_1")
    m = _machine()
    print(f"machine: {m['cpu']} ({m['cores']} cores), load {m['loadavg'][0]:.2f}, commit {m['commit']}")
    out = Path(args.json)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"bench": "ray", **m, "frames_per_s": figures}, indent=2))
    print(f"figures: {out}")
    return 0
