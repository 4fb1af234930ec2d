"""Scenes (schemas/scene.schema.json) and the seeded scenes of the demonstrations; no simulator needed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from sec_format.execution.demonstrations import ACTIONS, random_scene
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
