"""``sec similarity``, ``sec learn`` and ``sec matrix``: comparing SECs and learning model SECs."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any, Callable

import click

from ..core.terminal import escape, json_text, plural
from ._common import (EXIT_USAGE, RECORD_FORMATS, complete_formats, detect_format, epilog, fail, force_option, format_option,
                      handle_errors, progress, read_sec, warn)
from ._batch import batch_options
from ._shared import _name, _prepared, report_matrix

FROM_HELP = "Input format (default: from each file name): json, text, graphml, maniac, mcap, turtle, nt, json-ld."

_roles_option = click.option(
    "--roles/--no-roles", "roles", default=None,
    help="Weigh down rows whose pairs differ in role (hand-object vs object-object); default: when both SECs label a hand.")
_mode_option = click.option(
    "--mode", type=click.Choice(["relations", "events"]), default="relations", show_default=True,
    help="Compare rows on the shared key-event timeline (relations) or by each row's own changes (events: "
         "tolerates the extra key events of noisy recordings).")
_denoise_option = click.option(
    "--denoise/--no-denoise", "denoise", default=None,
    help="Clean SECs of tracking noise first, or never [default: vision-derived SECs (MANIAC) are cleaned, "
         "as sec classify and sec learn do].")


_weight_option = click.option(
    "--weight", type=click.FloatRange(0.0, 1.0), default=0.5, show_default=True,
    help="Share of the spatial part in the combined similarity (the rest is temporal).")


def _pair_name(sec: Any, index: int) -> str:
    a, b = sec.rows[index].pair
    return f"{a}-{b}"


@click.command(epilog=epilog("sec similarity tests/data/fundamental/hide.json tests/data/text/hide.sec",
                             "sec similarity tests/data/fundamental/construct.json tests/data/fundamental/destroy.json -v",
                             "sec similarity tests/data/fundamental/hide.json tests/data/fundamental/break.json --format json"))
@click.argument("a", type=click.Path(dir_okay=True))
@click.argument("b", type=click.Path(dir_okay=True))
@format_option("text", "json")
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"), help=FROM_HELP)
@_weight_option
@_roles_option
@_mode_option
@_denoise_option
@click.option("-v", "--verbose", is_flag=True, help="Also list the corresponding rows and key events.")
@handle_errors
def similarity(a: str, b: str, out_format: str, in_format: str | None, weight: float, roles: bool | None,
               mode: str, denoise: bool | None, verbose: bool) -> None:
    """Similarity of two SECs: spatial, temporal and combined, each in [0, 1].

    The papers treat two manipulations as the same from 65 % on.
    """
    from ..recognition.similarity import THRESHOLD, similarity as measure

    sa, sb = _prepared(read_sec(a, in_format), denoise), _prepared(read_sec(b, in_format), denoise)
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
            click.echo(f"  {escape(r['a']):>12} ~ {escape(r['b']):<12} {r['similarity']:.3f}")
        click.echo("key events: " + " ".join(f"{i}~{j}" for i, j in s.column_map))


@click.command(epilog=epilog("sec learn tests/data/similarity/put-noisy-*.sec --label put-on-top -o put-on-top.json",
                             "sec learn demos/*.mcap --anchors --label 'push together' -o model.json",
                             "sec learn tests/data/similarity/put-noisy-*.sec -o m.json -q --format json",
                             "sec learn tests/data/maniac/small -o models/"))
@click.argument("files", nargs=-1, required=True, type=click.Path(dir_okay=True))
@click.option("--label", "label", help="Label of the model (default: the first observation's label).")
@click.option("-o", "--output", required=True, type=click.Path(),
              help="Where to write the model SEC (format from the name; .json keeps confidences, anchors, exemplars); "
                   "for a labelled data set, the folder of the model set.")
@click.option("--goal-category", help="The model's goal category [default: looked up in the ontology from the label].")
@click.option("--threshold", type=click.FloatRange(0.0, 1.0), default=None,
              help="Least confidence (share of observations) a row or key event needs to stay [default: 0.5].")
@click.option("--increment", type=click.FloatRange(min=0.0, min_open=True), default=None,
              help="What a match adds to a weight [default: 0.1].")
@click.option("--match", type=click.FloatRange(0.0, 1.0), default=None,
              help="Least row / key-event similarity that counts as a match [default: 0.5].")
@click.option("--paper", is_flag=True,
              help="The paper's step 5B alone: one model from all observations, seeded by --seed, no outliers set aside.")
@click.option("--seed", type=click.Choice(["first", "medoid"]), default=None,
              help="With --paper: start from the first observation (the paper, default) or the most typical one "
                   "(always the most typical without --paper).")
@click.option("--mode", type=click.Choice(["relations", "events"]), default="relations", show_default=True,
              help="The correspondence of step 5B: rows on the shared key-event timeline or by their own changes.")
@click.option("--match-mode", type=click.Choice(["relations", "events"]), default="events", show_default=True,
              help="How sec classify compares inputs with this model (recorded in the model file).")
@click.option("--denoise/--no-denoise", "denoise", default=None,
              help="Clean the observations of tracking noise first, or not [default: when vision-derived, e.g. MANIAC]; "
                   "recorded in the model, so sec classify prepares its input the same way.")
@click.option("--labels/--no-labels", default=True, show_default=True,
              help="Learn from the object labels, or strip them first (a model for unlabelled input); recorded in "
                   "the model, so sec classify strips its input's labels too.")
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"), help=FROM_HELP)
@click.option("--to", "to_format", metavar="FORMAT", shell_complete=complete_formats("writer"),
              help="Output format (default: from the output name).")
@format_option("text", "json", help="Report the model as text lines, or as one JSON object (printed even with -q).")
@click.option("-q", "--quiet", is_flag=True, help="Print nothing on success, and no warnings.")
@click.option("--anchors", "with_anchors", is_flag=True,
              help="Also compute the spatial anchors from the observations' poses, store and print them (sec anchors).")
@click.option("--up", metavar="auto|X,Y,Z", default=None,
              help="With --anchors: the recordings' positions are in a camera's frame (MANIAC: z is depth); turn them so "
                   "that this direction is up before the anchors are computed. auto: the normal of the table plane "
                   "through the objects at each recording's first key event (the recordings' common one where a "
                   "recording's own cannot be told).")
@force_option
@handle_errors
def learn(files: tuple[str, ...], label: str | None, output: str, goal_category: str | None, threshold: float | None,
          increment: float | None, match: float | None, paper: bool, seed: str | None, mode: str, match_mode: str,
          denoise: bool | None, labels: bool,
          in_format: str | None, to_format: str | None, out_format: str, quiet: bool, with_anchors: bool = False,
          up: str | None = None) -> None:
    """Learn a model of one manipulation from several observations (Fig. 8, steps 5A and 5B).

    FILES are recordings, or folders of one class's recordings; a single labelled data set (a folder of class
    folders, MANIAC layout, or a CSV of path,label) learns a model set instead: one model file per class in the
    folder -o and their calibration (calibration.json), which sec classify --models reads.

    The model SEC keeps the rows and key events most observations share, with
    a confidence each; observations far from the rest are set aside (and
    reported), a second group of similar ones gets a model of its own. The file
    also records how observations were prepared, the objects seen in each role,
    consistent durations and the observations as exemplars for sec classify.
    """
    from ..converters.registry import get_format, write
    from ..recognition.models import learn_model

    kw: dict[str, Any] = {k: v for k, v in (("threshold", threshold), ("increment", increment), ("match", match))
                          if v is not None}
    if paper or seed is not None:
        kw["seed"] = seed or "first"
        paper = paper or seed == "first"
    data = _data_set(files)
    if data is not None:
        from ..core.errors import UsageError

        for given, opt in ((label, "--label"), (goal_category, "--goal-category"), (with_anchors or None, "--anchors"),
                           (up, "--up"),
                           (to_format if to_format not in (None, "json") else None, "--to")):
            if given is not None:
                raise UsageError(f"{opt} does not apply to a model set (one model per class, labelled by the data)",
                                 file=data, code="usage")
        _learn_set(data, output, dict(kw, clean=denoise, robust=not paper, match_mode=match_mode, learn_mode=mode,
                                      labels=labels), in_format, out_format, quiet)
        return
    direction = _up_direction(up, with_anchors)
    secs = []
    with progress(_recordings(files), "reading") as items:
        for path in items:
            secs.append(read_sec(path, in_format))
    name = label if label is not None else next((s.label for s in secs if s.label), None) or Path(output).stem
    if goal_category is not None:
        from ..ontology.access import goal_category as lookup

        goal_category = str(lookup(goal_category).name)
    from ..recognition.classification import zero_shot_goal

    learned = learn_model(secs, name, goal_category=goal_category, clean=denoise, robust=not paper,
                          match_mode=match_mode, learn_mode=mode, labels=labels,
                          zero_shot=[zero_shot_goal(s, labels, denoise) for s in secs], **kw)
    model = learned.to_sec()
    if with_anchors:  # spatial anchors (step 6B) from the observations as the model saw them (commands/execution.py)
        from .execution import add_anchors

        read = [learned.preparation.apply(s) for s in secs]
        if up is not None:   # camera frames: the poses turned so that the table's up is z (execution/camera.py)
            read = _levelled(read, direction, secs)
        model = add_anchors(model, files, read=read)
    fmt = get_format(to_format) if to_format else detect_format(output, True)
    write(model, output, fmt.name)
    if fmt.name == "text":
        from ..core.textformat import text_losses

        lost = text_losses(model)
        if lost:
            warn(f"the text table does not keep {', '.join(lost)}; write .json to keep the model's "
                 "confidences, anchors and exemplars", file=output, code="text-loses")
    if out_format == "json":
        click.echo(json_text(_learn_report(output, name, len(secs), learned, model, with_anchors), indent=2,
                             default=str))
        return
    if not quiet:
        _print_learned(output, name, len(secs), learned)
        if with_anchors:
            from .execution import print_anchors

            print_anchors(model)


def _up_direction(up: str | None, with_anchors: bool) -> tuple[float, float, float] | None:
    """``--up``'s direction (None for auto or not given); a bad value or ``--up`` without ``--anchors`` is a usage error."""
    from ..core.errors import UsageError

    if up is None or up == "auto":
        if up is not None and not with_anchors:
            raise UsageError("--up turns the poses the spatial anchors are computed from: give --anchors too", code="usage")
        return None
    if not with_anchors:
        raise UsageError("--up turns the poses the spatial anchors are computed from: give --anchors too", code="usage")
    parts = up.split(",")
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values) or math.hypot(*values) < 1e-9:
        raise UsageError(f"--up {up!r}: give auto or a direction X,Y,Z (three numbers, not all 0)", code="usage")
    return values  # type: ignore[return-value]


def _levelled(secs: list[Any], up: tuple[float, float, float] | None, raw: list[Any]) -> list[Any]:
    """The observations turned so that ``up`` (None: each one's table normal in ``raw``, the recordings as read:
    :func:`~sec_format.execution.camera.level_all`) is z; one turned by the recordings' common up is warned about."""
    from ..core.errors import UsageError
    from ..execution.camera import level_all

    try:
        out, notes = level_all(secs, up, raw)
    except ValueError as exc:
        raise UsageError(f"--up auto: {exc}; give the direction as --up X,Y,Z", code="usage") from None
    for note in notes:
        warn(note, code="up-common")
    return out


def _print_learned(output: str, name: str | None, n: int, learned: Any) -> None:
    """``sec learn``'s text lines about one learned model."""
    import math

    info = learned.sec.meta.get("learning", {})
    rows, cols = learned.sec.shape
    click.echo(f"{escape(output)}: model {escape(name or '')} from {plural(n, 'observation')}: "
               f"{plural(rows, 'row')} x {plural(cols, 'key event')} (dropped "
               f"{plural(info.get('dropped_rows', 0), 'row')}, {plural(info.get('dropped_columns', 0), 'key event')}), "
               f"{plural(len(learned.sec.meta.get('anchors', [])), 'temporal anchor')}; goal category "
               f"{learned.goal_category or 'unknown'}; cleaning {'on' if learned.preparation.clean else 'off'}"
               + ("" if learned.preparation.labels else "; object labels stripped"))
    if len(learned.models) > 1:
        click.echo(f"  {len(learned.models) - 1} further model SEC(s) for a group of observations that differ")
    for o in learned.outliers:
        click.echo(f"  set aside as an outlier: {escape(str(o['id']))} (similarity to the most typical {o['similarity_to_medoid']:.2f})")
    for role in ("tool", "object", "second"):
        if learned.roles.get(role):
            seen = learned.role_counts.get(role, 0)
            labs = ", ".join(f"{escape(str(k))} {v}" for k, v in sorted(learned.roles[role].items(), key=lambda kv: -kv[1]))
            click.echo(f"  role {role}: in {seen}/{n} observations; labels: {labs}")
    for k, st in learned.durations.items():
        if st["observations"] < 2:
            continue
        click.echo(f"  duration {k}: median {_num(math.exp(st['mean_log']))} (spread x{math.exp(st['sd_log']):.2f}, "
                   f"{st['observations']} observations){'; consistent: used as evidence' if st['consistent'] else ''}")


def _data_set(files: tuple[str, ...]) -> str | None:
    """The one argument of ``sec learn`` when it is a labelled data set (a .csv of path,label, or a folder of
    class folders: a folder that is no recording and holds a folder that is no recording either), else None."""
    if len(files) != 1:
        return None
    p = Path(files[0])
    if p.is_file() and p.suffix.lower() == ".csv":
        return files[0]
    if not p.is_dir() or _is_recording(p):
        return None
    return files[0] if any(c.is_dir() and not c.name.startswith(".") and not _is_recording(c)
                           for c in p.iterdir()) else None


def _is_recording(p: Path) -> bool:
    """Whether a folder is one recording (MANIAC files, .graphml sheets), as the readers tell."""
    from ..core.errors import SecError

    try:
        detect_format(str(p))
        return True
    except SecError:
        return False


def _recordings(files: tuple[str, ...]) -> list[str]:
    """The arguments with every folder that is no recording replaced by its items (a folder of one class's
    recordings, e.g. ``HIDING_SECs/``), sorted."""
    out: list[str] = []
    for f in files:
        p = Path(f)
        if p.is_dir() and not _is_recording(p):
            items = sorted(str(c) for c in p.iterdir() if not c.name.startswith("."))
            out.extend(items or [f])  # an empty folder: read_sec names it
        else:
            out.append(f)
    return out


def _learn_set(data: str, output: str, learn_kw: dict[str, Any], in_format: str | None, out_format: str,
               quiet: bool) -> None:
    """``sec learn DATA -o DIR``: one model file per class of a labelled data set and the set's calibration
    (:mod:`sec_format.recognition.modelsets`), so that ``sec classify --models DIR`` reads it."""
    from ..converters.dataset import read_dataset
    from ..converters.registry import write
    from ..core.atomic import output_folder
    from ..recognition.modelsets import CALIBRATION_FILE, calibrated, learn_set, model_file_name
    from ._shared import _load_models

    items = read_dataset(data, in_format)
    learned = learn_set(items, **learn_kw)
    folder = output_folder(output)
    names = [model_file_name(m.label) for m in learned]
    if len(set(names)) < len(names):
        fail(f"two class labels give the same model file name ({', '.join(sorted(names))})", EXIT_USAGE, file=data)
    others = sorted(f.name for f in folder.glob("*.json") if f.name not in names and f.name != CALIBRATION_FILE)
    if others:
        fail(f"the folder holds other model files ({', '.join(others[:3])}{', ...' if len(others) > 3 else ''}), "
             "which sec classify --models would read as part of the set: write the set into a folder of its own",
             EXIT_USAGE, file=output)
    counts = {m.label: sum(1 for _, lab, _ in items if lab == m.label) for m in learned}
    paths = [str(folder / n) for n in names]
    for m, path in zip(learned, paths):
        write(m.to_sec(), path, "json")
    cal = calibrated(_load_models(tuple(paths)))  # on the files as sec classify reads them: the same key
    if cal.note:
        warn(cal.note, file=cal.path, code="calibration-not-stored")
    comb = cal.combiner.summary() if cal.combiner is not None else "none (fewer than two classes)"
    if out_format == "json":
        click.echo(json_text({"output": output, "models": [_learn_report(p, m.label, counts[m.label], m, None, False)
                                                           for m, p in zip(learned, paths)],
                              "calibration": {"file": cal.path, "key": cal.key, "combination": comb,
                                              "accuracy": None if cal.accuracy != cal.accuracy else cal.accuracy}},
                             indent=2, default=str))
        return
    if not quiet:
        for m, p in zip(learned, paths):
            _print_learned(p, m.label, counts[m.label], m)
        acc = "" if cal.accuracy != cal.accuracy else f", leave-one-out accuracy {cal.accuracy:.1%}"
        click.echo(f"{escape(cal.path or output)}: calibration of the {plural(len(learned), 'model')} ({comb}{acc}), "
                   f"key {cal.key[:12]}")


def _learn_report(output: str, name: str | None, n: int, learned: Any, model: Any, with_anchors: bool) -> dict[str, Any]:
    """``sec learn --format json``: what the text lines say, as one object."""
    info = learned.sec.meta.get("learning", {})
    rows, cols = learned.sec.shape
    doc: dict[str, Any] = {
        "output": output, "label": name, "observations": n, "rows": rows, "key_events": cols,
        "dropped_rows": info.get("dropped_rows", 0), "dropped_key_events": info.get("dropped_columns", 0),
        "temporal_anchors": len(learned.sec.meta.get("anchors", [])), "goal_category": learned.goal_category,
        "cleaning": bool(learned.preparation.clean), "labels": bool(learned.preparation.labels), "further_models": len(learned.models) - 1,
        "outliers": list(learned.outliers),
        "roles": {role: {"observations": learned.role_counts.get(role, 0), "labels": dict(learned.roles[role])}
                  for role in ("tool", "object", "second") if learned.roles.get(role)},
        "durations": dict(learned.durations),
    }
    if with_anchors:
        from ..execution.anchors import ANCHOR_KEY

        doc["spatial_anchors"] = model.meta[ANCHOR_KEY]
    return doc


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


@click.command(epilog=epilog("sec matrix tests/data/fundamental",
                             "sec matrix tests/data/recognition --png matrix.png --csv matrix.csv",
                             "sec matrix secs/ --scheduler dask --address tcp://HOST:8786 --results rows.jsonl"))
@batch_options("matrix")
@click.argument("files", nargs=-1, required=False, type=click.Path(dir_okay=True))
@click.option("--png", "png", type=click.Path(dir_okay=False), help="Draw the matrix as a heatmap (.png, .svg or .pdf).")
@click.option("--csv", "csv_path", type=click.Path(dir_okay=False), help="Write the matrix as CSV.")
@format_option(*RECORD_FORMATS)
@click.option("--workers", type=click.IntRange(0), default=1, show_default=True,
              help="Processes to compute with (0: one per CPU).")
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"), help=FROM_HELP)
@click.option("--title", help="Title of the heatmap.")
@_weight_option
@_roles_option
@_mode_option
@_denoise_option
@force_option
@handle_errors
def matrix(files: tuple[str, ...], png: str | None, csv_path: str | None, out_format: str, workers: int,
           in_format: str | None, title: str | None, weight: float, roles: bool | None, mode: str,
           denoise: bool | None) -> None:
    """Similarity matrix of SEC files, like the paper's figure 9 (labels from each file's label, id or name)."""
    from ..recognition.similarity import similarity_matrix

    secs, labels = [], []
    with progress(list(files), "reading") as items:
        for path in items:
            sec = read_sec(path, in_format)
            secs.append(_prepared(sec, denoise))
            labels.append(_name(sec, path))
    with _Bar(len(secs), "comparing") as update:
        m = similarity_matrix(secs, workers=workers, weight=weight, roles=roles, mode=mode, progress=update)
    report_matrix(m, labels, list(files), {"csv_path": csv_path, "png": png, "title": title, "out_format": out_format,
                                           "ids": [s.id for s in secs]})


def _num(v: float) -> str:
    """A duration as printed: whole frames or seconds from 10 on, three significant digits below (a share)."""
    return f"{v:.0f}" if v >= 10 else f"{v:.3g}"
