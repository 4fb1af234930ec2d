"""GraphML key-event sheets: the format on disk, XSD validity, networkx loading, foreign GraphML, the CLI."""

from __future__ import annotations

import json
import re
from pathlib import Path

import networkx as nx
import pytest
from click.testing import CliRunner
from lxml import etree

from sec_format.cli import cli
from sec_format.converters.graphml import (
    NS, SHEETS_FORMAT, from_graphml_bytes, quaternion_from_matrix, read_graphml, rotation_matrix, sheet_bytes,
    to_graphml_bytes, write_graphml, xml_ids,
)
from sec_format.converters.registry import read, write
from sec_format.core.document import load
from sec_format.core.model import SEC, Annotation, Node, Pose

G = f"{{{NS}}}"
NMTOKEN = re.compile(r"^[A-Za-z0-9._:-]+$")


@pytest.fixture()
def stir(data_dir: Path) -> SEC:
    return load(data_dir / "graphml" / "stir.json")


def _schema(xsd: Path) -> etree.XMLSchema:
    return etree.XMLSchema(etree.parse(str(xsd)))


# ------------------------------------------------------------------ the format
def test_fixture_sheets_are_what_the_writer_writes(stir: SEC, data_dir: Path) -> None:
    """The committed sheets (a real file) read back to the JSON document, and the writer is deterministic."""
    path = data_dir / "graphml" / "stir.graphml"
    assert read_graphml(path) == stir
    assert to_graphml_bytes(stir) == path.read_bytes()
    assert read_graphml(data_dir / "graphml" / "stir_sheets") == stir


def test_sheets_of_format_1_0_still_read(stir: SEC, data_dir: Path) -> None:
    """Sheets written before 1.1 (document data on <graphml>, node ids repeated in every graph) read as before."""
    old = data_dir / "graphml" / "v1.0"
    text = (old / "stir.graphml").read_text()
    assert "sec-graphml-sheets/1.0" in text and 'for="graphml"' in text and '<node id="hand">' in text
    assert read_graphml(old / "stir.graphml") == stir
    assert read_graphml(old / "stir_sheets") == stir


def test_one_graph_per_key_event_with_present_nodes_and_touching_edges(stir: SEC) -> None:
    root = etree.fromstring(to_graphml_bytes(stir))
    graphs = root.findall(G + "graph")
    assert len(graphs) == stir.n_events
    ids = dict(zip(stir.node_ids, xml_ids(list(stir.node_ids))))
    for k, g in enumerate(graphs):
        assert g.get("edgedefault") == "undirected"
        gid = g.get("id")
        present = {n.get("id") for n in g.findall(G + "node")}
        assert present == {f"{gid}:{ids[n]}" for n in stir.present(k)}  # unique in the file: graph id, node id
        assert {n.find(f"{G}data[@key='sec_id']").text for n in g.findall(G + "node")} == set(stir.present(k))
        edges = {frozenset((e.get("source"), e.get("target"))) for e in g.findall(G + "edge")}
        assert edges == {frozenset((f"{gid}:{ids[a]}", f"{gid}:{ids[b]}")) for a, b in stir.touching(k)}
        data = {d.get("key"): d.text for d in g.findall(G + "data")}
        assert data["g_event"] == str(k)
    # "tea bag" is absent at key events 2 and 3: left out of those graphs
    assert "e002:n4" not in {n.get("id") for n in graphs[2].findall(G + "node")}
    node_ids = [n.get("id") for n in root.iter(G + "node")]
    assert len(node_ids) == len(set(node_ids)) == sum(len(stir.present(k)) for k in range(stir.n_events))


def test_graph_data_say_which_rows_changed(stir: SEC) -> None:
    root = etree.fromstring(to_graphml_bytes(stir))
    changed = [json.loads(g.find(f"{G}data[@key='g_changed']").text) for g in root.findall(G + "graph")]
    assert changed[0] == []
    assert changed[1] == [["hand", "spoon"]]
    assert sorted(map(tuple, changed[2])) == [("spoon", "cup"), ("tea bag", "cup")]


def test_every_key_declared_with_a_graphml_type_and_nmtoken_names(stir: SEC) -> None:
    root = etree.fromstring(to_graphml_bytes(stir))
    keys = {k.get("id"): k for k in root.findall(G + "key")}
    for k in keys.values():
        assert k.get("attr.type") in ("boolean", "int", "long", "float", "double", "string")
        assert NMTOKEN.match(k.get("attr.name")) and NMTOKEN.match(k.get("id"))
    used = {d.get("key") for d in root.iter(G + "data")}
    assert used <= set(keys)
    assert keys["pose_x"].get("attr.type") == "double"
    assert keys["g_frame"].get("attr.type") == "long"
    assert keys["traj_dynamic"].get("attr.type") == "boolean"
    first, *others = root.findall(G + "graph")
    assert first.find(f"{G}data[@key='g_sec_format']").text == SHEETS_FORMAT
    assert all(g.find(f"{G}data[@key='g_sec_format']").text == SHEETS_FORMAT for g in others)
    assert root.find(G + "data") is None and not [k for k in keys.values() if k.get("for") == "graphml"]


def test_pose_is_flattened_into_doubles_with_a_rotation_matrix(stir: SEC) -> None:
    root = etree.fromstring(to_graphml_bytes(stir))
    hand = root.findall(G + "graph")[1].find(f"{G}node[@id='e001:hand']")
    d = {x.get("key"): x.text for x in hand.findall(G + "data")}
    assert (d["pose_x"], d["pose_y"], d["pose_z"]) == ("0", "0", "0.1")
    assert d["pose_qz"] == "0.7071067811865476" and d["pose_frame"] == "cup"
    m = [float(d[f"pose_r{i}{j}"]) for i in range(3) for j in range(3)]
    assert m == pytest.approx([0, -1, 0, 1, 0, 0, 0, 0, 1], abs=1e-12)  # 90 degrees about z
    assert d["hand_shape"] == "grasp" and d["traj_pattern"] == "circular" and d["traj_dynamic"] == "false"
    assert "<data key=\"pose_r00\">" not in to_graphml_bytes(stir, rotation_matrices=False).decode()


def test_rotation_helpers_agree() -> None:
    q = (0.1, -0.3, 0.5, 0.8)
    n = sum(c * c for c in q) ** 0.5
    unit = tuple(c / n for c in q)
    m = rotation_matrix(q)
    assert m is not None
    assert quaternion_from_matrix(m) == pytest.approx(unit)
    assert rotation_matrix((0, 0, 0, 0)) is None


def test_ids_that_are_no_nmtoken_are_escaped_and_kept() -> None:
    sec = SEC.from_rows({("left hand", "tasse à thé"): "NTN", ("tasse à thé", "n0"): "TTT"},
                        nodes=[Node("left hand", "hand"), Node("tasse à thé"), Node("n0", "background")],
                        annotations=[Annotation(1, "left hand", pose=Pose((1, 2, 3), frame="tasse à thé"))])
    xids = xml_ids(list(sec.node_ids))
    assert xids[2] == "n0" and len(set(xids)) == 3 and all(NMTOKEN.match(x) for x in xids)
    data = to_graphml_bytes(sec)
    root = etree.fromstring(data)
    node = root.findall(G + "graph")[1].find(f"{G}node[@id='e001:{xids[0]}']")
    assert node.find(f"{G}data[@key='sec_id']").text == "left hand"
    assert node.find(f"{G}data[@key='pose_frame']").text == xids[1]
    assert from_graphml_bytes(data) == sec


def test_xml_unsafe_text_is_refused_clearly() -> None:
    sec = SEC.from_rows({"hand,cup": "NT"}, nodes=[Node("hand", "hand", "bell\x07"), Node("cup")])
    with pytest.raises(ValueError, match="node label.*XML 1.0"):
        to_graphml_bytes(sec)


def test_split_writes_one_file_per_key_event_and_removes_stale_sheets(stir: SEC, tmp_path: Path) -> None:
    out = tmp_path / "sheets"
    write_graphml(stir, out, split=True)
    assert sorted(p.name for p in out.iterdir()) == [f"event-00{k}.graphml" for k in range(4)]
    (out / "event-009.graphml").write_bytes(sheet_bytes(stir)[0])
    write_graphml(stir[:2], out, split=True)
    assert sorted(p.name for p in out.iterdir()) == ["event-000.graphml", "event-001.graphml"]
    assert read_graphml(out) == stir[:2]


def test_registry_writes_split_folders_atomically(stir: SEC, tmp_path: Path) -> None:
    out = tmp_path / "dir"
    write(stir, out, "graphml", split=True)
    assert read(out) == stir  # a folder of .graphml sheets is detected
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


# ----------------------------------------------------------- XSD and networkx
def test_output_validates_against_the_graphml_schema(stir: SEC, graphml_xsd: Path, tmp_path: Path) -> None:
    schema = _schema(graphml_xsd)
    schema.assertValid(etree.ElementTree(etree.fromstring(to_graphml_bytes(stir))))
    for data in sheet_bytes(stir):
        schema.assertValid(etree.ElementTree(etree.fromstring(data)))
    odd = SEC.from_rows({("a b", "ü:x"): "NTA", ("a b", "c"): "NNA", ("ü:x", "c"): "NTA"})
    schema.assertValid(etree.ElementTree(etree.fromstring(to_graphml_bytes(odd))))


def test_schema_catches_what_it_should(graphml_xsd: Path, data_dir: Path) -> None:
    """The XSD check is not vacuous: a sheet with a bad attr.type fails it."""
    schema = _schema(graphml_xsd)
    bad = (data_dir / "graphml" / "stir.graphml").read_text().replace('attr.type="double"', 'attr.type="vector"', 1)
    assert not schema.validate(etree.ElementTree(etree.fromstring(bad.encode())))


def test_networkx_reads_every_sheet(stir: SEC, tmp_path: Path) -> None:
    path = tmp_path / "s.graphml"
    write_graphml(stir, path)
    graphs = list(nx.readwrite.graphml.GraphMLReader()(path=str(path)))
    assert len(graphs) == stir.n_events
    for k, g in enumerate(graphs):
        assert {d["sec_id"] for _, d in g.nodes(data=True)} == set(stir.present(k))
        assert {frozenset(g.nodes[x]["sec_id"] for x in e) for e in g.edges} == set(map(frozenset, stir.touching(k)))
        assert g.graph["event"] == k
    assert graphs[1].nodes["e001:hand"]["role"] == "hand"
    assert graphs[1].nodes["e001:hand"]["pose_z"] == 0.1
    assert graphs[1].graph["time"] == 1.25 and graphs[1].graph["frame"] == 31
    first = nx.read_graphml(path)
    assert {d["sec_id"] for _, d in first.nodes(data=True)} == set(stir.present(0))


# ------------------------------------------------------------- foreign GraphML
def test_sequence_from_another_tool(data_dir: Path) -> None:
    sec = read_graphml(data_dir / "graphml" / "sequence.graphml")
    assert [(n.id, n.role, n.label) for n in sec.nodes] == [("a", "hand", "Hand"), ("b", "object", "cup"),
                                                           ("c", "background", "Table")]
    assert sec.row("a", "b") == "NTN"  # relation=NoConnection on the third edge: not touching
    assert sec.row("b", "c") == "TTT"
    assert [e.time for e in sec.events] == [0.5, 1.5, 2.5]
    assert sec.events[0].extra["camera"] == "kinect"
    extras = {(a.event, a.node or a.pair): dict(a.extra) for a in sec.annotations}
    assert extras[(0, "b")] == {"color": "red"}  # unknown keys are kept
    assert extras[(1, ("a", "b"))] == {"weight": 0.9}


def test_yed_labels_give_roles(data_dir: Path) -> None:
    sec = read_graphml(data_dir / "graphml" / "yed.graphml")
    assert [(n.id, n.role, n.label) for n in sec.nodes] == [("n0", "hand", "Hand"), ("n1", "object", "Apple")]
    assert sec.row("n0", "n1") == "T"
    assert sec.annotations[0].extra == {"description": "the right hand"}


def test_networkx_written_graph(data_dir: Path) -> None:
    sec = read_graphml(data_dir / "graphml" / "networkx_single.graphml")
    assert sec.node("hand").role == "hand" and sec.n_events == 1
    assert {a.target: dict(a.extra) for a in sec.annotations}[("hand", "box")] == {"force": 2.0}


def test_folder_of_foreign_files_in_natural_name_order(data_dir: Path) -> None:
    sec = read_graphml(data_dir / "graphml" / "foreign_folder")
    assert [e.frame for e in sec.events] == [1, 2, 10]
    assert sec.node("H").role == "hand" and sec.node("knife").role == "tool"
    assert sec.row("H", "knife") == "NTT" and sec.row("knife", "bread") == "NNT"


def test_foreign_nodes_coming_and_going_become_absent() -> None:
    data = f"""<graphml xmlns="{NS}">
      <graph edgedefault="undirected"><node id="hand"/><node id="cup"/><edge source="hand" target="cup"/></graph>
      <graph edgedefault="undirected"><node id="hand"/><node id="cup"/><node id="lid"/></graph>
      <graph edgedefault="undirected"><node id="hand"/><node id="lid"/><edge source="lid" target="hand"/></graph>
    </graphml>""".encode()
    sec = from_graphml_bytes(data)
    assert sec.presence() == {"hand": "111", "cup": "110", "lid": "011"}
    assert sec.row("hand", "cup") == "TNA" and sec.row("hand", "lid") == "ANT" and sec.row("cup", "lid") == "ANA"


# ------------------------------------------------------------------------ CLI
def test_cli_converts_both_ways_and_shows(stir: SEC, data_dir: Path, tmp_path: Path) -> None:
    runner = CliRunner()
    src = str(data_dir / "graphml" / "stir.json")
    g = str(tmp_path / "y.graphml")
    z = str(tmp_path / "z.json")
    r = runner.invoke(cli, ["convert", src, g])
    assert r.exit_code == 0, r.output
    r = runner.invoke(cli, ["convert", g, z])
    assert r.exit_code == 0, r.output
    assert load(z) == stir
    r = runner.invoke(cli, ["convert", "--split", src, str(tmp_path / "dir")])
    assert r.exit_code == 0, r.output
    assert len(list((tmp_path / "dir").glob("*.graphml"))) == 4
    r = runner.invoke(cli, ["show", str(tmp_path / "dir"), "--no-color"])
    assert r.exit_code == 0 and "stir-01" in r.output and "spoon-cup" in r.output
    r = runner.invoke(cli, ["validate", "--structure-only", g, str(tmp_path / "dir")])
    assert r.exit_code == 0, r.output


def test_reformatted_sheets_stay_lossless(stir: SEC, data_dir: Path) -> None:
    """A sheet file pretty-printed or re-serialised by another tool (other layout, other encoding) reads the same."""
    path = data_dir / "graphml" / "stir.graphml"
    tree = etree.parse(str(path), etree.XMLParser(remove_blank_text=True))
    for data in (etree.tostring(tree, xml_declaration=True, encoding="UTF-8"),  # all on one line
                 etree.tostring(tree, pretty_print=True, xml_declaration=True, encoding="ISO-8859-1")):
        assert from_graphml_bytes(data) == stir


def test_comments_and_cdata_inside_data_read_whole(stir: SEC, data_dir: Path) -> None:
    """Comments, processing instructions and CDATA inside a <data> split no value (lxml drops/merges them)."""
    text = (data_dir / "graphml" / "stir.graphml").read_text()
    edited = text.replace('<data key="pose_x">0.02</data>', '<data key="pose_x">0.<!-- c -->0<?pi x?>2</data>', 1)
    edited = edited.replace('<data key="label">bag &lt;green&gt;</data>',
                            '<data key="label">bag <![CDATA[<gr]]>een&gt;</data>')
    edited = edited.replace('<data key="pose_z">0.1</data>', '<data key="pose_z"><![CDATA[0.]]>1</data>', 1)
    assert edited.count("CDATA") >= 2 and "<!-- c -->" in edited
    assert from_graphml_bytes(edited.encode()) == stir


def test_empty_string_values_survive(tmp_path: Path) -> None:
    """``<data key="label"></data>`` (an empty string) reads back as "", not as missing.

    (An empty hand shape is no hand shape of the enumeration, so a SEC cannot hold one.)
    """
    from sec_format.core.model import Row

    sec = SEC([Node("hand", "hand"), Node("cup", "object", "")], [Row(("hand", "cup"), "NT")],
              annotations=[Annotation(1, "hand", hand_shape="grasp"), Annotation(1, None, ("hand", "cup"))])
    data = to_graphml_bytes(sec)
    assert b'<data key="label"></data>' in data
    assert from_graphml_bytes(data) == sec


@pytest.mark.parametrize("key, value, says", [
    ("g_sec_meta", "1.5", "sec_meta is not a JSON object"),
    ("g_sec_meta", "[1]", "sec_meta is not a JSON object"),
    ("g_event_extra", "1.5", "event_extra is not a JSON object"),
    ("g_event_extra", '"note"', "event_extra is not a JSON object"),
])
def test_document_and_event_data_that_are_no_json_object_are_located_errors(data_dir: Path, key: str, value: str,
                                                                           says: str) -> None:
    """``sec_meta`` or ``event_extra`` holding JSON other than an object: a bad-value error, never a crash
    (it was a TypeError from the SEC constructor)."""
    import re

    from sec_format.core.errors import ReadError

    text = (data_dir / "graphml" / "stir.graphml").read_text()
    if f'<data key="{key}">' not in text:  # stir has no metadata: give its first graph some
        text = text.replace('<data key="g_sec_format">', f'<data key="{key}">{{}}</data><data key="g_sec_format">', 1)
    bad = re.sub(f'<data key="{key}">[^<]*</data>', f'<data key="{key}">{value}</data>', text, count=1)
    with pytest.raises(ReadError, match=says) as info:
        from_graphml_bytes(bad.encode(), "t.graphml")
    assert info.value.diagnostics[0].code == "bad-value" and info.value.location.file == "t.graphml"
