"""The layout a wheelsim recording opens with (one blueprint for every scenario of the application)."""

from __future__ import annotations

from pathlib import Path

import rerun.blueprint as rrb

from benchmarks.viz.schema import (APP_ID, DEPTH, DEPTH_CAM, DEPTH_CLEAN, ERRORS, IMAGE, IMAGE_DETECTION, IMAGE_TRUTH,
                                   LASER_IMAGE, OUTCOME, OUTCOME_LOG, RGB, SCENARIO, WORLD)


def blueprint() -> rrb.Blueprint:
    """3D world, camera + overlays, depth, laser image, the frame's outcome and the error plots."""
    world3d = rrb.Spatial3DView(
        origin=WORLD, name="world (3D)",
        contents=["+ world/**", f"- {DEPTH}", f"- {DEPTH_CLEAN}", f"- {IMAGE_DETECTION}", f"- {IMAGE_TRUTH}",
                  f"- {LASER_IMAGE}/**"])
    camera = rrb.Spatial2DView(origin=IMAGE, name="camera + detection (blue: truth)",
                               contents=[f"+ {RGB}", f"+ {IMAGE_DETECTION}", f"+ {IMAGE_TRUTH}"])
    depth = rrb.Spatial2DView(origin=DEPTH_CAM, name="depth (mm)", contents=[f"+ {DEPTH}", f"+ {DEPTH_CLEAN}"])
    laser = rrb.Spatial2DView(origin=LASER_IMAGE, name="laser (laser recordings only)")
    metres = rrb.TimeSeriesView(origin=ERRORS, name="errors (m)",
                                contents=[f"+ {ERRORS}/corner_max_m", f"+ {ERRORS}/corner_mean_m",
                                          f"+ {ERRORS}/width_m"])
    degrees = rrb.TimeSeriesView(origin=ERRORS, name="errors (deg)",
                                 contents=[f"+ {ERRORS}/slope_deg", f"+ {ERRORS}/heading_deg"])
    flags = rrb.TimeSeriesView(origin=OUTCOME, name="outcome (tp / fp / miss)",
                               contents=[f"+ {OUTCOME}/flags/**", f"+ {OUTCOME}/visible_fraction"])
    return rrb.Blueprint(
        rrb.Horizontal(
            world3d,
            rrb.Vertical(camera, depth, laser, row_shares=[2, 2, 1]),
            rrb.Vertical(
                rrb.Tabs(rrb.TextDocumentView(origin=f"{OUTCOME}/summary", name="frame outcome"),
                         rrb.TextDocumentView(origin=SCENARIO, name="scenario")),
                rrb.TextLogView(origin=OUTCOME_LOG, name="outcome log"),
                rrb.Tabs(metres, degrees, flags, rrb.TimeSeriesView(origin="laser", name="laser measurements")),
                row_shares=[2, 2, 3]),
            column_shares=[5, 3, 3]),
        collapse_panels=False,
    )


def write_blueprint(path: Path) -> Path:
    """Write :func:`blueprint` as a ``.rbl`` file for application ``wheelsim``; returns ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    blueprint().save(APP_ID, str(path))
    return path
