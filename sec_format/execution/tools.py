"""Tool use (the paper's grasp goal 1): the hand grasps a tool and the hand-tool complex acts on an object.

A *tool* is a scene object marked ``"tool": true`` (its SEC node has the role
``tool``): a knife or cleaver (a blade standing on its edge, grasped by its
top) or a spoon (a stick standing upright). :func:`tool_motions` builds the
segments: approach the tool, touch its top, lift it (held), carry it above the
target turned as the use needs, move it through the *use path* (hand
positions; the blade down through an object that can be cut, the spoon round
the bottom of a container), lift it out, carry it back, put it down where it
stood, release and retreat, so that the hand is free again (SPEC 2, rule 4).

:func:`plan_tool` plans a model whose primary object is a tool (anchor mode
``tool``): the tool and its target bind by their learned labels, a node the
model makes appear binds to the target's ``piece`` (the half a cut makes a
node), and the use path is the learned one (``meta["spatial_anchors"]["tool"]``:
the hand's position at each key event of the tool's contact with the target,
in the target's frame, and the tool's yaw relative to the target), put on the
new target. The blade goes :data:`OVERCUT` past the learned anchor of the cut
(so that it surely passes through); a stirring tool circles the container's
centre at the learned distance of its touch from the centre, pressed
:data:`STIR_PRESS` below the learned touch (the circle is the continuous phase:
no key event records it, so its number of turns is the demonstrations' two).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from .motion import Motion
from .motion_builders import LIFT_CLEARANCE, TOUCH_SPEED, PUSH_SPEED, _duration, _safe_height, _t
from .scene import Scene, SceneObject, rotation_matrix, split_halves

__all__ = ["tool_motions", "tool_target", "plan_tool", "palm_offset", "use_yaw", "OVERCUT", "STIR_PRESS", "ARM_STIR_PRESS", "stir_circle"]

#: how far (m) the cut goes below the learned anchor of the split, so that the blade surely passes through
OVERCUT = 0.005
#: how far (m) a stirring tool presses below the learned touch of the container's bottom (it stays in contact)
STIR_PRESS = 0.004
#: how far (m) the arm presses a stirring tool below the learned touch: less than the palm, as the fingers hold it
#: by friction (pressed harder, the spoon slides up and turns in them, and falls over when it is put back)
ARM_STIR_PRESS = 0.002
_PRESS = 0.004
_STANDOFF = 0.04


def _wrap_pi(a: float) -> float:
    """An angle modulo pi, in [-pi/2, pi/2) (a blade or a stick looks the same turned by half a turn)."""
    return (a + math.pi / 2) % math.pi - math.pi / 2


def use_yaw(tool: SceneObject, wanted: float) -> float:
    """The hand's yaw that turns ``tool`` to ``wanted`` (mod pi) by the smaller rotation from how it was grasped.

    The hand grasps a tool with its palm across the blade (hand yaw = tool yaw + pi/2).
    """
    return tool.yaw + math.pi / 2 + _wrap_pi(wanted - tool.yaw)


def tool_motions(scene: Scene, tool: SceneObject, path: Sequence[np.ndarray], yaw: float, speed: float = PUSH_SPEED,
                 anchors: Sequence[int | None] = (), target: str | None = None) -> list[Motion]:
    """Grasp ``tool``, move the hand through ``path`` turned to ``yaw``, and put the tool back (see the module doc).

    ``speed`` is the hand's speed along the path (a chop is fast); ``anchors``
    the model key events the path points end at (one per point, or empty).
    """
    hand = scene.hand
    hz = hand.size[2] / 2
    centre = np.asarray(tool.position, dtype=float)
    grip = np.array([0.0, 0.0, tool.top - centre[2] + hz - _PRESS])
    grasp_yaw = tool.yaw + math.pi / 2
    start = np.asarray(hand.position, dtype=float)
    high = _safe_height(scene) + tool.size[2]
    touch = centre + grip
    above = touch.copy()
    above[2] = max(high, touch[2] + _STANDOFF)
    lift = touch.copy()
    lift[2] = high
    first = np.asarray(path[0], dtype=float)
    over = first.copy()
    over[2] = max(high, first[2] + LIFT_CLEARANCE)
    last = np.asarray(path[-1], dtype=float)
    out_top = last.copy()
    out_top[2] = over[2]
    place = touch - np.array([0.0, 0.0, 0.002])
    back = place + np.array([0.0, 0.0, _STANDOFF])
    up = back.copy()
    up[2] = high
    marks = list(anchors) + [None] * (len(path) - len(anchors))
    out = [
        Motion("approach", _t(start), _t(above), _duration(start, above, hand.speed), grasp_yaw, note="to above the tool"),
        Motion("touch", _t(above), _t(touch), _duration(above, touch, TOUCH_SPEED * 2), grasp_yaw, tool.id),
        Motion("move", _t(touch), _t(lift), _duration(touch, lift, PUSH_SPEED * 2), grasp_yaw, tool.id, True,
               note="lift the tool"),
        Motion("move", _t(lift), _t(over), max(1.0, _duration(lift, over, PUSH_SPEED * 2)), yaw, tool.id, True,
               note=f"carry the tool above {target or 'the target'}"),
        Motion("move", _t(over), _t(first), _duration(over, first, TOUCH_SPEED * 2), yaw, tool.id, True, marks[0],
               note="bring the tool to the target"),
    ]
    prev = first
    for p, k in zip(path[1:], marks[1:]):
        p = np.asarray(p, dtype=float)
        length = float(np.linalg.norm(p - prev))
        out.append(Motion("move", _t(prev), _t(p), _duration(prev, p, speed, 0.05) if length > 1e-6 else 0.3, yaw,
                          tool.id, True, k, note="use" if length > 1e-6 else "hold"))
        prev = p
    out += [
        Motion("move", _t(prev), _t(out_top), _duration(prev, out_top, PUSH_SPEED * 2), yaw, tool.id, True,
               note="take the tool away"),
        Motion("move", _t(out_top), _t(up), max(1.0, _duration(out_top, up, PUSH_SPEED * 2)), grasp_yaw, tool.id, True,
               note="carry the tool back"),
        Motion("move", _t(up), _t(place), _duration(up, place, TOUCH_SPEED * 2), grasp_yaw, tool.id, True,
               note="put the tool down"),
        Motion("release", _t(place), _t(back), _duration(place, back, TOUCH_SPEED), grasp_yaw, tool.id),
        Motion("retreat", _t(back), _t(back + np.array([0.0, 0.0, 0.05])), 0.4, grasp_yaw),
    ]
    return out


def stir_circle(container: SceneObject, depth: float, turns: int = 2, points: int = 8,
                phase: float = 0.0, radius: float | None = None) -> list[np.ndarray]:
    """Hand positions round a circle about ``container``'s centre at height ``depth``, starting at angle ``phase``.

    ``radius`` defaults to a third of the cavity's half width (the demonstrations); the planner gives the learned one.
    """
    r = (min(container.size[:2]) / 2 - container.wall) / 3 if radius is None else radius
    c = np.asarray(container.position, dtype=float)
    return [np.array([c[0] + r * math.cos(phase + 2 * math.pi * i / points),
                      c[1] + r * math.sin(phase + 2 * math.pi * i / points), depth])
            for i in range(turns * points + 1)]


def tool_target(sec: Any, tool: str) -> str | None:
    """The object a tool works on in a SEC: the first node (not a hand or the background) its row turns N->T with."""
    best: tuple[int, str] | None = None
    skip = {n.id for n in sec.nodes if n.role in ("hand", "background")} | {tool}
    for r in sec.rows:
        if tool not in r.pair:
            continue
        other = r.pair[1] if r.pair[0] == tool else r.pair[0]
        if other in skip:
            continue
        k = next((k for k in range(1, len(r.relations)) if r.relations[k - 1] == "N" and r.relations[k] == "T"), None)
        if k is not None and (best is None or (k, other) < best):
            best = (k, other)
    return None if best is None else best[1]


def _in_frame(obj: SceneObject, local: Sequence[float]) -> np.ndarray:
    """A point given in ``obj``'s yaw frame, in the scene frame: the origin is where a run records ``obj``, its
    centre (for an object that can be cut, the centre of its first half, :func:`~.scene.split_halves`)."""
    yaw = obj.yaw
    c, s = math.cos(yaw), math.sin(yaw)
    x, y, z = local
    origin = split_halves(obj)[0][0] if obj.piece is not None else np.asarray(obj.position, dtype=float)
    return origin + np.array([c * x - s * y, s * x + c * y, z])


def palm_offset(scene: Scene, tool: SceneObject) -> float:
    """How far (m) the floating palm's centre is above a tool's centre when it holds it (:func:`tool_motions`)."""
    return tool.size[2] / 2 + scene.hand.size[2] / 2 - _PRESS


def plan_tool(model: Any, scene: Scene, anchors: Mapping[str, Any], mapping: dict[str, str],
              fail: Any, hand: str = "floating") -> tuple[list[Motion], dict[str, str], SceneObject, SceneObject]:
    """The segments of a tool model in ``scene``: (motions, bindings, tool, target); ``fail(code, message)`` raises.

    ``mapping`` binds the hand, the table, the tool (primary) and its target
    (secondary); the nodes the model makes appear bind to the target's ``piece``.
    The use path is planned for the tool's centre; ``hand="arm"`` gives the
    gripper's segments (:func:`~sec_format.execution.arm_tools.arm_tool_motions`)
    along the learned ``tool`` points, else the palm's along its learned ``hand`` points.
    """
    info = anchors.get("tool")
    if not info or not info.get("path"):
        raise fail("plan-no-anchors", "the anchors give no use path of the tool (learn with `sec learn --anchors` "
                   "from demonstrations that use it)")
    roles = anchors["roles"]
    tool = scene.object(mapping[roles["primary"]])
    if not tool.tool:
        raise fail("plan-precondition", f"precondition: {tool.id} plays the model's tool {roles['primary']}, but the "
                   "scene does not mark it as a tool (\"tool\": true)")
    node = info["target"]
    if node not in mapping:   # the target is the anchors' secondary role, bound by its learned labels
        raise fail("plan-no-object", f"the model's target {node!r} is bound to no object of the scene")
    target = scene.object(mapping[node])
    out = {**mapping, node: target.id}
    for piece in info.get("pieces", []):
        if target.piece is None:
            raise fail("plan-precondition", f"precondition: the model cuts {node} into a new piece {piece!r}, but "
                       f"{target.id} cannot be cut (the scene gives it no \"piece\")")
        out[piece] = target.piece
    grip = palm_offset(scene, tool)
    # the tool's centre along the use: for the arm the learned tool points (anchors of older models have the
    # palm's hand points only: less the palm's grip); the palm plans its learned hand points less its grip, as
    # the weld held the tool when it was learned
    path = [_in_frame(target, p["tool"]["mean"]) if hand == "arm" and "tool" in p
            else _in_frame(target, p["hand"]["mean"]) - np.array([0.0, 0.0, grip]) for p in info["path"]]
    events = [p["event"] for p in info["path"]]
    if info.get("pieces"):   # the cut: past the learned anchor of the split, the blade clear of the table
        deepest = next((i for i, k in enumerate(events) if k in info.get("appear", [])), int(np.argmin([p[2] for p in path])))
        lowest = min(float(p[2]) for p in path[deepest:]) - OVERCUT
        floor = tool.size[2] / 2 + 0.006   # the blade 6 mm over the table
        path[deepest] = np.array([path[deepest][0], path[deepest][1], max(lowest, floor)])
        if hand == "arm" and target.piece is not None:
            # the arm does not follow a path to the millimetre as the mocap palm does, and its demonstrations
            # record where the blade went, not where it was sent: the learned path is moved along the loaf's x
            # so that the blade passes its cut plane (x = 0, in the middle of the 8 mm gap) at the split
            axis = np.array([math.cos(target.yaw), math.sin(target.yaw), 0.0])
            off = float((np.asarray(target.position) - path[deepest]) @ axis)
            path = [p + off * axis for p in path]
    if target.shape == "container" and len(path) >= 2 and info.get("radius"):
        # stirring: round the container's centre at the learned radius from where the tool touched (the circle
        # itself is no key event: it is the continuous phase), pressed STIR_PRESS below the learned touch
        depth = float(path[0][2]) - (STIR_PRESS if hand != "arm" else ARM_STIR_PRESS)
        d = path[0][:2] - np.asarray(target.position[:2])
        phase = math.atan2(float(d[1]), float(d[0]))
        circle = stir_circle(target, depth, phase=phase, radius=float(info["radius"]))
        path = [np.array([circle[0][0], circle[0][1], path[0][2]]), *circle,
                np.array([circle[-1][0], circle[-1][1], path[-1][2]])]
    wanted = target.yaw + float(info["yaw"]["mean"])
    speed = float(np.clip(info.get("speed") or PUSH_SPEED, 0.02, 1.0))
    marks: list[int | None] = list(events) if len(path) == len(events) else [events[0]] + [None] * (len(path) - 2) + [events[-1]]
    if hand == "arm":
        from .arm_tools import arm_tool_motions

        return arm_tool_motions(scene, tool, path, wanted, speed, marks, target.id), out, tool, target
    palm = [p + np.array([0.0, 0.0, grip]) for p in path]
    return tool_motions(scene, tool, palm, use_yaw(tool, wanted), speed, marks, target.id), out, tool, target


def use_path_in_frame(target_pose: tuple[np.ndarray, float], hand: np.ndarray) -> np.ndarray:
    """A hand position in a target's yaw frame (the inverse of placing a learned point on a new target)."""
    (centre, yaw) = target_pose
    r = rotation_matrix((0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)))
    return r.T @ (np.asarray(hand, dtype=float) - np.asarray(centre, dtype=float))
