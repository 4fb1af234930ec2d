"""The similarity measure: properties (hypothesis) and fixed expectations on the fundamental SECs."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sec_format.ontology.fundamental import fundamental_secs
from sec_format.core.model import SEC, Event, Node, Row
from sec_format.recognition.similarity import (
    GAP_PENALTY,
    THRESHOLD,
    Encoded,
    _compare,
    Similarity,
    correspond,
    encode,
    similarity,
    similarity_matrix,
    spatial_similarity,
    temporal_similarity,
)
from sec_format.core.textformat import load_text

from strategies import chains as secs, scramble

DATA = Path(__file__).parent / "data" / "similarity"
FUND = fundamental_secs()


def fields(s: Similarity) -> tuple[float, float, float]:
    return (s.spatial, s.temporal, s.similarity)


SETTINGS = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# ------------------------------------------------------------------ properties
@SETTINGS
@given(secs(), secs())
def test_symmetric_and_bounded(a: SEC, b: SEC) -> None:
    ab, ba = similarity(a, b), similarity(b, a)
    assert fields(ab) == fields(ba)
    for v in fields(ab):
        assert 0.0 <= v <= 1.0
    assert ab.similarity == pytest.approx(0.5 * ab.spatial + 0.5 * ab.temporal)


@SETTINGS
@given(secs(), st.integers(0, 10_000))
def test_one_on_renamed_reshuffled_copy(a: SEC, seed: int) -> None:
    assert fields(similarity(a, a)) == (1.0, 1.0, 1.0)
    assert fields(similarity(a, scramble(a, seed))) == (1.0, 1.0, 1.0)


@SETTINGS
@given(secs(), secs(), st.integers(0, 10_000))
def test_invariant_to_renaming_and_row_order(a: SEC, b: SEC, seed: int) -> None:
    assert fields(similarity(scramble(a, seed), scramble(b, seed + 1))) == fields(similarity(a, b))


@SETTINGS
@given(secs(), st.data())
def test_repeated_columns_and_static_rows_change_nothing(a: SEC, data: st.DataObject) -> None:
    k = data.draw(st.integers(0, a.n_events - 1))
    stretched = a.replace(rows=[Row(r.pair, r.relations[: k + 1] + r.relations[k] + r.relations[k + 1:]) for r in a.rows],
                          events=None)
    assert similarity(a, stretched).similarity == 1.0
    # an extra object that never touches anything, in a SEC where something changes
    first = a.nodes[0].id
    if any(r.changes for r in a.rows) and all(a.presence_mask(first) >> i & 1 for i in range(a.n_events)):
        extra = a.replace(nodes=list(a.nodes) + [Node("still", "object")],
                          rows=list(a.rows) + [Row(("still", first), "N" * a.n_events)])
        assert similarity(a, extra).similarity == 1.0


def _without_small_path(e: Encoded) -> Encoded:
    return dataclasses.replace(e, py=None)


@SETTINGS
@given(secs(max_nodes=3), secs(max_nodes=3))
def test_small_path_equals_numpy_path(a: SEC, b: SEC) -> None:
    """SECs of up to 3 rows take a plain-Python path; it must give the numpy path's numbers exactly."""
    ea, eb = encode(a), encode(b)
    fast = _compare(ea, eb, 0.5, GAP_PENALTY, None)
    slow = _compare(_without_small_path(ea), _without_small_path(eb), 0.5, GAP_PENALTY, None)
    assert fields(fast) == fields(slow)
    assert sorted(fast.row_scores) == sorted(slow.row_scores)


@settings(max_examples=25, deadline=None)
@given(st.lists(secs(max_nodes=4, max_events=5), min_size=2, max_size=9))
def test_matrix_matches_pairs(items: list[SEC]) -> None:
    m = similarity_matrix(items)
    assert m.shape == (len(items), len(items))
    assert np.array_equal(m, m.T)
    assert np.all(np.diag(m) == 1.0)
    for i in range(len(items)):
        for j in range(len(items)):
            if i != j:
                assert m[i, j] == similarity(items[i], items[j]).similarity


# ------------------------------------------------------------------ the six fundamental SECs
def sim(a: str, b: str) -> float:
    return similarity(FUND[a], FUND[b]).similarity


def test_fundamental_matrix_expectations() -> None:
    names = list(FUND)
    m = similarity_matrix([FUND[n] for n in names])
    assert np.array_equal(m, m.T) and np.all(np.diag(m) == 1.0)
    off = m[~np.eye(len(names), dtype=bool)]
    assert off.max() < 1.0  # six different manipulations
    # the topological equivalences of Fig. 1 (Hide ~ Construct, Break ~ Take-down) are the closest pairs after
    # Destroy ~ Break, and clearly closer than unrelated pairs
    assert sim("Hide", "Construct") > sim("Hide", "Rearrange") > sim("Hide", "Break")
    assert sim("Break", "TakeDown") > sim("Break", "Construct")
    assert sim("Construct", "Hide") == max(sim("Construct", n) for n in names if n != "Construct")
    # Destroy and Break differ in one entry only (does the hand touch the new piece?)
    assert sim("Destroy", "Break") >= THRESHOLD
    assert sim("Destroy", "Break") == max(off)
    # Rearrange (one row) is far from every three-row SEC
    assert all(sim("Rearrange", n) < THRESHOLD for n in names if n != "Rearrange")


def test_time_inversion_maps_fundamentals_onto_each_other() -> None:
    assert similarity(FUND["Construct"].reversed(), FUND["TakeDown"]).similarity == 1.0
    assert similarity(FUND["Break"].reversed(), FUND["Hide"]).similarity == 1.0


def test_fixed_values_construct_take_down() -> None:
    s = similarity(FUND["Construct"], FUND["TakeDown"])
    # informative rows H-1 (equal) and 1-2 (NNTT vs TTNN: no entry equal); H-2 never changes and is dropped
    assert s.spatial == 0.5
    assert s.temporal == 0.5
    assert s.row_map == ((0, 0), (2, 2)) and s.row_scores == (1.0, 0.0)
    assert s.column_map == ((0, 0), (1, 1), (2, 2), (3, 3))


def test_parts_agree_with_the_whole() -> None:
    a, b = FUND["Destroy"], FUND["Hide"]
    s = similarity(a, b)
    assert spatial_similarity(a, b) == s.spatial
    assert temporal_similarity(a, b) == s.temporal
    assert similarity(a, b, weight=1.0).similarity == s.spatial
    assert similarity(a, b, weight=0.0).similarity == s.temporal


def test_shifted_rows_and_different_lengths() -> None:
    short = SEC.from_rows({"H,1": "NTN"})
    long = SEC.from_rows({"H,1": "NNNTTTN"})  # compresses to NTN: repeated columns are no key events
    assert similarity(short, long).similarity == 1.0
    longer = SEC.from_rows({"H,1": "NTNTN"})
    s = similarity(short, longer)
    assert s.spatial == pytest.approx(3 / 5)  # best shift: 3 equal entries over the longer length 5
    # columns: N T N aligned within N T N T N, two deletions at GAP_PENALTY each; the total is divided by
    # 2 * 3 * 5 / (3 + 5), so that the score is the mean of total / 3 and total / 5
    total = 3 - 2 * 0.25
    assert s.temporal == pytest.approx((total / 3 + total / 5) / 2)


def test_different_row_counts_average_both_directions() -> None:
    # take-down, and a third object that is touched by the second at the end
    more = SEC.from_rows({"H,1": "NTTN", "1,2": "TTNN", "2,3": "NNNT"},
                         nodes={"H": "hand", "1": "object", "2": "object", "3": "object"})
    s = similarity(more, FUND["TakeDown"])
    # H-1 and 1-2 match fully, 2-3 has no partner: 2 of 3 rows one way, 2 of 2 the other
    assert s.spatial == pytest.approx((2 / 3 + 2 / 2) / 2)
    assert s.temporal == 1.0  # the matched rows agree at every key event


def test_static_and_single_row_secs_are_defined() -> None:
    still = SEC.from_rows({"H,1": "NNN", "1,G": "TTT"})
    assert similarity(still, still).similarity == 1.0
    for other in FUND.values():
        s = similarity(still, other)
        assert 0.0 <= s.similarity < 1.0
    single = SEC.from_rows({"H,1": "T"})
    assert 0.0 <= similarity(single, FUND["Rearrange"]).similarity < 1.0
    assert similarity(single, single).similarity == 1.0


def test_always_n_rows_may_be_listed_or_left_out() -> None:
    listed = FUND["Construct"]
    omitted = SEC.from_rows({"H,1": "NTTN", "1,2": "NNTT"}, nodes=[Node("H", "hand"), Node("1"), Node("2")])
    assert similarity(listed, omitted).similarity == 1.0


def test_time_inverse_with_background_is_close() -> None:
    """Put-on-top and take-down (Fig. 9, pink): the same rows with the roles of table and saucer swapped."""
    put = load_text_file("put-on-top-renamed.sec")
    take = load_text_file("take-down.sec")
    stir = load_text_file("stir.sec")
    assert similarity(put, take).similarity > similarity(put, stir).similarity
    assert similarity(put, take).similarity >= THRESHOLD


def test_roles_weigh_rows_of_different_kinds() -> None:
    put = load_text_file("put-on-top-renamed.sec")
    take = load_text_file("take-down.sec")
    with_roles = similarity(put, take)
    without = similarity(put, take, roles=False)
    # without roles put-on-top is take-down with the table and the saucer swapped
    assert without.similarity == 1.0
    assert with_roles.similarity < without.similarity
    # the hand's row still matches the hand's row
    pairs = {(put.rows[i].pair, take.rows[j].pair) for i, j in with_roles.row_map}
    assert (("R", "b"), ("hand", "cup")) in pairs


def test_tied_rows_use_an_assignment_not_permutations() -> None:
    """12 rows of which many are equally good partners: the C++ port needs 162 s; this must be instant."""
    nodes = [Node("H", "hand")] + [Node(f"o{i}") for i in range(12)]
    pattern = ["NTNTNTNTNTNTNTNTNTNT", "NNTTNNTTNNTTNNTTNNTT", "NTTNNTTNNTTNNTTNNTTN"]
    a = SEC.from_rows({f"H,o{i}": pattern[i % 3] for i in range(12)}, nodes=nodes)
    b = SEC.from_rows({f"H,o{i}": pattern[(i + 1) % 3][::-1] for i in range(12)}, nodes=nodes)
    assert a.shape == (12, 20)
    s = similarity(a, b)
    assert 0.0 < s.similarity < 1.0
    assert len(s.row_map) == 12 and len({i for i, _ in s.row_map}) == 12
    assert similarity(a, scramble(a, 3)).similarity == 1.0
    assert fields(similarity(b, a)) == fields(s)


def test_correspondence_covers_rows_and_columns() -> None:
    c = correspond(encode(FUND["Construct"], informative=False), encode(FUND["TakeDown"], informative=False))
    assert [(i, j) for i, j, _ in c.rows] == [(0, 0), (1, 1), (2, 2)]
    assert [(k, l) for k, l, _ in c.columns] == [(0, 0), (1, 1), (2, 2), (3, 3)]


def test_bad_weight_is_refused() -> None:
    with pytest.raises(ValueError, match="weight"):
        similarity(FUND["Construct"], FUND["Hide"], weight=1.5)


def test_matrix_with_workers_equals_serial() -> None:
    items = [scramble(s, k) for k, s in enumerate(FUND.values())] + list(FUND.values())
    serial = similarity_matrix(items)
    parallel = similarity_matrix(items, workers=2)
    assert np.array_equal(serial, parallel)
    done: list[int] = []
    similarity_matrix(items, progress=done.append)
    assert len(done) == len(items)


def test_events_metadata_is_ignored() -> None:
    a = FUND["Hide"]
    timed = a.replace(events=[Event(time=float(k)) for k in range(a.n_events)])
    assert similarity(a, timed).similarity == 1.0


def load_text_file(name: str) -> SEC:
    return load_text(DATA / name)


# ------------------------------------------------------------------ events mode
@SETTINGS
@given(secs(), secs(), st.integers(0, 10_000))
def test_events_mode_properties(a: SEC, b: SEC, seed: int) -> None:
    ab, ba = similarity(a, b, mode="events"), similarity(b, a, mode="events")
    assert fields(ab) == fields(ba)
    assert all(0.0 <= v <= 1.0 for v in fields(ab))
    assert fields(similarity(a, scramble(a, seed), mode="events")) == (1.0, 1.0, 1.0)
    assert fields(similarity(scramble(a, seed), scramble(b, seed + 1), mode="events")) == fields(ab)


def test_events_mode_tolerates_events_of_other_rows() -> None:
    """A noise segment that flickers adds key events to every row; each row's own changes stay the same."""
    clean = SEC.from_rows({"H,1": "NTTN", "1,2": "NNTT"}, nodes={"H": "hand", "1": "object", "2": "object"})
    noisy = SEC.from_rows({"H,1": "NTTTTTN", "1,2": "NNNNTTT", "2,x": "NTNTNNN"},
                          nodes={"H": "hand", "1": "object", "2": "object", "x": "object"})
    rel = similarity(clean, noisy)
    ev = similarity(clean, noisy, mode="events")
    assert ev.spatial > rel.spatial
    # the two real rows match perfectly by their changes (N T N, N T); the flickering row has no partner
    assert sorted(ev.row_scores) == [1.0, 1.0]
    assert ev.spatial == pytest.approx((2 / 2 + 2 / 3) / 2)


def test_events_mode_row_similarity_is_per_pair() -> None:
    # N T N against N T N T N: 3 of 5 at the best placement, whatever the SECs' key-event counts
    a = SEC.from_rows({"H,1": "NNNTTTNNN"})
    b = SEC.from_rows({"H,1": "NTNTN"})
    assert similarity(a, b, mode="events").spatial == pytest.approx(3 / 5)
    with pytest.raises(ValueError, match="mode"):
        similarity(a, b, mode="derivative")


def test_too_large_is_a_clear_error(monkeypatch: pytest.MonkeyPatch) -> None:
    import sec_format.recognition.similarity as sim_module

    monkeypatch.setattr(sim_module, "MAX_PAIRS", 100)
    wide = SEC.from_rows({f"H,o{i}": "NTN" if i % 2 else "NNT" for i in range(11)},
                         nodes=[Node("H", "hand")] + [Node(f"o{i}") for i in range(11)])
    with pytest.raises(ValueError, match="too large to compare: 11 x 11"):
        similarity(wide, wide)
    assert similarity(wide, FUND["Rearrange"]).similarity < 1.0  # 11 x 1 rows is fine


def test_blocks_give_the_same_numbers(monkeypatch: pytest.MonkeyPatch) -> None:
    """Large comparisons run in blocks of rows; tiny blocks must not change a number."""
    import sec_format.recognition.similarity as sim_module

    nodes = [Node("H", "hand")] + [Node(f"o{i}") for i in range(9)]
    rows_a = {f"H,o{i}": ["NTNTNN", "NNTTNN", "NTTTNN"][i % 3] for i in range(9)}
    rows_b = {f"H,o{i}": ["NTNN", "NTTN", "NNTN"][i % 3] for i in range(9)}
    rows_a.update({f"o{i},o{i + 1}": ["TTNNNN", "NNNTTT"][i % 2] for i in range(8)})
    a = SEC.from_rows(rows_a, nodes=nodes)
    b = SEC.from_rows(rows_b, nodes=nodes)
    assert encode(a).shape[0] > 3  # the numpy path, not the small one
    for mode in ("relations", "events"):
        sim_module.clear_cache()
        whole = similarity(a, b, mode=mode)
        monkeypatch.setattr(sim_module, "_BLOCK", 1)
        sim_module.clear_cache()
        blocks = similarity(a, b, mode=mode)
        monkeypatch.undo()
        assert fields(blocks) == fields(whole)
        assert blocks.row_map == whole.row_map
