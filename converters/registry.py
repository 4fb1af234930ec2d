"""Which reader and writer handle a file: by ``--from/--to`` name, extension or folder contents.

Readers are ``reader(path, **options) -> SEC``; writers ``writer(sec, path, **options)``,
each replacing its file atomically; :func:`write` does the same for folders.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Callable

from ..core.errors import Location, ReadError, SecError, UsageError, WriteError
from ..core.model import SEC
from .options import Option, check_options
from ..core.inputs import SecSource, as_sec

__all__ = ["Format", "FORMATS", "get_format", "detect", "read", "write", "format_names"]


@dataclass(frozen=True)
class Format:
    """A file format: its name, file extensions and where its reader and writer live."""

    name: str
    extensions: tuple[str, ...]
    reader: str | None
    writer: str | None
    description: str
    options: dict[str, Any] = field(default_factory=dict)
    directory_output: bool = False
    #: what ``read(..., **options)`` and ``write(..., **options)`` / ``-O key=value`` accept
    reader_options: dict[str, Option] = field(default_factory=dict)
    writer_options: dict[str, Option] = field(default_factory=dict)

    def load(self, which: str) -> Callable[..., Any]:
        target = self.reader if which == "reader" else self.writer
        if target is None:
            raise UsageError(f"format {self.name!r} cannot be {'read' if which == 'reader' else 'written'}")
        module, _, attr = target.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ModuleNotFoundError, AttributeError) as exc:
            raise UsageError(f"format {self.name!r} is not available in this installation ({exc})") from None


FORMATS: tuple[Format, ...] = (
    Format("json", (".json",), "sec_format.core.document:load", "sec_format.core.document:dump",
           "canonical SEC document (JSON)"),
    Format("text", (".sec", ".txt"), "sec_format.core.textformat:load_text", "sec_format.core.textformat:dump_text",
           "plain-text table, one line per row"),
    Format("graphml", (".graphml",), "sec_format.converters.graphml:read_graphml",
           "sec_format.converters.graphml:write_graphml", "GraphML key-event sheets (a file, or a folder of sheets)",
           writer_options={"split": Option("split", "bool", "one sheet file per key event in a folder (--split)"),
                           "rotation_matrices": Option("rotation_matrices", "bool",
                                                       "also write each orientation as a rotation matrix")}),
    Format("maniac", (".dat",), "sec_format.converters.maniac:read_maniac", None,
           "MANIAC legacy recording (SEC.dat and/or GraphML.xml, or their folder)",
           reader_options={"source": Option("source", "choice", "where the relations come from",
                                            ("auto", "xml", "dat")),
                           "poses": Option("poses", "bool", "read the key frames' poses")}),
    Format("mcap", (".mcap",), "sec_format.converters.mcap:read_mcap", "sec_format.converters.mcap:write_mcap",
           "MCAP log written by this toolkit",
           reader_options={"recover": Option("recover", "bool", "read what is complete in a damaged log")},
           writer_options={"compression": Option("compression", "choice", "chunk compression",
                                                 ("zstd", "lz4", "none")),
                           "chunk_size": Option("chunk_size", "int", "chunk size in bytes", minimum=1)}),
    Format("turtle", (".ttl",), "sec_format.converters.rdf:read_rdf", "sec_format.converters.rdf:write_rdf",
           "RDF instance data (Turtle)", {"format": "turtle"}),
    Format("nt", (".nt",), "sec_format.converters.rdf:read_rdf", "sec_format.converters.rdf:write_rdf",
           "RDF instance data (N-Triples)", {"format": "nt"}),
    Format("json-ld", (".jsonld",), "sec_format.converters.rdf:read_rdf", "sec_format.converters.rdf:write_rdf",
           "RDF instance data (JSON-LD)", {"format": "json-ld"}),
    Format("rdfxml", (".rdf", ".owl"), "sec_format.converters.rdf:read_rdf", "sec_format.converters.rdf:write_rdf",
           "RDF instance data (RDF/XML; any DOCTYPE refused)", {"format": "xml"}),
)

_ALIASES = {"sec": "json", "txt": "text", "table": "text", "ttl": "turtle", "jsonld": "json-ld", "ntriples": "nt",
            "rdf": "rdfxml", "rdf/xml": "rdfxml", "rdf-xml": "rdfxml"}


def format_names() -> list[str]:
    return [f.name for f in FORMATS]


def get_format(name: str) -> Format:
    key = _ALIASES.get(name.lower(), name.lower())
    for f in FORMATS:
        if f.name == key:
            return f
    raise UsageError(f"unknown format {name!r}; known: {', '.join(format_names())}", code="unknown-format")


def detect(path: str | os.PathLike[str], *, for_writing: bool = False, hint: str | None = None) -> Format:
    """The format of ``path`` from its name, or for a folder from what it holds.

    A name that tells nothing is a :class:`UsageError` saying how to name the
    format: ``hint`` (the CLI says ``give --to``), by default ``pass format=``.
    """
    if os.fspath(path) == "-":
        if for_writing:
            return get_format("json")
        from ..core.stdin import read_stdin, sniff_format

        return get_format(sniff_format(read_stdin()))
    p = Path(path)
    if not for_writing and not p.exists():
        raise ReadError("no such file or folder", Location(file=str(p)), "unreadable")
    if not for_writing and p.is_dir():
        names = {c.name for c in p.iterdir()}
        if "SEC.dat" in names or "GraphML.xml" in names:
            return get_format("maniac")
        if any(n.endswith(".graphml") for n in names):
            return get_format("graphml")
        raise ReadError("folder holds neither MANIAC files (SEC.dat, GraphML.xml) nor .graphml sheets",
                        Location(file=str(p)), "unknown-format")
    if p.name in ("SEC.dat", "GraphML.xml"):
        return get_format("maniac")
    name = p.name.lower()
    for f in FORMATS:
        if any(name.endswith(ext) for ext in f.extensions):
            return f
    raise UsageError(f"cannot tell the format from the name; {hint or 'pass format='} ({', '.join(format_names())})",
                     file=str(p), code="unknown-format")


def read(path: str | os.PathLike[str], format: str | None = None, **options: Any) -> SEC:
    """A SEC from a file (or folder) of any known format; ``-`` reads standard input.

    Every problem is a :class:`ReadError` (or :class:`InvalidSEC`) naming the file.
    """
    fmt = get_format(format) if format else detect(path)
    opts = {**fmt.options, **check_options(options, fmt.reader_options, f"{fmt.name} reader")}
    reader = fmt.load("reader")
    if os.fspath(path) == "-":
        from ..core.stdin import as_file, read_stdin

        with as_file(read_stdin(), fmt.extensions[0] if fmt.extensions else "") as tmp:
            try:
                return _guarded_read(reader, tmp, opts)
            except SecError as exc:
                raise renamed_file(exc, str(tmp), "-") from None
    return _guarded_read(reader, path, opts)


def _guarded_read(reader: Callable[..., SEC], path: str | os.PathLike[str], opts: dict[str, Any]) -> SEC:
    name = os.fspath(path)
    try:
        return reader(path, **opts)
    except SecError as exc:
        raise exc.with_file(name) from None
    except RecursionError:
        raise ReadError("nested too deeply to read", Location(file=name), "too-deep") from None
    except MemoryError:
        raise ReadError("too large to read into memory", Location(file=name), "too-large") from None
    except OSError as exc:
        raise ReadError(f"cannot read: {exc.strerror or exc}", Location(file=exc.filename or name),
                        "unreadable") from None
    except (ValueError, TypeError, KeyError, IndexError, AttributeError) as exc:
        # a reader that let an input problem escape as a plain exception: still name the file
        what = str(exc) if isinstance(exc, ValueError) else f"{type(exc).__name__}: {exc}"
        raise ReadError(f"cannot read: {what}", Location(file=name), "unreadable") from exc


def renamed_file(exc: SecError, old: str, new: str) -> SecError:
    """``exc`` with the temporary file name ``old`` replaced by ``new`` in every diagnostic."""
    diags = [replace(d, location=replace(d.location, file=new)) if d.location.file in (old, None) else d
             for d in exc.diagnostics]
    out = exc.__class__.__new__(exc.__class__)
    SecError.__init__(out, diags)
    return out


def write(sec: SecSource, path: str | os.PathLike[str], format: str | None = None, **options: Any) -> None:
    """Write a SEC in any known format, atomically; ``-`` writes to standard output.

    Every writer here replaces a file through :func:`sec_format.core.document.atomic_file`;
    a folder of sheets (``split=True``) is built by :func:`sec_format.core.atomic.atomic_folder`
    and swapped into place, so a failure leaves the old output whole. Options
    are checked against the format's declared ``writer_options``.
    """
    sec = as_sec(sec, "write", "sec")
    from ..core.atomic import atomic_folder

    fmt = get_format(format) if format else detect(path, for_writing=True)
    opts = {**fmt.options, **check_options(options, fmt.writer_options, f"{fmt.name} writer")}
    writer = fmt.load("writer")
    name = os.fspath(path)
    try:
        if not opts.get("split"):
            writer(sec, Path(path), **opts)
            return
        with atomic_folder(path) as tmp:
            writer(sec, tmp, **opts)
    except SecError as exc:
        raise exc.with_file(name) from None
    except (ValueError, TypeError) as exc:  # the document cannot be put in this format
        raise WriteError(f"cannot write as {fmt.name}: {exc}", Location(file=name), "cannot-write") from None
