"""``sec validate``, ``sec show`` and ``sec convert``."""

from __future__ import annotations

import sys
from typing import Any, Mapping

import click

from ..core.errors import Diagnostic, SecError
from ..core.terminal import escape, json_text, use_colour
from ._batch import Task, batch_options, batch_reason, convert_one, validate_one
from ._common import (EXIT_INVALID, EXIT_OK, EXIT_UNREADABLE, RECORD_FORMATS, complete_formats, detect_format,
                      echo_diagnostics, epilog, force_option, format_option, handle_errors, plural, progress,
                      read_sec, steps, warn)
from ._shared import _diagnose, validation_record

FORMAT_HELP = "json, text, graphml, maniac, mcap, turtle, nt, json-ld (default: from the file name)"


def _validate_task(kw: dict[str, Any]) -> Task:
    """The batch task of ``sec validate`` (registered through ``batch_options``)."""
    rules = () if kw.get("structure_only") else (kw.get("rules") or None)
    return Task(validate_one, {"in_format": kw.get("in_format"), "rules": rules, "strict": kw.get("strict", False)},
                status=lambda r: EXIT_OK if r.get("valid") else (EXIT_INVALID if r.get("readable") else EXIT_UNREADABLE),
                text=lambda r, kw: print_validation_record(r, bool(kw.get("quiet"))))


@click.command(epilog=epilog("sec validate tests/data/fundamental/construct.json",
                             "sec validate tests/data --format json > report.json",
                             "sec validate 'runs/**/*.json' --workers 0 --results checks.jsonl"))
@batch_options("validate", task=_validate_task)
@click.argument("files", nargs=-1, required=False, type=click.Path(dir_okay=True))
@format_option(*RECORD_FORMATS)
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"),
              help=f"Input format: {FORMAT_HELP}.")
@click.option("--rules", "rules", multiple=True, metavar="NAME",
              help="Rule sets to check after the structure (repeatable; default: all registered).")
@click.option("--structure-only", is_flag=True, help="Check only the structure, no rule sets.")
@click.option("--strict", is_flag=True, help="Treat warnings as errors.")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing for valid files, and no warnings.")
@handle_errors
def validate(files: tuple[str, ...], out_format: str, in_format: str | None, rules: tuple[str, ...],
             structure_only: bool, strict: bool, quiet: bool) -> None:
    """Check SEC files; exit 0 if all are valid, 1 if any is invalid, 2 if any cannot be read.

    A folder stands for the SEC files under it (by their names; the others are
    named in one warning line), a quoted glob for the files it matches.
    """
    rule_names: tuple[str, ...] | None = () if structure_only else (rules or None)
    worst = EXIT_OK
    report: list[dict[str, Any]] = []
    with progress(list(files), "validating") as todo:
        results = [(path, *_diagnose(path, in_format, rule_names)) for path in todo]
    for path, status, diags in results:
        if strict and status == EXIT_OK and diags:
            status = EXIT_INVALID
        worst = max(worst, status)
        if out_format == "json":
            report.append(validation_record(path, status, diags))
        else:
            _print_validation(path, status, diags, quiet)
    if out_format == "json":
        click.echo(json_text(report, indent=2))
    sys.exit(worst)


def _print_validation(path: str, status: int, diags: list[Diagnostic], quiet: bool) -> None:
    """``sec validate``'s text for one input: its error lines on stderr, its verdict on stdout."""
    echo_diagnostics(diags)
    errors = [d for d in diags if d.is_error]
    if status == EXIT_OK:
        if not quiet:
            extra = f" ({plural(len(diags) - len(errors), 'warning')})" if len(diags) > len(errors) else ""
            click.echo(f"{escape(path)}: valid{extra}")
    elif status == EXIT_INVALID:
        click.echo(f"{escape(path)}: invalid ({plural(len(errors), 'error')})")
    else:
        click.echo(f"{escape(path)}: unreadable")


def print_validation_record(record: dict[str, Any], quiet: bool) -> None:
    """The text of one batch record of ``sec validate``: the lines the command prints for that input."""
    diags = [Diagnostic.from_dict(d) for d in [*record.get("errors", []), *record.get("warnings", [])]]
    status = EXIT_OK if record.get("valid") else (EXIT_INVALID if record.get("readable") else EXIT_UNREADABLE)
    _print_validation(str(record["path"]), status, diags, quiet)


_COLOURS = {"T": {"fg": "green", "bold": True}, "N": {"fg": "bright_black"}, "A": {"fg": "red", "dim": True}}


def render_table(sec: Any, colour: bool, enriched: Mapping[tuple[str, str], Mapping[str, str]] | None = None) -> str:
    """The SEC as the paper draws it: one row per pair, one column per key event; with ``enriched``
    (:func:`sec_format.recognition.enriched.enriched_rows`) each pair's static and dynamic rows under it."""
    lines = []
    title = escape(sec.id or "SEC")
    if sec.label:
        title += f" - {escape(sec.label)}"
    lines.append(f"{title}  ({plural(len(sec.nodes), 'node')}, {plural(len(sec.rows), 'row')} x "
                 f"{plural(sec.n_events, 'key event')})")
    if sec.manipulation:
        lines.append(f"claims: {escape(sec.manipulation)}")
    lines.append("nodes: " + ", ".join(f"{escape(n.id)} ({n.role}{', ' + escape(n.label) if n.label else ''})"
                                       for n in sec.nodes))
    names = [f"{escape(r.pair[0])}-{escape(r.pair[1])}" for r in sec.rows]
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
        for kind, rel in (enriched or {}).get(r.pair, {}).items():
            lines.append(f"  {kind}".ljust(width) + "  " + " ".join(c.rjust(cell) for c in rel))
    if enriched is not None and not enriched:
        lines.append("enriched relations: none (no node has a position)")
    if sec.annotations:
        lines.append(f"annotations: {len(sec.annotations)} (" + ", ".join(
            f"{escape(a.node or '-'.join(a.pair or ()))}@{a.event}" for a in sec.annotations[:8]) +
            (", ..." if len(sec.annotations) > 8 else "") + ")")
    return "\n".join(lines)


def _fmt_time(t: float) -> str:
    return f"{t:g}"


@click.command(epilog=epilog("sec show tests/data/fundamental/construct.json",
                             "sec show tests/data/text/hide.sec --informative --no-color",
                             "sec show tests/data/fundamental/hide.json --format json"))
@click.argument("file", type=click.Path(dir_okay=True))
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"),
              help=f"Input format: {FORMAT_HELP}.")
@format_option("text", "json", help="Print the table, or the SEC as its JSON document.")
@click.option("--color/--no-color", "colour", default=None,
              help="Colour the relations (default: on a terminal, unless NO_COLOR is set).")
@click.option("--informative", is_flag=True, help="Show the informative SEC (rows that change, SPEC section 5).")
@click.option("--compressed", is_flag=True, help="Merge columns equal to their predecessor first.")
@click.option("--enriched", is_flag=True,
              help="Add the enriched relations (eSEC) from the nodes' positions under each row: v static "
                   "(O above, U under, L level), d dynamic (G getting close, M moving apart, T moving together, "
                   "S stable); JSON: the rows as a list.")
@handle_errors
def show(file: str, in_format: str | None, out_format: str, colour: bool | None, informative: bool,
         compressed: bool, enriched: bool) -> None:
    """Print a SEC as a table like the paper's figures."""
    sec = read_sec(file, in_format)
    if compressed:
        sec = sec.compressed()
    if informative:
        sec = sec.informative()
    rows = None
    if enriched:
        from ..recognition.enriched import enriched_rows

        rows = enriched_rows(sec)
        if out_format == "json":
            click.echo(json_text([{"pair": list(r.pair), "touching": r.relations, **rows.get(r.pair, {})}
                                  for r in sec.rows], indent=2))
            return
    if out_format == "json":
        from ..core.document import to_document

        click.echo(json_text(to_document(sec), indent=2))
        return
    coloured = use_colour(sys.stdout, colour)
    click.echo(render_table(sec, coloured, rows), color=coloured)


def print_conversion(record: dict[str, Any]) -> None:
    """The text of one conversion: ``SOURCE -> TARGET (FORMAT)`` on stderr (nothing when TARGET is stdout)."""
    if record["output"] != "-":
        click.echo(f"{escape(record['path'])} -> {escape(record['output'])} ({record['format']})", err=True)


def report_outputs(records: list[dict[str, Any]], out_format: str, text: Any) -> None:
    """How ``sec convert`` and ``sec extract`` report what they wrote without a batch: ``text(record)`` lines,
    one JSON array, or JSON Lines; the records are those of their batch mode."""
    if out_format == "text":
        for r in records:
            text(r)
    elif out_format == "json":
        click.echo(json_text(records, indent=2))
    else:
        for r in records:
            click.echo(json_text(r, separators=(",", ":")))


def refuse_stdout_report(target: str, out_format: str) -> None:
    """A JSON report and a SEC written to standard output cannot share it."""
    if target == "-" and out_format != "text":
        raise click.UsageError(f"--format {out_format} prints a report on standard output, where '-' writes the SEC")


def _convert_task(kw: dict[str, Any]) -> Task:
    """The batch task of ``sec convert`` (registered through ``batch_options``)."""
    from ..converters.options import check_options, parse_pairs
    from ..converters.registry import get_format

    if kw.get("split"):
        raise click.UsageError(f"--split writes the sheets of one SEC into the TARGET folder: it does not run as a "
                               f"batch, which {batch_reason()} asks for")

    fmt = get_format(kw.get("to_format") or "json")
    return Task(convert_one, {"in_format": kw.get("in_format"), "out_format": fmt.name,
                              "options": check_options(parse_pairs(kw.get("options") or ()), fmt.writer_options,
                                                       f"{fmt.name} writer")}, suffix=fmt.extensions[0],
                text=lambda r, kw: print_conversion(r))


@click.command(epilog=epilog("sec convert tests/data/fundamental/hide.json hide.ttl",
                             "sec convert tests/data/maniac/small/HIDING_SECs/Hiding_02 - --to json",
                             "sec convert tests/data/fundamental --output-dir ttl/ --to turtle"))
@batch_options("convert", task=_convert_task, inputs=("paths",), outputs=True, target_last=True)
@click.argument("paths", nargs=-1, metavar="SOURCE TARGET", type=click.Path(dir_okay=True))
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"),
              help=f"Input format: {FORMAT_HELP}.")
@click.option("--to", "to_format", metavar="FORMAT", shell_complete=complete_formats("writer"),
              help="Output format (default: from the file name).")
@format_option(*RECORD_FORMATS)
@click.option("--split", is_flag=True, help="GraphML: one sheet file per key event in the TARGET folder.")
@click.option("-O", "--option", "options", multiple=True, metavar="KEY=VALUE",
              help="A writer option (repeatable): MCAP compression=zstd|lz4|none, chunk_size=BYTES; "
                   "GraphML rotation_matrices=true|false.")
@force_option
@handle_errors
def convert(paths: tuple[str, ...], in_format: str | None, to_format: str | None, out_format: str, split: bool,
            options: tuple[str, ...]) -> None:
    """Convert a SEC between formats; the TARGET is replaced atomically or left untouched.

    '-' as SOURCE reads standard input (format from --from or the first bytes),
    as TARGET writes standard output (JSON unless --to). Many inputs (files,
    globs, folders, a --manifest) with --output-dir DIR --to FORMAT.
    """
    if len(paths) != 2:
        raise click.UsageError("give SOURCE and TARGET, or several inputs with --output-dir DIR")
    source, target = paths
    refuse_stdout_report(target, out_format)
    from ..converters.options import check_options, parse_pairs
    from ..converters.registry import get_format, write
    from ..core.textformat import text_losses

    fmt = get_format(to_format) if to_format else (get_format("graphml") if split else detect_format(target, True))
    try:  # checked before the reading
        opts = check_options(parse_pairs(options), fmt.writer_options, f"{fmt.name} writer")
    except SecError as exc:
        raise exc.with_file(target) from None
    with steps(2, "converting") as step:
        sec = read_sec(source, in_format)
        step()
        if split:
            opts["split"] = True
        if fmt.name == "text":
            lost = text_losses(sec)
            if lost:
                warn(f"the text table leaves out {', '.join(lost)} of {source}", file=target, code="text-loses")
        try:
            write(sec, target, fmt.name, **opts)
        except SecError as exc:
            raise exc.with_file(target) from None
        step()
    report_outputs([{"path": source, "output": target, "format": fmt.name}], out_format, print_conversion)
