"""Issue 21, item 4: the zero-shot decision is a score over every instantiation the ontology defines, read
from the ontology: an instantiation added to the ontology (a temporary one here) is recognised without a
change of the code. Ties, near-ties and "unsure" are reported."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterator

import pytest

import sec_format as sf
from sec_format.core.model import Node, Row
from sec_format.ontology import access
from sec_format.recognition import classification
from sec_format.recognition.classification import classify, decide

DATA = Path(__file__).parent / "data"


def _clear() -> None:
    """Forget what was read from the ontology (its store and every accessor's cache)."""
    for mod in (access, classification):
        for value in vars(mod).values():
            if callable(getattr(value, "cache_clear", None)):
                value.cache_clear()


@pytest.fixture
def extended(monkeypatch: pytest.MonkeyPatch) -> Iterator[list[str]]:
    """The ontology with the Turtle texts appended to the list this yields (read when the store is next
    loaded); the shipped ontology again afterwards."""
    extra: list[str] = []
    shipped = access.ontology_text

    def text(alignment: bool = False) -> str:
        return "\n".join([shipped(alignment), *extra])

    monkeypatch.setattr(access, "ontology_text", text)
    _clear()
    yield extra
    monkeypatch.undo()
    _clear()


PREFIXES = """@prefix secmo: <https://w3id.org/sec/ontology#> .
@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
@prefix skos: <http://www.w3.org/2004/02/skos/core#> .
@prefix owl: <http://www.w3.org/2002/07/owl#> .
"""

#: putting a lid on a box: the lid's edge with the box forms and what lay in the box is no longer seen
PUT_LID = PREFIXES + """
secmo:PutLid a owl:Class ; rdfs:subClassOf secmo:Construct ; rdfs:label "put a lid on"@en ;
    skos:definition "Putting a lid on a box: the lid comes to touch the box and hides what is inside."@en ;
    secmo:graspGoal secmo:ReleaseGrasp ;
    secmo:tableIndex 27 ; secmo:listIndex 27 ; secmo:taxonomyLevel secmo:InstantiationLevel .
secmo:PutLidPrototype a owl:NamedIndividual, secmo:Prototype ; rdfs:label "put lid prototype"@en ;
    skos:definition "Putting a lid (1) on a box (2) whose content (3) is then hidden."@en ;
    secmo:prototypeOf secmo:Construct, secmo:PutLid ; secmo:withBackground false ; secmo:eventCount 4 ;
    secmo:hasRow
        [ a secmo:Row ; secmo:rowIndex 0 ; secmo:firstNode secmo:PrototypeHand ; secmo:secondNode secmo:PrototypeObject1 ; secmo:relations "NTTN" ] ,
        [ a secmo:Row ; secmo:rowIndex 1 ; secmo:firstNode secmo:PrototypeObject1 ; secmo:secondNode secmo:PrototypeObject2 ; secmo:relations "NNTT" ] ,
        [ a secmo:Row ; secmo:rowIndex 2 ; secmo:firstNode secmo:PrototypeHand ; secmo:secondNode secmo:PrototypeSupportX ; secmo:relations "NNAA" ] ,
        [ a secmo:Row ; secmo:rowIndex 3 ; secmo:firstNode secmo:PrototypeObject1 ; secmo:secondNode secmo:PrototypeSupportX ; secmo:relations "NNAA" ] .
"""

#: peeling with a peeler, a primary tool the shipped ontology does not know
PEEL = PREFIXES + """
secmo:PeelerTool a owl:NamedIndividual, secmo:PrimaryTool ; rdfs:label "peeler"@en .
secmo:Peel a owl:Class ; rdfs:subClassOf secmo:Destroy ; rdfs:label "peel"@en ;
    skos:definition "Taking the skin off a held object with a blade drawn along it."@en ;
    secmo:typicalTool secmo:PeelerTool ;
    secmo:tableIndex 28 ; secmo:listIndex 28 ; secmo:taxonomyLevel secmo:InstantiationLevel .
"""


def _lid() -> sf.SEC:
    """A lid l put on a box b; the box's content c, never touched, is last seen as the lid lands."""
    return sf.SEC.from_rows({"H,l": "NTTN", "l,b": "NNTT", "H,c": "NNAA", "l,c": "NNAA", "b,c": "TTAA"},
                            nodes=[Node("H", "hand"), Node("l"), Node("b"), Node("c")])


def _peeling() -> sf.SEC:
    """A hand brings a peeler to a potato and takes it away; nothing holds the potato, nothing changes."""
    return sf.SEC.from_rows({"H,p": "NTTTN", "p,o": "NNTNN", "H,o": "NNNNN"},
                            nodes=[Node("H", "hand"), Node("p", "object", "Peeler"), Node("o", "object", "Potato")])


def test_every_instantiation_is_scored_with_terms_that_cite_their_source() -> None:
    d = decide(sf.read(DATA / "maniac" / "small" / "CHOPPING_SECs" / "Chopping_01", format="maniac"))
    assert {r.name for r in d.table} == {i.name for i in access.instantiations()}
    for r in d.table:
        assert {t.name for t in r.terms} == {"changes", "tool", "container", "grasp"}  # a tool is in use
        assert all(0.0 <= t.value <= 1.0 and t.sources and all(t.sources) for t in r.terms)
    assert d.table[0].name == "Chop" and d.goal_category == "Destroy" and d.instantiations == ("Chop",)
    assert [t.value for t in d.table[0].terms] == [0.5, 1.0, 1.0, 1.0]  # a cleaver: Chop's typical tool
    cut = next(r for r in d.table if r.name == "Cut")
    assert cut.total < d.table[0].total and [t.value for t in cut.terms][1] == 0.0
    # the JSON carries the table, --explain prints it with the sources
    c = classify(sf.load(DATA / "recognition" / "hide-reversed.json")).to_dict()
    assert c["methods"]["exact"]["table"][0]["terms"][0]["sources"][1] == "Table I of the paper (SPEC section 3)"
    assert c["methods"]["exact"]["unsure"] is False and c["methods"]["exact"]["scores"]["BreakOff"] == 1.0


def test_an_instantiation_added_to_the_ontology_is_recognised_from_its_prototype(extended: list[str]) -> None:
    before = decide(_lid())
    assert before.goal_category == "Hide" and before.rivals == ("Construct",)  # a tie: two changes, one each
    assert any(r.startswith("conflicting evidence") for r in before.reasons)
    extended.append(PUT_LID)
    _clear()
    after = decide(_lid())
    assert after.goal_category == "Construct" and after.instantiations == ("PutLid",), after.reasons
    assert after.table[0].name == "PutLid" and after.score == 1.0 and not after.rivals
    assert after.sources[0].startswith("PutLidPrototype: Putting a lid (1)")
    assert classify(_lid(), prototypes=False).instantiations == ("PutLid",)


def test_an_instantiation_added_to_the_ontology_is_recognised_from_its_typical_tool(extended: list[str]) -> None:
    before = decide(_peeling())
    assert before.goal_category == "Rearrange"  # a tool of no known label, nothing held: no change is read
    extended.append(PEEL)
    _clear()
    after = decide(_peeling())
    assert after.goal_category == "Destroy" and after.instantiations == ("Peel",), after.reasons
    assert "sec:typicalTool of Peel: peeler (Table III)" in after.sources


def test_a_primitive_no_prototype_explains_is_unsure() -> None:
    # a node appears where the hand touches, another disappears, an edge breaks: no prototype has more than one
    sec = sf.SEC.from_rows({"H,1": "NTTN", "H,2": "AATN", "H,3": "NNAA", "1,4": "TTNN"},
                           nodes=[Node("H", "hand"), Node("1"), Node("2"), Node("3"), Node("4")])
    d = decide(sec)
    assert d.unsure and d.score == pytest.approx(1 / 3) and set(d.rivals) == {"Hide", "TakeDown"}
    assert any(r.startswith("unsure: no instantiation's prototype accounts for half") for r in d.reasons)
    record = classify(sec, prototypes=False).to_dict()
    assert record["methods"]["exact"]["unsure"] is True and record["methods"]["exact"]["accepted"] is False
    assert json.loads(json.dumps(record))["methods"]["exact"]["rivals"]


def test_evaluate_reports_the_two_best_goal_categories_of_the_zero_shot_table() -> None:
    from sec_format.recognition.evaluation import _zero_shot

    chop = sf.read(DATA / "maniac" / "small" / "CHOPPING_SECs" / "Chopping_01", format="maniac")
    (p,) = _zero_shot([("Chopping_01", "chopping", chop)], None)
    assert p.predicted == "Destroy" and [g for g, _ in p.top][0] == "Destroy" and len(p.top) == 2
    assert p.top[1][0] != "Destroy" and p.top[1][1] < p.top[0][1]
