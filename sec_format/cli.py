"""The ``sec`` command.

Subcommands live in :mod:`sec_format.commands` and are imported only when
invoked (or listed by ``--help``), so ``sec --version`` starts as fast as click.
"""

from __future__ import annotations

import importlib
import sys
from typing import Any

import click

from ._version import __version__
from .commands._group import HelpfulGroup
from .commands._help import epilog

#: command name -> "module:attribute"
COMMANDS: dict[str, str] = {
    "validate": "sec_format.commands.core:validate",
    "show": "sec_format.commands.core:show",
    "convert": "sec_format.commands.core:convert",
    "demo": "sec_format.commands.demo:demo",
    "ontology": "sec_format.commands.ontology:ontology",
    "query": "sec_format.commands.ontology:query",
    "classify": "sec_format.commands.recognition:classify",
    "similarity": "sec_format.commands.compare:similarity",
    "learn": "sec_format.commands.compare:learn",
    "matrix": "sec_format.commands.compare:matrix",
    "render": "sec_format.commands.recognition:render",
    "extract": "sec_format.commands.mcap:extract",
    "evaluate": "sec_format.commands.evaluate:evaluate",
    "demonstrate": "sec_format.commands.execution:demonstrate",
    "anchors": "sec_format.commands.execution:anchors",
    "plan": "sec_format.commands.execution:plan",
    "simulate": "sec_format.commands.execution:simulate",
    "scene": "sec_format.commands.execution:scene",
    "store": "sec_format.commands.store:store",
}


#: command name -> the first paragraph of its help, what ``sec --help`` lists (so listing imports no command;
#: tests/test_startup.py checks each against the command's own help)
SUMMARIES: dict[str, str] = {
    "anchors": "Show the spatial anchors of MODEL, or compute them from OBSERVATIONS (step 6B).",
    "classify": "Recognise the type, goal category and instantiations of each SEC FILE (SPEC sections 3-6).",
    "convert": "Convert a SEC between formats; the TARGET is replaced atomically or left untouched.",
    "demo": "Write the ontology's prototype SECs to DIRECTORY, validate and classify them, draw the matrix.",
    "demonstrate": "Record scripted demonstrations of ACTION in MuJoCo (random seeded scenes) as MCAP logs.",
    "evaluate": "Cross-validate recognition on DATA: a folder of class folders (MANIAC layout) or a CSV of path,label.",
    "extract": "Extract a SEC from the contact or pose streams of an MCAP LOG.",
    "learn": "Learn a model of one manipulation from several observations (Fig. 8, steps 5A and 5B).",
    "matrix": "Similarity matrix of SEC files, like the paper's figure 9 (labels from each file's label, id or name).",
    "ontology": "The manipulation ontology: summary, reasoner check, export.",
    "plan": "Plan the hand motions that perform MODEL in a new scene (steps 7-10).",
    "query": "Run SPARQL on the ontology: a query string, a .rq file, or --name NAME.",
    "scene": "Write a valid random scene for ACTION (schemas/scene.schema.json), for `sec plan --scene`.",
    "render": "Draw a SEC as in the paper's figure 1: the event-chain table and one graph per key event.",
    "show": "Print a SEC as a table like the paper's figures.",
    "similarity": "Similarity of two SECs: spatial, temporal and combined, each in [0, 1].",
    "simulate": "Run PLAN in the MuJoCo simulator and check the executed SEC against the plan's.",
    "store": "Corpora of SECs in a SPARQL store: one named graph per document, the ontology beside them.",
    "validate": "Check SEC files; exit 0 if all are valid, 1 if any is invalid, 2 if any cannot be read.",
}


def _usage_exit(exc: click.UsageError) -> click.UsageError:
    """A usage error exits 64 (not 2, which means unreadable input) and prints its line in the one form."""
    from .commands._common import EXIT_USAGE
    from .core.terminal import escape

    setattr(exc, "exit_code", EXIT_USAGE)  # this instance only: click's class default is 2

    def show(file: Any = None) -> None:
        ctx = exc.ctx
        if ctx is not None:
            click.echo(ctx.get_usage(), err=True)
            click.echo(f"Try '{ctx.command_path} {ctx.help_option_names[0]}' for help.", err=True)
        where = ctx.command_path if ctx is not None else "sec"
        click.echo(f"{escape(where)}: error: {escape(exc.format_message())} [usage]", err=True)

    exc.show = show  # type: ignore[method-assign]
    return exc


def _interrupted() -> None:
    click.echo("sec: error: interrupted [interrupted]", err=True)
    sys.exit(130)


class LazyGroup(HelpfulGroup):
    """A click group whose commands are imported on first use."""

    def make_context(self, *args: Any, **kwargs: Any) -> click.Context:
        try:
            return super().make_context(*args, **kwargs)
        except click.UsageError as exc:
            raise _usage_exit(exc) from None

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except click.UsageError as exc:
            raise _usage_exit(exc) from None
        except KeyboardInterrupt:
            _interrupted()

    def command_names(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        """The command list of ``sec --help`` from :data:`SUMMARIES`, shortened by click's own rule, so that
        the help imports no command module (it used to import all of them, doubling the start time)."""
        names = sorted(COMMANDS)
        limit = formatter.width - 6 - max(map(len, names))
        rows = []
        for n in names:  # a command without a summary here is loaded for its own (slower, never left out)
            cmd = click.Command(n, help=SUMMARIES[n]) if n in SUMMARIES else self._load(n, quiet=True)
            if cmd is not None:
                rows.append((n, cmd.get_short_help_str(limit)))
        with formatter.section("Commands"):
            formatter.write_dl(rows)

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(name for name in COMMANDS if self._load(name, quiet=True) is not None)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        return self._load(cmd_name, quiet=False)

    def _load(self, name: str, quiet: bool) -> click.Command | None:
        target = COMMANDS.get(name)
        if target is None:
            return None
        module, _, attr = target.partition(":")
        try:
            cmd = getattr(importlib.import_module(module), attr)
        except (ModuleNotFoundError, AttributeError) as exc:
            if quiet:
                return None
            raise click.UsageError(f"command {name!r} is not available in this installation ({exc})") from None
        return cmd if isinstance(cmd, click.Command) else None


_EPILOG = epilog(
    "sec validate tests/data/fundamental", "sec show tests/data/fundamental/hide.json",
    "sec convert x.json x.ttl", "sec COMMAND --help",
    notes="\b\nError lines (stderr): FILE[:LINE][, place]: severity: message [code]\n"
          "'-' is standard input or output. Shell completion: eval \"$(_SEC_COMPLETE=bash_source sec)\"")


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]}, epilog=_EPILOG)
@click.version_option(__version__, "--version", "-V", prog_name="sec", message="%(prog)s %(version)s")
@click.option("--debug", is_flag=True, help="Show tracebacks for unexpected errors.")
@click.pass_context
def cli(ctx: click.Context, debug: bool) -> None:
    """Semantic Event Chains: validate, show, convert, classify and compare manipulations."""
    ctx.ensure_object(dict)
    ctx.obj["debug"] = debug


def main(argv: list[str] | None = None) -> Any:
    """Entry point of the ``sec`` console script."""
    debug = "--debug" in (argv if argv is not None else sys.argv[1:])
    try:
        return cli.main(args=argv, prog_name="sec", standalone_mode=True)
    except BrokenPipeError:  # `sec show x | head`: the reader went away, nothing to report
        from .commands._common import broken_pipe

        broken_pipe()
    except KeyboardInterrupt:
        _interrupted()
    except Exception as exc:  # pragma: no cover - last line of defence
        if debug:
            raise
        click.echo(f"sec: error: internal error: {type(exc).__name__}: {exc} (a bug: run with --debug for a "
                   "traceback) [internal]", err=True)
        sys.exit(70)


if __name__ == "__main__":  # pragma: no cover
    main()
