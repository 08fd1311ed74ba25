"""What every bench writes beside its printout: a JSON with the commit, machine, load and figures."""

from __future__ import annotations

import json
from pathlib import Path
import time

import numpy as np

from benchmarks.machine import machine


def write(name: str, figures: dict, path: str | Path | None = None) -> Path:
    """Write ``runs/bench/<name>.json`` (or ``path``) and print where; returns the path."""
    out = Path(path) if path else Path("runs/bench") / f"{name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    m = machine()
    out.write_text(json.dumps({"bench": name, **m, "figures": figures}, indent=2, default=float))
    print(f"machine: {m['cpu']} ({m['cores']} cores), load {m['loadavg'][0]:.2f}, commit {m['commit']}; "
          f"figures: {out}")
    return out


def times(fn, n: int, warmup: int = 1) -> np.ndarray:
    """(n, 2) wall-clock and process-CPU seconds of each of ``n`` calls of ``fn`` after ``warmup``
    untimed ones (CPU time is robust to other processes taking the core; on an idle core the two agree)."""
    for _ in range(warmup):
        fn()
    out = np.empty((n, 2))
    for i in range(n):
        t, c = time.perf_counter(), time.process_time()
        fn()
        out[i] = time.perf_counter() - t, time.process_time() - c
    return out
