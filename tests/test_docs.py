"""Every shell command and Python block of README.md and docs/*.md runs, on a fresh checkout.

Convention (also in README "Development"):

* Every code block, fenced or indented, says what it is. A fence says it with its tag:
  ``sh``, ``bash``, ``console`` and ``python`` blocks are run; ``text``, ``json``, ``xml``
  and other tags are shown only. In ``console`` blocks the lines starting with ``$ `` are
  the commands, the rest is their output, which the command must print (spacing aside,
  ``...`` for any text). An indented block, or a fence without a tag,
  says it with a mark (below), e.g. ``<!-- doc-test: sh -->`` or ``<!-- doc-test: text -->``.
* An HTML comment on the line before a block qualifies it (marks separated by ``;``):
  ``skip (why)`` shows it without running it (illustrative; the reason is required),
  ``needs shared`` runs it only with ``../shared`` beside the checkout,
  ``needs java`` only with Java, ``needs MODULE`` only where that Python module (an
  extra) is installed, ``exit N`` expects every command of the block to exit ``N``
  (default 0), and a language name (``sh``, ``console``, ``python``, ``text``...) tags an
  indented block or a bare fence.
* Nothing is left out silently: a block without a language, a shown block that holds
  commands (``$ `` lines, ``sec ...``, ``import sec_format``) and a console block without
  a command fail :func:`test_every_block_runs_or_says_why_not`.
* Following the docs leaves nothing untracked in the clone: every file an example writes
  is under a folder ``.gitignore`` names (``sec-demo/``).

Each document runs in its own fresh copy of the tracked files (a git repository, so that
``git status`` tells what the examples left), its blocks in order as in one terminal (a
later block may use a file an earlier one wrote; a ``cd`` holds until the next), with ``sec`` of this environment on the ``PATH`` and
``../shared`` linked beside the copy when present.
"""

from __future__ import annotations

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from conftest import SHARED

ROOT = Path(__file__).parent.parent
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SHELL = {"sh", "bash", "shell", "console"}
PYTHON = {"python", "py"}
RUN = SHELL | PYTHON
SHOWN = {"text", "json", "xml", "turtle", "sparql", "csv", "toml", "yaml", "diff"}
MARK = re.compile(r"^\s*<!--\s*doc-test:\s*(.*?)\s*-->\s*$")
KNOWN_MARK = re.compile(r"^(skip \(.+\)|needs [\w.]+|exit \d+)$")
FENCE_OPEN = re.compile(r"^( *)(`{3,}|~{3,})\s*([\w-]*)[^`]*$")
LIST_ITEM = re.compile(r"^( *)([-*+]|\d+[.)])( +)\S")
#: what a command or a Python program looks like, to catch one in a block that is only shown
LOOKS_RUNNABLE = re.compile(r"^(\$ |(sec|python3?|pip|cp|mkdir|cat|for|cd) |import sec_format|from sec_format)", re.M)
#: the longest one command or Python block may take (seconds); a slower example is marked skip instead
TIMEOUT = 300


@dataclass
class Block:
    doc: str
    line: int
    lang: str
    code: str
    marks: list[str] = field(default_factory=list)
    indented: bool = False

    @property
    def where(self) -> str:
        return f"{self.doc}:{self.line}"

    def marked(self, prefix: str) -> list[str]:
        return [m for m in self.marks if m == prefix or m.startswith(prefix + " ")]

    @property
    def expected_exit(self) -> int:
        codes = self.marked("exit")
        return int(codes[-1].split()[1]) if codes else 0


def _marks(line: str) -> list[str]:
    """The marks of a ``<!-- doc-test: ... -->`` line, split at the ``;`` outside parentheses (a reason may hold one)."""
    mark = MARK.match(line)
    if not mark:
        return []
    parts, depth, cur = [], 0, ""
    for ch in mark.group(1):
        depth += (ch == "(") - (ch == ")")
        if ch == ";" and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    return [p.strip() for p in [*parts, cur] if p.strip()]


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def parse(text: str, name: str) -> list[Block]:
    """The code blocks of a Markdown document, fenced and indented (CommonMark's rules, as far as
    these documents use them): an indented block starts after a blank line (or a mark), outside
    list items or 4 columns past a list item's text, and never interrupts a paragraph."""
    lines = text.split("\n")
    out: list[Block] = []
    list_col: int | None = None  # the text column of the open list item
    i = 0
    prev_blank = True
    while i < len(lines):
        line = lines[i]
        marks = _marks(lines[i - 1]) if i else []
        fence = FENCE_OPEN.match(line)
        if fence and _indent(line) < (list_col or 0) + 4:
            if list_col is not None and _indent(line) < list_col:
                list_col = None  # the list has ended
            pad, ticks, lang = len(fence.group(1)), fence.group(2), fence.group(3).lower()
            body: list[str] = []
            j = i + 1
            while j < len(lines) and not re.match(rf"^ *{ticks[0]}{{{len(ticks)},}}\s*$", lines[j]):
                body.append(lines[j][min(pad, _indent(lines[j])):])
                j += 1
            tagged = [m for m in marks if m in RUN or m in SHOWN]
            out.append(Block(name, i + 1, lang or (tagged[-1] if tagged else ""), "\n".join(body) + "\n", marks))
            i, prev_blank = j + 1, False
            continue
        if not line.strip():
            prev_blank = True
            i += 1
            continue
        item = LIST_ITEM.match(line)
        base = list_col or 0
        if list_col is not None and _indent(line) < list_col and prev_blank and not item:
            list_col, base = None, 0  # the list has ended
        if (prev_blank or marks) and _indent(line) >= base + 4:
            body = []
            j = i
            while j < len(lines) and (not lines[j].strip() or _indent(lines[j]) >= base + 4):
                body.append(lines[j][base + 4:])
                j += 1
            while body and not body[-1].strip():
                body.pop()
            tagged = [m for m in marks if m in RUN or m in SHOWN]
            out.append(Block(name, i + 1, tagged[-1] if tagged else "", "\n".join(body) + "\n", marks, indented=True))
            i, prev_blank = j, True
            continue
        if item:
            list_col = len(item.group(1)) + len(item.group(2)) + len(item.group(3))
        prev_blank = False
        i += 1
    return out


def blocks(path: Path) -> list[Block]:
    return parse(path.read_text(encoding="utf-8"), path.name)


def problems(block: Block) -> list[str]:
    """What keeps a block from being either run or explicitly left out with a reason."""
    found = [f"{block.where}: unknown doc-test mark {m!r} (skip (why), needs X, exit N, a language)"
             for m in block.marks if not KNOWN_MARK.match(m) and m not in RUN | SHOWN and m != "skip"]
    found += [f"{block.where}: skip needs a reason, `skip (why)`" for m in block.marks if m == "skip"]
    kind = "an indented block" if block.indented else "a fence without a tag"
    if not block.lang:
        found.append(f"{block.where}: {kind} that says nothing of what it is; tag it "
                     f"(`<!-- doc-test: sh -->`, `python`, `text`...) so that it is run or shown on purpose")
    elif block.lang not in RUN and not block.marked("skip") and LOOKS_RUNNABLE.search(block.code):
        found.append(f"{block.where}: a `{block.lang}` block holds commands or Python, which would never run; "
                     f"tag it sh/console/python or mark it `skip (why)`")
    elif block.lang == "console" and not commands(block):
        found.append(f"{block.where}: a console block without a `$ ` command")
    return found


def commands(block: Block) -> list[str]:
    """The shell commands of a block, continuation lines joined."""
    return [cmd for cmd, _ in console_steps(block)]


def console_steps(block: Block) -> list[tuple[str, list[str]]]:
    """Each command of a shell block with the output lines a console block shows after it."""
    lines = block.code.splitlines()
    steps: list[tuple[str, list[str]]] = []
    cont = False
    for ln in lines:
        if block.lang == "console" and not cont and not ln.startswith("$ "):
            if steps and ln.strip():
                steps[-1][1].append(ln)
            continue
        text = ln[2:] if block.lang == "console" and not cont else ln
        if cont:
            steps[-1] = (steps[-1][0][:-1] + " " + text.strip(), steps[-1][1])
        elif text.strip() and not text.lstrip().startswith("#"):
            steps.append((text, []))
        else:
            continue
        cont = steps[-1][0].rstrip().endswith("\\")
    return steps


def skip_reason(block: Block) -> str | None:
    if block.marked("skip"):
        return "illustrative"
    for mark in block.marked("needs"):
        need = mark.split(None, 1)[1]
        if need == "shared" and not SHARED.is_dir():
            return "../shared is not beside the repository"
        if need == "java" and shutil.which("java") is None:
            return "no Java"
        if need not in ("shared", "java") and importlib.util.find_spec(need) is None:
            return f"{need} is not installed"
    return None


def fresh_checkout(dest: Path) -> Path:
    """The tracked files of the repository (as a fresh clone has them, a git repository with them
    staged), with ../shared beside them."""
    files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
    repo = dest / "sec"
    for name in files.decode().split("\0"):
        if not name or not (ROOT / name).is_file():
            continue
        target = repo / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(ROOT / name, target)
    subprocess.run(["git", "init", "-q"], cwd=repo, check=True)
    subprocess.run(["git", "add", "-A"], cwd=repo, check=True)
    if SHARED.is_dir():
        (dest / "shared").symlink_to(SHARED.resolve())
    return repo


def untracked(repo: Path) -> list[str]:
    """Files of the copy that are neither tracked nor ignored: what `git status` would show a user."""
    res = subprocess.run(["git", "ls-files", "--others", "--exclude-standard"], cwd=repo, capture_output=True,
                         text=True, check=True)
    return res.stdout.split()


def _detail(res: subprocess.CompletedProcess[str]) -> str:
    return f"stdout:\n{res.stdout[-1500:]}\nstderr:\n{res.stderr[-3000:]}"


class Session:
    """A reader's terminal in the copy: the current directory carries over from command to command
    (``cd sec-demo`` in one block holds for the next ones, Python blocks included), as in a shell."""

    def __init__(self, repo: Path, env: dict[str, str]) -> None:
        self.cwd = repo
        self.cwd_file = repo.parent / ".doc-test-cwd"
        self.env = {**env, "SEC_DOC_TEST_CWD": str(self.cwd_file)}

    def shell(self, cmd: str) -> subprocess.CompletedProcess[str]:
        script = f"trap 'pwd > \"$SEC_DOC_TEST_CWD\"' EXIT\n{cmd}"
        res = subprocess.run(["bash", "-e", "-o", "pipefail", "-c", script], text=True, cwd=self.cwd, env=self.env,
                             capture_output=True, timeout=TIMEOUT, stdin=subprocess.DEVNULL)
        if self.cwd_file.is_file():
            self.cwd = Path(self.cwd_file.read_text(encoding="utf-8").strip())
        return res

    def python(self, code: str) -> subprocess.CompletedProcess[str]:
        return subprocess.run([sys.executable, "-"], input=code, text=True, cwd=self.cwd, env=self.env,
                              capture_output=True, timeout=TIMEOUT)


def run_block(block: Block, session: Session) -> None:
    """Run a block and check its exit codes (``exit N``, default 0) and, in a console block, the
    output it shows."""
    want = block.expected_exit
    if block.lang in PYTHON:
        res = session.python(block.code)
        assert res.returncode == want, f"{block.where}: python block exited {res.returncode}, not {want}:\n{_detail(res)}"
        return
    for cmd, shown in console_steps(block):
        res = session.shell(cmd)
        assert res.returncode == want, f"{block.where}: `{cmd}` exited {res.returncode}, not {want}:\n{_detail(res)}"
        for line in shown:
            assert printed(line, res.stdout + res.stderr), \
                f"{block.where}: `{cmd}` did not print the line the document shows:\n{line}\n{_detail(res)}"


def printed(shown: str, output: str) -> bool:
    """Whether a line a console block shows after a command is in what the command printed (stdout and
    stderr), spacing aside; ``...`` in it stands for any text."""
    pattern = re.escape(" ".join(shown.split())).replace(re.escape("..."), ".*")
    return re.search(pattern, " ".join(output.split())) is not None


def doc_env() -> dict[str, str]:
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}",
           "NO_COLOR": "1", "MPLBACKEND": "Agg"}
    env.pop("SEC_SHARED", None)
    return env


@pytest.mark.parametrize("doc", DOCS, ids=[d.name for d in DOCS])
def test_every_example_of_the_document_runs(doc: Path, tmp_path: Path) -> None:
    todo = [b for b in blocks(doc) if b.lang in RUN]
    if not todo:
        pytest.skip("no runnable blocks")
    repo = fresh_checkout(tmp_path)
    session = Session(repo, doc_env())
    ran = 0
    for block in todo:
        if skip_reason(block) is not None:
            continue
        run_block(block, session)
        ran += 1
    left = untracked(repo)
    assert not left, (f"{doc.name}: its examples leave {len(left)} untracked file(s) in the clone "
                      f"(write them under sec-demo/): {left[:10]}")
    if not ran:
        pytest.skip("every block is illustrative (skip) or needs what is missing here")


def test_every_block_runs_or_says_why_not() -> None:
    found = [p for doc in DOCS for block in blocks(doc) for p in problems(block)]
    assert not found, "\n".join(found)
    runnable = [b for doc in DOCS for b in blocks(doc) if b.lang in RUN]
    assert len(runnable) >= 30


SAMPLE = """\
# Sample

Text.

    sec validate x.json

<!-- doc-test: sh; exit 1 -->
    sec validate bad.json

- a list item

    continued text of the item, not code

      sec show x.json

```
sec show y.json
```

```text
$ sec show z.json
```

```console
output only
```

<!-- doc-test: skip -->
```sh
sec demo
```
"""


def test_the_parser_finds_indented_blocks_and_the_check_names_what_would_be_left_out() -> None:
    found = parse(SAMPLE, "sample.md")
    assert [(b.line, b.lang, b.indented) for b in found] == [
        (5, "", True), (8, "sh", True), (14, "", True), (16, "", False), (20, "text", False),
        (24, "console", False), (29, "sh", False)]
    assert found[1].expected_exit == 1 and commands(found[1]) == ["sec validate bad.json"]
    assert found[2].code == "sec show x.json\n"
    reported = [p for b in found for p in problems(b)]
    assert [p.split(":", 2)[1] for p in reported] == ["5", "14", "16", "20", "24", "29"], reported
    assert "reason" in reported[-1]


def test_marks_split_outside_the_reason() -> None:
    assert _marks("<!-- doc-test: skip (slow; the tests run it); needs shared -->") == [
        "skip (slow; the tests run it)", "needs shared"]
    assert _marks("<!-- doc-test: sh;exit 2 -->") == ["sh", "exit 2"] and _marks("text") == []


def test_console_steps_join_continuations_and_keep_the_output() -> None:
    block = Block("x.md", 1, "console", "$ sec a \\\n    --b\nout 1\n$ sec c\nout 2\n")
    assert console_steps(block) == [("sec a  --b", ["out 1"]), ("sec c", ["out 2"])]
    said = "run.mcap: 3000 frames -> 5 key events, 4 nodes, 4 rows; wrote run.json\n"
    assert printed("run.mcap: 3000 frames -> 5 key events, 4 nodes, 4 rows; wrote run.json", said)
    assert printed("run.mcap: ... frames -> 5 key events,  4 nodes, ...", said)
    assert not printed("run.mcap: 3000 frames -> 5 key events, 4 nodes, 6 rows; wrote run.json", said)
