"""SEC -> MCAP -> SEC: identical round trips, the log's channels, schemas, metadata and attachment."""

from __future__ import annotations

import json
import os
import tempfile
import warnings
from pathlib import Path

import jsonschema
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from mcap.reader import make_reader

from strategies import documents
from sec_format import loads
from sec_format.cli import cli
from sec_format.converters import registry
from sec_format.converters.mcap import (ANNOTATIONS_TOPIC, ATTACHMENT_NAME, KEY_EVENTS_TOPIC, RecoveryWarning,
                                        read_mcap, write_mcap)
from sec_format.core.model import SEC

DATA = Path(__file__).parent / "data" / "mcap"
STIR = DATA / "stir.json"


def _schemas() -> dict[str, dict]:
    from importlib.resources import files

    out = {}
    for f in files("sec_format.schema_files").iterdir():
        if f.name.endswith(".schema.json") and f.name != "sec.schema.json":
            out[f.name[: -len(".schema.json")]] = json.loads(f.read_text())
    return out


def test_message_schemas_are_valid_draft_2020_12() -> None:
    schemas = _schemas()
    assert {"sec.KeyEvent", "sec.Annotation", "sec.ContactFrame", "foxglove.PoseInFrame",
            "foxglove.FrameTransform", "foxglove.FrameTransforms"} <= set(schemas)
    for name, schema in schemas.items():
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["title"] == name


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents(bound=1e6, xml_safe=False))
def test_round_trip_is_identical(sec: SEC) -> None:
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "x.mcap")
        write_mcap(sec, path)
        assert read_mcap(path) == sec


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents(bound=1e6, xml_safe=False))
def test_key_events_alone_tell_the_same_chain(sec: SEC) -> None:
    """Without the attachment (cut off a log), the key-event and annotation channels rebuild the chain."""
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "x.mcap")
        write_mcap(sec, path, chunk_size=256)
        with open(path, "rb") as f:  # the attachment's offset, from the log's attachment index
            offset = make_reader(f).get_summary().attachment_indexes[0].offset
        cut = os.path.join(d, "cut.mcap")
        Path(cut).write_bytes(Path(path).read_bytes()[:offset + 20])
        with pytest.warns(RecoveryWarning, match="truncated"):
            back = read_mcap(cut, recover=True)
        assert back.same_chain(sec)
        assert [n.to_dict() for n in back.nodes] == [n.to_dict() for n in sec.nodes]
        assert [(e.time, e.frame) for e in back.events] == [(e.time, e.frame) for e in sec.events]
        assert back.annotations == sec.annotations
        assert (back.id, back.label, back.manipulation) == (sec.id, sec.label, sec.manipulation)


def _mcap_contents(path: Path) -> tuple[dict, list, dict, list]:
    """Channels, messages, metadata and attachments as the mcap library reads them (CRCs checked)."""
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None
        channels = {c.topic: (c, summary.schemas[c.schema_id]) for c in summary.channels.values()}
        messages = [(ch.topic, sc.name, m.log_time, json.loads(m.data))
                    for sc, ch, m in reader.iter_messages(log_time_order=True)]
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        atts = [(a.name, a.media_type, a.data) for a in reader.iter_attachments()]
    return channels, messages, meta, atts


def test_log_layout_for_foxglove_and_mcap_tools(tmp_path: Path) -> None:
    sec = loads(STIR.read_text())
    path = tmp_path / "stir.mcap"
    write_mcap(sec, path)
    channels, messages, meta, atts = _mcap_contents(path)
    assert set(channels) == {KEY_EVENTS_TOPIC, ANNOTATIONS_TOPIC, "/sec/poses/hand", "/sec/tf"}
    for topic, (ch, sc) in channels.items():
        assert ch.message_encoding == "json" and sc.encoding == "jsonschema"
    assert channels["/sec/poses/hand"][1].name == "foxglove.PoseInFrame"
    assert channels[KEY_EVENTS_TOPIC][1].name == "sec.KeyEvent"
    schemas = _schemas()
    for topic, name, log_time, msg in messages:  # every message valid under its channel's JSON Schema
        jsonschema.validate(msg, json.loads(channels[topic][1].data), cls=jsonschema.Draft202012Validator)
        stamps = [msg["timestamp"]] if "timestamp" in msg else [t["timestamp"] for t in msg["transforms"]]
        assert all(st["sec"] * 10**9 + st["nsec"] == log_time for st in stamps)
        jsonschema.validate(msg, schemas[name], cls=jsonschema.Draft202012Validator)
    keys = [m for t, _, _, m in messages if t == KEY_EVENTS_TOPIC]
    assert [k["time"] for k in keys] == [0.0, 1.25, 4.8]
    assert [m[2] for m in messages if m[0] == KEY_EVENTS_TOPIC] == [0, 1_250_000_000, 4_800_000_000]
    assert keys[1]["touching"] == [["hand", "cup"], ["cup", "table"]]
    assert keys[1]["changed"] == [{"pair": ["hand", "cup"], "from": "N", "to": "T"}]
    assert keys[0]["present"] == ["hand", "spoon", "cup", "table"]
    pose = next(m for t, _, _, m in messages if t == "/sec/poses/hand")
    assert pose["frame_id"] == "cup" and pose["pose"]["position"] == {"x": 0, "y": 0, "z": 0.1}
    assert meta["sec.header"]["id"] == "stir-01" and meta["sec.header"]["n_events"] == "3"
    assert meta["sec.roles"] == {"hand": "hand", "spoon": "tool", "cup": "object", "table": "background"}
    assert [(n, mt) for n, mt, _ in atts] == [(ATTACHMENT_NAME, "application/json")]
    assert loads(atts[0][2]) == sec


def test_committed_fixture_still_reads(tmp_path: Path) -> None:
    """A log written by an earlier build (tests/data/mcap/stir.mcap) restores the document."""
    assert read_mcap(DATA / "stir.mcap") == loads(STIR.read_text())


@pytest.mark.parametrize("compression", ["zstd", "none"])
def test_compression_options(tmp_path: Path, compression: str) -> None:
    sec = loads(STIR.read_text())
    path = tmp_path / "x.mcap"
    write_mcap(sec, path, compression=compression, chunk_size=64)
    assert read_mcap(path) == sec
    with pytest.raises(ValueError, match="unknown MCAP compression"):
        write_mcap(sec, tmp_path / "y.mcap", compression="gzip")
    assert not (tmp_path / "y.mcap").exists()


def test_registry_and_cli_convert_both_ways(tmp_path: Path) -> None:
    runner = CliRunner()
    out = runner.invoke(cli, ["convert", str(STIR), str(tmp_path / "s.mcap")])
    assert out.exit_code == 0, out.output
    out = runner.invoke(cli, ["convert", str(tmp_path / "s.mcap"), str(tmp_path / "s.json")])
    assert out.exit_code == 0, out.output
    assert (tmp_path / "s.json").read_text() == STIR.read_text()
    assert registry.read(tmp_path / "s.mcap") == loads(STIR.read_text())
    out = runner.invoke(cli, ["validate", str(tmp_path / "s.mcap")])
    assert out.exit_code == 0, out.output


def test_event_without_times_get_one_second_per_event(tmp_path: Path) -> None:
    sec = SEC.from_rows({"hand,cup": "NTN"})
    write_mcap(sec, tmp_path / "x.mcap")
    _, messages, _, _ = _mcap_contents(tmp_path / "x.mcap")
    assert [m[2] for m in messages] == [0, 10**9, 2 * 10**9]
    assert read_mcap(tmp_path / "x.mcap") == sec


def test_attachment_disagreeing_with_key_events_is_refused(tmp_path: Path) -> None:
    """A log whose key-event channel was edited no longer matches its attachment: refuse, do not guess."""
    from mcap.writer import Writer

    from sec_format.converters import mcap_messages as mm
    from sec_format.core.document import dumps

    sec = SEC.from_rows({"hand,cup": "NTN"})
    path = tmp_path / "x.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(mm.KEY_EVENT, "jsonschema", mm.schema_bytes(mm.KEY_EVENT))
        cid = w.register_channel(KEY_EVENTS_TOPIC, "json", sid)
        for k in range(3):
            msg = {"timestamp": {"sec": k, "nsec": 0}, "index": k, "present": ["hand", "cup"],
                   "touching": [], "changed": []}
            w.add_message(cid, k * 10**9, json.dumps(msg).encode(), k * 10**9)
        w.add_attachment(0, 0, ATTACHMENT_NAME, "application/json", dumps(sec).encode())
        w.finish()
    from sec_format.core.errors import ReadError

    with pytest.raises(ReadError, match="key event 1 on /sec/key_events disagrees"):
        read_mcap(path)


def test_not_a_sec_log(tmp_path: Path) -> None:
    mod = __import__("mcap_helpers").make_log_module()
    mod.write_contact_log(tmp_path / "raw.mcap", frames=50)
    from sec_format.core.errors import ReadError

    with pytest.raises(ReadError, match="not a SEC log .*sec extract"):
        read_mcap(tmp_path / "raw.mcap")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        read_mcap(DATA / "stir.mcap")  # no RecoveryWarning for a whole file
