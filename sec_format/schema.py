"""The JSON Schemas shipped in ``schemas/`` and the schema's explanation of a rejected document.

Kept apart from :mod:`sec_format.validation` so that reading a document
(:mod:`sec_format.document`) can explain what it rejects without importing the
validator that itself reads documents: model <- document <- validation, and
both use this module.
"""

from __future__ import annotations

import json
from functools import cache
from typing import TYPE_CHECKING, Any

from .errors import Diagnostic, Location, Severity

if TYPE_CHECKING:
    import jsonschema

__all__ = ["schema", "schema_validator", "schema_diagnostics"]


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


def schema_diagnostics(doc: Any) -> list[Diagnostic]:
    """What the JSON Schema objects to in ``doc``, the most specific reason of each error."""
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
            from .model import _BAD_ID_CHAR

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
