"""Every shell command and Python block of README.md and docs/*.md runs, on a fresh checkout.

Convention (also in docs/README-conventions, see README "Development"):

* fenced blocks tagged ``sh``, ``bash``, ``console`` and ``python`` are run; ``text``,
  ``json`` and others are shown only. In ``console`` blocks the lines starting
  with ``$ `` are the commands, the rest is their output.
* an HTML comment on the line before a fence qualifies it:
  ``<!-- doc-test: skip (why) -->`` shows it without running it (illustrative),
  ``<!-- doc-test: needs shared -->`` runs it only with ``../shared`` beside the checkout,
  ``<!-- doc-test: needs java -->`` only with Java, ``<!-- doc-test: needs MODULE -->``
  only where that Python module (an extra) is installed.
* the two Quick start commands are CI's (``.ci/run``), not run here.

Each document runs in its own fresh copy of the tracked files, its blocks in
order (a later block may use a file an earlier one wrote), with ``sec`` of this
environment on the ``PATH`` and ``../shared`` linked beside the copy when present.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from conftest import SHARED

ROOT = Path(__file__).parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
RUN = {"sh", "bash", "shell", "console", "python", "py"}
FENCE = re.compile(r"^```([\w-]*)[^\n]*\n(.*?)^```", re.S | re.M)
MARK = re.compile(r"<!--\s*doc-test:\s*(.*?)\s*-->\s*$")


@dataclass
class Block:
    doc: str
    line: int
    lang: str
    code: str
    marks: list[str]

    @property
    def where(self) -> str:
        return f"{self.doc}:{self.line}"


def blocks(path: Path) -> list[Block]:
    text = path.read_text(encoding="utf-8")
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0] if "## Quick start" in text else ""
    out = []
    for m in FENCE.finditer(text):
        lang = m.group(1).lower()
        if lang not in RUN or (quick and m.group(0) in quick):
            continue
        before = text[:m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        mark = MARK.search(before)
        marks = [p.strip() for p in mark.group(1).split(";")] if mark else []
        out.append(Block(path.name, text.count("\n", 0, m.start()) + 1, lang, m.group(2), marks))
    return out


def commands(block: Block) -> list[str]:
    """The shell commands of a block, continuation lines joined."""
    lines = block.code.splitlines()
    if block.lang == "console":  # "$ " lines and their continuation lines; the rest is output
        kept: list[str] = []
        for ln in lines:
            if ln.startswith("$ "):
                kept.append(ln[2:])
            elif kept and kept[-1].rstrip().endswith("\\"):
                kept.append(ln)
        lines = kept
    joined: list[str] = []
    for ln in lines:
        if joined and joined[-1].endswith("\\"):
            joined[-1] = joined[-1][:-1] + " " + ln.strip()
        elif ln.strip() and not ln.lstrip().startswith("#"):
            joined.append(ln)
    return joined


def skip_reason(block: Block) -> str | None:
    for mark in block.marks:
        if mark.startswith("skip"):
            return "illustrative"
        if mark == "needs shared" and not SHARED.is_dir():
            return "../shared is not beside the repository"
        if mark == "needs java" and shutil.which("java") is None:
            return "no Java"
        if mark.startswith("needs ") and mark not in ("needs shared", "needs java"):
            module = mark.split(None, 1)[1]
            if importlib.util.find_spec(module) is None:
                return f"{module} is not installed"
    return None


def fresh_checkout(dest: Path) -> Path:
    """The tracked files of the repository (as a fresh clone has them), with ../shared beside them."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    repo = dest / "sec"
    for name in files.decode().split("\0"):
        if not name or not (ROOT / name).is_file():
            continue
        target = repo / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    if SHARED.is_dir():
        (dest / "shared").symlink_to(SHARED.resolve())
    return repo


def run_block(block: Block, repo: Path, env: dict[str, str]) -> None:
    if block.lang in ("python", "py"):
        res = subprocess.run([sys.executable, "-"], input=block.code, text=True, cwd=repo, env=env,
                             capture_output=True, timeout=600)
        assert res.returncode == 0, f"{block.where}: python block failed:\n{res.stderr[-3000:]}"
        return
    for cmd in commands(block):
        res = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", cmd], text=True, cwd=repo, env=env,
                             capture_output=True, timeout=600, stdin=subprocess.DEVNULL)
        assert res.returncode == 0, f"{block.where}: `{cmd}` exited {res.returncode}:\n{res.stderr[-3000:]}"


@pytest.mark.parametrize("doc", DOCS, ids=[d.name for d in DOCS])
def test_every_example_of_the_document_runs(doc: Path, tmp_path: Path) -> None:
    todo = blocks(doc)
    if not todo:
        pytest.skip("no runnable blocks")
    repo = fresh_checkout(tmp_path)
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
           "NO_COLOR": "1", "MPLBACKEND": "Agg"}
    env.pop("SEC_SHARED", None)
    ran = 0
    for block in todo:
        if skip_reason(block) is not None:
            continue
        run_block(block, repo, env)
        ran += 1
    if not ran:
        pytest.skip("every block needs what is missing here")


def test_the_convention_is_used_and_every_mark_is_known() -> None:
    known = re.compile(r"^(skip( \(.+\))?|needs [\w.]+)$")
    n = 0
    for doc in DOCS:
        for block in blocks(doc):
            n += 1
            for mark in block.marks:
                assert known.match(mark), f"{block.where}: unknown doc-test mark {mark!r}"
    assert n >= 10
