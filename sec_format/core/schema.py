"""The JSON Schemas shipped in ``schemas/`` and the schema's explanation of a rejected document.

Kept apart from :mod:`sec_format.core.validation` so that reading a document
(:mod:`sec_format.core.document`) can explain what it rejects without importing the
validator that itself reads documents: model <- document <- validation, and
both use this module.
"""

from __future__ import annotations

import json
import operator
import re
from functools import cache, partial
from itertools import islice
from typing import TYPE_CHECKING, Any, Callable, Iterator

from .errors import Diagnostic, Location, Severity
from .terminal import plural

if TYPE_CHECKING:
    import jsonschema

__all__ = ["schema", "schema_validator", "schema_diagnostics"]


@cache
def schema(name: str = "sec") -> dict[str, Any]:
    """A JSON Schema shipped in ``schemas/`` (``sec`` is the SEC document)."""
    from importlib import resources

    text = resources.files("sec_format.schema_files").joinpath(f"{name}.schema.json").read_text(encoding="utf-8")
    return json.loads(text)


def _ecma(pattern: str) -> str:
    """``pattern`` with a final ``$`` read as ECMA-262 reads it: the end of the string (Python's ``\\Z``)."""
    return pattern[:-1] + r"\Z" if pattern.endswith("$") and not pattern.endswith("\\$") else pattern


@cache
def _validator_class() -> Any:
    """Draft 2020-12 with ECMA-262 anchors, as JSON Schema defines ``pattern``: Python's ``$`` also matches
    before a final newline, so ``"NTN\\n"`` passed ``^[ANT]*$`` in jsonschema while every ECMA engine (and
    our element checks) refuse it. A final ``$`` is read as Python's ``\\Z``."""
    import re

    from jsonschema import Draft202012Validator, validators
    from jsonschema.exceptions import ValidationError

    compiled: dict[str, re.Pattern[str]] = {}

    def pattern(validator: Any, patrn: str, instance: Any, schema: Any) -> Iterator[ValidationError]:
        if not validator.is_type(instance, "string"):
            return
        rx = compiled.get(patrn)
        if rx is None:
            rx = compiled[patrn] = re.compile(_ecma(patrn))
        if not rx.search(instance):
            yield ValidationError(f"{instance!r} does not match {patrn!r}")

    return validators.extend(Draft202012Validator, {"pattern": pattern})


@cache
def schema_validator(name: str = "sec") -> "jsonschema.protocols.Validator":
    """A compiled Draft 2020-12 validator for a shipped schema (patterns anchored as in ECMA-262)."""
    cls = _validator_class()
    s = schema(name)
    cls.check_schema(s)
    return cls(s)  # type: ignore[no-any-return]


#: schema errors of one instance that a reader collects, at most (the rest cost time and say nothing new)
FIRST_ERRORS = 100


def first_schema_errors(name: str, instance: Any, limit: int = FIRST_ERRORS) -> list[Any]:
    """The first ``limit`` errors of ``instance`` against the shipped schema ``name``.

    jsonschema makes an error object per bad element: a list of 100,000 bad
    values in one file would take its reader minutes, so readers stop early.
    An instance the compiled check (:func:`surely_valid`) accepts has none, and
    jsonschema is not imported for it; every other one is explained by jsonschema.
    """
    if surely_valid(name, instance):
        return []
    s = schema(name)
    return list(islice(schema_validator(name).iter_errors(_clipped(s, instance, s.get("$defs", {}))), limit))


#: keywords that assert nothing (jsonschema ignores them when validating)
_ANNOTATIONS = frozenset(("$schema", "$id", "$comment", "title", "description", "default", "examples"))
#: the Python types of a JSON Schema type name, as jsonschema's Draft 2020-12 type checker reads them (an
#: "integer" is also a float without a fractional part, checked apart); bool is no number
_TYPES: dict[str, tuple[type, ...]] = {"object": (dict,), "array": (list,), "string": (str,), "boolean": (bool,),
                                       "null": (type(None),), "number": (int, float), "integer": (int,)}
_Check = Callable[[Any], bool]


class _Unsupported(Exception):
    """A schema keyword (or form of one) the compiled check does not know: the schema goes to jsonschema."""


def _is_type(value: Any, name: str) -> bool:
    if name in ("number", "integer") and type(value) is bool:
        return False
    if name == "integer" and type(value) is float:
        return value.is_integer()
    return isinstance(value, _TYPES[name])


def _same_scalar(value: Any, const: Any) -> bool:
    """``value`` equals the scalar ``const`` with the same type (stricter than jsonschema's equality: 1.0 is not
    1 here, so such a value goes to jsonschema, which decides)."""
    return type(value) is type(const) and type(const) in (str, int, float, bool, type(None)) and value == const


def _has_type(names: tuple[str, ...], v: Any) -> bool:
    return any(_is_type(v, n) for n in names)


def _properties(props: dict[str, _Check], v: Any) -> bool:
    return type(v) is not dict or all(c(v[k]) for k, c in props.items() if k in v)


def _additional(known: frozenset[str], extra: _Check, v: Any) -> bool:
    return type(v) is not dict or all(extra(x) for k, x in v.items() if k not in known)


def _required(need: tuple[str, ...], v: Any) -> bool:
    return type(v) is not dict or all(k in v for k in need)


def _items(each: _Check, v: Any) -> bool:
    return type(v) is not list or all(map(each, v))


def _length(kind: type, test: Callable[[int, int], bool], n: int, v: Any) -> bool:
    return type(v) is not kind or test(len(v), n)  # type: ignore[arg-type]


def _bound(test: Callable[[Any, Any], bool], b: float, v: Any) -> bool:
    return type(v) not in (int, float) or test(v, b)


def _one_of_scalars(options: tuple[Any, ...], v: Any) -> bool:
    return any(_same_scalar(v, o) for o in options)


def _matches(rx: "re.Pattern[str]", v: Any) -> bool:
    return type(v) is not str or rx.search(v) is not None


def _referenced(refs: dict[str, _Check], ref: str, v: Any) -> bool:
    return refs[ref](v)


def _if_then(cond: _Check, then: _Check, other: _Check, v: Any) -> bool:
    return then(v) if cond(v) else other(v)


def _all(checks: tuple[_Check, ...], v: Any) -> bool:
    return all(c(v) for c in checks)


def _always(v: Any) -> bool:
    return True


def _never(v: Any) -> bool:
    return False


_BOUNDS: dict[str, Callable[[Any, Any], bool]] = {"minimum": operator.ge, "maximum": operator.le,
                                                  "exclusiveMinimum": operator.gt, "exclusiveMaximum": operator.lt,
                                                  "minItems": operator.ge, "maxItems": operator.le,
                                                  "minLength": operator.ge}


def _compile(sub: Any, root: dict[str, Any], refs: dict[str, _Check]) -> _Check:
    """A predicate that is True only when ``sub`` (a part of the schema ``root``) accepts the value; raises
    :class:`_Unsupported` for a keyword it does not know. Never True where jsonschema finds an error."""
    if sub is True:
        return _always
    if sub is False:
        return _never
    if not isinstance(sub, dict) or (sub is not root and "$id" in sub):
        raise _Unsupported(repr(sub))
    checks: list[_Check] = []
    for key, arg in sub.items():
        if key in _ANNOTATIONS or key in ("then", "else", "$defs"):  # then/else: with their if; $defs: by $ref
            continue
        if key == "type":
            names = (arg,) if isinstance(arg, str) else tuple(arg)
            if not names or not all(isinstance(n, str) and n in _TYPES for n in names):
                raise _Unsupported(f"type {arg!r}")
            checks.append(partial(_has_type, names))
        elif key == "properties":
            checks.append(partial(_properties, {k: _compile(v, root, refs) for k, v in arg.items()}))
        elif key == "additionalProperties":
            checks.append(partial(_additional, frozenset(sub.get("properties", ())), _compile(arg, root, refs)))
        elif key == "required":
            checks.append(partial(_required, tuple(arg)))
        elif key == "items":
            checks.append(partial(_items, _compile(arg, root, refs)))
        elif key in ("minItems", "maxItems", "minLength"):
            checks.append(partial(_length, str if key == "minLength" else list, _BOUNDS[key], int(arg)))
        elif key in ("minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"):
            if type(arg) not in (int, float):
                raise _Unsupported(f"{key} {arg!r}")
            checks.append(partial(_bound, _BOUNDS[key], arg))
        elif key in ("const", "enum"):
            checks.append(partial(_one_of_scalars, (arg,) if key == "const" else tuple(arg)))
        elif key == "pattern":
            checks.append(partial(_matches, re.compile(_ecma(arg))))
        elif key == "$ref":
            if arg not in refs:
                refs[arg] = _never  # a cycle resolves at call time, through the table
                refs[arg] = _compile(_pointed(root, arg), root, refs)
            checks.append(partial(_referenced, refs, arg))
        elif key == "allOf":
            checks.extend(_compile(s, root, refs) for s in arg)
        elif key == "if":
            checks.append(partial(_if_then, _compile(arg, root, refs), _compile(sub.get("then", True), root, refs),
                                  _compile(sub.get("else", True), root, refs)))
        else:
            raise _Unsupported(key)
    return partial(_all, tuple(checks))


def _pointed(root: dict[str, Any], ref: Any) -> Any:
    """The part of ``root`` a local reference (``#/$defs/x``, ``#/properties/hand``) names."""
    if not isinstance(ref, str) or not ref.startswith("#/"):
        raise _Unsupported(f"$ref {ref!r}")
    sub: Any = root
    for part in ref[2:].split("/"):
        part = part.replace("~1", "/").replace("~0", "~")
        if not isinstance(sub, dict) or part not in sub or "%" in part:
            raise _Unsupported(f"$ref {ref!r}")
        sub = sub[part]
    return sub


@cache
def _compiled(name: str) -> _Check | None:
    """The compiled check of the shipped schema ``name``, None when it uses a keyword the check does not know."""
    s = schema(name)
    try:
        return _compile(s, s, {})
    except _Unsupported:
        return None


def surely_valid(name: str, instance: Any) -> bool:
    """True when the shipped schema ``name`` surely accepts ``instance`` (plain Python, no jsonschema import);
    False means "ask jsonschema", which finds the errors (or, for a value this check reads more strictly, such
    as ``1.0`` for a ``const`` of ``1``, none)."""
    check = _compiled(name)
    try:
        return check is not None and _plain_json(instance) and check(instance)
    except RecursionError:
        return False


_JSON_SCALARS = frozenset((str, int, float, bool, type(None)))


def _plain_json(value: Any) -> bool:
    """``value`` is made of exactly what a JSON parser gives (dict with str keys, list, str, int, float, bool,
    None): the compiled check tests exact types, which for these values are the types jsonschema tests."""
    stack = [value]
    while stack:
        v = stack.pop()
        t = type(v)
        if t is dict:
            if not all(type(k) is str for k in v):
                return False
            stack.extend(v.values())
        elif t is list:
            stack.extend(v)
        elif t not in _JSON_SCALARS:
            return False
    return True


#: the document's arrays, checked element by element against their definition (name in ``$defs``)
_ARRAYS = {"nodes": "node", "events": "event", "rows": "row", "annotations": "annotation"}
_LETTERS = frozenset("ANT")
_CODES = frozenset((9, 0, 2))
_ROLES = frozenset(("hand", "object", "tool", "background"))


@cache
def _element_validator(definition: str) -> "jsonschema.protocols.Validator":
    """A validator for one ``$defs`` entry of the SEC schema (its references resolve in the same ``$defs``)."""
    defs = schema()["$defs"]
    return _validator_class()({**defs[definition], "$defs": defs})  # type: ignore[no-any-return]


def _clipped(sub: Any, value: Any, defs: dict[str, Any]) -> Any:
    """``value`` with every list the schema ``sub`` caps (``maxItems``) cut to one element past the cap.

    The cap is still broken (the error is the same), but a row whose pair holds 100,000 valid ids is not
    walked id by id (about 40 µs each in jsonschema)."""
    if not isinstance(sub, dict):
        return value
    ref = sub.get("$ref")
    if isinstance(ref, str) and ref.startswith("#/$defs/"):
        sub = defs.get(ref[len("#/$defs/"):], {})
    if type(value) is list:
        cap = sub.get("maxItems")
        if isinstance(cap, int) and len(value) > cap + 1:
            value = value[: cap + 1]
        items = sub.get("items")
        return [_clipped(items, v, defs) for v in value] if isinstance(items, dict) else value
    if type(value) is dict and isinstance(sub.get("properties"), dict):
        props = sub["properties"]
        return {k: _clipped(props.get(k), v, defs) if k in props else v for k, v in value.items()}
    return value


@cache
def _id_pattern() -> "re.Pattern[str]":
    import re

    return re.compile(_ecma(schema()["$defs"]["nodeId"]["pattern"]))


def _is_id(value: Any) -> bool:
    return type(value) is str and _id_pattern().search(value) is not None


def _is_number(value: Any) -> bool:
    return type(value) is int or type(value) is float


def _bad_relation(rel: Any) -> int | None:
    """Index of the first letter or code of a relations string or list that is not one; None if all are."""
    if type(rel) is str:
        return next((i for i, c in enumerate(rel) if c not in _LETTERS), None)
    return next((i for i, x in enumerate(rel) if not ((type(x) is str and x in _LETTERS) or
                                                       (type(x) is int and x in _CODES))), None)


def _plain(definition: str, item: Any) -> bool:
    """True when ``item`` surely matches its definition: a check of types, one pass, no schema walk.

    Only the common shapes are recognised (a row of a pair and relations, a
    node, an event with a time and a frame); anything else goes to the schema.
    """
    if type(item) is not dict:
        return False
    if definition == "row":
        if not item.keys() <= {"pair", "relations", "confidence"} or "pair" not in item or "relations" not in item:
            return False
        pair, rel = item["pair"], item["relations"]
        conf = item.get("confidence", 0)
        return (type(pair) is list and len(pair) == 2 and _is_id(pair[0]) and _is_id(pair[1])
                and type(rel) in (str, list) and _bad_relation(rel) is None and _is_number(conf) and 0 <= conf <= 1)
    if definition == "node":
        return (item.keys() <= {"id", "role", "label"} and _is_id(item.get("id"))
                and type(item.get("role", "")) is str and item.get("role", "object") in _ROLES
                and type(item.get("label", "")) is str)
    if definition == "event":
        return (item.keys() <= {"time", "frame"} and _is_number(item.get("time", 0))
                and type(item.get("frame", 0)) is int)
    return False


def _schema_errors(doc: Any, limit: int | None) -> Iterator[tuple[tuple[Any, ...], Any]]:
    """The schema's errors of ``doc`` as (path prefix, error), in linear time.

    The document without its arrays is checked whole; then each element of
    the arrays on its own, after a check of its types (:func:`_plain`) that
    lets the common valid elements through without the schema. A row whose
    only problem is a relation letter is reported from that check, and the
    schema sees it without its relations (jsonschema explains a long list of
    bad letters at a cost that grows faster than the list). Past ``limit``
    errors the remaining elements are only counted, in one diagnostic.
    """
    if type(doc) is not dict:
        for err in schema_validator().iter_errors(doc):
            yield (), err
        return
    skeleton: dict[str, Any] = {k: ([] if k in _ARRAYS and type(v) is list else v) for k, v in doc.items()}
    n = 0
    for err in schema_validator().iter_errors(skeleton):
        n += 1
        yield (), err
    for key, definition in _ARRAYS.items():
        items = doc.get(key)
        if type(items) is not list:
            continue
        validator = _element_validator(definition)
        for i, item in enumerate(items):
            if _plain(definition, item):
                continue
            bad = _relation_only(definition, item)
            if bad is not None:  # found by the type check: cheap, never counted against the limit
                yield (key, i), bad
                item = {**item, "relations": ""}
                if _plain(definition, item):
                    continue
            item = _clipped(schema()["$defs"][definition], item, schema()["$defs"])
            # bounded: one element holding a list of 100,000 bad values is not 100,000 errors to make
            errors = list(validator.iter_errors(item) if limit is None else islice(validator.iter_errors(item),
                                                                                   max(0, limit - n) + 1))
            if limit is not None and n + len(errors) > limit:
                rest = sum(1 for x in items[i:] if not _plain(definition, x) and _relation_only(definition, x) is None)
                yield (key,), Diagnostic("schema", f"{plural(rest, 'more ' + definition)} not matching the schema, "
                                         f"not explained one by one past {limit} errors (--max-errors 0 explains all)",
                                         Severity.ERROR, Location(path=(key, i)))
                return
            n += len(errors)
            for err in errors:
                yield (key, i), err


def _relation_only(definition: str, item: Any) -> _RelationError | None:
    """The first bad letter or code of a row's relations (a string or list), or None."""
    if definition != "row" or type(item) is not dict:
        return None
    rel = item.get("relations")
    if type(rel) is not str and type(rel) is not list:
        return None
    k = _bad_relation(rel)
    return None if k is None else _RelationError(item, k)


class _RelationError:
    """A bad relation letter or code found by the type check (:func:`_bad_relation`), not by jsonschema."""

    def __init__(self, row: dict[str, Any], k: int) -> None:
        self.row, self.k = row, k


def schema_diagnostics(doc: Any, limit: int | None = None) -> list[Diagnostic]:
    """What the JSON Schema objects to in ``doc``, the most specific reason of each error.

    Linear in the document: its arrays are checked element by element
    (:func:`_schema_errors`), and past ``limit`` errors (``--max-errors``) the
    rest are counted, not explained.
    """
    out = []
    from jsonschema.exceptions import best_match

    for prefix, err in _schema_errors(doc, limit):
        if isinstance(err, Diagnostic):
            out.append(err)
            continue
        if isinstance(err, _RelationError):
            rel, k = err.row["relations"], err.k
            path = prefix + ("relations",)
            letter = rel[k:k + 1] if type(rel) is str else rel[k]
            out.append(Diagnostic("bad-relation", f"relation {letter!r} at key event {k} is not one of A, N, T"
                                  + ("" if type(rel) is str else " (or 9, 0, 2)"),
                                  Severity.ERROR, Location(pair=_row_pair(err.row), event=k, path=path)))
            continue
        best = best_match([err]) or err  # the most specific reason inside oneOf/anyOf
        path = prefix + tuple(best.absolute_path)
        loc = Location(path=path)
        if len(path) >= 2 and path[0] == "rows" and isinstance(doc, dict):
            try:
                pair = _row_pair(doc["rows"][path[1]])
                if pair is not None:
                    loc = Location(pair=pair, path=path)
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


def _row_pair(row: Any) -> tuple[str, str] | None:
    """The pair a row names, when it names one (for the location of its errors)."""
    pair = row.get("pair") if isinstance(row, dict) else None
    if isinstance(pair, list) and len(pair) == 2 and all(isinstance(p, str) for p in pair):
        return pair[0], pair[1]
    return None
