"""The Semantic Event Chain as an immutable value.

A :class:`SEC` is a set of nodes (entities with a role), a sequence of key
events (columns) and one row of relations per unordered pair of nodes
(SPEC sections 1 and 8.1). Pairs that are not listed are ``N`` wherever both
nodes are present and ``A`` otherwise, so SECs may leave out always-N rows.

Values never change after construction; every operation returns a new SEC
that shares what it did not change, so copies are cheap.
"""

from __future__ import annotations

import operator
import re
from dataclasses import dataclass, field, replace
from functools import partial
from itertools import chain, compress
from typing import TYPE_CHECKING, Any, Iterable, Iterator, Mapping, NamedTuple, Sequence, overload

from .errors import Diagnostic, InvalidSEC, Location, Severity
from .relations import Codes, only_letters, parse_relations

if TYPE_CHECKING:  # networkx is imported only where graphs are asked for
    import networkx as nx

__all__ = [
    "ROLES",
    "HAND_SHAPES",
    "TRAJECTORY_PATTERNS",
    "Node",
    "Event",
    "Row",
    "Pose",
    "Trajectory",
    "Annotation",
    "Segment",
    "SEC",
    "pair_key",
]

ROLES = ("hand", "object", "tool", "background")
#: Table IV of the paper
HAND_SHAPES = ("flat", "point", "nail", "edge", "fist", "hook", "hollow", "grasp")
TRAJECTORY_PATTERNS = ("linear", "circular", "repetitive", "rotational", "free")

# byte tables: a relation string as the bits of an int (event 0 is the top bit)
_PRESENT = bytes.maketrans(b"ANT", b"011")
#: the same as one byte per key event (0 or 1), for int.from_bytes
_PRESENT_BYTES = bytes.maketrans(b"ANT", b"\x00\x01\x01")
_PAIR, _RELATIONS = operator.itemgetter(0), operator.itemgetter(1)
_TOUCH = bytes.maketrans(b"ANT", b"001")


#: the shared empty ``extra`` of events without one (never mutated; a plain dict so that SECs pickle)
_NO_EXTRA: Mapping[str, Any] = {}


def pair_key(a: str, b: str) -> frozenset[str]:
    """The unordered key of a row."""
    return frozenset((a, b))


def _mask(relations: str, table: bytes) -> int:
    """Bit mask of the events where the translated letter is 1 (event 0 is the top bit)."""
    return int(relations.encode("ascii").translate(table), 2) if relations else 0


class Node(NamedTuple):
    """An entity of the scene: a hand, an object, a tool or the background."""

    id: str
    role: str = "object"
    label: str | None = None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"id": self.id, "role": self.role}
        if self.label is not None:
            d["label"] = self.label
        return d


class Event(NamedTuple):
    """Metadata of one key event (column): time in seconds, frame number, learned confidence."""

    time: float | None = None
    frame: int | None = None
    confidence: float | None = None
    extra: Mapping[str, Any] = _NO_EXTRA

    @property
    def is_empty(self) -> bool:
        return self.time is None and self.frame is None and self.confidence is None and not self.extra

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {}
        if self.time is not None:
            d["time"] = self.time
        if self.frame is not None:
            d["frame"] = self.frame
        if self.confidence is not None:
            d["confidence"] = self.confidence
        for k in sorted(self.extra):
            d[k] = self.extra[k]
        return d


class Row(NamedTuple):
    """The relations of one unordered pair of nodes over all key events (a light immutable tuple)."""

    pair: tuple[str, str]
    relations: str
    confidence: float | None = None

    @property
    def key(self) -> frozenset[str]:
        return frozenset(self.pair)

    @property
    def changes(self) -> bool:
        """Whether the relation ever changes: rows that never change carry no information."""
        return len(set(self.relations)) > 1

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"pair": list(self.pair), "relations": self.relations}
        if self.confidence is not None:
            d["confidence"] = self.confidence
        return d


@dataclass(frozen=True)
class Pose:
    """Position in metres and orientation as a unit quaternion (x, y, z, w), optionally relative to a node."""

    position: tuple[float, float, float] | None = None
    orientation: tuple[float, float, float, float] | None = None
    frame: str | None = None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {}
        if self.position is not None:
            d["position"] = list(self.position)
        if self.orientation is not None:
            d["orientation"] = list(self.orientation)
        if self.frame is not None:
            d["frame"] = self.frame
        return d


@dataclass(frozen=True)
class Trajectory:
    """Trajectory descriptors at a temporal anchor (SPEC section 8.1)."""

    pattern: str | None = None
    dynamic: bool | None = None
    velocity: float | tuple[float, ...] | None = None
    acceleration: float | tuple[float, ...] | None = None
    start: tuple[float, float, float] | None = None
    end: tuple[float, float, float] | None = None

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {}
        for name in ("pattern", "dynamic", "velocity", "acceleration", "start", "end"):
            value = getattr(self, name)
            if value is not None:
                d[name] = list(value) if isinstance(value, tuple) else value
        return d


@dataclass(frozen=True)
class Annotation:
    """Pose, trajectory and hand shape attached to a node or a pair at a key event.

    ``extra`` keeps descriptors the toolkit does not model (e.g. unknown GraphML keys).
    """

    event: int
    node: str | None = None
    pair: tuple[str, str] | None = None
    pose: Pose | None = None
    trajectory: Trajectory | None = None
    hand_shape: str | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def target(self) -> str | tuple[str, str] | None:
        return self.node if self.node is not None else self.pair

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"event": self.event}
        if self.node is not None:
            d["node"] = self.node
        if self.pair is not None:
            d["pair"] = list(self.pair)
        if self.pose is not None:
            d["pose"] = self.pose.to_dict()
        if self.trajectory is not None:
            d["trajectory"] = self.trajectory.to_dict()
        if self.hand_shape is not None:
            d["hand_shape"] = self.hand_shape
        if self.extra:
            d["extra"] = {k: self.extra[k] for k in sorted(self.extra)}
        return d


_NEW = object.__new__


def _node_pose_annotation(event: int, node: str, position: tuple[float, ...], orientation: tuple[float, ...],
                          trajectory: Trajectory | None = None) -> Annotation:
    """``Annotation(event, node, pose=Pose(position, orientation), trajectory=trajectory)``, as its constructors
    build it, at half their cost (a frozen dataclass sets each field through ``object.__setattr__``): for readers
    building tens of thousands of them from checked values."""
    pose = _NEW(Pose)
    pose.__dict__.update(position=position, orientation=orientation, frame=None)
    ann = _NEW(Annotation)
    ann.__dict__.update(event=event, node=node, pair=None, pose=pose, trajectory=trajectory, hand_shape=None,
                        extra={})
    return ann


def _pattern_trajectory(pattern: str, dynamic: bool) -> Trajectory:
    """``Trajectory(pattern, dynamic)`` at half the constructor's cost (as :func:`_node_pose_annotation`)."""
    traj = _NEW(Trajectory)
    traj.__dict__.update(pattern=pattern, dynamic=dynamic, velocity=None, acceleration=None, start=None, end=None)
    return traj


class _PlainAnnotations:
    """Annotations whose bulk (a node with a pose of position and orientation) is kept as checked columns until
    :attr:`SEC.annotations` is first read: a reader of a large recording builds its tens of thousands of
    :class:`Annotation` objects only when they are used (``sf.load`` of a 10 MB recording then costs about what
    parsing it does). The columns are the reader's own lists, held by nobody else; ``others`` are the remaining
    annotations, built, at the places where ``plain`` (one flag per annotation; None: all plain) is False."""

    __slots__ = ("events", "nodes", "positions", "orientations", "finite", "others", "plain", "distinct")

    def __init__(self, events: list[int], nodes: list[str], positions: Sequence[Sequence[float]],
                 orientations: Sequence[Sequence[float]], finite: bool, others: Sequence[Annotation] = (),
                 plain: list[bool] | None = None, distinct: set[str] | None = None) -> None:
        self.events, self.nodes, self.positions, self.orientations = events, nodes, positions, orientations
        self.finite = finite  # every number of the positions and orientations is an int or float and finite
        self.others, self.plain = tuple(others), plain
        #: the set of ``nodes`` where the reader made it (a few ids: checking them beats a pass over all)
        self.distinct = distinct

    def build(self) -> tuple[Annotation, ...]:
        """The annotations, the plain ones as ``Annotation(event, node, pose=Pose(position, orientation))``."""
        built = map(_node_pose_annotation, self.events, self.nodes, map(tuple, self.positions),
                    map(tuple, self.orientations))
        if self.plain is None:
            return tuple(built)
        others = iter(self.others)
        return tuple(next(built) if flag else next(others) for flag in self.plain)

    def __iter__(self) -> Iterator[Annotation]:
        return iter(self.build())

    def __len__(self) -> int:
        return len(self.events) + len(self.others)

    def look_fine(self, ids: set[str], n_events: int) -> bool:
        """What :func:`_annotations_look_fine` says of the built annotations, from the columns."""
        if self.others and not _annotations_look_fine(self.others, ids, n_events):
            return False
        if not self.events:
            return True
        return self.finite and min(self.events) >= 0 and max(self.events) < n_events and \
            ids.issuperset(self.nodes if self.distinct is None else self.distinct)


@dataclass(frozen=True)
class Segment:
    """One manipulation primitive of a recording: hand, column span [start, stop) and its SEC."""

    hand: str | None
    start: int
    stop: int
    sec: "SEC"


def _structure_diagnostics(
    nodes: Sequence[Node], rows: Sequence[Row], n_events: int | None
) -> list[Diagnostic]:
    """Structural problems of already-typed parts (shared by the constructor and the validator)."""
    out: list[Diagnostic] = []
    ids: dict[str, int] = {}
    out.extend(_id_diagnostics(nodes))
    for i, node in enumerate(nodes):
        if node.id in ids:
            out.append(
                Diagnostic("duplicate-node", f"node id {node.id!r} is declared twice", Severity.ERROR,
                           Location(node=node.id, path=("nodes", i)))
            )
        ids.setdefault(node.id, i)
        if node.role not in ROLES:
            out.append(
                Diagnostic("bad-role", f"node {node.id!r} has role {node.role!r}, not one of {', '.join(ROLES)}",
                           Severity.ERROR, Location(node=node.id, path=("nodes", i, "role")))
            )
    if not rows:
        out.append(Diagnostic("no-rows", "the SEC has no rows", Severity.ERROR, Location(path=("rows",))))
        return out
    length = n_events if n_events is not None else len(rows[0].relations)
    if length and not out and _rows_look_fine(rows, ids, length):
        return _absence_diagnostics(rows, length)
    seen: dict[frozenset[str], int] = {}
    for i, row in enumerate(rows):
        pair = row.pair
        a, b = pair
        rel = row.relations
        key = frozenset(pair)
        if a == b or a not in ids or b not in ids or key in seen or len(rel) != length or not only_letters(rel):
            out.extend(_row_diagnostics(i, row, ids, seen, length, n_events is not None))
        if key not in seen:
            seen[key] = i
    if length == 0:
        out.append(Diagnostic("no-events", "the SEC has no key events", Severity.ERROR, Location(path=("rows",))))
    if out:
        return out
    out.extend(_absence_diagnostics(rows, length))
    return out


#: what a node id may not hold (schemas/sec.schema.json, $defs/nodeId): control characters (C0, DEL, C1),
#: line and paragraph separators, and unpaired surrogates; every writer can write the rest and read it back
_BAD_ID_CHAR = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\ud800-\udfff]")
#: unpaired surrogates: no UTF-8 writer can write them
_SURROGATE = re.compile("[\ud800-\udfff]")


def _id_diagnostics(nodes: Sequence[Node]) -> list[Diagnostic]:
    """Node ids that are not non-empty strings free of control characters (one bulk check first)."""
    try:
        joined = "".join([n.id for n in nodes])
        if _BAD_ID_CHAR.search(joined) is None and all(n.id for n in nodes):
            return []
    except TypeError:
        pass
    out = []
    for i, node in enumerate(nodes):
        nid = node.id
        if not isinstance(nid, str) or not nid:
            why = "is empty" if nid == "" else f"is {type(nid).__name__}, not a string"
            out.append(Diagnostic("bad-id", f"node {i}: the id {why}", Severity.ERROR, Location(path=("nodes", i, "id"))))
            continue
        bad = _BAD_ID_CHAR.search(nid)
        if bad is not None:
            out.append(Diagnostic("bad-id", f"node id {nid!r} holds the character U+{ord(bad.group()):04X}: ids may "
                                  "not hold control characters, line separators or unpaired surrogates",
                                  Severity.ERROR, Location(path=("nodes", i, "id"))))
    return out


#: integers a double cannot hold (JSON allows 10**400; no float-based writer or reader does)
_DOUBLE_LIMIT = 2 ** 1024


def _shown(v: Any) -> str:
    """A number for a message: an integer beyond a double by its length, not its 400 digits."""
    return f"an integer of {len(str(abs(v)))} digits" if type(v) is int else repr(v)


def _bad_number(v: Any) -> bool:
    t = type(v)
    return (t is float and v - v != 0) or (t is int and not -_DOUBLE_LIMIT < v < _DOUBLE_LIMIT)


def _free_form(value: Any, path: tuple[str | int, ...], out: list[Diagnostic], what: str) -> None:
    """Non-finite numbers, unpaired surrogates and too deep nesting in a free-form value (iteratively)."""
    from .limits import MAX_JSON_DEPTH

    stack: list[tuple[Any, tuple[str | int, ...]]] = [(value, path)]
    base = len(path)
    while stack and len(out) < 100:
        v, p = stack.pop()
        t = type(v)
        if t is float or t is int:
            if _bad_number(v):
                out.append(Diagnostic("non-finite", f"{what} holds the number {_shown(v)}, which a double cannot hold",
                                      Severity.ERROR, Location(path=p)))
        elif t is str:
            if _SURROGATE.search(v):
                out.append(Diagnostic("bad-string", f"{what} holds an unpaired surrogate, which UTF-8 cannot hold",
                                      Severity.ERROR, Location(path=p)))
        elif isinstance(v, (dict, list, tuple)):
            if len(p) - base >= MAX_JSON_DEPTH:
                out.append(Diagnostic("too-deep", f"{what} nests deeper than {MAX_JSON_DEPTH} levels",
                                      Severity.ERROR, Location(path=p[:base + 1])))
                continue
            if isinstance(v, dict):
                for k, x in v.items():
                    if type(k) is str and _SURROGATE.search(k):
                        out.append(Diagnostic("bad-string", f"{what} holds a key with an unpaired surrogate",
                                              Severity.ERROR, Location(path=p)))
                    stack.append((x, p + (str(k),)))
            else:
                stack.extend((x, p + (j,)) for j, x in enumerate(v))


def _value_diagnostics(rows: Sequence[Row], events: Sequence[Event] | None, annotations: Sequence["Annotation"],
                       meta: Mapping[str, Any] | None) -> list[Diagnostic]:
    """Values no writer could write back: non-finite numbers (``1e999`` reads as inf), unpaired surrogates,
    free-form values nested too deeply. Bulk checks first; the precise pass only where one fails."""
    out: list[Diagnostic] = []
    set_ = partial(operator.is_not, None)
    if _bad_total(list(filter(set_, map(_THIRD, rows)))):
        for i, r in enumerate(rows):
            if _bad_number(r[2]):
                out.append(Diagnostic("non-finite", f"row {r.pair[0]}-{r.pair[1]} has confidence {_shown(r[2])}",
                                      Severity.ERROR, Location(pair=r.pair, path=("rows", i, "confidence"))))
    events = events or ()
    if _bad_total(list(filter(set_, map(_FIRST, events)))) or _bad_total(list(filter(set_, map(_THIRD, events)))):
        for k, e in enumerate(events):
            for name, v in (("time", e.time), ("confidence", e.confidence)):
                if _bad_number(v):
                    out.append(Diagnostic("non-finite", f"key event {k} has {name} {_shown(v)}, which a double cannot hold",
                                          Severity.ERROR, Location(event=k, path=("events", k, name))))
    if any(map(_FOURTH, events)):
        for k, e in enumerate(events):
            if e.extra:
                _free_form(e.extra, ("events", k), out, f"key event {k}")
    for i, a in enumerate(annotations):
        p, t = a.pose, a.trajectory
        nums: list[Any] = []
        if p is not None:
            nums += [("pose", "position", p.position), ("pose", "orientation", p.orientation)]
        if t is not None:
            nums += [("trajectory", n, getattr(t, n)) for n in ("velocity", "acceleration", "start", "end")]
        for part, name, v in nums:
            vals = v if isinstance(v, (tuple, list)) else (v,) if v is not None else ()
            if any(map(_bad_number, vals)):
                out.append(Diagnostic("non-finite", f"annotation {i} has a {part} {name} of {tuple(vals)!r}: "
                                      "not finite", Severity.ERROR,
                                      Location(event=a.event, path=("annotations", i, part, name))))
        if a.extra:
            _free_form(a.extra, ("annotations", i, "extra"), out, f"annotation {i}")
    if meta:
        _free_form(meta, ("meta",), out, "meta")
    return out


_FIRST, _THIRD, _FOURTH = operator.itemgetter(0), operator.itemgetter(2), operator.itemgetter(3)


def _bad_total(values: Iterable[Any]) -> bool:
    """Whether some value may be non-finite (a finite sum rules it out in one C-level pass; none: False)."""
    try:
        total = sum(values)
    except (TypeError, OverflowError):  # an int beyond a double among floats: the one-by-one checks say which
        return True
    if type(total) is int:
        return not -_DOUBLE_LIMIT < total < _DOUBLE_LIMIT
    return total - total != 0


def _row_relations(row: Sequence[object]) -> str | Sequence[object]:
    """The relations of a ``[a, b, relations]`` or ``[a, b, r1, r2, ...]`` row given as a sequence."""
    rel = row[2] if len(row) == 3 else row[2:]
    return rel if isinstance(rel, (str, Sequence)) else [rel]


def _rows_look_fine(rows: Sequence[Row], ids: Mapping[str, int], length: int) -> bool:
    """All structural row checks at once, in bulk; False sends the caller to the row-by-row diagnosis.

    Every pass is a C-level one (zip, map, set): no self-pair, then no pair listed twice in either order.
    """
    pairs, rels, _ = zip(*rows)
    firsts, seconds = zip(*pairs)
    distinct = set(pairs)
    return (
        ids.keys() >= set(firsts) and ids.keys() >= set(seconds)
        and set(map(len, rels)) == {length}
        and only_letters("".join(rels))
        and not any(map(operator.eq, firsts, seconds))
        and len(distinct) == len(pairs) and distinct.isdisjoint(zip(seconds, firsts))
    )


_A_EVENT, _A_NODE, _A_PAIR, _A_POSE, _A_TRAJ, _A_SHAPE, _A_EXTRA = map(operator.attrgetter, (
    "event", "node", "pair", "pose", "trajectory", "hand_shape", "extra"))
_P_POSITION, _P_ORIENTATION, _P_FRAME = map(operator.attrgetter, ("position", "orientation", "frame"))
_T_NUMBERS = operator.attrgetter("velocity", "acceleration", "start", "end")
_T_PATTERN = operator.attrgetter("pattern")
_SHAPE_SET, _PATTERN_SET = frozenset(HAND_SHAPES) | {None}, frozenset(TRAJECTORY_PATTERNS) | {None}


_SCALAR_TYPES = frozenset((str, int, float, bool, type(None)))


def _flat_extras_fine(extras: list[Mapping[str, Any]]) -> bool:
    """Whether :func:`_free_form` would find nothing in these ``extra`` mappings, by C-level passes over all of
    them, for the common flat ones (string keys, scalar values: a recording's units on every annotation);
    False sends the caller to the one-by-one checks (a nested value, or something they report)."""
    if set(map(type, extras)) != {dict}:
        return False
    keys = list(chain.from_iterable(extras))
    values: list[Any] = list(chain.from_iterable(map(dict.values, extras)))  # type: ignore[arg-type]
    if set(map(type, keys)) != {str} or not _SCALAR_TYPES.issuperset(map(type, values)):
        return False
    if _SURROGATE.search("".join(keys)) or _SURROGATE.search("".join([v for v in values if type(v) is str])):
        return False
    return not _bad_total([v for v in values if type(v) is int or type(v) is float])


def _annotations_look_fine(anns: Sequence["Annotation"], ids: set[str], n_events: int) -> bool:
    """Whether neither :func:`_annotation_diagnostics` nor the annotation part of :func:`_value_diagnostics`
    would find anything, by C-level passes over all annotations; False sends the caller to those passes.

    Covers annotations of a node with flat ``extra`` mappings (a pair, a nested ``extra`` or a scalar velocity
    go the slow way):
    events in range, nodes and pose frames declared, hand shapes and patterns known, every number finite.
    """
    if not anns:
        return True
    events = list(map(_A_EVENT, anns))
    if set(map(type, events)) != {int} or min(events) < 0 or max(events) >= n_events:
        return False
    if not ids.issuperset(map(_A_NODE, anns)) or any(map(_A_PAIR, anns)):
        return False
    extras = list(filter(None, map(_A_EXTRA, anns)))
    if extras and not _flat_extras_fine(extras):
        return False
    if not _SHAPE_SET.issuperset(map(_A_SHAPE, anns)):
        return False
    poses = list(filter(None, map(_A_POSE, anns)))
    if not ids.union((None,)).issuperset(map(_P_FRAME, poses)):
        return False
    nums: list[Any] = list(chain.from_iterable(filter(None, chain(map(_P_POSITION, poses), map(_P_ORIENTATION, poses)))))
    trajs = list(filter(None, map(_A_TRAJ, anns)))
    if trajs:
        if not _PATTERN_SET.issuperset(map(_T_PATTERN, trajs)):
            return False
        vectors = list(filter(None, chain.from_iterable(map(_T_NUMBERS, trajs))))
        if set(map(type, vectors)) - {tuple}:  # a scalar velocity or acceleration: the slow way
            return False
        nums.extend(chain.from_iterable(vectors))
    return set(map(type, nums)) <= {int, float} and not _bad_total(nums)


def _row_diagnostics(i: int, row: Row, ids: Mapping[str, int], seen: Mapping[frozenset[str], int], length: int,
                     from_events: bool) -> list[Diagnostic]:
    """The problems of one row that failed the quick checks."""
    out = []
    a, b = row.pair
    rel = row.relations
    loc = Location(pair=row.pair, path=("rows", i))
    if a == b:
        out.append(Diagnostic("self-pair", f"row {i} pairs node {a!r} with itself", Severity.ERROR, loc))
    for n in dict.fromkeys((a, b)):
        if n not in ids:
            out.append(Diagnostic("undeclared-node", f"row {i} names node {n!r}, which is not declared",
                                  Severity.ERROR, Location(pair=row.pair, node=n, path=("rows", i, "pair"))))
    key = frozenset(row.pair)
    if key in seen:
        out.append(Diagnostic("duplicate-pair", f"pair {a}-{b} is listed twice (rows {seen[key]} and {i})",
                              Severity.ERROR, loc))
    if not only_letters(rel):
        bad = next(k for k, c in enumerate(rel) if c not in "ANT")
        out.append(Diagnostic("bad-relation", f"relation {rel[bad]!r} is not one of A, N, T", Severity.ERROR,
                              Location(pair=row.pair, event=bad, path=("rows", i, "relations"))))
    if len(rel) != length:
        what = "the events list" if from_events else "row 0"
        out.append(Diagnostic("row-length", f"row {a}-{b} has {len(rel)} key event{'s' if len(rel) != 1 else ''}, "
                                            f"{what} has {length}",
                              Severity.ERROR, Location(pair=row.pair, path=("rows", i, "relations"))))
    return out


def _presence_masks(rows: Sequence[Row]) -> dict[str, int]:
    return _masks(rows)[0]


def _masks(rows: Sequence[Row]) -> tuple[dict[str, int], list[int]]:
    """Per node the events where it is present, and per row the events where it is not A."""
    pres: dict[str, int] = {}
    row_masks = []
    get = pres.get
    table = _PRESENT
    full = (1 << len(rows[0].relations)) - 1 if rows else 0
    for row in rows:
        rel = row.relations
        m = full if "A" not in rel else int(rel.encode("ascii").translate(table), 2)
        row_masks.append(m)
        a, b = row.pair
        pres[a] = get(a, 0) | m
        pres[b] = get(b, 0) | m
    return pres, row_masks


def _absence_diagnostics(rows: Sequence[Row], length: int) -> list[Diagnostic]:
    """A pair is A exactly when one of its nodes is absent (SPEC 8.1).

    Only rows with an A can break the rule, and only nodes without an A-free
    row can be absent, so the masks are built for those alone: one byte per
    key event (event 0 first), made by C-level passes over all those rows.
    """
    has_a = ["A" in rel for rel in map(_RELATIONS, rows)]
    with_a = list(compress(range(len(rows)), has_a))
    if not with_a:
        return []
    always = set(chain.from_iterable(map(_PAIR, compress(rows, map(operator.not_, has_a)))))
    picked = list(compress(rows, has_a))
    flat = "".join(map(_RELATIONS, picked)).encode("ascii").translate(_PRESENT_BYTES)
    masks = list(map(int.from_bytes, map(flat.__getitem__, map(slice, range(0, len(flat), length),
                                                               range(length, len(flat) + 1, length)))))
    pres: dict[str, int] = {}
    get = pres.get
    for (a, b), m in zip(map(_PAIR, picked), masks):
        if a not in always:
            pres[a] = get(a, 0) | m
        if b not in always:
            pres[b] = get(b, 0) | m
    full = int.from_bytes(b"\x01" * length)
    out = []
    for i, row, m in zip(with_a, picked, masks):
        a, b = row.pair
        clash = (full ^ m) & get(a, full) & get(b, full)
        if clash:
            k = length - 1 - (clash.bit_length() - 1) // 8
            out.append(Diagnostic(
                "absence-inconsistent",
                f"row {a}-{b} is A at key event {k}, but both {a} and {b} are present there in other rows",
                Severity.ERROR, Location(pair=row.pair, event=k, path=("rows", i, "relations"))))
    return out


class SEC:
    """An immutable Semantic Event Chain.

    Build one with :meth:`from_rows` (or :func:`sec_format.loads` from a file);
    the constructor checks the structure and raises :class:`InvalidSEC`
    holding every problem it found.
    """

    __slots__ = ("_nodes", "_events", "_rows", "_annotations", "id", "label", "manipulation", "meta",
                 "_node_index", "_row_index", "_presence")

    def __init__(
        self,
        nodes: Iterable[Node],
        rows: Iterable[Row],
        events: Iterable[Event] | None = None,
        annotations: Iterable[Annotation] = (),
        *,
        id: str | None = None,
        label: str | None = None,
        manipulation: str | None = None,
        meta: Mapping[str, Any] | None = None,
        _check: bool = True,
    ) -> None:
        nodes_t = tuple(nodes)
        rows_t = tuple(rows)
        events_t = tuple(events) if events is not None else None
        pending = annotations if type(annotations) is _PlainAnnotations else None
        if _check:
            problems = _structure_diagnostics(nodes_t, rows_t, len(events_t) if events_t is not None else None)
            ids = {n.id for n in nodes_t}
            k = len(events_t) if events_t is not None else (len(rows_t[0].relations) if rows_t else 0)
            if pending is not None and not pending.look_fine(ids, k):
                pending = None  # explained annotation by annotation
            anns_t: tuple[Annotation, ...] = ()
            if pending is None:
                anns_t = annotations = tuple(annotations)
                fine = _annotations_look_fine(anns_t, ids, k)  # then neither per-annotation pass finds anything
            else:
                fine = True
            if not fine:
                for i, ann in enumerate(anns_t):
                    problems.extend(_annotation_diagnostics(ann, i, ids, k))
            problems.extend(_value_diagnostics(rows_t, events_t, () if fine else anns_t, meta))
            errors = [p for p in problems if p.is_error]
            if errors:
                raise InvalidSEC(errors)
        if pending is None:
            annotations = tuple(annotations)
        if events_t is None:
            n = len(rows_t[0].relations) if rows_t else 0
            events_t = (Event(),) * n
        self._nodes = nodes_t
        self._rows = rows_t
        self._events = events_t
        self._annotations: tuple[Annotation, ...] | _PlainAnnotations = pending if pending is not None else annotations  # type: ignore[assignment]
        self.id = id
        self.label = label
        self.manipulation = manipulation
        self.meta: Mapping[str, Any] = dict(meta or {})
        self._node_index: dict[str, Node] | None = None
        self._row_index: dict[frozenset[str], Row] | None = None
        self._presence: dict[str, int] | None = None

    # ----------------------------------------------------------------- building
    @classmethod
    def from_rows(
        cls,
        rows: Mapping[str | tuple[str, str], str | Sequence[object]] | Iterable[Sequence[object]],
        nodes: Iterable[Node | str] | Mapping[str, str] | None = None,
        events: Iterable[Event | Mapping[str, Any]] | None = None,
        annotations: Iterable[Annotation] = (),
        *,
        codes: Codes = "sec",
        id: str | None = None,
        label: str | None = None,
        manipulation: str | None = None,
        meta: Mapping[str, Any] | None = None,
    ) -> "SEC":
        """A SEC from rows given as ``{"hand,cup": "NTN"}``, ``{("hand","cup"): [0,2,0]}`` or ``[["hand","cup","NTN"], ...]``.

        ``nodes`` gives roles (``{"hand": "hand"}``, Node objects, or plain ids);
        nodes only named in rows become objects, except ids ``hand``/``H``
        (hand) and ``G``/``background`` (background) when no roles are given.
        """
        parsed: list[Row] = []
        items: Iterable[tuple[Any, str | Sequence[object]]]
        if isinstance(rows, Mapping):
            items = rows.items()
        else:
            items = ((tuple(r[:2]), _row_relations(r)) for r in rows)
        for key, rel in items:
            if isinstance(key, str):
                parts = [p.strip() for p in (key.split(",") if "," in key else key.split("-") if "-" in key else key.split())]
            else:
                parts = [str(p) for p in key]
            if len(parts) != 2:
                raise InvalidSEC([Diagnostic("bad-pair", f"row key {key!r} does not name two nodes", Severity.ERROR,
                                             Location())])
            try:
                letters = parse_relations(rel, codes)
            except ValueError as exc:
                raise InvalidSEC([Diagnostic("bad-relation", str(exc), Severity.ERROR,
                                             Location(pair=(parts[0], parts[1])))]) from None
            parsed.append(Row((parts[0], parts[1]), letters))
        node_list: list[Node] = []
        if isinstance(nodes, Mapping):
            node_list = [Node(k, v) for k, v in nodes.items()]
        elif nodes is not None:
            node_list = [n if isinstance(n, Node) else Node(str(n), infer_role(str(n))) for n in nodes]
        declared = {n.id for n in node_list}
        for row in parsed:
            for n in row.pair:
                if n not in declared:
                    declared.add(n)
                    node_list.append(Node(n, infer_role(n) if nodes is None else "object"))
        ev = None if events is None else [e if isinstance(e, Event) else _event_from_mapping(e) for e in events]
        return cls(node_list, parsed, ev, annotations, id=id, label=label, manipulation=manipulation, meta=meta)

    def replace(self, **changes: Any) -> "SEC":
        """A copy with some parts replaced (nodes, rows, events, annotations, id, label, manipulation, meta)."""
        parts: dict[str, Any] = dict(
            nodes=self._nodes, rows=self._rows, events=self._events, annotations=self._annotations,
            id=self.id, label=self.label, manipulation=self.manipulation, meta=self.meta,
        )
        check = changes.pop("_check", True)
        parts.update(changes)
        return SEC(parts.pop("nodes"), parts.pop("rows"), parts.pop("events"), parts.pop("annotations"),
                   _check=check, **parts)

    # ---------------------------------------------------------------- accessors
    @property
    def nodes(self) -> tuple[Node, ...]:
        return self._nodes

    @property
    def node_ids(self) -> tuple[str, ...]:
        return tuple(n.id for n in self._nodes)

    @property
    def rows(self) -> tuple[Row, ...]:
        return self._rows

    @property
    def events(self) -> tuple[Event, ...]:
        return self._events

    @property
    def annotations(self) -> tuple[Annotation, ...]:
        anns = self._annotations
        if type(anns) is _PlainAnnotations:
            anns = self._annotations = anns.build()  # built on first use (see _PlainAnnotations)
        return anns  # type: ignore[return-value]

    @property
    def n_events(self) -> int:
        return len(self._events)

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, key events)."""
        return (len(self._rows), len(self._events))

    def __len__(self) -> int:
        return len(self._events)

    def node(self, node_id: str) -> Node:
        if self._node_index is None:
            self._node_index = {n.id: n for n in self._nodes}
        try:
            return self._node_index[node_id]
        except KeyError:
            raise KeyError(f"no node {node_id!r}") from None

    def nodes_with_role(self, role: str) -> tuple[Node, ...]:
        return tuple(n for n in self._nodes if n.role == role)

    @property
    def hands(self) -> tuple[str, ...]:
        return tuple(n.id for n in self._nodes if n.role == "hand")

    def _index(self) -> dict[frozenset[str], Row]:
        if self._row_index is None:
            self._row_index = {frozenset(r.pair): r for r in self._rows}
        return self._row_index

    def has_row(self, a: str, b: str) -> bool:
        return frozenset((a, b)) in self._index()

    def row(self, a: str, b: str) -> str:
        """The relations of pair a-b; a pair not listed is N where both nodes are present, else A."""
        r = self._index().get(frozenset((a, b)))
        if r is not None:
            return r.relations
        self.node(a), self.node(b)
        both = self.presence_mask(a) & self.presence_mask(b)
        n = self.n_events
        return "".join("N" if both >> (n - 1 - k) & 1 else "A" for k in range(n))

    def column(self, k: int) -> dict[tuple[str, str], str]:
        """The relation of every listed row at key event ``k`` (negative indices count from the end)."""
        k = self._event_index(k)
        return {r.pair: r.relations[k] for r in self._rows}

    def _event_index(self, k: int) -> int:
        n = self.n_events
        if not -n <= k < n:
            raise IndexError(f"key event {k} out of range (the SEC has {n})")
        return k % n

    def presence_mask(self, node_id: str) -> int:
        if self._presence is None:
            self._presence = _presence_masks(self._rows)
        if node_id not in self._presence:
            self.node(node_id)
            return (1 << self.n_events) - 1  # a node without rows is taken as always present
        return self._presence[node_id]

    def present(self, k: int) -> frozenset[str]:
        """The nodes that exist at key event ``k``, derived from the rows."""
        k = self._event_index(k)
        bit = 1 << (self.n_events - 1 - k)
        return frozenset(n.id for n in self._nodes if self.presence_mask(n.id) & bit)

    def presence(self) -> dict[str, str]:
        """Per node a string of ``1``/``0`` over the key events: present or absent."""
        n = self.n_events
        return {node.id: format(self.presence_mask(node.id), f"0{n}b") for node in self._nodes}

    def touching(self, k: int) -> list[tuple[str, str]]:
        """Pairs that touch at key event ``k``."""
        k = self._event_index(k)
        return [r.pair for r in self._rows if r.relations[k] == "T"]

    def graph(self, k: int) -> "nx.Graph":
        """The scene at key event ``k``: present nodes (with role and label), an edge per touching pair."""
        import networkx as nx

        k = self._event_index(k)
        g = nx.Graph(event=k, **self._events[k].to_dict())
        present = self.present(k)
        for node in self._nodes:
            if node.id in present:
                attrs = {"role": node.role}
                if node.label is not None:
                    attrs["label"] = node.label
                g.add_node(node.id, **attrs)
        g.add_edges_from(self.touching(k))
        return g

    def graphs(self) -> list["nx.Graph"]:
        """The graph at every key event, in order: the manipulation as a graph sequence."""
        return [self.graph(k) for k in range(self.n_events)]

    def annotations_at(self, k: int) -> tuple[Annotation, ...]:
        k = self._event_index(k)
        return tuple(a for a in self.annotations if a.event == k)

    # --------------------------------------------------------------- operations
    def compressed(self) -> "SEC":
        """Merge every column equal to its predecessor (it is no key event); metadata of the first is kept."""
        if self.n_events <= 1:
            return self
        keep = [0]
        cols = list(zip(*(r.relations for r in self._rows)))
        for k in range(1, len(cols)):
            if cols[k] != cols[k - 1]:
                keep.append(k)
        if len(keep) == self.n_events:
            return self
        return self._take_columns(keep, merge=True)

    def informative(self) -> "SEC":
        """Drop rows that never change and the nodes left without rows (SPEC section 5)."""
        rows = tuple(r for r in self._rows if r.changes)
        if len(rows) == len(self._rows):
            return self
        if not rows:
            raise InvalidSEC([Diagnostic("no-rows", "no row of the SEC ever changes: nothing informative is left",
                                         Severity.ERROR, Location())])
        used = {n for r in rows for n in r.pair}
        nodes = tuple(n for n in self._nodes if n.id in used)
        anns = tuple(a for a in self.annotations if _annotation_uses(a, used))
        return self.replace(nodes=nodes, rows=rows, annotations=anns, _check=False)

    def reversed(self) -> "SEC":
        """Time inversion: the columns in reverse order (Construct reversed is Take-down)."""
        n = self.n_events
        rows = tuple(r._replace(relations=r.relations[::-1]) for r in self._rows)
        times = [e.time for e in self._events if e.time is not None]
        frames = [e.frame for e in self._events if e.frame is not None]
        t0, t1 = (min(times), max(times)) if times else (0.0, 0.0)
        f0, f1 = (min(frames), max(frames)) if frames else (0, 0)
        events = tuple(
            e._replace(time=None if e.time is None else t0 + t1 - e.time,
                       frame=None if e.frame is None else f0 + f1 - e.frame)
            for e in reversed(self._events)
        )
        anns = tuple(replace(a, event=n - 1 - a.event) for a in self.annotations)
        return self.replace(rows=rows, events=events, annotations=anns, _check=False)

    def relabeled(self, mapping: Mapping[str, str]) -> "SEC":
        """Node ids renamed by ``mapping`` (ids not in it stay); the renaming must stay one-to-one."""
        def m(x: str) -> str:
            return mapping.get(x, x)

        new_ids = [m(n.id) for n in self._nodes]
        if len(set(new_ids)) != len(new_ids):
            raise ValueError("relabeling maps two nodes to the same id")
        nodes = tuple(n._replace(id=m(n.id)) for n in self._nodes)
        rows = tuple(r._replace(pair=(m(r.pair[0]), m(r.pair[1]))) for r in self._rows)
        def rename(a: Annotation) -> Annotation:
            pose = a.pose
            if pose is not None and pose.frame is not None:
                pose = replace(pose, frame=m(pose.frame))
            return replace(a, node=None if a.node is None else m(a.node),
                           pair=None if a.pair is None else (m(a.pair[0]), m(a.pair[1])), pose=pose)

        anns = tuple(rename(a) for a in self.annotations)
        return self.replace(nodes=nodes, rows=rows, annotations=anns, _check=False)

    def without_nodes(self, drop: Iterable[str]) -> "SEC":
        """The SEC with some nodes and all their rows and annotations removed."""
        gone = set(drop)
        keep = {n.id for n in self._nodes} - gone
        rows = tuple(r for r in self._rows if not gone.intersection(r.pair))
        nodes = tuple(n for n in self._nodes if n.id in keep)
        anns = tuple(a for a in self.annotations if _annotation_uses(a, keep))
        return self.replace(nodes=nodes, rows=rows, annotations=anns)

    @overload
    def __getitem__(self, item: slice) -> "SEC": ...
    @overload
    def __getitem__(self, item: int) -> dict[tuple[str, str], str]: ...
    def __getitem__(self, item: slice | int) -> "SEC | dict[tuple[str, str], str]":
        """``sec[k]`` is column k; ``sec[a:b]`` the SEC of key events a..b-1."""
        if isinstance(item, slice):
            keep = list(range(self.n_events))[item]
            if not keep:
                raise IndexError("an empty slice of key events is no SEC")
            return self._take_columns(keep)
        return self.column(item)

    def _take_columns(self, keep: Sequence[int], merge: bool = False) -> "SEC":
        rows = tuple(r._replace(relations="".join(r.relations[k] for k in keep)) for r in self._rows)
        events = tuple(self._events[k] for k in keep)
        # an annotation on a merged column moves to the key event that absorbed it
        target: dict[int, int] = {}
        pos = 0
        for k in range(self.n_events):
            while pos + 1 < len(keep) and keep[pos + 1] <= k:
                pos += 1
            if k in keep or (merge and keep[pos] <= k):
                target[k] = pos
        anns = tuple(replace(a, event=target[a.event]) for a in self.annotations if a.event in target)
        return self.replace(rows=rows, events=events, annotations=anns, _check=False)

    # ------------------------------------------------------------- comparisons
    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SEC):
            return NotImplemented
        return (
            self._nodes == other._nodes and self._rows == other._rows and self._events == other._events
            and self.annotations == other.annotations and self.id == other.id and self.label == other.label
            and self.manipulation == other.manipulation and dict(self.meta) == dict(other.meta)
        )

    def __hash__(self) -> int:
        return hash((self._nodes, self._rows))

    def same_chain(self, other: "SEC") -> bool:
        """Same nodes, roles and relations (row order and unlisted always-N rows aside), ignoring metadata."""
        if self.n_events != other.n_events or {(n.id, n.role) for n in self._nodes} != {(n.id, n.role) for n in other._nodes}:
            return False
        ids = self.node_ids
        return all(self.row(a, b) == other.row(a, b) for i, a in enumerate(ids) for b in ids[i + 1:])

    def equivalent(self, other: "SEC") -> bool:
        """Equal up to renaming of nodes: the graph sequences are isomorphic with roles respected."""
        if self.n_events != other.n_events or len(self._nodes) != len(other._nodes):
            return False
        if sorted(n.role for n in self._nodes) != sorted(n.role for n in other._nodes):
            return False
        from networkx.algorithms.isomorphism import GraphMatcher

        g1, g2 = self._signature_graph(), other._signature_graph()
        if sorted(d["sig"] for _, d in g1.nodes(data=True)) != sorted(d["sig"] for _, d in g2.nodes(data=True)):
            return False
        if sorted(d["rel"] for *_, d in g1.edges(data=True)) != sorted(d["rel"] for *_, d in g2.edges(data=True)):
            return False
        matcher = GraphMatcher(g1, g2, node_match=lambda a, b: a["sig"] == b["sig"],
                               edge_match=lambda a, b: a["rel"] == b["rel"])
        return bool(matcher.is_isomorphic())

    def _signature_graph(self) -> "nx.Graph":
        """Nodes labelled (role, presence); an edge for every row that differs from the implied one."""
        import networkx as nx

        g = nx.Graph()
        pres = self.presence()
        for n in self._nodes:
            g.add_node(n.id, sig=(n.role, pres[n.id]))
        full = (1 << self.n_events) - 1
        for r in self._rows:
            a, b = r.pair
            both = self.presence_mask(a) & self.presence_mask(b)
            if _mask(r.relations, _TOUCH) == 0 and _mask(r.relations, _PRESENT) == both & full:
                continue  # the row says only what presence implies
            g.add_edge(a, b, rel=r.relations)
        return g

    # ------------------------------------------------------------- primitives
    def hand_free(self, hand: str) -> list[bool]:
        """Per key event, whether ``hand`` touches nothing (another hand does not count)."""
        hands = set(self.hands)
        touch = 0
        for r in self._rows:
            a, b = r.pair
            if (a == hand and b not in hands) or (b == hand and a not in hands):
                touch |= _mask(r.relations, _TOUCH)
        n = self.n_events
        return [not (touch >> (n - 1 - k) & 1) for k in range(n)]

    def contact_runs(self, hand: str) -> list[tuple[int, int]]:
        """Maximal spans [start, stop) of key events at which ``hand`` touches something."""
        free = self.hand_free(hand)
        runs: list[tuple[int, int]] = []
        k, n = 0, len(free)
        while k < n:
            if free[k]:
                k += 1
                continue
            start = k
            while k < n and not free[k]:
                k += 1
            runs.append((start, k))
        return runs

    def primitive_spans(self, hand: str) -> list[tuple[int, int]]:
        """Column spans [start, stop) of the primitives of ``hand`` (SPEC section 2, rule 4).

        A primitive runs until the hand touches again (or the recording ends),
        so what a release causes (an object landing) stays with it; the next
        starts at the free key event before that touch, which the two share.
        The first starts at key event 0, so that the time inverse of a
        recording splits into the inverses of its primitives.
        """
        runs = self.contact_runs(hand)
        return [(a - 1 if i else 0, runs[i + 1][0] if i + 1 < len(runs) else self.n_events)
                for i, (a, _b) in enumerate(runs)]

    def segments(self) -> list[Segment]:
        """Split into manipulation primitives where a hand, free again, touches anew (SPEC 2, rule 4).

        Spans as in :meth:`primitive_spans`; with several hands each is split on
        its own and the other hands' rows are left out of its primitives. A SEC
        without hands or contact is one segment.
        """
        hands = self.hands
        found: list[Segment] = []
        for h in hands:
            others = [x for x in hands if x != h]
            for start, stop in self.primitive_spans(h):
                part = self[start:stop]
                if others:
                    part = part.without_nodes(others)
                found.append(Segment(h, start, stop, part))
        if not found:
            return [Segment(None, 0, self.n_events, self)]
        found.sort(key=lambda s: (s.start, s.stop, s.hand or ""))
        return found

    # --------------------------------------------------------------- display
    def __repr__(self) -> str:
        name = f" {self.id!r}" if self.id else ""
        from .terminal import plural

        return (f"<SEC{name} {plural(len(self._nodes), 'node')}, {plural(len(self._rows), 'row')} x "
                f"{plural(self.n_events, 'key event')}>")

    def table(self) -> str:
        """The SEC as a plain table, one line per row, as in the paper's figures."""
        width = max((len(f"{a}-{b}") for a, b in (r.pair for r in self._rows)), default=0)
        return "\n".join(f"{(r.pair[0] + '-' + r.pair[1]).ljust(width)}  {' '.join(r.relations)}" for r in self._rows)


_WORD_SPLIT = re.compile(r"[^a-z]+")
_BACKGROUND_WORDS = frozenset(("background", "ground", "table", "floor"))


def infer_role(node_id: str) -> str:
    """The role a conventional id or label suggests; the one inference every reader shares.

    A hand: ``H``, or a name with the word ``hand`` (``hand``, ``hand2``, ``left_hand``,
    ``lefthand``, ``Right Hand``; not ``handle``). The background: ``G``, or a name
    with the word ``background``, ``ground``, ``table`` or ``floor`` (``kitchen_table``).
    Everything else is an object. Explicit roles (a ``nodes:`` header, ``--hand``,
    ``--background``, a ``role`` attribute) always override this guess, each only
    for the nodes it names.
    """
    low = node_id.strip().lower()
    if low == "h":
        return "hand"
    if low == "g":
        return "background"
    words = [w for w in _WORD_SPLIT.split(low) if w]
    if "hand" in words or "hands" in words or low.endswith("hand"):
        return "hand"
    if _BACKGROUND_WORDS.intersection(words):
        return "background"
    return "object"


def _annotation_uses(a: Annotation, keep: set[str]) -> bool:
    if a.node is not None and a.node not in keep:
        return False
    if a.pair is not None and not set(a.pair) <= keep:
        return False
    return True


def _annotation_diagnostics(ann: Annotation, i: int, ids: set[str], n_events: int) -> list[Diagnostic]:
    out = []
    path: tuple[str | int, ...] = ("annotations", i)
    if not 0 <= ann.event < n_events:
        out.append(Diagnostic("annotation-event", f"annotation {i} refers to key event {ann.event}, the SEC has {n_events}",
                              Severity.ERROR, Location(event=ann.event, path=path + ("event",))))
    for n in ([ann.node] if ann.node is not None else []) + (list(ann.pair) if ann.pair else []):
        if n not in ids:
            out.append(Diagnostic("annotation-node", f"annotation {i} names node {n!r}, which is not declared",
                                  Severity.ERROR, Location(node=n, event=ann.event, path=path)))
    if ann.pose is not None and ann.pose.frame is not None and ann.pose.frame not in ids:
        out.append(Diagnostic("annotation-node", f"annotation {i} gives a pose relative to {ann.pose.frame!r}, which is not declared",
                              Severity.ERROR, Location(node=ann.pose.frame, event=ann.event, path=path + ("pose", "frame"))))
    if ann.node is None and ann.pair is None:
        out.append(Diagnostic("annotation-target", f"annotation {i} names neither a node nor a pair", Severity.ERROR,
                              Location(event=ann.event, path=path)))
    # what the JSON Schema enumerates, for SECs read from other formats (GraphML, MCAP, RDF) or built in Python
    if ann.hand_shape is not None and ann.hand_shape not in HAND_SHAPES:
        out.append(Diagnostic("annotation-value", f"annotation {i} has hand shape {ann.hand_shape!r}, not one of "
                              f"{', '.join(HAND_SHAPES)}", Severity.ERROR,
                              Location(event=ann.event, path=path + ("hand_shape",))))
    pattern = ann.trajectory.pattern if ann.trajectory is not None else None
    if pattern is not None and pattern not in TRAJECTORY_PATTERNS:
        out.append(Diagnostic("annotation-value", f"annotation {i} has trajectory pattern {pattern!r}, not one of "
                              f"{', '.join(TRAJECTORY_PATTERNS)}", Severity.ERROR,
                              Location(event=ann.event, path=path + ("trajectory", "pattern"))))
    return out


def _event_from_mapping(d: Mapping[str, Any]) -> Event:
    extra = {k: v for k, v in d.items() if k not in ("time", "frame", "confidence")}
    return Event(d.get("time"), d.get("frame"), d.get("confidence"), extra)
