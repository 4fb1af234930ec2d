"""Issue 10, the CLI's output: --quiet and --max-errors, escaping of control characters, NO_COLOR,
classify --format json with unreadable files, plurals, progress bars, one role inference."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.cli import cli
from sec_format.commands._common import DEFAULT_MAX_ERRORS
from sec_format.core.terminal import escape, json_text

DATA = Path(__file__).parent / "data"
FUND = DATA / "fundamental"
#: what must never reach a terminal raw: ESC (CSI, OSC, DCS), C1 incl. CSI U+009B, BEL, BS, CR, DEL
RAW_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f]")
HOSTILE = "cup\x1b]0;pwned\x07\x1bP1$r\x1b\\\x9b31m\r\x08\x7f\u202e"


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def many_problems(tmp_path: Path, n: int) -> Path:
    """A document with ``n`` bad-relation errors (one per row)."""
    doc = {"format": "sec", "nodes": [{"id": "h", "role": "hand"}] + [{"id": f"o{i}"} for i in range(n)],
           "rows": [{"pair": ["h", f"o{i}"], "relations": "NX"} for i in range(n)]}
    p = tmp_path / "many.json"
    p.write_text(json.dumps(doc))
    return p


def warnings_only(tmp_path: Path) -> Path:
    """A valid document with warnings (rows that never change)."""
    p = tmp_path / "static.json"
    sf.dump(sf.SEC.from_rows({("h", "a"): "NTN", ("a", "b"): "TTT", ("b", "c"): "NNN"},
                             nodes={"h": "hand", "a": "object", "b": "object", "c": "object"}), p)
    return p


# ------------------------------------------------------------------ 13. --quiet, --max-errors
def test_max_errors_caps_the_lines_and_counts_the_rest(tmp_path: Path, runner: CliRunner) -> None:
    bad = many_problems(tmp_path, 500)
    res = runner.invoke(cli, ["validate", str(bad)])
    lines = res.stderr.splitlines()
    assert res.exit_code == 1
    assert len(lines) == DEFAULT_MAX_ERRORS + 1
    assert lines[-1].startswith("cli validate: note: ") and lines[-1].endswith("[max-errors]")
    n_total = sum(1 for _ in sf.iter_errors(json.loads(bad.read_text()), rules=()) if _.is_error)
    assert f"{n_total - DEFAULT_MAX_ERRORS} errors more not shown" in lines[-1]
    res = runner.invoke(cli, ["validate", str(bad), "--max-errors", "3"])
    assert len(res.stderr.splitlines()) == 4 and "(--max-errors 3; 0 shows all)" in res.stderr
    res = runner.invoke(cli, ["validate", str(bad), "--max-errors", "0"])
    assert len(res.stderr.splitlines()) == n_total
    res = runner.invoke(cli, ["show", str(bad), "--max-errors", "2"])  # every command has it
    assert res.exit_code == 1 and len(res.stderr.splitlines()) == 3


def test_quiet_silences_warnings_not_errors(tmp_path: Path, runner: CliRunner) -> None:
    static = warnings_only(tmp_path)
    loud = runner.invoke(cli, ["validate", str(static)])
    assert loud.exit_code == 0 and ": warning: " in loud.stderr
    quiet = runner.invoke(cli, ["validate", "-q", str(static)])
    assert quiet.exit_code == 0 and quiet.stderr == "" and quiet.stdout == ""
    bad = many_problems(tmp_path, 2)
    res = runner.invoke(cli, ["validate", "--quiet", str(bad)])
    assert res.exit_code == 1 and res.stderr.count(": error: ") == 2
    # the text table's warning about what it drops, in a command without its own --quiet
    src = tmp_path / "stir.json"
    sf.dump(sf.load(DATA / "graphml" / "stir.json").relabeled({"tea bag": "teabag"}), src)
    assert sf.load(src).annotations
    out = runner.invoke(cli, ["convert", str(src), str(tmp_path / "t.sec")])
    assert out.exit_code == 0 and "warning" in out.stderr and "[text-loses]" in out.stderr
    out = runner.invoke(cli, ["convert", "-q", str(src), str(tmp_path / "t2.sec")])
    assert out.exit_code == 0 and ": warning:" not in out.stderr


# ------------------------------------------------------------------ 17. escaping, NO_COLOR
def hostile_sec(tmp_path: Path) -> Path:
    """Control characters where a SEC may hold them: labels and the document id (node ids may not: bad-id)."""
    p = tmp_path / "hostile.json"
    sf.dump(sf.SEC.from_rows({("hand", "cup"): "NTN", ("cup", "table"): "TTN"},
                             nodes=[sf.Node("hand", "hand"), sf.Node("cup", "object", HOSTILE), sf.Node("table", "background")],
                             label="l\x1b[2J" + HOSTILE, id="x\x9b6n" + HOSTILE), p)
    return p


def test_a_hostile_node_id_is_refused_and_shown_escaped(tmp_path: Path, runner: CliRunner) -> None:
    p = tmp_path / "hostile-id.json"
    p.write_text(json.dumps({"format": "sec", "version": "1.0", "id": "h",
                             "nodes": [{"id": "hand", "role": "hand"}, {"id": HOSTILE, "role": "object"}],
                             "rows": [{"pair": ["hand", HOSTILE], "relations": "NTN"}]}), encoding="utf-8")
    for args in (["validate", str(p)], ["show", str(p)], ["classify", "--explain", str(p)]):
        res = runner.invoke(cli, args, color=True)
        assert res.exit_code in (1, 2) and "[bad-id]" in res.stderr, (args, res.output)
        assert not RAW_CONTROL.search(res.stdout + res.stderr) and "\u202e" not in res.stdout + res.stderr, args


def test_no_control_character_reaches_the_terminal(tmp_path: Path, runner: CliRunner) -> None:
    p = hostile_sec(tmp_path)
    commands = [["show", str(p)], ["show", str(p), "--color"], ["classify", "--explain", str(p)],
                ["similarity", "-v", str(p), str(p)], ["matrix", str(p), str(FUND / "hide.json")],
                ["validate", str(p)], ["learn", str(p), str(p), "-o", str(tmp_path / "m.json")]]
    for args in commands:
        res = runner.invoke(cli, args, color=True)
        assert res.exit_code in (0, 1), (args, res.output)
        shown = res.stdout + res.stderr
        assert "\\x1b" in shown or "\\x9b" in shown or args[0] in ("matrix", "learn", "validate", "classify", "similarity"), args
        styled = re.sub(r"\x1b\[[0-9;]*m", "", shown)  # our own colours only
        assert not RAW_CONTROL.search(styled), (args, styled)
        assert "\u202e" not in shown
    assert sf.load(p).node("cup").label == HOSTILE  # the data itself is kept as it was


def test_classify_json_is_terminal_safe_and_decodes_to_the_data(tmp_path: Path, runner: CliRunner) -> None:
    p = hostile_sec(tmp_path)
    res = runner.invoke(cli, ["validate", "--format", "json", str(p), str(tmp_path / "missing.json")])
    assert not RAW_CONTROL.search(res.stdout)
    assert json.loads(res.stdout)[1]["readable"] is False
    assert json.loads(json_text({"a": HOSTILE})) == {"a": HOSTILE}
    assert escape("a\tb\nc\x9b") == "a\\x09b\\x0ac\\x9b"


def test_no_color_is_honoured(tmp_path: Path, runner: CliRunner, monkeypatch: pytest.MonkeyPatch) -> None:
    from sec_format.core.terminal import use_colour

    class Tty:
        def isatty(self) -> bool:
            return True

    monkeypatch.delenv("NO_COLOR", raising=False)
    assert use_colour(Tty()) is True
    monkeypatch.setenv("NO_COLOR", "1")
    assert use_colour(Tty()) is False and use_colour(Tty(), explicit=True) is True
    res = runner.invoke(cli, ["show", str(FUND / "hide.json")], color=True)
    assert "\x1b[" not in res.stdout
    res = runner.invoke(cli, ["show", "--color", str(FUND / "hide.json")], color=True)
    assert "\x1b[" in res.stdout


# ------------------------------------------------------------------ 28. classify json, plurals
def test_classify_json_lists_unreadable_files_with_an_error(tmp_path: Path, runner: CliRunner) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{")
    files = [str(FUND / "hide.json"), str(bad), str(tmp_path / "missing.json"), str(FUND / "break.json")]
    res = runner.invoke(cli, ["classify", "--format", "json", "--no-prototypes", *files])
    assert res.exit_code == 2
    records = json.loads(res.stdout)
    assert [r["path"] for r in records] == files
    assert "error" not in records[0] and records[1]["error"]["code"] == "bad-json"
    assert records[2]["error"]["location"]["file"] == files[2] and "goal_category" in records[3]


def test_counts_are_pluralised(tmp_path: Path, runner: CliRunner) -> None:
    one = tmp_path / "one.json"
    sf.dump(sf.SEC.from_rows({("hand", "cup"): "T"}, nodes={"hand": "hand", "cup": "object"}), one)
    out = runner.invoke(cli, ["show", str(one)]).stdout
    assert "(2 nodes, 1 row x 1 key event)" in out
    assert repr(sf.load(one)).endswith("2 nodes, 1 row x 1 key event>")


def test_progress_bars_on_a_terminal_only(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from sec_format.commands import _common

    seen: list[str] = []
    real = _common.click.progressbar

    def spy(*args: object, **kwargs: object) -> object:
        seen.append(str(kwargs.get("label")))
        return real(*args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(_common.click, "progressbar", spy)
    monkeypatch.setattr(_common, "_on_terminal", lambda: True)
    files = [str(p) for p in sorted(FUND.glob("*.json"))]
    runner = CliRunner()
    for args in (["validate", *files], ["convert", files[0], str(tmp_path / "a.sec")],
                 ["learn", *files[:3], "-o", str(tmp_path / "m.json")], ["matrix", *files],
                 ["render", files[0], "-o", str(tmp_path / "a.svg")]):
        seen.clear()
        res = runner.invoke(cli, args)
        assert res.exit_code == 0, (args, res.output)
        assert seen, args
    monkeypatch.setattr(_common, "_on_terminal", lambda: False)
    seen.clear()
    runner.invoke(cli, ["validate", *files])
    assert not seen


def test_shell_completion_works_as_documented() -> None:
    import os
    import subprocess
    import sys

    readme = (Path(__file__).parent.parent / "README.md").read_text()
    assert "_SEC_COMPLETE=bash_source sec" in readme
    env = {**os.environ, "_SEC_COMPLETE": "bash_source"}
    out = subprocess.run([sys.executable, "-c", "import sys; from sec_format.cli import main; sys.argv[0] = 'sec'; main()"],
                         env=env, capture_output=True, text=True, timeout=60)
    assert "_sec_completion" in out.stdout and "complete " in out.stdout


# ------------------------------------------------------------------ 21. one role inference
@pytest.mark.parametrize("name, role", [
    ("H", "hand"), ("hand", "hand"), ("hand2", "hand"), ("left_hand", "hand"), ("RightHand", "hand"),
    ("Right Hand", "hand"), ("handle", "object"), ("G", "background"), ("table", "background"),
    ("kitchen_table", "background"), ("Floor", "background"), ("tablecloth", "object"), ("cup", "object"),
])
def test_one_role_inference(name: str, role: str) -> None:
    from sec_format.core.model import infer_role

    assert infer_role(name) == role


def test_extract_options_override_only_what_they_name_and_readers_agree(tmp_path: Path) -> None:
    from sec_format.converters.mcap_extract import _roles

    ents = ["hand", "cup", "table", "handle"]
    inferred = {"hand": "hand", "cup": "object", "table": "background", "handle": "object"}
    assert _roles(ents, {}, [], [], "x.mcap") == inferred
    assert _roles(ents, {}, [], ["cup"], "x.mcap") == {**inferred, "cup": "background"}
    assert _roles(ents, {}, ["handle"], [], "x.mcap") == {**inferred, "handle": "hand"}
    assert _roles(ents, {"cup": "tool"}, [], ["table"], "x.mcap") == {**inferred, "cup": "tool"}
    # the text table and foreign GraphML infer the same roles from the same names
    text = tmp_path / "t.sec"
    text.write_text("hand cup N T\ncup table T T\nhandle table N T\n")
    graphml = tmp_path / "g.graphml"
    import networkx as nx

    g = nx.Graph()
    g.add_edges_from([("hand", "cup"), ("cup", "table"), ("handle", "table")])
    nx.write_graphml(g, graphml)
    for path in (text, graphml):
        assert {n.id: n.role for n in sf.read(path).nodes} == {k: v for k, v in inferred.items()}, path
