"""Files other tools read as we mean them (issue 23, items 3, 4, 6 and 7).

Real files through the real tools: pySHACL and Jena SHACL on the shipped shapes alone, rdflib and
pyoxigraph on the typed literals, Jena's RDF/XML writer into ``sec convert``, the ontology's
release metadata and the paper's statements as the ontology and the ``claim`` rule give them.
"""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys
from datetime import date
from pathlib import Path
from typing import Any

import pyoxigraph as ox
import pytest
import rdflib
from rdflib import OWL, RDF, RDFS, XSD, Literal, URIRef

from sec_format.converters.rdf import SEC_NS, dumps_rdf, loads_rdf, to_graph
from sec_format.core.document import load
from sec_format.ontology import access as O
from sec_format.ontology.checks import IAO_DEFINITION, term_report

pyshacl = pytest.importorskip("pyshacl")

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
ONTOLOGY = ROOT / "ontology"
SHAPES = ONTOLOGY / "shapes.ttl"
SEC = [sys.executable, "-m", "sec_format.cli"]
#: real documents: the fundamental SECs, claims with annotations, poses and trajectories
DOCUMENTS = sorted(DATA.glob("fundamental/*.json")) + [
    DATA / "recognition" / f for f in ("stir-claim-ok.json", "put-on-top-claim-ok.json", "squash-deform-only.json",
                                       "destroy-pieces.json", "rearrange-dynamic.json")] + [DATA / "graphml" / "stir.json"]


def run(*args: str, stdin: bytes | None = None) -> subprocess.CompletedProcess[bytes]:
    return subprocess.run([*SEC, *args], capture_output=True, input=stdin, timeout=600,
                          stdin=None if stdin is not None else subprocess.DEVNULL)


def _shacl(data: rdflib.Graph | str) -> tuple[bool, str]:
    """pySHACL with the shipped shapes and nothing else (no ontology, no inference)."""
    shapes = rdflib.Graph().parse(SHAPES)
    conforms, _, text = pyshacl.validate(data, shacl_graph=shapes, inference="none", advanced=True)
    return bool(conforms), str(text)


# ------------------------------------------------------------------ item 3: one typing contract
def _ranges() -> dict[URIRef, set[URIRef]]:
    """Each data property of the ontology with the datatypes its rdfs:range admits (a union's members)."""
    g = O.graph()
    out: dict[URIRef, set[URIRef]] = {}
    for prop in g.subjects(RDF.type, OWL.DatatypeProperty):
        for rng in g.objects(prop, RDFS.range):
            members = set()
            for union in g.objects(rng, OWL.unionOf):
                members |= set(rdflib.collection.Collection(g, union))
            out.setdefault(URIRef(prop), set()).update(members or {rng})
    return out


def _shape_datatypes() -> dict[URIRef, set[URIRef]]:
    """Each path of shapes.ttl with the datatypes its property shapes demand (sh:datatype, also inside sh:or)."""
    g = rdflib.Graph().parse(SHAPES)
    sh = rdflib.Namespace("http://www.w3.org/ns/shacl#")
    out: dict[URIRef, set[URIRef]] = {}
    for ps, path in g.subject_objects(sh.path):
        types = set(g.objects(ps, sh.datatype))
        for alts in g.objects(ps, sh["or"]):
            types |= {t for alt in rdflib.collection.Collection(g, alts) for t in g.objects(alt, sh.datatype)}
        if types:
            out.setdefault(URIRef(path), set()).update(types)
    return out


def test_ranges_shapes_and_writer_agree_on_one_datatype_per_property() -> None:
    ranges, shapes = _ranges(), _shape_datatypes()
    for prop, types in shapes.items():
        assert prop in ranges, f"shapes.ttl types {prop}, which the ontology does not declare"
        assert types == ranges[prop], f"{prop}: the shapes demand {types}, the ontology's range says {ranges[prop]}"
    written: dict[URIRef, set[URIRef]] = {}
    for path in DOCUMENTS:
        for _, p, o in to_graph(load(path)):
            if isinstance(o, Literal):
                written.setdefault(URIRef(p), set()).add(o.datatype or XSD.string)
    assert {SEC_NS.eventCount, SEC_NS.nodeIndex, SEC_NS.eventIndex, SEC_NS.rowIndex, SEC_NS.time} <= set(written)
    for prop, types in written.items():
        assert types <= ranges[prop], f"the writer types {prop} as {types}, the range is {ranges[prop]}"


def _typed_as_the_ontology_says(sec: Any) -> rdflib.Graph:
    """What a producer following the ontology writes: each literal typed with its property's rdfs:range."""
    ranges = _ranges()
    out = rdflib.Graph()
    for s, p, o in to_graph(sec):
        if isinstance(o, Literal) and len(ranges.get(URIRef(p), ())) == 1:
            (dt,) = ranges[URIRef(p)]
            o = Literal(str(o), datatype=None if dt == XSD.string else dt)
        out.add((s, p, o))
    return out


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.stem)
def test_a_file_typed_as_the_ontology_says_is_valid_everywhere(path: Path, tmp_path: Path) -> None:
    sec = load(path)
    g = _typed_as_the_ontology_says(sec)
    assert any(o.datatype == XSD.integer for o in g.objects(None, SEC_NS.eventCount))
    conforms, text = _shacl(g)
    assert conforms, text
    data = tmp_path / f"{path.stem}.nt"
    data.write_text(g.serialize(format="nt"), encoding="utf-8")
    r = run("validate", str(data))
    assert r.returncode == run("validate", str(path)).returncode and r.returncode in (0, 1), r.stderr.decode()
    assert b"bad-literal" not in r.stderr and b"error: expected" not in r.stderr
    assert loads_rdf(data.read_text(encoding="utf-8"), "nt") == sec
    # the store keeps the literals as typed (pyoxigraph rewrites derived integer types to xsd:integer)
    store = ox.Store()
    store.load(data.read_bytes(), ox.RdfFormat.N_TRIPLES)
    stored = {(q.predicate.value, q.object.datatype.value) for q in store if isinstance(q.object, ox.Literal)}
    assert stored == {(str(p), str(o.datatype or XSD.string)) for _, p, o in g if isinstance(o, Literal)}


@pytest.mark.parametrize("path", DOCUMENTS, ids=lambda p: p.stem)
def test_shapes_validate_converted_files_on_their_own(path: Path, tmp_path: Path) -> None:
    out = tmp_path / f"{path.stem}.ttl"
    assert run("convert", str(path), str(out)).returncode == 0
    conforms, text = _shacl(str(out))
    assert conforms, text


def test_shapes_alone_still_refuse_a_claim_of_no_manipulation_class(tmp_path: Path) -> None:
    g = to_graph(load(DATA / "recognition" / "stir-claim-ok.json"))
    chain = next(g.subjects(RDF.type, SEC_NS.EventChain))
    for bad in (SEC_NS.Stirring, SEC_NS.Node):
        g.set((chain, SEC_NS.claimedManipulation, bad))
        conforms, text = _shacl(g)
        assert not conforms and "names no manipulation class" in text


def test_shapes_list_exactly_the_manipulation_classes() -> None:
    g = rdflib.Graph().parse(SHAPES)
    sh = rdflib.Namespace("http://www.w3.org/ns/shacl#")
    (shape,) = g.subjects(sh.path, SEC_NS.claimedManipulation)
    listed = set(rdflib.collection.Collection(g, g.value(shape, sh["in"])))
    classes = {URIRef(r["c"]) for r in O.query("SELECT ?c WHERE { ?c a owl:Class ; sec:taxonomyLevel ?l }")}
    assert listed == classes


def _jena() -> tuple[str, str]:
    spec = importlib.util.spec_from_file_location("sec_bench_fuseki", ROOT / "bench" / "_fuseki.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    try:
        return mod._java(), mod.classpath()
    except mod.Unavailable as exc:
        pytest.skip(f"no Jena: {exc}")


def _jena_run(*args: str) -> str:
    java, cp = _jena()
    r = subprocess.run([java, "-cp", cp, str(DATA / "interop" / "JenaInterop.java"), *args], capture_output=True,
                       text=True, timeout=600, stdin=subprocess.DEVNULL)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def test_jena_shacl_validates_with_the_shapes_alone(tmp_path: Path) -> None:
    good, bad = tmp_path / "good.ttl", tmp_path / "bad.ttl"
    assert run("convert", str(DATA / "recognition" / "stir-claim-ok.json"), str(good)).returncode == 0
    bad.write_text(good.read_text(encoding="utf-8").replace("Stir ", "Stirring "), encoding="utf-8")
    assert _jena_run("shacl", str(SHAPES), str(good)).split() == ["conforms"]
    assert "names no manipulation class" in _jena_run("shacl", str(SHAPES), str(bad))


# ------------------------------------------------------------------ item 4: RDF/XML instance data
@pytest.mark.parametrize("ext", [".rdf", ".owl"])
def test_rdfxml_instance_data_converts_both_ways(ext: str, tmp_path: Path) -> None:
    src = DATA / "graphml" / "stir.json"
    out, back = tmp_path / f"stir{ext}", tmp_path / "back.json"
    r = run("convert", str(src), str(out))
    assert r.returncode == 0, r.stderr.decode()
    assert out.read_bytes().lstrip().startswith(b"<?xml") and b"<rdf:RDF" in out.read_bytes()
    r = run("convert", str(out), str(back))
    assert r.returncode == 0, r.stderr.decode()
    assert load(back) == load(src)
    r = run("validate", "--structure-only", "-", stdin=out.read_bytes())  # recognised on standard input too
    assert r.returncode == 0 and b"valid" in r.stdout, r.stderr.decode()


def test_rdfxml_written_by_jena_is_read(tmp_path: Path) -> None:
    src = DATA / "recognition" / "stir-claim-ok.json"
    ttl, rdf = tmp_path / "in.ttl", tmp_path / "jena.rdf"
    ttl.write_text(dumps_rdf(load(src)), encoding="utf-8")
    _jena_run("rdfxml", str(ttl), str(rdf))
    assert b"<rdf:RDF" in rdf.read_bytes()
    r = run("convert", str(rdf), str(tmp_path / "back.json"))
    assert r.returncode == 0, r.stderr.decode()
    assert load(tmp_path / "back.json") == load(src)


def test_rdfxml_with_a_doctype_is_refused_before_parsing(tmp_path: Path) -> None:
    r = run("convert", str(DATA / "rdf" / "doctype.rdf"), str(tmp_path / "x.json"))
    err = r.stderr.decode()
    assert r.returncode == 2 and err.startswith(f"{DATA / 'rdf' / 'doctype.rdf'}:2: error: ") and "[xml-doctype]" in err
    assert not (tmp_path / "x.json").exists()


# ------------------------------------------------------------------ item 6: fidelity to the paper
def test_every_type_1_action_has_a_primary_tool() -> None:
    """'for all of the above Type 1 actions primary tools exist' (section III-C)."""
    hand_only = [i for i in O.instantiations() if i.type == "HandOnlyAction"]
    assert len(hand_only) == 14 and all(i.tools for i in hand_only), [i.name for i in hand_only if not i.tools]
    assert O.instantiation("Lay").uncertain_tools == O.instantiation("Lay").tools == ("spatula",)


def _requirements(name: str) -> set[tuple[str, str]]:
    return {(r.anchor, r.kind) for r in O.instantiation(name).requirements}


def test_chop_needs_the_trajectory_during_its_repetitive_contact() -> None:
    """'continuity is due to continuous (or repetitive [e.g., chopping]) contact ... trajectory and pose information will be needed'."""
    chop = [r for r in O.instantiation("Chop").requirements if r.anchor == "continuous_contact"]
    assert [(r.kind, r.patterns) for r in chop] == [("trajectory", ("repetitive",))]
    r = run("validate", str(DATA / "recognition" / "chop-claim-linear-contact.json"))
    assert r.returncode == 0 and b"Chop expects a repetitive trajectory during contact" in r.stderr, r.stderr.decode()
    assert b"[claim-pattern]" in r.stderr


@pytest.mark.parametrize("name", ["PushPull", "Knead", "SquashSqueeze"])
def test_pose_at_first_touch(name: str) -> None:
    """'the pose between hand (or tool) and object has to be known at the moment when it touches the object'."""
    assert ("first_touch", "pose") in _requirements(name)


def test_a_push_without_the_pose_at_touch_is_refused() -> None:
    r = run("validate", str(DATA / "recognition" / "push-claim-no-pose.json"))
    assert r.returncode == 1, r.stderr.decode()
    assert b"PushPull requires a pose at the first touch (key event 1)" in r.stderr
    assert b"[claim-missing-annotation]" in r.stderr


@pytest.mark.parametrize("name", ["squash-deform-only", "scratch-deform-only"])
def test_a_squash_or_scratch_that_only_deforms_is_accepted(name: str) -> None:
    """Table II: these 'CAN LEAD TO A NEW GRAPH NODE ... OR ... THE EXISTING OBJECT IS JUST DEFORMED'."""
    path = DATA / "recognition" / f"{name}.json"
    r = run("validate", str(path))
    assert r.returncode == 0, r.stderr.decode()
    assert b"claim-" not in r.stderr
    # the graph is Rearrange's, and the claim is still checked: without its pose the squash is refused
    doc = json.loads(path.read_text(encoding="utf-8"))
    doc["manipulation"] = "Cut"
    r = run("validate", "-", stdin=json.dumps(doc).encode())
    assert r.returncode == 1 and b"[claim-mismatch]" in r.stderr
    if name.startswith("squash"):
        del doc["annotations"][0]["pose"]
        doc["manipulation"] = "Squash / Squeeze"
        r = run("validate", "-", stdin=json.dumps(doc).encode())
        assert r.returncode == 1 and b"requires a pose at the first touch" in r.stderr, r.stderr.decode()


def test_grasp_goal_2_reads_as_the_paper() -> None:
    """'(e.g., grasp and rip, or grasp and turn)'."""
    definition = str(O.graph().value(SEC_NS.SeparationGrasp, URIRef("http://www.w3.org/2004/02/skos/core#definition")))
    assert "grasp and rip, or grasp and turn" in definition and "lift off" not in definition


# ------------------------------------------------------------------ item 7: release metadata
def test_release_metadata() -> None:
    g = O.graph()
    onto = URIRef(O.ONTOLOGY_IRI)
    assert g.value(onto, OWL.versionIRI) == URIRef(f"{O.ONTOLOGY_IRI}/1.4.0") and O.VERSION == "1.4.0"
    assert g.value(onto, OWL.priorVersion) == URIRef(f"{O.ONTOLOGY_IRI}/1.3.0")
    dcterms = rdflib.Namespace("http://purl.org/dc/terms/")
    created, modified = g.value(onto, dcterms.created), g.value(onto, dcterms.modified)
    assert created.datatype == XSD.date and modified.datatype == XSD.date
    assert isinstance(created.toPython(), date) and created.toPython() <= modified.toPython()


def test_robot_report_finds_nothing() -> None:
    """ROBOT's missing_definition reads IAO:0000115, missing_obsolete_label the labels of deprecated terms."""
    assert term_report() == []
    g = O.graph()
    for tool in ("PliersTool", "TongsTool"):
        assert g.value(SEC_NS[tool], OWL.deprecated).toPython() is True
        assert str(g.value(SEC_NS[tool], RDFS.label)).startswith("obsolete ")
    assert len(set(g.subjects(URIRef(IAO_DEFINITION), None))) > 250
    # the checker sees what ROBOT would: drop the IAO definitions and every term is reported
    stripped = rdflib.Graph()
    for t in g.triples((None, None, None)):
        if t[1] != URIRef(IAO_DEFINITION):
            stripped.add(t)
    assert {e.rule for e in term_report(stripped)} == {"missing_definition"}


def test_one_prefix_everywhere(tmp_path: Path) -> None:
    """The preferred prefix secmo is the one every shipped and written file binds."""
    g = O.graph()
    vann = rdflib.Namespace("http://purl.org/vocab/vann/")
    assert str(g.value(URIRef(O.ONTOLOGY_IRI), vann.preferredNamespacePrefix)) == "secmo"
    files = [*ONTOLOGY.glob("*.ttl"), *ONTOLOGY.glob("queries/*.rq")]
    for f in files:
        text = f.read_text(encoding="utf-8")
        assert re.search(r"(?im)^\s*@?prefix\s+secmo:\s*<https://w3id\.org/sec/ontology#>", text), f
        assert not re.search(r"(?<![\w.#:-])sec:\w", text), f
    for f in ONTOLOGY.glob("*.owl"):
        text = f.read_text(encoding="utf-8")
        assert 'xmlns:secmo="https://w3id.org/sec/ontology#"' in text and "xmlns:sec=" not in text, f
    sec = load(DATA / "recognition" / "stir-claim-ok.json")
    for fmt in ("turtle", "xml"):
        text = dumps_rdf(sec, fmt)
        assert "secmo:" in text and not re.search(r"(?<![\w.#:-])sec:\w", text), fmt
