"""Bimanual hold and cut on two Panda arms (issue 20 item 6): one model, two IKs, one clock, friction only."""

from __future__ import annotations

import copy
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import sec_format as sf
from sec_format.cli import main
from sec_format.converters.registry import write
from sec_format.core.errors import ReadError
from sec_format.execution.planning import plan, plan_from_dict
from sec_format.execution.scene import SceneObject, load_scene

mujoco = pytest.importorskip("mujoco", reason="the sim extra (MuJoCo) is not installed")
pytest.importorskip("mink", reason="the sim extra (mink) is not installed")
pytest.importorskip("ruckig", reason="the sim extra (ruckig) is not installed")

from sec_format.execution.bimanual import MARGIN  # noqa: E402
from sec_format.execution.mujoco_sim import run_motions, scene_mjcf, simulate  # noqa: E402
from sec_format.execution.robot import PANDA, arm_view, base_pose  # noqa: E402

EXAMPLES = Path(__file__).resolve().parent.parent / "examples" / "scenes"
SCENE = EXAMPLES / "hold-and-cut-seed1.json"


#: learned from 3 demonstrations recorded with the two arms: ``sec demonstrate hold-and-cut -n 3 --seed 0 -o demos``,
#: ``sec learn demos/*.mcap --anchors --label cut -o model-hold-and-cut-arm.json``
MODEL = Path(__file__).resolve().parent / "data" / "execution" / "model-hold-and-cut-arm.json"


@pytest.fixture(scope="module")
def model() -> sf.SEC:
    learned = sf.read(str(MODEL))
    anchors = learned.meta["spatial_anchors"]
    assert not anchors["observations"]["skipped"] and len(anchors["observations"]["used"]) == 3
    return learned


def test_a_demonstration_is_recorded_with_two_arms(tmp_path: Path) -> None:
    """``sec demonstrate hold-and-cut`` records with both arms by default: a cut while the second arm holds."""
    from sec_format.execution.teaching import record_demonstration

    run = record_demonstration("hold-and-cut", 3, tmp_path / "demo.mcap")
    assert {"hand/link7", "hand2/link7"} <= set(run.links) and "hand2" in run.bodies
    assert run.arm_contacts == [] and run.arm_clearance[0] > 0.005   # the arms, which collide, stay apart
    assert {n.id for n in run.sec.nodes if n.role == "hand"} == {"hand", "hand2"}
    row = run.sec.row("bread", "hand2")
    cut = run.sec.row("knife", "bread-2")
    assert row.index("T") < cut.index("T") and row.rindex("T") >= cut.rindex("T")   # held before and while cut


@pytest.fixture(scope="module")
def arm_plan(model: sf.SEC) -> sf.Plan:
    return plan(model, load_scene(SCENE))


def _run(args: list[str]) -> int:
    """The exit status of ``sec ARGS`` (click ends every run with SystemExit)."""
    with pytest.raises(SystemExit) as end:
        main(args)
    return int(end.value.code or 0)


def test_one_model_holds_two_prefixed_pandas_facing_each_other_with_no_mocap_and_no_grasp_weld() -> None:
    scene = load_scene(SCENE)
    m = mujoco.MjModel.from_xml_string(scene_mjcf(scene, arm=True, two_arms=True))
    assert m.nmocap == 0 and m.nu == 2 * 8
    welds = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_EQUALITY, i) for i in range(m.neq)
             if m.eq_type[i] == mujoco.mjtEq.mjEQ_WELD]
    assert welds == ["split/bread"]   # the loaf's halves (the object), nothing that grasps
    for hand in ("hand", "hand2"):
        assert m.body(hand).id > 0 and m.geom(hand).id >= 0
        for j in PANDA.joint_names:
            assert m.actuator(f"{hand}/{j}").id >= 0 and m.joint(f"{hand}/{j}").id >= 0
        assert m.actuator(f"{hand}/gripper").id >= 0
    (p1, yaw1), (p2, yaw2) = base_pose(arm_view(scene)), base_pose(arm_view(scene, "hand2"))
    assert p1[1] < -scene.table_size[1] / 2 < scene.table_size[1] / 2 < p2[1]
    assert yaw1 == pytest.approx(np.pi / 2) and yaw2 == pytest.approx(-np.pi / 2)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    assert np.allclose(d.xpos[m.body("hand2/link0").id][:2], p2[:2])


def test_both_arms_are_planned_on_one_clock_and_the_run_is_the_models(model: sf.SEC, arm_plan: sf.Plan) -> None:
    p = arm_plan
    assert p.hand == "arm" and p.second_arm is not None and "hand_fallback" not in p.meta
    assert p.bindings["hand2"] == "hand2" and (p.arm.hand, p.second_arm.hand) == ("hand", "hand2")
    first = [m for m in p.motions if m.hand is None]
    second = [m for m in p.motions if m.hand == "hand2"]
    assert len(p.second_arm.parts) == len(second) and len(p.arm.parts) == len(first)

    def times(ms: list) -> list[tuple[float, float]]:
        t, out = 0.0, []
        for m in ms:
            out.append((t, t + m.duration))
            t += m.duration
        return out

    t1, t2 = times(first), times(second)
    use = [t1[i] for i, m in enumerate(first) if m.note == "use"]
    touch = next(t2[i] for i, m in enumerate(second) if m.kind == "touch")
    release = next(t2[i] for i, m in enumerate(second) if m.kind == "release")
    # the holding arm presses before the blade starts down, lets go after it is out, and both trajectories agree
    assert touch[1] <= use[0][0] - MARGIN / 2 and release[0] >= use[-1][1] + MARGIN / 2
    assert p.arm.duration == pytest.approx(t1[-1][1], abs=0.01)
    assert p.second_arm.duration == pytest.approx(t2[-1][1], abs=0.01)
    run = simulate(p)
    assert run.success, (run.difference, run.requirements)
    assert {n.id for n in run.executed.nodes if n.role == "hand"} == {"hand", "hand2"}
    assert "T" in run.executed.row("bread", "hand2") and "T" in run.executed.row("knife", "bread-2")
    assert ("split" in [e[1] for e in run.run.grasp_events]) and not any("hand" in s for s in run.side_effects)
    # the arms collide in this model, and they did not touch: their least distance, measured in MuJoCo, is > 0
    assert run.arms_apart and run.run.arm_contacts == []
    distance, when, *geoms = run.run.arm_clearance
    assert 0.005 < distance < 0.1 and 0.0 < when < run.run.sim_time and any(g.startswith("hand2") for g in geoms)
    assert run.to_dict()["arm_clearance"]["distance"] == pytest.approx(distance, abs=1e-5)


def test_the_two_arms_collide_with_each_other_but_neither_with_itself() -> None:
    """panda.xml's contype 2 / conaffinity 1 keeps one arm's links apart from each other; two arms in one model
    get a bit each that only the other's conaffinity has (robot.ARM_CONTACT_BITS)."""
    from sec_format.execution.robot import arm_bodies

    scene = load_scene(SCENE)
    m = mujoco.MjModel.from_xml_string(scene_mjcf(scene, arm=True, two_arms=True))
    arms = [[g for g in range(m.ngeom) if mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[g]))
             in arm_bodies(PANDA, f"{h}/", h)] for h in ("hand", "hand2")]
    assert len(arms[0]) == len(arms[1]) >= 13

    def collide(a: int, b: int) -> bool:
        return bool(m.geom_contype[a] & m.geom_conaffinity[b] or m.geom_contype[b] & m.geom_conaffinity[a])

    assert all(collide(a, b) for a in arms[0] for b in arms[1])
    assert not any(collide(a, b) for arm in arms for a in arm for b in arm)
    table, bread = m.geom(scene.table_id).id, m.geom("bread").id
    assert all(collide(g, table) and collide(g, bread) for arm in arms for g in arm)


def test_a_plan_whose_hands_meet_is_refused_and_a_run_where_they_touch_fails_located(
        model: sf.SEC, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The holding hand put back where the palm's demonstrations held (35 mm from the cut, under the cutting
    Franka Hand, 20 cm across): the plan is refused (the arms' distance along both trajectories); made anyway,
    its run fails and says where and when the arms touched."""
    import sec_format.execution.arm_bimanual as ab
    from sec_format.execution.planning import PlanError

    scene = load_scene(SCENE)

    def near_the_cut(held: SceneObject, point: object, fail: object, robot: object = None) -> np.ndarray:
        return np.asarray(held.position[:2]) - 0.035 * np.array([np.cos(held.yaw), np.sin(held.yaw)])

    monkeypatch.setattr(ab, "clear_of_cut", near_the_cut)
    with pytest.raises(PlanError) as exc:
        plan(model, scene)
    [d] = exc.value.diagnostics
    assert d.code == "plan-arms-meet" and d.location.path == ("second_arm",) and "hand2" in d.message
    monkeypatch.setattr(ab, "clearance_errors", lambda *a: [])
    bad = plan(model, scene)
    run = simulate(bad)
    assert not run.arms_apart and not run.success
    t, a, b, where = run.run.arm_contacts[0]
    assert a.startswith("hand") and b.startswith("hand2") and 0 < t < run.run.sim_time and len(where) == 3
    assert run.run.arm_clearance[0] <= 0
    assert run.arm_contact_lines()[0].startswith(f"the arms touch: {a} and {b} at t = ")
    assert run.to_dict()["arm_contacts"][0]["geoms"] == [a, b]
    path = tmp_path / "bad-plan.json"
    path.write_text(json.dumps(bad.to_dict()))
    monkeypatch.undo()
    assert _run(["simulate", str(path), "-q"]) == 2   # refused before anything runs: plan-arms-meet


def test_a_loaf_too_short_to_hold_clear_of_the_cut_is_refused(model: sf.SEC) -> None:
    from sec_format.execution.planning import PlanError
    from sec_format.execution.scene import scene_from_dict

    doc = json.loads(SCENE.read_text())
    loaf = next(o for o in doc["objects"] if o["id"] == "bread")
    loaf["size"][0] = 0.25
    with pytest.raises(PlanError) as exc:
        plan(model, scene_from_dict(doc, "short loaf"))
    [d] = exc.value.diagnostics
    assert d.code == "plan-precondition" and "25.0 cm long" in d.message and "20 cm across" in d.message


def test_the_second_arm_is_what_holds_the_loaf(arm_plan: sf.Plan) -> None:
    """A plan whose holding arm's trajectory does not perform its segments is refused before anything runs; run
    anyway (its servos hold the first point, high above the table), nothing holds the loaf: not the model's SEC."""
    from sec_format.execution.arm_bimanual import TwoArmDriver
    from sec_format.execution.planning import PlanError
    from sec_format.execution.success import first_difference

    p = arm_plan
    still = replace(p.second_arm, positions=np.repeat(p.second_arm.positions[:1], len(p.second_arm.times), axis=0),
                    velocities=np.zeros_like(p.second_arm.velocities),
                    accelerations=np.zeros_like(p.second_arm.accelerations))
    with pytest.raises(PlanError) as exc:
        simulate(replace(p, second_arm=still))
    assert exc.value.diagnostics[0].location.path[0] == "second_arm"
    run = run_motions(p.scene, p.motions, arm=TwoArmDriver.of(p.scene, p.arm, still))
    assert "T" not in run.sec.row("bread", "hand2") if run.sec.has_row("bread", "hand2") else True
    assert first_difference(p.expected, run.sec) is not None


def test_plan_json_1_3_round_trips_and_a_missing_or_broken_second_arm_is_located(arm_plan: sf.Plan) -> None:
    doc = json.loads(json.dumps(arm_plan.to_dict()))
    assert doc["version"] == "1.3" and doc["second_arm"]["hand"] == "hand2" and doc["arm"]["hand"] == "hand"
    back = plan_from_dict(doc, "p.json")
    assert np.allclose(back.second_arm.positions, arm_plan.second_arm.positions, atol=1e-6)
    gone = copy.deepcopy(doc)
    del gone["second_arm"]
    with pytest.raises(ReadError) as exc:
        plan_from_dict(gone, "p.json")
    d = exc.value.diagnostics[0]
    assert d.code == "plan-bimanual" and d.location.path == ("second_arm",) and d.location.file == "p.json"
    jump = copy.deepcopy(doc)
    jump["second_arm"]["points"][40]["positions"][3] += 0.3
    with pytest.raises(ReadError) as exc:
        plan_from_dict(jump, "p.json")
    assert any(d.code == "plan-trajectory" and d.location.path[:2] == ("second_arm", "points")
               for d in exc.value.diagnostics), exc.value.diagnostics
    old = copy.deepcopy(doc)   # a 1.2 plan (one arm, no hand names) still reads
    old["version"] = "1.2"
    for key in ("arm", "second_arm"):
        del old[key]["hand"]
    assert plan_from_dict(old).second_arm.hand is None


def test_the_floating_palms_still_plan_it(model: sf.SEC) -> None:
    p = plan(model, load_scene(SCENE), hand="floating")
    assert p.hand == "floating" and p.second_arm is None and {m.hand for m in p.motions} == {None, "hand2"}


def test_the_cli_plans_the_arms_with_a_ros2_trajectory_per_arm_and_writes_the_two_arm_mjcf(
        model: sf.SEC, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.typesys import Stores, get_typestore

    path = tmp_path / "model.json"
    write(model, path)
    out, mcap = tmp_path / "plan.json", tmp_path / "plan.mcap"
    assert _run(["plan", str(path), "--scene", str(SCENE), "-o", str(out), "--mcap", str(mcap)]) == 0
    printed = capsys.readouterr()
    assert "warning" not in printed.err
    assert "arm hand, franka_panda (hand): " in printed.out and ", franka_panda (hand2): " in printed.out
    doc = json.loads(out.read_text())
    topics = {"/hand/joint_trajectory": doc["arm"], "/hand2/joint_trajectory": doc["second_arm"]}
    with open(mcap, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        got = {c.topic: (m, d) for _, c, m, d in reader.iter_decoded_messages(topics=list(topics) + ["/joint_trajectory"])}
    assert set(got) == set(topics)
    store = get_typestore(Stores.ROS2_HUMBLE)
    for topic, arm in topics.items():
        message, decoded = got[topic]
        assert list(decoded.joint_names) == list(PANDA.joint_names) and len(decoded.points) == len(arm["points"])
        assert np.allclose(decoded.points[5].positions, arm["points"][5]["positions"], atol=1e-6)
        msg = store.deserialize_cdr(message.data, "trajectory_msgs/msg/JointTrajectory")
        assert np.allclose(msg.points[5].velocities, arm["points"][5]["velocities"], atol=1e-6)
    _draws_both_arms(mcap)
    xml = tmp_path / "ran.xml"
    executed = tmp_path / "executed.json"
    log = tmp_path / "run.mcap"
    assert _run(["simulate", str(out), "--mjcf", str(xml), "-o", str(executed), "--log", str(log),
                 "--format", "json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["success"] and result["hand"] == "arm"
    m = mujoco.MjModel.from_xml_path(str(xml))
    assert m.nu == 16 and m.nmocap == 0 and m.body("hand2/link7").id > 0
    _draws_both_arms(log)


def _draws_both_arms(path: Path) -> None:
    """Foxglove draws both arms: an entity per link of each in its body's frame, moved by /tf."""
    from mcap.reader import make_reader

    from sec_format.converters import mcap_messages as mm

    def messages(topic: str) -> list:
        with open(path, "rb") as f:
            return [mm.decode(m.data) for _, _, m in make_reader(f).iter_messages(topics=[topic], log_time_order=True)]

    (scene_msg,) = messages("/scene")
    frames = {e["frame_id"] for e in scene_msg["entities"]}
    bodies = {f"{h}/{b}" for h in ("hand", "hand2") for b in ("link0", "link7", "left_finger")} | {"hand", "hand2"}
    assert bodies <= frames, frames
    tf = messages("/tf")
    first = {x["child_frame_id"]: x["translation"] for x in tf[0]["transforms"]}
    mid = {x["child_frame_id"]: x["translation"] for x in tf[len(tf) // 2]["transforms"]}
    assert bodies <= set(first) and first["hand2/link7"] != mid["hand2/link7"] and first["hand/link7"] != mid["hand/link7"]


def test_a_held_knife_standing_on_the_cut_planes_line_does_not_split_the_loaf() -> None:
    """The blade must pass over the loaf: before, a knife lifted anywhere on the line of the cut plane (its
    centre in the gap's axis band, its edge on the table) split it at once."""
    from sec_format.execution.motion_builders import carry_motions

    scene = load_scene(EXAMPLES / "cut-seed1.json")
    bread, knife = scene.object("bread"), scene.object("knife")
    across = np.array([-np.sin(bread.yaw), np.cos(bread.yaw), 0.0])
    where = np.asarray(bread.position) + 0.16 * across
    where[2] = knife.position[2]
    scene = scene.with_object(replace(knife, position=tuple(float(v) for v in where)))
    target = where + 0.05 * across
    run = run_motions(scene, carry_motions(scene, knife, target, knife.yaw), settle=0.1, hold=0.1)
    assert ("grasp", "knife") in [(e[1], e[2]) for e in run.grasp_events]
    assert "split" not in [e[1] for e in run.grasp_events]
