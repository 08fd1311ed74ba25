"""ROS messages built from wheelsim's arrays, for ROS 1 and ROS 2 type stores alike.

:func:`make` builds any message of a ``rosbags`` type store from keyword fields and fills the rest
with the ROS defaults (zeros, empty strings and sequences), so one builder serves ROS 1 (Noetic:
``Header.seq``, ``CameraInfo.K``) and ROS 2 (Humble: ``CameraInfo.k``, the newer Marker fields):
field names are matched case-insensitively. Every builder takes stamps in nanoseconds and
arrays in SI units in the frame named by ``frame_id``.
"""

from __future__ import annotations

import math

import numpy as np

from core.errors import WheelsimError

_BASE_DTYPES = {"bool": np.bool_, "byte": np.uint8, "char": np.uint8, "int8": np.int8, "uint8": np.uint8,
                "int16": np.int16, "uint16": np.uint16, "int32": np.int32, "uint32": np.uint32, "int64": np.int64,
                "uint64": np.uint64, "float32": np.float32, "float64": np.float64}

#: nav2's translation of costmap values to OccupancyGrid (nav2_costmap_2d CostTranslationTable):
#: 0 free -> 0, 253 inscribed -> 99, 254 lethal -> 100, 255 unknown -> -1, 1..252 -> 1..98.
NAV2_TO_OCCUPANCY = np.array([0] + [1 + (97 * (i - 1)) // 251 for i in range(1, 253)] + [99, 100, -1], np.int8)


def _default(ts, spec):
    from rosbags.typesys.base import Nodetype

    kind, sub = spec
    if kind == Nodetype.BASE:
        name = sub[0]
        if name == "string":
            return ""
        return False if name == "bool" else _BASE_DTYPES[name](0).item()
    if kind == Nodetype.NAME:
        return make(ts, sub)
    inner, n = sub
    if inner[0] == Nodetype.BASE and inner[1][0] != "string":
        return np.zeros(n if kind == Nodetype.ARRAY else 0, _BASE_DTYPES[inner[1][0]])
    return [_default(ts, inner) for _ in range(n)] if kind == Nodetype.ARRAY else []


def make(ts, typename: str, **fields):
    """A message of ``typename`` (``pkg/msg/Name``) from ``ts`` with the given fields (names matched
    case-insensitively), the others at their defaults.

    Raises:
        WheelsimError: an unknown type or field.
    """
    if typename not in ts.fielddefs:
        raise WheelsimError(f"message type {typename} is not in the type store")
    _, defs = ts.fielddefs[typename]
    lower = {k.lower(): v for k, v in fields.items()}
    known = {name.lower() for name, _ in defs}
    unknown = set(lower) - known
    if unknown:
        raise WheelsimError(f"{typename}: unknown fields {sorted(unknown)}")
    kw = {name: lower[name.lower()] if name.lower() in lower else _default(ts, spec) for name, spec in defs}
    return ts.types[typename](**kw)


def stamp(ts, stamp_ns: int):
    return make(ts, "builtin_interfaces/msg/Time", sec=int(stamp_ns // 1_000_000_000),
                nanosec=int(stamp_ns % 1_000_000_000))


def header(ts, stamp_ns: int, frame_id: str):
    return make(ts, "std_msgs/msg/Header", stamp=stamp(ts, stamp_ns), frame_id=frame_id)


def quaternion_of(R: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation matrix (w >= 0)."""
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(np.asarray(R, dtype=np.float64)[:3, :3]).as_quat()
    return (x, y, z, w) if w >= 0 else (-x, -y, -z, -w)


def pose(ts, T: np.ndarray):
    x, y, z, w = quaternion_of(T)
    return make(ts, "geometry_msgs/msg/Pose", position=make(ts, "geometry_msgs/msg/Point", x=T[0, 3], y=T[1, 3], z=T[2, 3]),
                orientation=make(ts, "geometry_msgs/msg/Quaternion", x=x, y=y, z=z, w=w))


def pointcloud2(ts, points: np.ndarray, stamp_ns: int, frame_id: str, rgb: np.ndarray | None = None):
    """``sensor_msgs/PointCloud2`` of float32 x, y, z (and packed ``rgb`` when colours are given).

    Args:
        points: (H, W, 3) organized (NaN kept: ``is_dense`` False) or (N, 3), metres.
        rgb: matching (..., 3) uint8 colours, or None.
    """
    p = np.asarray(points, dtype=np.float32)
    if p.ndim not in (2, 3) or p.shape[-1] != 3:
        raise WheelsimError(f"pointcloud2: points: expected (N, 3) or (H, W, 3), got {p.shape}")
    H, W = (p.shape[0], p.shape[1]) if p.ndim == 3 else (1, p.shape[0])
    names = ["x", "y", "z"] + (["rgb"] if rgb is not None else [])
    rec = np.zeros((H, W), dtype=np.dtype({"names": names, "formats": ["<f4"] * len(names),
                                           "offsets": [0, 4, 8, 12][:len(names)], "itemsize": 16 if rgb is not None else 12}))
    flat = p.reshape(H, W, 3)
    rec["x"], rec["y"], rec["z"] = flat[..., 0], flat[..., 1], flat[..., 2]
    if rgb is not None:
        c = np.asarray(rgb, dtype=np.uint32).reshape(H, W, 3)
        rec["rgb"] = ((c[..., 0] << 16) | (c[..., 1] << 8) | c[..., 2]).view(np.float32)
    fields = [make(ts, "sensor_msgs/msg/PointField", name=n, offset=o, datatype=7, count=1)
              for n, o in zip(names, [0, 4, 8, 12])]
    step = rec.dtype.itemsize
    return make(ts, "sensor_msgs/msg/PointCloud2", header=header(ts, stamp_ns, frame_id), height=H, width=W,
                fields=fields, is_bigendian=False, point_step=step, row_step=step * W,
                data=np.frombuffer(rec.tobytes(), np.uint8), is_dense=bool(np.isfinite(p).all()))


def depth_image(ts, depth: np.ndarray, stamp_ns: int, frame_id: str, encoding: str = "32FC1"):
    """``sensor_msgs/Image`` of a z-depth image in metres (NaN missing): ``32FC1`` metres (NaN
    kept) or ``16UC1`` millimetres (0 = missing, rounded, clipped to 65534)."""
    d = np.asarray(depth, dtype=np.float32)
    if encoding == "32FC1":
        arr = d.astype("<f4")
    elif encoding == "16UC1":
        mm = np.nan_to_num(d.astype(np.float64) * 1000.0, nan=0.0)
        arr = np.clip(np.rint(mm), 0, 65534).astype("<u2")
    else:
        raise WheelsimError(f"depth_image: encoding: expected 32FC1 or 16UC1, got {encoding!r}")
    H, W = arr.shape
    return make(ts, "sensor_msgs/msg/Image", header=header(ts, stamp_ns, frame_id), height=H, width=W,
                encoding=encoding, is_bigendian=False, step=W * arr.itemsize,
                data=np.frombuffer(arr.tobytes(), np.uint8))


def rgb_image(ts, rgb: np.ndarray, stamp_ns: int, frame_id: str):
    """``sensor_msgs/Image`` ``rgb8`` of an (H, W, 3) uint8 image."""
    a = np.ascontiguousarray(rgb, dtype=np.uint8)
    H, W = a.shape[:2]
    return make(ts, "sensor_msgs/msg/Image", header=header(ts, stamp_ns, frame_id), height=H, width=W,
                encoding="rgb8", is_bigendian=False, step=3 * W, data=a.reshape(-1).copy())


def camera_info(ts, intr, stamp_ns: int, frame_id: str):
    """``sensor_msgs/CameraInfo``: plumb-bob, no distortion (wheelsim renders pinhole images)."""
    info = intr.to_camera_info(frame_id)
    return make(ts, "sensor_msgs/msg/CameraInfo", header=header(ts, stamp_ns, frame_id), height=info["height"],
                width=info["width"], distortion_model="plumb_bob", D=np.zeros(5), K=np.array(info["K"]),
                R=np.array(info["R"]), P=np.array(info["P"]))


def imu(ts, up: np.ndarray, stamp_ns: int, frame_id: str, R_world_imu: np.ndarray | None = None,
        g: float = 9.80665):
    """``sensor_msgs/Imu`` at rest: linear acceleration ``g * up`` (the reaction to gravity) in the
    IMU frame, zero angular velocity; the orientation when ``R_world_imu`` is given (else unknown:
    covariance[0] = -1, as REP-145 asks)."""
    u = np.asarray(up, dtype=np.float64)
    u = u / np.linalg.norm(u)
    ocov = np.zeros(9)
    if R_world_imu is None:
        ocov[0] = -1.0
        q = make(ts, "geometry_msgs/msg/Quaternion", w=1.0)
    else:
        x, y, z, w = quaternion_of(R_world_imu)
        q = make(ts, "geometry_msgs/msg/Quaternion", x=x, y=y, z=z, w=w)
    return make(ts, "sensor_msgs/msg/Imu", header=header(ts, stamp_ns, frame_id), orientation=q,
                orientation_covariance=ocov, angular_velocity=make(ts, "geometry_msgs/msg/Vector3"),
                linear_acceleration=make(ts, "geometry_msgs/msg/Vector3", x=g * u[0], y=g * u[1], z=g * u[2]))


def tf_message(ts, transforms: list[tuple[str, str, np.ndarray]], stamp_ns: int):
    """``tf2_msgs/TFMessage`` of (parent, child, T_parent_child) triples."""
    out = []
    for parent, child, T in transforms:
        x, y, z, w = quaternion_of(T)
        tr = make(ts, "geometry_msgs/msg/Transform",
                  translation=make(ts, "geometry_msgs/msg/Vector3", x=T[0, 3], y=T[1, 3], z=T[2, 3]),
                  rotation=make(ts, "geometry_msgs/msg/Quaternion", x=x, y=y, z=z, w=w))
        out.append(make(ts, "geometry_msgs/msg/TransformStamped", header=header(ts, stamp_ns, parent),
                        child_frame_id=child, transform=tr))
    return make(ts, "tf2_msgs/msg/TFMessage", transforms=out)


def occupancy_grid(ts, costs: np.ndarray, resolution_m: float, origin: np.ndarray, stamp_ns: int, frame_id: str):
    """``nav_msgs/OccupancyGrid`` of a nav2 costmap, translated as nav2 publishes it
    (:data:`NAV2_TO_OCCUPANCY`).

    Args:
        costs: (rows, cols) uint8 nav2 values (0 free, 253 inscribed, 254 lethal, 255 unknown);
            row j, column i is the cell whose lower corner is ``origin + (i, j) * resolution_m``.
        resolution_m: cell edge, metres.
        origin: 4x4 pose of cell (0, 0)'s lower corner in ``frame_id`` (the grid's x, y axes).
    """
    c = np.asarray(costs)
    if c.ndim != 2 or c.dtype != np.uint8:
        raise WheelsimError(f"occupancy_grid: costs: expected a 2-D uint8 array, got {c.dtype} {c.shape}")
    if not (math.isfinite(resolution_m) and resolution_m > 0):
        raise WheelsimError(f"occupancy_grid: resolution_m: expected a positive number, got {resolution_m!r}")
    rows, cols = c.shape
    info = make(ts, "nav_msgs/msg/MapMetaData", map_load_time=stamp(ts, stamp_ns), resolution=float(resolution_m),
                width=cols, height=rows, origin=pose(ts, np.asarray(origin, dtype=np.float64)))
    return make(ts, "nav_msgs/msg/OccupancyGrid", header=header(ts, stamp_ns, frame_id), info=info,
                data=NAV2_TO_OCCUPANCY[c.reshape(-1)])
