"""Issue 20's speed targets: every fast path of planning and simulation gives what its reference path gives."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("mujoco", reason="the sim extra (MuJoCo) is not installed")
pytest.importorskip("ruckig", reason="the sim extra (ruckig) is not installed")

from sec_format.execution import ik, robot, timing  # noqa: E402
from sec_format.execution.demonstrations import make_scene  # noqa: E402
from sec_format.execution.planning import plan  # noqa: E402
from sec_format.execution.scene import _inside_cavity, yaw_quaternion  # noqa: E402
from sec_format.execution.teaching import demonstrated_model  # noqa: E402


def test_the_check_of_a_piece_at_once_answers_as_sample_by_sample() -> None:
    """The samples of a piece checked at once: the answer of checking them one by one, monotone pieces and
    detours alike (random states between random points, many of which overshoot)."""
    import ruckig

    rng = np.random.default_rng(7)
    lim = [np.asarray(v) * 0.9 for v in (robot.PANDA.max_velocity, robot.PANDA.max_acceleration, robot.PANDA.max_jerk)]
    otg = ruckig.Ruckig(robot.PANDA.dof)
    answers = []
    for _ in range(300):
        pts = rng.uniform(-0.3, 0.3, (2, robot.PANDA.dof))
        vel = rng.uniform(-1.0, 1.0, (2, robot.PANDA.dof)) * rng.integers(0, 2)
        acc = np.zeros_like(vel)
        traj = timing._piece(ruckig, otg, pts, vel, acc, 0, float(rng.uniform(0.0, 0.5)), *lim)
        if traj is None:
            continue
        fast, slow = timing._monotone(traj, pts[0], pts[1]), timing._sampled_monotone(traj, pts[0], pts[1])
        assert fast == slow
        answers.append(fast)
    assert any(answers) and not all(answers)   # both kinds of piece were met


def test_hermite_at_gives_hermite_s_numbers_at_every_step(tmp_path: Path) -> None:
    """The driver's servo references for a whole run equal one :func:`~.timing.hermite` call per step, bit for bit,
    before the start, along the trajectory and after its end."""
    points = np.array([robot.PANDA.home, np.add(robot.PANDA.home, 0.2), np.add(robot.PANDA.home, [0.3, -0.1, 0.2, 0.1,
                                                                                                 0.0, -0.2, 0.4])])
    path = timing.time_path(points, [0.0, 0.6, 1.5])
    ts = np.concatenate([[-0.01], np.arange(int(path.times[-1] / 0.002) + 20) * 0.002])
    qs, vs = timing.hermite_at(path.times, path.positions, path.velocities, path.accelerations, ts)
    for t, q, v in zip(ts, qs, vs):
        q1, v1 = timing.hermite(path.times, path.positions, path.velocities, path.accelerations, float(t))
        assert np.array_equal(q, q1) and np.array_equal(v, v1), t


def test_the_kinematic_model_is_compiled_once_per_mjcf_and_is_model_for_s() -> None:
    a, b = make_scene("put-on-top", 2000, 0), make_scene("put-on-top", 2001, 3)
    m = robot.kinematic_model(a)
    assert robot.kinematic_model(a) is m
    fresh = robot.model_for(a)
    assert (m.nq, m.ngeom, m.nbody) == (fresh.nq, fresh.ngeom, fresh.nbody)
    assert np.array_equal(m.body_pos, fresh.body_pos) and np.array_equal(m.geom_size, fresh.geom_size)
    moved = replace(b, hand=replace(b.hand, base=(0.2, -0.45, 0.0)))   # another base: another model
    assert robot.kinematic_model(moved) is not robot.kinematic_model(b)


def test_the_cavity_check_at_poses_is_the_check_of_the_moved_objects() -> None:
    scene = make_scene("put-over", 2002, 0)
    cup = next(o for o in scene.objects if o.shape == "cover")
    token = next(o for o in scene.objects if o.id != cup.id)
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(200):
        cp = np.array([*(np.asarray(token.position) + rng.normal(0, 0.006, 3)), *yaw_quaternion(rng.uniform(-1, 1))])
        op = np.array([*token.position, *yaw_quaternion(rng.uniform(-math.pi, math.pi))])
        moved = (replace(cup, position=tuple(cp[:3]), orientation=tuple(cp[3:])),
                 replace(token, position=tuple(op[:3]), orientation=tuple(op[3:])))
        inside = _inside_cavity(cup, token, cp, op)
        assert inside == _inside_cavity(*moved)
        seen.add(inside)
    assert seen == {True, False}


def test_plans_on_the_fast_paths_are_the_plans_on_the_reference_paths(tmp_path: Path,
                                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """The same trajectory, point for point, with the samples of a piece checked at once and the shared kinematic
    model as with checking them one by one and compiling the model at every use (a pick and place)."""
    for action, seed in (("put-on-top", 2003),):
        model = demonstrated_model(action, tmp_path, 2, hand="floating")
        scene = make_scene(action, seed, seed % 4)
        fast = plan(model, scene, hand="arm").arm
        with monkeypatch.context() as m:
            m.setattr(timing, "_monotone", timing._sampled_monotone)
            m.setattr(ik, "kinematic_model", lambda s, r=robot.PANDA: robot.model_for(s, r))
            m.setattr(robot, "kinematic_model", lambda s, r=robot.PANDA: robot.model_for(s, r))
            slow = plan(model, scene, hand="arm").arm
        assert np.array_equal(fast.times, slow.times) and np.array_equal(fast.positions, slow.positions)
        assert fast.gripper == slow.gripper and fast.parts == slow.parts
