"""``-`` as an input: standard input, read once, its format told from its first bytes.

Readers take paths (lxml, the ``mcap`` library and rdflib read files best), so
:func:`as_file` puts what came on standard input into a private temporary file
with the format's extension for the length of a read.
"""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from pathlib import Path
from typing import Iterator

from .errors import Location, ReadError

__all__ = ["STDIN", "is_stdin", "read_stdin", "sniff_format", "as_file"]

STDIN = "-"
_cache: list[bytes] = []


def is_stdin(path: str | os.PathLike[str]) -> bool:
    return os.fspath(path) == STDIN


def read_stdin(limit: int | None = None) -> bytes:
    """All of standard input (read once, then remembered), refusing more than ``limit`` bytes
    (default: ``SEC_MAX_BYTES`` as set now, :func:`sec_format.core.limits.max_bytes`)."""
    if limit is None:
        from .limits import max_bytes

        limit = max_bytes()
    if not _cache:
        stream = getattr(sys.stdin, "buffer", None)
        if stream is None:  # pragma: no cover - stdin closed or replaced by text
            data = (sys.stdin.read() if sys.stdin else "").encode("utf-8")
        else:
            data = stream.read(limit + 1)
        _cache.append(data)
    data = _cache[0]
    if len(data) > limit:
        raise ReadError(f"standard input is larger than the limit of {limit} bytes (set SEC_MAX_BYTES to raise it)",
                        Location(file=STDIN), "too-large")
    return data


def forget() -> None:
    """Drop the remembered standard input (tests feed several inputs in one process)."""
    _cache.clear()


def sniff_format(data: bytes) -> str:
    """The format name of data on standard input, from its first bytes (``--from`` overrides)."""
    if data.startswith(b"\x89MCAP"):
        return "mcap"
    head = data[:4096].lstrip(b"\xef\xbb\xbf \t\r\n")
    if head.startswith(b"{") or head.startswith(b"["):
        return "json-ld" if b'"@context"' in head or b'"@graph"' in head else "json"
    if head.startswith(b"<?xml") or head.startswith(b"<graphml") or head.startswith(b"<!--") or head.startswith(b"<rdf:RDF"):
        # RDF/XML: an rdf:RDF root element and no GraphML one
        if re.search(rb"<rdf:RDF[\s>]", head) and b"<graphml" not in head:
            return "rdfxml"
        return "graphml"
    if head.startswith((b"@prefix", b"@base", b"PREFIX", b"BASE", b"prefix")):
        return "turtle"
    if head.startswith(b"<") or head.startswith(b"_:"):
        return "nt"
    return "text"


@contextlib.contextmanager
def as_file(data: bytes, suffix: str) -> Iterator[Path]:
    """``data`` in a private temporary file named ``stdin<suffix>``, removed afterwards."""
    with tempfile.TemporaryDirectory(prefix="sec-stdin-") as tmp:
        path = Path(tmp) / f"stdin{suffix}"
        path.write_bytes(data)
        yield path
