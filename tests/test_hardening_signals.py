"""Issue 18.8, interrupts and pipes: Ctrl-C prints one line (exit 130) and nothing from the pool workers,
and a reader that goes away (``| head``) ends every command the same way: silently, 141 (or 0)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sec_format.commands._common import EXIT_BROKEN_PIPE

DATA = Path(__file__).parent / "data"
SMALL = DATA / "maniac" / "small"
TRAINING = Path(__file__).parent.parent.parent / "shared" / "data" / "maniac" / "training"
RECORDINGS = sorted(str(p) for p in SMALL.glob("*/*"))


def _children(pid: int) -> list[int]:
    """The child processes of ``pid`` (Linux /proc)."""
    out: list[int] = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            pass
    return out


def interrupted(*args: str, workers: int = 2) -> tuple["subprocess.Popen[bytes]", bytes, float]:
    """Run ``sec ARGS`` in its own process group, press Ctrl-C (SIGINT to the group) once its pool is up."""
    proc = subprocess.Popen([sys.executable, "-m", "sec_format.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)
    deadline = time.monotonic() + 60
    while len(_children(proc.pid)) < workers:
        assert proc.poll() is None, "ended before its workers started"
        assert time.monotonic() < deadline, "no pool workers"
        time.sleep(0.02)
    time.sleep(0.3)  # the workers are computing
    assert proc.poll() is None, "ended before the interrupt"
    sent = time.monotonic()
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    return proc, err, time.monotonic() - sent


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_ctrl_c_during_evaluate_prints_one_line_and_nothing_from_the_workers(tmp_path: Path) -> None:
    proc, err, _ = interrupted("evaluate", str(SMALL), "--workers", "2", "--folds", "3", "--repeats", "50",
                               "-o", str(tmp_path / "out"))
    assert proc.returncode == 130
    assert err.decode() == "sec: error: interrupted [interrupted]\n"  # once: 'Process ForkPoolWorker-1:' too


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")
def test_ctrl_c_during_a_similarity_matrix_on_workers() -> None:
    proc, err, _ = interrupted("matrix", "--workers", "2", *(RECORDINGS * 40))
    assert proc.returncode == 130
    assert err.decode() == "sec: error: interrupted [interrupted]\n"


@pytest.mark.skipif(not TRAINING.is_dir() or not Path("/proc/self/task").is_dir(),
                    reason="needs the MANIAC recordings in ../shared and Linux /proc")
def test_ctrl_c_during_a_local_batch_stops_at_once_without_worker_output() -> None:
    inputs = sorted(str(p) for p in TRAINING.glob("*/*"))
    proc, err, took = interrupted("classify", "--scheduler", "local", "--workers", "2", "--chunk-size", "1",
                                  *inputs)
    assert proc.returncode == 130
    assert err.decode() == "sec: error: interrupted [interrupted]\n"
    assert took < 20  # the queued inputs are dropped, not all classified first


@pytest.mark.parametrize("args", [["query", "--list"], ["show", str(DATA / "fundamental" / "hide.json")],
                                  ["matrix", *RECORDINGS], ["validate", "-q", *RECORDINGS, *RECORDINGS],
                                  ["classify", "--scheduler", "local", *RECORDINGS]],
                         ids=["query-list", "show", "matrix", "validate", "batch"])
def test_a_reader_that_went_away_ends_every_command_silently_with_141(args: list[str]) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "sec_format.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    assert proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # `| head -0`: the reader is gone before the first line
    err = proc.stderr.read()
    proc.wait(timeout=120)
    assert proc.returncode == EXIT_BROKEN_PIPE == 141, err  # was 1 for query --list and matrix
    assert b"Error" not in err and b"Traceback" not in err and b"Exception" not in err, err

