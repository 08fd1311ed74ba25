"""The worker side of the runner: one task in, its rows (or a setup failure) out."""

from __future__ import annotations

import os
import traceback


class SetupFailure(RuntimeError):
    """A task could not start (scene, renderer, model): not a result, retried on the next run."""


def error_rows(task_id: str, n: int, exc: BaseException | str) -> list[dict]:
    msg = exc if isinstance(exc, str) else "".join(traceback.format_exception(exc))[-4000:]
    return [{"scenario_id": task_id, "frame_index": i, "outcome": "error", "error": msg} for i in range(n)]


def worker_init(env: dict) -> None:
    for k, v in env.items():
        os.environ[k] = v


def run_one(args) -> tuple[str, list[dict], str]:
    exp, task, sinks, key = args
    try:
        return task.id, exp.run_task(task, sinks, key), ""
    except SetupFailure as exc:
        return task.id, error_rows(task.id, exp.n_rows(task), exc), str(exc)
