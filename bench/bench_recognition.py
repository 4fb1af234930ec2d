"""Speed of recognition with learned models on MANIAC (issue 9 budgets), alternating with a baseline.

    python bench/bench_recognition.py [--data ../shared/data/maniac/training] [--rounds 7] [--evaluate]

* classifying one recording against the 8 class models (``sec_format.recognition.models.match``: the input
  prepared once, model SECs, stored exemplars, object, duration and spatial evidence, combined by the
  combination ``calibrate`` fitted, as ``sec classify --models`` does), budget 20 ms of CPU time; baseline
  in the same process, alternated round by round (A B A B ..., the order flipping): the previous method, the
  cleaned recording's events-mode similarity to the 8 model SECs alone. Reports min and median of the
  per-round ratios.
* ``calibrate`` of the 8 models (once per ``sec classify --models`` run), timed ``--rounds`` times;
* with ``--evaluate``: ``sec_format.evaluate`` of the 80 recordings, 10 x 5-fold, 2 workers (budget 120 s).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

from sec_format.recognition.cleaning import prepare
from sec_format.converters.maniac import read_maniac_dataset
from sec_format.recognition.models import calibrate, learn_model, match
from sec_format.recognition.similarity import similarity

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = HERE.parent.parent / "shared" / "data" / "maniac" / "training"


def learned(ds: list) -> tuple[list, list]:
    """The recordings of a MANIAC data set and one learned model per class (sorted by label)."""
    secs = [s for _, _, s in ds]
    by: dict[str, list] = {}
    for lab, _, s in ds:
        by.setdefault(lab, []).append(s)
    return secs, [learn_model(v, k) for k, v in sorted(by.items())]


def time_classify(secs: list, models: list, comb: object, rounds: int) -> bool:
    """Classifying each recording against the models after start-up, CPU time per recording, alternating
    with the baseline; prints min and median and the ratio; returns whether the median meets 20 ms."""
    from _common import ratio, report

    def ours() -> None:
        for s in secs:
            match(s, models, comb)

    def baseline() -> None:
        for s in secs:
            p = prepare(s, clean=True)
            for m in models:
                similarity(p, m.sec, mode="events")

    ours()
    baseline()  # warm both (imports, ontology, memoised similarities)
    r = ratio(ours, baseline, rounds=rounds, number=1)
    per = statistics.median(r.ours) / len(secs)
    print(f"classify one MANIAC recording after start-up (match against {len(models)} models, {len(secs)} recordings): "
          f"CPU min {min(r.ours) / len(secs) * 1e3:.2f} ms, median {per * 1e3:.2f} ms per recording "
          f"(target <= 20 ms: {'ok' if per <= 0.020 else 'MISSED'})")
    report(r, f"  ours / the similarity to the {len(models)} model SECs alone")
    return per <= 0.020


def classify_row(data: Path, rounds: int = 7) -> bool:
    """Issue 24: classifying one MANIAC recording against the 8 learned models after start-up (bench/run.py)."""
    secs, models = learned(read_maniac_dataset(data))
    return time_classify(secs, models, calibrate(models)[0], rounds)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--evaluate", action="store_true")
    args = ap.parse_args(argv)
    if not args.data.is_dir():
        print(f"bench/bench_recognition.py: no MANIAC data at {args.data}", file=sys.stderr)
        return 2
    ds = read_maniac_dataset(args.data)
    secs, models = learned(ds)
    cal = []
    for _ in range(max(1, min(args.rounds, 3))):
        t0 = time.perf_counter()
        chosen = calibrate(models)
        cal.append(time.perf_counter() - t0)
    assert chosen is not None
    print(f"calibrate {len(models)} models ({sum(len(m.exemplars) for m in models)} exemplars): first {cal[0]:.2f} s "
          f"(what one sec classify run pays), then min {min(cal):.2f} s (similarities memoised)")
    time_classify(secs, models, chosen[0], args.rounds)
    if args.evaluate:
        import sec_format as sf

        items = [(str(p), lab, s) for lab, p, s in ds]
        t0 = time.perf_counter()
        rep = sf.evaluate(items, workers=2)
        t = time.perf_counter() - t0
        print(f"evaluate 80 recordings, 10 x 5-fold, 2 workers: {t:.1f} s (budget 120 s: {t / 120:.2f} of it); "
              f"learned {rep.methods['learned'].accuracy:.1%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
