"""The JSON messages of our MCAP channels: schemas, channel checks, cheap per-message checks.

Schemas are read from the installed ``schemas/`` folder
(``importlib.resources.files("sec_format.schema_files")``). A channel's schema
is checked once with ``jsonschema`` (it must be a valid Draft 2020-12 schema);
messages are checked by hand, because running a full JSON-Schema validator on
each of 10^6 sensor messages would dominate the read time. The hand checks
accept exactly what the schemas accept for the fields we use, and raise
:class:`BadMessage` with a reason that the caller turns into a
:class:`~sec_format.core.errors.ReadError` naming file, channel and message.
"""

from __future__ import annotations

import functools
import json
import math
from importlib.resources import files
from typing import Any

from mcap.records import Channel, Schema

from ..core.errors import Location, ReadError

__all__ = [
    "CONTACT_FRAME", "KEY_EVENT", "ANNOTATION", "POSE_IN_FRAME", "FRAME_TRANSFORM", "FRAME_TRANSFORMS",
    "MESSAGE_ENCODING", "SCHEMA_ENCODING", "schema_bytes", "BadMessage", "decode", "check_channel",
    "stamp_ns", "ns_stamp", "message_error", "vector3", "quaternion",
]

CONTACT_FRAME = "sec.ContactFrame"
KEY_EVENT = "sec.KeyEvent"
ANNOTATION = "sec.Annotation"
POSE_IN_FRAME = "foxglove.PoseInFrame"
FRAME_TRANSFORM = "foxglove.FrameTransform"
FRAME_TRANSFORMS = "foxglove.FrameTransforms"
MESSAGE_ENCODING = "json"
SCHEMA_ENCODING = "jsonschema"
_NS = 1_000_000_000


@functools.lru_cache(maxsize=None)
def schema_bytes(name: str) -> bytes:
    """The JSON Schema of a message type, as shipped in ``schemas/<name>.schema.json``."""
    return files("sec_format.schema_files").joinpath(f"{name}.schema.json").read_bytes()


class BadMessage(Exception):
    """A message that does not match its schema; ``args[0]`` says how."""


def _reject_constant(name: str) -> Any:
    raise BadMessage(f"{name} is not a JSON number")


_DECODER = json.JSONDecoder(parse_constant=_reject_constant)
_decode_text = _DECODER.decode
#: (value, end) of the JSON document at the start of a str; the hot loop's decoder (no whitespace scans)
_raw_decode = _DECODER.raw_decode


def decode(data: bytes) -> Any:
    """The JSON value of a message body (UTF-8 JSON; NaN and Infinity rejected)."""
    try:
        return _decode_text(data.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise BadMessage(f"not UTF-8 (bad byte at offset {exc.start})") from None
    except json.JSONDecodeError as exc:
        raise BadMessage(f"not JSON: {exc.msg} at character {exc.pos}") from None
    except RecursionError:
        raise BadMessage("JSON nested too deeply") from None


@functools.lru_cache(maxsize=64)
def _check_schema_text(data: bytes) -> str | None:
    """None if ``data`` is a valid JSON Schema, else the reason."""
    import jsonschema

    try:
        doc = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        return f"schema is not JSON ({exc})"
    if not isinstance(doc, (dict, bool)):
        return "schema is not a JSON object"
    try:
        jsonschema.Draft202012Validator.check_schema(doc)
    except jsonschema.SchemaError as exc:
        return f"schema is not a valid JSON Schema ({exc.message})"
    return None


def channel_label(channel: Channel, schema: Schema | None) -> str:
    name = schema.name if schema is not None else "no schema"
    return f"channel {channel.id} {channel.topic!r} ({name})"


def check_channel(path: str, channel: Channel, schema: Schema | None, expected: tuple[str, ...]) -> None:
    """A channel we read must carry JSON messages with a JSON-Schema schema of one of the ``expected`` names."""
    label = channel_label(channel, schema)
    loc = Location(file=path, record=label)
    if channel.message_encoding != MESSAGE_ENCODING:
        raise ReadError(f"unsupported message encoding {channel.message_encoding!r} (expected {MESSAGE_ENCODING!r})",
                        loc, "unsupported-encoding")
    if schema is None:
        raise ReadError(f"the channel has no schema (expected {' or '.join(expected)})", loc, "no-schema")
    if schema.encoding != SCHEMA_ENCODING:
        raise ReadError(f"unknown schema encoding {schema.encoding!r} (expected {SCHEMA_ENCODING!r})",
                        loc, "unsupported-encoding")
    if schema.name not in expected:
        raise ReadError(f"schema {schema.name!r} is not {' or '.join(expected)}", loc, "wrong-schema")
    problem = _check_schema_text(schema.data)
    if problem is not None:
        raise ReadError(problem, loc, "bad-schema")


def message_error(path: str, channel: Channel, schema: Schema | None, index: int, log_time: int,
                  reason: str, where: str | None = None) -> ReadError:
    """A ReadError naming the file, channel, message index and log time (and the chunk)."""
    record = f"{channel_label(channel, schema)}, message {index} (log time {ns_to_text(log_time)})"
    if where:
        record += f", in {where}"
    return ReadError(f"message does not match its schema: {reason}", Location(file=path, record=record), "bad-message")


def ns_to_text(ns: int) -> str:
    return f"{ns // _NS}.{ns % _NS:09d} s"


def stamp_ns(ts: Any, what: str = "timestamp") -> int:
    """Nanoseconds of a ``{"sec": int, "nsec": int}`` time, or BadMessage."""
    if type(ts) is not dict:
        raise BadMessage(f"{what} is not an object with sec and nsec")
    s = ts.get("sec")
    ns = ts.get("nsec")
    if type(s) is not int or type(ns) is not int:
        raise BadMessage(f"{what} needs integer sec and nsec")
    if s < 0 or not 0 <= ns < _NS:
        raise BadMessage(f"{what} out of range (sec >= 0, 0 <= nsec <= 999999999)")
    return s * _NS + ns


def ns_stamp(ns: int) -> dict[str, int]:
    return {"sec": ns // _NS, "nsec": ns % _NS}


def _number(v: Any) -> bool:
    """A finite JSON number a double can hold (JSON allows integers of any length; 10**400 is not one)."""
    return (type(v) is float and math.isfinite(v)) or (type(v) is int and -2 ** 1023 < v < 2 ** 1023)


def vector3(v: Any, what: str) -> tuple[float, float, float]:
    if type(v) is not dict:
        raise BadMessage(f"{what} is not an object with x, y, z")
    x, y, z = v.get("x"), v.get("y"), v.get("z")
    if not (_number(x) and _number(y) and _number(z)):
        raise BadMessage(f"{what} needs numbers x, y, z")
    return (float(x), float(y), float(z))  # type: ignore[arg-type]


def quaternion(q: Any, what: str, normalize: bool = True) -> tuple[float, float, float, float]:
    """The quaternion of ``{x, y, z, w}``, normalised to unit length (zero rejected) unless ``normalize`` is off."""
    if type(q) is not dict:
        raise BadMessage(f"{what} is not an object with x, y, z, w")
    x, y, z, w = q.get("x"), q.get("y"), q.get("z"), q.get("w")
    if not (_number(x) and _number(y) and _number(z) and _number(w)):
        raise BadMessage(f"{what} needs numbers x, y, z, w")
    if not normalize:
        return (float(x), float(y), float(z), float(w))  # type: ignore[arg-type]
    n = math.sqrt(x * x + y * y + z * z + w * w)  # type: ignore[operator]
    if n < 1e-9:
        raise BadMessage(f"{what} is the zero quaternion")
    return (x / n, y / n, z / n, w / n)  # type: ignore[operator]


def node_list(v: Any, what: str) -> list[str]:
    if type(v) is not list:
        raise BadMessage(f"{what} is not a list")
    for x in v:
        if type(x) is not str or not x:
            raise BadMessage(f"{what} holds {x!r}, not a non-empty string")
    if len(set(v)) != len(v):
        raise BadMessage(f"{what} names an entity twice")
    return v


def pair_list(v: Any, what: str, present: set[str] | None = None) -> list[tuple[str, str]]:
    if type(v) is not list:
        raise BadMessage(f"{what} is not a list")
    out = []
    for p in v:
        if type(p) is not list or len(p) != 2 or type(p[0]) is not str or type(p[1]) is not str or not p[0] or not p[1]:
            raise BadMessage(f"{what} holds {p!r}, not a pair of entity ids")
        if p[0] == p[1]:
            raise BadMessage(f"{what} pairs {p[0]!r} with itself")
        if present is not None:
            for n in p:
                if n not in present:
                    raise BadMessage(f"{what} names {n!r}, which is not in present")
        out.append((p[0], p[1]))
    return out


def pose_in_frame(d: Any, normalize: bool = True) -> tuple[int, str, tuple[float, float, float], tuple[float, float, float, float]]:
    """(time ns, frame_id, position, orientation) of a foxglove.PoseInFrame message."""
    if type(d) is not dict:
        raise BadMessage("not a JSON object")
    t = stamp_ns(d.get("timestamp"))
    frame = d.get("frame_id")
    if type(frame) is not str:
        raise BadMessage("frame_id is not a string")
    pose = d.get("pose")
    if type(pose) is not dict:
        raise BadMessage("pose is not an object")
    return t, frame, vector3(pose.get("position"), "pose.position"), quaternion(pose.get("orientation"), "pose.orientation", normalize)


def frame_transform(d: Any, what: str = "message") -> tuple[int, str, str, tuple[float, float, float], tuple[float, float, float, float]]:
    """(time ns, parent, child, translation, rotation) of a foxglove.FrameTransform."""
    if type(d) is not dict:
        raise BadMessage(f"{what} is not a JSON object")
    t = stamp_ns(d.get("timestamp"))
    parent, child = d.get("parent_frame_id"), d.get("child_frame_id")
    if type(parent) is not str or type(child) is not str or not child:
        raise BadMessage(f"{what} needs string parent_frame_id and child_frame_id")
    if parent == child:
        raise BadMessage(f"{what} makes frame {child!r} its own parent")
    return t, parent, child, vector3(d.get("translation"), "translation"), quaternion(d.get("rotation"), "rotation")
