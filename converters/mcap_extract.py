"""Extract a SEC from a raw MCAP log of contact frames or entity poses (SPEC 8.4).

Two kinds of input stream:

* a **contact stream**: one ``sec.ContactFrame`` message per sensor frame on
  ``topic`` (default ``/contacts``) saying which entities exist and which
  pairs touch;
* **pose streams**: ``foxglove.FrameTransform`` / ``foxglove.FrameTransforms``
  messages (entity = ``child_frame_id``), ROS 2 ``tf2_msgs/msg/TFMessage``
  (CDR, decoded with the optional ``mcap-ros2-support``) or
  ``foxglove.PoseInFrame`` messages (entity = the topic's last name,
  ``/poses/hand`` -> ``hand``), plus a shape
  per entity (``sec.geometry`` metadata or the ``geometry`` option): two
  entities touch when their surfaces are within ``tolerance`` metres.

Every frame gives a raw state: the present entities and the touching pairs.
Each presence and each contact is debounced on its own: a change becomes a
key event only once it has lasted ``min_duration`` seconds, so a contact
sensor's one-frame flicker is no key event; the key event is then dated at
the frame where the change began (times come from the messages' timestamps,
relative to the first frame). Changes beginning at the same frame form one
key event. The log is streamed through the ``mcap`` library's stream reader
(:class:`~.mcap_records.RecordReader`, one chunk in memory at a time): per
message only the previous frame's lists are kept, so memory does not grow
with the log.
"""

from __future__ import annotations

import bisect
import os
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from mcap.records import Channel, Message, Metadata, Schema

from ..core.errors import Location, ReadError
from ..core.limits import check_expansion
from ..core.model import ROLES, SEC, Event, Node, Row, infer_role
from . import mcap_messages as mm
from .mcap import GEOMETRY_METADATA, ROLES_METADATA
from .mcap_geometry import Shape, compose, parse_shape, rotation, touches
from .mcap_protobuf import PROTOBUF, protobuf_decoder
from .mcap_records import RecordReader

__all__ = ["extract", "DEFAULT_MIN_DURATION", "DEFAULT_TOLERANCE", "pose_entity"]

DEFAULT_MIN_DURATION = 0.1   # seconds
DEFAULT_TOLERANCE = 0.005    # metres
_NS = 1_000_000_000
_POSE_SCHEMAS = (mm.FRAME_TRANSFORM, mm.FRAME_TRANSFORMS, mm.POSE_IN_FRAME)
#: ROS 2 tf messages (CDR with a ros2msg schema), decoded with the optional mcap-ros2-support package
ROS2_TF_SCHEMAS = ("tf2_msgs/msg/TFMessage", "tf2_msgs/TFMessage")
_ROS2 = "ros2:TFMessage"


class _Tracker:
    """Debounced presence (key: node id) and contact (key: frozenset pair) variables, and the key events."""

    def __init__(self, min_ns: int) -> None:
        self.min_ns = min_ns
        self.stable: dict[Any, bool] = {}
        self.raw_present: set[str] = set()
        self.raw_touch: set[frozenset[str]] = set()
        self.pending: dict[Any, tuple[int, int]] = {}   # key -> (start ns, start frame)
        self.events: list[tuple[int, int, dict[Any, bool]]] = []  # (start ns, frame, changes)
        self.order: dict[str, None] = {}                # entities by first appearance
        self.first: tuple[int, int] | None = None
        self.initial: tuple[set[str], set[frozenset[str]]] | None = None
        self.frames = 0

    def observe(self, t: int, frame: int, present: set[str], touch: set[frozenset[str]],
                order: Iterable[str]) -> None:
        """A frame whose raw state differs from the previous frame's (``order``: present ids in a stable order)."""
        for n in order:
            if n not in self.order:
                self.order[n] = None
        if self.first is None:
            self.first = (t, frame)
            self.initial = (set(present), set(touch))
            for n in present:
                self.stable[n] = True
            for p in touch:
                self.stable[p] = True
        else:
            for n in present.symmetric_difference(self.raw_present):
                self._change(n, n in present, t, frame)
            for p in touch.symmetric_difference(self.raw_touch):
                self._change(p, p in touch, t, frame)
        self.raw_present, self.raw_touch = present, touch
        if self.pending:
            self.tick(t)

    def _change(self, key: Any, value: bool, t: int, frame: int) -> None:
        self.pending.pop(key, None)
        if value != self.stable.get(key, False):
            self.pending[key] = (t, frame)

    def tick(self, t: int) -> None:
        """Confirm the pending changes that have lasted the minimum duration."""
        done = [(start, frame, key) for key, (start, frame) in self.pending.items() if t - start >= self.min_ns]
        if not done:
            return
        done.sort(key=lambda x: (x[0], x[1]))
        for start, frame, key in done:
            del self.pending[key]
            value = not self.stable.get(key, False)
            self.stable[key] = value
            if self.events and self.events[-1][1] == frame:
                self.events[-1][2][key] = value
            elif not self.events or self.events[-1][1] < frame:
                self.events.append((start, frame, {key: value}))
            else:  # cannot happen with one minimum duration; kept for safety
                i = bisect.bisect_left([e[1] for e in self.events], frame)
                if i < len(self.events) and self.events[i][1] == frame:
                    self.events[i][2][key] = value
                else:
                    self.events.insert(i, (start, frame, {key: value}))

    def columns(self) -> tuple[list[str], list[tuple[int, int]], list[tuple[set[str], set[frozenset[str]]]]]:
        """Entities, (time, frame) per key event and the (present, touching) state at each."""
        assert self.first is not None and self.initial is not None
        present, touch = set(self.initial[0]), set(self.initial[1])
        stamps = [self.first]
        states = [(set(present), set(touch))]
        for start, frame, changes in self.events:
            for key, value in changes.items():
                target: set[Any] = touch if isinstance(key, frozenset) else present
                (target.add if value else target.discard)(key)
            if start - self.first[0] < self.min_ns:
                # a change within the filter's duration of the first frame: the first frame was a flicker,
                # so the state that held from then on is the first column
                states[0] = (set(present), set(touch))
                continue
            stamps.append((start, frame))
            states.append((set(present), set(touch)))
        return list(self.order), stamps, states


def _roles(entities: Iterable[str], meta_roles: Mapping[str, str], hand: Iterable[str], background: Iterable[str],
           path: str) -> dict[str, str]:
    for n, r in meta_roles.items():
        if r not in ROLES:
            raise ReadError(f"metadata {ROLES_METADATA} gives {n!r} the role {r!r}, not one of {', '.join(ROLES)}",
                            Location(file=path, record=f"Metadata record {ROLES_METADATA!r}"), "bad-metadata")
    hands, grounds = set(hand), set(background)
    if hands & grounds:
        raise ValueError(f"{', '.join(sorted(hands & grounds))} given as both hand and background")
    out = {}
    for n in entities:  # each source decides only the entities it names; the rest are inferred
        if n in hands:
            out[n] = "hand"
        elif n in grounds:
            out[n] = "background"
        elif n in meta_roles:
            out[n] = meta_roles[n]
        else:
            out[n] = infer_role(n)
    return out


def _row_pairs(entities: list[str], states: list[tuple[set[str], set[frozenset[str]]]], path: str,
               topic: str) -> list[tuple[str, str]]:
    """The pairs that get a row, bounded before any row is built.

    Two entities present at every key event that never touch have the row
    ``N...N``, which the model implies for a pair it does not list (SPEC 8.1):
    such rows are left out, so a log naming N entities does not become
    N(N-1)/2 rows. A pair with an entity that comes and goes, or that touches,
    is listed. An always-present entity whose listed rows would not show it
    present everywhere keeps one of its implied rows, so presence stays exact.
    """
    n_states = len(states)
    count: dict[str, int] = dict.fromkeys(entities, 0)
    touched: set[frozenset[str]] = set()
    for p, t in states:
        for x in p:
            count[x] += 1
        touched |= t
    always = [x for x in entities if count[x] == n_states]
    varying = [x for x in entities if count[x] != n_states]
    n_always, n_var = len(always), len(varying)
    n_pairs = n_var * (n_var - 1) // 2 + n_var * n_always + n_always
    check_expansion(n_pairs, n_states, path, f"{len(entities)} entities ({n_var} of them coming and going)",
                    Location(record=f"topic {topic!r}"))
    is_always = set(always)
    covered: set[str] = set()  # always-present entities whose listed rows show them present at every key event
    pairs = []
    index = {x: i for i, x in enumerate(entities)}
    for i, a in enumerate(entities):
        for b in entities[i + 1:]:
            if a in is_always and b in is_always:
                if frozenset((a, b)) in touched:
                    pairs.append((a, b))
                    covered.update((a, b))
                continue
            pairs.append((a, b))
    # rows with varying partners show an always-present entity only where one of them is present
    if always and varying and not all(any(b in p for b in varying) for p, _ in states):
        for a in always:
            partner = next((c for c in always if c != a), None)
            if a not in covered and partner is not None:
                pairs.append((a, partner) if index[a] < index[partner] else (partner, a))
                covered.update((a, partner))
    if not pairs and len(entities) >= 2:  # nothing ever changes: one row says so
        pairs.append((entities[0], entities[1]))
    return pairs


def _build(tracker: _Tracker, roles: dict[str, str], path: str, topic: str, options: dict[str, Any]) -> SEC:
    entities, stamps, states = tracker.columns()
    t0 = stamps[0][0]
    rows = []
    for a, b in _row_pairs(entities, states, path, topic):
        key = frozenset((a, b))
        rel = "".join("A" if a not in p or b not in p else "T" if key in t else "N" for p, t in states)
        rows.append(Row((a, b), rel))
    if len(entities) < 2:
        raise ReadError(f"the log names fewer than two entities ({', '.join(entities) or 'none'}): no SEC",
                        Location(file=path, record=f"topic {topic!r}"), "no-sec")
    events = [Event(time=(t - t0) / _NS, frame=f) for t, f in stamps]
    meta = {"source": {"file": Path(path).name, "topic": topic, "frames": tracker.frames,
                       "start": mm.ns_stamp(t0), **options}}
    return SEC([Node(n, roles[n]) for n in entities], rows, events, id=Path(path).stem, meta=meta)


def pose_entity(topic: str) -> str:
    """The entity a PoseInFrame topic is about: its last name, skipping a final ``pose``."""
    parts = [p for p in topic.split("/") if p]
    if len(parts) >= 2 and parts[-1].lower() in ("pose", "poses"):
        return parts[-2]
    return parts[-1] if parts else topic


class _Poses:
    """Latest transform per frame id, and the contact state of the entities with geometry."""

    def __init__(self, geometry: dict[str, Shape], tolerance: float, max_age_ns: int | None, path: str) -> None:
        self.geometry = geometry
        self.tolerance = tolerance
        self.max_age_ns = max_age_ns
        self.path = path
        self.tf: dict[str, tuple[str, tuple[float, float, float], Any]] = {}
        self.seen: dict[str, int] = {}
        self.frame_t: int | None = None
        self.frame = -1

    def update(self, t: int, parent: str, child: str, pos: tuple[float, float, float], q: tuple[float, ...]) -> None:
        self.tf[child] = (parent, pos, rotation(q))  # type: ignore[arg-type]
        self.seen[child] = t

    def world(self, entity: str) -> tuple[str, tuple[Any, Any]]:
        parent, pos, rot = self.tf[entity]
        pose = (pos, rot)
        depth = 0
        while parent in self.tf:
            depth += 1
            if depth > 64:
                raise ReadError(f"the transforms of {entity!r} form a cycle", Location(file=self.path), "bad-transforms")
            pp, ppos, prot = self.tf[parent]
            pose = compose((ppos, prot), pose)
            parent = pp
        return parent, pose

    def state(self, t: int) -> tuple[set[str], set[frozenset[str]]]:
        present = []
        for n in self.geometry:
            if n in self.tf and (self.max_age_ns is None or t - self.seen[n] <= self.max_age_ns):
                present.append(n)
        posed = {}
        root = None
        for n in present:
            r, pose = self.world(n)
            if root is None:
                root = r
            elif r != root:
                raise ReadError(f"entity {n!r} is posed in frame {r!r}, others in {root!r}, and no transform "
                                "connects them", Location(file=self.path), "bad-transforms")
            posed[n] = pose
        touch = set()
        for i, a in enumerate(present):
            for b in present[i + 1:]:
                if touches(self.geometry[a], posed[a], self.geometry[b], posed[b], self.tolerance):
                    touch.add(frozenset((a, b)))
        return set(present), touch


def _ros2_decoder(path: str, channel: Channel, schema: Schema) -> Callable[[bytes], Any]:
    """A CDR decoder for a ROS 2 ``tf2_msgs/msg/TFMessage`` channel (needs mcap-ros2-support)."""
    label = mm.channel_label(channel, schema)
    loc = Location(file=path, record=label)
    if channel.message_encoding != "cdr":
        raise ReadError(f"unsupported message encoding {channel.message_encoding!r} for a ROS 2 message "
                        "(expected 'cdr')", loc, "unsupported-encoding")
    if schema.encoding != "ros2msg":
        raise ReadError(f"unknown schema encoding {schema.encoding!r} for a ROS 2 message (only 'ros2msg' "
                        "schemas are supported)", loc, "unsupported-encoding")
    try:
        from mcap_ros2.decoder import DecoderFactory
    except ImportError:
        raise ReadError("ROS 2 tf messages need the mcap-ros2-support package (pip install mcap-ros2-support)",
                        loc, "missing-dependency") from None
    try:
        decoder = DecoderFactory().decoder_for("cdr", schema)
    except Exception as exc:  # the ros2msg parser raises assorted errors on bad schema text
        raise ReadError(f"cannot parse the ros2msg schema ({exc})", loc, "bad-schema") from None
    if decoder is None:
        raise ReadError("mcap-ros2-support cannot decode this channel", loc, "unsupported-encoding")
    return decoder


_Transform = tuple[int, str, str, tuple[float, float, float], tuple[float, float, float, float]]


def _ros2_transforms(decoded: Any) -> list[_Transform]:
    """The transforms of a decoded TFMessage, checked like foxglove.FrameTransform."""
    out = []
    for j, tr in enumerate(decoded.transforms):
        t, r = tr.transform.translation, tr.transform.rotation
        out.append(mm.frame_transform({
            "timestamp": {"sec": tr.header.stamp.sec, "nsec": tr.header.stamp.nanosec},
            "parent_frame_id": tr.header.frame_id, "child_frame_id": tr.child_frame_id,
            "translation": {"x": t.x, "y": t.y, "z": t.z}, "rotation": {"x": r.x, "y": r.y, "z": r.z, "w": r.w},
        }, f"transforms[{j}]"))
    return out


def extract(path: str | os.PathLike[str], topic: str = "/contacts", hand: str | Iterable[str] | None = None,
            background: str | Iterable[str] | None = None, min_duration: float = DEFAULT_MIN_DURATION,
            tolerance: float = DEFAULT_TOLERANCE, recover: bool = False,
            progress: Callable[[int, int], None] | None = None, geometry: Mapping[str, Any] | None = None,
            max_age: float | None = None) -> SEC:
    """The SEC of a raw log: from the contact stream on ``topic``, or else from the pose streams.

    ``hand``/``background`` name entities with those roles (overriding the
    ``sec.roles`` metadata record); ``geometry`` maps entity -> shape (overriding
    ``sec.geometry``); ``max_age`` (seconds) makes an entity absent when its pose
    is older than that. ``progress(bytes_done, bytes_total)`` is called per chunk.
    With ``recover`` a truncated log gives the SEC of its complete part and
    ``meta["source"]["lost"]`` says what was dropped.
    """
    name = str(path)
    if min_duration < 0 or tolerance < 0 or (max_age is not None and max_age <= 0):
        raise ValueError("min_duration and tolerance must be >= 0, max_age > 0")
    hands = [hand] if isinstance(hand, str) else list(hand or [])
    grounds = [background] if isinstance(background, str) else list(background or [])
    min_ns = round(min_duration * _NS)
    shapes: dict[str, Shape] | None = None
    if geometry is not None:
        shapes = {str(k): parse_shape(v, str(k)) for k, v in geometry.items()}
    contacts = _Tracker(min_ns)
    pose_tracker = _Tracker(min_ns)
    poses: _Poses | None = None
    reader = RecordReader(name, recover=recover, progress=progress)
    schemas: dict[int, Schema] = {}
    channels: dict[int, tuple[Channel, Schema | None]] = {}
    target: int | None = None
    pose_channels: dict[int, str] = {}   # channel id -> schema name
    ros2_decoders: dict[int, Callable[[bytes], Any]] = {}
    counts: dict[int, int] = {}
    prefetched = _summary_metadata(name)  # roles and shapes before the first pose, when the log has a summary
    meta_roles: dict[str, str] = dict(prefetched.get(ROLES_METADATA, {}))
    meta_geometry: dict[str, str] | None = prefetched.get(GEOMETRY_METADATA)
    topics_seen: list[str] = []
    pending_pose: list[tuple[int, int, bytes]] = []  # pose messages seen before any geometry was known

    decode_text = mm._decode_text
    raw_decode = mm._raw_decode
    prev_p: Any = None
    prev_t: Any = None
    frame = -1
    last_t = -1
    NS = _NS

    proto_contact: Callable[[bytes], Any] | None = None   # the contact channel's decoder when it is protobuf
    proto_decoders: dict[int, Callable[[bytes], Any]] = {}  # pose channels in protobuf

    def decode_of(cid: int) -> Callable[[bytes], Any]:
        return proto_decoders.get(cid, mm.decode)

    def bad(cid: int, i: int, log_time: int, reason: str) -> ReadError:
        ch, sc = channels[cid]
        return mm.message_error(name, ch, sc, i, log_time, reason, reader.where)

    def pose_message(cid: int, log_time: int, data: bytes) -> None:
        assert poses is not None
        i = counts[cid] = counts.get(cid, -1) + 1
        kind = pose_channels[cid]
        items: list[_Transform]
        try:
            if kind == _ROS2:
                try:
                    decoded = ros2_decoders[cid](data)
                except Exception as exc:  # CDR decoding fails with struct.error, IndexError, ...
                    raise mm.BadMessage(f"not a CDR tf2_msgs/msg/TFMessage ({type(exc).__name__}: {exc})") from None
                items = _ros2_transforms(decoded)
            elif kind == mm.POSE_IN_FRAME:
                t, parent, pos, q = mm.pose_in_frame(decode_of(cid)(data))
                items = [(t, parent, pose_entity(channels[cid][0].topic), pos, q)]
            elif kind == mm.FRAME_TRANSFORM:
                items = [mm.frame_transform(decode_of(cid)(data))]
            else:
                d = decode_of(cid)(data)
                if type(d) is not dict or type(d.get("transforms")) is not list:
                    raise mm.BadMessage("transforms is not a list")
                items = [mm.frame_transform(x, f"transforms[{j}]") for j, x in enumerate(d["transforms"])]
        except mm.BadMessage as exc:
            raise bad(cid, i, log_time, str(exc)) from None
        for t, parent, child, pos, q in items:
            if poses.frame_t is not None and t != poses.frame_t:
                if t < poses.frame_t:
                    raise bad(cid, i, log_time, f"timestamp {mm.ns_to_text(t)} is earlier than the previous "
                                                f"frame's {mm.ns_to_text(poses.frame_t)}")
                _pose_frame(pose_tracker, poses)
            poses.frame_t = t
            poses.update(t, parent, child, pos, q)

    for record in reader:
        if type(record) is Message:
            a = record.channel_id
            if a == target:
                # ---- the hot loop: one contact frame
                frame += 1
                data = record.data
                try:
                    if proto_contact is not None:
                        d = proto_contact(data)
                    else:
                        text = data.decode()
                        try:
                            d, end = raw_decode(text)
                        except ValueError:
                            end = -1
                        if end != len(text):  # whitespace around the document, or not JSON: the full decoder says
                            d = decode_text(text)
                    ts = d["timestamp"]
                    s = ts["sec"]
                    ns = ts["nsec"]
                    if type(s) is not int or type(ns) is not int or s < 0 or not 0 <= ns < NS:
                        raise mm.BadMessage("timestamp needs integer sec >= 0 and 0 <= nsec <= 999999999")
                    t = s * NS + ns
                    p = d["present"]
                    tc = d["touching"]
                    if t < last_t:
                        raise mm.BadMessage(f"timestamp {mm.ns_to_text(t)} is earlier than the previous "
                                            f"frame's {mm.ns_to_text(last_t)}")
                    last_t = t
                    if p != prev_p or tc != prev_t:
                        pres = set(mm.node_list(p, "present"))
                        touch = {frozenset(x) for x in mm.pair_list(tc, "touching", pres)}
                        contacts.observe(t, frame, pres, touch, p)
                        prev_p, prev_t = p, tc
                    elif contacts.pending:
                        contacts.tick(t)
                except mm.BadMessage as exc:
                    raise bad(a, frame, record.log_time, str(exc)) from None
                except (KeyError, TypeError, AttributeError, ValueError, RecursionError):
                    reason = _contact_reason(data) if proto_contact is None else "not a sec.ContactFrame"
                    raise bad(a, frame, record.log_time, reason) from None
            elif a in pose_channels:
                if poses is None:
                    shapes_now = _shapes(shapes, meta_geometry, name)
                    if shapes_now is None:
                        if len(pending_pose) > 100_000:
                            raise ReadError("pose messages but no entity geometry: give a sec.geometry metadata "
                                            "record before the poses, or the geometry option",
                                            Location(file=name), "no-geometry")
                        pending_pose.append((a, record.log_time, record.data))
                        continue
                    poses = _Poses(shapes_now, tolerance, None if max_age is None else round(max_age * NS), name)
                    for item in pending_pose:
                        pose_message(*item)
                    pending_pose.clear()
                pose_message(a, record.log_time, record.data)
            elif a not in channels:
                raise reader.error(f"message on channel {a}, which has no Channel record before it")
        elif type(record) is Channel:
            ch = record
            sc = schemas.get(ch.schema_id) if ch.schema_id else None
            if ch.schema_id and sc is None:
                raise reader.error(f"channel {ch.id} {ch.topic!r} names schema {ch.schema_id}, which is not defined")
            if ch.id in channels:
                continue
            channels[ch.id] = (ch, sc)
            topics_seen.append(ch.topic)
            if ch.topic == topic:
                if ch.message_encoding == PROTOBUF:
                    proto_contact = protobuf_decoder(name, ch, sc, (mm.CONTACT_FRAME,))
                else:
                    mm.check_channel(name, ch, sc, (mm.CONTACT_FRAME,))
                if target is not None:
                    raise reader.error(f"two channels carry topic {topic!r}")
                target = ch.id
            elif sc is not None and sc.name in _POSE_SCHEMAS:
                if ch.message_encoding == PROTOBUF:
                    proto_decoders[ch.id] = protobuf_decoder(name, ch, sc, _POSE_SCHEMAS)
                else:
                    mm.check_channel(name, ch, sc, _POSE_SCHEMAS)
                pose_channels[ch.id] = sc.name
            elif sc is not None and sc.name in ROS2_TF_SCHEMAS:
                ros2_decoders[ch.id] = _ros2_decoder(name, ch, sc)
                pose_channels[ch.id] = _ROS2
        elif type(record) is Schema:
            schemas.setdefault(record.id, record)
        elif type(record) is Metadata:
            if record.name == ROLES_METADATA:
                meta_roles.update(record.metadata)
            elif record.name == GEOMETRY_METADATA:
                meta_geometry = dict(record.metadata)
    contacts.frames = frame + 1
    loss = reader.loss
    options: dict[str, Any] = {"min_duration": min_duration}
    if loss is not None and loss.any:
        options["lost"] = {**loss.to_dict(), "summary": str(loss)}
    if target is not None and contacts.first is not None:
        roles = _roles(contacts.order, meta_roles, hands, grounds, name)
        return _build(contacts, roles, name, topic, options)
    if target is not None and not pose_channels:
        raise ReadError(f"topic {topic!r} has no messages", Location(file=name, record=f"topic {topic!r}"), "empty")
    if pose_channels:
        if poses is None:
            if pending_pose:
                raise ReadError("pose messages but no entity geometry: give a sec.geometry metadata record "
                                "or the geometry option (--geometry)", Location(file=name), "no-geometry")
            raise ReadError("the pose channels have no messages", Location(file=name), "empty")
        if poses.frame_t is not None:
            _pose_frame(pose_tracker, poses)
        if pose_tracker.first is None:
            raise ReadError("no pose of an entity with geometry", Location(file=name), "empty")
        pose_tracker.frames = poses.frame + 1
        roles = _roles(pose_tracker.order, meta_roles, hands, grounds, name)
        options["tolerance"] = tolerance
        return _build(pose_tracker, roles, name, "poses", options)
    found = ", ".join(repr(t) for t in topics_seen) or "none"
    damage = f" (the log is damaged: {loss})" if loss is not None and loss.any else ""
    raise ReadError(f"no {mm.CONTACT_FRAME} channel on topic {topic!r} and no pose channels "
                    f"({', '.join(_POSE_SCHEMAS + ROS2_TF_SCHEMAS)}); topics in the log: {found}{damage}",
                    Location(file=name), "no-stream")


def _summary_metadata(path: str) -> dict[str, dict[str, str]]:
    """The metadata records found through the summary section's index; {} when there is none.

    Metadata is often written after the messages; the index at the end of a
    whole log finds it without reading the data. A damaged log simply yields
    nothing here: the linear pass then reads (and reports) everything.
    """
    try:
        from mcap.reader import SeekingReader

        with open(path, "rb") as fh:
            reader = SeekingReader(fh, validate_crcs=True, record_size_limit=1 << 24)
            if reader.get_summary() is None:
                return {}
            return {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except Exception:  # noqa: BLE001 - any failure only means "no shortcut"
        return {}


def _pose_frame(tracker: _Tracker, poses: _Poses) -> None:
    """Evaluate the frame that just ended (all messages at poses.frame_t)."""
    assert poses.frame_t is not None
    poses.frame += 1
    present, touch = poses.state(poses.frame_t)
    if tracker.first is None or present != tracker.raw_present or touch != tracker.raw_touch:
        if present:
            tracker.observe(poses.frame_t, poses.frame, present, touch, [n for n in poses.geometry if n in present])
    elif tracker.pending:
        tracker.tick(poses.frame_t)


def _shapes(option: dict[str, Shape] | None, meta: dict[str, str] | None, path: str) -> dict[str, Shape] | None:
    if option is not None:
        return option
    if meta is None:
        return None
    out = {}
    for k, v in meta.items():
        try:
            out[k] = parse_shape(v, k)
        except ValueError as exc:
            raise ReadError(str(exc), Location(file=path, record=f"Metadata record {GEOMETRY_METADATA!r}"),
                            "bad-metadata") from None
    return out


def _contact_reason(data: bytes) -> str:
    """Why a contact frame failed the fast checks (the slow, precise checker)."""
    try:
        d = mm.decode(data)
        if type(d) is not dict:
            return "not a JSON object"
        for key in ("timestamp", "present", "touching"):
            if key not in d:
                return f"{key!r} is missing"
        mm.stamp_ns(d["timestamp"])
        pres = set(mm.node_list(d["present"], "present"))
        mm.pair_list(d["touching"], "touching", pres)
    except mm.BadMessage as exc:
        return str(exc)
    return "not a sec.ContactFrame"
