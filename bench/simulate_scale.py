"""A simulated run of 10^6 episodes on 100 Dask workers: where the time goes, which chunk size to use.

    python bench/simulate_scale.py --measure            # measure the per-task costs on a LocalCluster first
    python bench/simulate_scale.py --task-cost 0.0012 --item 0.0056 --read 0.02

The model (docs/scale.md): one scheduler handles tasks one at a time, costing
``task_cost`` seconds each (measured: no-op tasks through a LocalCluster with
many in flight, wall time per task); a worker runs a task of ``chunk`` episodes
in ``worker_cost + sum(read + item_i)``, the episode times ``item_i`` drawn
log-normally around ``item`` (sigma 0.5: episodes differ in length). The
simulation is event-driven: each worker asks for its next task as soon as it
is free, and waits while the scheduler is busy. It prints, per chunk size, the
makespan, the ideal (all compute spread evenly), the overhead share and the
scheduler's utilisation, and the smallest chunk that keeps the overhead under 5 %.
"""

from __future__ import annotations

import argparse
import heapq
import math
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def measure(tasks: int = 2000) -> tuple[float, float]:
    """(scheduler-bound cost per task with many in flight, round-trip latency of one task) on a LocalCluster."""
    from distributed import Client, LocalCluster

    from sec_format.scale import batch

    def noop(x: int) -> int:
        return x

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=40) as cluster, Client(cluster.scheduler_address) as client:
        client.submit(noop, 0).result()
        best = math.inf
        for _ in range(3):
            t = time.perf_counter()
            client.gather(client.map(noop, range(tasks), pure=False))
            best = min(best, (time.perf_counter() - t) / tasks)
        t = time.perf_counter()
        for i in range(100):
            client.submit(noop, i, pure=False).result()
        latency = (time.perf_counter() - t) / 100
        # and through sec_format.scale.batch.map (its window of in-flight chunks, chunk size 1)
        t = time.perf_counter()
        list(batch.map(noop, range(tasks // 4), scheduler="dask", address=cluster.scheduler_address, chunk_size=1))
        ours = (time.perf_counter() - t) / (tasks // 4)
    print(f"measured on a LocalCluster (2 workers): {best * 1e3:.2f} ms per task with {tasks} in flight, "
          f"{latency * 1e3:.2f} ms for one task alone, {ours * 1e3:.2f} ms per task through batch.map (chunk 1)")
    return best, latency


def chunk_sizes(episodes: int, chunk: int, taper: int = 0) -> list[int]:
    """The task sizes ``sec_format.scale.batch.map`` uses: ``chunk`` each, or tapered at the end over ``taper`` workers."""
    from sec_format.scale import batch

    return [len(c) for c in batch._chunks(range(episodes), chunk, taper)]


def simulate(episodes: int, workers: int, chunk: int, task_cost: float, worker_cost: float, item: float,
             read: float, seed: int = 0, taper: bool = False) -> tuple[float, float, float]:
    """(makespan, ideal, scheduler busy share) of one simulated run (``taper``: batch.map's tapered chunks)."""
    rng = random.Random(seed)
    sigma = 0.5
    mu = math.log(item) - sigma * sigma / 2  # mean of the log-normal = item
    sizes = chunk_sizes(episodes, chunk, workers if taper else 0)
    n_tasks = len(sizes)
    free = [(0.0, w) for w in range(workers)]  # (time the worker is free, worker)
    heapq.heapify(free)
    scheduler_free = 0.0
    busy = 0.0
    total_work = 0.0
    end = 0.0
    for size in sizes:
        t_free, w = heapq.heappop(free)
        start = max(t_free, scheduler_free)  # the scheduler hands out one task at a time
        scheduler_free = start + task_cost
        busy += task_cost
        work = sum(rng.lognormvariate(mu, sigma) for _ in range(size)) + size * read
        total_work += work
        done = scheduler_free + worker_cost + work
        end = max(end, done)
        heapq.heappush(free, (done, w))
    ideal = total_work / workers
    assert n_tasks == len(sizes)
    return end, ideal, busy / end


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--episodes", type=int, default=1_000_000)
    ap.add_argument("--workers", type=int, default=100)
    ap.add_argument("--task-cost", type=float, default=None, help="scheduler seconds per task (default: --measure)")
    ap.add_argument("--worker-cost", type=float, default=0.002, help="worker seconds per task (deserialise, report)")
    ap.add_argument("--item", type=float, default=0.0056, help="mean compute seconds per episode (extract + classify)")
    ap.add_argument("--read", type=float, default=0.0, help="seconds to fetch one episode from storage")
    ap.add_argument("--measure", action="store_true")
    ap.add_argument("--taper", action="store_true", help="also the tapered chunks of batch.map's automatic sizes")
    args = ap.parse_args(argv)
    task_cost = args.task_cost
    if args.measure or task_cost is None:
        task_cost, _ = measure()
    print(f"{args.episodes:,} episodes on {args.workers} workers; {args.item * 1e3:.1f} ms compute + "
          f"{args.read * 1e3:.1f} ms read per episode; {task_cost * 1e3:.2f} ms scheduler + "
          f"{args.worker_cost * 1e3:.1f} ms worker per task")
    print(f"{'chunk':>6} {'tasks':>9} {'makespan':>10} {'ideal':>9} {'overhead':>9} {'scheduler busy':>15}")
    best = None
    for chunk in (1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 4096, 10000):
        for taper in ((False, True) if args.taper else (False,)):
            if taper and chunk < 32:
                continue
            end, ideal, util = simulate(args.episodes, args.workers, chunk, task_cost, args.worker_cost, args.item,
                                        args.read, taper=taper)
            over = 1 - ideal / end
            if best is None and over < 0.05 and not taper:
                best = chunk
            tasks = len(chunk_sizes(args.episodes, chunk, args.workers if taper else 0))
            label = f"{chunk}{'t' if taper else ''}"
            print(f"{label:>6} {tasks:>9,} {end:>9.1f}s {ideal:>8.1f}s {over:>8.1%} {util:>14.0%}")
    print(f"smallest chunk with overhead < 5 %: {best}" + ("  (t: tapered at the end, as batch.map's automatic "
                                                          "sizes)" if args.taper else ""))


if __name__ == "__main__":
    main()
