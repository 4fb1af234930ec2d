"""Demonstrations recorded with the arm under a motion generator of their own (``sec demonstrate --hand arm``).

What the teacher wants done comes from the scripted demonstrations
(:func:`~sec_format.execution.demonstrations.demonstration`: where the object
is pushed to, where it is put down); how the gripper gets there does not come
from the planner's motion builders (:mod:`.motion_builders`,
:func:`~sec_format.execution.arm_plan.arm_motions`). :func:`arm_demonstration`
draws a via-point path instead: the free motions pass through a random via
point, the carry through a raised and sideways-shifted one, the standoff before
a push, the back-off after it, the grasp height, the lift, the rise while the
fingers open and every segment's speed are drawn with seeded noise; a tool (stir,
cut, chop) is taken between the fingers at a random depth, carried through a
raised via point, used along the script's path at a random speed (the spoon's
circle jittered, the blade's start and end heights drawn) and put back; in a
bimanual hold and cut the second arm comes down on the loaf through a via point
of its own, presses at a jittered spot and depth and lifts off at random speeds,
the two arms timed together as a plan's are
(:func:`~sec_format.execution.arm_bimanual.time_two_arms`). The path is
then run as the robot runs a plan (IK, time parametrisation, actuators and a
friction grasp: :func:`~sec_format.execution.arm_plan.arm_trajectory`), so a
model learned from these logs learns what the arm did, not what the planner
would have done.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .arm_bimanual import ArmPair
from .arm_plan import (GRIP_SECONDS, ArmTrajectory, _arm_hand, _fit_yaw, _grasp_yaw, _natural_yaw, arm_trajectory,
                       hand_shape)
from .demonstrations import INSTANTIATIONS, demonstration
from .motion import Motion
from .motion_builders import LIFT_CLEARANCE, _t
from .robot import PANDA, Robot
from .scene import Scene, SceneObject

__all__ = ["ARM_ACTIONS", "arm_demonstration"]

#: the actions the arm demonstrates: pushes with the closed fingers, picks and places with a side grasp, tool use
#: with the tool between the fingers
ARM_ACTIONS = ("push", "push-together", "put-on-top", "take-down", "put-over", "uncover", "push-down",
               "push-from-x-to-y", "put-inside", "stir", "cut", "chop", "hold-and-cut")

_FREE_SPEED = (0.15, 0.3)    # m/s of the free motions (uniform)
_WORK_SPEED = (0.05, 0.1)    # m/s with the object
_SLOW_SPEED = (0.03, 0.06)   # m/s into contact


_Step = tuple[str, np.ndarray, float, str | None, bool, str]   # kind, end, speed, object, grasp, note


def _chain(start: np.ndarray, steps: list[_Step], yaw: float) -> list[Motion]:
    """Straight segments from ``start`` through the ends of ``steps``, each at its speed (at least 0.2 s)."""
    out, a = [], np.asarray(start, dtype=float)
    for kind, b, speed, obj, grasp, note in steps:
        out.append(Motion(kind, _t(a), _t(b), max(0.2, float(np.linalg.norm(b - a)) / speed), yaw, obj, grasp, None, note))
        a = b
    return out


def _via(a: np.ndarray, b: np.ndarray, rng: np.random.Generator, rise: float, side: float) -> np.ndarray:
    """A random via point between ``a`` and ``b``: above the higher, by up to ``rise``; sideways by up to ``side``."""
    d = b - a
    n = np.array([-d[1], d[0], 0.0])
    n = n / np.linalg.norm(n) if np.linalg.norm(n) > 1e-9 else np.array([1.0, 0.0, 0.0])
    p = a + d * float(rng.uniform(0.3, 0.7)) + n * float(rng.uniform(-side, side))
    p[2] = max(a[2], b[2]) + float(rng.uniform(0.0, rise))
    return p


def _u(rng: np.random.Generator, band: tuple[float, float]) -> float:
    return float(rng.uniform(*band))


def _push(scene: Scene, obj: SceneObject, d: np.ndarray, distance: float, rng: np.random.Generator,
          robot: Robot) -> list[Motion]:
    """Behind the object through a via point, a random standoff, push, back off rising, away to a random point."""
    hand = _arm_hand(scene, robot).hand
    yaw = _fit_yaw(math.atan2(d[1], d[0]), _natural_yaw(scene, obj.position, robot))
    side = np.array([-d[1], d[0], 0.0])
    z = hand.size[2] / 2 + 0.004 + (obj.bottom + 0.002 if obj.bottom > 0.003 else 0.0) + _u(rng, (0.0, 0.003))
    contact = np.asarray(obj.position, dtype=float) - d * (obj.extent_along(d) + hand.size[0] / 2)
    contact[2] = z
    pre = contact - d * _u(rng, (0.03, 0.06)) + side * _u(rng, (-0.003, 0.003))
    start = np.asarray(scene.hand.position, dtype=float)
    over = pre.copy()
    over[2] = max([o.top for o in scene.objects] + [0.0]) + robot.tip_below_tcp + _u(rng, (0.05, 0.09))
    touch = contact + d * _u(rng, (0.003, 0.006))
    end = touch + d * distance
    back = end - d * _u(rng, (0.03, 0.05)) + np.array([0.0, 0.0, _u(rng, (0.0, 0.01))])
    away = _via(back, start, rng, 0.08, 0.05)
    away[2] = max(away[2], over[2])
    return _chain(start, [
        ("approach", _via(start, over, rng, 0.05, 0.05), _u(rng, _FREE_SPEED), None, False, "via point"),
        ("approach", over, _u(rng, _FREE_SPEED), None, False, "over the start of the push"),
        ("approach", pre, _u(rng, _FREE_SPEED), None, False, "down behind the object"),
        ("touch", touch, _u(rng, _SLOW_SPEED), obj.id, False, ""),
        ("move", end, _u(rng, _WORK_SPEED), obj.id, False, "push"),
        ("release", back, _u(rng, _SLOW_SPEED), obj.id, False, "back off"),
        ("retreat", away, _u(rng, _FREE_SPEED), None, False, "away"),
    ], yaw)


def _carry(scene: Scene, obj: SceneObject, target: np.ndarray, rng: np.random.Generator, robot: Robot) -> list[Motion]:
    """Side grasp at a random height, lift, carry through a raised via point, put down, open rising, away."""
    yaw = _grasp_yaw(obj, robot, _natural_yaw(scene, obj.position, robot))
    if math.isnan(yaw):
        raise ValueError(f"{obj.id} ({' x '.join(f'{v:g}' for v in obj.size)} m) is too wide for the gripper")
    centre = np.asarray(obj.position, dtype=float)
    low = obj.bottom + robot.tip_below_tcp + 0.004 - centre[2]   # the finger tips just over the support
    grip = np.array([0.0, 0.0, max(0.0, low) + _u(rng, (0.0, 0.006))])
    tallest = max([o.top for o in scene.objects] + [0.0])
    high = tallest + LIFT_CLEARANCE + obj.size[2] / 2 + grip[2] + _u(rng, (0.0, 0.03))
    start = np.asarray(scene.hand.position, dtype=float)
    above = centre + grip
    above[2] = max(high, tallest + robot.tip_below_tcp + 0.06)
    touch = centre + grip
    lift = touch + np.array([0.0, 0.0, _u(rng, (0.015, 0.03))])
    place = target + grip + np.array([0.0, 0.0, 0.0025])
    over = place.copy()
    over[2] = high
    carry = _via(lift, over, rng, 0.03, 0.03)
    carry[2] = max(carry[2], high)
    loose = place + np.array([0.0, 0.0, _u(rng, (0.008, 0.016))])
    up = loose + np.array([0.0, 0.0, _u(rng, (0.03, 0.05))])
    away = _via(up, start, rng, 0.05, 0.05)
    away[2] = max(away[2], high)
    hold = GRIP_SECONDS * _u(rng, (1.0, 1.3))
    steps: list[_Step] = [
        ("approach", _via(start, above, rng, 0.04, 0.05), _u(rng, _FREE_SPEED), None, False, "via point"),
        ("approach", above, _u(rng, _FREE_SPEED), None, False, "over the object, fingers open"),
        ("approach", touch, _u(rng, _SLOW_SPEED) * 2, None, False, "down around the object"),
    ]
    out = _chain(start, steps, yaw)
    out.append(Motion("touch", _t(touch), _t(touch), hold, yaw, obj.id, note="close the fingers"))
    out += _chain(touch, [
        ("move", lift, _u(rng, _SLOW_SPEED), obj.id, True, "lift"),
        ("move", carry, _u(rng, _WORK_SPEED) * 2, obj.id, True, "carry via point"),
        ("move", over, _u(rng, _WORK_SPEED) * 2, obj.id, True, "carry"),
        ("move", place, _u(rng, _SLOW_SPEED) * 2, obj.id, True, "put down"),
    ], yaw)
    out.append(Motion("release", _t(place), _t(loose), hold, yaw, obj.id, note="open the fingers, rising"))
    return out + _chain(loose, [("retreat", up, _u(rng, _SLOW_SPEED), None, False, "up out of the grasp"),
                                ("retreat", away, _u(rng, _FREE_SPEED), None, False, "away")], yaw)


def _use_of(scene: Scene, script: list[Motion]) -> tuple[SceneObject, list[np.ndarray], float, float]:
    """What a scripted tool demonstration does with the tool: (tool, its centre's use path, its yaw there, speed).

    The script moves the palm (:func:`~sec_format.execution.tools.tool_motions`): its use path, from where it
    brings the tool to the target to where it takes it away, less the palm's grip is the tool's centre's.
    """
    from .tools import palm_offset

    tool = scene.object(next(m.object for m in script if m.kind == "touch") or "")
    notes = [m.note for m in script]
    first, last = notes.index("bring the tool to the target"), notes.index("take the tool away")
    drop = np.array([0.0, 0.0, palm_offset(scene, tool)])
    path = [np.asarray(script[first].end) - drop] + [np.asarray(m.end) - drop for m in script[first + 1:last]]
    used = [m for m in script[first + 1:last] if m.note == "use"]
    speed = sum(float(np.linalg.norm(np.subtract(m.end, m.start))) for m in used) / max(sum(m.duration for m in used), 1e-6)
    return tool, path, script[first].yaw - math.pi / 2, speed   # the palm holds a tool across it (tools.use_yaw)


def _tool(scene: Scene, script: list[Motion], rng: np.random.Generator, robot: Robot) -> list[Motion]:
    """Take the tool between the fingers at a random depth, carry it through a raised via point, use it along
    the script's path (the circle jittered, the cut's ends at random heights) at a random speed, put it back."""
    from .arm_tools import ARM_TOOL_SPEED, USE_SECONDS, tcp_targets, tool_clearance, tool_offset, use_turn
    from .motion_builders import _duration

    tool, path, wanted, speed = _use_of(scene, script)
    grip = _u(rng, (0.02, 0.03))
    grasp = _fit_yaw(tool.yaw, _natural_yaw(scene, tool.position, robot))
    cut = any(o.piece for o in scene.objects)
    use = use_turn(scene, tool, grasp, wanted, path[0], robot) + (0.0 if cut else _u(rng, (-0.1, 0.1)))
    if cut:   # the blade's way down and up is the cut's; its start and end heights vary, and after the cut it
        # moves 1-1.5 mm further towards the piece than the script (the arm tracks less exactly than a mocap
        # palm: off the rest of the loaf by more than the contact tolerance before it rises)
        deepest = int(np.argmin([p[2] for p in path]))
        side = np.asarray(path[-1]) - np.asarray(path[deepest])
        side[2] = 0.0
        side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else side
        extra = _u(rng, (0.001, 0.0015))
        path = [p + np.array([0.0, 0.0, _u(rng, (0.0, 0.004)) if k in (0, len(path) - 1) else 0.0])
                + (side * extra if k > deepest else 0.0) for k, p in enumerate(path)]
    else:     # the spoon's circle wanders by up to 1.5 mm
        path = [p + np.append(rng.uniform(-0.0015, 0.0015, 2), 0.0) for p in path]
    if cut:   # the finger tips stay 5 mm over the loaf at the bottom of the cut (a deeper grip touched it)
        loaf_top = max(o.top for o in scene.objects if o.piece is not None)
        grip = min(grip, min(float(p[2]) for p in path) + tool.size[2] / 2 - loaf_top - 0.005)
    offset = tool_offset(tool, robot, grip)
    tcp = tcp_targets(path, offset)
    centre = np.asarray(tool.position, dtype=float)
    touch = centre + np.array([0.0, 0.0, offset])
    high = tool_clearance(scene, tool, offset) + _u(rng, (0.0, 0.03))
    start = np.asarray(scene.hand.position, dtype=float)
    above = touch + np.array([0.0, 0.0, _u(rng, (0.05, 0.07))])
    lift = touch + np.array([0.0, 0.0, _u(rng, (0.015, 0.03))])
    over = tcp[0].copy()
    over[2] = max(high, tcp[0][2] + 0.04)
    carry = _via(lift, over, rng, 0.03, 0.03)
    carry[2] = max(carry[2], high)
    top = tcp[-1].copy()
    top[2] = over[2] + _u(rng, (0.0, 0.02))
    back = touch.copy()
    back[2] = top[2]
    place = touch - np.array([0.0, 0.0, _u(rng, (0.002, 0.003))])
    loose = place + np.array([0.0, 0.0, _u(rng, (0.0, 0.002))])   # the fingers open about where the tool stands
    hold = GRIP_SECONDS * _u(rng, (1.0, 1.3))
    out = _chain(start, [
        ("approach", _via(start, above, rng, 0.04, 0.05), _u(rng, _FREE_SPEED), None, False, "via point"),
        ("approach", above, _u(rng, _FREE_SPEED), None, False, "over the tool, fingers open"),
        ("approach", touch, _u(rng, _SLOW_SPEED) * 2, None, False, "down around the tool's top"),
    ], grasp)
    out.append(Motion("touch", _t(touch), _t(touch), hold, grasp, tool.id, note="close the fingers on the tool"))
    out += _chain(touch, [("move", lift, _u(rng, _SLOW_SPEED), tool.id, True, "lift the tool")], grasp)
    out += _chain(lift, [("move", carry, _u(rng, _WORK_SPEED) * 2, tool.id, True, "carry via point"),
                         ("move", over, _u(rng, _WORK_SPEED) * 2, tool.id, True, "carry"),
                         ("move", tcp[0], _u(rng, _SLOW_SPEED) * 2, tool.id, True, "bring the tool to the target")], use)
    pace = min(speed * _u(rng, (0.8, 1.2)), ARM_TOOL_SPEED)
    least = USE_SECONDS["cut" if cut else "stir"]
    for a, b in zip(tcp, tcp[1:]):
        moving = float(np.linalg.norm(b - a)) > 1e-6
        out.append(Motion("move", _t(a), _t(b), _duration(a, b, pace, least) if moving else 0.3, use, tool.id, True,
                          note="use" if moving else "hold"))
    out += _chain(tcp[-1], [("move", top, _u(rng, _WORK_SPEED), tool.id, True, "take the tool away")], use)
    out += _chain(top, [("move", _via(top, back, rng, 0.03, 0.04), _u(rng, _WORK_SPEED) * 2, tool.id, True,
                         "carry the tool back via point"),
                        ("move", back, _u(rng, _WORK_SPEED) * 2, tool.id, True, "carry the tool back"),
                        ("move", place, _u(rng, _SLOW_SPEED) * 2, tool.id, True, "put the tool down")], grasp)
    out.append(Motion("release", _t(place), _t(loose), hold, grasp, tool.id, note="open the fingers"))
    up = loose + np.array([0.0, 0.0, _u(rng, (0.03, 0.05))])
    away = _via(up, start, rng, 0.05, 0.05)
    away[2] = max(away[2], up[2])
    return out + _chain(loose, [("retreat", up, _u(rng, _SLOW_SPEED), None, False, "up out of the grasp"),
                                ("retreat", away, _u(rng, _FREE_SPEED), None, False, "away")], grasp)


def _hold_and_cut(scene: Scene, script: list[Motion], rng: np.random.Generator, robot: Robot
                  ) -> tuple[list[Motion], ArmPair]:
    """Both arms: the knife's use as :func:`_tool` draws it; the holding arm down through a via point onto the
    script's holding spot (jittered by 3 mm, pressed 1.5-3 mm), held until the knife is out, up and away."""
    from .arm_bimanual import clear_heights, hold_pose, time_two_arms
    from .bimanual import hand_motions

    second = scene.second_hand
    assert second is not None
    cut = _tool(scene, hand_motions(script, None), rng, robot)
    bread = next(o for o in scene.objects if o.piece is not None)
    spot = np.asarray(next(m.end for m in script if m.hand is not None and m.kind == "touch"), dtype=float)
    press, yaw = hold_pose(scene, bread, [float(v) for v in spot[:2] + rng.uniform(-0.003, 0.003, 2)], robot)
    press[2] += 0.002 - _u(rng, (0.0015, 0.003))
    yaw += _u(rng, (-0.05, 0.05))
    heights = clear_heights(cut, press, robot)
    over = np.array([press[0], press[1], heights[0] + _u(rng, (0.0, 0.02))])
    start = np.asarray(second.position, dtype=float)
    via = _via(start, over, rng, 0.04, 0.05)
    loose = press + np.array([0.0, 0.0, _u(rng, (0.005, 0.01))])
    up = np.array([press[0], press[1], max(heights[1], over[2] + 0.03) + _u(rng, (0.0, 0.03))])
    speeds = [_u(rng, _FREE_SPEED), _u(rng, _FREE_SPEED), _u(rng, _SLOW_SPEED), _u(rng, _SLOW_SPEED),
              _u(rng, _SLOW_SPEED) * 2]

    def hold(wait: float, seconds: float) -> list[Motion]:
        out = [Motion("approach", _t(start), _t(start), wait, yaw, note="wait for the other hand")] if wait > 1e-6 else []
        out += _chain(start, [("approach", via, speeds[0], None, False, "via point"),
                              ("approach", over, speeds[1], None, False, f"over {bread.id}"),
                              ("touch", press, speeds[2], bread.id, False, "")], yaw)
        out.append(Motion("move", _t(press), _t(press), max(0.3, seconds), yaw, bread.id, note=f"hold {bread.id} down"))
        out += _chain(press, [("release", loose, speeds[3], bread.id, False, "let go"),
                              ("retreat", up, speeds[4], None, False, "up")], yaw)
        return [replace(m, hand=second.id) for m in out]

    motions, first, other = time_two_arms(scene, cut, hold, robot)
    return motions, ArmPair(first, other)


def arm_demonstration(action: str, seed: int, robot: Robot = PANDA
                      ) -> tuple[Scene, list[Motion], ArmTrajectory | ArmPair]:
    """The seeded scene of ``action``, the arm's via-point segments that do it and the joint trajectory that runs them.

    The goal (push direction and distance, where the object is put down) is
    the scripted demonstration's; the path to it is drawn here (module doc).
    The trajectory is an :class:`~.arm_plan.ArmTrajectory`, for a bimanual action an
    :class:`~.arm_bimanual.ArmPair` (both have ``driver(scene)``).
    """
    if action not in ARM_ACTIONS:
        raise ValueError(f"the arm demonstrates {', '.join(ARM_ACTIONS)}; not {action!r}")
    scene, script = demonstration(action, seed)
    rng = np.random.default_rng([seed, list(INSTANTIATIONS).index(action), 3])
    if scene.second_hand is not None:
        motions, pair = _hold_and_cut(scene, script, rng, robot)
        return scene, motions, pair
    touch = next(m for m in script if m.kind == "touch")
    obj = scene.object(touch.object or "")
    pushed = [m for m in script if m.kind == "move" and not m.grasp]
    if obj.tool:
        motions = _tool(scene, script, rng, robot)
        mode = "tool"
    elif pushed:
        d = np.subtract(pushed[0].end, pushed[0].start)
        d[2] = 0.0
        motions = _push(scene, obj, d / np.linalg.norm(d), float(np.linalg.norm(d)), rng, robot)
        mode = "push"
    else:
        down = next(m for m in script if m.note == "put down")
        target = np.asarray(down.end) - (np.asarray(touch.end) - np.asarray(obj.position)) + np.array([0.0, 0.0, 0.003])
        motions = _carry(scene, obj, target, rng, robot)
        mode = "carry"
    traj, timed = arm_trajectory(scene, motions, hand_shape(INSTANTIATIONS[action], mode), robot)
    return scene, timed, traj
