"""Bimanual actions on two Panda arms: one arm holds an object down by friction while the other uses a tool on it.

*Hold and cut* on the arms (:mod:`.bimanual` has it on the floating palms):
the scene's hand is the first arm (beside the table's -y edge), its
``second_hand`` the second (beside the +y edge, :func:`~.robot.arm_view`); one
MuJoCo model holds both (:func:`~.robot.two_arm_mjcf`: every name prefixed
with the hand's id, ``hand2/joint1``). The first arm takes the knife between
its fingers and cuts as one arm does (:func:`~.arm_tools.arm_tool_motions`);
the second arm comes down with its fingers closed (hand shape ``flat``) on the
top of the loaf's first half, presses :data:`ARM_PRESS` into it and holds it
there by friction alone (no weld, no mocap body) while the blade passes, then
lifts off. Where it presses comes from the learned anchors (the holding hand's
position in the loaf's yaw frame, :func:`~.bimanual.support_pose`), how high
from the loaf's top; its yaw puts the closed fingers' long side (the hand's y)
along the loaf's x, so that the 20 cm hand lies beside the cutting hand's,
not over it.

Both arms are solved by their own IK (:class:`~.ik.ArmIK` on the arm's own
base) and timed by their own ruckig run (:mod:`.timing`), on one clock:
:func:`time_two_arms` times the tool arm, times the holding arm so that its
press is established :data:`~.bimanual.MARGIN` before the tool is brought to
the target and lasts until the tool has been taken away, and, when the
holding arm cannot be there in time, makes the tool arm wait above the
target; it retimes until both timed trajectories meet that (the limits may
stretch a piece). :class:`TwoArmDriver` runs both trajectories through their
actuators in one simulation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ..core.errors import Diagnostic, Location
from .arm_plan import ArmDriver, ArmPlanError, ArmTrajectory, _fit_yaw, _natural_yaw, arm_trajectory
from .bimanual import MARGIN, hold_distance, support_pose, use_window, wait_before_use
from .motion import Motion
from .motion_builders import TOUCH_SPEED, _duration, _t
from .robot import PANDA, Robot, arm_bodies, arm_view, hand_box
from .scene import Scene, SceneObject
from .timing import hermite_at

__all__ = ["ARM_PRESS", "ArmPair", "TwoArmDriver", "time_two_arms", "plan_two_arms", "hold_pose", "hold_motions",
           "clear_heights", "clear_of_cut", "arm_clearance", "clearance_errors", "ARM_CLEARANCE"]

#: m the holding arm's closed finger tips press into the top of what they hold (the servo's stiffness makes the force)
ARM_PRESS = 0.002
_ROUNDS = 6   # timings of the two arms at most
#: m above the start of the use the tool waits while the holding arm comes down (and above its end while it rises)
HOVER = 0.015


@dataclass(frozen=True)
class ArmPair:
    """The two arms' trajectories of a bimanual run: the scene's hand's and its second hand's."""

    first: ArmTrajectory
    second: ArmTrajectory

    def driver(self, scene: Scene) -> "TwoArmDriver":
        """What the simulator runs both with (:class:`TwoArmDriver`)."""
        return TwoArmDriver.of(scene, self.first, self.second)


@dataclass
class TwoArmDriver:
    """One :class:`~.arm_plan.ArmDriver` per arm of a two-arm model: the simulator's only motion sources."""

    drivers: tuple[ArmDriver, ...]

    @classmethod
    def of(cls, scene: Scene, first: ArmTrajectory, second: ArmTrajectory) -> "TwoArmDriver":
        """The drivers of the scene's hand's arm (``first``) and its second hand's (``second``)."""
        assert scene.second_hand is not None
        return cls(tuple(ArmDriver(scene, a, prefix=f"{h.id}/", hand=h.id)
                         for h, a in ((scene.hand, first), (scene.second_hand, second))))

    @property
    def robot(self) -> Robot:
        return self.drivers[0].robot

    @property
    def hands(self) -> tuple[str, ...]:
        return tuple(h for d in self.drivers for h in d.hands)

    @property
    def bodies(self) -> set[str]:
        return set().union(*(d.bodies for d in self.drivers))

    @property
    def links(self) -> list[str]:
        return [b for d in self.drivers for b in d.links]

    @property
    def duration(self) -> float:
        return max(d.duration for d in self.drivers)

    def hand_of(self, body: str) -> str:
        """The hand node a robot body is: the hand of the arm it belongs to."""
        return next(d.hand_of(body) for d in self.drivers if body in d.bodies)

    def start(self, mujoco: Any, model: Any, data: Any) -> None:
        for d in self.drivers:
            d.start(mujoco, model, data)

    def control(self, data: Any, t: float) -> None:
        for d in self.drivers:
            d.control(data, t)


def _timed(view: Scene, motions: Sequence[Motion], shape: str, offset: int, robot: Robot,
           who: str) -> tuple[ArmTrajectory, list[Motion]]:
    """One arm's trajectory; its errors located at the plan's segment indices (``offset``: the arm's first)."""
    try:
        return arm_trajectory(view, motions, shape, robot)
    except ArmPlanError as exc:
        raise ArmPlanError([Diagnostic(d.code, f"{who}: {d.message}", d.severity, replace(
            d.location, path=tuple((v + offset if k == 1 and isinstance(v, int) else v)
                                   for k, v in enumerate(d.location.path))))
            for d in exc.diagnostics]) from None


def _times(motions: Sequence[Motion]) -> list[tuple[float, float]]:
    """Each segment's (start, end) on its arm's clock."""
    out, t = [], 0.0
    for m in motions:
        out.append((t, t + m.duration))
        t += m.duration
    return out


def _wait(motions: list[Motion], index: int, seconds: float, note: str) -> list[Motion]:
    """``motions`` with a wait of ``seconds`` where segment ``index`` starts (its start, yaw and object held)."""
    if seconds <= 1e-6:
        return motions
    m = motions[index]
    return [*motions[:index], Motion("move" if m.object else "approach", m.start, m.start, seconds, m.yaw, m.object,
                                     m.grasp, note=note), *motions[index:]]


def _tool_plan(tool: list[Motion], before: float, during: float, after: float) -> list[Motion]:
    """The tool arm's segments with its waits: ``before`` the tool is brought to the target (the holding arm is
    late), ``during`` over the target before the use (while the holding arm comes down), ``after`` it (while it
    lets go and rises)."""
    first, last, _, _ = use_window(tool)
    away = tool[last]   # after the use it waits HOVER over where the use ended (the new piece lies just below)
    lifted = np.asarray(away.start, dtype=float) + np.array([0.0, 0.0, HOVER])
    out = [*tool[:last], Motion("move", away.start, _t(lifted), _duration(np.asarray(away.start), lifted, TOUCH_SPEED),
                                away.yaw, away.object, away.grasp, note="up off the target"),
           replace(away, start=_t(lifted)), *tool[last + 1:]]
    out = _wait(out, last + 1, after, "wait for the holding hand to let go")
    bring = out[first]   # it waits HOVER over the use's start (closer, the blade may touch the target while it waits)
    hover = np.asarray(bring.end, dtype=float) + np.array([0.0, 0.0, HOVER])
    out[first:first + 1] = [replace(bring, end=_t(hover), anchor=None),
                            Motion("move", _t(hover), bring.end, _duration(hover, np.asarray(bring.end), TOUCH_SPEED),
                                   bring.yaw, bring.object, bring.grasp, bring.anchor, "down to the start of the use")]
    out = _wait(out, first + 1, during, "wait for the holding hand")
    return wait_before_use(out, before)


def time_two_arms(scene: Scene, tool: Sequence[Motion], hold: Callable[[float, float], list[Motion]],
                  robot: Robot = PANDA) -> tuple[list[Motion], ArmTrajectory, ArmTrajectory]:
    """Both arms' timed segments (the tool arm's, then the holding arm's) and trajectories, on one clock.

    ``tool``: the tool arm's segments (:func:`~.arm_tools.arm_tool_motions`); ``hold(wait, seconds)``: the
    holding arm's segments (approach, ``touch`` down onto the object, ``move`` holding it ``seconds``,
    ``release``, retreat) after a wait of ``wait`` s at its start. The tool is first brought over the target;
    then the holding arm comes down onto the object (its hand clear of the blade standing there), and it
    presses :data:`~.bimanual.MARGIN` before the use starts; it lets go that long after the use has ended and
    has risen before the tool is taken away (a blade going up would meet its wrist). The waits are first set
    from the planned durations, then checked on the timed trajectories; where the limits made a piece longer,
    both arms are timed again with the waits the timed ones need (a zero-motion wait is timed exactly).
    """
    second = scene.second_hand
    assert second is not None
    views = arm_view(scene), arm_view(scene, second.id)
    # the first guesses from the holding arm's planned (Cartesian) durations; the timed ones may be longer
    guess = hold(0.0, 1.0)
    kinds = [m.kind for m in guess]
    touch_at, release_at = kinds.index("touch"), kinds.index("release")
    approach = sum(m.duration for m in guess[:touch_at])
    before, wait0, seconds = 0.0, 0.0, 1.0
    during = guess[touch_at].duration * 1.1 + MARGIN + 0.05
    after = sum(m.duration for m in guess[release_at:]) * 1.2 + MARGIN
    timed_hold = False
    for _ in range(_ROUNDS):
        t1, first_m = _timed(views[0], _tool_plan(list(tool), before, during, after), "grasp", 0, robot,
                             "the first arm")
        notes = [m.note for m in first_m]
        spans = _times(first_m)
        arrived = spans[notes.index("bring the tool to the target")][1]   # the blade over the target
        use = spans[notes.index("use")][0]                               # the blade starts down
        used = spans[notes.index("up off the target")][0]                 # the use has ended
        away = spans[notes.index("take the tool away")][0]
        if not timed_hold:   # place the holding arm's touch where the blade has arrived, by the plan's durations
            wait0 = max(0.0, arrived - approach + 0.02)
            seconds = used + MARGIN + 0.02 - (wait0 + approach + guess[touch_at].duration)
            if approach > arrived + 0.02:   # the holding arm cannot be there in time: the tool arm waits
                before += approach - arrived
                continue
        t2, second_m = _timed(views[1], hold(wait0, seconds), "flat", len(first_m), robot,
                              f"the second arm ({second.id})")
        timed_hold = True
        kinds = [m.kind for m in second_m]
        hs = _times(second_m)
        touch, release = hs[kinds.index("touch")], hs[kinds.index("release")]
        if (touch[0] >= arrived - 1e-3 and touch[1] <= use - MARGIN / 2 and release[0] >= used + MARGIN / 2
                and hs[-1][1] <= away - MARGIN / 4):
            return ([*first_m, *second_m], replace(t1, hand=scene.hand.id), replace(t2, hand=second.id))
        late = touch[0] - arrived            # the holding arm starts down this late (< 0: too early)
        wait0, before = max(0.0, wait0 - late), before + max(0.0, late - wait0)
        during = touch[1] - touch[0] + MARGIN + 0.02
        seconds += used + MARGIN + 0.02 - release[0]
        after = max(after + hs[-1][1] + MARGIN / 2 - away, MARGIN)
    raise ArmPlanError([Diagnostic("plan-trajectory", f"the two arms could not be timed so that {second.id} holds "
                                   "while the tool is used", location=Location(path=("second_arm",)))])


def hold_motions(scene: Scene, held: SceneObject, press: np.ndarray, yaw: float, heights: tuple[float, float],
                 wait: float, seconds: float) -> list[Motion]:
    """The holding arm's segments: wait ``wait`` s, to the first of ``heights`` (m) over the press point, down
    onto ``held`` (the TCP at ``press``), hold ``seconds``, back up and on up to the second height (fingers
    closed: hand shape ``flat``; :func:`clear_heights`)."""
    hand = scene.second_hand
    assert hand is not None
    start = np.asarray(hand.position, dtype=float)
    over = np.array([press[0], press[1], heights[0]])
    up = np.array([press[0], press[1], heights[1]])
    out = [Motion("approach", _t(start), _t(start), wait, yaw, note="wait for the other hand", hand=hand.id)] \
        if wait > 1e-6 else []
    return out + [
        Motion("approach", _t(start), _t(over), _duration(start, over, hand.speed), yaw, note=f"to above {held.id}",
               hand=hand.id),
        Motion("touch", _t(over), _t(press), _duration(over, press, TOUCH_SPEED), yaw, held.id, hand=hand.id),
        Motion("move", _t(press), _t(press), max(0.3, seconds), yaw, held.id, note=f"hold {held.id} down",
               hand=hand.id),
        Motion("release", _t(press), _t(over), _duration(press, over, TOUCH_SPEED), yaw, held.id, hand=hand.id),
        Motion("retreat", _t(over), _t(up), _duration(over, up, hand.speed), yaw, hand=hand.id),
    ]


def clear_heights(tool_motions: Sequence[Motion], press: np.ndarray, robot: Robot = PANDA) -> tuple[float, float]:
    """The holding arm's TCP heights over its press point: where it comes straight down from (its finger tips
    1 cm over the top of the tool waiting over the target, at least 4 cm over the press) and where it rises to
    when it lets go (its finger tips 2 cm over the top of the tool carried away at clearance height).

    The tool's top is taken 5 mm above :data:`~.arm_tools.TOOL_GRIP` over the finger tips (a demonstration's
    grip is up to 3 cm deep).
    """
    from .arm_tools import TOOL_GRIP

    notes = [m.note for m in tool_motions]
    above_tip = TOOL_GRIP + 0.005 - robot.tip_below_tcp   # the tool's top over the TCP
    wait = float(tool_motions[notes.index("bring the tool to the target")].end[2]) + HOVER
    carry = float(tool_motions[notes.index("take the tool away")].end[2])
    over = max(float(press[2]) + 0.04, wait + above_tip + 0.01 + robot.tip_below_tcp)
    return over, max(over + 0.05, carry + above_tip + 0.02 + robot.tip_below_tcp)


def hold_pose(scene: Scene, held: SceneObject, xy: Sequence[float], robot: Robot = PANDA) -> tuple[np.ndarray, float]:
    """The holding arm's TCP target to press at ``xy`` (scene frame), and its yaw: the TCP
    :data:`ARM_PRESS` into the top, the hand's x along the held object's x (the 20 cm hand lies across the loaf, parallel to the blade),
    turned by half a turn if that is nearer the arm's natural yaw."""
    assert scene.second_hand is not None
    z = held.top + robot.tip_below_tcp - ARM_PRESS
    point = np.array([float(xy[0]), float(xy[1]), z])
    yaw = _fit_yaw(held.yaw, _natural_yaw(arm_view(scene, scene.second_hand.id), [float(v) for v in point], robot))
    return point, yaw


def clear_of_cut(held: SceneObject, point: Sequence[float] | np.ndarray, fail: Callable[..., Exception],
                 robot: Robot = PANDA) -> np.ndarray:
    """The holding point (x, y) moved along the loaf to at least :func:`~.bimanual.hold_distance` from its cut
    (its x = 0 plane), on the side it is on, so that the two Franka Hands stay apart; a loaf too short to be held
    there with the closed fingers on it is refused (``fail("plan-precondition", ...)``)."""
    c, s = math.cos(held.yaw), math.sin(held.yaw)
    d = np.asarray(point[:2], dtype=float) - np.asarray(held.position[:2], dtype=float)
    x, y = c * d[0] + s * d[1], -s * d[0] + c * d[1]
    need = hold_distance()
    if abs(x) < need:
        x = math.copysign(need, x if x != 0 else -1.0)
    reach = abs(x) + robot.finger_block[0] / 2 + 0.004   # the closed fingers' far edge, 4 mm in from the end
    if reach > held.size[0] / 2:
        raise fail("plan-precondition", f"precondition: {held.id} is {held.size[0] * 100:.1f} cm long; the second "
                   f"hand holds it {need * 100:.1f} cm from the cut to stay clear of the cutting hand (the Franka "
                   f"Hand is {2 * hand_box(robot)[1] * 100:.0f} cm across), which needs {2 * reach * 100:.1f} cm",
                   node=held.id)
    return np.array([held.position[0] + c * x - s * y, held.position[1] + s * x + c * y])


#: m the two arms' geoms must stay apart along both timed trajectories (:func:`arm_clearance`): what the
#: servos' tracking error (a few mm) and the 20 ms between the checked points leave
ARM_CLEARANCE = 0.01
_CHECK_STEP = 0.02   # s between the points of the two trajectories where the arms' distance is measured


def _positions_at(traj: ArmTrajectory, times: np.ndarray) -> np.ndarray:
    """The trajectory's joint positions at ``times`` (:func:`~.timing.hermite_at`; held at its ends), all at once."""
    return hermite_at(traj.times, traj.positions, traj.velocities, traj.accelerations, times)[0]


def arm_clearance(scene: Scene, first: ArmTrajectory, second: ArmTrajectory, robot: Robot = PANDA,
                  within: float = ARM_CLEARANCE) -> tuple[float, float, str, str, float | None]:
    """The two arms' least distance (m) along their timed trajectories, when (s), between which geoms, and when
    they first came within ``within`` m of each other (None: never).

    Measured in MuJoCo (:func:`~.robot.two_arm_mjcf`, the table and the two arms: ``mj_geomDistance``) at
    every :data:`_CHECK_STEP` s of the longer trajectory, each arm at its reference (fingers at their commanded
    width); pairs whose bounding spheres are farther apart than 0.1 m count as 0.1 m.
    """
    import mujoco

    from .robot import two_arm_mjcf

    assert scene.second_hand is not None
    model = mujoco.MjModel.from_xml_string(two_arm_mjcf(scene, robot))
    data = mujoco.MjData(model)
    arms = []
    for h, traj in ((scene.hand, first), (scene.second_hand, second)):
        pre = f"{h.id}/"
        qadr = np.array([model.jnt_qposadr[model.joint(pre + n).id] for n in robot.joint_names])
        fingers = [model.jnt_qposadr[model.joint(pre + j).id] for j in ("finger_joint1", "finger_joint2")]
        bodies = {model.body(b).id for b in arm_bodies(robot, pre, h.id)}
        geoms = [g for g in range(model.ngeom) if int(model.geom_bodyid[g]) in bodies]
        arms.append((traj, qadr, fingers, geoms))
    gi = np.array([i for i in arms[0][3] for _ in arms[1][3]], dtype=int)
    gj = np.array([j for _ in arms[0][3] for j in arms[1][3]], dtype=int)
    rsum = model.geom_rbound[gi] + model.geom_rbound[gj]
    cap = 0.1
    best = (cap, 0.0, int(gi[0]), int(gj[0]))
    came: float | None = None
    end = max(first.duration, second.duration)
    ts = np.append(np.arange(0.0, end, _CHECK_STEP), end)
    sampled = []
    for traj, qadr, fingers, _ in arms:
        grip_t = np.array([g["time"] for g in traj.gripper], dtype=float)
        widths = np.array([0.0] + [g["width"] for g in traj.gripper], dtype=float)
        sampled.append((_positions_at(traj, ts), widths[np.searchsorted(grip_t, ts + 1e-9, side="right")]))
    for n, t in enumerate(ts):
        for (_, qadr, fingers, _), (qs, width) in zip(arms, sampled):
            data.qpos[qadr] = qs[n]
            data.qpos[fingers] = width[n] / 2
        mujoco.mj_kinematics(model, data)
        gx = data.geom_xpos
        for q in np.nonzero(np.linalg.norm(gx[gi] - gx[gj], axis=1) - rsum < best[0])[0].tolist():
            d = float(mujoco.mj_geomDistance(model, data, int(gi[q]), int(gj[q]), best[0], None))
            if d < best[0]:
                best = (d, float(t), int(gi[q]), int(gj[q]))
        if came is None and best[0] < within:
            came = float(t)
    name = lambda g: str(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g))   # noqa: E731
    return best[0], best[1], name(best[2]), name(best[3]), came


def clearance_errors(scene: Scene, first: ArmTrajectory, second: ArmTrajectory, robot: Robot = PANDA
                     ) -> list[Diagnostic]:
    """A diagnostic (``plan-arms-meet``, at ``second_arm``) when the two arms come closer than
    :data:`ARM_CLEARANCE` along their trajectories (:func:`arm_clearance`)."""
    d, t, a, b, came = arm_clearance(scene, first, second, robot)
    if d >= ARM_CLEARANCE:
        return []
    what = f"{-d * 1000:.1f} mm into each other" if d <= 0 else f"within {d * 1000:.1f} mm of each other"
    return [Diagnostic("plan-arms-meet", f"the two arms come closer than {ARM_CLEARANCE * 1000:.0f} mm at t = "
                       f"{came:.2f} s and {what} at t = {t:.2f} s ({a} and {b})", location=Location(path=("second_arm",)))]


def plan_two_arms(scene: Scene, anchors: Mapping[str, Any], mapping: dict[str, str], tool: list[Motion],
                  fail: Callable[..., Exception], robot: Robot = PANDA
                  ) -> tuple[list[Motion], dict[str, str], ArmPair]:
    """Bind the model's support hand to the second arm, add its segments and time both arms (module doc); the
    holding point is kept :func:`~.bimanual.hold_distance` from the cut (:func:`clear_of_cut`)."""
    held, point, _, node = support_pose(scene, anchors, mapping, fail)
    press, yaw = hold_pose(scene, held, [float(v) for v in clear_of_cut(held, point, fail, robot)], robot)
    heights = clear_heights(tool, press, robot)
    motions, first, second = time_two_arms(
        scene, tool, lambda wait, seconds: hold_motions(scene, held, press, yaw, heights, wait, seconds), robot)
    assert scene.second_hand is not None
    return motions, {**mapping, node: scene.second_hand.id}, ArmPair(first, second)
