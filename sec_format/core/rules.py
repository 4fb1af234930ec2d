"""Rule sets run by the validator after the structural checks.

A rule set is a function ``(sec) -> iterable of Diagnostic`` registered under a
name. The structural checks live in :mod:`sec_format.core.validation`; the rules of a
manipulation primitive and of a claimed manipulation (checked against the
ontology) register here, so ``iter_errors`` and ``sec validate`` pick them up
without knowing where they come from.
"""

from __future__ import annotations

from typing import Callable, Iterable, Iterator, Sequence

from .errors import Diagnostic
from .model import SEC

__all__ = ["Rule", "register", "registered", "DEFAULT_RULES", "run_rules"]

Rule = Callable[[SEC], Iterable[Diagnostic]]

_RULES: dict[str, Rule] = {}
#: rule sets run when the caller names none
DEFAULT_RULES: list[str] = []
#: modules that register rule sets when imported (loaded on first use)
_PROVIDERS: tuple[str, ...] = ("sec_format.recognition.primitive_rules", "sec_format.recognition.model_file")
_loaded = False


def register(name: str, default: bool = True) -> Callable[[Rule], Rule]:
    """Decorator: register a rule set under ``name`` (run by default unless ``default=False``)."""

    def deco(fn: Rule) -> Rule:
        _RULES[name] = fn
        if default and name not in DEFAULT_RULES:
            DEFAULT_RULES.append(name)
        return fn

    return deco


def _load_providers() -> None:
    global _loaded
    if _loaded:
        return
    _loaded = True
    import importlib

    for mod in _PROVIDERS:
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name != mod:
                raise


def registered() -> dict[str, Rule]:
    _load_providers()
    return dict(_RULES)


def run_rules(sec: SEC, names: Sequence[str] | None = None, *, warnings: bool = True) -> Iterator[Diagnostic]:
    """Diagnostics of the named rule sets (the defaults when ``names`` is None)."""
    _load_providers()
    for name in DEFAULT_RULES if names is None else names:
        try:
            rule = _RULES[name]
        except KeyError:
            raise KeyError(f"no rule set {name!r}; known: {', '.join(sorted(_RULES)) or 'none'}") from None
        for d in rule(sec):
            if warnings or d.is_error:
                yield d
