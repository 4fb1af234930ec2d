"""The fast paths give what the reference paths give (issue 24): on every file in tests/data and on random SECs.

- JSON decoding: ``orjson`` where it accepts the text (:func:`jsonsafe.decode_json`) against ``json`` alone
  (:func:`jsonsafe.reference_decode`): the same value, down to the types, or the same error at the same place;
- SEC documents: :func:`sec_format.loads` (bulk-checked annotations, :func:`model._annotations_look_fine`)
  against the schema and the one-by-one checks (:func:`document.explain`): the same SEC or the same errors.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sec_format as sf
from sec_format.core import jsonsafe
from sec_format.core.document import _annotation, _annotations_quick, _Bad, explain, to_document
from sec_format.core.errors import InvalidSEC, ReadError
from sec_format.core.model import _annotation_diagnostics, _annotations_look_fine, _value_diagnostics

from strategies import documents

DATA = Path(__file__).parent / "data"
JSON_FILES = sorted(p for p in DATA.rglob("*.json") if p.is_file())


def same_value(a: Any, b: Any) -> bool:
    """Equal and of the same types all the way down (1 is not 1.0, key order counts), NaN-free."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(same_value(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(map(same_value, a, b))
    if isinstance(a, float):
        return a == b and math.copysign(1, a) == math.copysign(1, b)
    return bool(a == b)


def outcome(decode: Any, text: str, **kw: Any) -> tuple[str, Any]:
    try:
        return "value", decode(text, **kw)
    except ReadError as exc:
        return "error", [(d.code, d.message, d.location) for d in exc.diagnostics]


def assert_same_decoding(text: str) -> None:
    for kw in ({"scan": False}, {"scan": True}):
        fast, ref = outcome(jsonsafe.decode_json, text, **kw), outcome(jsonsafe.reference_decode, text, **kw)
        assert fast[0] == ref[0], (text[:200], fast, ref)
        assert same_value(fast[1], ref[1]) if fast[0] == "value" else fast[1] == ref[1], (text[:200], fast, ref)


def reference_load(text: str) -> Any:
    """A document read by the reference path: json, the JSON Schema, the one-by-one checks."""
    doc = jsonsafe.reference_decode(text, scan=False)
    problems, sec = explain(doc)
    errors = [(d.code, d.message, d.location) for d in problems if d.is_error]
    return ("invalid", errors) if errors else ("sec", sec)


def fast_load(text: str) -> Any:
    try:
        return "sec", sf.loads(text)
    except InvalidSEC as exc:
        return "invalid", [(d.code, d.message, d.location) for d in exc.diagnostics if d.is_error]


def assert_same_load(text: str) -> None:
    try:
        ref = reference_load(text)
    except ReadError as exc:
        with pytest.raises(ReadError) as got:
            sf.loads(text)
        assert str(got.value) == str(exc)
        return
    fast = fast_load(text)
    assert fast[0] == ref[0], (fast, ref)
    if fast[0] == "sec":
        assert fast[1] == ref[1]
        assert to_document(fast[1]) == to_document(ref[1])


@pytest.mark.parametrize("path", JSON_FILES, ids=lambda p: str(p.relative_to(DATA)))
def test_every_data_file_decodes_and_loads_as_the_reference_path_does(path: Path) -> None:
    text = path.read_bytes().decode("utf-8", "replace")
    assert_same_decoding(text)
    assert_same_load(text)


def test_the_data_files_cover_the_bulk_paths() -> None:
    """Some data files take the bulk paths, so the comparison above exercises them (not only the fallbacks)."""
    bulk = 0
    for path in JSON_FILES:
        try:
            doc = json.loads(path.read_text())
        except (ValueError, UnicodeDecodeError, RecursionError):
            continue
        if isinstance(doc, dict) and any(isinstance(a, dict) and set(a) == {"event", "node", "pose"}
                                         for a in doc.get("annotations", []) if isinstance(doc.get("annotations"), list)):
            bulk += 1
    assert bulk >= 1


EDGE_TEXTS = [
    "18446744073709551615", "18446744073709551616", "-9223372036854775808", "-9223372036854775809",
    "[123456789012345678901234567890]", '{"a": 0.0018599955915474808}', "1e999", "[1E400]", "-1e309",
    "NaN", "[Infinity]", '"\\ud800"', '"\\udc00\\ud800"', '{"a": 1, "a": 2}', "-0", "-0.0", "1E2",
    "[" * 200 + "]" * 200, "[" * 2000 + "]" * 2000, '{"a": [1, 2,]}', "", " ", "\ufeff{}", '"\x01"',
    '["\\u0000"]', '{"x": "1234567890123456789012"}', "1e1234567890123456789", "[1, 2", "{\"a\" 1}",
]


@pytest.mark.parametrize("text", EDGE_TEXTS, ids=range(len(EDGE_TEXTS)))
def test_edge_texts_decode_as_json_does(text: str) -> None:
    assert_same_decoding(text)


_SCALARS = (st.none() | st.booleans() | st.integers() | st.integers(-2**70, 2**70)
            | st.floats(allow_nan=False, allow_infinity=False) | st.text(max_size=6))
JSON_VALUES = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=4)
                           | st.dictionaries(st.text(max_size=4), inner, max_size=4), max_leaves=20)


@settings(max_examples=300, deadline=None)
@given(JSON_VALUES, st.booleans(), st.data())
def test_random_json_decodes_as_json_does(value: Any, ascii_only: bool, data: st.DataObject) -> None:
    text = json.dumps(value, ensure_ascii=ascii_only)
    assert_same_decoding(text)
    if text:  # and a damaged copy: the same error at the same place, or the same value
        i = data.draw(st.integers(0, len(text)))
        junk = data.draw(st.sampled_from(["", ",", "]", "{", '"', "\\", "1e999", "NaN", "\\ud800", "x"]))
        assert_same_decoding(text[:i] + junk + text[i + 1:])


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(documents(xml_safe=False), st.data())
def test_random_documents_load_as_the_reference_path_does(sec: sf.SEC, data: st.DataObject) -> None:
    doc = to_document(sec)
    assert_same_load(json.dumps(doc))
    # the same document with its annotations made plain (event, node, pose of position and orientation), then
    # damaged in one of the ways the bulk checks must catch
    anns = [{"event": i % sec.n_events, "node": sec.nodes[i % len(sec.nodes)].id,
             "pose": {"position": [0.5, i, -1.0], "orientation": [0, 0, 0, 1]}} for i in range(data.draw(st.integers(1, 5)))]
    damage = data.draw(st.sampled_from([None, ("event", True), ("event", -1), ("event", sec.n_events), ("event", 1.0),
                                        ("event", 2.5), ("node", "ghost"), ("node", ""), ("node", 3),
                                        ("position", [1, 2]), ("position", [1, "2", 3]), ("position", [1, True, 3]),
                                        ("orientation", [0, 0, 1e308, 1e308 * 10]), ("orientation", [0, 0, 0, 2 ** 1100]),
                                        ("frame", sec.nodes[0].id), ("frame", "ghost"), ("hand_shape", "fist")]))
    if damage is not None:
        at = data.draw(st.integers(0, len(anns) - 1))
        key, value = damage
        if key in ("position", "orientation", "frame"):
            anns[at]["pose"][key] = value  # type: ignore[index]
        else:
            anns[at][key] = value
    doc["annotations"] = list(doc.get("annotations", [])) + anns
    text = json.dumps(doc, allow_nan=True)
    assert_same_load(text)


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents(xml_safe=False))
def test_bulk_annotation_checks_pass_only_where_the_one_by_one_checks_find_nothing(sec: sf.SEC) -> None:
    ids = {n.id for n in sec.nodes}
    anns = sec.annotations
    for k in (sec.n_events, max(0, sec.n_events - 1)):
        slow = [d for i, a in enumerate(anns) for d in _annotation_diagnostics(a, i, ids, k)]
        slow += [d for d in _value_diagnostics((), None, anns, None)]
        if _annotations_look_fine(anns, ids, k):
            assert not slow
        raw = to_document(sec).get("annotations", [])
        try:
            reference = [_annotation(a) for a in raw]
        except _Bad:
            with pytest.raises(_Bad):
                _annotations_quick(raw)
        else:
            assert list(_annotations_quick(raw)) == reference


def _bulk_document(extra: list[dict[str, Any]]) -> str:
    """A document of 40 plain annotations (event, node, pose of position and orientation) and ``extra`` after."""
    anns: list[dict[str, Any]] = [{"event": i % 3, "node": "hand" if i % 2 else "cup",
                                   "pose": {"position": [0.1 * i, -i, 2], "orientation": [0, 0, 0.5, 0.75]}}
                                  for i in range(40)]
    return json.dumps({"format": "sec", "nodes": [{"id": "hand", "role": "hand"}, {"id": "cup"}],
                       "rows": [{"pair": ["hand", "cup"], "relations": "NTN"}], "annotations": anns + extra})


@pytest.mark.parametrize("extra", [
    [],
    [{"event": 1, "node": "cup", "pose": {"position": [1, 2, 3], "orientation": [0, 0, 0, 1]},
      "trajectory": {"pattern": "linear"}}],
    [{"event": 1, "pair": ["hand", "cup"], "pose": {"position": [1, 2, 3], "orientation": [0, 0, 0, 1]}}],
    [{"event": 1, "node": "cup", "pose": {"position": [1, 2, 3], "frame": "hand"}}],
    [{"event": 1, "node": "cup", "pose": {"position": [1, 2, 3], "frame": "ghost"}}],
    [{"event": 1, "node": "cup", "extra": {"a": 1}, "pose": {"position": [1, 2, 3], "orientation": [0, 0, 0, 1]}}],
    [{"event": 3, "node": "cup", "pose": {"position": [1, 2, 3], "orientation": [0, 0, 0, 1]}}],
    [{"event": 1, "node": "cup", "pose": {"position": [1, 2, 2 ** 1100], "orientation": [0, 0, 0, 1]}}],
], ids=range(8))
def test_annotations_built_on_first_use_are_those_the_reference_path_builds(extra: list[dict[str, Any]]) -> None:
    """A three-key annotation that is no node's pose, a two-key pose without an orientation, an annotation
    with more: the bulk columns or the one-by-one path, the same SEC (or the same errors) either way."""
    text = _bulk_document(extra)
    assert_same_load(text)
    try:
        sec = sf.loads(text)
    except InvalidSEC:
        return
    from sec_format.core.model import _PlainAnnotations

    lazy = type(sec._annotations) is _PlainAnnotations
    # the others go the one-by-one way; a trajectory and a flat extra pass the bulk checks of the built ones
    assert lazy == (len(extra) == 0 or "trajectory" in extra[0] or "extra" in extra[0])
    reference = [_annotation(a) for a in json.loads(text)["annotations"]]
    copy = sec.replace(id="x")  # a copy made before the first use keeps the columns and builds the same
    import pickle

    again = pickle.loads(pickle.dumps(sec))
    assert list(sec.annotations) == reference and type(sec._annotations) is tuple
    assert list(copy.annotations) == reference and again == sec and list(again.annotations) == reference
    assert to_document(sec)["annotations"] == json.loads(text)["annotations"]



def _hand(i: int, **change: Any) -> dict[str, Any]:
    """A hand's annotation as MANIAC-like recordings give it: a pose and a trajectory of pattern and dynamic."""
    ann: dict[str, Any] = {"event": i % 3, "node": "hand", "pose": {"position": [0.5, i, -1.0], "orientation": [0, 0, 0, 1]},
                           "trajectory": {"pattern": "linear", "dynamic": i % 2 == 0}}
    for key, value in change.items():
        if key in ("pattern", "dynamic", "velocity"):
            ann["trajectory"][key] = value
        elif key in ("position", "frame"):
            ann["pose"][key] = value
        elif key == "no_dynamic":
            del ann["trajectory"]["dynamic"]
        else:
            ann[key] = value
    return ann


@pytest.mark.parametrize("change", [
    {}, {"pattern": "wobbly"}, {"pattern": 3}, {"pattern": ["linear"]}, {"dynamic": 0}, {"dynamic": None},
    {"no_dynamic": True}, {"velocity": 0.5}, {"position": [1, "2", 3]}, {"position": [1, 2, 2 ** 1100]},
    {"frame": "cup"}, {"event": 1.0}, {"node": "ghost"}, {"trajectory": "linear"}, {"trajectory": None},
    {"hand_shape": "grasp"},
], ids=range(16))
def test_hand_annotations_checked_in_bulk_are_those_the_reference_path_builds(change: dict[str, Any]) -> None:
    """The hands' annotations beside the plain ones (:func:`document._trajectory_annotations`): built in bulk
    only where each is exactly what the one-by-one path accepts, the same SEC or the same errors either way."""
    from sec_format.core.document import _trajectory_annotations

    hands = [_hand(i) for i in range(6)] + [_hand(6, **change)]
    assert_same_load(_bulk_document(hands))
    bulk = _trajectory_annotations(json.loads(json.dumps(hands)))
    if not change:
        assert bulk == [_annotation(a) for a in hands]
    elif bulk is not None:  # accepted in bulk only what the one-by-one path builds the same
        assert bulk == [_annotation(a) for a in hands]
    else:
        assert change  # only a changed hand sends them one by one


# ------------------------------------------------------------------ GraphML: the g_changed check
GRAPHML_SOURCES = sorted({p.parent if p.parent.name.endswith("_sheets") else p
                          for p in (DATA / "graphml").rglob("*.graphml") if "hostile" not in p.parts})


def _flip_change_lists(text: str) -> str:
    """Each g_changed list reversed and each of its pairs flipped (the same set of changed rows)."""
    import re

    def flip(m: re.Match[str]) -> str:
        pairs = json.loads(m.group(2).replace("&quot;", '"'))
        return m.group(1) + json.dumps([p[::-1] for p in reversed(pairs)]).replace('"', "&quot;") + m.group(3)

    return re.sub(r'(<data key="g_changed">)(.*?)(</data>)', flip, text)


@pytest.mark.parametrize("source", GRAPHML_SOURCES, ids=lambda p: str(p.relative_to(DATA)))
def test_graphml_data_reads_the_same_with_its_change_lists_reordered_and_flipped(source: Path, tmp_path: Path) -> None:
    """The fast g_changed check (the list as our writer writes it) accepts what the comparison of sets accepts:
    the same sheets with each list reversed and each pair flipped read to the same SEC."""
    from sec_format.converters.graphml import read_graphml

    files = sorted(source.glob("*.graphml")) if source.is_dir() else [source]
    texts = [f.read_text(encoding="utf-8") for f in files]
    if not any('<data key="g_changed">[[' in t for t in texts):
        pytest.skip("no non-empty change list here")
    target = tmp_path / source.name
    if source.is_dir():
        target.mkdir()
        for f, t in zip(files, texts):
            (target / f.name).write_text(_flip_change_lists(t), encoding="utf-8")
    else:
        target.write_text(_flip_change_lists(texts[0]), encoding="utf-8")
    assert read_graphml(target) == read_graphml(source)


# ------------------------------------------------------------------ GraphML: the fast path of our sheets
#: every GraphML source in tests/data (files, and folders of split sheets), the hostile ones too
GRAPHML_ALL = sorted({p.parent if p.parent.name.endswith(("_sheets", "_folder")) else p
                      for p in (DATA / "graphml").rglob("*.graphml")})


def _graphml_outcome(read: Any) -> object:
    """A GraphML read: the SEC, or the error's code and line (the two paths word some messages differently)."""
    try:
        return read()
    except ReadError as exc:
        return exc.diagnostics[0].code, exc.location.file, exc.location.line
    except InvalidSEC as exc:
        return "invalid", str(exc)


def _fast_and_careful(monkeypatch: pytest.MonkeyPatch, read: Any) -> tuple[object, object]:
    """``read()`` with our sheets on the fast path (:meth:`_Reader._graph_ours`) and on the careful one."""
    from sec_format.converters import graphml
    from sec_format.converters.graphml_read import _Reader

    fast = _graphml_outcome(read)
    with monkeypatch.context() as m:
        m.setattr(graphml, "_read_one", lambda source, name: _Reader(name, fast=False).run(source))
        careful = _graphml_outcome(read)
    return fast, careful


@pytest.fixture(params=["whole", "streamed"])
def graphml_mode(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Small files parsed whole (the default), and every file streamed graph by graph."""
    from sec_format.converters import graphml_read

    monkeypatch.setattr(graphml_read, "STREAM_FROM", 1 << 40 if request.param == "whole" else 0)
    return str(request.param)


@pytest.mark.parametrize("source", GRAPHML_ALL, ids=lambda p: str(p.relative_to(DATA)))
def test_every_graphml_source_reads_the_same_on_the_fast_and_the_careful_path(
        source: Path, graphml_mode: str, monkeypatch: pytest.MonkeyPatch) -> None:
    from sec_format.converters.graphml import read_graphml

    fast, careful = _fast_and_careful(monkeypatch, lambda: read_graphml(source))
    assert fast == careful


#: single edits of stir.graphml (our sheets 1.1) that each check of the fast path must catch as the careful
#: path does: (old text, new text), the first occurrence after the second graph starts
STIR_EDITS = [
    ('<edge source="e001:hand" target="e001:spoon"/>', '<edge target="e001:spoon"/>'),
    ('<edge source="e001:hand" target="e001:spoon"/>', '<edge source="e001:hand"/>'),
    ('<edge source="e001:hand" target="e001:spoon"/>', '<edge source="e001:hand" target="e001:ghost"/>'),
    ('<edge source="e001:hand" target="e001:spoon"/>', '<edge source="e001:hand" target="e001:spoon">'
                                                       '<data key="e_ann_index">7</data></edge>'),
    ('<edge source="e001:hand" target="e001:spoon"/>', '<edge source="e001:hand" target="e001:spoon">'
                                                       '<data key="e_pose_x">x</data></edge>'),
    ('<edge source="e001:hand" target="e001:spoon"/>', '<edge source="e001:hand" target="e001:spoon">'
                                                       '<desc>a note</desc></edge>'),
    ('<edge source="e001:hand" target="e001:spoon"/>', '<hyperedge><endpoint node="e001:hand"/></hyperedge>'),
    ('<edge source="e001:hand" target="e001:spoon"/>', '<edge source="e001:spoon" target="e001:hand"/>'
                                                       '<edge source="e001:hand" target="e001:spoon"/>'),
    ('<edge source="e001:hand" target="e001:spoon"/>', ''),
    ('<data key="e_traj_velocity_x">0.1</data>', '<data key="e_traj_velocity_x">nan</data>'),
    ('<data key="e_traj_velocity_x">0.1</data>', ''),
    ('<data key="e_traj_velocity_x">0.1</data>', '<data key="e_traj_velocity_x"></data>'),
    ('<data key="e_ann_index">1</data>', '<data key="e_ann_index">1.5</data>'),
    ('<data key="e_ann_extra">{"critical":"during contact"}</data>', '<data key="e_ann_extra">[1]</data>'),
    ('<data key="pose_x">', '<data key="pose_x">1e999'),
    ('<data key="pose_x">', '<data key="pose_x"><!-- a comment -->'),
    ('<data key="pose_x">', '<data key="nope">'),
    ('<data key="sec_id">spoon</data>', '<data key="sec_id">ghost</data>'),
    ('<data key="sec_id">cup</data>', '<data key="sec_id">spoon</data>'),
    ('<data key="role">object</data>', '<data key="role">hand</data>'),
    ('<node id="e001:cup">', '<node>'),
    ('<node id="e001:cup">', '<node id="e001:hand">'),
    ('<data key="pose_r00">', '<data key="pose_r00">x'),  # a rotation matrix beside the quaternion, damaged
    ('<data key="ann_index">', '<data key="pose_empty">false</data><data key="ann_index">'),
    ('<data key="ann_index">', '<data key="pose_empty">maybe</data><data key="ann_index">'),
    ('<data key="role">object</data>', '<data key="role">object</data><data key="e_pose_x">1</data>'),
    ('attr.name="pose_x" attr.type="double"', 'attr.name="pose_x" attr.type="int"'),
    ('attr.name="role" attr.type="string"', 'attr.name="role" attr.type="boolean"'),
]


@pytest.mark.parametrize("edit", STIR_EDITS, ids=range(len(STIR_EDITS)))
def test_edited_sheets_read_the_same_on_the_fast_and_the_careful_path(
        edit: tuple[str, str], data_dir: Path, graphml_mode: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Each irregularity the fast path hands over, or finds itself, gives the careful path's result: the same
    SEC, or an error of the same code at the same line."""
    from sec_format.converters.graphml import from_graphml_bytes

    text = (data_dir / "graphml" / "stir.graphml").read_text(encoding="utf-8")
    at = text.index('<graph id="e001"')
    old, new = edit
    if old not in text[at:]:
        at = 0
    assert old in text[at:], old
    data = (text[:at] + text[at:].replace(old, new, 1)).encode()
    fast, careful = _fast_and_careful(monkeypatch, lambda: from_graphml_bytes(data, "t.graphml"))
    assert fast == careful


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(documents(), st.data())
def test_random_secs_read_from_graphml_the_same_on_the_fast_and_the_careful_path(sec: sf.SEC,
                                                                                 data: st.DataObject) -> None:
    """Random SECs written as sheets, and the same sheets with one data text damaged: the same outcome."""
    import re

    from sec_format.converters.graphml import from_graphml_bytes, to_graphml_bytes

    with pytest.MonkeyPatch.context() as mp:
        text = to_graphml_bytes(sec).decode("utf-8")
        fast, careful = _fast_and_careful(mp, lambda: from_graphml_bytes(text.encode(), "r.graphml"))
        assert fast == careful == sec
        spots = [m.span(1) for m in re.finditer(r'<data key="[^"]*">([^<]*)</data>', text)]
        if spots:
            a, b = data.draw(st.sampled_from(spots))
            junk = data.draw(st.sampled_from(["", "x", "nan", "1e999", "1.5", "true", "[1]", "{}", " 2 "]))
            damaged = (text[:a] + junk + text[b:]).encode()
            fast, careful = _fast_and_careful(mp, lambda: from_graphml_bytes(damaged, "r.graphml"))
            assert fast == careful


@settings(max_examples=200, deadline=None)
@given(st.text(), st.text())
def test_change_lists_are_recognised_by_the_text_the_writer_writes(a: str, b: str) -> None:
    """The reader's text of a changed pair (the g_changed check's shortcut) is what the writer's JSON gives."""
    from sec_format.converters.graphml_keys import _json_text
    from sec_format.converters.graphml_read import _ascii_json

    assert f"[{_ascii_json(a)},{_ascii_json(b)}]" == _json_text([a, b])


@settings(max_examples=500, deadline=None)
@given(st.text(alphabet=st.sampled_from("0123456789. x\u00e9\ud800"), max_size=90), st.sampled_from([1, 7, 19, 20, 21, 64]))
def test_long_integer_scan_in_pieces_finds_what_the_whole_text_scan_finds(text: str, piece: int) -> None:
    """jsonsafe._may_hold_long_integer maps the text a piece at a time: the same answer as mapping it whole,
    whatever the pieces' size (runs across a border, at the very start, after a dot, beside non-ASCII)."""
    classes = text.encode("utf-8", "surrogatepass").translate(jsonsafe._DIGIT_CLASSES)
    whole = jsonsafe._LONG_RUN in classes or classes.startswith(jsonsafe._LONG_RUN[1:])
    saved, jsonsafe._SCAN_PIECE = jsonsafe._SCAN_PIECE, piece
    try:
        assert jsonsafe._may_hold_long_integer(text) == whole
    finally:
        jsonsafe._SCAN_PIECE = saved


_EXTRA_VALUES = (st.none() | st.booleans() | st.integers() | st.integers(-2**1100, 2**1100) | st.floats()
                 | st.text(max_size=4) | st.sampled_from(["\ud800", "a\udfffb", "m"])
                 | st.lists(st.floats(), max_size=2) | st.dictionaries(st.text(max_size=2), st.integers(), max_size=2))


@settings(max_examples=300, deadline=None)
@given(st.lists(st.dictionaries(st.text(max_size=3) | st.sampled_from(["\ud800", "units"]), _EXTRA_VALUES,
                                max_size=3), min_size=1, max_size=5))
def test_bulk_checks_of_extra_values_pass_only_where_the_one_by_one_checks_find_nothing(
        extras: list[dict[str, Any]]) -> None:
    """Annotations with free-form ``extra`` mappings (NaN, infinities, integers beyond a double, unpaired
    surrogates in keys and values, nested values): where the bulk checks pass, the one-by-one checks find
    nothing; flat, clean ones (a recording's units on every annotation) pass them."""
    anns = [sf.Annotation(0, "hand", pose=sf.Pose((0.0, 1, 2.5)), extra=e) for e in extras]
    slow = [d for i, a in enumerate(anns) for d in _annotation_diagnostics(a, i, {"hand"}, 1)]
    slow += _value_diagnostics((), None, anns, None)
    if _annotations_look_fine(anns, {"hand"}, 1):
        assert not slow
    clean = all(all(type(v) in (str, int, float, bool, type(None)) for v in e.values()) for e in extras) and not slow
    assert _annotations_look_fine(anns, {"hand"}, 1) == clean


def test_a_recordings_flat_extras_take_the_bulk_checks() -> None:
    anns = [sf.Annotation(k, "cup", pose=sf.Pose((0.48, -0.3, 1.0)), extra={"position_units": "m", "n": k})
            for k in range(50)]
    assert _annotations_look_fine(anns, {"cup"}, 50)
    assert not _annotations_look_fine(anns + [sf.Annotation(0, "cup", extra={"x": float("nan")})], {"cup"}, 50)


def _numbers(value: Any) -> list[Any]:
    if isinstance(value, dict):
        return [x for v in value.values() for x in _numbers(v)]
    if isinstance(value, list):
        return [x for v in value for x in _numbers(v)]
    return [value] if type(value) in (int, float) else []


def _finite_number(x: Any) -> bool:
    return math.isfinite(x) if type(x) is float else -2 ** 1024 < x < 2 ** 1024


@pytest.mark.parametrize("text", EDGE_TEXTS + ['{"p": [1e308, 1e309]}', '[2e308]', '[-1e400, 1]', "[1.5, 2, -0.0]",
                                               '{"x": ' + "9" * 400 + "}"], ids=range(len(EDGE_TEXTS) + 5))
def test_numbers_said_finite_are_finite(text: str) -> None:
    """decode_json_finite says "finite" (what lets sf.load skip its pass over the numbers) only where every
    number of the value is one a double holds; and it gives decode_json's value or error."""
    try:
        value, finite = jsonsafe.decode_json_finite(text, scan=False)
    except ReadError as exc:
        with pytest.raises(ReadError) as again:
            jsonsafe.decode_json(text, scan=False)
        assert str(again.value) == str(exc)
        return
    assert same_value(value, jsonsafe.decode_json(text, scan=False)) or value != value
    if finite:
        assert all(map(_finite_number, _numbers(value)))


@settings(max_examples=200, deadline=None)
@given(JSON_VALUES)
def test_random_numbers_said_finite_are_finite(value: Any) -> None:
    text = json.dumps(value)
    decoded, finite = jsonsafe.decode_json_finite(text, scan=False)
    if finite:
        assert all(map(_finite_number, _numbers(decoded)))


def test_a_recording_read_by_the_fast_decoder_is_known_finite() -> None:
    assert jsonsafe.decode_json_finite(_bulk_document([]), scan=False)[1] is (jsonsafe._orjson is not None)
