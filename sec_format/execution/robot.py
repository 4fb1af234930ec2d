"""The robot arm: the Franka Emika Panda with its hand, as package data, and the scene model it runs in.

``robots/panda.xml`` (package data, read with :mod:`importlib.resources`) is
the Panda written as MJCF from Franka's published kinematics and limits (its
header comment names the sources). :func:`arm_mjcf` puts it into a scene's
MJCF (:func:`~sec_format.execution.mujoco_sim.build_mjcf` without the floating
palm): the base stands beside the table's near long side (:func:`base_pose`),
clear of the table, so the arm touches the table only with what it puts on it.
:data:`PANDA` holds the limits the planner and the plan checks use.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import cache, lru_cache
from importlib import resources
from typing import Any, Sequence

from .scene import Scene

__all__ = ["Robot", "PANDA", "robot_xml", "arm_mjcf", "base_pose", "body_names", "model_for", "kinematic_model", "require",
           "BASE_CLEARANCE", "WORKSPACE", "in_workspace", "arm_geometry", "arm_view", "two_arm_mjcf", "arm_bodies",
           "two_arm_geometry", "ARM_CONTACT_BITS", "hand_box", "geom_size",
           "wrist_radius"]

#: m between the base's footprint and the table's edge
BASE_CLEARANCE = 0.01
#: m from the base's axis (in the table plane) between which the Panda reaches the table top with the fingers
#: down from above, with a margin: closer in, the arm folds against its joint limits (the IK finds no pose
#: 0.2 m from the base at approach height); farther out, it stretches past 0.8 m
WORKSPACE = (0.35, 0.75)


@dataclass(frozen=True)
class Robot:
    """A serial arm with a parallel-jaw gripper: joint names and limits, the gripper's range and force."""

    name: str
    file: str
    joint_names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    max_velocity: tuple[float, ...]
    max_acceleration: tuple[float, ...]
    max_jerk: tuple[float, ...]
    max_torque: tuple[float, ...]
    home: tuple[float, ...]
    max_width: float
    grasp_force: float
    base_radius: float
    tcp: str = "tcp"
    # the closed fingers as a block around the TCP (m): along the hand's x (the push face), y, and from the tips up
    finger_block: tuple[float, float, float] = (0.018, 0.024, 0.018)
    tip_below_tcp: float = 0.009
    # bodies of the robot (their geoms are all the SEC's hand node)
    bodies: tuple[str, ...] = ()
    gripper_actuator: str = "gripper"

    @property
    def dof(self) -> int:
        return len(self.joint_names)


PANDA = Robot(
    name="franka_panda", file="panda.xml",
    joint_names=tuple(f"joint{i}" for i in range(1, 8)),
    lower=(-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973),
    upper=(2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973),
    max_velocity=(2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61),
    max_acceleration=(15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0),
    max_jerk=(7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0),
    max_torque=(87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0),
    home=(0.0, -math.pi / 4, 0.0, -3 * math.pi / 4, 0.0, math.pi / 2, math.pi / 4),
    max_width=0.08, grasp_force=70.0, base_radius=0.06,
    bodies=("link0", "link1", "link2", "link3", "link4", "link5", "link6", "link7", "hand", "left_finger",
            "right_finger"))


@cache
def robot_xml(robot: Robot = PANDA) -> str:
    """The robot's MJCF text, from the package data."""
    return (resources.files("sec_format.execution") / "robots" / robot.file).read_text(encoding="utf-8")


def require(module: str) -> Any:
    """One of the arm's libraries (``mink``, ``ruckig``), or a clear error naming the extra to install."""
    import importlib

    from ..core.errors import Location, ReadError

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ReadError(f"the arm needs {module} (with mink and ruckig): pip install 'sec-format[sim]'", Location(),
                        "missing-dependency") from None


def base_pose(scene: Scene, robot: Robot = PANDA) -> tuple[tuple[float, float, float], float]:
    """Where the arm's base stands: beside the table's -y edge (x of the scene's ``hand.base``, or 0), facing +y.

    A hand whose ``base`` lies beyond the table's +y edge (the second arm of a bimanual scene, :func:`arm_view`)
    stands beside that edge, facing -y.
    """
    x = scene.hand.base[0] if scene.hand.base is not None else 0.0
    y = scene.table_size[1] / 2 + robot.base_radius + BASE_CLEARANCE
    if scene.hand.base is not None and scene.hand.base[1] > scene.table_size[1] / 2:
        return (float(x), float(y), 0.0), -math.pi / 2
    return (float(x), float(-y), 0.0), math.pi / 2


def arm_view(scene: Scene, hand: str | None = None) -> Scene:
    """The scene as one arm of a bimanual scene sees it: its hand as the scene's hand, no second hand.

    ``hand`` None (or the scene's hand id): the first arm, beside the table's -y edge. The second hand's id:
    the second arm, beside the +y edge at the x of its ``base`` (:func:`base_pose`), facing the first across the
    table, whichever side the scene's ``base`` gives (it is the floating palm's reach sphere).
    """
    from dataclasses import replace

    if hand is None or hand == scene.hand.id:
        return replace(scene, second_hand=None)
    other = scene.second_hand
    if other is None or other.id != hand:
        raise ValueError(f"the scene has no second hand {hand!r}")
    x = other.base[0] if other.base is not None else 0.0
    far = scene.table_size[1] / 2 + 0.05
    return replace(scene, hand=replace(other, base=(float(x), far, 0.0)), second_hand=None)


def in_workspace(scene: Scene, point: Sequence[float], robot: "Robot | None" = None) -> bool:
    """Whether ``point`` (x, y) lies in :data:`WORKSPACE` of the arm standing at the scene's :func:`base_pose`."""
    (bx, by, _), _ = base_pose(scene, robot or PANDA)
    return WORKSPACE[0] <= math.hypot(point[0] - bx, point[1] - by) <= WORKSPACE[1]


def _quat_z(yaw: float) -> str:
    return f"{math.cos(yaw / 2):.9g} 0 0 {math.sin(yaw / 2):.9g}"


def arm_mjcf(scene: Scene, robot: Robot = PANDA, scene_xml: str | None = None) -> str:
    """The MJCF of a scene with the arm in place of the floating palm (its hand body named as the scene's hand).

    ``scene_xml`` is the scene's MJCF without the palm
    (``mujoco_sim.build_mjcf(scene, floating_hand=False)``); without it, the
    table alone (the model the IK works on: objects are not obstacles there).
    """
    return _with_arms(scene, robot, scene_xml, [(scene.hand.id, "", base_pose(scene, robot))], robot.name)


def two_arm_mjcf(scene: Scene, robot: Robot = PANDA, scene_xml: str | None = None) -> str:
    """The MJCF of a bimanual scene with one arm per hand (:func:`arm_view` places them).

    Every name of an arm (bodies, joints, geoms, sites, tendon, equality, actuators) is prefixed with its hand's
    id and a slash (``hand2/joint1``), except its hand body and hand geom, which carry the hand's id: the SEC's
    hand node. The arms collide with each other (:data:`ARM_CONTACT_BITS`), each with the table and the objects,
    neither with itself (as one arm in :func:`arm_mjcf`). ``scene_xml`` as for :func:`arm_mjcf`.
    """
    arms = [(h.id, f"{h.id}/", base_pose(arm_view(scene, h.id), robot)) for h in scene.hands]
    return _with_arms(scene, robot, scene_xml, arms, f"2x{robot.name}")


#: the contact bits of each arm of a two-arm model (contype, conaffinity): as ``panda.xml``'s (2, 1), so every arm
#: touches the table and the objects and none touches itself, plus one bit of its own in its contype that only the
#: other arm's conaffinity has: arm A's geoms collide with arm B's (MuJoCo: contype_a & conaffinity_b or the reverse)
ARM_CONTACT_BITS = ((2 | 4, 1 | 8), (2 | 8, 1 | 4))


def geom_size(robot: Robot, name: str) -> tuple[float, ...]:
    """The ``size`` of the robot's geom ``name`` in its MJCF (half sizes of a box, the radius of a cylinder)."""
    geom = ET.fromstring(robot_xml(robot)).find(f".//geom[@name='{name}']")
    assert geom is not None, name
    return tuple(float(v) for v in geom.get("size", "").split())


def hand_box(robot: Robot = PANDA) -> tuple[float, float, float]:
    """The half sizes (m) of the robot's hand geom (the Franka Hand's body without the fingers), from its MJCF:
    x across the fingers' pads, y along their opening (20 cm across for the Panda), z up the hand."""
    hx, hy, hz = geom_size(robot, "hand")
    return hx, hy, hz


def wrist_radius(robot: Robot = PANDA) -> float:
    """The radius (m) of the robot's last link (the wrist just above the hand: 4.5 cm for the Panda), from its MJCF."""
    return geom_size(robot, "link7")[0]


def _rename(tree: ET.Element, prefix: str, hand: str) -> None:
    """Prefix every name and name reference of a robot's MJCF (the hand body and geom: ``hand``)."""
    for el in tree.iter():
        for attr in ("name", "joint", "joint1", "joint2", "tendon", "site"):
            v = el.get(attr)
            if v is not None:
                el.set(attr, hand if attr == "name" and v == "hand" and el.tag in ("body", "geom") else prefix + v)


def _with_arms(scene: Scene, robot: Robot, scene_xml: str | None,
               arms: Sequence[tuple[str, str, tuple[tuple[float, float, float], float]]], name: str) -> str:
    """The scene's MJCF with one robot per (hand id, name prefix, base pose) of ``arms``."""
    if scene_xml is None:
        tx, ty = scene.table_size[0] / 2, scene.table_size[1] / 2
        scene_xml = (f'<mujoco model="{scene.id or "scene"}"><option timestep="0.002" gravity="0 0 -9.81"/><worldbody>'
                     f'<geom name="{scene.table_id}" type="box" pos="0 0 -0.02" size="{tx:.6g} {ty:.6g} 0.02"/>'
                     '</worldbody></mujoco>')
    root = ET.fromstring(scene_xml)
    first = ET.fromstring(robot_xml(robot))
    option = root.find("option")
    if option is not None:   # the solver options a friction grasp wants (elliptic cones, a stiff friction)
        option.set("integrator", "implicitfast")
        option.set("cone", "elliptic")
        option.set("impratio", "10")
    root.insert(0, first.find("default"))  # type: ignore[arg-type]
    root.insert(0, first.find("compiler"))  # type: ignore[arg-type]   # joint ranges in radians
    world = root.find("worldbody")
    assert world is not None
    for i, (hand_id, prefix, (pos, yaw)) in enumerate(arms):
        arm = ET.fromstring(robot_xml(robot))
        for tag in ("worldbody", "tendon", "equality", "actuator"):
            el = arm.find(tag)
            if el is not None:
                _rename(el, prefix, hand_id)
        if len(arms) == 2:   # the two arms collide with each other (not each with itself): ARM_CONTACT_BITS
            contype, conaffinity = ARM_CONTACT_BITS[i]
            for geom in arm.iter("geom"):
                geom.set("contype", str(contype))
                geom.set("conaffinity", str(conaffinity))
        link0 = arm.find("worldbody/body")
        assert link0 is not None
        link0.set("pos", " ".join(f"{v:.9g}" for v in pos))
        link0.set("quat", _quat_z(yaw))
        world.append(link0)
        for tag in ("tendon", "equality", "actuator"):
            el = arm.find(tag)
            if el is not None:
                existing = root.find(tag)
                if existing is None:
                    root.append(el)
                else:
                    existing.extend(list(el))
    root.set("model", f"{scene.id or 'scene'}+{name}")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


def body_names(robot: Robot, scene: Scene) -> set[str]:
    """The robot's body names in the scene model (its hand body carries the scene's hand id)."""
    return arm_bodies(robot, "", scene.hand.id)


def arm_bodies(robot: Robot, prefix: str, hand: str) -> set[str]:
    """An arm's body names in a model whose names it prefixes with ``prefix`` (its hand body: ``hand``)."""
    return {hand if b == "hand" else prefix + b for b in robot.bodies}


def model_for(scene: Scene, robot: Robot = PANDA, scene_xml: str | None = None) -> Any:
    """A compiled ``mujoco.MjModel`` of :func:`arm_mjcf` (the caller's own: it may change it)."""
    import mujoco

    return mujoco.MjModel.from_xml_string(arm_mjcf(scene, robot, scene_xml))


def kinematic_model(scene: Scene, robot: Robot = PANDA) -> Any:
    """The compiled table-and-arm model of :func:`arm_mjcf` without objects, shared by everyone who asks for the
    same MJCF: read it, never change it. A plan's IK (each yaw it tries) and its forward-kinematics check need
    the same model; compiling it once per plan instead of three times is what this saves."""
    return _compiled(arm_mjcf(scene, robot))


@lru_cache(maxsize=8)
def _compiled(mjcf: str) -> Any:
    import mujoco

    return mujoco.MjModel.from_xml_string(mjcf)


#: a robot geom as drawn: body, type, size, position and orientation (x y z w) in the body, rgba
ArmGeom = tuple[str, str, tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]


def arm_geometry(scene: Scene, robot: Robot = PANDA) -> list[ArmGeom]:
    """The robot's geoms as drawn: (body, type, size, position and orientation (x y z w) in the body, rgba).

    ``type`` is MuJoCo's (``box``, ``capsule``, ``cylinder``, ``sphere``) with its ``size`` (half sizes; radius
    and half length): what Foxglove draws of the arm in the bodies' frames, which a run's ``/tf`` moves.
    """
    return _geometry(model_for(scene, robot), body_names(robot, scene))


def two_arm_geometry(scene: Scene, robot: Robot = PANDA) -> list[ArmGeom]:
    """Both arms' geoms of a bimanual scene (:func:`two_arm_mjcf`'s names), as :func:`arm_geometry` draws one."""
    import mujoco

    names = set().union(*(arm_bodies(robot, f"{h.id}/", h.id) for h in scene.hands))
    return _geometry(mujoco.MjModel.from_xml_string(two_arm_mjcf(scene, robot)), names)


def _geometry(model: Any, names: set[str]) -> list[ArmGeom]:
    """The drawable geoms of the bodies ``names`` of a compiled model."""
    import mujoco

    kinds = {int(mujoco.mjtGeom.mjGEOM_BOX): "box", int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
             int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere"}
    out: list[ArmGeom] = []
    for g in range(model.ngeom):
        body = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, int(model.geom_bodyid[g]))
        kind = kinds.get(int(model.geom_type[g]))
        if body in names and kind is not None:
            w, x, y, z = (float(v) for v in model.geom_quat[g])
            out.append((body, kind, tuple(float(v) for v in model.geom_size[g]), tuple(float(v) for v in model.geom_pos[g]),
                        (x, y, z, w), tuple(float(v) for v in model.geom_rgba[g])))
    return out
