"""Hand motion sequences for the two ways a hand moves an object: pushing it and carrying it.

Both the planner (targets from the learned spatial anchors) and the scripted
demonstrations (targets chosen by hand) build their segments here, so a plan
and a demonstration of the same action move the hand the same way:

* :func:`push_motions`: approach behind the object at palm height, touch,
  push along the direction, release (back off), retreat upwards;
* :func:`carry_motions`: approach above the object, touch its top, lift
  (the hand holds it), carry at a clearance height, place, release, retreat.
"""

from __future__ import annotations

import math

import numpy as np

from .motion import Motion
from .scene import Scene, SceneObject

__all__ = ["push_motions", "carry_motions", "PUSH_SPEED", "TOUCH_SPEED"]

PUSH_SPEED = 0.08      # m/s while moving an object
TOUCH_SPEED = 0.05     # m/s into contact
LIFT_CLEARANCE = 0.04  # m above the highest thing the carried object passes
_STANDOFF = 0.04       # m between palm and object before the touch
_PRESS = 0.004         # m the touch goes past the surface, so that contact is sure


def _duration(a: np.ndarray, b: np.ndarray, speed: float, least: float = 0.15) -> float:
    return max(least, float(np.linalg.norm(b - a)) / speed)


def _t(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _safe_height(scene: Scene) -> float:
    return max([o.top for o in scene.objects] + [0.0]) + scene.hand.size[2] / 2 + LIFT_CLEARANCE + 0.04


def push_motions(scene: Scene, obj: SceneObject, direction: np.ndarray, distance: float,
                 anchors: tuple[int | None, int | None, int | None] = (None, None, None)) -> list[Motion]:
    """Push ``obj`` along the horizontal unit ``direction`` by ``distance`` metres.

    ``anchors`` are the model key events the touch, the push and the release
    end at (recorded in the segments).
    """
    d = np.array([direction[0], direction[1], 0.0])
    d /= np.linalg.norm(d)
    yaw = math.atan2(d[1], d[0])
    hand = scene.hand
    # at palm height over what the object stands on (the table, or a base it is pushed off)
    z = hand.size[2] / 2 + 0.004 + (obj.bottom + 0.002 if obj.bottom > 0.003 else 0.0)
    centre = np.asarray(obj.position, dtype=float)
    contact = centre - d * (obj.extent_along(d) + hand.size[0] / 2)
    contact[2] = z
    pre = contact - d * _STANDOFF
    start = np.asarray(hand.position, dtype=float)
    above = pre.copy()
    above[2] = max(start[2], _safe_height(scene))
    touch = contact + d * _PRESS
    end = touch + d * distance
    back = end - d * _STANDOFF
    up = back.copy()
    up[2] = above[2]
    speed = hand.speed
    return [
        Motion("approach", _t(start), _t(above), _duration(start, above, speed), yaw, note="to above the start of the push"),
        Motion("approach", _t(above), _t(pre), _duration(above, pre, speed), yaw, note="down behind the object"),
        Motion("touch", _t(pre), _t(touch), _duration(pre, touch, TOUCH_SPEED), yaw, obj.id, anchor=anchors[0]),
        Motion("move", _t(touch), _t(end), _duration(touch, end, PUSH_SPEED), yaw, obj.id, anchor=anchors[1],
               note="push"),
        Motion("release", _t(end), _t(back), _duration(end, back, TOUCH_SPEED), yaw, obj.id, anchor=anchors[2]),
        Motion("retreat", _t(back), _t(up), _duration(back, up, speed), yaw),
    ]


def carry_motions(scene: Scene, obj: SceneObject, target: np.ndarray, yaw: float = 0.0,
                  anchors: tuple[int | None, int | None, int | None, int | None] = (None, None, None, None),
                  ) -> list[Motion]:
    """Pick ``obj`` up by its top and put it down with its centre at ``target`` (pick and place).

    ``anchors``: the model key events the touch, the lift, the placing and the release end at.
    """
    hand = scene.hand
    hz = hand.size[2] / 2
    centre = np.asarray(obj.position, dtype=float)
    target = np.asarray(target, dtype=float)
    grip = np.array([0.0, 0.0, obj.top - centre[2] + hz - _PRESS])   # hand centre relative to the object's centre
    start = np.asarray(hand.position, dtype=float)
    high = _safe_height(scene) + obj.size[2]
    above = centre + grip
    above[2] = max(high, above[2] + _STANDOFF)
    touch = centre + grip
    lift = touch.copy()
    lift[2] = touch[2] + LIFT_CLEARANCE / 2
    carry_hi = target + grip
    carry_hi[2] = high
    lift_hi = touch.copy()
    lift_hi[2] = high
    place = target + grip - np.array([0.0, 0.0, 0.003])
    back = place + np.array([0.0, 0.0, _STANDOFF])
    up = back.copy()
    up[2] = high
    speed = hand.speed
    return [
        Motion("approach", _t(start), _t(above), _duration(start, above, speed), yaw, note="to above the object"),
        Motion("touch", _t(above), _t(touch), _duration(above, touch, TOUCH_SPEED * 2), yaw, obj.id, anchor=anchors[0]),
        Motion("move", _t(touch), _t(lift), _duration(touch, lift, TOUCH_SPEED), yaw, obj.id, True, anchors[1],
               "lift"),
        Motion("move", _t(lift), _t(lift_hi), _duration(lift, lift_hi, PUSH_SPEED * 2), yaw, obj.id, True,
               note="lift to clearance height"),
        Motion("move", _t(lift_hi), _t(carry_hi), _duration(lift_hi, carry_hi, PUSH_SPEED * 2), yaw, obj.id, True,
               note="carry"),
        Motion("move", _t(carry_hi), _t(place), _duration(carry_hi, place, TOUCH_SPEED * 2), yaw, obj.id, True,
               anchors[2], "put down"),
        Motion("release", _t(place), _t(back), _duration(place, back, TOUCH_SPEED), yaw, obj.id, anchor=anchors[3]),
        Motion("retreat", _t(back), _t(up), _duration(back, up, speed), yaw),
    ]
