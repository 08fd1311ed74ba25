"""stream_obstacles: a rendered line-laser frame (wheelchair rig, a box ahead) written as a colour Image +
CameraInfo + tf_static bag, streamed, gives the laser pipeline's measurement on the image directly;
the obstacle boxes are written as a MarkerArray that reads back."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks.rosio import messages as M
from benchmarks.rosio.stream import OBSTACLE_MARKERS, ResultWriter, stream_obstacles
from benchmarks.rosio.writer import BagWriter
from core.errors import WheelsimError


@pytest.fixture(scope="module")
def laser_frame():
    from benchmarks.table3_calibration import true_plane_cam
    from scenarios.model import ObstacleSpec
    from sim.laser import LaserCamera
    from sim.laser_scene import build_laser_scene, capture, load_rig
    from sim.render import Renderer

    rig = load_rig("wheelchair")
    sc = build_laser_scene(rig, obstacles=(ObstacleSpec(kind="box", x_m=1.2, y_m=0.0, size_m=(0.3, 0.5, 0.4)),))
    intr = rig.intrinsics
    with Renderer(sc.model, intr.width, intr.height) as r:
        cap = capture(sc, r, np.random.default_rng(0), LaserCamera().noiseless(), truth_rays=0)
    return cap, true_plane_cam(rig, "laser")


@pytest.mark.parametrize("name", ["laser.bag", "laser.mcap"])
def test_stream_obstacles_equals_the_pipeline_on_the_image(laser_frame, tmp_path, name):
    from perception.laser import GREEN_532, extract_stripe, measure_obstacles, triangulate

    cap, plane = laser_frame
    bag = tmp_path / name
    with BagWriter(bag) as w:
        ts = w.typestore
        w.write("/tf_static", M.tf_message(ts, [("base_link", "laser_cam", cap.T_base_cam)], 1), 1)
        for k in range(2):
            t = 1_000_000_000 + k * 50_000_000
            w.write("/laser_cam/camera_info", M.camera_info(ts, cap.intrinsics, t, "laser_cam"), t)
            w.write("/laser_cam/image_raw", M.rgb_image(ts, cap.image.rgb, t, "laser_cam"), t)
    got = list(stream_obstacles(bag, "/laser_cam/image_raw", plane))
    direct = measure_obstacles(triangulate(extract_stripe(cap.image.rgb, GREEN_532), cap.intrinsics, plane),
                               cap.T_base_cam)
    assert direct.obstacles, "the box must be seen"
    assert len(got) == 2
    for r in got:
        assert r.error is None
        np.testing.assert_allclose(r.T_base_cam, cap.T_base_cam, atol=1e-9)
        assert len(r.measurement.obstacles) == len(direct.obstacles) and r.measurement.n_floor == direct.n_floor
        for a, b in zip(r.measurement.obstacles, direct.obstacles):  # T_base_cam went through a quaternion
            da, db = a.to_dict(), b.to_dict()
            assert da.keys() == db.keys()
            for k in da:
                np.testing.assert_allclose(da[k], db[k], atol=1e-6, err_msg=k)
    from benchmarks.rosio.detect_cli import obstacle_message_json

    line = obstacle_message_json(got[0])
    assert line["n_obstacles"] == len(direct.obstacles) and line["stamp_ns"] == 1_000_000_000
    out = tmp_path / ("res_" + name)
    with ResultWriter(out) as rw:
        for r in got:
            rw.write_obstacles(r)
    from rosbags.highlevel import AnyReader

    with AnyReader([out]) as rd:
        assert rd.topics[OBSTACLE_MARKERS].msgcount == 2
        for conn, _, raw in rd.messages():
            m = rd.deserialize(raw, conn.msgtype)
            boxes = [x for x in m.markers if x.type == 1]
            assert len(boxes) == len(direct.obstacles) and m.markers[0].action == 3
            o = direct.obstacles[0]
            assert boxes[0].pose.position.x == pytest.approx(o.distance_m + max(o.depth_m, 0.02) / 2, abs=1e-6)
            assert boxes[0].header.frame_id == "base_link"


def test_stream_obstacles_needs_a_colour_topic_and_a_pose(laser_frame, tmp_path):
    cap, plane = laser_frame
    bag = tmp_path / "nopose.mcap"
    with BagWriter(bag) as w:
        ts = w.typestore
        w.write("/cam/camera_info", M.camera_info(ts, cap.intrinsics, 5, "cam"), 5)
        w.write("/cam/image_raw", M.rgb_image(ts, cap.image.rgb, 5, "cam"), 5)
        w.write("/cam/depth", M.depth_image(ts, cap.depth, 5, "cam"), 5)
    with pytest.raises(WheelsimError, match="no camera pose"):
        list(stream_obstacles(bag, "/cam/image_raw", plane))
    with pytest.raises(WheelsimError, match="needs a colour image"):
        list(stream_obstacles(bag, "/cam/depth", plane, T_base_cam=cap.T_base_cam, info_topic="/cam/camera_info"))
    (r,) = list(stream_obstacles(bag, "/cam/image_raw", plane, T_base_cam=cap.T_base_cam))
    assert r.measurement.obstacles
