"""The ontology as data: structure, labels, accessors, named queries and prototypes (SPEC sections 3-5)."""

from __future__ import annotations


import pytest
import rdflib
from rdflib import OWL, RDF, RDFS, URIRef
from rdflib.compare import isomorphic

from sec_format.ontology import access as O
from sec_format.core.model import SEC

SEC_NS = rdflib.Namespace(O.NAMESPACE)
SKOS = rdflib.Namespace("http://www.w3.org/2004/02/skos/core#")
DCT = rdflib.Namespace("http://purl.org/dc/terms/")

# SPEC section 4: instantiation -> (type number, goal letter)
TABLE = {
    "HitFlick": (1, "r"), "Poke": (1, "r"), "Chop": (1, "d"), "BoreRubRotate": (1, "r"), "Lay": (1, "r"),
    "PushPull": (1, "r"), "Stir": (1, "r"), "Knead": (1, "r"), "Lever": (1, "r"), "Cut": (1, "d"),
    "Scratch": (1, "d"), "SquashSqueeze": (1, "d"), "Draw": (1, "d"), "Scoop": (1, "r"),
    "BreakOff": (2, "b"), "UncoverPickAndPlace": (2, "b"), "UncoverPush": (2, "b"),
    "TakeDownPickAndPlace": (2, "t"), "PushDown": (2, "t"),
    "PutOnTop": (3, "c"), "PutInside": (3, "c"), "PushOnTop": (3, "c"), "PushTogether": (3, "c"),
    "PushFromXToY": (3, "c"), "PutOver": (3, "h"), "PushOver": (3, "h"),
}
TYPE_LABEL = {1: "hand-only action", 2: "separation action", 3: "release-determined action"}
GOAL_LABEL = {"r": "rearrange", "d": "destroy", "b": "break", "t": "take down", "h": "hide", "c": "construct"}
GOAL_NAME = {"r": "Rearrange", "d": "Destroy", "b": "Break", "t": "TakeDown", "h": "Hide", "c": "Construct"}


@pytest.fixture(scope="module")
def g() -> rdflib.Graph:
    return O.graph()


# ------------------------------------------------------------------ publishing
def test_header(g: rdflib.Graph) -> None:
    onto = URIRef(O.ONTOLOGY_IRI)
    assert (onto, RDF.type, OWL.Ontology) in g
    assert g.value(onto, OWL.versionIRI) == URIRef(O.VERSION_IRI)
    assert str(g.value(onto, OWL.versionInfo)) == O.VERSION
    for prop in (DCT.title, DCT.description, DCT.license, DCT.creator):
        assert g.value(onto, prop) is not None, prop


def _terms(graph: rdflib.Graph, namespace: str) -> set[URIRef]:
    kinds = (OWL.Class, OWL.ObjectProperty, OWL.DatatypeProperty, OWL.AnnotationProperty, OWL.NamedIndividual)
    return {s for k in kinds for s in graph.subjects(RDF.type, k)
            if isinstance(s, URIRef) and str(s).startswith(namespace)}


def test_every_term_has_label_and_definition(g: rdflib.Graph) -> None:
    terms = _terms(g, O.NAMESPACE)
    assert len(terms) > 200
    missing = sorted(str(t) for t in terms
                     if g.value(t, RDFS.label) is None or g.value(t, SKOS.definition) is None)
    assert missing == []


def test_alignment_imports_soma_and_sec_and_only_declares_their_terms() -> None:
    """2.0.0: SOMA's tree comes from SOMA (owl:imports), not from local stubs that flattened it."""
    a = rdflib.Graph().parse(data=O.text("alignment"), format="turtle")
    header = URIRef(O.ALIGNMENT_IRI)
    assert set(a.objects(header, OWL.imports)) == {URIRef("http://www.ease-crc.org/ont/SOMA.owl"),
                                                    URIRef(O.ONTOLOGY_IRI)}
    terms = _terms(a, "http://www.ease-crc.org/ont/SOMA.owl#") | _terms(a, "http://www.ontologydesignpatterns.org/")
    assert {t.split("#")[-1] for t in terms} >= {"Cutting", "Stirring", "ContactState", "Action", "executesTask"}
    # every triple about a SOMA or DUL term is its declaration: no superclass, label or definition of our own
    about = {(p, o) for t in terms for p, o in a.predicate_objects(URIRef(t))}
    assert {p for p, _ in about} == {RDF.type}, sorted({str(p) for p, _ in about})


def test_turtle_and_rdfxml_are_the_same_graph() -> None:
    import pyoxigraph as ox

    for src, dst in (("turtle", "owl"), ("alignment", "alignment-owl")):
        ttl = ox.Dataset(ox.parse(O.text(src).encode("utf-8"), format=ox.RdfFormat.TURTLE))
        xml = ox.Dataset(ox.parse(O.text(dst).encode("utf-8"), format=ox.RdfFormat.RDF_XML))
        assert len(ttl) == len(xml)
        for d in (ttl, xml):  # canonical blank-node labels: equal sets <=> isomorphic graphs
            d.canonicalize(ox.CanonicalizationAlgorithm.UNSTABLE)
        assert set(ttl) == set(xml), f"{dst} differs from {src}: run python -m sec_format.ontology.build"
        # rdflib reads the RDF/XML to the same number of triples
        assert len(rdflib.Graph().parse(data=O.text(dst), format="xml")) == len(ttl)


def test_rdflib_isomorphism_of_the_alignment() -> None:
    ttl = rdflib.Graph().parse(data=O.text("alignment"), format="turtle")
    xml = rdflib.Graph().parse(data=O.text("alignment-owl"), format="xml")
    assert isomorphic(ttl, xml)


def test_generated_files_are_up_to_date() -> None:
    from sec_format.ontology.build import out_of_date

    assert out_of_date() == []


def test_pyoxigraph_and_rdflib_load_the_same_triples(g: rdflib.Graph) -> None:
    assert len(O.store()) == len(g)


# ------------------------------------------------------------------ the tree
def test_types_are_pairwise_disjoint(g: rdflib.Graph) -> None:
    types = {SEC_NS.HandOnlyAction, SEC_NS.SeparationAction, SEC_NS.ReleaseDeterminedAction}
    found = False
    for axiom in g.subjects(RDF.type, OWL.AllDisjointClasses):
        members = set(rdflib.collection.Collection(g, g.value(axiom, OWL.members)))
        found |= members == types
    assert found


def test_instantiations_match_the_table() -> None:
    insts = O.instantiations()
    assert [i.name for i in insts] == list(TABLE)
    for inst in insts:
        number, letter = TABLE[inst.name]
        assert inst.type == {1: "HandOnlyAction", 2: "SeparationAction", 3: "ReleaseDeterminedAction"}[number]
        assert inst.goal_category == GOAL_NAME[letter], inst.name
        assert inst.label and inst.definition and inst.hand_shapes


def test_named_query_instantiations() -> None:
    rows = O.run_named("instantiations")
    assert len(rows) == 26
    assert len({r["instantiation"] for r in rows}) == 26  # one type and one goal category each
    by_label = {i.label: i.name for i in O.instantiations()}
    for r in rows:
        number, letter = TABLE[by_label[r["instantiation"]]]
        assert r["type"] == TYPE_LABEL[number]
        assert r["goal_category"] == GOAL_LABEL[letter]


def test_time_inverses_are_exactly_the_two_pairs() -> None:
    rows = O.run_named("time-inverses")
    assert {frozenset((r["a"], r["b"])) for r in rows} == {frozenset(("construct", "take down")),
                                                          frozenset(("hide", "break"))}
    assert len(rows) == 2
    assert O.time_inverse("Construct") == "TakeDown" and O.time_inverse("take down") == "Construct"
    assert O.time_inverse("hide") == "Break" and O.time_inverse("b") == "Hide"
    assert O.time_inverse("Rearrange") is None


def test_topological_equivalences() -> None:
    rows = O.run_named("topological-equivalences")
    assert {frozenset((r["a"], r["b"])) for r in rows} == {frozenset(("break", "take down")),
                                                          frozenset(("hide", "construct"))}
    assert O.topological_equivalent("Construct") == "Hide"


def test_goal_categories() -> None:
    cats = O.goal_categories()
    assert [c.letter for c in cats] == ["r", "d", "b", "t", "h", "c"]
    assert sum(len(c.instantiations) for c in cats) == 26
    assert O.goal_category("c").name == "Construct"


def test_hand_shapes_and_tools() -> None:
    assert sorted(O.hand_shapes()) == sorted(["flat", "point", "nail", "edge", "fist", "hook", "hollow", "grasp"])
    rows = O.run_named("hand-shapes")
    stir = {r["hand_shape"] for r in rows if r["instantiation"] == "stir"}
    assert stir == {"point", "grasp"}
    assert set(O.instantiation("Push / Pull").hand_shapes) == {"flat", "hook"}
    tools = {(r["instantiation"], r["tool"]) for r in O.run_named("tools")}
    assert ("cut", "knife") in tools and ("stir", "spoon") in tools and ("chop", "axe") in tools
    assert not any(i == "put over" for i, _ in tools)
    assert "knife" in O.tools()


def test_dynamic() -> None:
    assert [r["instantiation"] for r in O.run_named("dynamic")] == ["hit / flick", "chop"]
    assert O.instantiation("chop").dynamic and not O.instantiation("cut").dynamic


def test_pose_at_release() -> None:
    got = {r["instantiation"] for r in O.run_named("pose-at-release")}
    assert got == {"put on top", "put inside", "push on top", "push from x to y", "put over", "push over"}
    assert "push together" not in got  # pose-independent (Fig. 11)


def test_requirements_are_machine_readable() -> None:
    stir = O.requirements("stir")
    assert {(r.anchor, r.kind) for r in stir} == {("continuous_contact", "trajectory"), ("first_touch", "pose")}
    traj = next(r for r in stir if r.kind == "trajectory")
    assert traj.patterns == ("circular",)
    chop = O.requirements("Chop")
    assert any(r.anchor == "before_touch" and r.dynamic for r in chop)
    assert O.requirements("take down (pick and place)") == []  # neither is critical (Fig. 6)
    put = {(r.anchor, r.kind) for r in O.requirements("PutOnTop")}
    assert put == {("just_before_release", "trajectory"), ("at_release", "trajectory"), ("at_release", "relative-pose")}
    rows = O.run_named("requirements")
    assert {r["anchor"] for r in rows} == {"before touch", "first touch", "continuous contact",
                                          "just before release", "at release"}


def test_air_phases() -> None:
    assert O.instantiation("push together").air_phases == 0
    assert O.instantiation("put on top").air_phases == 1
    phases = {r["manipulation"]: r["air_phases"] for r in O.run_named("air-phases")}
    assert phases["throw on top"] == 2


def test_lookup_is_forgiving_and_errors_are_clear() -> None:
    assert O.instantiation("PUT ON TOP").name == "PutOnTop"
    assert O.instantiation("put-on-top").name == "PutOnTop"
    assert O.instantiation("hit").name == "HitFlick"
    assert O.instantiation("break").name == "BreakOff"
    with pytest.raises(O.UnknownTermError, match="no instantiation 'juggle'"):
        O.instantiation("juggle")
    with pytest.raises(KeyError):
        O.goal_category("juggle")


# ------------------------------------------------------------------ prototypes
FIG7A = {
    "Rearrange": {"H-1": "NTN"},
    "Destroy": {"H-1": "NTTN", "H-2": "AATN", "1-2": "AANN"},
    "Break": {"H-1": "NTTN", "H-2": "AANN", "1-2": "AANN"},
    "TakeDown": {"H-1": "NTTN", "H-2": "NNNN", "1-2": "TTNN"},
    "Hide": {"H-1": "NTTN", "H-2": "NNAA", "1-2": "NNAA"},
    "Construct": {"H-1": "NTTN", "H-2": "NNNN", "1-2": "NNTT"},
}


def _rows(sec: SEC) -> dict[str, str]:
    return {f"{r.pair[0]}-{r.pair[1]}": r.relations for r in sec.rows}


def test_fundamental_prototypes_are_fig_7a() -> None:
    for goal, rows in FIG7A.items():
        (proto,) = O.prototypes(goal, with_background=False)
        assert _rows(proto.sec) == rows, goal
        assert proto.sec.manipulation == goal


def test_every_goal_category_has_a_prototype_with_background() -> None:
    for cat in O.goal_categories():
        withbg = O.prototypes(cat.name, with_background=True)
        assert withbg, cat.name
        for p in withbg:
            assert p.sec.nodes_with_role("background"), p.name


def test_put_on_top_with_background_is_spec_section_5() -> None:
    rows = _rows(O.prototype("put on top").sec)
    assert rows["1-G"] == "TTNNN" and rows["1-2"] == "NNNTT" and rows["H-1"] == "NTTTN"


def test_each_instantiation_has_exactly_one_graph() -> None:
    owners: dict[str, list[str]] = {}
    for p in O.prototypes():
        for name in p.instantiations:
            owners.setdefault(name, []).append(p.name)
    assert {n for n in owners if n in TABLE} == set(TABLE)
    assert all(len(v) == 1 for v in owners.values()), owners


def test_air_phase_variants_are_graph_distinguishable() -> None:
    put = O.prototype("PutOnTop").sec
    push = O.prototype("PushTogether").sec
    throw = O.prototype("ThrowOnTop").sec
    push_on = O.prototype("PushOnTop").sec
    assert not put.equivalent(push) and not put.equivalent(throw) and not put.equivalent(push_on)
    # push together: the object never leaves the ground
    assert "N" not in _rows(push)["1-G"]
    # without background, put on top and push together are the same Construct graph
    assert put.without_nodes(["G"]).informative().compressed().equivalent(push.without_nodes(["G"]).informative().compressed())


def test_prototypes_respect_time_inversion() -> None:
    """Every asserted time inverse holds of the graphs: one prototype read backwards is the other."""
    pairs = O.query("SELECT ?a ?b ?level WHERE { ?a sec:timeInverseOf ?b . ?a sec:taxonomyLevel ?level }")
    assert len(pairs) >= 6
    for row in pairs:
        a, b = O.local_name(row["a"]), O.local_name(row["b"])
        if row["level"].endswith("GoalCategoryLevel"):
            checks = [(O.prototypes(a, with_background=False)[0], O.prototypes(b, with_background=False)[0]),
                      (O.prototype(f"{a}WithBackgroundPrototype"), O.prototype(f"{b}WithBackgroundPrototype"))]
        else:
            checks = [(O.prototype(a), O.prototype(b))]
        for pa, pb in checks:
            assert pa.sec.reversed().equivalent(pb.sec), (pa.name, pb.name)


def test_named_query_prototypes() -> None:
    rows = O.run_named("prototypes")
    construct = {(r["pair"], r["relations"]) for r in rows
                 if r["goal_category"] == "construct" and r["prototype"] == "construct prototype"}
    assert construct == {("H-1", "NTTN"), ("H-2", "NNNN"), ("1-2", "NNTT")}
    assert {r["goal_category"] for r in rows} == set(GOAL_LABEL.values())


def test_trajectory_distinguished() -> None:
    rows = O.run_named("trajectory-distinguished")
    names = {r["instantiation"] for r in rows}
    assert {"stir", "poke", "cut", "chop", "put on top", "put inside"} <= names
    for distinct in ("push together", "push on top", "draw", "uncover (push)", "push down", "push over"):
        assert distinct not in names
    for r in rows:  # every one shares a prototype with another instantiation of its category
        assert sum(1 for x in rows if x["prototype"] == r["prototype"]) >= 2


# ------------------------------------------------------------------ SPARQL
def test_query_values_and_errors() -> None:
    rows = O.query("SELECT ?n WHERE { sec:Cut sec:tableIndex ?n }")
    assert rows == [{"n": 10}]
    assert O.query("ASK { sec:Cut rdfs:subClassOf+ sec:Destroy }") == [{"result": True}]
    with pytest.raises(O.QueryError, match="bad SPARQL query"):
        O.query("SELEC ?x")
    with pytest.raises(O.QueryError, match="no named query"):
        O.named_query("nope")


def test_query_with_instance_data() -> None:
    from sec_format.converters.rdf import sec_to_graph

    sec = SEC.from_rows({"H,1": "NTN"}, nodes={"H": "hand", "1": "object"}, id="poke-1", manipulation="poke")
    rows = O.query("SELECT ?chain ?cat WHERE { ?chain sec:claimedManipulation/rdfs:subClassOf ?cat FILTER(isIRI(?cat)) }",
                   data=[sec_to_graph(sec)], labels=True)
    assert rows == [{"chain": "poke-1", "cat": "rearrange"}]
    assert O.query("SELECT ?c WHERE { ?c a sec:EventChain FILTER NOT EXISTS { ?c a sec:Prototype } }") == []


def test_store_loads_and_every_named_query_runs() -> None:
    """Timings live in bench/bench_ontology.py (no timing assertions in tests)."""
    O.store.cache_clear()
    O._labels.cache_clear()
    O.store()
    assert O.label("Cut") == "cut"
    for name in O.named_queries():
        assert isinstance(O.run_named(name), list)


@pytest.mark.parametrize("sparql", [
    "SELECT * WHERE { SERVICE <http://127.0.0.1:9/sparql> { ?s ?p ?o } }",
    "select * where { service silent ?endpoint { ?s ?p ?o } }",
])
def test_federated_queries_are_refused(sparql: str) -> None:
    """Queries run on local data: a SERVICE clause would reach the network."""
    from sec_format.ontology.access import QueryError, query

    with pytest.raises(QueryError, match="SERVICE"):
        query(sparql)


def test_the_word_service_elsewhere_is_fine() -> None:
    from sec_format.ontology.access import query

    assert query('SELECT ?service WHERE { ?service rdfs:label "SERVICE" } # SERVICE <x>') == []
