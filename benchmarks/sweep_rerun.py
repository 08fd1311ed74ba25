"""The sweep's Rerun recorder until the shared runner lands: today's ``ScenarioRecorder`` calls,
translated into the record protocol (``benchmarks.sinks``) that :class:`benchmarks.viz.RerunSink`
implements.

It lives here, not in ``benchmarks/viz``, because it is the one place that turns the live scene into
records (``sim.scene_geometry``), and the visualisation package never imports ``sim``. The shared
runner does the same in its worker (``sink.open(scenario, scene_geometry(scene), key)``,
``sink.frame(FrameRecord(...))``, ``sink.close()``), and this module goes away with the old sweep.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from benchmarks.sinks import FrameRecord
from benchmarks.viz.options import RecorderOptions
from benchmarks.viz.recorder import RerunSink
from core.scene_geometry import BODY_POSES
from sim.scene_geometry import body_poses, scene_geometry


class ScenarioRecorder:
    """Records one scenario of a sweep into ``path`` (the old ``viz_rerun.ScenarioRecorder`` calls).

    Args:
        scenario: the scenario (its id names the recording).
        scene: the built :class:`sim.scene.Scene`, translated once into a ``SceneGeometry``; the
            moving props' poses are read from it per frame into ``BodyPoses``.
        path: the ``.rrd`` file to write.
        only_failures: log only frames whose outcome is not ``tp``.
        options: resolution and content (default :class:`RecorderOptions`).
    """

    def __init__(self, scenario, scene, path, only_failures: bool = False, options: RecorderOptions | None = None):
        self.scenario, self.scene = scenario, scene
        self.geometry = scene_geometry(scene)
        self._moving = any(b.moving for b in self.geometry.bodies)
        self.sink = RerunSink(Path(path).parent, only_failures=only_failures, options=options)
        self.sink.open_file(scenario, self.geometry, path)

    def log_frame(self, frame, result, truth, vis, row: dict, clean_depth: np.ndarray | None = None) -> bool:
        """Log one scored frame; returns whether it was logged (never raises for a logging failure)."""
        extras = {"visible": vis}
        if self._moving:
            extras[BODY_POSES] = body_poses(self.scene, self.geometry)
        return self.sink.frame(FrameRecord(scenario_id=self.scenario.id, frame_index=int(frame.frame_index),
                                           frame=frame, clean_depth=clean_depth, truth=truth, result=result, row=row,
                                           extras=extras))

    def close(self) -> None:
        self.sink.close()
