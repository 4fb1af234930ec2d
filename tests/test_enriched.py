"""Enriched SECs: spatial relations from node positions as recognition evidence (issue 9, second round)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import sec_format as sf
from sec_format.recognition.cleaning import prepare
from sec_format.converters.maniac import read_maniac, read_maniac_dataset
from sec_format.recognition.enriched import enriched_relations, enriched_similarity, positions
from sec_format.core.model import SEC, Annotation, Event, Node, Pose, Row
from sec_format.recognition.models import (MODEL_VERSION, Evidence, Weights, choose_weights, evidence, learn_model, match,
                                    read_model, spatial_of, strip_labels)

SMALL = Path(__file__).parent / "data" / "maniac" / "small"


def _scene(points: list[dict[str, tuple[float, float, float]]], units: str) -> SEC:
    """Hand H holds tool t, which comes down onto object o and leaves it again."""
    nodes = [Node("H", "hand", "Hand"), Node("t", "tool", "Knife"), Node("o", "object", "Carrot")]
    rows = [Row(("H", "t"), "NTTTN"), Row(("t", "o"), "NNTNN"), Row(("H", "o"), "NNNNN")]
    anns = [Annotation(k, n, pose=Pose(p), extra={"position_units": units})
            for k, frame in enumerate(points) for n, p in frame.items()]
    return SEC(nodes, rows, events=[Event(frame=10 * k) for k in range(len(points))], annotations=anns)


#: metres, camera looking down (smaller z is higher): the tool starts 0.3 m above the carrot, comes down, leaves
DESCENT: list[dict[str, tuple[float, float, float]]] = [
    {"H": (0, 0, 0.5), "t": (0, 0, 0.6), "o": (0, 0, 0.9)},
    {"H": (0, 0, 0.6), "t": (0, 0, 0.7), "o": (0, 0, 0.9)},
    {"H": (0, 0, 0.75), "t": (0.1, 0, 0.88), "o": (0.1, 0, 0.9)},
    {"H": (0, 0, 0.6), "t": (0, 0, 0.7), "o": (0, 0, 0.9)},
    {"H": (0, 0, 0.5), "t": (0, 0, 0.6), "o": (0, 0, 0.9)}]


def test_relations_are_unit_free_and_oriented_per_unit() -> None:
    # metres, camera looking down: smaller z is higher. The tool starts 0.3 m above the carrot, comes down, leaves
    m = DESCENT
    rel = enriched_relations(_scene(m, "m"))
    assert rel["at:d"] == "GM"          # getting close, then moving apart
    assert rel["at:v"] == "O"           # the tool stays above the carrot
    assert rel["ha:v"] == "O"           # the hand above its tool
    # the same scene in image pixels (y down, 1 px = 1 mm): the same relations
    px = [{n: (1000 * x, 1000 * z, 0) for n, (x, _, z) in f.items()} for f in m]
    assert enriched_relations(_scene(px, "px")) == rel
    # unknown units: no up direction, so no above/below, but the distances still count
    none = enriched_relations(_scene(m, "furlongs"))
    assert "at:v" not in none and none["at:d"] == "GM"


def test_moving_together_and_absent_nodes() -> None:
    pts = [{"H": (0.0, 0, 0.5), "t": (0.0, 0, 0.6), "o": (0.5, 0, 0.9)},
           {"H": (0.3, 0, 0.5), "t": (0.3, 0, 0.6), "o": (0.5, 0, 0.9)},
           {"H": (0.3, 0, 0.5), "o": (0.5, 0, 0.9)}]
    rel = enriched_relations(_scene(pts + pts[-1:] * 2, "m"))
    assert rel["ha:d"] == "T-"          # hand and tool move together, then the tool is out of view
    pos, units = positions(_scene(pts + pts[-1:] * 2, "m"))
    assert units == "m" and "t" not in pos[2]


def test_similarity_of_relation_rows() -> None:
    a = {"at:d": "SGMS", "at:v": "L"}
    assert enriched_similarity(a, a) == 1.0
    assert enriched_similarity(a, {"ht:d": "G"}) == 0.0
    assert enriched_similarity(a, {}) is None and enriched_similarity({}, {}) is None
    assert 0 < enriched_similarity(a, {"at:d": "SGS", "at:v": "L"}) < 1


def test_real_recording_has_relations_and_labels_do_not_matter() -> None:
    sec = prepare(read_maniac(SMALL / "CHOPPING_SECs" / "Chopping_01"), clean=True)
    rel = spatial_of(sec)
    assert {"ha:d", "at:d", "at:v"} <= set(rel)
    assert all(set(v) <= set("GMTSOUL-") for v in rel.values())
    bare = prepare(strip_labels(read_maniac(SMALL / "CHOPPING_SECs" / "Chopping_01")), clean=True)
    assert spatial_of(bare)  # without labels the roles come from the graph, the positions are still there


def test_model_files_keep_the_relations_and_version_2_files_still_load(tmp_path: Path) -> None:
    items = [(lab, s) for lab, _, s in read_maniac_dataset(SMALL)]
    chop = learn_model([s for lab, s in items if lab == "chopping"], "chopping")
    assert all(spatial_of(e) for e in chop.exemplars)
    path = tmp_path / "chopping.json"
    sf.dump(chop.to_sec(), path)
    doc = json.loads(path.read_text())
    assert doc["meta"]["recognition"]["version"] == MODEL_VERSION == 3
    back = read_model(sf.load(path))
    assert [spatial_of(e) for e in back.exemplars] == [spatial_of(e) for e in chop.exemplars]
    # a version-2 file (no relations in its exemplars) loads; its spatial evidence is neutral
    doc["meta"]["recognition"]["version"] = 2
    for ex in doc["meta"]["recognition"]["exemplars"]:
        ex.pop("spatial")
    old = tmp_path / "old.json"
    old.write_text(json.dumps(doc))
    m2 = read_model(sf.load(old))
    e = evidence(items[0][1], m2)
    assert e.spatial == () and e.spatial_score(1) == 1.0
    # a malformed relation record is a clear error
    doc["meta"]["recognition"]["version"] = 3
    doc["meta"]["recognition"]["exemplars"][0]["spatial"] = {"at:d": 3}
    old.write_text(json.dumps(doc))
    with pytest.raises(sf.InvalidSEC, match="spatial"):
        read_model(sf.load(old))


def test_spatial_evidence_enters_the_score_only_with_its_weight() -> None:
    items = [(lab, s) for lab, _, s in read_maniac_dataset(SMALL)]
    models = [learn_model([s for lab, s in items if lab == c], c) for c in ("chopping", "cutting", "hiding")]
    hiding = next(s for lab, s in items if lab == "hiding")
    m0 = match(hiding, models, Weights(spatial=0.0))
    m1 = match(hiding, models, Weights(spatial=0.8))
    assert m0 is not None and m1 is not None
    for c, e in m1.evidence.items():
        assert e.spatial and 0.0 <= e.spatial_score(1) <= 1.0
        assert m1.scores[c] == pytest.approx(m0.scores[c] + 0.8 * (e.spatial_score(1) - 1.0))
    assert m1.label == "hiding"
    # choose_weights uses the spatial term when only it separates the classes
    table = [("a", {"a": Evidence(0.6, (0.6,), 1.0, 1.0, (0.9,)), "b": Evidence(0.7, (0.7,), 1.0, 1.0, (0.2,))})] * 3
    w, acc = choose_weights(table)
    assert acc == 1.0 and w.spatial > 0


def test_spatial_relations_on_real_recordings(maniac_dir: Path) -> None:
    """Every MANIAC recording (metres or pixels) gets relations for its role pairs."""
    units = set()
    for _, path, sec in read_maniac_dataset(maniac_dir):
        rel = spatial_of(prepare(sec, clean=True))
        assert rel, path
        units.add(positions(sec)[1])
    assert units == {"m", "px"}


# ----------------------------------------------------------------- issue 21, item 3: the eSEC as rows of the chain
def test_enriched_rows_are_the_chain_rows_aligned_with_its_key_events() -> None:
    from sec_format.recognition.enriched import enriched_rows

    m = DESCENT
    sec = _scene(m, "m")
    rows = enriched_rows(sec)
    assert set(rows) == {r.pair for r in sec.rows}             # one enriched row pair per row of the chain
    assert all(len(v) == sec.n_events for r in rows.values() for v in r.values())
    assert rows[("t", "o")] == {"v": "OOOOO", "d": "-GGMM"}     # above throughout; getting close, moving apart
    # squeezed, the tool-object rows are the role relations the learned models compare
    squeeze = "".join(c for i, c in enumerate(rows[("t", "o")]["d"][1:]) if i == 0 or rows[("t", "o")]["d"][i] != c)
    assert squeeze == enriched_relations(sec)["at:d"] == "GM"
    # a node out of view: '-' in its rows at that key event and at the step after it
    gone = _scene(m[:2] + [{"H": (0, 0, 0.75), "o": (0.1, 0, 0.9)}] + m[3:], "m")
    assert enriched_rows(gone)[("t", "o")]["d"] == "-G--M" and enriched_rows(gone)[("t", "o")]["v"][2] == "-"
    # unknown units: no up, so only the dynamic row; no positions at all: no enriched rows (the plain SEC)
    assert set(enriched_rows(_scene(m, "furlongs"))[("t", "o")]) == {"d"}
    assert enriched_rows(sf.load(Path(__file__).parent / "data" / "fundamental" / "hide.json")) == {}


def test_sec_show_enriched_prints_the_rows_under_the_chain() -> None:
    from click.testing import CliRunner

    from sec_format.cli import cli

    res = CliRunner().invoke(cli, ["show", "--enriched", "--no-color", str(SMALL / "CHOPPING_SECs" / "Chopping_01")])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    i = next(k for k, line in enumerate(lines) if line.startswith("8-9 "))
    assert lines[i + 1].split() == ["v", *"LLLLLLLLLLLLL"[:len(lines[i + 1].split()) - 1]]
    assert lines[i + 2].split()[0] == "d" and lines[i + 2].split()[1] == "-"
    res = CliRunner().invoke(cli, ["show", "--enriched", "--format", "json",
                                    str(SMALL / "CHOPPING_SECs" / "Chopping_01")])
    rows = json.loads(res.output)
    assert {"pair", "touching", "v", "d"} <= set(rows[0]) and len(rows[0]["d"]) == len(rows[0]["touching"])
    res = CliRunner().invoke(cli, ["show", "--enriched", "--no-color",
                                    str(Path(__file__).parent / "data" / "fundamental" / "hide.json")])
    assert res.exit_code == 0 and "enriched relations: none (no node has a position)" in res.output
