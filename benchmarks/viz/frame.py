"""One frame's records to Rerun: poses, RGB, depth, cloud, detections, truth overlays and the score.

Everything comes from a :class:`benchmarks.sinks.FrameRecord`: ``frame`` (a ``core.frame.Frame``),
``truth`` (``T_world_base``, ``ramps_cam``), ``result`` (``detections``: records with ``corners_cam``,
``near_centre_cam``, ... as in ``perception.RampDetection``), ``row`` (the scored dict) and
``extras[core.scene_geometry.BODY_POSES]`` (moving props). The cloud shows what the sensor
returned; the detection is drawn as the detector reports it (hull, corners, edges, start pose and
direction), nothing is re-derived from the points.
"""

from __future__ import annotations

import math

import numpy as np
import rerun as rr

from benchmarks.sinks import FrameRecord
from benchmarks.viz.convert import (closed, depth_mm, finite, height_colours, jpeg, packed, project_strips, scaled_K,
                                    strided_size, transform)
from benchmarks.viz.options import RecorderOptions
from benchmarks.viz.schema import (CAMERA, CHAIR, CORNER_LABELS, DEPTH, DEPTH_CAM, DEPTH_CLEAN, DETECTION, ERROR_SERIES,
                                   ERRORS, FLAGS, GREEN, IMAGE, IMAGE_DETECTION, IMAGE_TRUTH, ORANGE, OUTCOME,
                                   OUTCOME_COLOUR, OUTCOME_LOG, POINTS, RGB, SERIES_COLOUR, START, TRUTH)
from core.frame import CameraIntrinsics, depth_to_points
from core.scene_geometry import BODY_POSES


def log_cameras(rec: rr.RecordingStream, intr: CameraIntrinsics, depth_stride: int) -> None:
    """The static pinholes of the RGB image and of the (subsampled) depth image."""
    rr.log(IMAGE, rr.Pinhole(image_from_camera=intr.K, resolution=[intr.width, intr.height],
                             camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.4), static=True, recording=rec)
    k = depth_stride
    rr.log(DEPTH_CAM, rr.Pinhole(image_from_camera=scaled_K(intr, k), resolution=strided_size(intr, k),
                                 camera_xyz=rr.ViewCoordinates.RDF, image_plane_distance=0.25), static=True,
           recording=rec)


def log_cloud(rec: rr.RecordingStream, frame, stride: int) -> int:
    """``frame``'s cloud (camera frame) on a ``stride`` pixel grid at :data:`POINTS`, coloured by world
    height; returns the point count."""
    depth = frame.depth[::stride, ::stride] if stride > 1 else frame.depth
    intr = frame.intrinsics
    if stride > 1:
        intr = CameraIntrinsics(depth.shape[1], depth.shape[0], intr.fx / stride, intr.fy / stride,
                                intr.cx / stride, intr.cy / stride)
    P = depth_to_points(depth, intr).reshape(-1, 3)
    P = P[np.isfinite(P[:, 2])]
    T = np.asarray(frame.T_world_cam)
    z = P @ T[2, :3].astype(np.float32) + np.float32(T[2, 3])
    rr.log(POINTS, rr.Points3D(P, colors=height_colours(z), radii=rr.Radius.ui_points(2.0)), recording=rec)
    return int(len(P))


def detection_colour(d) -> np.uint32:
    return packed(GREEN if d.traversable else ORANGE)


def log_detections(rec: rr.RecordingStream, detections, intr: CameraIntrinsics | None) -> None:
    """Detected ramps in the camera frame (hull, corners and edge centres, edges, start pose and
    direction of travel) and, given ``intr``, their hulls projected into the image. An empty tuple
    clears the previous frame's (every entity is logged as an empty batch)."""
    dets = list(detections)
    cols = np.array([detection_colour(d) for d in dets], dtype=np.uint32)
    labels = [f"ramp {k}: {math.degrees(d.slope_rad):.1f} deg, w {d.width_m:.2f} m, "
              f"{'traversable' if d.traversable else 'NOT traversable (' + ', '.join(d.reasons) + ')'}"
              for k, d in enumerate(dets)]
    hulls = [closed(d.corners_cam) for d in dets]
    rr.log(DETECTION + "/hull", rr.LineStrips3D(hulls, colors=cols, radii=0.01, labels=labels), recording=rec)
    pts = np.array([p for d in dets for p in (*d.corners_cam, d.near_centre_cam, d.far_centre_cam)]).reshape(-1, 3)
    rr.log(DETECTION + "/corners", rr.Points3D(pts, colors=np.repeat(cols, 6), radii=0.03,
                                               labels=[*CORNER_LABELS, "c_n", "c_f"] * len(dets)), recording=rec)
    edges = [np.asarray(e) for d in dets for e in (np.asarray(d.corners_cam)[[3, 2]], np.asarray(d.corners_cam)[[0, 1]],
                                                   d.left_edge_cam, d.right_edge_cam)]
    rr.log(DETECTION + "/edges", rr.LineStrips3D(edges, colors=np.repeat(cols, 4),
                                                 radii=np.tile(np.float32([0.02, 0.02, 0.006, 0.006]), len(dets)),
                                                 labels=["near", "far", "left", "right"] * len(dets), show_labels=False),
           recording=rec)
    starts = np.array([d.start_pose_cam for d in dets], dtype=np.float64).reshape(-1, 3)
    rr.log(DETECTION + "/start_pose", rr.Points3D(starts, colors=[START] * len(dets), radii=0.05,
                                                  labels=["start"] * len(dets)), recording=rec)
    vectors = np.array([np.asarray(d.travel_dir_cam) * max(0.5, d.length_m) for d in dets]).reshape(-1, 3)
    rr.log(DETECTION + "/direction", rr.Arrows3D(origins=starts, vectors=vectors, colors=[START] * len(dets),
                                                 radii=0.02), recording=rec)
    if intr is None:
        return
    strips, strip_cols = [], []
    for h, c in zip(hulls, cols):
        part = project_strips([h], intr)
        strips += part
        strip_cols += [c] * len(part)
    rr.log(IMAGE_DETECTION, rr.LineStrips2D(strips, colors=np.array(strip_cols, dtype=np.uint32), radii=2.0,
                                            draw_order=20.0), recording=rec)


def log_truth_in_image(rec: rr.RecordingStream, ramps_cam, intr: CameraIntrinsics) -> None:
    """Each truth ramp's polygon (camera frame records with ``corners``) projected into the image."""
    strips = project_strips([closed(r.corners) for r in ramps_cam], intr)
    rr.log(IMAGE_TRUTH, rr.LineStrips2D(strips, colors=[TRUTH] * len(strips), radii=1.5, draw_order=10.0),
           recording=rec)


def outcome_text(row: dict) -> str:
    """One line: outcome, counts, reason and the errors (degrees for angles)."""
    def f(k, unit, nd=3):
        v = row.get(k)
        return f"{k}={float(v):.{nd}f}{unit}" if finite(v) else None

    parts = [f"frame {row.get('frame_index')}: {str(row.get('outcome', '?')).upper()}",
             f"tp={row.get('tp', 0)} fp={row.get('fp', 0)} miss={row.get('miss', 0)} "
             f"detections={row.get('n_detections', 0)}"]
    if row.get("reason"):
        parts.append(f"reason={row['reason']}")
    parts += [p for p in (f("corner_err_max_m", " m"), f("slope_err_deg", " deg", 2), f("width_err_m", " m"),
                          f("heading_err_deg", " deg", 1), f("visible_fraction", "", 2)) if p]
    return "; ".join(parts)


def outcome_scalars(row: dict) -> dict[str, float]:
    """{entity path: value} of the row's scalar series (NaN errors left out)."""
    out = {}
    for k in FLAGS:
        v = row.get(k, 0)
        out[f"{OUTCOME}/flags/{k}"] = float(min(1, int(v))) if finite(v) else 0.0
    if finite(row.get("visible_fraction")):
        out[f"{OUTCOME}/visible_fraction"] = float(row["visible_fraction"])
    for col, name in ERROR_SERIES:
        if finite(row.get(col)):
            out[f"{ERRORS}/{name}"] = float(row[col])
    return out


def log_outcome(rec: rr.RecordingStream, row: dict, scalars: bool = True) -> None:
    """The scored row as text (log line and a markdown table) and, with ``scalars``, as scalar series
    (:func:`outcome_scalars`; the sink sends those as columns when it closes)."""
    outcome = str(row.get("outcome", "?"))
    level = "INFO" if outcome in ("tp", "tn") else ("ERROR" if outcome == "error" else "WARN")
    rr.log(OUTCOME_LOG, rr.TextLog(outcome_text(row), level=level, color=OUTCOME_COLOUR.get(outcome, (200, 200, 200))),
           recording=rec)
    lines = [f"## {row.get('scenario_id', '')} frame {row.get('frame_index')}: **{outcome}**", "",
             "| field | value |", "|---|---|"]
    for k, v in row.items():
        if k.startswith("t_") or k == "error":
            continue
        if isinstance(v, float):
            v = "NaN" if math.isnan(v) else f"{v:.4g}"
        lines.append(f"| {k} | {v} |")
    rr.log(f"{OUTCOME}/summary", rr.TextDocument("\n".join(lines), media_type=rr.MediaType.MARKDOWN), recording=rec)
    if scalars:
        for ent, v in outcome_scalars(row).items():
            rr.log(ent, rr.Scalars(v), recording=rec)


def log_series_styles(rec: rr.RecordingStream) -> None:
    """Static names and colours of the ``errors/*`` and ``outcome/flags/*`` series."""
    for _, name in ERROR_SERIES:
        col = SERIES_COLOUR[name]
        rr.log(f"{ERRORS}/{name}", rr.SeriesLines(names=name, colors=col), rr.SeriesPoints(names=name, colors=col),
               static=True, recording=rec)
    for k in FLAGS:
        rr.log(f"{OUTCOME}/flags/{k}", rr.SeriesPoints(names=k, colors=SERIES_COLOUR[k], markers="circle"),
               static=True, recording=rec)


def log_frame(rec: rr.RecordingStream, record: FrameRecord, options: RecorderOptions,
              moving: dict[str, tuple[str, np.ndarray]]) -> dict[str, float]:
    """Log one frame's records (the caller has set the timelines).

    Args:
        rec: the recording.
        record: the frame's records.
        options: resolution and content.
        moving: {body name: (entity, reference pose T_world_body)} of the moving props; each is
            placed at its pose in ``record.extras[BODY_POSES]``, else at its reference pose.

    Returns:
        The row's scalar series (:func:`outcome_scalars`), for the caller to send as columns.
    """
    frame, truth = record.frame, record.truth
    if getattr(truth, "T_world_base", None) is not None:
        rr.log(CHAIR, transform(truth.T_world_base), recording=rec)
    if frame is not None:
        rr.log(CAMERA, transform(frame.T_world_cam), recording=rec)
    poses = record.extras.get(BODY_POSES)
    now = dict(poses.items()) if poses is not None else {}
    for name, (ent, T_ref) in moving.items():
        rr.log(ent, transform(now.get(name, T_ref)), recording=rec)
    intr = frame.intrinsics if frame is not None else None
    if frame is not None:
        if frame.rgb is not None:
            rr.log(RGB, rr.Image(frame.rgb) if options.jpeg_quality is None else jpeg(frame.rgb, options.jpeg_quality),
                   recording=rec)
        k = options.depth_stride
        rr.log(DEPTH, rr.DepthImage(depth_mm(frame.depth[::k, ::k]), meter=1000.0, colormap="turbo"), recording=rec)
        if options.clean_depth and record.clean_depth is not None:
            rr.log(DEPTH_CLEAN, rr.DepthImage(depth_mm(record.clean_depth[::k, ::k]), meter=1000.0, colormap="turbo"),
                   recording=rec)
        log_cloud(rec, frame, options.cloud_stride)
    log_detections(rec, tuple(getattr(record.result, "detections", ()) or ()), intr)
    if intr is not None and getattr(truth, "ramps_cam", None) is not None:
        log_truth_in_image(rec, truth.ramps_cam, intr)
    log_outcome(rec, record.row, scalars=False)
    return outcome_scalars(record.row)
