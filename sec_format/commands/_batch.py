"""Batch mode of the ``sec`` commands: one option decorator, one runner, a task per command.

``@batch_options("NAME")`` (placed right under ``@click.command()``) adds
``--manifest``, ``--scheduler``, ``--address``, ``--chunk-size``,
``--results``, ``--resume`` (``--output-dir`` for commands that write a file
per input, ``--workers`` where the command has none). Without any of them, or
a glob, folder tree or URL among the inputs, the command runs exactly as
before. With them, the inputs go through :func:`sec_format.scale.batch.map`: one
JSON record per input (the fields of ``--format json``) streams to stdout in
input order or into ``--results FILE.jsonl|.parquet``; a failing input is a
stderr line and an ``{"path", "error"}`` record; the exit status is the worst
of the inputs (0, 1 invalid, 2 unreadable or failed).

The worker functions here are module-level so that pool processes and Dask
workers import them by name.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, TypeVar

import click

from ..scale import batch
from ..scale.batch import BatchError, Item, check_scheduler, collect, is_url, local_input
from ..core.terminal import escape
from ._common import EXIT_INVALID, EXIT_OK, EXIT_UNREADABLE, _report, echo_diagnostics, fail, handle_errors, warn

F = TypeVar("F", bound=Callable[..., Any])

#: what a folder tree contributes, per command (None: every file)
_LOGS = (".mcap",)


def sec_suffixes() -> tuple[str, ...]:
    """Every file ending a reader of the registry knows."""
    from ..converters.registry import FORMATS

    return tuple(ext for f in FORMATS for ext in f.extensions)

_BATCH_KEYS = ("manifest", "scheduler", "address", "chunk_size", "results", "resume", "output_dir")


@dataclass
class Task:
    """How a command runs per input: the worker function, what it shares, and its per-input output."""

    func: Callable[..., Any]
    shared: dict[str, Any] = field(default_factory=dict)
    suffix: str | None = None          # file ending of the per-input outputs (None: records only)
    status: Callable[[dict[str, Any]], int] = lambda record: EXIT_OK
    #: prints one record as the command's ``--format text`` does (with the command's keyword arguments)
    text: Callable[[dict[str, Any], dict[str, Any]], None] | None = None


# ------------------------------------------------------------------ worker functions
def _read(item: Item, fmt: str | None) -> Any:
    """The SEC of one input, local or remote; errors name the input as given."""
    from ..scale.batch import read_item
    from ._common import read_sec

    return read_item(item, fmt, read_sec)


def validate_one(item: Item, in_format: str | None = None, rules: tuple[str, ...] | None = None,
                 strict: bool = False) -> dict[str, Any]:
    """``sec validate --format json``'s record of one input."""
    from ..core.errors import Diagnostic
    from ._shared import _diagnose, validation_record

    with local_input(item.path) as local:
        status, diags = _diagnose(local, in_format, rules)
    if local != item.path:
        diags = [Diagnostic(d.code, d.message, d.severity, dataclasses.replace(d.location, file=item.path))
                 if d.location.file == local else d for d in diags]
    if strict and status == EXIT_OK and diags:
        status = EXIT_INVALID
    return validation_record(item.path, status, diags)


def classify_one(item: Item, in_format: str | None = None, models: Any = None, prototypes: bool = True,
                 denoise: bool = False, match_mode: str = "events", labels: bool = True) -> dict[str, Any]:
    """``sec classify --format json``'s record of one input (plus the manifest's ``label``); ``labels=False``
    strips the object labels first (``--no-labels``)."""
    from ..recognition.classification import classify
    from ..recognition.models import strip_labels
    from ._shared import _record

    sec = _read(item, in_format)
    result = classify(sec if labels else strip_labels(sec), models, prototypes=prototypes, denoise=denoise,
                      match_mode=match_mode)
    record = _record(item.path, result, models is not None)
    if item.label is not None:
        record["label"] = item.label
    return record


def extract_one(item: Item, out_format: str | None = None, **options: Any) -> dict[str, Any]:
    """Extract the SEC of one log into ``item.output``; its summary as a record."""
    from ..converters.mcap_extract import extract
    from ..converters.registry import write
    from ._shared import extraction_record

    assert item.output is not None
    with local_input(item.path) as local:
        sec = extract(local, **options)
    os.makedirs(os.path.dirname(item.output) or ".", exist_ok=True)
    write(sec, item.output, out_format)
    return extraction_record(item.path, item.output, sec)


def convert_one(item: Item, in_format: str | None = None, out_format: str = "json",
                options: dict[str, Any] | None = None) -> dict[str, Any]:
    """Convert one input into ``item.output``."""
    from ..converters.registry import write

    assert item.output is not None
    sec = _read(item, in_format)
    os.makedirs(os.path.dirname(item.output) or ".", exist_ok=True)
    write(sec, item.output, out_format, **(options or {}))
    return {"path": item.path, "output": item.output, "format": out_format}


def read_one(item: Item, in_format: str | None = None) -> Any:
    """The SEC of one input (``sec matrix`` reads on the workers, compares afterwards)."""
    return _read(item, in_format)


_MATRIX: tuple[int, Any] = (0, None)


def matrix_row(i: int, encoded: Any, opts: Any) -> tuple[int, list[float]]:
    """Row ``i`` of the similarity matrix (the pairs right of the diagonal)."""
    global _MATRIX
    from ..recognition import similarity

    if _MATRIX[0] != id(encoded):  # once per worker process and batch
        similarity._init_worker(encoded, opts)
        _MATRIX = (id(encoded), encoded)
    return similarity._matrix_row(i)


# ------------------------------------------------------------------ tasks per command


#: command name -> builder of its :class:`Task` (each command module registers its own, ``batch_options(task=)``)
TASKS: dict[str, Callable[[dict[str, Any]], Task]] = {}
_SUFFIXES: dict[str, tuple[str, ...]] = {"extract": _LOGS}


# ------------------------------------------------------------------ the decorator
def batch_options(name: str, *, inputs: tuple[str, ...] = ("files",), outputs: bool = False,
                  target_last: bool = False, task: Callable[[dict[str, Any]], Task] | None = None) -> Callable[[F], F]:
    """Add the batch options to command ``name``; ``inputs`` are its positional input parameters.

    ``task`` builds the command's :class:`Task` from its keyword arguments
    (registered in :data:`TASKS`; each command module passes its own);
    ``target_last``: the last positional is the output, not an input
    (``sec convert SOURCE TARGET``). The command reports with ``--format``
    (parameter ``out_format``; :func:`output_format` decides its value).
    """
    if task is not None:
        TASKS[name] = task

    def decorate(fn: F) -> F:
        has_workers = any(getattr(p, "name", None) == "workers" for p in getattr(fn, "__click_params__", []))

        @functools.wraps(fn)
        def wrapper(**kwargs: Any) -> Any:
            if kwargs.get("quiet"):  # before anything is reported (the skipped files)
                _report().quiet = True
            opts = {k: kwargs.pop(k) for k in _BATCH_KEYS if k in kwargs}
            workers = kwargs.get("workers") if has_workers else kwargs.pop("workers")
            kwargs["out_format"] = fmt = output_format(opts)
            specs = [v for key in inputs for v in _flat(kwargs.get(key))]
            if ((fmt == "jsonl" and not outputs) or any(opts.values()) or any(is_url(s) for s in specs)
                    or (not has_workers and workers != 1)):
                ctx = click.get_current_context(silent=True)
                if ctx is not None:
                    ctx.meta["sec.batch"] = _why_batch(fmt, opts, specs, workers if not has_workers else 1)
                return _run(name, kwargs, specs, opts, 1 if workers is None else workers)
            if not specs:
                raise click.UsageError("no inputs: give FILES, or --manifest FILE")
            return _expanded(fn, name, kwargs, inputs, target_last)

        options = [
            click.option("--manifest", metavar="FILE", help="Inputs from a CSV (path,label columns) or JSON Lines file."),
            click.option("--scheduler", type=click.Choice(["local", "dask"]), default=None,
                         help="Run as a batch on this machine (local, a pool of --workers) or on a Dask cluster."),
            click.option("--address", metavar="URL", help="The Dask scheduler, e.g. tcp://HOST:8786."),
            click.option("--chunk-size", type=click.IntRange(min=1), metavar="N",
                         help=f"Inputs per task (default: about {batch.TASKS_PER_WORKER} tasks per worker, "
                              f"at most {batch.MAX_AUTO_CHUNK})."),
            click.option("--results", metavar="FILE", help="Write the records to FILE.jsonl or FILE.parquet "
                                                           "(then --format defaults to jsonl: nothing on stdout)."),
            click.option("--resume", is_flag=True, help="Skip inputs whose outputs (or records) are complete."),
        ]
        if outputs:
            options.append(click.option("--output-dir", metavar="DIR", type=click.Path(file_okay=False),
                                        help="Batch: write one output per input into DIR (the inputs' tree mirrored)."))
        if not has_workers:
            options.append(click.option("--workers", type=click.IntRange(min=0), default=1, show_default=True,
                                        help="Batch: processes on this machine (0: one per CPU)."))
        params = wrapper.__dict__.setdefault("__click_params__", [])
        before = len(params)
        for opt in reversed(options):
            wrapper = opt(wrapper)
        params[:] = params[before:] + params[:before]  # click lists them in reverse: after the command's own
        return wrapper  # type: ignore[return-value]

    return decorate


def _why_batch(fmt: str, opts: dict[str, Any], specs: list[str], workers: int | None) -> str:
    """What made a command run as a batch, as the user gave it: ``--results``, a URL, ``--format jsonl``."""
    given = [f"--{k.replace('_', '-')}" for k in _BATCH_KEYS if opts.get(k)]
    given += [f"the URL {escape(s)}" for s in specs if is_url(s)][:1]
    given += ["--workers"] if workers not in (None, 1) else []
    return ", ".join(given) or f"--format {fmt}"


def batch_reason() -> str:
    """What made the current command a batch (:func:`_why_batch`), for a message refusing an option there."""
    ctx = click.get_current_context(silent=True)
    return str(ctx.meta.get("sec.batch", "the batch options")) if ctx is not None else "the batch options"


def output_format(opts: dict[str, Any]) -> str:
    """The one rule for what a batch command prints: ``--format`` as given; not given, ``jsonl`` when
    ``--results`` or ``--scheduler`` asks for a batch, else ``text``. How the inputs are named (files,
    a folder, a glob) never changes it."""
    from click.core import ParameterSource

    ctx = click.get_current_context()
    given = ctx.params.get("out_format")
    if ctx.get_parameter_source("out_format") not in (None, ParameterSource.DEFAULT, ParameterSource.DEFAULT_MAP):
        return str(given)
    return "jsonl" if opts.get("results") or opts.get("scheduler") else str(given or "text")


def _flat(value: Any) -> Iterable[str]:
    if value is None:
        return ()
    return (value,) if isinstance(value, str) else tuple(value)


def _tree(spec: str) -> bool:
    """A glob or a folder tree (not a folder that is one SEC): what :func:`collect` expands."""
    from ..scale.batch import _is_input_folder

    return (any(c in spec for c in "*?[") and not os.path.exists(spec)) or (
        os.path.isdir(spec) and not _is_input_folder(spec))


def _expanded(fn: Callable[..., Any], name: str, kwargs: dict[str, Any], inputs: tuple[str, ...],
              target_last: bool) -> Any:
    """Run the command itself on the files its globs and folders hold, as if they had been listed."""
    skipped: dict[str, list[str]] = {}
    for key in inputs:
        values = list(_flat(kwargs.get(key)))
        tail = values[-1:] if target_last and len(values) > 1 else []
        head = values[:len(values) - len(tail)]
        if any(_tree(v) for v in head):
            try:
                head = [it.path for it in collect(head, suffixes=_SUFFIXES.get(name) or sec_suffixes(),
                                                  skipped=skipped)]
            except BatchError as exc:
                fail(exc.message, EXIT_UNREADABLE, file=exc.file, diag_code="unreadable")
            kwargs[key] = tuple(head + tail)
    note_skipped(skipped)
    return fn(**kwargs)


def note_skipped(skipped: dict[str, list[str]]) -> None:
    """One warning line per folder naming the files it held that are not inputs (and why)."""
    from ..scale.batch import other_json_format
    from ..core.terminal import plural

    for folder, files in skipped.items():
        other = [f for f in files if other_json_format(f)]
        exts = sorted({os.path.splitext(f)[1].lower() or os.path.basename(f) for f in files if f not in other})
        why = [f"by name: {', '.join(exts)}"] if len(files) > len(other) else []
        if other:
            why.append("JSON of format " + ", ".join(sorted({str(other_json_format(f)) for f in other})))
        names = [os.path.relpath(f, folder) for f in files]
        shown = ", ".join(names[:5]) + (f" and {len(names) - 5} more" if len(names) > 5 else "")
        warn(f"skipped {plural(len(files), 'file')} that are not SEC inputs ({'; '.join(why)}): {shown}",
             file=folder, code="skipped-files")


@handle_errors
def _run(name: str, kwargs: dict[str, Any], specs: list[str], opts: dict[str, Any], workers: int) -> None:
    try:
        check_scheduler(opts.get("scheduler") or "local", opts.get("address"))
        worst = (_run_matrix if name == "matrix" else _run_records)(name, kwargs, specs, opts, workers)
    except BatchError as exc:
        fail(exc.message, EXIT_UNREADABLE, file=exc.file)
        return
    sys.exit(worst)


def _items(name: str, specs: list[str], opts: dict[str, Any]) -> list[Item]:
    skipped: dict[str, list[str]] = {}
    suffixes = _SUFFIXES.get(name) or sec_suffixes()
    items = collect(specs, opts.get("manifest"), suffixes=suffixes, skipped=skipped)
    note_skipped(skipped)
    if not items:
        raise BatchError("no inputs: give FILES, a glob, a folder or --manifest FILE")
    return items


def _map_options(opts: dict[str, Any], workers: int) -> dict[str, Any]:
    scheduler = opts.get("scheduler") or "local"
    return {"scheduler": scheduler, "workers": workers, "address": opts.get("address"),
            "chunk_size": opts.get("chunk_size")}


def _run_records(name: str, kwargs: dict[str, Any], specs: list[str], opts: dict[str, Any], workers: int) -> int:
    """The batch of a command with one record per input, reported as ``--format`` says: the command's
    text lines (its own printer, record by record), one JSON array at the end, or JSON Lines as they come."""
    from ..scale.batch import Results, output_paths
    from ..core.terminal import json_text

    fmt = kwargs["out_format"]
    task = TASKS[name](kwargs)
    items = _items(name, specs, opts)
    if task.suffix is not None:
        if not opts.get("output_dir"):
            raise click.UsageError(f"several inputs need --output-dir DIR (one {task.suffix} per input)")
        items = output_paths(items, opts["output_dir"], task.suffix)
    results = Results(opts.get("results"), resume=bool(opts.get("resume")),
                      stream=sys.stdout if fmt == "jsonl" else None, order=[it.path for it in items])
    todo, skipped = [], 0
    for it in items:
        # an output file is written atomically: there, it is the proof; else the record is
        complete = os.path.exists(it.output) if it.output else results.done(it.path) is not None
        if opts.get("resume") and complete:
            skipped += 1
            if results.done(it.path) is None:
                results.remember({"path": it.path, "output": it.output, "resumed": True})
            continue
        todo.append(it)
    worst, failed = EXIT_OK, 0
    shown: list[dict[str, Any]] = []
    outcomes = batch.map(task.func, todo, shared=task.shared, **_map_options(opts, workers))  # connects first
    with results:
        for outcome in outcomes:
            if outcome.ok:
                record = outcome.value
                status = task.status(record)
                if fmt == "text" and task.text is not None:
                    task.text(record, kwargs)
            else:
                record, status = {"path": outcome.path, "error": outcome.error}, EXIT_UNREADABLE
                failed += 1
                echo_diagnostics(outcome.diagnostics)
            results.write(record)
            if fmt == "json":
                shown.append(record)
            worst = max(worst, status)
    if fmt == "json":
        click.echo(json_text(shown, indent=2))
    _summary(len(items), failed, skipped, opts.get("results"))
    return worst


def _summary(n: int, failed: int, skipped: int, results: str | None) -> None:
    """The batch's last stderr line, a note in the one form: how many inputs, done, failed, skipped."""
    from ..core.terminal import escape

    parts = [f"{n} input{'s' if n != 1 else ''}", f"{n - failed - skipped} done"]
    if failed:
        parts.append(f"{failed} failed")
    if skipped:
        parts.append(f"{skipped} skipped (complete)")
    ctx = click.get_current_context(silent=True)
    click.echo(f"{escape(ctx.command_path if ctx else 'sec')}: note: " + ", ".join(parts)
               + (f"; records in {escape(results)}" if results else "") + " [batch]", err=True)


def _run_matrix(name: str, kwargs: dict[str, Any], specs: list[str], opts: dict[str, Any], workers: int) -> int:
    """``sec matrix`` as a batch: the inputs are read on the workers, then the rows computed there."""
    import numpy as np

    from ..scale import batch
    from ..scale.batch import Results
    from ..recognition.similarity import GAP_PENALTY, _check_weight, encode
    from ._shared import _name, _prepared, report_matrix

    items = _items(name, specs, opts)
    mapping = _map_options(opts, workers)
    secs, kept, worst = [], [], EXIT_OK
    for outcome in batch.map(read_one, items, shared={"in_format": kwargs.get("in_format")}, **mapping):
        if outcome.ok:
            secs.append(outcome.value)
            kept.append(outcome.item)
        else:
            worst = EXIT_UNREADABLE
            echo_diagnostics(outcome.diagnostics)
    _check_weight(kwargs["weight"])
    labels = [_name(s, it.path) for s, it in zip(secs, kept)]  # from the SECs as read, as sec matrix does
    secs = [_prepared(s, kwargs.get("denoise")) for s in secs]
    encoded = [encode(s, mode=kwargs["mode"]) for s in secs]
    m = np.eye(len(secs))
    shared = {"encoded": encoded, "opts": (kwargs["weight"], GAP_PENALTY, kwargs["roles"])}
    for outcome in batch.map(matrix_row, range(len(secs)), shared=shared, **mapping):
        if not outcome.ok:
            raise BatchError(f"matrix row {outcome.index}: {outcome.error}")
        i, values = outcome.value
        m[i, i + 1:] = values
        m[i + 1:, i] = values
    files = [it.path for it in kept]
    fmt = kwargs["out_format"]
    report_matrix(m, labels, files, {**kwargs, "out_format": fmt if fmt != "jsonl" else None,
                                     "ids": [s.id for s in secs]})
    if fmt == "jsonl" or opts.get("results"):
        with Results(opts.get("results"), stream=sys.stdout if fmt == "jsonl" else None) as results:
            for path, lab, row in zip(files, labels, m.tolist()):
                results.write({"path": path, "label": lab, "similarities": [round(v, 6) for v in row]})
    _summary(len(items), len(items) - len(kept), 0, opts.get("results"))
    return worst
