"""Execution (issue 12): demonstrations -> model + spatial anchors -> plan -> MuJoCo run -> executed SEC."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import sec_format as sf
from sec_format.execution.teaching import demonstrated_model
from sec_format.core.document import to_document
from sec_format.cli import main
from sec_format.execution.demonstrations import random_scene
from sec_format.core.errors import ReadError
from sec_format.execution.planning import PlanError, plan, plan_from_dict
from sec_format.execution.scene import scene_from_dict
from sec_format.core.validation import schema_validator

mujoco = pytest.importorskip("mujoco", reason="the sim extra (MuJoCo) is not installed")

from sec_format.execution.mujoco_sim import run_motions, simulate  # noqa: E402
from sec_format.converters.pose_log import read_observation  # noqa: E402
from sec_format.execution.demonstrations import demonstration  # noqa: E402

N_DEMOS = 5


@pytest.fixture(scope="module")
def models(tmp_path_factory: pytest.TempPathFactory) -> dict[str, sf.SEC]:
    """Models learned from scripted MuJoCo demonstrations written as MCAP logs, with their spatial anchors."""
    out = {}
    root = tmp_path_factory.mktemp("demos")
    for action, n in (("push-together", N_DEMOS), ("put-on-top", N_DEMOS), ("put-over", 3), ("take-down", 3)):
        out[action] = demonstrated_model(action, root, n, hand="floating")
    return out


@pytest.mark.parametrize("action", ["push-together", "put-on-top"])
def test_planned_runs_reproduce_the_model(models: dict[str, sf.SEC], action: str) -> None:
    model = models[action]
    done = 0
    for seed in (300, 301, 302):
        p = plan(model, random_scene(action, seed), hand="floating")
        ex = simulate(p)
        if ex.equivalent:
            done += 1
            assert ex.executed.informative().equivalent(model.informative())
        else:  # an open-loop push can let the cube slip past the block (see docs/execution.md): said where
            assert ex.difference
    # the 10-scene figures are in bench/bench_execution.py; here at least 2 of 3 seeded scenes must succeed
    assert done >= 2, action


def test_anchors_follow_the_paper_frame_and_the_ontology(models: dict[str, sf.SEC]) -> None:
    a = models["push-together"].meta["spatial_anchors"]
    assert a["roles"]["primary"] == "cube" and a["roles"]["secondary"] == "block"
    assert a["direction_defined"] and a["mode"] == "push"
    touch = a["phases"]["touch"]
    # O is the primary's centre at the first touch; the secondary lies on +x
    assert a["events"][touch]["positions"]["primary"]["mean"] == pytest.approx([0, 0, 0], abs=1e-6)
    sec_x, sec_y, _ = a["events"][touch]["positions"]["secondary"]["mean"]
    assert sec_x > 0.1 and abs(sec_y) < 1e-6
    kinds = {(r["anchor"], r["kind"]) for r in a["requirements"]}
    from sec_format.ontology import access as ontology

    assert kinds == {(r.anchor, r.kind) for r in ontology.requirements("PushTogether")}
    top = models["put-on-top"].meta["spatial_anchors"]
    assert top["mode"] == "pick-and-place"
    rel = next(r for r in top["requirements"] if r["kind"] == "relative-pose")
    # the cube rests on the base at release: 4 cm above its centre (2 + 2 cm half heights)
    assert rel["value"]["offset"][2] == pytest.approx(0.04, abs=0.004)


def test_plan_json_validates_and_round_trips(models: dict[str, sf.SEC], tmp_path: Path) -> None:
    p = plan(models["push-together"], random_scene("push-together", 310), hand="floating")
    doc = p.to_dict()
    assert not list(schema_validator("plan").iter_errors(doc))
    again = plan_from_dict(json.loads(json.dumps(doc)))
    assert [m.to_dict() for m in again.motions] == [m.to_dict() for m in p.motions]  # JSON keeps 6 decimals
    assert again.expected.equivalent(p.expected) and again.bindings == p.bindings
    assert [m.kind for m in p.motions] == ["approach", "approach", "touch", "move", "release", "retreat"]


def test_plan_and_run_logs_read_in_the_mcap_library(models: dict[str, sf.SEC], tmp_path: Path) -> None:
    from mcap.reader import make_reader

    from sec_format.execution.foxglove_scene import write_plan_mcap
    from sec_format.converters.mcap_extract import extract

    p = plan(models["put-on-top"], random_scene("put-on-top", 311), hand="floating")
    write_plan_mcap(p, tmp_path / "plan.mcap")
    with open(tmp_path / "plan.mcap", "rb") as fh:
        topics = {c.topic for _, c, _ in make_reader(fh).iter_messages()}
    assert topics == {"/tf", "/scene", "/plan", "/motions"}
    ex = simulate(p, log=tmp_path / "run.mcap")
    with open(tmp_path / "run.mcap", "rb") as fh:
        schemas = {s.name for s, _, _ in make_reader(fh).iter_messages()}
    assert {"foxglove.FrameTransforms", "foxglove.SceneUpdate", "sec.ContactFrame", "sec.KeyEvent"} <= schemas
    # sec extract on the run's log gives the executed SEC: one contact-to-SEC path
    assert extract(tmp_path / "run.mcap").same_chain(ex.executed)


def test_cli_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    demos = tmp_path / "demos"
    assert _run(["demonstrate", "push-together", "-n", "4", "--hand", "floating", "-o", str(demos), "-q"]) == 0
    model = tmp_path / "model.json"
    assert _run(["learn", *sorted(str(p) for p in demos.glob("*.mcap")), "--anchors", "-o", str(model),
                 "--label", "push together"]) == 0
    out = capsys.readouterr().out
    assert "frame: O = centre of cube" in out and "requires trajectory" in out
    assert _run(["anchors", str(model)]) == 0
    assert "segment 1->2" in capsys.readouterr().out
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps(random_scene("push-together", 320).to_dict()))
    plan_file = tmp_path / "plan.json"
    assert _run(["plan", "--hand", "floating", str(model), "--scene", str(scene), "-o", str(plan_file), "--mcap", str(tmp_path / "p.mcap")]) == 0
    assert _run(["simulate", str(plan_file), "--log", str(tmp_path / "run.mcap")]) == 0
    assert "matches the model's under the bindings hand=hand, table=table, cube=cube, block=block" in capsys.readouterr().out
    # an infeasible request: a role with no object -> exit 2, the plan on disk untouched
    before = plan_file.read_bytes()
    doc = json.loads(scene.read_text())
    doc["objects"] = [o for o in doc["objects"] if o["id"] != "block"]
    scene.write_text(json.dumps(doc))
    assert _run(["plan", "--hand", "floating", str(model), "--scene", str(scene), "-o", str(plan_file)]) == 2
    err = capsys.readouterr().err
    assert "block" in err and "--bind" in err and str(scene) in err
    assert plan_file.read_bytes() == before


def _run(args: list[str]) -> int:
    try:
        main(args)
    except SystemExit as exc:
        return int(exc.code or 0)
    return 0


def test_bad_scenes_are_located() -> None:
    good = random_scene("push-together", 1).to_dict()
    bad = json.loads(json.dumps(good))
    bad["objects"][1]["position"] = list(bad["objects"][0]["position"])
    with pytest.raises(ReadError) as e:
        scene_from_dict(bad, "s.json")
    assert "overlap" in str(e.value) and "s.json" in str(e.value)
    bad = json.loads(json.dumps(good))
    bad["objects"][0]["shape"] = "sphere"
    bad["objects"][1]["orientation"] = [0, 0, 0, 2]
    with pytest.raises(ReadError) as e:
        scene_from_dict(bad, "s.json")
    assert "$.objects[0].shape" in str(e.value)
    bad = json.loads(json.dumps(good))
    bad["objects"][1]["orientation"] = [0, 0, 0.5, 0.5]
    with pytest.raises(ReadError, match="unit quaternion"):
        scene_from_dict(bad)


def test_infeasible_plans(models: dict[str, sf.SEC]) -> None:
    model = models["push-together"]
    scene = random_scene("push-together", 330)
    with pytest.raises(PlanError, match="no object of the scene"):
        plan(model, scene.__class__(tuple(o for o in scene.objects if o.id != "cube"), scene.hand), hand="floating")
    with pytest.raises(PlanError, match="no role node"):
        plan(model, scene, bind={"mug": "cube"}, hand="floating")
    far = scene.__class__(scene.objects, scene.hand.__class__(scene.hand.position, base=(2.0, 2.0, 0.0), reach=0.3))
    with pytest.raises(PlanError, match="reach"):
        plan(model, far, hand="floating")
    with pytest.raises(PlanError, match="no spatial anchors"):
        plan(model.replace(meta={}), scene, hand="floating")
    # two cubes: the learned label no longer decides, --bind does
    from dataclasses import replace

    other = replace(scene.object("cube"), id="cube2", position=(0.05, -0.3, 0.025))
    two = replace(scene, objects=(*scene.objects, other))
    with pytest.raises(PlanError, match="could all play"):
        plan(model, two, hand="floating")
    p = plan(model, two, bind={"cube": "cube2"}, hand="floating")
    assert p.bindings["cube"] == "cube2" and p.motions[2].object == "cube2"
    assert "cube2" in p.expected.node_ids


def test_bad_plans_are_located(models: dict[str, sf.SEC]) -> None:
    doc = plan(models["push-together"], random_scene("push-together", 331), hand="floating").to_dict()
    broken = json.loads(json.dumps(doc))
    broken["segments"][2]["kind"] = "teleport"
    with pytest.raises(ReadError, match=r"segments\[2\]\.kind"):
        plan_from_dict(broken, "p.json")
    broken = json.loads(json.dumps(doc))
    broken["segments"][3]["object"] = "ghost"
    with pytest.raises(ReadError, match="ghost"):
        plan_from_dict(broken, "p.json")


def test_a_wrong_plan_is_reported_where_it_differs(models: dict[str, sf.SEC]) -> None:
    from dataclasses import replace

    p = plan(models["push-together"], random_scene("push-together", 332), hand="floating")
    short = list(p.motions)
    delta = [a - b for a, b in zip(short[3].start, short[3].end)]
    short[3] = replace(short[3], end=short[3].start)   # push nowhere: the objects never meet
    for i in (4, 5):   # the release and the retreat from where the hand now is
        short[i] = replace(short[i], start=tuple(v + d for v, d in zip(short[i].start, delta)),
                           end=tuple(v + d for v, d in zip(short[i].end, delta)))
    ex = simulate(replace(p, motions=tuple(short)))
    assert not ex.equivalent
    assert ex.difference == "key event 2, row hand-cube: expected T, the run has N"   # the hand lets go too early


def test_anchors_from_graphml_sheets_equal_those_from_the_logs(models: dict[str, sf.SEC], tmp_path: Path) -> None:
    """Pose-annotated GraphML key-event sheets are observations as good as the MCAP logs they came from."""
    observations, sheets = [], []
    for seed in range(3):
        scene, motions = demonstration("push-together", 40 + seed)
        log = tmp_path / f"d{seed}.mcap"
        run_motions(scene, motions, log=log, name=log.stem)
        obs = read_observation(log)
        observations.append(obs)
        sf.write(obs, tmp_path / f"d{seed}.graphml")
        sheets.append(sf.read(tmp_path / f"d{seed}.graphml"))
    model = models["push-together"]
    a = sf.spatial_anchors(model, observations)
    b = sf.spatial_anchors(model, sheets)
    assert a["observations"]["used"] and a["events"] == b["events"] and a["segments"] == b["segments"]


def test_anchors_from_maniac_recordings_in_metres(maniac_dir: Path) -> None:
    """Real data: MANIAC take-down recordings (3-D positions in metres); pixel-unit ones are said to be skipped."""
    from sec_format.recognition.classification import prepare

    recs = sorted((maniac_dir / "TAKE_DOWN_SECs").iterdir())
    secs = [prepare(sf.read(r), clean=True) for r in recs]
    model = sf.learn(secs, label="take down")
    a = sf.spatial_anchors(model, secs)
    assert a["mode"] == "pick-and-place" and len(a["observations"]["used"]) >= 5
    assert a["instantiation"] == "TakeDownPickAndPlace"
    push = sorted((maniac_dir / "PUSHING_SECs").iterdir())
    b = sf.spatial_anchors(sf.learn([sf.read(r) for r in push[:4]]), [sf.read(r) for r in push[:4]])
    reasons = " ".join(s["reason"] for s in b["observations"]["skipped"])
    assert "px" in reasons or len(b["observations"]["used"]) == 4


def test_cli_bad_plan_and_scene_files(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "plan.json"
    bad.write_text('{"format": "sec-plan", "segments": [}')
    assert _run(["simulate", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "plan.json:1:" in err and "JSON" in err
    bad.write_text(json.dumps({"format": "sec-plan", "version": "1.0"}))
    assert _run(["simulate", str(bad)]) == 2
    assert "'mode' is a required property" in capsys.readouterr().err
    scene = tmp_path / "scene.json"
    doc = random_scene("push-together", 5).to_dict()
    doc["objects"][0]["size"] = [0.05, -1, 0.05]
    scene.write_text(json.dumps(doc))
    model = tmp_path / "m.json"
    model.write_text(json.dumps(to_document(sf.SEC.from_rows({("hand", "cube"): "NTN"}))))
    assert _run(["plan", "--hand", "floating", str(model), "--scene", str(scene), "-o", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert "scene.json" in err and "$.objects[0].size[1]" in err
    assert not (tmp_path / "p.json").exists()


# ---------------------------------------------------------------- issue 20: an honest check, preconditions, bounds

def _look_alike_push(model: sf.SEC) -> tuple["sf.Plan", "sf.Plan"]:
    """A push-together scene with a box shaped like the cube: the plan for the cube, and one that pushes the box."""
    from dataclasses import replace

    import numpy as np

    for seed in range(332, 400):   # the first scene with room for the box beyond the block, on the table
        scene = random_scene("push-together", seed)
        cube, block = scene.object("cube"), scene.object("block")
        d = np.subtract(block.position, cube.position)[:2]
        far = np.asarray(block.position[:2]) + d / np.linalg.norm(d) * 0.16   # pushed back towards the block
        if abs(far[0]) < 0.35 and abs(far[1]) < 0.2:
            break
    box = replace(cube, id="box", label="box", position=(float(far[0]), float(far[1]), cube.position[2]))
    scene = replace(scene, objects=(*scene.objects, box))
    return plan(model, scene, hand="floating"), plan(model, scene, bind={"cube": "box"}, hand="floating")


def test_a_plan_that_moves_a_look_alike_fails_the_check(models: dict[str, sf.SEC]) -> None:
    """Old code: 'equal up to renaming' took hand-box-block for hand-cube-block and said equivalent."""
    from dataclasses import replace

    right, wrong = _look_alike_push(models["push-together"])
    ex = simulate(replace(right, motions=wrong.motions))   # the cube's bindings and expected SEC, the box's motions
    assert not ex.equivalent and not ex.success
    assert "cube" in ex.difference
    assert any("box" in e for e in ex.side_effects)
    # the box's own plan does what it promises, the box being what it binds
    assert simulate(wrong).success


def test_bystanders_are_side_effects_not_failures(models: dict[str, sf.SEC]) -> None:
    """Old code: the hidden token's rows with a bystander (N->A) made a correct put-over fail."""
    p = plan(models["put-over"], sf.make_scene("put-over", 1000, 2), hand="floating")
    ex = simulate(p)
    assert ex.success, ex.difference
    assert ex.side_effects and all("token-" in e and "N->A" in e for e in ex.side_effects)
    assert {r["kind"] for r in ex.requirements} == {"trajectory", "relative-pose"}
    assert all(r["ok"] for r in ex.requirements)


def test_a_release_pose_off_the_learned_one_is_reported(models: dict[str, sf.SEC]) -> None:
    """The cube lands on the base (the SEC is right) but 4 cm off the learned place: the requirement fails."""
    from dataclasses import replace

    import numpy as np

    from sec_format.execution.motion_builders import carry_motions

    p = plan(models["put-on-top"], random_scene("put-on-top", 333), hand="floating")
    cube, base = p.scene.object("cube"), p.scene.object("base")
    side = np.cross([0.0, 0.0, 1.0], p.x_axis)   # the model frame's y: the learned offset varies least along it
    target = np.array([base.position[0], base.position[1], base.top + cube.size[2] / 2]) + 0.035 * side
    anchors = tuple(p.motions[i].anchor for i in (1, 2, 5, 6))
    moved = carry_motions(p.scene, cube, target, cube.yaw, anchors)  # type: ignore[arg-type]
    ex = simulate(replace(p, motions=tuple(moved)))
    assert ex.equivalent, ex.difference
    rel = next(r for r in ex.requirements if r["kind"] == "relative-pose")
    assert rel["ok"] is False and not ex.success
    assert max(abs(a - b) for a, b in zip(rel["measured"], rel["expected"])) > 0.02


def test_preconditions_are_checked_at_plan_time(models: dict[str, sf.SEC], tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """Old code planned a take-down of a cube already on the table, and a token too big for the cup (exit 0)."""
    from dataclasses import replace

    scene = random_scene("take-down", 334)
    base = scene.object("base")
    on_table = scene.with_object(replace(scene.object("cube"), position=(base.position[0] - 0.15, base.position[1], 0.02)))
    with pytest.raises(PlanError, match=r"precondition: the model starts with cube and table apart \(N\), but in "
                                        r"the scene they are touching"):
        plan(models["take-down"], on_table, hand="floating")
    f = tmp_path / "scene.json"
    f.write_text(json.dumps(on_table.to_dict()))
    model = tmp_path / "take-down.json"
    sf.write(models["take-down"], model)
    assert _run(["plan", "--hand", "floating", str(model), "--scene", str(f), "-o", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert "scene.json" in err and "precondition" in err and "[plan-precondition]" in err
    assert not (tmp_path / "p.json").exists()
    over = random_scene("put-over", 335)
    big = over.with_object(replace(over.object("token"), size=(0.085, 0.085, 0.03)))
    with pytest.raises(PlanError, match="token .* does not fit in the cavity of cup"):
        plan(models["put-over"], big, hand="floating")
    plan(models["put-over"], over, hand="floating")   # the token of the scene fits


def _plan_doc(models: dict[str, sf.SEC], seed: int = 336) -> dict:
    return json.loads(json.dumps(plan(models["push-together"], random_scene("push-together", seed), hand="floating").to_dict()))


@pytest.mark.parametrize("edit, where", [
    (lambda d: d["segments"][3].update(end=[5, 5, 0.3]), r"segments\[3\]\.end.*out of the hand's reach"),
    (lambda d: d["segments"][3].update(duration=1e7), r"segments\[3\]\.duration.*maximum of 60"),
    (lambda d: d["segments"][3].update(duration=1e5), r"segments\[3\]\.duration.*maximum of 60"),
    (lambda d: d["segments"][1].update(duration=1e-4), r"segments\[1\]\.duration.*faster than 5 m/s"),
    (lambda d: [d["segments"][i].update(duration=59) for i in range(4)], r"\$\.segments.*more than 120 s"),
    (lambda d: d["segments"][0].update(start=[0.3, 0.3, 0.3]), r"segments\[0\]\.start.*the scene's hand is at"),
    (lambda d: d["scene"]["objects"][0].update(position=[0.3, 0.1, 0.025]), r"\$\.scene: .*not the one this plan"),
    (lambda d: d["scene"]["objects"][0]["orientation"].__setitem__(0, 10 ** 400),
     r"\$\.scene\.objects\[0\]\.orientation\[0\].*integer of 401 digits"),
])
def test_simulate_refuses_a_plan_out_of_bounds_before_running(models: dict[str, sf.SEC], tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str], edit, where) -> None:
    """Old code simulated these (a segment to (5, 5, 0.3) m was 'equivalent'; 1e7 s ran out of memory)."""
    import re

    doc = _plan_doc(models)
    edit(doc)
    f = tmp_path / "plan.json"
    f.write_text(json.dumps(doc))
    log, out = tmp_path / "run.mcap", tmp_path / "executed.json"
    assert _run(["simulate", str(f), "--log", str(log), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert re.search(r"plan\.json.*" + where, err), err
    assert not log.exists() and not out.exists()


def test_a_swapped_scene_is_detected_even_with_its_digest(models: dict[str, sf.SEC]) -> None:
    """A scene swapped in with a recomputed digest: the hand's start and the model's first key event tell."""
    from dataclasses import replace

    import numpy as np

    from sec_format.execution.planning import scene_digest

    doc = _plan_doc(models)
    other = random_scene("push-together", 3)
    block = other.object("block")
    touching = other.with_object(replace(other.object("cube"), position=(
        block.position[0] - block.extent_along(np.array([1.0, 0, 0])) - other.object("cube").extent_along(np.array([1.0, 0, 0])),
        block.position[1], 0.025)))
    doc["scene"] = touching.to_dict()
    doc["scene_digest"] = scene_digest(doc["scene"])
    with pytest.raises(ReadError) as e:
        plan_from_dict(doc, "p.json")
    text = str(e.value)
    assert "p.json" in text and "the scene's hand is at" in text
    assert "precondition: the model starts with cube and block apart (N), but in the scene they are touching" in text


def test_planning_bounds_a_slow_hand(models: dict[str, sf.SEC]) -> None:
    """Old code planned a hand of 1e-6 m/s as a 314,468 s plan; the simulator ran on past 60 s at 1.7 GB."""
    from dataclasses import replace

    scene = random_scene("push-together", 337)
    slow = replace(scene, hand=replace(scene.hand, speed=1e-6))
    with pytest.raises(PlanError, match=r"the plan lasts .* s, more than 120 s \(hand speed 1e-06 m/s\)"):
        plan(models["push-together"], slow, hand="floating")
    with pytest.raises(ReadError, match=r"hand\.speed.*less than the minimum of 0\.01"):
        scene_from_dict(slow.to_dict(), "s.json")
    p = plan(models["push-together"], scene, hand="floating")
    with pytest.raises(PlanError, match="more than"):   # the Python API checks the bounds too
        simulate(replace(p, motions=tuple(replace(m, duration=m.duration * 30) for m in p.motions)))


def _shifted(model: sf.SEC, event: int, delta: tuple[float, float, float]) -> sf.SEC:
    """``model`` with the primary's learned mean pose at key event ``event`` moved by ``delta`` (model frame)."""
    anchors = json.loads(json.dumps(model.meta["spatial_anchors"]))
    mean = anchors["events"][event]["positions"]["primary"]["mean"]
    anchors["events"][event]["positions"]["primary"]["mean"] = [m + d for m, d in zip(mean, delta)]
    return model.replace(meta={**model.meta, "spatial_anchors": anchors})


def test_the_plan_moves_with_the_learned_release_pose(models: dict[str, sf.SEC]) -> None:
    """Issue 20 item 5: demonstrations that push 5 cm further after the contact (push together's overpush) or put
    the cube 2 cm off-centre on the base give a plan that moves by as much; scene geometry alone would not."""
    model = models["push-together"]
    release = model.meta["spatial_anchors"]["phases"]["release"]
    scene = random_scene("push-together", 310)

    def pushed(m: sf.SEC) -> np.ndarray:
        push = next(s for s in plan(m, scene, hand="floating").motions if s.kind == "move")
        return np.subtract(push.end, push.start)

    before, after = pushed(model), pushed(_shifted(model, release, (0.05, 0.0, 0.0)))
    assert np.linalg.norm(after) - np.linalg.norm(before) == pytest.approx(0.05, abs=1e-6)
    from sec_format.execution.mujoco_sim import DEFAULT_TOLERANCE
    from sec_format.execution.planning import CONTACT_SLACK, learned_overpush

    assert CONTACT_SLACK == pytest.approx(2 * (2 * DEFAULT_TOLERANCE + 0.004))   # the simulator's contact tolerance
    anchors = model.meta["spatial_anchors"]
    from sec_format.execution.anchors import role_model

    over = learned_overpush(anchors, role_model(model).row("cube", "block"), anchors["phases"]["touch"], release)
    assert 0.005 < over - CONTACT_SLACK < 0.02      # the demonstrations push 12-20 mm past the contact
    put = models["put-on-top"]
    scene = random_scene("put-on-top", 310)
    base = plan(put, scene, hand="floating")
    down = next(m for m in base.motions if m.note == "put down")
    assert down.anchor is not None
    moved = plan(_shifted(put, down.anchor, (0.0, 0.02, 0.0)), scene, hand="floating")
    shift = np.subtract(next(m for m in moved.motions if m.note == "put down").end, down.end)
    assert np.linalg.norm(shift[:2]) == pytest.approx(0.02, abs=1e-6) and abs(shift[2]) < 1e-9
