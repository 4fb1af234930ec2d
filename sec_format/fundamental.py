"""The six fundamental SECs of the paper's Fig. 7a (SPEC section 5).

Nodes: H the hand, 1 the object the hand touches, 2 the other object (or the
piece that appears). These are the textbook chains of the six goal
categories; the ontology's prototypes extend them (with background, and per
instantiation).
"""

from __future__ import annotations

from .model import SEC, Node

__all__ = ["FUNDAMENTAL", "fundamental", "fundamental_secs"]

#: goal category -> rows, as printed in Fig. 7a
FUNDAMENTAL: dict[str, dict[str, str]] = {
    "Rearrange": {"H,1": "NTN"},
    "Destroy": {"H,1": "NTTN", "H,2": "AATN", "1,2": "AANN"},
    "Break": {"H,1": "NTTN", "H,2": "AANN", "1,2": "AANN"},
    "TakeDown": {"H,1": "NTTN", "H,2": "NNNN", "1,2": "TTNN"},
    "Hide": {"H,1": "NTTN", "H,2": "NNAA", "1,2": "NNAA"},
    "Construct": {"H,1": "NTTN", "H,2": "NNNN", "1,2": "NNTT"},
}

_SLUG = {"Rearrange": "rearrange", "Destroy": "destroy", "Break": "break", "TakeDown": "take-down",
         "Hide": "hide", "Construct": "construct"}


def fundamental(goal_category: str) -> SEC:
    """The fundamental SEC of a goal category (``Construct``, ``TakeDown``, ...)."""
    rows = FUNDAMENTAL[goal_category]
    nodes = [Node("H", "hand"), Node("1", "object")] + ([Node("2", "object")] if len(rows) > 1 else [])
    return SEC.from_rows(rows, nodes=nodes, id=_SLUG[goal_category], label=f"fundamental {goal_category} (Fig. 7a)",
                         manipulation=goal_category)


def fundamental_secs() -> dict[str, SEC]:
    """All six, keyed by goal category, in the order of the paper's figure."""
    return {name: fundamental(name) for name in FUNDAMENTAL}
