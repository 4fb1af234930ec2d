"""``sec evaluate``: cross-validated recognition of a labelled data set, every choice nested in the training folds."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

import click

from ..core.terminal import escape
from ._common import (EXIT_UNREADABLE, complete_formats, deprecated_option, epilog, fail, format_option, handle_errors,
                      warnings_as_lines)


def _write_confusion(out: Path, name: str, rep: Any, title: str) -> list[str]:
    """The confusion matrix of one method as CSV, JSON and PNG (atomically); the paths written."""
    import csv
    import io

    import numpy as np

    from ..core.atomic import output_folder
    from ..core.document import atomic_write
    from ..core.drawing import render_matrix

    output_folder(out)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["truth \\ predicted"] + rep.classes)
    for c, row in zip(rep.classes, rep.confusion):
        w.writerow([c] + row)
    paths = [out / f"confusion-{name}.csv", out / f"confusion-{name}.json", out / f"confusion-{name}.png"]
    atomic_write(paths[0], buf.getvalue())
    atomic_write(paths[1], json.dumps({"classes": rep.classes, "confusion": rep.confusion}, indent=1) + "\n")
    cm = np.asarray(rep.confusion, dtype=float)
    sums = cm.sum(axis=1, keepdims=True)
    with warnings_as_lines(str(paths[2]), code="drawing"):  # class names drawn as printed: escaped
        render_matrix(np.divide(cm, sums, out=np.zeros_like(cm), where=sums > 0), [escape(c) for c in rep.classes],
                      paths[2], title=escape(title))
    return [str(p) for p in paths]


def _write_reliability(out: Path, name: str, calibration: dict[str, Any], title: str) -> str:
    """The reliability diagram of the learned models (accuracy against mean top probability per bin, the
    number of predictions per bin below) as PNG, atomically; its path."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..core.document import atomic_write

    bins = calibration["bins"]
    fig, (top, low) = plt.subplots(2, 1, figsize=(5, 6), gridspec_kw={"height_ratios": [3, 1]}, sharex=True)
    width = bins[0]["upper"] - bins[0]["lower"] if bins else 0.1
    used = [b for b in bins if b["count"]]
    top.plot([0, 1], [0, 1], "--", color="grey", lw=1, label="perfectly calibrated")
    top.bar([b["lower"] for b in used], [b["accuracy"] for b in used], width=width, align="edge",
            edgecolor="black", color="#6a9fd4", label="accuracy")
    top.plot([b["confidence"] for b in used], [b["accuracy"] for b in used], "o-", color="#c0392b", ms=4,
             label="accuracy at the mean top probability")
    top.set_xlim(0, 1)
    top.set_ylim(0, 1)
    top.set_ylabel("accuracy")
    ece = calibration.get("expected_calibration_error")
    top.set_title(f"{title}\nexpected calibration error {ece:.1%}" if ece is not None else title)
    top.legend(loc="upper left", fontsize=8)
    low.bar([b["lower"] for b in bins], [b["count"] for b in bins], width=width, align="edge", edgecolor="black",
            color="#bbbbbb")
    low.set_xlabel("top probability (confidence)")
    low.set_ylabel("predictions")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    path = out / f"reliability-{name}.png"
    atomic_write(path, buf.getvalue())
    return str(path)


def _text(report: Any) -> list[str]:
    lines = [f"{report.items} items, {len(report.methods['learned'].classes)} classes, "
             + (f"{report.repeats} x {report.folds}-fold stratified" if report.protocol == "kfold" else "leave-one-out")
             + f", object labels {'used' if report.labels else 'stripped'} ({report.seconds:.1f} s)",
             f"{'method':<10} {'accuracy':>8}  {'95% interval':<15} {'goal category':>13}"]
    for name, m in report.methods.items():
        goal = "" if m.goal_accuracy is None else f"{m.goal_accuracy:.1%}"
        lines.append(f"{name:<10} {m.accuracy:>8.1%}  {m.interval[0]:.1%}-{m.interval[1]:.1%}   {goal:>13}")
    learned = report.methods["learned"]
    lines.append("per class (learned models): precision recall F1")
    for c, v in learned.per_class.items():
        lines.append(f"  {c:<14} {v['precision']:.2f} {v['recall']:.2f} {v['f1']:.2f}")
    if learned.misclassified:
        lines.append("misclassified (learned models): file, truth, times wrong, top two")
        for w in learned.misclassified[:20]:
            top = ", ".join(f"{k} {v:.3f}" for k, v in w["top"])
            lines.append(f"  {w['file']} {w['truth']} x{w['times']}: {top}")
        if len(learned.misclassified) > 20:
            lines.append(f"  ... and {len(learned.misclassified) - 20} more (--format json lists all)")
    if report.outliers:
        lines.append("observations set aside as outliers (folds): "
                     + ", ".join(f"{k} {v}" for k, v in list(report.outliers.items())[:10]))
    top_w = next(iter(report.weights.items()), None)
    if top_w:
        lines.append(f"weights chosen by the inner cross-validation: most often {top_w[0]} ({top_w[1]} folds)")
    cal = report.calibration
    if cal.get("expected_calibration_error") is not None:
        lines.append(f"calibration (learned models): expected calibration error {cal['expected_calibration_error']:.1%} "
                     f"over {cal['predictions']} test predictions ({len(cal['bins'])} bins of the top probability)")
    if report.coefficients:
        lines.append("coefficients fitted per fold (mean, sd): " + ", ".join(
            f"{k} {v['mean']:.2f} ({v['sd']:.2f})" for k, v in report.coefficients.items()))
    return lines


@click.command(epilog=epilog("sec evaluate tests/data/maniac/small --folds 3 --repeats 1 -o small-eval",
                             "sec evaluate list.csv --protocol loo --no-labels --format json -o small-loo > small-loo.json",
                             "sec evaluate data/ --scheduler dask --address tcp://HOST:8786"))
@click.argument("data", type=click.Path(exists=False))
@click.option("--protocol", type=click.Choice(["kfold", "loo"]), default="kfold", show_default=True,
              help="Repeated stratified k-fold or leave-one-out.")
@click.option("--folds", type=click.IntRange(min=2), default=5, show_default=True, help="Folds per repeat (kfold).")
@click.option("--repeats", type=click.IntRange(min=1), default=10, show_default=True, help="Repeats (kfold).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the fold shuffles.")
@click.option("--labels/--no-labels", default=True, show_default=True,
              help="Use object labels as evidence, or strip them (as for unlabelled segments).")
@click.option("--denoise/--no-denoise", "denoise", default=None,
              help="Clean the SECs first [default: when they are vision-derived, e.g. MANIAC].")
@click.option("--paper", is_flag=True, help="Learn with the paper's step 5B alone (no outlier handling).")
@click.option("--workers", type=click.IntRange(min=0), default=0, show_default=True,
              help="Processes for the folds (0: one per CPU this process may use).")
@click.option("--scheduler", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="Run the folds on this machine (--workers processes) or on a Dask cluster.")
@click.option("--address", metavar="URL", help="The Dask scheduler, e.g. tcp://HOST:8786.")
@click.option("-o", "--output", "out_dir", type=click.Path(file_okay=False), default="sec-evaluate", show_default=True,
              help="Folder for the confusion matrices (PNG, CSV, JSON per method).")
@deprecated_option("--out", "--output", "out_dir")
@format_option("text", "json", help="Print a table or the whole report as JSON.")
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"),
              help="Input format of the items (default: from each name).")
@handle_errors
def evaluate(data: str, protocol: str, folds: int, repeats: int, seed: int, labels: bool, denoise: bool | None,
             paper: bool, workers: int, scheduler: str, address: str | None, out_dir: str, out_format: str,
             in_format: str | None) -> None:
    """Cross-validate recognition on DATA: a folder of class folders (MANIAC layout) or a CSV of path,label.

    Reports learned models, nearest neighbour and zero-shot (ontology only):
    accuracy with a 95 % Wilson interval, per-class precision, recall and F1,
    confusion matrices, misclassified files. Matching weights are chosen by an
    inner cross-validation of each training fold, never on its test fold.
    With --scheduler dask the folds run on the cluster at --address (the same
    report).
    """
    from collections import Counter

    from ..scale.batch import BatchError, check_scheduler, connect

    from ..core.atomic import output_folder
    from ..converters.dataset import dataset_entries, read_dataset
    from ..recognition.evaluation import evaluate as run

    if not Path(data).exists():
        fail(f"{data}: no such file or folder", EXIT_UNREADABLE)
    entries = dataset_entries(data)
    counts = Counter(lab for _, lab in entries)
    if len(counts) < 2:
        fail(f"{data}: evaluation needs at least two classes; all {len(entries)} items are {next(iter(counts))!r}",
             EXIT_UNREADABLE)
    if protocol == "kfold" and min(counts.values()) < folds:
        small = min(counts, key=lambda c: counts[c])
        fail(f"{data}: class {small!r} has {counts[small]} item(s), fewer than --folds {folds}", EXIT_UNREADABLE)
    if scheduler == "dask":
        try:  # before reading the data: a missing or unreachable scheduler fails at once
            check_scheduler(scheduler, address)
            connect(address or "").close()
        except BatchError as exc:
            fail(str(exc), EXIT_UNREADABLE)
    items = read_dataset(data, in_format)
    output_folder(out_dir)  # before the folds: an output folder that cannot be made fails at once (exit 73)
    bar = None
    n_folds = len(items) if protocol == "loo" else folds * repeats
    if sys.stderr.isatty():
        bar = click.progressbar(length=n_folds, label="folds", file=sys.stderr)
        bar.__enter__()
    try:
        report = run([(f, lab, s) for f, lab, s in items], protocol=protocol, folds=folds, repeats=repeats, seed=seed,
                     labels=labels, clean=denoise, robust=not paper, workers=workers,
                     progress=bar.update if bar is not None else None, scheduler=scheduler, address=address)
    except BatchError as exc:
        fail(str(exc), EXIT_UNREADABLE)
    finally:
        if bar is not None:
            bar.__exit__(None, None, None)
    out = Path(out_dir)
    written = []
    suffix = "" if labels else "-no-labels"
    for name, m in report.methods.items():
        written += _write_confusion(out, name + suffix, m, f"{name}: {m.accuracy:.1%} ({report.protocol})")
    if report.calibration.get("predictions"):
        written.append(_write_reliability(out, "learned" + suffix, report.calibration,
                                          f"learned models ({report.protocol}{', no labels' if not labels else ''})"))
    if out_format == "json":
        doc = report.to_dict()
        doc["files_written"] = written
        click.echo(json.dumps(doc, indent=1))
        return
    for line in _text(report):  # class names and files come from the data set
        click.echo(escape(line))
    click.echo(f"confusion matrices: {escape(out)}/confusion-*{suffix}.png|csv|json")
    if report.calibration.get("predictions"):
        click.echo(f"reliability diagram: {escape(out)}/reliability-learned{suffix}.png")
