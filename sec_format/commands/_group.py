"""The click group every ``sec`` command group uses: help when called bare, a hint for a mistyped command.

Kept apart from the command modules (it imports only click and the standard library) so that the
top-level ``sec`` group can use it without importing any command.
"""

from __future__ import annotations

from typing import Any

import click
from click.exceptions import NoArgsIsHelpError


class HelpfulGroup(click.Group):
    """A group that prints its help (exit 0) when given no subcommand, like git and cargo, and suggests the
    closest command names for an unknown one, as click already does for unknown options."""

    def command_names(self, ctx: click.Context) -> list[str]:
        """The names a mistyped command is compared with (cheap: no command is imported for it)."""
        return self.list_commands(ctx)

    def parse_args(self, ctx: click.Context, args: list[str]) -> list[str]:
        try:
            return super().parse_args(ctx, args)
        except NoArgsIsHelpError:
            click.echo(ctx.get_help(), color=ctx.color)
            raise click.exceptions.Exit(0) from None

    def resolve_command(self, ctx: click.Context, args: list[str]) -> tuple[str | None, click.Command | None, list[str]]:
        name = args[0] if args else ""
        if name and not name.startswith("-") and self.get_command(ctx, name) is None:
            import difflib

            hint = difflib.get_close_matches(name, self.command_names(ctx), n=3, cutoff=0.6)
            if hint:
                shown = " or ".join(repr(h) for h in hint)
                ctx.fail(f"No such command {name!r}. (Did you mean {shown}?)")
        return super().resolve_command(ctx, args)


def group(**attrs: Any) -> Any:
    """``@click.group`` with :class:`HelpfulGroup`."""
    return click.group(cls=HelpfulGroup, **attrs)
