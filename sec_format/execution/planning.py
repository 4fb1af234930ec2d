"""Plans (Fig. 8 steps 7-10): from a model SEC with spatial anchors and a new scene to hand motions.

:func:`plan` binds the model's roles to the scene's objects (by the labels
learned for each role, or as given), puts the model's object-centred frame on
the scene (O at the primary object's centre, x towards the secondary object
or the scene's x axis, z up) and sequences the motion segments from the
model's transitions: approach, touch (the hand's N->T), move with the object
(pushed along the table, or held through an air phase when the model's
primary leaves its support), release (T->N) and retreat. Where the object
goes comes from the anchors, transformed from the model frame into the
scene: pushed until it touches the secondary object and on by the learned
overpush (push together: the primary's displacement from that contact to the
release in the demonstrations, :func:`learned_overpush`), placed
at the learned relative pose to the secondary (put on top, put over) or
displaced as learned (take down, uncover, push). Heights follow from the
scene's geometry, so that a placed object rests on its support.

The plan also holds the SEC it is meant to produce: the model's informative
SEC with the scene's object ids, the roles' objects, the ontology requirements
the anchors recorded (checked after a run, :mod:`.success`) and a digest of
its scene. Before planning, the scene must meet the model's preconditions:
the relations of the model's first key event (what touches what, what lies
on what, what is hidden) between the bound objects, and an object a cover
is put over must fit in its cavity. A plan (made here or read from a file)
must stay within :data:`BOUNDS` (reach, durations, speeds, the size of the
simulator's record). Infeasible requests raise :class:`PlanError` (the CLI
exits with status 2).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field, replace
from typing import Any, Mapping

import numpy as np

from .anchors import ANCHOR_KEY, role_model
from ..core.document import from_document, to_document
from ..core.errors import Diagnostic, Location, SecError, Severity
from ..core.model import SEC
from .motion import Motion
from .motion_builders import _PRESS, carry_motions, push_motions
from .scene import (OVERLAP_TOLERANCE, Scene, _inside_cavity, hidden_objects, initial_relation, penetration,
                    scene_from_dict)
from .success import first_difference
from ..core.inputs import SecSource, as_sec

__all__ = ["Plan", "PlanError", "plan", "plan_from_dict", "load_plan", "first_difference", "OVERPUSH", "BOUNDS",
           "learned_overpush", "CONTACT_SLACK",
           "plan_errors", "precondition_errors", "scene_digest"]

#: how far (m) a push goes past the computed contact when the anchors do not say (no key event of the contact)
OVERPUSH = 0.03
#: m a push's command goes beyond the learned contact-to-release displacement: a contact's key event is recorded
#: when the surfaces come within the simulator's contact tolerance (3 mm), the release when they are that far
#: apart again, and the touch presses :data:`~.motion_builders._PRESS` (4 mm) into the pushed object: 10 mm,
#: and as much again for the open-loop push (with 10 mm, 1 of 9 palm plans backed off before the release)
CONTACT_SLACK = 2 * (2 * 0.003 + _PRESS)

#: what a plan may ask of the simulator (also stated in schemas/plan.schema.json); checked before anything runs
BOUNDS: Mapping[str, float] = {
    "segments": 200,            # segments in a plan
    "segment_seconds": 60.0,    # one segment's duration
    "plan_seconds": 120.0,      # all segments (60,000 steps of 2 ms)
    "body_seconds": 2000.0,     # duration x bodies (hand and objects): the per-step record and log grow with it
    "hand_speed": 5.0,          # m/s along any segment
    "height": 2.0,              # m above the table a segment may reach
    "gap": 0.001,               # m between one segment's end and the next one's start
}

_RELATION = {"T": "touching", "N": "apart", "A": "one of them hidden"}


class PlanError(SecError, ValueError):
    """A request the planner cannot meet: a role with no object, a target off the table or out of reach."""


def _fail(code: str, message: str, **where: Any) -> PlanError:
    return PlanError([Diagnostic(code, message, Severity.ERROR, Location(**where))])


@dataclass(frozen=True)
class Plan:
    """Motion segments for a scene, the bindings they rest on and the SEC they should produce."""

    scene: Scene
    motions: tuple[Motion, ...]
    bindings: Mapping[str, str]
    expected: SEC
    mode: str
    origin: tuple[float, float, float]
    x_axis: tuple[float, float, float]
    model: str | None = None
    instantiation: str | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)
    roles: Mapping[str, str] = field(default_factory=dict)
    requirements: tuple[Mapping[str, Any], ...] = ()
    arm: Any = None   # an arm_plan.ArmTrajectory for the arm; None for the floating palm
    second_arm: Any = None   # the second hand's arm_plan.ArmTrajectory of a bimanual arm plan

    @property
    def hand(self) -> str:
        """``arm`` (a joint trajectory for the robot) or ``floating`` (the mocap palm, for quick checks)."""
        return "floating" if self.arm is None else "arm"

    @property
    def duration(self) -> float:
        """How long the plan runs: the longest hand's segments (a bimanual plan's hands move at the same time)."""
        return max(sum(m.duration for m in self.motions if m.hand == h) for h in {None, *(m.hand for m in self.motions)})

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"format": "sec-plan", "version": "1.0"}
        if self.model is not None:
            d["model"] = self.model
        if self.instantiation is not None:
            d["instantiation"] = self.instantiation
        d["version"] = "1.3"
        d.update(hand=self.hand, mode=self.mode, bindings=dict(self.bindings),
                 frame={"origin": [round(v, 6) for v in self.origin], "x_axis": [round(v, 6) for v in self.x_axis],
                        "z_axis": [0.0, 0.0, 1.0]},
                 duration=round(self.duration, 6), segments=[m.to_dict() for m in self.motions],
                 expected_sec=to_document(self.expected))
        if self.roles:
            d["roles"] = dict(self.roles)
        if self.requirements:
            d["requirements"] = [dict(r) for r in self.requirements]
        if self.arm is not None:
            d["arm"] = self.arm.to_dict()
        if self.second_arm is not None:
            d["second_arm"] = self.second_arm.to_dict()
        scene = self.scene.to_dict()
        d.update(scene=scene, scene_digest=scene_digest(scene))
        if self.meta:
            d["meta"] = dict(self.meta)
        return d


def plan_from_dict(doc: Any, file: str | None = None) -> Plan:
    """A checked :class:`Plan` from its JSON form (``schemas/plan.schema.json``); errors name the JSON path."""
    from jsonschema.exceptions import best_match

    from ..core.errors import ReadError
    from ..core.schema import first_schema_errors

    from .scene import iter_number_errors

    diags = [d.with_file(file) for d in iter_number_errors(doc)]
    if diags:
        raise ReadError(diags)
    for err in first_schema_errors("plan", doc):
        best = best_match([err]) or err
        diags.append(Diagnostic("plan-schema", best.message[:200], Severity.ERROR,
                                Location(file=file, path=tuple(best.absolute_path))))
    if diags:
        raise ReadError(diags)
    digest = scene_digest(doc["scene"])
    if doc["scene_digest"] != digest:
        raise ReadError("the embedded scene is not the one this plan was made for (its digest is "
                        f"{digest[:19]}..., the plan was made for {str(doc['scene_digest'])[:19]}...): plan again "
                        "with `sec plan MODEL --scene SCENE`", Location(file=file, path=("scene",)), "plan-scene-digest")
    try:
        scene = scene_from_dict(doc["scene"], file)
    except ReadError as exc:
        raise ReadError([Diagnostic(d.code, d.message, d.severity, replace(d.location, path=("scene", *d.location.path)))
                         for d in exc.diagnostics]) from None
    try:
        expected = from_document(doc["expected_sec"])
    except SecError as exc:
        raise ReadError([Diagnostic(d.code, d.message, d.severity,
                                    replace(d.location, file=file, path=("expected_sec", *d.location.path)))
                         for d in exc.diagnostics]) from None
    motions = tuple(Motion.from_dict(m) for m in doc["segments"])
    known = {*(h.id for h in scene.hands), scene.table_id, *scene.object_ids, *(o.piece for o in scene.objects if o.piece)}
    for i, m in enumerate(motions):
        if m.object is not None and m.object not in scene.object_ids:
            raise ReadError(f"segment {i} moves {m.object!r}, which is not an object of the scene",
                            Location(file=file, path=("segments", i, "object")), "plan-unknown-object")
    for n in expected.node_ids:
        if n not in known:
            raise ReadError(f"the expected SEC names {n!r}, which is not in the scene",
                            Location(file=file, path=("expected_sec", "nodes")), "plan-unknown-object")
    f = doc["frame"]
    p = Plan(scene, motions, dict(doc["bindings"]), expected, doc["mode"], tuple(f["origin"]), tuple(f["x_axis"]),
             doc.get("model"), doc.get("instantiation"), doc.get("meta", {}), dict(doc.get("roles", {})),
             tuple(doc.get("requirements", [])))
    if doc.get("arm") is not None:
        from .arm_plan import ArmTrajectory

        p = replace(p, arm=ArmTrajectory.from_dict(doc["arm"]))
        if doc.get("second_arm") is not None:
            p = replace(p, second_arm=ArmTrajectory.from_dict(doc["second_arm"]))
    elif doc.get("hand") == "arm":
        raise ReadError("the plan is for the arm but has no arm section", Location(file=file, path=("arm",)),
                        "plan-schema")
    problems = plan_errors(p) + precondition_errors(scene, expected, ("expected_sec",))
    if problems:
        raise ReadError([d.with_file(file) for d in problems])
    return p


def load_plan(path: str | os.PathLike[str]) -> Plan:
    """Read and check a plan JSON file (as written by ``sec plan``)."""
    from .scene import read_json

    return plan_from_dict(read_json(path), str(path))


def _bind(anchors: Mapping[str, Any], scene: Scene, bind: Mapping[str, str]) -> dict[str, str]:
    """Model node -> scene node: hand and table by role, objects by learned label unless bound by hand."""
    roles = anchors["roles"]
    out = {roles["hand"]: scene.hand.id}
    if "background" in roles:
        out[roles["background"]] = scene.table_id
    for name in bind:
        if name not in roles.values():
            raise _fail("plan-bind", f"--bind {name}=...: the model has no role node {name!r} "
                        f"(its roles: {', '.join(f'{r}={n}' for r, n in roles.items())})")
    taken = set()
    for role in ("primary", "secondary", "source"):
        node = roles.get(role)
        if node is None:
            continue
        if node in bind:
            target = bind[node]
            if target not in scene.object_ids:
                raise _fail("plan-bind", f"--bind {node}={target}: the scene has no object {target!r} "
                            f"(objects: {', '.join(scene.object_ids)})")
            out[node] = target
            taken.add(target)
            continue
        labels = set(anchors.get("labels", {}).get(node, [])) or {node}
        cands = [o.id for o in scene.objects if o.id not in taken and (o.label in labels or (o.label is None and o.id in labels))]
        if not cands:
            raise _fail("plan-no-object", f"no object of the scene plays the model's {role} object {node!r} "
                        f"(learned labels: {', '.join(sorted(labels))}); name one with --bind {node}=OBJECT")
        if len(cands) > 1:
            raise _fail("plan-ambiguous", f"objects {', '.join(cands)} could all play the model's {role} object "
                        f"{node!r}; choose with --bind {node}=OBJECT")
        out[node] = cands[0]
        taken.add(cands[0])
    return out


def _mean(anchors: Mapping[str, Any], k: int, role: str) -> np.ndarray | None:
    p = anchors["events"][k]["positions"].get(role)
    return None if p is None else np.asarray(p["mean"], dtype=float)


def learned_overpush(anchors: Mapping[str, Any], row: str, touch: int, release: int) -> float:
    """How far (m) the demonstrations pushed the primary on after it touched the secondary: push together's overpush.

    The primary's displacement along the model frame's x (towards the
    secondary) from the key event the two objects first touch at to the
    release, plus :data:`CONTACT_SLACK` (what the command needs beyond the
    measured displacement); :data:`OVERPUSH` when the anchors give no such event.
    """
    contact = next((k for k in range(touch, release + 1) if row[k] == "T"), None)
    a = _mean(anchors, contact, "primary") if contact is not None else None
    b = _mean(anchors, release, "primary")
    if a is None or b is None:
        return OVERPUSH
    return max(float(b[0] - a[0]), 0.0) + CONTACT_SLACK


def plan(model: SecSource, scene: Scene, bind: Mapping[str, str] | None = None, anchors: Mapping[str, Any] | None = None,
         hand: str | None = None) -> Plan:
    """The plan that performs ``model`` in ``scene`` (see the module doc); :class:`PlanError` if infeasible.

    ``hand="arm"`` plans for the robot arm (:mod:`.arm_plan`: the gripper's
    segments, a joint trajectory and gripper commands); ``"floating"`` for the
    mocap palm (quick checks). The default (None) is the arm for every action
    it performs (:data:`~.arm_plan.ARM_MODES`: pushes, picks and places) and
    the floating palm for the others (tool use, two hands), with the reason in
    ``meta["hand_fallback"]`` (``sec plan`` prints it as a warning); asked for
    explicitly, the arm refuses them (``plan-arm-unsupported``).
    """
    if hand not in ("arm", "floating", None):
        raise ValueError(f"hand must be 'arm' or 'floating', not {hand!r}")
    model = as_sec(model, "plan", "model")
    started = time.perf_counter()
    anchors = anchors if anchors is not None else model.meta.get(ANCHOR_KEY)
    if not anchors:
        raise _fail("plan-no-anchors", f"model {model.id or ''} has no spatial anchors: learn it with "
                    "`sec learn --anchors` or add them with `sec anchors MODEL OBSERVATIONS... -o MODEL`")
    fallback = _arm_fallback(anchors, hand)
    hand = "floating" if fallback or hand == "floating" else "arm"
    mapping = _bind(anchors, scene, bind or {})
    model = role_model(model)  # the key events the anchors index
    lost = sorted({n for n in anchors["roles"].values() if isinstance(n, str)} - set(model.node_ids))
    if lost:  # the anchors' roles and the roles the chain gives its nodes must agree (a hand-edited model)
        raise _fail("plan-roles", f"the spatial anchors give {', '.join(lost)} a role that the model's SEC does not "
                    "(its rows never make it one of the action's roles): learn the model and its anchors together")
    tool_plan = None
    arms = None   # the two arms' trajectories of a bimanual arm plan
    if anchors["mode"] == "tool":   # grasp goal 1: the hand-tool complex works on the target (:mod:`.tools`)
        from .tools import plan_tool

        tool_plan = plan_tool(model, scene, anchors, mapping, _fail, hand)
        mapping = tool_plan[1]
        if "support_hand" in anchors["roles"]:   # bimanual: the second hand holds the target (:mod:`.bimanual`)
            if hand == "arm":   # one arm per hand, timed together (:mod:`.arm_bimanual`)
                from .arm_bimanual import plan_two_arms
                from .arm_plan import ArmPlanError

                try:
                    both, mapping, arms = plan_two_arms(scene, anchors, mapping, tool_plan[0], _fail)
                except ArmPlanError as exc:
                    raise PlanError(exc.diagnostics) from None
            else:
                from .bimanual import plan_support

                both, mapping = plan_support(scene, anchors, mapping, tool_plan[0], _fail)
            tool_plan = (both, mapping, tool_plan[2], tool_plan[3])
    unmet = precondition_errors(scene, model.relabeled(mapping))
    if unmet:
        raise PlanError(unmet)
    roles = anchors["roles"]
    p = scene.object(mapping[roles["primary"]])
    s = scene.object(mapping[roles["secondary"]]) if "secondary" in roles else None
    origin = np.asarray(p.position, dtype=float)
    x = np.array([1.0, 0.0, 0.0])
    if anchors.get("direction_defined") and s is not None:
        d = np.array([s.position[0] - origin[0], s.position[1] - origin[1], 0.0])
        if np.linalg.norm(d) < 1e-6:
            raise _fail("plan-coincident", f"{p.id} and {s.id} have the same centre: no main direction")
        x = d / np.linalg.norm(d)
    rot = np.column_stack([x, np.cross([0.0, 0.0, 1.0], x), [0.0, 0.0, 1.0]])
    touch, release = anchors["phases"]["touch"], anchors["phases"]["release"]
    m_p, m_s, m_g = roles["primary"], roles.get("secondary"), roles.get("background")
    if tool_plan is not None:
        motions, moved = tool_plan[0], tool_plan[2]
    elif anchors["mode"] == "push":
        if m_s is not None and "source" not in roles and "T" in model.row(m_p, m_s)[touch:release + 1] \
                and model.row(m_p, m_s)[touch] == "N":
            gap = float(np.linalg.norm((np.asarray(s.position) - origin)[:2])) - p.extent_along(x) - s.extent_along(x)  # type: ignore[union-attr]
            if gap <= 0:
                raise _fail("plan-touching", f"{p.id} already touches {s.id}: nothing to push together")  # type: ignore[union-attr]
            direction, distance = x, gap + learned_overpush(anchors, model.row(m_p, m_s), touch, release)
        else:
            a, b = _mean(anchors, touch, "primary"), _mean(anchors, release, "primary")
            if a is None or b is None:
                raise _fail("plan-no-anchors", "the anchors give no position of the pushed object at touch and release")
            disp = rot @ (b - a)
            b_s = _mean(anchors, release, "secondary") if "source" in roles and s is not None else None
            if b_s is not None:   # push from x to y: to where the primary was released relative to y, as learned
                disp = np.asarray(s.position, dtype=float) - origin + rot @ (b - b_s)  # type: ignore[union-attr]
            disp[2] = 0.0
            distance = float(np.linalg.norm(disp))
            if distance < 1e-3:
                raise _fail("plan-no-motion", "the learned push moves the object by less than 1 mm")
            direction = disp / distance
        if hand == "arm":
            from .arm_plan import arm_motions, hand_shape

            motions = arm_motions(scene, p, "push", hand_shape(anchors.get("instantiation"), "push"),
                                  direction=direction, distance=distance, anchors=(touch, release - 1, release),
                                  onto=s if "source" in roles else None)
        else:
            motions = push_motions(scene, p, direction, distance, (touch, release - 1, release))
        target = origin + direction * distance
        moved = replace(p, position=(float(target[0]), float(target[1]), p.position[2]))
    else:
        g_row = model.row(m_p, m_g) if m_g else ""
        lift = next((k for k in range(touch, release) if g_row and g_row[k] == "N"), touch + 1)
        s_row = model.row(m_p, m_s) if m_s else ""
        # where it is set down: the first touch of the table or the secondary after the lift; a model without a
        # table row (a vision recording that does not segment the table: MANIAC) does not say, so where the hand
        # let go of it (the lift's key event, release - 1, was a pose still in the air over the base)
        place = next((k for k in range(lift + 1, release + 1)
                      if (g_row and g_row[k] == "T") or (s_row and s_row[k] == "T")), release - 1 if g_row else release)
        on_secondary = bool(s_row) and s_row[place] == "T" and not (g_row and g_row[place] == "T")
        end = _mean(anchors, place, "primary")
        if end is None:
            raise _fail("plan-no-anchors", f"the anchors give no position of {m_p} at key event {place}")
        relative = m_s is not None and (anchors.get("direction_defined") or (s_row and s_row[place] == "A"))
        if relative:
            ref = _mean(anchors, touch, "secondary")
            if ref is None or s is None:
                raise _fail("plan-no-anchors", f"the anchors give no position of {m_s} at the first touch")
            xy = np.asarray(s.position) + rot @ (end - ref)
        else:
            start = _mean(anchors, touch, "primary")
            xy = origin + rot @ (end - start)  # type: ignore[operator]
            if s is not None and s_row and s_row[release] == "N" and not on_secondary:
                xy = _clear_of(p, s, origin, xy)
        z = (s.top if on_secondary and s is not None else 0.0) + p.size[2] / 2
        if on_secondary and s is not None and s.shape == "container":   # put inside: on the container's bottom
            z = s.bottom + s.wall + p.size[2] / 2
        target = np.array([xy[0], xy[1], z])
        if hand == "arm":
            from .arm_plan import arm_motions, hand_shape

            motions = arm_motions(scene, p, "carry", hand_shape(anchors.get("instantiation"), "carry"), target=target,
                                  anchors=(touch, lift, place, release))
            if any(math.isnan(m.yaw) for m in motions):
                raise _fail("plan-ungraspable", f"{p.id} ({' x '.join(f'{v:g}' for v in p.size)} m) is too wide for the "
                            "gripper's opening along both of its horizontal axes", node=p.id)
        else:
            motions = carry_motions(scene, p, target, p.yaw, (touch, lift, place, release))
        moved = replace(p, position=(float(target[0]), float(target[1]), float(z)))
    _check_feasible(scene, motions, moved, s, (mapping[roles["source"]],) if "source" in roles else ())
    if s is not None and moved.shape == "cover" and m_s is not None and model.row(m_p, m_s)[-1] == "A":
        if not _inside_cavity(moved, s):  # what must fit: the hidden object in the cover's cavity
            inner = [round(v - 2 * moved.wall, 3) for v in moved.size[:2]] + [round(moved.size[2] - moved.wall, 3)]
            raise _fail("plan-precondition", f"precondition: {s.id} ({' x '.join(f'{v:g}' for v in s.size)} m) does "
                        f"not fit in the cavity of {moved.id} ({' x '.join(f'{v:g}' for v in inner)} m) placed over it",
                        node=s.id)
    expected = model.informative().relabeled(mapping)
    unbound = [n for n in expected.node_ids if n not in {*(h.id for h in scene.hands), scene.table_id, *scene.object_ids,
                                                         *(o.piece for o in scene.objects if o.piece)}]
    if unbound:
        raise _fail("plan-unbound", f"the model's informative SEC has nodes no scene object plays: {', '.join(unbound)}")
    arm = second_arm = None
    if arms is not None:   # both arms are timed already
        arm, second_arm = arms.first, arms.second
    elif hand == "arm":
        from .arm_plan import arm_trajectory, hand_shape as shape_of

        from .arm_plan import ArmPlanError

        try:
            arm, motions = arm_trajectory(scene, motions, shape_of(anchors.get("instantiation"), anchors["mode"]))
        except ArmPlanError as exc:
            raise PlanError(exc.diagnostics) from None
    meta: dict[str, Any] = {"planning_ms": round((time.perf_counter() - started) * 1000, 3)}
    if fallback:
        meta["hand_fallback"] = fallback
    role_objects = {r: mapping[n] for r, n in roles.items() if n in mapping}
    out = Plan(scene, tuple(motions), mapping, expected.replace(id=f"{scene.id or 'scene'}-expected", meta={}),
               anchors["mode"], tuple(float(v) for v in origin), tuple(float(v) for v in x),  # type: ignore[arg-type]
               model.id, anchors.get("instantiation"), meta, role_objects,
               tuple(_plain(r) for r in anchors.get("requirements", [])), arm, second_arm)
    bad = plan_errors(out)
    if bad:
        raise PlanError(bad)
    return out


def _arm_fallback(anchors: Mapping[str, Any], hand: str | None) -> str | None:
    """Why the default hand falls back to the floating palm (None: it does not); the arm asked for an action it does
    not perform: :class:`PlanError`."""
    from .arm_plan import arm_unsupported

    why = arm_unsupported(anchors) if hand != "floating" else None
    if why is None:
        return None
    if hand is None:
        return f"{why}: planned with the floating palm (--hand floating)"
    raise _fail("plan-arm-unsupported", f"{why}: plan it with --hand floating")


def _plain(req: Mapping[str, Any]) -> dict[str, Any]:
    """A requirement of the anchors as the plan keeps it (kind, anchor, key events, the learned value)."""
    return {k: req[k] for k in ("kind", "anchor", "detail", "events", "value") if k in req}


def scene_digest(scene_doc: Any) -> str:
    """The SHA-256 of a scene's JSON form (keys sorted, no spaces): a plan records the scene it was made for."""
    text = json.dumps(scene_doc, sort_keys=True, separators=(",", ":"), ensure_ascii=True)
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()


def precondition_errors(scene: Scene, model: SEC, path: tuple[str | int, ...] = ()) -> list[Diagnostic]:
    """Where the scene does not stand as the model's first key event says (rows of objects and the table).

    ``model`` uses the scene's ids (the bindings applied); rows with the hand
    are left out (the hand starts wherever it is), and so are nodes the scene
    does not have (they are reported by the binding).
    """
    known = {scene.table_id, *scene.object_ids}
    hidden = hidden_objects(scene)
    out = []
    for r in model.rows:
        a, b = r.pair
        if a not in known or b not in known or r.relations[0] not in _RELATION:
            continue
        want, have = r.relations[0], initial_relation(scene, a, b, hidden)
        if want != have:
            out.append(Diagnostic("plan-precondition", f"precondition: the model starts with {a} and {b} "
                                  f"{_RELATION[want]} ({want}), but in the scene they are {_RELATION[have]} ({have})",
                                  Severity.ERROR, Location(node=b if b != scene.table_id else a, path=path)))
    return out


def plan_errors(p: Plan) -> list[Diagnostic]:
    """Every way a plan leaves :data:`BOUNDS` or its scene: reach, continuity, durations, speeds, record size."""
    out: list[Diagnostic] = []

    def bad(code: str, message: str, *path: str | int) -> None:
        out.append(Diagnostic(code, message, Severity.ERROR, Location(path=path)))

    scene, b = p.scene, BOUNDS
    if len(p.motions) > b["segments"]:
        bad("plan-bounds", f"{len(p.motions)} segments, more than {b['segments']:g}", "segments")
        return out
    last = {h.id: h.position for h in scene.hands}
    for i, m in enumerate(p.motions):
        if m.hand is not None and (m.hand not in last or m.hand == scene.hand.id):
            bad("plan-unknown-hand", f"segment {i} moves the hand {m.hand!r}, which is not the scene's second hand",
                "segments", i, "hand")
            continue
        prev = last[m.hand or scene.hand.id]
        if not math.isfinite(m.duration) or m.duration > b["segment_seconds"]:
            bad("plan-bounds", f"segment {i} lasts {m.duration:g} s, more than {b['segment_seconds']:g} s",
                "segments", i, "duration")
        for name, point in (("start", m.start), ("end", m.end)):
            if not all(math.isfinite(v) for v in point) or not scene.reachable(point, m.hand) \
                    or not 0.0 <= point[2] <= b["height"]:
                bad("plan-unreachable", f"segment {i} ({m.kind}) {name}s at {[round(v, 3) for v in point]}, out of the "
                    f"hand's reach, off the table or outside 0..{b['height']:g} m above it", "segments", i, name)
        gap = float(np.linalg.norm(np.subtract(m.start, prev)))
        if not gap <= b["gap"]:
            before = [j for j in range(i) if p.motions[j].hand == m.hand]
            where = f"the scene's {m.hand or 'hand'} is" if not before else f"segment {before[-1]} ends"
            bad("plan-discontinuous", f"segment {i} starts at {[round(v, 3) for v in m.start]}, but {where} at "
                f"{[round(v, 3) for v in prev]} ({gap:.3f} m away)", "segments", i, "start")
        length = float(np.linalg.norm(np.subtract(m.end, m.start)))
        if m.duration > 0 and length / m.duration > b["hand_speed"]:
            bad("plan-bounds", f"segment {i} moves the hand at {length / m.duration:.3g} m/s, faster than "
                f"{b['hand_speed']:g} m/s", "segments", i, "duration")
        last[m.hand or scene.hand.id] = m.end
    total = p.duration
    if not total <= b["plan_seconds"]:
        bad("plan-bounds", f"the plan lasts {total:.6g} s, more than {b['plan_seconds']:g} s (hand speed "
            f"{scene.hand.speed:g} m/s)", "segments")
    elif total * (1 + len(scene.objects)) > b["body_seconds"]:
        bad("plan-bounds", f"the plan's record ({total:.1f} s x {1 + len(scene.objects)} bodies) exceeds "
            f"{b['body_seconds']:g} body-seconds", "segments")
    second = [m for m in p.motions if m.hand is not None]
    if p.arm is not None and (bool(second) != (p.second_arm is not None)):
        bad("plan-bimanual", "the plan moves a second hand, but has no trajectory for its arm (second_arm)" if second
            else "the plan has a second arm's trajectory, but no segment of a second hand", "second_arm")
    elif p.arm is not None:
        from .arm_plan import trajectory_errors
        from .robot import arm_view

        arms: list[tuple[Any, list[Motion], str, str | None]] = [
            (p.arm, [m for m in p.motions if m.hand is None], "arm", None)]
        if second:
            arms.append((p.second_arm, second, "second_arm", second[0].hand))
        for traj, segments, key, hand_id in arms:
            errors = trajectory_errors(traj, segments, b["plan_seconds"], scene=arm_view(scene, hand_id))
            out += [replace(d, location=replace(d.location, path=(key, *d.location.path[1:]))) for d in errors]
            length = sum(m.duration for m in segments)
            if not errors and abs(traj.duration - length) > 0.01:
                bad("plan-trajectory", f"the {key.replace('_', ' ')}'s trajectory lasts {traj.duration:.3f} s, its "
                    f"segments {length:.3f} s", key, "points")
        if second and not out:   # two arms in one model: they must not meet (they collide there)
            from .arm_bimanual import clearance_errors

            out += clearance_errors(scene, p.arm, p.second_arm)
    return out


#: m the object set down apart from the secondary keeps off it (the open fingers' margin and pad round the object)
SET_DOWN_CLEARANCE = 0.03


def _clear_of(p: Any, s: Any, origin: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """Where ``p`` is set down: the learned ``xy``, or, where ``p`` there (and the open fingers round it, within
    :data:`SET_DOWN_CLEARANCE`) would still touch ``s``, which the model has it apart from at the release, further
    along the learned displacement from ``origin`` until it is clear.

    The learned displacement is a length for the demonstrations' objects: from recordings of other objects (a
    cup taken off a box in MANIAC, 8 cm) it may not clear the scene's base (10 cm wide, the cube 4 cm), while
    its direction and the object's drop still come from the anchors.
    """
    d = np.array([xy[0] - origin[0], xy[1] - origin[1], 0.0])
    length = float(np.linalg.norm(d))
    if length < 1e-6:
        return xy
    unit = d / length
    grown = replace(p, size=tuple(v + 2 * SET_DOWN_CLEARANCE for v in p.size[:2]) + (p.size[2],))
    for step in range(200):   # 5 mm steps, up to 1 m
        at = origin + unit * (length + 0.005 * step)
        if penetration(replace(grown, position=(float(at[0]), float(at[1]), s.position[2])), s) <= 0:
            return np.array([at[0], at[1], xy[2] if len(xy) > 2 else 0.0])
    return xy


def _check_feasible(scene: Scene, motions: list[Motion], moved: Any, secondary: Any, also: tuple[str, ...] = ()) -> None:
    for i, m in enumerate(motions):
        for name, point in (("start", m.start), ("end", m.end)):
            if not scene.reachable(point, m.hand):
                raise _fail("plan-unreachable", f"segment {i} ({m.kind}) {name}s at {[round(v, 3) for v in point]}, "
                            "out of the hand's reach or off the table", path=("segments", i, name))
    hx, hy = scene.table_size[0] / 2, scene.table_size[1] / 2
    if abs(moved.position[0]) > hx or abs(moved.position[1]) > hy:
        raise _fail("plan-off-table", f"{moved.id} would end at {[round(v, 3) for v in moved.position]}, off the table")
    for o in scene.objects:
        if o.id == moved.id or (secondary is not None and o.id == secondary.id) or o.id in also:
            continue
        if penetration(moved, o) > OVERLAP_TOLERANCE:
            raise _fail("plan-collision", f"{moved.id} would end where {o.id} is", node=o.id)
