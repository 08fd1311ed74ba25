"""Rerun visualisation of wheelsim's records: the only package that imports ``rerun``.

It consumes records, never simulator state (no ``mujoco``, ``dm_control`` or ``sim`` import;
``tests/unit/test_import_graph.py`` checks it): the static scene as a
:class:`core.scene_geometry.SceneGeometry`, each frame as a :class:`benchmarks.sinks.FrameRecord`.

* :mod:`~benchmarks.viz.schema`: application id, timelines, entity paths (documented), colours.
* :mod:`~benchmarks.viz.blueprint`: the viewer layout.
* :mod:`~benchmarks.viz.scene`: the static scene (geoms, robot, footprint, truth ramps).
* :mod:`~benchmarks.viz.frame`: one frame (poses, RGB, depth, cloud, detections, truth, score).
* :mod:`~benchmarks.viz.laser`: one laser frame (image, stripe, points, obstacle and stair measurements).
* :mod:`~benchmarks.viz.options`: :class:`RecorderOptions`, passed in (never read from the environment).
* :mod:`~benchmarks.viz.recorder`: :class:`RerunSink`, the recording life cycle (a ``RecordSink``).
* :mod:`~benchmarks.viz.rrd`: merge, read back, describe ``.rrd`` files.
* :mod:`~benchmarks.viz.convert`: small array-to-Rerun conversions.

See docs/rerun.md.
"""

from benchmarks.viz.laser import log_laser
from benchmarks.viz.options import RecorderOptions
from benchmarks.viz.recorder import RerunSink
from benchmarks.viz.rrd import merge_recordings, read_recordings, rerun_cli

__all__ = ["RecorderOptions", "RerunSink", "log_laser", "merge_recordings", "read_recordings", "rerun_cli"]
