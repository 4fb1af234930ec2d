"""Execution by the robot arm (issue 20 items 1-3): the Panda model, IK, time parametrisation, friction grasps."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sec_format as sf
from sec_format.execution.teaching import demonstrated_model
from sec_format.cli import main
from sec_format.converters.registry import write
from sec_format.execution.demonstrations import make_scene
from sec_format.execution.planning import PlanError, plan, plan_from_dict
from sec_format.execution.scene import load_scene

mujoco = pytest.importorskip("mujoco", reason="the sim extra (MuJoCo) is not installed")
pytest.importorskip("mink", reason="the sim extra (mink) is not installed")
pytest.importorskip("ruckig", reason="the sim extra (ruckig) is not installed")

from sec_format.execution.mujoco_sim import build_mjcf, scene_mjcf, simulate  # noqa: E402
from sec_format.execution.robot import PANDA, robot_xml  # noqa: E402

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenes"


def _run(args: list[str]) -> int:
    """The exit status of ``sec ARGS`` (click ends every run with SystemExit)."""
    with pytest.raises(SystemExit) as end:
        main(args)
    return int(end.value.code or 0)


@pytest.fixture(scope="module")
def models(tmp_path_factory: pytest.TempPathFactory) -> dict[str, sf.SEC]:
    """Models learned from 4 scripted demonstrations each (MCAP logs), with their spatial anchors."""
    out = {}
    root = tmp_path_factory.mktemp("arm-demos")
    for action in ("push-together", "put-on-top", "take-down", "put-over", "uncover"):
        out[action] = demonstrated_model(action, root, 4, hand="floating")
    return out


def test_the_panda_follows_its_published_kinematics_and_limits() -> None:
    m = mujoco.MjModel.from_xml_string(robot_xml())
    d = mujoco.MjData(m)
    qadr = [m.jnt_qposadr[m.joint(n).id] for n in PANDA.joint_names]
    d.qpos[qadr] = PANDA.home
    mujoco.mj_forward(m, d)
    # Franka's "ready" pose puts the hand's TCP at (0.3069, 0, 0.4869) m, pointing down
    assert np.allclose(d.site_xpos[m.site("tcp").id], [0.3069, 0.0, 0.4869], atol=5e-4)
    assert np.allclose(d.site_xmat[m.site("tcp").id].reshape(3, 3)[:, 2], [0, 0, -1], atol=1e-6)
    for j, name in enumerate(PANDA.joint_names):
        assert tuple(m.jnt_range[m.joint(name).id]) == pytest.approx((PANDA.lower[j], PANDA.upper[j]))
        act = m.actuator(name).id
        assert tuple(m.actuator_forcerange[act]) == pytest.approx((-PANDA.max_torque[j], PANDA.max_torque[j]))
    grip = m.actuator("gripper").id
    assert tuple(m.actuator_forcerange[grip]) == (-70.0, 70.0)
    assert m.nmocap == 0 and all(m.eq_type[i] != mujoco.mjtEq.mjEQ_WELD for i in range(m.neq))
    assert all(m.body_gravcomp[m.body(b).id] == 1 for b in PANDA.bodies)


def test_the_arm_scene_has_no_mocap_and_no_weld_and_its_base_clears_the_table() -> None:
    scene = load_scene(EXAMPLES / "put-on-top-seed1.json")
    m = mujoco.MjModel.from_xml_string(scene_mjcf(scene, arm=True))
    assert m.nmocap == 0 and m.neq == 1 and m.eq_type[0] == mujoco.mjtEq.mjEQ_JOINT
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    table, base = m.geom(scene.table_id).id, m.geom("link0").id
    assert mujoco.mj_geomDistance(m, d, table, base, 0.05, None) > 0.005
    assert "mocap" in build_mjcf(scene) and "mocap" not in scene_mjcf(scene, arm=True)


@pytest.mark.parametrize("action", ["push-together", "put-on-top", "take-down"])
def test_arm_runs_reproduce_the_model(models: dict[str, sf.SEC], action: str) -> None:
    done = 0
    for seed in (2000, 2001, 2002):
        p = plan(models[action], make_scene(action, seed, seed % 4), hand="arm")
        assert p.hand == "arm" and p.arm is not None
        ex = simulate(p)
        assert set(ex.executed.node_ids) <= {"hand", "table", *p.scene.object_ids}   # robot links are the hand
        done += ex.equivalent
    assert done == 3, action


def test_arm_trajectory_stays_within_the_limits_and_serves_the_segments(models: dict[str, sf.SEC]) -> None:
    p = plan(models["put-on-top"], make_scene("put-on-top", 2003, 1), hand="arm")
    a = p.arm
    assert np.all(np.abs(a.velocities) <= np.asarray(PANDA.max_velocity) + 1e-9)
    assert np.all(np.abs(a.accelerations) <= np.asarray(PANDA.max_acceleration) + 1e-9)
    assert np.all(a.positions >= np.asarray(PANDA.lower) - 1e-9) and np.all(a.positions <= np.asarray(PANDA.upper) + 1e-9)
    assert [x["segment"] for x in a.parts] == list(range(len(p.motions)))
    assert a.hand_shape == "grasp"          # PutOnTop's hand shape in the ontology
    assert [g["width"] for g in a.gripper] == [0.08, 0.0, 0.08]   # open, close (70 N), open
    assert all(g["max_force"] == 70.0 for g in a.gripper)
    push = plan(models["push-together"], make_scene("push-together", 2003, 1), hand="arm")
    assert push.arm.hand_shape == "flat" and [g["width"] for g in push.arm.gripper] == [0.0]


def test_a_grasp_that_slips_fails_honestly(models: dict[str, sf.SEC]) -> None:
    """Held by finger friction only: a 20 kg cube (196 N) outweighs 2 x 70 N x friction 1 and stays down."""
    scene = make_scene("put-on-top", 2000, 0)
    heavy = scene.with_object(replace(scene.object("cube"), mass=20.0))
    light = simulate(plan(models["put-on-top"], scene, hand="arm"))
    slipped = simulate(plan(models["put-on-top"], heavy, hand="arm"))
    assert light.equivalent
    assert not slipped.equivalent and slipped.difference
    # the floating palm's weld carries it (the defect of issue 20): only the arm is honest here
    assert simulate(plan(models["put-on-top"], heavy, hand="floating")).equivalent



def test_the_gripper_force_of_the_plan_is_the_force_applied(models: dict[str, sf.SEC]) -> None:
    """A 3 kg cube (29 N) is held with 70 N per finger, and slips with the plan's force cut to 10 N (2 x 10 N x 1)."""
    scene = make_scene("put-on-top", 2001, 0)
    scene = scene.with_object(replace(scene.object("cube"), mass=3.0))
    p = plan(models["put-on-top"], scene, hand="arm")
    assert simulate(p).equivalent
    weak = replace(p, arm=replace(p.arm, gripper=tuple({**g, "max_force": 10.0} for g in p.arm.gripper)))
    assert not simulate(weak).equivalent


def test_plan_json_arm_section_round_trips_and_validates(models: dict[str, sf.SEC], tmp_path: Path) -> None:
    p = plan(models["push-together"], load_scene(EXAMPLES / "push-together-seed1.json"), hand="arm")
    doc = json.loads(json.dumps(p.to_dict()))
    assert doc["version"] == "1.3" and doc["hand"] == "arm"
    assert doc["arm"]["joint_names"] == list(PANDA.joint_names)
    assert set(doc["arm"]["points"][0]) == {"time_from_start", "positions", "velocities", "accelerations"}
    back = plan_from_dict(doc)
    assert back.hand == "arm" and np.allclose(back.arm.positions, p.arm.positions, atol=1e-6)
    floating = plan(models["push-together"], load_scene(EXAMPLES / "push-together-seed1.json"), hand="floating")
    assert floating.to_dict()["hand"] == "floating" and "arm" not in floating.to_dict()


def _arm_plan_file(models: dict[str, sf.SEC], tmp_path: Path) -> tuple[Path, dict]:
    p = plan(models["push-together"], load_scene(EXAMPLES / "push-together-seed1.json"), hand="arm")
    doc = p.to_dict()
    path = tmp_path / "plan.json"
    path.write_text(json.dumps(doc))
    return path, doc


@pytest.mark.parametrize("edit, where", [
    (lambda d: d["arm"]["points"][40]["velocities"].__setitem__(0, 3.0), "$.arm.points[40].velocities[0]"),
    (lambda d: d["arm"]["points"][40]["positions"].__setitem__(3, 0.2), "$.arm.points[40].positions[3]"),
    (lambda d: d["arm"]["points"][41].__setitem__("time_from_start", d["arm"]["points"][40]["time_from_start"]),
     "$.arm.points[41].time_from_start"),
    (lambda d: d["arm"]["gripper"][0].__setitem__("max_force", 500.0), "$.arm.gripper[0]"),
])
def test_simulate_refuses_a_trajectory_beyond_the_limits(models: dict[str, sf.SEC], tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str], edit, where) -> None:
    path, doc = _arm_plan_file(models, tmp_path)
    edit(doc)
    path.write_text(json.dumps(doc))
    log = tmp_path / "run.mcap"
    assert _run(["simulate", str(path), "--log", str(log)]) == 2
    err = capsys.readouterr().err
    assert f"{path}:{where}" in err.replace(" ", "") or where in err, err
    assert "error:" in err and "[plan-trajectory]" in err
    assert not log.exists()


def test_simulate_refuses_segments_the_trajectory_does_not_perform(models: dict[str, sf.SEC], tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture[str]) -> None:
    path, doc = _arm_plan_file(models, tmp_path)
    for seg in doc["segments"][3:]:          # the push moved 5 cm sideways, the joint trajectory left as it was
        seg["start"][1] += 0.05
        seg["end"][1] += 0.05
    doc["segments"][2]["end"][1] += 0.05
    path.write_text(json.dumps(doc))
    assert _run(["simulate", str(path)]) == 2
    err = capsys.readouterr().err
    assert "$.arm.parts[2]" in err and "the trajectory does not perform the plan's segments" in err, err


def test_an_unreachable_target_is_refused_at_plan_time(models: dict[str, sf.SEC]) -> None:
    scene = load_scene(EXAMPLES / "push-together-seed1.json")
    far = scene.with_object(replace(scene.object("cube"), position=(0.47, 0.26, 0.025)))
    far = far.with_object(replace(far.object("block"), position=(0.36, 0.28, 0.03)))
    far = replace(far, objects=tuple(o for o in far.objects if o.id in ("cube", "block")),
                  hand=replace(far.hand, reach=1.3))
    plan(models["push-together"], far, hand="floating")   # the floating palm reaches it (the scene's reach sphere)
    with pytest.raises(PlanError) as info:
        plan(models["push-together"], far, hand="arm")
    d = info.value.diagnostics[0]
    assert d.code == "plan-unreachable" and "segment" in d.message and d.location.path[0] == "segments"
    assert "m from the arm's base at (0, -0.47)" in d.message and "workspace 0.35-0.75 m" in d.message, d.message


def test_a_scene_too_near_the_base_is_refused_at_plan_time_with_exit_2(models: dict[str, sf.SEC], tmp_path: Path,
                                                                       capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 20: the first draw of push together's seed 2012 (the cube 0.2 m from the base) is refused by `sec plan`
    (exit 2, the segment, the object and the distance named, nothing written), never simulated into a failure;
    `sec scene` makes that seed inside the workspace, and it plans."""
    from sec_format.execution.demonstrations import random_scene

    near, made = tmp_path / "near.json", tmp_path / "made.json"
    near.write_text(json.dumps(random_scene("push-together", 2012).to_dict()))
    model = tmp_path / "model.json"
    write(models["push-together"], str(model))
    out = tmp_path / "plan.json"
    assert _run(["plan", str(model), "--scene", str(near), "--hand", "arm", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "[plan-unreachable]" in err and "from the arm's base" in err and "cube" in err and not out.exists(), err
    assert _run(["scene", "push-together", "--seed", "2012", "-o", str(made), "-q"]) == 0
    assert _run(["plan", str(model), "--scene", str(made), "--hand", "arm", "-o", str(out), "-q"]) == 0


def test_cli_plan_arm_and_simulate_with_mjcf(models: dict[str, sf.SEC], tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    model = tmp_path / "model.json"
    write(models["put-on-top"], model)
    plan_file, xml = tmp_path / "plan.json", tmp_path / "run.xml"
    assert _run(["plan", str(model), "--scene", str(EXAMPLES / "put-on-top-seed1.json"), "--hand", "arm",
                 "-o", str(plan_file)]) == 0
    out = capsys.readouterr().out
    assert "arm hand, franka_panda" in out
    code = _run(["simulate", str(plan_file), "--mjcf", str(xml), "--format", "json"])
    res = json.loads(capsys.readouterr().out)
    assert res["hand"] == "arm" and res["equivalent"] and code in (0, 1)
    m = mujoco.MjModel.from_xml_path(str(xml))
    assert m.nmocap == 0 and m.nu == 8 and m.joint("joint7").id >= 0
    with pytest.raises(SystemExit):
        main(["plan", str(model), "--scene", str(EXAMPLES / "put-on-top-seed1.json"), "--hand", "robot", "-o",
              str(tmp_path / "x.json")])


def test_plan_mcap_has_the_ros2_joint_trajectory(models: dict[str, sf.SEC], tmp_path: Path) -> None:
    """mcap-ros2-support decodes it; rosbags parses our message definition and, with ROS 2 Humble's own types,
    decodes the same bytes (the wire format is the real one)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    from sec_format.execution.foxglove_scene import write_plan_mcap

    p = plan(models["put-on-top"], load_scene(EXAMPLES / "put-on-top-seed1.json"), hand="arm")
    path = tmp_path / "plan.mcap"
    write_plan_mcap(p, path)
    with open(path, "rb") as f:
        got = list(make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=["/joint_trajectory"]))
    assert len(got) == 1
    schema, channel, message, decoded = got[0]
    assert (schema.name, schema.encoding, channel.message_encoding) == ("trajectory_msgs/msg/JointTrajectory", "ros2msg", "cdr")
    assert list(decoded.joint_names) == list(PANDA.joint_names) and len(decoded.points) == len(p.arm.times)
    last = decoded.points[-1]
    assert last.time_from_start.sec + last.time_from_start.nanosec * 1e-9 == pytest.approx(p.arm.duration, abs=1e-6)
    assert np.allclose(decoded.points[7].positions, p.arm.positions[7])
    text = schema.data.decode()
    for name in ("MSG: std_msgs/Header", "MSG: builtin_interfaces/Time", "MSG: trajectory_msgs/JointTrajectoryPoint",
                 "MSG: builtin_interfaces/Duration"):
        assert name in text
    parts = text.split("=" * 80 + "\n")
    types = get_types_from_msg(parts[0], schema.name)
    for part in parts[1:]:
        head, _, body = part.partition("\n")
        pkg, typ = head.removeprefix("MSG: ").strip().split("/")
        types.update(get_types_from_msg(body, f"{pkg}/msg/{typ}"))
    ours = get_typestore(Stores.EMPTY)
    ours.register(types)
    for store in (ours, get_typestore(Stores.ROS2_HUMBLE)):
        msg = store.deserialize_cdr(message.data, schema.name)
        assert list(msg.joint_names) == list(PANDA.joint_names)
        assert np.allclose(msg.points[7].velocities, p.arm.velocities[7])


def test_an_object_wider_than_the_gripper_is_refused_at_plan_time(models: dict[str, sf.SEC]) -> None:
    scene = make_scene("put-on-top", 2000, 0)
    wide = scene.with_object(replace(scene.object("cube"), size=(0.09, 0.09, 0.04)))
    plan(models["put-on-top"], wide, hand="floating")   # the floating palm takes it by its top
    with pytest.raises(PlanError) as info:
        plan(models["put-on-top"], wide, hand="arm")
    d = info.value.diagnostics[0]
    assert d.code == "plan-ungraspable" and d.location.node == "cube" and "0.09 x 0.09" in d.message


@pytest.mark.parametrize("action", ["put-over", "uncover"])
def test_the_arm_grasps_the_cup_by_its_walls(models: dict[str, sf.SEC], action: str) -> None:
    """Issue 20: the cup (6 cm) fits the gripper's 8 cm opening, so put over and uncover plan and run on the arm:
    the executed SEC is the model's (the token hidden, revealed); the token still fits in the cavity."""
    scene = load_scene(EXAMPLES / f"{action}-seed1.json")
    cup, token = scene.object("cup"), scene.object("token")
    assert cup.size[0] + 0.02 <= PANDA.max_width and token.size[0] < cup.size[0] - 2 * cup.wall
    p = plan(models[action], scene, hand="arm")
    assert p.arm.hand_shape == "grasp" and [g["width"] for g in p.arm.gripper] == [PANDA.max_width, 0.0, PANDA.max_width]
    ex = simulate(p)
    assert ex.equivalent, ex.difference


def test_a_model_learned_from_arm_demonstrations_plans_put_on_top_that_meets_its_requirements(
        tmp_path: Path, models: dict[str, sf.SEC]) -> None:
    """Issue 20 item 5: `sec demonstrate --hand arm` records with the arm along its own via points (not the
    planner's segments); the model learned from those logs plans put on top on the arm and meets every requirement,
    where the model learned from the floating palm misses the learned release trajectory."""
    from sec_format.execution.arm_demonstrations import arm_demonstration
    from sec_format.execution.arm_plan import arm_motions

    demos = tmp_path / "demos"
    assert _run(["demonstrate", "put-on-top", "-n", "3", "--hand", "arm", "-o", str(demos), "-q"]) == 0
    logs = sorted(demos.glob("*.mcap"))
    assert len(logs) == 3
    scene, motions, _ = arm_demonstration("put-on-top", 0)
    cube = scene.object("cube")
    down = next(m for m in motions if m.note == "put down")
    touch = next(m for m in motions if m.kind == "touch")
    target = np.asarray(down.end) - (np.asarray(touch.end) - np.asarray(cube.position)) - [0.0, 0.0, 0.0025]
    planner = arm_motions(scene, cube, "carry", "grasp", target=target)
    assert len(motions) != len(planner) or any(np.linalg.norm(np.subtract(a.end, b.end)) > 0.005
                                               for a, b in zip(motions, planner))
    model_file = tmp_path / "model.json"
    assert _run(["learn", *map(str, logs), "--anchors", "--label", "put on top", "-o", str(model_file), "-q"]) == 0
    scene_file = EXAMPLES / "put-on-top-seed1.json"
    assert _run(["plan", str(model_file), "--scene", str(scene_file), "--hand", "arm", "-o", str(tmp_path / "p.json"),
                 "-q"]) == 0
    ex = simulate(plan_from_dict(json.loads((tmp_path / "p.json").read_text())))
    assert ex.success and ex.requirements and all(r["ok"] is not False for r in ex.requirements)
    old = simulate(plan(models["put-on-top"], load_scene(scene_file), hand="arm"))
    assert old.equivalent and not old.requirements_met      # the palm's release is not the gripper's


#: six joint-path samples of a put-over plan's retreat (seed 2004, the open hand rising out of the cup's grasp
#: near the base) and the times the Cartesian plan wants them at: the rise speeds up faster than joint2 can follow
_RETREAT = ([[-0.06038, 0.09, 0.08428, -2.89589, -0.04835, 2.98538, 1.66522],
             [-0.06408, 0.05439, 0.09403, -2.9014, -0.02632, 2.95549, 1.64957],
             [-0.06335, 0.0331, 0.09641, -2.90402, -0.01503, 2.93695, 1.64166],
             [-0.06206, 0.02876, 0.09561, -2.90444, -0.01317, 2.93304, 1.64036],
             [-0.06066, -0.03579, 0.10173, -2.91126, 0.01389, 2.87563, 1.62155],
             [-0.05761, -0.20491, 0.10874, -2.91582, 0.05301, 2.71158, 1.59466]],
            [8.6538, 8.7471, 8.8405, 8.9338, 9.0291, 9.1245])


def test_the_timed_path_never_winds_up_between_its_points() -> None:
    """Issue 20: where the passing velocity estimated for a sample needs more acceleration than a joint has, ruckig
    wound the joint back first (joint2 of a put-over retreat went 4 cm the wrong way: the open fingers came down
    on the cup again after the release); now such a piece stops at its point, and every joint stays between the
    positions of the two points each piece joins."""
    from sec_format.execution.timing import DETOUR, time_path

    points = np.array(_RETREAT[0])
    timed = time_path(points, [t - _RETREAT[1][0] for t in _RETREAT[1]])
    for k in range(len(points) - 1):
        inside = (timed.times >= timed.waypoint_times[k]) & (timed.times <= timed.waypoint_times[k + 1])
        lo, hi = np.minimum(points[k], points[k + 1]) - DETOUR, np.maximum(points[k], points[k + 1]) + DETOUR
        assert np.all(timed.positions[inside] >= lo - 1e-9) and np.all(timed.positions[inside] <= hi + 1e-9), k
    assert np.all(np.abs(timed.velocities) <= np.asarray(PANDA.max_velocity) * 0.9 + 1e-6)


def test_the_arm_is_the_default_hand_and_what_it_does_not_do_falls_back_with_a_warning(
        models: dict[str, sf.SEC], tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 20: `sec plan` and sf.plan plan for the arm unless told --hand floating. Put-inside is an arm action
    now (it fell back to the floating palm and `--hand arm` refused it: the open fingers caught the bin's walls);
    an instantiation the arm does not do yet (arm_plan.ARM_NOT_YET) falls back to the floating palm with a warning
    naming --hand floating, and asked for explicitly the arm refuses it (exit 2, nothing written)."""
    from sec_format.execution import arm_plan
    from sec_format.execution.arm_plan import arm_unsupported

    scene = load_scene(EXAMPLES / "push-together-seed1.json")
    assert plan(models["push-together"], scene).hand == "arm"
    model = tmp_path / "model.json"
    write(models["push-together"], str(model))
    out = tmp_path / "plan.json"
    assert _run(["plan", str(model), "--scene", str(EXAMPLES / "push-together-seed1.json"), "-o", str(out)]) == 0
    assert json.loads(out.read_text())["hand"] == "arm" and "arm hand, franka_panda" in capsys.readouterr().out
    inside = demonstrated_model("put-inside", tmp_path, 2)   # recorded with the arm (its default hand now)
    assert arm_unsupported(inside.meta["spatial_anchors"]) is None
    inside_file, inside_scene = tmp_path / "put-inside.json", EXAMPLES / "put-inside-seed1.json"
    write(inside, str(inside_file))
    for hand in ([], ["--hand", "arm"]):
        out.unlink(missing_ok=True)
        assert _run(["plan", str(inside_file), "--scene", str(inside_scene), *hand, "-o", str(out)]) == 0
        assert json.loads(out.read_text())["hand"] == "arm" and "[hand-fallback]" not in capsys.readouterr().err
    monkeypatch.setattr(arm_plan, "ARM_NOT_YET", ("PutInside",))
    assert arm_unsupported(inside.meta["spatial_anchors"]) == "the arm does not do PutInside yet"
    out.unlink()
    assert _run(["plan", str(inside_file), "--scene", str(inside_scene), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert json.loads(out.read_text())["hand"] == "floating"
    assert "warning: the arm does not do PutInside yet: planned with the floating palm (--hand floating)" \
        in err and "[hand-fallback]" in err, err
    out.unlink()
    assert _run(["plan", str(inside_file), "--scene", str(inside_scene), "--hand", "arm", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "[plan-arm-unsupported]" in err and "plan it with --hand floating" in err and not out.exists(), err


def test_put_inside_on_the_arm_lets_go_inside_the_bin_without_touching_its_walls(tmp_path: Path) -> None:
    """Put-inside with the arm: the old release opened the fingers to 8 cm inside the bin's 9 cm cavity (1.2 cm
    fingers), so they pressed on its walls and lifted the bin (arm demonstrations seed 1, 2: rows hand-bin and
    bin-table changed) and no model could be learned. Now the demonstration's run is the put-inside graph, the
    fingers open to the cube's width and 4 mm each side, and a plan from those demonstrations succeeds."""
    from sec_format.execution.arm_demonstrations import arm_demonstration
    from sec_format.execution.mujoco_sim import run_motions

    scene, motions, traj = arm_demonstration("put-inside", 1)
    run = run_motions(scene, motions, arm=traj.driver(scene))
    rows = {r.pair: r.relations for r in run.sec.informative().rows}
    assert set(rows) == {("hand", "cube"), ("cube", "bin"), ("cube", "table")}, rows
    release = next(g for g in traj.gripper[1:] if g["width"] > 0)
    assert release["width"] == pytest.approx(2 * scene.object("cube").extent_along(
        np.array([-np.sin(motions[-3].yaw), np.cos(motions[-3].yaw), 0.0])) + 0.008, abs=1e-5)
    model = demonstrated_model("put-inside", tmp_path, 3)
    ex = simulate(plan(model, make_scene("put-inside", 2003, 3), hand="arm"))
    assert ex.success, ex.difference


def _mcap_messages(path: Path, topic: str) -> list[Any]:
    """The decoded messages of ``topic`` in an MCAP log (our JSON encoding), in log-time order."""
    from mcap.reader import make_reader

    from sec_format.converters import mcap_messages as mm

    with open(path, "rb") as f:
        return [mm.decode(m.data) for _, _, m in make_reader(f).iter_messages(topics=[topic], log_time_order=True)]


def test_foxglove_draws_the_arms_links_from_the_simulated_body_poses(models: dict[str, sf.SEC], tmp_path: Path) -> None:
    """Issue 20 item 4: the run log and the plan's MCAP of an arm plan draw the Panda (links, hand, fingers in
    their bodies' frames) instead of the floating palm, and /tf moves each link: in the run log with the
    simulated body poses, in the plan with the trajectory's forward kinematics."""
    from sec_format.execution.foxglove_scene import write_plan_mcap

    p = plan(models["put-on-top"], load_scene(EXAMPLES / "put-on-top-seed1.json"), hand="arm")
    run_log, plan_log = tmp_path / "run.mcap", tmp_path / "plan.mcap"
    ex = simulate(p, log=run_log)
    write_plan_mcap(p, plan_log)
    bodies = {"link0", "link3", "link7", "left_finger", "right_finger", "hand"}
    for log in (run_log, plan_log):
        (scene_msg,) = _mcap_messages(log, "/scene")
        frames = {e["frame_id"] for e in scene_msg["entities"]}
        assert bodies <= frames, frames
        hand = next(e for e in scene_msg["entities"] if e["frame_id"] == "hand")
        assert [c["size"] for c in hand["cubes"]] != [{"x": v, "y": v, "z": v} for v in p.scene.hand.size]
        assert any(e.get("cylinders") and e.get("spheres") for e in scene_msg["entities"])   # capsules
        tf = _mcap_messages(log, "/tf")
        first = {x["child_frame_id"]: x["translation"] for x in tf[0]["transforms"]}
        mid = {x["child_frame_id"]: x["translation"] for x in tf[len(tf) // 2]["transforms"]}
        assert bodies <= set(first) and first["link7"] != mid["link7"] and first["link0"] == mid["link0"]
    k = len(ex.run.times) // 2
    j = ex.run.links.index("link7")
    tf = _mcap_messages(run_log, "/tf")[k]["transforms"]
    link7 = next(x["translation"] for x in tf if x["child_frame_id"] == "link7")
    assert np.allclose([link7["x"], link7["y"], link7["z"]], ex.run.link_poses[k, j, :3])
