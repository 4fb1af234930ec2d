"""Scenes (schemas/scene.schema.json) and the seeded scenes of the demonstrations; no simulator needed."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from sec_format.execution.demonstrations import ACTIONS, in_arm_workspace, random_scene
from sec_format.core.errors import ReadError
from sec_format.execution.scene import load_scene, penetration, scene_from_dict
from sec_format.core.validation import schema_validator


@pytest.mark.parametrize("action", ACTIONS)
def test_seeded_scenes_are_valid_repeatable_and_varied(action: str) -> None:
    scenes = [random_scene(action, s) for s in range(10)]
    for sc in scenes:
        doc = sc.to_dict()
        assert not list(schema_validator("scene").iter_errors(doc))
        again = scene_from_dict(json.loads(json.dumps(doc)))  # passes the geometry checks
        assert [o.position for o in again.objects] == [o.position for o in sc.objects]
        for a, b in zip(again.objects, sc.objects):
            assert a.orientation == pytest.approx(b.orientation)
    assert random_scene(action, 3) == random_scene(action, 3)
    assert len({sc.objects[0].position for sc in scenes}) == 10
    assert len({round(sc.objects[0].yaw, 6) for sc in scenes}) == 10


def test_example_scene_file(data_dir: Path) -> None:
    sc = load_scene(data_dir / "execution" / "scene-put-on-top.json")
    assert [o.label for o in sc.objects] == ["cube", "base"]


def test_a_token_under_a_cover_does_not_overlap_it() -> None:
    sc = random_scene("uncover", 0)
    assert penetration(sc.object("cup"), sc.object("token")) == 0.0


def test_scene_errors_name_file_and_place(tmp_path: Path) -> None:
    p = tmp_path / "s.json"
    p.write_text("{\n  \"format\": \"sec-scene\",\n  oops\n}")
    with pytest.raises(ReadError, match=r"s\.json:3"):
        load_scene(p)
    doc = random_scene("push", 0).to_dict()
    doc["objects"].append(dict(doc["objects"][0], id="cube"))
    with pytest.raises(ReadError, match=r"used twice.*|.*\$\.objects\[1\]\.id"):
        scene_from_dict(doc, "s.json")
    doc = random_scene("push", 0).to_dict()
    doc["objects"][0]["position"] = [5.0, 0.0, 0.025]
    with pytest.raises(ReadError) as e:
        scene_from_dict(doc, "s.json")
    assert "not over the table" in str(e.value) and "$.objects[0].position" in str(e.value)


# ------------------------------------------------------------------ issue 20: random scenes, bounds, bad numbers

_FIRST_COLUMN = {  # how the demonstrations' scenes stand, as each action's model starts (object pairs and the table)
    "push": {("cube", "table"): "T"},
    "push-together": {("cube", "table"): "T", ("block", "table"): "T", ("cube", "block"): "N"},
    "put-on-top": {("cube", "table"): "T", ("base", "table"): "T", ("cube", "base"): "N"},
    "take-down": {("cube", "table"): "N", ("base", "table"): "T", ("cube", "base"): "T"},
    "put-over": {("cup", "table"): "T", ("token", "table"): "T", ("cup", "token"): "N"},
    "uncover": {("cup", "table"): "T", ("token", "table"): "A", ("cup", "token"): "A"},
    "push-down": {("cube", "table"): "N", ("base", "table"): "T", ("cube", "base"): "T"},
    "push-from-x-to-y": {("cube", "x"): "T", ("cube", "y"): "N", ("cube", "table"): "N", ("x", "y"): "T"},
    "put-inside": {("cube", "table"): "T", ("bin", "table"): "T", ("cube", "bin"): "N"},
    "cut": {("knife", "table"): "T", ("bread", "table"): "T", ("knife", "bread"): "N"},
    "chop": {("cleaver", "table"): "T", ("bread", "table"): "T", ("cleaver", "bread"): "N"},
    "stir": {("spoon", "table"): "T", ("bowl", "table"): "T", ("spoon", "bowl"): "N"},
    "hold-and-cut": {("knife", "table"): "T", ("bread", "table"): "T", ("knife", "bread"): "N"},
}


@pytest.mark.parametrize("action", ACTIONS)
def test_made_scenes_are_valid_with_distractors_clear_of_the_action(action: str) -> None:
    from sec_format.execution.demonstrations import make_scene
    from sec_format.execution.scene import hidden_objects, initial_relation

    for seed in range(500, 520):   # new seeds, not the demonstrations' nor the tests' of execution
        k = seed % 4
        sc = make_scene(action, seed, k)
        doc = sc.to_dict()
        assert not list(schema_validator("scene").iter_errors(doc))
        scene_from_dict(json.loads(json.dumps(doc)))
        main = [o.id for o in sc.objects if not o.id.startswith(("box", "cylinder"))]
        assert len(sc.objects) == len(main) + k
        for (a, b), want in _FIRST_COLUMN[action].items():
            assert initial_relation(sc, a, b) == want, (seed, a, b)
        for o in sc.objects[len(main):]:
            assert initial_relation(sc, o.id, "table") == "T"
            assert all(initial_relation(sc, o.id, m) == ("A" if m in hidden_objects(sc) else "N") for m in main)
    assert make_scene(action, 7, 2) == make_scene(action, 7, 2)
    first = next(a for a in range(100) if in_arm_workspace(action, random_scene(action, 7, attempt=a)))
    assert [o.position for o in make_scene(action, 7, 2).objects[:len(main)]] == \
        [o.position for o in random_scene(action, 7, attempt=first).objects]


@pytest.mark.parametrize("action", ACTIONS)
def test_made_scenes_lie_in_the_arms_workspace(action: str) -> None:
    """Issue 20: `sec scene` makes scenes the arm can do: the action's objects and the ends of its path 0.35-0.75 m
    from the arm's base in the table plane (a redraw of the seed where the first draw is not); push together,
    seed 2012, had its cube 0.2 m from the base, where the IK finds no pose with the fingers down."""
    from sec_format.execution.demonstrations import make_scene
    from sec_format.execution.robot import WORKSPACE, base_pose

    for seed in range(2000, 2030):
        sc = make_scene(action, seed, seed % 4)
        assert in_arm_workspace(action, sc), seed
        (bx, by, _), _ = base_pose(sc)
        main = sc.objects[:len(random_scene(action, 0).objects)]
        assert all(WORKSPACE[0] <= math.hypot(o.position[0] - bx, o.position[1] - by) <= WORKSPACE[1] for o in main)
    if action == "push-together":
        assert not in_arm_workspace(action, random_scene(action, 2012))


@pytest.mark.parametrize("value, message", [
    ("1" + "0" * 400, "an integer of 401 digits is not a finite number"),
    ("1e400", "inf is not a finite number"),
])
def test_non_finite_and_overflowing_numbers_are_located(tmp_path: Path, value: str, message: str) -> None:
    """Old code: 10**400 in a quaternion raised OverflowError (exit 70)."""
    from sec_format.cli import main

    doc = json.dumps(random_scene("push-together", 4).to_dict())
    doc = doc.replace('"orientation": [', f'"orientation": [{value}, ', 1).replace(f"{value}, 0.0, ", f"{value}, ", 1)
    f = tmp_path / "scene.json"
    f.write_text(doc)
    with pytest.raises(ReadError, match=r"scene\.json, \$\.objects\[0\]\.orientation\[0\]: error: " + message):
        load_scene(f)
    model = tmp_path / "m.json"
    model.write_text(json.dumps({"format": "sec", "version": "1.0", "id": "m", "nodes": [
        {"id": "hand", "role": "hand"}, {"id": "cube"}], "rows": [{"pair": ["hand", "cube"], "relations": "NTN"}]}))
    out = tmp_path / "p.json"
    with pytest.raises(SystemExit) as e:
        main(["plan", str(model), "--scene", str(f), "-o", str(out)])
    assert e.value.code == 2 and not out.exists()


def test_scene_bounds_are_in_the_schema() -> None:
    doc = random_scene("put-over", 4).to_dict()
    for path, value, message in ((("hand", "speed"), 1e-6, "less than the minimum of 0.01"),
                                 (("objects", 0, "position", 0), 50.0, "greater than the maximum of 10"),
                                 (("objects", 1, "mass"), 1e9, "greater than the maximum of 1000")):
        bad = json.loads(json.dumps(doc))
        node = bad
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        with pytest.raises(ReadError, match=message):
            scene_from_dict(bad, "s.json")
    bad = json.loads(json.dumps(doc))
    bad["objects"][0]["size"][2] = float("nan")   # JSON Schema's bounds let NaN through (from Python)
    with pytest.raises(ReadError, match=r"\$\.objects\[0\]\.size\[2\]: error: nan is not a finite number"):
        scene_from_dict(bad, "s.json")


def test_sec_scene_writes_a_valid_scene(tmp_path: Path) -> None:
    from sec_format.cli import main
    from sec_format.execution.demonstrations import make_scene

    def run(*args: str) -> int:
        try:
            main(list(args))
        except SystemExit as exc:
            return int(exc.code or 0)
        return 0

    out = tmp_path / "scene.json"
    assert run("scene", "take-down", "--seed", "12", "--distractors", "3", "-o", str(out), "-q") == 0
    assert load_scene(out) == make_scene("take-down", 12, 3)
    assert run("scene", "take-down", "--distractors", "9", "-o", str(tmp_path / "x.json")) == 64
    assert run("scene", "stack", "-o", str(tmp_path / "x.json")) == 64
    assert not (tmp_path / "x.json").exists()


def test_example_scenes_are_made_scenes() -> None:
    """examples/scenes/ (used by docs/execution.md) are what `sec scene` writes for their action, seed, distractors."""
    from sec_format.execution.demonstrations import make_scene

    files = sorted((Path(__file__).parent.parent / "examples" / "scenes").glob("*.json"))
    assert {f.stem.split("-seed")[0] for f in files} == set(ACTIONS)
    for f in files:
        sc = load_scene(f)
        action, seed = sc.id.rsplit("-", 1)
        made = make_scene(action, int(seed), len(sc.objects) - len(random_scene(action, 0).objects))
        assert _same(sc.to_dict(), made.to_dict()), f.name


def _same(a: object, b: object) -> bool:
    """Equal documents, floats to 1e-12 (numpy's sin/cos differ in the last digit between releases and CPUs)."""
    if isinstance(a, float) or isinstance(b, float):
        return isinstance(a, (int, float)) and isinstance(b, (int, float)) and math.isclose(a, b, rel_tol=1e-12,
                                                                                            abs_tol=1e-12)
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


@pytest.mark.parametrize("action", ["push-together", "put-over", "cut", "stir"])
def test_made_scenes_have_random_masses_and_frictions_the_simulator_uses(action: str) -> None:
    """Issue 20's target scenes have "random masses and friction": old make_scene gave every scene the same
    (a cube 0.1 kg, friction 0.6, the table 0.6). Masses lie in MASS_RANGE and grow with the object's volume at
    a density, frictions in FRICTION_RANGE, the same seed gives the same ones, and the MJCF the simulator runs
    carries them."""
    pytest.importorskip("mujoco")
    import mujoco
    from sec_format.execution.demonstrations import FRICTION_RANGE, MASS_RANGE, make_scene
    from sec_format.execution.mujoco_sim import build_mjcf

    scenes = [make_scene(action, seed, 1) for seed in range(2000, 2012)]
    for i in range(2):
        values = {(sc.objects[i].mass, sc.objects[i].friction) for sc in scenes}
        assert len(values) == len(scenes), (i, values)
    for sc in scenes:
        assert FRICTION_RANGE[0] <= sc.table_friction <= FRICTION_RANGE[1]
        for o in sc.objects:
            assert MASS_RANGE[0] <= o.mass <= MASS_RANGE[1] and FRICTION_RANGE[0] <= o.friction <= FRICTION_RANGE[1]
    assert len({sc.table_friction for sc in scenes}) == len(scenes)
    assert make_scene(action, 2003, 1) == make_scene(action, 2003, 1)
    sc = scenes[0]
    m = mujoco.MjModel.from_xml_string(build_mjcf(sc))
    for o in sc.objects[:2]:
        body = m.body(o.id)
        total = sum(m.body_mass[b] for b in range(m.nbody) if m.body_rootid[b] == body.id)
        if o.piece is None:
            assert total == pytest.approx(o.mass, rel=1e-4), o.id
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body.id]
        assert all(m.geom_friction[g][0] == pytest.approx(o.friction) for g in geoms), o.id
    table = [g for g in range(m.ngeom) if m.geom(g).name == sc.table_id]
    assert table and m.geom_friction[table[0]][0] == pytest.approx(sc.table_friction)
