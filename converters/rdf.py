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
as a :class:`~sec_format.errors.ReadError` naming the file and, where it can,
the line. Data is valid under ``ontology/shapes.ttl``.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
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

from ..document import from_document, to_document
from ..errors import Location, ReadError
from ..model import SEC

__all__ = ["SEC_NS", "DATA_BASE", "FORMATS", "document_iri", "to_graph", "sec_to_graph", "secs_to_graph",
           "graph_to_sec", "graphs_to_secs", "write_rdf", "read_rdf", "dumps_rdf", "loads_rdf", "parse_rdf_text",
           "rdf_text_to_ntriples"]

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


def _jsonlit(value: Any) -> Literal:
    """JSON text as an ``xsd:string`` literal (OWL 2 DL has no rdf:JSON datatype)."""
    return Literal(json.dumps(value, ensure_ascii=False, sort_keys=True, separators=(",", ":"), allow_nan=False))


def _number(value: Any) -> Literal:
    """A JSON number as ``xsd:integer`` (whole numbers) or ``xsd:double`` written with ``repr`` (exact)."""
    if isinstance(value, int) and not isinstance(value, bool):
        return Literal(str(value), datatype=XSD.integer)
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"{value!r} is not a finite number; RDF data of the SEC ontology holds finite numbers only")
    return Literal(repr(x), datatype=XSD.double)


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
    from .. import ontology

    for lookup in (ontology.goal_category, ontology.instantiation):  # "Break" is the category
        try:
            return URIRef(lookup(name).iri)
        except ontology.UnknownTermError:
            continue
    return None


def to_graph(sec: SEC, graph: rdflib.Graph | None = None, *, base: str | None = None) -> rdflib.Graph:
    """The SEC as RDF instance data under its document IRI (added to ``graph`` if given).

    ``base`` sets the document IRI (see :func:`document_iri`); by default it is
    derived from the document's id and content, so many documents can share
    one graph or store without their nodes, events and rows colliding.
    """
    doc = to_document(sec)
    g = graph if graph is not None else rdflib.Graph()
    g.bind("sec", SEC_NS)
    d = document_iri(doc, base)
    chain = URIRef(d)
    g.bind("doc", Namespace(d))
    add = g.add
    add((chain, RDF.type, SEC_NS.EventChain))
    for key, prop in (("id", SEC_NS.chainId), ("label", SEC_NS.chainLabel)):
        if key in doc:
            add((chain, prop, Literal(doc[key])))
    if "manipulation" in doc:
        add((chain, SEC_NS.manipulationName, Literal(doc["manipulation"])))
        cls = _claimed_class(doc["manipulation"])
        if cls is not None:
            add((chain, SEC_NS.claimedManipulation, cls))
    if doc.get("meta"):
        add((chain, SEC_NS.extra, _jsonlit(doc["meta"])))
    n_events = sec.n_events
    add((chain, SEC_NS.eventCount, Literal(n_events, datatype=XSD.integer)))

    node_iri = {}
    for i, node in enumerate(doc["nodes"]):
        n = URIRef(f"{d}node/{quote(node['id'], safe='')}")
        node_iri[node["id"]] = n
        add((chain, SEC_NS.hasNode, n))
        add((n, RDF.type, SEC_NS.Node))
        add((n, SEC_NS.nodeId, Literal(node["id"])))
        add((n, SEC_NS.nodeIndex, Literal(i, datatype=XSD.integer)))
        add((n, SEC_NS.hasRole, SEC_NS[_ROLE[node["role"]]]))
        if "label" in node:
            add((n, SEC_NS.nodeLabel, Literal(node["label"])))

    events = doc.get("events") or [{} for _ in range(n_events)]
    event_iri = [URIRef(f"{d}event/{k}") for k in range(n_events)]
    for k, ev in enumerate(events):
        e = event_iri[k]
        add((chain, SEC_NS.hasKeyEvent, e))
        add((e, RDF.type, SEC_NS.KeyEvent))
        add((e, SEC_NS.eventIndex, Literal(k, datatype=XSD.integer)))
        if k + 1 < n_events:
            add((e, SEC_NS.nextEvent, event_iri[k + 1]))
        extra = dict(ev)
        if extra.get("time") is not None:
            add((e, SEC_NS.time, _number(extra.pop("time"))))
        if extra.get("frame") is not None:
            add((e, SEC_NS.frame, Literal(str(int(extra.pop("frame"))), datatype=XSD.integer)))
        if extra.get("confidence") is not None:
            add((e, SEC_NS.confidence, _number(extra.pop("confidence"))))
        if extra:
            add((e, SEC_NS.extra, _jsonlit(extra)))
    return _rest_of_graph(g, sec, doc, d, chain, node_iri, event_iri)


#: the old name of :func:`to_graph`
sec_to_graph = to_graph


def _rest_of_graph(g: rdflib.Graph, sec: SEC, doc: dict[str, Any], d: str, chain: URIRef,
                   node_iri: dict[str, URIRef], event_iri: list[URIRef]) -> rdflib.Graph:
    """Rows, cells and annotations of :func:`to_graph`."""
    add = g.add

    for i, row in enumerate(doc["rows"]):
        r = URIRef(f"{d}row/{i}")
        a, b = row["pair"]
        add((chain, SEC_NS.hasRow, r))
        add((r, RDF.type, SEC_NS.Row))
        add((r, SEC_NS.rowIndex, Literal(i, datatype=XSD.integer)))
        add((r, SEC_NS.firstNode, node_iri[a]))
        add((r, SEC_NS.secondNode, node_iri[b]))
        add((r, SEC_NS.relations, Literal(row["relations"])))
        if row.get("confidence") is not None:
            add((r, SEC_NS.confidence, _number(row["confidence"])))
        for k, letter in enumerate(row["relations"]):
            c = URIRef(f"{d}row/{i}/{k}")
            add((r, SEC_NS.hasCell, c))
            add((c, RDF.type, SEC_NS.Cell))
            add((c, SEC_NS.atEvent, event_iri[k]))
            add((c, SEC_NS.relation, SEC_NS[_REL[letter]]))

    for j, ann in enumerate(doc.get("annotations", [])):
        a_iri = URIRef(f"{d}annotation/{j}")
        add((chain, SEC_NS.hasAnnotation, a_iri))
        add((a_iri, RDF.type, SEC_NS.Annotation))
        add((a_iri, SEC_NS.annotationIndex, Literal(j, datatype=XSD.integer)))
        add((a_iri, SEC_NS.atEvent, event_iri[ann["event"]]))
        if "node" in ann:
            add((a_iri, SEC_NS.aboutNode, node_iri[ann["node"]]))
        if "pair" in ann:
            for x in ann["pair"]:
                add((a_iri, SEC_NS.aboutNode, node_iri[x]))
            add((a_iri, SEC_NS.annotatedPair, Literal(",".join(ann["pair"]))))
        if "hand_shape" in ann:
            shape = ann["hand_shape"]
            if shape not in _SHAPES:
                raise ValueError(f"annotation {j}: hand shape {shape!r} is not one of {', '.join(_SHAPES)}")
            add((a_iri, SEC_NS.handShape, SEC_NS[f"{shape.capitalize()}HandShape"]))
        if "pose" in ann:
            p = URIRef(f"{d}annotation/{j}/pose")
            pose = ann["pose"]
            add((a_iri, SEC_NS.hasPose, p))
            add((p, RDF.type, SEC_NS.PoseDescriptor))
            for key, prop in (("position", SEC_NS.position), ("orientation", SEC_NS.orientation)):
                if key in pose:
                    add((p, prop, _jsonlit(pose[key])))
            if "frame" in pose:
                add((p, SEC_NS.poseFrame, node_iri[pose["frame"]]))
        if "trajectory" in ann:
            t = URIRef(f"{d}annotation/{j}/trajectory")
            traj = dict(ann["trajectory"])
            add((a_iri, SEC_NS.hasTrajectory, t))
            add((t, RDF.type, SEC_NS.TrajectoryDescriptor))
            if "pattern" in traj:
                pattern = traj.pop("pattern")
                if pattern not in _PATTERNS:
                    raise ValueError(f"annotation {j}: trajectory pattern {pattern!r} is not one of {', '.join(_PATTERNS)}")
                add((t, SEC_NS.trajectoryPattern, SEC_NS[f"{pattern.capitalize()}Pattern"]))
            if "dynamic" in traj:
                add((t, SEC_NS.dynamic, Literal(bool(traj.pop("dynamic")))))
            if traj:
                add((t, SEC_NS.trajectoryDetails, _jsonlit(traj)))
        if ann.get("extra"):
            add((a_iri, SEC_NS.extra, _jsonlit(ann["extra"])))
    return g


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
    from ..jsonsafe import decode_json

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
    from .. import ontology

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
    from .. import ontology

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
        prefixes = {p_: str(ns) for p_, ns in g.namespaces() if p_ in ("sec", "doc", "xsd")} if fmt == "turtle" else None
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
        from ..document import decode_text, parse_json

        data = parse_json(decode_text(text, file) if isinstance(text, bytes) else text, file)
        stack = [data]
        while stack:
            node = stack.pop()
            if isinstance(node, dict):
                for key, value in node.items():
                    if key == "@import" or (key == "@context" and _names_a_remote_context(value)):
                        raise ReadError(f"JSON-LD {key} refers to a document outside the file; only inline "
                                        "contexts are read", Location(file=file), "remote-context")
                    stack.append(value)
            elif isinstance(node, list):
                stack.extend(node)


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
        from ..document import atomic_write

        atomic_write(path, data)
    else:
        path.write(data)


def read_rdf(path: str | os.PathLike[str], format: str | None = None, **_: Any) -> SEC:
    """Read a SEC written by :func:`write_rdf` (or any RDF holding one sec:EventChain)."""
    from ..document import read_text_file

    fmt = _format_name(format, path)
    return loads_rdf(read_text_file(path), fmt, file=str(path))


def secs_to_graph(secs: Iterable[SEC]) -> rdflib.Graph:
    """Several SECs in one graph, each under its own (content-derived) document IRI."""
    g = rdflib.Graph()
    for sec in secs:
        to_graph(sec, g)
    return g
