"""The zero-shot decision read from the ontology with the enriched relations (issue 21, items 3 and 4):
a new node that stays on what the hand acts on is a drawn line (Draw) only on a surface that stays in
place; synthetic SECs with positions, and the MANIAC recordings (skipped without ../shared)."""

from __future__ import annotations

from pathlib import Path

import sec_format as sf
from sec_format.core.model import SEC, Annotation, Event, Node, Pose, Row
from sec_format.recognition.classification import classify, decide
from sec_format.recognition.models import strip_labels


def _new_node_on(surface: list[tuple[float, float, float]] | None) -> SEC:
    """Hand H touches b (key events 1-3), a new node n appears on b at key event 3 and stays on it; ``surface``
    gives b's positions per key event (the hand beside it, n on it), None: no positions at all."""
    nodes = [Node("H", "hand", "Hand"), Node("b", "object"), Node("n", "object")]
    rows = [Row(("H", "b"), "NTTTN"), Row(("b", "n"), "AAATT"), Row(("H", "n"), "AAANN")]
    anns = []
    for k, p in enumerate(surface or []):
        anns.append(Annotation(k, "b", pose=Pose(p), extra={"position_units": "m"}))
        anns.append(Annotation(k, "H", pose=Pose((p[0] - 0.1 + 0.02 * (k % 2), p[1], p[2] - 0.05)),
                               extra={"position_units": "m"}))
        if k >= 3:
            anns.append(Annotation(k, "n", pose=Pose((p[0] + 0.02, p[1], p[2])), extra={"position_units": "m"}))
    return SEC(nodes, rows, events=[Event(frame=10 * k) for k in range(5)], annotations=anns)


def test_a_new_node_on_a_pushed_object_is_a_segment_of_it_on_a_still_surface_a_line() -> None:
    pushed = _new_node_on([(0.0, 0, 0.9), (0.0, 0, 0.9), (0.1, 0, 0.9), (0.2, 0, 0.9), (0.2, 0, 0.9)])
    d = decide(pushed)
    assert d.goal_category == "Rearrange"  # before: Destroy (read as a drawn line)
    assert any("move with it: segments of it" in r for r in d.reasons)
    still = _new_node_on([(0.0, 0, 0.9), (0.001, 0, 0.9), (0.0, 0, 0.9), (0.001, 0, 0.9), (0.0, 0, 0.9)])
    assert decide(still).goal_category == "Destroy"  # the hand moves on a surface that stays: Draw
    assert decide(_new_node_on(None)).goal_category == "Destroy"  # no positions: nothing judged, as before


def test_maniac_pushed_box_without_labels_is_rearranged(maniac_dir: Path) -> None:
    """Pushing_02 and Pushing_10 see the pushed box again under new ids that stay on it; the box moves while
    the hand pushes it, so without labels too they are Rearrange (before: Destroy, a drawn line)."""
    for name in ("Pushing_02", "Pushing_10"):
        sec = strip_labels(sf.read(maniac_dir / "PUSHING_SECs" / name, format="maniac"))
        assert classify(sec, prototypes=False).goal_category == "Rearrange", name
    # the one recording whose new segment stays on a moving object of another class: the knife, whose use
    # on the held cucumber still decides Destroy
    cut = strip_labels(sf.read(maniac_dir / "CUTTING_SECs" / "Cutting_03", format="maniac"))
    assert classify(cut, prototypes=False).goal_category == "Destroy"


def _regrasp(hand_x: list[float]) -> SEC:
    """Hand H holds knife k (key events 1-2), loses contact at 3-4 and touches it again at 5-6, then lets go;
    ``hand_x`` is the hand's x per key event, the knife stays at x = 0 in a bowl b it touches from 2 on."""
    nodes = [Node("H", "hand", "Hand"), Node("k", "object"), Node("b", "object")]
    rows = [Row(("H", "k"), "NTTNNTTN"), Row(("k", "b"), "NNTTTTNN"), Row(("H", "b"), "NNNNNNNN")]
    anns = [Annotation(k, n, pose=Pose(p), extra={"position_units": "m"}) for k, x in enumerate(hand_x)
            for n, p in (("H", (x, 0.0, 0.8)), ("k", (0.0, 0.0, 0.9)), ("b", (0.3, 0.0, 0.9)))]
    meta = {"source": {"vision": True}}
    return SEC(nodes, rows, events=[Event(frame=30 * k) for k in range(8)], annotations=anns, meta=meta)


def test_a_contact_lost_while_the_hand_keeps_its_distance_is_held_through() -> None:
    from sec_format.recognition.cleaning import prepare

    kept = _regrasp([0.5, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 0.5])  # the hand never leaves the knife
    assert prepare(kept, True).row("H", "k") == "NTTTTTTN"
    assert prepare(kept, True, hold=False).row("H", "k") == "NTTNNTTN"  # the rule can be switched off
    one = classify(kept, prototypes=False)
    assert one.goal_category == "Rearrange" and len(one.segments) <= 1  # before: two primitives (SPEC 2, rule 4)
    # a hand that goes away and comes back (moving apart, then getting close) released and grasped again
    back = _regrasp([0.5, 0.1, 0.1, 0.4, 0.4, 0.1, 0.1, 0.5])
    assert prepare(back, True).row("H", "k") == "NTTNNTTN"
    two = classify(back, prototypes=False)
    assert [x.goal_category for x in two.segments] == ["Construct", "TakeDown"]
    # no positions during the loss: nothing is judged, the loss stays
    blind = kept.replace(annotations=tuple(a for a in kept.annotations if a.event not in (3, 4)))
    assert prepare(blind, True).row("H", "k") == "NTTNNTTN"


def test_model_files_from_before_the_rule_do_not_bridge(tmp_path: Path) -> None:
    from sec_format.recognition.models import Preparation

    old = Preparation.from_dict({"clean": None, "denoise": {"gap": 1, "min_run": 3, "flicker": 1, "focus": True},
                                 "match_mode": "events"})
    assert old.params["hold"] is False
    assert Preparation().params["hold"] is True  # learned now with it (LEARNING_DENOISE)


def test_maniac_knife_stirring_is_one_primitive(maniac_dir: Path) -> None:
    """Stirring_08: the hand's contact with the knife is lost for three key events while the hand stays at its
    distance; before, by rule 4 of SPEC section 2, two primitives (Construct, then Take-down)."""
    sec = sf.read(maniac_dir / "STIRRING_SECs" / "Stirring_08", format="maniac")
    assert classify(sec, prototypes=False).goal_category == "Rearrange"
    assert classify(strip_labels(sec), prototypes=False).goal_category == "Rearrange"


# ----------------------------------------------------------------- issue 21, item 4: every rule cites its source
def test_every_rule_that_decides_cites_its_source_from_the_ontology() -> None:
    import json

    from click.testing import CliRunner

    from sec_format.cli import cli
    from sec_format.ontology.access import goal_category, instantiation, prototype

    data = Path(__file__).parent / "data"
    hide_rev = classify(sf.load(data / "recognition" / "hide-reversed.json"))
    proto = prototype("BreakWithBackgroundPrototype")  # the prototype of BreakOff, the best-scored instantiation
    assert hide_rev.methods["exact"].sources[0] == f"BreakWithBackgroundPrototype: {proto.definition}"
    chop = sf.read(data / "maniac" / "small" / "CHOPPING_SECs" / "Chopping_01", format="maniac")
    labelled = classify(chop, prototypes=False).methods["exact"].sources
    assert "sec:typicalTool of Chop (Table III)" in labelled and f"Chop: {instantiation('Chop').definition}" in labelled
    assert "sec:typicalTool of Chop: axe, cleaver (Table III)" in labelled
    bare = classify(strip_labels(chop), prototypes=False).methods["exact"].sources
    assert f"Rearrange: {goal_category('Rearrange').definition}" in bare and any("IV-D" in x for x in bare)
    stir = classify(sf.load(data / "cleaning" / "container-lost.json"), prototypes=False).methods["exact"].sources
    assert "sec:requiresContainer of Stir: true" in stir
    pushed = _new_node_on([(0.0, 0, 0.9), (0.0, 0, 0.9), (0.1, 0, 0.9), (0.2, 0, 0.9), (0.2, 0, 0.9)])
    assert decide(pushed).sources[-2:] == (f"Draw: {instantiation('Draw').definition}",
                                           "moving together: Ziaeetabar et al. 2017")
    assert decide(_new_node_on(None)).sources[0] == f"DrawPrototype: {prototype('DrawPrototype').definition}"
    # in the JSON report and in --explain
    res = CliRunner().invoke(cli, ["classify", "--format", "json", str(data / "recognition" / "hide-reversed.json")])
    assert json.loads(res.output)[0]["methods"]["exact"]["sources"][1] == "Table I of the paper (SPEC section 3)"
    res = CliRunner().invoke(cli, ["classify", "--explain", str(data / "recognition" / "hide-reversed.json")])
    assert "    sources: BreakWithBackgroundPrototype: " in res.output
    assert "    zero-shot score per instantiation" in res.output and "      [2] Table I of the paper" in res.output
