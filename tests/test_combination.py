"""The fitted combination of recognition evidence (conditional logit, issue 9): deterministic, smooth, robust
to one odd training row, the same in model files and in memory; the grid method stays reachable."""

from __future__ import annotations

import math
import random
from pathlib import Path

import numpy as np
import pytest

import sec_format as sf
from sec_format.converters.maniac import read_maniac_dataset
from sec_format.recognition.models import (FEATURES, Combination, Evidence, Weights, _time_loglik, calibrate,
                                    fit_combination, learn_model, match, read_model)

SMALL = Path(__file__).parent / "data" / "maniac" / "small"


def _ev(near: float, objects: float = 1.0, tll: float = 0.0, spatial: float = 0.5) -> Evidence:
    parts = () if objects == 1.0 else (("tool", objects),)
    return Evidence(near, (near, near - 0.02), objects, 1.0, (spatial, spatial), parts, (), tll)


def _table(n: int, seed: int, classes: tuple[str, ...] = ("a", "b", "c")) -> list[tuple[str, dict[str, Evidence]]]:
    """Rows whose true class has the higher nearest-exemplar similarity (with noise)."""
    rng = random.Random(seed)
    out = []
    for i in range(n):
        truth = classes[i % len(classes)]
        out.append((truth, {c: _ev(rng.uniform(0.5, 0.8) + (0.15 if c == truth else 0.0),
                                   tll=rng.gauss(-1.0 if c == truth else -2.0, 0.5)) for c in classes}))
    return out


def test_the_fit_is_deterministic_and_does_not_depend_on_row_order() -> None:
    table = _table(60, 1)
    a, acc_a = fit_combination(table)
    b, acc_b = fit_combination(table)
    assert a == b and acc_a == acc_b  # no random state anywhere
    shuffled = table[:]
    random.Random(5).shuffle(shuffled)
    c, acc_c = fit_combination(shuffled, regularisation=a.regularisation)
    assert np.allclose(a.coefficients, c.coefficients, atol=1e-8) and acc_c == acc_a
    assert a.regularisation in (0.3, 1.0, 3.0, 10.0, 30.0)
    coef = dict(zip(FEATURES, a.coefficients))
    assert coef["nearest"] + coef["nearest2"] > 0 and coef["time"] > 0  # what separates the classes
    assert coef["objects"] == 0.0  # constant over classes: nothing to weigh


def test_one_outlier_cannot_flip_a_class() -> None:
    """A single training row that contradicts the rest (the truth a with all evidence for b) shrinks the fitted
    coefficients but does not turn them, and changes no prediction of held-out rows."""
    table, held = _table(60, 2), _table(60, 3)
    odd = ("a", {"a": _ev(0.3, tll=-6.0), "b": _ev(0.99, tll=0.0), "c": _ev(0.5, tll=-2.0)})
    clean, _ = fit_combination(table, regularisation=1.0)
    dirty, _ = fit_combination(table + [odd], regularisation=1.0)
    a, b = np.asarray(clean.coefficients), np.asarray(dirty.coefficients)
    assert float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))) > 0.95  # the same direction: shrunk, not turned

    def pred(comb: Combination) -> list[str]:
        return [max(ev, key=lambda c: comb.utility(ev[c])) for _, ev in held]

    assert pred(clean) == pred(dirty)


def test_labels_a_class_never_saw_cost_in_log_probability() -> None:
    """Structure says b, the object labels say a: the fit weighs the labels' log-probability."""
    table = [("a", {"a": _ev(0.6, objects=0.9), "b": _ev(0.7, objects=0.05)}),
             ("b", {"a": _ev(0.6, objects=0.05), "b": _ev(0.62, objects=0.9)})] * 6
    comb, acc = fit_combination(table)
    assert acc == 1.0 and dict(zip(FEATURES, comb.coefficients))["objects"] > 0
    probs = comb.scores(table[0][1])
    assert probs["a"] > probs["b"] and math.isclose(sum(probs.values()), 1.0)


def test_time_likelihood_has_heavy_tails() -> None:
    """Student-t predictive: the further a duration, the lower, but far less than a normal density's fall."""
    items = [s for lab, _, s in read_maniac_dataset(SMALL) if lab == "cutting"]
    m = learn_model(items, "cutting")
    st = m.durations["contact"]
    centre = math.exp(st["mean_log"])
    values = [_time_loglik({"contact": centre * f}, m) for f in (1.0, 2.0, 8.0, 64.0)]
    assert values == sorted(values, reverse=True)
    z = math.log(64.0) / max(st["sd_log"], 0.15)
    assert values[0] - values[-1] < 0.5 * z * z  # a normal log-density would fall by z^2 / 2


def test_calibrate_fits_a_combination_that_model_files_reproduce(tmp_path: Path) -> None:
    by: dict[str, list[sf.SEC]] = {}
    for lab, _, s in read_maniac_dataset(SMALL):
        by.setdefault(lab, []).append(s)
    models = [learn_model(v, k) for k, v in sorted(by.items())]
    for m in models:
        sf.dump(m.to_sec(), tmp_path / f"{m.label}.json")
    loaded = [read_model(sf.load(tmp_path / f"{m.label}.json")) for m in models]
    comb, acc = calibrate(models)  # type: ignore[misc]
    again, acc2 = calibrate(loaded)  # type: ignore[misc]
    assert isinstance(comb, Combination) and 0.0 <= acc <= 1.0
    assert np.allclose(comb.coefficients, again.coefficients, atol=1e-6) and acc == acc2
    probe = by["cutting"][0]
    a, b = match(probe, models, comb), match(probe, loaded, again)
    assert a is not None and b is not None and a.label == b.label
    assert math.isclose(sum(a.scores.values()), 1.0) and a.score == pytest.approx(b.score, abs=1e-6)
    assert a.to_dict()["weights"]["method"] == "logit"
    shown = a.to_dict()["evidence"]  # what the fit scored: its features and each class's utility
    assert len(shown) == 2 and all(set(v) == {*FEATURES, "utility"} for v in shown.values())
    (c1, e1), (c2, e2) = shown.items()
    assert e1["utility"] - e2["utility"] == pytest.approx(math.log(a.scores[c1] / a.scores[c2]), abs=1e-3)
    assert e1["utility"] == pytest.approx(sum(k * e1[f] for k, f in zip(comb.coefficients, FEATURES)), abs=1e-2)
    grid = calibrate(models, method="grid")
    assert grid is not None and isinstance(grid[0], Weights)  # the first method stays reachable
    with pytest.raises(ValueError, match="logit"):
        calibrate(models, method="argmax")


def test_evaluation_uses_the_fit_and_keeps_the_grid_reachable() -> None:
    items = [(str(p), lab, s) for lab, p, s in read_maniac_dataset(SMALL)]
    logit = sf.evaluate(items, folds=3, repeats=1, zero_shot=False)
    grid = sf.evaluate(items, folds=3, repeats=1, zero_shot=False, combiner="grid")
    assert all(k.startswith("logit") for k in logit.weights) and set(logit.coefficients) == set(FEATURES)
    assert not any(k.startswith("logit") for k in grid.weights) and grid.coefficients == {}
    with pytest.raises(ValueError, match="combiner"):
        sf.evaluate(items, folds=3, repeats=1, combiner="vote")


def test_an_odd_duration_costs_a_bounded_amount() -> None:
    """Cutting_06's knife touches the cucumber for 15 frames (a tracking glitch; the other cuttings 340-560):
    under a tight cutting class its contact costs at most the contaminated share of the wide log-normal
    (``log CONTAMINATION`` plus that density), where the Student-t alone fell without bound."""
    from sec_format.recognition.models import CONTAMINATION, TIME_WIDE, durations

    cut = {Path(p).name: s for lab, p, s in read_maniac_dataset(SMALL) if lab == "cutting"}
    m = learn_model([cut["Cutting_01"], cut["Cutting_02"]] * 3, "cutting")  # six consistent contacts
    st = m.durations["contact"]
    m.durations = {"contact": st}  # the contact's term alone
    glitch = durations(m.preparation.apply(cut["Cutting_06"]))["contact"]
    assert glitch < 20 and st["consistent"] and st["observations"] == 6
    offset = math.log(glitch) - st["mean_log"]
    present = (6 + 0.5) / (6 + 1.0)
    floor = (math.log(present) + math.log(CONTAMINATION) - 0.5 * (offset / TIME_WIDE) ** 2
             - math.log(TIME_WIDE * math.sqrt(2 * math.pi)))
    at_glitch = _time_loglik({"contact": glitch}, m)
    assert floor <= at_glitch < _time_loglik({"contact": math.exp(st["mean_log"])}, m)
    assert at_glitch < floor + 0.1  # so far out, the odd share is all that is left


def test_the_zero_shot_decision_is_evidence_of_the_learned_models(tmp_path: Path) -> None:
    """Each exemplar records the ontology's decision on its raw recording (``learn_set``, as ``sec learn``), the
    model file keeps it, and a class whose goal category that decision names gets the ``zero_shot`` feature
    (stripped labels: the decision on the stripped recording); ``classify`` passes its own decision."""
    from sec_format.recognition.classification import classify
    from sec_format.recognition.modelsets import learn_set

    items = [(str(p), lab, s) for lab, p, s in read_maniac_dataset(SMALL)]
    models = learn_set(items)
    assert [[e.meta["zero_shot"] for e in m.exemplars] for m in models] == [["Destroy"] * 3, ["Destroy"] * 3,
                                                                              ["Hide"] * 3]
    sf.dump(models[2].to_sec(), tmp_path / "hiding.json")
    assert [e.meta["zero_shot"] for e in read_model(sf.load(tmp_path / "hiding.json")).exemplars] == ["Hide"] * 3
    hiding = items[-1][2]
    found = match(hiding, models, zero_shot={(True, True): "Hide"})
    assert found is not None
    assert {k: e.zero_shot for k, e in found.evidence.items()} == {"chopping": 0.0, "cutting": 0.0, "hiding": 1.0}
    unknown = match(hiding, models)  # not decided: neutral
    assert unknown is not None and {e.zero_shot for e in unknown.evidence.values()} == {0.0}
    comb = calibrate(models)
    assert comb is not None and dict(zip(FEATURES, comb[0].coefficients))["zero_shot"] != 0.0
    shown = classify(hiding, models=models, weights=comb[0]).match
    assert shown is not None and shown.detail["evidence"]["hiding"]["zero_shot"] == 1.0
    bare = learn_set([it for it in items if it[1] == "cutting"], labels=False)  # Cutting_06: no tool's use seen
    assert [e.meta["zero_shot"] for e in bare[0].exemplars] == ["Destroy", "Destroy", "Rearrange"]
