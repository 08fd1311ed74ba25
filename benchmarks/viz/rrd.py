"""``.rrd`` files: merge per-scenario recordings, read them back, check and describe them for ``view``.

Merging uses Rerun's own ``rerun rrd merge`` (the CLI shipped with rerun-sdk); plain concatenation
of ``.rrd`` files does not read back in 0.41 (the footer's CRC fails). Reading uses
:class:`rerun.chunk.RrdReader`.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile

import rerun as rr

from benchmarks.viz.blueprint import write_blueprint
from benchmarks.viz.schema import OUTCOME_LOG
from core.errors import WheelsimError


def rerun_cli() -> str:
    """Path of the ``rerun`` executable shipped with rerun-sdk in this environment."""
    cand = Path(sys.executable).with_name("rerun")
    if cand.exists():
        return str(cand)
    found = shutil.which("rerun")
    if not found:
        raise WheelsimError("the `rerun` command (from rerun-sdk) was not found next to Python or on PATH")
    return found


def recordings_in(path: Path) -> list:
    """The recording stores (:class:`rerun.chunk.StoreEntry`) of an ``.rrd`` file.

    Raises:
        WheelsimError: when the file is not a readable Rerun recording.
    """
    try:
        return rr.chunk.RrdReader(str(path)).recordings()
    except (RuntimeError, OSError, ValueError) as exc:
        raise WheelsimError(f"{path}: not a readable Rerun recording ({exc})") from None


def merge_recordings(paths, out) -> Path:
    """Merge per-scenario ``.rrd`` files (in the given order) plus the blueprint into ``out``.

    Empty files (failures-only scenarios without failures) and missing paths are skipped. The result
    is read back and must hold one recording per recording of the inputs and one blueprint.

    Raises:
        WheelsimError: when an input is unreadable, the merge fails or the merged file does not read
            back as expected (``out`` is then left untouched).
    """
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    inputs = [Path(p) for p in paths if p is not None and Path(p).exists() and Path(p).stat().st_size > 0]
    ids = []
    for p in inputs:
        try:
            ids += [e.recording_id for e in recordings_in(p)]
        except WheelsimError as exc:
            raise WheelsimError(f"{exc}; delete it and re-run the sweep") from None
    with tempfile.TemporaryDirectory(prefix="wheelsim_rrd_") as tmp:
        bp = write_blueprint(Path(tmp) / "wheelsim.rbl")
        tmp_out = Path(tmp) / out.name
        env = dict(os.environ, RERUN_ANALYTICS="0")
        proc = subprocess.run([rerun_cli(), "rrd", "merge", str(bp), *map(str, inputs), "-o", str(tmp_out)],
                              capture_output=True, text=True, env=env)
        if proc.returncode != 0:
            raise WheelsimError(f"rerun rrd merge failed ({proc.returncode}): {proc.stderr.strip()[-800:]}")
        reader = rr.chunk.RrdReader(str(tmp_out))
        got = [e.recording_id for e in reader.recordings()]
        if sorted(got) != sorted(ids) or len(reader.blueprints()) != 1:
            raise WheelsimError(f"{out}: merged file holds recordings {got} and {len(reader.blueprints())} "
                                f"blueprint(s); expected {ids} and 1")
        shutil.move(str(tmp_out), out.with_name(out.name + ".tmp"))
        os.replace(out.with_name(out.name + ".tmp"), out)
    return out


def read_recordings(path: Path, entities: list[str] | None = None) -> dict[str, dict[str, list[int]]]:
    """Read an ``.rrd`` file back with Rerun's own reader.

    Args:
        path: the file.
        entities: only these entity paths (e.g. ``[OUTCOME_LOG]`` to count frames cheaply, without
            the images); default all.

    Returns:
        {recording name (the scenario id; the recording id when unnamed): {entity path: sorted
        ``frame`` values at which it was logged, empty for static-only entities}}.

    Raises:
        WheelsimError: when the file is not a readable Rerun recording.
    """
    try:
        reader = rr.chunk.RrdReader(str(path))
        entries = reader.recordings()
    except (RuntimeError, OSError, ValueError) as exc:
        raise WheelsimError(f"{path}: not a readable Rerun recording ({exc})") from None
    out: dict[str, dict[str, list[int]]] = {}
    for entry in entries:
        name, ents = entry.recording_id, {}
        try:
            stream = reader.store(store=entry).stream()  # lazy: chunks load on demand
        except Exception:  # an .rrd without a footer (manifest): read it front to back
            stream = reader.stream(store=entry)
        if entities is not None:
            stream = stream.filter(content=["/__properties"] + ["/" + e.lstrip("/") for e in entities])
        for chunk in stream.to_chunks():
            rb = chunk.to_record_batch()
            cols = rb.schema.names
            if chunk.entity_path == "/__properties":
                if "RecordingInfo:name" in cols:
                    name = str(rb.column("RecordingInfo:name").to_pylist()[0][0])
                continue
            frames = ents.setdefault(chunk.entity_path.lstrip("/"), set())
            if "frame" in cols:
                frames.update(int(f) for f in rb.column("frame").to_pylist() if f is not None)
        out[name] = {k: sorted(v) for k, v in ents.items()}
    return out


def describe(path: Path) -> str:
    """One line for ``wheelsim view``: the file, its size, recordings and logged frames.

    Raises:
        WheelsimError: when the file is not a readable Rerun recording.
    """
    path = Path(path)
    recs = read_recordings(path, entities=[OUTCOME_LOG])
    frames = sum(len(v.get(OUTCOME_LOG, [])) for v in recs.values())
    return f"{path}  ({path.stat().st_size / 2**20:.1f} MiB, {len(recs)} recording(s), {frames} frame(s))"
