"""The fast reader and the JSON Schema accept exactly the same documents.

``load`` and ``iter_errors`` take a fast path that checks the document by
hand; only rejected documents go through ``jsonschema`` for their messages.
This property test mutates valid documents at random and checks that both
agree on every one.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

from hypothesis import given, settings
from hypothesis import strategies as st

from sec_format.core.document import quick_build
from sec_format.core.errors import InvalidSEC
from sec_format.core.schema import schema_diagnostics as _schema_diagnostics
from sec_format.core.validation import iter_errors

DATA = Path(__file__).parent / "data"

BASE = {
    "format": "sec", "version": "1.0", "id": "stir-01", "label": "stirring tea",
    "nodes": [{"id": "hand", "role": "hand"}, {"id": "spoon", "role": "tool", "label": "spoon"},
              {"id": "cup", "role": "object"}, {"id": "table", "role": "background"}],
    "events": [{"time": 0.0}, {"time": 1.25, "frame": 3}, {"time": 4.8, "confidence": 0.5}],
    "rows": [{"pair": ["hand", "cup"], "relations": "NTN"}, {"pair": ["cup", "table"], "relations": [2, 2, 2]},
             {"pair": ["hand", "spoon"], "relations": ["N", "T", "N"], "confidence": 1}],
    "annotations": [{"event": 1, "node": "hand",
                     "pose": {"position": [0, 0, 0.1], "orientation": [0, 0, 0, 1], "frame": "cup"},
                     "trajectory": {"pattern": "circular", "dynamic": False, "velocity": 0.3, "start": [0, 0, 0]},
                     "hand_shape": "point", "extra": {"k": 1}},
                    {"event": 2, "pair": ["hand", "cup"]}],
    "manipulation": "Stir", "meta": {"source": "test"},
}

ODD_VALUES = [None, True, False, 0, 1, -1, 2, 9, 1.5, float(2**70), "", "A", "NTN", "x", "hand", [], [1], ["a", "b"],
              ["hand", "cup"], [0, 0, 0], [0, 0, 0, 1], {}, {"id": "q"}, {"time": "now"}, "circular", "grasp", "1.0\n", "NTN\n", "1.\u0663",
              [{"time": 0}, {"frame": 2}, {"time": 1.5, "frame": 3}], [{}, {}, {}], [{"time": None}, {}, {}],
              [{"time": True}, {}, {}], [{"frame": 1.5}, {}, {}], [{"time": 0}, {"time": 1}, {"time": "2"}]]


def _paths(doc: Any, prefix: tuple = ()) -> list[tuple]:
    out = [prefix]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.extend(_paths(v, prefix + (i,)))
    return out


def _mutate(doc: Any, path: tuple, op: str, value: Any) -> Any:
    doc = copy.deepcopy(doc)
    if not path:
        return value if op == "set" else doc
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    last = path[-1]
    if op == "set":
        parent[last] = value
    elif op == "delete":
        del parent[last]
    elif op == "add" and isinstance(parent[last], dict):
        parent[last]["unexpected" if not isinstance(value, str) or not value else value] = value
    elif op == "add" and isinstance(parent[last], list):
        parent[last].append(value)
    return doc


PATHS = _paths(BASE)


def _mutated(mutations: list) -> Any:
    """BASE with the mutations applied (those that do not apply are skipped)."""
    doc: Any = BASE
    for path, op, value in mutations:
        try:
            doc = _mutate(doc, path, op, value)
        except (KeyError, IndexError, TypeError):
            continue
    return doc


@settings(max_examples=400, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(PATHS), st.sampled_from(["set", "delete", "add"]),
                          st.sampled_from(ODD_VALUES)), min_size=1, max_size=3))
def test_fast_reader_and_schema_agree(mutations: list) -> None:
    doc = _mutated(mutations)
    valid = not [d for d in iter_errors(doc, rules=()) if d.is_error]
    try:
        fast = quick_build(doc)
    except InvalidSEC:
        assert not valid, json.dumps(doc)
        return
    assert (fast is not None) == valid, json.dumps(doc)
    if fast is None:  # rejected by the fast reader: the schema (or, for trailing newlines, the structure) says why
        assert _schema_diagnostics(doc) or not valid


def test_base_document_is_valid() -> None:
    assert quick_build(BASE) is not None and not _schema_diagnostics(BASE)


def test_whole_floats_are_integers_as_in_json_schema() -> None:
    """JSON Schema's integer admits 2.0; the fast reader reads it as 2 (and a huge one as out of range)."""
    doc = copy.deepcopy(BASE)
    doc["annotations"][0]["event"] = 1.0
    doc["events"][1]["frame"] = 3.0
    sec = quick_build(doc)
    assert sec is not None and sec.annotations[0].event == 1 and sec.events[1].frame == 3
    doc["annotations"][0]["event"] = float(2**70)
    assert not _schema_diagnostics(doc)
    try:
        quick_build(doc)
    except InvalidSEC as exc:
        assert [d.code for d in exc.diagnostics] == ["annotation-event"]
    else:
        raise AssertionError("an annotation far past the last key event was accepted")


@settings(max_examples=300, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(PATHS), st.sampled_from(["set", "delete", "add"]),
                          st.sampled_from(ODD_VALUES)), min_size=1, max_size=3))
def test_element_by_element_schema_check_agrees_with_the_whole_schema(mutations: list) -> None:
    """schema_diagnostics checks the arrays element by element (linear time): it finds an error iff jsonschema does."""
    from sec_format.core.schema import schema_validator

    doc = _mutated(mutations)
    assert bool(_schema_diagnostics(doc)) == (not schema_validator().is_valid(doc)), json.dumps(doc)


def test_a_final_newline_does_not_pass_a_pattern_anchored_with_dollar() -> None:
    """JSON Schema's ``pattern`` is ECMA-262, whose ``$`` is the end of the string: Python's also matched before a
    final newline, so ``"NTN\\n"`` was schema-valid while the element checks refused it (found by hypothesis)."""
    from sec_format.core.schema import schema_validator

    doc = copy.deepcopy(BASE)
    doc["rows"][0]["relations"] = doc["rows"][0]["relations"] + "\n"
    assert not schema_validator().is_valid(doc)
    assert _schema_diagnostics(doc)
    doc["nodes"][0]["id"] += "\n"
    assert not schema_validator().is_valid(doc)


def test_a_node_id_with_a_final_newline_is_refused_by_the_element_checks_too() -> None:
    """The type check of node ids (the fast element path) reads ``$`` as ECMA-262 does, like the schema: an id
    ``"1.0\\n"`` passed it while the whole schema refused it (found by hypothesis)."""
    from sec_format.core.schema import schema_validator

    doc = copy.deepcopy(BASE)
    doc["nodes"][0]["id"] = "1.0\n"
    assert not schema_validator().is_valid(doc)
    assert _schema_diagnostics(doc)
