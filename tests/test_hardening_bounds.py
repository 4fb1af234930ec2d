"""Issue 22 (second round of hardening), items 5, 6 and 12: inputs whose checks grew faster than the input.

Each hostile input is built here from a real file of ``tests/data``; the
commands run in a process whose address space is capped (``RLIMIT_AS``), so
a check that grows with the input's square runs out there instead of passing
slowly; the asserted error lines come from the bounded checks.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

from sec_format.core.document import load
from sec_format.core.errors import InvalidSEC
from sec_format.core.validation import iter_errors

DATA = Path(__file__).parent / "data"
_GIB = 1 << 30


def _cli_bounded(*args: str, memory: int = _GIB, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    """``sec ARGS`` in a process of at most ``memory`` bytes of address space."""

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (memory, memory))

    return subprocess.run([sys.executable, "-m", "sec_format.cli", *args], capture_output=True, text=True,
                          timeout=timeout, preexec_fn=cap, env=dict(os.environ))


def _bad_relation_doc() -> dict:
    return json.loads((DATA / "bad" / "bad-relation__letter-x.json").read_text())


# ------------------------------------------------------------------ 5. long invalid arrays
def test_long_list_of_bad_relations_is_one_located_error(tmp_path: Path) -> None:
    """800 KB of relation strings (a list of 160,000 'X'): one error at the first, found by the type check.

    Before: jsonschema's oneOf over the list built an error per letter and
    best_match ranked them all (72 s, 917 MB).
    """
    doc = _bad_relation_doc()
    doc["rows"][0]["relations"] = ["N"] + ["X"] * 160_000
    path = tmp_path / "long-relations.json"
    path.write_text(json.dumps(doc))
    assert path.stat().st_size > 800_000
    res = _cli_bounded("validate", str(path))
    assert res.returncode == 1, res.stderr
    assert (f"{path}, row H-1, key event 1, $.rows[0].relations: error: relation 'X' at key event 1 is not one of "
            "A, N, T (or 9, 0, 2) [bad-relation]") in res.stderr
    assert res.stderr.count(": error: ") == 1 and "MemoryError" not in res.stderr


def test_many_empty_rows_stop_at_max_errors(tmp_path: Path) -> None:
    """1.2 MB of ``{}`` rows: the first ones explained, the rest counted in one line (before: 33 s, 2.7 GB)."""
    doc = _bad_relation_doc()
    doc["rows"] = [{}] * 300_000
    path = tmp_path / "empty-rows.json"
    path.write_text(json.dumps(doc))
    assert path.stat().st_size > 1_200_000
    res = _cli_bounded("validate", str(path), "--max-errors", "10")
    assert res.returncode == 1, res.stderr
    lines = res.stderr.splitlines()
    assert lines[0] == f"{path}, $.rows[0]: error: 'pair' is a required property [schema]"
    assert lines[-1] == (f"{path}, $.rows[4]: error: 299996 more rows not matching the schema, not explained one by "
                         "one past 9 errors (--max-errors 0 explains all) [schema]")
    assert len(lines) == 9  # 4 rows x 2 errors, then the count: within --max-errors 10
    assert "invalid (9 errors)" in res.stdout
    with pytest.raises(InvalidSEC) as exc:  # loading explains the first 1000
        load(path)
    assert len(exc.value.diagnostics) == 1001
    assert exc.value.diagnostics[-1].message.startswith("299500 more rows not matching the schema")


def test_explained_errors_are_those_of_the_whole_schema(tmp_path: Path) -> None:
    """Element by element, the schema's errors are the ones a walk of the whole document gives."""
    from sec_format.core.schema import schema_validator

    doc = _bad_relation_doc()
    doc["rows"] = [{}, {"pair": ["H"], "relations": "N"}, {"pair": ["H", "1"], "relations": [9, 1], "x": 1}, 7]
    doc["nodes"].append({"id": "q", "role": "cook"})
    whole = sorted((tuple(map(str, e.absolute_path)), e.message) for e in schema_validator().iter_errors(doc)
                   if e.validator != "oneOf")
    ours = [d for d in iter_errors(doc, rules=()) if d.code == "schema"]
    assert sorted((tuple(map(str, d.location.path)), d.message) for d in ours) == whole
    bad = [d for d in iter_errors(doc, rules=()) if d.code == "bad-relation"]
    assert [(d.location.path, d.location.event) for d in bad] == [(("rows", 2, "relations"), 1)]


# ------------------------------------------------------------------ 6. JSON-LD with very many @type values
def test_jsonld_with_300000_types_is_refused_before_rdflib(tmp_path: Path) -> None:
    """300,000 @type values on the event chain: refused at their JSON path (before: 40 s, then accepted silently)."""
    from sec_format.converters.rdf import MAX_TYPES, dumps_rdf

    sec = load(DATA / "mcap" / "stir.json")
    graph = json.loads(dumps_rdf(sec, "json-ld"))
    at = next(i for i, n in enumerate(graph) if "https://w3id.org/sec/ontology#EventChain" in n["@type"])
    graph[at]["@type"] += [f"https://example.org/type/{i}" for i in range(300_000)]
    path = tmp_path / "many-types.jsonld"
    path.write_text(json.dumps(graph))
    res = _cli_bounded("validate", str(path))
    assert res.returncode == 2, res.stderr
    assert (f"{path}, $[{at}].@type: error: JSON-LD node with 300001 @type values, more than the {MAX_TYPES} one "
            "resource may have here (a SEC resource has one or two) [too-large]") in res.stderr
    # within the limit, foreign types are read as before
    graph[at]["@type"] = graph[at]["@type"][:MAX_TYPES]
    path.write_text(json.dumps(graph))
    assert _cli_bounded("validate", str(path)).returncode == 0


# ------------------------------------------------------------------ 12. GraphML sheets that contradict themselves
SHEETS = DATA / "graphml" / "stir_sheets"


def _sheets(tmp_path: Path) -> Path:
    out = tmp_path / "sheets"
    out.mkdir()
    for f in SHEETS.iterdir():
        (out / f.name).write_bytes(f.read_bytes())
    return out


def _edit(path: Path, old: str, new: str, count: int = 1) -> None:
    text = path.read_text(encoding="utf-8")
    assert text.count(old) >= count, old
    path.write_text(text.replace(old, new, count), encoding="utf-8")


def _line(path: Path, needle: str) -> int:
    return next(i for i, ln in enumerate(path.read_text(encoding="utf-8").splitlines(), 1) if needle in ln)


def _unreadable(target: Path, sheet: Path, needle: str) -> str:
    """stderr of ``sec validate TARGET`` (exit 2), its error line at the line of ``needle`` in ``sheet`` checked."""
    res = _cli_bounded("validate", str(target))
    assert res.returncode == 2, res.stderr
    assert f"{sheet}:{_line(sheet, needle)}: error: " in res.stderr
    return res.stderr


def test_graphml_sheets_with_a_duplicate_g_event(tmp_path: Path) -> None:
    folder = _sheets(tmp_path)
    _edit(folder / "event-002.graphml", '<data key="g_event">2</data>', '<data key="g_event">1</data>')
    sheet = folder / "event-002.graphml"
    first = _line(folder / "event-001.graphml", '<graph id="e001"')
    assert (f"{sheet}:{_line(sheet, '<graph id=')}: error: graph e002 has g_event 1, as graph e001 (line {first} of "
            f"{folder / 'event-001.graphml'}) has: each key event is one graph [graphml-event]") \
        in _unreadable(folder, sheet, '<graph id="e002"')


def test_graphml_sheets_with_swapped_g_event(tmp_path: Path) -> None:
    """Swapped in one file: the place contradicts g_event; in a folder: the g_changed lists contradict the graphs."""
    one = tmp_path / "stir.graphml"
    one.write_bytes((DATA / "graphml" / "stir.graphml").read_bytes())
    _edit(one, '<data key="g_event">1</data>', '<data key="g_event">@</data>')
    _edit(one, '<data key="g_event">2</data>', '<data key="g_event">1</data>')
    _edit(one, '<data key="g_event">@</data>', '<data key="g_event">2</data>')
    line = _line(one, '<graph id="e001"')
    assert (f"{one}:{line}: error: graph e001 has g_event 2 but is key event 1 by its place among the sheets' graphs: "
            "the g_event indices are swapped or missing [graphml-event]") in _unreadable(one, one, '<graph id="e001"')

    folder = _sheets(tmp_path)
    _edit(folder / "event-001.graphml", '<data key="g_event">1</data>', '<data key="g_event">2</data>')
    _edit(folder / "event-002.graphml", '<data key="g_event">2</data>', '<data key="g_event">1</data>')
    sheet = folder / "event-002.graphml"  # now key event 1
    err = _unreadable(folder, sheet, '<graph id="e002"')
    assert f"{sheet}:{_line(sheet, '<graph id=')}: error: graph e002 lists the changed rows " in err
    assert "the sheets are out of order or were edited [graphml-contradiction]" in err


def test_graphml_sheet_contradicting_a_node_role(tmp_path: Path) -> None:
    folder = _sheets(tmp_path)
    sheet = folder / "event-001.graphml"
    _edit(sheet, '<data key="sec_id">spoon</data><data key="role">tool</data>',
          '<data key="sec_id">spoon</data><data key="role">object</data>')
    line = _line(sheet, '<node id="e001:spoon"')
    assert (f"{sheet}:{line}: error: node 'spoon' has the role 'object' in graph e001, but 'tool' in the node list "
            "of the sheets (sec_nodes) [graphml-contradiction]") in _unreadable(folder, sheet, '<node id="e001:spoon"')
    assert _cli_bounded("validate", "--structure-only", str(SHEETS)).returncode == 0  # as written, they agree
