"""Property test: any valid SEC, annotations and event metadata included, survives GraphML sheets unchanged."""

from __future__ import annotations

import json
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sec_format.converters.graphml import from_graphml_bytes, read_graphml, to_graphml_bytes, write_graphml
from sec_format.document import dumps, loads
from sec_format.model import HAND_SHAPES, ROLES, SEC, TRAJECTORY_PATTERNS, Annotation, Event, Node, Pose, Row, Trajectory

# XML 1.0 cannot hold control characters or lone surrogates; everything else is fair game
_TEXT = st.text(st.characters(blacklist_categories=("Cs", "Cc")) | st.sampled_from("\t\n\r <>&\"'"), max_size=8)
_ID = st.one_of(
    st.from_regex(r"[A-Za-z_][A-Za-z0-9._-]{0,5}", fullmatch=True),  # NMTOKEN-safe ids
    st.text(st.characters(blacklist_categories=("Cs", "Cc")), min_size=1, max_size=6),  # ids that need escaping
    st.sampled_from(["n0", "n1", "n2_", "hand", "H", "a b", "x:y", "ü"]),  # stand-in collisions
)
_NUM = st.floats(allow_nan=False, allow_infinity=False, width=64) | st.integers(-10**6, 10**6)
_JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-10**12, 10**12) | st.floats(allow_nan=False, allow_infinity=False) | _TEXT,
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(_TEXT, inner, max_size=3),
    max_leaves=6,
)
_VEC3 = st.tuples(_NUM, _NUM, _NUM)


@st.composite
def secs(draw: st.DrawFn) -> SEC:
    """Consistent random SECs: each node has a presence pattern, a row is A exactly where a node is absent."""
    ids = draw(st.lists(_ID, min_size=2, max_size=6, unique=True))
    n_events = draw(st.integers(1, 6))
    nodes = [Node(i, draw(st.sampled_from(ROLES)), draw(st.none() | _TEXT)) for i in ids]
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
        events = [Event(draw(st.none() | _NUM), draw(st.none() | st.integers(-2**62, 2**62)),
                        draw(st.none() | st.floats(0, 1)),
                        draw(st.dictionaries(st.text(min_size=1, max_size=4).filter(
                            lambda k: k not in ("time", "frame", "confidence")), _JSON, max_size=2)))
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
            pose = Pose(draw(st.none() | _VEC3), draw(st.none() | st.tuples(_NUM, _NUM, _NUM, _NUM)),
                        draw(st.none() | st.sampled_from(ids)))
        traj = None
        if draw(st.booleans()):
            traj = Trajectory(draw(st.none() | st.sampled_from(TRAJECTORY_PATTERNS)), draw(st.none() | st.booleans()),
                              draw(st.none() | _NUM | _VEC3), draw(st.none() | _NUM | _VEC3),
                              draw(st.none() | _VEC3), draw(st.none() | _VEC3))
        anns.append(Annotation(k, node, pair, pose, traj, draw(st.none() | st.sampled_from(HAND_SHAPES)),  # type: ignore[arg-type]
                               draw(st.dictionaries(_TEXT, _JSON, max_size=2))))
    meta = draw(st.none() | st.dictionaries(_TEXT, _JSON, max_size=2))
    return SEC(nodes, rows, events, anns, id=draw(st.none() | _TEXT), label=draw(st.none() | _TEXT),
               manipulation=draw(st.none() | st.sampled_from(["Stir", "Put on top", "construct"])), meta=meta)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(secs())
def test_single_file_round_trip_is_lossless(sec: SEC) -> None:
    back = from_graphml_bytes(to_graphml_bytes(sec))
    assert back == sec
    assert back.presence() == sec.presence()
    # and the canonical JSON of both is the same document
    assert json.loads(dumps(back)) == json.loads(dumps(sec))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(secs())
def test_split_folder_round_trip_is_lossless(tmp_path_factory: object, sec: SEC) -> None:
    folder = Path(tmp_path_factory.mktemp("sheets")) / "out"  # type: ignore[attr-defined]
    write_graphml(sec, folder, split=True)
    assert len(list(folder.glob("event-*.graphml"))) == sec.n_events
    assert read_graphml(folder) == sec


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(secs())
def test_streamed_read_is_lossless_too(sec: SEC) -> None:
    """Large files are streamed by iterparse instead of parsed whole: the same SEC either way."""
    from sec_format.converters import graphml_read

    data = to_graphml_bytes(sec)
    old = graphml_read.STREAM_FROM
    graphml_read.STREAM_FROM = 0
    try:
        assert from_graphml_bytes(data) == sec
    finally:
        graphml_read.STREAM_FROM = old


def test_json_document_round_trip_through_sheets(data_dir: Path) -> None:
    """The SPEC 8.1 example document: JSON -> sheets -> JSON gives the same text."""
    text = (data_dir / "graphml" / "stir.json").read_text()
    sec = loads(text)
    assert dumps(from_graphml_bytes(to_graphml_bytes(sec))) == dumps(sec)
