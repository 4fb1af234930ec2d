"""The ontology under owlready2 and HermiT: it loads, is consistent, and the reasoner infers the types.

``sec ontology check`` (tests/test_ontology_cli.py) runs HermiT on the shipped files as they are.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import pyoxigraph as ox

from sec_format.ontology import access as O

owlready2 = pytest.importorskip("owlready2")
needs_java = pytest.mark.skipif(shutil.which("java") is None, reason="HermiT needs Java")


def _load(world: "owlready2.World", tmp: Path, roles: tuple[str, ...]) -> list["owlready2.Ontology"]:
    out = []
    for role in roles:
        target = tmp / O.FILES[role]
        # the alignment imports SOMA (2.0.0), which owlready2 would download: load its own axioms
        target.write_text(O.without_imports(O.text(role)), encoding="utf-8")
        out.append(world.get_ontology(target.as_uri()).load())
    return out


def test_owlready2_loads_the_rdfxml(tmp_path: Path) -> None:
    world = owlready2.World()
    onto, _ = _load(world, tmp_path, ("owl", "individuals-owl"))
    cut = world[O.NAMESPACE + "Cut"]
    assert cut is not None and world[O.NAMESPACE + "Destroy"] in cut.is_a
    assert len(list(onto.classes())) >= 60
    assert world[O.NAMESPACE + "FlatHandShape"] is not None


def test_owlready2_round_trip_is_the_same_graph(tmp_path: Path) -> None:
    """owlready2 re-saves plain literals as xsd:string; apart from that it keeps every triple."""
    world = owlready2.World()
    (onto,) = _load(world, tmp_path, ("owl",))
    out = tmp_path / "resaved.nt"
    onto.save(file=str(out), format="ntriples")
    xsd_string = ox.NamedNode("http://www.w3.org/2001/XMLSchema#string")

    def plain(term: object) -> object:
        if isinstance(term, ox.Literal) and term.datatype == xsd_string and term.language is None:
            return ox.Literal(term.value)
        return term

    resaved = ox.Dataset(ox.Quad(q.subject, q.predicate, plain(q.object))
                         for q in ox.parse(path=str(out), format=ox.RdfFormat.N_TRIPLES))
    source = ox.Dataset(ox.parse(O.text("turtle").encode("utf-8"), format=ox.RdfFormat.TURTLE))
    assert len(resaved) == len(source)
    for d in (resaved, source):  # canonical blank-node labels: equal sets <=> isomorphic graphs
        d.canonicalize(ox.CanonicalizationAlgorithm.UNSTABLE)
    assert set(resaved) == set(source)


@needs_java
def test_hermit_infers_types_and_catches_a_contradiction(tmp_path: Path) -> None:
    world = owlready2.World()
    onto, _ = _load(world, tmp_path, ("owl", "alignment-owl"))
    ns = world.get_namespace(O.NAMESPACE)
    with onto:
        # a class that is both a separation and a release-determined action must be unsatisfiable
        bad = owlready2.types.new_class("BadMix", (ns.PutOnTop, ns.TakeDownPickAndPlace))
        owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
    # the ontology and alignment are consistent and the added class is the only unsatisfiable one
    assert set(world.inconsistent_classes()) - {owlready2.Nothing} == {bad}
    # the instantiation's type follows from its goal category
    assert ns.ReleaseDeterminedAction in ns.PutOnTop.ancestors()
    assert ns.SeparationAction in ns.UncoverPush.ancestors()


@needs_java
def test_hermit_keeps_sibling_instantiations_apart_and_tools_on_hand_tool_actions(tmp_path: Path) -> None:
    """Stir and Poke are disjoint (1.1.0); HermiT infers that a stir done with a spoon is a hand-tool action.

    Its grasp goal (goal 1) then follows from the class's ``sec:graspGoal`` annotation, a SPARQL
    look-up: since 1.4.0 no ``hasValue`` restriction (a nominal) lets HermiT infer the property value."""
    world = owlready2.World()
    onto, _ = _load(world, tmp_path, ("owl", "individuals-owl"))
    ns = world.get_namespace(O.NAMESPACE)
    with onto:
        both = owlready2.types.new_class("StirAndPoke", (ns.Stir, ns.Poke))
        three = owlready2.types.new_class("TwoTakeDowns", (ns.TakeDownOneAirPhase, ns.TakeDownTwoAirPhases))
        spoon_stir = ns.Stir("spoonStir")
        spoon_stir.usesTool = [ns.SpoonTool]
        owlready2.sync_reasoner_hermit(world, infer_property_values=True, debug=0)
    assert set(world.inconsistent_classes()) - {owlready2.Nothing} == {both, three}
    inferred = {c for k in spoon_stir.is_a if isinstance(k, owlready2.ThingClass) for c in k.ancestors()}
    assert ns.HandToolAction in inferred
    goals = {r["g"] for r in O.query("SELECT ?c ?g WHERE { ?c sec:graspGoal ?g }") if r["c"] in {c.iri for c in inferred}}
    assert goals == {O.NAMESPACE + "ToolUseGrasp"}


@needs_java
def test_prototype_module_loads_and_is_consistent_in_hermit(tmp_path: Path) -> None:
    """sec-individuals.owl (1.4.0) loads into owlready2 beside sec.owl and HermiT finds the two consistent; it
    reads the module's individuals: stating that the prototype hand is no node makes them inconsistent."""
    world = owlready2.World()
    onto, protos = _load(world, tmp_path, ("owl", "individuals-owl"))
    ns = world.get_namespace(O.NAMESPACE)
    assert len(list(ns.Prototype.instances())) == 20 and len(list(ns.Requirement.instances())) == 52
    assert ns.Node in ns.PrototypeHand.is_a and protos.base_iri.startswith(O.INDIVIDUALS_IRI)
    owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
    assert set(world.inconsistent_classes()) - {owlready2.Nothing} == set()
    with protos:
        ns.PrototypeHand.is_a.append(owlready2.Not(ns.Node))
    with pytest.raises(owlready2.OwlReadyInconsistentOntologyError):
        owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)


def test_consistency_report_without_java(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(O.OntologyError, match="needs Java"):
        O.check_consistency()
