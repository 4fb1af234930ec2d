"""Batch throughput: extract + classify generated contact logs, one process against a pool and Dask.

    python bench/bench_batch.py                      # 10,000 logs, 5 rounds of 2,000, memory over all 10,000
    python bench/bench_batch.py --logs 2000 --per-round 400 --rounds 3

Each round runs the same inputs three ways: A one process (``sec_format.scale.batch.map``,
workers=1), B the local scheduler (a pool of 2 processes, started by ``batch.map``
inside the timing), C a Dask ``LocalCluster`` of 2 worker processes (started for
this side of this round, its workers warmed, outside the timing: its start-up is
printed separately). The order flips every round (A B C, C B A, ...), and no
cluster is up while A or B runs. It prints the per-round ratios A/B and A/C (min
and median), the CPU seconds of every process of each side, the start-up costs,
the per-task scheduler overhead (no-op tasks) and the peak RSS of each worker
after the first 1,000 inputs and at the end of a run over all the logs (flat
memory: the two agree).

Targets (issue 13): Dask >= 1.7x, local >= 1.8x one process. On a machine shared with other work
the wall-clock ratios depend on the CPU left over; the load average is printed per round, and the
CPU seconds give ``2 x CPU(one) / CPU(two)``: the ratio two free cores would give.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine_probe  # noqa: E402
from sec_format.scale import batch  # noqa: E402
from sec_format.scale.batch import Item  # noqa: E402


def extract_and_classify(item: Item) -> dict:
    """What a lab runs per episode: the SEC of the log, then its classification."""
    from sec_format.recognition.classification import classify
    from sec_format.converters.mcap_extract import extract

    sec = extract(item.path)
    result = classify(sec)
    return {"path": item.path, "goal_category": result.goal_category, "events": sec.n_events,
            "pid": os.getpid(), "rss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}


def noop(item: int) -> int:
    return item


def _timed(fn):  # type: ignore[no-untyped-def]
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def _cpu_children() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


class _Cluster:
    """A LocalCluster of 2 worker processes, started and warmed (imports, ontology) outside any timing."""

    def __init__(self, warm: Item) -> None:
        from distributed import Client, LocalCluster

        t = time.perf_counter()
        self.cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                    silence_logs=40)
        self.address = self.cluster.scheduler_address
        self.client = Client(self.address)
        self.started = time.perf_counter() - t
        t = time.perf_counter()
        self.warm = self.client.run(_warm, warm)  # per worker: CPU seconds of its first extract + classify
        self.warmed = time.perf_counter() - t

    def cpu(self) -> float:
        """CPU seconds of this process (the scheduler's threads) and of the workers."""
        return time.process_time() + sum(self.client.run(time.process_time).values())

    def close(self) -> None:
        self.client.close()
        self.cluster.close()


def _warm(item: Item) -> float:
    t = time.process_time()
    extract_and_classify(item)
    return time.process_time() - t


def _rss(outs: list, first: int) -> str:
    early: dict[int, int] = {}
    late: dict[int, int] = {}
    for k, rec in enumerate(outs):
        if k < first:
            early[rec["pid"]] = max(early.get(rec["pid"], 0), rec["rss_kb"])
        late[rec["pid"]] = max(late.get(rec["pid"], 0), rec["rss_kb"])
    return ", ".join(f"{early.get(pid, 0) / 1024:.0f} / {late[pid] / 1024:.0f} MiB" for pid in sorted(late))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--logs", type=int, default=10_000, help="logs to generate (default 10,000)")
    ap.add_argument("--per-round", type=int, default=2000, help="logs per timed round (default 2,000)")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--chunk-size", type=int, default=None, help="inputs per task (default: batch.map's)")
    ap.add_argument("--noop-tasks", type=int, default=1000)
    ap.add_argument("--dir", help="folder for the logs (kept; logs already there are reused)")
    ap.add_argument("--memory-inputs", type=int, default=None, help="inputs of the memory run (default: all logs)")
    args = ap.parse_args(argv)

    import make_log

    tmp = Path(args.dir) if args.dir else Path(tempfile.mkdtemp(prefix="sec-bench-batch-"))
    t0 = time.perf_counter()
    paths = []
    for i in range(args.logs):
        p = tmp / f"{i // 1000:02d}" / f"run{i:05d}.mcap"
        p.parent.mkdir(parents=True, exist_ok=True)
        if not p.exists():
            make_log.write_contact_log(p, frames=args.frames, seed=i, flicker=0.01 + 0.02 * (i % 3))
        paths.append(p)
    print(f"generated {args.logs} contact logs ({args.frames} frames each) in {time.perf_counter() - t0:.1f} s")
    items = [Item(str(p)) for p in paths]

    warm = _warm(items[0])  # the ontology, once in this process, before timing the one-process side
    print(f"start-up, this process: first extract + classify {warm:.2f} s CPU (imports, ontology); the pool's "
          "children are forked from it and inherit that")
    chunk = args.chunk_size

    def one(sub: list[Item]) -> tuple[float, float, list]:
        c0, t = time.process_time(), time.perf_counter()
        out = list(batch.map(extract_and_classify, sub))
        return time.perf_counter() - t, time.process_time() - c0, out

    def local(sub: list[Item]) -> tuple[float, float, list]:
        c0, k0, t = time.process_time(), _cpu_children(), time.perf_counter()
        out = list(batch.map(extract_and_classify, sub, workers=2, chunk_size=chunk))
        return time.perf_counter() - t, time.process_time() - c0 + _cpu_children() - k0, out

    starts: list[tuple[float, float, list[float]]] = []

    def dask(sub: list[Item]) -> tuple[float, float, list]:
        cl = _Cluster(items[0])
        try:
            starts.append((cl.started, cl.warmed, list(cl.warm.values())))
            c0, t = cl.cpu(), time.perf_counter()
            out = list(batch.map(extract_and_classify, sub, scheduler="dask", address=cl.address, chunk_size=chunk))
            wall = time.perf_counter() - t
            return wall, cl.cpu() - c0, out
        finally:
            cl.close()

    try:
        with open("/proc/sys/kernel/sched_autogroup_enabled") as fh:
            print(f"sched_autogroup_enabled: {fh.read().strip()} (1: CPU is shared fairly between sessions first)")
    except OSError:
        pass
    sides = {"one": one, "local": local, "dask": dask}
    probes: list[float] = []
    wall: dict[str, list[float]] = {k: [] for k in sides}
    cpu: dict[str, list[float]] = {k: [] for k in sides}
    for r in range(args.rounds):
        sub = items[(r * args.per_round) % len(items):][: args.per_round]
        got = {}
        load = os.getloadavg()[0]
        probe = [machine_probe()]
        for name in (list(sides) if r % 2 == 0 else list(sides)[::-1]):
            w, c, out = sides[name](sub)
            probe.append(machine_probe())
            wall[name].append(w)
            cpu[name].append(c)
            got[name] = [(o.value["goal_category"], o.value["events"]) if o.ok else o.error for o in out]
        same = got["one"] == got["local"] == got["dask"]
        probes.append(statistics.median(probe))
        print(f"round {r} (load {load:.1f}-{os.getloadavg()[0]:.1f}, machine probe {probes[-1]:.2f}x): logs/s one {len(sub) / wall['one'][-1]:6.1f}, "
              f"local x2 {len(sub) / wall['local'][-1]:6.1f} ({wall['one'][-1] / wall['local'][-1]:.2f}x), "
              f"dask x2 {len(sub) / wall['dask'][-1]:6.1f} ({wall['one'][-1] / wall['dask'][-1]:.2f}x); "
              f"CPU s per 1000 logs {cpu['one'][-1] / len(sub) * 1e3:.2f} / {cpu['local'][-1] / len(sub) * 1e3:.2f}"
              f" / {cpu['dask'][-1] / len(sub) * 1e3:.2f}; same results: {same}", flush=True)

    def summary(name: str, target: float) -> None:
        ratios = [a / b for a, b in zip(wall["one"], wall[name])]
        bound = [2 * a / b for a, b in zip(cpu["one"], cpu[name])]
        print(f"{name} x2 / one process, wall: min {min(ratios):.2f}x median {statistics.median(ratios):.2f}x "
              f"(target >= {target}x: {'met' if statistics.median(ratios) >= target else 'MISSED'}); "
              f"2 x CPU(one) / CPU({name}): min {min(bound):.2f}x median {statistics.median(bound):.2f}x")

    summary("local", 1.8)
    summary("dask", 1.7)
    print(f"machine probe (pure CPU work, two processes against one, no batch layer): min {min(probes):.2f}x "
          f"median {statistics.median(probes):.2f}x (taken between the sides: what the machine gave this session "
          "then; the load changes within a side)")
    print(f"dask start-up (outside the timing): cluster {statistics.median(s[0] for s in starts):.2f} s, "
          f"first extract + classify per worker {statistics.median(s[1] for s in starts):.2f} s wall, "
          f"{statistics.median(x for s in starts for x in s[2]):.2f} s CPU (imports, ontology), median of {len(starts)}")

    # flat memory: worker RSS after the first 1,000 inputs against the end of a run over all of them
    n = min(len(items), args.memory_inputs or len(items))
    first = min(1000, n // 10 or 1)
    out = [o.value for o in batch.map(extract_and_classify, items[:n], workers=2, chunk_size=chunk)]
    print(f"local: peak RSS per worker after {first} / {n} inputs: {_rss(out, first)}", flush=True)
    cl = _Cluster(items[0])
    try:
        out = [o.value for o in batch.map(extract_and_classify, items[:n], scheduler="dask", address=cl.address,
                                          chunk_size=chunk)]
        print(f"dask: peak RSS per worker after {first} / {n} inputs: {_rss(out, first)}", flush=True)
        # per-task scheduler overhead: no-op tasks of one item each
        k = args.noop_tasks
        for name, kw in (("local pool x2", {"workers": 2}), ("dask LocalCluster x2", {"scheduler": "dask",
                                                                                     "address": cl.address})):
            best = min(_timed(lambda: list(batch.map(noop, range(k), chunk_size=1, **kw)))[0] for _ in range(3))
            print(f"{name}: {k} no-op tasks in {best:.2f} s -> {best / k * 1e3:.2f} ms per task (wall, 2 workers)")
    finally:
        cl.close()
    best_one = min(_timed(lambda: list(batch.map(extract_and_classify, items[:200])))[0] for _ in range(2)) / 200
    print(f"extract + classify, one log, one process: {best_one * 1e3:.1f} ms (best of 2 x 200)")


if __name__ == "__main__":
    main()
