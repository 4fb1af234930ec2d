"""Seeded random table-top scenes and scripted demonstrations of six manipulations.

A *scripted demonstration* is what a teacher would show: a scene with random
positions and orientations (seeded) and the hand motions that do the action
in it, chosen by hand-written rules (push the cube until it meets the block,
lift the cup and put it over the token, ...). Run in the simulator they give
the observations a model SEC and its spatial anchors are learned from
(``sec demonstrate``); :func:`random_scene` alone gives the new scenes a
learned model is planned for.

=================  ==========================  =================================================
action             instantiation (ontology)    scene
=================  ==========================  =================================================
``push``           PushPull (Rearrange)        a cube, pushed about 15 cm along +x (+-20 deg)
``push-together``  PushTogether (Construct)    a cube pushed until it touches a block (Fig. 11)
``put-on-top``     PutOnTop (Construct)        a cube put on a wider base
``take-down``      TakeDownPickAndPlace        a cube on a base, put on the table beside it
``put-over``       PutOver (Hide)              a cup (cover) put over a small token
``uncover``        UncoverPickAndPlace (Break) a cup over a token, lifted off and put aside
``push-down``      PushDown (TakeDown)         a cube on a base, pushed off it onto the table
``push-from-x-to-y`` PushFromXToY (Construct)  a cube pushed from one slab (x) onto the next (y, along +x)
``put-inside``     PutInside (Construct)       a cube put into an open-topped container
``cut``            Cut (Destroy)               a knife, grasped, cuts a loaf in two and is put back
``chop``           Chop (Destroy)              a cleaver, grasped, chops a loaf in two in one fast stroke
``stir``           Stir (Rearrange)            a spoon, grasped, stirred twice round the bottom of a bowl
``hold-and-cut``   Cut (Destroy), bimanual     cut, while a second hand holds the loaf down (:mod:`.bimanual`)
=================  ==========================  =================================================

The tools stand on the table (a blade on its edge, a spoon upright) where the
hand can grasp them from above; they are marked ``"tool": true`` and the
loaf ``"piece": "bread-2"`` (:mod:`.tools`, :func:`~sec_format.execution.mujoco_sim.build_mjcf`).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Callable

import numpy as np

from .motion import Motion
from .motion_builders import carry_motions, push_motions
from .scene import Hand, Scene, SceneObject, yaw_quaternion
from .tools import stir_circle, tool_motions, use_yaw

__all__ = ["ACTIONS", "INSTANTIATIONS", "random_scene", "make_scene", "demonstration", "MAX_DISTRACTORS", "in_arm_workspace",
           "random_physics", "MASS_RANGE", "FRICTION_RANGE"]

#: the most distractors a scene gets (there is room for them clear of every action's path)
MAX_DISTRACTORS = 8
_KEEP_OUT = 0.14    # m between a distractor's edge and the path the action moves things along
#: the cup (put over, uncover): 6 cm across, so the arm's gripper (8 cm open) grasps it by its walls; its
#: cavity (4.8 cm, 6 mm walls) holds the 2.5 cm token turned any way and 4 mm off its centre (uncover)
_CUP = (0.06, 0.06, 0.07)
_TOKEN = (0.025, 0.025, 0.025)
#: the knife of a cut: a blade 14 cm long, 4 mm thick, 7 cm high (standing on its edge)
_KNIFE = (0.14, 0.004, 0.07)
#: the loaf of hold and cut (m): 36 cm long, a demi-baguette's length (a baguette is 55-65 cm long), with the cut's
#: loaf's cross-section (7 x 4.5 cm); long enough that a Panda holds its end clear of the one that cuts its middle
#: (:func:`~sec_format.execution.bimanual.hold_distance`: 16.5 cm from the cut, plus the closed fingers)
LONG_LOAF = (0.36, 0.07, 0.045)

#: action name -> the ontology instantiation it demonstrates
INSTANTIATIONS: dict[str, str] = {
    "push": "PushPull", "push-together": "PushTogether", "put-on-top": "PutOnTop",
    "take-down": "TakeDownPickAndPlace", "put-over": "PutOver", "uncover": "UncoverPickAndPlace",
    "push-down": "PushDown", "push-from-x-to-y": "PushFromXToY", "put-inside": "PutInside", "cut": "Cut", "chop": "Chop", "stir": "Stir",
    "hold-and-cut": "Cut",
}
ACTIONS = tuple(INSTANTIATIONS)


def _obj(oid: str, label: str, shape: str, size: tuple[float, float, float], xy: np.ndarray, z: float,
         yaw: float, **kw: float) -> SceneObject:
    return SceneObject(oid, shape, size, (float(xy[0]), float(xy[1]), z), yaw_quaternion(yaw), label, **kw)  # type: ignore[arg-type]


def _hand(rng: np.random.Generator) -> Hand:
    p = (float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.25, -0.15)), float(rng.uniform(0.25, 0.3)))
    return Hand(p, base=(0.0, -0.45, 0.0), reach=0.85)


def _xyz(xy: np.ndarray, z: float) -> tuple[float, float, float]:
    return (float(xy[0]), float(xy[1]), z)


def _xy(rng: np.random.Generator, r: float = 0.12) -> np.ndarray:
    return rng.uniform(-r, r, size=2)


def _angle(rng: np.random.Generator) -> float:
    return float(rng.uniform(-math.pi, math.pi))


def _unit(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    ab = b - a
    t = float(np.clip((p - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * ab)))


def _path(action: str, objects: list[SceneObject]) -> tuple[np.ndarray, np.ndarray]:
    """Where the action moves the hand and the objects near the table, as a segment in the table plane.

    Pushes come from behind the pushed object; take-down, uncover and push put
    or push the object about 15-20 cm along the scene's +x (what the
    demonstrations teach); the others move between their two objects.
    """
    first = np.asarray(objects[0].position[:2])
    if action in ("push", "take-down", "uncover", "push-down", "push-from-x-to-y"):
        return first - np.array([0.12, 0.0]), first + np.array([0.26, 0.0])
    second = np.asarray(objects[1].position[:2])
    d = (second - first) / max(float(np.linalg.norm(second - first)), 1e-9)
    return first - d * 0.12, second + d * (0.12 if action == "hold-and-cut" else 0.05)


def _paths(action: str, objects: list[SceneObject]) -> list[tuple[np.ndarray, np.ndarray]]:
    """The segments a distractor keeps clear of: :func:`_path`; in hold and cut also the long loaf from end to end
    and on to where the holding hand comes from (:func:`_hold_and_cut_objects`)."""
    out = [_path(action, objects)]
    if action == "hold-and-cut":
        loaf = objects[1]
        along = _unit(loaf.yaw) * (loaf.size[0] / 2)
        centre = np.asarray(loaf.position[:2])
        out.append((centre + along, centre - along * 1.3))
    return out


def _distractors(action: str, objects: list[SceneObject], count: int, rng: np.random.Generator) -> list[SceneObject]:
    """``count`` bystanders (boxes and upright cylinders) clear of the action's paths and of each other."""
    paths = _paths(action, objects)
    out: list[SceneObject] = []
    for i in range(count):
        for _ in range(200):
            if rng.uniform() < 0.5:
                size = (float(rng.uniform(0.03, 0.05)), float(rng.uniform(0.03, 0.05)), float(rng.uniform(0.05, 0.09)))
                kind, shape = "box", "box"
            else:
                d = float(rng.uniform(0.04, 0.06))
                size, kind, shape = (d, d, float(rng.uniform(0.05, 0.1))), "cylinder", "cylinder"
            xy = np.array([rng.uniform(-0.4, 0.4), rng.uniform(-0.3, 0.3)])
            radius = math.hypot(size[0], size[1]) / 2
            if any(_segment_distance(xy, a, b) < _KEEP_OUT + radius for a, b in paths):
                continue
            if any(np.linalg.norm(xy - np.asarray(o.position[:2])) < 0.1 + radius for o in [*objects, *out]):
                continue
            out.append(_obj(f"{kind}{i + 1}", kind, shape, size, xy, size[2] / 2, _angle(rng)))  # type: ignore[arg-type]
            break
        else:
            raise ValueError(f"no room for distractor {i + 1} of {count} in the {action} scene")
    return out


def make_scene(action: str, seed: int = 0, distractors: int = 0) -> Scene:
    """A valid random scene for ``action`` (seeded) with ``distractors`` bystanders: ``sec scene``.

    The action's objects are those of :func:`random_scene` for the same seed
    when they, and the path the action moves things along, lie in the arm's
    :data:`~sec_format.execution.robot.WORKSPACE` (:func:`in_arm_workspace`);
    otherwise those of the first further draw of the seed (``attempt`` 1, 2,
    ...) that does. The distractors stand clear of where the action moves
    things. Masses and frictions are random (:func:`random_physics`: the same seed, the same ones). The scene
    passes :func:`~sec_format.execution.scene.scene_from_dict`'s checks.
    """
    from .scene import scene_from_dict

    if not 0 <= distractors <= MAX_DISTRACTORS:
        raise ValueError(f"distractors must be 0 to {MAX_DISTRACTORS}, not {distractors}")
    for attempt in range(_ATTEMPTS):
        scene = random_scene(action, seed, distractors=distractors, attempt=attempt)
        if in_arm_workspace(action, scene):
            break
    else:   # pragma: no cover - the draws land in the workspace about two times in three
        raise ValueError(f"no {action} scene within the arm's workspace in {_ATTEMPTS} draws of seed {seed}")
    scene = random_physics(scene, np.random.default_rng([seed, ACTIONS.index(action), 4]))
    return scene_from_dict(scene.to_dict(), f"<{action} scene, seed {seed}>")


#: the range (kg) of an object's mass in :func:`make_scene`'s scenes
MASS_RANGE = (0.05, 0.5)
#: the range of the (sliding) friction coefficient of every object and of the table in :func:`make_scene`'s scenes
FRICTION_RANGE = (0.4, 1.0)
#: densities (kg/m^3) the masses come from: table-top things (wood, plastic, a filled carton, ceramics) and tools
#: (plastic to steel; a tool's box is its blade or shaft, solid)
_DENSITY = (400.0, 2000.0)
_TOOL_DENSITY = (1000.0, 7800.0)


def _solid_volume(o: SceneObject) -> float:
    """The volume (m^3) of ``o``'s material: its box, less the cavity of a cover or a container."""
    sx, sy, sz = o.size
    if o.shape in ("cover", "container"):
        return sx * sy * sz - max(sx - 2 * o.wall, 0.0) * max(sy - 2 * o.wall, 0.0) * max(sz - o.wall, 0.0)
    if o.shape == "cylinder":
        return math.pi * sx * sy / 4 * sz
    return sx * sy * sz


def random_physics(scene: Scene, rng: np.random.Generator) -> Scene:
    """``scene`` with random masses and frictions: each object's mass its material's volume times a random
    density (:data:`_DENSITY`, tools :data:`_TOOL_DENSITY`) within :data:`MASS_RANGE`, each object's and the
    table's friction uniform in :data:`FRICTION_RANGE` (MuJoCo takes the larger of two touching geoms')."""
    objects = []
    for o in scene.objects:
        density = float(rng.uniform(*(_TOOL_DENSITY if o.tool else _DENSITY)))
        mass = float(np.clip(density * _solid_volume(o), *MASS_RANGE))
        objects.append(replace(o, mass=round(mass, 4), friction=round(float(rng.uniform(*FRICTION_RANGE)), 3)))
    return replace(scene, objects=tuple(objects), table_friction=round(float(rng.uniform(*FRICTION_RANGE)), 3))


#: draws of a seed :func:`make_scene` tries for a scene in the arm's workspace
_ATTEMPTS = 100


def in_arm_workspace(action: str, scene: Scene) -> bool:
    """Whether the objects of ``action`` in ``scene`` and the ends of its path (:func:`_path`: where the hand
    comes from and things go) lie in the arm's :data:`~sec_format.execution.robot.WORKSPACE`."""
    from .robot import in_workspace

    main = [o for o in scene.objects if not o.id.startswith(("box", "cylinder"))]
    points = [o.position[:2] for o in main] + [tuple(p) for p in _path(action, main)]
    if action == "hold-and-cut" and scene.second_hand is not None:   # and the end the second arm holds, in its reach
        from .bimanual import hold_and_cut_point
        from .robot import arm_view

        held = hold_and_cut_point(scene, main[1])
        return all(in_workspace(scene, p) for p in [o.position[:2] for o in main]) and \
            in_workspace(arm_view(scene, scene.second_hand.id), [float(v) for v in held[:2]])
    return all(in_workspace(scene, p) for p in points)


def random_scene(action: str, seed: int, distractor: bool = False, distractors: int = 0, attempt: int = 0) -> Scene:
    """A scene for ``action`` with seeded random positions and orientations (yaw) of its objects.

    ``distractors`` bystanders (``distractor=True``: one) stand clear of the action's path; ``attempt`` > 0
    draws the seed's scene again, differently (:func:`make_scene`).
    """
    if action not in INSTANTIATIONS:
        raise ValueError(f"unknown action {action!r}; one of {', '.join(ACTIONS)}")
    rng = np.random.default_rng([seed, ACTIONS.index(action)] + ([3, attempt] if attempt else []))
    hand = _hand(rng)
    c = _xy(rng)
    objects: list[SceneObject]
    second: Hand | None = None
    if action == "push":
        objects = [_obj("cube", "cube", "box", (0.05, 0.05, 0.05), c - np.array([0.08, 0.0]), 0.025, _angle(rng))]
    elif action == "push-together":
        a = _angle(rng)
        dist = float(rng.uniform(0.14, 0.24))
        objects = [_obj("cube", "cube", "box", (0.05, 0.05, 0.05), c - _unit(a) * dist / 2, 0.025, _angle(rng)),
                   _obj("block", "block", "box", (0.06, 0.08, 0.06), c + _unit(a) * dist / 2, 0.03, _angle(rng),
                        mass=0.3)]
    elif action == "put-on-top":
        a = _angle(rng)
        dist = float(rng.uniform(0.16, 0.24))
        objects = [_obj("cube", "cube", "box", (0.04, 0.04, 0.04), c - _unit(a) * dist / 2, 0.02, _angle(rng)),
                   _obj("base", "base", "box", (0.1, 0.1, 0.04), c + _unit(a) * dist / 2, 0.02, _angle(rng), mass=0.5)]
    elif action == "take-down":
        objects = [_obj("cube", "cube", "box", (0.04, 0.04, 0.04), c + rng.uniform(-0.01, 0.01, 2), 0.06, _angle(rng)),
                   _obj("base", "base", "box", (0.1, 0.1, 0.04), c, 0.02, _angle(rng), mass=0.5)]
    elif action == "put-over":
        a = _angle(rng)
        dist = float(rng.uniform(0.18, 0.26))
        objects = [_obj("cup", "cup", "cover", _CUP, c - _unit(a) * dist / 2, _CUP[2] / 2, _angle(rng),
                        mass=0.15, wall=0.006),
                   _obj("token", "token", "box", _TOKEN, c + _unit(a) * dist / 2, _TOKEN[2] / 2, _angle(rng))]
    elif action == "push-down":
        # a low base (2 cm): the palm still touches the cube when it lands on the table beside it
        objects = [_obj("cube", "cube", "box", (0.04, 0.04, 0.04), c + rng.uniform(-0.01, 0.01, 2), 0.04, _angle(rng)),
                   _obj("base", "base", "box", (0.1, 0.1, 0.02), c, 0.01, _angle(rng), mass=0.5)]
    elif action == "push-from-x-to-y":
        # two slabs 2 cm high side by side along the scene's x (1 mm apart), the cube on the first
        yaw = float(rng.uniform(-0.25, 0.25))
        step = _unit(yaw) * 0.101
        objects = [_obj("cube", "cube", "box", (0.04, 0.04, 0.04), c - step / 2 + rng.uniform(-0.01, 0.01, 2), 0.04,
                        _angle(rng)),
                   _obj("x", "slab x", "box", (0.1, 0.1, 0.02), c - step / 2, 0.01, yaw, mass=0.5),
                   _obj("y", "slab y", "box", (0.1, 0.1, 0.02), c + step / 2, 0.01, yaw, mass=0.5)]
    elif action == "put-inside":
        a = _angle(rng)
        dist = float(rng.uniform(0.18, 0.24))
        objects = [_obj("cube", "cube", "box", (0.04, 0.04, 0.04), c - _unit(a) * dist / 2, 0.02, _angle(rng)),
                   _obj("bin", "bin", "container", (0.11, 0.11, 0.04), c + _unit(a) * dist / 2, 0.02, _angle(rng),
                        mass=0.4, wall=0.01)]
    elif action == "hold-and-cut":   # drawn until both arms reach their parts (the demonstrations' scenes too)
        for _ in range(_ATTEMPTS):
            objects, second = _hold_and_cut_objects(rng)
            if in_arm_workspace(action, Scene(tuple(objects), hand, second_hand=second)):
                break
    elif action in ("cut", "chop"):
        a = _angle(rng)
        dist = float(rng.uniform(0.17, 0.23))
        knife = action == "cut"
        blade = _KNIFE if knife else (0.12, 0.004, 0.08)
        objects = [SceneObject(knife and "knife" or "cleaver", "box", blade,
                               _xyz(c - _unit(a) * dist / 2, blade[2] / 2), yaw_quaternion(_angle(rng)),
                               knife and "knife" or "cleaver", mass=0.1, friction=1.0, tool=True),
                   SceneObject("bread", "box", (0.1, 0.07, 0.045), _xyz(c + _unit(a) * dist / 2, 0.0225),
                               yaw_quaternion(_angle(rng)), "bread", mass=0.2, friction=0.8, piece="bread-2")]
    elif action == "stir":
        a = _angle(rng)
        dist = float(rng.uniform(0.17, 0.23))
        objects = [SceneObject("spoon", "box", (0.012, 0.012, 0.12), _xyz(c - _unit(a) * dist / 2, 0.06),
                               yaw_quaternion(_angle(rng)), "spoon", mass=0.05, friction=0.3, tool=True),
                   _obj("bowl", "bowl", "container", (0.12, 0.12, 0.05), c + _unit(a) * dist / 2, 0.025, _angle(rng),
                        mass=0.5, wall=0.006, friction=1.0)]
    else:  # uncover
        yaw = _angle(rng)
        objects = [_obj("cup", "cup", "cover", _CUP, c, _CUP[2] / 2, yaw, mass=0.15, wall=0.006),
                   _obj("token", "token", "box", _TOKEN, c + rng.uniform(-0.004, 0.004, 2), _TOKEN[2] / 2,
                        yaw + float(rng.uniform(-0.3, 0.3)))]
    count = max(distractors, 1 if distractor else 0)
    if count:
        objects += _distractors(action, objects, count, np.random.default_rng([seed, ACTIONS.index(action), 2]))
    return Scene(tuple(objects), hand, id=f"{action}-{seed:03d}", second_hand=second)


def _hold_and_cut_objects(rng: np.random.Generator) -> tuple[list[SceneObject], Hand]:
    """The knife, the long loaf (:data:`LONG_LOAF`) and the holding hand of a hold-and-cut scene.

    The loaf's first half (its -x) points to the second arm's side of the table (+y, within 0.8 rad), where that
    arm holds its end; the cut is in its middle, in the first arm's reach. The knife stands beside the loaf's
    middle on either side; the second hand starts above and beyond the end it will hold.
    """
    yaw = -math.pi / 2 + float(rng.uniform(-0.8, 0.8))
    along, across = _unit(yaw), _unit(yaw + math.pi / 2)
    centre = np.array([rng.uniform(-0.15, 0.15), rng.uniform(-0.12, 0.0)])
    side = 1.0 if rng.uniform() < 0.5 else -1.0
    knife_at = centre + across * side * float(rng.uniform(0.15, 0.2)) + along * float(rng.uniform(-0.02, 0.06))
    objects = [SceneObject("knife", "box", _KNIFE, _xyz(knife_at, _KNIFE[2] / 2), yaw_quaternion(_angle(rng)), "knife",
                           mass=0.1, friction=1.0, tool=True),
               SceneObject("bread", "box", LONG_LOAF, _xyz(centre, LONG_LOAF[2] / 2), yaw_quaternion(yaw), "bread",
                           mass=0.2, friction=0.8, piece="bread-2")]
    beyond = centre - along * (LONG_LOAF[0] / 2 + 0.05)
    second = Hand((float(beyond[0]), float(beyond[1]), float(rng.uniform(0.36, 0.4))), id="hand2",
                  base=(0.0, 0.45, 0.0), reach=0.85)   # mounted on the far side of the table
    return objects, second


def _push_together(scene: Scene, rng: np.random.Generator) -> list[Motion]:
    cube, block = scene.object("cube"), scene.object("block")
    d = np.subtract(block.position, cube.position)
    d[2] = 0.0
    gap = float(np.linalg.norm(d))
    d /= gap
    distance = gap - cube.extent_along(d) - block.extent_along(d) + float(rng.uniform(0.012, 0.02))
    return push_motions(scene, cube, d, distance)


def _push(scene: Scene, rng: np.random.Generator, shortest: float = 0.12, longest: float = 0.18) -> list[Motion]:
    """Push the cube along +x (+-20 degrees) by ``shortest`` to ``longest`` metres (push; push-down: off its base)."""
    a = float(rng.uniform(-math.radians(20), math.radians(20)))
    return push_motions(scene, scene.object("cube"), np.array([math.cos(a), math.sin(a), 0.0]),
                        float(rng.uniform(shortest, longest)))


def _place_on(scene: Scene, rng: np.random.Generator) -> list[Motion]:
    cube, base = scene.object("cube"), scene.object("base")
    target = np.array([base.position[0], base.position[1], base.top + cube.size[2] / 2]) \
        + np.append(rng.uniform(-0.01, 0.01, 2), 0.0)
    return carry_motions(scene, cube, target)


def _beside(scene: Scene, oid: str, rng: np.random.Generator) -> list[Motion]:
    o = scene.object(oid)
    off = _unit(float(rng.uniform(-0.3, 0.3))) * float(rng.uniform(0.15, 0.19))
    target = np.array([o.position[0] + off[0], o.position[1] + off[1], o.size[2] / 2])
    return carry_motions(scene, o, target)


def _put_over(scene: Scene, rng: np.random.Generator) -> list[Motion]:
    cup, token = scene.object("cup"), scene.object("token")
    target = np.array([token.position[0], token.position[1], cup.size[2] / 2]) + np.append(rng.uniform(-0.003, 0.003, 2), 0)
    return carry_motions(scene, cup, target)


def _push_x_to_y(scene: Scene, rng: np.random.Generator) -> list[Motion]:
    """Push the cube from slab x across the seam until its centre is over slab y (up to 2 cm short of its centre)."""
    cube, y = scene.object("cube"), scene.object("y")
    d = np.subtract(y.position, cube.position)
    d[2] = 0.0
    dist = float(np.linalg.norm(d))
    return push_motions(scene, cube, d / dist, dist + float(rng.uniform(-0.02, 0.0)))


def _put_inside(scene: Scene, rng: np.random.Generator) -> list[Motion]:
    """Put the cube into the bin, its centre up to 5 mm off the bin's (the arm's fingers, 1.2 cm thick beside
    the 4 cm cube, come within the contact tolerance of the 9 cm cavity's walls 1 cm off its centre)."""
    cube, box = scene.object("cube"), scene.object("bin")
    target = np.array([box.position[0], box.position[1], box.bottom + box.wall + cube.size[2] / 2]) \
        + np.append(rng.uniform(-0.005, 0.005, 2), 0.0)
    return carry_motions(scene, cube, target)


def _grip_height(scene: Scene, tool: SceneObject, bottom: float) -> float:
    """The hand's height when the bottom of the held ``tool`` is at ``bottom`` (as :func:`tool_motions` grasps)."""
    return bottom + tool.size[2] + scene.hand.size[2] / 2 - 0.004


def _cut(scene: Scene, rng: np.random.Generator, fast: bool = False) -> list[Motion]:
    """Cut (or chop, ``fast``) the loaf across its x = 0 plane: the blade from above it down to 7 mm over the table."""
    tool = next(o for o in scene.objects if o.tool)
    bread = scene.object("bread")
    along = float(rng.uniform(-0.008, 0.008))
    xy = np.asarray(bread.position[:2]) + along * np.array([-math.sin(bread.yaw), math.cos(bread.yaw)])
    top = _grip_height(scene, tool, bread.top + (0.05 if fast else 0.01))
    low = _grip_height(scene, tool, 0.007)
    # through, then 2.5 mm against the new piece (the blade leaves the rest of the loaf first), then out
    shift = np.append(0.0025 * np.array([math.cos(bread.yaw), math.sin(bread.yaw)]), 0.0)
    path = [np.array([xy[0], xy[1], top]), np.array([xy[0], xy[1], low]), np.array([xy[0], xy[1], low]) + shift,
            np.array([xy[0], xy[1], top]) + shift]
    yaw = use_yaw(tool, bread.yaw + math.pi / 2 + float(rng.uniform(-0.05, 0.05)))
    return tool_motions(scene, tool, path, yaw, float(rng.uniform(0.5, 0.7)) if fast else float(rng.uniform(0.02, 0.04)),
                        target=bread.id)


def _stir(scene: Scene, rng: np.random.Generator) -> list[Motion]:
    """Stir twice round the bottom of the bowl, the spoon pressed 2 mm on it."""
    spoon, bowl = scene.object("spoon"), scene.object("bowl")
    depth = _grip_height(scene, spoon, bowl.bottom + bowl.wall - 0.002)
    circle = stir_circle(bowl, depth, phase=float(rng.uniform(-math.pi, math.pi)))
    above = circle[0] + np.array([0.0, 0.0, 0.03])
    return tool_motions(scene, spoon, [above, *circle, above], use_yaw(spoon, bowl.yaw), 0.06, target=bowl.id)


def _hold_and_cut(scene: Scene, rng: np.random.Generator) -> list[Motion]:
    """Cut the loaf while the second hand holds its first half down (random spot, turn within 0.1 rad)."""
    from .bimanual import hold_and_cut_point, with_support

    bread = scene.object("bread")
    point = hold_and_cut_point(scene, bread, float(rng.uniform(-0.003, 0.003)), float(rng.uniform(-0.005, 0.005)))
    return with_support(scene, _cut(scene, rng), bread, point, bread.yaw + float(rng.uniform(-0.1, 0.1)))


_SCRIPTS: dict[str, Callable[[Scene, np.random.Generator], list[Motion]]] = {
    "push": _push, "push-together": _push_together, "put-on-top": _place_on,
    "take-down": lambda s, r: _beside(s, "cube", r), "put-over": _put_over,
    "uncover": lambda s, r: _beside(s, "cup", r),
    "push-down": lambda s, r: _push(s, r, 0.15, 0.18), "push-from-x-to-y": _push_x_to_y, "put-inside": _put_inside, "cut": _cut, "chop": lambda s, r: _cut(s, r, fast=True),
    "stir": _stir, "hold-and-cut": _hold_and_cut,
}


def demonstration(action: str, seed: int) -> tuple[Scene, list[Motion]]:
    """The seeded scene of a scripted demonstration of ``action`` and its hand motions."""
    scene = random_scene(action, seed)
    rng = np.random.default_rng([seed, ACTIONS.index(action), 1])
    return scene, _SCRIPTS[action](scene, rng)

