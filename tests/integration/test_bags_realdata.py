"""The real recordings in ../shared/realdata converted to bags (as a ROS driver would publish them) and
streamed: the same detector results as the file readers give (skipped when the folder is absent).

* Kinect v2 (stairs_kinect2_zhao): the organized PCD's own bytes (x y z float32 + rgba uint32,
  16-byte points) as a PointCloud2 in a ROS 1 bag, with an Imu whose acceleration is gravity in the
  PCD frame (-x is up there, PROVENANCE.md); the 16-bit depth PNG as a 16UC1 Image + CameraInfo
  (measured intrinsics) in an MCAP.
* RealSense D415 (wheelchair_flat_d415): the 16-bit depth PNG as 16UC1 in a ROS 2 sqlite3 bag.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from benchmarks.rosio import messages as M
from benchmarks.rosio.stream import stream_ramps
from benchmarks.rosio.writer import BagWriter
from core.frame import CameraIntrinsics, Frame, depth_to_points
from core.io_readers import read_depth_png, read_point_cloud
from perception import RampParams, detect_ramps

REALDATA = Path(__file__).resolve().parents[3] / "shared" / "realdata"
KINECT = REALDATA / "stairs_kinect2_zhao"
D415 = REALDATA / "wheelchair_flat_d415"
KINECT_INTR = CameraIntrinsics(512, 424, 365.3, 365.3, 254.7, 208.55)
KINECT_R0 = np.array([[0.0683, 0.2252, 0.9719], [-0.2822, -0.9300, 0.2353], [0.9569, -0.2904, 0.0]])
D415_INTR = CameraIntrinsics(1280, 720, 1000.0, 1000.0, 639.5, 359.5)

pytestmark = pytest.mark.realdata


def _need(folder: Path) -> None:
    if not folder.is_dir():
        pytest.skip("../shared/realdata is absent")


def _same(a, b) -> None:
    assert a.reason == b.reason and len(a.detections) == len(b.detections)
    for x, y in zip(a.detections, b.detections):
        assert x.to_dict() == y.to_dict()
    np.testing.assert_array_equal(a.cleared_points, b.cleared_points)


def _pcd_as_pointcloud2(ts, pcd: Path, stamp_ns: int, frame_id: str):
    """The binary PCD's point records, byte for byte, as a PointCloud2 (x y z F, rgba U)."""
    raw = pcd.read_bytes()
    body = raw[raw.index(b"DATA binary\n") + len(b"DATA binary\n"):]
    W, H, step = 512, 424, 16
    assert len(body) >= W * H * step  # (the files carry 3912 bytes of zero padding after the points)
    body = body[:W * H * step]
    fields = [M.make(ts, "sensor_msgs/msg/PointField", name=n, offset=o, datatype=dt, count=1)
              for n, o, dt in (("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("rgba", 12, 6))]
    return M.make(ts, "sensor_msgs/msg/PointCloud2", header=M.header(ts, stamp_ns, frame_id), height=H, width=W,
                  fields=fields, is_bigendian=False, point_step=step, row_step=W * step,
                  data=np.frombuffer(body, np.uint8), is_dense=False)


def _png_as_16uc1(ts, png: Path, stamp_ns: int, frame_id: str):
    import cv2

    img = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
    assert img.dtype == np.uint16
    H, W = img.shape
    return M.make(ts, "sensor_msgs/msg/Image", header=M.header(ts, stamp_ns, frame_id), height=H, width=W,
                  encoding="16UC1", is_bigendian=False, step=2 * W,
                  data=np.frombuffer(img.astype("<u2").tobytes(), np.uint8))


def test_kinect_v2_organized_cloud_through_a_ros1_bag(tmp_path):
    _need(KINECT)
    bag = tmp_path / "kinect.bag"
    with BagWriter(bag) as w:
        for k, fr in enumerate(("0000", "0001")):
            t = 1_000_000_000 * (k + 1)
            w.write("/imu", M.imu(w.typestore, [-1.0, 0.0, 0.0], t, "kinect_pcd"), t)
            w.write("/kinect2/points", _pcd_as_pointcloud2(w.typestore, KINECT / f"{fr}_cloud.pcd", t, "kinect_pcd"), t)
    params = RampParams.default()
    got = list(stream_ramps(bag, "/kinect2/points", params, imu_topic="/imu"))
    assert len(got) == 2
    for fr, r in zip(("0000", "0001"), got):
        assert r.error is None and r.sample.points.shape == (424, 512, 3)
        np.testing.assert_allclose(r.up, [-1, 0, 0])
        from_file = read_point_cloud(KINECT / f"{fr}_cloud.pcd")
        np.testing.assert_array_equal(r.sample.points, from_file)  # the 109 all-zero points kept, as the file reader does
        _same(detect_ramps(from_file, params, up_cam=np.array([-1.0, 0.0, 0.0])), r.result)
        assert not r.result.detections  # a staircase: no ramp (tests/integration/test_detect_ramp_cli.py)


def test_kinect_v2_depth_png_through_an_mcap(tmp_path):
    _need(KINECT)
    bag = tmp_path / "kinect.mcap"
    with BagWriter(bag) as w:
        t = 1_000_000_000
        w.write("/kinect2/sd/camera_info", M.camera_info(w.typestore, KINECT_INTR, t, "kinect2_ir_optical_frame"), t)
        w.write("/kinect2/sd/image_depth", _png_as_16uc1(w.typestore, KINECT / "0000_depth.png", t,
                                                          "kinect2_ir_optical_frame"), t)
    up = -KINECT_R0[0] / np.linalg.norm(KINECT_R0[0])
    (r,) = list(stream_ramps(bag, "/kinect2/sd/image_depth", up=up))
    depth = read_depth_png(KINECT / "0000_depth.png", KINECT_INTR)
    np.testing.assert_array_equal(r.sample.frame.depth, depth)
    frame = Frame(depth=depth, intrinsics=KINECT_INTR, T_world_cam=np.eye(4))
    _same(detect_ramps(frame, RampParams.default(), up_cam=up), r.result)


@pytest.mark.parametrize("sample", ["sample1", "sample2"])
def test_d415_depth_through_a_ros2_sqlite3_bag(sample, tmp_path):
    _need(D415)
    import cv2

    png = D415 / f"{sample}_depth_u16.png"
    depth = read_depth_png(png, D415_INTR)
    label = cv2.imread(str(D415 / f"{sample}_label.png"), cv2.IMREAD_UNCHANGED)
    P = depth_to_points(depth, D415_INTR)
    m = (label == 1) & np.isfinite(P).all(axis=2) & (P[..., 2] < 4.0)
    X = P[m].astype(np.float64)
    n = np.linalg.eigh((X - X.mean(0)).T @ (X - X.mean(0)))[1][:, 0]
    up = -n if n @ X.mean(0) > 0 else n  # the hand-labelled drivable floor's normal, facing the camera
    bag = tmp_path / "d415"
    with BagWriter(bag) as w:
        t = 1_000_000_000
        w.write("/camera/depth/camera_info", M.camera_info(w.typestore, D415_INTR, t, "d415_depth_optical_frame"), t)
        w.write("/camera/depth/image_rect_raw", _png_as_16uc1(w.typestore, png, t, "d415_depth_optical_frame"), t)
    (r,) = list(stream_ramps(bag, "/camera/depth/image_rect_raw", up=up))
    np.testing.assert_array_equal(r.sample.frame.depth, depth)
    direct = detect_ramps(Frame(depth=depth, intrinsics=D415_INTR, T_world_cam=np.eye(4)), RampParams.default(),
                          up_cam=up)
    _same(direct, r.result)
    if sample == "sample1":
        assert not r.result.detections
