"""Real recordings as a demonstration source (issue 20, item 5): MANIAC's metre positions, in the camera's frame,
levelled to the table (``sec learn --anchors --up auto``), then planned for the arm and simulated.

The take-down test needs the MANIAC training set in ../shared (it skips without it); the levelling tests run on
the MANIAC recordings the repository already holds under tests/data/maniac (no take-down among them).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.cli import cli
from sec_format.execution.camera import level, level_all, table_up

DATA = Path(__file__).resolve().parent / "data" / "maniac"
CUTTING = sorted((DATA / "small" / "CUTTING_SECs").iterdir())


def _heights(sec: sf.SEC) -> tuple[float, float]:
    """The spread of the objects' positions at the first key event: along z, and in the x-y plane (m)."""
    hands = {n.id for n in sec.nodes if n.role == "hand"}
    p = np.array([a.pose.position for a in sec.annotations_at(0) if a.node not in hands and a.pose is not None])
    return float(np.std(p[:, 2])), float(np.linalg.norm(np.std(p[:, :2], axis=0)))


def test_the_table_plane_of_a_camera_recording_is_level_after_levelling() -> None:
    """In the camera frame the objects on the table spread as much in depth (z) as across the image; levelled,
    their heights differ by their sizes only (a few cm), and up points back towards the camera, tilted by its pitch."""
    sec = sf.read(CUTTING[0])
    up = table_up(sec)
    assert up.up[2] < 0 and 30 < up.tilt < 70 and up.objects >= 4
    before, after = _heights(sec), _heights(level(sec))
    assert before[0] > 0.08 and after[0] < 0.04 and after[1] > 2 * after[0], (before, after)
    # distances between the objects are kept (a rotation): metres carry over
    a = np.array([x.pose.position for x in sec.annotations_at(0) if x.pose is not None])
    b = np.array([x.pose.position for x in level(sec).annotations_at(0) if x.pose is not None])
    assert np.allclose(np.linalg.norm(a - a[0], axis=1), np.linalg.norm(b - b[0], axis=1), atol=1e-9)


def test_a_recording_whose_own_plane_cannot_be_told_takes_the_recordings_common_up() -> None:
    secs = [sf.read(p) for p in CUTTING]
    few = secs[0].replace(annotations=[a for a in secs[0].annotations if a.node in {"4", "5", "8"} or a.event > 0])
    with pytest.raises(ValueError, match="the table plane needs 4"):
        table_up(few)
    pixels = sf.read(DATA / "small" / "HIDING_SECs" / "Hiding_02")   # 2-D image positions: nothing to level
    out, notes = level_all([few, *secs[1:], pixels])
    assert len(notes) == 1 and "common up" in notes[0]
    assert out[0].meta["levelled"]["common"] and not out[0].meta["levelled"]["estimated"]
    assert all(s.meta["levelled"]["estimated"] for s in out[1:-1])
    assert out[-1] is pixels and "levelled" not in out[-1].meta


def test_cli_up_needs_anchors_and_a_direction(tmp_path: Path) -> None:
    run = CliRunner().invoke
    files = [str(p) for p in CUTTING]
    out = tmp_path / "m.json"
    bad = run(cli, ["learn", *files, "--up", "auto", "-o", str(out)])
    assert bad.exit_code == 64 and "give --anchors too" in bad.output and not out.exists()   # a usage error
    bad = run(cli, ["learn", *files, "--anchors", "--up", "0,0,0", "-o", str(out)])
    assert bad.exit_code == 64 and "not all 0" in bad.output and not out.exists()
    done = run(cli, ["learn", *files, "--denoise", "--anchors", "--up", "auto", "-o", str(out), "-q"])
    assert done.exit_code == 0, done.output
    anchors = json.loads(out.read_text())["meta"]["spatial_anchors"]
    assert anchors["events"] and all(e["time"] is None for e in anchors["events"])   # key frames, no seconds
    assert run(cli, ["anchors", str(out)]).exit_code == 0   # a valid model file all the same (it was not)


pytest.importorskip("mujoco", reason="the sim extra (MuJoCo) is not installed")


def test_a_take_down_learned_from_real_recordings_is_planned_for_the_arm_and_simulated(
        maniac_dir: Path, tmp_path: Path) -> None:
    """The ten MANIAC take-downs (a cup or a box lifted off another object onto the table, seen by an RGB-D
    camera): levelled, the anchors put the base below the object at the first touch and the release on the
    table a base's height lower; the model, bound to a scene's cube and base, plans for the Panda and runs."""
    pytest.importorskip("mink", reason="the sim extra (mink) is not installed")
    from sec_format.execution.demonstrations import make_scene
    from sec_format.execution.mujoco_sim import simulate
    from sec_format.execution.planning import plan

    run = CliRunner().invoke
    files = [str(p / "GraphML.xml") for p in sorted((maniac_dir / "TAKE_DOWN_SECs").iterdir())]
    models = {}
    for name, extra in (("camera", []), ("levelled", ["--up", "auto"])):
        out = tmp_path / f"{name}.json"
        done = run(cli, ["learn", *files, "--denoise", "--anchors", "--label", "take down", "-o", str(out), "-q", *extra])
        assert done.exit_code == 0, done.output
        models[name] = sf.read(out)
    a = models["levelled"].meta["spatial_anchors"]
    roles, touch, release = a["roles"], a["phases"]["touch"], a["phases"]["release"]
    at = {e["event"]: e["positions"] for e in a["events"]}
    base = at[touch]["secondary"]["mean"]
    drop = at[release]["primary"]["mean"][2] - at[touch]["primary"]["mean"][2]
    assert base[2] < -0.08 and np.hypot(base[0], base[1]) < 0.06      # the base under the object, not beside it
    assert drop < -0.08                                               # let go a base's height lower: on the table
    # in the camera frame the same recordings put the base 6 cm "above" (z is depth) and 10 cm beside
    c = {e["event"]: e["positions"] for e in models["camera"].meta["spatial_anchors"]["events"]}
    assert c[touch]["secondary"]["mean"][2] > 0.03
    scene = make_scene("take-down", 2001, 1)
    p = plan(models["levelled"], scene, bind={roles["primary"]: "cube", roles["secondary"]: "base"}, hand="arm")
    ex = simulate(p)
    assert ex.success, ex.difference
    end = ex.run.poses[-1, ex.run.bodies.index("cube")]
    assert end[2] < 0.03                                              # on the table, off the base
