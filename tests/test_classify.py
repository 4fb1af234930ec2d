"""Classification (SPEC sections 3-6): exact decision and prototype similarity, on real files and variants."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest

import sec_format as sf
from sec_format.ontology import access as ontology
from sec_format.recognition.classification import (THRESHOLD, body_as_hand, classify, classify_many, decide, denoise,
                                 instantiation_matrix, merge_hands, prepare)
from sec_format.core.model import Node, Row

REC = Path(__file__).parent / "data" / "recognition"


def load(name: str) -> sf.SEC:
    return sf.load(REC / f"{name}.json")


def shuffled(sec: sf.SEC, seed: int) -> sf.SEC:
    """Nodes renamed at random and rows in random order: the same manipulation."""
    rng = random.Random(seed)
    ids = list(sec.node_ids)
    new = [f"n{rng.randrange(10**6)}_{i}" for i in range(len(ids))]
    out = sec.relabeled(dict(zip(ids, new)))
    rows = list(out.rows)
    rng.shuffle(rows)
    nodes = list(out.nodes)
    rng.shuffle(nodes)
    return out.replace(rows=tuple(rows), nodes=tuple(nodes))


def with_background(sec: sf.SEC) -> sf.SEC:
    """A background node under every object at every key event (static rows): the manipulation stays."""
    objs = [n.id for n in sec.nodes if n.role == "object"]
    pres = sec.presence()
    rows = list(sec.rows)
    for o in objs:
        rows.append(Row((o, "table"), "".join("T" if c == "1" else "A" for c in pres[o])))
    rows.append(Row((sec.hands[0], "table"), "N" * sec.n_events))
    return sec.replace(nodes=sec.nodes + (Node("table", "background"),), rows=tuple(rows))


PROTOS = ontology.prototypes()


@pytest.mark.parametrize("proto", PROTOS, ids=[p.name for p in PROTOS])
def test_prototypes_classify_as_their_goal_category(proto: ontology.Prototype) -> None:
    c = classify(proto.sec)
    assert c.goal_category == proto.goal_category
    assert c.methods["exact"].goal_category == proto.goal_category
    assert c.methods["prototype"].goal_category == proto.goal_category and c.methods["prototype"].accepted
    assert c.score == pytest.approx(1.0)
    assert c.type == ontology.goal_category(proto.goal_category).type
    if proto.instantiations:
        assert set(c.instantiations) <= set(proto.instantiations) | set(ontology.goal_category(proto.goal_category).instantiations)
        assert set(proto.instantiations) & set(c.instantiations)


@pytest.mark.parametrize("proto", PROTOS, ids=[p.name for p in PROTOS])
def test_renamed_reshuffled_and_background_variants(proto: ontology.Prototype) -> None:
    base = classify(proto.sec)
    for seed in range(3):
        v = classify(shuffled(proto.sec, seed))
        assert (v.goal_category, v.instantiations) == (base.goal_category, base.instantiations)
        assert v.score == pytest.approx(base.score)
    if not proto.with_background:
        b = classify(with_background(proto.sec))
        assert b.goal_category == proto.goal_category


SEPARATION_AND_RELEASE = [p for p in PROTOS if ontology.time_inverse(p.goal_category) is not None]


@pytest.mark.parametrize("proto", SEPARATION_AND_RELEASE, ids=[p.name for p in SEPARATION_AND_RELEASE])
def test_time_reversal_gives_the_time_inverse(proto: ontology.Prototype) -> None:
    inverse = ontology.time_inverse(proto.goal_category)
    c = classify(proto.sec.reversed())
    if proto.name == "PushFromXToYPrototype":
        inverse = "Construct"  # read backwards it is a push from y to x: still constructing
    assert c.goal_category == inverse, c.explanation


def test_fixture_variants() -> None:
    assert classify(load("construct-renamed-shuffled")).goal_category == "Construct"
    assert classify(load("construct-reversed")).goal_category == "TakeDown"
    assert classify(load("hide-reversed")).goal_category == "Break"
    td = classify(load("take-down-background"))
    assert td.goal_category == "TakeDown" and td.instantiations == ("TakeDownPickAndPlace",)
    assert classify(load("put-on-top-variant")).instantiations == ("PutOnTop", "PutInside")
    assert classify(load("push-together-variant")).instantiations == ("PushTogether",)


def test_annotations_narrow_the_instantiations() -> None:
    assert classify(load("rearrange-hollow")).instantiations == ("Scoop",)
    assert classify(load("rearrange-dynamic")).instantiations == ("HitFlick",)
    assert classify(load("stir-claim-ok")).instantiations == ("Stir",)


def test_explanation_names_the_rows_that_changed() -> None:
    c = classify(load("put-on-top-variant"))
    text = "\n".join(c.explanation)
    assert "apple-plate: N→T" in text and "edge apple-plate forms" in text
    assert "ConstructWithBackgroundPrototype" in text


def test_two_primitives_are_classified_per_segment() -> None:
    c = classify(load("two-primitives"))
    assert [s.goal_category for s in c.segments] == ["Construct", "TakeDown"]
    assert [s.span for s in c.segments] == [(0, 4), (3, 7)]
    assert "sequence of 2 primitives" in c.explanation[0]


def test_primitive_spans_keep_what_follows_a_release() -> None:
    throw = ontology.prototype("ThrowOnTop").sec
    assert throw.primitive_spans("H") == [(0, throw.n_events)]
    assert classify(throw).goal_category == "Construct"


def test_split_hand_is_merged() -> None:
    sec = load("split-hand")
    merged = merge_hands(sec)
    assert len(merged.hands) == 1 and merged.row(merged.hands[0], "cup") == "NTTTN"
    c = classify(sec)
    assert c.goal_category == "Construct" and len(c.segments) == 1


def test_no_hand_falls_back_to_prototypes() -> None:
    c = classify(load("no-hand"))
    assert c.methods["exact"].goal_category is None and not c.methods["exact"].accepted
    proto = c.methods["prototype"]
    assert c.goal_category == (proto.goal_category if proto.score >= THRESHOLD else None)
    assert "no node has the role hand" in c.explanation[0]


def test_decide_on_conflicting_evidence_lowers_the_score() -> None:
    sec = sf.SEC.from_rows({"H,1": "NTTN", "H,2": "NNAA", "1,3": "NNTT"},
                           nodes=[Node("H", "hand"), Node("1"), Node("2"), Node("3")])
    d = decide(sec)
    assert d.goal_category == "Hide" and d.score == pytest.approx(0.5)
    assert "conflicting evidence" in d.reasons[-1]


def test_models_give_a_match() -> None:
    models = {"construct": ontology.prototype("ConstructPrototype").sec,
              "take down": ontology.prototype("TakeDownPrototype").sec}
    c = classify(load("construct-renamed-shuffled"), models)
    assert c.match is not None and c.match.label == "construct" and c.match.score == pytest.approx(1.0)
    c = classify(load("construct-reversed"), list(models.values()))
    assert c.match is not None and c.match.label == "take-down prototype"  # a model SEC is named by its label


def test_classify_many_matches_serial(monkeypatch: pytest.MonkeyPatch) -> None:
    import sec_format.recognition.classification as cl

    monkeypatch.setattr(cl, "SMALL_CELLS", 0)  # force the worker processes even for these small SECs
    secs = [p.sec for p in PROTOS] * 2
    par = classify_many(secs, workers=2)
    ser = [classify(s) for s in secs]
    assert [(c.goal_category, c.instantiations, c.score) for c in par] == \
        [(c.goal_category, c.instantiations, c.score) for c in ser]
    models = {"construct": PROTOS[0].sec, "hide": PROTOS[-1].sec}
    for mode in ("events", "relations"):  # the matching mode reaches the workers
        par_m = classify_many(secs, models, workers=2, match_mode=mode)
        assert [c.match for c in par_m] == [classify(s, models, match_mode=mode).match for s in secs]


def test_to_dict_is_json() -> None:
    d = classify(load("two-primitives")).to_dict()
    back = json.loads(json.dumps(d))
    assert back["goal_category"] == "Construct" and len(back["segments"]) == 2
    assert set(back["methods"]) == {"exact", "prototype"}


def test_instantiation_matrix_groups_goal_categories() -> None:
    names, goals, m = instantiation_matrix()
    assert len(names) == 26 and m.shape == (26, 26)
    assert (abs(m - m.T) < 1e-12).all() and all(abs(m[i, i] - 1.0) < 1e-12 for i in range(26))
    for g in set(goals):
        idx = [i for i, x in enumerate(goals) if x == g]
        rest = [i for i, x in enumerate(goals) if x != g]
        inside = m[idx][:, idx].mean()
        outside = m[idx][:, rest].mean()
        assert inside > outside, g


def test_noisy_maniac_recordings_degrade_gracefully(maniac_dir: Path) -> None:
    from sec_format.converters.maniac import read_maniac

    for folder in sorted(maniac_dir.glob("*_SECs/*_01")):
        c = classify(read_maniac(folder))
        assert 0.0 <= c.score <= 1.0 and c.segments
        assert c.goal_category is None or c.type == ontology.goal_category(c.goal_category).type
    c = classify(read_maniac(maniac_dir / "TAKE_DOWN_SECs" / "Take_Down_01"))
    assert c.goal_category == "TakeDown"


def test_denoise_cleans_a_vision_like_recording() -> None:
    sec = load("noisy-take-down")
    raw = classify(sec)
    assert len(raw.segments) == 2  # the contact flicker splits the primitive
    clean = prepare(sec, clean=True)
    assert set(clean.node_ids) == {"10", "cup", "box", "table"}  # Arm merged into the hand, the ghost dropped
    assert clean.row("10", "cup") == "NNTTTTTNN"  # out of view = free, flicker filled
    assert clean.row("box", "table") == "TTTTTTTTT"  # lost for one key event = still there
    c = classify(sec, denoise=True)
    assert c.goal_category == "TakeDown" and len(c.segments) == 1
    assert c.instantiations == ("TakeDownPickAndPlace",)


def test_denoise_keeps_pieces_and_clean_prototypes() -> None:
    for p in PROTOS:
        d = denoise(p.sec)
        assert classify(d).goal_category == p.goal_category, p.name
    assert body_as_hand(PROTOS[0].sec) is PROTOS[0].sec


SIM = Path(__file__).parent / "data" / "similarity"


def test_models_are_matched_by_their_changes_by_default() -> None:
    """Learned models are compared in events mode (MATCH_MODE): a spurious segment or a contact flicker in the
    recording costs less than on the shared timeline; ``match_mode="relations"`` gives the timeline measure."""
    from sec_format.recognition.classification import MATCH_MODE
    from sec_format.converters.registry import read
    from sec_format.recognition.similarity import similarity

    assert MATCH_MODE == "events"
    models = {"put-on-top": read(SIM / "put-on-top.json"), "take-down": read(SIM / "take-down.sec"),
              "stir": read(SIM / "stir.sec")}
    for name in ("put-noisy-1.sec", "put-noisy-3.sec"):  # a segment appears and vanishes / contact flickers
        rec = read(SIM / name)
        ev = classify(rec, models)
        rel = classify(rec, models, match_mode="relations")
        assert ev.match is not None and rel.match is not None
        assert ev.match.label == rel.match.label == "put-on-top"
        for label, model in models.items():
            assert ev.match.scores[label] == pytest.approx(similarity(rec, model, mode="events").similarity)
            assert rel.match.scores[label] == pytest.approx(similarity(rec, model).similarity)
        assert ev.match.score > rel.match.score and ev.match.score >= THRESHOLD
        assert [c.match for c in classify_many([rec] * 2, models, match_mode="relations")] == [rel.match] * 2
    with pytest.raises(ValueError, match="match_mode"):
        classify(read(SIM / "put-noisy-1.sec"), models, match_mode="derivative")


def test_denoise_drops_segments_appearing_outside_the_hands_neighbourhood() -> None:
    """A box segment entering the view while the hand hides a cup under a bowl is noise (the neighbourhood
    shows its own change: the cup vanishes); a piece appearing apart from the hand with nothing else
    changing is the only evidence (Break) and stays (test above)."""
    sec = load("noisy-hide")
    assert set(denoise(sec).node_ids) == {"10", "bowl", "cup"}
    assert set(denoise(sec, appearing=True).node_ids) == {"10", "bowl", "cup", "15"}
    assert set(denoise(sec, appearing=False).node_ids) == {"10", "bowl", "cup"}
    brk = next(p.sec for p in PROTOS if p.name == "BreakPrototype")
    assert len(denoise(brk, appearing=False).nodes) < len(denoise(brk).nodes) == len(brk.nodes)
    assert classify(sec, denoise=True).goal_category == "Hide"


# ------------------------------------------------------------------ appearing and vanishing inside the manipulation
def test_nodes_seen_before_the_first_touch_or_after_the_release_do_not_decide() -> None:
    nodes = [Node("H", "hand"), Node("1", "object"), Node("2", "object")]
    # 2 is first seen before the hand touches anything (detected late): a push, not a Break
    late = sf.SEC(nodes, [Row(("H", "1"), "NNTTN"), Row(("H", "2"), "ANNNN"), Row(("1", "2"), "ANNNN")])
    assert decide(late).goal_category == "Rearrange"
    # 2 is first seen two key events after the release: not uncovered by the hand
    after = sf.SEC(nodes, [Row(("H", "1"), "NTTNNN"), Row(("H", "2"), "AAAAAN"), Row(("1", "2"), "AAAAAN")])
    assert decide(after).goal_category == "Rearrange"
    # the hand out of view at the first key event: what is there when it comes into view was there
    start = sf.SEC(nodes, [Row(("H", "1"), "ANTTN"), Row(("H", "2"), "ANNNN"), Row(("1", "2"), "ANNNN")])
    assert decide(start).goal_category == "Rearrange"
    # the same node appearing while the hand holds 1 is Break, as in the prototype
    during = sf.SEC(nodes, [Row(("H", "1"), "NTTN"), Row(("H", "2"), "AANN"), Row(("1", "2"), "AANN")])
    assert decide(during).goal_category == "Break"


def test_a_segment_the_hand_held_that_is_lost_hides_nothing() -> None:
    # the tracker splits the spoon in two (s, s2); s2, which the hand held, is lost: stirring, not Hide
    nodes = [Node("H", "hand"), Node("s", "tool", "Spoon"), Node("s2", "tool", "Spoon"), Node("l", "object", "Liquid")]
    rows = [Row(("H", "s"), "NTTTTN"), Row(("H", "s2"), "NTTAAA"), Row(("s", "l"), "NNTTNN"),
            Row(("s2", "l"), "NNNAAA"), Row(("s", "s2"), "TTTAAA")]
    assert decide(sf.SEC(nodes, rows)).goal_category == "Rearrange"
    # an object the hand never touched that vanishes while it acts is hidden
    nodes = [Node("H", "hand"), Node("1", "object"), Node("2", "object")]
    assert decide(sf.SEC(nodes, [Row(("H", "1"), "NTTN"), Row(("H", "2"), "NNAA"),
                                 Row(("1", "2"), "NNAA")])).goal_category == "Hide"


def test_zero_shot_on_real_recordings(maniac_dir: Path) -> None:
    """The exact decision on cleaned MANIAC recordings, no training: 85 % of the 80 goal categories with labels."""
    from sec_format.converters.maniac import read_maniac_dataset
    from sec_format.recognition.models import goal_category_of

    items = read_maniac_dataset(maniac_dir)
    right = sum(classify(s, prototypes=False).methods["exact"].goal_category == goal_category_of(lab)
                for lab, _, s in items)
    assert right / len(items) >= 0.8
