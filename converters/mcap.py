"""SECs as MCAP logs (SPEC 8.4): :func:`write_mcap` and :func:`read_mcap`.

A SEC log holds

* ``/sec/key_events`` (``sec.KeyEvent``): one message per key event at the
  event's time, with the graph at that moment (present nodes, touching pairs)
  and the rows that changed since the previous key event;
* ``/sec/annotations`` (``sec.Annotation``): the annotations, each at the time
  of its key event;
* ``/sec/poses/<node>`` (``foxglove.PoseInFrame``): the annotated node poses,
  so that Foxglove's 3D panel shows them;
* metadata records ``sec.header`` (id, label, manipulation, node list, sizes)
  and ``sec.roles`` (node -> role);
* the canonical JSON document as the attachment ``sec.json``, so the file
  alone restores the identical SEC.

Messages are JSON (message encoding ``json``) with JSON-Schema schemas
(schema encoding ``jsonschema``) from ``schemas/``; chunks are zstd
compressed by default. Reading goes through the ``mcap`` library's stream
reader (:mod:`.mcap_records`), validates every CRC, checks every message of
our channels against its schema, and checks that the key-event channel agrees
with the attached document. A log without the attachment (e.g. a truncated
one read with ``recover=True``) is rebuilt from its key-event and annotation
messages.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from typing import Any

from mcap.records import Attachment, Channel, Message, Metadata, Schema

from .._version import __version__
from ..core.document import FORMAT_VERSION, _annotation, _Bad, atomic_file, dumps, loads
from ..core.errors import Diagnostic, InvalidSEC, Location, ReadError, SecError
from ..core.jsonsafe import decode_json
from ..core.limits import check_expansion
from ..core.model import SEC, Annotation, Event, Node, Row, infer_role
from . import mcap_messages as mm
from .mcap_records import RecordReader

__all__ = ["write_mcap", "read_mcap", "RecoveryWarning", "KEY_EVENTS_TOPIC", "ANNOTATIONS_TOPIC", "POSES_PREFIX",
           "ATTACHMENT_NAME", "HEADER_METADATA", "ROLES_METADATA", "GEOMETRY_METADATA", "TRANSFORMS_TOPIC",
           "WORLD_FRAME", "PIXEL_FRAME"]

KEY_EVENTS_TOPIC = "/sec/key_events"
ANNOTATIONS_TOPIC = "/sec/annotations"
POSES_PREFIX = "/sec/poses/"
#: foxglove.FrameTransforms linking each posed node's frame (its id) to the frame its pose is given in
TRANSFORMS_TOPIC = "/sec/tf"
#: the root frame of poses given without a reference node
WORLD_FRAME = "world"
#: the frame of poses in image pixels (MANIAC's 2-D recordings): never published as metres, and not linked to world
PIXEL_FRAME = "image_px"
ATTACHMENT_NAME = "sec.json"
ATTACHMENT_MEDIA_TYPE = "application/json"
HEADER_METADATA = "sec.header"
ROLES_METADATA = "sec.roles"
GEOMETRY_METADATA = "sec.geometry"
_NS = 1_000_000_000
_COMPRESSIONS = ("zstd", "lz4", "none")


class RecoveryWarning(UserWarning):
    """Issued when ``recover=True`` had to drop part of a damaged log; the message says how much."""


# ----------------------------------------------------------------- writing
def _log_times(sec: SEC) -> list[int]:
    """Log time (ns) of each key event: its time when all times are usable, else one second per event."""
    times = [t for e in sec.events if (t := e.time) is not None and math.isfinite(t) and 0 <= t < 9e9]
    usable = len(times) == sec.n_events and all(a <= b for a, b in zip(times, times[1:]))
    if usable:
        return [round(t * _NS) for t in times]
    return [k * _NS for k in range(sec.n_events)]


def _key_event_messages(sec: SEC, log_times: list[int]) -> list[dict[str, Any]]:
    order = sec.node_ids
    out = []
    for k in range(sec.n_events):
        present = sec.present(k)
        ev = sec.events[k]
        if k == 0:
            changed = [{"pair": list(r.pair), "from": None, "to": r.relations[0]} for r in sec.rows]
        else:
            changed = [{"pair": list(r.pair), "from": r.relations[k - 1], "to": r.relations[k]}
                       for r in sec.rows if r.relations[k] != r.relations[k - 1]]
        out.append({
            "timestamp": mm.ns_stamp(log_times[k]), "index": k, "time": ev.time, "frame": ev.frame,
            "present": [n for n in order if n in present],
            "touching": [list(p) for p in sec.touching(k)],
            "changed": changed,
        })
    return out


def _in_pixels(ann: Annotation) -> bool:
    """A position in image pixels (MANIAC's 2-D recordings say so in the annotation's extra)."""
    return ann.extra.get("position_units") == "px"


def _pose_parts(ann: Annotation) -> tuple[str, dict[str, float], dict[str, float]] | None:
    """(frame, position, orientation) of a node's pose as Foxglove wants them; None without a position."""
    pose = ann.pose
    if ann.node is None or pose is None or pose.position is None:
        return None
    x, y, z = pose.position
    qx, qy, qz, qw = pose.orientation if pose.orientation is not None else (0.0, 0.0, 0.0, 1.0)
    if qx * qx + qy * qy + qz * qz + qw * qw < 1e-18:
        qx, qy, qz, qw = 0.0, 0.0, 0.0, 1.0
    frame = PIXEL_FRAME if _in_pixels(ann) else (pose.frame or WORLD_FRAME)
    return frame, {"x": x, "y": y, "z": z}, {"x": qx, "y": qy, "z": qz, "w": qw}


def _pose_message(ann: Annotation, log_time: int) -> dict[str, Any] | None:
    parts = _pose_parts(ann)
    if parts is None:
        return None
    frame, position, orientation = parts
    return {"timestamp": mm.ns_stamp(log_time), "frame_id": frame,
            "pose": {"position": position, "orientation": orientation}}


def _transforms_message(anns: list[Annotation], log_time: int) -> dict[str, Any] | None:
    """The foxglove.FrameTransforms of one key event: each posed node's frame in its pose's frame.

    A pose relative to another node is placed once that node's frame has a
    transform (from its own pose, at this or an earlier key event). Poses in
    pixels get none: a pixel is no metre, and no transform can scale.
    """
    out = []
    seen: set[str] = set()
    for ann in anns:
        parts = _pose_parts(ann)
        if parts is None or _in_pixels(ann) or ann.node in seen or parts[0] == ann.node:
            continue
        seen.add(ann.node)  # type: ignore[arg-type]
        frame, position, orientation = parts
        out.append({"timestamp": mm.ns_stamp(log_time), "parent_frame_id": frame, "child_frame_id": ann.node,
                    "translation": position, "rotation": orientation})
    return {"transforms": out} if out else None


def _header(sec: SEC) -> dict[str, str]:
    d = {"format": "sec", "version": FORMAT_VERSION, "generator": f"sec {__version__}",
         "nodes": json.dumps([n.to_dict() for n in sec.nodes], ensure_ascii=False),
         "n_events": str(sec.n_events), "n_rows": str(len(sec.rows)), "n_annotations": str(len(sec.annotations))}
    for key in ("id", "label", "manipulation"):
        value = getattr(sec, key)
        if value is not None:
            d[key] = value
    return d


def _compression(name: str) -> Any:
    from mcap.writer import CompressionType

    key = (name or "none").lower()
    if key not in _COMPRESSIONS:
        raise ValueError(f"unknown MCAP compression {name!r}; use one of {', '.join(_COMPRESSIONS)}")
    return {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[key]


def _dump(obj: Any) -> bytes:
    return json.dumps(obj, ensure_ascii=False, separators=(",", ":"), allow_nan=False).encode("utf-8")


def write_mcap(sec: SEC, path: str | os.PathLike[str], compression: str = "zstd", chunk_size: int = 1 << 20) -> None:
    """Write ``sec`` as an MCAP log at ``path`` (atomically: a temporary file renamed into place)."""
    comp = _compression(compression)
    if chunk_size <= 0:
        raise ValueError("chunk_size must be positive")
    with atomic_file(path) as fh:
        _write(sec, fh, comp, chunk_size)


def _write(sec: SEC, fh: Any, compression: Any, chunk_size: int) -> None:
    from mcap.writer import Writer

    log_times = _log_times(sec)
    writer = Writer(fh, chunk_size=chunk_size, compression=compression, enable_data_crcs=True)
    writer.start(profile="", library=f"sec {__version__}")
    schema_ids: dict[str, int] = {}

    def channel(topic: str, schema: str) -> int:
        if schema not in schema_ids:
            schema_ids[schema] = writer.register_schema(schema, mm.SCHEMA_ENCODING, mm.schema_bytes(schema))
        return writer.register_channel(topic, mm.MESSAGE_ENCODING, schema_ids[schema])

    # (log time, order, channel, body): messages are written in log-time order
    queue: list[tuple[int, int, int, bytes]] = []
    key_ch = channel(KEY_EVENTS_TOPIC, mm.KEY_EVENT)
    for msg in _key_event_messages(sec, log_times):
        queue.append((log_times[msg["index"]], len(queue), key_ch, _dump(msg)))
    ann_ch = channel(ANNOTATIONS_TOPIC, mm.ANNOTATION) if sec.annotations else 0
    pose_ch: dict[str, int] = {}
    for i, ann in enumerate(sec.annotations):
        t = log_times[ann.event]
        queue.append((t, len(queue), ann_ch, _dump({"timestamp": mm.ns_stamp(t), "index": i, **ann.to_dict()})))
        pose = _pose_message(ann, t)
        if pose is not None:
            node = ann.node or ""
            if node not in pose_ch:
                pose_ch[node] = channel(POSES_PREFIX + node, mm.POSE_IN_FRAME)
            queue.append((t, len(queue), pose_ch[node], _dump(pose)))
    by_event: dict[int, list[Annotation]] = {}
    for ann in sec.annotations:
        by_event.setdefault(ann.event, []).append(ann)
    tf_ch = None
    for k in sorted(by_event):
        tfs = _transforms_message(by_event[k], log_times[k])
        if tfs is not None:
            if tf_ch is None:
                tf_ch = channel(TRANSFORMS_TOPIC, mm.FRAME_TRANSFORMS)
            queue.append((log_times[k], len(queue), tf_ch, _dump(tfs)))
    queue.sort()
    seq: dict[int, int] = {}
    for t, _, ch, body in queue:
        seq[ch] = seq.get(ch, 0) + 1
        writer.add_message(ch, log_time=t, data=body, publish_time=t, sequence=seq[ch])
    writer.flush()  # the messages' last chunk before the records that restore the SEC
    writer.add_metadata(HEADER_METADATA, _header(sec))
    writer.add_metadata(ROLES_METADATA, {n.id: n.role for n in sec.nodes})
    writer.add_attachment(create_time=0, log_time=log_times[0] if log_times else 0, name=ATTACHMENT_NAME,
                          media_type=ATTACHMENT_MEDIA_TYPE, data=dumps(sec).encode("utf-8"))
    writer.finish()


# ----------------------------------------------------------------- reading
class _KeyEventMsg:
    """The checked content of one key-event message (kept per key event, not per sensor frame)."""

    __slots__ = ("index", "time", "frame", "present", "touching", "log_time", "listed")

    def __init__(self, index: int, time: float | None, frame: int | None, present: list[str],
                 touching: list[tuple[str, str]], log_time: int, listed: list[tuple[str, str]]) -> None:
        self.index, self.time, self.frame = index, time, frame
        self.present, self.touching, self.log_time = present, touching, log_time
        self.listed = listed  # the pairs named in "changed" (at index 0: every listed row)


def _check_key_event(d: Any, log_time: int) -> _KeyEventMsg:
    if type(d) is not dict:
        raise mm.BadMessage("not a JSON object")
    mm.stamp_ns(d.get("timestamp"))
    index = d.get("index")
    if type(index) is not int or index < 0:
        raise mm.BadMessage("index is not a non-negative integer")
    time, frame = d.get("time"), d.get("frame")
    if time is not None and not ((type(time) is float and math.isfinite(time)) or type(time) is int):
        raise mm.BadMessage("time is not a number or null")
    if frame is not None and type(frame) is not int:
        raise mm.BadMessage("frame is not an integer or null")
    present = mm.node_list(d.get("present"), "present")
    touching = mm.pair_list(d.get("touching"), "touching", set(present))
    changed = d.get("changed")
    if type(changed) is not list:
        raise mm.BadMessage("changed is not a list")
    listed = []
    for c in changed:
        if type(c) is not dict or set(c) != {"pair", "from", "to"} or c["to"] not in ("A", "N", "T") \
                or c["from"] not in ("A", "N", "T", None):
            raise mm.BadMessage(f"changed holds {c!r}, not {{pair, from, to}} with relations A, N, T")
        listed.extend(mm.pair_list([c["pair"]], "changed pair"))
    return _KeyEventMsg(index, time, frame, present, touching, log_time, listed)


def _check_annotation(d: Any) -> tuple[int, Annotation]:
    """(position in the SEC's list, annotation) of an annotation message."""
    if type(d) is not dict:
        raise mm.BadMessage("not a JSON object")
    mm.stamp_ns(d.get("timestamp"))
    index = d.get("index", 0)
    if type(index) is not int or index < 0:
        raise mm.BadMessage("index is not a non-negative integer")
    body = {k: v for k, v in d.items() if k not in ("timestamp", "index")}
    try:
        return index, _annotation(body)
    except (_Bad, KeyError, TypeError, ValueError):
        raise mm.BadMessage("not a valid annotation (event, node or pair, pose, trajectory, hand_shape, extra)") from None


def _check_pose(d: Any) -> None:
    mm.pose_in_frame(d, normalize=False)


def _check_transforms(d: Any) -> None:
    if type(d) is not dict or type(d.get("transforms")) is not list:
        raise mm.BadMessage("transforms is not a list")
    for j, x in enumerate(d["transforms"]):
        mm.frame_transform(x, f"transforms[{j}]")


_OURS = {KEY_EVENTS_TOPIC: (mm.KEY_EVENT,), ANNOTATIONS_TOPIC: (mm.ANNOTATION,)}
_OUR_SCHEMAS = {mm.KEY_EVENT: KEY_EVENTS_TOPIC, mm.ANNOTATION: ANNOTATIONS_TOPIC}


def _kind(channel: Channel, schema: Schema | None) -> tuple[str, tuple[str, ...]] | None:
    """Which of our channels this is ("key", "ann", "pose") and its expected schema names; None if not ours."""
    if channel.topic == KEY_EVENTS_TOPIC or (schema is not None and schema.name == mm.KEY_EVENT):
        return "key", (mm.KEY_EVENT,)
    if channel.topic == ANNOTATIONS_TOPIC or (schema is not None and schema.name == mm.ANNOTATION):
        return "ann", (mm.ANNOTATION,)
    if channel.topic.startswith(POSES_PREFIX):
        return "pose", (mm.POSE_IN_FRAME,)
    if channel.topic == TRANSFORMS_TOPIC:
        return "tf", (mm.FRAME_TRANSFORMS,)
    return None


def read_mcap(path: str | os.PathLike[str], recover: bool = False) -> SEC:
    """The SEC stored in an MCAP log written by :func:`write_mcap`.

    Raises :class:`ReadError` naming the file and record for anything damaged or
    not matching its schema. With ``recover=True`` a truncated log yields what
    is complete (rebuilt from the key events if the attachment was lost) and a
    :class:`RecoveryWarning` says how much was lost.
    """
    name = str(path)
    reader = RecordReader(name, recover=recover)
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[Channel, Schema | None, str | None]] = {}
    counts: dict[int, int] = {}
    key_events: list[_KeyEventMsg] = []
    annotations: list[tuple[int, Annotation]] = []
    metadata: dict[str, dict[str, str]] = {}
    attachment: tuple[Attachment, int] | None = None
    for record in reader:
        if type(record) is Message:
            cid = record.channel_id
            entry = channels.get(cid)
            if entry is None:
                raise reader.error(f"message on channel {cid}, which has no Channel record before it")
            channel, schema, kind = entry
            if kind is None:
                continue
            i = counts[cid] = counts.get(cid, -1) + 1
            try:
                d = mm.decode(record.data)
                if kind == "key":
                    key_events.append(_check_key_event(d, record.log_time))
                elif kind == "ann":
                    annotations.append(_check_annotation(d))
                elif kind == "tf":
                    _check_transforms(d)
                else:
                    _check_pose(d)
            except mm.BadMessage as exc:
                raise mm.message_error(name, channel, schema, i, record.log_time, str(exc), reader.where) from None
        elif type(record) is Schema:
            schemas.setdefault(record.id, record)
        elif type(record) is Channel:
            ch = record
            if ch.id in channels:
                continue
            schema = schemas.get(ch.schema_id) if ch.schema_id else None
            if ch.schema_id and schema is None:
                raise reader.error(f"channel {ch.id} {ch.topic!r} names schema {ch.schema_id}, which is not defined")
            kind_exp = _kind(ch, schema)
            if kind_exp is not None:
                mm.check_channel(name, ch, schema, kind_exp[1])
            channels[ch.id] = (ch, schema, kind_exp[0] if kind_exp else None)
        elif type(record) is Metadata:
            metadata[record.name] = record.metadata
        elif type(record) is Attachment and record.name == ATTACHMENT_NAME:
            attachment = (record, reader.offset)
    loss = reader.loss
    if loss is not None and loss.any:
        warnings.warn(RecoveryWarning(f"{name}: {loss}"), stacklevel=2)
    if attachment is not None:
        where = f"Attachment record {ATTACHMENT_NAME!r} at byte {attachment[1]}"
        try:
            sec = loads(attachment[0].data, file=name)
        except SecError as exc:
            raise _with_record(exc, name, where) from None
        if not (loss is not None and loss.any):  # a damaged log may have lost key events the attachment has
            _cross_check(sec, key_events, name)
        return sec
    if not key_events:
        if loss is not None and loss.any:
            raise ReadError(f"nothing of the SEC survived ({loss})", Location(file=name), "truncated")
        raise ReadError(f"no {ATTACHMENT_NAME!r} attachment and no {KEY_EVENTS_TOPIC} channel: not a SEC log "
                        "(for raw contact or pose streams use `sec extract`)", Location(file=name), "not-sec-log")
    return _rebuild(key_events, annotations, metadata, name, recovered=bool(loss and loss.any))


def _with_record(exc: SecError, file: str, record: str) -> SecError:
    diags = []
    for d in exc.diagnostics:
        loc = d.location
        diags.append(Diagnostic(d.code, d.message, d.severity,
                                Location(file, loc.line, loc.column, loc.pair, loc.event, loc.node, loc.path, record)))
    return type(exc)(diags) if isinstance(exc, ReadError) else InvalidSEC(diags)


def _cross_check(sec: SEC, key_events: list[_KeyEventMsg], file: str) -> None:
    """The key-event channel, when present, must tell the same chain as the attached document."""
    if not key_events:
        return
    if len(key_events) != sec.n_events:
        raise ReadError(f"{KEY_EVENTS_TOPIC} holds {len(key_events)} key events, the attached document "
                        f"{sec.n_events}", Location(file=file, record=f"channel {KEY_EVENTS_TOPIC!r}"), "inconsistent")
    for k, msg in enumerate(key_events):
        if msg.index != k or set(msg.present) != sec.present(k) or \
                {frozenset(p) for p in msg.touching} != {frozenset(p) for p in sec.touching(k)}:
            raise ReadError(f"key event {k} on {KEY_EVENTS_TOPIC} disagrees with the attached document",
                            Location(file=file, record=f"channel {KEY_EVENTS_TOPIC!r}, message {k}", event=k),
                            "inconsistent")


def _rebuild(key_events: list[_KeyEventMsg], annotations: list[tuple[int, Annotation]], metadata: dict[str, dict[str, str]],
             file: str, recovered: bool) -> SEC:
    """A SEC from key-event messages alone (the attachment is missing): same chain, nodes and times."""
    events: list[_KeyEventMsg] = []
    for msg in key_events:
        if msg.index != len(events):
            if recovered:
                break
            raise ReadError(f"key event messages out of order: expected index {len(events)}, found {msg.index}",
                            Location(file=file, record=f"channel {KEY_EVENTS_TOPIC!r}"), "inconsistent")
        events.append(msg)
    header = metadata.get(HEADER_METADATA, {})
    roles = metadata.get(ROLES_METADATA, {})
    nodes: list[Node] = []
    if "nodes" in header:
        try:
            where = Location(file=file, record=f"Metadata record {HEADER_METADATA!r}")
            raw = decode_json(header["nodes"], where, what="the 'nodes' entry")
            nodes = [Node(str(n["id"]), str(n.get("role", "object")), n.get("label")) for n in raw]
        except ReadError:
            raise
        except (ValueError, TypeError, KeyError, AttributeError):
            raise ReadError("metadata sec.header has a malformed 'nodes' entry",
                            Location(file=file, record=f"Metadata record {HEADER_METADATA!r}"), "bad-metadata") from None
    known = {n.id for n in nodes}
    for msg in events:
        for n in msg.present:
            if n not in known:
                known.add(n)
                nodes.append(Node(n, roles.get(n, infer_role(n))))
    present = [set(m.present) for m in events]
    touching = [{frozenset(p) for p in m.touching} for m in events]
    ids = [n.id for n in nodes]
    # the listed rows are the pairs of the first key event's "changed" list; other producers: every pair
    n_pairs = len(events[0].listed) if events and events[0].listed else len(ids) * (len(ids) - 1) // 2
    check_expansion(n_pairs, len(events), file, f"{len(ids)} nodes", Location(record=f"channel {KEY_EVENTS_TOPIC!r}"))
    pairs = events[0].listed if events and events[0].listed else [
        (a, b) for i, a in enumerate(ids) for b in ids[i + 1:]]
    rows = []
    for a, b in pairs:
        key = frozenset((a, b))
        rel = "".join("A" if a not in p or b not in p else "T" if key in t else "N" for p, t in zip(present, touching))
        rows.append(Row((a, b), rel))
    evs = [Event(m.time, m.frame) for m in events]
    anns = [a for _, a in sorted(annotations, key=lambda x: x[0]) if a.event < len(events)]
    if not events:
        raise ReadError("no complete key event survived", Location(file=file, record=f"channel {KEY_EVENTS_TOPIC!r}"),
                        "truncated")
    try:
        return SEC(nodes, rows, evs, anns, id=header.get("id"), label=header.get("label"),
                   manipulation=header.get("manipulation"))
    except InvalidSEC as exc:
        raise exc.with_file(file) from None
