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
=================  ==========================  =================================================
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .motion import Motion
from .motion_builders import carry_motions, push_motions
from .scene import Hand, Scene, SceneObject, yaw_quaternion

__all__ = ["ACTIONS", "INSTANTIATIONS", "random_scene", "demonstration"]

#: action name -> the ontology instantiation it demonstrates
INSTANTIATIONS: dict[str, str] = {
    "push": "PushPull", "push-together": "PushTogether", "put-on-top": "PutOnTop",
    "take-down": "TakeDownPickAndPlace", "put-over": "PutOver", "uncover": "UncoverPickAndPlace",
}
ACTIONS = tuple(INSTANTIATIONS)


def _obj(oid: str, label: str, shape: str, size: tuple[float, float, float], xy: np.ndarray, z: float,
         yaw: float, **kw: float) -> SceneObject:
    return SceneObject(oid, shape, size, (float(xy[0]), float(xy[1]), z), yaw_quaternion(yaw), label, **kw)  # type: ignore[arg-type]


def _hand(rng: np.random.Generator) -> Hand:
    p = (float(rng.uniform(-0.1, 0.1)), float(rng.uniform(-0.25, -0.15)), float(rng.uniform(0.25, 0.3)))
    return Hand(p, base=(0.0, -0.45, 0.0), reach=0.85)


def _xy(rng: np.random.Generator, r: float = 0.12) -> np.ndarray:
    return rng.uniform(-r, r, size=2)


def _angle(rng: np.random.Generator) -> float:
    return float(rng.uniform(-math.pi, math.pi))


def _unit(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def random_scene(action: str, seed: int, distractor: bool = False) -> Scene:
    """A scene for ``action`` with seeded random positions and orientations (yaw) of its objects."""
    if action not in INSTANTIATIONS:
        raise ValueError(f"unknown action {action!r}; one of {', '.join(ACTIONS)}")
    rng = np.random.default_rng([seed, ACTIONS.index(action)])
    hand = _hand(rng)
    c = _xy(rng)
    objects: list[SceneObject]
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
        objects = [_obj("cup", "cup", "cover", (0.09, 0.09, 0.07), c - _unit(a) * dist / 2, 0.035, _angle(rng),
                        mass=0.15, wall=0.006),
                   _obj("token", "token", "box", (0.03, 0.03, 0.03), c + _unit(a) * dist / 2, 0.015, _angle(rng))]
    else:  # uncover
        yaw = _angle(rng)
        objects = [_obj("cup", "cup", "cover", (0.09, 0.09, 0.07), c, 0.035, yaw, mass=0.15, wall=0.006),
                   _obj("token", "token", "box", (0.03, 0.03, 0.03), c + rng.uniform(-0.01, 0.01, 2), 0.015,
                        yaw + float(rng.uniform(-0.3, 0.3)))]
    if distractor:
        for _ in range(50):
            o = _obj("box", "box", "box", (0.04, 0.04, 0.08), rng.uniform(-0.35, 0.35, 2), 0.04, _angle(rng))
            if all(np.linalg.norm(np.subtract(o.position[:2], p.position[:2])) > 0.16 for p in objects):
                objects.append(o)
                break
    return Scene(tuple(objects), hand, id=f"{action}-{seed:03d}")


def _push_together(scene: Scene, rng: np.random.Generator) -> list[Motion]:
    cube, block = scene.object("cube"), scene.object("block")
    d = np.subtract(block.position, cube.position)
    d[2] = 0.0
    gap = float(np.linalg.norm(d))
    d /= gap
    distance = gap - cube.extent_along(d) - block.extent_along(d) + float(rng.uniform(0.012, 0.02))
    return push_motions(scene, cube, d, distance)


def _push(scene: Scene, rng: np.random.Generator) -> list[Motion]:
    a = float(rng.uniform(-math.radians(20), math.radians(20)))
    return push_motions(scene, scene.object("cube"), np.array([math.cos(a), math.sin(a), 0.0]),
                        float(rng.uniform(0.12, 0.18)))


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
    target = np.array([token.position[0], token.position[1], cup.size[2] / 2]) + np.append(rng.uniform(-0.005, 0.005, 2), 0)
    return carry_motions(scene, cup, target)


_SCRIPTS: dict[str, Callable[[Scene, np.random.Generator], list[Motion]]] = {
    "push": _push, "push-together": _push_together, "put-on-top": _place_on,
    "take-down": lambda s, r: _beside(s, "cube", r), "put-over": _put_over,
    "uncover": lambda s, r: _beside(s, "cup", r),
}


def demonstration(action: str, seed: int) -> tuple[Scene, list[Motion]]:
    """The seeded scene of a scripted demonstration of ``action`` and its hand motions."""
    scene = random_scene(action, seed)
    rng = np.random.default_rng([seed, ACTIONS.index(action), 1])
    return scene, _SCRIPTS[action](scene, rng)

