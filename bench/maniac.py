"""Recognition on real data (MANIAC) and recognition speed, measured in one run.

    python bench/maniac.py --data ../shared/data/maniac/training [--out bench-out] [--workers 2] [--csv F]

Prints:

- what the noise of the recordings looks like (hand segments, transient
  segments, contact runs) before and after ``sec_format.classification.denoise``;
- leave-one-out accuracy over the 80 training recordings with a learned model
  SEC per class (:func:`sec_format.learning.learn`; the held-out recording is
  left out of its class's model, and is classified by ``classify(sec,
  models=...)``), raw and cleaned, and with the class's most typical recording
  seeding the model, with models matched in events mode (the default) and on
  relations (before); 1-nearest-neighbour and mean-of-top-k accuracy on the
  similarity matrices as references; the sensitivity to the learning and
  cleaning parameters; the confusion matrix of the default as PNG (and CSV);
- zero-shot accuracy of the goal category from the ontology alone (exact
  decision and prototype similarity), with the class -> goal category map of
  the data folder's README;
- the similarity matrix of the 26 instantiations' prototypes: per goal
  category mean similarity inside vs outside, take-down vs construct and
  uncover vs destroy (the paper's Fig. 9 findings);
- performance: the 80x80 MANIAC matrix on 2 workers (budget <= 15 s),
  classifying 10,000 small SECs (budget <= 10 s), validating 10,000 small
  documents with a hand and a claim (budget >= 2,000/s), each with its budget
  ratio and a baseline timed in the same run.
"""

from __future__ import annotations

import argparse
import csv
import json
import random
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

import sec_format as sf
from sec_format import ontology
from sec_format.classification import (MATCH_MODE, classify, classify_many, decide, instantiation_matrix, main_hand,
                                        prepare)
from sec_format.converters.maniac import read_maniac_dataset
from sec_format.learning import learn
from sec_format.model import Node, Row
from sec_format.drawing import render_matrix
from sec_format.similarity import similarity_matrix
from sec_format.validation import iter_errors

HERE = Path(__file__).resolve().parent
DEFAULT_DATA = HERE.parent.parent / "shared" / "data" / "maniac" / "training"

#: the data folder's README: MANIAC class -> goal category of the ontology
GOAL_OF_CLASS = {"chopping": "Destroy", "cutting": "Destroy", "hiding": "Hide", "pushing": "Rearrange",
                 "stirring": "Rearrange", "put_on_top": "Construct", "take_down": "TakeDown", "uncover": "Break"}


def timed(fn: Callable[[], Any]) -> tuple[Any, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def learn_robust(secs: Sequence[sf.SEC], label: str, threshold: float = 0.5, **kw: Any) -> sf.SEC:
    """A model per class; when no row reaches the threshold (very noisy classes), lower it."""
    for th in dict.fromkeys((threshold, 0.3, 0.1, 0.0)):
        try:
            return learn(secs, label=label, threshold=th, **kw)
        except sf.InvalidSEC:
            continue
    raise RuntimeError(f"no model could be learned for {label}")


def loo_learned(secs: list[sf.SEC], labels: list[str], m: np.ndarray | None = None, *,
                match_mode: str = MATCH_MODE, **learn_kw: Any
                ) -> tuple[float, Counter[tuple[str, str]], dict[str, sf.SEC]]:
    """Leave-one-out accuracy with one learned model per class (the held-out SEC left out of its own class).

    Each recording is classified by ``classify(sec, models=..., match_mode=...)`` (the issue's metric: the
    best-matching model's label). Learning starts from the first observation (Fig. 8, step 5B); with a
    similarity matrix ``m`` each class's observations are ordered by their summed similarity to the others,
    so the most typical one seeds the model. ``learn_kw`` go to :func:`learn` (threshold, match, mode, seed).
    Returns the accuracy, the confusion counts and the models of all recordings.
    """
    classes = sorted(set(labels))
    cache: dict[tuple[int, ...], sf.SEC] = {}

    def model(idx: list[int], label: str) -> sf.SEC:
        if m is not None:
            sub = m[np.ix_(idx, idx)]
            idx = [idx[k] for k in np.argsort(-sub.sum(axis=1), kind="stable")]
        key = tuple(idx)
        if key not in cache:
            cache[key] = learn_robust([secs[j] for j in idx], label, **learn_kw)
        return cache[key]

    full = {c: model([j for j, l in enumerate(labels) if l == c], c) for c in classes}
    conf: Counter[tuple[str, str]] = Counter()
    for i, (sec, lab) in enumerate(zip(secs, labels)):
        models = dict(full)
        models[lab] = model([j for j, l in enumerate(labels) if l == lab and j != i], lab)
        found = classify(sec, models, prototypes=False, match_mode=match_mode).match
        conf[(lab, found.label if found is not None else "?")] += 1
    return sum(v for (a, b), v in conf.items() if a == b) / len(secs), conf, full


def loo_top_k(m: np.ndarray, labels: list[str], k: int = 3) -> float:
    """Leave-one-out accuracy of the class whose k most similar other members have the highest mean similarity."""
    ok = 0
    for i in range(len(labels)):
        best, best_c = -1.0, None
        for c in sorted(set(labels)):
            v = sorted((m[i, j] for j in range(len(labels)) if j != i and labels[j] == c), reverse=True)[:k]
            if v and float(np.mean(v)) > best:
                best, best_c = float(np.mean(v)), c
        ok += best_c == labels[i]
    return ok / len(labels)


def loo_nearest(m: np.ndarray, labels: list[str]) -> float:
    ok = 0
    for i in range(len(labels)):
        row = m[i].copy()
        row[i] = -1.0
        ok += labels[int(row.argmax())] == labels[i]
    return ok / len(labels)


def confusion_table(conf: Counter[tuple[str, str]], classes: list[str]) -> list[str]:
    head = " " * 12 + " ".join(c[:7].rjust(7) for c in classes)
    return [head] + [a[:12].ljust(12) + " ".join(str(conf[(a, b)]).rjust(7) for b in classes) for a in classes]


# ------------------------------------------------------------------ small SECs for the speed figures
def small_secs(n: int, seed: int = 0) -> list[sf.SEC]:
    """Variants of the six fundamental prototypes: renamed, reshuffled, half reversed, 30 % with a background."""
    rng = random.Random(seed)
    base = [p.sec for p in ontology.prototypes(with_background=False)]
    out = []
    for i in range(n):
        s = rng.choice(base)
        if rng.random() < 0.5:
            s = s.reversed()
        s = s.relabeled({x: f"{x}_{i}" for x in s.node_ids})
        rows = list(s.rows)
        rng.shuffle(rows)
        if rng.random() < 0.3:
            pres = s.presence()
            rows += [Row((o.id, f"G_{i}"), "".join("T" if c == "1" else "A" for c in pres[o.id]))
                     for o in s.nodes if o.role == "object"]
            s = s.replace(nodes=s.nodes + (Node(f"G_{i}", "background"),), rows=tuple(rows), manipulation=None)
        else:
            s = s.replace(rows=tuple(rows), manipulation=None)
        out.append(s)
    return out


def random_small_secs(n: int, seed: int = 1) -> list[sf.SEC]:
    """Random consistent SECs of a hand and two objects, 3 rows x 4 key events (object 2 may appear or vanish)."""
    rng = random.Random(seed)
    out = []
    for i in range(n):
        p2 = rng.choice(["1111", "1111", "0011", "0111", "1100", "1110"])
        rows = {}
        for pair, pres in ((("H", "1"), "1111"), (("H", "2"), p2), (("1", "2"), p2)):
            rows[pair] = "".join(rng.choice("NT") if c == "1" else "A" for c in pres)
        rows[("H", "1")] = "N" + rows[("H", "1")][1:3] + "N"
        out.append(sf.SEC.from_rows(rows, nodes=[Node("H", "hand"), Node("1"), Node("2")], id=f"random-{i}"))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the MANIAC training folder")
    ap.add_argument("--out", type=Path, default=Path("bench-out"), help="folder for the PNGs")
    ap.add_argument("--csv", type=Path, default=None, help="also write the confusion matrix as CSV")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--n-small", type=int, default=10_000, help="small SECs for the speed figures")
    args = ap.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    if not args.data.is_dir():
        print(f"bench/maniac.py: no MANIAC data at {args.data}", file=sys.stderr)
        return 2

    # ---------------------------------------------------------------- data and its noise
    ds, t_read = timed(lambda: read_maniac_dataset(args.data))
    labels = [lab for lab, _, _ in ds]
    classes = sorted(set(labels))
    raw = [prepare(s) for _, _, s in ds]
    clean = [prepare(s, clean=True) for _, _, s in ds]

    def shape(secs: list[sf.SEC]) -> str:
        inf = [s.informative().compressed() for s in secs]
        return (f"{np.mean([s.shape[0] for s in inf]):.1f} informative rows x "
                f"{np.mean([s.shape[1] for s in inf]):.1f} key events")

    def primitives(secs: list[sf.SEC]) -> float:
        return float(np.mean([len(s.primitive_spans(h)) if (h := main_hand(s)) else 0 for s in secs]))

    print(f"MANIAC: {len(ds)} recordings, {len(classes)} classes, read in {t_read:.2f} s")
    print(f"  hand segments merged:    {shape(raw)}")
    print(f"  cleaned (denoise):       {shape(clean)}")
    several = sum(len(s.hands) > 1 for _, _, s in ds)
    no_hand = sum(not s.hands for _, _, s in ds)
    busy = sum(1 for s in raw if (h := main_hand(s)) and not s.hand_free(h)[0])
    dropped = np.mean([len(r.nodes) - len(c.nodes) for r, c in zip(raw, clean)])
    print(f"  noise: {several} recordings with several Hand segments (merged), {no_hand} without a hand, "
          f"{busy} whose hand already touches at the first key event;")
    print(f"         cleaning drops {dropped:.1f} nodes per recording (transient segments, unrelated objects); "
          f"hand contact runs per recording {primitives(raw):.1f} -> {primitives(clean):.1f}")

    # ---------------------------------------------------------------- matrices and leave-one-out
    m_raw, t_raw = timed(lambda: similarity_matrix(raw, workers=args.workers))
    m_clean, t_clean = timed(lambda: similarity_matrix(clean, workers=args.workers))
    print(f"\n80x80 similarity matrix on {args.workers} workers: raw {t_raw:.2f} s, cleaned {t_clean:.2f} s "
          f"(budget <= 15 s: ratio {t_raw / 15:.2f} / {t_clean / 15:.2f})")
    m_events, t_events = timed(lambda: similarity_matrix(clean, workers=args.workers, mode="events"))
    print(f"  events mode, cleaned: {t_events:.2f} s (ratio {t_events / 15:.2f})")
    print("\nleave-one-out accuracy, 80 recordings (published SEC figure 85 %, aim 95 %):")
    print("  learned model per class, classify(sec, models=...) naming the best model:")
    figures: dict[str, float] = {}
    for mode, note in (("relations", "before: rows on the shared timeline"),
                       ("events", "default: rows by their own changes")):
        (acc_raw, _, _), t_lr = timed(lambda: loo_learned(raw, labels, match_mode=mode))
        (acc_clean, conf_clean, models_c), t_lc = timed(lambda: loo_learned(clean, labels, match_mode=mode))
        (acc_med, _, _), t_lm = timed(lambda: loo_learned(clean, labels, m_clean, match_mode=mode))
        figures[mode] = acc_clean
        if mode == MATCH_MODE:
            conf_default, models = conf_clean, models_c
        print(f"    matching mode {mode:9s} ({note}): raw {acc_raw:6.1%}, cleaned {acc_clean:6.1%}, "
              f"cleaned with the most typical recording first {acc_med:6.1%}  ({t_lr + t_lc + t_lm:.1f} s)")
    acc_default = figures[MATCH_MODE]
    goal_acc = sum(v for (a, b), v in conf_default.items() if GOAL_OF_CLASS[a] == GOAL_OF_CLASS[b]) / len(ds)
    print(f"    default (cleaned, events matching): {acc_default:.1%}, goal category right {goal_acc:.1%}")
    print("  baselines without a model (same similarity matrices):")
    print(f"    1-nearest neighbour, relations: raw {loo_nearest(m_raw, labels):6.1%}, "
          f"cleaned {loo_nearest(m_clean, labels):6.1%}; events, cleaned {loo_nearest(m_events, labels):6.1%}")
    print("    mean of the top-k similarities to a class's members, events, cleaned: "
          + ", ".join(f"k={k} {loo_top_k(m_events, labels, k):6.1%}" for k in (1, 2, 3, 5)))
    print("  models learned from all 10 cleaned recordings of a class: "
          + ", ".join(f"{c} {mm.shape[0]}x{mm.n_events}" for c, mm in models.items()))
    print("  sensitivity of the default method to its parameters (defaults: threshold 0.5, match 0.5, "
          "seed first, learning correspondence relations, similarity weight 0.5):")
    for kw in ({"threshold": 0.4}, {"threshold": 0.6}, {"match": 0.3}, {"match": 0.7},
               {"seed": "medoid"}, {"mode": "events"}):
        print(f"    {str(kw):24s} {loo_learned(clean, labels, **kw)[0]:6.1%}")  # type: ignore[arg-type]
    print("  sensitivity to the cleaning parameters (learned models, events matching / 1-NN events):")
    from sec_format.classification import body_as_hand, denoise, merge_hands

    body = [merge_hands(body_as_hand(s)) for _, _, s in ds]
    for kw in ({}, {"min_run": 2}, {"gap": 2}, {"flicker": 0}, {"appearing": True}, {"appearing": False},
               {"focus": False}):
        secs_kw = [denoise(s, **kw) for s in body]  # type: ignore[arg-type]
        m_kw = similarity_matrix(secs_kw, workers=args.workers, mode="events")
        acc_kw = loo_learned(secs_kw, labels)[0]
        print(f"    {str(kw or 'defaults'):20s} {acc_kw:6.1%} / {loo_nearest(m_kw, labels):6.1%}")
    best_acc, best_conf = acc_default, conf_default
    print("confusion (rows: true class, columns: recognised), learned models, cleaned, events matching:")
    for line in confusion_table(best_conf, classes):
        print("  " + line)
    cm = np.array([[best_conf[(a, b)] for b in classes] for a in classes], dtype=float)
    png = render_matrix(cm / cm.sum(axis=1, keepdims=True), classes, out / "maniac-confusion.png",
                        title=f"MANIAC leave-one-out, learned models: {best_acc:.0%}")
    print(f"  -> {png}")
    if args.csv:
        with args.csv.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([""] + classes)
            for c, row in zip(classes, cm.tolist()):
                w.writerow([c] + [int(v) for v in row])

    # ---------------------------------------------------------------- zero-shot
    print("\nzero-shot goal category from the ontology alone (class -> goal category per the data README):")
    for name, clean_flag in (("raw", False), ("cleaned", True)):
        res = [classify(s, denoise=clean_flag) for _, _, s in ds]
        ex = Counter(l for l, r in zip(labels, res) if r.methods["exact"].goal_category == GOAL_OF_CLASS[l])
        pr = Counter(l for l, r in zip(labels, res) if r.methods["prototype"].goal_category == GOAL_OF_CLASS[l])
        print(f"  {name:8s} exact decision {sum(ex.values()) / len(ds):6.1%}   "
              f"prototypes {sum(pr.values()) / len(ds):6.1%}")
        print("           per class (exact/prototypes): " + ", ".join(f"{c} {ex[c]}/{pr[c]}" for c in classes))

    # ---------------------------------------------------------------- the 26 prototypes (Fig. 9)
    (names, goals, m), t_m = timed(instantiation_matrix)
    print(f"\nsimilarity of the 26 instantiations' prototypes ({t_m:.2f} s): mean inside vs outside the goal category")
    for g in dict.fromkeys(goals):
        idx = [i for i, x in enumerate(goals) if x == g]
        rest = [i for i, x in enumerate(goals) if x != g]
        inside = [m[a, b] for a in idx for b in idx if a != b]
        print(f"  {g:10s} inside {np.mean(inside) if inside else 1.0:.2f}  outside {m[np.ix_(idx, rest)].mean():.2f}")

    def block(a: Sequence[str], b: Sequence[str]) -> float:
        return float(m[np.ix_([names.index(x) for x in a], [names.index(x) for x in b])].mean())

    by_goal = {g: [n for n, x in zip(names, goals) if x == g] for g in dict.fromkeys(goals)}
    between = np.mean([block(by_goal[a], by_goal[b]) for a in by_goal for b in by_goal if a != b])
    print(f"  take-down vs construct {block(by_goal['TakeDown'], by_goal['Construct']):.2f}, "
          f"mean between different goal categories {between:.2f}")
    uncover = [n for n in names if n.startswith("Uncover")]
    print(f"  uncover vs destroy {block(uncover, by_goal['Destroy']):.2f}, uncover vs rearrange "
          f"{block(uncover, by_goal['Rearrange']):.2f}, uncover vs construct {block(uncover, by_goal['Construct']):.2f}")
    labels26 = [f"{n} ({ontology.goal_category(g).letter})" for n, g in zip(names, goals)]
    print(f"  -> {render_matrix(m, labels26, out / 'instantiations-matrix.png', groups=goals)}")

    # ---------------------------------------------------------------- speed
    for name, small in (("prototype variants", small_secs(args.n_small)),
                        ("random", random_small_secs(args.n_small))):
        distinct = len({tuple(sorted(r.relations for r in s.rows)) for s in small})
        _, t_exact = timed(lambda: [decide(prepare(s)) for s in small])
        _, t_serial = timed(lambda: [classify(s) for s in small])
        _, t_par = timed(lambda: classify_many(small, workers=args.workers))
        best = min(t_serial, t_par)
        print(f"\nclassifying {len(small):,} small SECs ({name}, 3 rows x 4 key events, {distinct} distinct row "
              f"sets): classify() {t_serial:.2f} s, classify_many(workers={args.workers}) {t_par:.2f} s "
              f"(it stays in one process for SECs this small) (budget <= 10 s: ratio {best / 10:.2f}); "
              f"baseline exact decision alone {t_exact:.2f} s")
    from sec_format.classification import _PROTO_MEMO

    maniac_x3 = [s for _, _, s in ds] * 3
    _PROTO_MEMO.clear()  # both runs start without memoised prototype results
    _, t_m1 = timed(lambda: classify_many(maniac_x3, workers=1, denoise=True))
    _PROTO_MEMO.clear()
    _, t_m2 = timed(lambda: classify_many(maniac_x3, workers=args.workers, denoise=True))
    print(f"classifying the MANIAC recordings 3 times (240 SECs, cleaned): 1 process {t_m1:.2f} s, "
          f"{args.workers} workers {t_m2:.2f} s (ratio {t_m2 / t_m1:.2f})")
    fund = [sf.load(p) for p in sorted((HERE.parent / "tests" / "data" / "fundamental").glob("*.json"))]
    docs = [json.loads(sf.dumps(fund[i % len(fund)])) for i in range(10_000)]
    _, t_val = timed(lambda: [list(iter_errors(d)) for d in docs])
    _, t_json = timed(lambda: [json.loads(json.dumps(d)) for d in docs])
    print(f"validating 10,000 small documents with a hand and a claim: {len(docs) / t_val:,.0f} documents/s "
          f"(budget >= 2,000/s: ratio {len(docs) / t_val / 2000:.2f}; json round trip alone {t_json:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
