"""The ontology as a release (issue 11): DL profile, term report, query engines, the paper's text,
uncertainty, contradictions in instance data, per-document IRIs; and the RDF reader and writers
on hostile or extreme values (issue 10, points 6, 10, 15, 16)."""

from __future__ import annotations

import logging
import math
import shutil
from pathlib import Path

import pytest
import rdflib
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st
from rdflib import RDF, Literal, URIRef

from sec_format.ontology import access as O
from sec_format.ontology import checks as C
from sec_format.converters.rdf import (SEC_NS, document_iri, dumps_rdf, graphs_to_secs, loads_rdf, secs_to_graph,
                                       to_graph)
from sec_format.core.document import from_document, to_document
from sec_format.core.errors import ReadError
from sec_format.core.model import SEC

JAVA = shutil.which("java") is not None and shutil.which("javac") is not None
MAVEN_OR_CACHE = shutil.which("mvn") is not None or any((C.owlapi_home() / "lib").glob("owlapi-distribution-*.jar"))


# ------------------------------------------------------------------ the field's checks
@pytest.mark.skipif(not (JAVA and MAVEN_OR_CACHE), reason="needs a JDK and Maven (or the cached OWL API)")
def test_owl_api_dl_profile_has_no_violations() -> None:
    report = C.profile_check(alignment=True)
    assert report.axioms > 2000
    assert report.violations == (), report.violations[:5]


def test_term_report_has_no_errors() -> None:
    entries = C.term_report()
    assert [e for e in entries if e.level == "ERROR"] == []


def test_term_report_finds_what_it_looks_for() -> None:
    g = O.graph()
    g.remove((SEC_NS.Stir, URIRef("http://www.w3.org/2000/01/rdf-schema#isDefinedBy"), None))
    g.add((SEC_NS.Poke, URIRef("http://www.w3.org/2000/01/rdf-schema#label"), Literal("stir", lang="en")))
    rules = {(e.rule, e.subject.rsplit("#", 1)[1]) for e in C.term_report(g)}
    assert ("missing_isDefinedBy", "Stir") in rules
    assert ("duplicate_label", "Stir") in rules and ("multiple_labels", "Poke") in rules


def test_named_queries_agree_between_pyoxigraph_and_rdflib() -> None:
    stir = SEC.from_rows({"H,1": "NTN"}, nodes={"H": "hand", "1": "object"}, id="s", manipulation="Stir")
    assert C.compare_query_engines([to_graph(stir)]) == {}


def test_query_and_export_keep_the_ontologys_literals() -> None:
    """DATATYPE() sees what sec.ttl says, and the exported N-Triples are the source's triples."""
    g = O.graph()
    q = "SELECT (COUNT(*) AS ?n) WHERE { ?s sec:eventCount ?c FILTER (DATATYPE(?c) = xsd:integer) }"
    ours = O.query(q)[0]["n"]
    theirs = int(next(iter(g.query(q, initNs=O._PREFIXES)))[0])
    assert ours == theirs == 20
    from sec_format.commands.ontology import _export_text

    exported = rdflib.Graph().parse(data=_export_text("nt", False), format="nt")
    def ground(graph: rdflib.Graph) -> set[tuple[object, ...]]:
        return {t for t in graph if not any(isinstance(x, rdflib.BNode) for x in t)}

    assert len(exported) == len(g) and ground(exported) == ground(g)  # same literals, datatypes included


def test_cli_check_json() -> None:
    from sec_format.commands.ontology import ontology

    res = CliRunner().invoke(ontology, ["check", "--only", "report", "--format", "json"])
    assert res.exit_code == 0, res.output
    import json

    data = json.loads(res.output)
    assert data["ok"] and data["checks"]["report"]["errors"] == 0


# ------------------------------------------------------------------ the paper's text
def test_table_two_numbering_follows_the_text() -> None:
    insts = O.instantiations()
    assert [i.index for i in insts] == list(range(1, 27))
    construct = {i.table_entry for i in insts if i.goal_category == "Construct"}
    assert construct == {23, 24}  # "entries 23, 24 in Table II" (Fig. 3)
    assert O.instantiation("PushTogether").table_entry == 24  # "pushing two objects together ... entry 24"
    release = {i.table_entry for i in insts if i.type == "ReleaseDeterminedAction"}
    assert release == {23, 24, 25, 26}  # "the last set of actions (23-26)"
    assert all(i.table_entry < 23 for i in insts if i.type != "ReleaseDeterminedAction")


def test_grasp_goals_tools_and_containers() -> None:
    assert O.instantiation("Stir").grasp_goal is None and O.instantiation("SquashSqueeze").grasp_goal is None
    # an annotation link since 1.4.0 (before, a hasValue restriction: a nominal)
    assert O.query("ASK { sec:HandToolAction sec:graspGoal sec:ToolUseGrasp }") == [{"result": True}]
    for inst in O.instantiations():
        assert not inst.tools or inst.type == "HandOnlyAction", inst.name  # primary tools only on type 1
    assert "pliers" not in O.tools() and "tongs" not in O.tools()
    assert O.query("ASK { sec:TongsTool owl:deprecated true }") == [{"result": True}]
    assert {i.name for i in O.instantiations() if i.requires_container} == {"Stir", "Scoop"}
    subs = O.query("SELECT ?c WHERE { ?c rdfs:subClassOf sec:TakeDown ; sec:taxonomyLevel sec:SubcategoryLevel }")
    assert len(subs) == 3


def test_uncertainty_is_on_axioms_not_classes() -> None:
    assert O.query("SELECT ?c WHERE { ?c a owl:Class ; sec:uncertain ?u }") == []
    assert O.instantiation("UncoverPush").uncertain and not O.instantiation("Stir").uncertain
    lay = {(r.anchor, r.kind): r.uncertain for r in O.requirements("Lay")}
    assert lay == {("first_touch", "pose"): True, ("continuous_contact", "trajectory"): True}
    assert O.instantiation("Knead").uncertain_tools == ("rolling pin",)


def test_uncertain_requirements_warn_with_their_own_code() -> None:
    from sec_format import iter_errors

    lay = SEC.from_rows({"H,1": "NTN"}, nodes={"H": "hand", "1": "object"}, id="lay", manipulation="Lay")
    diags = [d for d in iter_errors(lay) if d.code.startswith("claim")]
    assert {d.code for d in diags} == {"claim-uncertain-requirement"}
    assert all(d.severity.name == "WARNING" for d in diags)
    stir = SEC.from_rows({"H,1": "NTN"}, nodes={"H": "hand", "1": "object"}, id="stir", manipulation="Stir")
    assert "claim-missing-annotation" in {d.code for d in iter_errors(stir)}


def test_sibling_instantiations_are_disjoint() -> None:
    rows = O.query("""ASK { ?d a owl:AllDisjointClasses ; owl:members ?l .
                            ?l rdf:rest*/rdf:first sec:Stir . ?l rdf:rest*/rdf:first sec:Poke }""")
    assert rows == [{"result": True}]


# ------------------------------------------------------------------ instance data
STIR = SEC.from_rows({"H,1": "NTN", "1,G": "TTT"}, nodes={"H": "hand", "1": "object", "G": "background"},
                     id="stir-01", manipulation="Stir")


def test_iris_are_distinct_per_document_and_base_is_an_option() -> None:
    other = SEC.from_rows({"H,1": "NTTN"}, nodes={"H": "hand", "1": "object"}, id="stir-01")
    assert document_iri(to_document(STIR)) != document_iri(to_document(other))
    assert document_iri(to_document(STIR)) == document_iri(to_document(STIR))
    g = secs_to_graph([STIR, other])
    assert sorted(s.n_events for s in graphs_to_secs(g)) == [3, 4]
    g2 = to_graph(STIR, base="https://example.org/run/7")
    assert (URIRef("https://example.org/run/7/"), RDF.type, SEC_NS.EventChain) in g2
    with pytest.raises(ValueError, match="not an absolute IRI"):
        to_graph(STIR, base="not an iri")


def test_contradicting_data_is_refused() -> None:
    base = "https://example.org/c/"
    g = to_graph(STIR, base=base)
    g.set((URIRef(f"{base}row/0/1"), SEC_NS.relation, SEC_NS.NotTouching))
    with pytest.raises(ReadError, match="cell at key event 1 says N"):
        loads_rdf(g.serialize(format="nt"), "nt")
    g = to_graph(STIR, base=base)
    g.set((URIRef(base), SEC_NS.claimedManipulation, SEC_NS.SpoonTool))
    with pytest.raises(ReadError, match="no manipulation class"):
        loads_rdf(g.serialize(format="nt"), "nt")
    g = to_graph(STIR, base=base)
    g.set((URIRef(base), SEC_NS.claimedManipulation, SEC_NS.Cut))
    with pytest.raises(ReadError, match="manipulationName says 'Stir'"):
        loads_rdf(g.serialize(format="nt"), "nt")


def test_shacl_catches_the_contradictions() -> None:
    pyshacl = pytest.importorskip("pyshacl")
    base = "https://example.org/c/"
    g = to_graph(STIR, base=base)
    g.set((URIRef(f"{base}row/0/1"), SEC_NS.relation, SEC_NS.NotTouching))
    g.set((URIRef(base), SEC_NS.claimedManipulation, SEC_NS.SpoonTool))
    shapes = rdflib.Graph().parse(data=O.text("shapes"), format="turtle")
    ok, _, text = pyshacl.validate(g, shacl_graph=shapes, advanced=True)
    assert not ok
    assert "the cell at key event 1 says N" in str(text) and "no manipulation class" in str(text)


# ------------------------------------------------------------------ hostile RDF (issue 10)
def test_ill_typed_literals_are_errors_with_the_line(caplog: pytest.LogCaptureFixture,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    text = to_graph(STIR, base="https://example.org/b/").serialize(format="nt")
    for bad in ('"four"^^<http://www.w3.org/2001/XMLSchema#integer>', '"1e999"^^<http://www.w3.org/2001/XMLSchema#double>'):
        lines = sorted(text.splitlines())
        i = next(n for n, ln in enumerate(lines) if "#eventIndex>" in ln)
        lines[i] = lines[i].rsplit(" ", 2)[0] + f" {bad} ."
        with caplog.at_level(logging.DEBUG), pytest.raises(ReadError) as info:
            loads_rdf("\n".join(lines) + "\n", "nt", file="bad.nt")
        assert info.value.location.line == i + 1 and info.value.diagnostics[0].code == "bad-literal"
        assert not [r for r in caplog.records if "Failed to convert" in r.getMessage()]
    assert "Traceback" not in capsys.readouterr().err


def test_malformed_iris_are_errors(tmp_path: Path) -> None:
    from sec_format.commands.ontology import query

    bad = tmp_path / "bad.nt"
    bad.write_text('<https://a/x> <https://b/p> "1" .\n<https://a/x y> <https://b/p> "1" .\n', encoding="utf-8")
    with pytest.raises(ReadError) as info:
        loads_rdf(bad.read_text(), "nt", file=str(bad))
    assert info.value.location.line == 2
    res = CliRunner().invoke(query, ["-d", str(bad), "SELECT * WHERE { ?s ?p ?o }"])
    assert res.exit_code == 2 and "internal error" not in res.output and "bad.nt:2" in res.output


def test_long_malformed_line_and_large_list_are_linear() -> None:
    """Both used to take tens of seconds (bench/bench_rdf.py measures them); here they must just work."""
    long_line = "<https://a/x> <https://b/p> \"" + "x" * 2_000_000 + "\n"
    with pytest.raises(ReadError, match="not valid nt"):
        loads_rdf(long_line, "nt")
    items = " ".join(f'"{i}"' for i in range(20_000))
    g = rdflib.Graph()
    from sec_format.converters.rdf import parse_rdf_text

    g = parse_rdf_text(f"<https://a/x> <https://b/p> ( {items} ) .\n", "turtle")
    assert len(g) == 40_001


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(st.integers(-10**15, 10**15), st.floats(allow_nan=False, allow_infinity=False, width=64)),
                min_size=2, max_size=4),
       st.sampled_from(["turtle", "nt", "json-ld", "xml"]))
def test_numbers_round_trip_exactly(times: list[float], fmt: str) -> None:
    n = len(times)
    sec = from_document({"format": "sec", "version": "1.0", "id": "t",
                         "nodes": [{"id": "H", "role": "hand"}, {"id": "1", "role": "object"}],
                         "events": [{"time": t} for t in times], "rows": [{"pair": ["H", "1"], "relations": "N" * n}]})
    back = to_document(loads_rdf(dumps_rdf(sec, fmt), fmt))["events"]
    for got, want in zip(back, times):
        assert type(got["time"]) is type(want) and (got["time"] == want or (math.isnan(want)))


@pytest.mark.parametrize("fmt", ["turtle", "nt", "json-ld"])
def test_writers_output_is_readable_by_their_readers(fmt: str) -> None:
    # node ids may not hold control characters (schema rule, bad-id); labels and the document id may
    sec = from_document({"format": "sec", "version": "1.0", "id": "c\u0007d",
                         "nodes": [{"id": "h<[31m> \"x\"", "role": "hand", "label": "\u001b[31mred"},
                                   {"id": "o", "role": "object", "label": "a\x00\r\nb\t\u009b"}],
                         "rows": [{"pair": ["h<[31m> \"x\"", "o"], "relations": "NTN"}]})
    assert loads_rdf(dumps_rdf(sec, fmt), fmt) == sec
    with pytest.raises(ValueError, match="RDF/XML cannot hold"):
        dumps_rdf(sec, "xml")


def test_data_written_by_1_0_still_reads() -> None:
    """1.0 wrote JSON values as rdf:JSON and counts as xsd:nonNegativeInteger; both still read."""
    from rdflib import XSD

    sec = from_document({"format": "sec", "version": "1.0", "id": "old",
                         "nodes": [{"id": "H", "role": "hand"}, {"id": "1", "role": "object"}],
                         "events": [{"time": 0.5, "camera": "left"}, {"time": 1.5}, {"time": 2.5}],
                         "rows": [{"pair": ["H", "1"], "relations": "NTN"}], "meta": {"k": [1, 2]}})
    g = to_graph(sec, base="https://example.org/old/")
    old = rdflib.Graph()
    for s_, p_, o_ in g:
        if p_ in (SEC_NS.extra, SEC_NS.position, SEC_NS.orientation, SEC_NS.trajectoryDetails):
            o_ = Literal(str(o_), datatype=RDF.JSON)
        elif isinstance(o_, Literal) and o_.datatype == XSD.integer and p_ != SEC_NS.frame:
            o_ = Literal(str(o_), datatype=XSD.nonNegativeInteger)
        old.add((s_, p_, o_))
    assert loads_rdf(old.serialize(format="nt"), "nt") == sec
