"""Whether a run did what its plan promised: the SEC by identity, side effects, and the ontology's requirements.

:func:`first_difference` compares the executed SEC with the plan's expected
SEC under the plan's bindings: both use the scene's ids, and a row is the row
of the same two objects, not of any two that look alike (equivalence up to
renaming would accept a plan that pushed a look-alike ``box`` instead of the
bound ``cube``). Only the objects the model mentions are compared: rows of
other objects (a bystander that the hidden token no longer sees, a distractor
the hand brushed) are :func:`side_effects`, reported as warnings.

:func:`check_requirements` measures what the ontology's ``sec:Requirement``
individuals of the instantiation ask for (Table IV of the paper), as the
spatial anchors recorded them from the demonstrations and the plan carries
them: the relative pose of the two objects at release, and the hand's
direction of motion into and out of an anchor. Each is reported with the
measured value, the learned one and the tolerance (three standard deviations
over the demonstrations, at least :data:`OFFSET_TOLERANCE` per axis, or
:data:`ANGLE_TOLERANCE` and at most 90 degrees for a direction, on the segments the demonstrations
moved the hand at least :data:`MIN_SEGMENT` along, when there are such).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from ..core.errors import SecError
from ..core.model import SEC

__all__ = ["first_difference", "side_effects", "model_view", "check_requirements", "describe_requirement", "OFFSET_TOLERANCE",
           "ANGLE_TOLERANCE", "MIN_SEGMENT"]

#: the least tolerance (m, per axis) on a relative pose at release
OFFSET_TOLERANCE = 0.02
#: the least tolerance (degrees) on the hand's direction of motion along a segment
ANGLE_TOLERANCE = 30.0
#: a learned segment shorter than this (m) has no direction to check beside longer ones: over a few millimetres
#: between two key events (a blade's last millimetres through a cut) the direction is the contacts' timing noise
MIN_SEGMENT = 0.005


_UNTOUCHED = ("no row of the model's objects ({}) ever changes in the run: the hand did not act on them "
              "(is the plan's scene the scene it was made for?)")


def _runs(relations: str) -> str:
    """A row with repeats merged, as transitions: ``NNTTN`` -> ``N->T->N``."""
    out = [relations[0]] if relations else []
    for c in relations[1:]:
        if c != out[-1]:
            out.append(c)
    return "->".join(out)


def model_view(expected: SEC, executed: SEC) -> tuple[dict[tuple[str, str], str], list[Any]] | str:
    """The run on the model's objects only: its rows (the expected ones and any other that changes), compressed.

    Returns the rows with their relations and the key events they keep, or a
    sentence when a node of the model never appears in the run.
    """
    ids = list(expected.node_ids)
    missing = [n for n in ids if n not in executed.node_ids]
    if missing:
        return f"{', '.join(missing)} never appear{'s' if len(missing) == 1 else ''} in the run"
    try:
        run = executed.without_nodes([n for n in executed.node_ids if n not in ids])
    except SecError:   # not one row among the model's objects: nothing of theirs was ever in contact
        return _UNTOUCHED.format(", ".join(ids))
    pairs = [r.pair for r in expected.rows]
    pairs += [r.pair for r in run.rows if r.changes and not expected.has_row(*r.pair)]
    rows = {p: run.row(*p) for p in pairs}
    keep = [k for k in range(run.n_events) if k == 0 or any(r[k] != r[k - 1] for r in rows.values())]
    return ({p: "".join(r[k] for k in keep) for p, r in rows.items()}, [run.events[k] for k in keep])


def first_difference(expected: SEC, executed: SEC) -> str | None:
    """Where an executed SEC first departs from the expected one (``None`` when it does what the model says).

    Both use the scene's ids (the plan's bindings): rows are compared by the
    pair of objects, on the model's objects only (see :func:`model_view`).
    """
    exp = expected.informative().compressed()
    view = model_view(exp, executed)
    if isinstance(view, str):
        return view
    rows, _ = view
    n_run = len(next(iter(rows.values()))) if rows else 0
    if n_run <= 1:
        return _UNTOUCHED.format(", ".join(exp.node_ids))
    for k in range(max(exp.n_events, n_run)):
        for (a, b), r in rows.items():
            e = exp.row(a, b)[k] if exp.has_row(a, b) and k < exp.n_events else None
            x = r[k] if k < n_run else None
            if not exp.has_row(a, b):
                continue
            if e != x:
                return (f"key event {k}, row {a}-{b}: expected {e or 'nothing (the model ends)'}, "
                        f"the run has {x or 'nothing (the run ends)'}")
    extra = [(p, r) for p, r in rows.items() if not exp.has_row(*p)]
    if extra:
        return "the run changes rows the model keeps unchanged: " + ", ".join(
            f"{a}-{b} ({_runs(r)})" for (a, b), r in extra)
    return None


def side_effects(expected: SEC, executed: SEC) -> list[str]:
    """The rows of objects the model does not mention that change in the run (warnings, not failures)."""
    ids = set(expected.node_ids)
    out = []
    for r in executed.rows:
        if r.changes and not set(r.pair) <= ids:
            a, b = r.pair
            out.append(f"row {a}-{b} changes ({_runs(r.relations)}), though the model does not mention "
                       f"{' and '.join(x for x in (a, b) if x not in ids)}")
    return out


def _frame(plan: Any) -> np.ndarray:
    x = np.asarray(plan.x_axis, dtype=float)
    return np.column_stack([x, np.cross([0.0, 0.0, 1.0], x), [0.0, 0.0, 1.0]])


def _angle(u: np.ndarray, v: np.ndarray) -> float:
    c = float(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def check_requirements(plan: Any, run: Any) -> list[dict[str, Any]]:
    """Each requirement the plan carries, measured in the run: ``ok`` True/False, or None where not measurable.

    ``run`` is a :class:`~sec_format.execution.mujoco_sim.RunResult`; the key
    events are the run's on the model's objects, which match the model's one
    for one when the SEC check passed.
    """
    exp = plan.expected.informative().compressed()
    view = model_view(exp, run.sec)
    times: list[float | None] = [] if isinstance(view, str) else [e.time for e in view[1]]
    rot = _frame(plan)
    roles: Mapping[str, str] = plan.roles
    out = []
    for req in plan.requirements:
        item: dict[str, Any] = {"kind": req["kind"], "anchor": req["anchor"], "events": list(req.get("events", [])),
                                "ok": None}
        value = req.get("value")
        if value is None:
            item["why"] = "the demonstrations give no value to check"
        elif len(times) != exp.n_events:
            item["why"] = "the run's key events are not the model's"
        elif req["kind"] == "relative-pose":
            item.update(_relative_pose(value, req["events"], times, run, roles, rot))
        elif req["kind"] == "trajectory":
            item.update(_trajectory(value, times, run, roles, rot))
        else:
            item["why"] = f"a {req['kind']} requirement is not measured by the simulator"
        out.append(item)
    return out


def _at(run: Any, body: str, t: float | None) -> np.ndarray:
    return np.asarray(run.pose(body, t if t is not None else 0.0)[:3], dtype=float)


def _relative_pose(value: Mapping[str, Any], events: Sequence[int], times: Sequence[float | None], run: Any,
                   roles: Mapping[str, str], rot: np.ndarray) -> dict[str, Any]:
    of, to = roles.get(value["of"]), roles.get(value["to"])
    k = events[0] if events else None
    if of is None or to is None or k is None or k >= len(times):
        return {"why": "the plan binds no object to the roles of this requirement"}
    measured = rot.T @ (_at(run, of, times[k]) - _at(run, to, times[k]))
    learned = np.asarray(value["offset"], dtype=float)
    tol = np.maximum(3 * np.asarray(value.get("std", [0, 0, 0]), dtype=float), OFFSET_TOLERANCE)
    err = np.abs(measured - learned)
    return {"ok": bool(np.all(err <= tol)), "of": of, "to": to,
            "measured": [round(float(v), 4) for v in measured], "expected": [round(float(v), 4) for v in learned],
            "tolerance": [round(float(v), 4) for v in tol],
            "detail": f"{of} relative to {to} at key event {k}"}


def _trajectory(value: Mapping[str, Any], times: Sequence[float | None], run: Any, roles: Mapping[str, str],
                rot: np.ndarray) -> dict[str, Any]:
    hand = roles.get("hand")
    parts, ok = [], True
    segments = list(value.get("segments", []))
    long_enough = [g for g in segments if (g.get("length") or {}).get("mean", 1.0) >= MIN_SEGMENT]
    for g in long_enough or segments:   # when every learned segment is short, they are all there is to check
        d = g.get("direction")
        a, b = int(g["from"]), int(g["to"])   # JSON Schema's integers include whole floats (2.0)
        if d is None or hand is None or max(a, b) >= len(times):
            continue
        moved = rot.T @ (_at(run, hand, times[b]) - _at(run, hand, times[a]))
        learned = np.asarray(d["mean"], dtype=float)
        if float(np.linalg.norm(moved)) < 1e-4 or float(np.linalg.norm(learned)) < 1e-6:
            continue
        spread = math.degrees(math.asin(min(1.0, float(np.linalg.norm(d.get("std", [0, 0, 0]))))))
        tol = min(90.0, max(ANGLE_TOLERANCE, 3 * spread))
        angle = _angle(moved, learned)
        ok = ok and angle <= tol
        parts.append({"from": a, "to": b, "angle": round(angle, 1), "tolerance": round(tol, 1),
                      "measured": [round(float(v), 4) for v in moved / np.linalg.norm(moved)],
                      "expected": [round(float(v), 4) for v in learned / np.linalg.norm(learned)]})
    if not parts:
        return {"why": "no hand motion to compare"}
    return {"ok": ok, "segments": parts,
            "detail": "hand direction " + ", ".join(f"{p['from']}->{p['to']} off by {p['angle']} deg (<= {p['tolerance']})"
                                                    for p in parts)}


def describe_requirement(r: Mapping[str, Any]) -> str:
    """One line of text for a checked requirement."""
    state = {True: "met", False: "NOT met", None: "not checked"}[r["ok"]]
    what = f"{r['kind']} {r['anchor'].replace('_', ' ')}"
    if r["ok"] is None:
        return f"requirement {what}: {state} ({r.get('why', '')})"
    if r["kind"] == "relative-pose":
        return (f"requirement {what}: {state}: {r['detail']} at ({', '.join(f'{v:+.3f}' for v in r['measured'])}) m, "
                f"learned ({', '.join(f'{v:+.3f}' for v in r['expected'])}) +- "
                f"({', '.join(f'{v:.3f}' for v in r['tolerance'])})")
    return f"requirement {what}: {state}: {r['detail']}"
