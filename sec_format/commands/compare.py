"""``sec similarity``, ``sec learn`` and ``sec matrix``: comparing SECs and learning model SECs."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any, Callable

import click

from ._batch import batch_options
from ._common import handle_errors, progress, read_sec

FROM_HELP = "Input format (default: from each file name): json, text, graphml, maniac, mcap, turtle, nt, json-ld."

_roles_option = click.option(
    "--roles/--no-roles", "roles", default=None,
    help="Weigh down rows whose pairs differ in role (hand-object vs object-object); default: when both SECs label a hand.")
_mode_option = click.option(
    "--mode", type=click.Choice(["relations", "events"]), default="relations", show_default=True,
    help="Compare rows on the shared key-event timeline (relations) or by each row's own changes (events: "
         "tolerates the extra key events of noisy recordings).")
_weight_option = click.option(
    "--weight", type=click.FloatRange(0.0, 1.0), default=0.5, show_default=True,
    help="Share of the spatial part in the combined similarity (the rest is temporal).")


def _name(sec: Any, path: str) -> str:
    """A short label for a SEC: its ``label``, else its ``id``, else the file (or folder) name."""
    if getattr(sec, "label", None):
        return str(sec.label)
    if getattr(sec, "id", None):
        return str(sec.id)
    p = Path(path)
    if p.name in ("SEC.dat", "GraphML.xml"):
        return p.parent.name
    return p.name if p.is_dir() else p.stem


def _pair_name(sec: Any, index: int) -> str:
    a, b = sec.rows[index].pair
    return f"{a}-{b}"


@click.command()
@click.argument("a", type=click.Path(dir_okay=True))
@click.argument("b", type=click.Path(dir_okay=True))
@click.option("--format", "out_format", type=click.Choice(["text", "json"]), default="text", show_default=True,
              help="Print as text or as JSON.")
@click.option("--from", "in_format", metavar="FORMAT", help=FROM_HELP)
@_weight_option
@_roles_option
@_mode_option
@click.option("-v", "--verbose", is_flag=True, help="Also list the corresponding rows and key events.")
@handle_errors
def similarity(a: str, b: str, out_format: str, in_format: str | None, weight: float, roles: bool | None,
               mode: str, verbose: bool) -> None:
    """Similarity of two SECs: spatial, temporal and combined, each in [0, 1].

    The papers treat two manipulations as the same from 65 % on.
    """
    from ..similarity import THRESHOLD, similarity as measure

    sa, sb = read_sec(a, in_format), read_sec(b, in_format)
    s = measure(sa, sb, weight=weight, roles=roles, mode=mode)
    rows = [{"a": _pair_name(sa, i), "b": _pair_name(sb, j), "similarity": round(score, 6)}
            for (i, j), score in zip(s.row_map, s.row_scores)]
    if out_format == "json":
        doc = {"a": a, "b": b, "spatial": s.spatial, "temporal": s.temporal, "similarity": s.similarity,
               "same": s.same, "threshold": THRESHOLD, "rows": rows, "columns": [list(p) for p in s.column_map]}
        click.echo(json.dumps(doc, indent=2))
        return
    click.echo(f"spatial     {s.spatial:.3f}")
    click.echo(f"temporal    {s.temporal:.3f}")
    verdict = "the same manipulation" if s.same else "different manipulations"
    click.echo(f"similarity  {s.similarity:.3f}  ({verdict} at the {THRESHOLD:.0%} threshold)")
    if verbose:
        click.echo("rows:")
        for r in rows:
            click.echo(f"  {r['a']:>12} ~ {r['b']:<12} {r['similarity']:.3f}")
        click.echo("key events: " + " ".join(f"{i}~{j}" for i, j in s.column_map))


@click.command()
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=True))
@click.option("--label", "label", help="Label of the model (default: the first observation's label).")
@click.option("-o", "--output", required=True, type=click.Path(dir_okay=False),
              help="Where to write the model SEC (format from the name; .json keeps confidences and anchors).")
@click.option("--threshold", type=click.FloatRange(0.0, 1.0), default=None,
              help="Least confidence (share of observations) a row or key event needs to stay [default: 0.5].")
@click.option("--increment", type=click.FloatRange(min=0.0, min_open=True), default=None,
              help="What a match adds to a weight [default: 0.1].")
@click.option("--match", type=click.FloatRange(0.0, 1.0), default=None,
              help="Least row / key-event similarity that counts as a match [default: 0.5].")
@click.option("--seed", type=click.Choice(["first", "medoid"]), default="first", show_default=True,
              help="Start the model from the first observation (as in the paper) or the one most similar to all others.")
@_mode_option
@click.option("--denoise", is_flag=True,
              help="Clean vision-derived SECs (MANIAC) of tracking noise first, as sec classify --denoise.")
@click.option("--from", "in_format", metavar="FORMAT", help=FROM_HELP)
@click.option("--to", "out_format", metavar="FORMAT", help="Output format (default: from the output name).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success.")
@handle_errors
def learn(files: tuple[str, ...], label: str | None, output: str, threshold: float | None,
          increment: float | None, match: float | None, seed: str, mode: str, denoise: bool,
          in_format: str | None, out_format: str | None, quiet: bool) -> None:
    """Learn a model SEC from several observations of one manipulation (Fig. 8, step 5B).

    Rows and key events seen in too few observations are dropped; the model
    carries a confidence per row and key event and its temporal anchors.
    """
    from ..converters.registry import detect, get_format, write
    from ..learning import DEFAULT_INCREMENT, DEFAULT_MATCH, DEFAULT_THRESHOLD, learn as learn_model

    secs = []
    with progress(list(files), "reading") as items:
        for path in items:
            secs.append(read_sec(path, in_format))
    if denoise:
        from ..classification import prepare

        secs = [prepare(s, clean=True) for s in secs]
    model = learn_model(secs, label=label,
                        threshold=DEFAULT_THRESHOLD if threshold is None else threshold,
                        increment=DEFAULT_INCREMENT if increment is None else increment,
                        match=DEFAULT_MATCH if match is None else match, seed=seed, mode=mode)
    write(model, output, out_format)
    fmt = get_format(out_format) if out_format else detect(output, for_writing=True)
    if fmt.name == "text":
        from ..textformat import text_losses

        lost = text_losses(model)
        if lost:
            click.echo(f"{output}: warning: the text table does not keep {', '.join(lost)}; "
                       "write .json to keep the model's confidences and anchors", err=True)
    if not quiet:
        info = model.meta.get("learning", {})
        rows, cols = model.shape
        click.echo(f"{output}: model {model.label or ''!s} from {len(secs)} observation{'s' if len(secs) != 1 else ''}: "
                   f"{rows} rows x {cols} key events (dropped {info.get('dropped_rows', 0)} rows, "
                   f"{info.get('dropped_columns', 0)} key events), {len(model.meta.get('anchors', []))} temporal anchors")


def _write_csv(path: str, labels: list[str], matrix: Any) -> None:
    import csv
    import io

    from ..document import atomic_write

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([""] + labels)
    for lab, row in zip(labels, matrix.tolist()):
        w.writerow([lab] + [f"{v:.6f}" for v in row])
    atomic_write(path, buf.getvalue())


class _Bar:
    """A progress bar over matrix rows on a terminal, silent otherwise."""

    def __init__(self, total: int, label: str) -> None:
        self.bar = click.progressbar(length=total, label=label, file=sys.stderr) if sys.stderr.isatty() and total > 1 else None

    def __enter__(self) -> Callable[[int], None] | None:
        if self.bar is None:
            return None
        self.bar.__enter__()
        return self.bar.update

    def __exit__(self, *exc: object) -> None:
        if self.bar is not None:
            self.bar.__exit__(*exc)  # type: ignore[arg-type]


@click.command()
@batch_options("matrix")
@click.argument("files", nargs=-1, required=False, type=click.Path(dir_okay=True))
@click.option("--png", "png", type=click.Path(dir_okay=False), help="Draw the matrix as a heatmap (.png, .svg or .pdf).")
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False), help="Write the matrix as CSV.")
@click.option("--format", "out_format", type=click.Choice(["text", "json"]), default="text", show_default=True,
              help="Print the matrix as a text table or as JSON.")
@click.option("--workers", type=click.IntRange(0), default=1, show_default=True,
              help="Processes to compute with (0: one per CPU).")
@click.option("--from", "in_format", metavar="FORMAT", help=FROM_HELP)
@click.option("--title", help="Title of the heatmap.")
@_weight_option
@_roles_option
@_mode_option
@handle_errors
def matrix(files: tuple[str, ...], png: str | None, csv_path: str | None, out_format: str, workers: int,
           in_format: str | None, title: str | None, weight: float, roles: bool | None, mode: str) -> None:
    """Similarity matrix of SEC files, like the paper's figure 9 (labels from each file's label, id or name)."""
    from ..similarity import similarity_matrix

    secs, labels = [], []
    with progress(list(files), "reading") as items:
        for path in items:
            sec = read_sec(path, in_format)
            secs.append(sec)
            labels.append(_name(sec, path))
    with _Bar(len(secs), "comparing") as update:
        m = similarity_matrix(secs, workers=workers, weight=weight, roles=roles, mode=mode, progress=update)
    groups = labels if len(set(labels)) < len(labels) else None
    if csv_path:
        _write_csv(csv_path, labels, m)
    if png:
        from ..drawing import render_matrix

        render_matrix(m, labels, png, title=title or f"similarity of {len(secs)} SECs", groups=groups)
    if out_format == "json":
        click.echo(json.dumps({"labels": labels, "files": list(files),
                               "matrix": [[round(v, 6) for v in row] for row in m.tolist()]}, indent=2))
        return
    if png or csv_path:
        for p in (csv_path, png):
            if p:
                click.echo(f"{p}: {len(secs)} x {len(secs)} similarity matrix")
        return
    width = max(len(x) for x in labels)
    click.echo(" " * width + " " + " ".join(f"{i:>5}" for i in range(len(labels))))
    for i, (lab, row) in enumerate(zip(labels, m.tolist())):
        click.echo(f"{lab:>{width}} " + " ".join(f"{v:5.2f}" for v in row) + f"  [{i}]")
