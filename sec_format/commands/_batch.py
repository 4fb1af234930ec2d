"""Batch mode of the ``sec`` commands: one option decorator, one runner, a task per command.

``@batch_options("NAME")`` (placed right under ``@click.command()``) adds
``--manifest``, ``--scheduler``, ``--address``, ``--chunk-size``,
``--results``, ``--resume`` (``--output-dir`` for commands that write a file
per input, ``--workers`` where the command has none). Without any of them, or
a glob, folder tree or URL among the inputs, the command runs exactly as
before. With them, the inputs go through :func:`sec_format.batch.map`: one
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

from .. import batch
from ..batch import BatchError, Item, check_scheduler, collect, is_url, local_input
from ._common import EXIT_INVALID, EXIT_OK, EXIT_UNREADABLE, fail, handle_errors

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


# ------------------------------------------------------------------ worker functions
def _read(item: Item, fmt: str | None) -> Any:
    """The SEC of one input, local or remote; errors name the input as given."""
    from ..errors import SecError
    from ._common import read_sec

    with local_input(item.path) as local:
        try:
            return read_sec(local, fmt)
        except SecError as exc:
            raise _renamed(exc, local, item.path) from None


def _renamed(exc: Any, local: str, original: str) -> Any:
    """``exc`` with the temporary copy's name replaced by the URL it came from."""
    if local == original:
        return exc
    from ..errors import Diagnostic, SecError

    new = exc.__class__.__new__(exc.__class__)
    SecError.__init__(new, [Diagnostic(d.code, d.message, d.severity, dataclasses.replace(
        d.location, file=original if d.location.file in (None, local) else d.location.file)) for d in exc.diagnostics])
    return new


def validate_one(item: Item, in_format: str | None = None, rules: tuple[str, ...] | None = None,
                 strict: bool = False) -> dict[str, Any]:
    """``sec validate --format json``'s record of one input."""
    from ..errors import Diagnostic
    from .core import _diagnose, validation_record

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
    from ..classification import classify
    from ..recognition import strip_labels
    from .recognition import _record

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

    assert item.output is not None
    with local_input(item.path) as local:
        sec = extract(local, **options)
    os.makedirs(os.path.dirname(item.output) or ".", exist_ok=True)
    write(sec, item.output, out_format)
    source = sec.meta.get("source", {})
    record = {"path": item.path, "output": item.output, "frames": source.get("frames"),
              "key_events": sec.n_events, "nodes": len(sec.nodes), "rows": len(sec.rows)}
    if source.get("lost"):
        record["lost"] = source["lost"].get("summary")
    return record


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
    from .. import similarity

    if _MATRIX[0] != id(encoded):  # once per worker process and batch
        similarity._init_worker(encoded, opts)
        _MATRIX = (id(encoded), encoded)
    return similarity._matrix_row(i)


# ------------------------------------------------------------------ tasks per command
def _validate_task(kw: dict[str, Any]) -> Task:
    rules = () if kw.get("structure_only") else (kw.get("rules") or None)
    return Task(validate_one, {"in_format": kw.get("in_format"), "rules": rules, "strict": kw.get("strict", False)},
                status=lambda r: EXIT_OK if r.get("valid") else (EXIT_INVALID if r.get("readable") else EXIT_UNREADABLE))


def _classify_task(kw: dict[str, Any]) -> Task:
    from .recognition import _load_models

    models = _load_models(kw["models"]) if kw.get("models") else None
    return Task(classify_one, {"in_format": kw.get("in_format"), "models": models,
                               "prototypes": not kw.get("no_prototypes"), "denoise": kw.get("denoise", False),
                               "match_mode": kw.get("match_mode", "events"), "labels": kw.get("labels", True)})


def _extract_task(kw: dict[str, Any]) -> Task:
    from ..converters.registry import get_format
    from .mcap import _geometry

    fmt = get_format(kw.get("out_format") or "json")
    opts = {k: kw[k] for k in ("topic", "hand", "background", "min_duration", "tolerance", "max_age", "recover")}
    opts["geometry"] = _geometry(kw.get("geometry"))
    return Task(extract_one, {"out_format": fmt.name, **opts}, suffix=fmt.extensions[0])


def _convert_task(kw: dict[str, Any]) -> Task:
    from ..converters.options import check_options, parse_pairs
    from ..converters.registry import get_format

    if kw.get("split"):
        raise click.UsageError("--split writes a folder per SEC; it does not combine with --output-dir")
    fmt = get_format(kw.get("out_format") or "json")
    return Task(convert_one, {"in_format": kw.get("in_format"), "out_format": fmt.name,
                              "options": check_options(parse_pairs(kw.get("options") or ()), fmt.writer_options,
                                                       f"{fmt.name} writer")}, suffix=fmt.extensions[0])


TASKS: dict[str, Callable[[dict[str, Any]], Task]] = {
    "validate": _validate_task, "classify": _classify_task, "extract": _extract_task, "convert": _convert_task,
}
_SUFFIXES: dict[str, tuple[str, ...]] = {"extract": _LOGS}


# ------------------------------------------------------------------ the decorator
def batch_options(name: str, *, inputs: tuple[str, ...] = ("files",), outputs: bool = False,
                  task: Callable[[dict[str, Any]], Task] | None = None) -> Callable[[F], F]:
    """Add the batch options to command ``name``; ``inputs`` are its positional input parameters.

    ``task`` builds the command's :class:`Task` from its keyword arguments
    (registered in :data:`TASKS`; the built-in commands have theirs here).
    """
    if task is not None:
        TASKS[name] = task

    def decorate(fn: F) -> F:
        has_workers = any(getattr(p, "name", None) == "workers" for p in getattr(fn, "__click_params__", []))

        @functools.wraps(fn)
        def wrapper(**kwargs: Any) -> Any:
            opts = {k: kwargs.pop(k) for k in _BATCH_KEYS if k in kwargs}
            workers = kwargs.get("workers") if has_workers else kwargs.pop("workers")
            specs = [v for key in inputs for v in _flat(kwargs.get(key))]
            tree = any(is_url(s) or _pattern(s) or (os.path.isdir(s) and not _recording(s)) for s in specs)
            if not (tree or any(v for k, v in opts.items() if k != "scheduler") or opts.get("scheduler")):
                if not specs:
                    raise click.UsageError("no inputs: give FILES, or --manifest FILE")
                return fn(**kwargs)
            return _run(name, kwargs, specs, opts, workers or 1)

        options = [
            click.option("--manifest", metavar="FILE", help="Inputs from a CSV (path,label columns) or JSON Lines file."),
            click.option("--scheduler", type=click.Choice(["local", "dask"]), default=None,
                         help="Run as a batch on this machine (local, a pool of --workers) or on a Dask cluster."),
            click.option("--address", metavar="URL", help="The Dask scheduler, e.g. tcp://HOST:8786."),
            click.option("--chunk-size", type=click.IntRange(min=1), metavar="N",
                         help=f"Inputs per task (default: about {batch.TASKS_PER_WORKER} tasks per worker, "
                              f"at most {batch.MAX_AUTO_CHUNK})."),
            click.option("--results", metavar="FILE", help="Write the records to FILE.jsonl or FILE.parquet "
                                                           "instead of JSON Lines on stdout."),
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


def _flat(value: Any) -> Iterable[str]:
    if value is None:
        return ()
    return (value,) if isinstance(value, str) else tuple(value)


def _pattern(spec: str) -> bool:
    return any(c in spec for c in "*?[") and not os.path.exists(spec)


def _recording(path: str) -> bool:
    from ..batch import _is_input_folder

    return _is_input_folder(path)


@handle_errors
def _run(name: str, kwargs: dict[str, Any], specs: list[str], opts: dict[str, Any], workers: int) -> None:
    try:
        check_scheduler(opts.get("scheduler") or "local", opts.get("address"))
        worst = (_run_matrix if name == "matrix" else _run_records)(name, kwargs, specs, opts, workers)
    except BatchError as exc:
        fail(str(exc), EXIT_UNREADABLE)
        return
    sys.exit(worst)


def _items(name: str, specs: list[str], opts: dict[str, Any]) -> list[Item]:
    items = collect(specs, opts.get("manifest"), suffixes=_SUFFIXES.get(name) or sec_suffixes())
    if not items:
        raise BatchError("no inputs: give FILES, a glob, a folder or --manifest FILE")
    return items


def _map_options(opts: dict[str, Any], workers: int) -> dict[str, Any]:
    scheduler = opts.get("scheduler") or "local"
    return {"scheduler": scheduler, "workers": workers, "address": opts.get("address"),
            "chunk_size": opts.get("chunk_size")}


def _run_records(name: str, kwargs: dict[str, Any], specs: list[str], opts: dict[str, Any], workers: int) -> int:
    from ..batch import Results, output_paths

    task = TASKS[name](kwargs)
    items = _items(name, specs, opts)
    if task.suffix is not None:
        if not opts.get("output_dir"):
            raise click.UsageError(f"several inputs need --output-dir DIR (one {task.suffix} per input)")
        items = output_paths(items, opts["output_dir"], task.suffix)
    results = Results(opts.get("results"), resume=bool(opts.get("resume")), stream=sys.stdout,
                      order=[it.path for it in items])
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
    outcomes = batch.map(task.func, todo, shared=task.shared, **_map_options(opts, workers))  # connects first
    with results:
        for outcome in outcomes:
            if outcome.ok:
                record = outcome.value
                status = task.status(record)
            else:
                record, status = {"path": outcome.path, "error": outcome.error}, EXIT_UNREADABLE
                failed += 1
                click.echo(f"sec: {outcome.path}: {outcome.error}", err=True)
            results.write(record)
            worst = max(worst, status)
    _summary(len(items), failed, skipped, opts.get("results"))
    return worst


def _summary(n: int, failed: int, skipped: int, results: str | None) -> None:
    parts = [f"{n} input{'s' if n != 1 else ''}", f"{n - failed - skipped} done"]
    if failed:
        parts.append(f"{failed} failed")
    if skipped:
        parts.append(f"{skipped} skipped (complete)")
    click.echo("sec: " + ", ".join(parts) + (f"; records in {results}" if results else ""), err=True)


def _run_matrix(name: str, kwargs: dict[str, Any], specs: list[str], opts: dict[str, Any], workers: int) -> int:
    """``sec matrix`` as a batch: the inputs are read on the workers, then the rows computed there."""
    import numpy as np

    from .. import batch
    from ..batch import Results
    from ..similarity import GAP_PENALTY, _check_weight, encode
    from .compare import _name, _write_csv, matrix_axes

    items = _items(name, specs, opts)
    mapping = _map_options(opts, workers)
    secs, kept, worst = [], [], EXIT_OK
    for outcome in batch.map(read_one, items, shared={"in_format": kwargs.get("in_format")}, **mapping):
        if outcome.ok:
            secs.append(outcome.value)
            kept.append(outcome.item)
        else:
            worst = EXIT_UNREADABLE
            click.echo(f"sec: {outcome.path}: {outcome.error}", err=True)
    _check_weight(kwargs["weight"])
    encoded = [encode(s, mode=kwargs["mode"]) for s in secs]
    m = np.eye(len(secs))
    shared = {"encoded": encoded, "opts": (kwargs["weight"], GAP_PENALTY, kwargs["roles"])}
    for outcome in batch.map(matrix_row, range(len(secs)), shared=shared, **mapping):
        if not outcome.ok:
            raise BatchError(f"matrix row {outcome.index}: {outcome.error}")
        i, values = outcome.value
        m[i, i + 1:] = values
        m[i + 1:, i] = values
    labels = [_name(s, it.path) for s, it in zip(secs, kept)]
    if kwargs.get("csv_path"):
        _write_csv(kwargs["csv_path"], labels, m, [it.path for it in kept])
    if kwargs.get("png"):
        from ..drawing import render_matrix

        ticks, groups = matrix_axes(secs, [it.path for it in kept], labels)
        render_matrix(m, ticks, kwargs["png"], title=kwargs.get("title") or f"similarity of {len(secs)} SECs",
                      groups=groups)
    with Results(opts.get("results"), stream=sys.stdout) as results:
        for it, lab, row in zip(kept, labels, m.tolist()):
            results.write({"path": it.path, "label": lab, "similarities": [round(v, 6) for v in row]})
    _summary(len(items), len(items) - len(kept), 0, opts.get("results"))
    return worst
