"""Positions of a SEC's nodes per key event and the dynamic relation of a pair between key events.

The part of the enriched relations (:mod:`sec_format.recognition.enriched`, after Ziaeetabar et al. 2017)
that cleaning needs too (:func:`sec_format.recognition.cleaning.merge_segments`: segments that move
together): kept apart so that cleaning does not import the enriched relations, which read roles.
"""

from __future__ import annotations

import math
from typing import Mapping, Sequence

from ..core.model import SEC

__all__ = ["CHANGE", "positions", "pair_steps", "displaced"]

#: the relative change of distance (or of the midpoint, for moving together) that counts as motion
CHANGE = 0.10


def positions(sec: SEC) -> tuple[list[dict[str, tuple[float, float, float]]], str | None]:
    """Per key event, node -> position (the mean of its pose annotations, e.g. merged hand segments),
    and the position units (None when unknown)."""
    acc: list[dict[str, list[tuple[float, ...]]]] = [{} for _ in sec.events]
    units = None
    for a in sec.annotations:
        if a.pose is None or a.pose.position is None or a.node is None or not (0 <= a.event < len(acc)):
            continue
        p = tuple(float(x) for x in a.pose.position)
        if len(p) != 3 or not all(math.isfinite(x) for x in p):
            continue
        acc[a.event].setdefault(a.node, []).append(p)
        u = (a.extra or {}).get("position_units")
        if isinstance(u, str):
            units = u
    out = [{n: tuple(sum(c) / len(ps) for c in zip(*ps)) for n, ps in ev.items()} for ev in acc]
    return out, units  # type: ignore[return-value]


def pair_steps(pos: Sequence[Mapping[str, tuple[float, float, float]]], a: str, b: str,
               aligned: bool = False) -> str:
    """The dynamic relation of ``a`` and ``b`` per step between consecutive key events (not squeezed):
    ``G`` getting close, ``M`` moving apart, ``T`` moving together, ``S`` stable, ``-`` when one of them
    has no position at either key event. ``pos`` is :func:`positions`' first part. ``aligned``: one letter
    per key event (the step that arrives at it; ``-`` at the first key event and wherever either has no
    position at it or the one before), as the rows of an enriched SEC are; else a run of missing positions
    is one ``-`` and the steps before the pair is first seen together are left out."""
    dynamic: list[str] = []
    prev: tuple[float, tuple[float, ...]] | None = None
    for frame in pos:
        pa, pb = frame.get(a), frame.get(b)
        if pa is None or pb is None:
            if prev is not None or aligned:
                dynamic.append("-")
            prev = None
            continue
        d = math.sqrt(sum((x - y) * (x - y) for x, y in zip(pa, pb)))
        mid = tuple((x + y) / 2 for x, y in zip(pa, pb))
        if prev is None and aligned:
            dynamic.append("-")
        if prev is not None:
            d0, mid0 = prev
            scale = max(d0, d, 1e-12)
            if d < d0 * (1 - CHANGE):
                dynamic.append("G")
            elif d > d0 * (1 + CHANGE):
                dynamic.append("M")
            elif math.dist(mid, mid0) > CHANGE * scale:
                dynamic.append("T")
            else:
                dynamic.append("S")
        prev = (d, mid)
    return "".join(dynamic)


def displaced(pos: Sequence[Mapping[str, tuple[float, float, float]]], x: str, ref: str, start: int,
              stop: int) -> bool | None:
    """Whether ``x`` changes place between key events ``start`` and ``stop`` (inclusive): its position at
    some key event is farther than :data:`CHANGE` times its distance to ``ref`` at the first key event at
    which both are seen from the one at ``start``. Unit-free, as the dynamic relations are (the distance to
    ``ref``, e.g. the hand touching it, sets the scale); None when ``x`` has no position at two of those key
    events or ``ref`` none with it (nothing is judged)."""
    seen = [(k, pos[k][x]) for k in range(max(start, 0), min(stop, len(pos) - 1) + 1) if x in pos[k]]
    if len(seen) < 2:
        return None
    k0, p0 = seen[0]
    scale = next((math.dist(p, pos[k][ref]) for k, p in seen if ref in pos[k]), None)
    if not scale:
        return None
    return any(math.dist(p, p0) > CHANGE * scale for _, p in seen[1:])
