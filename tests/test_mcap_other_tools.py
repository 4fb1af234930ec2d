"""Issue 10: MCAP files as other tools write them (trailing record bytes, protobuf channels) and Foxglove's view."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner

from sec_format import loads
from sec_format.cli import cli
from sec_format.converters.mcap import read_mcap, write_mcap
from sec_format.core.errors import ReadError

DATA = Path(__file__).parent / "data"


def _attachment_with_trailing_bytes(trailing: bytes, bad_crc: bool = False) -> Any:
    """A replacement for ``Attachment.write`` that appends bytes after the CRC field, as a later MCAP version may."""

    def write(self: Any, stream: Any) -> None:
        def prefixed(s: str) -> bytes:
            b = s.encode()
            return struct.pack("<I", len(b)) + b

        fields = (struct.pack("<QQ", self.log_time, self.create_time) + prefixed(self.name)
                  + prefixed(self.media_type) + struct.pack("<Q", len(self.data)) + self.data)
        crc = zlib.crc32(fields) ^ (1 if bad_crc else 0)
        body = fields + struct.pack("<I", crc) + trailing
        stream.write(bytes([0x09]) + struct.pack("<Q", len(body)) + body)

    return write


@pytest.mark.parametrize("trailing", [b"\x01", b"extra fields of a later MCAP version"])
def test_attachment_with_trailing_bytes_is_valid(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                 trailing: bytes) -> None:
    from mcap.reader import make_reader
    from mcap.records import Attachment

    sec = loads((DATA / "mcap" / "stir.json").read_text())
    path = tmp_path / "trailing.mcap"
    with monkeypatch.context() as m:
        m.setattr(Attachment, "write", _attachment_with_trailing_bytes(trailing))
        write_mcap(sec, path)
    with open(path, "rb") as fh:  # the mcap library reads the file, trailing bytes and all
        atts = list(make_reader(fh).iter_attachments())
    assert [a.name for a in atts] == ["sec.json"]
    assert read_mcap(path) == sec
    res = CliRunner().invoke(cli, ["validate", str(path)])
    assert res.exit_code == 0, res.output


def test_attachment_crc_is_still_checked_with_trailing_bytes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from mcap.records import Attachment

    sec = loads((DATA / "mcap" / "stir.json").read_text())
    path = tmp_path / "badcrc.mcap"
    with monkeypatch.context() as m:
        m.setattr(Attachment, "write", _attachment_with_trailing_bytes(b"xyz", bad_crc=True))
        write_mcap(sec, path)
    with pytest.raises(ReadError, match="corrupted Attachment record: CRC mismatch"):
        read_mcap(path)
    res = CliRunner().invoke(cli, ["validate", str(path)])
    assert res.exit_code != 0 and str(path) in res.output and "Traceback" not in res.output


# ------------------------------------------------------------------ 20: Foxglove frame transforms, pixel poses
def _messages(path: Path) -> list[tuple[str, str, Any]]:
    import json

    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        return [(ch.topic, sc.name if sc else "", json.loads(m.data))
                for sc, ch, m in make_reader(fh).iter_messages(log_time_order=True)]


def test_frame_transforms_link_node_frames_to_world(tmp_path: Path) -> None:
    from sec_format import SEC
    from sec_format.converters.mcap import TRANSFORMS_TOPIC, WORLD_FRAME
    from sec_format.converters.mcap_geometry import compose, rotation
    from sec_format.core.model import Annotation, Pose

    sec = SEC.from_rows({"hand,cup": "NTN", "cup,table": "TTT"},
                        nodes={"hand": "hand", "cup": "object", "table": "background"})
    cup = Pose((0.5, 0.0, 0.1), (0.0, 0.0, 0.7071067811865476, 0.7071067811865476))
    hand = Pose((0.1, 0.0, 0.05), None, "cup")  # relative to the cup, as SPEC 8.1 allows
    sec = sec.replace(annotations=[Annotation(0, "cup", pose=cup), Annotation(1, "hand", pose=hand),
                                   Annotation(1, "cup", pose=cup)])
    path = tmp_path / "tf.mcap"
    write_mcap(sec, path)
    msgs = _messages(path)
    tfs = [m for topic, schema, m in msgs if topic == TRANSFORMS_TOPIC]
    assert all(schema == "foxglove.FrameTransforms" for topic, schema, _ in msgs if topic == TRANSFORMS_TOPIC)
    links = {(t["parent_frame_id"], t["child_frame_id"]) for m in tfs for t in m["transforms"]}
    assert links == {(WORLD_FRAME, "cup"), ("cup", "hand")}
    poses = {topic: m for topic, _, m in msgs if topic.startswith("/sec/poses/")}
    assert poses["/sec/poses/hand"]["frame_id"] == "cup"
    # what a viewer does with the tree: the hand placed in world through the cup's transform
    by_child = {t["child_frame_id"]: t for m in tfs for t in m["transforms"]}

    def pose_of(t: dict[str, Any]) -> Any:
        tr, q = t["translation"], t["rotation"]
        return ((tr["x"], tr["y"], tr["z"]), rotation((q["x"], q["y"], q["z"], q["w"])))

    world_hand = compose(pose_of(by_child["cup"]), pose_of(by_child["hand"]))
    assert world_hand[0] == pytest.approx((0.5, 0.1, 0.15))
    assert read_mcap(path) == sec


def test_pixel_positions_are_not_published_as_metres(tmp_path: Path) -> None:
    from sec_format.converters.maniac import read_maniac
    from sec_format.converters.mcap import PIXEL_FRAME, TRANSFORMS_TOPIC

    rec = DATA / "maniac" / "training" / "HIDING_SECs" / "Hiding_01"
    sec = read_maniac(rec)
    assert sec.meta["maniac"]["position_units"] == "px"
    path = tmp_path / "px.mcap"
    res = CliRunner().invoke(cli, ["convert", str(rec), str(path), "--from", "maniac"])
    assert res.exit_code == 0, res.output
    msgs = _messages(path)
    frames = {m["frame_id"] for topic, _, m in msgs if topic.startswith("/sec/poses/")}
    assert frames == {PIXEL_FRAME}
    assert not [m for topic, _, m in msgs if topic == TRANSFORMS_TOPIC]  # no transform scales pixels to metres
    assert read_mcap(path) == sec


def test_metric_maniac_positions_are_linked_to_world(tmp_path: Path) -> None:
    from sec_format.converters.maniac import read_maniac
    from sec_format.converters.mcap import TRANSFORMS_TOPIC, WORLD_FRAME

    sec = read_maniac(DATA / "maniac" / "training" / "PUSHING_SECs" / "Pushing_01")
    assert sec.meta["maniac"]["position_units"] == "m"
    path = tmp_path / "m.mcap"
    write_mcap(sec, path)
    msgs = _messages(path)
    assert {m["frame_id"] for topic, _, m in msgs if topic.startswith("/sec/poses/")} == {WORLD_FRAME}
    children = {t["child_frame_id"] for topic, _, m in msgs if topic == TRANSFORMS_TOPIC for t in m["transforms"]}
    assert children == {a.node for a in sec.annotations if a.pose is not None}


# ------------------------------------------------------------------ 22: protobuf channels (the Foxglove SDK's default)
def _to_protobuf(src: Path, dst: Path) -> None:
    """The same log with every JSON pose/contact channel re-encoded as protobuf, schemas as FileDescriptorSets."""
    import json

    pb = pytest.importorskip("protobuf_helpers")
    from mcap.reader import make_reader
    from mcap.writer import Writer

    files = {"sec.ContactFrame": [pb.contact_file()], **{n: pb.foxglove_files() for n in (
        "foxglove.FrameTransform", "foxglove.FrameTransforms", "foxglove.PoseInFrame")}}
    with open(src, "rb") as fh, open(dst, "wb") as out:
        reader = make_reader(fh)
        w = Writer(out)
        w.start(profile="", library="test protobuf")
        for m in reader.iter_metadata():
            w.add_metadata(m.name, dict(m.metadata))
        channels: dict[int, tuple[int, Any]] = {}
        for schema, channel, msg in reader.iter_messages(log_time_order=True):
            if channel.id not in channels:
                sid = w.register_schema(schema.name, "protobuf", pb.schema_bytes(files[schema.name]))
                cid = w.register_channel(channel.topic, "protobuf", sid)
                channels[channel.id] = (cid, pb.message_class(files[schema.name], schema.name))
            cid, cls = channels[channel.id]
            body = pb.fill(cls(), json.loads(msg.data)).SerializeToString()
            w.add_message(cid, log_time=msg.log_time, data=body, publish_time=msg.publish_time,
                          sequence=msg.sequence)
        w.finish()


def _same_but_source(a: Any, b: Any) -> None:
    assert a.nodes == b.nodes and a.rows == b.rows and a.events == b.events


@pytest.mark.parametrize("kind", ["poses", "contacts"])
def test_protobuf_logs_extract_like_json(tmp_path: Path, kind: str) -> None:
    pytest.importorskip("google.protobuf")
    from mcap_helpers import make_log_module
    from sec_format.converters.mcap_extract import extract

    ml = make_log_module()
    src, dst = tmp_path / f"{kind}.mcap", tmp_path / f"{kind}-pb.mcap"
    (ml.write_pose_log if kind == "poses" else ml.write_contact_log)(src, frames=600, seed=2)
    _to_protobuf(src, dst)
    with open(dst, "rb") as fh:
        from mcap.reader import make_reader

        assert {c.message_encoding for c in make_reader(fh).get_summary().channels.values()} == {"protobuf"}
    _same_but_source(extract(dst), extract(src))
    out = tmp_path / "out.json"
    res = CliRunner().invoke(cli, ["extract", str(dst), "-o", str(out)])
    assert res.exit_code == 0, res.output
    _same_but_source(loads(out.read_text()), extract(src))


def test_protobuf_errors_name_channel_and_message(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("google.protobuf")
    pb = pytest.importorskip("protobuf_helpers")
    from mcap.writer import Writer

    path = tmp_path / "bad.mcap"
    with open(path, "wb") as out:
        w = Writer(out)
        w.start(profile="", library="test")
        sid = w.register_schema("foxglove.FrameTransform", "protobuf", pb.schema_bytes(pb.foxglove_files()))
        cid = w.register_channel("/tf", "protobuf", sid)
        w.add_metadata("sec.geometry", {"hand": '{"shape": "sphere", "radius": 0.04}'})
        w.add_message(cid, log_time=1, data=b"\xff\xff\xff", publish_time=1, sequence=1)
        w.finish()
    res = CliRunner().invoke(cli, ["extract", str(path), "-o", str(tmp_path / "o.json")])
    assert res.exit_code != 0 and "Traceback" not in res.output
    assert str(path) in res.output and "'/tf'" in res.output and "message 0" in res.output
    assert "not a protobuf foxglove.FrameTransform" in res.output

    bad_schema = tmp_path / "badschema.mcap"
    with open(bad_schema, "wb") as out:
        w = Writer(out)
        w.start(profile="", library="test")
        sid = w.register_schema("foxglove.FrameTransform", "protobuf", b"not a descriptor set")
        w.register_channel("/tf", "protobuf", sid)
        w.finish()
    res = CliRunner().invoke(cli, ["extract", str(bad_schema), "-o", str(tmp_path / "o.json")])
    assert res.exit_code != 0 and "[bad-schema]" in res.output and "'/tf'" in res.output

    import builtins

    real_import = builtins.__import__

    def no_protobuf(name: str, *args: Any, **kwargs: Any) -> Any:
        if name.startswith("google.protobuf") or name == "google":
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_protobuf)
    res = CliRunner().invoke(cli, ["extract", str(path), "-o", str(tmp_path / "o.json")])
    assert res.exit_code != 0 and "[missing-dependency]" in res.output and "sec-format[protobuf]" in res.output
