"""Run one function in a forked child, in bounded memory and time.

Native libraries (Oxigraph's query engine, RocksDB) cannot be interrupted from
Python: a query whose evaluation grows exponentially, or a damaged store that
makes its reader abort or allocate gigabytes, would hold the process. The child
runs under ``RLIMIT_AS``; the parent waits at most ``timeout`` seconds and kills
it then. The value (or the expected exception) comes back pickled. Callers turn
the outcome into their own error naming what they read.
"""

from __future__ import annotations

import os
import pickle
import select
import signal
import time
from dataclasses import dataclass
from typing import Any, Callable

__all__ = ["ChildOutcome", "can_fork", "run_in_child"]


@dataclass(frozen=True)
class ChildOutcome:
    """How the child ended: ``kind`` is ``ok`` (``value`` holds the result), ``raise`` (``value`` holds an
    expected exception), ``memory`` (MemoryError), ``error`` (another exception: ``value`` is its one-line
    text), ``timeout`` (killed after ``timeout`` seconds), ``signal`` (``value`` is the signal's name) or
    ``exit`` (no answer; ``value`` is the exit status)."""

    kind: str
    value: Any = None


def can_fork() -> bool:
    """Whether functions can run in a child here (not on Windows)."""
    return hasattr(os, "fork")


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}"


def run_in_child(fn: Callable[..., Any], *args: Any, expected: tuple[type[BaseException], ...] = (),
                 memory: int | None = None, timeout: float | None = None) -> ChildOutcome:
    """``fn(*args)`` in a forked child with its address space limited to ``memory`` bytes (never above the
    hard limit) and at most ``timeout`` seconds; exceptions of the ``expected`` types come back as they are.
    A KeyboardInterrupt in the child is one here."""
    import resource

    hard = resource.getrlimit(resource.RLIMIT_AS)[1]
    limit = memory
    if limit is not None and hard != resource.RLIM_INFINITY:  # under a hard limit the child gets no more
        limit = min(limit, hard)
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: no return from here
        code = 0
        try:
            os.close(r)
            if limit is not None:
                resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
            try:
                payload: tuple[str, Any] = ("ok", fn(*args))
            except expected as exc:
                payload = ("raise", exc)
            except MemoryError:
                payload = ("memory", "")
            except KeyboardInterrupt:
                os._exit(130)
            except BaseException as exc:  # the native library's errors: RuntimeError, OSError
                payload = ("error", _one_line(exc))
            data = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
            with os.fdopen(w, "wb") as fh:
                fh.write(data)
        except BaseException:
            code = 70
        finally:
            os._exit(code)
    os.close(w)
    chunks: list[bytes] = []
    deadline = None if timeout is None else time.monotonic() + timeout
    reaped = timed_out = False
    status = 0
    try:
        while True:
            wait = None if deadline is None else max(0.0, deadline - time.monotonic())
            ready, _, _ = select.select([r], [], [], wait)
            if not ready:
                timed_out = True
                break
            block = os.read(r, 1 << 20)
            if not block:
                break
            chunks.append(block)
        if not timed_out:
            _, status = os.waitpid(pid, 0)
            reaped = True
    finally:
        os.close(r)
        if not reaped:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
    if timed_out:
        return ChildOutcome("timeout", timeout)
    if os.WIFSIGNALED(status):
        return ChildOutcome("signal", signal.Signals(os.WTERMSIG(status)).name)
    if os.WEXITSTATUS(status) == 130:
        raise KeyboardInterrupt
    try:
        kind, value = pickle.loads(b"".join(chunks))
    except Exception:
        return ChildOutcome("exit", os.WEXITSTATUS(status))
    return ChildOutcome(kind, value)
