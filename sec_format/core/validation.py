"""Validation of SEC documents: every problem as a :class:`Diagnostic` with its location.

``iter_errors`` checks, in order: the JSON Schema, the structure of the chain
(declared and distinct nodes, pairs listed once, rows of equal length,
relation letters, absence consistency), annotations, structural warnings,
then the rule sets registered in :mod:`sec_format.core.rules` (the ontology's rules
of a primitive and of a claimed manipulation plug in there).
"""

from __future__ import annotations

from typing import Any, Iterator, Sequence

from .document import explain, quick_build
from .errors import Diagnostic, InvalidSEC, Location, Severity
from .model import SEC
from .schema import schema, schema_validator

__all__ = ["iter_errors", "validate", "is_valid", "schema", "schema_validator", "structural_warnings"]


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
    max_errors: int | None = None,
) -> Iterator[Diagnostic]:
    """Every problem of a document (JSON data) or a :class:`SEC`, errors and warnings.

    ``rules`` names the rule sets of :mod:`sec_format.core.rules` to run after the
    structural checks; ``None`` runs the default ones, ``()`` none. Past
    ``max_errors`` schema errors the rest are counted in one diagnostic, not
    explained one by one (the command line's ``--max-errors``).
    """
    for d in _iter(doc_or_sec, rules, warnings, max_errors):
        yield d.with_file(file) if file else d


def _iter(doc_or_sec: Any, rules: Sequence[str] | None, warnings: bool,
          max_errors: int | None = None) -> Iterator[Diagnostic]:
    if isinstance(doc_or_sec, SEC):
        sec = doc_or_sec
    else:
        try:  # the fast reader accepts exactly what the schema and the structure checks accept
            built = quick_build(doc_or_sec)
        except InvalidSEC:
            built = None
        if built is not None:
            yield from _iter(built, rules, warnings)
            return
        problems, parts = explain(doc_or_sec, max_errors)
        if problems:
            yield from problems
            if parts is None or any(p.is_error for p in problems):
                return
        assert parts is not None
        sec = parts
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
