"""What the public functions accept where they take a SEC: a :class:`~sec_format.core.model.SEC` or a path to one.

``sf.classify("take-down.json")`` reads the file as :func:`sec_format.read`
would (any readable format, by its name); anything else is a ``TypeError``
that names the accepted types, instead of an ``AttributeError`` from deep
inside. Functions that take several SECs accept any iterable of them, but
not one path on its own (a string is iterable too: its characters are no SECs).
"""

from __future__ import annotations

import os
from typing import Callable, Iterable, Union

from .model import SEC

__all__ = ["SecSource", "as_sec", "as_secs"]

#: what a public function takes where it needs a SEC
SecSource = Union[SEC, str, bytes, "os.PathLike[str]"]

#: the module that reads every format (a higher layer; see :func:`_read`)
_FORMATS = "sec_format.converters.registry"

_ACCEPTED = "a SEC or a path to a SEC file (str, bytes or os.PathLike)"


def as_sec(value: object, function: str, what: str = "sec") -> SEC:
    """``value`` as a SEC: itself, or read from the path it is; a TypeError naming ``function`` otherwise."""
    if isinstance(value, SEC):
        return value
    if isinstance(value, (str, bytes, os.PathLike)):
        return _read(os.fsdecode(value))
    raise TypeError(f"{function}() takes {_ACCEPTED} as {what}, not {type(value).__name__}")


def _read(path: str) -> SEC:
    """``path`` read by the format registry, which sits above the core: named here by module, the one way the
    core reaches up (as :mod:`.rules` names the rule sets of higher layers), so that the model does not depend
    on the formats and ``sf.classify("x.json")`` still reads any format ``sf.read`` reads."""
    import importlib

    read: Callable[[str], SEC] = importlib.import_module(_FORMATS).read
    return read(path)


def as_secs(values: object, function: str, what: str = "secs") -> list[SEC]:
    """Each of ``values`` (an iterable of SECs or paths) through :func:`as_sec`."""
    if isinstance(values, (SEC, str, bytes, os.PathLike)) or not isinstance(values, Iterable):
        raise TypeError(f"{function}() takes an iterable of SECs or paths as {what} (each {_ACCEPTED}), "
                        f"not {type(values).__name__}")
    return [as_sec(v, function, f"an item of {what}") for v in values]
