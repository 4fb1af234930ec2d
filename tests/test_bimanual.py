"""Bimanual hold and cut on the floating hands (issue 20 item 6): two hand nodes, learned, planned, simulated
(on two arms: tests/test_arm_bimanual.py)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

import sec_format as sf
from sec_format.execution.teaching import demonstrated_model
from sec_format.cli import main
from sec_format.converters.registry import write
from sec_format.core.errors import ReadError
from sec_format.execution.planning import PlanError, plan, plan_from_dict
from sec_format.execution.scene import load_scene, scene_from_dict

mujoco = pytest.importorskip("mujoco", reason="the sim extra (MuJoCo) is not installed")

from sec_format.execution.mujoco_sim import simulate  # noqa: E402

SCENE = Path(__file__).parent.parent / "examples" / "scenes" / "hold-and-cut-seed1.json"


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> sf.SEC:
    """A hold-and-cut model from three demonstrations (MCAP logs), with its spatial anchors."""
    learned = demonstrated_model("hold-and-cut", tmp_path_factory.mktemp("bimanual"), 3, hand="floating", label="cut")
    skipped = learned.meta["spatial_anchors"]["observations"]["skipped"]
    assert not skipped, skipped
    return learned


def test_the_second_hand_of_a_scene_is_checked_and_located() -> None:
    doc = json.loads(SCENE.read_text())
    assert scene_from_dict(doc).second_hand is not None
    bad = copy.deepcopy(doc)
    bad["second_hand"]["id"] = bad["hand"]["id"]
    with pytest.raises(ReadError) as exc:
        scene_from_dict(bad, "s.json")
    d = exc.value.diagnostics[0]
    assert d.code == "scene-duplicate-id" and d.location.path == ("second_hand", "id")


def test_learning_finds_both_hands_roles(model: sf.SEC) -> None:
    anchors = model.meta["spatial_anchors"]
    assert anchors["roles"]["hand"] == "hand" and anchors["roles"]["primary"] == "knife"
    assert anchors["roles"]["support_hand"] == "hand2"
    assert anchors["support"]["object"] == "bread" and anchors["support"]["position"]["n"] == 3
    assert len([n for n in model.nodes if n.role == "hand"]) == 2
    from sec_format.execution.anchors import describe

    assert any(line.startswith("support: hand2 holds bread from key event") for line in describe(anchors))


def test_hold_and_cut_plans_both_hands_and_runs_as_the_model(model: sf.SEC) -> None:
    scene = load_scene(SCENE)
    p = plan(model, scene, hand="floating")
    assert p.bindings["hand2"] == "hand2" and {m.hand for m in p.motions} == {None, "hand2"}
    run = simulate(p)
    assert run.equivalent, run.difference
    assert "T" in run.executed.row("bread", "hand2")          # the holding hand's rows are the model's
    assert "T" in run.executed.row("knife", "bread-2")         # the loaf was cut while held
    assert all("hand2" not in s for s in run.side_effects)


def test_a_one_hand_scene_is_refused(model: sf.SEC) -> None:
    scene = load_scene(SCENE)
    doc = scene.to_dict()
    del doc["second_hand"]
    for hand in ("floating", "arm"):
        with pytest.raises(PlanError) as exc:
            plan(model, scene_from_dict(doc), hand=hand)
        assert exc.value.diagnostics[0].code == "plan-no-hand"


def _run(args: list[str]) -> int:
    """The exit status of ``sec ARGS`` (click ends every run with SystemExit)."""
    with pytest.raises(SystemExit) as end:
        main(args)
    return int(end.value.code or 0)


def test_the_cli_plans_and_simulates_both_floating_hands(model: sf.SEC, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "model.json"
    write(model, path)
    out = tmp_path / "plan.json"
    assert _run(["plan", str(path), "--scene", str(SCENE), "--hand", "floating", "-o", str(out), "-q"]) == 0
    doc = json.loads(out.read_text())
    assert {s.get("hand") for s in doc["segments"]} == {None, "hand2"}
    executed = tmp_path / "executed.json"
    assert _run(["simulate", str(out), "-o", str(executed), "--format", "json"]) in (0, 1)
    result = json.loads(capsys.readouterr().out)
    assert result["equivalent"] and result["bindings"]["hand2"] == "hand2"
    assert {n["id"] for n in json.loads(executed.read_text())["nodes"] if n["role"] == "hand"} == {"hand", "hand2"}


def test_a_plan_file_moving_an_unknown_hand_or_jumping_is_refused_located(model: sf.SEC) -> None:
    doc = plan(model, load_scene(SCENE), hand="floating").to_dict()
    first = next(i for i, s in enumerate(doc["segments"]) if s.get("hand") == "hand2")
    bad = copy.deepcopy(doc)
    bad["segments"][first]["hand"] = "hand3"
    with pytest.raises(ReadError) as exc:
        plan_from_dict(bad, "p.json")
    d = exc.value.diagnostics[0]
    assert d.code == "plan-unknown-hand" and d.location.path == ("segments", first, "hand")
    jump = copy.deepcopy(doc)
    jump["segments"][first + 1]["start"][0] += 0.05   # the second hand's segments must join up too
    jump["segments"][first + 1]["end"][0] += 0.05
    with pytest.raises(ReadError) as exc:
        plan_from_dict(jump, "p.json")
    assert any(d.code == "plan-discontinuous" and d.location.path == ("segments", first + 1, "start")
               and "segment " + str(first) + " ends" in d.message for d in exc.value.diagnostics)
