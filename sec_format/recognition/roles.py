"""Which node of a prepared SEC plays which role of a manipulation (Fig. 8, step 5A).

The tool in the main hand, the main object (what the tool or the hand acts on) and
the second object (what the main object is combined with or separated from):
used by model learning (:mod:`sec_format.recognition.models`) and by the enriched
spatial relations (:mod:`sec_format.recognition.enriched`).

:func:`tool_uses` finds the tool from the structure alone (no role, no label):
the paper's grasp goal 1 (section IV-D), an object the hand holds while it
touches another one, read off the event chain; the zero-shot decision
(:mod:`sec_format.recognition.classification`) uses it when the graph shows no change.
"""

from __future__ import annotations

from dataclasses import dataclass

from .cleaning import main_hand
from ..core.model import SEC
from ..core.inputs import SecSource, as_sec

__all__ = ["role_nodes", "ToolUse", "tool_uses"]


def _held_tool(sec: SEC, hand: str) -> str | None:
    """The tool the hand holds longest (role ``tool``), if any."""
    best, most = None, 0
    for n in sec.nodes:
        if n.role == "tool":
            c = sec.row(n.id, hand).count("T") if sec.has_row(n.id, hand) else 0
            if c > most:
                best, most = n.id, c
    return best


def _partner(sec: SEC, x: str, skip: set[str]) -> str | None:
    """The node (not in ``skip``) that ``x`` touches most, in rows that change."""
    best, most = None, 0
    for r in sec.rows:
        if x in r.pair and r.changes:
            y = r.pair[1] if r.pair[0] == x else r.pair[0]
            c = r.relations.count("T")
            if y not in skip and c > most:
                best, most = y, c
    return best


def role_nodes(sec: SEC) -> dict[str, str]:
    """Role -> node id: the tool in the hand, the main object (what the tool or the hand acts on), the
    second object (what the main object is combined with or separated from)."""
    hand = main_hand(sec)
    if hand is None:
        return {}
    hands = set(sec.hands)
    bg = {n.id for n in sec.nodes if n.role == "background"}
    out: dict[str, str] = {}
    tool = _held_tool(sec, hand)
    if tool is not None:
        out["tool"] = tool
    actor = tool or hand
    # other tool nodes (a tool split into segments by the tracker) are not what the tool acts on
    tools = {n.id for n in sec.nodes if n.role == "tool"}
    main = _partner(sec, actor, hands | bg | tools | {actor})
    if main is None and tool is not None:
        main = _partner(sec, hand, hands | bg | tools)
    if main is not None:
        out["object"] = main
        second = _partner(sec, main, hands | bg | tools | {main, actor})
        if second is not None:
            out["second"] = second
    return out


@dataclass(frozen=True)
class ToolUse:
    """A held object used on another: ``tool`` touches ``target`` from key event ``start`` to ``stop``.

    ``container``: a third object that ``target`` touches throughout the contact and
    that the tool touches too while held (a substance in a container, as stirring
    and scooping need); ``held``: the hand also touches ``target`` during the
    contact (it holds the object the tool works on).
    """

    tool: str
    target: str
    start: int
    stop: int
    container: str | None = None
    held: bool = False


def tool_uses(sec: SecSource, hand: str | None = None) -> list[ToolUse]:
    """The objects ``hand`` (the main hand by default) uses as tools, read from the graph alone.

    The paper's grasp goal 1 (section IV-D): a grasp binds hand and object into a
    hand-tool complex that takes the hand's place, and the tool's contacts are then
    the manipulation's. Unlike grasp goal 3 (grasp to release: the new contact stays
    after the release, constructing) and grasp goal 2 (grasp to separate: a contact
    from before the grasp breaks), a tool is brought to its target and taken away
    again while held. So a use is a pair of objects (not hands, not background)
    whose contact is apart before it begins and apart after it ends (both present),
    with the hand touching the tool at every key event of the contact. When both
    objects of a pair are held around their contact (one hand holds the object,
    the other the tool), the one grasped later is the tool.
    """
    sec = as_sec(sec, "tool_uses", "sec")
    hand = hand or main_hand(sec)
    if hand is None:
        return []
    hands = set(sec.hands)
    bg = {n.id for n in sec.nodes if n.role == "background"}
    objects = [n.id for n in sec.nodes if n.id not in hands and n.id not in bg]
    grip = {x: sec.row(hand, x) for x in objects if sec.has_row(hand, x) and "T" in sec.row(hand, x)}
    # what another hand holds is held too (one hand steadies the object, the other brings the tool)
    steady = {x: [sec.row(o, x) for o in hands - {hand} if sec.has_row(o, x)] for x in objects}
    n = sec.n_events
    found: dict[frozenset[str], ToolUse] = {}
    kept = set(objects)
    for r in sec.rows:  # the rows, not every pair of objects: linear in the size of the SEC
        if "T" not in r.relations or not set(r.pair) <= kept or r.pair[0] == r.pair[1]:
            continue
        for t, y in (r.pair, r.pair[::-1]):
            held_t = grip.get(t)
            if held_t is None:
                continue
            rel = r.relations
            contact = [k for k, c in enumerate(rel) if c == "T"]
            if not contact:
                continue
            a, b = contact[0], contact[-1]
            if a == 0 or rel[a - 1] != "N" or b + 1 >= n or rel[b + 1] != "N":
                continue
            if any(held_t[k] != "T" for k in contact):
                continue
            holds = [g for g in (grip.get(y),) if g is not None] + steady[y]
            held = any(g[k] == "T" for g in holds for k in contact)
            container = next((z for z in objects if z not in (t, y) and sec.has_row(y, z)
                              and all(c == "T" for c in sec.row(y, z)[a:b + 1]) and sec.has_row(t, z)
                              and any(c == "T" and held_t[k] == "T" for k, c in enumerate(sec.row(t, z)))), None)
            use = ToolUse(t, y, a, b, container, held)
            key = frozenset((t, y))
            other = found.get(key)
            found[key] = use if other is None else _the_tool(grip, use, other)
    return sorted(found.values(), key=lambda u: (u.start, u.tool, u.target))


def _the_tool(grip: dict[str, str], a: ToolUse, b: ToolUse) -> ToolUse:
    """Of one pair read both ways, the reading whose tool the hand grasps later (the object held first is what
    the tool is brought to), else holds for less time; when the two cannot be told apart, one reading (by id)
    with either's container and holding, so that the answer does not depend on how the nodes are named."""
    ka = (grip[a.tool].find("T"), -grip[a.tool].count("T"))
    kb = (grip[b.tool].find("T"), -grip[b.tool].count("T"))
    if ka != kb:
        return a if ka > kb else b
    first = a if a.tool < b.tool else b
    return ToolUse(first.tool, first.target, first.start, first.stop, a.container or b.container, a.held or b.held)
