"""Batch throughput: extract + classify generated contact logs, one process against a pool and Dask.

    python bench/bench_batch.py                      # 10,000 logs generated, rounds over --per-round of them
    python bench/bench_batch.py --logs 2000 --per-round 400 --rounds 3

Each round runs the same inputs three ways, alternating (A B C A B C ...):
A one process (``sec_format.batch.map``, workers=1), B the local scheduler
(a pool of 2 processes), C a Dask ``LocalCluster`` of 2 worker processes
(started once, outside the timing). It prints the per-round ratios A/B and
A/C (min and median), the per-task scheduler overhead (no-op tasks through
each scheduler) and the peak RSS of each worker after the first tenth and at
the end of the largest run (flat memory: the two agree).

Targets (issue 13): Dask >= 1.7x, local >= 1.8x one process. On a machine shared with other work
the wall-clock ratios depend on the CPU left over; the bench also prints the CPU seconds each side
spends (all processes: client, pool children, Dask workers) and ``2 x CPU(one) / CPU(two)``: the
ratio two free cores would give.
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

from sec_format import batch  # noqa: E402
from sec_format.batch import Item  # noqa: E402


def extract_and_classify(item: Item) -> dict:
    """What a lab runs per episode: the SEC of the log, then its classification."""
    from sec_format.classification import classify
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


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--logs", type=int, default=10_000, help="logs to generate (default 10,000)")
    ap.add_argument("--per-round", type=int, default=600, help="logs per timed round (default 600)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--chunk-size", type=int, default=None)
    ap.add_argument("--noop-tasks", type=int, default=2000)
    ap.add_argument("--dir", help="folder for the logs (kept; logs already there are reused)")
    ap.add_argument("--memory-inputs", type=int, default=None, help="inputs of the memory run (default 3 rounds' worth)")
    args = ap.parse_args(argv)

    import make_log
    from distributed import Client, LocalCluster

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

    from sec_format.classification import classify
    from sec_format.converters.mcap_extract import extract

    classify(extract(str(paths[0])))  # warm the ontology in this process before timing the one-process side

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=40) as cluster:
        address = cluster.scheduler_address
        with Client(address) as c:
            c.run(lambda: classify(extract(str(paths[0]))))  # warm the workers likewise
        ratios_local, ratios_dask, cpu_local, cpu_dask = [], [], [], []
        client = Client(address)

        def children_cpu() -> float:
            ru = resource.getrusage(resource.RUSAGE_CHILDREN)
            return ru.ru_utime + ru.ru_stime

        def workers_cpu() -> float:
            return sum(client.run(time.process_time).values())

        for r in range(args.rounds):
            sub = items[(r * args.per_round) % len(items):][: args.per_round]
            c0 = time.process_time()
            a, ra = _timed(lambda: list(batch.map(extract_and_classify, sub)))
            ca = time.process_time() - c0
            c0, k0 = time.process_time(), children_cpu()
            b, rb = _timed(lambda: list(batch.map(extract_and_classify, sub, workers=2, chunk_size=args.chunk_size)))
            cb = time.process_time() - c0 + children_cpu() - k0
            c0, w0 = time.process_time(), workers_cpu()
            d, rd = _timed(lambda: list(batch.map(extract_and_classify, sub, scheduler="dask", address=address,
                                                  chunk_size=args.chunk_size)))
            cd = time.process_time() - c0 + workers_cpu() - w0
            same = ([o.value["goal_category"] for o in ra] == [o.value["goal_category"] for o in rb]
                    == [o.value["goal_category"] for o in rd])
            ratios_local.append(a / b)
            ratios_dask.append(a / d)
            cpu_local.append(2 * ca / cb)
            cpu_dask.append(2 * ca / cd)
            print(f"round {r}: one process {len(sub) / a:6.1f} logs/s, local x2 {len(sub) / b:6.1f} logs/s "
                  f"({a / b:.2f}x), dask x2 {len(sub) / d:6.1f} logs/s ({a / d:.2f}x); CPU s per 1000 logs: "
                  f"{ca / len(sub) * 1e3:.2f} / {cb / len(sub) * 1e3:.2f} / {cd / len(sub) * 1e3:.2f}; same results: {same}")
        client.close()
        print(f"local scheduler / one process: min {min(ratios_local):.2f}x median {statistics.median(ratios_local):.2f}x"
              f"  (target >= 1.8x); CPU bound on 2 free cores: median {statistics.median(cpu_local):.2f}x")
        print(f"dask LocalCluster / one process: min {min(ratios_dask):.2f}x median {statistics.median(ratios_dask):.2f}x"
              f"  (target >= 1.7x); CPU bound on 2 free cores: median {statistics.median(cpu_dask):.2f}x")
        print(f"machine load average while measuring: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")

        # flat memory: worker RSS after the first tenth of a long run against its end
        n = min(len(items), args.memory_inputs or args.per_round * 3)
        for name, kw in (("local", {"workers": 2}), ("dask", {"scheduler": "dask", "address": address})):
            outs = [o.value for o in batch.map(extract_and_classify, items[:n], chunk_size=args.chunk_size, **kw)]
            early = {}
            for rec in outs[: n // 10]:
                early[rec["pid"]] = max(early.get(rec["pid"], 0), rec["rss_kb"])
            late = {}
            for rec in outs:
                late[rec["pid"]] = max(late.get(rec["pid"], 0), rec["rss_kb"])
            print(f"{name}: peak RSS per worker after {n // 10} / {n} inputs: " + ", ".join(
                f"{early.get(pid, 0) / 1024:.0f} / {late[pid] / 1024:.0f} MiB" for pid in sorted(late)))

        # per-task scheduler overhead: no-op tasks of one item each
        k = args.noop_tasks
        for name, kw in (("local pool x2", {"workers": 2}), ("dask LocalCluster x2", {"scheduler": "dask", "address": address})):
            best = min(_timed(lambda: list(batch.map(noop, range(k), chunk_size=1, **kw)))[0] for _ in range(3))
            print(f"{name}: {k} no-op tasks in {best:.2f} s -> {best / k * 1e3:.2f} ms per task (wall, 2 workers)")
        one = min(_timed(lambda: list(batch.map(extract_and_classify, items[:50])))[0] for _ in range(2)) / 50
        print(f"extract + classify, one log, one process: {one * 1e3:.1f} ms")


if __name__ == "__main__":
    main()
