"""Structural validation: error objects with codes and locations, collected; the bad-input folder."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

import sec_format as sf
from sec_format import Diagnostic, InvalidSEC, SEC, Severity

DATA = Path(__file__).parent / "data"
BAD = sorted(p for p in (DATA / "bad").glob("*.json") if not p.name.startswith(("bad-json", "not-text")))


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.stem)
def test_each_bad_file_gives_its_error_code(path: Path) -> None:
    expected = path.stem.split("__")[0]
    doc = json.loads(path.read_text(encoding="utf-8"))
    diags = list(sf.iter_errors(doc, file=str(path)))
    errors = [d for d in diags if d.is_error]
    assert errors and {d.code for d in errors} == {expected}
    for d in errors:
        assert isinstance(d, Diagnostic) and d.location.file == str(path)
        assert d.location.path or d.location.pair or d.location.event is not None or d.code == "schema"
    with pytest.raises(InvalidSEC) as info:
        sf.validate(doc)
    assert len(info.value.errors) == len(errors)


@pytest.mark.parametrize("path", sorted((DATA / "fundamental").glob("*.json")), ids=lambda p: p.stem)
def test_the_six_fundamental_secs_are_valid(path: Path) -> None:
    doc = json.loads(path.read_text(encoding="utf-8"))
    assert [d for d in sf.iter_errors(doc) if d.is_error] == []
    sf.validate(doc)
    assert sf.is_valid(sf.load(path))


def test_locations_carry_pair_event_and_json_path() -> None:
    doc = json.loads((DATA / "bad" / "absence-inconsistent__present-elsewhere.json").read_text())
    (d,) = [d for d in sf.iter_errors(doc) if d.is_error]
    assert d.location.pair == ("1", "2") and d.location.event == 1
    assert d.location.json_path == "$.rows[2].relations"
    assert d.to_dict()["location"] == {"event": 1, "pair": ["1", "2"], "path": "$.rows[2].relations"}


def test_several_problems_are_collected_not_the_first_only() -> None:
    doc = {"format": "sec", "nodes": [{"id": "H", "role": "hand"}, {"id": "1"}, {"id": "1"}, {"id": "2"}],
           "rows": [{"pair": ["H", "1"], "relations": "NTN"}, {"pair": ["1", "H"], "relations": "NTN"},
                    {"pair": ["2", "2"], "relations": "NTNN"}]}
    codes = sorted(d.code for d in sf.iter_errors(doc) if d.is_error)
    assert codes == ["duplicate-node", "duplicate-pair", "row-length", "self-pair"]


def test_warnings_repeated_column_and_static_row() -> None:
    sec = SEC.from_rows({"H,1": "NTTN", "1,2": "NNNN"}, nodes={"H": "hand", "1": "object", "2": "object"})
    warnings = [d for d in sf.iter_errors(sec, rules=()) if d.severity is Severity.WARNING]
    assert sorted((d.code, d.location.event, d.location.pair) for d in warnings) == [
        ("repeated-column", 2, None), ("static-row", None, ("1", "2"))]
    sf.validate(sec, rules=())  # warnings do not fail validation


def test_rule_sets_plug_into_the_validator() -> None:
    from sec_format.core import rules

    @rules.register("test-no-tools", default=False)
    def no_tools(sec: SEC):  # type: ignore[no-untyped-def]
        for n in sec.nodes_with_role("tool"):
            yield Diagnostic("tool-present", f"tool {n.id}", Severity.ERROR, sf.Location(node=n.id))

    sec = SEC.from_rows({"H,spoon": "NTN"}, nodes={"H": "hand", "spoon": "tool"})
    assert [d.code for d in sf.iter_errors(sec, rules=["test-no-tools"])] == ["tool-present"]
    assert "test-no-tools" in rules.registered()
    with pytest.raises(KeyError, match="no rule set"):
        list(sf.iter_errors(sec, rules=["no-such-rules"]))
