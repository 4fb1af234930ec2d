"""Recognition as a user runs it, cross-validated on MANIAC: ``sec learn`` per class, ``sec classify --models``.

    python bench/maniac_user_path.py [--data ../shared/data/maniac/training] [--repeats 1] [--seed 0]

For each fold of a stratified 5-fold split (``--repeats`` times): one model file per class is learned from the
training recordings exactly as ``sec learn --label C -o models/C.json C/*`` does (``learn_model`` with default
options, written and read back as a model file), the combination is calibrated on the models' stored
exemplars as ``sec classify --models models/`` does (``calibrate``), and every test recording is classified
(``sf.classify(..., models, weights)``: each model prepares it as its observations were). Nothing is chosen
on the test fold. Printed: 8-class accuracy and goal-category accuracy with and without object labels.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import sec_format as sf
from sec_format.converters.maniac import read_maniac_dataset
from sec_format.recognition.evaluation import splits
from sec_format.recognition.models import calibrate, goal_category_of, learn_model, read_model, strip_labels

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = HERE.parent.parent / "shared" / "data" / "maniac" / "training"


def run(items: list[tuple[str, str, sf.SEC]], repeats: int, seed: int) -> tuple[float, float, list[str]]:
    """Accuracy, goal-category accuracy and the misclassified names of the user's path over the folds."""
    ok = goal_ok = n = 0
    wrong = []
    for _, train, test in splits([lab for _, lab, _ in items], folds=5, repeats=repeats, seed=seed):
        by: dict[str, list[sf.SEC]] = {}
        for i in train:
            by.setdefault(items[i][1], []).append(items[i][2])
        files = [sf.loads(sf.dumps(learn_model(secs, lab).to_sec())) for lab, secs in sorted(by.items())]
        models = [read_model(f) for f in files]
        chosen = calibrate(models)
        weights = chosen[0] if chosen is not None else None
        for i in test:
            name, lab, sec = items[i]
            c = sf.classify(sec, models, prototypes=False, weights=weights)
            got = c.match.label if c.match is not None else None
            ok += got == lab
            goal_ok += c.goal_category == goal_category_of(lab)
            n += 1
            if got != lab:
                wrong.append(f"{Path(name).name}->{got}")
    return ok / n, goal_ok / n, wrong


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    ap.add_argument("--repeats", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if not args.data.is_dir():
        print(f"bench/maniac_user_path.py: no MANIAC data at {args.data}", file=sys.stderr)
        return 2
    items = [(str(p), lab, s) for lab, p, s in read_maniac_dataset(args.data)]
    print(f"{len(items)} recordings, {args.repeats} x 5-fold stratified, seed {args.seed}: learn per class, "
          f"calibrate, classify")
    for name, labels in (("object labels", True), ("no object labels", False)):
        data = items if labels else [(p, lab, strip_labels(s)) for p, lab, s in items]
        t0 = time.perf_counter()
        acc, goal, wrong = run(data, args.repeats, args.seed)
        print(f"{name:<17} {acc:6.1%}  goal category {goal:6.1%}  ({time.perf_counter() - t0:.0f} s)  "
              f"wrong: {', '.join(wrong) or '-'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
