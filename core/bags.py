"""Reading ROS recordings (ROS 1 ``.bag``, ROS 2 sqlite3 and MCAP) with ``rosbags``, no ROS needed.

Decoded (to SI units, in the message's own ``frame_id``; details in docs/ros.md): PointCloud2 of
any x/y/z float layout, organized or not; depth Images (16UC1 mm, 32FC1 m) with their CameraInfo;
colour Images; the up vector from an Imu (gravity) through tf; ``T_base_cam`` from tf/tf_static.

Errors a user can fix (missing file, wrong or missing topic, unknown encoding, truncated file)
raise :class:`core.errors.WheelsimError` naming the file, topic or message and what was expected.
One bad message in the middle of a stream does not stop it: it is yielded as a
:class:`BagSample` with ``error`` set (the caller reports and skips it).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from core.bags_mapped import messages
from core.errors import WheelsimError
from core.frame import CameraIntrinsics, Frame

CLOUD_TYPE = "sensor_msgs/msg/PointCloud2"
IMAGE_TYPE = "sensor_msgs/msg/Image"
INFO_TYPE = "sensor_msgs/msg/CameraInfo"
IMU_TYPE = "sensor_msgs/msg/Imu"
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")
STREAM_TYPES = (CLOUD_TYPE, IMAGE_TYPE)
DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")
COLOUR_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8")

#: sensor_msgs/PointField datatype -> numpy base type.
_FIELD_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a bag: name, ROS 2-style message type (``pkg/msg/Name``), message count."""

    name: str
    msgtype: str
    count: int


@dataclass(frozen=True)
class BagSample:
    """One message of the streamed topic, decoded.

    Attributes:
        index: position of the message within its topic (0-based, bad messages included).
        stamp_ns: the header stamp in nanoseconds (the bag's log time when the header's is 0).
        log_time_ns: the time the message was recorded, nanoseconds.
        frame_id: the header's frame (the frame of ``points`` / ``frame``).
        points: PointCloud2 topics: (H, W, 3) float32 for organized clouds (NaN or all-zero =
            missing) or (N, 3) float32 (valid points only), metres; None otherwise.
        frame: depth image topics: the Frame (depth in metres, NaN missing; ``T_world_cam`` is
            the identity: a bag has no world); None otherwise.
        rgb: colour image topics: (H, W, 3) uint8 RGB; None otherwise.
        intrinsics: image topics: the camera's intrinsics (from its CameraInfo); None for clouds.
        up: (3,) unit up direction (against gravity) in ``frame_id`` coordinates, or None when
            the bag gives none (no IMU topic asked, and no tf to the base frame).
        up_source: ``"imu"``, ``"tf"`` or ``""``.
        T_base_cam: 4x4 transform mapping ``frame_id`` coordinates into the base frame, when tf
            has a chain between them; else None.
        error: why this message could not be decoded (then ``points`` and ``frame`` are None).
    """

    index: int
    stamp_ns: int
    log_time_ns: int
    frame_id: str
    points: np.ndarray | None = None
    frame: Frame | None = None
    rgb: np.ndarray | None = None
    intrinsics: CameraIntrinsics | None = None
    up: np.ndarray | None = None
    up_source: str = ""
    T_base_cam: np.ndarray | None = None
    error: str | None = None

    @property
    def data(self):
        """What the detectors take: the Frame of a depth image, the RGB of a colour image, else the points."""
        if self.frame is not None:
            return self.frame
        return self.rgb if self.rgb is not None else self.points


# --------------------------------------------------------------------------------------------
# single messages


def _stamp_ns(header) -> int:
    st = header.stamp
    return int(st.sec) * 1_000_000_000 + int(st.nanosec)


def pointcloud2_xyz(msg) -> np.ndarray:
    """x, y, z of a ``sensor_msgs/PointCloud2`` as float32 metres.

    Returns:
        (H, W, 3) for an organized cloud (height > 1), points kept in place as the message has
        them (a missing point is NaN or all zero, the detectors' rule, as in ``core.io_readers``);
        else (N, 3) with the non-finite and all-zero points dropped. For the common layout (x y z
        float32 at offsets 0, 4, 8, native byte order) the organized grid is a read-only view of
        the message's buffer.

    Raises:
        WheelsimError: no float x/y/z fields, or a data buffer shorter than the header says.
    """
    fields = {f.name: f for f in msg.fields}
    missing = [n for n in ("x", "y", "z") if n not in fields]
    if missing:
        raise WheelsimError(f"PointCloud2: expected fields x, y, z; missing {missing} "
                            f"(has {sorted(fields)})")
    endian = ">" if msg.is_bigendian else "<"
    formats, offsets = [], []
    for n in ("x", "y", "z"):
        f = fields[n]
        if f.datatype not in (7, 8):
            raise WheelsimError(f"PointCloud2: field {n}: expected float32 (7) or float64 (8), got datatype {f.datatype}")
        formats.append(endian + _FIELD_DTYPES[f.datatype])
        offsets.append(int(f.offset))
    H, W, step, row_step = int(msg.height), int(msg.width), int(msg.point_step), int(msg.row_step)
    buf = np.asarray(msg.data, dtype=np.uint8)
    if H * W == 0:
        return np.zeros((0, 3), np.float32)
    end = max(o + np.dtype(f).itemsize for o, f in zip(offsets, formats))
    if step < end or row_step < W * step or buf.size < (H - 1) * row_step + W * step:
        raise WheelsimError(f"PointCloud2: {H}x{W} points of {step} bytes (rows of {row_step}) need "
                            f"{(H - 1) * row_step + W * step} bytes, the message holds {buf.size}")
    f32 = np.dtype("<f4") if endian == "<" else np.dtype(">f4")
    if (offsets == [0, 4, 8] and all(np.dtype(f) == f32 for f in formats) and step % 4 == 0
            and row_step % 4 == 0 and f32.isnative):
        # the common layout (PCL, every RGB-D driver): a read-only float32 view of the message's
        # buffer, no copy (decoding a 640x480 cloud would otherwise cost a few ms per message)
        pts = np.ndarray((H, W, 3), dtype=np.float32, buffer=buf, strides=(row_step, step, 4))
        pts.setflags(write=False)
    else:
        dt = np.dtype({"names": ["x", "y", "z"], "formats": formats, "offsets": offsets, "itemsize": step})
        rec = np.ndarray((H, W), dtype=dt, buffer=buf, strides=(row_step, step))
        pts = np.empty((H, W, 3), np.float32)
        for k, n in enumerate(("x", "y", "z")):
            pts[..., k] = rec[n]
    if H > 1:
        return pts
    flat = pts.reshape(-1, 3)
    return flat[np.isfinite(flat).all(axis=1) & (flat != 0).any(axis=1)]


def image_depth(msg) -> np.ndarray:
    """(H, W) float32 z-depth in metres of a ``sensor_msgs/Image`` (NaN = missing).

    ``16UC1`` / ``mono16``: millimetres, 0 and 65535 missing; ``32FC1``: metres, 0 and non-finite
    missing. Rows may be padded (``step``); either byte order.

    Raises:
        WheelsimError: another encoding, or a data buffer shorter than ``height * step``.
    """
    enc = str(msg.encoding)
    if enc not in DEPTH_ENCODINGS:
        raise WheelsimError(f"Image: unknown depth encoding {enc!r}; expected 16UC1 (mm) or 32FC1 (m)")
    H, W, step = int(msg.height), int(msg.width), int(msg.step)
    base = np.dtype((">" if msg.is_bigendian else "<") + ("f4" if enc == "32FC1" else "u2"))
    buf = np.asarray(msg.data, dtype=np.uint8)
    if step < W * base.itemsize or buf.size < H * step:
        raise WheelsimError(f"Image: {W}x{H} {enc} needs rows of >= {W * base.itemsize} bytes and "
                            f"{H * step} bytes in all; step is {step}, the message holds {buf.size}")
    raw = np.ndarray((H, W), dtype=base, buffer=buf, strides=(step, base.itemsize))
    if enc == "32FC1":
        d = raw.astype(np.float32)
        d[~np.isfinite(d) | (d <= 0)] = np.nan
        return d
    d = raw.astype(np.float32) * np.float32(0.001)
    d[(raw == 0) | (raw == 65535)] = np.nan
    return d


def image_rgb(msg) -> np.ndarray:
    """(H, W, 3) uint8 RGB of a colour ``sensor_msgs/Image`` (rgb8, bgr8, rgba8, bgra8, mono8).

    Raises:
        WheelsimError: another encoding, or a data buffer shorter than ``height * step``.
    """
    enc = str(msg.encoding).lower()
    if enc not in COLOUR_ENCODINGS:
        raise WheelsimError(f"Image: unknown colour encoding {msg.encoding!r}; expected one of {COLOUR_ENCODINGS}")
    ch = {"rgb8": 3, "bgr8": 3, "rgba8": 4, "bgra8": 4, "mono8": 1}[enc]
    H, W, step = int(msg.height), int(msg.width), int(msg.step)
    buf = np.asarray(msg.data, dtype=np.uint8)
    if step < W * ch or buf.size < H * step:
        raise WheelsimError(f"Image: {W}x{H} {enc} needs rows of >= {W * ch} bytes and {H * step} bytes in all; "
                            f"step is {step}, the message holds {buf.size}")
    raw = np.ndarray((H, W, ch), dtype=np.uint8, buffer=buf, strides=(step, ch, 1))
    if ch == 1:
        return np.repeat(raw, 3, axis=2)
    rgb = raw[..., :3] if enc.startswith("rgb") else raw[..., 2::-1]
    return np.ascontiguousarray(rgb)


def camera_info_intrinsics(msg) -> CameraIntrinsics:
    """Pinhole intrinsics of a ``sensor_msgs/CameraInfo`` (ROS 1 ``K`` or ROS 2 ``k``)."""
    K = getattr(msg, "k", None)
    if K is None:
        K = getattr(msg, "K", None)
    K = np.asarray(K, dtype=np.float64).reshape(-1)
    if K.size != 9:
        raise WheelsimError(f"CameraInfo: expected K with 9 numbers, got {K.size}")
    return CameraIntrinsics(int(msg.width), int(msg.height), float(K[0]), float(K[4]), float(K[2]), float(K[5]))


def imu_up(msg) -> np.ndarray:
    """(3,) unit up vector in the IMU's frame: its linear acceleration (the reaction to gravity at
    rest) normalised. Raises WheelsimError for a zero or non-finite acceleration."""
    a = msg.linear_acceleration
    v = np.array([a.x, a.y, a.z], dtype=np.float64)
    n = float(np.linalg.norm(v))
    if not np.isfinite(v).all() or n < 1e-6:
        raise WheelsimError(f"Imu: linear_acceleration {v.tolist()} gives no up direction (zero or non-finite)")
    return v / n


def transform_matrix(tr) -> np.ndarray:
    """4x4 matrix of a ``geometry_msgs/Transform`` (translation + quaternion, normalised)."""
    from scipy.spatial.transform import Rotation

    q = tr.rotation
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    T[:3, 3] = [tr.translation.x, tr.translation.y, tr.translation.z]
    return T


class TfBuffer:
    """The latest transform of every (parent, child) edge from ``tf`` and ``tf_static``.

    No interpolation: a stream of detections needs the mount (static) and, at most, the latest
    pose. ``lookup(target, source)`` walks the tree in either direction.
    """

    def __init__(self) -> None:
        self._edges: dict[str, tuple[str, np.ndarray]] = {}  # child -> (parent, T_parent_child)

    def add(self, msg) -> None:
        """Add every transform of a ``tf2_msgs/TFMessage``."""
        for ts in msg.transforms:
            child = str(ts.child_frame_id).lstrip("/")
            parent = str(ts.header.frame_id).lstrip("/")
            if child and parent and child != parent:
                self._edges[child] = (parent, transform_matrix(ts.transform))

    def _to_root(self, frame: str) -> list[tuple[str, np.ndarray]]:
        chain, T, seen = [(frame, np.eye(4))], np.eye(4), {frame}
        while frame in self._edges:
            parent, T_pc = self._edges[frame]
            if parent in seen:
                break
            T = T_pc @ T
            chain.append((parent, T))
            seen.add(parent)
            frame = parent
        return chain

    def lookup(self, target: str, source: str) -> np.ndarray | None:
        """``T_target_source`` (maps source coordinates into target), or None without a chain."""
        target, source = target.lstrip("/"), source.lstrip("/")
        if target == source:
            return np.eye(4)
        up_s = dict(self._to_root(source))  # frame -> T_frame_source
        for frame, T_frame_target in self._to_root(target):
            if frame in up_s:
                return np.linalg.inv(T_frame_target) @ up_s[frame]
        return None


# --------------------------------------------------------------------------------------------
# bags


def _open_reader(path: Path):
    from core.bags_open import CachedAnyReader  # rosbags' AnyReader, its type store cached per process

    if not path.exists():
        raise WheelsimError(f"{path}: bag not found (expected a ROS 1 .bag, a ROS 2 bag directory, a .db3 or a .mcap)")
    try:
        reader = CachedAnyReader([path])
        reader.open()
    except WheelsimError:
        raise
    except Exception as exc:  # rosbags' reader errors, struct errors of a truncated file, ...
        raise WheelsimError(f"{path}: not a readable ROS bag (truncated or not a bag?): {exc}") from None
    return reader


def bag_topics(path: str | Path) -> dict[str, TopicInfo]:
    """Topics of a bag: name -> :class:`TopicInfo`."""
    reader = _open_reader(Path(path))
    try:
        return {n: TopicInfo(n, t.msgtype or "", int(t.msgcount)) for n, t in reader.topics.items()}
    finally:
        reader.close()


def _topic_list(topics: dict) -> str:
    return ", ".join(f"{n} ({t.msgtype})" for n, t in sorted(topics.items())) or "(none)"


def _info_topic_for(topic: str, topics: dict) -> str | None:
    """The CameraInfo topic beside an image topic (``.../image_raw`` -> ``.../camera_info``)."""
    ns = topic.rsplit("/", 1)[0]
    while True:
        cand = f"{ns}/camera_info"
        if cand in topics and topics[cand].msgtype == INFO_TYPE:
            return cand
        if not ns:
            break
        ns = ns.rsplit("/", 1)[0]
    infos = [n for n, t in topics.items() if t.msgtype == INFO_TYPE]
    return infos[0] if len(infos) == 1 else None


def read_stream(path: str | Path, topic: str, *, imu_topic: str | None = None, info_topic: str | None = None,
                base_frame: str = "base_link", on_open=None) -> Iterator[BagSample]:
    """Decode every message of ``topic`` (PointCloud2, depth or colour Image), in recording order.

    Args:
        path: a ROS 1 ``.bag``, a ROS 2 bag directory, or a ``.db3`` / ``.mcap`` file.
        topic: the PointCloud2, depth Image (16UC1 mm, 32FC1 m) or colour Image topic to stream.
        imu_topic: a ``sensor_msgs/Imu`` topic: each sample's ``up`` comes from the latest IMU
            message before it, rotated into the sample's frame through tf.
        info_topic: the CameraInfo of a depth image topic (default: the ``camera_info`` beside it).
        base_frame: the robot base frame (z up) for ``T_base_cam`` and, without an IMU, ``up``.
        on_open: optional callable given the bag's topics (name -> :class:`TopicInfo`) once the
            bag is open and the topics are checked (e.g. to size a progress bar without opening
            the bag twice).

    Yields:
        One :class:`BagSample` per message of ``topic`` (with ``error`` set for a bad one).

    Raises:
        WheelsimError: missing or unreadable bag, a topic missing or of the wrong type, no
            CameraInfo for an image topic, an IMU whose frame tf cannot relate to the sensor's,
            or a file that ends in the middle (truncated).
    """
    path = Path(path)
    reader = _open_reader(path)
    try:
        topics = reader.topics
        if topic not in topics:
            raise WheelsimError(f"{path}: topic {topic!r} not in the bag; it has {_topic_list(topics)}")
        mtype = topics[topic].msgtype
        if mtype not in STREAM_TYPES:
            raise WheelsimError(f"{path}: topic {topic}: expected sensor_msgs/PointCloud2 or a depth "
                                f"sensor_msgs/Image, got {mtype}")
        wanted = {topic}
        if imu_topic:
            if imu_topic not in topics or topics[imu_topic].msgtype != IMU_TYPE:
                got = topics[imu_topic].msgtype if imu_topic in topics else "no such topic"
                raise WheelsimError(f"{path}: --imu-topic {imu_topic}: expected sensor_msgs/Imu, got {got}")
            wanted.add(imu_topic)
        if mtype == IMAGE_TYPE:
            info_topic = info_topic or _info_topic_for(topic, topics)
            if not info_topic or info_topic not in topics or topics[info_topic].msgtype != INFO_TYPE:
                raise WheelsimError(f"{path}: depth image topic {topic} needs a sensor_msgs/CameraInfo topic "
                                    f"(looked for {info_topic or topic.rsplit('/', 1)[0] + '/camera_info'}); "
                                    f"the bag has {_topic_list(topics)}")
            wanted.add(info_topic)
        if on_open is not None:
            on_open({n: TopicInfo(n, t.msgtype or "", int(t.msgcount)) for n, t in topics.items()})
        tf_topics = {n for n, t in topics.items() if t.msgtype in TF_TYPES}
        wanted |= tf_topics
        conns = [c for c in reader.connections if c.topic in wanted]
        yield from _stream(reader, conns, path, topic, mtype, imu_topic, info_topic, tf_topics, base_frame)
    finally:
        reader.close()


def _stream(reader, conns, path, topic, mtype, imu_topic, info_topic, tf_topics, base_frame) -> Iterator[BagSample]:
    tf = TfBuffer()
    imu: tuple[str, np.ndarray] | None = None
    intr: CameraIntrinsics | None = None
    pending: deque = deque()  # images that came before the first CameraInfo
    index = 0
    it = messages(reader, conns)  # zero-copy where it can (core.bags_mapped), else rosbags'
    while True:
        try:
            conn, log_ns, raw = next(it)
        except StopIteration:
            break
        except Exception as exc:  # the storage ended in the middle of a record
            raise WheelsimError(f"{path}: could not read past message {index} of {topic} "
                                f"(truncated or corrupt bag?): {exc}") from None
        if conn.topic != topic:
            try:
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.topic in tf_topics:
                    tf.add(msg)
                elif conn.topic == imu_topic:
                    imu = (str(msg.header.frame_id).lstrip("/"), imu_up(msg))
                elif conn.topic == info_topic and intr is None:
                    intr = camera_info_intrinsics(msg)
            except Exception:  # an auxiliary message that does not decode: keep the previous one
                continue
            while intr is not None and pending:
                yield _sample(reader, *pending.popleft(), mtype, intr, tf, imu, imu_topic, base_frame, path)
            continue
        if mtype == IMAGE_TYPE and intr is None:
            pending.append((index, log_ns, raw, conn))
            index += 1
            continue
        yield _sample(reader, index, log_ns, raw, conn, mtype, intr, tf, imu, imu_topic, base_frame, path)
        index += 1
    if pending:
        raise WheelsimError(f"{path}: no sensor_msgs/CameraInfo on {info_topic} for the depth images of {topic}")


def _sample(reader, index, log_ns, raw, conn, mtype, intr, tf, imu, imu_topic, base_frame, path) -> BagSample:
    try:
        msg = reader.deserialize(raw, conn.msgtype)
        stamp = _stamp_ns(msg.header) or int(log_ns)
        frame_id = str(msg.header.frame_id).lstrip("/")
    except Exception as exc:
        return BagSample(index, int(log_ns), int(log_ns), "", error=f"message {index} does not deserialize "
                         f"as {conn.msgtype}: {exc}")
    try:
        points = frame = rgb = None
        if mtype == CLOUD_TYPE:
            points = pointcloud2_xyz(msg)
        else:
            if (int(msg.height), int(msg.width)) != (intr.height, intr.width):
                raise WheelsimError(f"Image is {msg.width}x{msg.height} but its CameraInfo says "
                                    f"{intr.width}x{intr.height}")
            if str(msg.encoding).lower() in COLOUR_ENCODINGS:
                rgb = image_rgb(msg)
            else:
                frame = Frame(depth=image_depth(msg), intrinsics=intr, T_world_cam=np.eye(4), timestamp=stamp * 1e-9,
                              frame_index=index, source=f"{path}:{conn.topic}")
    except WheelsimError as exc:
        return BagSample(index, stamp, int(log_ns), frame_id, error=f"message {index} ({conn.msgtype}): {exc}")
    T_base_cam = tf.lookup(base_frame, frame_id) if frame_id else None
    up, src = None, ""
    if imu_topic:
        if imu is None:
            return BagSample(index, stamp, int(log_ns), frame_id, error=f"message {index}: no Imu message on "
                             f"{imu_topic} before it (no up vector)")
        imu_frame, up_imu = imu
        T = tf.lookup(frame_id, imu_frame) if imu_frame and frame_id else np.eye(4)
        if T is None:
            raise WheelsimError(f"{path}: no tf between the IMU frame {imu_frame!r} and {conn.topic}'s frame "
                                f"{frame_id!r}; publish tf/tf_static or give --up x,y,z")
        up, src = T[:3, :3] @ up_imu, "imu"
    elif T_base_cam is not None:
        up, src = T_base_cam[:3, :3].T @ np.array([0.0, 0.0, 1.0]), "tf"
    if up is not None:
        up = up / np.linalg.norm(up)
    return BagSample(index, stamp, int(log_ns), frame_id, points=points, frame=frame, rgb=rgb,
                     intrinsics=intr if mtype == IMAGE_TYPE else None, up=up, up_source=src, T_base_cam=T_base_cam)
