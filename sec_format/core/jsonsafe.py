"""One guarded JSON decoding for every JSON the toolkit reads: documents and JSON embedded in other formats.

:func:`decode_json` is ``json.loads`` with three guards, each a
:class:`~sec_format.core.errors.ReadError` with a location instead of an
exception from deep inside the decoder:

* **nesting**: more than :data:`~sec_format.core.limits.MAX_JSON_DEPTH` levels of
  arrays/objects are refused before decoding (Python's decoder recurses once
  per level and would end in ``RecursionError``; later stages such as the
  schema check recurse too);
* **non-finite numbers**: ``NaN``/``Infinity`` are no JSON, and a literal
  that overflows a double (``1e999``) would become ``inf``, which no writer
  can write back; both are refused at their line and column;
* **size**: text longer than ``SEC_MAX_BYTES`` is refused.

The decoding itself is ``orjson``'s where that wheel is installed (about twice
``json``'s speed) and the text holds no integer literal of 19 or more digits (orjson turns
an integer beyond 64 bits into a float; ``json`` keeps it an integer): every
text orjson refuses (bad syntax, ``NaN``, ``1e999``, a lone surrogate, deeper
than its limit) is decoded again by ``json``, so the errors and their
locations are ``json``'s. :func:`reference_decode` is the ``json``-only path
that tests compare the fast one with.

Used for SEC documents (:func:`sec_format.core.document.parse_json`), GraphML
``<data>`` fields holding JSON, MCAP metadata and ``--geometry`` files, and
``rdf:JSON`` literals. ``location`` says where the JSON sits (file, XML line,
MCAP record); ``what`` names it ("graphml data sec_nodes"); positions inside
embedded JSON are given in the message.
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

from .errors import Location, ReadError
from .limits import MAX_JSON_DEPTH, max_bytes

__all__ = ["decode_json", "json_depth_exceeds"]

#: a string literal (with escapes)
_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"')
#: a number that may overflow a double (searched outside strings): a 3-digit exponent, or 309+ digits in a row
_RISKY_NUMBER = re.compile(r"[eE][-+]?0*[1-9][0-9]{2}|[0-9]{309}")
_NUMBER = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"|-?[0-9][0-9.eE+-]*')


class _NonFinite(ValueError):
    pass


def _reject_constant(name: str) -> Any:
    raise ValueError(f"{name} is not a JSON number")


def _finite_float(text: str) -> float:
    v = float(text)
    if v - v != 0:
        raise _NonFinite(text)
    return v


try:  # the fast decoder where the wheel is installed; ``json`` otherwise, and for everything it refuses
    import orjson as _orjson
except ImportError:  # pragma: no cover - orjson is a dependency; kept optional for odd platforms
    _orjson = None  # type: ignore[assignment]

#: for :func:`_may_hold_long_integer`: digits -> "0", "." kept, every other byte -> " "
_DIGIT_CLASSES = bytes(ord("0") if chr(c).isdigit() and c < 128 else c if c == ord(".") else ord(" ")
                       for c in range(256))
_LONG_RUN = b" " + b"0" * 19


def _may_hold_long_integer(text: str) -> bool:
    """Whether ``text`` may hold an integer literal of 19 digits or more (orjson would turn one beyond 64 bits
    into a float). C-level passes: the bytes mapped to digit / dot / other, then a search for 19 digits after
    an "other"; digits after a dot (a fraction such as ``0.0018599955915474808``) do not count, those in a
    string or an exponent do (they only send the text to ``json``)."""
    # piece by piece (each from 20 characters before its own start, so a run across a border is seen whole): two
    # copies of a 10 MB text would cost fresh memory, page by page, about as much again as the passes themselves
    size = _SCAN_PIECE
    for start in range(0, max(len(text), 1), size):
        begin = max(0, start - 20)
        classes = text[begin:start + size].encode("utf-8", "surrogatepass").translate(_DIGIT_CLASSES)
        if _LONG_RUN in classes or (begin == 0 and classes.startswith(_LONG_RUN[1:])):
            return True
    return False


#: how many characters :func:`_may_hold_long_integer` maps at a time
_SCAN_PIECE = 1 << 16


_DECODER = json.JSONDecoder(parse_constant=_reject_constant)
_CHECKING_DECODER = json.JSONDecoder(parse_constant=_reject_constant, parse_float=_finite_float)


def _outside_strings(text: str) -> str:
    """The text with every string literal cut out (C-level passes: escapes first, then split at quotes)."""
    if "\\" in text:
        text = text.replace("\\\\", "").replace('\\"', "")
    return "".join(text.split('"')[::2]) if '"' in text else text


_KEEP_BRACKETS = bytes(c for c in range(256) if chr(c) not in "[]{}")
_UNIFY_BYTES = bytes.maketrans(b"{}", b"[]")


def json_depth_exceeds(text: str, limit: int = MAX_JSON_DEPTH, *, _outside: str | None = None) -> bool:
    """Whether the arrays/objects of ``text`` nest deeper than ``limit`` (brackets in strings do not count).

    Linear C-level passes: strings and other characters are cut away, then the
    innermost ``[]`` pairs are removed once per level.
    """
    if text.count("[") + text.count("{") <= limit:
        return False
    outside = _outside_strings(text) if _outside is None else _outside
    s = outside.encode("ascii", "ignore").translate(_UNIFY_BYTES, _KEEP_BRACKETS)
    for _ in range(limit):
        t = s.replace(b"[]", b"")
        if len(t) == len(s) or not t:
            return False  # all matched within the limit, or unbalanced (the decoder reports the syntax)
        s = t
    return True


def _depth_position(text: str, limit: int) -> int:
    """The offset of the bracket that opens level ``limit + 1`` (the error path only)."""
    depth = 0
    i, n = 0, len(text)
    while i < n:
        c = text[i]
        if c == '"':
            m = _STRING.match(text, i)
            i = m.end() if m else n
            continue
        if c in "[{":
            depth += 1
            if depth > limit:
                return i
        elif c in "]}":
            depth -= 1
        i += 1
    return 0


def _line_col(text: str, pos: int) -> tuple[int, int]:
    line = text.count("\n", 0, pos) + 1
    return line, pos - (text.rfind("\n", 0, pos) + 1) + 1


def _non_finite_position(text: str) -> tuple[int, str]:
    for m in _NUMBER.finditer(text):
        s = m.group()
        if s[0] != '"':
            try:
                if not math.isfinite(float(s)):
                    return m.start(), s
            except ValueError:
                pass
    return 0, ""


def reference_decode(text: str | bytes, location: Location | None = None, *, what: str | None = None,
                     max_depth: int = MAX_JSON_DEPTH, scan: bool = True) -> Any:
    """:func:`decode_json` by ``json`` alone (the reference the fast path is tested against)."""
    return decode_json(text, location, what=what, max_depth=max_depth, scan=scan, fast=False)


def decode_json(text: str | bytes, location: Location | None = None, *, what: str | None = None,
                max_depth: int = MAX_JSON_DEPTH, scan: bool = True, fast: bool = True) -> Any:
    """The value of a JSON text, or a :class:`ReadError` (code ``bad-json``, ``too-large``) saying where
    (:func:`decode_json_finite` without its second answer)."""
    return decode_json_finite(text, location, what=what, max_depth=max_depth, scan=scan, fast=fast)[0]


def decode_json_finite(text: str | bytes, location: Location | None = None, *, what: str | None = None,
                       max_depth: int = MAX_JSON_DEPTH, scan: bool = True, fast: bool = True) -> tuple[Any, bool]:
    """The value of a JSON text, or a :class:`ReadError` (code ``bad-json``, ``too-large``) saying where; and
    whether every number in it is known to be finite: so where the fast decoder read it (orjson refuses a
    number beyond a double, and a text that may hold a long integer goes to ``json``), which spares a reader
    its own pass over the numbers.

    With ``what`` unset the text is a file of its own and positions are the
    error's line and column; with ``what`` set the text is embedded at
    ``location`` and the message gives the position inside it.

    ``scan=False`` skips the pre-scan for nesting and overflowing numbers (about
    half the decoder's own time on a large document): for SEC documents, whose
    model checks every number and free-form value itself (codes ``non-finite``,
    ``too-deep``, with the JSON path); nesting beyond what the interpreter can
    decode is still an error here, at its line and column.
    """
    loc = location or Location()
    if isinstance(text, (bytes, bytearray)):
        try:
            text = bytes(text).decode("utf-8")
        except UnicodeDecodeError as exc:
            raise _error(f"not UTF-8 (bad byte at offset {exc.start})", loc, what, None, None) from None
    if not isinstance(text, str):
        raise _error(f"expected JSON text, got {type(text).__name__}", loc, what, None, None)
    cap = max_bytes()
    if len(text) > cap:
        raise ReadError(f"{what + ': ' if what else ''}JSON text is longer than the limit of {cap} bytes "
                        "(set SEC_MAX_BYTES to raise it)", loc, "too-large")
    if scan and json_depth_exceeds(text, max_depth):
        line, col = _line_col(text, _depth_position(text, max_depth))
        raise _error(f"JSON nested deeper than {max_depth} levels", loc, what, line, col)
    if fast and _orjson is not None and not _may_hold_long_integer(text):
        try:  # orjson refuses a number that overflows a double: no need to look for risky ones first
            return _orjson.loads(text), True
        except _orjson.JSONDecodeError:
            pass  # json decodes it again: its value (a lone surrogate) or its error and position
    risky = False
    if scan:
        outside = _outside_strings(text)
        risky = ("e" in outside or "E" in outside or len(outside) > 308) and \
            _RISKY_NUMBER.search(outside) is not None
    try:
        return (_CHECKING_DECODER if risky else _DECODER).decode(text), False
    except _NonFinite:
        pos, literal = _non_finite_position(text)
        line, col = _line_col(text, pos)
        raise _error(f"the number {literal[:40]} is too large for a double (not finite)", loc, what, line,
                     col) from None
    except json.JSONDecodeError as exc:
        raise _error(f"invalid JSON: {exc.msg}", loc, what, exc.lineno, exc.colno) from None
    except RecursionError:  # without the scan: deeper than the interpreter can decode
        line, col = _line_col(text, _depth_position(text, max_depth))
        raise _error(f"JSON nested deeper than {max_depth} levels", loc, what, line, col) from None
    except ValueError as exc:
        raise _error(f"invalid JSON: {exc}", loc, what, None, None) from None


def _error(message: str, loc: Location, what: str | None, line: int | None, col: int | None) -> ReadError:
    if what is None:  # a file of its own: the position is the file's
        if line is not None and loc.line is None:
            loc = Location(loc.file, line, col, loc.pair, loc.event, loc.node, loc.path, loc.record)
        return ReadError(message, loc, "bad-json")
    where = f" (line {line}, column {col} of the JSON)" if line is not None and line > 1 else \
        f" (column {col} of the JSON)" if col is not None else ""
    return ReadError(f"{what}: {message}{where}", loc, "bad-json")
