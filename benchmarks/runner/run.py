"""The one runner every experiment goes through: tasks -> worker processes -> shards -> rows.

An *experiment* (Table I, Table 3, ...) says what one task is and how to run it; the runner does
the rest, the same way for all: seeding (the experiment draws from ``core.seeding`` with the run
seed), parallel workers (spawned, one renderer each), the cache and resume (``cache.py``), error
rows, the writer lock, sinks (visualisation, export) and the progress bar.

Failures:

* a frame that raises: the experiment turns it into an error row (persisted: the same code and
  inputs give the same error);
* a task that raises :class:`SetupFailure` (the scene or the renderer could not be made: an
  environment problem such as a missing GL backend) or whose worker process died: error rows in
  the result, reported, and NOT persisted, so the next run retries them.
"""

from __future__ import annotations

import concurrent.futures as cf
from dataclasses import dataclass, field
import multiprocessing as mp
import os
from pathlib import Path
import sys
from typing import Any, Protocol, Sequence

import pandas as pd

from benchmarks.runner.cache import RunLock, read_shard, shard_key, write_shard
from benchmarks.runner.tasks import SetupFailure, error_rows, run_one, worker_init  # noqa: F401 (re-exported)
from core.errors import WheelsimError


class Experiment(Protocol):
    """What the runner needs of an experiment (a picklable object)."""

    name: str
    run_seed: int

    def tasks(self) -> Sequence[Any]:
        """The tasks in report order (each has a unique ``id``)."""

    def n_rows(self, task) -> int:
        """Rows (frames) the task produces."""

    def key_payload(self, task) -> dict:
        """JSON-able description of everything the task's rows depend on besides code, seed, environment."""

    def run_task(self, task, sinks: Sequence, key: str) -> list[dict]:
        """Run one task in a worker (rows with scenario_id, frame_index, outcome); may raise SetupFailure."""

    def task_columns(self, task) -> dict:
        """Constant per-task columns added to its rows when the run is assembled (not stored in shards)."""


@dataclass
class RunReport:
    """What happened besides the rows: recomputed shards and why, failures not persisted."""

    computed: list[str] = field(default_factory=list)
    cached: list[str] = field(default_factory=list)
    bad_shards: dict[str, str] = field(default_factory=dict)
    setup_failures: dict[str, str] = field(default_factory=dict)
    keys: dict[str, str] = field(default_factory=dict)


def run(exp: Experiment, out: Path, workers: int = 1, sinks: Sequence = (), progress: bool = True,
        report: RunReport | None = None, backend: str = "local", address: str | None = None,
        batch: int = 1) -> pd.DataFrame:
    """Run (or resume) ``exp`` into ``out/shards`` and return all rows in task order.

    Args:
        backend: ``local`` (a process pool of ``workers``; 1 = in this process) or ``ray``
            (:mod:`benchmarks.runner.ray_backend`, at ``address``; ``batch`` tasks per Ray task).

    Raises:
        WheelsimError: duplicate task ids, a run directory that another process is writing.
    """
    tasks = list(exp.tasks())
    ids = [t.id for t in tasks]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise WheelsimError(f"{exp.name}: scenario id(s) {dup} appear more than once (a catalogue given twice?)")
    if not tasks:
        raise WheelsimError(f"{exp.name}: no scenarios to run")
    seed = exp.run_seed
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
        raise WheelsimError(f"{exp.name}: --seed: expected a non-negative integer, got {seed!r}")
    report = report if report is not None else RunReport()
    out = Path(out)
    shards = out / "shards"
    with RunLock(out):
        shards.mkdir(parents=True, exist_ok=True)
        keys = {t.id: shard_key(exp.key_payload(t), exp.run_seed) for t in tasks}
        paths = {t.id: shards / f"{t.id}__{keys[t.id]}.parquet" for t in tasks}
        report.keys.update(keys)
        loaded: dict[str, pd.DataFrame] = {}
        todo = []
        for t in tasks:
            p = paths[t.id]
            if p.exists():
                df, why = read_shard(p, t.id, exp.n_rows(t))
                if df is not None and all(p2.exists() for s in sinks for p2 in s.outputs(t.id, keys[t.id])):
                    loaded[t.id] = df
                    report.cached.append(t.id)
                    continue
                if df is None:
                    report.bad_shards[t.id] = f"{p.name}: {why}; recomputed"
                    print(f"warning: shard {p} {why}; recomputing it", file=sys.stderr)
            todo.append(t)
        unsaved: dict[str, list[dict]] = {}
        bar = None
        if progress and todo:
            from tqdm import tqdm

            bar = tqdm(total=sum(exp.n_rows(t) for t in todo), unit="frame", desc=exp.name, file=sys.stderr,
                       disable=None)

        def finish(tid: str, rows: list[dict], failure: str) -> None:
            if failure:
                unsaved[tid] = rows
                report.setup_failures[tid] = failure
            else:
                write_shard(paths[tid], rows)
                report.computed.append(tid)
            if bar is not None:
                bar.update(len(rows))

        by_id = {t.id: t for t in tasks}
        if backend not in ("local", "ray"):
            raise WheelsimError(f"--backend: expected local or ray, got {backend!r}")
        if todo and backend == "ray":
            from benchmarks.runner.ray_backend import run_on_ray

            run_on_ray(exp, todo, sinks, keys, finish, address=address, batch=batch, num_cpus=workers)
        elif todo and workers > 1:
            env = {k: v for k, v in os.environ.items() if k in ("MUJOCO_GL", "PYOPENGL_PLATFORM", "OMP_NUM_THREADS")}
            ctx = mp.get_context("spawn")  # EGL contexts do not survive fork
            with cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=worker_init,
                                        initargs=(env,)) as pool:
                futures = {pool.submit(run_one, (exp, t, tuple(sinks), keys[t.id])): t for t in todo}
                for fut in cf.as_completed(futures):
                    t = futures[fut]
                    try:
                        finish(*fut.result())
                    except Exception as exc:  # the worker process died: report, do not persist
                        finish(t.id, error_rows(t.id, exp.n_rows(t), exc), f"worker died: {type(exc).__name__}")
        else:
            for t in todo:
                finish(*run_one((exp, t, tuple(sinks), keys[t.id])))
        if bar is not None:
            bar.close()
    for tid, why in report.setup_failures.items():
        print(f"warning: {tid} could not be run ({why}); not cached, retried on the next run", file=sys.stderr)
    frames = []
    for t in tasks:
        df = pd.DataFrame(unsaved[t.id]) if t.id in unsaved else (
            loaded[t.id] if t.id in loaded else pd.read_parquet(paths[t.id]))
        for k, v in exp.task_columns(by_id[t.id]).items():
            df[k] = v
        frames.append(df)
    df = pd.concat(frames, ignore_index=True)
    first = ["scenario_id", "frame_index", *exp.task_columns(tasks[0]).keys(), "outcome"]
    return df[first + sorted(c for c in df.columns if c not in first)]
