"""Canonical JSON and the text table: reading, writing, byte-stable round trips, bad input."""

from __future__ import annotations

import io
import json
from pathlib import Path

import pytest
from hypothesis import given, settings
from strategies import documents

import sec_format as sf
from sec_format import SEC, Annotation, Event, InvalidSEC, Pose, ReadError, Trajectory

DATA = Path(__file__).parent / "data"


@pytest.mark.parametrize("path", sorted((DATA / "fundamental").glob("*.json")), ids=lambda p: p.stem)
def test_canonical_file_rewrites_to_the_same_bytes(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    assert sf.dumps(sf.loads(text)) == text


def test_spec_example_document_reads_and_canonicalises() -> None:
    doc = {
        "format": "sec", "version": "1.0", "id": "stir-01", "label": "stirring tea",
        "nodes": [{"id": "hand", "role": "hand"}, {"id": "spoon", "role": "tool", "label": "spoon"},
                  {"id": "cup", "role": "object"}, {"id": "table", "role": "background"}],
        "events": [{"time": 0.0}, {"time": 1.25}, {"time": 4.8}],
        "rows": [{"pair": ["hand", "cup"], "relations": "NTN"}, {"pair": ["cup", "table"], "relations": "TTT"}],
        "annotations": [{"event": 1, "node": "hand",
                         "pose": {"position": [0, 0, 0.1], "orientation": [0, 0, 0, 1], "frame": "cup"},
                         "trajectory": {"pattern": "circular", "dynamic": False}, "hand_shape": "point"}],
        "manipulation": "Stir",
    }
    sec = sf.loads(json.dumps(doc))
    assert sec.node("spoon").label == "spoon" and sec.manipulation == "Stir"
    assert sec.annotations[0].pose.frame == "cup" and sec.annotations[0].trajectory.pattern == "circular"
    text = sf.dumps(sec)
    assert json.loads(text) == doc  # the canonical form holds the same data
    assert sf.dumps(sf.loads(text)) == text
    # stable key order
    assert list(json.loads(text)) == ["format", "version", "id", "label", "nodes", "events", "rows",
                                      "annotations", "manipulation"]


def test_relations_as_lists_and_codes_are_written_as_strings() -> None:
    doc = {"format": "sec", "nodes": [{"id": "H", "role": "hand"}, {"id": "1"}],
           "rows": [{"pair": ["H", "1"], "relations": [0, 2, 0]}]}
    assert json.loads(sf.dumps(sf.loads(json.dumps(doc))))["rows"][0]["relations"] == "NTN"
    doc["rows"][0]["relations"] = ["N", "T", "N"]
    assert sf.loads(json.dumps(doc)).row("H", "1") == "NTN"


def test_load_and_dump_paths_and_streams(tmp_path: Path) -> None:
    sec = sf.load(DATA / "fundamental" / "construct.json")
    out = tmp_path / "c.json"
    sf.dump(sec, out)
    assert sf.load(out) == sec
    buf = io.StringIO()
    sf.dump(sec, buf)
    assert sf.load(io.StringIO(buf.getvalue())) == sec
    assert sf.load(io.BytesIO(buf.getvalue().encode())) == sec


def test_dump_is_atomic_on_failure(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "c.json"
    out.write_text("precious")
    import os

    def boom(*a: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OSError):
        sf.dump(sf.load(DATA / "fundamental" / "construct.json"), out)
    assert out.read_text() == "precious"
    assert [p.name for p in tmp_path.iterdir()] == ["c.json"]  # no temporary file left behind


def test_invalid_documents_raise_with_all_problems_and_the_file() -> None:
    doc = {"format": "sec", "nodes": [{"id": "H", "role": "hand"}, {"id": "1"}, {"id": "1"}],
           "rows": [{"pair": ["H", "1"], "relations": "NTN"}, {"pair": ["1", "H"], "relations": "NTN"},
                    {"pair": ["H", "x"], "relations": "NTN"}]}
    with pytest.raises(InvalidSEC) as info:
        sf.loads(json.dumps(doc), file="bad.json")
    codes = sorted(d.code for d in info.value.diagnostics)
    assert codes == ["duplicate-node", "duplicate-pair", "undeclared-node"]
    assert all(d.location.file == "bad.json" for d in info.value.diagnostics)


@pytest.mark.parametrize("text,code", [
    ("{", "bad-json"), ("", "bad-json"), ("[" * 50000 + "]" * 50000, "bad-json"), ('{"a": NaN}', "bad-json"),
])
def test_unreadable_text(text: str, code: str) -> None:
    with pytest.raises(ReadError) as info:
        sf.loads(text, file="x.json")
    assert info.value.diagnostics[0].code == code


def test_binary_and_huge_files(tmp_path: Path) -> None:
    from sec_format.core.document import read_text_file

    garbage = tmp_path / "g.json"
    garbage.write_bytes(bytes(range(256)) * 10)
    with pytest.raises(ReadError, match="binary"):
        sf.load(garbage)
    big = tmp_path / "big.json"
    big.write_bytes(b" " * 2048)
    with pytest.raises(ReadError, match="larger than the limit"):
        read_text_file(big, max_bytes=1024)
    with pytest.raises(ReadError, match="no such file"):
        sf.load(tmp_path / "missing.json")


def test_fast_reader_agrees_with_the_validator_on_every_bad_file() -> None:
    """Whatever the schema-based validator rejects, load rejects too (and the other way round)."""
    for path in sorted((DATA / "bad").glob("*.json")):
        if path.name.startswith(("bad-json", "not-text")):
            continue
        doc = json.loads(path.read_text(encoding="utf-8"))
        errors = [d for d in sf.iter_errors(doc, rules=()) if d.is_error]
        assert errors, path
        with pytest.raises(InvalidSEC):
            sf.loads(json.dumps(doc))


# ------------------------------------------------------------------ the text table
@pytest.mark.parametrize("path", sorted((DATA / "text").glob("*.sec")), ids=lambda p: p.stem)
def test_text_table_files_match_their_json(path: Path) -> None:
    sec = sf.load_text(path)
    assert sec == sf.load(DATA / "fundamental" / f"{path.stem}.json")
    assert sf.dumps_text(sec) == path.read_text()


def test_text_table_hand_written() -> None:
    text = """
    # put the cup on the saucer
    id: put-01
    nodes: hand=hand cup saucer table=background
    times: 0 1.5 2.0 3.1
    hand  cup     N T T N   # the grasp
    cup   saucer  NNTT
    cup   table   9 0 0 0
    """
    s = sf.loads_text(text)
    assert s.id == "put-01" and s.node("table").role == "background" and s.node("cup").role == "object"
    assert s.row("cup", "saucer") == "NNTT" and s.row("table", "cup") == "ANNN"
    assert [e.time for e in s.events] == [0.0, 1.5, 2.0, 3.1]
    assert sf.loads_text(sf.dumps_text(s)) == s


def test_text_table_infers_hand_and_background_without_header() -> None:
    s = sf.loads_text("H 1 N T N\n1 G T T T\n")
    assert s.node("H").role == "hand" and s.node("G").role == "background" and s.node("1").role == "object"


@pytest.mark.parametrize("text,code,line", [
    ("hand cup N X N\n", "bad-relation", 1),
    ("hand cup\n", "text-syntax", 1),
    ("hand cup NTN\nnodes: hand=hand\n", "text-syntax", 2),
    ("nodes: hand=foot\nhand cup NTN\n", "text-syntax", 1),
    ("nodes: hand=hand\nhand cup NTN\n", "undeclared-node", 2),
    ("times: 0 1\nhand cup NTN\n", "text-syntax", 1),
    ("hand cup NTN\nhand box NT\n", "row-length", 2),
])
def test_text_table_errors_name_the_line(text: str, code: str, line: int) -> None:
    with pytest.raises(ReadError) as info:
        sf.loads_text(text, file="t.sec")
    d = info.value.diagnostics[0]
    assert d.code == code and d.location.line == line and d.location.file == "t.sec"


def test_text_table_bad_chain_names_the_line() -> None:
    with pytest.raises(InvalidSEC) as info:
        sf.loads_text("H 1 NTTN\nH 2 NNNN\n1 2 NANN\n", file="t.sec")
    d = info.value.diagnostics[0]
    assert d.code == "absence-inconsistent" and d.location.line == 3 and d.location.event == 1


def test_text_losses_reported() -> None:
    from sec_format.core.textformat import text_losses

    s = SEC.from_rows({"hand,cup": "NTN"}, annotations=[Annotation(1, node="hand", hand_shape="flat")])
    assert text_losses(s) == ["1 annotations"]
    assert text_losses(sf.load(DATA / "fundamental" / "construct.json")) == []
    with pytest.raises(ValueError):
        sf.dumps_text(SEC.from_rows({("my hand", "cup"): "NTN"}))


def test_full_document_with_everything_round_trips() -> None:
    s = SEC.from_rows(
        {"hand,cup": "NTTN", "cup,saucer": "NNTT"},
        nodes=[sf.Node("hand", "hand"), sf.Node("cup", "object", "a cup"), sf.Node("saucer")],
        events=[Event(0.0, 0, 0.5), Event(1.0, 30, 1.0, {"note": "grasp"}), Event(2.0, 60), Event(3.5, 90)],
        annotations=[Annotation(2, pair=("cup", "saucer"), pose=Pose((0, 0, 0.02), (0, 0, 0, 1), "saucer")),
                     Annotation(1, node="hand", trajectory=Trajectory("linear", False, (0.1, 0, 0), 0.5), hand_shape="grasp")],
        id="x", label="ünïcode", manipulation="PutOnTop", meta={"source": "test", "n": [1, 2]},
    )
    text = sf.dumps(s)
    back = sf.loads(text)
    assert back == s and sf.dumps(back) == text


@settings(max_examples=200, deadline=None)
@given(documents(xml_safe=False))
def test_any_document_round_trips_through_canonical_json(sec: SEC) -> None:
    text = sf.dumps(sec)
    back = sf.loads(text)
    assert back == sec
    assert sf.dumps(back) == text
    assert not [d for d in sf.iter_errors(json.loads(text), rules=()) if d.is_error]
