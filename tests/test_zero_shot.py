"""The zero-shot decision (no training) on real recordings, with and without object labels.

Each rule of the structural decision has a test here that fails on the decision before it:
the tool found by its use (grasp goal 1), a tool working on a held object (Destroy), a tool in a
container (the ontology's stir and scoop), a labelled tool that is only moved, a new node that stays on
what the hand acts on, and the main primitive of a sequence.
"""

from __future__ import annotations

from pathlib import Path

import pytest

import sec_format as sf
from sec_format.recognition.classification import classify, decide, prepare
from sec_format.core.model import Node, Row
from sec_format.recognition.models import goal_category_of, strip_labels
from sec_format.recognition.roles import ToolUse, tool_uses

SMALL = Path(__file__).parent / "data" / "maniac" / "small"


def _read(path: Path) -> sf.SEC:
    from sec_format.converters.maniac import read_maniac

    return read_maniac(path)


def _goal(sec: sf.SEC) -> str | None:
    return classify(sec, prototypes=False).methods["exact"].goal_category


# ----------------------------------------------------------------- the tool from its use (tests/data)
def test_tool_uses_find_the_chopper_without_its_label() -> None:
    sec = prepare(strip_labels(_read(SMALL / "CHOPPING_SECs" / "Chopping_01")), True)
    assert all(n.role != "tool" and n.label in (None, "Hand") for n in sec.nodes)
    uses = tool_uses(sec)
    # node 8 is the chopper and 9 the carrot in the file: the chopper is grasped after the carrot is held,
    # touches it once and comes off it again while held
    assert uses == [ToolUse("8", "9", 5, 5, None, True)]


@pytest.mark.parametrize("name", ["CHOPPING_SECs/Chopping_01", "CHOPPING_SECs/Chopping_07",
                                  "CHOPPING_SECs/Chopping_10", "CUTTING_SECs/Cutting_01",
                                  "CUTTING_SECs/Cutting_02"])
def test_a_tool_worked_on_a_held_object_is_destroy_without_labels(name: str) -> None:
    sec = strip_labels(_read(SMALL / name))
    c = classify(sec, prototypes=False)
    assert c.methods["exact"].goal_category == "Destroy", c.explanation
    assert "a tool working on a held object" in c.methods["exact"].detail
    assert c.methods["exact"].score < 1.0  # weaker than a change of the graph


@pytest.mark.parametrize("seed", range(3))
def test_the_structural_decision_does_not_depend_on_node_names(seed: int) -> None:
    import random

    rng = random.Random(seed)
    for rec in sorted(p for p in SMALL.glob("*/*") if p.is_dir()):
        sec = prepare(strip_labels(_read(rec)), True)
        ids = list(sec.node_ids)
        renamed = sec.relabeled(dict(zip(ids, rng.sample([f"n{i}" for i in range(len(ids))], len(ids)))))
        rows = list(renamed.rows)
        rng.shuffle(rows)
        renamed = renamed.replace(rows=tuple(rows))
        assert decide(renamed).goal_category == decide(sec).goal_category, rec.name
        assert len(tool_uses(renamed)) == len(tool_uses(sec))


def test_the_held_object_rule_keeps_pushing_and_hiding() -> None:
    # the hand pushes one object (no tool), or moves a cover over another (the graph decides): unchanged
    for name in ("HIDING_SECs/Hiding_02", "HIDING_SECs/Hiding_03", "HIDING_SECs/Hiding_04"):
        assert _goal(strip_labels(_read(SMALL / name))) == "Hide"
    pushing = Path(__file__).parent / "data" / "maniac" / "training" / "PUSHING_SECs" / "Pushing_01"
    assert _goal(strip_labels(_read(pushing))) == "Rearrange"


def test_classify_no_labels_option(tmp_path: Path) -> None:
    """``sec classify --no-labels`` strips the object labels, directly and as a batch (--manifest)."""
    import json

    from click.testing import CliRunner

    from sec_format.cli import cli

    rec = str(SMALL / "CHOPPING_SECs" / "Chopping_01")
    runner = CliRunner()
    with_labels = runner.invoke(cli, ["classify", "--format", "json", "--no-prototypes", rec])
    without = runner.invoke(cli, ["classify", "--format", "json", "--no-prototypes", "--no-labels", rec])
    assert with_labels.exit_code == 0 and without.exit_code == 0, (with_labels.output, without.output)
    a, b = json.loads(with_labels.stdout)[0], json.loads(without.stdout)[0]
    assert a["goal_category"] == b["goal_category"] == "Destroy"
    assert a["instantiations"] == ["Chop"]  # the label Chopper: CleaverTool, Chop (Table III)
    assert "a tool working on a held object" in b["methods"]["exact"]["detail"]
    manifest = tmp_path / "m.csv"
    manifest.write_text(f"path,label\n{rec},chopping\n")
    batch = runner.invoke(cli, ["classify", "--no-prototypes", "--no-labels", "--manifest", str(manifest),
                               "--format", "jsonl"])
    assert batch.exit_code == 0, batch.output
    rows = [json.loads(line) for line in batch.stdout.splitlines() if line.strip()]
    assert rows[0]["methods"]["exact"]["detail"] == b["methods"]["exact"]["detail"]


# ----------------------------------------------------------------- the rules on small clean chains
def _sec(nodes: list[Node], rows: list[Row]) -> sf.SEC:
    return sf.SEC(nodes, rows)


def test_a_tool_in_a_container_is_stirring_whatever_its_label() -> None:
    # a knife (Table III: cut) moved in a liquid that stays in its bowl, touching the bowl too: the ontology's
    # instantiations that need a container (stir, scoop) decide, not the knife's typical Cut
    nodes = [Node("H", "hand"), Node("k", "tool", "Knife"), Node("l", "object", "Liquid"), Node("b", "object", "Bowl")]
    rows = [Row(("H", "k"), "NTTTTN"), Row(("k", "l"), "NNTTNN"), Row(("k", "b"), "NNNTNN"), Row(("l", "b"), "TTTTTT")]
    d = decide(_sec(nodes, rows))
    assert d.goal_category == "Rearrange" and set(d.instantiations) == {"Stir", "Scoop"}, d.reasons
    # without the bowl the knife's label decides (Table III)
    d = decide(_sec(nodes[:3], rows[:2]))
    assert d.goal_category == "Destroy" and d.instantiations == ("Cut",)
    assert classify(_sec(nodes[:3], rows[:2]), prototypes=False).instantiations == ("Cut",)


def test_a_labelled_tool_the_hand_only_puts_somewhere_is_the_object_moved() -> None:
    # a spoon picked up and left on a plate (grasp goal 3): the edge that forms decides, as for any object
    nodes = [Node("H", "hand"), Node("s", "tool", "Spoon"), Node("p", "object", "Plate")]
    rows = [Row(("H", "s"), "NTTN"), Row(("s", "p"), "NNTT")]
    assert decide(_sec(nodes, rows)).goal_category == "Construct"
    # used as a tool (brought to the plate and taken off it while held) it stays a tool
    used = [Row(("H", "s"), "NTTTN"), Row(("s", "p"), "NNTNN")]
    assert decide(_sec(nodes, used)).goal_category == "Rearrange"


def test_an_object_grasped_and_released_onto_another_is_no_tool() -> None:
    # grasp goal 3 (put on top) and 2 (take down): the contact outlasts the grasp, or was there before it
    nodes = [Node("H", "hand"), Node("1", "object"), Node("2", "object")]
    assert tool_uses(_sec(nodes, [Row(("H", "1"), "NTTN"), Row(("1", "2"), "NNTT")])) == []
    assert tool_uses(_sec(nodes, [Row(("H", "1"), "NTTN"), Row(("1", "2"), "TTNN")])) == []
    # released while the two still touch, then grasped again (two primitives): no tool either
    assert tool_uses(_sec(nodes, [Row(("H", "1"), "NTTNTTN"), Row(("1", "2"), "NNTTTNN")])) == []


def test_a_new_node_that_stays_on_the_object_yields_to_other_evidence() -> None:
    # a cover put over a ball (the ball disappears) while the tracker sees the cover as a second segment that
    # stays on it: Hide, not Destroy; alone, the same new node is the ontology's Draw (a line on a surface)
    nodes = [Node("H", "hand"), Node("c", "object"), Node("b", "object"), Node("c2", "object")]
    rows = [Row(("H", "c"), "NTTTN"), Row(("c", "b"), "NNTAA"), Row(("H", "b"), "NNNAA"),
            Row(("c", "c2"), "AAATT"), Row(("H", "c2"), "AAATN"), Row(("b", "c2"), "AAAAA")]
    d = decide(_sec(nodes, rows))
    assert d.goal_category == "Hide", d.reasons
    assert any("yield to the other evidence" in r for r in d.reasons)
    draw = [Row(("H", "c"), "NTTN"), Row(("H", "c2"), "AATN"), Row(("c", "c2"), "AATT")]
    assert decide(_sec([nodes[0], nodes[1], nodes[3]], draw)).goal_category == "Destroy"


def test_the_main_primitive_is_one_with_evidence() -> None:
    # the hand moves a cup about for long (nothing changes), lets go, then puts it on a saucer briefly
    nodes = [Node("H", "hand"), Node("cup", "object"), Node("saucer", "object")]
    rows = [Row(("H", "cup"), "NTTTTTNTTN"), Row(("cup", "saucer"), "NNNNNNNNTT"), Row(("H", "saucer"), "N" * 10)]
    c = classify(_sec(nodes, rows), prototypes=False)
    assert [s.goal_category for s in c.segments] == ["Rearrange", "Construct"]
    assert c.goal_category == "Construct" and "most contact among those with evidence" in c.explanation[0]


# ----------------------------------------------------------------- MANIAC (skipped without ../shared)
def _maniac(maniac_dir: Path, name: str) -> sf.SEC:
    return _read(next(maniac_dir.glob(f"*/{name}")))


def test_stirring_with_a_knife_is_stirring(maniac_dir: Path) -> None:
    # Stirring_03 stirs with a segment labelled Knife: before, the knife's Table III entry (Cut) gave Destroy
    c = classify(_maniac(maniac_dir, "Stirring_03"), prototypes=False)
    assert c.goal_category == "Rearrange" and c.instantiations == ("Stir", "Scoop"), c.explanation


def test_a_spoon_put_on_a_bowl_is_constructing(maniac_dir: Path) -> None:
    # Put_on_Top_08 puts a segment labelled Spoon on a bowl: before, its edges were skipped as a tool's
    assert _goal(_maniac(maniac_dir, "Put_on_Top_08")) == "Construct"


@pytest.mark.parametrize("name,goal", [("Put_on_Top_10", "Construct"), ("Chopping_09", "Destroy")])
def test_the_primitive_that_changes_something_decides(maniac_dir: Path, name: str, goal: str) -> None:
    # Put_on_Top_10 first moves the bowl about (more contact), then puts it on the box; Chopping_09 holds the
    # sausage long before the knife strikes in a later primitive
    assert _goal(strip_labels(_maniac(maniac_dir, name))) == goal


def test_hiding_with_a_re_segmented_cover_is_hiding(maniac_dir: Path) -> None:
    for name in ("Hiding_01", "Hiding_07"):
        assert _goal(_maniac(maniac_dir, name)) == "Hide"


def test_a_piece_touching_a_tool_found_by_its_use(maniac_dir: Path) -> None:
    # Cutting_07: node 35 (a bread slice) appears touching the knife (node 16), unlabelled here; node 37
    # (a knife fragment) stays on the knife and is no piece
    c = classify(strip_labels(_maniac(maniac_dir, "Cutting_07")), prototypes=False)
    assert c.goal_category == "Destroy"
    assert "node 35 appears and the hand touches it" in c.methods["exact"].detail
    assert "node 37 appears and" not in c.methods["exact"].detail


@pytest.mark.parametrize("labels", [True, False], ids=["labels", "no-labels"])
def test_zero_shot_goal_category_on_maniac(maniac_dir: Path, labels: bool) -> None:
    """85 % with labels and 70 % without before these rules; at least 90 % both ways now (95-96 % measured)."""
    from sec_format.converters.maniac import read_maniac_dataset

    items = read_maniac_dataset(maniac_dir)
    right = sum(_goal(s if labels else strip_labels(s)) == goal_category_of(lab) for lab, _, s in items)
    assert right / len(items) >= 0.9
