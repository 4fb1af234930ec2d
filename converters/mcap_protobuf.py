"""Protobuf channels of raw logs: messages decoded with the schema the file itself carries.

The Foxglove SDK writes ``foxglove.FrameTransform(s)`` and ``foxglove.PoseInFrame``
as protobuf by default (message encoding ``protobuf``, schema encoding
``protobuf``: the schema record holds a serialized
``google.protobuf.FileDescriptorSet`` and names the message type). A channel's
decoder is built once from that set with the ``protobuf`` package's
``descriptor_pool`` and ``message_factory`` (dynamic messages, no generated
code), and turns each message into the plain form of the JSON channels, so
the same checks apply: ``google.protobuf.Timestamp`` becomes ``{sec, nsec}``,
messages become objects, repeated fields lists. Proto3 cannot leave a number
unset, so an unset ``Vector3`` reads as zeros; an unset ``Quaternion`` message
reads as the identity rotation, as Foxglove shows it. A ``sec.ContactFrame``
in protobuf (``schemas/sec.ContactFrame.proto``) lists its touching pairs as
``Pair {a, b}`` messages, read as ``[a, b]``.

``protobuf`` is an optional dependency (extra ``protobuf``, included in
``test``): without it a protobuf channel is a clear ``missing-dependency``
error naming the channel.
"""

from __future__ import annotations

from typing import Any, Callable

from mcap.records import Channel, Schema

from ..core.errors import Location, ReadError
from . import mcap_messages as mm

__all__ = ["PROTOBUF", "protobuf_decoder"]

PROTOBUF = "protobuf"
_TIMESTAMP = "google.protobuf.Timestamp"
_DURATION = "google.protobuf.Duration"
_QUATERNION_SUFFIX = "Quaternion"


def protobuf_decoder(path: str, channel: Channel, schema: Schema | None,
                     expected: tuple[str, ...]) -> Callable[[bytes], Any]:
    """A decoder (bytes -> plain dict) for a protobuf channel whose schema is one of ``expected``."""
    label = mm.channel_label(channel, schema)
    loc = Location(file=path, record=label)
    if schema is None:
        raise ReadError(f"the protobuf channel has no schema (expected {' or '.join(expected)})", loc, "no-schema")
    if schema.encoding != PROTOBUF:
        raise ReadError(f"a protobuf channel needs a protobuf schema, not {schema.encoding!r}", loc,
                        "unsupported-encoding")
    if schema.name not in expected:
        raise ReadError(f"schema {schema.name!r} is not {' or '.join(expected)}", loc, "wrong-schema")
    try:
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
        from google.protobuf.message import DecodeError
    except ImportError:
        raise ReadError("protobuf channels need the protobuf package (pip install 'sec-format[protobuf]')", loc,
                        "missing-dependency") from None
    try:
        fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
        pool = descriptor_pool.DescriptorPool()
        for fd in _dependency_order(list(fds.file)):
            pool.Add(fd)
        cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    except Exception as exc:  # noqa: BLE001 - the protobuf runtime raises assorted errors on bad descriptor sets
        raise ReadError(f"cannot build message type {schema.name!r} from the schema's FileDescriptorSet "
                        f"({type(exc).__name__}: {exc})", loc, "bad-schema") from None
    contact = schema.name == mm.CONTACT_FRAME

    def decode(data: bytes) -> Any:
        try:
            msg = cls.FromString(data)
        except (DecodeError, RuntimeError, ValueError) as exc:
            raise mm.BadMessage(f"not a protobuf {schema.name} ({exc})") from None
        d = _plain(msg)
        if contact and isinstance(d.get("touching"), list):
            d["touching"] = [[p.get("a", ""), p.get("b", "")] if isinstance(p, dict) else p for p in d["touching"]]
        return d

    return decode


def _dependency_order(files: list[Any]) -> list[Any]:
    """The files of a FileDescriptorSet with each one after the files it imports (the pool needs them first)."""
    by_name = {f.name: f for f in files}
    out: list[Any] = []
    done: set[str] = set()

    def visit(f: Any, depth: int = 0) -> None:
        if f.name in done or depth > 64:
            return
        done.add(f.name)
        for dep in f.dependency:
            if dep in by_name:
                visit(by_name[dep], depth + 1)
        out.append(f)

    for f in files:
        visit(f)
    return out


def _plain(msg: Any) -> dict[str, Any]:
    """A message as plain data: fields by name, Timestamps as {sec, nsec}, unset messages left out."""
    out: dict[str, Any] = {}
    for field in msg.DESCRIPTOR.fields:
        value = getattr(msg, field.name)
        if field.message_type is not None:
            name = field.message_type.full_name
            if _is_repeated(field):
                if field.message_type.GetOptions().map_entry:
                    out[field.name] = {k: _value(v, field.message_type.fields_by_name["value"])
                                       for k, v in value.items()}
                else:
                    out[field.name] = [_message(v) for v in value]
            elif msg.HasField(field.name):
                out[field.name] = _message(value)
            elif name.endswith(_QUATERNION_SUFFIX):
                out[field.name] = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
            elif name in (_TIMESTAMP, _DURATION):
                out[field.name] = {"sec": 0, "nsec": 0}
            elif name.endswith("Vector3"):
                out[field.name] = {"x": 0.0, "y": 0.0, "z": 0.0}
        else:
            out[field.name] = list(value) if _is_repeated(field) else value
    return out


def _is_repeated(field: Any) -> bool:
    rep = getattr(field, "is_repeated", None)  # protobuf >= 5.29; ``label`` before (removed in 7)
    return bool(rep) if rep is not None else field.label == field.LABEL_REPEATED


def _message(value: Any) -> Any:
    name = value.DESCRIPTOR.full_name
    if name in (_TIMESTAMP, _DURATION):
        return {"sec": value.seconds, "nsec": value.nanos}
    return _plain(value)


def _value(value: Any, field: Any) -> Any:
    return _message(value) if field.message_type is not None else value
