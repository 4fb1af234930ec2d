"""Corpus store: bulk-load SECs into Oxigraph, run the named corpus queries, and the same on Fuseki.

    python bench/bench_store.py                       # 10,000 SECs (2.2 x 10^7 triples), 300 of them on Fuseki
    python bench/bench_store.py --secs 2000 --fuseki 200 --rounds 5
    python bench/bench_store.py --keep /tmp/corpus.oxi     # keep the store, then time the queries again:
    python bench/bench_store.py --queries-only /tmp/corpus.oxi --rounds 3

The corpus: windows of ``--window`` key events of the 80 MANIAC training
recordings (``../shared``), each with its own id and file, so that documents
are real recordings of about 2,200 triples each (three quarters of them cells). Prints

* the load into a new on-disk Oxigraph store: end to end (reading, converting
  on 2 workers, loading) and the time the bulk loader was busy, in triples/s (target >= 100,000);
* each named corpus query on that store: min and median over ``--rounds`` (target < 1 s);
* Fuseki (in memory, loopback) against Oxigraph on the same ``--fuseki`` documents,
  alternating the two per round: the per-round ratios, min and median, and whether
  the answers agree.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import machine_probe  # noqa: E402
from sec_format.scale import store as S  # noqa: E402
from sec_format.scale.batch import Item  # noqa: E402

SHARED = Path(os.environ.get("SEC_SHARED", Path(__file__).resolve().parent.parent.parent / "shared"))


def corpus(folder: Path, n: int, window: int) -> list[Item]:
    """``n`` SEC files cut from the MANIAC recordings, labelled with their recording's manipulation."""
    from sec_format.converters.registry import read
    from sec_format.core.document import dump

    training = SHARED / "data" / "maniac" / "training"
    recordings = sorted(p for p in training.glob("*/*") if p.is_dir())
    if not recordings:
        sys.exit(f"no MANIAC recordings under {training}")
    secs = [read(p) for p in recordings]
    items = []
    for i in range(n):
        sec = secs[i % len(secs)]
        start = (i // len(secs) * 3) % max(1, sec.n_events - window)
        part = sec[start:start + window].replace(id=f"{sec.id}-{i:05d}", _check=False)
        path = folder / f"{i // 1000:02d}" / f"{part.id}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        dump(part, path)
        items.append(Item(str(path), sec.label))
    return items


def _time(fn):  # type: ignore[no-untyped-def]
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def _canon(rows: list[dict]) -> list[str]:
    return sorted(json.dumps(r, sort_keys=True, default=str) for r in rows)


def time_queries(store: str, rounds: int) -> dict[str, str]:
    """Time each named corpus query on ``store``: min and median over ``rounds``."""
    queries = S.named_corpus_queries()
    for name, text in queries.items():
        times = []
        for _ in range(rounds):
            dt, rows = _time(lambda: S.query_store(store, text))
            times.append(dt)
        print(f"  {name:<24} {len(rows):>7} rows  min {min(times):.3f} s  median {statistics.median(times):.3f} s"
              f"  (target < 1 s)", flush=True)
    return queries


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--secs", type=int, default=10_000)
    ap.add_argument("--window", type=int, default=8, help="key events per SEC (default 8)")
    ap.add_argument("--fuseki", type=int, default=300, help="SECs loaded into Fuseki for the comparison")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2, help="processes converting the documents")
    ap.add_argument("--load-threads", type=int, default=S.LOAD_THREADS, help="bulk loads at once (sec store add --load-threads)")
    ap.add_argument("--optimize", action="store_true",
                    help="then compact the store (sec store add --optimize) and time the queries again")
    ap.add_argument("--keep", metavar="DIR", help="build the Oxigraph store in DIR (new) and keep it, to time queries on it later")
    ap.add_argument("--queries-only", metavar="STORE", help="only time the named corpus queries on an existing STORE")
    args = ap.parse_args(argv)
    if args.queries_only:
        time_queries(args.queries_only, args.rounds)
        return

    tmp = Path(tempfile.mkdtemp(prefix="sec-bench-store-"))
    store = str(Path(args.keep) if args.keep else tmp / "corpus.oxi")
    if args.keep and Path(args.keep).exists():
        sys.exit(f"{args.keep}: exists; --keep builds a new store")
    try:
        t, items = _time(lambda: corpus(tmp / "secs", args.secs, args.window))
        print(f"wrote {len(items)} SEC files ({args.window} key events of a MANIAC recording each) in {t:.1f} s")
        before = machine_probe()
        report = S.add(store, items, workers=args.workers, load_threads=args.load_threads)
        after = machine_probe()
        print(f"machine probe (pure CPU work, two processes against one; 2.0 on two free cores): "
              f"{before:.2f}x before the load, {after:.2f}x after it")
        print(f"oxigraph: {report.documents} documents, {report.triples:,} triples; end to end {report.seconds:.1f} s "
              f"= {report.triples / report.seconds:,.0f} triples/s; bulk loader busy {report.load_seconds:.1f} s = "
              f"{report.triples / report.load_seconds:,.0f} triples/s  (target >= 100,000)")
        info = S.info(store)
        print(f"store: {info['triples']:,} triples, {info['bytes_on_disk'] / 2**20:.0f} MiB on disk")
        print(f"load average {os.getloadavg()[0]:.1f} after the load")
        print("right after the load:")
        queries = time_queries(store, args.rounds)
        if args.optimize:  # what sec store add --optimize does after the load
            import pyoxigraph as ox

            t, _ = _time(lambda: ox.Store(store).optimize())
            print(f"optimize: {t:.1f} s; load and optimize {report.seconds + t:.1f} s = "
                  f"{report.triples / (report.seconds + t):,.0f} triples/s; "
                  f"{S.info(store)['bytes_on_disk'] / 2**20:.0f} MiB on disk; after it:")
            time_queries(store, args.rounds)

        if not args.fuseki:
            return
        try:
            import _fuseki
        except ImportError:
            return
        sub = items[: args.fuseki]
        small = str(tmp / "small.oxi")
        S.add(small, sub, workers=args.workers)
        try:
            with _fuseki.fuseki() as url:
                rep = S.add_to_endpoint(url, sub, workers=args.workers)
                print(f"fuseki: {rep.documents} documents, {rep.triples:,} triples through the Graph Store protocol "
                      f"in {rep.seconds:.1f} s = {rep.triples / rep.seconds:,.0f} triples/s")
                for name, text in queries.items():
                    ratios, agree, ta, tb = [], True, [], []
                    for _ in range(args.rounds):
                        a, ra = _time(lambda: S.query_store(small, text))
                        b, rb = _time(lambda: S.query_endpoint(url, text))
                        ratios.append(b / a)
                        ta.append(a)
                        tb.append(b)
                        agree = agree and _canon(ra) == _canon(rb)
                    print(f"  {name:<24} fuseki / oxigraph on {len(sub)} SECs: min {min(ratios):.2f}x "
                          f"median {statistics.median(ratios):.2f}x (median fuseki {statistics.median(tb):.3f} s, "
                          f"oxigraph {statistics.median(ta):.3f} s); same answers: {agree}")
        except _fuseki.Unavailable as exc:
            print(f"fuseki: skipped ({exc})")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
