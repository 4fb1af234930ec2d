"""What every subcommand shares: reading inputs, reporting diagnostics, exit codes.

Every problem is printed on stderr as one line of one form (README, "Error lines")::

    FILE[:LINE[:COLUMN]][, place...]: severity: message [code]

where FILE is the file concerned, or the command (``sec convert``) when the
problem is not in a file. Control characters are escaped. ``--quiet`` drops
warnings, ``--max-errors N`` stops after N lines and counts the rest.
"""

from __future__ import annotations

import functools
import inspect
import os
import sys
from pathlib import Path
from typing import Any, Callable, Iterable, NoReturn, TypeVar

import click

from ..errors import Diagnostic, Location, ReadError, SecError, Severity, UsageError, WriteError
from ..terminal import escape, plural, use_colour

EXIT_OK, EXIT_INVALID, EXIT_UNREADABLE = 0, 1, 2
#: a command line that asks for something impossible (sysexits EX_USAGE)
EXIT_USAGE = 64
#: a bug in the toolkit, never an input problem (EX_SOFTWARE)
EXIT_INTERNAL = 70
#: an output that cannot be written; what was there is kept (EX_CANTCREAT)
EXIT_CANTWRITE = 73
EXIT_INTERRUPTED = 130

#: The documented exit codes (README "Exit codes", ``sec --help``); nothing else is ever returned.
EXIT_CODES: dict[int, str] = {
    EXIT_OK: "success; every input valid",
    EXIT_INVALID: "an input was read but is not a valid SEC (or --strict and it has warnings)",
    EXIT_UNREADABLE: "an input cannot be read: missing, not the format, damaged, too large",
    EXIT_USAGE: "usage error: unknown option or format, bad option value, output is an input (see --force)",
    EXIT_INTERNAL: "internal error: a bug in sec, please report it (--debug shows the traceback)",
    EXIT_CANTWRITE: "an output cannot be written (no space, no permission, too large); nothing was replaced",
    EXIT_INTERRUPTED: "interrupted (Ctrl-C)",
}

#: Lines printed by default before the rest are only counted.
DEFAULT_MAX_ERRORS = 200

F = TypeVar("F", bound=Callable[..., Any])


class _Report:
    """Per-command state of the error lines: the cap, the quiet switch, what was left out."""

    def __init__(self) -> None:
        self.quiet = False
        self.max_errors = DEFAULT_MAX_ERRORS
        self.shown = 0
        self.hidden_errors = 0
        self.hidden_warnings = 0


def _report() -> _Report:
    ctx = click.get_current_context(silent=True)
    if ctx is None:
        return _Report()
    rep = ctx.meta.get("sec.report")
    if rep is None:
        rep = ctx.meta["sec.report"] = _Report()
    return rep


def _place() -> str:
    ctx = click.get_current_context(silent=True)
    return ctx.command_path if ctx is not None else "sec"


def format_diagnostic(d: Diagnostic, colour: bool = False) -> str:
    """One error line, control characters escaped."""
    severity = str(d.severity)
    if colour:
        severity = click.style(severity, fg="red" if d.is_error else "yellow")
    where = escape(d.location) if (d.location.file or str(d.location) != "<input>") else escape(_place())
    return f"{where}: {severity}: {escape(d.message)} [{escape(d.code)}]"


def echo_diagnostics(diags: Iterable[Diagnostic], file: str | None = None) -> None:
    """Print diagnostics on stderr, honouring ``--quiet`` and ``--max-errors``."""
    rep = _report()
    colour = use_colour(sys.stderr)
    for d in diags:
        d = d.with_file(file)
        if rep.quiet and not d.is_error:
            continue
        if rep.max_errors and rep.shown >= rep.max_errors:
            if d.is_error:
                rep.hidden_errors += 1
            else:
                rep.hidden_warnings += 1
            continue
        rep.shown += 1
        click.echo(format_diagnostic(d, colour), err=True, color=colour)


def warn(message: str, file: str | None = None, code: str = "warning", **where: Any) -> None:
    """A warning line in the one form (silenced by ``--quiet``)."""
    echo_diagnostics([Diagnostic(code, message, Severity.WARNING, Location(file=file, **where))])


def error_line(message: str, code: str = "error", file: str | None = None, **where: Any) -> None:
    """An error line in the one form (the caller decides the exit code)."""
    echo_diagnostics([Diagnostic(code, message, Severity.ERROR, Location(file=file, **where))])


def max_errors() -> int | None:
    """The command's ``--max-errors`` (None: no limit), for checks that can stop early."""
    return _report().max_errors or None


def _flush_report() -> None:
    rep = _report()
    if rep.hidden_errors or rep.hidden_warnings:
        parts = []
        if rep.hidden_errors:
            parts.append(plural(rep.hidden_errors, "error"))
        if rep.hidden_warnings:
            parts.append(plural(rep.hidden_warnings, "warning"))
        click.echo(f"{escape(_place())}: note: {' and '.join(parts)} more not shown "
                   f"(--max-errors {rep.max_errors}; 0 shows all) [max-errors]", err=True)
        rep.hidden_errors = rep.hidden_warnings = 0


def fail(message: str, code: int = EXIT_UNREADABLE, file: str | None = None, diag_code: str | None = None) -> NoReturn:
    """Print one error line (naming ``file``, or the command) and exit with ``code``."""
    default = {EXIT_USAGE: "usage", EXIT_INTERNAL: "internal", EXIT_CANTWRITE: "cannot-write"}.get(code, "error")
    echo_diagnostics([Diagnostic(diag_code or default, message, Severity.ERROR, Location(file=file))])
    _flush_report()
    sys.exit(code)


def _set_max_errors(ctx: click.Context, _param: click.Parameter, value: int | None) -> None:
    if value is not None:
        _report().max_errors = value


def _set_quiet(ctx: click.Context, _param: click.Parameter, value: bool) -> None:
    if value:
        _report().quiet = True


def _set_force(ctx: click.Context, _param: click.Parameter, value: bool) -> None:
    if value:
        ctx.meta["sec.force"] = True


def force_option(fn: F) -> F:
    """``--force``: allow an output that is one of the inputs (otherwise refused, exit 64)."""
    return click.option("--force", is_flag=True, expose_value=False, callback=_set_force,
                        help="Write the output even if it is one of the inputs.")(fn)  # type: ignore[return-value]


def note_input(path: str | os.PathLike[str]) -> None:
    """Remember ``path`` as an input of this command: no output may replace it without ``--force``."""
    ctx = click.get_current_context(silent=True)
    if ctx is not None and os.fspath(path) != "-":
        ctx.meta.setdefault("sec.inputs", []).append(os.fspath(path))


def _refuse_inputs(name: str, target: Path, folder: bool) -> None:
    """The output guard: an output that is (or, for a folder, holds) one of the inputs is refused."""
    ctx = click.get_current_context(silent=True)
    if ctx is None or ctx.meta.get("sec.force") or name == "-":
        return
    for inp in ctx.meta.get("sec.inputs", []):
        try:
            same = target.exists() and os.path.samefile(inp, target)
            inside = folder and target.is_dir() and Path(os.path.realpath(inp)).is_relative_to(target)
        except OSError:
            continue
        if same or inside:
            what = "is" if same else "holds"
            raise UsageError(f"the output {what} the input {inp}; give --force to replace it", file=name,
                             code="output-is-input")


def exit_code(exc: SecError) -> int:
    """The documented exit code of a toolkit exception (InvalidSEC and the rest: 1)."""
    for cls, code in ((UsageError, EXIT_USAGE), (WriteError, EXIT_CANTWRITE), (ReadError, EXIT_UNREADABLE)):
        if isinstance(exc, cls):
            return code
    return EXIT_INVALID


def handle_errors(fn: F) -> F:
    """Turn the toolkit's exceptions into error lines and exit codes; tracebacks only with --debug.

    Also gives the command ``--max-errors N`` and (unless it has its own)
    ``-q/--quiet``, and refuses outputs that are one of the inputs read.
    """
    own_quiet = "quiet" in inspect.signature(fn).parameters

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from ..atomic import output_guard

        ctx = click.get_current_context(silent=True)
        debug = bool(ctx and ctx.find_root().obj and ctx.find_root().obj.get("debug"))
        if own_quiet and kwargs.get("quiet"):
            _report().quiet = True
        try:
            with output_guard(_refuse_inputs):
                return fn(*args, **kwargs)
        except (click.exceptions.Exit, click.ClickException, click.Abort, SystemExit, BrokenPipeError,
                KeyboardInterrupt):
            raise
        except SecError as exc:
            if debug:
                raise
            echo_diagnostics(exc.diagnostics)
            sys.exit(exit_code(exc))
        except OSError as exc:
            if debug:
                raise
            fail(f"{exc.strerror or exc}", EXIT_UNREADABLE, file=exc.filename, diag_code="io")
        except ValueError as exc:
            if debug:
                raise
            fail(str(exc), EXIT_UNREADABLE)
        except Exception as exc:
            if debug:
                raise
            fail(f"internal error: {type(exc).__name__}: {exc} (a bug: run with --debug for a traceback)",
                 EXIT_INTERNAL)
        finally:
            _flush_report()

    params = [
        click.Option(["--max-errors"], type=click.IntRange(min=0), default=None, expose_value=False,
                     callback=_set_max_errors, metavar="N", is_eager=True,
                     help=f"Print at most N error and warning lines, then count the rest "
                          f"[default: {DEFAULT_MAX_ERRORS}; 0: no limit]."),
    ]
    if not own_quiet:
        params.append(click.Option(["-q", "--quiet"], is_flag=True, expose_value=False, callback=_set_quiet,
                                   is_eager=True, help="Print no warnings."))
    wrapper.__click_params__ = params  # type: ignore[attr-defined]
    return wrapper  # type: ignore[return-value]


def read_sec(path: str, fmt: str | None = None, **options: Any) -> Any:
    """A SEC from any supported file (``-``: standard input), errors naming the file."""
    from ..converters.registry import read

    note_input(path)
    try:
        return read(path, fmt, **options)
    except SecError as exc:
        raise exc.with_file(path) from None


def echo(text: str, err: bool = False) -> None:
    """Print text composed by the CLI, with every control character that came from the data escaped."""
    from ..terminal import escape_lines

    click.echo(escape_lines(text), err=err)


def _on_terminal() -> bool:
    try:
        return sys.stderr.isatty()
    except (AttributeError, ValueError):
        return False


def progress(items: list[Any], label: str) -> Any:
    """A progress bar on a terminal, nothing otherwise."""
    if _on_terminal() and len(items) > 1:
        return click.progressbar(items, label=label, file=sys.stderr)
    return _Plain(items)


class steps:
    """A progress bar over the ``n`` steps of one long job (read, compute, write) on a terminal.

    ``with steps(2, "converting") as step: ...; step(); ...; step()``
    """

    def __init__(self, n: int, label: str) -> None:
        self.bar = click.progressbar(length=n, label=label, file=sys.stderr) if _on_terminal() else None

    def __enter__(self) -> Callable[[], None]:
        if self.bar is None:
            return lambda: None
        bar = self.bar.__enter__()
        return lambda: bar.update(1)

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.__exit__(None, None, None)


class _Plain:
    def __init__(self, items: list[Any]) -> None:
        self.items = items

    def __enter__(self) -> list[Any]:
        return self.items

    def __exit__(self, *exc: object) -> None:
        return None
