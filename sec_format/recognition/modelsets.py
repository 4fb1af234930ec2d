"""Model sets: the models of several classes with the calibration of their combination computed once.

Calibrating (:func:`sec_format.recognition.models.calibrate`: leave-one-out over the stored exemplars, then the
fitted :class:`~sec_format.recognition.models.Combination`) costs seconds; it depends only on the model files.
So it is stored next to them, in the folder's :data:`CALIBRATION_FILE`, keyed by the content of the set
(:func:`model_set_key`: a SHA-256 of every model file's text, in order, and of the calibration method and its
parameters). ``sec learn DATA -o DIR`` writes a model set (one file per class) with its calibration;
``sec classify --models DIR`` reads it when the key matches and recalibrates (and stores the new entry)
when the set changed: a stale calibration is never used (docs/learning.md, "Model sets").
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

from ..core.model import SEC
from .models import (CONTAMINATION, FEATURES, METHOD, MODEL_VERSION, REGULARISATION_GRID, Combination, Combiner,
                     LearnedModel, Weights, _file_text, calibrate, learn_model)

__all__ = ["CALIBRATION_FILE", "CALIBRATION_FORMAT", "CALIBRATION_VERSION", "Calibrated", "model_set_key",
           "calibrated", "learn_set", "model_file_name"]

#: the file of a models folder that holds the calibrations of its model sets (not a model file)
CALIBRATION_FILE = "calibration.json"
CALIBRATION_FORMAT = "sec-calibration"
CALIBRATION_VERSION = 1
#: the calibrations one file keeps (newest first): several subsets of one folder's models each keep theirs
MAX_SETS = 8


def model_set_key(models: Sequence[LearnedModel], method: str = "logit") -> str:
    """The content key of a model set: SHA-256 over each model file's text (in the order given) and what the
    calibration depends on besides (its method, features, regularisation grid, contamination, model format)."""
    h = hashlib.sha256()
    head = {"calibration": CALIBRATION_VERSION, "method": method, "features": list(FEATURES),
            "grid": list(REGULARISATION_GRID), "contamination": CONTAMINATION, "model": [METHOD, MODEL_VERSION]}
    h.update(json.dumps(head, sort_keys=True).encode())
    for m in models:
        h.update(b"\0" + hashlib.sha256(_file_text(m).encode()).digest())
    return h.hexdigest()


def _combiner_record(c: Combiner | None) -> dict[str, Any] | None:
    """A combiner as stored (full precision: the stored combination scores exactly as the computed one)."""
    if c is None:
        return None
    if isinstance(c, Combination):
        return {"method": "logit", "features": list(c.features), "coefficients": list(c.coefficients),
                "regularisation": c.regularisation, "nearest": c.nearest}
    return {"method": "grid", **c.to_dict()}


def _combiner_from(d: Mapping[str, Any] | None) -> Combiner | None:
    if d is None:
        return None
    if d.get("method") == "logit":
        feats = tuple(str(f) for f in d["features"])
        coefs = tuple(float(v) for v in d["coefficients"])
        if feats != FEATURES or len(coefs) != len(feats):
            raise ValueError("the stored combination weighs other features")
        return Combination(coefs, float(d["regularisation"]), feats, int(d.get("nearest", 2)))
    if d.get("method") == "grid":
        return Weights(float(d["model"]), float(d["objects"]), float(d["time"]), int(d["nearest"]),
                       float(d.get("spatial", 0.0)))
    raise ValueError(f"unknown combination method {d.get('method')!r}")


@dataclass(frozen=True)
class Calibrated:
    """A model set's calibration: the combiner (None: fewer than two classes, or too few exemplars), its accuracy
    on the leave-one-out table, the set's key, whether it was ``stored`` (read from ``path``) or ``computed``,
    and why a computed one could not be stored (None: stored, or nowhere to store it)."""

    combiner: Combiner | None
    accuracy: float
    key: str
    origin: str
    path: str | None = None
    note: str | None = None


def _folder(models: Sequence[LearnedModel]) -> Path | None:
    """Where a set's calibration lives: the folder of its first model file (None: models not read from files)."""
    src = next((m.source for m in models if m.source), None)
    return None if src is None else Path(src).parent


def _entries(path: Path) -> list[dict[str, Any]]:
    """The calibrations stored in ``path`` (none when it is missing); ValueError when it is not such a file."""
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        return []
    doc = json.loads(text)
    if not isinstance(doc, dict) or doc.get("format") != CALIBRATION_FORMAT:
        raise ValueError(f"not a {CALIBRATION_FORMAT} file")
    if doc.get("version") != CALIBRATION_VERSION:
        return []  # another version: recalibrated and replaced
    sets = doc.get("sets")
    if not isinstance(sets, list) or not all(isinstance(e, dict) for e in sets):
        raise ValueError("sets must be a list of objects")
    return sets


def calibrated(models: Sequence[LearnedModel], path: str | Path | None = None, *, method: str = "logit",
               store: bool = True) -> Calibrated:
    """The calibration of ``models``: read from ``path`` (default: :data:`CALIBRATION_FILE` in the folder of the
    first model file) when an entry has the set's key (:func:`model_set_key`), else computed by
    :func:`~sec_format.recognition.models.calibrate` and, with ``store``, added to that file (atomically; the
    newest :data:`MAX_SETS` entries are kept). A file that is unreadable or not a calibration file is left
    as it is; the calibration is then computed and the reason is in :attr:`Calibrated.note`."""
    key = model_set_key(models, method)
    folder = _folder(models)
    where = Path(path) if path is not None else (None if folder is None else folder / CALIBRATION_FILE)
    entries: list[dict[str, Any]] = []
    note = None
    if where is not None:
        try:
            entries = _entries(where)
            for e in entries:
                if e.get("key") == key:
                    acc = e.get("accuracy")
                    return Calibrated(_combiner_from(e.get("combination")), float("nan") if acc is None else float(acc),
                                      key, "stored", str(where))
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            note = f"cannot use the stored calibration ({exc}); calibrated again, not stored"
            entries = []
            store = False
    chosen = calibrate(models, method=method)
    combiner, accuracy = (None, float("nan")) if chosen is None else chosen
    if where is not None and store:
        entry = {"key": key, "models": [Path(m.source).name if m.source else m.label for m in models],
                 "method": method, "combination": _combiner_record(combiner),
                 "accuracy": None if accuracy != accuracy else accuracy}
        doc = {"format": CALIBRATION_FORMAT, "version": CALIBRATION_VERSION,
               "sets": [entry] + [e for e in entries if e.get("key") != key][:MAX_SETS - 1]}
        from ..core.atomic import atomic_write

        try:
            atomic_write(where, json.dumps(doc, indent=1) + "\n")
        except OSError as exc:
            note = f"cannot store the calibration: {exc.strerror or exc}"
    return Calibrated(combiner, accuracy, key, "computed", None if where is None else str(where), note)


def model_file_name(label: str) -> str:
    """The file name of a class's model in a model set (the label, with what a file name cannot hold replaced)."""
    stem = re.sub(r"[^\w.-]+", "_", label).strip("._") or "model"
    return f"{stem}.json"


def learn_set(items: Sequence[tuple[str, str, SEC]], **learn_kw: Any) -> list[LearnedModel]:
    """One model per class of the labelled ``items`` ``(name, label, SEC)``, in label order, each learned by
    :func:`~sec_format.recognition.models.learn_model` with ``learn_kw`` (the same options for all)."""
    from .classification import zero_shot_goal

    by: dict[str, list[SEC]] = {}
    for _, label, sec in items:
        by.setdefault(label, []).append(sec)
    labels, clean = bool(learn_kw.get("labels", True)), learn_kw.get("clean")
    if learn_kw.get("prepared") or "zero_shot" in learn_kw:
        return [learn_model(secs, label, **learn_kw) for label, secs in sorted(by.items())]
    return [learn_model(secs, label, zero_shot=[zero_shot_goal(s, labels, clean) for s in secs], **learn_kw)
            for label, secs in sorted(by.items())]
