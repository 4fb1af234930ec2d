"""MCAP bench: extraction and writing rates against the bare ``mcap`` library, and memory vs log size.

Measured in one run, on logs made by ``make_log.py`` (a hand putting a block
on another, with contact flicker):

* extraction: ``extract()`` on a log of N contact messages, against a bare
  ``make_reader(f).iter_messages(log_time_order=False)`` loop over the same
  file (target: ratio >= 0.5); for information also the walk ``extract``
  is built on, ``mcap.stream_reader.StreamReader(f, emit_chunks=False,
  validate_crcs=True).records`` without any decoding, and our
  :class:`RecordReader` over it (offsets, truncation and attachment checks);
* memory: peak RSS of a fresh process extracting a log of N/10 and of N
  messages, and the tracemalloc peak of each (target: no growth with N);
* writing: ``LogWriter.contact()`` (encodes each frame to JSON and writes it)
  against the bare ``mcap`` ``Writer.add_message`` given the same bytes
  already encoded (target: ratio >= 0.5); and ``write_mcap`` of a SEC.

    python bench/bench_mcap.py                # N = 1,000,000
    python bench/bench_mcap.py --frames 200000 --dir /tmp/mcapbench
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from typing import Iterable
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import make_log  # noqa: E402
from _common import Ratio, alternate, report  # noqa: E402

from sec_format.converters import mcap_messages as mm  # noqa: E402
from sec_format.converters.mcap_extract import extract  # noqa: E402
from sec_format.converters.mcap_streams import LogWriter  # noqa: E402


def bare_read(path: Path) -> int:
    from mcap.reader import make_reader

    n = 0
    with open(path, "rb") as f:
        for _ in make_reader(f).iter_messages(log_time_order=False):
            n += 1
    return n


def stream_read(path: Path) -> int:
    """The library's front-to-back walk with CRC validation, as ``extract`` reads the file (no decoding)."""
    from mcap.records import Message
    from mcap.stream_reader import StreamReader

    n = 0
    with open(path, "rb") as f:
        for record in StreamReader(f, skip_magic=False, emit_chunks=False, validate_crcs=True).records:
            if type(record) is Message:
                n += 1
    return n


def records_read(path: Path) -> int:
    """Our checked walk (``RecordReader``, on top of ``StreamReader``), without decoding the messages."""
    from mcap.records import Message

    from sec_format.converters.mcap_records import RecordReader

    return sum(1 for r in RecordReader(path) if type(r) is Message)


def best_of(fn, repeat: int) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def best_of_rounds(fns: list, repeat: int) -> tuple[list[tuple[float, object]], dict[str, list[float]]]:
    """Best time and result of each function over ``repeat`` alternating rounds (``_common.alternate``),
    and every round's times (for the per-round ratios)."""
    outs: dict[str, object] = {}

    def keep(i: int, fn: object) -> object:
        return lambda: outs.__setitem__(str(i), fn())  # type: ignore[operator]

    times = alternate({str(i): keep(i, fn) for i, fn in enumerate(fns)}, rounds=repeat, number=1,
                      clock=time.perf_counter)
    return [(min(times[str(i)]), outs[str(i)]) for i in range(len(fns))], times


_CHILD = """
import sys, tracemalloc
def hwm():
    # VmHWM: this process's peak RSS; unlike ru_maxrss it is not inherited from the forking parent
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")
sys.path.insert(0, sys.argv[3])
if sys.argv[2] == "extract":
    from sec_format.converters.mcap_extract import extract as run
else:
    from bench_mcap import bare_read as run
base = hwm()
out = run(sys.argv[1])
rss = hwm()
tracemalloc.start()
run(sys.argv[1])
peak = tracemalloc.get_traced_memory()[1]
print(rss, base, peak / 2**20)
"""


def child_peak(path: Path, what: str = "extract") -> tuple[float, float, float]:
    """(peak RSS MiB, RSS after imports MiB, tracemalloc peak MiB) of reading ``path`` in a fresh process."""
    out = subprocess.run([sys.executable, "-c", _CHILD, str(path), what, str(HERE)], capture_output=True, text=True,
                         check=True, cwd=HERE.parent)
    rss, base, peak = out.stdout.split()
    return float(rss), float(base), float(peak)


def frames(n: int, seed: int = 0) -> list[tuple[int, list[str], list[list[str]]]]:
    """The frames of a contact log, for the writing bench (flicker included)."""
    import random

    rng = random.Random(seed)
    present = list(make_log.ENTITIES)
    out = []
    states: dict[tuple, list[list[str]]] = {}
    for k in range(n):
        f = k / max(n - 1, 1)
        touching = set(make_log.true_contacts(f))
        if rng.random() < 0.01:
            touching ^= {("hand", "block2")}
        key = tuple(sorted(touching))
        out.append((1_700_000_000 * 10**9 + k * 10_000_000, present,
                    states.setdefault(key, [list(p) for p in key])))
    return out


def bench_write(n: int, workdir: Path) -> dict[str, float]:
    from mcap.writer import Writer

    data = frames(n)
    encoded = [json.dumps({"timestamp": mm.ns_stamp(t), "present": p, "touching": tc},
                          separators=(",", ":")).encode() for t, p, tc in data]

    def ours() -> None:
        with LogWriter(workdir / "w_ours.mcap") as log:
            ch = log.channel("/contacts", mm.CONTACT_FRAME)
            for t, p, tc in data:
                log.contact(ch, t, p, tc)

    def bare_writer(name: str, bodies: Iterable[tuple[int, bytes]]) -> None:
        """The bare mcap Writer on one contact channel, fed (log time, message bytes)."""
        with open(workdir / name, "wb") as f:
            w = Writer(f)
            w.start()
            sid = w.register_schema(mm.CONTACT_FRAME, "jsonschema", mm.schema_bytes(mm.CONTACT_FRAME))
            ch = w.register_channel("/contacts", "json", sid)
            for t, body in bodies:
                w.add_message(ch, t, body, t)
            w.finish()

    def bare() -> None:
        bare_writer("w_bare.mcap", ((t, body) for (t, _, _), body in zip(data, encoded)))

    def bare_json() -> None:
        bare_writer("w_bare_json.mcap", (
            (t, json.dumps({"timestamp": {"sec": t // 10**9, "nsec": t % 10**9}, "present": p, "touching": tc},
                           separators=(",", ":")).encode())
            for t, p, tc in data))

    times = alternate({"bare": bare, "ours": ours, "json": bare_json}, rounds=2, number=1, clock=time.perf_counter)
    t_bare, t_ours, t_json = min(times["bare"]), min(times["ours"]), min(times["json"])
    report(Ratio(tuple(times["ours"]), tuple(times["bare"])), "time: LogWriter.contact / bare add_message", 2.0)
    mine, theirs = extract(workdir / "w_ours.mcap", min_duration=0), extract(workdir / "w_bare.mcap", min_duration=0)
    assert mine.meta["source"]["frames"] == n and mine.same_chain(theirs) and mine.events == theirs.events
    return {"bare": n / t_bare, "ours": n / t_ours, "bare_json": n / t_json}


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=1_000_000, help="messages in the large log (default 10^6)")
    ap.add_argument("--dir", help="where to put the logs (default: a temporary folder)")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    n, small = args.frames, max(args.frames // 10, 1000)
    workdir = Path(args.dir) if args.dir else Path(tempfile.mkdtemp(prefix="sec-mcap-bench-"))
    workdir.mkdir(parents=True, exist_ok=True)
    big_log, small_log = workdir / f"contacts-{n}.mcap", workdir / f"contacts-{small}.mcap"
    for path, count in ((big_log, n), (small_log, small)):
        if not path.exists():
            t = time.perf_counter()
            make_log.write_contact_log(path, frames=count, seed=1)
            print(f"generated {path.name}: {count} frames, {path.stat().st_size / 2**20:.1f} MiB "
                  f"in {time.perf_counter() - t:.1f} s")

    print(f"\n== extraction, {n} contact messages (best of {args.repeat} interleaved rounds) ==")
    # rounds interleave the four readers, so that a change in the machine's load affects them alike
    best, rounds = best_of_rounds(
        [lambda: bare_read(big_log), lambda: stream_read(big_log), lambda: records_read(big_log),
         lambda: extract(big_log)], args.repeat)
    (t_bare, count), (t_stream, n_stream), (t_records, n_records), (t_ours, sec) = best
    assert count == n_stream == n_records == n
    bare_rate, our_rate = n / t_bare, n / t_ours
    print(f"bare make_reader().iter_messages(log_time_order=False): {t_bare:6.2f} s  {bare_rate:10,.0f} msg/s")
    print(f"StreamReader(validate_crcs=True).records (no decoding): {t_stream:6.2f} s  {n / t_stream:10,.0f} msg/s")
    print(f"RecordReader walk (no decoding):                      {t_records:6.2f} s  {n / t_records:10,.0f} msg/s")
    print(f"sec extract():                                        {t_ours:6.2f} s  {our_rate:10,.0f} msg/s")
    print(f"ratio extract / bare: {our_rate / bare_rate:.2f}x  (target >= 0.5x); "
          f"{sec.n_events} key events, chain == put-on-top: {sec.same_chain(make_log.expected_sec())}")
    report(Ratio(tuple(rounds["3"]), tuple(rounds["0"])), "time: extract() / bare iter_messages", 2.0)

    print("\n== memory (fresh process per log; peak RSS = VmHWM, 'imports' = RSS before reading) ==")
    for what in ("extract", "bare"):
        for path, count in ((small_log, small), (big_log, n)):
            rss, base, peak = child_peak(path, what)
            label = "sec extract()" if what == "extract" else "bare iter_messages"
            print(f"{label:>19}, {count:>9} messages ({path.stat().st_size / 2**20:5.1f} MiB file): "
                  f"peak RSS {rss:6.1f} MiB (imports {base:5.1f}), tracemalloc peak {peak:7.2f} MiB")

    print("\n== pose-stream extraction (informational) ==")
    pose_log = workdir / "poses-20000.mcap"
    if not pose_log.exists():
        make_log.write_pose_log(pose_log, frames=20000, seed=1)
    t_pose, psec = best_of(lambda: extract(pose_log), 1)
    print(f"20000 frames x 4 FrameTransforms: {t_pose:.2f} s, {80000 / t_pose:,.0f} msg/s, "
          f"{20000 / t_pose:,.0f} frames/s; chain == put-on-top: {psec.same_chain(make_log.expected_sec())}")

    print(f"\n== writing, {n} contact messages (best of 2) ==")
    w = bench_write(n, workdir)
    print(f"bare Writer.add_message (pre-encoded bytes): {w['bare']:10,.0f} msg/s")
    print(f"LogWriter.contact (encodes + writes):        {w['ours']:10,.0f} msg/s")
    print(f"bare Writer.add_message + json.dumps:        {w['bare_json']:10,.0f} msg/s")
    print(f"ratio ours / bare (pre-encoded): {w['ours'] / w['bare']:.2f}x  (target >= 0.5x); "
          f"ours / (bare + json.dumps): {w['ours'] / w['bare_json']:.2f}x")

    from sec_format.converters.mcap import read_mcap, write_mcap

    print("\n== write_mcap / read_mcap of the SEC extracted with min_duration=0 (every flicker a key event) ==")
    raw = extract(big_log, min_duration=0)
    t_w, _ = best_of(lambda: write_mcap(raw, workdir / "sec.mcap"), 3)
    t_r, back = best_of(lambda: read_mcap(workdir / "sec.mcap"), 3)
    assert back == raw
    print(f"{raw.n_events} key events, {len(raw.rows)} rows: write {t_w * 1000:.0f} ms, read {t_r * 1000:.0f} ms")
    if not args.dir:
        for p in workdir.iterdir():
            p.unlink()
        workdir.rmdir()


if __name__ == "__main__":
    main()
