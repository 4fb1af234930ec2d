"""Which reader and writer handle a file: by ``--from/--to`` name, extension or folder contents.

Readers are ``reader(path, **options) -> SEC``; writers ``writer(sec, path, **options)``,
each replacing its file atomically; :func:`write` does the same for folders.
"""

from __future__ import annotations

import importlib
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

from ..errors import Location, ReadError
from ..model import SEC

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

    def load(self, which: str) -> Callable[..., Any]:
        target = self.reader if which == "reader" else self.writer
        if target is None:
            raise ValueError(f"format {self.name!r} cannot be {'read' if which == 'reader' else 'written'}")
        module, _, attr = target.partition(":")
        try:
            return getattr(importlib.import_module(module), attr)
        except (ModuleNotFoundError, AttributeError) as exc:
            raise ValueError(f"format {self.name!r} is not available in this installation ({exc})") from None


FORMATS: tuple[Format, ...] = (
    Format("json", (".json",), "sec_format.document:load", "sec_format.document:dump",
           "canonical SEC document (JSON)"),
    Format("text", (".sec", ".txt"), "sec_format.textformat:load_text", "sec_format.textformat:dump_text",
           "plain-text table, one line per row"),
    Format("graphml", (".graphml",), "sec_format.converters.graphml:read_graphml",
           "sec_format.converters.graphml:write_graphml", "GraphML key-event sheets (a file, or a folder of sheets)"),
    Format("maniac", (".dat",), "sec_format.converters.maniac:read_maniac", None,
           "MANIAC legacy recording (SEC.dat and/or GraphML.xml, or their folder)"),
    Format("mcap", (".mcap",), "sec_format.converters.mcap:read_mcap", "sec_format.converters.mcap:write_mcap",
           "MCAP log written by this toolkit"),
    Format("turtle", (".ttl",), "sec_format.converters.rdf:read_rdf", "sec_format.converters.rdf:write_rdf",
           "RDF instance data (Turtle)", {"format": "turtle"}),
    Format("nt", (".nt",), "sec_format.converters.rdf:read_rdf", "sec_format.converters.rdf:write_rdf",
           "RDF instance data (N-Triples)", {"format": "nt"}),
    Format("json-ld", (".jsonld",), "sec_format.converters.rdf:read_rdf", "sec_format.converters.rdf:write_rdf",
           "RDF instance data (JSON-LD)", {"format": "json-ld"}),
)

_ALIASES = {"sec": "json", "txt": "text", "table": "text", "ttl": "turtle", "jsonld": "json-ld", "ntriples": "nt"}


def format_names() -> list[str]:
    return [f.name for f in FORMATS]


def get_format(name: str) -> Format:
    key = _ALIASES.get(name.lower(), name.lower())
    for f in FORMATS:
        if f.name == key:
            return f
    raise ValueError(f"unknown format {name!r}; known: {', '.join(format_names())}")


def detect(path: str | os.PathLike[str], *, for_writing: bool = False) -> Format:
    """The format of ``path`` from its name, or for a folder from what it holds."""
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
    if for_writing and not p.suffix:
        raise ValueError(f"cannot tell the format of {str(p)!r} from its name; give --to")
    raise ValueError(f"cannot tell the format of {str(p)!r} from its name; give --from/--to "
                     f"({', '.join(format_names())})")


def read(path: str | os.PathLike[str], format: str | None = None, **options: Any) -> SEC:
    """A SEC from a file (or folder) of any known format."""
    fmt = get_format(format) if format else detect(path)
    reader = fmt.load("reader")
    return reader(path, **{**fmt.options, **options})


def write(sec: SEC, path: str | os.PathLike[str], format: str | None = None, **options: Any) -> None:
    """Write a SEC in any known format, atomically.

    Every writer here replaces a file through :func:`sec_format.document.atomic_file`;
    a folder of sheets (``split=True``) is built in a temporary folder and
    renamed into place, so a failure leaves the old output whole.
    """
    target = Path(path)
    fmt = get_format(format) if format else detect(target, for_writing=True)
    writer = fmt.load("writer")
    opts = {**fmt.options, **options}
    if not options.get("split"):
        writer(sec, target, **opts)
        return
    if target.exists() and not target.is_dir():
        raise ValueError(f"{target} exists and is not a folder")
    directory = target.parent if str(target.parent) else Path(".")
    tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=directory))
    try:
        writer(sec, tmp, **opts)
        old = None
        if target.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{target.name}.old.", dir=directory))
            os.replace(target, old / "previous")
        os.replace(tmp, target)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
