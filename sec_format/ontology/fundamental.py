"""The six fundamental SECs of the paper's Fig. 7a (SPEC section 5), from the ontology.

Nodes: H the hand, 1 the object the hand touches, 2 the other object (or the
piece that appears). They are the ontology's goal-category prototypes without
a background node; the ontology is their single source.
"""

from __future__ import annotations

from ..core.model import SEC

__all__ = ["GOAL_CATEGORIES", "fundamental", "fundamental_secs"]

#: the six goal categories in the order of the paper's figure, with the file names used for them
GOAL_CATEGORIES: dict[str, str] = {"Rearrange": "rearrange", "Destroy": "destroy", "Break": "break",
                                   "TakeDown": "take-down", "Hide": "hide", "Construct": "construct"}


def fundamental(goal_category: str) -> SEC:
    """The fundamental SEC of a goal category (``Construct``, ``TakeDown``, ...)."""
    from .access import prototypes

    if goal_category not in GOAL_CATEGORIES:
        raise KeyError(f"no goal category {goal_category!r}; known: {', '.join(GOAL_CATEGORIES)}")
    (proto,) = prototypes(goal_category, with_background=False)
    return proto.sec.replace(id=GOAL_CATEGORIES[goal_category], label=f"fundamental {goal_category} (Fig. 7a)",
                             manipulation=goal_category, meta={})


def fundamental_secs() -> dict[str, SEC]:
    """All six, keyed by goal category, in the order of the paper's figure."""
    return {name: fundamental(name) for name in GOAL_CATEGORIES}
