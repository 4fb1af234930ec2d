"""Recognition on real data (MANIAC): a thin caller of ``sec_format.evaluate`` (what ``sec evaluate`` runs).

    python bench/maniac.py [--data ../shared/data/maniac/training] [--repeats 10] [--workers 2] [--out bench-out]

Prints, for 10 x 5-fold stratified cross-validation (every parameter choice nested inside the training
folds): learned models, 1-nearest neighbour and zero-shot, with and without object labels, and the paper's
step 5B alone (``robust=False``) for comparison; writes the confusion matrices under ``--out``.
Timing of classification is in ``bench/bench_recognition.py``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import sec_format as sf
from sec_format.converters.maniac import read_maniac_dataset

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = HERE.parent.parent / "shared" / "data" / "maniac" / "training"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=Path("bench-out"))
    args = ap.parse_args(argv)
    if not args.data.is_dir():
        print(f"bench/maniac.py: no MANIAC data at {args.data}", file=sys.stderr)
        return 2
    items = [(str(p), lab, s) for lab, p, s in read_maniac_dataset(args.data)]
    print(f"{len(items)} recordings, {args.repeats} x 5-fold stratified, seed 0")
    print(f"{'setting':<34} {'learned':>8} {'goal':>7} {'1-NN':>7} {'goal':>7} {'zero-shot goal':>15} {'s':>6}")
    for name, kw in (("object labels", {}), ("no object labels", {"labels": False}),
                     ("paper step 5B, labels", {"robust": False}), ("paper step 5B, no labels",
                                                                    {"robust": False, "labels": False})):
        rep = sf.evaluate(items, repeats=args.repeats, workers=args.workers, **kw)  # type: ignore[arg-type]
        m, n, z = rep.methods["learned"], rep.methods["nearest"], rep.methods["zero-shot"]
        print(f"{name:<34} {m.accuracy:>8.1%} {m.goal_accuracy:>7.1%} {n.accuracy:>7.1%} {n.goal_accuracy:>7.1%} "
              f"{z.accuracy:>15.1%} {rep.seconds:>6.1f}")
        if not kw:
            from sec_format.commands.evaluate import _write_confusion

            for k, r in rep.methods.items():
                _write_confusion(args.out, k, r, f"MANIAC {k}: {r.accuracy:.1%}")
            print("  weights chosen (folds): " + "; ".join(f"{w} x{c}" for w, c in list(rep.weights.items())[:3]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
