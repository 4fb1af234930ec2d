"""Bimanual actions on the floating hands: one hand holds an object still while the other uses a tool on it.

*Hold and cut* (the seed's two-handed actions, e.g. Fig. 10's sandwich): the
scene's ``second_hand`` presses the loaf's first half down from above (flat,
2 mm into it, :data:`SUPPORT_PRESS`) before the knife touches it, keeps it
there while the blade passes through and is taken away, and then lets go; the
hand grasps and uses the knife as in :mod:`.tools`. The executed SEC has two
hand nodes. SPEC 2 calls a manipulation a single-hand primitive: the model's
role ``hand`` is the tool hand (its first touch is the knife), the other hand
plays the role ``support_hand``, and the object it holds must be the tool's
target.

The anchors of the support (``meta["spatial_anchors"]["support"]``) are the
holding hand's position at its touch in the held object's yaw frame (origin:
where a run records the object, for a loaf its first half) and its yaw
relative to the object's. The planner puts them on the new object and times
the holding hand from the tool hand's segments: it touches before the tool is
brought to the target, holds until the tool has been taken away, then
releases and retreats (both hands' segments run at the same time, each from
its own start; :class:`~sec_format.execution.motion.Motion` ``hand`` says
which hand a segment moves). On the Panda arms, one arm per hand:
:mod:`.arm_bimanual`.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .motion import Motion
from .motion_builders import TOUCH_SPEED, _duration, _t
from .scene import Scene, SceneObject

__all__ = ["support_hand", "support_motions", "plan_support", "support_pose", "SUPPORT_PRESS", "MARGIN",
           "hand_motions", "use_window", "wait_before_use", "hold_distance", "HANDS_GAP"]

#: how far (m) the holding hand presses into the top of what it holds
SUPPORT_PRESS = 0.002
_STANDOFF = 0.04
#: s between the holding hand's touch and the tool's arrival (and after the tool has left)
MARGIN = 0.2


def support_hand(sec: Any, hand: str, target: str | None) -> str | None:
    """The other hand of a SEC that touches ``target`` (what ``hand``'s tool works on), or None."""
    if target is None:
        return None
    for h in sec.hands:
        if h != hand and sec.has_row(h, target) and "T" in sec.row(h, target):
            return str(h)
    return None


def hand_motions(motions: Sequence[Motion], hand: str | None) -> list[Motion]:
    """The segments of one hand (``hand``: the second hand's id; None: the scene's hand)."""
    return [m for m in motions if m.hand == hand]


def support_motions(scene: Scene, held: SceneObject, point: np.ndarray, yaw: float, ready: float,
                    done: float) -> tuple[list[Motion], float]:
    """The second hand's segments that hold ``held`` down at ``point`` from time ``ready`` to ``done``.

    Returns the segments and how long the other hand must wait before ``ready`` (0 when the holding hand
    arrives in time).
    """
    hand = scene.second_hand
    assert hand is not None
    start = np.asarray(hand.position, dtype=float)
    press = np.asarray(point, dtype=float) - np.array([0.0, 0.0, SUPPORT_PRESS])
    above = press + np.array([0.0, 0.0, _STANDOFF])
    approach = _duration(start, above, hand.speed)
    touch = _duration(above, press, TOUCH_SPEED)
    wait = ready - MARGIN - approach - touch
    out = []
    if wait > 1e-3:
        out.append(Motion("approach", _t(start), _t(start), wait, yaw, note="wait for the other hand", hand=hand.id))
    late = max(0.0, -wait)
    arrived = max(wait, 0.0) + approach + touch
    out += [
        Motion("approach", _t(start), _t(above), approach, yaw, note=f"to above {held.id}", hand=hand.id),
        Motion("touch", _t(above), _t(press), touch, yaw, held.id, hand=hand.id),
        Motion("move", _t(press), _t(press), max(0.3, done + late + MARGIN - arrived), yaw, held.id,
               note=f"hold {held.id} down", hand=hand.id),
        Motion("release", _t(press), _t(above), _duration(press, above, TOUCH_SPEED), yaw, held.id, hand=hand.id),
        Motion("retreat", _t(above), _t(above + np.array([0.0, 0.0, 0.05])), 0.4, yaw, hand=hand.id),
    ]
    return out, late


def with_support(scene: Scene, motions: list[Motion], held: SceneObject, point: np.ndarray, yaw: float) -> list[Motion]:
    """The tool hand's ``motions`` and the second hand's, timed so that it holds ``held`` while the tool works.

    The holding hand is there before the tool is brought to the target (:func:`~.tools.tool_motions`'
    segments) and lets go after the tool has been taken away; the tool hand waits above the target when
    the holding hand cannot be there in time.
    """
    _, _, ready, done = use_window(motions)
    second, late = support_motions(scene, held, point, yaw, ready, done)
    return [*wait_before_use(motions, late), *second]


def use_window(motions: Sequence[Motion]) -> tuple[int, int, float, float]:
    """The tool hand's use: the segments that bring the tool to the target and take it away, and when the first
    starts and the second ends (s from the hand's start)."""
    notes = [m.note for m in motions]
    if "bring the tool to the target" not in notes or "take the tool away" not in notes:
        raise ValueError("the tool hand's segments do not bring a tool to its target and take it away")
    first, last = notes.index("bring the tool to the target"), notes.index("take the tool away")
    return first, last, sum(m.duration for m in motions[:first]), sum(m.duration for m in motions[:last + 1])


def wait_before_use(motions: list[Motion], late: float) -> list[Motion]:
    """The tool hand's segments with a wait of ``late`` seconds before the tool is brought to the target."""
    if late <= 0:
        return motions
    first = use_window(motions)[0]
    m = motions[first]
    return [*motions[:first], Motion("move", m.start, m.start, late, m.yaw, m.object, m.grasp,
                                     note="wait for the holding hand"), *motions[first:]]


def plan_support(scene: Scene, anchors: Mapping[str, Any], mapping: dict[str, str], motions: list[Motion],
                 fail: Callable[..., Exception]) -> tuple[list[Motion], dict[str, str]]:
    """Bind the model's support hand to the scene's second hand and add its segments (see the module doc)."""
    held, point, yaw, node = support_pose(scene, anchors, mapping, fail)
    assert scene.second_hand is not None
    return with_support(scene, motions, held, point, yaw), {**mapping, node: scene.second_hand.id}


def support_pose(scene: Scene, anchors: Mapping[str, Any], mapping: dict[str, str],
                 fail: Callable[..., Exception]) -> tuple[SceneObject, np.ndarray, float, str]:
    """What the second hand holds, where and at which yaw (from the learned support anchors), and the model's
    support hand node; ``fail(code, message)`` raises when the scene or the anchors cannot give them."""
    from .tools import _in_frame

    info = anchors.get("support")
    node = anchors["roles"]["support_hand"]
    if scene.second_hand is None:
        raise fail("plan-no-hand", f"the model holds {info['object'] if info else 'an object'} with a second hand "
                   f"({node}), but the scene has no second_hand", path=("second_hand",))
    if not info or info.get("position") is None:
        raise fail("plan-no-anchors", "the anchors give no holding pose of the second hand (learn with "
                   "`sec learn --anchors` from demonstrations that hold the object)")
    if info["object"] not in mapping:
        raise fail("plan-no-object", f"the object the second hand holds ({info['object']!r}) is bound to no object")
    held = scene.object(mapping[info["object"]])
    point = _in_frame(held, info["position"]["mean"])
    yaw = held.yaw + (float(info["yaw"]["mean"]) if info.get("yaw") else 0.0)
    return held, point, yaw, node


#: m between the two Franka Hands' boxes when one holds the loaf at :func:`hold_distance` from the cut: the plan's
#: check (:data:`~.arm_bimanual.ARM_CLEARANCE`, 1 cm) plus the demonstrations' jitter of the holding spot (3 mm)
#: and of its yaw (0.05 rad: 5 mm at the end of a hand 20 cm across)
HANDS_GAP = 0.02


def hold_distance() -> float:
    """How far (m) from a cut, along the loaf, the holding hand's centre is (the arms' and the demonstrations').

    From the Panda's geometry (:func:`~.robot.hand_box`, :func:`~.robot.wrist_radius`): the cutting hand's
    fingers close across the blade, so its hand, 20 cm across, lies along the loaf, half of it on each side of
    the cut; the holding hand lies across the loaf (4.4 cm along it), under its wrist (9 cm across), which the
    cutting hand passes under and over as the blade goes down and up; between the two :data:`HANDS_GAP`.
    """
    from .robot import hand_box, wrist_radius

    hx, hy, _ = hand_box()
    return hy + max(hx, wrist_radius()) + HANDS_GAP


def hold_and_cut_point(scene: Scene, held: SceneObject, along: float = 0.0, across: float = 0.0) -> np.ndarray:
    """Where the demonstrations' holding hand is when it touches: over the loaf's first half, at the end of it,
    :func:`hold_distance` out from the cut (``along``/``across`` shift it in the loaf's frame), its palm's
    bottom on the top (scene frame)."""
    assert scene.second_hand is not None
    c, s = math.cos(held.yaw), math.sin(held.yaw)
    x, y = -hold_distance() + along, across
    return np.array([held.position[0] + c * x - s * y, held.position[1] + s * x + c * y,
                     held.top + scene.second_hand.size[2] / 2])
