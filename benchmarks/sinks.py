"""Record sinks: what the runner hands to visualisation and export, one frame at a time.

A sink consumes records, never simulator state: the runner calls, in the worker that ran the
scenario, ``open(scenario, geometry)`` once (``geometry``: the static scene as a
:class:`core.scene_geometry.SceneGeometry` record), ``frame(record)`` per frame, ``close()`` at the
end. Sinks are configured in the driver (output folder, options) and pickled to the workers, so
they hold only plain options until ``open``. A sink never changes the records.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from core.frame import Frame


@dataclass(frozen=True)
class FrameRecord:
    """Everything one frame produced, as the runner saw it.

    Attributes:
        scenario_id, frame_index: which frame.
        frame: the frame the detector was given (noisy sensor output, estimated state).
        clean_depth: (H, W) float32 noiseless z-depth in metres (NaN missing), or None.
        truth: the frame's ground truth (``sim.truth.FrameTruth`` for ramp runs), for display only.
        result: the detector's typed result (e.g. ``perception.RampDetectionResult``).
        row: the scored row exactly as written to records.parquet.
        extras: experiment-specific records (e.g. visibility of each true ramp), by name.
    """

    scenario_id: str
    frame_index: int
    frame: Frame | None
    clean_depth: np.ndarray | None
    truth: Any
    result: Any
    row: dict
    extras: dict = field(default_factory=dict)


@runtime_checkable
class RecordSink(Protocol):
    """A consumer of the runner's records (Rerun, bag export, ...)."""

    def outputs(self, scenario_id: str, key: str) -> list[Path]:
        """Files this sink writes for one scenario run (the runner re-runs a scenario whose outputs are missing)."""

    def open(self, scenario: Any, geometry: Any, key: str) -> None:
        """Start one scenario (``key``: the scenario's cache key, for output names)."""

    def frame(self, record: FrameRecord) -> None:
        """Consume one frame."""

    def close(self) -> None:
        """Finish the scenario (flush and close files)."""
