"""Which node of a prepared SEC plays which role of a manipulation (Fig. 8, step 5A).

The tool in the main hand, the main object (what the tool or the hand acts on) and
the second object (what the main object is combined with or separated from):
used by model learning (:mod:`sec_format.recognition`) and by the enriched
spatial relations (:mod:`sec_format.enriched`).
"""

from __future__ import annotations

from .cleaning import main_hand
from .model import SEC

__all__ = ["role_nodes"]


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
