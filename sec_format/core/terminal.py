"""What the CLI prints: control characters escaped, colour only where wanted.

Ids, labels, file names and messages come from untrusted files. Printed raw,
an id holding ``ESC ] 0 ; title BEL`` retitles the user's terminal, ``U+009B``
starts a CSI sequence on many terminals, ``CR`` and ``BS`` overwrite what was
printed before. :func:`escape` turns every such character into a visible
``\\xNN``/``\\uNNNN`` escape (as Python's ``repr`` would), so the line shows
what the file holds and the terminal runs nothing.

File names follow one rule: a name is ``os.fsdecode``-d (bytes that are not
UTF-8 become lone surrogates, ``0xE9`` is ``U+DCE9``) and each lone surrogate
is shown as ``\\udcNN``, in messages, tables, CSV and JSON alike (in JSON it is
the ``\\udcNN`` escape, which a reader decodes back to the same name).
"""

from __future__ import annotations

import json
import os
import re
from typing import IO, Any

__all__ = ["escape", "escape_lines", "json_text", "use_colour", "plural"]

# C0 (but tab and newline, handled by the callers), DEL, C1 (U+0080-U+009F, U+009B is CSI),
# the bidirectional overrides and isolates ("Trojan source"), the line/paragraph separators and
# the lone surrogates of file names that are not UTF-8 (no encoder can write them)
_CONTROL = re.compile("[\x00-\x08\x0b-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069\ufeff\ud800-\udfff]")
_CONTROL_TAB = re.compile("[\x00-\x1f\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069\ufeff\ud800-\udfff]")
_JSON_UNSAFE = re.compile("[\x7f-\x9f\u2028\u2029\u202a-\u202e\u2066-\u2069\ud800-\udfff]")


def _sub(m: re.Match[str]) -> str:
    c = ord(m.group())
    return f"\\x{c:02x}" if c < 0x100 else f"\\u{c:04x}"


def escape(text: object) -> str:
    """``text`` on one line with every control character (newline and tab included) escaped.

    A path (``str``, ``bytes`` or ``os.PathLike``) is ``os.fsdecode``-d first: the one rule for file names.
    """
    if isinstance(text, (bytes, os.PathLike)):
        text = os.fsdecode(text)
    return _CONTROL_TAB.sub(_sub, str(text))


def escape_lines(text: object) -> str:
    """Like :func:`escape` but keeps newlines and tabs: for multi-line output the CLI composed itself."""
    return _CONTROL.sub(_sub, str(text))


def json_text(data: Any, **kwargs: Any) -> str:
    """``json.dumps`` whose text is safe on a terminal: C1 controls and DEL as ``\\u`` escapes too.

    JSON already escapes C0 controls inside strings; the rest are legal raw, so
    they are written as escapes, which every JSON reader decodes to the same value.
    The lone surrogates of a non-UTF-8 file name become ``\\udcNN`` as in :func:`escape`
    (raw, they could not be encoded at all).
    """
    kwargs.setdefault("ensure_ascii", False)
    return _JSON_UNSAFE.sub(lambda m: f"\\u{ord(m.group()):04x}", json.dumps(data, **kwargs))


def use_colour(stream: IO[Any] | None = None, explicit: bool | None = None) -> bool:
    """Colour on a terminal unless ``NO_COLOR`` is set (https://no-color.org); an explicit choice wins."""
    if explicit is not None:
        return explicit
    if os.environ.get("NO_COLOR"):
        return False
    try:
        return bool(stream is not None and stream.isatty())
    except (AttributeError, ValueError):
        return False


def plural(n: int, word: str, many: str | None = None) -> str:
    """``1 row``, ``2 rows``, ``1 key event``, ``0 key events``."""
    return f"{n} {word if n == 1 else (many or word + 's')}"
