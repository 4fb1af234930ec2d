"""The canonical JSON document of a SEC (SPEC 8.1): reading, writing, file I/O.

The writer emits one canonical form: fixed key order, relations as letter
strings, one node/event/row/annotation per line. Reading a canonical file and
writing it again gives the same bytes.
"""

from __future__ import annotations

import json
import os
import re
import operator
from itertools import chain, compress, repeat
from typing import IO, Any, Mapping

from .atomic import atomic_file, atomic_write  # the one mechanism every writer uses (re-exported here)
from .errors import Diagnostic, InvalidSEC, Location, ReadError, Severity
from .limits import DEFAULT_MAX_BYTES, check_size, max_bytes as _max_bytes, no_gc
from .model import _NO_EXTRA, SEC, Annotation, Event, Node, Pose, Row, Trajectory, _annotation_diagnostics, _bad_total, _node_pose_annotation, _pattern_trajectory, _PlainAnnotations, _structure_diagnostics, _value_diagnostics
from .relations import only_letters, parse_relations
from .inputs import SecSource, as_sec

__all__ = [
    "FORMAT_VERSION",
    "MAX_BYTES",
    "to_document",
    "from_document",
    "loads",
    "dumps",
    "load",
    "dump",
    "read_text_file",
    "parse_json",
    "atomic_file",
    "atomic_write",
]

FORMAT_VERSION = "1.0"
#: Largest input read by default (bytes), as set when this module was imported; the readers themselves
#: ask :func:`sec_format.core.limits.max_bytes` at call time.
MAX_BYTES = int(os.environ.get("SEC_MAX_BYTES", DEFAULT_MAX_BYTES))

_TOP_KEYS = ("format", "version", "id", "label", "nodes", "events", "rows", "annotations", "manipulation", "meta")
_NODE_KEYS = frozenset(("id", "role", "label"))
_ROW_KEYS = frozenset(("pair", "relations", "confidence"))
_ANN_KEYS = frozenset(("event", "node", "pair", "pose", "trajectory", "hand_shape", "extra"))
_POSE_KEYS = frozenset(("position", "orientation", "frame"))
_TRAJ_KEYS = frozenset(("pattern", "dynamic", "velocity", "acceleration", "start", "end"))
_PATTERNS = frozenset(("linear", "circular", "repetitive", "rotational", "free"))
_LETTERS = frozenset("ANT")
_ROLES = frozenset(("hand", "object", "tool", "background"))
_VERSION = re.compile(r"^1\.[0-9]+$")  # the schema's pattern, with its re.search semantics
_SHAPES = frozenset(("flat", "point", "nail", "edge", "fist", "hook", "hollow", "grasp"))


# ------------------------------------------------------------------ writing
def to_document(sec: SEC) -> dict[str, Any]:
    """The SEC as canonical JSON data (dict in canonical key order)."""
    doc: dict[str, Any] = {"format": "sec", "version": FORMAT_VERSION}
    if sec.id is not None:
        doc["id"] = sec.id
    if sec.label is not None:
        doc["label"] = sec.label
    doc["nodes"] = [n.to_dict() for n in sec.nodes]
    if any(not e.is_empty for e in sec.events):
        doc["events"] = [e.to_dict() for e in sec.events]
    doc["rows"] = [r.to_dict() for r in sec.rows]
    if sec.annotations:
        doc["annotations"] = [a.to_dict() for a in sec.annotations]
    if sec.manipulation is not None:
        doc["manipulation"] = sec.manipulation
    if sec.meta:
        doc["meta"] = dict(sec.meta)
    return doc


def _line(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False, separators=(", ", ": "), sort_keys=False, allow_nan=False)


def dumps(sec: SecSource) -> str:
    """The canonical JSON text of a SEC (ends with a newline)."""
    sec = as_sec(sec, "dumps", "sec")
    doc = to_document(sec)
    out = ["{"]
    items = list(doc.items())
    for i, (key, value) in enumerate(items):
        comma = "," if i < len(items) - 1 else ""
        if isinstance(value, list):
            if not value:
                out.append(f'  "{key}": []{comma}')
                continue
            out.append(f'  "{key}": [')
            if key == "rows":
                body = [
                    f'    {{"pair": [{json.dumps(r.pair[0], ensure_ascii=False)}, {json.dumps(r.pair[1], ensure_ascii=False)}], '
                    f'"relations": "{r.relations}"' + (f', "confidence": {_line(r.confidence)}}}' if r.confidence is not None else "}")
                    for r in sec.rows
                ]
            else:
                body = ["    " + _line(v) for v in value]
            out.append(",\n".join(body))
            out.append(f"  ]{comma}")
        elif key == "meta":
            out.append(f'  "meta": {json.dumps(value, ensure_ascii=False, sort_keys=True, allow_nan=False)}{comma}')
        else:
            out.append(f'  "{key}": {_line(value)}{comma}')
    out.append("}")
    return "\n".join(out) + "\n"


def write_text_to(fp: str | os.PathLike[str] | IO[str], text: str) -> None:
    """Write ``text`` to a path (atomically) or to an open text file."""
    if isinstance(fp, (str, os.PathLike)):
        atomic_write(fp, text)
    else:
        fp.write(text)


def dump(sec: SecSource, fp: str | os.PathLike[str] | IO[str]) -> None:
    """Write the canonical JSON of ``sec`` to a path (atomically) or an open text file."""
    sec = as_sec(sec, "dump", "sec")
    write_text_to(fp, dumps(sec))


# ------------------------------------------------------------------ reading
def read_text_file(path: str | os.PathLike[str], max_bytes: int | None = None) -> str:
    """A file's text as UTF-8, with a clear :class:`ReadError` for missing, huge or binary files."""
    name = str(path)
    limit = _max_bytes() if max_bytes is None else max_bytes
    if name == "-":  # standard input
        from .stdin import read_stdin

        return decode_text(read_stdin(limit), name)
    try:
        with open(path, "rb") as fh:
            data = fh.read(limit + 1)
    except IsADirectoryError:
        raise ReadError("is a directory, not a SEC file", Location(file=name), "unreadable") from None
    except FileNotFoundError:
        raise ReadError("no such file", Location(file=name), "unreadable") from None
    except OSError as exc:
        raise ReadError(f"cannot read: {exc.strerror or exc}", Location(file=name), "unreadable") from None
    check_size(len(data), name, limit)
    return decode_text(data, name)


def decode_text(data: bytes, name: str | None = None) -> str:
    """UTF-8 text (BOM allowed); binary data gets a ReadError naming the byte offset and line."""
    if b"\x00" in data[:8192]:
        raise ReadError("binary data, not a text SEC file", Location(file=name), "not-text")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ReadError(f"not UTF-8 text (bad byte at offset {exc.start})", Location(file=name, line=line),
                        "not-text") from None
    return text[1:] if text.startswith("\ufeff") else text


def parse_json(text: str, name: str | None = None) -> Any:
    """JSON data with syntax errors, deep nesting and non-finite numbers turned into a ReadError at line and column.

    The guarded decoding of :func:`sec_format.core.jsonsafe.decode_json`, shared by every JSON the toolkit reads.
    """
    return parse_json_finite(text, name)[0]


def parse_json_finite(text: str, name: str | None = None) -> tuple[Any, bool]:
    """:func:`parse_json`'s data and whether every number in it is known finite (``jsonsafe.decode_json_finite``)."""
    from .jsonsafe import decode_json_finite

    return decode_json_finite(text, Location(file=name), scan=False)  # the model checks numbers and free-form values


@no_gc
def loads(text: str | bytes, *, file: str | None = None) -> SEC:
    """A SEC from the text of a JSON document.

    Raises :class:`ReadError` for text that is not JSON and :class:`InvalidSEC`
    (holding every problem found) for JSON that is not a valid SEC. Runs without
    the cyclic garbage collector (:func:`~sec_format.core.limits.no_gc`).
    """
    if isinstance(text, bytes):
        text = decode_text(text, file)
    doc, finite = parse_json_finite(text, file)
    try:
        return from_document(doc, _owned=True, _finite=finite)  # parsed here: its lists are the SEC's to keep
    except InvalidSEC as exc:
        raise exc.with_file(file) from None


def load(fp: str | os.PathLike[str] | IO[str] | IO[bytes]) -> SEC:
    """A SEC from a JSON file path or an open file."""
    if isinstance(fp, (str, os.PathLike)):
        return loads(read_text_file(fp), file=str(fp))
    data = fp.read()
    return loads(data, file=getattr(fp, "name", None))


class _Bad(Exception):
    """Raised inside the fast reader; the slow validator then explains the problem."""


def _tuple(value: Any, n: int | None = None) -> tuple[float, ...]:
    if not isinstance(value, list) or (n is not None and len(value) != n):
        raise _Bad
    for v in value:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise _Bad
    return tuple(value)


def _vec_or_num(value: Any) -> float | tuple[float, ...] | None:
    if value is None:
        return None
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return value
    return _tuple(value, 3)


def _str(value: Any) -> str:
    if not isinstance(value, str) or not value:
        raise _Bad
    return value


def _pair(value: Any) -> tuple[str, str]:
    if not isinstance(value, list) or len(value) != 2:
        raise _Bad
    return (_str(value[0]), _str(value[1]))


def _confidence(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 <= value <= 1:
        raise _Bad
    return value


def _build(doc: Any, owned: bool = False, finite: bool = False) -> SEC:
    """The SEC of a document, or _Bad at the first thing the schema would reject. ``owned``: nobody else holds
    ``doc`` (the reader parsed it), so the SEC may keep its lists of pose numbers as they are; ``finite``: every
    number in ``doc`` is known finite (the fast decoder read it), so the annotations' numbers need no pass."""
    if not isinstance(doc, dict) or doc.get("format") != "sec" or not set(doc) <= set(_TOP_KEYS):
        raise _Bad
    if "version" in doc and not (type(doc["version"]) is str and _VERSION.search(doc["version"])):
        raise _Bad
    for key in ("id", "label"):
        if key in doc and type(doc[key]) is not str:
            raise _Bad
    if "manipulation" in doc and not (type(doc["manipulation"]) is str and doc["manipulation"]):
        raise _Bad
    if "meta" in doc and type(doc["meta"]) is not dict:
        raise _Bad
    meta = doc.get("meta")
    raw_nodes, raw_rows = doc.get("nodes"), doc.get("rows")
    if type(raw_nodes) is not list or type(raw_rows) is not list:
        raise _Bad
    nodes = []
    for n in raw_nodes:
        if type(n) is not dict or not n.keys() <= _NODE_KEYS:
            raise _Bad
        role = n.get("role", "object")
        if type(role) is not str or role not in _ROLES:
            raise _Bad
        if "label" in n and type(n["label"]) is not str:
            raise _Bad
        nodes.append(Node(_str(n.get("id")), role, n.get("label")))
    rows = _rows_quick(raw_rows)
    events = _events_quick(doc["events"]) if "events" in doc else None
    anns = _annotations_quick(doc["annotations"], owned, finite) if "annotations" in doc else []
    return SEC(nodes, rows, events, anns, id=doc.get("id"), label=doc.get("label"),
               manipulation=doc.get("manipulation"), meta=meta)


def _rows_quick(raw_rows: list[Any]) -> list[Row]:
    """Typed rows, checked in bulk (C-level passes over all rows); _Bad where the schema would object."""
    if not raw_rows:
        return []
    if set(map(type, raw_rows)) != {dict}:
        raise _Bad
    if set(map(len, raw_rows)) != {2}:  # with a confidence, or broken: row by row
        return [_row_slow(r) for r in raw_rows]
    try:
        pairs = list(map(_GET_PAIR, raw_rows))
        rels = list(map(_GET_RELATIONS, raw_rows))
    except KeyError:
        raise _Bad from None
    if set(map(type, pairs)) != {list} or set(map(len, pairs)) != {2}:
        raise _Bad
    flat = list(chain.from_iterable(pairs))
    if set(map(type, flat)) != {str} or "" in flat:
        raise _Bad
    if set(map(type, rels)) != {str}:
        return [_row_slow(r) for r in raw_rows]
    # the letters are checked once, by the SEC's structural checks (bad-relation); rows built by C-level passes
    return list(map(tuple.__new__, repeat(Row), zip(map(tuple, pairs), rels, repeat(None))))


_GET_PAIR, _GET_RELATIONS = operator.itemgetter("pair"), operator.itemgetter("relations")


_PLAIN_EVENT_KEY_SET = {"time", "frame"}
_NUMBER_TYPES = {int, float}


def _events_quick(raw_events: Any) -> list[Event]:
    """Typed events; events with only a time and/or a frame are checked in bulk."""
    if type(raw_events) is not list:
        raise _Bad
    if set(map(type, raw_events)) <= {dict} and set(chain.from_iterable(raw_events)) <= _PLAIN_EVENT_KEY_SET:
        times = [e.get("time") for e in raw_events]
        frames = [e.get("frame") for e in raw_events]
        given = sum(map(len, raw_events))
        set_times = [t for t in times if t is not None]
        set_frames = [f for f in frames if f is not None]
        if (len(set_times) + len(set_frames) == given and set(map(type, set_times)) <= _NUMBER_TYPES
                and set(map(type, set_frames)) <= {int}):
            new = tuple.__new__
            return [new(Event, (t, f, None, _NO_EXTRA)) for t, f in zip(times, frames)]
        if len(set_times) + len(set_frames) != given or not set(map(type, set_times)) <= _NUMBER_TYPES:
            raise _Bad
        return [_event_slow(e) for e in raw_events]  # frames written as whole floats (1.0)
    return [_event_slow(e) for e in raw_events]


def _integer(value: Any) -> int:
    """A JSON Schema integer: an int, or a float without a fractional part (``2.0``)."""
    if type(value) is int:
        return value
    if type(value) is float and value.is_integer():
        return int(value)
    raise _Bad


def _event_slow(e: Any) -> Event:
    if not isinstance(e, dict):
        raise _Bad
    t, f = e.get("time"), e.get("frame")
    if t is not None and (isinstance(t, bool) or not isinstance(t, (int, float))):
        raise _Bad
    if f is not None:
        f = _integer(f)
    if ("time" in e and t is None) or ("frame" in e and f is None) or ("confidence" in e and e["confidence"] is None):
        raise _Bad
    has_conf = "confidence" in e
    if len(e) == (t is not None) + (f is not None) + has_conf:
        extra = _NO_EXTRA
    else:
        extra = {k: v for k, v in e.items() if k not in ("time", "frame", "confidence")}
    return Event(t, f, _confidence(e["confidence"]) if has_conf else None, extra)


def _row_slow(r: Any) -> Row:
    if type(r) is not dict or not r.keys() <= _ROW_KEYS:
        raise _Bad
    pair, rel = r.get("pair"), r.get("relations")
    if type(pair) is not list or len(pair) != 2:
        raise _Bad
    a, b = pair
    if type(a) is not str or type(b) is not str or not a or not b:
        raise _Bad
    if type(rel) is str:
        if not only_letters(rel):
            raise _Bad
    elif type(rel) is list:
        if any(isinstance(x, bool) or x not in ("A", "N", "T", 9, 0, 2) for x in rel):
            raise _Bad
        rel = parse_relations(rel) if rel else ""
    else:
        raise _Bad
    return Row((a, b), rel, _confidence(r["confidence"]) if "confidence" in r else None)


_GET_EVENT, _GET_NODE, _GET_POSE = map(operator.itemgetter, ("event", "node", "pose"))
_GET_POSITION, _GET_ORIENTATION = map(operator.itemgetter, ("position", "orientation"))


def _annotations_quick(raw: Any, owned: bool = False, finite: bool = False) -> "list[Annotation] | _PlainAnnotations":
    """Typed annotations, as :func:`_annotation` gives them one by one; the bulk of a recording (an event,
    a node and a pose of position and orientation) checked by C-level passes over all of them and kept as
    checked columns that the SEC builds on first use (:class:`_PlainAnnotations`), the others built here."""
    if type(raw) is not list:
        raise _Bad
    try:  # the plain ones have three keys (which: _plain_annotations); len() of a number or null raises
        plain_flags = list(map(_THREE, map(len, raw)))
    except TypeError:
        plain_flags = []
    if not any(plain_flags):
        return [_annotation(a) for a in raw]
    plain = list(compress(raw, plain_flags))
    columns = _plain_annotations(plain, owned, finite) if plain else None
    if columns is None:
        return [_annotation(a) for a in raw]
    if len(plain) < len(raw):
        others = list(compress(raw, map(operator.not_, plain_flags)))
        columns.others = tuple(_trajectory_annotations(others, finite) or map(_annotation, others))
        columns.plain = plain_flags
    return columns


_GET_TRAJECTORY, _GET_PATTERN, _GET_DYNAMIC = map(operator.itemgetter, ("trajectory", "pattern", "dynamic"))


def _trajectory_annotations(raw: list[Any], finite: bool = False) -> list[Annotation] | None:
    """The annotations of a recording's hands, as :func:`_annotation` builds them, checked by C-level passes
    over all of them: exactly an event, a node, a pose of position and orientation and a trajectory of a
    pattern and ``dynamic`` (MANIAC-like recordings give each hand one at every key event). None where one of
    them is otherwise (or a number is not finite): then they are built one by one."""
    try:  # four keys that all look up are those four; another JSON type than a dict raises TypeError
        if set(map(len, raw)) != {4}:
            return None
        trajs = list(map(_GET_TRAJECTORY, raw))
        if set(map(len, trajs)) != {2}:
            return None
        patterns, dynamics = list(map(_GET_PATTERN, trajs)), list(map(_GET_DYNAMIC, trajs))
    except (KeyError, TypeError):
        return None
    if set(map(type, patterns)) != {str} or not _PATTERNS.issuperset(patterns) or set(map(type, dynamics)) != {bool}:
        return None
    columns = _plain_annotations(raw, False, finite)  # the other three keys: event, node, pose, as for the plain
    if columns is None or not columns.finite:
        return None
    return list(map(_node_pose_annotation, columns.events, columns.nodes,  # type: ignore[arg-type]
                    columns.positions, columns.orientations,  # tuples: not owned
                    map(_pattern_trajectory, patterns, dynamics)))


def _plain_annotations(raw: list[dict[str, Any]], owned: bool = False,
                       finite: bool = False) -> _PlainAnnotations | None:
    """Annotations of exactly an event, a node and a pose of position and orientation (``raw``: dicts of three
    keys), as checked columns, or None where one of them needs :func:`_annotation`'s look (which then raises
    _Bad or accepts what these passes could not). Three keys that all look up are exactly those three. The
    positions and orientations are made tuples now, or (``owned``: lists nobody else holds) when built."""
    # Each pass over the scattered objects of a large document costs a cache miss per object, so the passes are
    # few: a value of another JSON type than a look-up or len() expects raises TypeError there (a pose that is
    # no dict, a position that is no container), and a container that is no list (a string, an object) holds
    # strings, which the numbers' type check refuses.
    try:
        events, nodes, poses = list(map(_GET_EVENT, raw)), list(map(_GET_NODE, raw)), list(map(_GET_POSE, raw))
        if set(map(type, events)) != {int} or min(events) < 0:
            return None
        distinct = set(nodes)  # a few ids, checked once each (a value that is no string stays in the set as one)
        if set(map(type, distinct)) != {str} or "" in distinct:
            return None
        if set(map(len, poses)) != {2}:
            return None
        positions, orientations = list(map(_GET_POSITION, poses)), list(map(_GET_ORIENTATION, poses))
        if set(map(len, positions)) != {3} or set(map(len, orientations)) != {4}:
            return None
    except (KeyError, TypeError):
        return None
    # the numbers walked twice, without a list of them (building and freeing one touches every number twice more)
    if not set(map(type, chain(chain.from_iterable(positions), chain.from_iterable(orientations)))) <= _NUMBER_TYPES:
        return None
    # (known finite where the fast decoder read the document: each pass over them costs a cache miss per number)
    finite = finite or not _bad_total(chain(chain.from_iterable(positions), chain.from_iterable(orientations)))
    if not owned:
        positions, orientations = list(map(tuple, positions)), list(map(tuple, orientations))
    return _PlainAnnotations(events, nodes, positions, orientations, finite, distinct=distinct)


_THREE = (3).__eq__


def _annotation(a: Any) -> Annotation:
    if not isinstance(a, dict) or not a.keys() <= _ANN_KEYS:
        raise _Bad
    event = _integer(a.get("event"))
    if event < 0:
        raise _Bad
    if ("node" in a) == ("pair" in a):
        raise _Bad
    node = _str(a["node"]) if "node" in a else None
    pair = _pair(a["pair"]) if "pair" in a else None
    pose = None
    if "pose" in a:
        p = a["pose"]
        if not isinstance(p, dict) or not p.keys() <= _POSE_KEYS:
            raise _Bad
        pose = Pose(
            _tuple(p["position"], 3) if "position" in p else None,  # type: ignore[arg-type]
            _tuple(p["orientation"], 4) if "orientation" in p else None,  # type: ignore[arg-type]
            _str(p["frame"]) if "frame" in p else None,
        )
    traj = None
    if "trajectory" in a:
        t = a["trajectory"]
        if not isinstance(t, dict) or not t.keys() <= _TRAJ_KEYS:
            raise _Bad
        if "pattern" in t and t["pattern"] not in _PATTERNS:
            raise _Bad
        if "dynamic" in t and not isinstance(t["dynamic"], bool):
            raise _Bad
        if any(k in t and t[k] is None for k in _TRAJ_KEYS):
            raise _Bad
        traj = Trajectory(
            t.get("pattern"), t.get("dynamic"), _vec_or_num(t.get("velocity")), _vec_or_num(t.get("acceleration")),
            _tuple(t["start"], 3) if "start" in t else None,  # type: ignore[arg-type]
            _tuple(t["end"], 3) if "end" in t else None,  # type: ignore[arg-type]
        )
    shape = a.get("hand_shape")
    if "hand_shape" in a and shape not in _SHAPES:
        raise _Bad
    extra = a.get("extra", {})
    if not isinstance(extra, dict):
        raise _Bad
    return Annotation(event, node, pair, pose, traj, shape, extra)


def quick_build(doc: Any) -> SEC | None:
    """The SEC of a valid document, ``None`` where the schema would reject it.

    Raises :class:`InvalidSEC` for a document that passes the schema but breaks
    the structure of a chain.
    """
    try:
        return _build(doc)
    except InvalidSEC:
        raise
    except (_Bad, ValueError, TypeError, KeyError, AttributeError):
        return None


#: schema errors of an invalid document that loading explains one by one (the rest are counted)
EXPLAINED = 1000


def from_document(doc: Any, *, _owned: bool = False, _finite: bool = False) -> SEC:
    """A SEC from JSON data; raises :class:`InvalidSEC` holding every error the validator finds. (``_owned``,
    ``_finite``: what the reader that parsed ``doc`` knows, see :func:`_build`.)"""
    try:
        return _build(doc, _owned, _finite)
    except (_Bad, InvalidSEC, ValueError, TypeError, KeyError, AttributeError):
        pass  # explain every problem, not only the first
    errors = [d for d in explain(doc, limit=EXPLAINED)[0] if d.is_error]
    if not errors:  # the fast reader and the schema disagree: report, never accept silently
        errors = [Diagnostic("invalid", "the document is not a valid SEC", Severity.ERROR, Location())]
    raise InvalidSEC(errors)


def document_parts(doc: Mapping[str, Any]) -> SEC:
    """The typed SEC of a document that passed the schema, without the structural checks."""
    return _build_unchecked(doc)


def _build_unchecked(doc: Mapping[str, Any]) -> SEC:
    nodes = [Node(n["id"], n.get("role", "object"), n.get("label")) for n in doc["nodes"]]
    rows = []
    for r in doc["rows"]:
        rel = r["relations"]
        rows.append(Row(tuple(r["pair"]), rel if isinstance(rel, str) else parse_relations(rel), r.get("confidence")))  # type: ignore[arg-type]
    events = None
    if "events" in doc:
        events = [Event(e.get("time"), e.get("frame"), e.get("confidence"),
                        {k: v for k, v in e.items() if k not in ("time", "frame", "confidence")}) for e in doc["events"]]
    anns = [_annotation(a) for a in doc.get("annotations", [])]
    return SEC(nodes, rows, events, anns, id=doc.get("id"), label=doc.get("label"),
               manipulation=doc.get("manipulation"), meta=doc.get("meta"), _check=False)


def explain(doc: Any, limit: int | None = None) -> tuple[list[Diagnostic], SEC | None]:
    """Every problem of JSON data as a SEC document: the schema's, else the chain's structure.

    Returns the diagnostics and, when the schema accepts the document, its typed
    (unchecked) SEC. Used by :func:`from_document` and by the validator. Past
    ``limit`` schema errors the rest are counted in one diagnostic.
    """
    from .schema import schema_diagnostics

    problems = schema_diagnostics(doc, limit)
    if problems:
        return problems, None
    sec = document_parts(doc)
    n_events = len(doc["events"]) if "events" in doc else None
    problems = _structure_diagnostics(sec.nodes, sec.rows, n_events)
    ids = {n.id for n in sec.nodes}
    k = n_events if n_events is not None else (len(sec.rows[0].relations) if sec.rows else 0)
    for i, ann in enumerate(sec.annotations):
        problems.extend(_annotation_diagnostics(ann, i, ids, k))
    problems.extend(_value_diagnostics(sec.rows, sec.events, sec.annotations, sec.meta))
    return problems, sec
