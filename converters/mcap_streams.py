"""Writing raw sensor logs: contact frames, frame transforms and poses, with their schemas.

:class:`LogWriter` is what a recorder (or the ``bench/make_log.py``
generator) uses to produce the input of :func:`~sec_format.converters.mcap_extract.extract`:
JSON messages on channels with our JSON Schemas, chunked and zstd
compressed, plus the ``sec.roles`` and ``sec.geometry`` metadata records.
"""

from __future__ import annotations

import json
import os
from typing import IO, Any, Iterable, Mapping, Sequence

from .._version import __version__
from . import mcap_messages as mm
from .mcap import GEOMETRY_METADATA, ROLES_METADATA, _compression

__all__ = ["LogWriter"]

_NS = 1_000_000_000
_encode = json.JSONEncoder(separators=(",", ":"), ensure_ascii=False, allow_nan=False).encode


class LogWriter:
    """An MCAP writer for raw contact and pose streams; use as a context manager."""

    def __init__(self, output: str | os.PathLike[str] | IO[bytes], compression: str = "zstd",
                 chunk_size: int = 1 << 20) -> None:
        from mcap.writer import Writer

        self._own = not hasattr(output, "write")
        self._fh: IO[bytes] = open(output, "wb") if self._own else output  # type: ignore[arg-type,assignment]
        self._writer = Writer(self._fh, chunk_size=chunk_size, compression=_compression(compression),
                              enable_data_crcs=True)
        self._writer.start(profile="", library=f"sec {__version__}")
        self._schemas: dict[str, int] = {}
        self._seq: dict[int, int] = {}
        self._last: dict[int, tuple[list[str], list[Any], str]] = {}

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def channel(self, topic: str, schema: str) -> int:
        """Register a JSON channel with one of our schemas (e.g. ``sec.ContactFrame``); returns its id."""
        if schema not in self._schemas:
            self._schemas[schema] = self._writer.register_schema(schema, mm.SCHEMA_ENCODING, mm.schema_bytes(schema))
        return self._writer.register_channel(topic, mm.MESSAGE_ENCODING, self._schemas[schema])

    def ros2_channel(self, topic: str, schema_name: str, msgdef: str) -> int:
        """Register a ROS 2 channel (``cdr`` messages, a ``ros2msg`` schema with its full definition text)."""
        sid = self._writer.register_schema(schema_name, "ros2msg", msgdef.encode("utf-8"))
        return self._writer.register_channel(topic, "cdr", sid)

    def write_bytes(self, channel: int, t_ns: int, data: bytes) -> None:
        """An encoded message (e.g. CDR), logged at ``t_ns``."""
        seq = self._seq[channel] = self._seq.get(channel, 0) + 1
        self._writer.add_message(channel, t_ns, data, t_ns, seq)

    def write(self, channel: int, t_ns: int, message: Mapping[str, Any]) -> None:
        """Any message, logged at ``t_ns``."""
        seq = self._seq[channel] = self._seq.get(channel, 0) + 1
        self._writer.add_message(channel, t_ns, _encode(message).encode("utf-8"), t_ns, seq)

    def contact(self, channel: int, t_ns: int, present: Sequence[str], touching: Iterable[Sequence[str]]) -> None:
        """One ``sec.ContactFrame``: present entities and touching pairs at ``t_ns``.

        Sensor frames mostly repeat the previous frame's contacts, so the JSON of
        the lists is reused while they compare equal to the last frame's (kept
        as a copy, so callers may reuse and mutate their lists).
        """
        if not isinstance(touching, (list, tuple)):
            touching = list(touching)
        last = self._last.get(channel)
        if last is not None and present == last[0] and touching == last[1]:
            tail = last[2]
        else:
            tail = f',"present":{_encode(list(present))},"touching":{_encode([list(p) for p in touching])}}}'
            self._last[channel] = (list(present), [p if type(p) is tuple else list(p) for p in touching], tail)
        s, ns = divmod(t_ns, _NS)
        seq = self._seq[channel] = self._seq.get(channel, 0) + 1
        self._writer.add_message(channel, t_ns, f'{{"timestamp":{{"sec":{s},"nsec":{ns}}}{tail}'.encode(), t_ns, seq)

    def transform(self, channel: int, t_ns: int, parent: str, child: str, translation: Sequence[float],
                  rotation: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> None:
        """One ``foxglove.FrameTransform`` (pose of ``child`` in ``parent``)."""
        x, y, z = translation
        qx, qy, qz, qw = rotation
        self.write(channel, t_ns, {"timestamp": mm.ns_stamp(t_ns), "parent_frame_id": parent, "child_frame_id": child,
                                   "translation": {"x": x, "y": y, "z": z},
                                   "rotation": {"x": qx, "y": qy, "z": qz, "w": qw}})

    def pose(self, channel: int, t_ns: int, frame_id: str, position: Sequence[float],
             orientation: Sequence[float] = (0.0, 0.0, 0.0, 1.0)) -> None:
        """One ``foxglove.PoseInFrame``."""
        x, y, z = position
        qx, qy, qz, qw = orientation
        self.write(channel, t_ns, {"timestamp": mm.ns_stamp(t_ns), "frame_id": frame_id,
                                   "pose": {"position": {"x": x, "y": y, "z": z},
                                            "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}}})

    def roles(self, roles: Mapping[str, str]) -> None:
        """The ``sec.roles`` metadata record (entity -> hand/object/tool/background)."""
        self._writer.add_metadata(ROLES_METADATA, dict(roles))

    def geometry(self, shapes: Mapping[str, Mapping[str, Any]]) -> None:
        """The ``sec.geometry`` metadata record (entity -> shape as JSON text)."""
        self._writer.add_metadata(GEOMETRY_METADATA, {k: json.dumps(v) for k, v in shapes.items()})

    def metadata(self, name: str, data: Mapping[str, str]) -> None:
        self._writer.add_metadata(name, dict(data))

    def close(self) -> None:
        if self._writer is not None:
            self._writer.finish()
            self._writer = None  # type: ignore[assignment]
            if self._own:
                self._fh.close()
