"""Tool use on the arm (issue 20, item 1 with items 5-6): stir, cut and chop with the Panda holding the tool by friction.

The models are learned from demonstrations recorded with the arm itself (``sec demonstrate --hand arm``: its
own via-point generator with noise, not the planner), three per action; every run is on a short scene.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.cli import cli
from sec_format.converters.registry import write
from sec_format.execution.demonstrations import make_scene
from sec_format.execution.planning import plan, plan_from_dict
from sec_format.execution.scene import load_scene
from sec_format.execution.teaching import demonstrated_model

mujoco = pytest.importorskip("mujoco", reason="the sim extra (MuJoCo) is not installed")
pytest.importorskip("mink", reason="the sim extra (mink) is not installed")
pytest.importorskip("ruckig", reason="the sim extra (ruckig) is not installed")

from sec_format.execution.arm_demonstrations import arm_demonstration  # noqa: E402
from sec_format.execution.mujoco_sim import scene_mjcf, simulate  # noqa: E402

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenes"
TOOLS = ("stir", "cut", "chop")


@pytest.fixture(scope="module")
def models(tmp_path_factory: pytest.TempPathFactory) -> dict[str, sf.SEC]:
    """Models learned from 3 arm demonstrations each (MCAP logs), with their spatial anchors."""
    root = tmp_path_factory.mktemp("arm-tool-demos")
    return {action: demonstrated_model(action, root, 3, hand="arm") for action in TOOLS}


@pytest.mark.parametrize("action", TOOLS)
def test_the_arm_uses_the_tool_as_the_model_says(models: dict[str, sf.SEC], action: str) -> None:
    """A new scene with a bystander: the plan for the arm runs as the model, with the tool held by friction."""
    scene = make_scene(action, 2001, 1)
    p = plan(models[action], scene, hand="arm")
    assert p.hand == "arm" and p.mode == "tool"
    tool = next(o for o in scene.objects if o.tool)
    assert [g["width"] for g in p.arm.gripper] == [0.08, 0.0, 0.08]   # open, close on the tool, open to put it back
    xml = scene_mjcf(scene, arm=True)
    assert "mocap" not in xml and "grip/" not in xml                  # no palm, no grasp weld
    ex = simulate(p)
    assert ex.success, (action, ex.difference, [r for r in ex.requirements if r["ok"] is False])
    assert "T" in ex.executed.row("hand", tool.id)
    # the tool went up with the gripper: it was carried, by the fingers' friction alone
    z = ex.run.poses[:, ex.run.bodies.index(tool.id), 2]
    assert z.max() > tool.position[2] + 0.05 and abs(z[-1] - tool.position[2]) < 0.01   # and put back down
    target = p.bindings[models[action].meta["spatial_anchors"]["tool"]["target"]]
    if action != "stir":   # the blade passed through the loaf: the split came from the run, a new node
        assert [e for e in ex.run.grasp_events if e[1] == "split" and e[2] == target]
        assert scene.object(target).piece in ex.executed.node_ids
    assert sf.classify(ex.executed).goal_category == ("Rearrange" if action == "stir" else "Destroy")


def test_a_tool_the_fingers_do_not_close_on_stays_where_it_stood(models: dict[str, sf.SEC]) -> None:
    """The same cut with the gripper left open: the knife is not carried (no weld), so nothing is cut."""
    p = plan(models["cut"], make_scene("cut", 2002, 0), hand="arm")
    open_hand = plan_from_dict({**p.to_dict(), "arm": {**p.arm.to_dict(), "gripper": [p.arm.to_dict()["gripper"][0]]}})
    ex = simulate(open_hand)
    assert not ex.success
    assert not [e for e in ex.run.grasp_events if e[1] == "split"] and "bread-2" not in ex.executed.node_ids
    knife = p.scene.object("knife")
    assert abs(ex.run.poses[:, ex.run.bodies.index("knife"), 2].max() - knife.position[2]) < 0.01


@pytest.mark.parametrize("action, axis", [("stir", 2), ("cut", 1)])
def test_the_learned_tool_path_moves_the_arm_plan(models: dict[str, sf.SEC], action: str, axis: int) -> None:
    """Moving the learned tool points 1 cm (the stir up, the cut along the loaf's y) moves the planned use by 1 cm."""
    model = models[action]
    scene = make_scene(action, 4001, 0)
    anchors = copy.deepcopy(model.meta["spatial_anchors"])
    for point in anchors["tool"]["path"]:
        point["tool"]["mean"][axis] += 0.01
    a = plan(model, scene, hand="arm")
    b = plan(model.replace(meta={**model.meta, "spatial_anchors": anchors}), scene, hand="arm")
    use = [i for i, m in enumerate(a.motions) if m.note in ("use", "hold")]
    target = next(o for o in scene.objects if not o.tool and o.label in ("bread", "bowl"))
    direction = np.array([0.0, 0.0, 1.0]) if axis == 2 else np.array([-np.sin(target.yaw), np.cos(target.yaw), 0.0])
    shift = [np.subtract(b.motions[i].end, a.motions[i].end) for i in use]
    assert use and np.allclose(shift, [0.01 * direction] * len(use), atol=1e-3), shift


def test_arm_demonstrations_of_tools_are_not_the_planners_motions(models: dict[str, sf.SEC]) -> None:
    """The arm's demonstration of a cut passes through via points and grasps the knife at a depth of its own."""
    scene, motions, _ = arm_demonstration("cut", 0)
    p = plan(models["cut"], scene, hand="arm")
    assert any(m.note.endswith("via point") for m in motions) and not any("via" in m.note for m in p.motions)
    grip = [m.end[2] for m in motions if m.kind == "touch"], [m.end[2] for m in p.motions if m.kind == "touch"]
    assert abs(grip[0][0] - grip[1][0]) > 1e-4
    path = models["cut"].meta["spatial_anchors"]["tool"]["path"]
    assert all("tool" in point and point["tool"]["n"] == 3 for point in path)   # learned for the tool's centre


def test_cli_demonstrates_plans_and_simulates_stir_with_the_arm(models: dict[str, sf.SEC], tmp_path: Path) -> None:
    run = CliRunner().invoke
    assert run(cli, ["demonstrate", "stir", "-n", "1", "--seed", "5", "--hand", "arm", "-o", str(tmp_path / "demos"),
                      "-q"]).exit_code == 0
    assert (tmp_path / "demos" / "stir-005.mcap").stat().st_size > 0
    model, plan_file = tmp_path / "model.json", tmp_path / "plan.json"
    write(models["stir"], model)
    done = run(cli, ["plan", str(model), "--scene", str(EXAMPLES / "stir-seed1.json"), "--hand", "arm",
                      "-o", str(plan_file), "-q"])
    assert done.exit_code == 0, done.output
    doc = json.loads(plan_file.read_text())
    assert doc["hand"] == "arm" and doc["mode"] == "tool" and doc["arm"]["hand_shape"] == "grasp"
    done = run(cli, ["simulate", str(plan_file)])
    assert done.exit_code == 0, done.output
    out = done.output
    assert "arm hand" in out and "executed SEC matches the model's" in out
    assert load_scene(EXAMPLES / "stir-seed1.json").object("spoon").tool


def _across_the_cut(ex: object, scene: object) -> float:
    """m the held blade's centre is off the middle of the cut's gap (along the loaf's axis) when the piece appears."""
    run = ex.run  # type: ignore[attr-defined]
    blade = next(o for o in scene.objects if o.tool)  # type: ignore[attr-defined]
    loaf = next(o for o in scene.objects if o.piece)  # type: ignore[attr-defined]
    t = next(e[0] for e in run.grasp_events if e[1] == "split")
    pose = run.poses[int(np.searchsorted(run.times, t))]
    first, second = pose[run.bodies.index(loaf.id), :3], pose[run.bodies.index(loaf.piece), :3]
    axis = (second - first) * np.array([1.0, 1.0, 0.0])
    return float((pose[run.bodies.index(blade.id), :3] - (first + second) / 2) @ (axis / np.linalg.norm(axis)))


def test_the_arm_carries_a_held_tool_s_weight_so_a_chop_stays_in_the_cut(models: dict[str, sf.SEC]) -> None:
    """Chop seed 2037 of the 100-scene bench (one bystander): the arm's controller compensates the cleaver's
    weight, so the blade passes through the middle of the 8 mm gap and touches both halves when the piece appears.

    Uncompensated, the 0.27 kg cleaver bent the servos: the blade was 0.94 mm off the middle at the split (2 mm
    clear of each half when centred, so more than the 3 mm contact tolerance from the piece), and the run had the
    cleaver-bread-2 row N at the key event where the piece appears (the model: T)."""
    scene = make_scene("chop", 2037, 1)
    p = plan(models["chop"], scene, hand="arm")
    ex = simulate(p)
    assert abs(_across_the_cut(ex, scene)) < 0.0006
    assert ex.success, ex.difference
