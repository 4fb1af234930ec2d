"""An honest evaluation of recognition on labelled SECs: cross-validation with every choice nested.

Three methods are scored on the same splits (docs/recognition.md, "Evaluation"):

* ``learned``: one :class:`~sec_format.recognition.models.LearnedModel` per class from
  the training fold, matched with weights chosen by an inner stratified
  cross-validation of that training fold alone (:func:`run_fold`);
* ``nearest``: 1-nearest neighbour among the training fold's prepared SECs;
* ``zero-shot``: the ontology's exact decision (no training), goal category only.

Protocols: ``kfold`` (repeated stratified k-fold, default 10 x 5, seeded) and
``loo`` (leave-one-out). The per-fold work is the pure function
:func:`run_fold` (train items, test items, parameters) -> :class:`FoldResult`,
so that a batch layer can run folds anywhere; :func:`evaluate` only splits,
maps the folds (``workers`` processes) and summarises.
"""

from __future__ import annotations

import math
import os
import random
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Mapping, Sequence

from ..core.model import SEC
from .models import (DEFAULT_WEIGHTS, FEATURES, WEIGHT_GRID, Combination, Combiner, Evidence, LearnedModel,
                          Preparation, Weights, _exemplar, choose_weights, evidence, fit_combination, goal_category_of,
                          learn_model, strip_labels, with_zero_shot)

__all__ = ["Item", "EvalParams", "Prediction", "FoldResult", "MethodReport", "Report", "run_fold", "evaluate",
           "splits", "wilson", "prepare_items", "reliability", "RELIABILITY_BINS"]

#: one labelled SEC: (name, label, SEC)
Item = tuple[str, str, SEC]


@dataclass(frozen=True)
class EvalParams:
    """What a fold needs besides its data: the preparation, robust learning, inner folds, how the evidence is
    combined (``logit``: :func:`~sec_format.recognition.models.fit_combination`; ``grid``: the first method, the
    weights of ``grid`` with the best inner accuracy)."""

    preparation: Preparation = field(default_factory=Preparation)
    robust: bool = True
    inner_folds: int = 4
    seed: int = 0
    grid: tuple[Weights, ...] = WEIGHT_GRID
    prepared: bool = True
    combiner: str = "logit"


@dataclass(frozen=True)
class Prediction:
    """One test item's outcome for one method: the top two classes and their scores."""

    name: str
    truth: str
    predicted: str
    top: tuple[tuple[str, float], ...]

    @property
    def correct(self) -> bool:
        return self.predicted == self.truth


@dataclass(frozen=True)
class FoldResult:
    """What one fold gives: predictions per method, the weights the inner cross-validation chose, outliers."""

    learned: tuple[Prediction, ...]
    nearest: tuple[Prediction, ...]
    weights: Combiner
    inner_accuracy: float
    goal_of: Mapping[str, str | None]
    outliers: tuple[str, ...] = ()


def _stratified(labels: Sequence[str], k: int, rng: random.Random) -> list[list[int]]:
    """``k`` folds of item indices with each class spread evenly (shuffled by ``rng``)."""
    by: dict[str, list[int]] = defaultdict(list)
    for i, lab in enumerate(labels):
        by[lab].append(i)
    folds: list[list[int]] = [[] for _ in range(k)]
    offset = 0
    for lab in sorted(by):
        idx = by[lab][:]
        rng.shuffle(idx)
        for j, i in enumerate(idx):
            folds[(j + offset) % k].append(i)
        offset += len(idx)
    return [sorted(f) for f in folds]


def splits(labels: Sequence[str], protocol: str = "kfold", *, folds: int = 5, repeats: int = 10,
           seed: int = 0) -> list[tuple[int, list[int], list[int]]]:
    """(repeat, train indices, test indices) of every fold of the protocol (``kfold`` or ``loo``)."""
    n = len(labels)
    if protocol == "loo":
        return [(0, [j for j in range(n) if j != i], [i]) for i in range(n)]
    if protocol != "kfold":
        raise ValueError(f"protocol must be 'kfold' or 'loo', not {protocol!r}")
    smallest = min(Counter(labels).values())
    if folds < 2 or folds > smallest:
        raise ValueError(f"{folds} folds need at least {folds} items per class; the smallest class has {smallest}")
    out = []
    for r in range(repeats):
        rng = random.Random(f"{seed}-{r}")
        parts = _stratified(labels, folds, rng)
        for f in parts:
            test = set(f)
            out.append((r, [i for i in range(n) if i not in test], f))
    return out


def _learn_all(train: Sequence[Item], params: EvalParams) -> list[LearnedModel]:
    by: dict[str, list[SEC]] = defaultdict(list)
    for _, lab, sec in train:
        by[lab].append(sec)
    return [learn_model(secs, lab, clean=params.preparation.clean, robust=params.robust,
                        match_mode=params.preparation.match_mode, prepared=True, labels=params.preparation.labels)
            for lab, secs in sorted(by.items())]


def _table(models: Sequence[LearnedModel], items: Sequence[Item], k: int = 2) -> list[tuple[str, dict[str, Evidence]]]:
    return [(lab, {m.label: evidence(sec, m, prepared=True, k=k) for m in models}) for _, lab, sec in items]


def _top(scores: Mapping[str, float]) -> tuple[tuple[str, float], ...]:
    ranked = sorted(scores.items(), key=lambda kv: (-kv[1], kv[0]))
    return tuple((k, round(v, 4)) for k, v in ranked[:2])


def run_fold(train: Sequence[Item], test: Sequence[Item], params: EvalParams = EvalParams()) -> FoldResult:
    """One fold: learn a model per class on ``train``, choose the matching weights by an inner stratified
    cross-validation of ``train`` alone, and predict ``test`` with the learned models and with 1-nearest
    neighbour. Items must be prepared as ``params.preparation`` says (:func:`prepare_items`) unless
    ``params.prepared`` is False. Pure: the result depends on the arguments only."""
    if not params.prepared:
        train = prepare_items(train, params.preparation)
        test = prepare_items(test, params.preparation)
    labels = [lab for _, lab, _ in train]
    k_in = min(params.inner_folds, min(Counter(labels).values()))
    table: list[tuple[str, dict[str, Evidence]]] = []
    if k_in >= 2:
        # seeded by the fold's content, not by how its paths are spelled (../data and /abs/data split alike)
        first = os.path.basename(os.path.normpath(train[0][0])) if train else ""
        rng = random.Random(f"inner-{params.seed}-{len(train)}-{first}")
        for part in _stratified(labels, k_in, rng):
            inside = set(part)
            inner_train = [it for j, it in enumerate(train) if j not in inside]
            table.extend(_table(_learn_all(inner_train, params), [train[j] for j in part]))
    weights: Combiner
    if not table:
        weights, inner_acc = DEFAULT_WEIGHTS, float("nan")
    elif params.combiner == "grid":
        weights, inner_acc = choose_weights(table, params.grid)
    else:
        weights, inner_acc = fit_combination(table)
    models = _learn_all(train, params)
    learned, nearest = [], []
    for name, lab, sec in test:
        ev = {m.label: evidence(sec, m, prepared=True, k=max(weights.nearest, 2)) for m in models}
        scores = weights.scores(ev)
        top = _top(scores)
        learned.append(Prediction(name, lab, top[0][0], top))
        nn = {c: (e.exemplars[0] if e.exemplars else e.model) for c, e in ev.items()}
        top_nn = _top(nn)
        nearest.append(Prediction(name, lab, top_nn[0][0], top_nn))
    outliers = tuple(o["id"] for m in models for o in m.outliers)
    return FoldResult(tuple(learned), tuple(nearest), weights, inner_acc, {m.label: m.goal_category for m in models},
                      outliers)


def prepare_items(items: Iterable[Item], preparation: Preparation, *, labels: bool = True,
                  zero_shot: Mapping[str, str | None] | None = None) -> list[Item]:
    """Items prepared for matching (cleaned as ``preparation`` says, reduced to exemplars: informative rows,
    object roles, durations and the zero-shot goal category kept); ``labels=False`` strips object labels first.
    ``zero_shot``: the zero-shot goal category per item name, where already known (computed otherwise)."""
    from .classification import zero_shot_goal

    out = []
    for name, lab, sec in items:
        s = sec if labels else strip_labels(sec)
        goal = zero_shot[name] if zero_shot is not None and name in zero_shot else zero_shot_goal(
            s, preparation.labels, preparation.clean)
        ex = _exemplar(with_zero_shot(preparation.apply(s), goal))
        out.append((name, lab, ex.replace(id=name)))
    return out


# ------------------------------------------------------------------ statistics
def wilson(k: float, n: int, z: float = 1.959963984540054) -> tuple[float, float]:
    """The Wilson score interval of ``k`` successes in ``n`` trials (95 % by default)."""
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


@dataclass
class MethodReport:
    """Accuracy (with its 95 % Wilson interval over the distinct items), per-class precision, recall and F1,
    the confusion counts (summed over repeats), the misclassified items."""

    method: str
    classes: list[str]
    accuracy: float
    interval: tuple[float, float]
    goal_accuracy: float | None
    per_class: dict[str, dict[str, float]]
    confusion: list[list[int]]
    misclassified: list[dict[str, Any]]
    predictions: int

    def to_dict(self) -> dict[str, Any]:
        return {"method": self.method, "accuracy": round(self.accuracy, 4),
                "interval95": [round(x, 4) for x in self.interval],
                "goal_category_accuracy": None if self.goal_accuracy is None else round(self.goal_accuracy, 4),
                "per_class": self.per_class, "classes": self.classes, "confusion": self.confusion,
                "misclassified": self.misclassified, "predictions": self.predictions}


def _report(method: str, preds: Sequence[Prediction], classes: list[str], n_items: int,
            goal_of: Callable[[str], str | None] | None) -> MethodReport:
    conf = Counter((p.truth, p.predicted) for p in preds)
    acc = sum(p.correct for p in preds) / len(preds) if preds else 0.0
    per: dict[str, dict[str, float]] = {}
    for c in classes:
        tp = conf[(c, c)]
        fp = sum(v for (t, q), v in conf.items() if q == c and t != c)
        fn = sum(v for (t, q), v in conf.items() if t == c and q != c)
        prec = tp / (tp + fp) if tp + fp else 0.0
        rec = tp / (tp + fn) if tp + fn else 0.0
        f1 = 2 * prec * rec / (prec + rec) if prec + rec else 0.0
        per[c] = {"precision": round(prec, 4), "recall": round(rec, 4), "f1": round(f1, 4), "support": tp + fn}
    goal = None
    if goal_of is not None and preds:
        goal = sum(goal_of(p.truth) is not None and goal_of(p.truth) == goal_of(p.predicted) for p in preds) / len(preds)
    wrong: dict[str, dict[str, Any]] = {}
    for p in preds:
        if not p.correct:
            w = wrong.setdefault(p.name, {"file": p.name, "truth": p.truth, "times": 0, "predicted": Counter(),
                                          "top": [list(t) for t in p.top]})
            w["times"] += 1
            w["predicted"][p.predicted] += 1
    mis = [{**w, "predicted": dict(w["predicted"])} for w in sorted(wrong.values(), key=lambda w: (-w["times"], w["file"]))]
    matrix = [[conf[(a, b)] for b in classes] for a in classes]
    return MethodReport(method, classes, acc, wilson(acc * n_items, n_items), goal, per, matrix, mis, len(preds))


#: the equal-width confidence bins of the reliability diagram
RELIABILITY_BINS = 10


def reliability(preds: Sequence[Prediction], bins: int = RELIABILITY_BINS) -> dict[str, Any]:
    """How well the top scores of ``preds`` are calibrated: per equal-width bin of the top score (the
    confidence) the number of predictions, their mean confidence and their accuracy, and the expected
    calibration error ``sum_b n_b / n * |accuracy_b - confidence_b|`` (0: a top probability of 0.8 is right
    8 times in 10)."""
    rows: list[list[tuple[float, bool]]] = [[] for _ in range(bins)]
    for p in preds:
        conf = min(max(float(p.top[0][1]), 0.0), 1.0) if p.top else 0.0
        rows[min(int(conf * bins), bins - 1)].append((conf, p.correct))
    n = sum(len(r) for r in rows)
    out: list[dict[str, Any]] = []
    ece = 0.0
    for b, r in enumerate(rows):
        mean_conf = acc = None
        if r:
            mean_conf, acc = sum(c for c, _ in r) / len(r), sum(ok for _, ok in r) / len(r)
            ece += len(r) / n * abs(acc - mean_conf)
        out.append({"lower": round(b / bins, 4), "upper": round((b + 1) / bins, 4), "count": len(r),
                    "confidence": None if mean_conf is None else round(mean_conf, 4),
                    "accuracy": None if acc is None else round(acc, 4)})
    return {"expected_calibration_error": round(ece, 4) if n else None, "predictions": n, "bins": out}


@dataclass
class Report:
    """The whole evaluation: protocol, per-method reports, the weights chosen per fold, the outliers set aside."""

    protocol: str
    folds: int
    repeats: int
    items: int
    labels: bool
    methods: dict[str, MethodReport]
    weights: dict[str, int]
    outliers: dict[str, int]
    seconds: float = 0.0
    #: for the fitted combination: per feature the mean and standard deviation of its coefficient over the folds
    coefficients: dict[str, dict[str, float]] = field(default_factory=dict)
    #: the reliability of the learned models' top probabilities on the test folds (:func:`reliability`)
    calibration: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"protocol": self.protocol, "folds": self.folds, "repeats": self.repeats, "items": self.items,
                "object_labels": self.labels, "seconds": round(self.seconds, 2),
                "methods": {k: v.to_dict() for k, v in self.methods.items()},
                "weights_chosen": self.weights, "coefficients": self.coefficients, "calibration": self.calibration,
                "outliers_set_aside": self.outliers}


# ------------------------------------------------------------------ the driver
_POOL_STATE: tuple[list[Item], EvalParams] = ([], EvalParams())


def _fold_task(task: tuple[list[int], list[int]], data: Sequence[Item], params: EvalParams) -> FoldResult:
    """One fold where a batch scheduler runs it (``data`` and ``params`` sent once per worker)."""
    tr, te = task
    return run_fold([data[i] for i in tr], [data[i] for i in te], params)


def _fold_worker(task: tuple[list[int], list[int]]) -> FoldResult:
    """One fold in a forked pool worker, which inherits ``data`` and ``params`` (:data:`_POOL_STATE`)."""
    return _fold_task(task, *_POOL_STATE)


def _zero_shot(items: Sequence[Item], clean: bool | None) -> list[Prediction]:
    from .classification import classify

    out = []
    for name, lab, sec in items:
        r = classify(sec, prototypes=False, denoise=clean)
        truth = goal_category_of(lab) or "?"
        got = r.methods["exact"].goal_category or "none"
        best: dict[str, float] = {}  # the best score per goal category (the zero-shot table, best first)
        for row in r.methods["exact"].table:
            best.setdefault(row.goal_category, row.total)
        best.setdefault(got, r.methods["exact"].score)
        top = ((got, round(best.pop(got), 4)),) + tuple((g, round(v, 4)) for g, v in list(best.items())[:1])
        out.append(Prediction(name, truth, got, top))
    return out


def evaluate(items: Sequence[Item], *, protocol: str = "kfold", folds: int = 5, repeats: int = 10, seed: int = 0,
             labels: bool = True, clean: bool | None = None, robust: bool = True, workers: int = 1,
             zero_shot: bool = True, progress: Callable[[int], object] | None = None,
             run: Callable[[Sequence[Item], Sequence[Item], EvalParams], FoldResult] = run_fold,
             combiner: str = "logit", scheduler: str = "local", address: str | None = None) -> Report:
    """Cross-validated recognition of labelled SECs ``(name, label, SEC)`` (see the module docstring).

    ``labels=False`` strips object labels first; ``clean`` (default: when the
    SECs are vision-derived) prepares them with cleaning; ``workers`` processes
    run the folds; ``progress`` is called with the number of folds done;
    ``run`` replaces :func:`run_fold` (a batch layer); ``combiner`` is how each fold combines the evidence
    (:class:`EvalParams`). ``scheduler="dask"``
    runs the folds on the Dask scheduler at ``address`` instead
    (:func:`sec_format.scale.batch.map`, one fold per task, the prepared SECs sent
    once per worker); the report is the same as on this machine."""
    import time

    t0 = time.perf_counter()
    items = list(items)
    if not items:
        raise ValueError("nothing to evaluate: no labelled SECs")
    classes = sorted({lab for _, lab, _ in items})
    if len(classes) < 2:
        raise ValueError(f"evaluation needs at least two classes; all {len(items)} items are {classes[0]!r}")
    prep = Preparation.for_inputs([s for _, _, s in items], clean, labels=labels)
    if combiner not in ("logit", "grid"):
        raise ValueError(f"combiner must be 'logit' or 'grid', not {combiner!r}")
    params = EvalParams(prep, robust, seed=seed, combiner=combiner)
    # the zero-shot decision needs no training: once per item, for its own report and as the learned models'
    # ``zero_shot`` evidence
    z = _zero_shot(items if labels else [(n, lab, strip_labels(s)) for n, lab, s in items], prep.clean)
    data = prepare_items(items, prep, labels=labels,
                         zero_shot={p.name: None if p.predicted == "none" else p.predicted for p in z})
    parts = splits([lab for _, lab, _ in data], protocol, folds=folds, repeats=repeats, seed=seed)
    tasks = [(tr, te) for _, tr, te in parts]
    results: list[FoldResult] = []
    if workers == 0:
        try:
            workers = len(os.sched_getaffinity(0))
        except AttributeError:  # not on Linux
            workers = os.cpu_count() or 1
    workers = min(workers, len(tasks))
    if scheduler != "local" and run is run_fold:
        from ..scale import batch

        for outcome in batch.map(_fold_task, tasks, scheduler=scheduler, address=address, chunk_size=1,
                                 shared={"data": data, "params": params}):
            if not outcome.ok:
                raise RuntimeError(f"fold {outcome.index + 1} of {len(tasks)} failed: {outcome.error}")
            results.append(outcome.value)
            if progress:
                progress(1)
    elif workers > 1 and run is run_fold:
        import multiprocessing as mp

        global _POOL_STATE
        _POOL_STATE = (data, params)
        try:
            ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else None
            if ctx is None:
                raise OSError("no fork")
            from ..core.pools import pool as make_pool

            with make_pool(ctx, workers) as pool:
                for r in pool.imap(_fold_worker, tasks, chunksize=max(1, len(tasks) // (workers * 8))):
                    results.append(r)
                    if progress:
                        progress(1)
        finally:
            _POOL_STATE = ([], EvalParams())
    else:
        for tr, te in tasks:
            results.append(run([data[i] for i in tr], [data[i] for i in te], params))
            if progress:
                progress(1)
    goal_of: dict[str, str | None] = {}
    for r in results:
        goal_of.update(r.goal_of)
    for c in classes:
        goal_of.setdefault(c, goal_category_of(c))
    learned = [p for r in results for p in r.learned]
    nearest = [p for r in results for p in r.nearest]
    methods = {"learned": _report("learned", learned, classes, len(items), goal_of.get),
               "nearest": _report("nearest", nearest, classes, len(items), goal_of.get)}
    if zero_shot:
        goals = sorted({p.truth for p in z} | {p.predicted for p in z})
        zr = _report("zero-shot", z, goals, len(items), None)
        zr.goal_accuracy = zr.accuracy
        methods["zero-shot"] = zr
    weights = Counter(r.weights.summary() for r in results)
    outliers = Counter(o for r in results for o in r.outliers)
    fitted = [r.weights.coefficients for r in results if isinstance(r.weights, Combination)]
    coefs = {}
    if fitted:
        import numpy as np

        a = np.asarray(fitted)
        coefs = {f: {"mean": round(float(a[:, j].mean()), 4), "sd": round(float(a[:, j].std()), 4)}
                 for j, f in enumerate(FEATURES)}
    return Report(protocol, folds if protocol == "kfold" else len(items), repeats if protocol == "kfold" else 1,
                  len(items), labels, methods, dict(weights.most_common()), dict(outliers.most_common()),
                  time.perf_counter() - t0, coefs, reliability(learned))
