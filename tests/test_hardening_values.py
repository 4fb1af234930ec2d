"""Issue 10, values and limits: guarded embedded JSON, bounded expansion, size limits, non-finite numbers, node ids.

Every case writes a real file and runs the real CLI: a clear one-line error naming the file and the place,
no traceback, a non-zero exit.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

from sec_format import SEC, InvalidSEC, ReadError, dumps, loads
from sec_format.core.errors import SecError
from sec_format.cli import cli
from sec_format.converters.graphml import to_graphml_bytes
from sec_format.converters.mcap_streams import LogWriter
from sec_format.converters import mcap_messages as mm
MAX_JSON_DEPTH = 128  # sec_format.core.limits.MAX_JSON_DEPTH, the documented limit
from sec_format.core.model import Annotation, Event, Node, Pose, Row

DEEP = "[" * 3000 + "]" * 3000


def run(*args: str, env: dict[str, str] | None = None) -> tuple[int, str]:
    res = CliRunner().invoke(cli, list(args), env=env)
    text = res.output + (res.stderr if res.stderr_bytes is not None else "")
    assert "Traceback" not in text and "internal error" not in text, text
    assert not isinstance(res.exception, Exception) or isinstance(res.exception, SystemExit), res.exception
    return res.exit_code, text


def small_sec(**kw: object) -> SEC:
    return SEC.from_rows({"hand,cup": "NTN", "cup,table": "TTT"}, nodes={"hand": "hand", "cup": "object",
                                                                           "table": "background"}, **kw)


# ------------------------------------------------------------------ 4: one guarded JSON decoding
def test_decode_json_guards() -> None:
    from sec_format.core.jsonsafe import decode_json, json_depth_exceeds
    from sec_format.core.limits import MAX_JSON_DEPTH as limit

    assert limit == MAX_JSON_DEPTH
    assert decode_json('{"a": [1, 2.5, "[[[["]}') == {"a": [1, 2.5, "[[[["]}
    with pytest.raises(ReadError) as exc:
        decode_json(DEEP, what="sec_nodes")
    d = exc.value.diagnostics[0]
    assert d.code == "bad-json" and f"deeper than {MAX_JSON_DEPTH}" in d.message and "column 129" in d.message
    with pytest.raises(ReadError, match="1e999 is too large"):
        decode_json('{"x": [0.5, 1e999]}')
    with pytest.raises(ReadError, match="NaN is not a JSON number"):
        decode_json("[NaN]")
    # brackets and exponents inside strings are text, not structure
    assert decode_json(json.dumps({"s": "[" * 500 + "1e999"})) == {"s": "[" * 500 + "1e999"}
    assert not json_depth_exceeds("[" * 128 + "]" * 128) and json_depth_exceeds("[" * 129 + "]" * 129)


def _sheet_with(tmp_path: Path, field: str, value: str) -> Path:
    """Our own GraphML sheet with one JSON <data> field replaced by ``value``."""
    sec = small_sec(meta={"source": "test"})
    sec = sec.replace(events=[Event(extra={"note": 1}) for _ in range(3)])
    text = to_graphml_bytes(sec).decode()
    kid = {"sec_nodes": "g_sec_nodes", "sec_rows": "g_sec_rows", "sec_meta": "g_sec_meta",
           "event_extra": "g_event_extra"}[field]
    pattern = re.compile(rf'(<data key="{kid}">)([^<]*)(</data>)')
    assert pattern.search(text), field
    text = pattern.sub(lambda m: m.group(1) + value + m.group(3), text, count=1)
    path = tmp_path / f"{field}.graphml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("field", ["sec_nodes", "sec_rows", "sec_meta", "event_extra"])
def test_deep_json_in_graphml_data(tmp_path: Path, field: str) -> None:
    path = _sheet_with(tmp_path, field, DEEP)
    code, out = run("validate", str(path))
    assert code != 0
    assert str(path) in out and f"deeper than {MAX_JSON_DEPTH} levels" in out


def test_deep_json_in_graphml_annotations(tmp_path: Path) -> None:
    sec = small_sec()
    sec = sec.replace(annotations=[Annotation(0, "cup", extra={"k": 1}), Annotation(0, "cup", extra={"k": 2})])
    text = to_graphml_bytes(sec).decode()
    assert 'key="g_annotations"' in text  # the second annotation of cup at event 0 overflows into the graph
    text = re.sub(r'(<data key="g_annotations">)([^<]*)(</data>)', lambda m: m.group(1) + DEEP + m.group(3), text)
    path = tmp_path / "ann.graphml"
    path.write_text(text)
    code, out = run("validate", str(path))
    assert code != 0 and str(path) in out and "annotations: JSON nested deeper" in out
    assert re.search(rf"{re.escape(str(path))}:\d+", out)  # the XML line of the graph


def test_deep_json_in_mcap_geometry_and_option(tmp_path: Path) -> None:
    log = tmp_path / "poses.mcap"
    with LogWriter(log) as w:
        w._writer.add_metadata("sec.geometry", {"hand": DEEP, "cup": '{"shape": "sphere", "radius": 0.1}'})
        ch = w.channel("/poses/hand", mm.POSE_IN_FRAME)
        w.write(ch, 1, {"timestamp": {"sec": 0, "nsec": 1}, "frame_id": "world",
                        "pose": {"position": {"x": 0, "y": 0, "z": 0},
                                 "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}}})
    code, out = run("extract", str(log), "-o", str(tmp_path / "out.json"))
    assert code != 0 and str(log) in out and "sec.geometry" in out and "nested deeper" in out
    geo = tmp_path / "geo.json"
    geo.write_text('{"hand":\n' + DEEP + "}")
    code, out = run("extract", str(log), "-o", str(tmp_path / "out.json"), "--geometry", str(geo))
    assert code != 0 and f"{geo}:2:128" in out and "nested deeper" in out
    assert not (tmp_path / "out.json").exists()


# ------------------------------------------------------------------ 5: bounded expansion
def _contact_log(path: Path, n: int, varying: bool = False) -> None:
    ids = [f"e{i}" for i in range(n)]
    with LogWriter(path) as w:
        ch = w.channel("/contacts", mm.CONTACT_FRAME)
        for k in range(4):
            present = ids if not varying or k % 2 == 0 else ids[: n // 2]
            w.contact(ch, 10**9 * (k + 1), present, [[ids[0], ids[1]]] if k % 2 else [])


def test_contact_log_of_many_entities_is_sparse(tmp_path: Path) -> None:
    log = tmp_path / "many.mcap"
    _contact_log(log, 3000)
    out = tmp_path / "many.json"
    code, text = run("extract", str(log), "-o", str(out), "--min-duration", "0")
    assert code == 0, text
    sec = loads(out.read_text())
    assert len(sec.nodes) == 3000 and len(sec.rows) == 1  # 4,498,500 implied always-N rows left out
    assert sec.row("e0", "e1") == "NTNT" and sec.row("e5", "e2999") == "NNNN"


def test_contact_log_presence_stays_exact_when_rows_are_left_out(tmp_path: Path) -> None:
    log = tmp_path / "some.mcap"
    with LogWriter(log) as w:
        ch = w.channel("/contacts", mm.CONTACT_FRAME)
        frames = [(["a", "b", "c"], []), (["a", "b"], [["a", "b"]]), (["a", "b", "c"], []), (["a", "b"], [])]
        for k, (p, t) in enumerate(frames):
            w.contact(ch, 10**9 * (k + 1), p, t)
    out = tmp_path / "some.json"
    assert run("extract", str(log), "-o", str(out), "--min-duration", "0")[0] == 0
    sec = loads(out.read_text())
    full = SEC.from_rows({"a,b": "NTNN", "a,c": "NANA", "b,c": "NANA"})
    assert sec.same_chain(full)


def test_contact_log_expansion_over_the_limit(tmp_path: Path) -> None:
    log = tmp_path / "varying.mcap"
    _contact_log(log, 200, varying=True)  # 100 entities come and go: 4950 + 100 x 100 rows carry their A
    code, out = run("extract", str(log), "-o", str(tmp_path / "o.json"), "--min-duration", "0",
                    env={"SEC_MAX_ROWS": "10000"})
    assert code != 0 and str(log) in out and "[too-large]" in out and "SEC_MAX_ROWS" in out
    assert "200 entities (100 of them coming and going)" in out
    assert not (tmp_path / "o.json").exists()
    code, out = run("extract", str(log), "-o", str(tmp_path / "o.json"), "--min-duration", "0")
    assert code == 0, out
    sec = loads((tmp_path / "o.json").read_text())
    # rows with a coming-and-going entity, the touching pair, one implied row per other always-present entity
    assert len(sec.rows) == 4950 + 100 * 100 + 1 + 98
    assert sec.present(1) == {f"e{i}" for i in range(100)} and len(sec.present(2)) == 200
    assert sec.row("e3", "e7") == "NNNN" and sec.row("e3", "e150") == "NANA" and sec.row("e0", "e1") == "NTNT"


def test_foreign_graphml_whose_nodes_come_and_go(tmp_path: Path) -> None:
    ns = "http://graphml.graphdrawing.org/xmlns"
    graphs = []
    for k in range(40):  # 40 graphs of 60 nodes each, all different: 2400 nodes, few co-present pairs
        nodes = "".join(f'<node id="n{k}_{i}"/>' for i in range(60))
        graphs.append(f'<graph id="g{k}" edgedefault="undirected">{nodes}</graph>')
    path = tmp_path / "churn.graphml"
    path.write_text(f'<graphml xmlns="{ns}">' + "".join(graphs) + "</graphml>")
    code, out = run("validate", str(path), env={"SEC_MAX_ROWS": "50000"})
    assert code != 0 and str(path) in out and "[too-large]" in out
    code, out = run("convert", str(path), str(tmp_path / "churn.json"))
    assert code == 0, out
    assert len(loads((tmp_path / "churn.json").read_text()).rows) == 40 * 60 * 59 // 2


def test_maniac_file_with_thousands_of_segments(tmp_path: Path) -> None:
    frames = []
    for k in range(3):
        nodes = "".join(f'<Node id="{k * 1000 + i}" pos_X="1" pos_Y="2" pos_Z="0" type="x"/>' for i in range(1000))
        frames.append(f'<KeyFrame ID="{k}">{nodes}</KeyFrame>')
    path = tmp_path / "GraphML.xml"
    path.write_text("<GraphML>" + "".join(frames) + "</GraphML>")
    code, out = run("validate", "--from", "maniac", str(path))
    assert code != 0 and str(path) in out and "3000 segments expand to 4498500 rows" in out and "[too-large]" in out


# ------------------------------------------------------------------ 12: SEC_MAX_BYTES for GraphML and MANIAC
def test_max_bytes_applies_to_graphml_and_maniac(tmp_path: Path, data_dir: Path) -> None:
    g = data_dir / "graphml" / "stir.graphml"
    m = data_dir / "maniac" / "training"
    rec = next(p for p in sorted(m.rglob("GraphML.xml")))
    dat = next(p for p in sorted(m.rglob("SEC.dat")))
    for path, fmt in ((g, "graphml"), (rec, "maniac"), (dat, "maniac")):
        code, out = run("validate", "--from", fmt, str(path), env={"SEC_MAX_BYTES": "20"})
        assert code != 0 and str(path) in out and "larger than the limit of 20 bytes" in out, (path, out)
        assert "[too-large]" in out


# ------------------------------------------------------------------ 14: non-finite numbers
def test_non_finite_number_is_refused_at_validation(tmp_path: Path) -> None:
    doc = dumps(small_sec()).replace('"nodes"', '"events": [{"time": 0}, {"time": 1e999}, {"time": 2}],\n  "nodes"')
    path = tmp_path / "inf.json"
    path.write_text(doc)
    code, out = run("validate", str(path))
    assert code == 1 and "$.events[1].time" in out and "[non-finite]" in out
    path.write_text(dumps(small_sec()).replace('"rows"', '"meta": {"scale": [1, -2e400]},\n  "rows"'))
    code, out = run("validate", str(path))
    assert code == 1 and "$.meta.scale[1]" in out and "[non-finite]" in out


def test_non_finite_numbers_from_python_and_graphml() -> None:
    with pytest.raises(InvalidSEC, match="non-finite"):
        small_sec().replace(annotations=[Annotation(0, "cup", pose=Pose((0.0, float("inf"), 0.0)))])
    with pytest.raises(InvalidSEC, match="non-finite"):
        small_sec(meta={"x": {"y": float("nan")}})
    with pytest.raises(InvalidSEC, match="too-deep"):
        small_sec(meta={"x": json.loads("[" * 200 + "]" * 200)})


# ------------------------------------------------------------------ 15: what a node id may hold
@pytest.mark.parametrize("char", ["\x00", "\x07", "\x1b", "\x85", "\u2028", "\n"])
def test_node_id_with_control_character_is_invalid(tmp_path: Path, char: str) -> None:
    bad = "cu" + char + "p"
    doc = {"format": "sec", "nodes": [{"id": "hand", "role": "hand"}, {"id": bad}],
           "rows": [{"pair": ["hand", bad], "relations": "NTN"}]}
    path = tmp_path / "id.json"
    path.write_text(json.dumps(doc))
    code, out = run("validate", str(path))
    assert code == 1 and "$.nodes[1].id" in out and "[bad-id]" in out
    with pytest.raises(InvalidSEC, match="bad-id"):
        SEC([Node("hand", "hand"), Node(bad)], [Row(("hand", bad), "NTN")])


def test_schema_states_the_id_rule() -> None:
    from sec_format.core.validation import schema, schema_validator

    node_id = schema()["$defs"]["nodeId"]
    assert "control characters" in node_id["description"]
    assert not schema_validator().is_valid({"format": "sec", "nodes": [{"id": "a\x00"}], "rows": []})
    assert schema_validator().is_valid({"format": "sec", "nodes": [{"id": "a b-ü #=1"}], "rows": []})


def test_every_writer_reads_back_odd_but_valid_ids(tmp_path: Path) -> None:
    """Ids with spaces, quotes, markup and non-ASCII letters: each writer's output reads back (or is refused)."""
    from sec_format.converters.registry import read, write

    ids = {"hand": "hand", 'c<u>p "1"': "object", "tísch & co": "background", "#=x": "object"}
    names = list(ids)
    sec = SEC.from_rows({(names[0], names[1]): "NTN", (names[1], names[2]): "TTN", (names[0], names[3]): "NNT"},
                        nodes=ids)
    for ext in ("json", "graphml", "mcap", "ttl", "nt", "txt"):
        path = tmp_path / f"odd.{ext}"
        try:
            write(sec, path)
        except (ValueError, SecError) as exc:  # a writer may refuse an id it cannot hold, clearly
            assert "cannot be written" in str(exc) or "id" in str(exc), (ext, exc)
            continue
        back = read(path)
        assert back.same_chain(sec), ext
