"""MANIAC legacy files: SEC.dat, the key-frame GraphML.xml, recording folders and the data-set tree."""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from sec_format.cli import cli
from sec_format.converters.maniac import (
    compare_legacy, read_keyframe_xml, read_maniac, read_maniac_dataset, read_sec_dat,
)
from sec_format.converters.registry import detect, read
from sec_format.core.document import load
from sec_format.core.errors import ReadError


@pytest.fixture(scope="module")
def training(data_dir: Path) -> Path:
    return data_dir / "maniac" / "training"


@pytest.fixture(scope="module")
def push(training: Path) -> Path:
    return training / "PUSHING_SECs" / "Pushing_01"


# --------------------------------------------------------------------- SEC.dat
def test_sec_dat_codes_and_trailing_tabs(push: Path) -> None:
    sec = read_sec_dat(push / "SEC.dat")
    assert sec.node_ids == ("2", "5", "11", "7")  # order of first appearance
    assert sec.row("2", "5") == "TTTT"  # 1 = touching (not 2 as in the SEC papers)
    assert sec.row("5", "11") == "NTTN"
    assert sec.row("2", "7") == "AATA"  # 9 = absent
    assert sec.events[0].frame is None and all(n.role == "object" for n in sec.nodes)


@pytest.mark.parametrize("name, line, words", [
    ("bad_code_SEC.dat", 2, "code 2"),
    ("ragged_SEC.dat", 2, "has 2 key events"),
    ("duplicate_pair_SEC.dat", 2, "listed twice"),
    ("short_SEC.dat", 1, "segA segB"),
    ("empty_field_SEC.dat", 1, "empty field 4"),
])
def test_bad_sec_dat(data_dir: Path, name: str, line: int, words: str) -> None:
    path = data_dir / "maniac" / "hostile" / name
    with pytest.raises(ReadError, match=words) as info:
        read_sec_dat(path)
    assert info.value.location.line == line and info.value.location.file == str(path)


# ----------------------------------------------------------------- GraphML.xml
def test_keyframes_give_labels_roles_frames_and_poses(push: Path) -> None:
    sec = read_keyframe_xml(push / "GraphML.xml")
    assert [(n.id, n.role, n.label) for n in sec.nodes] == [
        ("2", "object", None), ("5", "object", "Box"), ("11", "hand", "Hand"), ("7", "object", None)]
    assert [e.frame for e in sec.events] == [10, 20, 35, 41]
    assert sec.row("5", "11") == "NTTN" and sec.row("2", "7") == "AATA" and sec.row("11", "7") == "AANA"
    pose = {(a.event, a.node): a for a in sec.annotations}
    assert pose[(2, "7")].pose.position == (0.5, 0.4, 1.2)
    assert pose[(0, "11")].extra == {"position_units": "m"}
    assert (0, "7") not in pose  # absent segments have no pose
    assert sec.meta["maniac"]["position_units"] == "m"
    assert sec.meta["maniac"]["unseen_objects"] == {"12": "Hand"}  # listed, never in a key frame


def test_pixel_recording_duplicate_objects_and_disappearing_segment(training: Path) -> None:
    sec = read_maniac(training / "HIDING_SECs" / "Hiding_01")
    assert sec.id == "Hiding_01" and sec.label == "hiding"
    m = sec.meta["maniac"]
    assert m["position_units"] == "px" and "sec_dat" not in m
    assert m["duplicate_objects"] == {"9": ["Hand", "Arm"]}
    assert sec.node("9").role == "hand" and sec.node("9").label == "Hand"  # the first label is kept
    assert sec.row("3", "4") == "NNAA"  # the ball is hidden under the bowl
    assert sec.annotations[0].extra["position_units"] == "px"


@pytest.mark.parametrize("name, code, line", [
    ("dangling_GraphML.xml", "dangling-edge", 7),
    ("bad_relation_GraphML.xml", "bad-value", 7),
    ("duplicate_node_GraphML.xml", "duplicate-id", 6),
    ("truncated_GraphML.xml", "xml-syntax", 11),
    ("not_maniac_GraphML.xml", "not-maniac", 2),
    ("xxe_GraphML.xml", "xml-doctype", 2),
])
def test_bad_keyframe_files(data_dir: Path, name: str, code: str, line: int) -> None:
    path = data_dir / "maniac" / "hostile" / name
    with pytest.raises(ReadError) as info:
        read_keyframe_xml(path)
    assert info.value.diagnostics[0].code == code
    assert info.value.location.line == line and info.value.location.file == str(path)
    r = CliRunner().invoke(cli, ["show", "--from", "maniac", str(path)])
    assert r.exit_code == 2 and "Traceback" not in r.output and f"{path}:{line}" in r.output


# ------------------------------------------------------------------ both files
def test_folder_reads_keyframes_and_checks_sec_dat(push: Path) -> None:
    sec = read_maniac(push)
    assert sec.id == "Pushing_01" and sec.label == "pushing"
    assert sec.meta["maniac"]["sec_dat"] == {
        "dat_columns": 4, "keyframe_columns": 4, "offset": 0, "disagreements": 0,
        "same_segments": True, "same_pairs": True, "same_row_order": True}
    dat = read_sec_dat(push / "SEC.dat")
    # the same chain: same rows in the same order, same relations
    assert [r.pair for r in sec.rows] == [r.pair for r in dat.rows]
    assert all(sec.row(*r.pair) == r.relations for r in dat.rows)
    assert sec.same_chain(dat.replace(nodes=sec.nodes))


def test_sec_dat_with_leading_columns_is_aligned(training: Path) -> None:
    """Like the real Cutting_07: SEC.dat has a column before the first stored key frame."""
    folder = training / "CUTTING_SECs" / "Cutting_07"
    kf = read_maniac(folder)
    assert kf.n_events == 3 and kf.meta["maniac"]["sec_dat"]["offset"] == 1
    assert kf.meta["maniac"]["sec_dat"]["disagreements"] == 0
    dat = read_maniac(folder, source="dat")
    assert dat.n_events == 4 and dat.meta["maniac"]["source"] == "SEC.dat"
    assert [e.frame for e in dat.events] == [None, 500, 520, 560]
    assert dat.node("8").role == "hand" and dat.node("6").label == "Cucumber"
    assert {a.event for a in dat.annotations} == {1, 2, 3}
    assert dat[1:] .same_chain(kf)
    cmp = compare_legacy(read_sec_dat(folder / "SEC.dat"), read_keyframe_xml(folder / "GraphML.xml"))
    assert cmp.offset == 1 and not cmp.agree


def test_registry_detects_maniac_inputs(push: Path) -> None:
    assert detect(push).name == "maniac"
    assert detect(push / "SEC.dat").name == "maniac" and detect(push / "GraphML.xml").name == "maniac"
    assert read(push / "SEC.dat").n_events == 4
    assert read(push / "GraphML.xml").node("11").role == "hand"


def test_dataset_tree(training: Path) -> None:
    items = read_maniac_dataset(training)
    assert [(label, path.name) for label, path, _ in items] == [
        ("cutting", "Cutting_07"), ("hiding", "Hiding_01"), ("pushing", "Pushing_01")]
    assert all(sec.label == label for label, _, sec in items)
    with pytest.raises(ReadError, match="no MANIAC recordings"):
        read_maniac_dataset(training / "PUSHING_SECs" / "Pushing_01")


def test_cli_on_a_recording_folder(push: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    r = runner.invoke(cli, ["show", str(push), "--no-color"])
    assert r.exit_code == 0 and "Pushing_01" in r.output and "11 (hand, Hand)" in r.output and "frame" in r.output
    r = runner.invoke(cli, ["validate", "--structure-only", str(push)])
    assert r.exit_code == 0, r.output
    out = tmp_path / "out.json"
    r = runner.invoke(cli, ["convert", str(push), str(out)])
    assert r.exit_code == 0, r.output
    assert load(out) == read_maniac(push)
    r = runner.invoke(cli, ["convert", str(push), str(tmp_path / "p.graphml")])
    assert r.exit_code == 0 and read(tmp_path / "p.graphml") == read_maniac(push)
    r = runner.invoke(cli, ["convert", "--from", "maniac", str(push / "SEC.dat"), str(tmp_path / "d.json")])
    assert r.exit_code == 0, r.output


# ------------------------------------------------------------------- real data
def test_all_80_training_recordings_load(maniac_dir: Path) -> None:
    items = read_maniac_dataset(maniac_dir)
    assert len(items) == 80
    assert len({label for label, _, _ in items}) == 8
    with_dat = [sec for _, _, sec in items if "sec_dat" in sec.meta["maniac"]]
    assert len(with_dat) == 46
    agree = [s.id for s in with_dat if s.meta["maniac"]["sec_dat"]["disagreements"] == 0
             and s.meta["maniac"]["sec_dat"]["dat_columns"] == s.meta["maniac"]["sec_dat"]["keyframe_columns"]
             and s.meta["maniac"]["sec_dat"]["same_row_order"]]
    assert len(agree) == 45
    odd = [s for s in with_dat if s.id not in agree]
    assert [s.id for s in odd] == ["Cutting_07"]
    assert odd[0].meta["maniac"]["sec_dat"]["offset"] == 2 and odd[0].meta["maniac"]["sec_dat"]["disagreements"] == 0
    sizes = [(len(s.nodes), s.n_events) for _, _, s in items]
    assert min(n for n, _ in sizes) == 2 and max(n for n, _ in sizes) == 24
    assert min(k for _, k in sizes) == 4 and max(k for _, k in sizes) == 72
    units = {s.meta["maniac"]["position_units"] for _, _, s in items}
    assert units == {"m", "px"}
    # some recordings label no segment Hand
    assert sorted(s.id for _, _, s in items if not s.hands) == ["Pushing_05", "Pushing_07", "Pushing_09", "Stirring_10"]


def test_real_recording_round_trips_through_sheets(maniac_dir: Path, tmp_path: Path) -> None:
    from sec_format.converters.graphml import read_graphml, write_graphml

    sec = read_maniac(maniac_dir / "STIRRING_SECs" / "Stirring_03")
    write_graphml(sec, tmp_path / "s.graphml")
    assert read_graphml(tmp_path / "s.graphml") == sec
