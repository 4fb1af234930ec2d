"""Hypothesis strategies shared by the property tests: random valid SECs.

- :func:`chains`: plain chains (maybe a hand, maybe a background), for the measures;
- :func:`documents`: whole documents with labels, event metadata, annotations and
  metadata, for the lossless round trips of every format;
- :func:`scramble`: the same chain renamed and reordered.

Every SEC is consistent: each node has a presence pattern, and a row is ``A``
exactly where one of its nodes is absent.
"""

from __future__ import annotations

import random

from hypothesis import strategies as st

from sec_format.core.model import HAND_SHAPES, ROLES, SEC, TRAJECTORY_PATTERNS, Annotation, Event, Node, Pose, Row, Trajectory

# XML 1.0 cannot hold control characters, and nothing holds lone surrogates
XML_TEXT = st.text(st.characters(blacklist_categories=("Cs", "Cc")) | st.sampled_from("\t\n\r <>&\"'"), max_size=8)
ANY_TEXT = st.text(st.characters(blacklist_categories=("Cs",)), max_size=8)
IDS = st.one_of(
    st.from_regex(r"[A-Za-z_][A-Za-z0-9._-]{0,5}", fullmatch=True),  # NMTOKEN-safe ids
    st.text(st.characters(blacklist_categories=("Cs", "Cc")), min_size=1, max_size=6),  # ids that need escaping
    st.sampled_from(["n0", "n1", "n2_", "hand", "H", "a b", "x:y", "ü"]),  # stand-in collisions
)


def _numbers(bound: float | None) -> st.SearchStrategy[float | int]:
    if bound is None:
        return st.floats(allow_nan=False, allow_infinity=False, width=64) | st.integers(-10**6, 10**6)
    return st.floats(-bound, bound, allow_nan=False, allow_infinity=False) | st.integers(-int(bound), int(bound))


def _json(numbers: st.SearchStrategy[float | int], text: st.SearchStrategy[str]) -> st.SearchStrategy[object]:
    return st.recursive(st.none() | st.booleans() | st.integers(-10**12, 10**12) | numbers | text,
                        lambda inner: st.lists(inner, max_size=3) | st.dictionaries(text, inner, max_size=3),
                        max_leaves=6)


@st.composite
def documents(draw: st.DrawFn, max_nodes: int = 6, max_events: int = 6, bound: float | None = None,
              xml_safe: bool = True) -> SEC:
    """A whole random document.

    ``bound`` limits the magnitude of numbers (e.g. times a log can stamp);
    ``xml_safe=False`` lets text hold control characters too (JSON and MCAP carry them, XML cannot).
    """
    num = _numbers(bound)
    vec3 = st.tuples(num, num, num)
    text = XML_TEXT if xml_safe else ANY_TEXT
    json_value = _json(num, text)
    ids = draw(st.lists(IDS, min_size=2, max_size=max_nodes, unique=True))
    n_events = draw(st.integers(1, max_events))
    nodes = [Node(i, draw(st.sampled_from(ROLES)), draw(st.none() | text)) for i in ids]
    presence = {i: [draw(st.booleans()) for _ in range(n_events)] for i in ids}
    pairs = [(a, b) for k, a in enumerate(ids) for b in ids[k + 1:]]
    chosen = draw(st.lists(st.sampled_from(pairs), min_size=1, max_size=len(pairs), unique=True))
    rows = []
    for a, b in chosen:
        if draw(st.booleans()):
            a, b = b, a
        rel = "".join(draw(st.sampled_from("NT")) if presence[a][k] and presence[b][k] else "A" for k in range(n_events))
        rows.append(Row((a, b), rel, draw(st.none() | st.floats(0, 1))))
    events = None
    if draw(st.booleans()):
        frames = st.integers(-2**62, 2**62) if bound is None else st.integers(0, int(bound))
        events = [Event(draw(st.none() | num), draw(st.none() | frames), draw(st.none() | st.floats(0, 1)),
                        draw(st.dictionaries(st.text(min_size=1, max_size=4).filter(
                            lambda k: k not in ("time", "frame", "confidence")), json_value, max_size=2)))
                  for _ in range(n_events)]
    anns = []
    for _ in range(draw(st.integers(0, 6))):
        k = draw(st.integers(0, n_events - 1))
        if draw(st.booleans()):
            node, pair = draw(st.sampled_from(ids)), None
        else:
            node, pair = None, tuple(draw(st.permutations(draw(st.sampled_from(pairs)))))
        pose = None
        if draw(st.booleans()):
            pose = Pose(draw(st.none() | vec3), draw(st.none() | st.tuples(num, num, num, num)),
                        draw(st.none() | st.sampled_from(ids)))
        traj = None
        if draw(st.booleans()):
            traj = Trajectory(draw(st.none() | st.sampled_from(TRAJECTORY_PATTERNS)), draw(st.none() | st.booleans()),
                              draw(st.none() | num | vec3), draw(st.none() | num | vec3),
                              draw(st.none() | vec3), draw(st.none() | vec3))
        anns.append(Annotation(k, node, pair, pose, traj, draw(st.none() | st.sampled_from(HAND_SHAPES)),  # type: ignore[arg-type]
                               draw(st.dictionaries(text, json_value, max_size=2))))
    meta = draw(st.none() | st.dictionaries(text, json_value, max_size=2))
    return SEC(nodes, rows, events, anns, id=draw(st.none() | text), label=draw(st.none() | text),
               manipulation=draw(st.none() | st.sampled_from(["Stir", "Put on top", "construct"])), meta=meta)


@st.composite
def chains(draw: st.DrawFn, max_nodes: int = 5, max_events: int = 7) -> SEC:
    """A random plain chain: nodes (maybe a hand first, maybe a background last) and rows, nothing else."""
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
