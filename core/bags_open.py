"""Opening a bag with rosbags, its type store made once per process for the same definitions.

rosbags' ``AnyReader.open`` parses every connection's message definition (a PEG parser, ~20 ms
for TFMessage + Imu + PointCloud2) into a fresh type store, and that store generates (``exec``)
its deserializers on the first message of each type (~30 ms). A process that opens many bags with
the same definitions (a bench, a batch of recordings, the tests) paid both on every open.
:class:`CachedAnyReader` keys a process-wide cache on the connections' (type, definition format,
definition text, digest) and reuses the type store built for them, generated deserializers
included; a bag with any other definition gets a store of its own, built and checked exactly as
rosbags does. A type store is not changed by reading (``AnyReader.close`` replaces it with a new
empty one, it does not clear it), so sharing one between readers gives the same messages.
"""

from __future__ import annotations

from collections import OrderedDict
import threading

from rosbags.highlevel import AnyReader
from rosbags.interfaces import MessageDefinitionFormat
from rosbags.typesys import Stores, get_types_from_idl, get_types_from_msg, get_typestore

#: Type stores kept (one per distinct set of definitions; least recently used dropped first).
CACHE_SIZE = 16
_STORES: OrderedDict = OrderedDict()
_LOCK = threading.Lock()


def _build_typestore(connections, is2: bool, default_typestore):
    """The type store of ``connections``: rosbags 0.11's ``AnyReader._open`` steps (definitions
    parsed and registered, digests checked), which this module replaces. Raises rosbags' errors."""
    from rosbags.highlevel.anyreader import AnyReaderError

    typs: dict = {}
    digests: dict[str, str] = {}
    definitions = [x for x in connections if x.msgdef.format != MessageDefinitionFormat.NONE]
    if definitions:
        for connection in definitions:
            if connection.msgdef.format == MessageDefinitionFormat.MSG:
                typs.update(get_types_from_msg(connection.msgdef.data, connection.msgtype))
            else:
                sep = "=" * 80 + "\n"
                if connection.msgdef.data.startswith(f"{sep}IDL: "):
                    for msgdef in connection.msgdef.data.split(sep)[1:]:
                        hdr, idl = msgdef.split("\n", 1)
                        if not hdr.startswith("IDL: "):
                            raise AnyReaderError(f"Connection {connection.topic}: malformed IDL definition header")
                        typs.update(get_types_from_idl(idl))
                else:
                    typs.update(get_types_from_idl(connection.msgdef.data))
            if connection.digest:
                digests[connection.msgtype] = connection.digest
    elif connections and default_typestore:
        typs.update(default_typestore.fielddefs)
    elif connections:
        raise AnyReaderError("Bag contains no type definitions. Instantiate AnyReader with a default_typestore argument.")
    typestore = get_typestore(Stores.EMPTY)
    typestore.register(typs)
    func = typestore.hash_rihs01 if is2 else (lambda x: typestore.generate_msgdef(x)[1])
    for msgtype, digest in digests.items():
        if (have := func(msgtype)) != digest:
            raise AnyReaderError(f"Message type {msgtype!r} hash mismatch {have} != {digest}")
    return typestore


def _rosbags_0_11() -> bool:
    from importlib.metadata import version

    return version("rosbags").startswith("0.11.")


#: ``_open`` below replaces rosbags 0.11's (pyproject pins 0.11.9); another version keeps its own.
_REPLACES_OPEN = _rosbags_0_11()


class CachedAnyReader(AnyReader):
    """``rosbags.highlevel.AnyReader`` whose type store comes from a process-wide cache keyed by
    the bag's message definitions (see the module's docstring); otherwise the same reader (and
    exactly rosbags' own under a rosbags other than 0.11, whose ``_open`` this one mirrors)."""

    def _open(self) -> None:
        if not _REPLACES_OPEN:
            return super()._open()
        assert self.stack
        for reader in self.readers:
            self.stack.enter_context(reader)
        connections = [y for x in self.readers for y in x.connections]
        key = (self.is2, tuple(sorted({(c.msgtype, c.msgdef.format.name, c.msgdef.data, c.digest or "")
                                       for c in connections})))
        if not any(k[1] != MessageDefinitionFormat.NONE.name for k in key[1]):
            # no definitions in the bag: the store depends on the caller's default_typestore; not cached
            typestore = _build_typestore(connections, self.is2, self.default_typestore)
        else:
            with _LOCK:
                typestore = _STORES.get(key)
                if typestore is not None:
                    _STORES.move_to_end(key)
            if typestore is None:
                typestore = _build_typestore(connections, self.is2, self.default_typestore)
                with _LOCK:
                    _STORES[key] = typestore
                    while len(_STORES) > CACHE_SIZE:
                        _STORES.popitem(last=False)
        self.connections = connections
        self.typestore = typestore


def clear_cache() -> None:
    """Forget the cached type stores (the next open of every bag builds its store afresh)."""
    with _LOCK:
        _STORES.clear()
