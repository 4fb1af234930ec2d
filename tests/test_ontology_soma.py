"""The alignment with the real SOMA (issue 23 item 5): imports, catalog, the local copy, placement, timing.

The local copy (ontology/imports/soma/, in the repository, not in the wheel) is found
through ontology/catalog-v001.xml; tests that need it skip without it, tests that need
Java, Maven or owlready2 skip without those. Classifying SOMA with HermiT takes minutes:
that test runs with --runslow (bench/bench_soma.py measures it alternating, several rounds).
"""

from __future__ import annotations

import json
import shutil
import statistics
from pathlib import Path

import pytest
import rdflib
from click.testing import CliRunner
from rdflib import OWL, RDF, RDFS, URIRef

from sec_format.commands.ontology import ontology
from sec_format.ontology import access as O
from sec_format.ontology import checks as C

SOMA_NS = "http://www.ease-crc.org/ont/SOMA.owl#"
DUL_NS = "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#"
SOMA_DIR = C.find_soma()
needs_soma = pytest.mark.skipif(SOMA_DIR is None, reason="SOMA's local copy (ontology/imports/soma/) is absent")
JAVA = shutil.which("java") is not None and shutil.which("javac") is not None
MAVEN_OR_CACHE = shutil.which("mvn") is not None or any((C.reasoners_home() / "lib").glob("org.semanticweb.hermit-*"))
needs_reasoners = pytest.mark.skipif(not (JAVA and MAVEN_OR_CACHE), reason="needs a JDK and Maven (or the cache)")


def _soma_graph() -> rdflib.Graph:
    assert SOMA_DIR is not None
    g = rdflib.Graph()
    g.parse(SOMA_DIR / "SOMA.owl", format="xml")
    g.parse(SOMA_DIR / "DUL.owl", format="xml")
    return g


def _alignment() -> rdflib.Graph:
    return rdflib.Graph().parse(data=O.text("alignment"), format="turtle")


def test_catalog_resolves_every_import_of_the_alignment() -> None:
    """catalog-v001.xml names each IRI the alignment (and SOMA) imports; sec's resolves to the shipped sec.owl."""
    targets = C.catalog_targets()
    imports = {str(o) for o in _alignment().objects(URIRef(O.ALIGNMENT_IRI), OWL.imports)}
    assert imports == {C.SOMA_IRI, O.ONTOLOGY_IRI}
    assert imports | {C.DUL_IRI, O.VERSION_IRI} <= set(targets)
    assert targets[O.ONTOLOGY_IRI] == Path(str(O.path("owl"))).resolve()
    assert targets[C.SOMA_IRI].name == "SOMA.owl" and targets[C.DUL_IRI].name == "DUL.owl"


def test_the_module_the_alignment_imports_has_no_nominals_and_no_abox() -> None:
    """sec.ttl (1.4.0), which the alignment imports, holds no object hasValue, no oneOf and no individual: SOMA has
    nominals, so HermiT carries every individual into each class test. The individuals (tools, hand shapes...,
    requirements, prototypes) are in sec-individuals.ttl, which imports sec.ttl and which the alignment does not
    import (ontology/README.md, "Classification time")."""
    sec = rdflib.Graph().parse(data=O.text("turtle"), format="turtle")
    assert not list(sec.triples((None, OWL.oneOf, None)))
    assert [(s, o) for s, o in sec.subject_objects(OWL.hasValue) if not isinstance(o, rdflib.Literal)] == []
    assert not list(sec.subjects(RDF.type, OWL.NamedIndividual))
    assert not list(sec.subjects(RDF.type, OWL.AllDifferent))
    classes = set(sec.subjects(RDF.type, OWL.Class))
    asserted = {o for s, o in sec.subject_objects(RDF.type) if o in classes}  # class assertions
    foaf = rdflib.Namespace("http://xmlns.com/foaf/0.1/")
    assert asserted == {foaf.Organization, foaf.Person}  # only the header's creator nodes (annotation values)
    ns = rdflib.Namespace(O.NAMESPACE)
    for prop in (ns.typicalTool, ns.typicalHandShape, ns.graspGoal, ns.hasRequirement, ns.releaseKind):
        assert (prop, RDF.type, OWL.AnnotationProperty) in sec and (prop, RDF.type, OWL.ObjectProperty) not in sec
    individuals = rdflib.Graph().parse(data=O.text("individuals"), format="turtle")
    assert set(individuals.objects(URIRef(O.INDIVIDUALS_IRI), OWL.imports)) == {URIRef(O.ONTOLOGY_IRI)}
    assert len(set(individuals.subjects(RDF.type, ns.Requirement))) == 52
    assert len(set(individuals.subjects(RDF.type, ns.Prototype))) == 20
    assert len(set(individuals.subjects(RDF.type, ns.PrimaryTool))) == 34
    assert URIRef(O.INDIVIDUALS_IRI) not in set(_alignment().objects(URIRef(O.ALIGNMENT_IRI), OWL.imports))
    # every individual a class of sec.ttl links to is declared in the individuals module
    declared = set(individuals.subjects(RDF.type, OWL.NamedIndividual))
    for prop in (ns.typicalTool, ns.typicalHandShape, ns.graspGoal, ns.hasRequirement, ns.releaseKind,
                 ns.taxonomyLevel):
        assert set(sec.objects(None, prop)) <= declared, prop
    assert C.catalog_targets()[O.INDIVIDUALS_IRI] == Path(str(O.path("individuals-owl"))).resolve()


@needs_soma
def test_local_copy_is_somas_published_form_with_its_licence() -> None:
    assert SOMA_DIR is not None
    g = _soma_graph()
    assert set(g.objects(URIRef(C.SOMA_IRI), OWL.imports)) == {URIRef(C.DUL_IRI)}
    assert (URIRef(C.DUL_IRI), RDF.type, OWL.Ontology) in g
    assert "GNU LESSER GENERAL PUBLIC LICENSE" in (SOMA_DIR / "LICENSE").read_text(encoding="utf-8")
    assert "GNU GENERAL PUBLIC LICENSE" in (SOMA_DIR / "COPYING.GPL-3").read_text(encoding="utf-8")
    readme = (SOMA_DIR / "README.md").read_text(encoding="utf-8")
    assert "5d27187e587a7b91e82361e3c52b05eb5d933dd3" in readme and "No axiom was added" in readme


@needs_soma
def test_every_soma_term_the_alignment_uses_is_in_soma_with_that_type() -> None:
    soma, a = _soma_graph(), _alignment()
    used = {(s, o) for s, o in a.subject_objects(RDF.type) if str(s).startswith((SOMA_NS, DUL_NS))}
    assert len(used) >= 12
    missing = sorted(f"{s} {o}" for s, o in used if (s, RDF.type, o) not in soma)
    assert missing == []


@needs_soma
def test_the_alignment_asserts_no_superclass_of_a_soma_term_that_soma_lacks() -> None:
    """1.x put Cutting and Pushing directly under dul:Task; SOMA has ModifyingPhysicalObject and Actuating."""
    soma, a = _soma_graph(), _alignment()
    extra = sorted(f"{s} {o}" for s, o in a.subject_objects(RDFS.subClassOf)
                   if str(s).startswith((SOMA_NS, DUL_NS)) and (s, RDFS.subClassOf, o) not in soma)
    assert extra == []
    # and what the alignment's targets are in SOMA: the branches the issue names
    parent = {str(s).rsplit("#", 1)[1]: {str(o).rsplit("#", 1)[-1] for o in soma.objects(s, RDFS.subClassOf)
                                         if isinstance(o, URIRef)}
              for s in (URIRef(SOMA_NS + n) for n in ("Cutting", "Pushing", "Pulling", "PushingDown", "Stirring"))}
    assert parent == {"Cutting": {"ModifyingPhysicalObject"}, "Pushing": {"Actuating"}, "Pulling": {"Actuating"},
                      "PushingDown": {"Pushing"}, "Stirring": {"Mixing"}}


@needs_soma
def test_owlready2_loads_sec_and_the_alignment_with_soma_offline() -> None:
    owlready2 = pytest.importorskip("owlready2")
    world = owlready2.World()
    dul, soma, sec, alignment = O.load_with_soma(world, SOMA_DIR)
    assert set(alignment.imported_ontologies) == {soma, sec} and soma.imported_ontologies == [dul]
    ns, s = world.get_namespace(O.NAMESPACE), world.get_namespace(SOMA_NS)
    assert s.ModifyingPhysicalObject in s.Cutting.ancestors() and s.Actuating in s.PushingDown.ancestors()
    assert any(getattr(r, "value", None) is s.Cutting for r in ns.Cut.is_a)
    assert world[DUL_NS + "Action"] in ns.Stir.ancestors()


def test_check_consistency_does_not_follow_the_alignments_imports() -> None:
    """owlready2 would download SOMA; the reasoner check loads sec + the alignment's own axioms."""
    assert "<owl:imports" in O.text("alignment-owl")
    assert "<owl:imports" not in O.without_imports(O.text("alignment-owl"))
    assert len(rdflib.Graph().parse(data=O.without_imports(O.text("alignment-owl")), format="xml")) == \
        len(_alignment()) - 2


@needs_soma
@needs_reasoners
@pytest.mark.parametrize("reasoner", ["elk", pytest.param("hermit", marks=pytest.mark.slow)])
def test_classifying_soma_with_sec_stays_within_the_ratio(reasoner: str) -> None:
    """ELK: seconds, in the default suite. HermiT: minutes per run on SOMA (--runslow).

    The timing itself is not asserted (the machines are shared): the check runs both sides, alternating, with
    the same reasoner, sec adds no unsatisfiable class, and the ratio it reports is the median of its rounds.
    """
    rounds = 3 if reasoner == "elk" else 2
    t = C.soma_classification(reasoner=reasoner, rounds=rounds)
    assert t.consistent and t.unsatisfiable_with_sec == t.unsatisfiable_soma
    assert len(t.soma) == len(t.with_sec) == rounds and min(t.soma) > 0 and min(t.with_sec) > 0
    assert t.ratio_median == pytest.approx(statistics.median(t.ratios)) and t.ratio_min <= t.ratio_median
    assert t.sec_files == ("sec.owl", "soma-alignment.owl")  # the individuals module is not what the alignment imports


def test_check_names_a_soma_folder_without_soma(tmp_path: Path) -> None:
    res = CliRunner().invoke(ontology, ["check", "--only", "soma", "--soma", str(tmp_path)])
    assert res.exit_code == 2, res.output
    assert f"n/a  soma: could not run: {tmp_path}: no SOMA.owl and no DUL.owl there" in res.output
    assert "Traceback" not in res.output


def test_check_skips_soma_when_absent_and_not_asked(monkeypatch: pytest.MonkeyPatch) -> None:
    """The default run says SOMA is absent and still exits 0; asking for the soma check then exits 2."""
    monkeypatch.setattr(C, "find_soma", lambda directory=None: None)
    monkeypatch.setattr(O, "check_consistency", lambda alignment=True: O.ConsistencyReport(True, (), "consistent"))
    monkeypatch.setattr(C, "profile_check", lambda alignment=True: C.ProfileReport((), 3000))
    monkeypatch.setattr(C, "compare_query_engines", lambda: {})
    res = CliRunner().invoke(ontology, ["check"])
    assert res.exit_code == 0, res.output
    assert "skip SOMA classification: skipped, SOMA is not present" in res.output
    res = CliRunner().invoke(ontology, ["check", "--only", "soma"])
    assert res.exit_code == 2 and "SOMA is not present" in res.output


def test_check_reports_the_ratio(monkeypatch: pytest.MonkeyPatch) -> None:
    slow = C.SomaTiming("elk", (2.0, 2.2), (4.0, 4.4), True, 1, 1, "/somewhere")
    monkeypatch.setattr(C, "soma_classification", lambda *a, **k: slow)
    res = CliRunner().invoke(ontology, ["check", "--only", "soma", "--soma", "/somewhere"])
    assert res.exit_code == 1 and "FAIL SOMA classification (elk): with sec 2.00x SOMA alone (limit 1.5x" in res.output
    fast = C.SomaTiming("elk", (2.0, 2.2), (2.1, 2.3), True, 1, 1, "/somewhere",
                        sec_files=("sec.owl", "soma-alignment.owl"))
    monkeypatch.setattr(C, "soma_classification", lambda *a, **k: fast)
    res = CliRunner().invoke(ontology, ["check", "--only", "soma"])
    assert res.exit_code == 0 and "s CPU; sec side: sec.owl + soma-alignment.owl)" in res.output, res.output
    res = CliRunner().invoke(ontology, ["check", "--only", "soma", "--format", "json"])
    soma = json.loads(res.output)["checks"]["soma"]
    assert res.exit_code == 0 and soma["ok"] and soma["ratio_median"] == pytest.approx(2.2 / 2.1, abs=1e-3)
    assert soma["with_sec_files"] == ["sec.owl", "soma-alignment.owl"]
