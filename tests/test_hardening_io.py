"""Issue 10, data safety and error lines: special files, '-', output = input, stale temporaries,
concurrent folder swaps, the umask, the option parser, the one error-line form and the exit codes."""

from __future__ import annotations

import json
import os
import re
import stat
import subprocess
import sys
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.core.atomic import atomic_file, atomic_folder, clean_stale
from sec_format.commands._common import EXIT_CODES
from sec_format.converters.registry import write
from sec_format.core.errors import UsageError, WriteError

from mcap_helpers import make_log_module

DATA = Path(__file__).parent / "data"
FUND = DATA / "fundamental"
#: the one documented form of an error line: FILE[:LINE][, place]: severity: message [code]
LINE = re.compile(r"^[^:\s][^\n]*?(:\d+(:\d+)?)?(, [^\n]+)?: (error|warning|note): .+ \[[a-z0-9-]+\]$")


def sec_run(*args: str, stdin: bytes | None = None, cwd: Path | None = None,
            **kw: object) -> "subprocess.CompletedProcess[bytes]":
    return subprocess.run([sys.executable, "-m", "sec_format.cli", *args], input=stdin, capture_output=True,
                          timeout=120, cwd=cwd, **kw)  # type: ignore[call-overload, no-any-return]


def error_lines(stderr: str) -> list[str]:
    """The problem lines of stderr (click's Usage/Try lines are help, not problems)."""
    return [ln for ln in stderr.splitlines() if ln.strip() and not ln.startswith(("Usage:", "Try '"))]


def assert_form(stderr: str) -> None:
    lines = error_lines(stderr)
    assert lines, "no error line"
    for ln in lines:
        assert LINE.match(ln), ln
        # only a problem with the command line itself names the bare command instead of a file
        assert not ln.startswith("sec: ") or ln.endswith("[usage]"), ln
        assert "Traceback" not in ln and "internal error" not in ln, ln


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


@pytest.fixture()
def hide(tmp_path: Path) -> Path:
    p = tmp_path / "hide.json"
    p.write_bytes((FUND / "hide.json").read_bytes())
    return p


# ------------------------------------------------------------------ 1. special files, symlinks, '-'
def test_writing_to_a_fifo_writes_through(tmp_path: Path, hide: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[bytes] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_bytes()))
    reader.start()
    res = sec_run("convert", str(hide), str(fifo), "--to", "json")
    reader.join(30)
    assert res.returncode == 0, res.stderr
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sf.loads(got[0]) == sf.load(hide)
    assert {p.name for p in tmp_path.iterdir()} == {"hide.json", "pipe"}


def test_a_device_and_a_link_to_it_are_written_through(tmp_path: Path, hide: Path) -> None:
    # a null device of our own in tmp_path, so that a regression replaces it and not /dev/null
    dev = tmp_path / "null"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        with open(dev, "wb") as fh:
            fh.write(b"x")
    except OSError:
        pytest.skip("cannot make or open a device node here (not root, or a nodev mount)")
    link = tmp_path / "null.json"
    link.symlink_to(dev)
    for target in (dev, link):
        res = sec_run("convert", str(hide), str(target), "--to", "json")
        assert res.returncode == 0, res.stderr
    assert link.is_symlink() and stat.S_ISCHR(os.lstat(dev).st_mode)
    assert {p.name for p in tmp_path.iterdir()} == {"hide.json", "null", "null.json"}


def test_a_symlink_is_followed_and_kept(tmp_path: Path, hide: Path) -> None:
    real = tmp_path / "real" / "out.sec"
    real.parent.mkdir()
    real.write_text("old")
    link = tmp_path / "out.sec"
    link.symlink_to(real)
    res = sec_run("convert", str(hide), str(link))
    assert res.returncode == 0, res.stderr
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert sf.load_text(real) == sf.load(hide)
    assert sorted(p.name for p in real.parent.iterdir()) == ["out.sec"]


def test_dev_stdout_appends_to_a_redirected_file(tmp_path: Path, hide: Path) -> None:
    log = tmp_path / "log.txt"
    log.write_text("before\n")
    with open(log, "a") as out:
        res = subprocess.run([sys.executable, "-m", "sec_format.cli", "convert", str(hide), "/dev/stdout", "--to", "json"],
                             stdout=out, stderr=subprocess.PIPE, timeout=120)
    assert res.returncode == 0, res.stderr
    text = log.read_text()
    assert text.startswith("before\n") and sf.loads(text[len("before\n"):]) == sf.load(hide)


def test_dash_is_stdout_and_stdin(tmp_path: Path, hide: Path) -> None:
    res = sec_run("convert", str(hide), "-")
    assert res.returncode == 0 and sf.loads(res.stdout) == sf.load(hide)
    text = sec_run("convert", str(hide), "-", "--to", "text").stdout
    for data in (hide.read_bytes(), text):  # JSON and the text table told apart by their first bytes
        res = sec_run("convert", "-", str(tmp_path / "back.json"), stdin=data)
        assert res.returncode == 0, res.stderr
        assert sf.load(tmp_path / "back.json").same_chain(sf.load(hide))
    res = sec_run("validate", "-", stdin=hide.read_bytes())
    assert res.returncode == 0 and b"-: valid" in res.stdout
    mcap = sec_run("convert", str(hide), "-", "--to", "mcap").stdout
    assert mcap.startswith(b"\x89MCAP")
    res = sec_run("show", "-", stdin=mcap)
    assert res.returncode == 0 and b"hide" in res.stdout.lower()
    res = sec_run("validate", "-", stdin=b'{"format": "sec", "nodes": [')
    assert res.returncode == 2
    assert_form(res.stderr.decode())
    assert res.stderr.decode().startswith("-:1:")


# ------------------------------------------------------------------ 2. an output that is an input
def test_an_output_that_is_an_input_is_refused_unless_forced(tmp_path: Path, hide: Path) -> None:
    before = hide.read_bytes()
    alias = tmp_path / "alias.json"
    alias.symlink_to(hide)
    hard = tmp_path / "hard.json"
    os.link(hide, hard)
    for args in (["convert", str(hide), str(hide)],
                 ["convert", "--to", "text", str(hide), str(tmp_path / "." / "hide.json")],
                 ["convert", str(hard), str(alias), "--to", "json"],
                 ["learn", str(hide), str(FUND / "break.json"), "-o", str(alias)],
                 ["learn", str(FUND / "break.json"), str(hard), "-o", str(hard)],
                 ["matrix", str(hide), str(FUND / "break.json"), "--csv", str(hide)]):
        res = sec_run(*args)
        assert res.returncode == 64, (args, res.stderr)
        assert b"give --force" in res.stderr and b"[output-is-input]" in res.stderr
        assert_form(res.stderr.decode())
        assert hide.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["alias.json", "hard.json", "hide.json"]
    res = sec_run("convert", "--to", "text", str(hide), str(hide), "--force")
    assert res.returncode == 0, res.stderr
    assert sf.load_text(hide).same_chain(sf.load(FUND / "hide.json"))


def test_a_split_folder_that_holds_the_input_is_refused(tmp_path: Path, hide: Path) -> None:
    sheets = tmp_path / "sheets"
    assert sec_run("convert", "--split", str(hide), str(sheets)).returncode == 0
    inside = sheets / "hide.json"
    inside.write_bytes(hide.read_bytes())
    res = sec_run("convert", "--split", str(inside), str(sheets))
    assert res.returncode == 64 and b"holds the input" in res.stderr
    assert inside.read_bytes() == hide.read_bytes()


def test_extract_refuses_to_overwrite_its_raw_log(tmp_path: Path) -> None:
    log = tmp_path / "raw.mcap"
    make_log_module().write_contact_log(log, frames=200, seed=1)
    before = log.read_bytes()
    res = sec_run("extract", str(log), "-o", str(log))
    assert res.returncode == 64 and b"give --force" in res.stderr
    assert log.read_bytes() == before
    res = sec_run("extract", "-", "-o", str(tmp_path / "out.json"), "-q", stdin=before)
    assert res.returncode == 0, res.stderr
    assert sf.load(tmp_path / "out.json").n_events > 1


# ------------------------------------------------------------------ 3. stale temporaries, concurrency, umask
KILLED_WRITER = """
import sys, time
from sec_format.core.atomic import atomic_file, atomic_folder
kind, target = sys.argv[1], sys.argv[2]
if kind == "file":
    with atomic_file(target) as fh:
        fh.write(b"x" * 100000); fh.flush(); print("ready", flush=True); time.sleep(60)
else:
    with atomic_folder(target) as d:
        (d / "a.graphml").write_text("partial"); print("ready", flush=True); time.sleep(60)
"""


@pytest.mark.parametrize("kind", ["file", "folder"])
def test_a_killed_write_is_cleaned_up_by_the_next_write(tmp_path: Path, hide: Path, kind: str) -> None:
    target = tmp_path / ("out.json" if kind == "file" else "sheets")
    proc = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, kind, str(target)], stdout=subprocess.PIPE)
    assert proc.stdout is not None and proc.stdout.readline().strip() == b"ready"
    # a live writer's temporary is left alone
    assert clean_stale(tmp_path, target.name) == []
    proc.kill()
    proc.wait()
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(f".{target.name}.")]
    assert len(leftovers) == 1
    args = ["convert", str(hide), str(target)] + (["--split"] if kind == "folder" else [])
    assert sec_run(*args).returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["hide.json", target.name])


def test_concurrent_folder_writers_all_succeed_and_leave_a_whole_folder(tmp_path: Path) -> None:
    secs = [sf.load(p) for p in sorted(FUND.glob("*.json"))]
    target = tmp_path / "sheets"

    def one(i: int) -> None:
        write(secs[i % len(secs)], target, "graphml", split=True)

    with ThreadPoolExecutor(8) as pool:
        list(pool.map(one, range(80)))  # raises if any writer failed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sheets"]
    got = sf.read(target)
    assert any(got == s for s in secs)


SPLIT_WRITER = """
import sys
import sec_format as sf
from pathlib import Path
from sec_format.converters.registry import write
secs = [sf.load(p) for p in sorted(Path(sys.argv[1]).glob("*.json"))]
for i in range(int(sys.argv[3])):
    write(secs[i % len(secs)], sys.argv[2], "graphml", split=True)
"""


def test_concurrent_folder_writer_processes(tmp_path: Path) -> None:
    target = tmp_path / "sheets"
    procs = [subprocess.Popen([sys.executable, "-c", SPLIT_WRITER, str(FUND), str(target), "15"],
                              stderr=subprocess.PIPE) for _ in range(6)]
    errors = [p.communicate(timeout=300)[1] for p in procs]
    assert [p.returncode for p in procs] == [0] * 6, errors
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sheets"]
    assert any(sf.read(target) == sf.load(p) for p in FUND.glob("*.json"))


def test_new_files_and_folders_honour_the_umask(tmp_path: Path, hide: Path) -> None:
    old = os.umask(0o027)
    try:
        sf.dump(sf.load(hide), tmp_path / "new.json")
        write(sf.load(hide), tmp_path / "new-sheets", "graphml", split=True)
        kept = tmp_path / "kept.json"
        kept.write_text("x")
        kept.chmod(0o604)
        sf.dump(sf.load(hide), kept)
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "new.json").stat().st_mode) == 0o640
    assert stat.S_IMODE((tmp_path / "new-sheets").stat().st_mode) == 0o750
    assert stat.S_IMODE(kept.stat().st_mode) == 0o604  # a replaced file keeps its mode


def test_a_write_that_fails_names_the_output_and_keeps_the_old_file(tmp_path: Path, hide: Path) -> None:
    import resource

    big = tmp_path / "big.json"
    sf.dump(sf.SEC.from_rows({(f"o{i}", f"o{i + 1}"): "NT" * 50 for i in range(300)}), big)
    out = tmp_path / "out.json"
    out.write_text("old contents")

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (4096, 4096))

    res = sec_run("convert", str(big), str(out), "--force", preexec_fn=limit)
    assert res.returncode == 73, res.stderr
    assert_form(res.stderr.decode())
    assert res.stderr.decode().startswith(f"{out}: error: cannot write: File too large")
    assert out.read_text() == "old contents"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["big.json", "hide.json", "out.json"]
    with pytest.raises(WriteError):
        with atomic_file(tmp_path):  # a folder in the way
            pass
    with pytest.raises(WriteError):
        with atomic_folder(hide):  # a file in the way
            pass


# ------------------------------------------------------------------ 7. one option parser
@pytest.mark.parametrize("target, option, says", [
    ("x.mcap", "nope=1", "has no option 'nope'; it accepts: compression (one of zstd, lz4, none), chunk_size"),
    ("x.mcap", "chunk_size=abc", "chunk_size='abc': expected an integer >= 1"),
    ("x.mcap", "compression=brotli", "compression='brotli': expected one of zstd, lz4, none"),
    ("x.json", "compression=zstd", "the json writer has no option 'compression'; it takes no options"),
    ("x.ttl", "base=http://x/", "the turtle writer has no option 'base'"),
    ("x.jsonld", "indent=2", "the json-ld writer has no option 'indent'"),
    ("x.graphml", "rotation_matrices=perhaps", "expected true or false"),
    ("x.mcap", "novalue", "'novalue' is not KEY=VALUE"),
])
def test_bad_writer_options_are_usage_errors_naming_the_option(tmp_path: Path, hide: Path, target: str,
                                                                option: str, says: str) -> None:
    res = sec_run("convert", "-O", option, str(hide), str(tmp_path / target))
    assert res.returncode == 64, res.stderr
    assert says in res.stderr.decode() and b"option -O" in res.stderr
    assert_form(res.stderr.decode())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["hide.json"]


def test_good_writer_options_and_the_python_api(tmp_path: Path, hide: Path) -> None:
    res = sec_run("convert", "-O", "compression=lz4", "-O", "chunk-size=4096", str(hide), str(tmp_path / "x.mcap"))
    assert res.returncode == 0, res.stderr
    assert sf.read(tmp_path / "x.mcap") == sf.load(hide)
    with pytest.raises(UsageError, match="has no option 'compression'"):
        sf.write(sf.load(hide), tmp_path / "y.json", compression="zstd")
    with pytest.raises(UsageError, match="expected one of auto, xml, dat"):
        sf.read(hide, "maniac", source="nowhere")


# ------------------------------------------------------------------ 8, 9. error lines and exit codes
def test_a_sheet_folder_mixing_marked_and_unmarked_sheets(tmp_path: Path, hide: Path) -> None:
    sheets = tmp_path / "sheets"
    assert sec_run("convert", "--split", str(hide), str(sheets)).returncode == 0
    second = sorted(sheets.iterdir())[1]
    second.write_text("\n".join(ln for ln in second.read_text().splitlines() if "g_sec_format" not in ln))
    for cmd in ("validate", "show"):
        res = sec_run(cmd, str(sheets))
        assert res.returncode == 2
        err = res.stderr.decode()
        assert_form(err)
        assert err.startswith(f"{second}: error: this sheet lacks the sec_format marker")


@pytest.mark.parametrize("args, code", [
    (["convert", "nowhere.json", "out.json"], 2),
    (["convert", "{fund}/hide.json", "out.weird"], 64),
    (["convert", "--to", "nope", "{fund}/hide.json", "out.json"], 64),
    (["convert", "{fund}/hide.json"], 64),
    (["convert", "{fund}/hide.json", "out.json", "--bogus"], 64),
    (["validate", "--format", "yaml", "{fund}/hide.json"], 64),
    (["--bogus"], 64),
    (["nosuchcommand"], 64),
    (["validate", "{bad}/bad-json__truncated.json"], 2),
    (["validate", "{bad}/row-length__ragged.json"], 1),
    (["show", "{data}"], 2),
    (["similarity", "{fund}/hide.json", "{fund}/break.json", "--weight", "3"], 64),
    (["query", "--name", "nope"], 2),
    (["query"], 64),
])
def test_every_error_line_has_the_one_form_and_a_documented_code(tmp_path: Path, args: list[str],
                                                                   code: int) -> None:
    args = [a.format(fund=FUND, bad=DATA / "bad", data=DATA) for a in args]
    res = sec_run(*args, cwd=tmp_path)
    assert res.returncode == code, res.stderr
    assert res.returncode in EXIT_CODES
    assert_form(res.stderr.decode())


def test_the_exit_codes_are_documented_in_help_and_readme() -> None:
    out = sec_run("--help").stdout.decode()
    readme = (Path(__file__).parent.parent / "README.md").read_text()
    for code in EXIT_CODES:
        assert re.search(rf"^\s+{code}\s+\S", out, re.M), code
        assert re.search(rf"^\| `?{code}`? \|", readme, re.M), code
    assert "## Exit codes" in readme and "## Error lines" in readme
    assert len(set(EXIT_CODES)) == len(EXIT_CODES) and 2 in EXIT_CODES and 64 in EXIT_CODES


def test_the_validate_json_report_still_parses(hide: Path) -> None:
    res = sec_run("validate", "--format", "json", str(hide))
    assert json.loads(res.stdout)[0]["valid"] is True
