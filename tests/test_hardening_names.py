"""Issue 18.7, file names and output folders: a name that is not UTF-8 is shown one way everywhere
(``os.fsdecode``, each lone surrogate as ``\\udcNN``), a legal 255-byte output name can be written (the
temporary name fits NAME_MAX), and an output folder that cannot be made is exit 73, not 2."""

from __future__ import annotations

import csv
import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sec_format.core.atomic import _locked_temp, clean_stale
from sec_format.core.terminal import escape, json_text

from test_hardening_io import KILLED_WRITER, assert_form, sec_run

DATA = Path(__file__).parent / "data"
FUND = DATA / "fundamental"
SMALL = DATA / "maniac" / "small"
#: ``hide.json`` with its ``i`` replaced by the Latin-1 byte of ``é``: not UTF-8
RAW = b"h\xe9de.json"
#: how that name is shown everywhere
SHOWN = "h\\udce9de.json"


@pytest.fixture()
def odd(tmp_path: Path) -> Path:
    """A copy of hide.json under a name that is not UTF-8, and a plain b.json beside it."""
    (tmp_path / "b.json").write_bytes((FUND / "hide.json").read_bytes())
    path = Path(os.fsdecode(os.fsencode(tmp_path) + b"/" + RAW))
    path.write_bytes((FUND / "hide.json").read_bytes())
    return path


def utf8(data: bytes) -> str:
    """What a program printed, which must be UTF-8 (a raw 0xE9 byte is not)."""
    return data.decode("utf-8")


def test_escape_shows_a_lone_surrogate_and_decodes_paths() -> None:
    name = os.fsdecode(RAW)
    assert escape(name) == escape(RAW) == escape(Path(name)) == SHOWN
    assert json_text({"path": name}) == '{"path": "' + SHOWN + '"}'
    assert json.loads(json_text(name)) == name  # a JSON reader gets the very name back


def test_a_non_utf8_name_is_shown_the_same_in_text_json_csv_and_error_lines(odd: Path) -> None:
    cwd = odd.parent
    r = sec_run("validate", odd.name, cwd=cwd)
    assert r.returncode == 0, r.stderr
    assert utf8(r.stdout) == f"{SHOWN}: valid\n"
    r = sec_run("validate", "--format", "json", odd.name, cwd=cwd)
    assert json.loads(utf8(r.stdout))[0]["path"] == odd.name
    assert SHOWN in utf8(r.stdout)
    r = sec_run("classify", odd.name, cwd=cwd)
    assert r.returncode == 0 and utf8(r.stdout).startswith(f"{SHOWN}: Hide"), r.stderr
    # the matrix as CSV: once 'can't encode' (exit 2); now the name as shown everywhere
    r = sec_run("matrix", "--csv", "m.csv", odd.name, "b.json", cwd=cwd)
    assert r.returncode == 0, r.stderr
    rows = list(csv.reader(io.StringIO(utf8((cwd / "m.csv").read_bytes()))))
    assert rows[0] == ["file", "label", SHOWN, "b.json"] and rows[1][0] == SHOWN
    r = sec_run("matrix", "--format", "json", odd.name, "b.json", cwd=cwd)
    assert json.loads(utf8(r.stdout))["files"] == [odd.name, "b.json"]
    # an error line names it the same way
    bad = Path(os.fsdecode(os.fsencode(cwd) + b"/bad\xe9.json"))
    bad.write_bytes(b"{")
    r = sec_run("validate", bad.name, cwd=cwd)
    assert r.returncode == 2
    assert_form(utf8(r.stderr))
    assert utf8(r.stderr).startswith("bad\\udce9.json:1:2: error: ")
    assert utf8(r.stdout) == "bad\\udce9.json: unreadable\n"


@pytest.mark.parametrize("results", ["-", "r.jsonl", "r.parquet"])
def test_batch_records_hold_a_non_utf8_name_and_resume_finds_it(odd: Path, results: str) -> None:
    if results.endswith(".parquet"):
        pytest.importorskip("pyarrow")
    cwd = odd.parent
    args = ["classify", "--scheduler", "local", odd.name, "b.json"] + ([] if results == "-" else
                                                                      ["--results", results])
    r = sec_run(*args, cwd=cwd)
    assert r.returncode == 0, r.stderr
    if results == "-":
        paths = [json.loads(line)["path"] for line in utf8(r.stdout).splitlines()]
        assert paths == [odd.name, "b.json"] and SHOWN in utf8(r.stdout)
        return
    r = sec_run(*args, "--resume", cwd=cwd)
    assert r.returncode == 0 and "2 skipped" in utf8(r.stderr), r.stderr
    if results.endswith(".jsonl"):
        lines = utf8((cwd / results).read_bytes()).splitlines()
        assert [json.loads(line)["path"] for line in lines] == [odd.name, "b.json"]


LONG = "a" * 250 + ".json"  # 255 bytes: the longest legal name
LONG_UTF8 = "é" * 125 + ".json"  # 255 bytes too, 130 characters


@pytest.mark.parametrize("name", [LONG, LONG_UTF8])
def test_a_255_byte_output_name_is_written_and_rewritten(tmp_path: Path, name: str) -> None:
    assert len(os.fsencode(name)) == 255
    for _ in range(2):  # a new file, then one replaced
        r = sec_run("convert", str(FUND / "hide.json"), str(tmp_path / name))
        assert r.returncode == 0, r.stderr
    assert (tmp_path / name).read_bytes().startswith(b"{")
    assert sorted(os.listdir(tmp_path)) == [name]  # no temporary left
    folder = name[:-5] + "-d"
    r = sec_run("convert", "--split", str(FUND / "hide.json"), str(tmp_path / folder))
    assert r.returncode == 0, r.stderr
    assert sorted(os.listdir(tmp_path)) == sorted([name, folder])


def test_the_temporaries_of_a_long_name_fit_and_are_cleaned_after_a_killed_writer(tmp_path: Path) -> None:
    target = tmp_path / LONG
    fd, tmp, lock = _locked_temp(tmp_path, LONG, folder=False)
    os.close(fd)
    assert len(os.fsencode(os.path.basename(tmp))) <= 255
    assert clean_stale(tmp_path, LONG) == []  # its writer (this process) still holds the lock
    os.close(lock)
    assert clean_stale(tmp_path, LONG) == [os.path.basename(tmp)]
    # a writer killed mid-write: the next write of the same long name removes its temporary
    proc = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, "file", str(target)], stdout=subprocess.PIPE)
    assert proc.stdout is not None and proc.stdout.readline().strip() == b"ready"
    proc.kill()
    proc.wait()
    assert len(os.listdir(tmp_path)) == 1
    assert sec_run("convert", str(FUND / "hide.json"), str(target)).returncode == 0
    assert os.listdir(tmp_path) == [LONG]


@pytest.mark.parametrize("command", ["demo", "evaluate"])
def test_an_output_folder_that_cannot_be_made_is_exit_73(tmp_path: Path, command: str) -> None:
    blocker = tmp_path / "file.json"  # root may write anywhere, but not a folder under a file
    blocker.write_bytes(b"{}")
    out = blocker / "sub"
    if command == "demo":
        r = sec_run("demo", "--no-pictures", str(out))
    else:
        r = sec_run("evaluate", str(SMALL), "--folds", "3", "--repeats", "1", "--workers", "1", "-o", str(out))
    assert r.returncode == 73, r.stderr
    assert_form(utf8(r.stderr))
    assert utf8(r.stderr).startswith(f"{out}: error: cannot write: ") and "[cannot-write]" in utf8(r.stderr)
    assert blocker.read_bytes() == b"{}"
