"""Model-SEC learning (Fig. 8 step 5B): weights, thresholds, anchors, recovery from noisy observations."""

from __future__ import annotations

import itertools
import random
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sec_format.core.document import dumps, load, loads
from sec_format.core.errors import InvalidSEC
from sec_format.ontology.fundamental import fundamental_secs
from sec_format.recognition.learning import anchors, learn
from sec_format.core.model import SEC, Row
from sec_format.recognition.similarity import THRESHOLD, similarity
from sec_format.core.textformat import load_text

from strategies import chains as secs, scramble

DATA = Path(__file__).parent / "data" / "similarity"
FUND = fundamental_secs()


def clean_put() -> SEC:
    return load(DATA / "put-on-top.json")


def noisy_puts() -> list[SEC]:
    return [clean_put(), load_text(DATA / "put-on-top-renamed.sec")] + [
        load_text(DATA / f"put-noisy-{k}.sec") for k in (1, 2, 3)]


def test_one_observation_is_its_own_model() -> None:
    c = FUND["Construct"]
    m = learn([c], label="construct")
    assert m.same_chain(c)
    assert m.label == "construct"
    assert all(r.confidence == 1.0 for r in m.rows)
    assert all(e.confidence == 1.0 for e in m.events)
    assert m.meta["learning"]["observations"] == 1
    assert m.meta["anchors"] == [
        {"row": ["H", "1"], "event": 1, "kind": "N->T"},
        {"row": ["1", "2"], "event": 2, "kind": "N->T"},
        {"row": ["H", "1"], "event": 3, "kind": "T->N"},
    ]


def test_one_observation_is_compressed() -> None:
    slow = SEC.from_rows({"H,1": "NNTTTN", "1,G": "TTTNNN"})
    m = learn([slow])
    assert m.same_chain(slow.compressed())
    assert m.n_events == 4


@settings(max_examples=40, deadline=None)
@given(secs(), st.integers(0, 1000), st.integers(1, 5))
def test_renamed_reshuffled_copies_give_back_the_chain(sec: SEC, seed: int, copies: int) -> None:
    m = learn([sec] + [scramble(sec, seed + k) for k in range(copies)])
    assert m.same_chain(sec.compressed())
    assert all(r.confidence == 1.0 for r in m.rows)
    assert all(e.confidence == 1.0 for e in m.events)
    assert similarity(m, sec).similarity == 1.0


def test_noisy_observations_recover_the_chain() -> None:
    obs = noisy_puts()
    m = learn(obs, label="put-on-top")
    assert m.equivalent(clean_put().replace(annotations=()))
    assert m.label == "put-on-top"
    info = m.meta["learning"]
    assert info["observations"] == 5
    assert info["dropped_rows"] >= 2  # the hand brushing the saucer, the spurious segment
    for r in m.rows:
        assert 0.5 <= r.confidence <= 1.0
    for e in m.events:
        assert 0.5 <= e.confidence <= 1.0
    for o in obs:
        assert similarity(m, o).similarity >= THRESHOLD
    # one row-wide shift cannot fit a contact lost mid-way (N T T N T T N against N T T T N): the flicker costs most
    assert similarity(m, obs[4]).similarity == min(similarity(m, o).similarity for o in obs)


@pytest.mark.parametrize("order", list(itertools.permutations(range(5)))[::17])
def test_recovery_does_not_depend_on_the_order(order: tuple[int, ...]) -> None:
    obs = noisy_puts()
    m = learn([obs[i] for i in order], seed="medoid")
    assert m.equivalent(clean_put().replace(annotations=()))
    assert m.meta["learning"]["seed"] == "medoid"


def test_first_seed_follows_the_paper() -> None:
    obs = noisy_puts()
    # a clean first observation: the paper's procedure recovers the chain
    assert learn(obs).equivalent(clean_put().replace(annotations=()))
    # a glitchy one (contact lost mid-way) sets the frame the others are matched into and spoils the model
    glitchy_first = [obs[i] for i in (4, 3, 2, 1, 0)]
    assert not learn(glitchy_first).equivalent(clean_put().replace(annotations=()))
    # starting from the observation most similar to all others avoids that
    assert learn(glitchy_first, seed="medoid").equivalent(clean_put().replace(annotations=()))


def test_threshold_controls_what_stays() -> None:
    obs = noisy_puts()
    everything = learn(obs, threshold=0.0)
    default = learn(obs)
    assert everything.shape[0] > default.shape[0]
    assert everything.n_events >= default.n_events
    assert min(r.confidence for r in everything.rows) < 0.5
    strict = learn(obs, threshold=1.0)
    assert all(r.confidence == 1.0 for r in strict.rows)


def test_confidence_is_the_share_of_observations() -> None:
    c = FUND["Construct"]
    # the second observation has an extra object that the hand taps: seen in 1 of 3
    tap = SEC.from_rows({"H,1": "NTTNNN", "H,2": "NNNNNN", "1,2": "NNTTTT", "H,3": "NNNNTN"},
                        nodes={"H": "hand", "1": "object", "2": "object", "3": "object"})
    m = learn([c, tap, c], threshold=0.0)
    conf = {frozenset(r.pair): r.confidence for r in m.rows}
    assert conf[frozenset(("H", "1"))] == 1.0
    assert conf[frozenset(("H", "3"))] == pytest.approx(1 / 3)
    assert learn([c, tap, c]).same_chain(c)


def test_increment_only_scales_weights() -> None:
    obs = noisy_puts()
    a, b = learn(obs, increment=0.1), learn(obs, increment=1.0)
    assert a.same_chain(b)
    assert [r.confidence for r in a.rows] == [r.confidence for r in b.rows]
    assert b.meta["learning"]["row_weights"] == [pytest.approx(w * 10) for w in a.meta["learning"]["row_weights"]]


def test_model_round_trips_as_a_document() -> None:
    m = learn(noisy_puts(), label="put-on-top")
    back = loads(dumps(m))
    assert back.same_chain(m)
    assert [r.confidence for r in back.rows] == [r.confidence for r in m.rows]
    assert [e.confidence for e in back.events] == [e.confidence for e in m.events]
    assert back.meta["anchors"] == m.meta["anchors"]


def test_anchors_are_the_touch_transitions() -> None:
    put = clean_put()
    kinds = [(a["row"], a["event"], a["kind"]) for a in anchors(put)]
    assert kinds == [(["hand", "cup"], 1, "N->T"), (["cup", "table"], 2, "T->N"),
                     (["cup", "saucer"], 3, "N->T"), (["hand", "cup"], 4, "T->N")]
    # appearing and disappearing are no touch transitions
    assert anchors(FUND["Break"]) == [{"row": ["H", "1"], "event": 1, "kind": "N->T"},
                                      {"row": ["H", "1"], "event": 3, "kind": "T->N"}]


def test_different_manipulations_keep_what_they_share() -> None:
    m = learn([FUND["Construct"], FUND["TakeDown"]], threshold=1.0)
    # the hand's rows are in both; the object-object row is not matched (NNTT vs TTNN)
    assert [(r.pair, r.relations) for r in m.rows] == [(("H", "1"), "NTN"), (("H", "2"), "NNN")]


def test_bad_parameters_and_inputs() -> None:
    with pytest.raises(ValueError, match="at least one"):
        learn([])
    with pytest.raises(ValueError, match="threshold"):
        learn([FUND["Hide"]], threshold=1.5)
    with pytest.raises(ValueError, match="increment"):
        learn([FUND["Hide"]], increment=0)
    with pytest.raises(ValueError, match="seed"):
        learn([FUND["Hide"]], seed="last")


def test_absences_stay_consistent_after_merging() -> None:
    rng = random.Random(5)
    base = FUND["Hide"]
    variants = [base]
    for k in range(6):
        times = rng.randint(1, 3)
        rows = [Row(r.pair, r.relations[:2] + r.relations[2] * times + r.relations[3:]) for r in base.rows]
        variants.append(scramble(base.replace(rows=rows, events=None), k))
    m = learn(variants)
    assert m.equivalent(base)
    loads(dumps(m))  # still a valid document


def test_nothing_left_is_an_error() -> None:
    other = SEC.from_rows({"x,y": "AATTA"})
    with pytest.raises(InvalidSEC, match="threshold"):
        learn([FUND["Rearrange"], other], threshold=1.0)


def test_events_mode_and_column_threshold() -> None:
    obs = noisy_puts()
    m = learn(obs, mode="events", seed="medoid")
    assert m.equivalent(clean_put().replace(annotations=()))
    assert m.meta["learning"]["mode"] == "events"
    loose = learn(obs, column_threshold=0.0)
    assert loose.n_events >= learn(obs).n_events
    assert loose.shape[0] == learn(obs).shape[0]  # rows still thresholded at 0.5
    with pytest.raises(ValueError, match="column_threshold"):
        learn(obs, column_threshold=2.0)
    with pytest.raises(ValueError, match="mode"):
        learn(obs, mode="other")
