"""One output rule and one option vocabulary for every ``sec`` command (issue 18, items 5 and 6).

* What a command prints depends on ``--format`` (and ``--results``/``--scheduler``), never on whether
  the inputs were listed, globbed or given as a folder; folders say which files they skipped; batch
  failures are error lines of the one form.
* ``--format``, ``-o/--output`` and ``-n`` for counts everywhere; old spellings still work with one
  deprecation line; every help ends with examples and the exit codes; completion of ``--to`` and
  ``query --name``.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sec_format.cli import COMMANDS, cli
from sec_format.commands._common import EXIT_CODES

DATA = Path(__file__).parent / "data"
FUND = DATA / "fundamental"
#: an error line: FILE[:LINE[:COLUMN]][, place...]: severity: message [code]
LINE = re.compile(r"^\S.*?: (error|warning|note): .+ \[[a-z0-9-]+\]$")
DEPRECATED = re.compile(r"^sec [a-z]+: warning: \S+( \S+)? is deprecated and will be removed in the next release; "
                        r"use \S+( \S+)? \[deprecated-option\]$")


def sec(*args: str, cwd: Path | None = None, env: dict[str, str] | None = None) -> "subprocess.CompletedProcess[str]":
    return subprocess.run([sys.executable, "-m", "sec_format.cli", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd, env={**os.environ, **(env or {})})


def files_of(folder: Path) -> list[str]:
    return sorted(str(p) for p in folder.rglob("*.json"))


# ------------------------------------------------------------------ item 5: the output format
@pytest.mark.parametrize("folder", [FUND, DATA / "bad"])
def test_a_folder_prints_what_its_files_listed_print(folder: Path) -> None:
    """Text (the default) for a folder is line for line what the listed files give, stderr included."""
    listed, tree, glob = sec("validate", *files_of(folder)), sec("validate", str(folder)), sec("validate", f"{folder}/*.json")
    assert tree.stdout == listed.stdout == glob.stdout and tree.stdout.count("\n") == len(files_of(folder))
    assert tree.stderr == listed.stderr == glob.stderr
    assert tree.returncode == listed.returncode == glob.returncode
    assert not tree.stdout.lstrip().startswith("{")


def test_format_json_is_one_array_and_jsonl_the_records() -> None:
    listed = json.loads(sec("validate", "--format", "json", *files_of(DATA / "bad")).stdout)
    tree = json.loads(sec("validate", "--format", "json", str(DATA / "bad")).stdout)
    assert isinstance(tree, list) and tree == listed and len(tree) == len(files_of(DATA / "bad"))
    lines = sec("validate", "--format", "jsonl", str(DATA / "bad")).stdout.splitlines()
    assert [json.loads(ln) for ln in lines] == listed
    # the same with the engine on two processes
    batch = sec("validate", "--format", "json", "--workers", "2", str(DATA / "bad"))
    assert json.loads(batch.stdout) == listed and batch.returncode == 2


def test_batch_mode_defaults_to_jsonl_only_with_results_or_scheduler(tmp_path: Path) -> None:
    r = sec("validate", str(FUND), "--results", str(tmp_path / "r.jsonl"))
    assert r.returncode == 0 and r.stdout == ""
    assert len((tmp_path / "r.jsonl").read_text().splitlines()) == 6
    r = sec("validate", str(FUND), "--scheduler", "local")
    assert [json.loads(ln)["valid"] for ln in r.stdout.splitlines()] == [True] * 6
    # a batch asked for in text prints the command's own lines
    text = sec("validate", str(FUND), "--scheduler", "local", "--workers", "2", "--format", "text")
    assert text.stdout == sec("validate", *files_of(FUND)).stdout
    assert "sec validate: note: 6 inputs, 6 done [batch]" in text.stderr


def test_classify_text_is_the_same_in_batch_mode() -> None:
    files = sorted(str(p) for p in (DATA / "recognition").glob("*.json") if not p.name.startswith("bad"))[:4]
    plain = sec("classify", *files, "--no-prototypes", "--explain")
    batch = sec("classify", *files, "--no-prototypes", "--explain", "--scheduler", "local", "--format", "text")
    assert plain.returncode == batch.returncode == 0
    assert batch.stdout == plain.stdout and batch.stdout.count("    ") > 4


def test_a_folder_names_what_it_skipped(tmp_path: Path) -> None:
    shutil.copy(FUND / "hide.json", tmp_path / "hide.json")
    shutil.copy(DATA / "execution" / "scene-put-on-top.json", tmp_path / "scene.json")
    (tmp_path / "notes.rq").write_text("SELECT * WHERE { ?s ?p ?o }\n")
    r = sec("validate", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert r.stdout == f"{tmp_path / 'hide.json'}: valid\n"  # the scene is not tried
    skipped = [ln for ln in r.stderr.splitlines() if "[skipped-files]" in ln]
    assert len(skipped) == 1 and LINE.match(skipped[0]) and skipped[0].startswith(f"{tmp_path}: warning: skipped 2 files")
    assert "notes.rq" in skipped[0] and "scene.json" in skipped[0] and "sec-scene" in skipped[0] and ".rq" in skipped[0]
    assert "[skipped-files]" not in sec("validate", str(tmp_path), "-q").stderr


@pytest.mark.parametrize("args", [
    ["classify", "nosuch/", "--scheduler", "local"],
    ["validate", "nosuch/*.json"],
    ["validate", "nosuch/*.json", "--scheduler", "local"],
    ["matrix", "nosuch/", str(FUND / "hide.json"), "--scheduler", "local"],
])
def test_batch_error_lines_have_the_one_form(args: list[str]) -> None:
    r = sec(*args)
    assert r.returncode == 2
    lines = r.stderr.splitlines()
    assert lines and all(LINE.match(ln) for ln in lines), r.stderr
    assert not any(ln.startswith("sec: ") for ln in lines)
    assert any(ln.startswith("nosuch") and ": error: " in ln for ln in lines), r.stderr


# ------------------------------------------------------------------ item 6: one vocabulary
def _deprecated_lines(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if "deprecated" in ln]


def test_old_spellings_work_with_one_deprecation_line(tmp_path: Path) -> None:
    old, new = sec("query", "-n", "time-inverses", "--format", "table"), sec("query", "--name", "time-inverses")
    assert old.returncode == new.returncode == 0 and old.stdout == new.stdout and "construct" in new.stdout
    lines = _deprecated_lines(old.stderr)
    assert len(lines) == 2 and all(DEPRECATED.match(ln) for ln in lines), old.stderr
    assert "use --name" in lines[0] + lines[1] and "use --format text" in lines[0] + lines[1]
    assert new.stderr == ""
    # a flag alias: anchors --json is --format json (here on a model without anchors: the same error)
    old, new = (sec("anchors", str(FUND / "hide.json"), flag) for flag in ("--json", "--format=json"))
    assert old.returncode == new.returncode == 1
    assert [ln for ln in old.stderr.splitlines() if ln not in _deprecated_lines(old.stderr)] == new.stderr.splitlines()
    assert len(_deprecated_lines(old.stderr)) == 1 and DEPRECATED.match(_deprecated_lines(old.stderr)[0])
    assert "[no-anchors]" in new.stderr and all(LINE.match(ln) for ln in old.stderr.splitlines())


def test_evaluate_out_is_output(tmp_path: Path) -> None:
    args = ["evaluate", str(DATA / "maniac" / "small"), "--folds", "3", "--repeats", "1", "--workers", "1",
            "--format", "json"]
    old, new = sec(*args, "--out", str(tmp_path / "old")), sec(*args, "-o", str(tmp_path / "new"))
    assert old.returncode == new.returncode == 0, old.stderr
    assert sorted(p.name for p in (tmp_path / "old").iterdir()) == sorted(p.name for p in (tmp_path / "new").iterdir())
    assert len(_deprecated_lines(old.stderr)) == 1 and DEPRECATED.match(_deprecated_lines(old.stderr)[0])
    assert sec(*args, "--output", str(tmp_path / "long")).returncode == 0 and (tmp_path / "long").is_dir()


def _help_texts() -> dict[str, str]:
    """``--help`` of every command and subcommand, by its path."""
    import click
    from click.testing import CliRunner

    out = {}
    runner = CliRunner()
    for name in COMMANDS:
        cmd = cli.get_command(click.Context(cli), name)
        assert cmd is not None
        paths = [[name]] + ([[name, sub] for sub in cmd.commands] if isinstance(cmd, click.Group) else [])
        for path in paths:
            res = runner.invoke(cli, [*path, "--help"])
            assert res.exit_code == 0, res.output
            out[" ".join(path)] = res.output
    return out


def test_every_help_ends_with_examples_and_the_exit_codes() -> None:
    table = [f"{code:<4} {text}" for code, text in EXIT_CODES.items()]
    helps = _help_texts()
    assert len(helps) >= len(COMMANDS) + 5
    for path, text in helps.items():
        lines = [ln.strip() for ln in text.rstrip().splitlines()]
        assert lines[-len(table):] == table, path
        assert lines[-len(table) - 1] == "Exit codes:", path
        examples = text[text.index("Examples:"):]
        assert re.search(rf"^\s+sec {re.escape(path)}\b", examples, re.M), path


def test_one_vocabulary_in_the_help() -> None:
    helps = _help_texts()
    for path, text in helps.items():
        assert not re.search(r"^\s+--json\b", text, re.M), path       # --format json
        assert not re.search(r"^\s+(-o, )?--out\b", text, re.M), path  # -o/--output
        assert "[table|" not in text and "|table]" not in text, path
        for m in re.finditer(r"^\s+-n, --(\S+)", text, re.M):         # -n only for counts
            assert m.group(1) == "count", path
        if re.search(r"^\s+-o, ", text, re.M):
            assert re.search(r"^\s+-o, --output\b", text, re.M), path
    assert re.search(r"^\s+--name TEXT", helps["query"], re.M) and "-n, --name" not in helps["query"]
    assert re.search(r"^\s+-n, --count", helps["demonstrate"], re.M)
    for path in ("show", "learn", "extract", "anchors", "simulate", "validate", "classify", "convert", "matrix"):
        assert re.search(r"^\s+--format \[text\|json", helps[path], re.M), path


def test_show_learn_extract_print_json(tmp_path: Path) -> None:
    doc = json.loads(sec("show", str(FUND / "hide.json"), "--format", "json", "--informative").stdout)
    assert doc["format"] == "sec" and doc["id"] == "hide" and doc["rows"]
    r = sec("learn", *sorted(str(p) for p in (DATA / "similarity").glob("put-noisy-*.sec")), "--label", "put-on-top",
            "-o", str(tmp_path / "m.json"), "--format", "json")
    assert r.returncode == 0, r.stderr
    rep = json.loads(r.stdout)
    assert rep["output"] == str(tmp_path / "m.json") and rep["observations"] >= 2 and rep["goal_category"] == "Construct"
    r = sec("extract", str(DATA / "mcap" / "contacts.mcap"), "-o", str(tmp_path / "c.json"), "--format", "json")
    recs = json.loads(r.stdout)
    assert r.returncode == 0 and len(recs) == 1 and recs[0]["key_events"] == len(json.loads(
        (tmp_path / "c.json").read_text())["events"])
    r = sec("extract", str(DATA / "mcap" / "contacts.mcap"), "-o", "-", "--format", "json")
    assert r.returncode == 64 and "[usage]" in r.stderr


def _complete(*words: str) -> list[str]:
    r = sec(env={"_SEC_COMPLETE": "bash_complete", "COMP_WORDS": " ".join(["sec", *words]),
                 "COMP_CWORD": str(len(words))})
    return [ln.split(",", 1)[1] for ln in r.stdout.splitlines()]


def test_completion_of_formats_and_query_names() -> None:
    assert _complete("convert", "a.json", "b", "--to", "") == ["json", "text", "graphml", "mcap", "turtle", "nt",
                                                              "json-ld", "rdfxml"]
    assert _complete("convert", "a.json", "b", "--from", "m") == ["maniac", "mcap"]
    assert _complete("extract", "x.mcap", "--to", "t") == ["text", "turtle"]
    names = _complete("query", "--name", "corpus-")
    assert names and all(n.startswith("corpus-") for n in names) and "corpus-goal-categories" in names
    assert _complete("query", "--format", "") == ["text", "json", "csv"]
