"""Spatial anchors (Fig. 8 step 6B): where things are at the model SEC's temporal anchors.

The model SEC's key events are the temporal anchors (step 6A). At each of them
the observations the model was learned from say where the hand and the objects
were; :func:`spatial_anchors` expresses those poses in the model's
object-centred frame and averages them over the observations, with their
spread. The frame follows Section VI-B of the paper: the origin O is the
centre of the first touched object (the *primary*, role ``1``) at the first
touch; the main direction x runs from O to the centre of the second object
(role ``2``) in the table plane; z is up. When the two objects touch or one
hides the other at the first touch (a pile, a cover), or there is no second
object, the direction from O says nothing and x is the scene's x axis.

Per motion segment (between consecutive key events) the hand's start and end
points S and E are given; what the manipulation needs at each anchor comes
from the ontology's requirement individuals (``sec:Requirement``, through
:func:`sec_format.ontology.access.requirements`): a pose, the relative pose of the
two objects at release, or the trajectory (the hand's measured direction, length and speed into
and out of the anchor). The result is a JSON-ready dict, stored in the model's
``meta["spatial_anchors"]``.

Observations are SECs with pose annotations (``Annotation.pose``) on their
key events, as GraphML sheets, MANIAC ``GraphML.xml`` files (metres) and the
simulator's MCAP logs (through :func:`sec_format.converters.pose_log.with_poses`)
carry them. Each observation is put in correspondence with the model by the
roles its nodes play (hand, primary, secondary, background); an observation
whose chain on those rows is not the model's is left out, and said so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from ..core.model import SEC
from ..core.inputs import SecSource, as_sec, as_secs

__all__ = ["spatial_anchors", "Roles", "action_roles", "role_model", "ANCHOR_KEY"]

#: the key of ``SEC.meta`` that holds the spatial anchors
ANCHOR_KEY = "spatial_anchors"
_COINCIDENT = 0.01  # m: closer than this in the table plane, two centres give no direction


@dataclass(frozen=True)
class Roles:
    """The nodes that play the roles of Section VI-B in one SEC, and the key events that define its phases."""

    hand: str
    primary: str
    background: str | None
    secondary: str | None
    touch: int       # key event of the hand's first N->T with the primary
    release: int     # key event of the hand's following T->N
    #: when the primary is a tool: the nodes that appear touching it (the pieces a cut makes)
    pieces: tuple[str, ...] = ()
    #: the object the primary is moved off while it is moved onto the secondary (push from x to y)
    source: str | None = None
    #: a second hand that holds an object while the hand acts (bimanual: hold and cut), :mod:`.bimanual`
    support: str | None = None

    def mapping(self) -> dict[str, str | None]:
        out = {"hand": self.hand, "primary": self.primary, "secondary": self.secondary, "background": self.background}
        if self.source is not None:
            out["source"] = self.source
        if self.support is not None:
            out["support_hand"] = self.support
        return out


def action_roles(sec: SEC) -> Roles:
    """Hand, primary (first touched), secondary and background of a SEC; ValueError if it has no touch."""
    hands = sec.hands
    if not hands:
        raise ValueError(f"SEC {sec.id or ''} has no hand node: no action to anchor")
    first: tuple[float, int, str, str] | None = None
    for row in sec.rows:
        a, b = row.pair
        if (a in hands) == (b in hands):
            continue
        hand, other = (a, b) if a in hands else (b, a)
        if sec.node(other).role == "background":
            continue
        k = next((k for k in range(1, len(row.relations)) if row.relations[k - 1] != "T" and row.relations[k] == "T"), None)
        # the most confident such row (a learned model keeps rows seen in few observations), then the earliest
        cand = (-(row.confidence if row.confidence is not None else 1.0), k, hand, other) if k is not None else None
        if cand is not None and (first is None or cand[:2] < first[:2]):
            first = cand
    if first is None:
        raise ValueError(f"SEC {sec.id or ''}: the hand never starts touching an object")
    _, touch, hand, primary = first
    rel = sec.row(hand, primary)
    release = next((k for k in range(touch + 1, len(rel)) if rel[k] != "T"), len(rel) - 1)
    grounds = [n.id for n in sec.nodes if n.role == "background"]
    background = next((g for g in grounds if sec.has_row(primary, g) and len(set(sec.row(primary, g))) > 1),
                      grounds[0] if grounds else None)
    secondary = None
    best = -1
    if sec.node(primary).role == "tool":   # the hand-tool complex acts on what the tool works on (grasp goal 1)
        from .tools import tool_target

        target = tool_target(sec, primary)
        pres = sec.presence()
        pieces = tuple(n.id for n in sec.nodes if n.id not in (hand, primary, target) and n.role == "object"
                       and pres[n.id][0] == "0" and "1" in pres[n.id] and sec.has_row(primary, n.id)
                       and "T" in sec.row(primary, n.id))
        from .bimanual import support_hand

        return Roles(hand, primary, background, target, touch, release, pieces, support=support_hand(sec, hand, target))
    for n in sec.nodes:
        if n.id in (hand, primary) or n.role in ("hand", "background"):
            continue
        changes = len(set(sec.row(primary, n.id))) > 1
        appears = len(set(sec.presence()[n.id])) > 1
        score = 2 * changes + appears
        if score > best and score > 0:
            best, secondary = score, n.id
    # moved from one object onto another (push from x to y): the edge that forms names the secondary (as the
    # classification's evidence), the object left is the source
    if secondary is not None and not sec.presence()[secondary].count("0"):
        moved = sec.row(primary, secondary)
        if moved[0] == "T" and moved[-1] == "N":
            onto = [n.id for n in sec.nodes if n.id not in (hand, primary, secondary) and n.role == "object"
                    and sec.row(primary, n.id)[0] == "N" and sec.row(primary, n.id)[-1] == "T"
                    and "A" not in sec.row(primary, n.id)]
            if len(onto) == 1:
                return Roles(hand, primary, background, onto[0], touch, release, (), secondary)
    return Roles(hand, primary, background, secondary, touch, release)


def role_model(model: SEC) -> SEC:
    """The model on its role nodes only (hand, primary, secondary, background), compressed.

    A model learned from noisy recordings keeps rows of other segments; the
    anchors and the plan are about the nodes that play the action's roles,
    and their key events are the columns where a role row changes.
    """
    roles = action_roles(model)
    keep = {x for x in roles.mapping().values() if x is not None} | set(roles.pieces)
    return model.without_nodes([n for n in model.node_ids if n not in keep]).compressed()


def _chain(sec: SEC, roles: Roles) -> tuple[list[str], list[int]]:
    """The relations of the role rows, compressed, and the first original key event of each column."""
    names = [x for x in (roles.hand, roles.primary, roles.secondary, roles.background, roles.source, roles.support)
             if x is not None]
    names += list(roles.pieces)
    rows = [sec.row(a, b) for i, a in enumerate(names) for b in names[i + 1:]]
    cols = ["".join(r[k] for r in rows) for k in range(sec.n_events)]
    out: list[str] = []
    firsts: list[int] = []
    for k, c in enumerate(cols):
        if not out or c != out[-1]:
            out.append(c)
            firsts.append(k)
    return out, firsts


def _in_order(model: list[str], obs: list[str], firsts: list[int]) -> list[int] | None:
    """The observation key event of each model key event: the first later one in the same state.

    Exact chains match column for column; a noisy recording (MANIAC) has
    extra flicker columns in between, which this skips.
    """
    out: list[int] = []
    j = 0
    for col in model:
        while j < len(obs) and obs[j] != col:
            j += 1
        if j == len(obs):
            return None
        out.append(firsts[j])
        j += 1
    return out


def _positions(sec: SEC, k: int) -> dict[str, tuple[np.ndarray, float | None]]:
    """Node -> (position, yaw) from the pose annotations at key event ``k`` (scene frame)."""
    out: dict[str, tuple[np.ndarray, float | None]] = {}
    for a in sec.annotations_at(k):
        if a.node is not None and a.pose is not None and a.pose.position is not None and a.pose.frame in (None, "world"):
            yaw = None
            if a.pose.orientation is not None:
                x, y, z, w = a.pose.orientation
                yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            out[a.node] = (np.asarray(a.pose.position, dtype=float), yaw)
    return out


def _filled(per_event: list[dict[str, tuple[np.ndarray, float | None]]], firsts: list[int],
            nodes: list[str]) -> list[dict[str, tuple[np.ndarray, float | None]]]:
    """Poses at the chosen key events; a node without one there takes its latest earlier pose, else its next.

    Vision trackers (MANIAC) lose a segment's pose at some key frames; an
    object does not move while nothing touches it, so the neighbour is a fair stand-in.
    """
    out = []
    for k in firsts:
        d = dict(per_event[k])
        for n in nodes:
            if n in d:
                continue
            before = next((per_event[j][n] for j in range(k - 1, -1, -1) if n in per_event[j]), None)
            after = next((per_event[j][n] for j in range(k + 1, len(per_event)) if n in per_event[j]), None)
            if before is not None or after is not None:
                d[n] = before if before is not None else after  # type: ignore[assignment]
        out.append(d)
    return out


def _frame(origin: np.ndarray, towards: np.ndarray | None) -> np.ndarray:
    """Rotation whose columns are the frame's x, y, z axes in the scene frame."""
    x = np.array([1.0, 0.0, 0.0])
    if towards is not None:
        d = np.array([towards[0] - origin[0], towards[1] - origin[1], 0.0])
        if np.linalg.norm(d) >= _COINCIDENT:
            x = d / np.linalg.norm(d)
    z = np.array([0.0, 0.0, 1.0])
    return np.column_stack([x, np.cross(z, x), z])


def direction_is_defined(model: SEC, roles: Roles) -> bool:
    """Whether O -> secondary gives a main direction: a secondary apart from the primary at the first touch."""
    if roles.secondary is None:
        return False
    return model.row(roles.primary, roles.secondary)[roles.touch] == "N"


def _stats(values: Sequence[np.ndarray]) -> dict[str, Any]:
    arr = np.asarray(values, dtype=float)
    return {"mean": [round(float(v), 6) for v in arr.mean(axis=0)],
            "std": [round(float(v), 6) for v in arr.std(axis=0)], "n": len(values)}


def _scalar(values: Sequence[float]) -> dict[str, Any]:
    arr = np.asarray(values, dtype=float)
    return {"mean": round(float(arr.mean()), 6), "std": round(float(arr.std()), 6), "n": len(values)}


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _anchor_events(roles: Roles, window: tuple[int, int] | None = None) -> dict[str, list[int]]:
    """The model key events each ontology anchor name refers to: of the hand's contact with the primary, or of
    ``window`` (touch, release: a tool's contact with its target)."""
    touch, release = window if window is not None else (roles.touch, roles.release)
    return {"before_touch": [touch - 1], "first_touch": [touch],
            "continuous_contact": list(range(touch, release)),
            "just_before_release": [release - 1], "at_release": [release]}


def spatial_anchors(model: SecSource, observations: Iterable[SecSource], instantiation: str | None = None) -> dict[str, Any]:
    """The spatial anchors of ``model`` from pose-annotated ``observations`` (JSON-ready, see the module doc).

    ``instantiation`` names the ontology instantiation whose requirements are
    reported (default: the model's ``manipulation`` claim).
    """
    model = as_sec(model, "spatial_anchors", "model")
    observations = as_secs(observations, "spatial_anchors", "observations")
    from ..ontology import access as ontology

    model = role_model(model)
    m_roles = action_roles(model)
    m_chain, _ = _chain(model, m_roles)
    names = ("hand", "primary", "secondary", "background", "source", "support_hand")
    m_nodes = m_roles.mapping()
    defined = direction_is_defined(model, m_roles)
    per_event: list[dict[str, list[np.ndarray]]] = [{} for _ in m_chain]
    yaws: list[dict[str, list[float]]] = [{} for _ in m_chain]
    times: list[list[float]] = [[] for _ in m_chain]
    labels: dict[str, set[str]] = {}
    used: list[str] = []
    skipped: list[dict[str, str]] = []
    tool_path = _tool_events(model, m_roles)
    support = _support_events(model, m_roles) if m_roles.support is not None else None
    for i, obs in enumerate(observations):
        oid = obs.id or f"observation {i}"
        units = {a.extra.get("position_units") for a in obs.annotations if a.pose is not None and a.extra}
        if units - {None, "m"}:
            skipped.append({"observation": oid, "reason": f"its poses are in {', '.join(sorted(map(str, units - {None, 'm'})))}, "
                            "not metres"})
            continue
        try:
            o_roles = action_roles(obs)
        except ValueError as exc:
            skipped.append({"observation": oid, "reason": str(exc)})
            continue
        if (o_roles.secondary is None) != (m_roles.secondary is None) or \
                (o_roles.background is None) != (m_roles.background is None) or \
                (o_roles.source is None) != (m_roles.source is None) or \
                (o_roles.support is None) != (m_roles.support is None):
            skipped.append({"observation": oid, "reason": "its nodes do not play the model's roles"})
            continue
        o_chain, o_firsts = _chain(obs, o_roles)
        firsts = _in_order(m_chain, o_chain, o_firsts)
        if firsts is None:
            skipped.append({"observation": oid, "reason": f"the model's {len(m_chain)} key events do not occur in "
                            f"order among its {len(o_chain)} on the role rows"})
            continue
        o_nodes = o_roles.mapping()
        at = _filled([_positions(obs, k) for k in range(obs.n_events)], firsts,
                     [n for n in o_nodes.values() if n is not None])
        if not all(o_nodes["primary"] in p and o_nodes["hand"] in p for p in at):
            skipped.append({"observation": oid, "reason": "no pose of the hand and the touched object at every key event"})
            continue
        primary, secondary = o_roles.primary, o_roles.secondary
        if m_roles.pieces:
            if len(o_roles.pieces) != len(m_roles.pieces):
                skipped.append({"observation": oid, "reason": f"the tool makes {len(o_roles.pieces)} new pieces, "
                                f"the model {len(m_roles.pieces)}"})
                continue
            at = _filled([_positions(obs, k) for k in range(obs.n_events)], firsts,
                         [n for n in [*o_nodes.values(), *o_roles.pieces] if n is not None])
        if tool_path is not None:
            if not _tool_use(at, o_roles, tool_path, times_of=[obs.events[f].time for f in firsts]):
                skipped.append({"observation": oid, "reason": "no pose of the tool's target at the tool's touch"})
                continue
        if support is not None and not _support_use(at, o_roles, support):
            skipped.append({"observation": oid, "reason": "no pose of the holding hand and what it holds at its touch"})
            continue
        origin = at[m_roles.touch][primary][0]
        sec_pos = at[m_roles.touch].get(secondary) if secondary else None
        rot = _frame(origin, sec_pos[0] if (defined and sec_pos is not None) else None)
        yaw0 = math.atan2(rot[1, 0], rot[0, 0])
        for k, p in enumerate(at):
            for role in names[:3]:
                node = o_nodes.get(role)
                if node is None or node not in p:
                    continue
                per_event[k].setdefault(role, []).append(rot.T @ (p[node][0] - origin))
                yaw = p[node][1]
                if yaw is not None:
                    yaws[k].setdefault(role, []).append(_wrap(yaw - yaw0))
            t = obs.events[firsts[k]].time if firsts[k] < obs.n_events else None
            if t is not None:
                times[k].append(t)
        for role in names:
            node = o_nodes.get(role)
            if node is not None:
                n = obs.node(node)
                labels.setdefault(role, set()).add(n.label or n.id)
        used.append(oid)
    events = []
    for k in range(len(m_chain)):
        events.append({"event": k, "time": _scalar(times[k]) if times[k] else None,
                       "positions": {r: _stats(v) for r, v in per_event[k].items()},
                       "yaw": {r: _scalar(v) for r, v in yaws[k].items()}})
    segments = []
    for k in range(len(m_chain) - 1):
        s, e = per_event[k].get("hand"), per_event[k + 1].get("hand")
        if not s or not e:
            continue
        seg = [b - a for a, b in zip(s, e)]
        lengths = [float(np.linalg.norm(v)) for v in seg]
        dirs = [v / n for v, n in zip(seg, lengths) if n > 1e-9]
        dts = [b - a for a, b in zip(times[k], times[k + 1])] if times[k] and times[k + 1] else []
        segments.append({"from": k, "to": k + 1, "S": _stats(s), "E": _stats(e), "length": _scalar(lengths),
                         "direction": _stats(dirs) if dirs else None,
                         "speed": _scalar([n / dt for n, dt in zip(lengths, dts) if dt > 0]) if dts else None})
    out: dict[str, Any] = {
        "roles": {r: m_nodes.get(r) for r in names if m_nodes.get(r) is not None},
        "labels": {m_nodes.get(r): sorted(v) for r, v in labels.items() if m_nodes.get(r) is not None},
        "frame": {"origin": f"centre of {m_roles.primary} at key event {m_roles.touch} (first touch)",
                  "x_axis": (f"towards the centre of {m_roles.secondary}, in the table plane" if defined
                             else "the scene's x axis (no second object apart from the first at the first touch)"),
                  "z_axis": "up"},
        "direction_defined": defined,
        "phases": {"touch": m_roles.touch, "release": m_roles.release},
        "mode": _mode(model, m_roles),
        **({"tool": _tool_summary(tool_path, m_roles)} if tool_path is not None else {}),
        **({"support": _support_summary(support)} if support is not None else {}),
        "events": events,
        "segments": segments,
        "observations": {"used": used, "skipped": skipped},
    }
    name = instantiation or model.manipulation or model.label
    if name:
        try:
            inst = ontology.instantiation(name)
        except ontology.UnknownTermError:
            inst = None
        if inst is not None:
            out["instantiation"] = inst.name
            # with a tool, the hand-tool complex takes the hand's place: the anchors are its contact with the target
            window = (tool_path["events"][0], tool_path["events"][-1]) if tool_path is not None else None
            out["requirements"] = _requirements(inst, m_roles, events, segments, window)
    return out


def _tool_events(model: SEC, roles: Roles) -> dict[str, Any] | None:
    """When the primary is a tool: the model key events of its use (its touch of the target, each piece
    appearing, its leaving the target), and lists to collect the observations' values in; else None."""
    if model.node(roles.primary).role != "tool" or roles.secondary is None:
        return None
    row = model.row(roles.primary, roles.secondary)
    t0 = next(k for k in range(1, len(row)) if row[k - 1] == "N" and row[k] == "T")
    t1 = next((k for k in range(t0 + 1, len(row)) if row[k] != "T"), len(row) - 1)
    pres = model.presence()
    appear = [pres[p].find("1") for p in roles.pieces]
    leave = [next((k for k in range(a, model.n_events) if model.row(roles.primary, p)[k] == "N"), a)
             for a, p in zip(appear, roles.pieces)]
    events = sorted({t0, *appear, t1, *leave})
    return {"events": events, "appear": appear, "hand": {k: [] for k in events}, "tool": {k: [] for k in events},
            "yaw": [], "speed": [], "radius": []}


def _tool_use(at: list[dict[str, tuple[np.ndarray, float | None]]], roles: Roles, path: dict[str, Any],
              times_of: Sequence[float | None]) -> bool:
    """Collect one observation's use path: the hand and the tool's centre in the target's yaw frame at the use's
    key events, the tool's yaw relative to the target's (mod pi), and the hand's mean speed into the deepest
    point; False if unposed."""
    from .tools import use_path_in_frame

    t0 = path["events"][0]
    ref = at[t0].get(roles.secondary or "")
    tool = at[t0].get(roles.primary)
    if ref is None or ref[1] is None or tool is None or tool[1] is None:
        return False
    points, tools = {}, {}
    for k in path["events"]:
        h, t = at[k].get(roles.hand), at[k].get(roles.primary)
        if h is None:
            return False
        points[k] = use_path_in_frame((ref[0], ref[1]), h[0])
        if t is not None:   # the tool's centre: the task frame of a hand that holds it differently (the arm)
            tools[k] = use_path_in_frame((ref[0], ref[1]), t[0])
    for k, v in points.items():
        path["hand"][k].append(v)
        if k in tools:
            path["tool"][k].append(tools[k])
    path["yaw"].append((tool[1] - ref[1] + math.pi / 2) % math.pi - math.pi / 2)
    path["radius"].append(float(np.linalg.norm(points[t0][:2])))
    deep = min(points, key=lambda k: points[k][2])
    ta, tb = times_of[t0], times_of[deep]
    if deep != t0 and ta is not None and tb is not None and tb > ta:
        path["speed"].append(float(np.linalg.norm(points[deep] - points[t0])) / (tb - ta))
    return True


def _half_turn_mean(angles: Sequence[float]) -> dict[str, Any]:
    """Mean and spread of angles that mean the same turned by half a turn (a blade's yaw): on the doubled circle."""
    if not angles:
        return {"mean": 0.0, "std": 0.0, "n": 0}
    a = 2 * np.asarray(angles, dtype=float)
    mean = math.atan2(float(np.sin(a).mean()), float(np.cos(a).mean())) / 2
    dev = [(x - mean + math.pi / 2) % math.pi - math.pi / 2 for x in angles]
    return {"mean": round(mean, 6), "std": round(float(np.sqrt(np.mean(np.square(dev)))), 6), "n": len(angles)}


def _tool_summary(path: dict[str, Any], roles: Roles) -> dict[str, Any]:
    """The learned use path of a tool (JSON-ready): ``meta["spatial_anchors"]["tool"]``, planned by
    :func:`sec_format.execution.tools.plan_tool`."""
    return {"target": roles.secondary, "pieces": list(roles.pieces), "appear": path["appear"],
            "frame": f"centre of {roles.secondary} at key event {path['events'][0]}, x along its own x axis, z up",
            "path": [{"event": k, "hand": _stats(path["hand"][k]),
                      **({"tool": _stats(path["tool"][k])} if len(path["tool"][k]) == len(path["hand"][k]) else {})}
                     for k in path["events"] if path["hand"][k]],
            "yaw": _half_turn_mean(path["yaw"]),
            "speed": float(np.median(path["speed"])) if path["speed"] else None,
            # the touch's distance from the target's centre in the table plane (where a stirring tool circles)
            "radius": round(float(np.mean(path["radius"])), 6) if path["radius"] else None}


def _support_events(model: SEC, roles: Roles) -> dict[str, Any]:
    """Where the model's support hand touches and lets go of the held object (key events), and what it holds."""
    assert roles.support is not None and roles.secondary is not None
    row = model.row(roles.support, roles.secondary)
    touch = next(k for k in range(len(row)) if row[k] == "T")
    release = next((k for k in range(touch, len(row)) if row[k] != "T"), len(row) - 1)
    return {"hand": roles.support, "object": roles.secondary, "touch": touch, "release": release,
            "positions": [], "yaws": []}


def _support_use(at: list[dict[str, tuple[np.ndarray, float | None]]], roles: Roles, info: dict[str, Any]) -> bool:
    """Collect one observation's holding pose (the hand in the held object's yaw frame at its touch); False if unposed."""
    from .tools import use_path_in_frame

    pose = at[info["touch"]]
    h, o = pose.get(roles.support), pose.get(roles.secondary)
    if h is None or o is None or o[1] is None:
        return False
    info["positions"].append(use_path_in_frame((o[0], float(o[1])), h[0]))
    if h[1] is not None:
        info["yaws"].append(float(h[1]) - float(o[1]))
    return True


def _support_summary(info: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready support anchors (the mean holding position and yaw over the observations)."""
    return {"hand": info["hand"], "object": info["object"], "touch": info["touch"], "release": info["release"],
            "position": _stats(info["positions"]) if info["positions"] else None,
            "yaw": _half_turn_mean(info["yaws"]) if info["yaws"] else None}


def _mode(model: SEC, roles: Roles) -> str:
    """``tool`` when the primary is a tool the hand uses; ``pick-and-place`` when, while the hand holds it, the
    primary touches nothing else (an air phase), else ``push``."""
    if model.node(roles.primary).role == "tool":
        return "tool"
    others = [n for n in model.node_ids if n not in (roles.primary, roles.hand)]
    for k in range(roles.touch, roles.release):
        if all(model.row(roles.primary, n)[k] != "T" for n in others):
            return "pick-and-place"
    return "push"


def _requirements(inst: Any, roles: Roles, events: list[dict[str, Any]], segments: list[dict[str, Any]],
                  window: tuple[int, int] | None = None) -> list[dict[str, Any]]:
    """Each ontology requirement of the instantiation with the anchored value it asks for."""
    where = _anchor_events(roles, window)
    out = []
    for req in inst.requirements:
        ks = [k for k in where.get(req.anchor, []) if 0 <= k < len(events)]
        item: dict[str, Any] = {"anchor": req.anchor, "kind": req.kind, "detail": req.detail, "iri": req.iri,
                                "events": ks}
        if not ks:
            item["value"] = None
        elif req.kind == "pose":
            item["value"] = {"hand": events[ks[0]]["positions"].get("hand"), "yaw": events[ks[0]]["yaw"].get("hand")}
        elif req.kind == "relative-pose":
            pos = events[ks[0]]["positions"]
            p, s = pos.get("primary"), pos.get("secondary") or events[roles.touch]["positions"].get("secondary")
            item["value"] = None if p is None or s is None else {
                "of": "primary", "to": "secondary",
                "offset": [round(a - b, 6) for a, b in zip(p["mean"], s["mean"])],
                "std": [round(math.hypot(a, b), 6) for a, b in zip(p["std"], s["std"])]}
        else:  # trajectory (or a hand shape, which poses cannot give)
            # the hand's motion into and out of the anchor: measured direction, length and speed per segment
            segs = [g for g in segments if g["to"] in ks or g["from"] in ks]
            item["value"] = {"segments": [{"from": g["from"], "to": g["to"], "direction": g["direction"],
                                           "length": g["length"], "speed": g["speed"]} for g in segs]
                             } if req.kind == "trajectory" else None
        out.append(item)
    return out


def describe(anchors: Mapping[str, Any]) -> list[str]:
    """Lines of text describing stored spatial anchors (``sec anchors``, ``sec learn --anchors``)."""
    lines = [f"frame: O = {anchors['frame']['origin']}; x = {anchors['frame']['x_axis']}; z up",
             "roles: " + ", ".join(f"{r} = {n}" + (f" ({', '.join(anchors['labels'].get(n, []))})" if anchors['labels'].get(n) else "")
                                   for r, n in anchors["roles"].items()),
             f"mode: {anchors['mode']}; observations used: {len(anchors['observations']['used'])}, "
             f"skipped: {len(anchors['observations']['skipped'])}"]
    for s in anchors["observations"]["skipped"]:
        lines.append(f"  skipped {s['observation']}: {s['reason']}")
    for e in anchors["events"]:
        parts = [f"{r} {_fmt(v['mean'])} +- {max(v['std']):.3f}" for r, v in e["positions"].items()]
        lines.append(f"key event {e['event']}: " + "; ".join(parts))
    for s in anchors["segments"]:
        lines.append(f"segment {s['from']}->{s['to']}: hand S {_fmt(s['S']['mean'])} E {_fmt(s['E']['mean'])} "
                     f"(length {s['length']['mean']:.3f} +- {s['length']['std']:.3f} m)")
    sup = anchors.get("support")
    if sup and sup.get("position"):
        lines.append(f"support: {sup['hand']} holds {sup['object']} from key event {sup['touch']} to {sup['release']}, "
                     f"touching at {_fmt(sup['position']['mean'])} +- {max(sup['position']['std']):.3f} in its frame")
    for r in anchors.get("requirements", []):
        lines.append(f"requires {r['kind']} {r['anchor'].replace('_', ' ')} (key events {r['events']}): "
                     f"{_value(r.get('value'))}")
    return lines


def _fmt(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:+.3f}" for x in v) + ")"


def _value(v: Any) -> str:
    if v is None:
        return "not measurable from poses"
    if "offset" in v:
        return f"{v['of']} at {_fmt(v['offset'])} from {v['to']} (+- {max(v['std']):.3f} m)"
    if "segments" in v:
        return "; ".join(f"hand {g['from']}->{g['to']} along {_fmt(g['direction']['mean']) if g['direction'] else '-'}"
                         + (f" at {g['speed']['mean']:.3f} m/s" if g["speed"] else "") for g in v["segments"]) or "no segment"
    if "hand" in v and v["hand"] is not None:
        return f"hand at {_fmt(v['hand']['mean'])}"
    return str(v)
