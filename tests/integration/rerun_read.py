"""Reading ``.rrd`` files back for the Rerun tests, with Rerun's own reader (``rerun.chunk.RrdReader``),
not the package's helpers, so a bug in the helpers cannot hide a bug in the recording."""

from __future__ import annotations

from pathlib import Path

import rerun as rr

from benchmarks.viz import schema as S

REPO = Path(__file__).resolve().parents[2]
DOC = (REPO / "docs" / "rerun.md").read_text()


def documented(path: str) -> str:
    """The documented form of an entity path (per-geom and per-body names as placeholders)."""
    parts = path.split("/")
    for part in ("meshes", "hfields"):
        if part in parts:
            parts[parts.index(part) + 1:] = ["<geom>"]
    if path.startswith(S.SCENE_BODIES + "/"):
        parts[3] = "<body>"
    if path.startswith(S.LASER_TRUTH + "/"):
        parts[3:] = ["<emitter>"]
    return "/".join(parts)


def read_rrd(path: Path) -> dict[str, dict]:
    """{recording name: {"id": recording id, "entities": {path: (static, sorted frames)}}}."""
    reader = rr.chunk.RrdReader(str(path))
    out = {}
    for entry in reader.recordings():
        assert entry.application_id == "wheelsim"
        name, ents = None, {}
        for chunk in reader.stream(store=entry).to_chunks():
            rb = chunk.to_record_batch()
            if chunk.entity_path == "/__properties":
                if "RecordingInfo:name" in rb.schema.names:
                    name = rb.column("RecordingInfo:name").to_pylist()[0][0]
                continue
            static, frames = ents.get(chunk.entity_path.lstrip("/"), (True, set()))
            if chunk.is_static:
                assert "frame" not in rb.schema.names
            else:
                assert "frame" in chunk.timeline_names, chunk.entity_path
                frames = frames | set(rb.column("frame").to_pylist())
                static = False
            ents[chunk.entity_path.lstrip("/")] = (static, frames)
        out[name] = {"id": entry.recording_id, "entities": {k: (s, sorted(f)) for k, (s, f) in ents.items()}}
    return out


def entity_rows(path: Path, recording: str, entity: str) -> dict[int, dict]:
    """{frame (None for static): {component column: value}} of one entity of one recording."""
    reader = rr.chunk.RrdReader(str(path))
    out = {}
    for entry in reader.recordings():
        chunks = reader.stream(store=entry).to_chunks()
        names = [c.to_record_batch().column("RecordingInfo:name").to_pylist()[0][0] for c in chunks
                 if c.entity_path == "/__properties" and "RecordingInfo:name" in c.to_record_batch().schema.names]
        if names != [recording]:
            continue
        for c in chunks:
            if c.entity_path != "/" + entity:
                continue
            d = c.to_record_batch().to_pydict()
            for i in range(c.num_rows):
                out[d["frame"][i] if "frame" in d else None] = {k: v[i] for k, v in d.items()}
    return out
