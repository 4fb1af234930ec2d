"""The ``sec`` command: validate, show, convert, demo; exit codes and error lines."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.cli import cli

DATA = Path(__file__).parent / "data"
FUND = DATA / "fundamental"


def run(*args: str) -> "subprocess.CompletedProcess[str]":
    return subprocess.run([sys.executable, "-m", "sec_format.cli", *args], capture_output=True, text=True,
                          timeout=120, cwd=Path(__file__).parent)


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def test_version_and_help() -> None:
    out = run("--version")
    assert out.returncode == 0 and out.stdout.strip() == f"sec {sf.__version__}"
    out = run("--help")
    assert out.returncode == 0
    for cmd in ("validate", "show", "convert", "demo"):
        assert cmd in out.stdout


def test_validate_valid_files(runner: CliRunner) -> None:
    files = [str(p) for p in sorted(FUND.glob("*.json"))]
    res = runner.invoke(cli, ["validate", *files])
    assert res.exit_code == 0, res.output
    assert res.output.count(": valid") == 6


def test_validate_invalid_and_unreadable_exit_codes(runner: CliRunner) -> None:
    res = runner.invoke(cli, ["validate", str(DATA / "bad" / "duplicate-pair__reversed-order.json")])
    assert res.exit_code == 1
    assert "duplicate-pair__reversed-order.json, row 1-H" in res.stderr and "[duplicate-pair]" in res.stderr
    res = runner.invoke(cli, ["validate", str(DATA / "bad" / "bad-json__truncated.json"),
                              str(FUND / "construct.json")])
    assert res.exit_code == 2 and "bad-json__truncated.json:1:56" in res.stderr
    res = runner.invoke(cli, ["validate", "no-such-file.json"])
    assert res.exit_code == 2 and "no-such-file.json" in res.stderr and "no such file" in res.stderr


def test_validate_json_report(runner: CliRunner) -> None:
    res = runner.invoke(cli, ["validate", "--format", "json", str(FUND / "take-down.json"),
                              str(DATA / "bad" / "row-length__ragged.json")])
    assert res.exit_code == 1
    report = json.loads(res.stdout)
    assert [r["valid"] for r in report] == [True, False]
    assert report[0]["warnings"][0]["code"] == "static-row"
    assert report[1]["errors"][0]["code"] == "row-length" and report[1]["errors"][0]["location"]["pair"] == ["1", "2"]


@pytest.mark.parametrize("path", sorted((DATA / "bad").iterdir()), ids=lambda p: p.name)
def test_every_bad_file_gives_a_clear_line_and_no_traceback(path: Path) -> None:
    out = run("validate", str(path))
    assert out.returncode in (1, 2)
    assert "Traceback" not in out.stderr
    assert path.name in out.stderr
    expected = path.stem.split("__")[0]
    assert f"[{expected}]" in out.stderr


def test_show_table_plain_and_coloured(runner: CliRunner) -> None:
    res = runner.invoke(cli, ["show", str(FUND / "construct.json")])
    assert res.exit_code == 0
    assert "1-2" in res.output and "N  N  T  T" in res.output and "\x1b[" not in res.output
    res = runner.invoke(cli, ["show", "--color", str(DATA / "text" / "destroy.sec")], color=True)
    assert "\x1b[" in res.output
    res = runner.invoke(cli, ["show", "--informative", str(FUND / "take-down.json")])
    assert "H-2" not in res.output  # the static row is dropped


def test_convert_json_text_round_trip(tmp_path: Path, runner: CliRunner) -> None:
    txt, back = tmp_path / "c.sec", tmp_path / "c.json"
    assert runner.invoke(cli, ["convert", str(FUND / "construct.json"), str(txt)]).exit_code == 0
    assert runner.invoke(cli, ["convert", str(txt), str(back)]).exit_code == 0
    assert back.read_bytes() == (FUND / "construct.json").read_bytes()
    out = tmp_path / "x.table"
    res = runner.invoke(cli, ["convert", "--to", "text", str(FUND / "hide.json"), str(out)])
    assert res.exit_code == 0 and sf.load_text(out) == sf.load(FUND / "hide.json")


def test_convert_failure_leaves_the_old_output(tmp_path: Path, runner: CliRunner) -> None:
    out = tmp_path / "out.json"
    out.write_text("old contents")
    res = runner.invoke(cli, ["convert", str(DATA / "bad" / "row-length__ragged.json"), str(out)])
    assert res.exit_code == 1 and out.read_text() == "old contents"
    bad_id = tmp_path / "s.json"
    sf.dump(sf.SEC.from_rows({("my hand", "cup"): "NTN"}), bad_id)
    res = runner.invoke(cli, ["convert", str(bad_id), str(tmp_path / "s.sec")])
    assert res.exit_code == 73 and "cannot be written" in res.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json", "s.json"]


def test_convert_warns_about_what_text_drops(tmp_path: Path, runner: CliRunner) -> None:
    src = tmp_path / "a.json"
    sf.dump(sf.SEC.from_rows({"hand,cup": "NTN"}, annotations=[sf.Annotation(1, node="hand", hand_shape="flat")]), src)
    res = runner.invoke(cli, ["convert", str(src), str(tmp_path / "a.sec")])
    assert res.exit_code == 0 and "leaves out 1 annotations" in res.stderr


def test_convert_unknown_format(tmp_path: Path, runner: CliRunner) -> None:
    res = runner.invoke(cli, ["convert", str(FUND / "hide.json"), str(tmp_path / "x.weird")])
    assert res.exit_code == 64 and "cannot tell the format" in res.stderr
    res = runner.invoke(cli, ["convert", "--to", "nope", str(FUND / "hide.json"), str(tmp_path / "x.json")])
    assert res.exit_code == 64 and "unknown format 'nope'" in res.stderr


def test_demo_writes_validates_and_shows(tmp_path: Path) -> None:
    out = run("demo", str(tmp_path / "demo"))
    assert out.returncode == 0, out.stderr
    files = sorted(p.name for p in (tmp_path / "demo").glob("*.json"))
    assert {"construct.json", "take-down.json"} <= set(files)
    for p in (tmp_path / "demo").glob("*.json"):
        sf.validate(json.loads(p.read_text()))
    assert "valid" in out.stdout and "Traceback" not in out.stderr
