"""Issue 20's arm bench: the causes of its failures, fixed (push from x to y)."""

from __future__ import annotations

import copy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from sec_format.execution.demonstrations import make_scene
from sec_format.execution.planning import plan
from sec_format.execution.teaching import demonstrated_model

pytest.importorskip("mujoco", reason="the sim extra (MuJoCo) is not installed")


def _push_end(p: object) -> np.ndarray:
    """Where the hand's push (the last ``move`` segment) ends."""
    return np.asarray([m for m in p.motions if m.kind == "move"][-1].end)  # type: ignore[attr-defined]


def test_push_from_x_to_y_pushes_the_cube_to_its_learned_place_on_y_wherever_it_starts(tmp_path: Path) -> None:
    """The old planner pushed the learned displacement from the touch: a cube standing 8 mm further back on slab
    x ended 8 mm further back, left x late, and the hand's back-off came between x's N and the release
    (bench seeds 2004, 2007, 2008 with the arm: cube-x still T, or the hand's direction 3->4 off by 171 deg).
    Now the push ends where the demonstrations released the cube relative to slab y."""
    model = demonstrated_model("push-from-x-to-y", tmp_path, 2, hand="floating")
    scene = make_scene("push-from-x-to-y", 2008, 0)
    cube, y = scene.object("cube"), scene.object("y")
    d = np.subtract(y.position, cube.position)[:2]
    d /= np.linalg.norm(d)
    back = scene.with_object(replace(cube, position=(cube.position[0] - 0.008 * d[0], cube.position[1] - 0.008 * d[1],
                                                     cube.position[2])))
    ends = [_push_end(plan(model, sc, hand="floating")) for sc in (scene, back)]
    assert np.linalg.norm(ends[1] - ends[0]) < 1e-3, ends
    # the place comes from the learned release pose: moved 2 cm further along x there, the push ends 2 cm further
    anchors = copy.deepcopy(model.meta["spatial_anchors"])
    anchors["events"][anchors["phases"]["release"]]["positions"]["primary"]["mean"][0] += 0.02
    further = _push_end(plan(model, scene, anchors=anchors, hand="floating"))
    assert np.linalg.norm(further[:2] - ends[0][:2] - 0.02 * d) < 1e-3
