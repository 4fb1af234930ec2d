"""``sec classify`` and ``sec render``: recognition against the ontology, and pictures like Fig. 1."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import click

from ..core.errors import Diagnostic, InvalidSEC, Location, ReadError, SecError, Severity, UsageError
from ..core.terminal import escape, json_text
from ._common import (EXIT_INVALID, EXIT_OK, EXIT_UNREADABLE, RECORD_FORMATS, complete_formats, echo_diagnostics,
                      epilog, force_option, format_option, handle_errors, progress, read_sec, steps, warn)
from ._batch import Task, batch_options, classify_one
from .core import FORMAT_HELP
from ._shared import _load_models, _record, label_treatment


def _lines(record: dict[str, Any], explain: bool) -> list[str]:
    """The text of one classification from its record (the ``--format json`` fields), so that the command
    and its batch mode print the same lines."""
    goal = record.get("goal_category") or "no manipulation recognised"
    kind = f" ({record['type']})" if record.get("type") else ""
    insts = f"  [{', '.join(record['instantiations'])}]" if record.get("instantiations") else ""
    proto = record.get("methods", {}).get("prototype")
    proto_s = f"  prototypes: {proto['goal_category']} {proto['score']:.0%}" if proto is not None else ""
    m = record.get("match")
    match = ((f"  model: unsure ({m['label']} {m['score']:.0%})" if m.get("unsure") else
              f"  model: {m['label']} {m['score']:.0%}") if m else "")
    lines = [f"{record['path']}: {goal}{kind} {record['score']:.0%}{insts}{proto_s}{match}"]
    segments = record.get("segments", [])
    if len(segments) > 1:
        for i, s in enumerate(segments):
            lines.append(f"  #{i} key events {s['span'][0]}-{s['span'][1] - 1}: {s.get('goal_category') or '?'} "
                         f"{s['score']:.0%}" + (f" [{', '.join(s['instantiations'])}]" if s.get("instantiations") else ""))
    if explain:
        lines.extend(f"    {e}" for e in record.get("explanation", []))
        from ..recognition.zero_shot import table_lines

        lines.extend(f"    {e}" for e in table_lines(record.get("methods", {}).get("exact", {}).get("table", [])))
    return lines


def print_classification(record: dict[str, Any], explain: bool) -> None:
    """``sec classify``'s text lines for one input."""
    for line in _lines(record, explain):
        click.echo(escape(line))


def _classify_task(kw: dict[str, Any]) -> Task:
    """The batch task of ``sec classify`` (registered through ``batch_options``)."""
    models = _load_models(kw["models"]) if kw.get("models") else None
    return Task(classify_one, {"in_format": kw.get("in_format"), "models": models,
                               "prototypes": not kw.get("no_prototypes"), "denoise": kw.get("denoise", False),
                               "match_mode": kw.get("match_mode", "events"),
                               "labels": label_treatment(models, kw.get("labels"))},
                text=lambda r, kw: print_classification(r, bool(kw.get("explain"))))


@click.command(epilog=epilog("sec classify tests/data/fundamental/construct.json --explain",
                             "sec classify tests/data/recognition --format json > classes.json",
                             "sec classify secs/ --models models/ --scheduler local --workers 0 --results classes.jsonl"))
@batch_options("classify", task=_classify_task)
@click.argument("files", nargs=-1, required=False, type=click.Path(dir_okay=True))
@click.option("--models", "models", multiple=True, metavar="FILE|DIR",
              help="Learned model SECs (sec learn) to match against (repeatable; a folder adds its *.json).")
@format_option(*RECORD_FORMATS)
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"),
              help=f"Input format: {FORMAT_HELP}.")
@click.option("--workers", type=click.IntRange(min=0), default=1, show_default=True,
              help="Processes for long batches (0: one per CPU).")
@click.option("--explain", is_flag=True, help="Print the reasons of each decision (text format).")
@click.option("--no-prototypes", is_flag=True, help="Skip the prototype-similarity method (faster).")
@click.option("--denoise/--no-denoise", "denoise", default=None,
              help="Clean SECs of tracking noise first, or never [default: vision-derived SECs (MANIAC) are "
                   "cleaned, and with --models each model prepares the input as its observations were].")
@click.option("--match-mode", type=click.Choice(["events", "relations"]), default=None,
              help="How SECs are compared with --models [default: as each model file records, else events].")
@click.option("--calibrate/--no-calibrate", default=True, show_default=True,
              help="Choose the weights of the model evidence by leave-one-out over the models' stored exemplars "
                   "(training data only; stored in the models folder's calibration.json, keyed by the models' "
                   "content, so computed once per model set), else use fixed defaults.")
@click.option("--labels/--no-labels", default=None,
              help="Use the object labels, or strip them first (tools then come from structure alone, as for "
                   "unlabelled segments; sec evaluate --no-labels does the same) [default: as the --models were "
                   "learned (sec learn --no-labels), else use them; asked otherwise, a warning names the model].")
@click.option("--unsure-below", "unsure_below", type=click.FloatRange(0.0, 1.0), default=None, metavar="P",
              help="With --models: call a match whose top probability is below P unsure (text: 'model: unsure "
                   "(LABEL N%)'; JSON: match.unsure); the calibrated probabilities of sec evaluate's reliability "
                   "diagram say which P fits.")
@handle_errors
def classify(files: tuple[str, ...], models: tuple[str, ...], out_format: str, in_format: str | None,
             workers: int, explain: bool, no_prototypes: bool, denoise: bool | None, match_mode: str | None,
             calibrate: bool, labels: bool | None, unsure_below: float | None = None) -> None:
    """Recognise the type, goal category and instantiations of each SEC FILE (SPEC sections 3-6).

    Two methods are reported: the exact, explainable decision on the graph and
    the similarity to the ontology's prototypes (accepted from 65 %). With
    --models, the best-matching learned model is named too.
    """
    from ..recognition.classification import classify as classify_one, classify_many
    from ..recognition.models import strip_labels

    model_secs = _load_models(models) if models else None
    labels = label_treatment(model_secs, labels)
    weights = None
    if model_secs and calibrate:
        from ..recognition.modelsets import calibrated

        cal = calibrated(model_secs)  # stored next to the models, keyed by their content; computed once
        if cal.note:
            warn(cal.note, file=cal.path, code="calibration-not-stored")
        weights = cal.combiner
    worst = EXIT_OK
    secs: list[tuple[str, Any]] = []
    order: list[tuple[str, Diagnostic | None]] = []  # each file in turn: None if read, else its first error
    with progress(list(files), "reading") as items:
        for path in items:
            try:
                sec = read_sec(path, in_format)
                secs.append((path, sec if labels else strip_labels(sec)))
                order.append((path, None))
                continue
            except UsageError:
                raise
            except ReadError as exc:
                diags, status = list(exc.with_file(path).diagnostics), EXIT_UNREADABLE
            except InvalidSEC as exc:
                diags, status = list(exc.with_file(path).diagnostics), EXIT_INVALID
            except (ValueError, OSError) as exc:
                msg = f"{exc.strerror or exc}" if isinstance(exc, OSError) else str(exc)
                diags, status = [Diagnostic("unreadable", msg, Severity.ERROR, Location(file=path))], EXIT_UNREADABLE
            echo_diagnostics(diags)
            worst = max(worst, status)
            order.append((path, next((d for d in diags if d.is_error), diags[0])))
    results: list[Any]
    if workers == 1:
        results = []
        with progress([s for _, s in secs], "classifying") as todo:
            for sec in todo:
                results.append(classify_one(sec, model_secs, prototypes=not no_prototypes, denoise=denoise,
                                            match_mode=match_mode, weights=weights))
    else:
        results = classify_many([s for _, s in secs], model_secs, workers=workers, prototypes=not no_prototypes,
                                denoise=denoise, match_mode=match_mode, weights=weights)
    done = [_record(p, r, model_secs is not None) for (p, _), r in zip(secs, results)]
    if unsure_below is not None and model_secs:
        _mark_unsure(done, unsure_below, weights)
    if out_format == "json":
        found = iter(done)
        records = [next(found) if err is None else {"path": p, "error": err.to_dict()} for p, err in order]
        click.echo(json_text(records, indent=2))
    else:
        for record in done:
            print_classification(record, explain)
    sys.exit(worst)


def _mark_unsure(records: list[dict[str, Any]], threshold: float, weights: Any) -> None:
    """``--unsure-below``: each match whose top probability is below ``threshold`` gets ``"unsure": true`` (the
    others false). Only calibrated scores are probabilities: otherwise a warning, and nothing is marked."""
    from ..recognition.models import Combination

    if not isinstance(weights, Combination):
        warn("--unsure-below needs calibrated probabilities (not with --no-calibrate, nor with fewer than two "
             "classes or too few exemplars to calibrate): no match is marked unsure", code="unsure-uncalibrated")
        return
    for rec in records:
        m = rec.get("match")
        if m:
            m["unsure"] = bool(m["score"] < threshold)


@click.command(epilog=epilog("sec render tests/data/fundamental/construct.json -o construct.png",
                             "sec render tests/data/fundamental/hide.json -o hide.svg --informative"))
@click.argument("file", type=click.Path(dir_okay=True))
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="The picture to write: .png, .svg or .pdf.")
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"),
              help=f"Input format: {FORMAT_HELP}.")
@click.option("--title", help="Title above the table (default: the SEC's id and label).")
@click.option("--informative", is_flag=True, help="Draw only the rows that change (SPEC section 5).")
@click.option("--dpi", type=click.IntRange(min=20, max=600), default=120, show_default=True, help="PNG resolution.")
@force_option
@handle_errors
def render(file: str, output: str, in_format: str | None, title: str | None, informative: bool, dpi: int) -> None:
    """Draw a SEC as in the paper's figure 1: the event-chain table and one graph per key event."""
    from ..core.drawing import render as draw

    sec = read_sec(file, in_format)
    if informative:
        sec = sec.informative()
    from ..core.drawing import omissions

    from ._common import _on_terminal

    bar = click.progressbar(length=1, label="drawing", file=sys.stderr) if _on_terminal() else None

    def step(done: int, total: int) -> None:
        if bar is not None:
            bar.length = total
            bar.update(done - bar.pos)

    try:
        draw(sec, output, title=title, dpi=dpi, progress=step)
    except SecError as exc:
        raise exc.with_file(output) from None
    finally:
        if bar is not None:
            bar.render_finish()
    note = omissions(sec).strip()
    click.echo(f"{escape(file)} -> {escape(output)}" + (f" {note}" if note else ""), err=True)
