"""Plans for the arm: the planner's Cartesian segments as a joint trajectory with gripper commands.

:func:`arm_motions` builds the segments for the arm's gripper from the same
targets the floating palm gets (:mod:`.planning`): a push (hand shape
``flat`` in the ontology) with the closed fingers' outer face (the hand's x
along the push; onto another object, push from x to y, no faster than
:data:`CROSSING_SPEED`), a pick and place (hand shape ``grasp``) from the sides: the
open fingers come down around the object, close with the gripper's force
(:data:`~sec_format.execution.robot.PANDA` ``grasp_force``), carry it by
friction, put it down and open. :func:`arm_trajectory` samples every segment
along its straight line with a minimum-jerk profile, solves the IK at each
sample (:mod:`.ik`, warm-started along the path) and times the joint path
within the joint limits (:mod:`.timing`). The result, an
:class:`ArmTrajectory`, is what ``plan.json``'s ``arm`` section holds and
what the simulator executes through the actuators (:class:`ArmDriver`): no
other motion source. :func:`trajectory_errors` says where a trajectory
breaks the robot's limits or the plan's bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

import numpy as np

from ..core.errors import Diagnostic, Location, SecError, Severity
from .motion import Motion
from .motion_builders import LIFT_CLEARANCE, PUSH_SPEED, TOUCH_SPEED, _duration, _t, push_motions
from .robot import PANDA, Robot, arm_bodies, base_pose
from .scene import Scene, SceneObject

__all__ = ["ArmPlanError", "ArmTrajectory", "arm_motions", "arm_trajectory", "trajectory_errors", "ArmDriver", "hand_shape",
           "HANDS", "GRIP_SECONDS", "CARTESIAN_STEP", "ARM_MODES", "ARM_NOT_YET", "arm_unsupported", "CROSSING_SPEED"]

#: the hands a plan can be made for
HANDS = ("arm", "floating")
#: the plan modes (the anchors' ``mode``) the arm performs: pushes, picks and places, and tool use with one gripper
ARM_MODES = ("push", "pick-and-place", "tool")
#: instantiations of those modes the arm does not perform yet (PutInside was one until the fingers opened only as
#: wide as letting go needs inside a container: :func:`_release_widths`)
ARM_NOT_YET: tuple[str, ...] = ()
#: s the gripper is given to close or open (a dwell segment)
GRIP_SECONDS = 0.6
#: s between IK samples along a segment
CARTESIAN_STEP = 0.1
_TIP_CLEARANCE = 0.008     # m between the finger tips and the table while pushing
_GRASP_MARGIN = 0.01       # m the open fingers leave on each side of a grasped object (the 6 cm cup: 8 cm open)
#: m the fingers open each side of an object they let go of inside a container (enough to let go; the fingers
#: keep more than the contact tolerance off the walls wherever the object stands in the cavity)
_RELEASE_MARGIN = 0.004
_HELD_EVERY = 10            # control steps (2 ms each) between two looks at what the fingers hold (a payload)
_RELEASE_LIFT = 0.012      # m the hand rises while the fingers open (it leaves the object upwards, as a palm does)
#: m/s (mean over the segment) the closed fingers push an object across onto another one at most (push from x to
#: y). Friction closes a loop there: the fingers (friction 1) hold the cube down on slab y with up to their push
#: force, and the cube's friction on y (up to 1) passes the push on to y, so the force the open-loop push can
#: lock in, mu W / (1 - mu), is many times the 4 cm cube's weight W; at the planner's 0.08 m/s the stiff
#: position-servoed fingers rattle against the light cube (the contact force 0-14 N at about 40 Hz) and ratchet
#: it up to 7-14 N, more than y's friction on the table holds (5-6 N for seed 2019's 0.31 kg slab), and y slid
#: 5-23 mm away from x (9 of the 100 bench scenes 2000-2099). At 0.015 m/s the push is quasi-static: 3-6 N, y
#: moves under 3.2 mm there (0.025 m/s still failed 4 of those 9, 0.02 passed them with y up to 4.8 mm).
CROSSING_SPEED = 0.015


class ArmPlanError(SecError, ValueError):
    """A segment the arm cannot perform: a target out of its reach, a trajectory out of its joint limits."""


def arm_unsupported(anchors: Mapping[str, Any]) -> str | None:
    """Why the arm cannot perform a model with these spatial anchors yet (None: it can): PutInside. A bimanual
    model runs on two arms (:mod:`.arm_bimanual`)."""
    what = anchors.get("instantiation") or anchors.get("mode")
    if anchors.get("mode") not in ARM_MODES:
        return f"the arm does not do {anchors.get('mode')} actions ({what}) yet"
    if anchors.get("instantiation") in ARM_NOT_YET:
        return f"the arm does not do {what} yet"
    return None


def hand_shape(instantiation: str | None, mode: str) -> str:
    """The ontology's hand shape for the instantiation (``flat`` pushes, ``grasp`` picks), else from the mode."""
    if instantiation:
        from ..ontology.access import instantiation as lookup

        try:
            shapes = lookup(instantiation).hand_shapes
        except (KeyError, ValueError):
            shapes = ()
        for s in ("grasp", "flat"):
            if s in shapes:
                return s
    return "flat" if mode == "push" else "grasp"


def _arm_hand(scene: Scene, robot: Robot) -> Scene:
    """The scene with the hand's box as the closed fingers (the planner's palm geometry for a push)."""
    bx, by, _ = robot.finger_block
    z = robot.tip_below_tcp + _TIP_CLEARANCE - 0.004   # push_motions puts the palm centre at size/2 + 4 mm
    return replace(scene, hand=replace(scene.hand, size=(bx, by, 2 * z)))


def _grasp_yaw(obj: SceneObject, robot: Robot, natural: float) -> float:
    """The hand's yaw for a side grasp of ``obj``: fingers across a pair of faces narrow enough, nearest ``natural``."""
    options = []
    for k in range(4):
        yaw = obj.yaw + k * math.pi / 2
        across = obj.size[1] if k % 2 == 0 else obj.size[0]   # the fingers close along the hand's y
        if across + 2 * _GRASP_MARGIN <= robot.max_width:
            options.append(yaw)
    if not options:
        return math.nan
    return min(options, key=lambda y: abs((y - natural + math.pi) % (2 * math.pi) - math.pi))


def _natural_yaw(scene: Scene, point: Sequence[float], robot: Robot) -> float:
    """The hand's yaw the arm reaches ``point`` with, joints near home: the azimuth from the base."""
    (bx, by, _), _ = base_pose(scene, robot)
    return math.atan2(point[1] - by, point[0] - bx)


def _fit_yaw(yaw: float, natural: float) -> float:
    """``yaw`` or ``yaw + pi`` (the hand is symmetric), whichever is nearer ``natural``."""
    return min((yaw, yaw + math.pi), key=lambda y: abs((y - natural + math.pi) % (2 * math.pi) - math.pi))


def arm_motions(scene: Scene, obj: SceneObject, mode: str, shape: str, robot: Robot = PANDA, *,
                direction: np.ndarray | None = None, distance: float = 0.0, target: np.ndarray | None = None,
                anchors: tuple[int | None, ...] = (), onto: SceneObject | None = None) -> list[Motion]:
    """The gripper's segments for a push (``direction``, ``distance``; ``onto``: the object it pushes ``obj``
    across onto, at :data:`CROSSING_SPEED`) or a pick and place (``target``)."""
    if mode == "push":
        assert direction is not None
        motions = push_motions(_arm_hand(scene, robot), obj, direction, distance, anchors[:3])  # type: ignore[arg-type]
        if onto is not None:   # the push itself (the move segment) quasi-static
            motions = [replace(m, duration=max(m.duration, _duration(np.asarray(m.start), np.asarray(m.end),
                                                                     CROSSING_SPEED))) if m.kind == "move" else m
                       for m in motions]
        natural = _natural_yaw(scene, obj.position, robot)
        return [replace(m, yaw=_fit_yaw(m.yaw, natural)) for m in motions]
    assert target is not None
    return _grasp_motions(scene, obj, np.asarray(target, dtype=float), robot, anchors)


def _grasp_motions(scene: Scene, obj: SceneObject, target: np.ndarray, robot: Robot,
                   anchors: tuple[int | None, ...]) -> list[Motion]:
    """Pick ``obj`` from the sides and put it down with its centre at ``target`` (fingers open, close, open)."""
    a = tuple(anchors) + (None,) * (4 - len(anchors))
    yaw = _grasp_yaw(obj, robot, _natural_yaw(scene, obj.position, robot))
    centre = np.asarray(obj.position, dtype=float)
    support = obj.bottom
    grip_z = max(centre[2], support + robot.tip_below_tcp + 0.004) - centre[2]   # TCP height over the centre
    grip = np.array([0.0, 0.0, grip_z])
    tallest = max([o.top for o in scene.objects] + [0.0])
    # carried: the object's bottom clears the tallest thing; free: the open finger tips clear it
    high = max(tallest + LIFT_CLEARANCE + obj.size[2] / 2 + grip_z, tallest + LIFT_CLEARANCE + robot.tip_below_tcp + 0.03)
    start = np.asarray(scene.hand.position, dtype=float)
    above = centre + grip
    above[2] = max(high, start[2] if start[2] < 0.6 else high)
    touch = centre + grip
    lift = touch + np.array([0.0, 0.0, LIFT_CLEARANCE / 2])
    lift_hi = touch.copy()
    lift_hi[2] = high
    carry_hi = target + grip
    carry_hi[2] = high
    # put down to 2.5 mm above the support (touching within the contact tolerance): the object settles when
    # the fingers open, and the hand never goes down after the object has touched
    place = target + grip + np.array([0.0, 0.0, 0.0025])
    loose = place + np.array([0.0, 0.0, _RELEASE_LIFT])   # the fingers open while the hand rises a little
    up = place + np.array([0.0, 0.0, 0.04])
    top = up.copy()
    top[2] = high
    speed = scene.hand.speed
    return [
        Motion("approach", _t(start), _t(above), _duration(start, above, speed), yaw, note="to above the object, fingers open"),
        Motion("approach", _t(above), _t(touch), _duration(above, touch, TOUCH_SPEED * 2), yaw,
               note="down around the object"),
        Motion("touch", _t(touch), _t(touch), GRIP_SECONDS, yaw, obj.id, anchor=a[0], note="close the fingers"),
        Motion("move", _t(touch), _t(lift), _duration(touch, lift, TOUCH_SPEED), yaw, obj.id, True, a[1], "lift"),
        Motion("move", _t(lift), _t(lift_hi), _duration(lift, lift_hi, PUSH_SPEED * 2), yaw, obj.id, True,
               note="lift to clearance height"),
        Motion("move", _t(lift_hi), _t(carry_hi), _duration(lift_hi, carry_hi, PUSH_SPEED * 2), yaw, obj.id, True,
               note="carry"),
        Motion("move", _t(carry_hi), _t(place), _duration(carry_hi, place, TOUCH_SPEED * 2), yaw, obj.id, True,
               a[2], "put down"),
        Motion("release", _t(place), _t(loose), GRIP_SECONDS, yaw, obj.id, anchor=a[3],
               note="open the fingers, rising"),
        Motion("retreat", _t(loose), _t(up), _duration(loose, up, TOUCH_SPEED), yaw, note="up out of the grasp"),
        Motion("retreat", _t(up), _t(top), _duration(up, top, speed), yaw),
    ]


@dataclass(frozen=True)
class ArmTrajectory:
    """A joint trajectory with gripper commands: what ``plan.json``'s ``arm`` section holds."""

    robot: str
    joint_names: tuple[str, ...]
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    gripper: tuple[Mapping[str, float], ...]       # {time, width, max_force}
    parts: tuple[Mapping[str, Any], ...]           # {segment, kind, anchor, start, end}
    base: tuple[tuple[float, float, float], float]
    hand_shape: str = "flat"
    hand: str | None = None   # the scene hand whose arm runs it (bimanual plans name both; None: the scene's hand)

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def driver(self, scene: Scene) -> "ArmDriver":
        """What the simulator runs this trajectory with (:class:`ArmDriver`)."""
        return ArmDriver(scene, self)

    def to_dict(self) -> dict[str, Any]:
        def r(a: np.ndarray) -> list[float]:
            return [round(float(v), 6) for v in a]

        return {"robot": self.robot, "joint_names": list(self.joint_names), "hand_shape": self.hand_shape,
                "base": {"position": r(np.asarray(self.base[0])), "yaw": round(self.base[1], 6)},
                "points": [{"time_from_start": round(float(t), 6), "positions": r(p), "velocities": r(v),
                            "accelerations": r(a)}
                           for t, p, v, a in zip(self.times, self.positions, self.velocities, self.accelerations)],
                "gripper": [dict(g) for g in self.gripper], "parts": [dict(p) for p in self.parts],
                **({"hand": self.hand} if self.hand is not None else {})}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "ArmTrajectory":
        pts = d["points"]
        return cls(d["robot"], tuple(d["joint_names"]), np.array([p["time_from_start"] for p in pts], dtype=float),
                   np.array([p["positions"] for p in pts], dtype=float),
                   np.array([p["velocities"] for p in pts], dtype=float),
                   np.array([p["accelerations"] for p in pts], dtype=float),
                   tuple(d["gripper"]), tuple(d["parts"]),
                   (tuple(float(v) for v in d["base"]["position"]), float(d["base"]["yaw"])),  # type: ignore[arg-type]
                   d.get("hand_shape", "flat"), d.get("hand"))


def _min_jerk(s: float) -> float:
    return s * s * s * (10 - 15 * s + 6 * s * s)


def arm_trajectory(scene: Scene, motions: Sequence[Motion], shape: str, robot: Robot = PANDA
                   ) -> tuple[ArmTrajectory, list[Motion]]:
    """The joint trajectory that performs ``motions`` and the motions with the durations it takes.

    The gripper is symmetric under a half turn about its axis: when the hand's
    yaws cannot be reached within the joint limits, the half-turned yaws are
    tried. Raises :class:`ArmPlanError` naming the segment whose target the
    IK cannot reach, or the trajectory point that leaves a joint's range.
    """
    first: ArmPlanError | None = None
    for turn in (0.0, math.pi):
        try:
            traj, retimed = _trajectory([replace(m, yaw=m.yaw + turn) for m in motions], scene, shape, robot)
        except ArmPlanError as exc:
            first = first or exc
            continue
        bad = trajectory_errors(traj, retimed, math.inf, robot, scene)
        if not bad:
            return traj, retimed
        first = first or ArmPlanError(bad)
    assert first is not None
    raise first


def _trajectory(motions: Sequence[Motion], scene: Scene, shape: str, robot: Robot
                ) -> tuple[ArmTrajectory, list[Motion]]:
    from .ik import ArmIK, IKFailure
    from .timing import time_path

    ik = ArmIK(scene, robot)
    q = np.asarray(robot.home, dtype=float)
    points: list[np.ndarray] = []
    wanted: list[float] = []
    index: list[int] = []     # the waypoint index each segment ends at
    t = 0.0
    yaw_prev = motions[0].yaw if motions else 0.0
    for i, m in enumerate(motions):
        n = max(1, int(math.ceil(m.duration / CARTESIAN_STEP)))
        s0, s1 = np.asarray(m.start, dtype=float), np.asarray(m.end, dtype=float)
        first = 0 if i == 0 else 1
        for k in range(first, n + 1):
            s = _min_jerk(k / n)
            yaw = yaw_prev + ((m.yaw - yaw_prev + math.pi) % (2 * math.pi) - math.pi) * s
            try:
                q = ik.solve(s0 + (s1 - s0) * s, yaw, q, iterations=200 if not points else 60)
            except IKFailure as exc:
                near = m.object or next((x.object for x in [*motions[i:], *motions[i::-1]] if x.object), None)
                raise ArmPlanError([_unreachable(scene, robot, i, m, near, exc, "end" if k else "start")]) from None
            points.append(q)
            wanted.append(t + m.duration * k / n)
        yaw_prev = m.yaw
        t += m.duration
        index.append(len(points) - 1)
    timed = time_path(np.array(points), wanted, robot)
    ends = [float(timed.waypoint_times[j]) for j in index]
    begins = [0.0] + ends[:-1]
    parts = tuple({"segment": i, "kind": m.kind, "anchor": m.anchor, "start": round(b, 6), "end": round(e, 6)}
                  for i, (m, b, e) in enumerate(zip(motions, begins, ends)))
    retimed = [replace(m, duration=max(e - b, 1e-6)) for m, b, e in zip(motions, begins, ends)]
    gripper = _gripper_commands(retimed, begins, shape, robot, _release_widths(scene, retimed, robot))
    traj = ArmTrajectory(robot.name, robot.joint_names, timed.times, timed.positions, timed.velocities,
                         timed.accelerations, tuple(gripper), parts, base_pose(scene, robot), shape)
    return traj, retimed


def _unreachable(scene: Scene, robot: Robot, i: int, m: Motion, obj: str | None, exc: Exception, end: str) -> Diagnostic:
    """The plan-time error of a segment the IK cannot solve (``obj``: the object it serves, the one moved or the next
    one the hand goes to): the target's distance from the base and the workspace."""
    from .robot import WORKSPACE

    (bx, by, _), _ = base_pose(scene, robot)
    target = getattr(exc, "target", m.end)
    far = math.hypot(target[0] - bx, target[1] - by)
    what = f", {obj}" if obj else ""
    return Diagnostic("plan-unreachable", f"segment {i} ({m.kind}{what}): {exc}; the target is {far:.2f} m from the "
                      f"arm's base at ({bx:g}, {by:g}) in the table plane, its workspace {WORKSPACE[0]:g}-"
                      f"{WORKSPACE[1]:g} m (`sec scene` makes scenes inside it)", Severity.ERROR,
                      Location(node=obj, path=("segments", i, end)))


def _gripper_commands(motions: Sequence[Motion], begins: Sequence[float], shape: str, robot: Robot,
                      release_widths: Mapping[int, float] | None = None) -> list[dict[str, float]]:
    """Flat: closed all along. Grasp: open, close at the touch before a held move, open at the release (as wide
    as ``release_widths`` says for that segment, else fully)."""
    force = robot.grasp_force
    if shape != "grasp":
        return [{"time": 0.0, "width": 0.0, "max_force": force}]
    out = [{"time": 0.0, "width": robot.max_width, "max_force": force}]
    for i, m in enumerate(motions):
        nxt = motions[i + 1] if i + 1 < len(motions) else None
        if m.kind == "touch" and nxt is not None and nxt.grasp:
            out.append({"time": round(begins[i], 6), "width": 0.0, "max_force": force})
        elif m.kind == "release" and any(x.grasp for x in motions[:i]):
            width = (release_widths or {}).get(i, robot.max_width)
            out.append({"time": round(begins[i], 6), "width": round(width, 6), "max_force": force})
    return out


def _release_widths(scene: Scene, motions: Sequence[Motion], robot: Robot) -> dict[int, float]:
    """The gripper's opening at each release inside a container's walls: the released object's width across the
    fingers and :data:`_RELEASE_MARGIN` each side, not the full 8 cm (the open fingers, 8 cm between the pads and
    1.2 cm thick each, pressed on the walls of put-inside's 9 cm cavity and lifted the bin with them)."""
    out = {}
    for i, m in enumerate(motions):
        if m.kind != "release" or m.object is None or m.object not in scene.object_ids:
            continue
        xy = np.array([m.start[0], m.start[1]])
        if not any(c.shape == "container" and _within_walls(c, xy) for c in scene.objects if c.id != m.object):
            continue
        across = np.array([-math.sin(m.yaw), math.cos(m.yaw), 0.0])   # the fingers close along the hand's y
        out[i] = min(robot.max_width, 2 * scene.object(m.object).extent_along(across) + 2 * _RELEASE_MARGIN)
    return out


def _within_walls(container: SceneObject, xy: np.ndarray) -> bool:
    """Whether the point ``xy`` (table plane) lies inside ``container``'s walls."""
    c, s = math.cos(container.yaw), math.sin(container.yaw)
    d = xy - np.asarray(container.position[:2])
    local = np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])
    return bool(np.all(np.abs(local) <= np.asarray(container.size[:2]) / 2 - container.wall))


def trajectory_errors(arm: ArmTrajectory, motions: Sequence[Motion], max_seconds: float,
                      robot: Robot = PANDA, scene: Scene | None = None) -> list[Diagnostic]:
    """Where a trajectory breaks the robot's joint, velocity or acceleration limits, or the plan's bounds.

    With ``scene``, also where the TCP (forward kinematics at the end of each
    part) is not where its segment ends: a trajectory that does not perform
    the plan's segments in that scene.
    """
    out: list[Diagnostic] = []

    def bad(message: str, *path: str | int) -> None:
        out.append(Diagnostic("plan-trajectory", message, Severity.ERROR, Location(path=("arm", *path))))

    if arm.robot != robot.name or tuple(arm.joint_names) != robot.joint_names:
        bad(f"the trajectory is for {arm.robot} with joints {', '.join(arm.joint_names)}; the simulator has "
            f"{robot.name} ({', '.join(robot.joint_names)})", "robot")
        return out
    t = arm.times
    n = len(t)
    shapes = {arm.positions.shape, arm.velocities.shape, arm.accelerations.shape}
    if n < 1 or shapes != {(n, robot.dof)}:
        bad(f"every point needs {robot.dof} positions, velocities and accelerations", "points")
        return out
    for name, a in (("time_from_start", t), ("positions", arm.positions), ("velocities", arm.velocities),
                    ("accelerations", arm.accelerations)):
        if not np.all(np.isfinite(a)):
            k = int(np.argwhere(~np.isfinite(a))[0][0])
            bad(f"point {k}: {name} is not finite", "points", k, name)
    if out:
        return out
    if abs(t[0]) > 1e-9:
        bad(f"the trajectory starts at {t[0]:g} s, not 0", "points", 0, "time_from_start")
    steps = np.diff(t)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        bad(f"point {k}: time_from_start {t[k]:g} s does not follow {t[k - 1]:g} s", "points", k, "time_from_start")
    if t[-1] > max_seconds:
        bad(f"the trajectory lasts {t[-1]:g} s, more than {max_seconds:g} s", "points", n - 1, "time_from_start")
    checks = (("positions", arm.positions, None), ("velocities", arm.velocities, np.asarray(robot.max_velocity)),
              ("accelerations", arm.accelerations, np.asarray(robot.max_acceleration)))
    lo, hi = np.asarray(robot.lower), np.asarray(robot.upper)
    for name, a, limit in checks:
        over = (a < lo - 1e-6) | (a > hi + 1e-6) if limit is None else np.abs(a) > limit * (1 + 1e-6)
        if np.any(over):
            k, j = (int(v) for v in np.argwhere(over)[0])
            what = (f"outside {robot.joint_names[j]}'s range {lo[j]:g}..{hi[j]:g} rad" if limit is None
                    else f"beyond {robot.joint_names[j]}'s limit {limit[j]:g}")
            bad(f"point {k} ({t[k]:.3f} s): {name} {a[k, j]:.4g} {what}", "points", k, name, j)
    # the positions must follow from the velocities (no jump a limit check between points would miss)
    if n > 1:
        mid = (arm.velocities[1:] + arm.velocities[:-1]) / 2 * steps[:, None]
        jump = np.abs(np.diff(arm.positions, axis=0) - mid)
        allowed = np.asarray(robot.max_acceleration) * steps[:, None] ** 2 + 1e-4
        if np.any(jump > allowed):
            k, j = (int(v) for v in np.argwhere(jump > allowed)[0])
            bad(f"point {k + 1} ({t[k + 1]:.3f} s): {robot.joint_names[j]} jumps {jump[k, j]:.4g} rad from the "
                f"previous point, more than its velocities allow", "points", k + 1, "positions", j)
    for i, g in enumerate(arm.gripper):
        if not (0.0 <= g["width"] <= robot.max_width + 1e-9) or not (0.0 < g["max_force"] <= robot.grasp_force + 1e-9):
            bad(f"gripper command {i}: width {g['width']:g} m, force {g['max_force']:g} N outside 0..{robot.max_width:g} "
                f"m, 0..{robot.grasp_force:g} N", "gripper", i)
        if not 0.0 <= g["time"] <= t[-1] + 1e-9:
            bad(f"gripper command {i} at {g['time']:g} s, outside the trajectory", "gripper", i, "time")
    if len(arm.parts) != len(motions):
        bad(f"{len(arm.parts)} trajectory parts for {len(motions)} segments", "parts")
    elif scene is not None and not out:
        out += _tcp_errors(arm, motions, scene, robot)
    return out


#: m between the TCP and a segment's end beyond which the trajectory does not perform the segment
TCP_TOLERANCE = 0.005


def _tcp_errors(arm: ArmTrajectory, motions: Sequence[Motion], scene: Scene, robot: Robot) -> list[Diagnostic]:
    """The parts whose end puts the TCP away from their segment's end (forward kinematics in the scene's arm)."""
    import mujoco

    from .robot import kinematic_model
    from .timing import hermite

    base = base_pose(scene, robot)
    if np.linalg.norm(np.subtract(arm.base[0], base[0])) > 1e-6 or abs(arm.base[1] - base[1]) > 1e-6:
        return [Diagnostic("plan-trajectory", f"the trajectory is for a base at {list(arm.base[0])}, the scene's arm "
                           f"stands at {list(base[0])}", Severity.ERROR, Location(path=("arm", "base")))]
    model = kinematic_model(scene, robot)
    data = mujoco.MjData(model)
    qadr = [model.jnt_qposadr[model.joint(n).id] for n in robot.joint_names]
    site = model.site(robot.tcp).id
    for i, (part, m) in enumerate(zip(arm.parts, motions)):
        q, _ = hermite(arm.times, arm.positions, arm.velocities, arm.accelerations, float(part["end"]))
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        off = float(np.linalg.norm(data.site_xpos[site] - np.asarray(m.end)))
        if off > TCP_TOLERANCE:
            return [Diagnostic("plan-trajectory", f"at the end of part {i} ({part['end']:.3f} s) the TCP is "
                               f"{off * 1000:.0f} mm from where segment {i} ({m.kind}) ends: the trajectory does not "
                               "perform the plan's segments", Severity.ERROR, Location(path=("arm", "parts", i)))]
    return []


@dataclass
class ArmDriver:
    """What the simulator needs to run an :class:`ArmTrajectory`: the model and the actuator commands per time."""

    scene: Scene
    arm: ArmTrajectory
    robot: Robot = PANDA
    bodies: set[str] = field(default_factory=set)
    prefix: str = ""          # of the arm's names in a two-arm model (robot.two_arm_mjcf): "" for one arm
    hand: str | None = None   # the hand id its hand body carries (None: the scene's hand)

    def __post_init__(self) -> None:
        self._hand: str = self.hand or self.scene.hand.id
        self.hand = self._hand
        self.bodies = arm_bodies(self.robot, self.prefix, self._hand)
        self._ratio: np.ndarray | None = None

    @property
    def hands(self) -> tuple[str, ...]:
        """The hand ids the driven arms are (one)."""
        return (self._hand,)

    @property
    def links(self) -> list[str]:
        """The arm's bodies besides its hand, as the model names them (drawn in Foxglove)."""
        return [self.prefix + b for b in self.robot.bodies if b != "hand"]

    def hand_of(self, body: str) -> str:
        """The hand node a body of the arm is (every robot geom is the hand)."""
        return self._hand

    @property
    def duration(self) -> float:
        return self.arm.duration

    def payload_torque(self, data: Any) -> np.ndarray:
        """The joint torques that carry the weight of what the fingers hold (a grasp: a free body both pads touch).

        The arm's own links are gravity-compensated (``actuatorgravcomp`` in
        the robot's MJCF) as the robot's controller does; a held object is a
        payload it compensates too, as the Franka controller does with the load
        set for a grasp (its mass and centre of mass; here the held body's, from
        the model). Uncompensated, a tool of 0.1-0.5 kg at 0.6 m from the base
        bent the servos (kp 2000 Nm/rad) by up to 1 mm at the TCP, and a blade
        that should pass through the middle of a cut's 8 mm gap was up to 1 mm
        off it (more than the contact tolerance leaves: cut and chop failed).
        """
        model = self._model
        self._calls += 1
        if self._calls % _HELD_EVERY == 1 or _HELD_EVERY == 1:   # what is held changes slowly: looked up every 20 ms
            self._held = self._held_bodies(data)
        out = np.zeros(len(self._dofs))
        for body in self._held:
            self._mj_jac(model, data, self._jacp, None, data.xipos[body], self._flange)
            out += self._jacp[:, self._dofs].T @ (-model.body_mass[body] * model.opt.gravity)
        return out

    def _held_bodies(self, data: Any) -> list[int]:
        """The free bodies both finger pads touch now."""
        if not data.ncon:
            return []
        bodies = self._model.geom_bodyid
        b1, b2 = bodies[data.contact.geom1], bodies[data.contact.geom2]
        left, right = self._fingers
        by_left = np.concatenate([b2[b1 == left], b1[b2 == left]])
        if not by_left.size:
            return []
        by_right = np.concatenate([b2[b1 == right], b1[b2 == right]])
        return [b for b in np.intersect1d(by_left, by_right).tolist() if self._free[b]]

    def start(self, mujoco: Any, model: Any, data: Any) -> None:
        """The arm at the trajectory's first point, the gripper at its first command's width."""
        pre = self.prefix
        self._qadr = np.array([model.jnt_qposadr[model.joint(pre + n).id] for n in self.robot.joint_names])
        self._act = np.array([model.actuator(pre + n).id for n in self.robot.joint_names])
        self._grip = model.actuator(pre + self.robot.gripper_actuator).id
        kp = model.actuator_gainprm[self._act, 0]
        kv = -model.actuator_biasprm[self._act, 2]
        self._ratio = kv / kp
        self._kp = kp
        self._model = model
        self._dofs = np.array([model.jnt_dofadr[model.joint(pre + n).id] for n in self.robot.joint_names])
        self._fingers = (model.body(pre + "left_finger").id, model.body(pre + "right_finger").id)
        self._flange = model.body(self._hand).id   # the hand body carries the hand's id (robot.arm_bodies)
        self._jacp = np.zeros((3, model.nv))
        self._mj_jac = mujoco.mj_jac
        self._calls, self._held = 0, []
        adr = model.body_jntadr
        self._free = [bool(adr[b] >= 0 and model.jnt_type[adr[b]] == mujoco.mjtJoint.mjJNT_FREE) for b in range(model.nbody)]
        # the servo references at every step of the run at once (the run steps at the model's timestep from 0):
        # the same numbers as one hermite call per step, without its Python cost
        from .timing import hermite_at

        self._dt = float(model.opt.timestep)
        grid = np.arange(int(math.ceil(self.arm.duration / self._dt)) + 2) * self._dt
        q, v = hermite_at(self.arm.times, self.arm.positions, self.arm.velocities, self.arm.accelerations, grid)
        self._grid, self._refs = grid, q + self._ratio * v
        data.qpos[self._qadr] = self.arm.positions[0]
        width = self.arm.gripper[0]["width"] if self.arm.gripper else 0.0
        for j in ("finger_joint1", "finger_joint2"):
            data.qpos[model.jnt_qposadr[model.joint(pre + j).id]] = width / 2
        mujoco.mj_forward(model, data)
        self.control(data, 0.0)

    def control(self, data: Any, t: float) -> None:
        """The actuator commands at trajectory time ``t``: the servos' reference, the gripper's width and force."""
        a = self.arm
        k = int(round(t / self._dt))
        if 0 <= k < len(self._grid) and self._grid[k] == t:
            ref = self._refs[k]
        else:   # a time off the step grid, or past the end
            from .timing import hermite

            q, v = hermite(a.times, a.positions, a.velocities, a.accelerations, t)
            ref = q + self._ratio * v
        width, force = 0.0, self.robot.grasp_force
        for g in a.gripper:
            if g["time"] <= t + 1e-9:
                width, force = g["width"], g["max_force"]
        # a payload only while the gripper of a grasp is told to close (the flat hand's closed fingers push)
        held = a.hand_shape == "grasp" and width <= 0.0
        data.ctrl[self._act] = ref + (self.payload_torque(data) / self._kp if held else 0.0)
        data.ctrl[self._grip] = width
        self._model.actuator_forcerange[self._grip] = (-force, force)
