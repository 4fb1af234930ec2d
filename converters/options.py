"""The options readers and writers accept, declared once and checked in one place.

``sec convert -O key=value`` and ``sec_format.write(sec, path, key=value)`` both
go through :func:`check_options`: an unknown name or a value of the wrong kind
is a :class:`~sec_format.core.errors.UsageError` that names the option and says
what it accepts, for every format alike.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from ..core.errors import UsageError

__all__ = ["Option", "check_options", "parse_pairs", "describe"]


@dataclass(frozen=True)
class Option:
    """One reader or writer option: its name, kind (``bool``, ``int``, ``choice``) and what it does."""

    name: str
    kind: str
    help: str
    choices: tuple[str, ...] = ()
    minimum: int | None = None

    def accepts(self) -> str:
        if self.kind == "bool":
            return "true or false"
        if self.kind == "int":
            return "an integer" + (f" >= {self.minimum}" if self.minimum is not None else "")
        if self.kind == "choice":
            return "one of " + ", ".join(self.choices)
        return "text"

    def convert(self, value: Any, where: str) -> Any:
        """``value`` (text from the command line, or a Python value) as this option's kind."""
        bad = UsageError(f"{where} option {self.name}={value!r}: expected {self.accepts()}", option="-O",
                         code="bad-option")
        if self.kind == "bool":
            if isinstance(value, bool):
                return value
            text = str(value).strip().lower()
            if text in ("true", "yes", "on", "1"):
                return True
            if text in ("false", "no", "off", "0"):
                return False
            raise bad
        if self.kind == "int":
            if isinstance(value, bool):
                raise bad
            try:
                number = value if isinstance(value, int) else int(str(value).strip().replace("_", ""), 0)
            except ValueError:
                raise bad from None
            if self.minimum is not None and number < self.minimum:
                raise bad
            return number
        if self.kind == "choice":
            text = str(value).strip().lower()
            if text not in self.choices:
                raise bad
            return text
        return str(value)


def describe(options: Mapping[str, Option]) -> str:
    """``name (accepts)`` for each option, or ``none``."""
    return ", ".join(f"{o.name} ({o.accepts()})" for o in options.values()) or "none"


def check_options(given: Mapping[str, Any], accepted: Mapping[str, Option], where: str) -> dict[str, Any]:
    """``given`` converted to the declared kinds; a :class:`UsageError` for anything not declared."""
    out: dict[str, Any] = {}
    for key, value in given.items():
        name = key.replace("-", "_")
        opt = accepted.get(name)
        if opt is None:
            accepts = f"it accepts: {describe(accepted)}" if accepted else "it takes no options"
            raise UsageError(f"the {where} has no option {key!r}; {accepts}",
                             option="-O", code="bad-option")
        out[name] = opt.convert(value, f"the {where}")
    return out


def parse_pairs(pairs: tuple[str, ...] | list[str]) -> dict[str, str]:
    """``KEY=VALUE`` items as a dict of text values (checked later against the format)."""
    out: dict[str, str] = {}
    for item in pairs:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise UsageError(f"{item!r} is not KEY=VALUE", option="-O", code="bad-option")
        out[key.strip()] = value
    return out
