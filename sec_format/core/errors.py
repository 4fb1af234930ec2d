"""Error objects with a location, collected rather than raised one at a time.

Modelled on ``jsonschema``: checks yield :class:`Diagnostic` objects; callers
that want an exception get one :class:`InvalidSEC` holding all of them.
Unreadable input (bad bytes, bad syntax, hostile XML) raises :class:`ReadError`,
which also carries diagnostics so the CLI reports both the same way.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, Iterable, Mapping, Sequence

__all__ = ["Severity", "Location", "Diagnostic", "SecError", "InvalidSEC", "ReadError", "WriteError", "UsageError"]

#: one step of a JSON path as :attr:`Location.json_path` writes it: ``.key`` or ``[index]``
_JSON_PATH_PART = re.compile(r"\.([^.\[\]]+)|\[(\d+)\]")


class Severity(str, Enum):
    """How bad a diagnostic is: errors make a document invalid, warnings do not."""

    ERROR = "error"
    WARNING = "warning"

    def __str__(self) -> str:
        return self.value


@dataclass(frozen=True)
class Location:
    """Where a problem is: file plus whichever of these places apply.

    ``pair`` is a row (two node ids), ``event`` a key-event index (0-based),
    ``path`` a JSON path into the document, ``line``/``column`` a text position
    (1-based), ``record`` an MCAP record or similar container description.
    """

    file: str | None = None
    line: int | None = None
    column: int | None = None
    pair: tuple[str, str] | None = None
    event: int | None = None
    node: str | None = None
    path: tuple[str | int, ...] = ()
    record: str | None = None

    def with_file(self, file: str | None) -> "Location":
        """A copy naming ``file`` (kept if already set)."""
        if self.file or not file:
            return self
        return Location(file, self.line, self.column, self.pair, self.event, self.node, self.path, self.record)

    @property
    def json_path(self) -> str:
        """The JSON path as ``$.rows[2].relations``."""
        out = "$"
        for part in self.path:
            out += f"[{part}]" if isinstance(part, int) else f".{part}"
        return out

    def __str__(self) -> str:
        parts: list[str] = []
        if self.file:
            head = self.file
            if self.line is not None:
                head += f":{self.line}"
                if self.column is not None:
                    head += f":{self.column}"
            parts.append(head)
        elif self.line is not None:
            parts.append(f"line {self.line}" + (f", column {self.column}" if self.column is not None else ""))
        if self.record:
            parts.append(self.record)
        if self.pair:
            parts.append(f"row {self.pair[0]}-{self.pair[1]}")
        if self.node:
            parts.append(f"node {self.node}")
        if self.event is not None:
            parts.append(f"key event {self.event}")
        if self.path:
            parts.append(self.json_path)
        return ", ".join(parts) if parts else "<input>"

    def to_dict(self) -> dict[str, object]:
        """JSON-ready form, leaving out unset fields."""
        d: dict[str, object] = {}
        for name in ("file", "line", "column", "record", "node", "event"):
            value = getattr(self, name)
            if value is not None:
                d[name] = value
        if self.pair:
            d["pair"] = list(self.pair)
        if self.path:
            d["path"] = self.json_path
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Location":
        """The location :meth:`to_dict` wrote (a batch record's diagnostics, printed again as error lines)."""
        path = tuple(int(i) if i else k for k, i in _JSON_PATH_PART.findall(str(d.get("path") or "")))
        pair = d.get("pair")
        return cls(d.get("file"), d.get("line"), d.get("column"), (str(pair[0]), str(pair[1])) if pair else None,
                   d.get("event"), d.get("node"), path, d.get("record"))


@dataclass(frozen=True)
class Diagnostic:
    """One problem found in a document: a stable ``code``, a message and where."""

    code: str
    message: str
    severity: Severity = Severity.ERROR
    location: Location = field(default_factory=Location)

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    def with_file(self, file: str | None) -> "Diagnostic":
        return Diagnostic(self.code, self.message, self.severity, self.location.with_file(file))

    def __str__(self) -> str:
        return f"{self.location}: {self.severity}: {self.message} [{self.code}]"

    def to_dict(self) -> dict[str, object]:
        return {
            "code": self.code,
            "severity": str(self.severity),
            "message": self.message,
            "location": self.location.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Diagnostic":
        """The diagnostic :meth:`to_dict` wrote."""
        return cls(str(d["code"]), str(d["message"]), Severity(d.get("severity", "error")),
                   Location.from_dict(d.get("location") or {}))


class SecError(Exception):
    """Base of the toolkit's exceptions; holds the diagnostics that explain it."""

    def __init__(self, diagnostics: Sequence[Diagnostic]):
        self.diagnostics: tuple[Diagnostic, ...] = tuple(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics) or self.__class__.__name__)

    @property
    def errors(self) -> tuple[Diagnostic, ...]:
        return tuple(d for d in self.diagnostics if d.is_error)

    def with_file(self, file: str | None) -> "SecError":
        """The same exception type naming ``file`` in each diagnostic."""
        new = self.__class__.__new__(self.__class__)
        SecError.__init__(new, [d.with_file(file) for d in self.diagnostics])
        return new


class InvalidSEC(SecError, ValueError):
    """A document that was read but breaks the rules of a SEC."""


class ReadError(SecError, ValueError):
    """Input that cannot be read as a SEC at all (bad syntax, bad bytes, hostile file).

    ``ReadError("message", location=Location(file=..., line=...))`` for the
    usual single problem; ``ReadError.from_diagnostics([...])`` for several.
    """

    def __init__(self, message: str | Sequence[Diagnostic], location: Location | None = None, code: str = "unreadable"):
        if isinstance(message, str):
            diags: Iterable[Diagnostic] = [Diagnostic(code, message, Severity.ERROR, location or Location())]
        else:
            diags = message
        super().__init__(list(diags))

    @classmethod
    def from_diagnostics(cls, diagnostics: Sequence[Diagnostic]) -> "ReadError":
        return cls(list(diagnostics))

    @property
    def location(self) -> Location:
        return self.diagnostics[0].location if self.diagnostics else Location()


class WriteError(SecError, OSError):
    """An output that cannot be written (disk full, file too large, no permission, a folder in the way).

    Whatever was at the output before is left as it was.
    """

    def __init__(self, message: str | Sequence[Diagnostic], location: Location | None = None,
                 code: str = "cannot-write"):
        if isinstance(message, str):
            diags: Iterable[Diagnostic] = [Diagnostic(code, message, Severity.ERROR, location or Location())]
        else:
            diags = message
        SecError.__init__(self, list(diags))


class UsageError(SecError, ValueError):
    """A command line or call that asks for something impossible (unknown format or option, output = input).

    ``UsageError("message", file=..., option="--to")``: the location names the
    file concerned, or the option when no file is.
    """

    def __init__(self, message: str | Sequence[Diagnostic], *, file: str | None = None, option: str | None = None,
                 code: str = "usage"):
        if isinstance(message, str):
            where = Location(file=file, record=f"option {option}" if option else None)
            diags: Iterable[Diagnostic] = [Diagnostic(code, message, Severity.ERROR, where)]
        else:
            diags = message
        SecError.__init__(self, list(diags))
