"""Foxglove 3-D scene messages for scenes, plans and simulated runs.

``foxglove.SceneUpdate`` entities draw every body as cubes / cylinders in its
own frame (``frame_id`` = the body id), so the ``foxglove.FrameTransforms`` on
``/tf`` move them; the plan adds spheres at the segments' start and end points
S and E and a line strip of the hand's path. :func:`write_plan_mcap` writes a
plan as such a log, to play back in Foxglove before it is run.
"""

from __future__ import annotations

import math
import os
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from .scene import Scene, SceneObject, split_halves, yaw_quaternion
from ..converters import mcap_messages as mm

if TYPE_CHECKING:
    from .planning import Plan

__all__ = ["scene_entities", "arm_entities", "arm_poses", "write_plan_mcap", "MOTION_SCHEMA", "SCENE_UPDATE"]

MOTION_SCHEMA = "sec.Motion"
SCENE_UPDATE = "foxglove.SceneUpdate"
_NS = 1_000_000_000
_IDENTITY = {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}
_COLOURS = [(0.25, 0.55, 0.85), (0.9, 0.55, 0.2), (0.35, 0.7, 0.35), (0.7, 0.4, 0.75), (0.85, 0.3, 0.3)]


def _v(p: Sequence[float] | np.ndarray) -> dict[str, float]:
    return {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])}


def _colour(i: int, a: float = 1.0) -> dict[str, float]:
    r, g, b = _COLOURS[i % len(_COLOURS)]
    return {"r": r, "g": g, "b": b, "a": a}


def _pose(p: Sequence[float], q: dict[str, float] = _IDENTITY) -> dict[str, Any]:
    return {"position": _v(p), "orientation": q}


def _object_primitives(o: SceneObject, colour: dict[str, float]) -> dict[str, list[dict[str, Any]]]:
    hx, hy, hz = (s / 2 for s in o.size)
    if o.shape == "box":
        return {"cubes": [{"pose": _pose((0, 0, 0)), "size": _v(o.size), "color": colour}]}
    if o.shape == "cylinder":
        return {"cylinders": [{"pose": _pose((0, 0, 0)), "size": _v(o.size), "bottom_scale": 1.0, "top_scale": 1.0,
                               "color": colour}]}
    w = o.wall
    top, side = (hz - w / 2, -w / 2) if o.shape == "cover" else (-hz + w / 2, w / 2)   # a container: open on top
    plates = [((0, 0, top), (2 * hx, 2 * hy, w)),
              ((hx - w / 2, 0, side), (w, 2 * hy, 2 * hz - w)), ((-hx + w / 2, 0, side), (w, 2 * hy, 2 * hz - w)),
              ((0, hy - w / 2, side), (2 * hx - 2 * w, w, 2 * hz - w)),
              ((0, -hy + w / 2, side), (2 * hx - 2 * w, w, 2 * hz - w))]
    return {"cubes": [{"pose": _pose(p), "size": _v(s), "color": colour} for p, s in plates]}


def _entity(t_ns: int, frame: str, eid: str, label: str, **primitives: Any) -> dict[str, Any]:
    return {"timestamp": mm.ns_stamp(t_ns), "frame_id": frame, "id": eid, "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": True, "metadata": [{"key": "label", "value": label}], **primitives}


def _rotate(q: Sequence[float], v: Sequence[float]) -> np.ndarray:
    """``v`` rotated by the quaternion ``q`` (x y z w)."""
    x, y, z, w = q
    u = np.array([x, y, z])
    vv = np.asarray(v, dtype=float)
    return vv + 2 * np.cross(u, np.cross(u, vv) + w * vv)


def arm_entities(geometry: Sequence[tuple[str, str, tuple[float, ...], tuple[float, ...], tuple[float, ...],
                                          tuple[float, ...]]], t_ns: int) -> list[dict[str, Any]]:
    """The arm's links, hand and fingers (:func:`~.robot.arm_geometry`) as entities, one per body in its frame:
    boxes as cubes, cylinders as cylinders, capsules as a cylinder with a sphere at each end."""
    bodies: dict[str, dict[str, list[dict[str, Any]]]] = {}
    for body, kind, size, pos, quat, rgba in geometry:
        prims = bodies.setdefault(body, {"cubes": [], "cylinders": [], "spheres": []})
        colour = {"r": rgba[0], "g": rgba[1], "b": rgba[2], "a": rgba[3]}
        q = _quat_dict(quat)
        if kind == "box":
            prims["cubes"].append({"pose": _pose(pos, q), "size": _v([2 * v for v in size[:3]]), "color": colour})
        elif kind == "sphere":
            prims["spheres"].append({"pose": _pose(pos), "size": _v([2 * size[0]] * 3), "color": colour})
        else:
            r, half = size[0], size[1]
            prims["cylinders"].append({"pose": _pose(pos, q), "size": _v((2 * r, 2 * r, 2 * half)), "bottom_scale": 1.0,
                                       "top_scale": 1.0, "color": colour})
            if kind == "capsule":
                for sign in (-1.0, 1.0):
                    end = np.asarray(pos) + _rotate(quat, (0.0, 0.0, sign * half))
                    prims["spheres"].append({"pose": _pose(end), "size": _v([2 * r] * 3), "color": colour})
    return [_entity(t_ns, body, body, "hand", **{k: v for k, v in prims.items() if v}) for body, prims in bodies.items()]


def scene_entities(scene: Scene, t_ns: int, arm: Sequence[Any] | None = None) -> list[dict[str, Any]]:
    """The table, hand and objects as SceneUpdate entities, each in its body's frame.

    ``arm`` (:func:`~.robot.arm_geometry`): the arm's bodies instead of the floating palm.
    """
    tx, ty = scene.table_size
    out = [_entity(t_ns, scene.table_id, scene.table_id, scene.table_label or "table",
                   cubes=[{"pose": _pose((0, 0, 0)), "size": _v((tx, ty, 0.04)),
                           "color": {"r": 0.75, "g": 0.7, "b": 0.6, "a": 1.0}}])]
    if arm:
        out += arm_entities(arm, t_ns)
    else:
        out.append(_entity(t_ns, scene.hand.id, scene.hand.id, "hand",
                           cubes=[{"pose": _pose((0, 0, 0)), "size": _v(scene.hand.size),
                                   "color": {"r": 0.9, "g": 0.6, "b": 0.5, "a": 1.0}}]))
    for i, o in enumerate(scene.objects):
        if o.piece is not None:   # an object that can be cut: its two halves, each in its body's frame
            (_, half), _ = split_halves(o)
            size = (2 * half, o.size[1], o.size[2])
            for eid in (o.id, o.piece):
                out.append(_entity(t_ns, eid, eid, o.label or o.id,
                                   cubes=[{"pose": _pose((0, 0, 0)), "size": _v(size), "color": _colour(i)}]))
            continue
        out.append(_entity(t_ns, o.id, o.id, o.label or o.id, **_object_primitives(o, _colour(i))))
    return out


def _quat_dict(q: Sequence[float]) -> dict[str, float]:
    return {"x": float(q[0]), "y": float(q[1]), "z": float(q[2]), "w": float(q[3])}


def plan_samples(plan: "Plan", rate: float = 50.0) -> list[tuple[float, dict[str, tuple[np.ndarray, Sequence[float]]]]]:
    """Poses of the hand and objects along a plan (objects follow the hand while it moves them)."""
    scene = plan.scene
    poses: dict[str, tuple[np.ndarray, Sequence[float]]] = {
        o.id: (np.asarray(o.position, dtype=float), o.orientation) for o in scene.objects}
    for o in scene.objects:   # the halves of an object that can be cut, where a run records them
        if o.piece is not None:
            (first, _), (second, _) = split_halves(o)
            poses[o.id], poses[o.piece] = (first, o.orientation), (second, o.orientation)
    out = []
    t = 0.0
    hand = np.asarray(scene.hand.position, dtype=float)
    main = [m for m in plan.motions if m.hand is None]   # the second hand of a bimanual plan is not drawn
    for m in main:
        n = max(1, int(math.ceil(m.duration * rate)))
        s0, s1 = np.asarray(m.start, dtype=float), np.asarray(m.end, dtype=float)
        offset = poses[m.object][0] - s0 if m.kind == "move" and m.object is not None else None
        for k in range(n):
            s = k / n
            hand = s0 + (s1 - s0) * s
            if offset is not None and m.object is not None:
                poses[m.object] = (hand + offset, poses[m.object][1])
            out.append((t + m.duration * s, {scene.hand.id: (hand.copy(), yaw_quaternion(m.yaw)), **dict(poses)}))
        if offset is not None and m.object is not None:
            poses[m.object] = (s1 + offset, poses[m.object][1])
        t += m.duration
    out.append((t, {scene.hand.id: (np.asarray(main[-1].end), yaw_quaternion(main[-1].yaw)), **poses}))
    return out


def arm_poses(plan: "Plan", times: Sequence[float]) -> list[dict[str, tuple[np.ndarray, tuple[float, ...]]]]:
    """The arm's body poses (position, x y z w) at ``times`` along an arm plan's trajectory (forward kinematics;
    the fingers at the commanded width): the hand body under the scene's hand id, the others by their names."""
    import mujoco

    from .robot import PANDA, body_names, model_for
    from .timing import hermite

    from .robot import arm_view

    scene = plan.scene
    arms = [(plan.arm, arm_view(scene), "")]
    second = getattr(plan, "second_arm", None)
    if second is not None and scene.second_hand is not None:   # both arms, named as robot.two_arm_mjcf names them
        arms = [(plan.arm, arm_view(scene), f"{scene.hand.id}/"),
                (second, arm_view(scene, scene.second_hand.id), f"{scene.second_hand.id}/")]
    out: list[dict[str, tuple[np.ndarray, tuple[float, ...]]]] = [{} for _ in times]
    for a, view, prefix in arms:
        model = model_for(view, PANDA)
        data = mujoco.MjData(model)
        qadr = [model.jnt_qposadr[model.joint(n).id] for n in PANDA.joint_names]
        fingers = [model.jnt_qposadr[model.joint(n).id] for n in ("finger_joint1", "finger_joint2")]
        bodies = sorted(body_names(PANDA, view))
        ids = [model.body(b).id for b in bodies]
        names = [b if b == view.hand.id else prefix + b for b in bodies]
        for k, t in enumerate(times):
            q, _ = hermite(a.times, a.positions, a.velocities, a.accelerations, float(t))
            data.qpos[qadr] = q
            width = next((g["width"] for g in reversed(a.gripper) if g["time"] <= t + 1e-9), 0.0)
            data.qpos[fingers] = width / 2
            mujoco.mj_kinematics(model, data)
            out[k].update({n: (data.xpos[i].copy(), (float(data.xquat[i][1]), float(data.xquat[i][2]),
                                                     float(data.xquat[i][3]), float(data.xquat[i][0])))
                           for n, i in zip(names, ids)})
    return out


def write_plan_mcap(plan: "Plan", path: str | os.PathLike[str]) -> None:
    """The plan as an MCAP log: /tf (hand and objects along the plan), /scene, /plan (S, E, path), /motions.

    An arm plan also has ``/joint_trajectory`` (ROS 2 ``trajectory_msgs/msg/JointTrajectory``, :mod:`.ros2_trajectory`);
    a bimanual arm plan one per arm, on ``/HAND/joint_trajectory`` (the scene's hand ids: ``/hand/joint_trajectory``,
    ``/hand2/joint_trajectory``), and draws both arms.
    """
    import json

    from ..core.document import atomic_file
    from ..converters.mcap_streams import LogWriter

    scene = plan.scene
    with atomic_file(path) as fh, LogWriter(fh) as w:
        tf = w.channel("/tf", mm.FRAME_TRANSFORMS)
        scene_ch = w.channel("/scene", SCENE_UPDATE)
        plan_ch = w.channel("/plan", SCENE_UPDATE)
        motion_ch = w.channel("/motions", MOTION_SCHEMA)
        w.metadata("sec.plan", {"plan": json.dumps(plan.to_dict())})
        second = getattr(plan, "second_arm", None)
        if plan.arm is not None:   # what a ROS 2 controller gets: trajectory_msgs/msg/JointTrajectory
            from .ros2_trajectory import arm_topic, write_joint_trajectory

            write_joint_trajectory(w, plan.arm, topic=arm_topic(scene.hand.id) if second is not None else None)
            if second is not None and scene.second_hand is not None:
                write_joint_trajectory(w, second, topic=arm_topic(scene.second_hand.id))
        geometry = None
        if plan.arm is not None:   # the arm's links, hand and fingers, moved by forward kinematics
            from .robot import arm_geometry, two_arm_geometry

            geometry = two_arm_geometry(scene) if second is not None else arm_geometry(scene)
        w.write(scene_ch, 0, {"deletions": [], "entities": scene_entities(scene, 0, geometry)})
        points = [plan.motions[0].start] + [m.end for m in plan.motions]
        spheres = []
        for i, m in enumerate(plan.motions):
            for p, a in ((m.start, 0.5), (m.end, 1.0)):
                spheres.append({"pose": _pose(p), "size": _v((0.012, 0.012, 0.012)), "color": _colour(i, a)})
        texts = [{"pose": _pose(np.asarray(m.end) + np.array([0, 0, 0.02])), "billboard": True, "font_size": 12.0,
                  "scale_invariant": True, "color": {"r": 1, "g": 1, "b": 1, "a": 1}, "text": f"{i} {m.kind}"}
                 for i, m in enumerate(plan.motions)]
        w.write(plan_ch, 0, {"deletions": [], "entities": [_entity(
            0, "world", "plan", "plan", spheres=spheres, texts=texts,
            lines=[{"type": 0, "pose": _pose((0, 0, 0)), "thickness": 0.004, "scale_invariant": False,
                    "points": [_v(p) for p in points], "color": {"r": 1.0, "g": 0.85, "b": 0.2, "a": 1.0}}])]})
        t = 0.0
        for i, m in enumerate(plan.motions):
            t_ns = round(t * _NS)
            w.write(motion_ch, t_ns, {"timestamp": mm.ns_stamp(t_ns), "index": i, **m.to_dict()})
            t += m.duration
        samples = plan_samples(plan)
        links = arm_poses(plan, [t for t, _ in samples]) if plan.arm is not None else [{} for _ in samples]
        for (t, poses), arm_now in zip(samples, links):
            poses = {**poses, **arm_now}   # an arm plan: the hand's frame is the arm's hand body, not the TCP
            t_ns = round(t * _NS)
            stamp = mm.ns_stamp(t_ns)
            transforms = [{"timestamp": stamp, "parent_frame_id": "world", "child_frame_id": body,
                           "translation": _v(p), "rotation": _quat_dict(q)} for body, (p, q) in poses.items()]
            transforms.append({"timestamp": stamp, "parent_frame_id": "world", "child_frame_id": scene.table_id,
                               "translation": _v((0, 0, -0.02)), "rotation": dict(_IDENTITY)})
            w.write(tf, t_ns, {"transforms": transforms})
