"""The SEC model: building, reading, operations, equivalence and segments."""

from __future__ import annotations

import random
from pathlib import Path

import networkx as nx
import pytest

import sec_format as sf
from sec_format import SEC, Annotation, Event, InvalidSEC, Node, Pose, Trajectory
from sec_format.core.document import from_document, to_document

FUND = Path(__file__).parent / "data" / "fundamental"


@pytest.fixture(scope="module")
def six() -> dict[str, SEC]:
    return {p.stem: sf.load(p) for p in sorted(FUND.glob("*.json"))}


def test_the_six_fundamental_files_load_as_printed(six: dict[str, SEC]) -> None:
    assert set(six) == {"rearrange", "destroy", "break", "take-down", "hide", "construct"}
    assert six["rearrange"].shape == (1, 3)
    for name in ("destroy", "break", "take-down", "hide", "construct"):
        assert six[name].shape == (3, 4)
    assert six["construct"].row("1", "2") == "NNTT"
    assert six["destroy"].row("2", "H") == "AATN"  # unordered pairs


def test_build_from_string_keys_lists_and_numeric_codes() -> None:
    a = SEC.from_rows({"hand,cup": "NTN"})
    b = SEC.from_rows([["hand", "cup", ["N", "T", "N"]]])
    c = SEC.from_rows({("hand", "cup"): [0, 2, 0]})
    d = SEC.from_rows({"hand cup": "010"}, codes="maniac")
    assert a == b == c == d
    assert a.node("hand").role == "hand" and a.node("cup").role == "object"


def test_numeric_code_1_is_overlap_under_sec_codes() -> None:
    with pytest.raises(InvalidSEC, match="overlapping"):
        SEC.from_rows({"H,1": [0, 1, 0]})


def test_row_column_and_unlisted_pairs(six: dict[str, SEC]) -> None:
    s = SEC.from_rows({"H,1": "NTTN", "H,2": "AATN"}, nodes={"H": "hand", "1": "object", "2": "object"})
    assert s.column(1) == {("H", "1"): "T", ("H", "2"): "A"}
    assert s.column(-1) == {("H", "1"): "N", ("H", "2"): "N"}
    # an unlisted pair is N where both nodes are present, A otherwise
    assert s.row("1", "2") == "AANN"
    with pytest.raises(IndexError):
        s.column(4)
    with pytest.raises(KeyError):
        s.row("H", "nobody")


def test_presence_is_derived_from_rows(six: dict[str, SEC]) -> None:
    d = six["destroy"]
    assert d.presence() == {"H": "1111", "1": "1111", "2": "0011"}
    assert d.present(0) == {"H", "1"}
    assert six["hide"].present(3) == {"H", "1"}


def test_graph_at_key_event(six: dict[str, SEC]) -> None:
    g = six["construct"].graph(2)
    assert isinstance(g, nx.Graph)
    assert set(g.nodes) == {"H", "1", "2"}
    assert {frozenset(e) for e in g.edges} == {frozenset(("H", "1")), frozenset(("1", "2"))}
    assert g.nodes["H"]["role"] == "hand"
    graphs = six["destroy"].graphs()
    assert [sorted(x.nodes) for x in graphs] == [["1", "H"], ["1", "H"], ["1", "2", "H"], ["1", "2", "H"]]
    assert [x.number_of_edges() for x in graphs] == [0, 1, 2, 0]


def test_compressed_merges_repeated_columns_and_keeps_annotations() -> None:
    s = SEC.from_rows({"H,1": "NTTTN", "1,2": "NNNTT"}, events=[{"time": t} for t in (0, 1, 2, 3, 4)],
                      annotations=[Annotation(2, node="H", hand_shape="grasp")])
    c = s.compressed()
    assert [r.relations for r in c.rows] == ["NTTN", "NNTT"]
    assert [e.time for e in c.events] == [0, 1, 3, 4]
    assert c.annotations[0].event == 1  # the merged column's annotation moved to the column that absorbed it
    assert c.compressed() is c


def test_informative_drops_static_rows_and_orphan_nodes() -> None:
    s = SEC.from_rows({"H,1": "NTN", "1,G": "TTT", "H,G": "NNN", "2,3": "TTT"},
                      nodes={"H": "hand", "1": "object", "G": "background", "2": "object", "3": "object"},
                      annotations=[Annotation(1, node="G", hand_shape="flat"), Annotation(1, node="H", hand_shape="flat")])
    inf = s.informative()
    assert [r.pair for r in inf.rows] == [("H", "1")]
    assert inf.node_ids == ("H", "1")
    assert [a.node for a in inf.annotations] == ["H"]
    with pytest.raises(InvalidSEC):
        SEC.from_rows({"a,b": "NNN"}).informative()


def test_reversed_is_time_inversion(six: dict[str, SEC]) -> None:
    assert six["construct"].reversed().same_chain(six["take-down"])
    assert six["hide"].reversed().same_chain(six["break"])
    s = SEC.from_rows({"H,1": "NTN"}, events=[{"time": 0.0}, {"time": 1.0}, {"time": 3.0}],
                      annotations=[Annotation(0, node="H")])
    r = s.reversed()
    assert [e.time for e in r.events] == [0.0, 2.0, 3.0]
    assert r.annotations[0].event == 2
    assert r.reversed() == s


def test_relabeled_renames_everything_and_stays_equivalent(six: dict[str, SEC]) -> None:
    s = six["construct"].replace(annotations=[Annotation(3, node="1", pose=Pose((0, 0, 0.1), None, "2"))])
    r = s.relabeled({"H": "hand", "1": "cup", "2": "saucer"})
    assert r.row("cup", "saucer") == "NNTT"
    assert r.annotations[0].node == "cup" and r.annotations[0].pose.frame == "saucer"
    assert r.equivalent(s)
    with pytest.raises(ValueError):
        s.relabeled({"1": "2"})


def test_slicing_by_key_events(six: dict[str, SEC]) -> None:
    s = six["destroy"][1:3]
    assert s.shape == (3, 2) and s.row("H", "2") == "AT"
    with pytest.raises(IndexError):
        six["destroy"][3:1]


def _shuffled_copy(sec: SEC, rng: random.Random) -> SEC:
    ids = list(sec.node_ids)
    new = [f"n{i}" for i in range(len(ids))]
    rng.shuffle(new)
    mapping = dict(zip(ids, new))
    rows = list(sec.rows)
    rng.shuffle(rows)
    rows = [sf.Row(tuple(reversed(r.pair)) if rng.random() < 0.5 else r.pair, r.relations) for r in rows]
    nodes = list(sec.nodes)
    rng.shuffle(nodes)
    return sec.replace(rows=rows, nodes=nodes).relabeled(mapping)


@pytest.mark.parametrize("name", ["rearrange", "destroy", "break", "take-down", "hide", "construct"])
def test_equivalent_up_to_renaming_and_row_order(six: dict[str, SEC], name: str) -> None:
    rng = random.Random(name)
    s = six[name]
    for _ in range(5):
        assert _shuffled_copy(s, rng).equivalent(s)


def test_equivalent_distinguishes_the_six(six: dict[str, SEC]) -> None:
    names = sorted(six)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not six[a].equivalent(six[b]), (a, b)


def test_equivalent_respects_roles_and_implicit_rows() -> None:
    a = SEC.from_rows({"H,1": "NTTN", "1,2": "NNTT"}, nodes={"H": "hand", "1": "object", "2": "object"})
    explicit = a.replace(rows=list(a.rows) + [sf.Row(("H", "2"), "NNNN")])
    assert explicit.equivalent(a)  # an always-N row may be left out
    swapped = SEC.from_rows({"H,1": "NTTN", "1,2": "NNTT"}, nodes={"H": "object", "1": "hand", "2": "object"})
    assert not swapped.equivalent(a)  # same graph, but the hand is another node


def test_segments_split_at_free_hand() -> None:
    # pick up, put down; then push another object: two primitives
    s = SEC.from_rows({"hand,cup": "NTTNNN", "cup,table": "TNTTTT", "hand,box": "NNNNTN", "box,table": "TTTTTT"},
                      nodes={"hand": "hand", "cup": "object", "box": "object", "table": "background"})
    segs = s.segments()
    assert [(g.hand, g.start, g.stop) for g in segs] == [("hand", 0, 4), ("hand", 3, 6)]
    assert segs[0].sec.row("hand", "cup") == "NTTN"
    assert segs[1].sec.row("hand", "box") == "NTN"


def test_segments_per_hand_and_without_hands() -> None:
    s = SEC.from_rows({"left,cup": "NTN", "right,box": "NNT"}, nodes={"left": "hand", "right": "hand", "cup": "object", "box": "object"})
    segs = s.segments()
    assert [(g.hand, g.start, g.stop) for g in segs] == [("left", 0, 3), ("right", 0, 3)]
    assert "left" not in segs[1].sec.node_ids
    plain = SEC.from_rows({"a,b": "NTN"}, nodes={"a": "object", "b": "object"})
    assert [(g.hand, g.start, g.stop) for g in plain.segments()] == [(None, 0, 3)]


def test_immutable_and_cheap_copies(six: dict[str, SEC]) -> None:
    s = six["construct"]
    with pytest.raises(AttributeError):
        s.rows = ()  # type: ignore[misc]
    with pytest.raises(Exception):
        s.rows[0].relations = "TTTT"  # type: ignore[misc]
    c = s.replace(label="copy")
    assert c.rows is s.rows and c.nodes is s.nodes  # parts are shared, not copied


def test_constructor_collects_every_problem() -> None:
    with pytest.raises(InvalidSEC) as info:
        SEC([Node("a"), Node("a", "foot")], [sf.Row(("a", "x"), "NT"), sf.Row(("a", "a"), "N")])
    codes = sorted(d.code for d in info.value.diagnostics)
    assert codes == ["bad-role", "duplicate-node", "row-length", "self-pair", "undeclared-node"]


def test_annotations_full_round_through_dict() -> None:
    ann = Annotation(1, node="hand", pose=Pose((0.0, 0.0, 0.1), (0.0, 0.0, 0.0, 1.0), "cup"),
                     trajectory=Trajectory("circular", False, 0.2, None, (0, 0, 0), (1, 1, 1)), hand_shape="point",
                     extra={"force": 2.5})
    s = SEC.from_rows({"hand,cup": "NTN"}, events=[Event(0.0), Event(1.25, 30), Event(4.8)], annotations=[ann])
    assert from_document(to_document(s)) == s


def test_ontology_prototypes_are_the_printed_figure(six: dict[str, SEC]) -> None:
    """The ontology's six prototypes without background are the chains of Fig. 7a, as typed in tests/data."""
    from sec_format.ontology.fundamental import fundamental_secs

    from_ontology = {sec.id: sec for sec in fundamental_secs().values()}
    assert set(from_ontology) == set(six)
    for name, sec in six.items():
        assert from_ontology[name].same_chain(sec), name


def test_secs_pickle_for_worker_processes(six: dict[str, SEC]) -> None:
    import pickle

    s = six["destroy"].replace(events=[Event(0.0), Event(1.0, 3), Event(2.0), Event(3.0, extra={"k": 1})],
                               annotations=[Annotation(1, node="H", hand_shape="grasp")])
    back = pickle.loads(pickle.dumps(s))
    assert back == s and back.row("H", "2") == "AATN"


def test_segments_keep_what_a_release_causes() -> None:
    # throw on top: the hand lets go (event 2), the block lands on the other (event 3), then a new grasp
    s = SEC.from_rows({"hand,block": "NTNNNTN", "block,base": "NNNTTTT", "hand,base": "NNNNNNN"},
                      nodes={"hand": "hand", "block": "object", "base": "object"})
    assert s.contact_runs("hand") == [(1, 2), (5, 6)]
    assert s.primitive_spans("hand") == [(0, 5), (4, 7)]
    first = s.segments()[0].sec
    assert first.row("block", "base") == "NNNTT"  # the landing belongs to the throw
