"""``sec demo``: the toolkit's main job, end to end, on the paper's own examples."""

from __future__ import annotations

import sys
from pathlib import Path

import click

from ._common import handle_errors


@click.command()
@click.argument("directory", default="sec-demo", type=click.Path(file_okay=False))
@click.option("--color/--no-color", "colour", default=None, help="Colour the tables (default: on a terminal).")
@handle_errors
def demo(directory: str, colour: bool | None) -> None:
    """Write the six fundamental SECs (Fig. 7a) to DIRECTORY, validate and show them."""
    from ..document import dump, load
    from ..fundamental import fundamental_secs
    from ..validation import iter_errors
    from .core import render_table

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    use_colour = sys.stdout.isatty() if colour is None else colour
    failures = 0
    for name, sec in fundamental_secs().items():
        path = out / f"{sec.id}.json"
        dump(sec, path)
        back = load(path)
        errors = [d for d in iter_errors(back, file=str(path)) if d.is_error]
        failures += bool(errors)
        status = "valid" if not errors else f"INVALID ({len(errors)} errors)"
        click.echo(f"== {path}: {status}")
        click.echo(render_table(back, use_colour), color=use_colour)
        click.echo()
    click.echo(f"wrote {len(fundamental_secs())} SEC documents to {out}/")
    sys.exit(1 if failures else 0)
