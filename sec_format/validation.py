"""Validation of SEC documents: every problem as a :class:`Diagnostic` with its location.

``iter_errors`` checks, in order: the JSON Schema, the structure of the chain
(declared and distinct nodes, pairs listed once, rows of equal length,
relation letters, absence consistency), annotations, structural warnings,
then the rule sets registered in :mod:`sec_format.rules` (the ontology's rules
of a primitive and of a claimed manipulation plug in there).
"""

from __future__ import annotations

import json
from functools import cache
from typing import TYPE_CHECKING, Any, Iterator, Sequence

from .errors import Diagnostic, InvalidSEC, Location, Severity
from .model import _BAD_ID_CHAR, SEC, _annotation_diagnostics, _structure_diagnostics, _value_diagnostics

if TYPE_CHECKING:
    import jsonschema

__all__ = ["iter_errors", "validate", "is_valid", "schema", "schema_validator", "structural_warnings"]


@cache
def schema(name: str = "sec") -> dict[str, Any]:
    """A JSON Schema shipped in ``schemas/`` (``sec`` is the SEC document)."""
    from importlib import resources

    text = resources.files("sec_format.schema_files").joinpath(f"{name}.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


@cache
def schema_validator(name: str = "sec") -> "jsonschema.protocols.Validator":
    """A compiled Draft 2020-12 validator for a shipped schema."""
    from jsonschema import Draft202012Validator

    s = schema(name)
    Draft202012Validator.check_schema(s)
    return Draft202012Validator(s)


def _schema_diagnostics(doc: Any) -> list[Diagnostic]:
    out = []
    from jsonschema.exceptions import best_match

    for err in schema_validator().iter_errors(doc):
        best = best_match([err]) or err  # the most specific reason inside oneOf/anyOf
        path = tuple(best.absolute_path)
        loc = Location(path=path)
        if len(path) >= 2 and path[0] == "rows" and isinstance(doc, dict):
            try:
                pair = doc["rows"][path[1]]["pair"]
                if isinstance(pair, list) and len(pair) == 2 and all(isinstance(p, str) for p in pair):
                    loc = Location(pair=(pair[0], pair[1]), path=path)
            except (LookupError, TypeError):
                pass
        msg = best.message
        instance = best.instance
        if path and path[-1] == "relations" and isinstance(instance, str):
            k = next((i for i, c in enumerate(instance) if c not in "ANT"), 0)
            out.append(Diagnostic("bad-relation", f"relation {instance[k:k + 1]!r} at key event {k} is not one of A, N, T",
                                  Severity.ERROR, Location(pair=loc.pair, event=k, path=path)))
            continue
        if best.validator == "pattern" and isinstance(instance, str) and path and path[-1] in ("id", 0, 1, "node", "frame"):
            bad = _BAD_ID_CHAR.search(instance)
            if bad is not None:
                out.append(Diagnostic("bad-id", f"node id {instance!r} holds the character U+{ord(bad.group()):04X}: ids "
                                      "may not hold control characters, line separators or unpaired surrogates",
                                      Severity.ERROR, loc))
                continue
        if len(msg) > 200:
            msg = msg[:197] + "..."
        out.append(Diagnostic("schema", msg, Severity.ERROR, loc))
    return out


def structural_warnings(sec: SEC) -> Iterator[Diagnostic]:
    """Columns equal to their predecessor (no key event) and rows that never change."""
    cols = list(zip(*(r.relations for r in sec.rows)))
    for k in range(1, len(cols)):
        if cols[k] == cols[k - 1]:
            yield Diagnostic("repeated-column", f"key event {k} equals key event {k - 1}: it is no key event",
                             Severity.WARNING, Location(event=k))
    for i, r in enumerate(sec.rows):
        if sec.n_events > 1 and not r.changes:
            yield Diagnostic("static-row", f"row {r.pair[0]}-{r.pair[1]} never changes: it carries no information",
                             Severity.WARNING, Location(pair=r.pair, path=("rows", i)))


def iter_errors(
    doc_or_sec: Any,
    *,
    file: str | None = None,
    rules: Sequence[str] | None = None,
    warnings: bool = True,
) -> Iterator[Diagnostic]:
    """Every problem of a document (JSON data) or a :class:`SEC`, errors and warnings.

    ``rules`` names the rule sets of :mod:`sec_format.rules` to run after the
    structural checks; ``None`` runs the default ones, ``()`` none.
    """
    for d in _iter(doc_or_sec, rules, warnings):
        yield d.with_file(file) if file else d


def _iter(doc_or_sec: Any, rules: Sequence[str] | None, warnings: bool) -> Iterator[Diagnostic]:
    if isinstance(doc_or_sec, SEC):
        sec = doc_or_sec
    else:
        from .document import quick_build

        try:  # the fast reader accepts exactly what the schema and the structure checks accept
            built = quick_build(doc_or_sec)
        except InvalidSEC:
            built = None
        if built is not None:
            yield from _iter(built, rules, warnings)
            return
        problems = _schema_diagnostics(doc_or_sec)
        if problems:
            yield from problems
            return
        from .document import document_parts

        sec = document_parts(doc_or_sec)
        n_events = len(doc_or_sec["events"]) if "events" in doc_or_sec else None
        problems = _structure_diagnostics(sec.nodes, sec.rows, n_events)
        ids = {n.id for n in sec.nodes}
        k = n_events if n_events is not None else (len(sec.rows[0].relations) if sec.rows else 0)
        for i, ann in enumerate(sec.annotations):
            problems.extend(_annotation_diagnostics(ann, i, ids, k))
        problems.extend(_value_diagnostics(sec.rows, sec.events, sec.annotations, sec.meta))
        if problems:
            yield from problems
            if any(p.is_error for p in problems):
                return
    if warnings:
        yield from structural_warnings(sec)
    from .rules import run_rules

    yield from run_rules(sec, rules, warnings=warnings)


def validate(doc_or_sec: Any, *, file: str | None = None, rules: Sequence[str] | None = None) -> None:
    """Raise :class:`InvalidSEC` holding every error (warnings do not fail validation)."""
    errors = [d for d in iter_errors(doc_or_sec, file=file, rules=rules, warnings=False) if d.is_error]
    if errors:
        raise InvalidSEC(errors)


def is_valid(doc_or_sec: Any, *, rules: Sequence[str] | None = None) -> bool:
    return not any(d.is_error for d in iter_errors(doc_or_sec, rules=rules, warnings=False))
