"""GraphML key-event sheets: one ``<graph>`` per key event (SPEC sections 7 and 8.2).

Writing: every key event becomes a ``<graph>`` holding the nodes present
there (absent ones are left out) and one undirected ``<edge>`` per touching
pair. Role, label and the annotations of that key event (pose position,
orientation as a quaternion and as a flattened rotation matrix, trajectory
descriptors, hand shape) are ``<data>`` on nodes and edges; each graph
carries its event index, time, frame, confidence and the rows that changed.
Everything GraphML cannot type (the node list, the row list, free-form
metadata) is stored as JSON strings in the data of the first graph (declared
``for="graph"``, where networkx, igraph and JGraphT keep graph attributes; the
SEC's id, label and manipulation on every graph), so the sheet set alone gives
back the identical SEC. Every ``<key>`` is declared with its ``attr.type``; node
ids are NMTOKENs unique in the file (``e001:hand``: graph id and node id, or a
stand-in for one that is no NMTOKEN), the SEC node id in a ``sec_id`` data, so
that readers merging all graphs into one (JGraphT, TinkerPop) keep the key
events apart. The output validates against the GraphML 1.0 XML Schema and
loads in networkx, igraph, JGraphT and TinkerPop (docs/graphml.md says what
each sees).

Reading: our own sheets come back lossless. GraphML from other tools
(networkx, yEd, a sequence of graphs, a folder of one-graph files) is read
as one key event per graph: nodes by first appearance, an edge = touching,
roles from a ``role`` data or inferred from the label/id (a node labelled
"hand" is a hand), unknown keys kept in annotation ``extra``.

Every file is parsed by the hardened lxml parser of :mod:`.xmlsafe` (no DTD,
no entities, no network): small files whole, large ones streamed with
``iterparse`` one ``<graph>`` at a time (:mod:`.graphml_read`); there is no
other XML parser. Every problem is a :class:`ReadError` with the file and
the XML line. The keys and encodings
shared by both directions live in :mod:`.graphml_keys`.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

import numpy as np

from ..core.errors import Location, ReadError
from ..core.limits import no_gc
from ..core.model import SEC, Annotation
from .graphml_keys import (
    _EVERY_GRAPH, _KID, _MAT_NAMES, _POS_NAMES, _PROLOG, _QUAT_NAMES, _VEC, NS, SHEETS_FORMAT, _json, _num, _text,
    edge_key,
    quaternion_from_matrix, rotation_matrix, xml_ids,
)
from .graphml_read import _natural, _Reader, _sec_of

__all__ = [
    "NS", "SHEETS_FORMAT", "write_graphml", "read_graphml", "to_graphml_bytes", "from_graphml_bytes",
    "sheet_bytes", "sheet_name", "xml_ids", "rotation_matrix", "quaternion_from_matrix",
]

# ------------------------------------------------------------------------- writing
def _ann_fields(a: Annotation, index: int, xid: Mapping[str, str], with_matrix: bool) -> list[tuple[str, str]]:
    """The (attr.name, text) pairs of one annotation, already escaped."""
    out: list[tuple[str, str]] = [("ann_index", str(index))]
    p = a.pose
    if p is not None:
        if p.position is not None:
            out += zip(_POS_NAMES, map(_num, p.position))
        if p.orientation is not None:
            out += zip(_QUAT_NAMES, map(_num, p.orientation))
            m = rotation_matrix(p.orientation) if with_matrix else None
            if m is not None:
                out += zip(_MAT_NAMES, map(_num, m))
        if p.frame is not None:
            out.append(("pose_frame", xid.get(p.frame) or _text(p.frame, "pose frame")))
        if p.position is None and p.orientation is None and p.frame is None:
            out.append(("pose_empty", "true"))
    t = a.trajectory
    if t is not None:
        if all(getattr(t, f) is None for f in ("pattern", "dynamic", "velocity", "acceleration", "start", "end")):
            out.append(("traj_empty", "true"))
        if t.pattern is not None:
            out.append(("traj_pattern", _text(t.pattern, "trajectory pattern")))
        if t.dynamic is not None:
            out.append(("traj_dynamic", "true" if t.dynamic else "false"))
        for name in ("velocity", "acceleration"):
            v = getattr(t, name)
            if v is None:
                continue
            if isinstance(v, (tuple, list)):
                out += [(f"traj_{name}_{c}", _num(x)) for c, x in zip(_VEC, v)]
            else:
                out.append((f"traj_{name}", _num(v)))
        for name in ("start", "end"):
            v = getattr(t, name)
            if v is not None:
                out += [(f"traj_{name}_{c}", _num(x)) for c, x in zip(_VEC, v)]
    if a.hand_shape is not None:
        out.append(("hand_shape", _text(a.hand_shape, "hand shape")))
    if a.extra:
        out.append(("ann_extra", _json(dict(a.extra))))
    return out


def _ann_dict(a: Annotation, index: int) -> dict[str, Any]:
    d = a.to_dict()
    d["index"] = index
    return d


@dataclass
class _Plan:
    """What goes where: annotations placed on nodes/edges of their key event, the rest in graph data."""

    on_node: dict[tuple[int, str], int] = field(default_factory=dict)
    on_edge: dict[tuple[int, int], int] = field(default_factory=dict)
    overflow: dict[int, list[int]] = field(default_factory=dict)


def _plan(sec: SEC, present: list[frozenset[str]]) -> _Plan:
    plan = _Plan()
    row_of = {r.pair: i for i, r in enumerate(sec.rows)}
    for i, a in enumerate(sec.annotations):
        k = a.event
        if a.node is not None and a.pair is None and a.node in present[k] and (k, a.node) not in plan.on_node:
            plan.on_node[(k, a.node)] = i
            continue
        if a.pair is not None and a.node is None:
            r = row_of.get(a.pair)
            if r is not None and sec.rows[r].relations[k] == "T" and (k, r) not in plan.on_edge:
                plan.on_edge[(k, r)] = i
                continue
        plan.overflow.setdefault(k, []).append(i)
    return plan


def _document_data(sec: SEC) -> tuple[str, str]:
    """The document-level ``<data>`` lines: all of them (for the first graph) and those every graph repeats."""
    nodes = [n.to_dict() for n in sec.nodes]
    rows = [[r.pair[0], r.pair[1]] + ([r.confidence] if r.confidence is not None else []) for r in sec.rows]
    file_data = [("sec_format", SHEETS_FORMAT)]
    if sec.id is not None:
        file_data.append(("sec_id", _text(sec.id, "SEC id")))
    if sec.label is not None:
        file_data.append(("sec_label", _text(sec.label, "SEC label")))
    if sec.manipulation is not None:
        file_data.append(("sec_manipulation", _text(sec.manipulation, "manipulation")))
    if sec.meta:
        file_data.append(("sec_meta", _json(dict(sec.meta))))
    file_data += [("sec_nodes", _json(nodes)), ("sec_rows", _json(rows)), ("sec_n_events", str(sec.n_events))]
    lines = [(name, f'    <data key="{_KID["graph", name]}">{text}</data>\n') for name, text in file_data]
    return "".join(line for _, line in lines), "".join(line for name, line in lines if name in _EVERY_GRAPH)


@dataclass
class _Prepared:
    """What every sheet of one SEC shares, computed once: ids, presence, placement, per-event lists."""

    xid: dict[str, str]
    present: list[frozenset[str]]
    plan: _Plan
    #: each node's data after its id: ``sec_id``, role and label
    node_head: dict[str, str]
    touching: list[list[int]]
    changed: list[list[list[str]]]
    digits: int
    #: the document-level <data> lines of the first graph (all) and of the others (the short ones)
    doc_first: str
    doc_every: str


def _prepare(sec: SEC) -> _Prepared:
    ids = list(sec.node_ids)
    xid = dict(zip(ids, xml_ids(ids)))
    present = [sec.present(k) for k in range(sec.n_events)]
    head = {}
    for node in sec.nodes:
        # every node says which SEC node it is: its GraphML id is unique in the file (``e001:hand``), so that
        # readers merging all graphs into one (JGraphT, TinkerPop) keep the key events apart
        parts = [f'<data key="sec_id">{_text(node.id, "node id")}</data>',
                 f'<data key="role">{_text(node.role, "role")}</data>']
        if node.label is not None:
            parts.append(f'<data key="label">{_text(node.label, "node label")}</data>')
        head[node.id] = "".join(parts)
    K, R = sec.n_events, len(sec.rows)
    touching: list[list[int]] = [[] for _ in range(K)]
    changed: list[list[list[str]]] = [[] for _ in range(K)]
    if R:
        m = np.frombuffer("".join(r.relations for r in sec.rows).encode("ascii"), dtype=np.uint8).reshape(R, K)
        tk, tr = np.nonzero((m == ord("T")).T)  # ordered by key event, then row
        for k, rs in zip(np.unique(tk).tolist(), np.split(tr, np.flatnonzero(np.diff(tk)) + 1)):
            touching[k] = rs.tolist()
        if K > 1:
            ck, cr = np.nonzero((m[:, 1:] != m[:, :-1]).T)
            pairs = [list(r.pair) for r in sec.rows]
            for k, r in zip(ck.tolist(), cr.tolist()):
                changed[k + 1].append(pairs[r])
    return _Prepared(xid, present, _plan(sec, present), head, touching, changed, max(3, len(str(K - 1))),
                     *_document_data(sec))


def _graph(sec: SEC, k: int, prep: _Prepared, with_matrix: bool, first: bool) -> list[str]:
    """The <graph> of key event ``k``; ``first``: the first graph of its file, which carries all document data."""
    xid, present, plan = prep.xid, prep.present[k], prep.plan
    gid = f"e{k:0{prep.digits}d}"
    out = [f'  <graph id="{gid}" edgedefault="undirected">\n', prep.doc_first if first else prep.doc_every,
           f'    <data key="g_event">{k}</data>\n']
    ev = sec.events[k]
    if ev.time is not None:
        out.append(f'    <data key="g_time">{_num(ev.time)}</data>\n')
    if ev.frame is not None:
        out.append(f'    <data key="g_frame">{int(ev.frame)}</data>\n')
    if ev.confidence is not None:
        out.append(f'    <data key="g_confidence">{_num(ev.confidence)}</data>\n')
    if ev.extra:
        out.append(f'    <data key="g_event_extra">{_json(dict(ev.extra))}</data>\n')
    changed = prep.changed[k]
    out.append(f'    <data key="g_changed">{_json(changed)}</data>\n')
    out.append(f'    <data key="g_n_changed">{len(changed)}</data>\n')
    anns = sec.annotations
    extra = plan.overflow.get(k)
    if extra:
        out.append(f'    <data key="g_annotations">{_json([_ann_dict(anns[i], i) for i in extra])}</data>\n')
    on_node, on_edge, head = plan.on_node, plan.on_edge, prep.node_head
    for node in sec.nodes:
        nid = node.id
        if nid not in present:
            continue
        out.append(f'    <node id="{gid}:{xid[nid]}">')
        out.append(head[nid])
        i = on_node.get((k, nid))
        if i is not None:
            out.extend([f'<data key="{n}">{t}</data>' for n, t in _ann_fields(anns[i], i, xid, with_matrix)])
        out.append("</node>\n")
    rows = sec.rows
    for r_i in prep.touching[k]:
        a, b = rows[r_i].pair
        i = on_edge.get((k, r_i))
        if i is None:
            out.append(f'    <edge source="{gid}:{xid[a]}" target="{gid}:{xid[b]}"/>\n')
        else:
            out.append(f'    <edge source="{gid}:{xid[a]}" target="{gid}:{xid[b]}">')
            out.extend([f'<data key="{edge_key(n)}">{t}</data>' for n, t in _ann_fields(anns[i], i, xid, with_matrix)])
            out.append("</edge>\n")
    out.append("  </graph>\n")
    return out


def to_graphml_bytes(sec: SEC, *, rotation_matrices: bool = True) -> bytes:
    """All key events of ``sec`` as one GraphML document (one ``<graph>`` per key event)."""
    prep = _prepare(sec)
    parts = [_PROLOG]
    for k in range(sec.n_events):
        parts += _graph(sec, k, prep, rotation_matrices, k == 0)
    parts.append("</graphml>\n")
    return "".join(parts).encode("utf-8")


def sheet_bytes(sec: SEC, *, rotation_matrices: bool = True) -> list[bytes]:
    """One GraphML document per key event (each repeats the node and row lists, so any one is self-describing)."""
    prep = _prepare(sec)
    return [(_PROLOG + "".join(_graph(sec, k, prep, rotation_matrices, True)) + "</graphml>\n").encode("utf-8")
            for k in range(sec.n_events)]


def sheet_name(k: int, n_events: int) -> str:
    """File name of key event ``k`` in a split folder: ``event-000.graphml`` ..."""
    return f"event-{k:0{max(3, len(str(n_events - 1)))}d}.graphml"


def write_graphml(sec: SEC, path: str | os.PathLike[str], split: bool = False, *,
                  rotation_matrices: bool = True) -> None:
    """Write the key-event sheets: one file, or with ``split`` a folder of ``event-NNN.graphml`` files.

    Each file is written atomically; in a folder, stale ``event-*.graphml``
    sheets from an earlier, longer SEC are removed.
    """
    from ..core.document import atomic_write

    target = Path(path)
    if not split:
        atomic_write(target, to_graphml_bytes(sec, rotation_matrices=rotation_matrices))
        return
    if target.exists() and not target.is_dir():
        raise ValueError(f"{target} exists and is not a folder (split=True writes a folder of sheets)")
    target.mkdir(parents=True, exist_ok=True)
    names = set()
    for k, data in enumerate(sheet_bytes(sec, rotation_matrices=rotation_matrices)):
        name = sheet_name(k, sec.n_events)
        names.add(name)
        atomic_write(target / name, data)
    for old in target.glob("event-*.graphml"):
        if old.name not in names:
            old.unlink()


def _read_one(source: "str | os.PathLike[str] | bytes", name: str | None) -> _Reader:
    """One file (or document in memory), streamed through the hardened lxml parser."""
    return _Reader(name).run(source)


@no_gc
def from_graphml_bytes(data: bytes, name: str | None = None) -> SEC:
    """A SEC from GraphML held in memory (our sheets or another tool's graphs)."""
    return _sec_of([_read_one(data, name)])


@no_gc
def read_graphml(path: str | os.PathLike[str], **_options: Any) -> SEC:
    """A SEC from a ``.graphml`` file (one graph per key event) or a folder of sheets read in name order."""
    p = Path(path)
    if p.is_dir():
        files = sorted((c for c in p.iterdir() if c.name.lower().endswith(".graphml") and c.is_file()),
                       key=lambda c: _natural(c.name))
        if not files:
            raise ReadError("folder holds no .graphml sheets", Location(file=str(p)), "graphml-empty")
        return _sec_of([_read_one(f, str(f)) for f in files])
    if not p.exists():
        raise ReadError("no such file", Location(file=str(p)), "io")
    return _sec_of([_read_one(p, str(p))])

