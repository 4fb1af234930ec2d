"""Every message in the one form (``FILE[, place]: severity: message [code]``), control characters escaped.

File names, manifest paths, labels and class names carry an OSC sequence
(``ESC ] 0 ; title BEL``, which retitles a terminal) and must reach the terminal
escaped, on a pipe and on a pty.
"""

from __future__ import annotations

import os
import pty
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SEC = [sys.executable, "-m", "sec_format.cli"]
OSC = "\x1b]0;PWNED\x07"
#: one line of the documented form; the place before the severity holds no raw control character
FORM = re.compile(r"^(?P<where>[^\x00-\x1f]+?): (?P<severity>error|warning|note): (?P<message>.+) \[(?P<code>[\w-]+)\]$")


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SEC, *args], capture_output=True, text=True, cwd=cwd, stdin=subprocess.DEVNULL,
                          timeout=600, env={**os.environ, "NO_COLOR": "1"})


def on_pty(*args: str, cwd: Path) -> str:
    """What a terminal shows of the command's stdout and stderr."""
    leader, follower = pty.openpty()
    try:
        proc = subprocess.Popen([*SEC, *args], stdout=follower, stderr=follower, stdin=subprocess.DEVNULL, cwd=cwd)
        os.close(follower)
        out = b""
        while True:
            try:
                chunk = os.read(leader, 65536)
            except OSError:  # EIO: the command ended
                break
            if not chunk:
                break
            out += chunk
        proc.wait(timeout=600)
    finally:
        os.close(leader)
    return out.decode("utf-8", "replace")


def assert_no_raw_escapes(text: str) -> None:
    assert "\x1b]" not in text and "\x07" not in text, text


def assert_form(lines: list[str]) -> list[re.Match[str]]:
    matches = [FORM.match(line) for line in lines if line.strip()]
    assert lines and all(matches), lines
    return [m for m in matches if m is not None]


@pytest.fixture()
def hostile(tmp_path: Path, data_dir: Path) -> Path:
    """A truncated JSON document and a good one, both named with an OSC sequence."""
    shutil.copy(data_dir / "bad" / "bad-json__truncated.json", tmp_path / f"bad{OSC}.json")
    shutil.copy(data_dir / "fundamental" / "construct.json", tmp_path / f"good{OSC}.json")
    return tmp_path


def test_store_add_failure_lines(hostile: Path) -> None:
    """They were ``sec: F: F: message [code]``: no severity, the file twice, its name raw."""
    (hostile / f"m{OSC}.csv").write_text(f"path\nbad{OSC}.json\nmissing{OSC}.json\ngood{OSC}.json\n", encoding="utf-8")
    r = run("store", "add", "corpus.oxi", "--manifest", f"m{OSC}.csv", cwd=hostile)
    assert r.returncode == 2, r.stderr
    assert_no_raw_escapes(r.stderr)
    failures = [line for line in r.stderr.splitlines() if "added" not in line]
    matches = assert_form(failures)
    assert len(matches) == 2 and all(m["severity"] == "error" for m in matches)
    for m, name in zip(matches, ("bad", "missing")):
        assert m["where"].startswith(f"{name}\\x1b]0;PWNED\\x07.json")
        assert "PWNED" not in m["message"]  # the file is named once, in its place
    assert "added 1 documents" in r.stderr


@pytest.mark.parametrize("command", [
    ("classify",), ("convert", "--to", "turtle", "--output-dir", "out"), ("matrix",), ("validate", "--workers", "2"),
])
def test_batch_failure_lines_on_a_pty(hostile: Path, command: tuple[str, ...]) -> None:
    (hostile / "m.jsonl").write_text(
        f'{{"path": "bad{OSC}.json", "label": "l{OSC}"}}\n{{"path": "gone{OSC}.json", "label": "x"}}\n'
        f'{{"path": "good{OSC}.json", "label": "stirring{OSC}"}}\n'.replace("\x1b", "\\u001b").replace("\x07", "\\u0007"),
        encoding="utf-8")
    shown = on_pty(*command, "--manifest", "m.jsonl", cwd=hostile)
    assert_no_raw_escapes(shown)
    plain = re.sub(r"\x1b\[[0-9;]*m", "", shown)  # the colour of the severity, on a terminal
    errors = [line.rstrip("\r") for line in plain.splitlines() if ": error: " in line]
    assert len(assert_form(errors)) >= 2, shown


def test_evaluate_report_and_pictures(tmp_path: Path, data_dir: Path) -> None:
    """Class names (folder names) in the report are escaped; matplotlib's missing glyphs are warning lines."""
    small = data_dir / "maniac" / "small"
    for i, cls in enumerate(sorted(p.name for p in small.iterdir() if p.is_dir())[:3]):
        shutil.copytree(small / cls, tmp_path / "data" / f"{cls}{OSC}{'切' if i == 0 else ''}")
    r = run("evaluate", "data", "--folds", "2", "--repeats", "1", "--workers", "1", "-o", "ev", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert_no_raw_escapes(r.stdout + r.stderr)
    assert "\\x1b]0;PWNED\\x07" in r.stdout
    assert "UserWarning" not in r.stderr and "savefig" not in r.stderr
    matches = assert_form(r.stderr.splitlines())
    assert any(m["code"] == "drawing" and "Glyph" in m["message"] and m["where"].endswith(".png") for m in matches)


def test_anchors_skipped_observations_are_warnings(tmp_path: Path, data_dir: Path) -> None:
    r = run("anchors", str(data_dir / "fundamental" / "construct.json"), str(data_dir / "mcap" / "contacts.mcap"),
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    (m,) = assert_form(r.stderr.splitlines())
    assert m["where"].endswith("contacts.mcap") and m["severity"] == "warning" and m["code"] == "anchors-skipped"


def test_split_in_a_batch_names_what_made_the_batch(tmp_path: Path, data_dir: Path) -> None:
    (tmp_path / "sheets").mkdir()
    r = run("convert", str(data_dir / "fundamental" / "construct.json"), "sheets", "--split", "--results", "r.jsonl",
            cwd=tmp_path)
    assert r.returncode == 64
    (m,) = assert_form([line for line in r.stderr.splitlines() if ": error: " in line])
    assert "--results" in m["message"] and "--output-dir" not in m["message"]
