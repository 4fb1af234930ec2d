"""Tool use on the arm: the Panda's gripper holds a tool by friction and moves it through the tool's targets.

The floating palm grasps a tool from above with a weld (:mod:`.tools`); the
arm takes it between its fingers: the fingers come down open around the
tool's top (a blade on its edge, a spoon upright), close across it
(:data:`TOOL_GRIP` of its height between the finger pads) and hold it by the
gripper's friction only, so a tool that slips does so in the simulator too.
The use path is given in the *tool's* frame (its centre, learned in the
target's frame: :func:`sec_format.execution.anchors.spatial_anchors` writes
``tool`` per use key event): the task frame of the IK is the tool, whose
pose under the fingers-down TCP is a fixed offset straight down
(:func:`tool_offset`), so every tool target becomes the TCP target above it
(:func:`tcp_targets`). The hand turns the tool about the vertical only: the
blade's yaw is the hand's (the fingers close across the blade, along the
hand's y), taken mod a half turn, nearest the arm's natural yaw. After the
use the tool is carried back, put down where it stood and let go, so the
hand is free again (SPEC 2, rule 4), as with the palm.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from .arm_plan import GRIP_SECONDS, _fit_yaw, _natural_yaw
from .motion import Motion
from .motion_builders import LIFT_CLEARANCE, PUSH_SPEED, TOUCH_SPEED, _duration, _t
from .robot import PANDA, Robot
from .scene import Scene, SceneObject

__all__ = ["TOOL_GRIP", "ARM_TOOL_SPEED", "USE_SECONDS", "use_turn", "tool_offset", "tcp_targets", "tool_clearance", "arm_tool_motions"]

#: m of the tool's top held between the finger pads (the pads are 54 mm long)
TOOL_GRIP = 0.025
#: m/s the arm moves a tool along its use at most (a chop's learned stroke may be faster than the arm follows)
ARM_TOOL_SPEED = 0.25
_STANDOFF = 0.03       # m the open finger tips come down from above the tool's top
#: s a use segment lasts at least (the arm follows a short one less closely): stirring, and through a cut (the
#: blade passes an 8 mm gap 4 mm thick, so the arm may stray 2 mm across it at most)
USE_SECONDS = {"stir": 0.4, "cut": 0.8}


def tool_offset(tool: SceneObject, robot: Robot = PANDA, grip: float = TOOL_GRIP) -> float:
    """How far (m) the TCP is above the tool's centre when the fingers hold its top ``grip`` metres deep."""
    return tool.size[2] / 2 - grip + robot.tip_below_tcp


def tcp_targets(points: Sequence[np.ndarray], offset: float) -> list[np.ndarray]:
    """The TCP positions that put the tool's centre at ``points`` (the tool hangs ``offset`` below the TCP)."""
    return [np.asarray(p, dtype=float) + np.array([0.0, 0.0, offset]) for p in points]


def tool_clearance(scene: Scene, tool: SceneObject, offset: float) -> float:
    """The TCP height at which the held tool's bottom clears everything on the table by :data:`LIFT_CLEARANCE`."""
    tallest = max([o.top for o in scene.objects] + [0.0])
    return tallest + LIFT_CLEARANCE + tool.size[2] / 2 + offset


def use_turn(scene: Scene, tool: SceneObject, grasp_yaw: float, tool_yaw: float, where: Sequence[float] | np.ndarray,
             robot: Robot = PANDA) -> float:
    """The hand's yaw that turns ``tool`` (grasped at ``grasp_yaw``) to ``tool_yaw`` at ``where``.

    A blade or a stick is the same turned by half a turn, so of the two hand yaws that give it, the one nearer
    the arm's natural yaw there (the wrist's joint 7 kept off its limits; the smaller turn can drive it
    there, and the IK then swings the shoulder through its singularity).
    """
    return _fit_yaw(grasp_yaw + tool_yaw - tool.yaw, _natural_yaw(scene, [float(v) for v in where], robot))


def arm_tool_motions(scene: Scene, tool: SceneObject, path: Sequence[np.ndarray], tool_yaw: float,
                     speed: float = PUSH_SPEED, anchors: Sequence[int | None] = (), target: str | None = None,
                     robot: Robot = PANDA) -> list[Motion]:
    """The TCP segments that grasp ``tool``, move its centre through ``path`` turned to ``tool_yaw``, put it back.

    ``path`` are tool-centre positions (scene frame); ``speed`` the tool's
    speed along them; ``anchors`` the model key events the path points end at.
    The notes "bring the tool to the target" and "take the tool away" mark the
    use (as :func:`~sec_format.execution.tools.tool_motions` does).
    """
    offset = tool_offset(tool, robot)
    speed = min(speed, ARM_TOOL_SPEED)
    grasp_yaw = _fit_yaw(tool.yaw, _natural_yaw(scene, tool.position, robot))
    use_yaw = use_turn(scene, tool, grasp_yaw, tool_yaw, path[0], robot)
    centre = np.asarray(tool.position, dtype=float)
    touch = centre + np.array([0.0, 0.0, offset])
    high = tool_clearance(scene, tool, offset)
    start = np.asarray(scene.hand.position, dtype=float)
    above = touch + np.array([0.0, 0.0, TOOL_GRIP + _STANDOFF])
    above[2] = max(above[2], min(high, start[2]))
    lift = touch + np.array([0.0, 0.0, LIFT_CLEARANCE / 2])
    lift_hi = touch.copy()
    lift_hi[2] = max(high, lift[2])
    tcp = tcp_targets(path, offset)
    over = tcp[0].copy()
    over[2] = max(lift_hi[2], tcp[0][2] + LIFT_CLEARANCE)
    out_top = tcp[-1].copy()
    out_top[2] = over[2]
    back = lift_hi.copy()
    back[2] = over[2]
    # put down 2 mm into the table, as the palm does: a tool that slipped up in the fingers while it was used
    # (a spoon pressed on a bowl's bottom) still stands on the table when let go, the grasp gives where it did not
    place = touch - np.array([0.0, 0.0, 0.002])
    loose = place.copy()   # the fingers open where the tool stands (rising, they would lift a thin stick and drop it)
    up = loose + np.array([0.0, 0.0, 0.04])
    marks = list(anchors) + [None] * (len(path) - len(anchors))
    least = USE_SECONDS["cut" if target is not None and scene.object(target).piece is not None else "stir"]
    hs = scene.hand.speed
    out = [
        Motion("approach", _t(start), _t(above), _duration(start, above, hs), grasp_yaw, note="to above the tool, fingers open"),
        Motion("approach", _t(above), _t(touch), _duration(above, touch, TOUCH_SPEED * 2), grasp_yaw,
               note="down around the tool's top"),
        Motion("touch", _t(touch), _t(touch), GRIP_SECONDS, grasp_yaw, tool.id, note="close the fingers on the tool"),
        Motion("move", _t(touch), _t(lift), _duration(touch, lift, TOUCH_SPEED), grasp_yaw, tool.id, True,
               note="lift the tool"),
        Motion("move", _t(lift), _t(lift_hi), _duration(lift, lift_hi, PUSH_SPEED * 2), grasp_yaw, tool.id, True,
               note="lift to clearance height"),
        Motion("move", _t(lift_hi), _t(over), max(1.0, _duration(lift_hi, over, PUSH_SPEED * 2)), use_yaw, tool.id, True,
               note=f"carry the tool above {target or 'the target'}"),
        Motion("move", _t(over), _t(tcp[0]), _duration(over, tcp[0], TOUCH_SPEED * 2), use_yaw, tool.id, True, marks[0],
               note="bring the tool to the target"),
    ]
    prev = tcp[0]
    for p, k in zip(tcp[1:], marks[1:]):
        length = float(np.linalg.norm(p - prev))
        out.append(Motion("move", _t(prev), _t(p), _duration(prev, p, speed, least) if length > 1e-6 else 0.3, use_yaw,
                          tool.id, True, k, note="use" if length > 1e-6 else "hold"))
        prev = p
    out += [
        Motion("move", _t(prev), _t(out_top), _duration(prev, out_top, PUSH_SPEED * 2), use_yaw, tool.id, True,
               note="take the tool away"),
        Motion("move", _t(out_top), _t(back), max(1.0, _duration(out_top, back, PUSH_SPEED * 2)), grasp_yaw, tool.id,
               True, note="carry the tool back"),
        Motion("move", _t(back), _t(place), _duration(back, place, TOUCH_SPEED * 2), grasp_yaw, tool.id, True,
               note="put the tool down"),
        Motion("release", _t(place), _t(loose), GRIP_SECONDS, grasp_yaw, tool.id, note="open the fingers"),
        Motion("retreat", _t(loose), _t(up), _duration(loose, up, TOUCH_SPEED), grasp_yaw, note="up out of the grasp"),
    ]
    return out
