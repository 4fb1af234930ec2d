"""Timing helpers shared by the bench scripts (run as ``python bench/NAME.py``, so this is importable).

Every figure a bench script prints is a ratio against a baseline timed in the
same process, the sides taking turns (A B A B ...) over several rounds, and is
reported as the min and the median of the per-round ratios (issue 10, point 26):
on a shared machine a burst of load then slows both sides of one round alike,
instead of one side's whole measurement.
"""

from __future__ import annotations

import gc
import statistics
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping


def timings(fn: Callable[[], Any], repeat: int, number: int = 1) -> list[float]:
    """Wall time per call of ``fn`` in each of ``repeat`` rounds of ``number`` calls."""
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return out


def best(fn: Callable[[], Any], repeat: int = 5, number: int = 1) -> float:
    """Best time per call over the rounds (for a figure that has no baseline, such as a rate)."""
    return min(timings(fn, repeat, number))


def median(fn: Callable[[], Any], repeat: int = 5, number: int = 1) -> float:
    """Median time per call over the rounds (for a figure that has no baseline)."""
    return statistics.median(timings(fn, repeat, number))


def calibrate(fn: Callable[[], Any], min_time: float = 0.05) -> int:
    """Calls of ``fn`` per timing so that one timing lasts at least ``min_time`` seconds (one warm-up call)."""
    t0 = time.perf_counter()
    fn()
    one = time.perf_counter() - t0
    return max(1, int(min_time / one) + 1) if one < min_time else 1


#: the default clock: CPU time of this process, so that waiting for a core on a shared machine is not
#: counted against either side (what is timed in process is single-threaded); pass ``time.perf_counter``
#: for work done in child processes
CLOCK: Callable[[], float] = time.process_time


def alternate(sides: Mapping[str, Callable[[], Any]], rounds: int = 7, number: int | None = None,
              min_time: float = 0.05, clock: Callable[[], float] = CLOCK) -> dict[str, list[float]]:
    """Time per call of each side in each round, the sides taking turns within every round.

    ``number`` calls per timing (default: calibrated on the slowest side so a
    timing lasts ``min_time``); the order of the sides flips every round so that
    neither always runs first; the garbage collector runs before each timing
    and is off during it.
    """
    if number is None:
        number = min(calibrate(fn, min_time) for fn in sides.values())
    names = list(sides)
    out: dict[str, list[float]] = {k: [] for k in names}
    enabled = gc.isenabled()
    try:
        for r in range(rounds):
            for name in (names if r % 2 == 0 else names[::-1]):
                fn = sides[name]
                gc.collect()
                gc.disable()
                t0 = clock()
                for _ in range(number):
                    fn()
                out[name].append((clock() - t0) / number)
                if enabled:
                    gc.enable()
    finally:
        if enabled:
            gc.enable()
    return out


@dataclass(frozen=True)
class Ratio:
    """Per-round ratios ``ours / base`` of two alternately timed sides, with both sides' times."""

    ours: tuple[float, ...]
    base: tuple[float, ...]

    @property
    def ratios(self) -> list[float]:
        return [a / b for a, b in zip(self.ours, self.base)]

    @property
    def min(self) -> float:
        return min(self.ratios)

    @property
    def median(self) -> float:
        return statistics.median(self.ratios)

    @property
    def max(self) -> float:
        return max(self.ratios)

    def line(self, label: str, target: str = "", *, inverse: bool = False, ok: bool | None = None) -> str:
        """One printed line: median times of both sides, min and median ratio (``inverse``: ``base / ours``)."""
        if inverse:
            lo, mid = 1.0 / self.max, statistics.median(b / a for a, b in zip(self.ours, self.base))
            what = "base/ours"
        else:
            lo, mid = self.min, self.median
            what = "ours/base"
        tail = f"  ({target}{': ' + ('ok' if ok else 'MISSED') if ok is not None else ''})" if target else ""
        return (f"{label:<52} ours {statistics.median(self.ours) * 1e3:9.3f} ms  base "
                f"{statistics.median(self.base) * 1e3:9.3f} ms  {what} min {lo:5.2f}x median {mid:5.2f}x "
                f"over {len(self.ours)} rounds{tail}")


def ratio(ours: Callable[[], Any], base: Callable[[], Any], rounds: int = 7, number: int | None = None,
          min_time: float = 0.05, clock: Callable[[], float] = CLOCK) -> Ratio:
    """Time ``ours`` and ``base`` alternately over ``rounds`` rounds: the per-round ratios ``ours / base``."""
    t = alternate({"ours": ours, "base": base}, rounds, number, min_time, clock)
    return Ratio(tuple(t["ours"]), tuple(t["base"]))


def ratios(sides: Mapping[str, Callable[[], Any]], base: str, rounds: int = 7, number: int | None = None,
           min_time: float = 0.05, clock: Callable[[], float] = CLOCK) -> dict[str, Ratio]:
    """Several sides and one baseline, all taking turns: per side its per-round ratios against ``base``."""
    t = alternate(sides, rounds, number, min_time, clock)
    return {k: Ratio(tuple(v), tuple(t[base])) for k, v in t.items() if k != base}


def report(r: Ratio, label: str, target: float | None = None, *, higher_is_better: bool = False) -> bool:
    """Print ``r``'s line against a target ratio (``higher_is_better``: the target is base/ours >= target,
    e.g. "3x faster than networkx"; otherwise ours/base <= target); returns whether the median meets it."""
    if higher_is_better:
        mid = statistics.median(b / a for a, b in zip(r.ours, r.base))
        ok = None if target is None else mid >= target
        print(r.line(label, f"target >= {target}x" if target else "", inverse=True, ok=ok))
    else:
        ok = None if target is None else r.median <= target
        print(r.line(label, f"target <= {target}x" if target else "", ok=ok))
    return bool(ok) if ok is not None else True


def _spin(n: int = 3_000_000) -> int:
    x = 0
    for i in range(n):
        x += i
    return x


def machine_probe() -> float:
    """The parallelism the machine gives this session now: the same pure-CPU work (no batch layer, no
    I/O) in one process twice in a row against two processes at once. 2.0 on two free cores; on a
    shared machine with ``sched_autogroup`` on, a session gets one fair share whatever its process
    count, so with other sessions busy this falls to about 1 or below."""
    import multiprocessing as mp

    _spin()  # warm
    t = time.perf_counter()
    _spin()
    _spin()
    one = time.perf_counter() - t
    t = time.perf_counter()
    procs = [mp.Process(target=_spin) for _ in range(2)]
    for pr in procs:
        pr.start()
    for pr in procs:
        pr.join()
    return one / (time.perf_counter() - t)
