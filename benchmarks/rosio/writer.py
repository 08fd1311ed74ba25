"""One writer for ROS 1 ``.bag``, ROS 2 sqlite3 bag directories and single MCAP files (rosbags).

The format follows the output name unless given: ``*.bag`` -> ROS 1 (Noetic types),
``*.mcap`` -> one MCAP file (ROS 2 Humble types, CDR), anything else -> a ROS 2 bag directory
with sqlite3 storage (the ``ros2 bag record`` default). Topics are added on first write.
"""

from __future__ import annotations

from pathlib import Path
import shutil
import tempfile

from core.errors import WheelsimError

FORMATS = ("ros1", "sqlite3", "mcap")


def format_for(path: str | Path, fmt: str | None = None) -> str:
    """The bag format of ``path`` (``ros1``, ``sqlite3`` or ``mcap``)."""
    if fmt is not None:
        if fmt not in FORMATS:
            raise WheelsimError(f"bag format: expected one of {FORMATS}, got {fmt!r}")
        return fmt
    suffix = Path(path).suffix.lower()
    return {".bag": "ros1", ".mcap": "mcap"}.get(suffix, "sqlite3")


def typestore_for(fmt: str):
    """The rosbags type store a format's messages are built with (ROS 1 gets tf2_msgs added)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    if fmt == "ros1":
        ts = get_typestore(Stores.ROS1_NOETIC)
        if "tf2_msgs/msg/TFMessage" not in ts.fielddefs:
            ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))
        return ts
    return get_typestore(Stores.ROS2_HUMBLE)


class BagWriter:
    """Write messages built with :mod:`benchmarks.rosio.messages` for ``typestore`` into a bag.

    Use as a context manager; ``write(topic, msg, stamp_ns)``. The output must not exist.

    Attributes:
        path: the bag written (file or directory).
        fmt: ``ros1``, ``sqlite3`` or ``mcap``.
        typestore: the type store to build messages with (:func:`typestore_for`).
        counts: messages written per topic.
    """

    def __init__(self, path: str | Path, fmt: str | None = None) -> None:
        self.path = Path(path)
        self.fmt = format_for(self.path, fmt)
        self.typestore = typestore_for(self.fmt)
        self.counts: dict[str, int] = {}
        self._conns: dict[str, object] = {}
        self._tmp: Path | None = None
        self._w = None
        if self.path.exists():
            raise WheelsimError(f"{self.path}: exists already; choose a new output name (bags are never overwritten)")
        if not self.path.parent.is_dir():
            raise WheelsimError(f"{self.path}: folder {self.path.parent} does not exist")

    def __enter__(self) -> "BagWriter":
        self.open()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(abort=exc_type is not None)

    def open(self) -> None:
        from rosbags.rosbag1 import Writer as Writer1
        from rosbags.rosbag2 import StoragePlugin, Writer as Writer2

        try:
            if self.fmt == "ros1":
                self._w = Writer1(self.path)
            elif self.fmt == "sqlite3":
                self._w = Writer2(self.path, version=9, storage_plugin=StoragePlugin.SQLITE3)
            else:  # rosbags writes a directory; the single .mcap inside is moved to ``path`` at close
                self._tmp = Path(tempfile.mkdtemp(prefix=".wheelsim-mcap-", dir=self.path.parent))
                self._w = Writer2(self._tmp / "bag", version=9, storage_plugin=StoragePlugin.MCAP)
            self._w.open()
        except (OSError, Exception) as exc:
            if self._tmp is not None:
                shutil.rmtree(self._tmp, ignore_errors=True)
            raise WheelsimError(f"{self.path}: cannot write a bag here: {exc}") from None

    def write(self, topic: str, msg, stamp_ns: int) -> None:
        """Serialize ``msg`` onto ``topic`` at log time ``stamp_ns`` (nanoseconds)."""
        if self._w is None:
            raise WheelsimError(f"{self.path}: the bag is not open")
        mtype = msg.__msgtype__
        conn = self._conns.get(topic)
        if conn is None:
            conn = self._w.add_connection(topic, mtype, typestore=self.typestore)
            self._conns[topic] = conn
        elif conn.msgtype != mtype:
            raise WheelsimError(f"{self.path}: topic {topic} carries {conn.msgtype}, cannot also write {mtype}")
        if self.fmt == "ros1":
            data = self.typestore.serialize_ros1(msg, mtype)
        else:
            data = self.typestore.serialize_cdr(msg, mtype)
        self._w.write(conn, int(stamp_ns), data)
        self.counts[topic] = self.counts.get(topic, 0) + 1

    def close(self, abort: bool = False) -> None:
        """Finish the bag (or, with ``abort``, remove the partial output)."""
        if self._w is None:  # never opened
            return
        try:
            self._w.close()
        finally:
            self._w = None
            if self._tmp is not None:
                if not abort:
                    shutil.move(str(self._tmp / "bag" / "bag.mcap"), str(self.path))
                shutil.rmtree(self._tmp, ignore_errors=True)
            elif abort:
                if self.path.is_dir():
                    shutil.rmtree(self.path, ignore_errors=True)
                else:
                    self.path.unlink(missing_ok=True)
