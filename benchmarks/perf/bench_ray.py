"""``wheelsim bench ray``: sweep throughput of the runner's backends at 1 and 2 workers.

The same small Table I sweep (4 scenarios x 3 frames, into fresh directories) with the local
process pool and with a local Ray node, each at 1 and 2 workers; frames per second and the
ratio to the 1-worker local pool (measured in the same run, so machine load cancels in part).
Run it inside a loopback-only network namespace (``unshare -n``) so Ray never leaves the machine:
``unshare -n sh -c 'ip link set lo up && .venv/bin/wheelsim bench ray'``.
"""

from __future__ import annotations

from pathlib import Path
import tempfile
import time

from benchmarks.perf._record import write

IDS = ["t1_r04_indoor_asc_30_0.8", "t1_r19_van_0_1.8", "t1_r10_outdoor_asc_0_0.5", "neg_stairs_up"]


def main(argv: list[str]) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="wheelsim bench ray")
    ap.add_argument("--json", default=None, help="where to write the figures (default runs/bench/ray.json)")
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
    write("ray", {"frames_per_s": figures, "scenarios": list(IDS), "frames_each": 3}, args.json)
    return 0
