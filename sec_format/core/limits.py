"""The documented input limits: bytes read, JSON nesting, and how far a reader may expand an input.

Small hostile inputs must not exhaust memory: a file is refused above
``SEC_MAX_BYTES``; embedded JSON above ``MAX_JSON_DEPTH`` levels; and a reader
that expands what a file says into rows (a contact log naming N entities
implies N(N-1)/2 pairs, a key-frame file one row per pair of segments) checks
the count *before* allocating them: more than ``SEC_MAX_ROWS`` rows or
``SEC_MAX_CELLS`` relations (rows x key events) is a ``too-large`` error
naming the file. The environment variables are read at each check, so a
caller can raise a limit for one run.
"""

from __future__ import annotations

import functools
import gc
import os
from typing import Any, Callable, TypeVar

from .errors import Location, ReadError

_F = TypeVar("_F", bound=Callable[..., Any])

__all__ = [
    "DEFAULT_MAX_BYTES", "DEFAULT_MAX_ROWS", "DEFAULT_MAX_CELLS", "MAX_JSON_DEPTH",
    "max_bytes", "max_rows", "max_cells", "check_size", "check_expansion", "no_gc",
    "DEFAULT_QUERY_TIMEOUT", "query_timeout",
]

DEFAULT_MAX_BYTES = 512 * 1024 * 1024
DEFAULT_MAX_ROWS = 1_000_000
DEFAULT_MAX_CELLS = 100_000_000
#: seconds one SPARQL query of the command line may run (a query's evaluation can grow exponentially)
DEFAULT_QUERY_TIMEOUT = 60
#: deepest nesting of JSON arrays/objects accepted anywhere (documents and embedded JSON alike)
MAX_JSON_DEPTH = 128


def _env_int(name: str, default: int) -> int:
    value = os.environ.get(name)
    if not value:
        return default
    try:
        n = int(value)
    except ValueError:
        raise ReadError(f"the environment variable {name}={value!r} is not a whole number",
                        Location(), "bad-limit") from None
    return max(n, 0)


def max_bytes() -> int:
    """The largest input file read, in bytes (``SEC_MAX_BYTES``, default 512 MiB)."""
    return _env_int("SEC_MAX_BYTES", DEFAULT_MAX_BYTES)


def max_rows() -> int:
    """The most rows a reader may expand an input into (``SEC_MAX_ROWS``, default 1,000,000)."""
    return _env_int("SEC_MAX_ROWS", DEFAULT_MAX_ROWS)


def max_cells() -> int:
    """The most relations (rows x key events) a reader may expand an input into (``SEC_MAX_CELLS``)."""
    return _env_int("SEC_MAX_CELLS", DEFAULT_MAX_CELLS)


def query_timeout() -> int:
    """Seconds a SPARQL query given to ``sec query`` may run (``SEC_QUERY_TIMEOUT``, default 60; 0: no limit)."""
    return _env_int("SEC_QUERY_TIMEOUT", DEFAULT_QUERY_TIMEOUT)


def check_size(size: int, file: str | None, limit: int | None = None) -> None:
    """A ``too-large`` ReadError when ``size`` bytes exceed the limit (default ``SEC_MAX_BYTES``)."""
    cap = max_bytes() if limit is None else limit
    if size > cap:
        raise ReadError(f"file is larger than the limit of {cap} bytes (set SEC_MAX_BYTES to raise it)",
                        Location(file=file), "too-large")


def check_expansion(rows: int, events: int, file: str | None, what: str, location: Location | None = None) -> None:
    """A ``too-large`` ReadError when an input would expand into more rows or cells than the limits allow.

    ``what`` says what makes the rows (e.g. "3000 segments"), so that the
    message tells the user why a small file is refused.
    """
    r_cap, c_cap = max_rows(), max_cells()
    loc = (location or Location()).with_file(file)
    if rows > r_cap:
        raise ReadError(f"{what} expand to {rows} rows, more than the limit of {r_cap} (set SEC_MAX_ROWS to "
                        "raise it)", loc, "too-large")
    if rows * events > c_cap:
        raise ReadError(f"{what} expand to {rows} rows x {events} key events = {rows * events} relations, more "
                        f"than the limit of {c_cap} (set SEC_MAX_CELLS to raise it)", loc, "too-large")


def no_gc(fn: _F) -> _F:
    """``fn`` run without the cyclic garbage collector (restored after, if it was on): a reader builds many
    small acyclic objects (a parsed JSON document, GraphML elements), and the collections their allocation
    triggers walk the whole growing heap again and again, a fifth to a third of the reading time."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        was = gc.isenabled()
        gc.disable()
        try:
            return fn(*args, **kwargs)
        finally:
            if was:
                gc.enable()

    return wrapper  # type: ignore[return-value]
