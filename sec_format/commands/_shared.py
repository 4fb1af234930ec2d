"""What the commands and their batch mode (:mod:`._batch`) share: one input's record, models, the matrix CSV.

Kept apart from the command modules so that :mod:`._batch` imports none of them
(the command modules import ``batch_options`` from it). Imports only
:mod:`._common` and the layers below the commands.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import click

from ..core.errors import Diagnostic, InvalidSEC, ReadError, SecError, UsageError
from ..core.terminal import escape
from ._common import EXIT_INVALID, EXIT_OK, EXIT_UNREADABLE, detect_format, max_errors, read_sec


def _diagnose(path: str, fmt: str | None, rules: tuple[str, ...] | None) -> tuple[int, list[Diagnostic]]:
    """Exit status and diagnostics of one input."""
    from ..converters.registry import get_format
    from ..core.document import parse_json, read_text_file
    from ..core.validation import iter_errors

    try:
        f = get_format(fmt) if fmt else detect_format(path)
        if f.name == "json":
            doc = parse_json(read_text_file(path), path)
            cap = max_errors()  # the schema's closing count is one line of them
            diags = list(iter_errors(doc, file=path, rules=rules, max_errors=None if cap is None else max(cap - 1, 1)))
        else:
            sec = read_sec(path, f.name)
            diags = list(iter_errors(sec, file=path, rules=rules))
    except ReadError as exc:
        return EXIT_UNREADABLE, list(exc.with_file(path).diagnostics)
    except InvalidSEC as exc:
        return EXIT_INVALID, list(exc.with_file(path).diagnostics)
    except UsageError:
        raise
    except ValueError as exc:
        from ..core.errors import Location, Severity

        return EXIT_UNREADABLE, [Diagnostic("unreadable", str(exc), Severity.ERROR, Location(file=path))]
    status = EXIT_INVALID if any(d.is_error for d in diags) else EXIT_OK
    return status, diags


def validation_record(path: str, status: int, diags: list[Diagnostic]) -> dict[str, Any]:
    """The ``--format json`` record of one input."""
    return {"path": path, "valid": status == EXIT_OK, "readable": status != EXIT_UNREADABLE,
            "errors": [d.to_dict() for d in diags if d.is_error], "warnings": [d.to_dict() for d in diags if not d.is_error]}


def _model_files(specs: tuple[str, ...]) -> list[str]:
    """Model files from FILE or DIR arguments (a folder contributes its ``*.json`` files but its calibration
    file, :data:`sec_format.recognition.modelsets.CALIBRATION_FILE`, sorted; a file named
    twice, e.g. by itself and by its folder, counts once)."""
    out: list[str] = []
    for spec in specs:
        p = Path(spec)
        if p.is_dir():
            from ..recognition.modelsets import CALIBRATION_FILE

            found = sorted(str(f) for f in p.glob("*.json") if f.name != CALIBRATION_FILE)
            if not found:
                raise ValueError(f"{spec}: the models folder holds no .json model SECs")
            out.extend(found)
        else:
            out.append(spec)
    unique: dict[Path, str] = {}
    for f in out:
        unique.setdefault(Path(f).resolve(), f)
    return list(unique.values())


def _load_models(specs: tuple[str, ...]) -> list[Any]:
    """Model files as LearnedModels (version-1 files too); a bad or too-new file is an error naming it. Several
    files of one label are that class's clusters; two that cannot be one class (the same model twice, another
    preparation or goal category) are an error naming both (:func:`sec_format.recognition.models.merge_models`)."""
    from ..recognition.models import by_class, read_model

    models = []
    for path in _model_files(specs):
        sec = read_sec(path)
        if not (sec.label or sec.id or (sec.meta or {}).get("label") or sec.manipulation):
            sec = sec.replace(label=Path(path).stem, _check=False)
        try:
            model = read_model(sec, Path(path).stem)
        except SecError as exc:
            raise exc.with_file(path) from None
        model.source = path
        models.append(model)
    by_class(models)  # the refusals now, before any input is read
    return models


def label_treatment(models: list[Any] | None, labels: bool | None) -> bool:
    """Whether ``sec classify`` keeps the input's object labels: as asked (``--labels``/``--no-labels``), else
    as the models were learned (each model file records its treatment; mixed or no models: kept). Asked
    otherwise than a model was learned, a warning line names that model file (training and test would not
    match; a model learned with ``--no-labels`` strips its input's labels whatever is asked)."""
    kept = {bool(m.preparation.labels) for m in models or ()}
    if labels is not None:
        for m in models or ():
            if m.preparation.labels == labels:
                continue
            if labels:
                msg = (f"model {m.label} was learned without object labels (sec learn --no-labels): it strips "
                       "them from the input, whatever --labels asks")
            else:
                msg = (f"model {m.label} was learned with object labels; --no-labels strips them from the input, "
                       "so training and test do not match (learn it with sec learn --no-labels for unlabelled input)")
            from ._common import warn

            warn(msg, file=m.source, code="labels-mismatch")
        return labels
    return kept.pop() if len(kept) == 1 else True


def _record(path: str, result: Any, with_match: bool) -> dict[str, Any]:
    seg_fields = ("type", "goal_category", "instantiations", "score", "hand", "span")
    d = result.to_dict()
    out: dict[str, Any] = {"path": path}
    for key in ("type", "goal_category", "instantiations", "score", "method"):
        out[key] = d[key]
    out["segments"] = [{k: s[k] for k in seg_fields if k in s} for s in d["segments"]]
    if with_match:
        out["match"] = d.get("match")
    out["explanation"] = d["explanation"]
    out["methods"] = d["methods"]
    return out


def _geometry(value: str | None) -> dict[str, Any] | None:
    """``--geometry``: a JSON object, or the name of a JSON file holding one."""
    if value is None:
        return None
    from ..core.errors import Location, ReadError
    from ..core.jsonsafe import decode_json

    if not value.lstrip().startswith("{"):
        from ..core.document import read_text_file

        data = decode_json(read_text_file(value), Location(file=value))  # a file: errors name it and the line
    else:
        try:
            data = decode_json(value, what="--geometry")
        except ReadError as exc:
            raise click.BadParameter(exc.diagnostics[0].message, param_hint="--geometry") from None
    if not isinstance(data, dict):
        raise click.BadParameter("must be a JSON object: entity -> shape", param_hint="--geometry")
    return data


def _name(sec: Any, path: str) -> str:
    """A short label for a SEC: its ``label``, else its ``id``, else the file (or folder) name."""
    if getattr(sec, "label", None):
        return str(sec.label)
    if getattr(sec, "id", None):
        return str(sec.id)
    return _file_name(path)


def _file_name(path: str) -> str:
    """A recording's name from its path: the file's stem, the folder's name (MANIAC's SEC.dat and
    GraphML.xml stand for their folder)."""
    p = Path(path)
    if p.name in ("SEC.dat", "GraphML.xml"):
        return p.parent.name
    return p.name if p.is_dir() else p.stem


def _write_csv(path: str, labels: list[str], matrix: Any, files: list[str]) -> None:
    """The matrix as CSV: a ``file`` and a ``label`` column per row (labels repeat, files do not)."""
    import csv
    import io

    from ..core.document import atomic_write

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    names = [escape(f) for f in files]  # a file name that is not UTF-8 as \udcNN, as everywhere
    w.writerow(["file", "label"] + names)
    for f, lab, row in zip(names, labels, matrix.tolist()):
        w.writerow([f, escape(lab)] + [f"{v:.6f}" for v in row])
    atomic_write(path, buf.getvalue())


def extraction_record(path: str, output: str, sec: Any) -> dict[str, Any]:
    """What one extraction reports (``--format json``, the batch records): the log, the output, the sizes."""
    source = sec.meta.get("source", {})
    record = {"path": path, "output": output, "frames": source.get("frames"), "key_events": sec.n_events,
              "nodes": len(sec.nodes), "rows": len(sec.rows)}
    if source.get("lost"):
        record["lost"] = source["lost"].get("summary")
    return record


def _prepared(sec: Any, denoise: bool | None) -> Any:
    """``sec`` as recognition sees it: cleaned when asked, or by default when vision-derived."""
    from ..recognition.cleaning import is_vision_derived, prepare

    clean = is_vision_derived(sec) if denoise is None else denoise
    return prepare(sec, clean=True) if clean else sec


def matrix_axes(ids: list[str | None], paths: list[str], labels: list[str]) -> tuple[list[str], list[str] | None]:
    """The row and column names of a matrix picture and its groups. Labels that repeat (a class per
    recording) become the groups, named once per block, and each recording is named by its id, or its
    file when the ids repeat too (or, failing both, its position); distinct labels name the rows alone."""
    if len(set(labels)) == len(labels):
        return labels, None
    for names in ([str(i or _file_name(p)) for i, p in zip(ids, paths)],
                  [_file_name(p) for p in paths], list(paths)):
        if len(set(names)) == len(names):
            return names, labels
    return [str(i) for i in range(len(labels))], labels


def report_matrix(m: Any, labels: list[str], files: list[str], kw: dict[str, Any]) -> None:
    """What ``sec matrix`` writes (``--csv``, ``--png``) and prints (``--format`` text or json; None: nothing),
    in one place for the command and its batch mode. ``kw["ids"]``: the SECs' ids, which name the
    recordings in the picture when their labels repeat."""
    csv_path, png, out_format = kw.get("csv_path"), kw.get("png"), kw.get("out_format")
    if csv_path:
        _write_csv(csv_path, labels, m, files)
    if png:
        from ..core.drawing import render_matrix

        ticks, groups = matrix_axes(kw.get("ids") or [None] * len(labels), files, labels)
        render_matrix(m, ticks, png, title=kw.get("title") or f"similarity of {len(labels)} SECs", groups=groups)
    if out_format == "json":
        click.echo(json.dumps({"labels": labels, "files": files,
                               "matrix": [[round(v, 6) for v in row] for row in m.tolist()]}, indent=2))
        return
    if out_format is None:
        return
    if png or csv_path:
        for p in (csv_path, png):
            if p:
                click.echo(f"{escape(p)}: {len(labels)} x {len(labels)} similarity matrix")
        return
    shown = [escape(x) for x in labels]
    width = max([len(x) for x in shown] + [0])
    click.echo(" " * width + " " + " ".join(f"{i:>5}" for i in range(len(labels))))
    for i, (lab, row) in enumerate(zip(shown, m.tolist())):
        click.echo(f"{lab:>{width}} " + " ".join(f"{v:5.2f}" for v in row) + f"  [{i}]")
