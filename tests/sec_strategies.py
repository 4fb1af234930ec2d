"""Hypothesis strategies and helpers shared by the similarity and learning tests."""

from __future__ import annotations

import random

from hypothesis import strategies as st

from sec_format.model import SEC, Node, Row


@st.composite
def secs(draw: st.DrawFn, max_nodes: int = 5, max_events: int = 7) -> SEC:
    """A random well-formed SEC: nodes (maybe a hand, maybe a background) with presence, rows consistent with it."""
    n_nodes = draw(st.integers(2, max_nodes))
    n_events = draw(st.integers(1, max_events))
    hand = draw(st.booleans())
    ids = [f"v{i}" for i in range(n_nodes)]
    roles = ["hand" if hand and i == 0 else "background" if i == n_nodes - 1 and draw(st.booleans()) else "object"
             for i in range(n_nodes)]
    present = {i: draw(st.lists(st.booleans(), min_size=n_events, max_size=n_events)) if draw(st.integers(0, 3)) == 0
               else [True] * n_events for i in ids}
    rows = []
    for x in range(n_nodes):
        for y in range(x + 1, n_nodes):
            if not draw(st.booleans()) and (x, y) != (0, 1):
                continue  # unlisted: N where both are present
            rel = "".join(
                ("T" if draw(st.booleans()) else "N") if present[ids[x]][k] and present[ids[y]][k] else "A"
                for k in range(n_events))
            rows.append(Row((ids[x], ids[y]), rel))
    # a node that is absent somewhere must have its absence written in a listed row
    for i in ids:
        if not all(present[i]) and not any(i in r.pair for r in rows):
            other = ids[0] if i != ids[0] else ids[1]
            rel = "".join("N" if present[i][k] and present[other][k] else "A" for k in range(n_events))
            rows.append(Row((i, other), rel))
    listed = {n for r in rows for n in r.pair}
    nodes = [Node(i, r) for i, r in zip(ids, roles) if i in listed]
    return SEC(nodes, rows)


def scramble(sec: SEC, seed: int) -> SEC:
    """The same chain with nodes renamed, rows reordered and pairs written the other way round."""
    rng = random.Random(seed)
    ids = list(sec.node_ids)
    new = [f"n{k}" for k in range(len(ids))]
    rng.shuffle(new)
    renamed = sec.relabeled(dict(zip(ids, new)))
    rows = list(renamed.rows)
    rng.shuffle(rows)
    rows = [Row(r.pair[::-1], r.relations) if rng.random() < 0.5 else r for r in rows]
    nodes = list(renamed.nodes)
    rng.shuffle(nodes)
    return renamed.replace(rows=rows, nodes=nodes)


