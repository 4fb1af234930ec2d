"""The compiled schema check (issue 24, item 1): ``core.schema.surely_valid`` lets a model file's ``meta``, a
scene or a plan through without importing jsonschema, and is never looser than jsonschema.

Every instance it accepts has no jsonschema error (shipped files, freshly learned model files, and random
mutations of them); what it refuses goes to jsonschema, so the error lines are jsonschema's, unchanged.
"""

from __future__ import annotations

import copy
import json
from itertools import islice
from pathlib import Path
from typing import Any

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sec_format.cli import cli
from sec_format.core.schema import (FIRST_ERRORS, _clipped, _compiled, first_schema_errors, schema, schema_validator,
                                    surely_valid)

DATA = Path(__file__).parent / "data"
SMALL = DATA / "maniac" / "small"


@pytest.fixture(scope="module")
def learned(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A model set learned by ``sec learn`` from tests/data/maniac/small (one file per class)."""
    out = tmp_path_factory.mktemp("models") / "set"
    r = CliRunner().invoke(cli, ["learn", str(SMALL), "-o", str(out), "-q"])
    assert r.exit_code == 0, r.output
    return out


def _instances(learned: Path) -> list[tuple[str, Any]]:
    """(schema name, instance) of every model file and scene at hand: the shipped ones and the learned set."""
    out = []
    for f in sorted(p for p in [*(DATA / "models").glob("*.json"), *learned.glob("*.json")]
                    if p.name != "calibration.json"):  # the calibration cache `classify --models` writes beside
        out.append(("model", json.loads(f.read_text())["meta"]))
    for f in sorted((DATA / "execution").glob("scene-*.json")):
        out.append(("scene", json.loads(f.read_text())))
    return out


def _errors(name: str, instance: Any) -> list[Any]:
    return list(schema_validator(name).iter_errors(instance))


@pytest.mark.parametrize("name", ["model", "scene", "plan"])
def test_the_schemas_that_readers_check_compile(name: str) -> None:
    """A keyword the check does not know would send every file of that schema to jsonschema again."""
    assert _compiled(name) is not None


def test_valid_files_pass_the_compiled_check_and_jsonschema(learned: Path) -> None:
    instances = _instances(learned)
    assert {n for n, _ in instances} == {"model", "scene"} and len(instances) >= 8
    for name, inst in instances:
        assert not _errors(name, inst)
        assert surely_valid(name, inst), name


def _paths(value: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every path into a JSON value (the value itself included)."""
    out = [prefix]
    if isinstance(value, dict):
        for k, v in value.items():
            out.extend(_paths(v, prefix + (k,)))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            out.extend(_paths(v, prefix + (i,)))
    return out


JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-3, 3) | st.sampled_from([0.5, -1.5, 2.0, 1e300, float("nan")])
    | st.sampled_from(["", "x", "sec-model", "pick-and-place", "touch", "hand", "primary"]),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.sampled_from(["a", "mean", "std", "n", "kind"]),
                                                                inner, max_size=2),
    max_leaves=4)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_the_compiled_check_is_never_looser_than_jsonschema(learned: Path, data: st.DataObject) -> None:
    """A random change of a valid file (a value replaced, a key dropped or added, a list emptied or doubled):
    whenever the compiled check accepts it, jsonschema finds no error; and first_schema_errors gives
    exactly the errors it gave before the compiled check (jsonschema's, on the clipped instance)."""
    name, inst = data.draw(st.sampled_from(_instances(learned)))
    inst = copy.deepcopy(inst)
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(_paths(inst)[1:]))
        parent = inst
        for p in path[:-1]:
            parent = parent[p]
        key = path[-1]
        how = data.draw(st.sampled_from(["replace", "drop", "add", "double"]))
        if how == "replace":
            parent[key] = data.draw(JSON_VALUES)
        elif how == "drop":
            del parent[key]
        elif how == "add" and isinstance(parent, dict):
            parent[data.draw(st.sampled_from(["extra", "mean", "kind", "observations"]))] = data.draw(JSON_VALUES)
        elif how == "double" and isinstance(parent[key], list):
            parent[key] = parent[key] * 2
    errors = _errors(name, inst)
    if surely_valid(name, inst):
        assert not errors, (name, errors[0].message)
    s = schema(name)
    reference = list(islice(schema_validator(name).iter_errors(_clipped(s, inst, s.get("$defs", {}))), FIRST_ERRORS))
    assert [(e.message, list(e.absolute_path)) for e in first_schema_errors(name, inst)] \
        == [(e.message, list(e.absolute_path)) for e in reference]


@pytest.mark.parametrize("inst, valid", [
    ({"learning": {"observations": 1.0}}, True),  # a whole float is an integer (jsonschema's reading)
    ({"learning": {"observations": True}}, False),  # a bool is no integer
    ({"learning": {"observations": -1}}, False),
    ({"learning": {"column_weights": [float("nan"), 1, 0.5]}}, True),  # NaN is a JSON Schema number
    ({"learning": {"column_weights": [1, "1"]}}, False),
])
def test_numbers_read_as_jsonschema_reads_them(inst: dict[str, Any], valid: bool) -> None:
    assert (not _errors("model", inst)) is valid
    assert surely_valid("model", inst) is valid
