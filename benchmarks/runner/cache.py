"""The result cache of a run directory: shard keys, shard files, the writer lock.

A shard holds the rows of one task (a scenario). Its file name carries a key that hashes
everything that can change those rows:

* the code that produces records: every ``*.py`` of ``core/``, ``scenarios/``, ``sim/``,
  ``perception/``, ``planner/`` and the record-producing parts of ``benchmarks/`` (the runner, the
  experiments, scoring and evaluation), plus every file under ``models/``;
* the task itself (the scenario, its frame count), the experiment's parameters and scoring rules;
* the run seed;
* the environment that renders: ``MUJOCO_GL``/``PYOPENGL_PLATFORM`` and the versions of the
  numeric packages (mujoco, numpy, open3d, opencv, scipy).

Shards are written atomically under a name unique to the writer (pid + random suffix), then
renamed; a shard that cannot be read back, or holds the wrong rows, is reported and recomputed.
One run directory has one writer at a time (``.lock``, an advisory ``flock`` released by the
kernel when the process dies, so ``kill -9`` and resume keep working).
"""

from __future__ import annotations

import fcntl
from functools import lru_cache
import hashlib
from importlib.metadata import PackageNotFoundError, version
import json
import os
from pathlib import Path
import uuid

import pandas as pd

from core.errors import WheelsimError

REPO = Path(__file__).resolve().parents[2]
#: Folders and files whose code produces records (visualisation and reports do not).
CODE_PATHS = ("core", "scenarios", "sim", "perception", "planner", "benchmarks/runner", "benchmarks/eval",
              "benchmarks/course", "benchmarks/scoring.py", "benchmarks/sweep.py", "benchmarks/table3.py",
              "benchmarks/table3_calibration.py", "benchmarks/table3_chain.py", "benchmarks/cnn")
ENV_VARS = ("MUJOCO_GL", "PYOPENGL_PLATFORM")
PACKAGES = ("mujoco", "numpy", "open3d", "opencv-python-headless", "scipy")
#: Columns every shard must hold.
KEY_COLUMNS = ("scenario_id", "frame_index", "outcome")


def tree_hash(root: Path, paths, patterns=("*",)) -> str:
    """sha256 over the relative names and bytes of ``paths`` (files, or folders searched with ``patterns``)."""
    h = hashlib.sha256()
    files = []
    for rel in paths:
        p = root / rel
        if p.is_file():
            files.append(p)
        elif p.is_dir():
            for pat in patterns:
                files += [f for f in p.rglob(pat) if f.is_file() and "__pycache__" not in f.parts]
    for f in sorted(set(files)):
        h.update(str(f.relative_to(root)).encode() + b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


@lru_cache(maxsize=None)
def code_hash(root: Path = REPO) -> str:
    """Hash of the record-producing code and of models/ (computed once per process)."""
    code = tree_hash(root, CODE_PATHS, ("*.py", "*.yaml"))
    models = tree_hash(root, ("models",))
    return hashlib.sha256((code + models).encode()).hexdigest()


def environment() -> dict:
    """What of the environment can change a rendered or computed result."""
    return {**{k: os.environ.get(k, "") for k in ENV_VARS}, **_package_versions()}


@lru_cache(maxsize=None)
def _package_versions() -> dict:
    """The installed versions of PACKAGES, read once per process (importlib.metadata parses each
    package's METADATA: ~25 ms a package, and every shard key asked for all of them)."""
    env = {}
    for p in PACKAGES:
        try:
            env[p] = version(p)
        except PackageNotFoundError:
            env[p] = ""
    return env


def shard_key(payload: dict, run_seed: int, root: Path = REPO) -> str:
    """12 hex digits over the task payload, the seed, the code hash and the environment."""
    blob = json.dumps({"task": payload, "seed": int(run_seed), "code": code_hash(root), "env": environment()},
                      sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:12]


def write_shard(path: Path, rows: list[dict]) -> None:
    """Write ``rows`` to ``path`` atomically, under a temporary name unique to this writer."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        pd.DataFrame(rows).to_parquet(tmp, index=False)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def read_shard(path: Path, task_id: str, n_rows: int) -> tuple[pd.DataFrame | None, str]:
    """The shard's rows, or (None, why) when it is unreadable, partial or not this task's."""
    try:
        df = pd.read_parquet(path)
    except Exception as exc:  # noqa: BLE001 (pyarrow raises several types for a damaged file)
        return None, f"unreadable ({type(exc).__name__}: {str(exc)[:120]})"
    missing = [c for c in KEY_COLUMNS if c not in df.columns]
    if missing:
        return None, f"lacks column(s) {missing}"
    if len(df) != n_rows:
        return None, f"holds {len(df)} rows, expected {n_rows}"
    if set(df["scenario_id"].astype(str)) != {task_id}:
        return None, "holds rows of another scenario"
    if sorted(df["frame_index"].tolist()) != list(range(n_rows)):
        return None, "frame indices are not 0..n-1"
    return df, ""


class RunLock:
    """Exclusive writer lock on a run directory (``out/.lock``), as a context manager."""

    def __init__(self, out: Path):
        self.path = Path(out) / ".lock"
        self._fd: int | None = None

    def __enter__(self) -> "RunLock":
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            other = os.pread(fd, 64, 0).decode(errors="replace").strip() or "?"
            os.close(fd)
            raise WheelsimError(f"{self.path.parent}: run directory is in use by another wheelsim process "
                                f"(pid {other}); wait for it or choose another --out") from None
        os.ftruncate(fd, 0)
        os.pwrite(fd, str(os.getpid()).encode(), 0)
        self._fd = fd
        return self

    def __exit__(self, *exc) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None
