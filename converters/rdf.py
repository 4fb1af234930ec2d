"""A SEC document as RDF instance data of the SEC ontology, and back.

Mapping (terms of ``https://w3id.org/sec/ontology#``; ``<d>`` is the document
IRI, by default ``https://w3id.org/sec/data/sha256-<16 hex of the content>/<id>/``,
or the ``base`` given to :func:`to_graph`; see :func:`document_iri`)::

    <d>                 a sec:EventChain ; sec:chainId ; sec:chainLabel ; sec:manipulationName ;
                        sec:claimedManipulation <ontology class> ; sec:eventCount ; sec:extra (meta, JSON)
    <d>node/<id>        a sec:Node ; sec:nodeId ; sec:nodeIndex ; sec:hasRole sec:HandRole ... ; sec:nodeLabel
    <d>event/<k>        a sec:KeyEvent ; sec:eventIndex ; sec:time ; sec:frame ; sec:confidence ;
                        sec:nextEvent <d>event/<k+1> ; sec:extra (JSON)
    <d>row/<i>          a sec:Row ; sec:rowIndex ; sec:firstNode ; sec:secondNode ; sec:relations "NTN" ;
                        sec:confidence ; sec:hasCell <d>row/<i>/<k>
    <d>row/<i>/<k>      a sec:Cell ; sec:atEvent <d>event/<k> ; sec:relation sec:Touching ...
    <d>annotation/<j>   a sec:Annotation ; sec:annotationIndex ; sec:atEvent ; sec:aboutNode ;
                        sec:annotatedPair ; sec:handShape ; sec:hasPose ; sec:hasTrajectory ; sec:extra
    .../pose            a sec:PoseDescriptor ; sec:position / sec:orientation (JSON arrays) ; sec:poseFrame
    .../trajectory      a sec:TrajectoryDescriptor ; sec:trajectoryPattern ; sec:dynamic ; sec:trajectoryDetails

The mapping is written once, as :func:`triples` (plain terms); :func:`to_graph`
builds an rdflib graph of it and :func:`to_ntriples` writes N-Triples / N-Quads
bytes directly (for bulk loaders). :func:`summary_triples` derives the corpus
summaries ``sec store add`` adds (``ontology/README.md``).

The mapping starts from the canonical JSON document (SPEC 8.1) and reading
rebuilds that document, so ``read_rdf(write_rdf(sec))`` equals ``sec``:
JSON values the ontology does not model are ``xsd:string`` literals holding
JSON text; whole numbers are ``xsd:integer`` and other numbers ``xsd:double``
written with Python's shortest round-tripping ``repr``. Turtle and N-Triples
are written and read with pyoxigraph (linear time, exact lexical forms,
escaped control characters); RDF/XML refuses text XML cannot hold.
Reading refuses malformed IRIs, ill-typed literals, non-finite numbers, cells
that contradict their row's relations string and a ``claimedManipulation``
that is no manipulation class (or disagrees with ``manipulationName``), each
as a :class:`~sec_format.core.errors.ReadError` naming the file and, where it can,
the line. Data is valid under ``ontology/shapes.ttl``.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import itertools
import json
import logging
import math
import os
import re
from typing import IO, Any, Iterable, Iterator, Mapping, cast
from urllib.parse import quote

import rdflib
from rdflib import RDF, XSD, Literal, Namespace, URIRef
from rdflib.term import Identifier

from ..core.document import from_document, to_document
from ..core.errors import Location, ReadError
from ..core.model import SEC
from ..core.inputs import SecSource, as_sec

__all__ = ["SEC_NS", "DATA_BASE", "FORMATS", "document_iri", "to_graph", "sec_to_graph", "secs_to_graph",
           "graph_to_sec", "graphs_to_secs", "write_rdf", "read_rdf", "dumps_rdf", "loads_rdf", "parse_rdf_text",
           "rdf_text_to_ntriples", "triples", "to_ntriples", "nt_literal", "summary_triples", "node_iri"]

SEC_NS = Namespace("https://w3id.org/sec/ontology#")
DATA_BASE = "https://w3id.org/sec/data/"
JSON = RDF.JSON

#: our format names -> rdflib parser/serializer names, and file extensions
FORMATS: dict[str, str] = {"turtle": "turtle", "nt": "nt", "json-ld": "json-ld", "xml": "xml"}
_ALIASES = {"ttl": "turtle", "ntriples": "nt", "n-triples": "nt", "jsonld": "json-ld", "rdfxml": "xml",
            "rdf/xml": "xml", "owl": "xml", "rdf": "xml"}
_EXTENSIONS = {".ttl": "turtle", ".nt": "nt", ".jsonld": "json-ld", ".json-ld": "json-ld", ".rdf": "xml",
               ".owl": "xml", ".xml": "xml"}

_ROLE = {"hand": "HandRole", "object": "ObjectRole", "tool": "ToolRole", "background": "BackgroundRole"}
_REL = {"A": "Absent", "N": "NotTouching", "T": "Touching"}
_SHAPES = ("flat", "point", "nail", "edge", "fist", "hook", "hollow", "grasp")
_PATTERNS = ("linear", "circular", "repetitive", "rotational", "free")
_INV_ROLE = {SEC_NS[v]: k for k, v in _ROLE.items()}
_INV_SHAPE = {SEC_NS[f"{s.capitalize()}HandShape"]: s for s in _SHAPES}
_INV_PATTERN = {SEC_NS[f"{p.capitalize()}Pattern"]: p for p in _PATTERNS}


def _format_name(fmt: str | None, path: str | os.PathLike[str] | None = None) -> str:
    """Our RDF format name from an explicit name or a file extension (Turtle by default)."""
    if fmt:
        key = _ALIASES.get(fmt.lower(), fmt.lower())
        if key not in FORMATS:
            raise ValueError(f"unknown RDF format {fmt!r}; known: {', '.join(FORMATS)}")
        return key
    if path is not None:
        ext = os.path.splitext(str(path))[1].lower()
        if ext in _EXTENSIONS:
            return _EXTENSIONS[ext]
    return "turtle"


# an absolute IRI without the characters RFC 3987 excludes (spaces, controls, <>"{}|\^`)
_IRI = re.compile(r'^[A-Za-z][A-Za-z0-9+.\-]*:[^\x00-\x20<>"{}|\\^`\x7f-\x9f]*$')


def _check_base(base: str) -> str:
    if not _IRI.match(base):
        raise ValueError(f"base IRI {base!r} is not an absolute IRI (no spaces, control characters or <>\"{{}}|\\^`)")
    return base if base.endswith(("/", "#")) else base + "/"


def document_iri(doc: Mapping[str, Any], base: str | None = None) -> str:
    """The IRI of a document's event chain, distinct per document.

    With ``base`` that IRI (a ``/`` is added unless it ends in ``/`` or ``#``).
    By default ``https://w3id.org/sec/data/sha256-<16 hex>/<id>/``: a SHA-256
    of the document's canonical JSON and its id (percent-encoded), so two
    different documents with the same id get different IRIs, and the same
    document always the same one. A document without id gets
    ``https://w3id.org/sec/data/sha256-<16 hex>/``.
    """
    if base is not None:
        return _check_base(base)
    canonical = json.dumps(doc, sort_keys=True, ensure_ascii=False, separators=(",", ":"), allow_nan=False)
    digest = hashlib.sha256(canonical.encode("utf-8")).hexdigest()[:16]
    if doc.get("id"):
        return f"{DATA_BASE}sha256-{digest}/{quote(str(doc['id']), safe='')}/"
    return f"{DATA_BASE}sha256-{digest}/"


def _claimed_class(name: str) -> URIRef | None:
    """The ontology class a ``manipulation`` claim names, if it names one."""
    from ..ontology import access as ontology

    iri = ontology.manipulation_class(name)
    return URIRef(iri) if iri is not None else None


_S = "https://w3id.org/sec/ontology#"
_RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"
_XSD = "http://www.w3.org/2001/XMLSchema#"
_INTEGER, _DOUBLE, _BOOLEAN = _XSD + "integer", _XSD + "double", _XSD + "boolean"


def _json_text(value: Any) -> str:
    return json.dumps(value, ensure_ascii=False, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _num(value: Any) -> tuple[str, str]:
    """A JSON number as the lexical form and datatype of :func:`_number`."""
    if isinstance(value, int) and not isinstance(value, bool):
        return (str(value), _INTEGER)
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{value!r} is not a finite number; RDF data of the SEC ontology holds finite numbers only")
    return (repr(x), _DOUBLE)


def _node(d: str, node_id: str) -> str:
    """The IRI of node ``node_id`` in the document whose (checked) IRI is ``d``."""
    return f"{d}node/{quote(node_id, safe='')}"


def triples(sec: SEC, *, base: str | None = None, doc: dict[str, Any] | None = None) -> Iterator[tuple[str, str, Any]]:
    """The mapping itself: the SEC's triples as plain terms (IRIs as ``str``, literals as ``(lexical, datatype)``).

    :func:`to_graph` (rdflib) and :func:`to_ntriples` (bytes for bulk loaders) are
    two writers of these triples, so the mapping is written once. ``doc`` is
    ``to_document(sec)`` when the caller has it already.
    """
    doc = doc if doc is not None else to_document(sec)
    d = document_iri(doc, base)
    chain = d
    yield (chain, _RDF_TYPE, _S + "EventChain")
    for key, prop in (("id", "chainId"), ("label", "chainLabel")):
        if key in doc:
            yield (chain, _S + prop, (str(doc[key]), None))
    if "manipulation" in doc:
        yield (chain, _S + "manipulationName", (str(doc["manipulation"]), None))
        cls = _claimed_class(doc["manipulation"])
        if cls is not None:
            yield (chain, _S + "claimedManipulation", str(cls))
    if doc.get("meta"):
        yield (chain, _S + "extra", (_json_text(doc["meta"]), None))
    n_events = sec.n_events
    yield (chain, _S + "eventCount", (str(n_events), _INTEGER))

    node_iri = {}
    for i, node in enumerate(doc["nodes"]):
        n = _node(d, node["id"])
        node_iri[node["id"]] = n
        yield (chain, _S + "hasNode", n)
        yield (n, _RDF_TYPE, _S + "Node")
        yield (n, _S + "nodeId", (node["id"], None))
        yield (n, _S + "nodeIndex", (str(i), _INTEGER))
        yield (n, _S + "hasRole", _S + _ROLE[node["role"]])
        if "label" in node:
            yield (n, _S + "nodeLabel", (node["label"], None))

    events = doc.get("events") or [{} for _ in range(n_events)]
    event_iri = [f"{d}event/{k}" for k in range(n_events)]
    for k, ev in enumerate(events):
        e = event_iri[k]
        yield (chain, _S + "hasKeyEvent", e)
        yield (e, _RDF_TYPE, _S + "KeyEvent")
        yield (e, _S + "eventIndex", (str(k), _INTEGER))
        if k + 1 < n_events:
            yield (e, _S + "nextEvent", event_iri[k + 1])
        extra = dict(ev)
        if extra.get("time") is not None:
            yield (e, _S + "time", _num(extra.pop("time")))
        if extra.get("frame") is not None:
            yield (e, _S + "frame", (str(int(extra.pop("frame"))), _INTEGER))
        if extra.get("confidence") is not None:
            yield (e, _S + "confidence", _num(extra.pop("confidence")))
        if extra:
            yield (e, _S + "extra", (_json_text(extra), None))

    has_cell, a_cell, at_event, relation = _S + "hasCell", _S + "Cell", _S + "atEvent", _S + "relation"
    rel_iri = {k: _S + v for k, v in _REL.items()}
    for i, row in enumerate(doc["rows"]):
        r = f"{d}row/{i}"
        a, b = row["pair"]
        yield (chain, _S + "hasRow", r)
        yield (r, _RDF_TYPE, _S + "Row")
        yield (r, _S + "rowIndex", (str(i), _INTEGER))
        yield (r, _S + "firstNode", node_iri[a])
        yield (r, _S + "secondNode", node_iri[b])
        yield (r, _S + "relations", (row["relations"], None))
        if row.get("confidence") is not None:
            yield (r, _S + "confidence", _num(row["confidence"]))
        for k, letter in enumerate(row["relations"]):
            c = f"{r}/{k}"
            yield (r, has_cell, c)
            yield (c, _RDF_TYPE, a_cell)
            yield (c, at_event, event_iri[k])
            yield (c, relation, rel_iri[letter])

    for j, ann in enumerate(doc.get("annotations", [])):
        a_iri = f"{d}annotation/{j}"
        yield (chain, _S + "hasAnnotation", a_iri)
        yield (a_iri, _RDF_TYPE, _S + "Annotation")
        yield (a_iri, _S + "annotationIndex", (str(j), _INTEGER))
        yield (a_iri, at_event, event_iri[ann["event"]])
        if "node" in ann:
            yield (a_iri, _S + "aboutNode", node_iri[ann["node"]])
        if "pair" in ann:
            for x in ann["pair"]:
                yield (a_iri, _S + "aboutNode", node_iri[x])
            yield (a_iri, _S + "annotatedPair", (",".join(ann["pair"]), None))
        if "hand_shape" in ann:
            shape = ann["hand_shape"]
            if shape not in _SHAPES:
                raise ValueError(f"annotation {j}: hand shape {shape!r} is not one of {', '.join(_SHAPES)}")
            yield (a_iri, _S + "handShape", f"{_S}{shape.capitalize()}HandShape")
        if "pose" in ann:
            p = f"{a_iri}/pose"
            pose = ann["pose"]
            yield (a_iri, _S + "hasPose", p)
            yield (p, _RDF_TYPE, _S + "PoseDescriptor")
            for key in ("position", "orientation"):
                if key in pose:
                    yield (p, _S + key, (_json_text(pose[key]), None))
            if "frame" in pose:
                yield (p, _S + "poseFrame", node_iri[pose["frame"]])
        if "trajectory" in ann:
            t = f"{a_iri}/trajectory"
            traj = dict(ann["trajectory"])
            yield (a_iri, _S + "hasTrajectory", t)
            yield (t, _RDF_TYPE, _S + "TrajectoryDescriptor")
            if "pattern" in traj:
                pattern = traj.pop("pattern")
                if pattern not in _PATTERNS:
                    raise ValueError(f"annotation {j}: trajectory pattern {pattern!r} is not one of {', '.join(_PATTERNS)}")
                yield (t, _S + "trajectoryPattern", f"{_S}{pattern.capitalize()}Pattern")
            if "dynamic" in traj:
                yield (t, _S + "dynamic", ("true" if traj.pop("dynamic") else "false", _BOOLEAN))
            if traj:
                yield (t, _S + "trajectoryDetails", (_json_text(traj), None))
        if ann.get("extra"):
            yield (a_iri, _S + "extra", (_json_text(ann["extra"]), None))


def to_graph(sec: SecSource, graph: rdflib.Graph | None = None, *, base: str | None = None) -> rdflib.Graph:
    """The SEC as RDF instance data under its document IRI (added to ``graph`` if given).

    ``base`` sets the document IRI (see :func:`document_iri`); by default it is
    derived from the document's id and content, so many documents can share
    one graph or store without their nodes, events and rows colliding.
    """
    sec = as_sec(sec, "to_graph", "sec")
    g = graph if graph is not None else rdflib.Graph()
    doc = to_document(sec)
    g.bind("secmo", SEC_NS)  # the preferred prefix (vann:preferredNamespacePrefix)
    g.bind("doc", Namespace(document_iri(doc, base)))
    iris: dict[str, URIRef] = {}
    add = g.add
    for s, p, o in triples(sec, base=base, doc=doc):
        subject = iris.get(s) or iris.setdefault(s, URIRef(s))
        prop = iris.get(p) or iris.setdefault(p, URIRef(p))
        if isinstance(o, str):
            obj: Any = iris.get(o) or iris.setdefault(o, URIRef(o))
        else:
            obj = Literal(o[0], datatype=URIRef(o[1])) if o[1] else Literal(o[0])
        add((subject, prop, obj))
    return g


def node_iri(base: str, node_id: str) -> str:
    """The IRI :func:`triples` gives the node ``node_id`` of the document at ``base``."""
    return _node(_check_base(base), node_id)


@functools.cache
def _goal_categories(cls: str) -> tuple[str, ...]:
    """The goal categories (Table I) a manipulation class falls under (itself included)."""
    from ..ontology import access as ontology

    rows = ontology.query(f"SELECT DISTINCT ?g WHERE {{ <{cls}> rdfs:subClassOf* ?g . ?g sec:taxonomyLevel sec:GoalCategoryLevel }}")
    return tuple(sorted(r["g"] for r in rows))


@functools.cache
def _typical_tools(cls: str) -> tuple[tuple[str, frozenset[str]], ...]:
    """The typical tools (Table III) of a manipulation class or its superclasses, with their labels in lower case."""
    from ..ontology import access as ontology

    rows = ontology.query(f"""SELECT DISTINCT ?tool ?label WHERE {{
        <{cls}> rdfs:subClassOf*/sec:typicalTool ?tool .
        ?tool rdfs:label ?label }}""")
    names: dict[str, set[str]] = {}
    for r in rows:
        names.setdefault(r["tool"], set()).add(str(r["label"]).lower())
    return tuple((tool, frozenset(n)) for tool, n in sorted(names.items()))


@functools.cache
def _needs_pose_at_release(cls: str) -> bool:
    """Whether a manipulation class (or a superclass) requires a pose or relative pose at release (Table IV)."""
    from ..ontology import access as ontology

    return bool(ontology.query(f"""ASK {{
        <{cls}> rdfs:subClassOf*/sec:hasRequirement ?r .
        ?r sec:atAnchor sec:AtRelease ; sec:requiresAnnotation ?kind .
        FILTER (?kind IN (sec:PoseKind, sec:RelativePoseKind)) }}""")[0]["result"])


def summary_triples(sec: SEC, *, base: str, claimed: str | None = None, doc: dict[str, Any] | None = None,
                    recording: str | None = None) -> Iterator[tuple[str, str, Any]]:
    """Corpus summaries of a document (terms as :func:`triples`): what the corpus queries look up.

    * ``sec:claimedGoalCategory`` of the chain: the goal categories of ``claimed``
      (the IRI of the claimed manipulation class, if any);
    * a ``sec:Release`` per hand letting go of a node: a row of a hand and
      another node with ``T`` at key event k-1 and ``N`` at k (each of two hands
      is released by the other), with ``sec:releasedNode``, ``sec:releasingHand``,
      ``sec:atEvent`` and, per pose annotated on the released node at k, ``sec:releasePose``;
    * a ``sec:ToolOccurrence`` per typical tool (Table III) of ``claimed`` and node
      whose label is the tool's (case aside), or one without ``sec:toolNode`` when
      no node shows it, with ``sec:touchedByHand`` (a row of that node and a hand
      has a ``T``).

    Each release and tool occurrence also carries, as literals, what a corpus
    query reports about it (``sec:recordingName``: the chain's id, else
    ``recording``, the document's source; ``sec:releasedNodeId``,
    ``sec:releaseEventIndex``, ``sec:toolNodeId``) and ``sec:summaryOfClaim``
    (the claimed manipulation); a release in a chain whose claimed manipulation
    requires a pose or relative pose at release (Table IV, read from the
    ontology here, at load time) is also a ``sec:PoseCriticalRelease``. So a
    corpus query reads a few triples of one subject per answer row, joins
    nothing and needs no ontology at query time.

    The same answers as joining rows, cells and annotations (the tests compare
    them on the MANIAC recordings), for a few triples per document.
    """
    d = _check_base(base)
    doc = doc if doc is not None else to_document(sec)
    hands = {n["id"] for n in doc["nodes"] if n["role"] == "hand"}
    node = {n["id"]: _node(d, n["id"]) for n in doc["nodes"]}
    name = doc["id"] if "id" in doc else recording
    critical = claimed is not None and _needs_pose_at_release(claimed)
    if claimed is not None:
        for goal in _goal_categories(claimed):
            yield (d, _S + "claimedGoalCategory", goal)
    poses: dict[tuple[int, str], list[str]] = {}
    for j, ann in enumerate(doc.get("annotations", [])):
        if "pose" in ann:
            about = ([ann["node"]] if "node" in ann else []) + list(ann.get("pair", []))
            for x in dict.fromkeys(about):
                poses.setdefault((ann["event"], x), []).append(f"{d}annotation/{j}/pose")
    for i, row in enumerate(doc["rows"]):
        a, b = row["pair"]
        rel = row["relations"]
        sides = [(h, o) for h, o in ((a, b), (b, a)) if h in hands and o != h]
        if not sides:
            continue
        for k in range(1, len(rel)):
            if rel[k - 1] == "T" and rel[k] == "N":
                for hand, obj in sides:
                    r = f"{d}release/{i}/{k}/{quote(obj, safe='')}"
                    yield (d, _S + "hasRelease", r)
                    yield (r, _RDF_TYPE, _S + "Release")
                    yield (r, _S + "releasedNode", node[obj])
                    yield (r, _S + "releasingHand", node[hand])
                    yield (r, _S + "atEvent", f"{d}event/{k}")
                    yield (r, _S + "releasedNodeId", (obj, None))
                    yield (r, _S + "releaseEventIndex", (str(k), _INTEGER))
                    if name is not None:
                        yield (r, _S + "recordingName", (name, None))
                    if claimed is not None:
                        yield (r, _S + "summaryOfClaim", claimed)
                    if critical:
                        yield (r, _RDF_TYPE, _S + "PoseCriticalRelease")
                    for pose in poses.get((k, obj), ()):
                        yield (r, _S + "releasePose", pose)
    if claimed is None:
        return
    touched = set()
    for row in doc["rows"]:
        a, b = row["pair"]
        if "T" in row["relations"] and a != b:
            touched.update(x for x, y in ((a, b), (b, a)) if y in hands)
    labels = [(n["id"], n["label"].lower()) for n in doc["nodes"] if "label" in n]
    for t, (tool, names) in enumerate(_typical_tools(claimed)):
        shown = [nid for nid, lab in labels if lab in names]
        for nid in shown or [None]:
            o = f"{d}tool/{t}" + (f"/{quote(nid, safe='')}" if nid is not None else "")
            yield (d, _S + "hasToolOccurrence", o)
            yield (o, _RDF_TYPE, _S + "ToolOccurrence")
            yield (o, _S + "occurringTool", tool)
            yield (o, _S + "summaryOfClaim", claimed)
            if name is not None:
                yield (o, _S + "recordingName", (name, None))
            if nid is not None:
                yield (o, _S + "toolNode", node[nid])
                yield (o, _S + "toolNodeId", (nid, None))
            yield (o, _S + "touchedByHand", ("true" if nid in touched else "false", _BOOLEAN))


#: the old name of :func:`to_graph`
sec_to_graph = to_graph

_ECHAR = str.maketrans({"\\": "\\\\", '"': '\\"', "\n": "\\n", "\r": "\\r"})


def nt_literal(lexical: str, datatype: str | None = None) -> str:
    """A literal in N-Triples syntax (xsd:string when ``datatype`` is ``None``)."""
    text = '"' + lexical.translate(_ECHAR) + '"'
    return f"{text}^^<{datatype}>" if datatype else text


def to_ntriples(sec: SEC, *, base: str | None = None, graph: str | None = None,
                extra: Iterable[tuple[str, str, Any]] = (), doc: dict[str, Any] | None = None) -> tuple[bytes, int]:
    """The triples of :func:`to_graph` (then ``extra``) as N-Triples (or N-Quads in ``graph``) bytes, and their number.

    Written directly, without rdflib: for bulk loaders. IRIs are those of the
    mapping (the base is checked, node ids percent-encoded), literals escaped
    as N-Triples requires.
    """
    tail = f" <{graph}> .\n" if graph else " .\n"
    lines = [f"<{s}> <{p}> <{o}>{tail}" if isinstance(o, str) else f"<{s}> <{p}> {nt_literal(*o)}{tail}"
             for s, p, o in itertools.chain(triples(sec, base=base, doc=doc), extra)]
    return "".join(lines).encode("utf-8"), len(lines)


# ------------------------------------------------------------------ reading
def _one(g: rdflib.Graph, s: Any, p: URIRef, where: str) -> Any:
    values = list(g.objects(s, p))
    if len(values) > 1:
        raise ReadError(f"{where} has {len(values)} values of {p.n3(g.namespace_manager)}, expected one")
    return values[0] if values else None


def _need(g: rdflib.Graph, s: Any, p: URIRef, where: str) -> Any:
    value = _one(g, s, p, where)
    if value is None:
        raise ReadError(f"{where} has no {p.n3(g.namespace_manager)}")
    return value


def _py(lit: Any, where: str) -> Any:
    if not isinstance(lit, Literal):
        raise ReadError(f"{where}: expected a literal, found {lit}")
    if lit.datatype == JSON:
        return _json(lit, where)
    value = lit.toPython()
    if isinstance(value, Literal):  # ill-typed lexical form
        raise ReadError(f"{where}: {str(lit)!r} is not a valid {lit.datatype}")
    return value


def _json(lit: Any, where: str) -> Any:
    """The value of a JSON-text literal (``xsd:string``; ``rdf:JSON`` as written by 1.0), nesting guarded."""
    if not isinstance(lit, Literal) or (lit.datatype not in (None, XSD.string, JSON)) or lit.language:
        raise ReadError(f"{where}: expected JSON text as an xsd:string literal, found {str(lit)[:40]!r}")
    from ..core.jsonsafe import decode_json

    try:
        return decode_json(str(lit), what="a JSON literal")
    except ReadError as exc:
        raise ReadError(f"{where}: {exc.diagnostics[0].message} in the JSON literal {str(lit)[:40]!r}") from None


_LETTER = {SEC_NS[v]: k for k, v in _REL.items()}


def _check_cells(g: rdflib.Graph, row: Any, relations: str, event_index: dict[Any, int], where: str) -> None:
    """A row's cells must say what its relations string says."""
    for cell in g.objects(row, SEC_NS.hasCell):
        ev = _one(g, cell, SEC_NS.atEvent, f"cell <{cell}>")
        rel = _one(g, cell, SEC_NS.relation, f"cell <{cell}>")
        if ev is None or rel is None:
            continue
        if ev not in event_index:
            raise ReadError(f"{where}: cell <{cell}> is at a key event that is not one of the chain's")
        k = event_index[ev]
        letter = _LETTER.get(rel)
        if letter is None:
            raise ReadError(f"{where}: cell <{cell}> has the unknown relation {rel}")
        if k >= len(relations) or relations[k] != letter:
            have = relations[k] if k < len(relations) else "nothing"
            raise ReadError(f"{where}: the cell at key event {k} says {letter} but the row's relations string "
                            f"{relations!r} has {have} there", code="rdf-contradiction")


def _check_claim(g: rdflib.Graph, chain: Any, name: str | None, where: str) -> None:
    """``sec:claimedManipulation`` must be a manipulation class of the ontology and match ``manipulationName``."""
    claimed = _one(g, chain, SEC_NS.claimedManipulation, where)
    if claimed is None:
        return
    from ..ontology import access as ontology

    if not isinstance(claimed, URIRef) or str(claimed) not in _manipulation_classes():
        what = ontology.label(str(claimed)) if isinstance(claimed, URIRef) else str(claimed)
        raise ReadError(f"{where}: sec:claimedManipulation names {what!r} ({claimed}), which is no manipulation "
                        "class of the ontology", code="rdf-contradiction")
    if name is not None:
        expected = _claimed_class(name)
        if expected is not None and expected != claimed:
            raise ReadError(f"{where}: sec:claimedManipulation is {ontology.local_name(str(claimed))} but "
                            f"sec:manipulationName says {name!r}", code="rdf-contradiction")


@functools.cache
def _manipulation_classes() -> frozenset[str]:
    from ..ontology import access as ontology

    rows = ontology.query("SELECT DISTINCT ?c WHERE { ?c rdfs:subClassOf* sec:Manipulation FILTER(isIRI(?c)) }")
    return frozenset(r["c"] for r in rows)


def _int(lit: Any, where: str) -> int:
    value = _py(lit, where)
    if isinstance(value, bool) or not isinstance(value, int):
        raise ReadError(f"{where}: expected an integer, found {lit}")
    return value


def _document(g: rdflib.Graph, chain: Identifier) -> dict[str, Any]:
    """The canonical JSON document of one event chain of ``g``."""
    where = f"event chain <{chain}>"
    doc: dict[str, Any] = {"format": "sec", "version": "1.0"}
    for key, prop in (("id", SEC_NS.chainId), ("label", SEC_NS.chainLabel)):
        v = _one(g, chain, prop, where)
        if v is not None:
            doc[key] = str(v)

    nodes: list[tuple[int, str, dict[str, Any]]] = []
    by_iri: dict[Any, str] = {}
    for n in g.objects(chain, SEC_NS.hasNode):
        w = f"node <{n}>"
        nid = str(_need(g, n, SEC_NS.nodeId, w))
        role_iri = _need(g, n, SEC_NS.hasRole, w)
        if role_iri not in _INV_ROLE:
            raise ReadError(f"{w}: unknown role {role_iri}")
        node: dict[str, Any] = {"id": nid, "role": _INV_ROLE[role_iri]}
        lab = _one(g, n, SEC_NS.nodeLabel, w)
        if lab is not None:
            node["label"] = str(lab)
        idx = _one(g, n, SEC_NS.nodeIndex, w)
        nodes.append((_int(idx, w) if idx is not None else len(nodes), nid, node))
        by_iri[n] = nid
    nodes.sort(key=lambda t: (t[0], t[1]))
    doc["nodes"] = [n for _, _, n in nodes]

    events = []
    event_index: dict[Any, int] = {}
    for e in g.objects(chain, SEC_NS.hasKeyEvent):
        w = f"key event <{e}>"
        k = _int(_need(g, e, SEC_NS.eventIndex, w), w)
        event_index[e] = k
        ev: dict[str, Any] = {}
        extra = _one(g, e, SEC_NS.extra, w)
        if extra is not None:
            value = _json(extra, w)
            if not isinstance(value, dict):
                raise ReadError(f"{w}: sec:extra is not a JSON object")
            ev.update(value)
        for key, prop in (("time", SEC_NS.time), ("frame", SEC_NS.frame), ("confidence", SEC_NS.confidence)):
            v = _one(g, e, prop, w)
            if v is not None:
                ev[key] = _py(v, w)
        events.append((k, ev))
    events.sort(key=lambda t: t[0])
    if [k for k, _ in events] != list(range(len(events))):
        raise ReadError(f"{where}: key event indexes are not 0..{len(events) - 1}")
    if any(ev for _, ev in events):
        doc["events"] = [ev for _, ev in events]

    rows: list[tuple[int, dict[str, Any]]] = []
    for r in g.objects(chain, SEC_NS.hasRow):
        w = f"row <{r}>"
        a, b = _need(g, r, SEC_NS.firstNode, w), _need(g, r, SEC_NS.secondNode, w)
        if a not in by_iri or b not in by_iri:
            raise ReadError(f"{w}: names a node that is not a node of the chain")
        row: dict[str, Any] = {"pair": [by_iri[a], by_iri[b]], "relations": str(_need(g, r, SEC_NS.relations, w))}
        _check_cells(g, r, row["relations"], event_index, w)
        conf = _one(g, r, SEC_NS.confidence, w)
        if conf is not None:
            row["confidence"] = _py(conf, w)
        idx = _one(g, r, SEC_NS.rowIndex, w)
        rows.append((_int(idx, w) if idx is not None else len(rows), row))
    rows.sort(key=lambda t: t[0])
    doc["rows"] = [row for _, row in rows]

    anns: list[tuple[int, dict[str, Any]]] = []
    for a_iri in g.objects(chain, SEC_NS.hasAnnotation):
        w = f"annotation <{a_iri}>"
        ev_iri = _need(g, a_iri, SEC_NS.atEvent, w)
        if ev_iri not in event_index:
            raise ReadError(f"{w}: its key event is not a key event of the chain")
        ann: dict[str, Any] = {"event": event_index[ev_iri]}
        pair = _one(g, a_iri, SEC_NS.annotatedPair, w)
        if pair is not None:
            ann["pair"] = str(pair).split(",")
        else:
            about = list(g.objects(a_iri, SEC_NS.aboutNode))
            if len(about) == 1 and about[0] in by_iri:
                ann["node"] = by_iri[about[0]]
            elif about:
                raise ReadError(f"{w}: names {len(about)} nodes but no sec:annotatedPair")
        p = _one(g, a_iri, SEC_NS.hasPose, w)
        if p is not None:
            pose: dict[str, Any] = {}
            for key, prop in (("position", SEC_NS.position), ("orientation", SEC_NS.orientation)):
                v = _one(g, p, prop, w)
                if v is not None:
                    pose[key] = _json(v, w)
            f = _one(g, p, SEC_NS.poseFrame, w)
            if f is not None:
                pose["frame"] = _lookup(by_iri, f, f"{w}: pose frame is not a node of the chain")
            ann["pose"] = pose
        t = _one(g, a_iri, SEC_NS.hasTrajectory, w)
        if t is not None:
            traj: dict[str, Any] = {}
            pat = _one(g, t, SEC_NS.trajectoryPattern, w)
            if pat is not None:
                traj["pattern"] = _lookup(_INV_PATTERN, pat, f"{w}: unknown trajectory pattern {pat}")
            dyn = _one(g, t, SEC_NS.dynamic, w)
            if dyn is not None:
                traj["dynamic"] = bool(_py(dyn, w))
            details = _one(g, t, SEC_NS.trajectoryDetails, w)
            if details is not None:
                value = _json(details, w)
                if not isinstance(value, dict):
                    raise ReadError(f"{w}: sec:trajectoryDetails is not a JSON object")
                traj.update(value)
            ann["trajectory"] = traj
        shape = _one(g, a_iri, SEC_NS.handShape, w)
        if shape is not None:
            ann["hand_shape"] = _lookup(_INV_SHAPE, shape, f"{w}: unknown hand shape {shape}")
        extra = _one(g, a_iri, SEC_NS.extra, w)
        if extra is not None:
            ann["extra"] = _json(extra, w)
        idx = _one(g, a_iri, SEC_NS.annotationIndex, w)
        anns.append((_int(idx, w) if idx is not None else len(anns), ann))
    anns.sort(key=lambda t: t[0])
    if anns:
        doc["annotations"] = [a for _, a in anns]

    manip = _one(g, chain, SEC_NS.manipulationName, where)
    if manip is not None:
        doc["manipulation"] = str(manip)
    _check_claim(g, chain, None if manip is None else str(manip), where)
    meta = _one(g, chain, SEC_NS.extra, where)
    if meta is not None:
        doc["meta"] = _json(meta, where)
    return doc


def _chains(g: rdflib.Graph) -> list[Identifier]:
    """The event chains of ``g`` (not the prototypes), in a fixed order."""
    # rdflib types subjects as Node; in a (non-formula) Graph they are IRIs or blank nodes, which sort
    chains = cast(Iterator[Identifier], g.subjects(RDF.type, SEC_NS.EventChain))
    return sorted(c for c in chains if (c, RDF.type, SEC_NS.Prototype) not in g)


def graphs_to_secs(g: rdflib.Graph) -> list[SEC]:
    """Every event chain (prototypes excepted) of ``g`` as a SEC, in IRI order."""
    return [from_document(_document(g, c)) for c in _chains(g)]


def graph_to_sec(g: rdflib.Graph) -> SEC:
    """The one event chain of ``g`` as a SEC; :class:`ReadError` if there is none or several."""
    chains = _chains(g)
    if len(chains) != 1:
        raise ReadError(f"expected one sec:EventChain in the RDF data, found {len(chains)}")
    return from_document(_document(g, chains[0]))


_OX_FORMATS = {"turtle": "TURTLE", "nt": "N_TRIPLES", "xml": "RDF_XML"}
# characters XML 1.0 cannot hold at all (RDF/XML output would be unreadable)
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ufffe\uffff\ud800-\udfff]")


def _ox_term(term: Any) -> Any:
    import pyoxigraph as ox

    if isinstance(term, URIRef):
        return ox.NamedNode(str(term))
    if isinstance(term, rdflib.BNode):
        return ox.BlankNode(str(term))
    if term.language:
        return ox.Literal(str(term), language=term.language)
    if term.datatype is not None:
        return ox.Literal(str(term), datatype=ox.NamedNode(str(term.datatype)))
    return ox.Literal(str(term))


def _serialize(g: rdflib.Graph, fmt: str) -> str:
    """``g`` as text. Turtle and N-Triples through pyoxigraph: rdflib's Turtle writer rounds
    doubles to 7 digits and its N-Triples writer leaves control characters unescaped."""
    if fmt in ("turtle", "nt"):
        import pyoxigraph as ox

        triples = sorted((ox.Triple(_ox_term(s_), _ox_term(p_), _ox_term(o_)) for s_, p_, o_ in g), key=str)
        prefixes = {p_: str(ns) for p_, ns in g.namespaces() if p_ in ("secmo", "doc", "xsd")} if fmt == "turtle" else None
        raw = ox.serialize(triples, format=getattr(ox.RdfFormat, _OX_FORMATS[fmt]), prefixes=prefixes)
        return cast(bytes, raw).decode("utf-8")
    if fmt == "xml":
        for s_, p_, o_ in g:
            for t in (s_, o_):
                m = _NOT_XML.search(str(t))
                if m:
                    raise ValueError(f"{t.n3()[:60]} holds the character U+{ord(m.group()):04X}, which RDF/XML "
                                     "cannot hold; write Turtle, N-Triples or JSON-LD instead")
    out = g.serialize(format=FORMATS[fmt])
    return out if isinstance(out, str) else out.decode("utf-8")


def dumps_rdf(sec: SEC, format: str = "turtle", *, base: str | None = None) -> str:
    """The SEC as RDF text in ``format`` (turtle, nt, json-ld, xml) under ``base`` (see :func:`document_iri`)."""
    fmt = _format_name(format)
    return _serialize(to_graph(sec, base=base), fmt)


def loads_rdf(text: str | bytes, format: str = "turtle", *, file: str | None = None) -> SEC:
    """A SEC from RDF text; syntax errors become a one-line :class:`ReadError`."""
    fmt = _format_name(format)
    g = parse_rdf_text(text, FORMATS[fmt], file=file, sec_only=True)
    try:
        return graph_to_sec(g)
    except ReadError as exc:
        raise exc.with_file(file) from None


def _lookup(table: Mapping[Any, str], value: Any, error: str) -> str:
    """``table[value]``, or a ReadError with the message ``error``."""
    try:
        return table[value]
    except KeyError:
        raise ReadError(error) from None


_OX_READ = {"turtle": "TURTLE", "nt": "N_TRIPLES", "xml": "RDF_XML", "n3": "N3", "trig": "TRIG", "nquads": "N_QUADS"}
_OX_POSITION = re.compile(r"line (\d+)(?: between columns (\d+))?")
_XSD_STRING = str(XSD.string)


class _Quiet(logging.Filter):
    """Drops rdflib's "Failed to convert Literal lexical form" records (a traceback per ill-typed literal)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith("Failed to convert Literal")


@contextlib.contextmanager
def _quiet_rdflib() -> Iterator[None]:
    log = logging.getLogger("rdflib.term")
    quiet = _Quiet()
    log.addFilter(quiet)
    try:
        yield
    finally:
        log.removeFilter(quiet)


def _rdflib_term(term: Any) -> Any:
    import pyoxigraph as ox

    if isinstance(term, ox.NamedNode):
        return URIRef(term.value)
    if isinstance(term, ox.BlankNode):
        return rdflib.BNode(term.value)
    if isinstance(term, ox.Literal):
        if term.language:
            return Literal(term.value, lang=term.language)
        dt = term.datatype.value
        # normalize=False keeps the lexical form, so that errors quote (and find) what the file says
        return Literal(term.value) if dt == _XSD_STRING else Literal(term.value, datatype=URIRef(dt), normalize=False)
    raise ReadError(f"unsupported RDF term {term}")  # RDF-star triple terms


def _line_of(text: str, needle: str) -> int | None:
    i = text.find(needle)
    return None if i < 0 else text.count("\n", 0, i) + 1


def _check_literal(t: Literal, text: str, file: str | None) -> None:
    """An ill-typed literal or a non-finite number is an error with the line."""
    bad = bool(getattr(t, "ill_typed", False))
    if not bad and t.datatype in (XSD.double, XSD.float, XSD.decimal):
        try:
            bad = not math.isfinite(float(t.toPython()))
        except (OverflowError, TypeError, ValueError):  # an integer beyond a double's range, say
            bad = True
    if bad:
        dt = str(t.datatype).replace(str(XSD), "xsd:")
        raise ReadError(f"{str(t)[:40]!r} is not a valid (finite) {dt}", Location(file=file, line=_line_of(text, f'"{t}"')),
                        "bad-literal")


def _check_terms(g: rdflib.Graph, text: str, file: str | None) -> None:
    """Malformed IRIs, ill-typed literals and non-finite numbers are errors with the line."""
    for triple in g:
        for t in triple:
            if isinstance(t, URIRef):
                if not _IRI.match(str(t)):
                    raise ReadError(f"malformed IRI <{str(t)[:80]}>", Location(file=file, line=_line_of(text, str(t))),
                                    "bad-iri")
            elif isinstance(t, Literal) and t.datatype is not None:
                _check_literal(t, text, file)


def _sec_triple(p: str, o: Any) -> bool:
    """What the SEC reader uses: sec: properties and rdf:type (RDF lists and foreign data are skipped)."""
    return p.startswith(_SEC) or p == _RDF_TYPE


_SEC = str(SEC_NS)
_RDF_TYPE = str(RDF.type)


def rdf_text_to_ntriples(text: str | bytes, rdflib_format: str, *, file: str | None = None) -> bytes:
    """RDF text checked as :func:`parse_rdf_text` does, as N-Triples bytes (for a SPARQL store).

    Turtle, N-Triples and RDF/XML go from pyoxigraph's parser to its writer
    without an rdflib graph, so large inputs stay linear and small in memory.
    """
    if rdflib_format not in _OX_READ:
        out = parse_rdf_text(text, rdflib_format, file=file).serialize(format="nt", encoding="utf-8")
        return out if isinstance(out, bytes) else out.encode("utf-8")
    import pyoxigraph as ox

    _refuse_outside_references(text, rdflib_format, file)
    raw = text.encode("utf-8") if isinstance(text, str) else text
    decoded = text if isinstance(text, str) else raw.decode("utf-8", "replace")
    triples = []
    with _quiet_rdflib():
        try:
            for quad in ox.parse(raw, format=getattr(ox.RdfFormat, _OX_READ[rdflib_format]),
                                 base_iri="https://w3id.org/sec/data/"):
                o = quad.object
                if isinstance(o, ox.Literal) and not o.language and o.datatype.value != _XSD_STRING:
                    _check_literal(_rdflib_term(o), decoded, file)
                triples.append(ox.Triple(quad.subject, quad.predicate, o))
        except SyntaxError as exc:
            raise _syntax_error(exc, rdflib_format, file) from None
    return cast(bytes, ox.serialize(triples, format=ox.RdfFormat.N_TRIPLES))


def _syntax_error(exc: SyntaxError, fmt: str, file: str | None) -> ReadError:
    msg = " ".join(str(exc).split())[:300]
    m = _OX_POSITION.search(msg)
    loc = Location(file=file, line=int(m.group(1)) if m else None,
                   column=int(m.group(2)) if m and m.group(2) else None)
    return ReadError(f"not valid {fmt} RDF: {msg}", loc, "bad-rdf")


def parse_rdf_text(text: str | bytes, rdflib_format: str, *, file: str | None = None,
                   sec_only: bool = False) -> rdflib.Graph:
    """RDF text as an rdflib graph, read without touching anything outside the text.

    Turtle, N-Triples, RDF/XML (and N3, TriG, N-Quads) are parsed by pyoxigraph
    in linear time; JSON-LD by rdflib. Syntax errors, malformed IRIs and
    ill-typed literals become a one-line :class:`ReadError` naming the file and line.
    With ``sec_only`` only the triples the SEC reader uses are kept (sec:
    properties and rdf:type), so a large RDF list costs a parse, not a graph.
    """
    _refuse_outside_references(text, rdflib_format, file)
    g = rdflib.Graph()
    raw = text.encode("utf-8") if isinstance(text, str) else text
    decoded = text if isinstance(text, str) else raw.decode("utf-8", "replace")
    with _quiet_rdflib():
        if rdflib_format in _OX_READ:
            import pyoxigraph as ox

            add = g.add
            try:
                for quad in ox.parse(raw, format=getattr(ox.RdfFormat, _OX_READ[rdflib_format]),
                                     base_iri="https://w3id.org/sec/data/"):
                    o = quad.object
                    obj = None
                    if isinstance(o, ox.Literal) and not o.language and o.datatype.value != _XSD_STRING:
                        obj = _rdflib_term(o)
                        _check_literal(obj, decoded, file)
                    if sec_only and not _sec_triple(quad.predicate.value, o):
                        continue
                    add((_rdflib_term(quad.subject), _rdflib_term(quad.predicate),
                         obj if obj is not None else _rdflib_term(o)))
            except SyntaxError as exc:
                raise _syntax_error(exc, rdflib_format, file) from None
            # pyoxigraph validates IRIs as it parses (RFC 3987)
        else:
            try:
                g.parse(data=text, format=rdflib_format)
            except Exception as exc:  # rdflib raises many unrelated exception types for bad syntax
                msg = " ".join(str(exc).split())[:300] or type(exc).__name__
                raise ReadError(f"not valid {rdflib_format} RDF: {msg}", Location(file=file), "bad-rdf") from None
            _check_terms(g, decoded, file)
    return g


def _refuse_outside_references(text: str | bytes, fmt: str, file: str | None) -> None:
    """Nothing is read from outside the file: no remote JSON-LD contexts, no XML document types.

    rdflib's JSON-LD parser would fetch a ``@context`` given as an IRI (``file:`` ones too),
    and its RDF/XML parser accepts a DOCTYPE; both are refused before rdflib sees the text.
    """
    if fmt == "xml":
        from .xmlsafe import check_no_doctype

        check_no_doctype(text.encode("utf-8") if isinstance(text, str) else text, file)
    elif fmt == "json-ld":
        from ..core.document import decode_text, parse_json

        data = parse_json(decode_text(text, file) if isinstance(text, bytes) else text, file)
        stack: list[tuple[Any, tuple[str | int, ...]]] = [(data, ())]
        while stack:
            node, path = stack.pop()
            if isinstance(node, dict):
                for key, value in node.items():
                    if key == "@import" or (key == "@context" and _names_a_remote_context(value)):
                        raise ReadError(f"JSON-LD {key} refers to a document outside the file; only inline "
                                        "contexts are read", Location(file=file, path=path + (key,)), "remote-context")
                    if key == "@type" and isinstance(value, list) and len(value) > MAX_TYPES:
                        raise ReadError(f"JSON-LD node with {len(value)} @type values, more than the {MAX_TYPES} one "
                                        "resource may have here (a SEC resource has one or two)",
                                        Location(file=file, path=path + (key,)), "too-large")
                    stack.append((value, path + (key,)))
            elif isinstance(node, list):
                stack.extend((v, path + (i,)) for i, v in enumerate(node))


#: the most ``@type`` values one JSON-LD node may list (each is a triple rdflib parses at ~0.1 ms; SEC needs two)
MAX_TYPES = 100


def _names_a_remote_context(value: Any) -> bool:
    return isinstance(value, str) or (isinstance(value, list) and any(isinstance(v, str) for v in value))


def write_rdf(sec: SEC, path: str | os.PathLike[str] | IO[str], format: str | None = None, *,
              base: str | None = None, **_: Any) -> None:
    """Write the SEC as RDF; the format comes from ``format`` or else the file extension (Turtle default).

    ``base`` sets the document IRI (``sec convert -O base=IRI``); see :func:`document_iri`.
    """
    fmt = _format_name(format, path if isinstance(path, (str, os.PathLike)) else None)
    data = dumps_rdf(sec, fmt, base=base)
    if isinstance(path, (str, os.PathLike)):
        from ..core.document import atomic_write

        atomic_write(path, data)
    else:
        path.write(data)


def read_rdf(path: str | os.PathLike[str], format: str | None = None, **_: Any) -> SEC:
    """Read a SEC written by :func:`write_rdf` (or any RDF holding one sec:EventChain)."""
    from ..core.document import read_text_file

    fmt = _format_name(format, path)
    return loads_rdf(read_text_file(path), fmt, file=str(path))


def secs_to_graph(secs: Iterable[SEC]) -> rdflib.Graph:
    """Several SECs in one graph, each under its own (content-derived) document IRI."""
    g = rdflib.Graph()
    for sec in secs:
        to_graph(sec, g)
    return g
