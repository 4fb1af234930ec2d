"""Running hand motions on a table-top scene in MuJoCo and reading the SEC that results.

:func:`build_mjcf` turns a :class:`~sec_format.execution.scene.Scene` into an MJCF model:
the table is a static box (its top at z = 0, the background node), every
object a free body (boxes, upright cylinders, covers as an open box of five
plates) with its mass and friction, and the hand a mocap body (a flat palm)
that MuJoCo moves kinematically, so it pushes what it meets. For pick and
place, each object has a weld equality constraint to the hand, inactive until
the hand has touched the object; it is switched on with the relative pose of
that moment and off at release.

:func:`run_motions` executes :class:`~sec_format.execution.motion.Motion` segments at
MuJoCo's default 2 ms step and reads MuJoCo's contact list at every step: two
entities touch when a contact between their geoms is closer than
``tolerance``. An object is *present* unless it is hidden: enclosed in the
cavity of a cover that rests on the table, as a camera would lose it. The
per-step (present, touching) frames go through the same debounced
contact-to-SEC path as ``sec extract`` (:mod:`.mcap_extract`, minimum duration
filter), and the run is written as an MCAP log: ``/contacts``
(``sec.ContactFrame`` per step, so ``sec extract`` on the log gives the same
SEC), ``/tf`` (``foxglove.FrameTransforms``: every body per step), ``/scene``
(``foxglove.SceneUpdate``: the shapes, attached to the body frames),
``/key_events`` (``sec.KeyEvent``) and ``/motions`` (the segment starts).
MuJoCo runs headless: nothing here opens a window or needs OpenGL.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field, replace
from typing import Any, Sequence

import numpy as np

from ..core.document import to_document
from ..core.errors import Location, ReadError
from ..core.model import SEC
from .motion import Motion
from .scene import SPLIT_DEPTH, SPLIT_GAP, Scene, SceneObject, _inside_cavity, split_halves, yaw_quaternion
from ..converters import mcap_messages as mm
from .foxglove_scene import MOTION_SCHEMA, scene_entities
from ..converters.mcap_extract import DEFAULT_MIN_DURATION, _build, _Tracker

__all__ = ["build_mjcf", "scene_mjcf", "run_motions", "RunResult", "DEFAULT_TOLERANCE", "TIMESTEP", "require_mujoco",
           "ARM_CLEARANCE_CAP", "ArmWatch"]

#: contacts closer than this (m) count as touching
DEFAULT_TOLERANCE = 0.003
#: m up to which a two-arm run measures the arms' least distance (:attr:`RunResult.arm_clearance`)
ARM_CLEARANCE_CAP = 0.1
_CLEARANCE_EVERY = 5   # steps between two measurements of the arms' distance (10 ms)
#: MuJoCo's default time step (s)
TIMESTEP = 0.002
_NS = 1_000_000_000
_TABLE_THICKNESS = 0.04


def require_mujoco() -> Any:
    """The ``mujoco`` module, or a clear error naming the extra to install."""
    try:
        import mujoco
    except ImportError:
        raise ReadError("simulation needs MuJoCo: pip install 'sec-format[sim]'", Location(), "missing-dependency") from None
    return mujoco


def _f(v: Sequence[float]) -> str:
    return " ".join(f"{x:.6g}" for x in v)


def _quat_wxyz(q: Sequence[float]) -> tuple[float, float, float, float]:
    return (q[3], q[0], q[1], q[2])


def _object_geoms(o: SceneObject) -> list[str]:
    hx, hy, hz = (s / 2 for s in o.size)
    common = f'friction="{o.friction:.6g} 0.005 0.0001"'
    if o.shape == "box":
        return [f'<geom name="{o.id}" type="box" size="{_f((hx, hy, hz))}" mass="{o.mass:.6g}" {common}/>']
    if o.shape == "cylinder":
        return [f'<geom name="{o.id}" type="cylinder" size="{_f((hx, hz))}" mass="{o.mass:.6g}" {common}/>']
    w = o.wall
    top = hz - w / 2 if o.shape == "cover" else -hz + w / 2   # a cover's plate on top, a container's at the bottom
    side_z = -w / 2 if o.shape == "cover" else w / 2
    plates = [((0, 0, top), (hx, hy, w / 2)),
              ((hx - w / 2, 0, side_z), (w / 2, hy, hz - w / 2)), ((-hx + w / 2, 0, side_z), (w / 2, hy, hz - w / 2)),
              ((0, hy - w / 2, side_z), (hx - w, w / 2, hz - w / 2)), ((0, -hy + w / 2, side_z), (hx - w, w / 2, hz - w / 2))]
    vols = [8 * s[0] * s[1] * s[2] for _, s in plates]
    return [f'<geom name="{o.id}/{i}" type="box" pos="{_f(p)}" size="{_f(s)}" mass="{o.mass * v / sum(vols):.6g}" {common}/>'
            for i, ((p, s), v) in enumerate(zip(plates, vols))]


def _split_bodies(o: SceneObject) -> list[str]:
    """An object that can be cut: two free box bodies, its halves along its x axis, :data:`SPLIT_GAP` apart.

    The first half keeps the object's id, the second is ``o.piece``; a weld
    equality (``split/ID``) holds them together until the simulator switches
    it off when a held tool has passed through the gap (:func:`run_motions`).
    """
    hx, hy, hz = (s / 2 for s in o.size)
    out = []
    for name, (centre, half) in zip((o.id, o.piece), split_halves(o)):
        m = o.mass * half / (2 * hx)
        out += [f'    <body name="{name}" pos="{_f(centre.tolist())}" quat="{_f(_quat_wxyz(o.orientation))}">',
                '      <freejoint/>',
                f'      <geom name="{name}" type="box" size="{_f((half, hy, hz))}" mass="{m:.6g}" '
                f'friction="{o.friction:.6g} 0.005 0.0001"/>',
                '    </body>']
    return out


def build_mjcf(scene: Scene, floating_hand: bool = True) -> str:
    """The MJCF text of a scene: table, free objects, a mocap hand and one (inactive) weld per object.

    ``floating_hand=False`` leaves out the palm and the grasp welds (:mod:`.robot` puts an arm there); the
    welds that hold the halves of a cuttable object together stay (they model the object, not a grasp).
    """
    tx, ty = scene.table_size[0] / 2, scene.table_size[1] / 2
    h = scene.hand
    lines = [f'<mujoco model="{scene.id or "scene"}">',
             f'  <option timestep="{TIMESTEP}" gravity="0 0 -9.81"/>',
             '  <worldbody>',
             f'    <geom name="{scene.table_id}" type="box" pos="0 0 {-_TABLE_THICKNESS / 2}" '
             f'size="{tx:.6g} {ty:.6g} {_TABLE_THICKNESS / 2}" friction="{scene.table_friction:.6g} 0.005 0.0001"/>']
    if floating_hand:   # the hand, then the second hand of a bimanual scene (mocap bodies 0 and 1)
        for palm in scene.hands:
            hx, hy, hz = (v / 2 for v in palm.size)
            lines += [f'    <body name="{palm.id}" mocap="true" pos="{_f(palm.position)}">',
                      f'      <geom name="{palm.id}" type="box" size="{_f((hx, hy, hz))}" friction="1 0.005 0.0001" '
                      'rgba="0.9 0.6 0.5 1"/>', '    </body>']
    for o in scene.objects:
        if o.piece is not None:
            lines += _split_bodies(o)
            continue
        lines.append(f'    <body name="{o.id}" pos="{_f(o.position)}" quat="{_f(_quat_wxyz(o.orientation))}">')
        lines.append('      <freejoint/>')
        lines += ["      " + g for g in _object_geoms(o)]
        lines.append('    </body>')
    lines.append('  </worldbody>')
    lines.append('  <equality>')
    for o in scene.objects:
        if floating_hand:
            lines.append(f'    <weld name="grip/{o.id}" body1="{h.id}" body2="{o.id}" active="false" solref="0.004 1"/>')
        if o.piece is not None:   # the two halves are one rigid object until the cut (relpose: as placed)
            lines.append(f'    <weld name="split/{o.id}" body1="{o.id}" body2="{o.piece}" active="true" solref="0.004 1"/>')
    lines.append('  </equality>')
    lines.append('</mujoco>')
    return "\n".join(lines)


def scene_mjcf(scene: Scene, arm: bool = False, two_arms: bool = False) -> str:
    """The MJCF a run simulates: the scene with the floating palm, or with the arm (:mod:`.robot`), or with one
    arm per hand of a bimanual scene (``two_arms``: :func:`~.robot.two_arm_mjcf`)."""
    if not arm:
        return build_mjcf(scene)
    from .robot import arm_mjcf, two_arm_mjcf

    if two_arms:
        return two_arm_mjcf(scene, scene_xml=build_mjcf(scene, floating_hand=False))

    return arm_mjcf(scene, scene_xml=build_mjcf(scene, floating_hand=False))


@dataclass
class RunResult:
    """What a run produced: the executed SEC, the per-step record and timings."""

    sec: SEC
    times: np.ndarray                       # (steps,) s
    poses: np.ndarray                       # (steps, bodies, 7): x y z qx qy qz qw
    bodies: list[str]
    frames: list[tuple[list[str], list[tuple[str, str]]]]
    motion_starts: list[float]
    grasp_events: list[tuple[float, str, str]] = field(default_factory=list)   # (time, "grasp"/"release", object)
    wall_time: float = 0.0
    cpu_time: float = 0.0     # s of this process's CPU (the simulation's speed on one core, whatever the load)
    links: list[str] = field(default_factory=list)       # the arm's bodies besides its hand (drawn in Foxglove)
    link_poses: np.ndarray | None = None                 # (steps, links, 7), as ``poses``
    #: two arms: where they touched each other, one per pair of geoms (its first contact): (time, geom, geom, point)
    arm_contacts: list[tuple[float, str, str, tuple[float, float, float]]] = field(default_factory=list)
    #: two arms: their least distance over the run, (m, time, geom, geom), measured up to :data:`ARM_CLEARANCE_CAP`
    #: (a distance at the cap means "at least that"); a negative one is a penetration
    arm_clearance: tuple[float, float, str, str] | None = None

    @property
    def sim_time(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0

    def pose(self, body: str, t: float) -> np.ndarray:
        """The pose (x y z qx qy qz qw) of ``body`` at the step nearest to time ``t``."""
        k = int(np.clip(np.searchsorted(self.times, t), 0, len(self.times) - 1))
        return self.poses[k, self.bodies.index(body)]


class ArmWatch:
    """Whether two arms meet in a run: their contacts (MuJoCo's, which push them apart) and their least distance.

    ``geoms`` are the two arms' geom ids. :meth:`step` reads the contact list at every step (cheap) and, when
    ``measure``, the distance of the geom pairs whose bounding spheres come within :data:`ARM_CLEARANCE_CAP`
    (``mj_geomDistance``).
    """

    def __init__(self, mujoco: Any, model: Any, geoms: Sequence[Sequence[int]]) -> None:
        self.mujoco, self.model = mujoco, model
        self.side = np.zeros(model.ngeom, dtype=int)
        for n, ids in enumerate(geoms, start=1):
            self.side[list(ids)] = n
        pairs = [(i, j) for i in geoms[0] for j in geoms[1]]
        self.gi = np.array([p[0] for p in pairs], dtype=int)
        self.gj = np.array([p[1] for p in pairs], dtype=int)
        self.rsum = model.geom_rbound[self.gi] + model.geom_rbound[self.gj]
        self.seen: set[tuple[int, int]] = set()
        self.contacts: list[tuple[float, str, str, tuple[float, float, float]]] = []
        self.clearance: tuple[float, float, str, str] | None = None

    def name(self, g: int) -> str:
        return str(self.mujoco.mj_id2name(self.model, self.mujoco.mjtObj.mjOBJ_GEOM, g))

    def step(self, data: Any, measure: bool) -> None:
        if data.ncon:
            con = data.contact
            s1, s2 = self.side[con.geom1], self.side[con.geom2]
            for c in np.nonzero((s1 > 0) & (s2 > 0) & (s1 != s2))[0].tolist():
                a, b = int(con.geom1[c]), int(con.geom2[c])
                a, b = (a, b) if s1[c] == 1 else (b, a)
                d = float(con.dist[c])
                if self.clearance is None or d < self.clearance[0]:
                    self.clearance = (d, float(data.time), self.name(a), self.name(b))
                if (a, b) not in self.seen:
                    self.seen.add((a, b))
                    x, y, z = (round(float(v), 4) for v in con.pos[c])
                    self.contacts.append((float(data.time), self.name(a), self.name(b), (x, y, z)))
        if not measure:
            return
        gx = data.geom_xpos
        near = np.nonzero(np.linalg.norm(gx[self.gi] - gx[self.gj], axis=1) - self.rsum < ARM_CLEARANCE_CAP)[0]
        best = (ARM_CLEARANCE_CAP, -1)
        for q in near.tolist():
            d = float(self.mujoco.mj_geomDistance(self.model, data, int(self.gi[q]), int(self.gj[q]),
                                                  ARM_CLEARANCE_CAP, None))
            if d < best[0]:
                best = (d, q)
        if self.clearance is None or best[0] < self.clearance[0]:
            q = best[1]
            self.clearance = (best[0], float(data.time), self.name(int(self.gi[q])) if q >= 0 else "",
                              self.name(int(self.gj[q])) if q >= 0 else "")


def _smooth(s: float) -> float:
    """Minimum-jerk time scaling of a segment (0..1 -> 0..1)."""
    return s * s * s * (10 - 15 * s + 6 * s * s)


def _angle_lerp(a: float, b: float, s: float) -> float:
    d = (b - a + math.pi) % (2 * math.pi) - math.pi
    return a + d * s


def run_motions(scene: Scene, motions: Sequence[Motion], *, tolerance: float = DEFAULT_TOLERANCE,
                min_duration: float = DEFAULT_MIN_DURATION, settle: float = 0.3, hold: float = 0.5,
                log: str | os.PathLike[str] | None = None, name: str = "run", arm: Any = None) -> RunResult:
    """Execute ``motions`` on ``scene`` in MuJoCo; the executed SEC, and the MCAP log at ``log`` if given.

    ``arm`` (an :class:`~sec_format.execution.arm_plan.ArmDriver`) runs the
    robot instead of the floating palm: its joint trajectory through the
    actuators is the only motion source, and every robot geom is the hand.
    A :class:`~sec_format.execution.arm_bimanual.TwoArmDriver` runs one arm per
    hand of a bimanual scene (each arm's geoms are its hand).

    ``settle`` seconds let the objects come to rest before the record starts;
    ``hold`` seconds are recorded after the last motion so that the final
    contacts outlast the minimum-duration filter.
    """
    mujoco = require_mujoco()
    started, cpu = time.perf_counter(), time.process_time()
    two_arms = arm is not None and len(arm.hands) > 1
    model = mujoco.MjModel.from_xml_string(scene_mjcf(scene, arm is not None, two_arms))
    data = mujoco.MjData(model)
    hand = scene.hand.id
    second = scene.second_hand.id if scene.second_hand is not None and (arm is None or two_arms) else None
    cuttable = {o.piece: o for o in scene.objects if o.piece is not None}   # piece id -> the object it is cut from
    entities = [hand, *scene.object_ids, *cuttable, *([second] if second else []), scene.table_id]
    body_entity = {0: scene.table_id}
    for b in range(1, model.nbody):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
        body_entity[b] = cuttable[name].id if name in cuttable else name   # a half is its object until the cut
        if arm is not None and name in arm.bodies:
            body_entity[b] = arm.hand_of(name)
    geom_entity = [body_entity[int(model.geom_bodyid[g])] for g in range(model.ngeom)]
    recorded = [hand, *scene.object_ids, *cuttable, *([second] if second else [])]   # the second hand last
    body_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in recorded]
    weld = {} if arm is not None else \
        {o: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"grip/{o}") for o in scene.object_ids}
    split_eq = {p: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"split/{o.id}") for p, o in cuttable.items()}
    # the robot's links are one hand; where two arms touch each other (they collide: robot.two_arm_mjcf) or come
    # near, ArmWatch records it apart from the SEC's contacts (a contact there is a failure of its own)
    robots = {hand, second} if two_arms else {hand}
    watch = ArmWatch(mujoco, model, [[g for g in range(model.ngeom) if geom_entity[g] == h] for h in (hand, second)]) \
        if two_arms else None
    pairs = [(i, j) for i in range(model.ngeom) for j in range(i + 1, model.ngeom)
             if model.geom_bodyid[i] != model.geom_bodyid[j] and not (geom_entity[i] in robots and geom_entity[j] in robots)]
    gi = np.array([p[0] for p in pairs], dtype=int)
    gj = np.array([p[1] for p in pairs], dtype=int)
    rsum = model.geom_rbound[gi] + model.geom_rbound[gj]
    pair_keys = [frozenset((geom_entity[i], geom_entity[j])) for i, j in pairs]
    table_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, scene.table_id)   # its top at z = 0
    on_table = (gi == table_geom) | (gj == table_geom)
    table_other = np.where(gi == table_geom, gj, gi)[on_table]
    uncut = set(cuttable)     # pieces not yet cut off: absent, their geoms count as their object's
    tools = {o.id for o in scene.objects if o.tool}
    covers = [o for o in scene.objects if o.shape == "cover"]
    index = {o.id: i for i, o in enumerate(scene.objects)}
    support = [m for m in motions if m.hand is not None] if second else []
    if support and arm is None:
        data.mocap_pos[1] = scene.second_hand.position  # type: ignore[union-attr]
        data.mocap_quat[1] = _quat_wxyz(yaw_quaternion(support[0].yaw))
    yaw = next((m.yaw for m in motions if m.hand is None), 0.0)
    if arm is not None:
        arm.start(mujoco, model, data)
    else:
        data.mocap_pos[0] = scene.hand.position
        data.mocap_quat[0] = _quat_wxyz(yaw_quaternion(yaw))
    for _ in range(int(round(settle / TIMESTEP))):
        mujoco.mj_step(model, data)
    data.time = 0.0

    # the step schedule: (hand position, yaw, motion index) per step
    starts = [0.0] * len(motions)
    schedule = _schedule(motions, None, yaw, starts)
    second_schedule = _schedule(motions, second, support[0].yaw, starts) if support else []
    for plan_ in (schedule, second_schedule):   # both hands stay where they ended until the longer plan is done
        pad = max(len(schedule), len(second_schedule)) - len(plan_) + int(round(hold / TIMESTEP))
        if plan_:
            plan_ += [(plan_[-1][0], plan_[-1][1], -1)] * pad
    if not schedule:
        schedule = [(np.asarray(scene.hand.position, dtype=float), yaw, -1)] * int(round(hold / TIMESTEP))

    steps = len(schedule) + 1
    poses = np.zeros((steps, len(body_ids), 7))
    links = list(arm.links) if arm is not None else []
    link_index = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in links], dtype=int)
    link_poses = np.zeros((steps, len(links), 7))
    times = np.zeros(steps)
    frames: list[tuple[list[str], list[tuple[str, str]]]] = []
    grasps: list[tuple[float, str, str]] = []
    tracker = _Tracker(round(min_duration * _NS))
    held: str | None = None
    current = -2

    # per step, in arrays: entities as numbers (a pair as a * E + b, a < b); the geoms' entities change at a cut
    names = sorted(set(geom_entity) | set(cuttable))   # a cut's piece becomes an entity of its own
    coded: dict[str, Any] = {"entities": None}
    body_index = np.asarray(body_ids, dtype=int)
    rbound_other = model.geom_rbound[table_other]
    cavity: dict[tuple[str, str], tuple[np.ndarray, bool]] = {}   # (cover, object) -> (their poses, inside)
    # the last step's contact keys, touching pairs, raw state (contacts, hidden, uncut) and frame
    prev: dict[str, Any] = {"keys": None, "touch": None, "state": None, "frame": None}

    def codes() -> dict[str, Any]:
        if coded["entities"] != geom_entity:
            number = {e: n for n, e in enumerate(names)}
            g = np.array([number[e] for e in geom_entity])
            a, b = np.minimum(g[gi], g[gj]), np.maximum(g[gi], g[gj])
            coded.update(entities=list(geom_entity), geom=g, pair=np.where(a != b, a * len(names) + b, -1))
        return coded

    def record(k: int) -> None:
        t = data.time
        times[k] = t
        poses[k, :, :3] = data.xpos[body_index]
        poses[k, :, 3:] = data.xquat[body_index][:, [1, 2, 3, 0]]
        if links:
            link_poses[k, :, :3] = data.xpos[link_index]
            link_poses[k, :, 3:] = data.xquat[link_index][:, [1, 2, 3, 0]]
        c = codes()
        found: set[int] = set()
        if data.ncon:   # the contact arrays at once (a Python object per contact is the run's slowest part)
            con = data.contact
            close = con.dist < tolerance
            a, b = c["geom"][con.geom1[close]], c["geom"][con.geom2[close]]
            keep = a != b
            found.update((np.minimum(a, b) * len(names) + np.maximum(a, b))[keep].tolist())
        # MuJoCo lists only (nearly) penetrating pairs; resting and just-released contacts are measured
        gx = data.geom_xpos
        near = np.linalg.norm(gx[gi] - gx[gj], axis=1) - rsum < tolerance
        # the table's bounding sphere holds the whole scene: with it, only a geom that reaches down to its top
        near[on_table] &= gx[table_other, 2] - rbound_other < tolerance
        near &= c["pair"] >= 0
        for q in np.nonzero(near)[0].tolist():
            key = int(c["pair"][q])
            if key not in found and mujoco.mj_geomDistance(model, data, int(gi[q]), int(gj[q]), tolerance, None) < tolerance:
                found.add(key)
        n_names = len(names)
        keys = frozenset(found)
        if keys == prev["keys"]:   # the contacts of the last step (most steps): the same pairs of names
            touch = prev["touch"]
        else:
            touch = {frozenset((names[key // n_names], names[key % n_names])) for key in found}
        hidden = set()
        for cover in covers:
            if frozenset((cover.id, scene.table_id)) not in touch:
                continue
            cpose = poses[k, 1 + index[cover.id]]
            reach = math.hypot(cover.size[0], cover.size[1]) / 2   # a centre farther away is not in the cavity
            for o in scene.objects:
                if o.id != cover.id:
                    opose = poses[k, 1 + index[o.id]]
                    if math.hypot(opose[0] - cpose[0], opose[1] - cpose[1]) > reach:
                        continue
                    both = np.concatenate([cpose, opose])
                    last = cavity.get((cover.id, o.id))
                    if last is not None and np.array_equal(last[0], both):   # at rest: as at the last step
                        inside = last[1]
                    else:
                        inside = _inside_cavity(cover, o, cpose, opose)
                        cavity[(cover.id, o.id)] = (both, inside)
                    if inside:
                        hidden.add(o.id)
        state = (keys, frozenset(hidden), frozenset(uncut))
        t_ns = round(t * _NS)
        if state == prev["state"]:   # the raw state of the last step: its frame, and nothing new for the tracker
            frames.append(prev["frame"])
            if tracker.pending:
                tracker.tick(t_ns)
            return
        present = [e for e in entities if e not in hidden and e not in uncut]
        touching = sorted(tuple(sorted(p)) for p in touch if not (p & hidden))  # type: ignore[misc]
        frames.append((present, touching))  # type: ignore[arg-type]
        prev.update(keys=keys, touch=touch, state=state, frame=frames[-1])
        pset, tset = set(present), {frozenset(p) for p in touching}
        if tracker.first is None or pset != tracker.raw_present or tset != tracker.raw_touch:
            tracker.observe(t_ns, k, pset, tset, present)
        elif tracker.pending:
            tracker.tick(t_ns)

    record(0)
    for k, (p, y, mi) in enumerate(schedule, start=1):
        if mi != current:
            current = mi
            step = motions[mi] if mi >= 0 else None
            want = step.object if step is not None and step.grasp and step.kind == "move" else None
            if arm is not None:
                pass   # the gripper holds by friction: no weld
            elif held is not None and want != held:
                data.eq_active[weld[held]] = 0
                grasps.append((data.time, "release", held))
                held = None
            if arm is None and want is not None and held is None:
                _set_weld(mujoco, model, data, weld[want], body_ids[0], body_ids[1 + index[want]])
                data.eq_active[weld[want]] = 1
                grasps.append((data.time, "grasp", want))
                held = want
        if arm is not None:
            arm.control(data, k * TIMESTEP)
        else:
            data.mocap_pos[0] = p
            data.mocap_quat[0] = _quat_wxyz(yaw_quaternion(y))
            if second_schedule:
                data.mocap_pos[1] = second_schedule[k - 1][0]
                data.mocap_quat[1] = _quat_wxyz(yaw_quaternion(second_schedule[k - 1][1]))
        mujoco.mj_step(model, data)
        held_tool = scene.object(held) if held is not None and scene.object(held).tool else None
        if arm is not None and uncut:   # no weld: the arm holds a tool when its fingers touch it (friction)
            held_tool = next((scene.object(o) for pair in frames[-1][1] if hand in pair for o in pair
                              if o in tools), None)
        for piece in ([q for q in uncut] if held_tool is not None else []):
            assert held_tool is not None
            if _cut_through(data, held_tool, body_ids[1 + index[held_tool.id]], cuttable[piece],
                            body_ids[1 + index[cuttable[piece].id]], body_ids[1 + len(index) + list(cuttable).index(piece)]):
                data.eq_active[split_eq[piece]] = 0        # the blade has passed through: two bodies, two nodes
                uncut.discard(piece)
                for g in range(model.ngeom):
                    if int(model.geom_bodyid[g]) == body_ids[1 + len(index) + list(cuttable).index(piece)]:
                        geom_entity[g] = piece
                pair_keys = [frozenset((geom_entity[i], geom_entity[j])) for i, j in pairs]
                grasps.append((data.time, "split", cuttable[piece].id))
        record(k)
        if watch is not None:
            watch.step(data, k % _CLEARANCE_EVERY == 0)
    tracker.frames = steps
    sec = _build(tracker, {e: _role(scene, e) for e in tracker.order}, name, "/contacts", {"min_duration": min_duration})
    sec = sec.replace(nodes=[n._replace(label=_label(scene, n.id)) for n in sec.nodes],
                      meta={**sec.meta, "source": {**sec.meta["source"], "simulator": f"MuJoCo {mujoco.__version__}"}})
    result = RunResult(sec, times, poses, recorded, frames, starts, grasps, links=links,
                       link_poses=link_poses if links else None)
    if watch is not None:
        result.arm_contacts, result.arm_clearance = watch.contacts, watch.clearance
    result.wall_time = time.perf_counter() - started
    result.cpu_time = time.process_time() - cpu
    if log is not None:
        write_run_log(log, scene, motions, result, tolerance=tolerance)
    return result


def _schedule(motions: Sequence[Motion], hand: str | None, yaw: float, starts: list[float]) -> list[tuple[np.ndarray, float, int]]:
    """One hand's step schedule (position, yaw, index of the motion in ``motions``) from its segments
    (``hand``: the second hand's id; None: the scene's hand), minimum-jerk along each; ``starts`` gets their start times."""
    out: list[tuple[np.ndarray, float, int]] = []
    for mi, m in enumerate(motions):
        if m.hand != hand:
            continue
        n = max(1, int(round(m.duration / TIMESTEP)))
        starts[mi] = len(out) * TIMESTEP
        s0, s1, y0 = np.asarray(m.start, dtype=float), np.asarray(m.end, dtype=float), yaw
        for k in range(1, n + 1):
            s = _smooth(k / n)
            out.append((s0 + (s1 - s0) * s, _angle_lerp(y0, m.yaw, s), mi))
        yaw = m.yaw
    return out


def _role(scene: Scene, node: str) -> str:
    """The SEC role of a node of the scene: hand, background, tool (a grasped tool) or object (also a cut piece)."""
    if node in {h.id for h in scene.hands}:
        return "hand"
    if node == scene.table_id:
        return "background"
    return "tool" if node in scene.object_ids and scene.object(node).tool else "object"


def _label(scene: Scene, node: str) -> str | None:
    if node == scene.table_id:
        return scene.table_label or "table"
    if node in {h.id for h in scene.hands}:
        return "hand"
    cut = next((o for o in scene.objects if o.piece == node), None)
    return cut.label if cut is not None else scene.object(node).label


def _cut_through(data: Any, tool: SceneObject, tool_body: int, obj: SceneObject, first: int, second: int) -> bool:
    """Whether the held ``tool`` has passed through ``obj``'s cut: its lowest point within :data:`SPLIT_DEPTH` of
    the object's bottom, its centre in the gap between the halves (within the tool's half thickness and 4 mm)
    and over the object (within its half width of the halves' axis: a tool standing on the table anywhere on
    the cut plane's line has not passed through it)."""
    q = data.xquat[tool_body]
    placed = replace(tool, position=tuple(data.xpos[tool_body]), orientation=(q[1], q[2], q[3], q[0]))
    mid = (data.xpos[first] + data.xpos[second]) / 2
    axis = data.xpos[second] - data.xpos[first]
    axis[2] = 0.0
    if float(np.linalg.norm(axis)) < 1e-9:
        return False
    unit = axis / np.linalg.norm(axis)
    off = np.asarray(placed.position) - mid
    off[2] = 0.0
    across = abs(float(off @ unit))
    beside = float(np.linalg.norm(off - (off @ unit) * unit))
    bottom = float(min(data.xpos[first][2], data.xpos[second][2])) - obj.size[2] / 2
    return across <= SPLIT_GAP / 2 + 0.004 and beside <= obj.size[1] / 2 and placed.bottom <= bottom + SPLIT_DEPTH


def _set_weld(mujoco: Any, model: Any, data: Any, eq: int, hand_body: int, obj_body: int) -> None:
    """Set a weld's relative pose to the bodies' current one, so that switching it on does not jerk."""
    hp, hq = data.xpos[hand_body], data.xquat[hand_body]
    op, oq = data.xpos[obj_body], data.xquat[obj_body]
    inv = np.zeros(4)
    mujoco.mju_negQuat(inv, hq)
    rel = np.zeros(3)
    mujoco.mju_rotVecQuat(rel, op - hp, inv)
    rq = np.zeros(4)
    mujoco.mju_mulQuat(rq, inv, oq)
    model.eq_data[eq, 0:3] = 0.0
    model.eq_data[eq, 3:6] = rel
    model.eq_data[eq, 6:10] = rq
    model.eq_data[eq, 10] = 1.0


def write_run_log(path: str | os.PathLike[str], scene: Scene, motions: Sequence[Motion], result: RunResult,
                  *, tolerance: float = DEFAULT_TOLERANCE) -> None:
    """The MCAP log of a run (atomically: a failed write leaves what was at ``path``)."""
    import json

    from ..core.document import atomic_file
    from ..converters.mcap import _key_event_messages
    from ..converters.mcap_streams import LogWriter

    with atomic_file(path) as fh, LogWriter(fh) as w:
        contacts = w.channel("/contacts", mm.CONTACT_FRAME)
        tf = w.channel("/tf", mm.FRAME_TRANSFORMS)
        scene_ch = w.channel("/scene", "foxglove.SceneUpdate")
        events = w.channel("/key_events", mm.KEY_EVENT)
        motion_ch = w.channel("/motions", MOTION_SCHEMA)
        w.roles({e: _role(scene, e) for e in result.bodies + [scene.table_id]})
        w.geometry(_geometry(scene))
        w.metadata("sec.scene", {"scene": json.dumps(scene.to_dict())})
        geometry = None
        if result.links:   # the arm's links, hand and fingers in their bodies' frames
            from .robot import arm_geometry, two_arm_geometry

            both = scene.second_hand is not None and scene.second_hand.id in result.bodies
            geometry = two_arm_geometry(scene) if both else arm_geometry(scene)
        w.write(scene_ch, 0, {"deletions": [], "entities": scene_entities(scene, 0, geometry)})
        sec = result.sec
        ev_times = [round((e.time or 0.0) * _NS) for e in sec.events]
        ev_msgs = _key_event_messages(sec, ev_times)
        motion_ns = [round(t * _NS) for t in result.motion_starts]
        order = sorted(range(len(motions)), key=lambda i: (motion_ns[i], i))   # two hands' segments interleave
        ei = oi = 0
        for k, t in enumerate(result.times):
            t_ns = round(float(t) * _NS)
            while oi < len(order) and motion_ns[order[oi]] <= t_ns:
                mi = order[oi]
                w.write(motion_ch, t_ns, {"timestamp": mm.ns_stamp(t_ns), "index": mi, **motions[mi].to_dict()})
                oi += 1
            present, touching = result.frames[k]
            w.contact(contacts, t_ns, present, touching)
            stamp = mm.ns_stamp(t_ns)
            transforms = []
            for j, body in enumerate(result.bodies):
                p = result.poses[k, j]
                transforms.append({"timestamp": stamp, "parent_frame_id": "world", "child_frame_id": body,
                                   "translation": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
                                   "rotation": {"x": float(p[3]), "y": float(p[4]), "z": float(p[5]), "w": float(p[6])}})
            for j, body in enumerate(result.links):
                p = result.link_poses[k, j]  # type: ignore[index]
                transforms.append({"timestamp": stamp, "parent_frame_id": "world", "child_frame_id": body,
                                   "translation": {"x": float(p[0]), "y": float(p[1]), "z": float(p[2])},
                                   "rotation": {"x": float(p[3]), "y": float(p[4]), "z": float(p[5]), "w": float(p[6])}})
            transforms.append({"timestamp": stamp, "parent_frame_id": "world", "child_frame_id": scene.table_id,
                               "translation": {"x": 0.0, "y": 0.0, "z": -_TABLE_THICKNESS / 2},
                               "rotation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}})
            w.write(tf, t_ns, {"transforms": transforms})
            while ei < len(ev_msgs) and ev_times[ei] <= t_ns:
                w.write(events, ev_times[ei], ev_msgs[ei])
                ei += 1
        while ei < len(ev_msgs):
            w.write(events, ev_times[ei], ev_msgs[ei])
            ei += 1


def _geometry(scene: Scene) -> dict[str, dict[str, Any]]:
    """The ``sec.geometry`` record: bounding boxes, so ``sec extract`` can also work from the poses alone."""
    out: dict[str, dict[str, Any]] = {**{h.id: {"box": list(h.size)} for h in scene.hands},
                                      scene.table_id: {"box": [*scene.table_size, _TABLE_THICKNESS]}}
    for o in scene.objects:
        out[o.id] = {"box": list(o.size)}
        if o.piece is not None:
            out[o.piece] = {"box": [(o.size[0] - SPLIT_GAP) / 2, o.size[1], o.size[2]]}
    return out


@dataclass
class Execution:
    """A plan run in the simulator: the run, and how the executed SEC compares with the plan's expected SEC."""

    plan: Any
    run: RunResult
    equivalent: bool
    difference: str | None
    side_effects: list[str] = field(default_factory=list)
    requirements: list[dict[str, Any]] = field(default_factory=list)

    @property
    def executed(self) -> SEC:
        return self.run.sec

    @property
    def requirements_met(self) -> bool:
        """No checked requirement failed (one that could not be measured does not count against the run)."""
        return all(r["ok"] is not False for r in self.requirements)

    @property
    def arms_apart(self) -> bool:
        """No two arms touched each other in the run (one arm: true)."""
        return not self.run.arm_contacts

    @property
    def success(self) -> bool:
        """The executed SEC is the model's under the plan's bindings, every measured requirement is met and no
        two arms touched each other."""
        return self.equivalent and self.requirements_met and self.arms_apart

    def arm_contact_lines(self) -> list[str]:
        """Where and when the two arms touched each other, one line per pair of geoms (its first contact)."""
        return [f"the arms touch: {a} and {b} at t = {t:.3f} s at ({', '.join(f'{v:+.3f}' for v in p)}) m"
                for t, a, b, p in self.run.arm_contacts]

    def to_dict(self) -> dict[str, Any]:
        return {"hand": self.plan.hand, "success": self.success, "equivalent": self.equivalent, "difference": self.difference,
                "bindings": dict(self.plan.bindings), "side_effects": self.side_effects,
                "requirements": self.requirements,
                **({"arm_contacts": [{"time": round(t, 4), "geoms": [a, b], "position": list(p)}
                                     for t, a, b, p in self.run.arm_contacts],
                    "arm_clearance": {"distance": round(c[0], 5), "time": round(c[1], 4), "geoms": [c[2], c[3]]}}
                   if (c := self.run.arm_clearance) is not None else {}),
                "sim_time": round(self.run.sim_time, 6), "wall_time": round(self.run.wall_time, 6),
                "real_time_factor": round(self.run.sim_time / self.run.wall_time, 3) if self.run.wall_time else None,
                "executed_sec": to_document(self.executed)}


def simulate(plan: Any, log: str | os.PathLike[str] | None = None, **options: Any) -> Execution:
    """Run a :class:`~sec_format.execution.planning.Plan` in MuJoCo and check it (:mod:`.success`).

    The executed SEC is compared with the expected one under the plan's
    bindings (``equivalent``: the same rows of the same objects); rows of
    objects the model does not mention are ``side_effects``; the ontology's
    requirements the plan carries are measured (``requirements``). A plan
    outside :data:`~sec_format.execution.planning.BOUNDS` raises
    :class:`~sec_format.execution.planning.PlanError` before anything runs.
    """
    from .planning import PlanError, plan_errors
    from .success import check_requirements, first_difference, side_effects

    bad = plan_errors(plan)
    if bad:
        raise PlanError(bad)
    driver = plan.arm.driver(plan.scene) if plan.arm is not None else None
    if getattr(plan, "second_arm", None) is not None:
        from .arm_bimanual import TwoArmDriver

        driver = TwoArmDriver.of(plan.scene, plan.arm, plan.second_arm)
    run = run_motions(plan.scene, plan.motions, log=log, name=f"{plan.scene.id or 'run'}-executed", arm=driver,
                      **options)
    diff = first_difference(plan.expected, run.sec)
    return Execution(plan, run, diff is None, diff, side_effects(plan.expected, run.sec), check_requirements(plan, run))
