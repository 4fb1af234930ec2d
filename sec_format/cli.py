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
    "store": "sec_format.commands.store:store",
}


class LazyGroup(click.Group):
    """A click group whose commands are imported on first use."""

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


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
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
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        sys.exit(1)
    except KeyboardInterrupt:
        click.echo("sec: interrupted", err=True)
        sys.exit(130)
    except Exception as exc:  # pragma: no cover - last line of defence
        if debug:
            raise
        click.echo(f"sec: internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)", err=True)
        sys.exit(2)


if __name__ == "__main__":  # pragma: no cover
    main()
