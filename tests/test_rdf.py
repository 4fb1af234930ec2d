"""SEC documents as RDF instance data: lossless round trips, SHACL validity, clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest
import rdflib
from rdflib import RDF, Literal, URIRef

from sec_format.ontology import access as O
from sec_format.converters.rdf import (
    SEC_NS,
    document_iri,
    dumps_rdf,
    graph_to_sec,
    graphs_to_secs,
    loads_rdf,
    read_rdf,
    sec_to_graph,
    secs_to_graph,
    write_rdf,
)
from sec_format.core.document import from_document, to_document
from sec_format.core.errors import ReadError
from sec_format.core.model import SEC

pyshacl = pytest.importorskip("pyshacl")

STIR = {
    "format": "sec", "version": "1.0", "id": "stir-01", "label": "stirring tea",
    "nodes": [
        {"id": "hand", "role": "hand"},
        {"id": "spoon", "role": "tool", "label": "spoon"},
        {"id": "cup", "role": "object"},
        {"id": "table", "role": "background"},
    ],
    "events": [{"time": 0.0}, {"time": 1.25, "frame": 30, "camera": "left"}, {"time": 4.8, "confidence": 0.5}],
    "rows": [
        {"pair": ["hand", "cup"], "relations": "NTN"},
        {"pair": ["cup", "table"], "relations": "TTT", "confidence": 0.75},
    ],
    "annotations": [
        {"event": 1, "node": "hand",
         "pose": {"position": [0, 0, 0.1], "orientation": [0, 0, 0, 1], "frame": "cup"},
         "trajectory": {"pattern": "circular", "dynamic": False, "velocity": 0.3, "start": [0, 0, 0.2]},
         "hand_shape": "point"},
        {"event": 2, "pair": ["cup", "hand"], "pose": {}, "extra": {"note": ["a", 1]}},
    ],
    "manipulation": "Stir",
    "meta": {"source": "test", "nested": {"k": [1, 2.5]}},
}


@pytest.fixture(scope="module")
def stir() -> SEC:
    return from_document(STIR)


@pytest.fixture(scope="module")
def shapes() -> rdflib.Graph:
    return rdflib.Graph().parse(data=O.text("shapes"), format="turtle")


def _manipulation_classes() -> rdflib.Graph:
    """The part of the ontology the shapes read (the manipulation classes); the whole one also adds its
    prototypes as event chains to validate, which makes pyshacl slow."""
    g = rdflib.Graph()
    level = URIRef(O.NAMESPACE + "taxonomyLevel")
    owl_class = URIRef("http://www.w3.org/2002/07/owl#Class")
    g.add((URIRef(O.ONTOLOGY_IRI), RDF.type, URIRef("http://www.w3.org/2002/07/owl#Ontology")))
    for c, lvl in O.graph().subject_objects(level):
        g.add((c, RDF.type, owl_class))
        g.add((c, level, lvl))
    return g


def _conforms(data: rdflib.Graph, shapes: rdflib.Graph, ontology: bool = True) -> tuple[bool, str]:
    if ontology:  # the manipulation classes a claim may name, in the data graph (shapes.ttl says so)
        data = data + _manipulation_classes()
    ok, _, text = pyshacl.validate(data, shacl_graph=shapes, advanced=True, allow_warnings=False)
    return bool(ok), str(text)


@pytest.mark.parametrize("fmt", ["turtle", "nt", "json-ld", "xml"])
def test_round_trip_is_lossless(stir: SEC, fmt: str) -> None:
    back = loads_rdf(dumps_rdf(stir, fmt), fmt)
    assert back == stir
    assert to_document(back) == to_document(stir)


def test_round_trip_of_the_fundamental_secs(data_dir: Path) -> None:
    from sec_format.core.document import load

    files = sorted((data_dir / "fundamental").glob("*.json"))
    assert files
    for f in files:
        sec = load(f)
        assert graph_to_sec(sec_to_graph(sec)) == sec, f.name


def test_files_by_extension(stir: SEC, tmp_path: Path) -> None:
    for ext in (".ttl", ".nt", ".jsonld"):
        target = tmp_path / f"stir{ext}"
        write_rdf(stir, target)
        assert read_rdf(target) == stir
    # the registry passes the format explicitly and writes to a temporary name
    odd = tmp_path / "tmp-name"
    write_rdf(stir, odd, format="nt")
    assert odd.read_text().startswith("<")
    assert read_rdf(odd, format="nt") == stir


def test_instance_data_is_linked_to_the_ontology(stir: SEC) -> None:
    g = sec_to_graph(stir)
    chain = URIRef(document_iri(to_document(stir)))
    assert str(chain).startswith("https://w3id.org/sec/data/sha256-") and str(chain).endswith("/stir-01/")
    assert (chain, RDF.type, SEC_NS.EventChain) in g
    assert (chain, SEC_NS.claimedManipulation, SEC_NS.Stir) in g
    brk = sec_to_graph(SEC.from_rows({"H,1": "NTN"}, nodes={"H": "hand", "1": "object"}, id="b", manipulation="Break"),
                       base="https://example.org/b/")
    assert (URIRef("https://example.org/b/"), SEC_NS.claimedManipulation, SEC_NS.Break) in brk
    hand = URIRef(f"{chain}node/hand")
    assert (hand, SEC_NS.hasRole, SEC_NS.HandRole) in g
    # ordered key events and one cell per row and event
    assert (URIRef(f"{chain}event/0"), SEC_NS.nextEvent, URIRef(f"{chain}event/1")) in g
    assert (URIRef(f"{chain}row/0/1"), SEC_NS.relation, SEC_NS.Touching) in g
    assert len(list(g.subjects(RDF.type, SEC_NS.Cell))) == 6
    # every class and property used is declared in the ontology
    onto = O.graph()
    used = {p for p in g.predicates() if str(p).startswith(O.NAMESPACE)}
    used |= {o for o in g.objects(None, RDF.type) if str(o).startswith(O.NAMESPACE)}
    assert all(next(onto.triples((t, RDF.type, None)), None) is not None for t in used), used


def test_query_sees_the_data(stir: SEC) -> None:
    rows = O.query("""SELECT ?shape ?anchor WHERE {
        ?a a sec:Annotation ; sec:handShape ?shape ; sec:atEvent/sec:eventIndex ?anchor }""",
                   data=[sec_to_graph(stir)], labels=True)
    assert rows == [{"shape": "point", "anchor": 1}]


def test_exported_data_passes_shacl(stir: SEC, shapes: rdflib.Graph, data_dir: Path) -> None:
    from sec_format.core.document import load

    graph = secs_to_graph([stir] + [load(f) for f in sorted((data_dir / "fundamental").glob("*.json"))])
    ok, report = _conforms(graph, shapes)
    assert ok, report


def test_shacl_catches_broken_data(stir: SEC, shapes: rdflib.Graph) -> None:
    chain = "https://example.org/stir/"
    g = sec_to_graph(stir, base=chain)
    g.set((URIRef(f"{chain}row/0"), SEC_NS.relations, Literal("NTXN")))  # bad letter and wrong length
    g.remove((URIRef(f"{chain}node/cup"), SEC_NS.hasRole, None))  # a node without role
    g.add((URIRef(f"{chain}annotation/0"), SEC_NS.handShape, SEC_NS.Touching))  # second, wrong hand shape
    ok, report = _conforms(g, shapes)
    assert not ok
    assert "over A, N and T" in report
    assert "one letter per key event" in report
    assert "exactly one role" in report
    assert "eight of Table IV" in report


def test_shacl_accepts_the_ontologys_prototypes(shapes: rdflib.Graph) -> None:
    ok, report = _conforms(O.graph(), shapes, ontology=False)  # the data is the ontology
    assert ok, report


def test_documents_without_id_get_a_stable_iri() -> None:
    sec = SEC.from_rows({"H,1": "NTN"}, nodes={"H": "hand", "1": "object"})
    a, b = dumps_rdf(sec, "nt"), dumps_rdf(sec, "nt")
    assert a == b and "https://w3id.org/sec/data/sha256-" in a
    assert loads_rdf(a, "nt") == sec


def test_several_chains(stir: SEC) -> None:
    other = SEC.from_rows({"H,1": "NTN"}, nodes={"H": "hand", "1": "object"}, id="poke")
    g = secs_to_graph([stir, other])
    assert {s.id for s in graphs_to_secs(g)} == {"stir-01", "poke"}
    with pytest.raises(ReadError, match="found 2"):
        graph_to_sec(g)


def test_unreadable_rdf_is_a_read_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.ttl"
    bad.write_text("@prefix sec: <https://w3id.org/sec/ontology#> .\nsec:x sec:y ", encoding="utf-8")
    with pytest.raises(ReadError) as info:
        read_rdf(bad)
    assert "not valid turtle RDF" in str(info.value) and str(bad) in str(info.value)
    assert "\n" not in str(info.value)
    empty = tmp_path / "empty.ttl"
    empty.write_text("", encoding="utf-8")
    with pytest.raises(ReadError, match="found 0"):
        read_rdf(empty)
    missing_id = sec_to_graph(SEC.from_rows({"H,1": "NTN"}, nodes={"H": "hand", "1": "object"}, id="x"),
                              base="https://example.org/x/")
    missing_id.remove((URIRef("https://example.org/x/node/H"), SEC_NS.nodeId, None))
    with pytest.raises(ReadError, match="has no secmo:nodeId"):
        graph_to_sec(missing_id)


@pytest.mark.parametrize("name,fmt", [("remote-context.jsonld", "json-ld"), ("nested-remote-context.jsonld", "json-ld"),
                                      ("doctype.rdf", "xml")])
def test_nothing_is_read_from_outside_the_file(data_dir: Path, name: str, fmt: str,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """Remote JSON-LD contexts and XML document types are refused before rdflib could fetch anything."""
    import urllib.request

    from sec_format.converters.rdf import read_rdf
    from sec_format.core.errors import ReadError

    def no_network(*a: object, **k: object) -> None:
        raise AssertionError("the reader tried to open a URL")

    monkeypatch.setattr(urllib.request, "urlopen", no_network)
    with pytest.raises(ReadError) as info:
        read_rdf(data_dir / "rdf" / name, fmt)
    assert info.value.diagnostics[0].code in ("remote-context", "xml-doctype")
    assert info.value.diagnostics[0].location.file.endswith(name)
