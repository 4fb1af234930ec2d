"""Extracting SECs from generated raw logs: contact streams, pose streams, flicker, roles, the CLI."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from mcap_helpers import make_log_module
from sec_format import load
from sec_format.cli import cli
from sec_format.converters import mcap_messages as mm
from sec_format.converters.mcap_extract import extract, pose_entity
from sec_format.converters.mcap_geometry import Box, Sphere, gap, parse_shape, rotation
from sec_format.converters.mcap_streams import LogWriter
from sec_format.core.errors import ReadError

ml = make_log_module()
DATA = Path(__file__).parent / "data" / "mcap"


@pytest.fixture(scope="module")
def contact_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("logs") / "contacts.mcap"
    ml.write_contact_log(path, frames=3000, seed=3, flicker=0.03, occlusion=0.005, chunk_size=4096)
    return path


@pytest.fixture(scope="module")
def pose_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("logs") / "poses.mcap"
    ml.write_pose_log(path, frames=1000, seed=5, noise=0.0008)
    return path


def _frac(sec, k: int, frames: int) -> float:
    return sec.events[k].frame / (frames - 1)


def test_contact_stream_gives_put_on_top(contact_log: Path) -> None:
    sec = extract(contact_log)
    expected = ml.expected_sec()
    assert sec.same_chain(expected)
    assert [n.role for n in sec.nodes] == ["hand", "object", "object", "background"]  # from sec.roles
    # key events at the scene's phase boundaries, times from the log (100 Hz, relative to the first frame)
    bounds = [0.0, ml.TOUCH, ml.LIFT, ml.SET, ml.RELEASE]
    for k, b in enumerate(bounds):
        assert abs(_frac(sec, k, 3000) - b) < 2 / 3000
        assert sec.events[k].time == pytest.approx(sec.events[k].frame / 100.0)
    assert sec.meta["source"]["frames"] == 3000 and sec.meta["source"]["start"] == {"sec": ml.START_SEC, "nsec": 0}


def test_flicker_is_filtered_only_by_min_duration(contact_log: Path) -> None:
    raw = extract(contact_log, min_duration=0)
    assert raw.n_events > 20  # every flicker is a change
    assert raw.compressed().n_events == raw.n_events
    assert extract(contact_log, min_duration=0.05).same_chain(ml.expected_sec())
    # a filter longer than a phase swallows real key events too
    assert extract(contact_log, min_duration=20).n_events == 1


def test_roles_from_options_override_metadata(contact_log: Path) -> None:
    sec = extract(contact_log, hand="block2", background=["table", "block1"])
    assert {n.id: n.role for n in sec.nodes} == {"hand": "hand", "block1": "background", "block2": "hand",
                                                 "table": "background"}
    with pytest.raises(ValueError, match="both hand and background"):
        extract(contact_log, hand="table", background="table")


def test_pose_stream_with_geometry_metadata(pose_log: Path) -> None:
    sec = extract(pose_log)
    assert sec.same_chain(ml.expected_sec())
    assert sec.meta["source"]["topic"] == "poses" and sec.meta["source"]["tolerance"] == 0.005
    # a tolerance far below the pose noise loses the resting contacts; a huge one makes everything touch
    assert not extract(pose_log, tolerance=0.0).same_chain(ml.expected_sec())
    everything = extract(pose_log, tolerance=1.0)
    assert set(everything.column(0).values()) == {"T"}


def test_pose_in_frame_streams_and_geometry_option(tmp_path: Path) -> None:
    """Entities from PoseInFrame topics (/poses/<id>), shapes given as an option; an entity leaves (max_age)."""
    path = tmp_path / "pif.mcap"
    with LogWriter(path) as log:
        chans = {n: log.channel(f"/poses/{n}", mm.POSE_IN_FRAME) for n in ("hand", "cup")}
        for k in range(200):
            t = 10**9 + k * 10_000_000
            z = 0.45 - k * 0.005 if k < 90 else 0.0 if k < 110 else (k - 110) * 0.005  # down onto the cup, up
            log.pose(chans["hand"], t, "world", (0.0, 0.0, 0.13 + max(z, 0.0)))
            if k < 180:  # the cup's tracker loses it at frame 180
                log.pose(chans["cup"], t, "world", (0.0, 0.0, 0.05))
    geometry = {"hand": {"sphere": 0.03}, "cup": {"box": [0.1, 0.1, 0.1]}}
    sec = extract(path, geometry=geometry, max_age=0.05, min_duration=0.02, hand="hand")
    assert sec.row("hand", "cup") == "NTNA"
    assert sec.events[0].frame == 0 and 88 <= sec.events[1].frame <= 90 and 110 <= sec.events[2].frame <= 112
    assert sec.events[3].frame == 185  # the cup's last pose (frame 179) is older than 50 ms from frame 185 on
    with pytest.raises(ReadError, match="no entity geometry"):
        extract(path)
    assert pose_entity("/robot/hand/pose") == "hand" and pose_entity("/poses/cup") == "cup"


def test_frame_transforms_compose_along_the_tree(tmp_path: Path) -> None:
    """foxglove.FrameTransforms with a chain world -> table -> block: positions compose."""
    path = tmp_path / "tree.mcap"
    with LogWriter(path) as log:
        log.geometry({"block": {"box": [0.1, 0.1, 0.1]}, "table": {"box": [1, 1, 0.1]}})
        ch = log.channel("/tf", mm.FRAME_TRANSFORMS)
        for k in range(50):
            t = k * 20_000_000
            z = 0.1 if k < 25 else 0.3
            log.write(ch, t, {"transforms": [
                {"timestamp": mm.ns_stamp(t), "parent_frame_id": "world", "child_frame_id": "table",
                 "translation": {"x": 1, "y": 2, "z": 0.5}, "rotation": {"x": 0, "y": 0, "z": 0, "w": 1}},
                {"timestamp": mm.ns_stamp(t), "parent_frame_id": "table", "child_frame_id": "block",
                 "translation": {"x": 0, "y": 0, "z": z}, "rotation": {"x": 0, "y": 0, "z": 0.38268343, "w": 0.92387953}},
            ]})
    sec = extract(path)
    assert sec.row("block", "table") == "TN"
    assert sec.events[1].frame == 25


def test_geometry_gaps() -> None:
    ident = rotation((0.0, 0.0, 0.0, 1.0))
    assert gap(Sphere(1), ((0, 0, 0), ident), Sphere(1), ((3, 0, 0), ident)) == pytest.approx(1)
    assert gap(Sphere(0.5), ((0, 0, 2), ident), Box((2, 2, 2)), ((0, 0, 0), ident)) == pytest.approx(0.5)
    assert gap(Sphere(0.5), ((0, 0, 0.5), ident), Box((2, 2, 2)), ((0, 0, 0), ident)) == pytest.approx(-1.0)
    # a box turned 45 degrees about z reaches out sqrt(2)/2 along x
    q = (0.0, 0.0, math.sin(math.pi / 8), math.cos(math.pi / 8))
    g = gap(Box((1, 1, 1)), ((0, 0, 0), rotation(q)), Box((1, 1, 1)), ((1.5, 0, 0), ident))
    assert g == pytest.approx(1.5 - 0.5 - math.sqrt(2) / 2, abs=1e-9)
    assert gap(Box((1, 1, 1)), ((0, 0, 0), ident), Box((1, 1, 1)), ((0, 0, 1.0), ident)) == pytest.approx(0)
    assert parse_shape('{"shape": "sphere", "radius": 0.1}', "x") == Sphere(0.1)
    for bad in ({"shape": "cone"}, {"box": [1, 2]}, {"sphere": -1}, "nope", 3):
        with pytest.raises(ValueError):
            parse_shape(bad, "x")


def test_cli_extract(contact_log: Path, tmp_path: Path) -> None:
    out = tmp_path / "out.json"
    res = CliRunner().invoke(cli, ["extract", str(contact_log), "-o", str(out), "--min-duration", "0.1"])
    assert res.exit_code == 0, res.output
    assert "3000 frames -> 5 key events" in res.output
    assert load(out).same_chain(ml.expected_sec())
    res = CliRunner().invoke(cli, ["extract", str(contact_log), "-o", "-", "-q", "--hand", "hand"])
    assert res.exit_code == 0 and json.loads(res.output)["format"] == "sec"
    res = CliRunner().invoke(cli, ["extract", str(contact_log), "-o", str(tmp_path / "x.graphml")])
    assert res.exit_code in (0, 2)  # graphml is another helper's writer: works, or is reported as unavailable
    assert "Traceback" not in res.output


def test_cli_extract_pose_log_with_geometry_option(pose_log: Path, tmp_path: Path) -> None:
    geo = tmp_path / "geo.json"
    geo.write_text(json.dumps(ml.GEOMETRY))
    out = tmp_path / "p.json"
    res = CliRunner().invoke(cli, ["extract", str(pose_log), "-o", str(out), "--geometry", str(geo),
                                   "--tolerance", "0.004"])
    assert res.exit_code == 0, res.output
    assert load(out).same_chain(ml.expected_sec())
    res = CliRunner().invoke(cli, ["extract", str(pose_log), "-o", str(out), "--geometry", "{bad"])
    assert res.exit_code == 64 and "--geometry" in res.output


def test_committed_contact_fixture() -> None:
    """tests/data/mcap/contacts.mcap: 1200 frames from make_log.py --seed 7 (a file, not regenerated)."""
    sec = extract(DATA / "contacts.mcap")
    assert sec.same_chain(ml.expected_sec())


def test_flicker_in_the_first_frames_is_no_key_event(tmp_path: Path) -> None:
    """A contact reported only in the first two frames: the first column is what held afterwards."""
    path = tmp_path / "start.mcap"
    with LogWriter(path) as log:
        ch = log.channel("/contacts", mm.CONTACT_FRAME)
        for k in range(300):
            touching = [["hand", "cup"]] if k < 2 or 100 <= k < 200 else []
            log.contact(ch, k * 10_000_000, ["hand", "cup"], touching)
    sec = extract(path)
    assert sec.row("hand", "cup") == "NTN"
    assert [e.frame for e in sec.events] == [0, 100, 200]
    assert extract(path, min_duration=0).row("hand", "cup") == "TNTN"


def test_geometry_written_after_the_poses(tmp_path: Path) -> None:
    """Shapes and roles recorded at the end of the log are found through the summary's metadata index."""
    path = tmp_path / "late.mcap"
    with LogWriter(path) as log:
        ch = log.channel("/tf", mm.FRAME_TRANSFORM)
        for k in range(400):
            for name, pos in ml.scene(k / 399).items():
                log.transform(ch, k * 10_000_000, "world", name, pos)
        log.geometry(ml.GEOMETRY)
        log.roles(ml.ROLES)
    sec = extract(path)
    assert sec.same_chain(ml.expected_sec())


def test_contact_messages_with_whitespace_around_the_json(tmp_path: Path) -> None:
    """Valid JSON with whitespace around the document (another recorder's formatting) extracts the same."""
    from mcap.writer import Writer

    path = tmp_path / "ws.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        ch = w.register_channel("/contacts", "json", w.register_schema(mm.CONTACT_FRAME, "jsonschema",
                                                                       mm.schema_bytes(mm.CONTACT_FRAME)))
        for k in range(100):
            touching = [["hand", "cup"]] if 30 <= k < 70 else []
            body = json.dumps({"timestamp": mm.ns_stamp(k * 10_000_000), "present": ["hand", "cup"],
                               "touching": touching}, indent=1 if k % 2 else None)
            w.add_message(ch, k * 10_000_000, ((" \n" if k % 3 else "") + body + "\n").encode(), k * 10_000_000)
        w.finish()
    sec = extract(path)
    assert sec.row("hand", "cup") == "NTN" and sec.meta["source"]["frames"] == 100


def test_make_log_ros2_without_mcap_ros2_is_one_error_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    """docs/mcap.md's ROS 2 generator, where mcap-ros2-support is not installed: a located error line
    and exit 2, not an ImportError traceback, and no output file."""
    monkeypatch.setitem(sys.modules, "mcap_ros2", None)
    monkeypatch.setitem(sys.modules, "mcap_ros2.writer", None)
    out = tmp_path / "tf.mcap"
    with pytest.raises(SystemExit) as exc:
        ml.main(["ros2", str(out), "--frames", "10"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err == (f"{out}: error: the ros2 variant needs the mcap-ros2-support package "
                   "(pip install mcap-ros2-support) [missing-dependency]\n")
    assert not out.exists()
