"""A SEC document as RDF instance data of the SEC ontology, and back.

Mapping (terms of ``https://w3id.org/sec/ontology#``; ``<d>`` is the document
IRI ``https://w3id.org/sec/data/<id>/``, see :func:`document_iri`)::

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
rebuilds that document, so ``read_rdf(write_rdf(sec))`` equals ``sec``.
Data is valid under ``ontology/shapes.ttl``.
"""

from __future__ import annotations

import hashlib
import json
import os
from typing import IO, Any, Iterable, Iterator, Mapping, cast
from urllib.parse import quote

import rdflib
from rdflib import RDF, XSD, Literal, Namespace, URIRef
from rdflib.term import Identifier

from ..document import from_document, to_document
from ..errors import Location, ReadError
from ..model import SEC

__all__ = ["SEC_NS", "DATA_BASE", "FORMATS", "document_iri", "sec_to_graph", "graph_to_sec", "graphs_to_secs",
           "write_rdf", "read_rdf", "dumps_rdf", "loads_rdf"]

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
    return Literal(json.dumps(value, ensure_ascii=False, sort_keys=True, separators=(",", ":"), allow_nan=False),
                   datatype=JSON)


def document_iri(doc: Mapping[str, Any]) -> str:
    """The IRI of a document's event chain: from its ``id``, or a content hash when it has none."""
    if doc.get("id"):
        slug = quote(str(doc["id"]), safe="")
    else:
        digest = hashlib.sha256(json.dumps(doc, sort_keys=True, ensure_ascii=False).encode("utf-8")).hexdigest()
        slug = f"sha256-{digest[:16]}"
    return f"{DATA_BASE}{slug}/"


def _claimed_class(name: str) -> URIRef | None:
    """The ontology class a ``manipulation`` claim names, if it names one."""
    from .. import ontology

    for lookup in (ontology.goal_category, ontology.instantiation):  # "Break" is the category
        try:
            return URIRef(lookup(name).iri)
        except ontology.UnknownTermError:
            continue
    return None


def sec_to_graph(sec: SEC, graph: rdflib.Graph | None = None, *, base: str | None = None) -> rdflib.Graph:
    """The SEC as RDF instance data (added to ``graph`` if given)."""
    doc = to_document(sec)
    g = graph if graph is not None else rdflib.Graph()
    g.bind("sec", SEC_NS)
    d = base or document_iri(doc)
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
    add((chain, SEC_NS.eventCount, Literal(n_events, datatype=XSD.nonNegativeInteger)))

    node_iri = {}
    for i, node in enumerate(doc["nodes"]):
        n = URIRef(f"{d}node/{quote(node['id'], safe='')}")
        node_iri[node["id"]] = n
        add((chain, SEC_NS.hasNode, n))
        add((n, RDF.type, SEC_NS.Node))
        add((n, SEC_NS.nodeId, Literal(node["id"])))
        add((n, SEC_NS.nodeIndex, Literal(i, datatype=XSD.nonNegativeInteger)))
        add((n, SEC_NS.hasRole, SEC_NS[_ROLE[node["role"]]]))
        if "label" in node:
            add((n, SEC_NS.nodeLabel, Literal(node["label"])))

    events = doc.get("events") or [{} for _ in range(n_events)]
    event_iri = [URIRef(f"{d}event/{k}") for k in range(n_events)]
    for k, ev in enumerate(events):
        e = event_iri[k]
        add((chain, SEC_NS.hasKeyEvent, e))
        add((e, RDF.type, SEC_NS.KeyEvent))
        add((e, SEC_NS.eventIndex, Literal(k, datatype=XSD.nonNegativeInteger)))
        if k + 1 < n_events:
            add((e, SEC_NS.nextEvent, event_iri[k + 1]))
        extra = dict(ev)
        if extra.get("time") is not None:
            add((e, SEC_NS.time, Literal(float(extra.pop("time")), datatype=XSD.double)))
        if extra.get("frame") is not None:
            add((e, SEC_NS.frame, Literal(int(extra.pop("frame")), datatype=XSD.integer)))
        if extra.get("confidence") is not None:
            add((e, SEC_NS.confidence, Literal(float(extra.pop("confidence")), datatype=XSD.double)))
        if extra:
            add((e, SEC_NS.extra, _jsonlit(extra)))

    for i, row in enumerate(doc["rows"]):
        r = URIRef(f"{d}row/{i}")
        a, b = row["pair"]
        add((chain, SEC_NS.hasRow, r))
        add((r, RDF.type, SEC_NS.Row))
        add((r, SEC_NS.rowIndex, Literal(i, datatype=XSD.nonNegativeInteger)))
        add((r, SEC_NS.firstNode, node_iri[a]))
        add((r, SEC_NS.secondNode, node_iri[b]))
        add((r, SEC_NS.relations, Literal(row["relations"])))
        if row.get("confidence") is not None:
            add((r, SEC_NS.confidence, Literal(float(row["confidence"]), datatype=XSD.double)))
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
        add((a_iri, SEC_NS.annotationIndex, Literal(j, datatype=XSD.nonNegativeInteger)))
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
        try:
            return json.loads(str(lit))
        except ValueError:
            raise ReadError(f"{where}: invalid JSON literal {str(lit)[:40]!r}") from None
    value = lit.toPython()
    if isinstance(value, Literal):  # ill-typed lexical form
        raise ReadError(f"{where}: {str(lit)!r} is not a valid {lit.datatype}")
    return value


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
            ev.update(_py(extra, w))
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
                    pose[key] = _py(v, w)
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
                traj.update(_py(details, w))
            ann["trajectory"] = traj
        shape = _one(g, a_iri, SEC_NS.handShape, w)
        if shape is not None:
            ann["hand_shape"] = _lookup(_INV_SHAPE, shape, f"{w}: unknown hand shape {shape}")
        extra = _one(g, a_iri, SEC_NS.extra, w)
        if extra is not None:
            ann["extra"] = _py(extra, w)
        idx = _one(g, a_iri, SEC_NS.annotationIndex, w)
        anns.append((_int(idx, w) if idx is not None else len(anns), ann))
    anns.sort(key=lambda t: t[0])
    if anns:
        doc["annotations"] = [a for _, a in anns]

    manip = _one(g, chain, SEC_NS.manipulationName, where)
    if manip is not None:
        doc["manipulation"] = str(manip)
    meta = _one(g, chain, SEC_NS.extra, where)
    if meta is not None:
        doc["meta"] = _py(meta, where)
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


def dumps_rdf(sec: SEC, format: str = "turtle") -> str:
    """The SEC as RDF text in ``format`` (turtle, nt, json-ld, xml)."""
    fmt = _format_name(format)
    out = sec_to_graph(sec).serialize(format=FORMATS[fmt])
    return out if isinstance(out, str) else out.decode("utf-8")


def loads_rdf(text: str | bytes, format: str = "turtle", *, file: str | None = None) -> SEC:
    """A SEC from RDF text; syntax errors become a one-line :class:`ReadError`."""
    fmt = _format_name(format)
    g = parse_rdf_text(text, FORMATS[fmt], file=file)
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


def parse_rdf_text(text: str | bytes, rdflib_format: str, *, file: str | None = None) -> rdflib.Graph:
    """RDF text in an rdflib format as a graph, read without touching anything outside the text.

    Syntax errors become a one-line :class:`ReadError` naming the file.
    """
    _refuse_outside_references(text, rdflib_format, file)
    g = rdflib.Graph()
    try:
        g.parse(data=text, format=rdflib_format)
    except Exception as exc:  # rdflib raises many unrelated exception types for bad syntax
        msg = " ".join(str(exc).split())[:300] or type(exc).__name__
        raise ReadError(f"not valid {rdflib_format} RDF: {msg}", Location(file=file), "bad-rdf") from None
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


def write_rdf(sec: SEC, path: str | os.PathLike[str] | IO[str], format: str | None = None, **_: Any) -> None:
    """Write the SEC as RDF; the format comes from ``format`` or else the file extension (Turtle default)."""
    fmt = _format_name(format, path if isinstance(path, (str, os.PathLike)) else None)
    data = dumps_rdf(sec, fmt)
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
    """Several SECs in one graph (each under its own document IRI)."""
    g = rdflib.Graph()
    for sec in secs:
        sec_to_graph(sec, g)
    return g
