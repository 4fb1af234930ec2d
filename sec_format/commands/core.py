"""``sec validate``, ``sec show`` and ``sec convert``."""

from __future__ import annotations

import json
import sys
from typing import Any

import click

from ..errors import Diagnostic, InvalidSEC, ReadError, SecError
from ._batch import batch_options
from ._common import EXIT_INVALID, EXIT_OK, EXIT_UNREADABLE, echo_diagnostics, handle_errors, read_sec

FORMAT_HELP = "json, text, graphml, maniac, mcap, turtle, nt, json-ld (default: from the file name)"


def _diagnose(path: str, fmt: str | None, rules: tuple[str, ...] | None) -> tuple[int, list[Diagnostic]]:
    """Exit status and diagnostics of one input."""
    from ..converters.registry import detect, get_format
    from ..document import parse_json, read_text_file
    from ..validation import iter_errors

    try:
        f = get_format(fmt) if fmt else detect(path)
        if f.name == "json":
            doc = parse_json(read_text_file(path), path)
            diags = list(iter_errors(doc, file=path, rules=rules))
        else:
            sec = read_sec(path, f.name)
            diags = list(iter_errors(sec, file=path, rules=rules))
    except ReadError as exc:
        return EXIT_UNREADABLE, list(exc.with_file(path).diagnostics)
    except InvalidSEC as exc:
        return EXIT_INVALID, list(exc.with_file(path).diagnostics)
    except ValueError as exc:
        from ..errors import Location, Severity

        return EXIT_UNREADABLE, [Diagnostic("unreadable", str(exc), Severity.ERROR, Location(file=path))]
    status = EXIT_INVALID if any(d.is_error for d in diags) else EXIT_OK
    return status, diags


def validation_record(path: str, status: int, diags: list[Diagnostic]) -> dict[str, Any]:
    """The ``--format json`` record of one input."""
    return {"path": path, "valid": status == EXIT_OK, "readable": status != EXIT_UNREADABLE,
            "errors": [d.to_dict() for d in diags if d.is_error], "warnings": [d.to_dict() for d in diags if not d.is_error]}


@click.command()
@batch_options("validate")
@click.argument("files", nargs=-1, required=False, type=click.Path(dir_okay=True))
@click.option("--format", "out_format", type=click.Choice(["text", "json"]), default="text", show_default=True,
              help="Report as text lines or as JSON on stdout.")
@click.option("--from", "in_format", metavar="FORMAT", help=f"Input format: {FORMAT_HELP}.")
@click.option("--rules", "rules", multiple=True, metavar="NAME",
              help="Rule sets to check after the structure (repeatable; default: all registered).")
@click.option("--structure-only", is_flag=True, help="Check only the structure, no rule sets.")
@click.option("--strict", is_flag=True, help="Treat warnings as errors.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing for valid files.")
@handle_errors
def validate(files: tuple[str, ...], out_format: str, in_format: str | None, rules: tuple[str, ...],
             structure_only: bool, strict: bool, quiet: bool) -> None:
    """Check SEC files; exit 0 if all are valid, 1 if any is invalid, 2 if any cannot be read."""
    rule_names: tuple[str, ...] | None = () if structure_only else (rules or None)
    worst = EXIT_OK
    report: list[dict[str, Any]] = []
    for path in files:
        status, diags = _diagnose(path, in_format, rule_names)
        if strict and status == EXIT_OK and diags:
            status = EXIT_INVALID
        worst = max(worst, status)
        errors = [d for d in diags if d.is_error]
        warnings = [d for d in diags if not d.is_error]
        if out_format == "json":
            report.append(validation_record(path, status, diags))
            continue
        echo_diagnostics(diags)
        if status == EXIT_OK:
            if not quiet:
                extra = f" ({len(warnings)} warning{'s' if len(warnings) != 1 else ''})" if warnings else ""
                click.echo(f"{path}: valid{extra}")
        elif status == EXIT_INVALID:
            click.echo(f"{path}: invalid ({len(errors)} error{'s' if len(errors) != 1 else ''})")
        else:
            click.echo(f"{path}: unreadable")
    if out_format == "json":
        click.echo(json.dumps(report, indent=2, ensure_ascii=False))
    sys.exit(worst)


_COLOURS = {"T": {"fg": "green", "bold": True}, "N": {"fg": "bright_black"}, "A": {"fg": "red", "dim": True}}


def render_table(sec: Any, colour: bool) -> str:
    """The SEC as the paper draws it: one row per pair, one column per key event."""
    lines = []
    title = sec.id or "SEC"
    if sec.label:
        title += f" - {sec.label}"
    lines.append(f"{title}  ({len(sec.nodes)} nodes, {len(sec.rows)} rows x {sec.n_events} key events)")
    if sec.manipulation:
        lines.append(f"claims: {sec.manipulation}")
    lines.append("nodes: " + ", ".join(f"{n.id} ({n.role}{', ' + n.label if n.label else ''})" for n in sec.nodes))
    names = [f"{r.pair[0]}-{r.pair[1]}" for r in sec.rows]
    width = max([len(n) for n in names] + [5])
    cell = max(2, *(len(_fmt_time(e.time)) for e in sec.events if e.time is not None), *(
        len(str(e.frame)) for e in sec.events if e.frame is not None), len(str(sec.n_events - 1)))
    lines.append(" " * width + "  " + " ".join(str(k).rjust(cell) for k in range(sec.n_events)))
    if any(e.time is not None for e in sec.events):
        lines.append("time".ljust(width) + "  " + " ".join(
            (_fmt_time(e.time) if e.time is not None else "-").rjust(cell) for e in sec.events))
    if any(e.frame is not None for e in sec.events):
        lines.append("frame".ljust(width) + "  " + " ".join(
            (str(e.frame) if e.frame is not None else "-").rjust(cell) for e in sec.events))
    for name, r in zip(names, sec.rows):
        cells = []
        for c in r.relations:
            text = c.rjust(cell)
            cells.append(click.style(text, **_COLOURS[c]) if colour else text)  # type: ignore[arg-type]
        conf = f"  ({r.confidence:.2f})" if r.confidence is not None else ""
        lines.append(name.ljust(width) + "  " + " ".join(cells) + conf)
    if sec.annotations:
        lines.append(f"annotations: {len(sec.annotations)} (" + ", ".join(
            f"{a.node or '-'.join(a.pair or ())}@{a.event}" for a in sec.annotations[:8]) +
            (", ..." if len(sec.annotations) > 8 else "") + ")")
    return "\n".join(lines)


def _fmt_time(t: float) -> str:
    return f"{t:g}"


@click.command()
@click.argument("file", type=click.Path(dir_okay=True))
@click.option("--from", "in_format", metavar="FORMAT", help=f"Input format: {FORMAT_HELP}.")
@click.option("--color/--no-color", "colour", default=None, help="Colour the relations (default: on a terminal).")
@click.option("--informative", is_flag=True, help="Show the informative SEC (rows that change, SPEC section 5).")
@click.option("--compressed", is_flag=True, help="Merge columns equal to their predecessor first.")
@handle_errors
def show(file: str, in_format: str | None, colour: bool | None, informative: bool, compressed: bool) -> None:
    """Print a SEC as a table like the paper's figures."""
    sec = read_sec(file, in_format)
    if compressed:
        sec = sec.compressed()
    if informative:
        sec = sec.informative()
    use_colour = sys.stdout.isatty() if colour is None else colour
    click.echo(render_table(sec, use_colour), color=use_colour)


def _parse_options(pairs: tuple[str, ...]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in pairs:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise click.BadParameter(f"{item!r} is not KEY=VALUE", param_hint="-O")
        try:
            out[key.replace("-", "_")] = json.loads(value)
        except json.JSONDecodeError:
            out[key.replace("-", "_")] = value
    return out


@click.command()
@batch_options("convert", inputs=("paths",), outputs=True)
@click.argument("paths", nargs=-1, metavar="SOURCE TARGET", type=click.Path(dir_okay=True))
@click.option("--from", "in_format", metavar="FORMAT", help=f"Input format: {FORMAT_HELP}.")
@click.option("--to", "out_format", metavar="FORMAT", help="Output format (default: from the file name).")
@click.option("--split", is_flag=True, help="GraphML: one sheet file per key event in the TARGET folder.")
@click.option("-O", "--option", "options", multiple=True, metavar="KEY=VALUE",
              help="A writer option (repeatable), e.g. -O compression=lz4 for MCAP.")
@handle_errors
def convert(paths: tuple[str, ...], in_format: str | None, out_format: str | None, split: bool,
            options: tuple[str, ...]) -> None:
    """Convert a SEC between formats; the TARGET is replaced atomically or left untouched.

    Many inputs (files, globs, folders, a --manifest) with --output-dir DIR --to FORMAT.
    """
    if len(paths) != 2:
        raise click.UsageError("give SOURCE and TARGET, or several inputs with --output-dir DIR")
    source, target = paths
    from ..converters.registry import detect, get_format, write
    from ..textformat import text_losses

    sec = read_sec(source, in_format)
    fmt = get_format(out_format) if out_format else (get_format("graphml") if split else detect(target, for_writing=True))
    opts = _parse_options(options)
    if split:
        opts["split"] = True
    if fmt.name == "text":
        lost = text_losses(sec)
        if lost:
            click.echo(f"sec: warning: the text table leaves out {', '.join(lost)} of {source}", err=True)
    try:
        write(sec, target, fmt.name, **opts)
    except SecError as exc:
        raise exc.with_file(target) from None
    click.echo(f"{source} -> {target} ({fmt.name})", err=True)
