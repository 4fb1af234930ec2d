"""Execution (issue 12): demonstrations -> model + spatial anchors -> plan -> MuJoCo run -> executed SEC."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import sec_format as sf
from sec_format.core.document import to_document
from sec_format.cli import main
from sec_format.execution.demonstrations import INSTANTIATIONS, random_scene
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
    for action in ("push-together", "put-on-top"):
        observations = []
        for seed in range(N_DEMOS):
            scene, motions = demonstration(action, seed)
            log = root / f"{action}-{seed}.mcap"
            run_motions(scene, motions, log=log, name=log.stem)
            observations.append(read_observation(log))
        model = sf.learn(observations, label=action)
        anchors = sf.spatial_anchors(model, observations, INSTANTIATIONS[action])
        out[action] = model.replace(meta={**model.meta, "spatial_anchors": anchors})
    return out


@pytest.mark.parametrize("action", ["push-together", "put-on-top"])
def test_planned_runs_reproduce_the_model(models: dict[str, sf.SEC], action: str) -> None:
    model = models[action]
    done = 0
    for seed in (300, 301, 302):
        p = plan(model, random_scene(action, seed))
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
    p = plan(models["push-together"], random_scene("push-together", 310))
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

    p = plan(models["put-on-top"], random_scene("put-on-top", 311))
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
    assert _run(["demonstrate", "push-together", "-n", "4", "-o", str(demos), "-q"]) == 0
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
    assert _run(["plan", str(model), "--scene", str(scene), "-o", str(plan_file), "--mcap", str(tmp_path / "p.mcap")]) == 0
    assert _run(["simulate", str(plan_file), "--log", str(tmp_path / "run.mcap")]) == 0
    assert "equivalent to the model's" in capsys.readouterr().out
    # an infeasible request: a role with no object -> exit 2, the plan on disk untouched
    before = plan_file.read_bytes()
    doc = json.loads(scene.read_text())
    doc["objects"] = [o for o in doc["objects"] if o["id"] != "block"]
    scene.write_text(json.dumps(doc))
    assert _run(["plan", str(model), "--scene", str(scene), "-o", str(plan_file)]) == 2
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
    bad["objects"][1]["orientation"] = [0, 0, 0, 2]
    with pytest.raises(ReadError, match="unit quaternion"):
        scene_from_dict(bad)


def test_infeasible_plans(models: dict[str, sf.SEC]) -> None:
    model = models["push-together"]
    scene = random_scene("push-together", 330)
    with pytest.raises(PlanError, match="no object of the scene"):
        plan(model, scene.__class__(tuple(o for o in scene.objects if o.id != "cube"), scene.hand))
    with pytest.raises(PlanError, match="no role node"):
        plan(model, scene, bind={"mug": "cube"})
    far = scene.__class__(scene.objects, scene.hand.__class__(scene.hand.position, base=(2.0, 2.0, 0.0), reach=0.3))
    with pytest.raises(PlanError, match="reach"):
        plan(model, far)
    with pytest.raises(PlanError, match="no spatial anchors"):
        plan(model.replace(meta={}), scene)
    # two cubes: the learned label no longer decides, --bind does
    from dataclasses import replace

    other = replace(scene.object("cube"), id="cube2", position=(0.05, -0.3, 0.025))
    two = replace(scene, objects=(*scene.objects, other))
    with pytest.raises(PlanError, match="could all play"):
        plan(model, two)
    p = plan(model, two, bind={"cube": "cube2"})
    assert p.bindings["cube"] == "cube2" and p.motions[2].object == "cube2"
    assert "cube2" in p.expected.node_ids


def test_bad_plans_are_located(models: dict[str, sf.SEC]) -> None:
    doc = plan(models["push-together"], random_scene("push-together", 331)).to_dict()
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

    p = plan(models["push-together"], random_scene("push-together", 332))
    short = list(p.motions)
    short[3] = replace(short[3], end=short[3].start)   # push nowhere: the objects never meet
    ex = simulate(replace(p, motions=tuple(short)))
    assert not ex.equivalent
    assert "cube-block" in ex.difference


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
    assert _run(["plan", str(model), "--scene", str(scene), "-o", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert "scene.json" in err and "$.objects[0].size[1]" in err
    assert not (tmp_path / "p.json").exists()
