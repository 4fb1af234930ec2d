"""What every subcommand shares: reading inputs, reporting diagnostics, exit codes.

Exit codes: 0 success/valid, 1 invalid input, 2 unreadable input or usage error.
Problems go to stderr, one line each, naming the file and the place.
"""

from __future__ import annotations

import functools
import sys
from typing import Any, Callable, Iterable, TypeVar

import click

from ..errors import Diagnostic, InvalidSEC, ReadError, SecError

EXIT_OK, EXIT_INVALID, EXIT_UNREADABLE = 0, 1, 2

F = TypeVar("F", bound=Callable[..., Any])


def echo_diagnostics(diags: Iterable[Diagnostic], file: str | None = None) -> None:
    for d in diags:
        d = d.with_file(file)
        colour = "red" if d.is_error else "yellow"
        click.echo(f"{d.location}: {click.style(str(d.severity), fg=colour)}: {d.message} [{d.code}]", err=True)


def fail(message: str, code: int = EXIT_UNREADABLE) -> None:
    click.echo(f"sec: {message}", err=True)
    sys.exit(code)


def handle_errors(fn: F) -> F:
    """Turn the toolkit's exceptions into stderr lines and exit codes; tracebacks only with --debug."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        ctx = click.get_current_context(silent=True)
        debug = bool(ctx and ctx.find_root().obj and ctx.find_root().obj.get("debug"))
        try:
            return fn(*args, **kwargs)
        except (click.exceptions.Exit, click.ClickException, click.Abort, SystemExit, BrokenPipeError):
            raise
        except ReadError as exc:
            if debug:
                raise
            echo_diagnostics(exc.diagnostics)
            sys.exit(EXIT_UNREADABLE)
        except InvalidSEC as exc:
            if debug:
                raise
            echo_diagnostics(exc.diagnostics)
            sys.exit(EXIT_INVALID)
        except SecError as exc:
            if debug:
                raise
            echo_diagnostics(exc.diagnostics)
            sys.exit(EXIT_INVALID)
        except (ValueError, OSError, KeyError) as exc:
            if debug:
                raise
            msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
            if isinstance(exc, OSError) and exc.filename:
                msg = f"{exc.filename}: {exc.strerror or exc}"
            fail(str(msg))
        except Exception as exc:
            if debug:
                raise
            fail(f"internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)")

    return wrapper  # type: ignore[return-value]


def read_sec(path: str, fmt: str | None = None, **options: Any) -> Any:
    """A SEC from any supported file, errors naming the file."""
    from ..converters.registry import read

    try:
        return read(path, fmt, **options)
    except SecError as exc:
        raise exc.with_file(path) from None


def progress(items: list[Any], label: str) -> Any:
    """A progress bar on a terminal, nothing otherwise."""
    if sys.stderr.isatty() and len(items) > 1:
        return click.progressbar(items, label=label, file=sys.stderr)
    return _Plain(items)


class _Plain:
    def __init__(self, items: list[Any]) -> None:
        self.items = items

    def __enter__(self) -> list[Any]:
        return self.items

    def __exit__(self, *exc: object) -> None:
        return None
