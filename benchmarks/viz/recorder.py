"""The Rerun sink: one scenario's records in, one ``.rrd`` file out (see :mod:`benchmarks.viz.schema`).

:class:`RerunSink` implements :class:`benchmarks.sinks.RecordSink`. The driver builds it with plain
options (output folder, failures-only, :class:`RecorderOptions`) and pickles it to the workers; in a
worker the runner calls ``open(scenario, geometry, key)``, ``frame(record)`` per frame and
``close()``. The stream and its file sink start at the first logged frame, so in failures-only
mode a scenario without failures writes an empty file and no recording. Logging is best-effort: a
failure is reported once on stderr and in ``outcome/log`` and never changes the records.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys
from typing import Any

import numpy as np
import rerun as rr

from benchmarks.sinks import FrameRecord
from benchmarks.viz.frame import log_cameras, log_frame, log_series_styles
from benchmarks.viz.options import RecorderOptions
from benchmarks.viz.scene import log_scene, log_truth_ramps
from benchmarks.viz.schema import APP_ID, FAILURE_FREE, OUTCOME_LOG, SCENARIO, TIMELINE_FRAME, TIMELINE_SIM_TIME
from core.errors import WheelsimError
from core.scene_geometry import SceneGeometry


def _scenario_json(scenario: Any) -> Any:
    if hasattr(scenario, "model_dump"):
        return scenario.model_dump(mode="json")
    if hasattr(scenario, "to_dict"):
        return scenario.to_dict()
    return str(scenario)


class RerunSink:
    """Records each scenario into its own ``.rrd`` file under ``out_dir``.

    Args:
        out_dir: folder of the per-scenario files ``<scenario id>__<key>__<all|failures>.rrd``.
        only_failures: log only frames whose outcome is not ``tp``.
        options: resolution and content (default :class:`RecorderOptions`).
    """

    def __init__(self, out_dir: str | Path, only_failures: bool = False, options: RecorderOptions | None = None):
        if options is not None and not isinstance(options, RecorderOptions):
            raise WheelsimError(f"RerunSink.options: expected RecorderOptions, got {type(options).__name__}")
        self.out_dir = Path(out_dir)
        self.only_failures = bool(only_failures)
        self.options = options if options is not None else RecorderOptions()
        self._reset()

    def _reset(self) -> None:
        self.path: Path | None = None
        self.scenario = None
        self.geometry: SceneGeometry | None = None
        self.rec: rr.RecordingStream | None = None
        self.logged: list[int] = []
        self.skipped = 0
        self._moving: dict[str, tuple[str, np.ndarray]] = {}
        self._series: dict[str, list[tuple[int, float, float]]] = {}  # entity -> (frame, sim_time, value)
        self._warned = False

    def __getstate__(self) -> dict:
        if self.path is not None:
            raise WheelsimError("RerunSink: an open sink cannot be pickled; pickle it before open() or after close()")
        return {"out_dir": self.out_dir, "only_failures": self.only_failures, "options": self.options}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state)

    # -- RecordSink
    def outputs(self, scenario_id: str, key: str) -> list[Path]:
        """The one ``.rrd`` file of this scenario run."""
        mode = "failures" if self.only_failures else "all"
        return [self.out_dir / f"{scenario_id}__{key}__{mode}.rrd"]

    def open(self, scenario: Any, geometry: SceneGeometry, key: str) -> None:
        """Start one scenario (``scenario.id`` names the recording; ``key`` the file)."""
        self.open_file(scenario, geometry, self.outputs(scenario.id, key)[0])

    def open_file(self, scenario: Any, geometry: SceneGeometry, path: str | Path) -> None:
        """Like :meth:`open`, writing to an explicit ``path``."""
        if self.path is not None:
            raise WheelsimError(f"RerunSink: {self.path} is still open; close() it before opening {path}")
        if not isinstance(geometry, SceneGeometry):
            raise WheelsimError(f"RerunSink.open: geometry: expected core.scene_geometry.SceneGeometry, "
                                f"got {type(geometry).__name__}")
        self._reset()
        self.scenario, self.geometry, self.path = scenario, geometry, Path(path)
        self.recording_id = self.path.stem + ("-failures" if self.only_failures else "")
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def frame(self, record: FrameRecord) -> bool:
        """Log one scored frame; returns whether it was logged. Never raises for a logging failure."""
        if self.path is None:
            raise WheelsimError("RerunSink.frame: called before open()")
        if not self.wants(record.row):
            self.skipped += 1
            return False
        try:
            self.set_time(record.frame_index, record.frame.timestamp if record.frame is not None else None)
            if not self.logged:
                self._first_frame(record)
            for ent, v in log_frame(self.rec, record, self.options, self._moving).items():
                t = float(record.frame.timestamp) if record.frame is not None else math.nan
                self._series.setdefault(ent, []).append((int(record.frame_index), t, v))
        except Exception as exc:  # the recording is best-effort; the records must not change
            if not self._warned:
                print(f"wheelsim rerun: {getattr(self.scenario, 'id', '?')} frame {record.frame_index}: "
                      f"logging failed: {type(exc).__name__}: {exc}", file=sys.stderr)
                self._warned = True
            if self.rec is not None:
                rr.log(OUTCOME_LOG, rr.TextLog(f"rerun logging failed: {type(exc).__name__}: {exc}", level="ERROR"),
                       recording=self.rec)
            return False
        self.logged.append(int(record.frame_index))
        return True

    def close(self) -> None:
        """Flush and close the file (an empty file when nothing was logged); the sink can be reopened."""
        if self.path is None:
            return
        if self.rec is not None:
            self._send_series()
            self.rec.flush()
            self.rec.disconnect()
        elif not self.path.exists() or self.path.stat().st_size:
            self.path.write_bytes(b"")
        self.path = None
        self.rec = None

    # -- helpers
    def wants(self, row: dict) -> bool:
        """Whether a frame with this scored row is recorded."""
        return not (self.only_failures and row.get("outcome") in FAILURE_FREE)

    def set_time(self, frame_index: int, sim_time_s: float | None) -> None:
        """Set the ``frame`` (and, given, ``sim_time``) timelines; starts the stream if needed."""
        rec = self.rec or self._start()
        rec.set_time(TIMELINE_FRAME, sequence=int(frame_index))
        if sim_time_s is not None:
            rec.set_time(TIMELINE_SIM_TIME, duration=float(sim_time_s))

    def _start(self) -> rr.RecordingStream:
        if self.path is None:
            raise WheelsimError("RerunSink: not open")
        rec = rr.RecordingStream(APP_ID, recording_id=self.recording_id)
        rec.save(self.path)
        rec.set_log_time_enabled(False)
        rec.set_log_tick_enabled(False)
        rec.send_recording_name(str(getattr(self.scenario, "id", self.path.stem)))
        info = {"scenario": _scenario_json(self.scenario), "only_failures": self.only_failures,
                "options": self.options.to_dict()}
        rr.log(SCENARIO, rr.TextDocument("```json\n" + json.dumps(info, indent=1, default=str) + "\n```",
                                         media_type=rr.MediaType.MARKDOWN), static=True, recording=rec)
        moving = log_scene(rec, self.geometry, hfields=self.options.hfields)
        self._moving = {n: (ent, self.geometry.body(n).T_world_body) for n, ent in moving.items()}
        log_series_styles(rec)
        self.rec = rec
        return rec

    def _first_frame(self, record: FrameRecord) -> None:
        """Static parts that come with the records rather than the scene: pinholes, truth ramps."""
        if record.frame is not None:
            log_cameras(self.rec, record.frame.intrinsics, self.options.depth_stride)
        ramps = getattr(record.truth, "ramps_world", None)
        if ramps:
            log_truth_ramps(self.rec, ramps)

    def _send_series(self) -> None:
        """The buffered scalar series, one ``send_columns`` per entity (one call instead of one
        ``rr.log`` per frame and series: a tenth of the cost)."""
        for ent, vals in self._series.items():
            f, t, v = zip(*vals)
            idx = [rr.TimeColumn(TIMELINE_FRAME, sequence=f)]
            if all(math.isfinite(x) for x in t):
                idx.append(rr.TimeColumn(TIMELINE_SIM_TIME, duration=t))
            rr.send_columns(ent, indexes=idx, columns=rr.Scalars.columns(scalars=np.asarray(v, dtype=np.float64)),
                            recording=self.rec)
        self._series.clear()

    def __enter__(self) -> "RerunSink":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
