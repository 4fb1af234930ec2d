"""``sec extract``: a SEC from a raw MCAP log of contact frames or entity poses."""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any, Callable

import click

from ..core.terminal import escape

from ._batch import Task, batch_options, extract_one
from ._common import (RECORD_FORMATS, complete_formats, epilog, force_option, format_option, handle_errors, note_input,
                      plural, warn)
from .core import refuse_stdout_report, report_outputs
from ._shared import _geometry, extraction_record


def _extract_task(kw: dict[str, Any]) -> Task:
    """The batch task of ``sec extract`` (registered through ``batch_options``)."""
    from ..converters.registry import get_format

    fmt = get_format(kw.get("to_format") or "json")
    opts = {k: kw[k] for k in ("topic", "hand", "background", "min_duration", "tolerance", "max_age", "recover")}
    opts["geometry"] = _geometry(kw.get("geometry"))
    return Task(extract_one, {"out_format": fmt.name, **opts}, suffix=fmt.extensions[0],
                text=lambda r, kw: None if kw.get("quiet") else print_extraction(r))


@click.command(epilog=epilog(
    "sec extract run.mcap -o run.json",
    "sec extract run.mcap -o run.json --topic /gripper/contacts --hand gripper --background table",
    "sec extract tracked.mcap -o tracked.json --tolerance 0.003 --min-duration 0.2",
    "sec extract crashed.mcap -o partial.json --recover --format json",
    "sec extract 'runs/**/*.mcap' --output-dir secs/ --workers 2 --results runs.jsonl"))
@batch_options("extract", task=_extract_task, inputs=("logs",), outputs=True)
@click.argument("logs", nargs=-1, metavar="LOG", type=click.Path())
@click.option("-o", "--output", metavar="OUT",
              help="Where to write the SEC (format from the name, e.g. OUT.json; '-' for JSON on stdout).")
@click.option("--to", "to_format", metavar="FORMAT", shell_complete=complete_formats("writer"),
              help="Output format (default: from the output name).")
@format_option(*RECORD_FORMATS)
@click.option("--topic", default="/contacts", show_default=True, metavar="TOPIC", help="Topic of the sec.ContactFrame stream.")
@click.option("--hand", multiple=True, metavar="ID", help="Entity that is a hand (repeatable; overrides sec.roles).")
@click.option("--background", multiple=True, metavar="ID", help="Entity that is background (repeatable).")
@click.option("--min-duration", type=float, default=0.1, show_default=True, metavar="S",
              help="A change must last this many seconds to be a key event (flicker filter).")
@click.option("--tolerance", type=float, default=0.005, show_default=True, metavar="M",
              help="Pose streams: surfaces closer than this many metres touch.")
@click.option("--geometry", metavar="JSON|FILE",
              help='Pose streams: entity shapes, e.g. \'{"hand": {"shape": "sphere", "radius": 0.04}}\' '
                   "(overrides the sec.geometry metadata record).")
@click.option("--max-age", type=float, metavar="S",
              help="Pose streams: an entity whose latest pose is older than this is absent.")
@click.option("--recover", is_flag=True, help="Read what is complete in a truncated or damaged log.")
@click.option("-q", "--quiet", is_flag=True, help="No summary line and no warnings on stderr.")
@force_option
@handle_errors
def extract(logs: tuple[str, ...], output: str | None, to_format: str | None, out_format: str, topic: str,
            hand: tuple[str, ...], background: tuple[str, ...], min_duration: float, tolerance: float,
            geometry: str | None, max_age: float | None, recover: bool, quiet: bool) -> None:
    """Extract a SEC from the contact or pose streams of an MCAP LOG."""
    if len(logs) != 1 or output is None:
        raise click.UsageError("give one LOG with -o OUT, or several (globs, folders, --manifest) with --output-dir DIR")
    log = logs[0]
    refuse_stdout_report(output, out_format)
    from ..converters.mcap_extract import extract as run

    note_input(log)
    shapes = _geometry(geometry)
    bar = None
    progress: Callable[[int, int], None] | None = None
    if sys.stderr.isatty() and not quiet:
        size = os.path.getsize(log) if os.path.isfile(log) else 0
        bar = click.progressbar(length=max(size, 1), label="reading log", file=sys.stderr)
        bar.__enter__()
        done = [0]

        def advance(pos: int, total: int) -> None:
            bar.update(pos - done[0])
            done[0] = pos

        progress = advance

    try:
        if log == "-":  # a raw log on standard input: the reader needs a file it can seek in
            from ..converters.registry import renamed_file
            from ..core.errors import SecError
            from ..core.stdin import as_file, read_stdin

            with as_file(read_stdin(), ".mcap") as tmp:
                try:
                    sec = run(str(tmp), topic=topic, hand=hand, background=background, min_duration=min_duration,
                              tolerance=tolerance, recover=recover, progress=progress, geometry=shapes,
                              max_age=max_age)
                except SecError as exc:
                    raise renamed_file(exc, str(tmp), "-") from None
        else:
            sec = run(log, topic=topic, hand=hand, background=background, min_duration=min_duration,
                      tolerance=tolerance, recover=recover, progress=progress, geometry=shapes, max_age=max_age)
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)
    lost = sec.meta.get("source", {}).get("lost")
    if lost:
        warn(f"recovered the complete part: {lost['summary']}", file=log, code="recovered")
    from ..converters.registry import write

    write(sec, output, to_format)
    report_outputs([extraction_record(log, output, sec)], out_format, (lambda r: None) if quiet else print_extraction)


def print_extraction(record: dict[str, Any]) -> None:
    """The summary line of one extraction on stderr (from its record, as the batch mode has it)."""
    out = record.get("output")
    click.echo(escape(f"{record['path']}: {plural(record.get('frames') or 0, 'frame')} -> "
                      f"{plural(record['key_events'], 'key event')}, {plural(record['nodes'], 'node')}, "
                      f"{plural(record['rows'], 'row')}" + ("" if out in (None, "-") else f"; wrote {Path(out)}")),
               err=True)
