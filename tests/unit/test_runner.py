"""The shared runner with a toy experiment (no rendering): cache keys, bad shards, setup failures,
the writer lock, unique temporary names, duplicate ids, seeds."""

from __future__ import annotations

from dataclasses import dataclass
import os
from pathlib import Path
import threading

import pandas as pd
import pytest

from benchmarks.runner import RunLock, RunReport, SetupFailure, run
from benchmarks.runner import cache
from core.errors import WheelsimError
from core.seeding import rng


@dataclass(frozen=True)
class Task:
    id: str
    frames: int = 3


@dataclass(frozen=True)
class Toy:
    """Rows = seeded random numbers; ``fail_setup`` ids raise SetupFailure, ``fail_frame`` a frame error."""

    items: tuple = (Task("a"), Task("b"))
    run_seed: int = 0
    name: str = "toy"
    fail_setup: tuple = ()
    die: tuple = ()
    scale: float = 1.0
    sleep_s: float = 0.0

    def tasks(self):
        return self.items

    def n_rows(self, t):
        return t.frames

    def key_payload(self, t):
        return {"id": t.id, "frames": t.frames, "scale": self.scale}

    def task_columns(self, t):
        return {"group": t.id.upper()}

    def run_task(self, t, sinks=(), key=""):
        if t.id in self.fail_setup:
            raise SetupFailure(f"{t.id}: no GL")
        if t.id in self.die:
            os._exit(3)  # the worker process dies (OOM killer, segfault in a native library)
        if self.sleep_s:
            import time

            time.sleep(self.sleep_s)
        g = rng(self.run_seed, t.id)
        return [{"scenario_id": t.id, "frame_index": i, "outcome": "ok", "x": float(g.random()) * self.scale}
                for i in range(t.frames)]


def test_rows_in_task_order_with_task_columns(tmp_path):
    df = run(Toy(), tmp_path, progress=False)
    assert list(df["scenario_id"]) == ["a"] * 3 + ["b"] * 3
    assert list(df.columns[:4]) == ["scenario_id", "frame_index", "group", "outcome"]
    assert set(df["group"]) == {"A", "B"}


def test_second_run_is_served_from_the_cache_and_equal(tmp_path):
    r1, r2 = RunReport(), RunReport()
    a = run(Toy(), tmp_path, progress=False, report=r1)
    b = run(Toy(), tmp_path, progress=False, report=r2)
    assert r1.computed == ["a", "b"] and r2.cached == ["a", "b"] and not r2.computed
    pd.testing.assert_frame_equal(a, b)


def test_a_code_change_recomputes(tmp_path, monkeypatch):
    run(Toy(), tmp_path, progress=False)
    monkeypatch.setattr(cache, "code_hash", lambda root=cache.REPO: "edited-detector")
    rep = RunReport()
    run(Toy(), tmp_path, progress=False, report=rep)
    assert rep.computed == ["a", "b"] and not rep.cached


def test_code_hash_sees_a_one_byte_edit(tmp_path):
    for d in ("perception", "models", "core"):
        (tmp_path / d).mkdir()
    (tmp_path / "perception" / "ramp.py").write_text("THR = 0.02\n")
    (tmp_path / "models" / "chair.xml").write_text("<mujoco/>")
    h1 = cache.code_hash.__wrapped__(tmp_path)
    (tmp_path / "perception" / "ramp.py").write_text("THR = 0.002\n")
    h2 = cache.code_hash.__wrapped__(tmp_path)
    (tmp_path / "models" / "chair.xml").write_text("<mujoco />")
    h3 = cache.code_hash.__wrapped__(tmp_path)
    assert len({h1, h2, h3}) == 3


def test_the_environment_is_in_the_key(monkeypatch):
    monkeypatch.setenv("MUJOCO_GL", "egl")
    k1 = cache.shard_key({"t": 1}, 0)
    monkeypatch.setenv("MUJOCO_GL", "osmesa")
    assert cache.shard_key({"t": 1}, 0) != k1


@pytest.mark.parametrize("damage", ["truncate", "empty", "wrong_rows", "garbage"])
def test_a_damaged_shard_is_reported_and_recomputed(tmp_path, damage):
    good = run(Toy(), tmp_path, progress=False)
    shard = next((tmp_path / "shards").glob("a__*.parquet"))
    data = shard.read_bytes()
    if damage == "truncate":
        shard.write_bytes(data[: len(data) // 2])
    elif damage == "empty":
        shard.write_bytes(b"")
    elif damage == "garbage":
        shard.write_bytes(os.urandom(500))
    else:
        pd.DataFrame({"scenario_id": ["a"], "frame_index": [0], "outcome": ["ok"], "x": [0.0]}).to_parquet(shard)
    rep = RunReport()
    again = run(Toy(), tmp_path, progress=False, report=rep)
    assert "a" in rep.bad_shards and rep.computed == ["a"] and rep.cached == ["b"]
    pd.testing.assert_frame_equal(good, again)


def test_setup_failures_are_reported_not_cached_and_retried(tmp_path):
    rep = RunReport()
    df = run(Toy(fail_setup=("b",)), tmp_path, progress=False, report=rep)
    assert set(rep.setup_failures) == {"b"} and "no GL" in rep.setup_failures["b"]
    assert (df[df.scenario_id == "b"]["outcome"] == "error").all() and (df[df.scenario_id == "a"]["outcome"] == "ok").all()
    assert not list((tmp_path / "shards").glob("b__*"))
    rep2 = RunReport()
    df2 = run(Toy(), tmp_path, progress=False, report=rep2)   # the environment is fixed
    assert rep2.computed == ["b"] and rep2.cached == ["a"] and (df2["outcome"] == "ok").all()


def test_duplicate_ids_and_empty_runs_and_bad_seeds_are_clear_errors(tmp_path):
    with pytest.raises(WheelsimError, match=r"\['a'\].*more than once"):
        run(Toy(items=(Task("a"), Task("a"))), tmp_path, progress=False)
    with pytest.raises(WheelsimError, match="no scenarios"):
        run(Toy(items=()), tmp_path, progress=False)
    for bad in (-1, True, 1.5):
        with pytest.raises(WheelsimError, match="seed"):
            run(Toy(run_seed=bad), tmp_path, progress=False)
    assert not (tmp_path / "shards").exists() or not list((tmp_path / "shards").iterdir())


def test_a_second_writer_is_refused(tmp_path):
    with RunLock(tmp_path):
        with pytest.raises(WheelsimError, match="in use by another wheelsim process"):
            run(Toy(), tmp_path, progress=False)
    run(Toy(), tmp_path, progress=False)  # released


def test_concurrent_writers_of_one_shard_never_collide(tmp_path):
    path = tmp_path / "s.parquet"
    rows = [{"scenario_id": "a", "frame_index": i, "outcome": "ok"} for i in range(50)]
    errors = []

    def writer():
        for _ in range(40):
            try:
                cache.write_shard(path, rows)
            except Exception as exc:  # noqa: BLE001
                errors.append(exc)

    threads = [threading.Thread(target=writer) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    df, why = cache.read_shard(path, "a", 50)
    assert df is not None, why
    assert not list(tmp_path.glob("*.tmp"))


def test_two_workers_give_the_same_rows(tmp_path):
    a = run(Toy(), tmp_path / "w1", workers=1, progress=False)
    b = run(Toy(), tmp_path / "w2", workers=2, progress=False)
    pd.testing.assert_frame_equal(a, b)


def test_a_dead_worker_is_reported_not_cached_and_retried(tmp_path):
    rep = RunReport()
    df = run(Toy(items=(Task("a"), Task("b"), Task("c")), die=("b",)), tmp_path, workers=2, progress=False, report=rep)
    assert "b" in rep.setup_failures and "worker died" in rep.setup_failures["b"]
    assert (df[df.scenario_id == "b"]["outcome"] == "error").all()
    assert not list((tmp_path / "shards").glob("b__*"))
    rep2 = RunReport()
    df2 = run(Toy(items=(Task("a"), Task("b"), Task("c"))), tmp_path, workers=2, progress=False, report=rep2)
    assert "b" in rep2.computed and (df2["outcome"] == "ok").all()
