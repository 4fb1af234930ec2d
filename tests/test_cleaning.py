"""Identity-level cleaning of tracking errors (issue 21, item 2): segments of one object merged, the hand
found by its behaviour, losses tolerated up to a duration, two hands kept apart; synthetic SECs in
tests/data/cleaning (each fails on the cleaning before this change) and the MANIAC recordings."""

from __future__ import annotations

import json
from pathlib import Path

import sec_format as sf
from sec_format.core.model import Annotation, Event, Node, Pose
from sec_format.recognition.classification import classify
from sec_format.recognition.cleaning import (DENOISE_DEFAULTS, denoise, hand_by_behaviour, main_hand, merge_hands,
                                             merge_segments, prepare)
from sec_format.recognition.roles import tool_uses

DATA = Path(__file__).parent / "data" / "cleaning"


def load(name: str) -> sf.SEC:
    return sf.load(DATA / f"{name}.json")


def goal(sec: sf.SEC) -> str | None:
    return classify(sec, prototypes=False).goal_category


def test_a_fragment_lost_while_its_object_is_seen_is_merged_not_hidden() -> None:
    sec = load("two-segments")
    assert goal(sec) == "Construct"  # before: Hide (the fragment the hand never touched "disappears")
    merged = merge_segments(sec)
    assert "cup-2" not in merged.node_ids and merged.row("cup", "box") == "NNNNTTT"
    assert "cup-2" in denoise(sec, segments=False).node_ids  # the rule can be switched off


def test_segments_that_move_together_are_merged_objects_that_rest_are_not() -> None:
    base = sf.loads(json.dumps({
        "format": "sec", "version": "1.0", "meta": {"source": {"vision": True}},
        "nodes": [{"id": "H", "role": "hand", "label": "Hand"}, {"id": "a", "role": "object"},
                  {"id": "b", "role": "object"}],
        "rows": [{"pair": ["H", "a"], "relations": "NTTN"}, {"pair": ["a", "b"], "relations": "TTTT"},
                 {"pair": ["H", "b"], "relations": "NNNN"}]}))
    # without positions two objects touching throughout (a thing on its support) stay two
    assert set(merge_segments(base).node_ids) == {"H", "a", "b"}

    def at(xa: float, xb: float, k: int) -> tuple[Annotation, Annotation]:
        return (Annotation(k, "a", pose=Pose((xa, 0.0, 0.0))), Annotation(k, "b", pose=Pose((xb, 0.0, 0.0))))

    carried = base.replace(annotations=tuple(a for k, x in enumerate((0.0, 0.0, 1.0, 2.0)) for a in at(x, x + 0.1, k)))
    assert set(merge_segments(carried).node_ids) == {"H", "b"} or set(merge_segments(carried).node_ids) == {"H", "a"}
    resting = base.replace(annotations=tuple(a for k in range(4) for a in at(0.0, 0.1, k)))
    assert set(merge_segments(resting).node_ids) == {"H", "a", "b"}
    apart = base.replace(annotations=tuple(a for k, x in enumerate((0.0, 0.5, 1.0, 2.0)) for a in at(x, 0.1 * k, k)))
    assert set(merge_segments(apart).node_ids) == {"H", "a", "b"}


def test_differently_labelled_segments_are_never_merged() -> None:
    sec = load("two-segments")
    other = sec.replace(nodes=tuple(Node(n.id, n.role, "Lid") if n.id == "cup-2" else n for n in sec.nodes))
    assert "cup-2" in merge_segments(other).node_ids


def test_the_hand_is_found_by_its_behaviour_when_no_segment_is_labelled() -> None:
    sec = load("unlabelled-hand")
    assert not sec.hands
    found = hand_by_behaviour(sec)
    assert found.hands == ("1",)  # it makes and breaks a contact and is free at both ends; 2 rests on 3
    assert goal(sec) == "TakeDown"  # before: no decision (no hand)
    nothing = sec.replace(rows=tuple(r._replace(relations="TTTTTT") for r in sec.rows))
    assert hand_by_behaviour(nothing) is nothing  # no node makes and breaks a contact: no hand is invented


def test_a_container_lost_for_a_short_duration_is_still_a_container() -> None:
    sec = load("container-lost")  # the bowl is missed at frames 60 and 80: 20 frames, 0.67 s at 30 frames/s
    assert goal(sec) == "Rearrange"  # before: Destroy (the knife's label, no container seen)
    uses = tool_uses(prepare(sec, True))
    assert any(u.container == "bowl" for u in uses)
    # the tolerance is a duration: the same loss over 2 s (frames 60 and 120) is a real absence
    slow = sec.replace(events=tuple(Event(frame=f) for f in (0, 20, 60, 120, 180, 200, 220, 240)))
    assert goal(slow) == "Destroy"
    assert goal(sec.replace(meta={})) == "Destroy"  # not vision-derived: not cleaned, nothing filled
    assert DENOISE_DEFAULTS["gap_seconds"] == 1.0 and DENOISE_DEFAULTS["fps"] == 30.0


def test_two_hands_seen_apart_at_once_are_kept_apart_on_request() -> None:
    sec = load("two-hands")
    assert merge_hands(sec).hands == ("L",)  # the default: one body, as before
    apart = merge_hands(sec, apart=True)
    assert apart.hands == ("L", "R")
    prepared = prepare(sec, True, two_hands=True)
    assert prepared.hands == ("L", "R")
    assert main_hand(prepared) == "R"  # the hand that makes and breaks contacts, not the one that only holds
    assert classify(prepared, denoise=False, prototypes=False).goal_category == "Destroy"
    # two hands with different labels were always apart: the one that holds the vegetable steadies it for
    # the other, whose blade works on it (before: the holding hand was the main one, and Rearrange)
    named = sec.replace(nodes=tuple(Node(n.id, n.role, "Left hand") if n.id == "L" else n for n in sec.nodes))
    assert goal(named) == "Destroy"
    # segments of one hand (touching wherever both are seen) are still one hand
    one = sec.replace(rows=tuple(r._replace(relations="TTTTTTT") if set(r.pair) == {"L", "R"} else r
                                 for r in sec.rows))
    assert merge_hands(one, apart=True).hands == ("L",)


def test_maniac_recordings_re_identified_box_and_learned_preparation(maniac_dir: Path) -> None:
    """On the real recordings: the pushed box seen again under new ids with its label is one box (zero-shot
    Rearrange, before Destroy); without labels the graph cannot tell it from a drawn line (the box's motion
    does: tests/test_zero_shot_derivation.py); learned models record the preparation without the same-label
    rule."""
    for name in ("Pushing_02", "Pushing_10"):
        sec = sf.read(maniac_dir / "PUSHING_SECs" / name, format="maniac")
        assert goal(sec) == "Rearrange", name
        assert len(prepare(sec, True).nodes) < len(prepare(sec, True, same_label=False).nodes)
    assert sf.learn_model([sf.read(maniac_dir / "PUSHING_SECs" / "Pushing_02", format="maniac")],
                          "pushing").preparation.params["same_label"] is False
