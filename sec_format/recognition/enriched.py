"""Enriched SECs: static and dynamic spatial relations between the roles of a manipulation.

After Ziaeetabar et al. (2017, 2018), "Recognition and prediction of
manipulation actions using Enriched Semantic Event Chains": besides touching,
the relations *above / below* (static) and *getting close / moving apart /
moving together / stable* (dynamic) between object pairs, read at every key
event from the segments' positions (MANIAC GraphML ``pos_X/Y/Z``, kept by the
reader as pose annotations). They are computed for the pairs of the roles a
learned model knows (:func:`sec_format.recognition.models.object_roles`): the hand
``h``, the *actor* ``a`` (the tool in the hand, else the main object) and the
*target* ``t`` (what the tool acts on, else what the main object is combined
with). Every relation is unit-free, so 3-D metres and 2-D pixels compare:

* static ``<pair>:v`` per key event: ``O`` the first node is above the second
  (the vertical share of their offset is over :data:`VERTICAL`, i.e. more than
  30 degrees up), ``U`` under it, ``L`` level, ``-`` one of them absent;
* dynamic ``<pair>:d`` per step between key events: ``G`` getting close (the
  distance shrinks by more than :data:`CHANGE`), ``M`` moving apart (grows by
  more), ``T`` moving together (the distance stays but the pair's midpoint
  moves by more than :data:`CHANGE` of the distance), ``S`` stable, ``-``.

The thresholds are fixed a priori (a 10 % change, 30 degrees), not fitted.
Which axis is *up* depends on the units: in image pixels ``y`` points down
(up = ``-y``); the MANIAC 3-D positions are in the frame of a camera looking
down at the table, so up is towards the camera (``-z``). Runs of a letter
are merged, as SEC columns without change are, and two recordings compare
row by row by a normalised edit distance (:func:`enriched_similarity`).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Mapping, Sequence

from ..core.model import SEC
from ..core.inputs import SecSource, as_sec
from .motion import CHANGE, pair_steps, positions

__all__ = ["VERTICAL", "CHANGE", "UP", "positions", "pair_steps", "enriched_rows", "enriched_relations",
           "enriched_similarity"]

#: the vertical share of a pair's offset above which one node is *above* the other (sin 30 degrees)
VERTICAL = 0.5
#: the *up* direction per position unit (``meta["maniac"]["position_units"]`` / annotation ``extra``)
UP: Mapping[str, tuple[float, float, float]] = {"px": (0.0, -1.0, 0.0), "m": (0.0, 0.0, -1.0)}


def _squeeze(s: str) -> str:
    return "".join(ch for i, ch in enumerate(s) if i == 0 or s[i - 1] != ch)


def _static_row(pos: Sequence[Mapping[str, tuple[float, float, float]]], a: str, b: str,
                up: tuple[float, float, float]) -> str:
    """The static relation of ``a`` to ``b`` per key event: ``O`` above, ``U`` under, ``L`` level, ``-``."""
    static = []
    for frame in pos:
        pa, pb = frame.get(a), frame.get(b)
        if pa is None or pb is None:
            static.append("-")
            continue
        off = [x - y for x, y in zip(pa, pb)]
        d = math.sqrt(sum(x * x for x in off))
        v = sum(x * u for x, u in zip(off, up)) / d if d > 0 else 0.0
        static.append("O" if v > VERTICAL else "U" if v < -VERTICAL else "L")
    return "".join(static)


def _pair_rows(pos: Sequence[Mapping[str, tuple[float, float, float]]], a: str, b: str,
               up: tuple[float, float, float] | None) -> dict[str, str]:
    dynamic = pair_steps(pos, a, b)
    out = {"d": _squeeze(dynamic)} if any(c != "-" for c in dynamic) else {}
    static = _static_row(pos, a, b, up) if up is not None else ""
    if any(c != "-" for c in static):
        out["v"] = _squeeze(static)
    return out


def enriched_rows(sec: SecSource, pairs: Sequence[tuple[str, str]] | None = None
                  ) -> dict[tuple[str, str], dict[str, str]]:
    """The enriched SEC (eSEC) as rows of the chain: per pair (default: every row of ``sec``), aligned with
    its key events, ``"v"`` the static relation of the first node to the second (``O`` above, ``U`` under,
    ``L`` level; only when *up* is known from the position units) and ``"d"`` the dynamic one (``G``, ``M``,
    ``T``, ``S``; the step that arrives at each key event, ``-`` at the first), ``-`` where either node has
    no position. Pairs whose nodes never have positions together are left out, so a SEC without positions
    gives ``{}`` (the touching rows alone: the plain SEC). Relations that need an object's extent (inside,
    around, surround in Ziaeetabar et al. 2017) are not read: the inputs carry positions only (MANIAC: a
    segment's centroid; a pose: position and orientation)."""
    sec = as_sec(sec, "enriched_rows", "sec")
    pos, units = positions(sec)
    if not any(pos):
        return {}
    up = UP.get(units or "")
    out: dict[tuple[str, str], dict[str, str]] = {}
    for a, b in (pairs if pairs is not None else [r.pair for r in sec.rows]):
        dynamic = pair_steps(pos, a, b, aligned=True)
        static = _static_row(pos, a, b, up) if up is not None else ""
        if not any(c != "-" for c in static) and not any(c != "-" for c in dynamic):
            continue
        out[(a, b)] = {"v": static, "d": dynamic} if static else {"d": dynamic}
    return out


def enriched_relations(sec: SecSource, roles: Mapping[str, str] | None = None) -> dict[str, str]:
    """The enriched relations of a prepared SEC: ``{"ha:d": "GTM", "at:v": "OL", ...}`` for the role pairs
    hand-actor, actor-target and hand-target (empty without positions or roles). ``roles`` maps
    ``tool``/``object``/``second`` to node ids (default: :func:`sec_format.recognition.roles.role_nodes`)."""
    sec = as_sec(sec, "enriched_relations", "sec")
    from .cleaning import main_hand

    pos, units = positions(sec)
    if not any(pos):
        return {}
    if roles is None:
        from .roles import role_nodes

        roles = role_nodes(sec)
    hand = main_hand(sec)
    actor = roles.get("tool") or roles.get("object")
    target = roles.get("object") if roles.get("tool") else roles.get("second")
    up = UP.get(units or "")
    out: dict[str, str] = {}
    for name, x, y in (("ha", hand, actor), ("at", actor, target), ("ht", hand, target)):
        if x is None or y is None or x == y:
            continue
        for k, v in _pair_rows(pos, x, y, up).items():
            out[f"{name}:{k}"] = v
    return out


@lru_cache(maxsize=65536)
def _row_similarity(x: str, y: str) -> float:
    """1 - the edit distance of two relation strings over the longer length."""
    if x == y:
        return 1.0
    n, m = len(x), len(y)
    prev = list(range(m + 1))
    for i in range(1, n + 1):
        cur = [i] + [0] * m
        for j in range(1, m + 1):
            cur[j] = min(prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (x[i - 1] != y[j - 1]))
        prev = cur
    return 1.0 - prev[m] / max(n, m, 1)


def enriched_similarity(a: Mapping[str, str], b: Mapping[str, str]) -> float | None:
    """How alike two recordings' enriched relations are, in [0, 1]: the mean over the rows either has of the
    rows' similarity (0 for a row only one has); None when neither has any (nothing to judge by)."""
    keys = set(a) | set(b)
    if not keys or not a or not b:
        return None
    return sum(_row_similarity(a[k], b[k]) if k in a and k in b else 0.0 for k in keys) / len(keys)
