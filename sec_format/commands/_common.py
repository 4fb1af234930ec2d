"""What every subcommand shares: reading inputs, reporting diagnostics, exit codes.

Every problem is printed on stderr as one line of one form (README, "Error lines")::

    FILE[:LINE[:COLUMN]][, place...]: severity: message [code]

where FILE is the file concerned, or the command (``sec convert``) when the
problem is not in a file. Control characters are escaped. ``--quiet`` drops
warnings, ``--max-errors N`` stops after N lines and counts the rest.
"""

from __future__ import annotations

import contextlib
import functools
import inspect
import os
import sys
import warnings
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, NoReturn, TypeVar

import click

from ..core.errors import Diagnostic, Location, ReadError, SecError, Severity, UsageError, WriteError
from ..core.terminal import escape, plural, use_colour
from ._help import (EXIT_BROKEN_PIPE, EXIT_CANTWRITE, EXIT_CODES, EXIT_INTERNAL, EXIT_INTERRUPTED, EXIT_INVALID, EXIT_OK,  # noqa: F401
                    EXIT_UNREADABLE, EXIT_USAGE, epilog)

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


@contextlib.contextmanager
def warnings_as_lines(file: str | None = None, code: str = "warning") -> Iterator[None]:
    """Python warnings raised inside (matplotlib's missing glyphs, ...) as warning lines of the one form, each once.

    Left alone, the ``warnings`` module prints ``FILE:LINE: UserWarning: ...`` and
    the source line of the toolkit that raised it, raw.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    seen: set[str] = set()
    for w in caught:
        text = " ".join(str(w.message).split())
        if text not in seen:
            seen.add(text)
            warn(text, file=file, code=code)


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


def broken_pipe() -> NoReturn:
    """End silently with 141 because the reader of standard output went away, as ``cat big | head`` does.

    Whatever is still buffered for stdout goes to ``/dev/null``, so the exit
    prints no ``BrokenPipeError`` either. (Output that fitted in the pipe before
    the reader left ends with 0, as with coreutils.)
    """
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # no descriptor behind sys.stdout (tests)
        pass
    sys.exit(EXIT_BROKEN_PIPE)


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
        from ..core.atomic import output_guard

        ctx = click.get_current_context(silent=True)
        debug = bool(ctx and ctx.find_root().obj and ctx.find_root().obj.get("debug"))
        if own_quiet and kwargs.get("quiet"):
            _report().quiet = True
        try:
            with output_guard(_refuse_inputs):
                return fn(*args, **kwargs)
        except BrokenPipeError:
            broken_pipe()
        except (click.exceptions.Exit, click.ClickException, click.Abort, SystemExit, KeyboardInterrupt):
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


def detect_format(path: str, for_writing: bool = False) -> Any:
    """The format of ``path`` from its name (:func:`~sec_format.converters.registry.detect`), in the CLI's words:
    a name that tells nothing says ``give --from`` (or ``--to``), not the library's ``pass format=``."""
    from ..converters.registry import detect

    return detect(path, for_writing=for_writing, hint="give --to" if for_writing else "give --from")


def read_sec(path: str, fmt: str | None = None, **options: Any) -> Any:
    """A SEC from any supported file (``-``: standard input), errors naming the file."""
    from ..converters.registry import read

    note_input(path)
    try:
        if fmt is None and path != "-":
            fmt = detect_format(path).name
        return read(path, fmt, **options)
    except SecError as exc:
        raise exc.with_file(path) from None


def echo(text: str, err: bool = False) -> None:
    """Print text composed by the CLI, with every control character that came from the data escaped."""
    from ..core.terminal import escape_lines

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


# ------------------------------------------------------------------ one vocabulary of options
#: ``--format`` choices of the commands that report one record per input (their batch mode streams ``jsonl``)
RECORD_FORMATS = ("text", "json", "jsonl")


def format_option(*choices: str, dest: str = "out_format", help: str | None = None,
                  deprecated: dict[str, str] | None = None) -> Callable[[F], F]:
    """``--format`` with ``choices`` (the first is the default): how the command reports on stdout.

    Every command spells the choice of its report this way (never ``--json``);
    ``deprecated`` maps old values to new ones, accepted with a warning line.
    """
    if help is None:
        help = "Report as text lines, or as one JSON document"
        if "jsonl" in choices:
            help = ("Report as text lines, one JSON array (json), or JSON Lines, one record per input as it is "
                    "done (jsonl) [default: text; jsonl with --results or --scheduler]")
        help += "."
    kind: click.Choice = AliasedChoice(choices, deprecated) if deprecated else click.Choice(choices)
    return click.option("--format", dest, type=kind, default=choices[0], show_default="jsonl" not in choices,
                        help=help)


def deprecation(old: str, new: str) -> None:
    """The one warning line of an old spelling that still works for a release."""
    warn(f"{old} is deprecated and will be removed in the next release; use {new}", code="deprecated-option")


class AliasedChoice(click.Choice):
    """A choice that also accepts old values (not listed, not completed), each with a deprecation line."""

    def __init__(self, choices: Iterable[str], deprecated: dict[str, str]) -> None:
        super().__init__(list(choices))
        self.deprecated = dict(deprecated)

    def convert(self, value: Any, param: click.Parameter | None, ctx: click.Context | None) -> Any:
        if isinstance(value, str) and value in self.deprecated:
            name = param.opts[0] if param is not None and param.opts else "the option"
            deprecation(f"{name} {value}", f"{name} {self.deprecated[value]}")
            return self.deprecated[value]
        return super().convert(value, param, ctx)


def deprecated_option(old: str, new: str, dest: str, value: Any = None) -> Callable[[F], F]:
    """A hidden old spelling ``old`` of option ``new`` (parameter ``dest``), kept one release.

    With ``value``, ``old`` is a flag meaning ``dest=value`` (``--json`` for
    ``--format json``); else it takes the value ``new`` takes. Either way a
    warning line ``COMMAND: warning: OLD is deprecated ... [deprecated-option]``.
    """
    key = "_deprecated_" + old.lstrip("-").replace("-", "_")

    def decorate(fn: F) -> F:
        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            given = kwargs.pop(key, None)
            if given not in (None, False):
                deprecation(old, f"{new} {value}" if value is not None else new)
                kwargs[dest] = value if value is not None else given
            return fn(*args, **kwargs)

        flag = {"is_flag": True, "default": False} if value is not None else {"default": None}
        return click.option(old, key, hidden=True, expose_value=True, **flag)(wrapper)  # type: ignore[return-value]

    return decorate


def complete_formats(which: str) -> Callable[[click.Context, click.Parameter, str], list[Any]]:
    """Shell completion of ``--to`` (``which="writer"``) or ``--from`` (``"reader"``): the registry's formats."""

    def complete(ctx: click.Context, param: click.Parameter, incomplete: str) -> list[Any]:
        from click.shell_completion import CompletionItem

        from ..converters.registry import FORMATS

        return [CompletionItem(f.name, help=f.description) for f in FORMATS
                if getattr(f, which) is not None and f.name.startswith(incomplete)]

    return complete
