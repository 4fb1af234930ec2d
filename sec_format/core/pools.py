"""What every process pool of the toolkit shares: workers that leave Ctrl-C to the parent.

Ctrl-C sends SIGINT to the whole process group, workers included. A worker
that took it would print its own traceback (``Process ForkPoolWorker-1:``)
before the parent's one line ``interrupted`` (exit 130). So each worker
ignores SIGINT, and the parent, on its KeyboardInterrupt, ends the workers
at once (:func:`process_pool` does so for a ``ProcessPoolExecutor``, which
would otherwise wait for every queued task; ``multiprocessing.Pool`` ends
its workers on leaving its ``with`` block).
"""

from __future__ import annotations

import contextlib
import signal
from typing import Any, Callable, Iterator

__all__ = ["worker_start", "pool", "process_pool"]


def worker_start(initializer: Callable[..., object] | None = None, *initargs: Any) -> None:
    """A pool worker's first step: ignore SIGINT (the parent handles it), then run ``initializer``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if initializer is not None:
        initializer(*initargs)


def pool(context: Any, workers: int, initializer: Callable[..., object] | None = None,
         initargs: tuple[Any, ...] = ()) -> Any:
    """``context.Pool(workers)`` whose workers ignore SIGINT (see the module)."""
    return context.Pool(workers, initializer=worker_start, initargs=(initializer, *initargs))


@contextlib.contextmanager
def process_pool(workers: int, initializer: Callable[..., object] | None = None,
                 initargs: tuple[Any, ...] = ()) -> Iterator[Any]:
    """A ``ProcessPoolExecutor`` whose workers ignore SIGINT and end at once when the block is left early.

    On an interrupt (or a consumer that stops reading) the queued tasks are
    cancelled and the workers terminated, instead of finishing all the work first.
    """
    from concurrent.futures import ProcessPoolExecutor

    executor = ProcessPoolExecutor(workers, initializer=worker_start, initargs=(initializer, *initargs))
    try:
        yield executor
    except BaseException:
        processes = list((getattr(executor, "_processes", None) or {}).values())
        executor.shutdown(wait=False, cancel_futures=True)
        for p in processes:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                p.terminate()
        for p in processes:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                p.join(5)
        raise
    executor.shutdown(wait=True)
