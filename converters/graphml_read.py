"""Reading GraphML with the hardened lxml parser: our own sheets and other tools' GraphML.

:class:`_Reader` parses one file through :mod:`.xmlsafe` (whole when small,
streamed by ``iterparse`` one ``<graph>`` at a time when large) into raw graphs;
:func:`_sec_of` turns the raw graphs of one file (or of a folder of files)
into a SEC, losslessly for our own sheets, by the rules in ``docs/graphml.md``
for GraphML from other tools. Every problem is a :class:`ReadError` with the
file and the XML line.
"""

from __future__ import annotations

import json
import math
import os
import re
import reprlib
from dataclasses import dataclass, field, replace
from operator import itemgetter
from typing import Any, Callable, Iterator, Literal, Mapping, Sequence

import numpy as np
from lxml import etree

from ..core.errors import Location, ReadError
from ..core.jsonsafe import decode_json
from ..core.limits import check_expansion, max_rows
from ..core.model import ROLES, SEC, Annotation, Event, Node, Pose, Row, Trajectory, infer_role
from . import xmlsafe
from .graphml_keys import (
    _ANN_KEYS, _ANN_NAMES, _MAT, _QUAT, _T_DATA, _T_DEFAULT, _T_EDGE, _T_GRAPH, _T_GRAPHML, _T_HYPER, _T_KEY,
    _T_NODE, _VEC, _EVERY_GRAPH, _FILE_KEYS, NS, SHEETS_FORMAT, SHEETS_FORMATS, _MAT_NAMES, _POS_NAMES, _QUAT_NAMES,
    _dbl, quaternion_from_matrix, xml_ids,
)
from .graphml_keys import _EDGE_KEYS, _NODE_KEYS, _json_text

#: a string as JSON text, ASCII only: what ``json.dumps(s, ensure_ascii=True)`` writes (its own C function)
_ascii_json: Callable[[str], str] = json.encoder.encode_basestring_ascii  # type: ignore[attr-defined]
_TYPES = ("boolean", "int", "long", "float", "double", "string")
_DOCUMENT_NAMES = frozenset(n for n, _ in _FILE_KEYS)
_TRUE, _FALSE = frozenset(("true", "1", "yes")), frozenset(("false", "0", "no"))


def _convert(text: str, typ: str) -> Any:
    if typ == "string":
        return text
    t = text.strip()
    if typ in ("double", "float"):
        v = _dbl(t)
        try:
            finite = math.isfinite(v)
        except OverflowError:  # an integer beyond the range of a double
            raise ValueError(f"{t[:40]!r}{'...' if len(t) > 40 else ''} is out of the range of a double") from None
        if not finite:
            raise ValueError(f"{t!r} is not a finite number")
        return v
    if typ in ("int", "long"):
        return int(t)
    low = t.lower()
    if low in _TRUE:
        return True
    if low in _FALSE:
        return False
    raise ValueError(f"{t!r} is not a boolean")


@dataclass(frozen=True)
class _Key:
    id: str
    for_: str
    name: str
    type: str
    default: Any = None


@dataclass
class _RawGraph:
    """One <graph> as read: what the SEC needs from it, nothing of the XML tree."""

    id: str | None
    line: int | None
    data: dict[str, Any]
    nodes: list[str]
    node_data: dict[str, dict[str, Any]]
    node_line: Mapping[str, int | None]
    #: (source, target, line, data); the line is None on the fast path, where :meth:`edge_line` finds it
    edges: list[tuple[str, str, int | None, dict[str, Any]]]
    #: our sheets only: (annotation index, annotation) read straight from the elements
    anns: list[tuple[int, Annotation]] = field(default_factory=list)
    #: our sheets only, on the fast path: node -> the text of its ``role`` data (the careful path keeps node_data)
    roles: dict[str, str] = field(default_factory=dict)
    #: the fast path's lines, looked up only when an error names a node or an edge (None: all lines given)
    lines: "_Lines | None" = None

    def edge_line(self, i: int) -> int | None:
        """The XML line of the ``i``-th edge (for an error message)."""
        line = self.edges[i][2]
        return line if line is not None or self.lines is None else self.lines.edge(i)


class _Lines(Mapping[str, "int | None"]):
    """Node id -> XML line of one graph read by the fast path, found in the tree only when an error asks.

    Every element's ``sourceline`` costs a Python proxy per node and edge; the
    lines are needed only to name a place in an error, so the graph element is
    kept and walked then. The streamed path calls :meth:`fix` before it clears
    the element.
    """

    def __init__(self, graph: Any, ids: Sequence[str]) -> None:
        self._graph: Any = graph
        self._ids = ids
        self._nodes: dict[str, int | None] | None = None
        self._edges: list[int | None] | None = None

    def _node_lines(self) -> dict[str, int | None]:
        if self._nodes is None:
            self._nodes = {x: c.sourceline for x, c in zip(self._ids, self._graph.iterchildren(_T_NODE))}
        return self._nodes

    def edge(self, i: int) -> int | None:
        if self._edges is None:
            self._edges = [c.sourceline for c in self._graph.iterchildren(_T_EDGE)]
        return self._edges[i] if 0 <= i < len(self._edges) else None

    def fix(self) -> None:
        """Look every line up now (the element is about to be cleared) and drop the element."""
        self._node_lines()
        self.edge(0)
        self._graph = None

    def __getitem__(self, x: str) -> int | None:
        return self._node_lines()[x]

    def __iter__(self) -> Iterator[str]:
        return iter(self._node_lines())

    def __len__(self) -> int:
        return len(self._ids)


#: files at least this large are streamed with iterparse (memory bounded by one <graph>); smaller ones are
#: parsed whole, which for a few megabytes is faster than iterparse's per-file and per-event costs
STREAM_FROM = 8 << 20

#: the edges of a graph by lxml's compiled XPath, strings straight from libxml2 (no Python proxy per edge):
#: their ends, how many there are, and whether any carries data (then the edges are walked one by one)
_XNS = {"g": NS}
_EDGE_SOURCES = etree.XPath("g:edge/@source", namespaces=_XNS, smart_strings=False)
_EDGE_TARGETS = etree.XPath("g:edge/@target", namespaces=_XNS, smart_strings=False)
_EDGE_COUNT = etree.XPath("count(g:edge)", namespaces=_XNS)
_EDGE_DATA = etree.XPath("boolean(g:edge/g:data)", namespaces=_XNS)

#: the attr.type of each name our sheets declare (nodes and edges agree on the names they share)
_STANDARD_TYPE: dict[str, str] = dict(_NODE_KEYS + _EDGE_KEYS)
_TRAJ_NAMES = frozenset(n for n, _ in _ANN_KEYS if n.startswith("traj_"))
_POSE_NAMES = frozenset(n for n, _ in _ANN_KEYS if n.startswith("pose_"))


def _nums(texts: Sequence[str]) -> tuple[float, ...]:
    """Numbers written by :func:`_num`: floats always hold a ``.`` (or an exponent), integers never."""
    vals = tuple(map(float, texts)) if "".join(texts).count(".") == len(texts) else tuple(map(_dbl, texts))
    try:
        total = sum(vals)
    except OverflowError:  # an integer beyond the range of a double, summed with floats
        raise ValueError(f"{reprlib.repr(max(vals, key=abs))} is out of the range of a double") from None
    if total - total != 0:  # some value is nan/inf (or the sum overflowed: look closer)
        for v in vals:
            if v - v != 0:
                raise ValueError(f"{v!r} is not a finite number")
    return vals


def _loads(text: str, what: str) -> Any:
    """Embedded JSON through the one guarded decoding; its problems as ValueError for the callers to locate."""
    try:
        return decode_json(text, what=what)
    except ReadError as exc:
        raise ValueError(exc.diagnostics[0].message) from None


_EXTRA_CACHE: dict[str, tuple[dict[str, Any], bool]] = {}
#: the key built from each childless <key> element's attributes (see :meth:`_Reader._key`)
_KEY_CACHE: dict[tuple[tuple[str, str], ...], "_Key"] = {}


def _extra(text: str) -> dict[str, Any]:
    """``ann_extra`` JSON; recordings repeat the same few objects, so parse each once (and hand out copies)."""
    hit = _EXTRA_CACHE.get(text)
    if hit is None:
        value = _loads(text, "ann_extra")
        if not isinstance(value, dict):
            raise ValueError("ann_extra is not a JSON object")
        hit = (value, any(isinstance(v, (dict, list)) for v in value.values()))
        if len(_EXTRA_CACHE) < 4096 and len(text) < 256:
            _EXTRA_CACHE[text] = hit
    return _loads(text, "ann_extra") if hit[1] else dict(hit[0])


#: builds one annotation of our sheets from the data texts of one element:
#: (values, event, node, pair) -> (index, annotation)
_Builder = Callable[[Mapping[str, str], int, "str | None", "tuple[str, str] | None"], "tuple[int, Annotation]"]


def _compile_builder(names: Sequence[str], to_id: Mapping[str, str]) -> _Builder | None:
    """The annotation builder for elements carrying exactly the data ``names`` (None: no annotation there).

    Recordings repeat a handful of layouts (a pose on every node, a trajectory on
    the hands), so which fields are present, which vectors to assemble and how is
    decided once per layout instead of once per element. A vector with some but
    not all of its components raises KeyError naming the missing one.
    """
    s = frozenset(names)
    if "ann_index" not in s:
        return None

    def vec(comps: Sequence[str]) -> tuple[str, ...] | None:
        return tuple(comps) if not s.isdisjoint(comps) else None

    pos, quat = vec(_POS_NAMES), vec(_QUAT_NAMES)
    mat = None if quat is not None else vec(_MAT_NAMES)
    frame = "pose_frame" in s
    has_pose = pos is not None or quat is not None or mat is not None or frame or "pose_empty" in s
    has_traj = not s.isdisjoint(_TRAJ_NAMES)

    def scalar_or_vec(name: str) -> str | tuple[str, ...] | None:
        v = vec([f"{name}_{c}" for c in _VEC])
        return v if v is not None else (name if name in s else None)

    vel, acc = scalar_or_vec("traj_velocity"), scalar_or_vec("traj_acceleration")
    start, end = vec([f"traj_start_{c}" for c in _VEC]), vec([f"traj_end_{c}" for c in _VEC])
    pattern, dynamic = "traj_pattern" in s, "traj_dynamic" in s
    hand, extra = "hand_shape" in s, "ann_extra" in s

    # every number of the annotation is converted in one call, then cut into its vectors:
    # an int index for a scalar, a slice for a vector, None for a field not there
    specs = (pos, quat if quat is not None else mat, vel, acc, start, end)
    flat: list[str] = []
    cuts: list[int | slice | None] = []
    for sp in specs:
        if sp is None:
            cuts.append(None)
        elif type(sp) is str:
            cuts.append(len(flat))
            flat.append(sp)
        else:
            cuts.append(slice(len(flat), len(flat) + len(sp)))
            flat.extend(sp)
    # the numbers the annotation does not use (a rotation matrix beside the quaternion, a scalar velocity beside
    # its vector) are converted too: the careful path refuses a bad one, so the fast path must as well
    flat.extend(n for n in names if _STANDARD_TYPE.get(n) == "double" and n not in flat)
    texts: Callable[[Mapping[str, str]], Any] | None = itemgetter(*flat) if len(flat) > 1 else \
        (lambda v, _n=flat[0]: (v[_n],)) if flat else None  # type: ignore[misc]
    c_pos, c_rot, c_vel, c_acc, c_start, c_end = cuts

    def build(v: Mapping[str, str], event: int, node: str | None,
              pair: tuple[str, str] | None) -> tuple[int, Annotation]:
        nums: Any = _nums(texts(v)) if texts is not None else ()
        pose = traj = None
        if has_pose:
            # a rotation matrix (mat) is cut at c_rot too and becomes a quaternion
            q = None if c_rot is None else quaternion_from_matrix(nums[c_rot]) if mat is not None else nums[c_rot]
            f = (v["pose_frame"] or "") if frame else None
            pose = Pose(None if c_pos is None else nums[c_pos], q, None if f is None else to_id.get(f, f))
        if has_traj:
            traj = Trajectory((v["traj_pattern"] or "") if pattern else None,
                              _convert(v["traj_dynamic"], "boolean") if dynamic else None,
                              None if c_vel is None else nums[c_vel], None if c_acc is None else nums[c_acc],
                              None if c_start is None else nums[c_start], None if c_end is None else nums[c_end])
        return int(v["ann_index"]), Annotation(event, node, pair, pose, traj,
                                               (v["hand_shape"] or "") if hand else None,
                                               _extra(v["ann_extra"] or "") if extra else {})

    return build


class _Reader:
    """Streams one GraphML file into raw graphs plus graphml-level data."""

    def __init__(self, file: str | None, *, fast: bool = True) -> None:
        self.file = file
        #: our sheets by the fast path (:meth:`_graph_ours`); False: every graph by the careful one, the reference
        #: the fast path is compared with (tests/test_fast_paths.py)
        self.fast = fast
        self.keys: dict[str, _Key] = {}
        self.file_data: dict[str, Any] = {}
        self.graphs: list[_RawGraph] = []
        self.ours: bool | None = None  # decided at the first <graph>: our own sheets are read by _graph_ours
        #: our sheets: GraphML id (without a graph's prefix) -> SEC node id, and back
        self.to_id: dict[str, str] = {}
        self.from_id: dict[str, str] = {}
        self.names: dict[str, dict[str, str]] = {}
        #: per element kind, the builder for each tuple of data keys (None: no annotation there)
        self.builders: dict[str, dict[tuple[str, ...], "_Builder | None"]] = {"node": {}, "edge": {}}

    def fail(self, message: str, line: int | None, code: str = "graphml") -> ReadError:
        return ReadError(message, Location(file=self.file, line=line), code)

    # ---------------------------------------------------------------- parsing
    def run(self, source: "str | os.PathLike[str] | bytes") -> "_Reader":
        """Read one document: parsed whole when small, streamed graph by graph when large (memory stays flat)."""
        if isinstance(source, (bytes, bytearray, memoryview)):
            size = len(source)
        else:
            try:
                size = os.path.getsize(source)
            except OSError as exc:
                raise self.fail(f"cannot read: {exc.strerror or exc}", None, "io") from None
        if size == 0:
            raise self.fail("not well-formed XML: the document is empty (no element found)", None, "xml-syntax")
        return self._run_tree(source) if size < STREAM_FROM else self._run_stream(source)

    def _run_tree(self, source: "str | os.PathLike[str] | bytes") -> "_Reader":
        """The whole document as one tree (a small file: one parse costs less than the iterparse machinery)."""
        if not isinstance(source, (bytes, bytearray, memoryview)):
            try:
                with open(source, "rb") as fh:  # read once: the DOCTYPE check and the parse share the bytes
                    source = fh.read()
            except OSError as exc:
                raise self.fail(f"cannot read: {exc.strerror or exc}", None, "io") from None
        root = xmlsafe.parse(source, self.file, remove_comments=True, remove_pis=True).getroot()
        if root.tag != _T_GRAPHML:
            raise self._not_graphml(root)
        graphs = list(root.iterdescendants(_T_GRAPH))  # lxml's C iteration, filtered by tag
        for g in graphs:
            if g.getparent() is not root:
                raise self.fail("nested <graph> (hierarchical GraphML) is not supported", g.sourceline,
                                "graphml-nested")
        # the root's children once, in document order: a key or data applies from where it stands. (Nothing is
        # deleted from the tree: lxml walks a whole subtree to delete it, a quarter of the reading time here.)
        for child in root:
            if child.tag == _T_GRAPH:
                if self.ours is None:
                    self._decide(child)
                self.graphs.append(self._graph_ours(child) if self.ours and self.fast else self._graph(child))
            else:
                self._header(child)
        return self

    def _run_stream(self, source: "str | os.PathLike[str] | bytes") -> "_Reader":
        """Stream the file: keys and graphml data as they come, each <graph> turned raw and then dropped."""
        root = None
        tags = (_T_GRAPHML, _T_GRAPH, "graphml")
        # comments and PIs dropped while parsing: a <data> text split by one reads whole, and no
        # element walk has to skip them
        for event, elem in xmlsafe.iterparse(source, ("start", "end"), tag=tags, name=self.file,
                                             remove_comments=True, remove_pis=True):
            if root is None:
                if event == "start" and elem.tag == _T_GRAPHML and elem.getparent() is None:
                    root = elem
                    continue
                raise self._not_graphml(elem)
            if elem.tag == _T_GRAPH:
                if elem.getparent() is not root:
                    if event == "start":
                        raise self.fail("nested <graph> (hierarchical GraphML) is not supported", elem.sourceline,
                                        "graphml-nested")
                    continue
                if event == "end":
                    self._pending(root, elem)
                    if self.ours is None:
                        self._decide(elem)
                    raw = self._graph_ours(elem) if self.ours and self.fast else self._graph(elem)
                    if raw.lines is not None:
                        raw.lines.fix()  # the lines of its nodes and edges, before the element is cleared
                    self.graphs.append(raw)
                    elem.clear()
                    del root[0]
            elif elem is root and event == "end":
                self._pending(root, None)
        if root is None:
            raise self._not_graphml(None, source)
        return self

    def _decide(self, first: Any) -> None:
        """Our own sheets (marker and node list in the header) are read by :meth:`_graph_ours`.

        Sheets since 1.1 keep the document-level data on the ``first`` graph (1.0: on ``<graphml>``):
        they are taken from there into ``file_data`` before anything else of the graph is read.
        """
        self.ours = False
        if "sec_format" not in self.file_data:
            self._document_data(first)
        if self.file_data.get("sec_format") not in SHEETS_FORMATS:
            return
        try:
            ids = [str(n["id"]) for n in _loads(self.file_data["sec_nodes"], "sec_nodes")]
        except (KeyError, ValueError, TypeError):
            return
        xids = xml_ids(ids)
        self.to_id = dict(zip(xids, ids))
        self.from_id = dict(zip(ids, xids))
        for for_ in ("node", "edge", "graph"):
            self.names[for_] = {k.id: k.name for k in self.keys.values() if k.for_ in (for_, "all")}
        self.ours = True

    def _document_data(self, g: Any) -> None:
        """The document-level data (``sec_nodes`` ...) of a graph that carries our marker, into ``file_data``."""
        found: dict[str, Any] = {}
        for c in g.iterchildren(_T_DATA):
            key = self.keys.get(c.get("key"))  # type: ignore[arg-type]
            if key is not None and key.name in _DOCUMENT_NAMES and key.for_ in ("graph", "all"):
                v = self._value(c, key)
                if v is not None:
                    found[key.name] = v
        if found.get("sec_format") in SHEETS_FORMATS:
            self.file_data.update(found)

    def _builder(self, kind: str, ids: tuple[str, ...]) -> "_Builder | None | Literal[False]":
        """The cached builder for an element of ``kind`` with data keys ``ids``; False if a key is undeclared there."""
        names = self.names[kind]
        try:
            named = tuple(names[i] for i in ids)
        except KeyError:
            return False  # the careful path names the key and the line
        types = [self.keys[i].type for i in ids]
        if any(t != _STANDARD_TYPE.get(n, "string") for n, t in zip(named, types)):
            return False  # a key declared with another type than our sheets give it: converted as declared there
        if "ann_index" not in named and any(t != "string" for t in types):
            return False  # values no annotation uses, which the careful path still converts (and may refuse)
        if "pose_empty" in named or "traj_empty" in named:
            return False  # flags the careful path reads by their value
        b = _compile_builder(named, self.to_id)
        if b is not None and named != ids:  # keys renamed by another tool: map ids to attribute names first
            inner = b

            def b(v: Mapping[str, str], event: int, node: str | None, pair: tuple[str, str] | None,
                  _inner: _Builder = inner) -> tuple[int, Annotation]:
                return _inner({names[i]: t for i, t in v.items()}, event, node, pair)

        self.builders[kind][ids] = b
        return b

    def _graph_ours(self, g: Any) -> _RawGraph:
        """One <graph> of our sheets: presence, touching pairs and annotations, with as little Python as possible.

        Nodes, edges and data are found by tag in C (``iterchildren(tag)``); node
        ids and edge ends make presence, duplicates and dangling ends set
        operations. The ``<data>`` of an element go into one key/text dict and the
        annotation is built by the builder compiled for that set of keys. Anything
        irregular (a missing or duplicate id, an undeclared key, a dangling edge,
        a hyperedge) hands the whole graph to :meth:`_graph`, which names it.
        """
        if next(g.iterchildren(_T_HYPER), None) is not None:
            return self._graph(g)
        # iterchildren(tag): filtered in C (find/findall would go through lxml's Python ElementPath)
        node_elems = list(g.iterchildren(_T_NODE))
        ids: list[str] = [c.get("id") for c in node_elems]
        seen = set(ids)
        if None in seen or len(seen) != len(ids):
            return self._graph(g)  # a node without an id, or an id twice
        sources: list[str] = _EDGE_SOURCES(g)
        targets: list[str] = _EDGE_TARGETS(g)
        if not (len(sources) == len(targets) == int(_EDGE_COUNT(g))):
            return self._graph(g)  # an edge without an end: the careful path names it
        if not (seen.issuperset(sources) and seen.issuperset(targets)):
            return self._graph(g)  # a dangling edge end
        lines = _Lines(g, ids)
        raw = _RawGraph(g.get("id"), g.sourceline, {}, ids, {}, lines, [], [], lines=lines)
        for c in g.iterchildren(_T_DATA):
            key = self.keys.get(c.get("key"))  # type: ignore[arg-type]
            if key is None:
                return self._graph(g)
            raw.data[key.name] = self._value(c, key)
        k = len(self.graphs)
        anns = raw.anns
        to_id, from_id = self.to_id, self.from_id
        node_b, edge_b, builder = self.builders["node"], self.builders["edge"], self._builder
        role_keys = [i for i, name in self.names["node"].items() if name == "role"]
        sid_keys = [i for i, name in self.names["node"].items() if name == "sec_id"]
        roles = raw.roles
        #: GraphML id -> the node's id in the sheets (``xml_ids``) where they differ: sheets since 1.1 give every
        #: node an id unique in the file (``e001:hand``) and its SEC node id as ``sec_id`` data
        rename: dict[str, str] = {}
        for x, c in zip(ids, node_elems):
            if not len(c):
                continue
            vals = {d.get("key"): d.text for d in c.iterchildren(_T_DATA)}
            for sk in sid_keys:
                if sk in vals:
                    x2 = from_id.get(vals[sk] or "")
                    if x2 is None:
                        return self._graph(g)  # a node the node list does not hold: the careful path names it
                    if x2 != x:
                        rename[x] = x = x2
            for rk in role_keys:
                if rk in vals:
                    roles[x] = vals[rk] or ""
            keys = tuple(vals)
            b: _Builder | None | Literal[False] = node_b.get(keys, False)
            if b is False:
                b = builder("node", keys)
                if b is False:
                    return self._graph(g)  # an undeclared key: the careful path names it
            if b is not None:
                try:
                    anns.append(b(vals, k, to_id.get(x, x), None))
                except (ValueError, TypeError, KeyError) as exc:
                    raise self._bad(f"node {x!r}", b, vals, exc, c.sourceline) from None
        if rename:
            raw.nodes = ids = [rename.get(x, x) for x in ids]
            if len(set(ids)) != len(ids):
                return self._graph(g)  # two nodes standing for one SEC node
            raw.node_line = raw.lines = _Lines(g, ids)
            sources = [rename.get(x, x) for x in sources]
            targets = [rename.get(x, x) for x in targets]
        edges = raw.edges
        if not _EDGE_DATA(g):  # the common case: bare edges, their ends are all there is to read
            edges.extend([(s_, t_, None, {}) for s_, t_ in zip(sources, targets)])
            return raw
        for s_, t_, c in zip(sources, targets, g.iterchildren(_T_EDGE)):
            edges.append((s_, t_, None, {}))
            if not len(c):
                continue
            vals = {d.get("key"): d.text for d in c.iterchildren(_T_DATA)}
            keys = tuple(vals)
            b = edge_b.get(keys, False)
            if b is False:
                b = builder("edge", keys)
                if b is False:
                    return self._graph(g)
            if b is not None:
                try:
                    anns.append(b(vals, k, None, (to_id.get(s_, s_), to_id.get(t_, t_))))
                except (ValueError, TypeError, KeyError) as exc:
                    raise self._bad(f"edge {s_}-{t_}", b, vals, exc, c.sourceline) from None
        return raw

    def _bad(self, what: str, b: "_Builder", vals: dict[str, Any], exc: Exception, line: int | None) -> ReadError:
        """The error for malformed annotation data; an empty number reads as "" so the message says so."""
        if None in vals.values():
            try:
                b({a: t or "" for a, t in vals.items()}, 0, None, None)
            except (ValueError, TypeError, KeyError) as again:
                exc = again
        return self.fail(f"{what}: bad annotation data: {_why(exc)}", line, "bad-value")

    def _not_graphml(self, elem: Any, source: Any = None) -> ReadError:
        if elem is None:
            for _, first in xmlsafe.iterparse(source, ("start",), name=self.file):
                elem = first
                break
        if elem is None:
            return self.fail("empty document", None, "xml-syntax")
        if elem.tag == "graphml":
            return self.fail(f"not GraphML: <graphml> must be in the namespace {NS}", elem.sourceline, "not-graphml")
        if elem.tag == _T_GRAPH:
            return self.fail("not GraphML: <graph> outside a <graphml> root", elem.sourceline, "not-graphml")
        return self.fail(f"not GraphML: the root element is <{etree_local(elem.tag)}>, not <graphml>",
                         elem.sourceline, "not-graphml")

    def _pending(self, root: Any, upto: Any) -> None:
        """Handle the <key>/<data>/<desc> children of the root before ``upto`` (all if None), then drop them."""
        done = 0
        for child in root:
            if child is upto:
                break
            done += 1
            self._header(child)
        del root[:done]

    def _header(self, child: Any) -> None:
        """A child of the root other than a graph: a <key>, or a <data> of the document (format 1.0)."""
        tag = child.tag
        if tag == _T_KEY:
            self._key(child)
        elif tag == _T_DATA:
            k = self._data_key(child, "graphml")
            v = self._value(child, k)
            if v is not None:
                self.file_data[k.name] = v

    def _key(self, elem: Any) -> None:
        # a <key> without children is fully described by its attributes: files repeat the same
        # declarations (ours: 57 in every sheet), so each distinct one is checked and built once
        sig = tuple(elem.items()) if not len(elem) else None
        known = _KEY_CACHE.get(sig) if sig is not None else None
        if known is not None and known.id not in self.keys:
            self.keys[known.id] = known
            return
        kid = elem.get("id")
        line = elem.sourceline
        if not kid:
            raise self.fail("<key> without an id", line)
        if kid in self.keys:
            raise self.fail(f"key id {kid!r} is declared twice", line, "duplicate-id")
        typ = elem.get("attr.type", "string")
        if typ not in _TYPES:
            raise self.fail(f"key {kid!r} has attr.type {typ!r}, not one of {', '.join(_TYPES)}", line)
        name = elem.get("attr.name") or elem.get("yfiles.type") or kid
        for_ = elem.get("for", "all")
        default = None
        d = next(elem.iterchildren(_T_DEFAULT), None)
        if d is not None:
            try:
                default = _convert("".join(d.itertext()), typ)
            except ValueError as exc:
                raise self.fail(f"key {kid!r}: default {exc}", d.sourceline, "bad-value") from None
        key = self.keys[kid] = _Key(kid, for_, name, typ, default)
        if sig is not None and len(_KEY_CACHE) < 4096:
            _KEY_CACHE[sig] = key

    def _data_key(self, d: Any, where: str) -> _Key:
        kid = d.get("key")
        k = self.keys.get(kid)  # type: ignore[arg-type]
        if k is None:
            raise self.fail(f"<data key={kid!r}> on a {where} uses a key that no <key> declares", d.sourceline,
                            "undeclared-key")
        return k

    def _value(self, d: Any, k: _Key) -> Any:
        if len(d):  # structured content (yEd graphics): keep the label text
            labels = [e for e in d.iter() if isinstance(e.tag, str) and e.tag.endswith(("NodeLabel", "EdgeLabel"))]
            text = "".join(labels[0].itertext()).strip() if labels else "".join(d.itertext()).strip()
            if not text:
                return None  # graphics without a label carry nothing for a SEC
            if k.type == "string":
                return text
        else:
            text = d.text or ""
        try:
            return _convert(text, k.type)
        except ValueError as exc:
            raise self.fail(f"<data key={k.id!r}> ({k.name}, {k.type}): {exc}", d.sourceline, "bad-value") from None

    def _datas(self, elem: Any, where: str) -> dict[str, Any]:
        out: dict[str, Any] = {}
        keys = self.keys
        for d in elem:
            if d.tag != _T_DATA:
                continue
            k = keys.get(d.get("key"))
            if k is None:
                self._data_key(d, where)
            assert k is not None
            if len(d) == 0 and k.type == "string":
                out[k.name] = d.text or ""
            else:
                v = self._value(d, k)
                if v is not None:
                    out[k.name] = v
        return out

    def _graph(self, g: Any) -> _RawGraph:
        node_line: dict[str, int | None] = {}
        raw = _RawGraph(g.get("id"), g.sourceline, {}, [], {}, node_line, [])
        seen = raw.node_data
        for child in g:
            tag = child.tag
            if tag == _T_NODE:
                nid = child.get("id")
                if nid is None:
                    raise self.fail("<node> without an id", child.sourceline)
                if nid in seen:
                    raise self.fail(f"node id {nid!r} appears twice in graph {raw.id or len(self.graphs)}",
                                    child.sourceline, "duplicate-id")
                if next(child.iterchildren(_T_GRAPH), None) is not None:
                    raise self.fail(f"node {nid!r} holds a nested graph: hierarchical GraphML is not supported",
                                    child.sourceline, "graphml-nested")
                seen[nid] = self._datas(child, "node") if len(child) else {}
                node_line[nid] = child.sourceline
                raw.nodes.append(nid)
            elif tag == _T_EDGE:
                s, t = child.get("source"), child.get("target")
                if s is None or t is None:
                    raise self.fail("<edge> without source or target", child.sourceline)
                raw.edges.append((s, t, child.sourceline, self._datas(child, "edge") if len(child) else {}))
            elif tag == _T_DATA:
                k = self._data_key(child, "graph")
                v = self._value(child, k)
                if v is not None:
                    raw.data[k.name] = v
            elif tag == _T_HYPER:
                raise self.fail("hyperedges cannot be key-event relations", child.sourceline, "graphml-hyperedge")
        for s, t, line, _ in raw.edges:
            for end in (s, t):
                if end not in seen:
                    raise self.fail(f"edge {s}-{t} names node {end!r}, which graph {raw.id or len(self.graphs)} "
                                    "does not hold (dangling edge end)", line, "dangling-edge")
        if self.ours:
            self._rename(raw)
        return raw

    def _rename(self, raw: _RawGraph) -> None:
        """Our sheets: each node under its id in the node list, found by its ``sec_id`` data (ids since 1.1 are
        unique in the file, ``e001:hand``); a node the list does not hold, or two nodes standing for one, fail."""
        rename: dict[str, str] = {}
        by: dict[str, str] = {}
        for nid in raw.nodes:
            ent = raw.node_data[nid].get("sec_id")
            x = nid
            if ent is not None:
                found = self.from_id.get(str(ent))
                if found is None:
                    raise self.fail(f"node {nid!r} stands for the node {ent!r} (sec_id), which the node list of the "
                                    "sheets (sec_nodes) does not hold", raw.node_line[nid], "graphml")
                x = found
            if x in by:
                raise self.fail(f"nodes {by[x]!r} and {nid!r} of graph {raw.id or len(self.graphs)} both stand for the "
                                f"node {self.to_id.get(x, x)!r}", raw.node_line[nid], "duplicate-id")
            by[x] = nid
            if x != nid:
                rename[nid] = x
        if not rename:
            return
        raw.nodes = [rename.get(x, x) for x in raw.nodes]
        raw.node_data = {rename.get(x, x): d for x, d in raw.node_data.items()}
        raw.node_line = {rename.get(x, x): line for x, line in raw.node_line.items()}
        raw.edges = [(rename.get(s, s), rename.get(t, t), line, d) for s, t, line, d in raw.edges]


def _why(exc: BaseException) -> str:
    if isinstance(exc, KeyError):
        return f"{exc.args[0]} missing (a vector needs all its components)"
    return str(exc)


def etree_local(tag: Any) -> str:
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else str(tag)


# ------------------------------------------------------------ our sheets -> SEC
def _json_field(reader: _Reader, name: str, default: Any = None) -> Any:
    text = reader.file_data.get(name)
    if text is None:
        return default
    try:
        return _loads(text, f"graphml data {name}")
    except (ValueError, TypeError) as exc:
        raise reader.fail(str(exc), None, "bad-value") from None


def _vec(d: Mapping[str, Any], prefix: str, comps: Sequence[str]) -> tuple[float, ...] | None:
    vals = [d.get(f"{prefix}{c}") for c in comps]
    if all(v is None for v in vals):
        return None
    if any(v is None for v in vals):
        missing = [f"{prefix}{c}" for c, v in zip(comps, vals) if v is None]
        raise ValueError(f"incomplete vector: {', '.join(missing)} missing")
    return tuple(map(_number, vals))


def _number(v: Any) -> float:
    """A pose or trajectory number; one declared with another attr.type (string, boolean) is read as a double."""
    if type(v) is float or type(v) is int:
        return v
    return _convert(v if isinstance(v, str) else str(v), "double")  # type: ignore[no-any-return]


def _annotation_from_data(d: Mapping[str, Any], event: int, node: str | None, pair: tuple[str, str] | None,
                          frame_of: Callable[[str], str], extra: dict[str, Any] | None = None) -> Annotation:
    """An annotation from flattened data (raises ValueError on inconsistent fields)."""
    pose = None
    pos = _vec(d, "pose_", _VEC)
    quat = _vec(d, "pose_", _QUAT)
    if quat is None:
        mat = _vec(d, "pose_", _MAT)
        if mat is not None:
            quat = quaternion_from_matrix(mat)
    frame = d.get("pose_frame")
    if pos is not None or quat is not None or frame is not None or d.get("pose_empty"):
        pose = Pose(pos, quat, frame_of(frame) if frame is not None else None)  # type: ignore[arg-type]
    traj = None
    names = ("traj_pattern", "traj_dynamic", "traj_velocity", "traj_acceleration")
    vel = d.get("traj_velocity")
    vel_v = _vec(d, "traj_velocity_", _VEC)
    acc = d.get("traj_acceleration")
    acc_v = _vec(d, "traj_acceleration_", _VEC)
    start = _vec(d, "traj_start_", _VEC)
    end = _vec(d, "traj_end_", _VEC)
    if any(d.get(n) is not None for n in names) or any(v is not None for v in (vel_v, acc_v, start, end)) \
            or d.get("traj_empty"):
        dyn = d.get("traj_dynamic")
        traj = Trajectory(d.get("traj_pattern"), dyn if dyn is None or type(dyn) is bool else _convert(str(dyn), "boolean"),
                          (None if vel is None else _number(vel)) if vel_v is None else vel_v,
                          (None if acc is None else _number(acc)) if acc_v is None else acc_v, start, end)
    ann_extra = d.get("ann_extra")
    ex: dict[str, Any] = dict(extra or {})
    if ann_extra is not None:
        parsed = _loads(ann_extra, "ann_extra")
        if not isinstance(parsed, dict):
            raise ValueError("ann_extra is not a JSON object")
        ex.update(parsed)
    return Annotation(event, node, pair, pose, traj, d.get("hand_shape"), ex)


def _tup(v: Any, n: int) -> tuple[float, ...]:
    if not isinstance(v, list) or len(v) != n:
        raise ValueError(f"expected a list of {n} numbers, got {v!r}")
    return tuple(v)


def _annotation_from_dict(d: Mapping[str, Any]) -> Annotation:
    """An annotation from its JSON form (the graph-level overflow list)."""
    pose = None
    if "pose" in d:
        p = d["pose"]
        pose = Pose(_tup(p["position"], 3) if "position" in p else None,  # type: ignore[arg-type]
                    _tup(p["orientation"], 4) if "orientation" in p else None,  # type: ignore[arg-type]
                    p.get("frame"))
    traj = None
    if "trajectory" in d:
        t = d["trajectory"]

        def vn(v: Any) -> Any:
            return tuple(v) if isinstance(v, list) else v

        traj = Trajectory(t.get("pattern"), t.get("dynamic"), vn(t.get("velocity")), vn(t.get("acceleration")),
                          vn(t.get("start")), vn(t.get("end")))
    pair = tuple(d["pair"]) if "pair" in d else None
    return Annotation(int(d["event"]), d.get("node"), pair, pose, traj, d.get("hand_shape"),  # type: ignore[arg-type]
                      dict(d.get("extra", {})))


def _relations(pres: "np.ndarray", pairs: Sequence[tuple[int, int]], touch: Sequence[Sequence[int]]) -> list[str]:
    """Row strings from presence (nodes x events) and the touching key events of each row, all rows at once."""
    if not pairs:
        return []
    ia = np.fromiter((p[0] for p in pairs), dtype=np.intp, count=len(pairs))
    ib = np.fromiter((p[1] for p in pairs), dtype=np.intp, count=len(pairs))
    m = np.where(pres[ia] & pres[ib], np.uint8(ord("N")), np.uint8(ord("A"))).astype(np.uint8)
    rs = [r for r, ks in enumerate(touch) for _ in ks]
    if rs:
        m[rs, [k for ks in touch for k in ks]] = ord("T")
    K = m.shape[1]
    if K == 0:
        return [""] * len(pairs)
    text = m.tobytes().decode("ascii")
    return [text[i:i + K] for i in range(0, len(text), K)]


def _typed(value: Any, types: type | tuple[type, ...], what: str) -> Any:
    """``value`` if None or of ``types`` (never a bool for numbers); TypeError naming the field otherwise."""
    if value is None or (isinstance(value, types) and not isinstance(value, bool)):
        return value
    raise TypeError(f"{what} {reprlib.repr(value)} is not a {'string' if types is str else 'number'}")


def _ours_to_sec(readers: Sequence[_Reader]) -> SEC:
    """Our own sheets (one file, or a folder of split sheets) back to the SEC they were written from."""
    first = readers[0]
    nodes_doc = _json_field(first, "sec_nodes")
    rows_doc = _json_field(first, "sec_rows")
    for r in readers[1:]:
        if r.file_data.get("sec_nodes") != first.file_data.get("sec_nodes") or \
                r.file_data.get("sec_rows") != first.file_data.get("sec_rows"):
            raise r.fail(f"this sheet belongs to a different SEC than {first.file}", None, "graphml-mixed")
    if not isinstance(nodes_doc, list) or not isinstance(rows_doc, list):
        raise first.fail("graphml data sec_nodes/sec_rows missing or not JSON lists", None, "graphml")
    try:
        nodes = [Node(str(n["id"]), _typed(n.get("role", "object"), str, "role"), _typed(n.get("label"), str, "label"))
                 for n in nodes_doc]
        rows_meta = [(str(r[0]), str(r[1]), _typed(r[2], (int, float), "confidence") if len(r) > 2 else None)
                     for r in rows_doc]
    except (KeyError, IndexError, TypeError, AttributeError) as exc:
        raise first.fail(f"graphml data sec_nodes/sec_rows malformed: {exc!r}", None, "graphml") from None
    ids = [n.id for n in nodes]
    xids = xml_ids(ids)
    to_id = dict(zip(xids, ids))
    index = {x: i for i, x in enumerate(xids)}
    pos = {x: i for i, x in enumerate(ids)}
    if len(pos) != len(ids):
        raise first.fail("the node list of the sheets names a node twice", None, "duplicate-id")
    graphs: list[tuple[_Reader, _RawGraph]] = [(r, g) for r in readers for g in r.graphs]
    if len(readers) > 1 and all("event" in g.data for _, g in graphs):
        graphs.sort(key=lambda rg: rg[1].data["event"])
    n_events = len(graphs)
    declared = first.file_data.get("sec_n_events")
    if declared is not None and int(declared) != n_events:
        raise first.fail(f"the sheets declare {declared} key events but hold {n_events} graphs", None,
                         "graphml-count")
    n = len(ids)
    pres = np.zeros((n, n_events), dtype=bool)
    row_index: dict[tuple[int, int], int] = {}
    pair_idx = []
    for row_i, (a, b, _) in enumerate(rows_meta):
        if a not in pos or b not in pos:
            raise first.fail(f"row {a}-{b} names a node the node list does not hold", None, "graphml")
        ia, ib = pos[a], pos[b]
        pair_idx.append((ia, ib))
        row_index[(ia, ib)] = row_index[(ib, ia)] = row_i
    touch: list[list[int]] = [[] for _ in rows_meta]
    events: list[Event] = []
    anns: list[tuple[int, Annotation]] = []

    def frame_of(x: str) -> str:
        return to_id.get(x, x)

    _check_event_indices(graphs)
    fd = first.file_data
    for k, (reader, g) in enumerate(graphs):
        _check_roles(reader, g, k, nodes, index)
        for name in _EVERY_GRAPH:  # what every graph repeats of the document (since 1.1) is the same everywhere
            if name in g.data and g.data[name] != fd.get(name):
                raise reader.fail(f"graph {g.id or k} has {name} {reprlib.repr(g.data[name])}, but the sheets' "
                                  f"first graph {reprlib.repr(fd.get(name))}", g.line, "graphml-contradiction")
        try:
            pres[[index[x] for x in g.nodes], k] = True
        except KeyError as exc:
            x = exc.args[0]
            raise reader.fail(f"node {x!r} is not in the node list of the sheets", g.node_line.get(x),
                              "graphml") from None
        for x, d in g.node_data.items():
            if "ann_index" in d:
                try:
                    anns.append((d["ann_index"], _annotation_from_data(d, k, to_id[x], None, frame_of)))
                except (ValueError, TypeError) as exc:
                    raise reader.fail(f"node {x!r}: {exc}", g.node_line.get(x), "bad-value") from None
        if len(readers) == 1:  # the fast path built them at the graph's place in its file, which is k here
            anns.extend(g.anns)
        else:
            anns.extend((i, a if a.event == k else replace(a, event=k)) for i, a in g.anns)
        for e_i, (s, t, line, d) in enumerate(g.edges):
            r_i = row_index.get((index[s], index[t]))
            if r_i is None:
                raise reader.fail(f"edge {to_id[s]}-{to_id[t]} is not a row of the SEC", g.edge_line(e_i), "graphml")
            touch[r_i].append(k)
            if "ann_index" in d:
                try:
                    anns.append((d["ann_index"], _annotation_from_data(d, k, None, (ids[index[s]], ids[index[t]]),
                                                                      frame_of)))
                except (ValueError, TypeError) as exc:
                    raise reader.fail(f"edge {s}-{t}: {exc}", g.edge_line(e_i), "bad-value") from None
        gd = g.data
        try:
            extra = _loads(gd["event_extra"], "event_extra") if "event_extra" in gd else {}
            if not isinstance(extra, dict):
                raise ValueError("event_extra is not a JSON object")
            for a in _loads(gd["annotations"], "annotations") if "annotations" in gd else []:
                anns.append((a.pop("index"), _annotation_from_dict(a)))
        except (ValueError, TypeError, KeyError, AttributeError) as exc:
            raise reader.fail(f"graph {g.id}: bad event data: {exc if isinstance(exc, ValueError) else repr(exc)}", g.line, "bad-value") from None
        events.append(Event(gd.get("time"), gd.get("frame"), gd.get("confidence"), extra))
    rels = _relations(pres, pair_idx, touch)
    _check_changed(graphs, rels, [(a, b) for a, b, _ in rows_meta])
    rows = [Row((a, b), rel, conf) for (a, b, conf), rel in zip(rows_meta, rels)]
    anns.sort(key=lambda p: p[0])
    meta = _json_field(first, "sec_meta", None)
    if meta is not None and not isinstance(meta, dict):
        raise first.fail("graphml data sec_meta is not a JSON object", None, "bad-value")
    return SEC(nodes, rows, events, [a for _, a in anns], id=fd.get("sec_id"), label=fd.get("sec_label"),
               manipulation=fd.get("sec_manipulation"), meta=meta)


def _check_event_indices(graphs: Sequence[tuple[_Reader, _RawGraph]]) -> None:
    """Each graph's ``g_event`` is its place among the sheets' graphs: none twice, none out of place."""
    first: dict[Any, tuple[_Reader, _RawGraph]] = {}
    for k, (reader, g) in enumerate(graphs):
        ev = g.data.get("event")
        if ev is None:
            continue
        if ev in first:
            other_reader, other = first[ev]
            where = f"line {other.line}" + ("" if other_reader is reader else f" of {other_reader.file}")
            raise reader.fail(f"graph {g.id or k} has g_event {ev}, as graph {other.id} ({where}) has: each key "
                              "event is one graph", g.line, "graphml-event")
        first[ev] = (reader, g)
        if ev != k:
            raise reader.fail(f"graph {g.id or k} has g_event {ev} but is key event {k} by its place among the "
                              "sheets' graphs: the g_event indices are swapped or missing", g.line, "graphml-event")


def _check_roles(reader: _Reader, g: _RawGraph, k: int, nodes: Sequence[Node], index: Mapping[str, int]) -> None:
    """A node's ``role`` data in a graph must be its role in the sheets' node list (``sec_nodes``)."""
    roles = g.roles or {x: d["role"] for x, d in g.node_data.items() if "role" in d}
    for x, role in roles.items():
        i = index.get(x)
        if i is not None and role != nodes[i].role:
            raise reader.fail(f"node {nodes[i].id!r} has the role {role!r} in graph {g.id or k}, but "
                              f"{nodes[i].role!r} in the node list of the sheets (sec_nodes)", g.node_line.get(x),
                              "graphml-contradiction")


def _check_changed(graphs: Sequence[tuple[_Reader, _RawGraph]], rels: Sequence[str],
                   pairs: Sequence[tuple[str, str]]) -> None:
    """Each graph's ``g_changed`` (the rows whose relation changed since the previous key event) holds.

    The graphs' presence and edges make the relations; a sheet placed at the
    wrong key event (swapped ``g_event``, a renamed file) lists other changes
    than its place gives. One vectorised comparison of neighbouring columns.
    """
    n_events = len(graphs)
    if n_events < 2 or not rels:
        return
    m = np.frombuffer("".join(rels).encode("ascii"), dtype=np.uint8).reshape(len(rels), n_events)
    diff = m[:, 1:] != m[:, :-1]
    as_written = [list(p) for p in pairs]  # our writer lists the changed rows in row order, each as its pair
    written: list[str] = []  # ... each pair's JSON text, so a list as written is recognised without decoding it
    for k in range(1, n_events):
        reader, g = graphs[k]
        text = g.data.get("changed")
        if text is None:
            continue
        changed = np.flatnonzero(diff[:, k - 1]).tolist()
        if not written:  # _json_text of each pair, by the C escaping json.dumps itself uses for a string
            written = [f"[{_ascii_json(a)},{_ascii_json(b)}]" for a, b in as_written]
        if text == f"[{','.join([written[r] for r in changed])}]":
            continue  # the very text our writer writes for these rows
        try:
            value = _loads(text, "changed")
            if value == [as_written[r] for r in changed]:
                continue  # as written: the comparison of sets below (any order, either orientation) would agree
            listed = {frozenset(map(str, p)) for p in value}
        except (ValueError, TypeError) as exc:
            raise reader.fail(f"graph {g.id or k}: bad g_changed: {exc}", g.line, "bad-value") from None
        found = {frozenset(pairs[r]) for r in changed}
        if listed != found:
            def show(ps: set[frozenset[str]]) -> str:
                return reprlib.repr(sorted("-".join(sorted(p)) for p in ps))
            raise reader.fail(f"graph {g.id or k} lists the changed rows {show(listed)} (g_changed), but its nodes "
                              f"and edges change {show(found)} from key event {k - 1}: the sheets are out of order "
                              "or were edited", g.line, "graphml-contradiction")


# --------------------------------------------------------- foreign GraphML -> SEC
_LABEL_NAMES = ("label", "name", "obj", "object", "type", "class", "category", "kind", "nodegraphics")
_NOT_TOUCHING = frozenset(("n", "no", "false", "0", "noconnection", "not_touching", "not-touching", "none"))
_EDGE_RELATION_NAMES = ("relation", "touching", "contact")
_GRAPH_EVENT_NAMES = {"time": "time", "timestamp": "time", "t": "time", "frame": "frame", "confidence": "confidence"}


def _role_for(nid: str, data: Mapping[str, Any]) -> tuple[str, str | None]:
    """Role and label of a foreign node: a ``role`` data if valid, else what its label or id says."""
    label = None
    for name in _LABEL_NAMES:
        v = data.get(name)
        if isinstance(v, str) and v.strip():
            label = v.strip()
            break
    role = data.get("role")
    if isinstance(role, str) and role.lower() in ROLES:
        return role.lower(), label
    for text in ([label] if label else []) + [nid]:
        guess = infer_role(text)  # the one inference, shared with sec extract and the text table
        if guess != "object":
            return guess, label
    return "object", label


def _foreign_to_sec(readers: Sequence[_Reader]) -> SEC:
    """GraphML from other tools: one key event per graph, nodes by first appearance, edges = touching."""
    graphs = [(r, g) for r in readers for g in r.graphs]
    if not graphs:
        raise readers[0].fail("the GraphML holds no <graph>: no key events", None, "graphml-empty")
    order: list[str] = []
    info: dict[str, tuple[str, str | None]] = {}
    for r, g in graphs:
        for x in g.nodes:
            if x not in info:
                d = {**_defaults(r, "node"), **g.node_data[x]}
                info[x] = _role_for(x, d)
                order.append(x)
    index = {x: i for i, x in enumerate(order)}
    n, K = len(order), len(graphs)
    file = readers[0].file
    check_expansion(n, K, file, f"{n} nodes over {K} graphs")  # the presence table: a node per row
    pres = np.zeros((n, K), dtype=bool)
    touch: dict[tuple[int, int], list[int]] = {}
    events: list[Event] = []
    anns: list[Annotation] = []
    for k, (r, g) in enumerate(graphs):
        ndef, edef = _defaults(r, "node"), _defaults(r, "edge")
        for x in g.nodes:
            pres[index[x], k] = True
            ann = _foreign_annotation(r, g, k, x, None, {**ndef, **g.node_data[x]}, g.node_data[x])
            if ann is not None:
                anns.append(ann)
        for s, t, line, d in g.edges:
            if s == t:
                continue  # a self-loop is no relation between two entities
            full = {**edef, **d}
            rel = next((full[nm] for nm in _EDGE_RELATION_NAMES if nm in full), None)
            if rel is not None and str(rel).strip().lower() in _NOT_TOUCHING:
                continue
            i, j = sorted((index[s], index[t]))
            lst = touch.setdefault((i, j), [])
            if not lst or lst[-1] != k:
                lst.append(k)
            ann = _foreign_annotation(r, g, k, None, (order[i], order[j]), full, d, line)
            if ann is not None:
                anns.append(ann)
        time = frame = conf = None
        extra: dict[str, Any] = {}
        for name, v in g.data.items():
            field_ = _GRAPH_EVENT_NAMES.get(name.lower())
            if field_ == "time" and isinstance(v, (int, float)) and not isinstance(v, bool):
                time = v
            elif field_ == "frame" and isinstance(v, int) and not isinstance(v, bool):
                frame = v
            elif field_ == "confidence" and isinstance(v, (int, float)) and 0 <= v <= 1:
                conf = v
            elif name not in ("event", "changed", "n_changed"):
                extra[name] = v
        if g.id is not None and len(graphs) > 1:
            extra.setdefault("graph_id", g.id)
        events.append(Event(time, frame, conf, extra))
    everywhere = bool(pres.all())
    pairs: list[tuple[int, int]]
    if everywhere and touch:
        pairs = sorted(touch)
    else:  # presence varies: every pair that co-occurs carries it
        pairs = _co_present(pres, file)
    check_expansion(len(pairs), K, file, f"{n} nodes over {K} graphs")
    if not pairs:
        raise readers[0].fail("the GraphML has fewer than two nodes in every graph: no relation to read", None,
                              "graphml-empty")
    rels = _relations(pres, pairs, [touch.get(p, []) for p in pairs])
    rows = [Row((order[i], order[j]), rel) for (i, j), rel in zip(pairs, rels)]
    nodes = [Node(x, *info[x]) for x in order]
    fd = readers[0].file_data
    meta = {k: v for k, v in fd.items()} if fd else None
    return SEC(nodes, rows, events, anns, meta={"graphml": meta} if meta else None)


def _co_present(pres: "np.ndarray", file: str | None) -> list[tuple[int, int]]:
    """The pairs (i < j) of nodes present together in some graph, bounded by ``SEC_MAX_ROWS`` as they are found.

    Few nodes: one boolean matrix product. Many (nodes that come and go): graph
    by graph, stopping with ``too-large`` once the pairs exceed the limit, so a
    small file cannot make an n x n table or millions of pairs.
    """
    n, K = pres.shape
    cap = max_rows()
    if n * (n - 1) // 2 <= min(cap, 4_000_000):
        co = np.triu(pres.astype(np.int32) @ pres.T.astype(np.int32), 1)
        ii, jj = np.nonzero(co)
        return list(zip(ii.tolist(), jj.tolist()))
    found: set[int] = set()
    for k in range(K):
        idx = np.flatnonzero(pres[:, k]).astype(np.int64)
        m = len(idx)
        if m * (m - 1) // 2 > cap:
            check_expansion(m * (m - 1) // 2, K, file, f"{m} nodes present together in graph {k}")
        if m > 1:
            a, b = np.triu_indices(m, 1)
            found.update((idx[a] * n + idx[b]).tolist())
            if len(found) > cap:
                check_expansion(len(found), K, file, f"{n} nodes coming and going over {K} graphs")
    return [(int(v // n), int(v % n)) for v in sorted(found)]


def _defaults(r: _Reader, for_: str) -> dict[str, Any]:
    return {k.name: k.default for k in r.keys.values() if k.default is not None and k.for_ in (for_, "all")
            and k.name in ("role",) + _LABEL_NAMES + _EDGE_RELATION_NAMES}


def _foreign_annotation(r: _Reader, g: _RawGraph, k: int, node: str | None, pair: tuple[str, str] | None,
                        full: Mapping[str, Any], own: Mapping[str, Any], line: int | None = None) -> Annotation | None:
    """Known annotation fields typed, unknown keys kept in ``extra``; None when the element carries neither."""
    known = {name: v for name, v in own.items() if name in _ANN_NAMES and name != "ann_index"}
    skip = set(_LABEL_NAMES) | {"role", "sec_id", "ann_index"} | set(_EDGE_RELATION_NAMES)
    extra = {name: v for name, v in own.items() if name not in _ANN_NAMES and name not in skip}
    if not known and not extra:
        return None
    try:
        return _annotation_from_data(known, k, node, pair, lambda x: x, extra)
    except (ValueError, TypeError) as exc:
        raise r.fail(f"{'node ' + node if node else 'edge ' + '-'.join(pair or ())}: {exc}",
                     line if line is not None else g.node_line.get(node or ""), "bad-value") from None


# ------------------------------------------------------------------- entry points
def _is_ours(reader: _Reader) -> bool:
    return reader.file_data.get("sec_format") in SHEETS_FORMATS


def _natural(name: str) -> list[Any]:
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", name)]


def _sec_of(readers: Sequence[_Reader]) -> SEC:
    ours = [_is_ours(r) for r in readers]
    if all(ours):
        return _ours_to_sec(readers)
    if any(ours):  # a folder mixing our sheets with others: name the first sheet without the marker
        odd = readers[ours.index(False)]
        raise odd.fail(f"this sheet lacks the sec_format marker ({SHEETS_FORMAT}) that "
                       f"{readers[ours.index(True)].file} carries: the folder mixes sheets of different origin",
                       None, "graphml-mixed")
    return _foreign_to_sec(readers)


