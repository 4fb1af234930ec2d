"""Hypothesis strategies for valid SECs, and helpers shared by the MCAP tests."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from hypothesis import strategies as st

from sec_format.model import HAND_SHAPES, ROLES, SEC, Annotation, Event, Node, Pose, Row, Trajectory

ROOT = Path(__file__).resolve().parent.parent
_PATTERNS = ("linear", "circular", "repetitive", "rotational", "free")


def make_log_module() -> ModuleType:
    """bench/make_log.py, imported by path (bench/ is not a package)."""
    name = "sec_bench_make_log"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, ROOT / "bench" / "make_log.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    spec.loader.exec_module(mod)
    return mod


finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False, allow_infinity=False)
vec3 = st.tuples(finite, finite, finite)
text = st.text(st.characters(exclude_categories=("Cs",)), min_size=1, max_size=8)
json_scalar = st.one_of(st.integers(-1000, 1000), st.text(max_size=5), st.booleans())


@st.composite
def secs(draw: Any, max_nodes: int = 5, max_events: int = 6) -> SEC:
    """A random valid SEC: rows consistent with a presence assignment, events, annotations, header."""
    ids = draw(st.lists(text, min_size=2, max_size=max_nodes, unique=True))
    nodes = [Node(i, draw(st.sampled_from(ROLES)), draw(st.one_of(st.none(), text))) for i in ids]
    k = draw(st.integers(1, max_events))
    present = {i: [draw(st.booleans()) or draw(st.booleans()) for _ in range(k)] for i in ids}
    pairs = [(a, b) for n, a in enumerate(ids) for b in ids[n + 1:]]
    listed = draw(st.lists(st.sampled_from(pairs), min_size=1, max_size=len(pairs), unique=True))
    rows = []
    for a, b in listed:
        rel = "".join("A" if not (present[a][j] and present[b][j]) else draw(st.sampled_from("NT")) for j in range(k))
        conf = draw(st.one_of(st.none(), st.floats(0, 1)))
        rows.append(Row((a, b) if draw(st.booleans()) else (b, a), rel, conf))
    events = None
    if draw(st.booleans()):
        times = sorted(draw(st.lists(st.floats(0, 1e4), min_size=k, max_size=k)))
        if draw(st.booleans()):  # arbitrary (negative, unordered, missing) times are allowed too
            times = draw(st.lists(st.one_of(st.none(), finite), min_size=k, max_size=k))
        events = [Event(t, draw(st.one_of(st.none(), st.integers(0, 10**6))),
                        draw(st.one_of(st.none(), st.floats(0, 1))),
                        draw(st.dictionaries(st.sampled_from(["note", "source", "x"]), json_scalar, max_size=2)))
                  for t in times]
    anns = []
    for _ in range(draw(st.integers(0, 4))):
        on_pair = draw(st.booleans())
        pose = None
        if draw(st.booleans()):
            pose = Pose(draw(st.one_of(st.none(), vec3)),
                        draw(st.one_of(st.none(), st.tuples(finite, finite, finite, finite))),
                        draw(st.one_of(st.none(), st.sampled_from(ids))))
        traj = None
        if draw(st.booleans()):
            traj = Trajectory(draw(st.one_of(st.none(), st.sampled_from(_PATTERNS))), draw(st.one_of(st.none(), st.booleans())),
                              draw(st.one_of(st.none(), finite, vec3)), draw(st.one_of(st.none(), finite, vec3)),
                              draw(st.one_of(st.none(), vec3)), draw(st.one_of(st.none(), vec3)))
        pair = tuple(draw(st.sampled_from(pairs))) if on_pair else None
        anns.append(Annotation(draw(st.integers(0, k - 1)), None if on_pair else draw(st.sampled_from(ids)),
                               pair, pose, traj, draw(st.one_of(st.none(), st.sampled_from(HAND_SHAPES))),
                               draw(st.dictionaries(st.sampled_from(["a", "b"]), json_scalar, max_size=2))))
    meta = draw(st.one_of(st.none(), st.dictionaries(st.sampled_from(["source", "n"]), json_scalar, max_size=2)))
    return SEC(nodes, rows, events, anns, id=draw(st.one_of(st.none(), text)), label=draw(st.one_of(st.none(), text)),
               manipulation=draw(st.one_of(st.none(), st.sampled_from(["Stir", "PutOnTop", "Construct"]))), meta=meta)
