"""Issue 20's arm bench: the causes of its failures, fixed (push from x to y)."""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from sec_format.core.model import SEC
from sec_format.execution.arm_plan import CROSSING_SPEED
from sec_format.execution.demonstrations import make_scene
from sec_format.execution.mujoco_sim import simulate
from sec_format.execution.planning import plan
from sec_format.execution.teaching import demonstrated_model

pytest.importorskip("mujoco", reason="the sim extra (MuJoCo) is not installed")


@pytest.fixture(scope="module")
def x_to_y_model(tmp_path_factory: pytest.TempPathFactory) -> SEC:
    """Push from x to y learned from two scripted demonstrations (fast; the bench learns from ten arm ones)."""
    return demonstrated_model("push-from-x-to-y", tmp_path_factory.mktemp("x-to-y"), 2, hand="floating")


def _push_end(p: object) -> np.ndarray:
    """Where the hand's push (the last ``move`` segment) ends."""
    return np.asarray([m for m in p.motions if m.kind == "move"][-1].end)  # type: ignore[attr-defined]


def test_push_from_x_to_y_pushes_the_cube_to_its_learned_place_on_y_wherever_it_starts(x_to_y_model: SEC) -> None:
    """The old planner pushed the learned displacement from the touch: a cube standing 8 mm further back on slab
    x ended 8 mm further back, left x late, and the hand's back-off came between x's N and the release
    (bench seeds 2004, 2007, 2008 with the arm: cube-x still T, or the hand's direction 3->4 off by 171 deg).
    Now the push ends where the demonstrations released the cube relative to slab y."""
    model = x_to_y_model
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


@pytest.mark.parametrize("seed", [2019, 2034])
def test_push_from_x_to_y_on_the_arm_leaves_slab_y_where_it_stands(x_to_y_model: SEC, seed: int) -> None:
    """Bench seeds 2019 and 2034 (the cube's friction 0.96 and 0.95, slab y's 0.47 and 0.69): pushed at 0.08 m/s,
    the fingers rattled the light cube down onto y and the friction loop fingers-cube-y dragged y 23 mm away
    from x (x-y T->N, or cube-x still T when y had gone). At :data:`CROSSING_SPEED` y stays within 3 mm."""
    pytest.importorskip("mink", reason="the sim extra (mink) is not installed")
    pytest.importorskip("ruckig", reason="the sim extra (ruckig) is not installed")
    scene = make_scene("push-from-x-to-y", seed, seed % 4)
    p = plan(x_to_y_model, scene, hand="arm")
    ex = simulate(p)
    k = ex.run.bodies.index("y")
    moved = float(np.linalg.norm(ex.run.poses[-1, k, :2] - ex.run.poses[0, k, :2]))
    assert moved < 0.003, f"slab y moved {moved * 1000:.1f} mm"
    assert ex.success, ex.difference
    push = next(m for m in p.motions if m.kind == "move")
    assert np.linalg.norm(np.subtract(push.end, push.start)) / push.duration <= CROSSING_SPEED * 1.05
