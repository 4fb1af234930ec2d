"""``sec demo``: the toolkit's main job, end to end, on the ontology's own prototypes.

Writes every prototype SEC of the ontology as a document, reads each back,
validates it (structure, primitive rules, its claim) and classifies it with
both methods, prints a compact table, draws the similarity matrix of the 26
instantiations' prototypes (the paper's Fig. 9) and renders one SEC as in
Fig. 1. Everything it needs ships with the package: it works offline from
any directory. Without the ontology it falls back to the six fundamental
SECs of Fig. 7a.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

import click

from ..core.atomic import output_folder
from ..core.terminal import plural
from ._common import echo_diagnostics, epilog, handle_errors


def _slug(name: str) -> str:
    """``ConstructWithBackgroundPrototype`` -> ``construct-with-background``."""
    base = name[: -len("Prototype")] if name.endswith("Prototype") else name
    base = base.replace("XToY", "X-To-Y")
    return re.sub(r"(?<!^)(?=[A-Z])", "-", base).lower().replace("--", "-")


def _prototype_secs() -> list[tuple[str, Any]] | None:
    """(file stem, SEC) of every prototype of the ontology, or None when the ontology is unavailable."""
    try:
        from ..ontology import access as ontology

        protos = ontology.prototypes()
    except (ImportError, OSError, ValueError, KeyError):
        return None
    return [(_slug(p.name), p.sec) for p in protos] or None


def _fundamental_demo(out: Path, colour: bool) -> int:
    """The six fundamental SECs of Fig. 7a: written, read back, validated, shown."""
    from ..core.document import dump, load
    from ..ontology.fundamental import fundamental_secs
    from ..core.validation import iter_errors
    from .core import render_table

    failures = 0
    for sec in fundamental_secs().values():
        path = out / f"{sec.id}.json"
        dump(sec, path)
        back = load(path)
        errors = [d for d in iter_errors(back, file=str(path)) if d.is_error]
        failures += bool(errors)
        verdict = "valid" if not errors else f"INVALID ({plural(len(errors), 'error')})"
        click.echo(f"== {path}: {verdict}")
        click.echo(render_table(back, colour), color=colour)
        click.echo()
    click.echo(f"wrote {len(fundamental_secs())} SEC documents to {out}/")
    return failures


def _table(rows: list[list[str]], header: list[str]) -> list[str]:
    widths = [max(len(r[i]) for r in rows + [header]) for i in range(len(header))]
    fmt = "  ".join(f"{{:{w}}}" for w in widths)
    return [fmt.format(*header), fmt.format(*("-" * w for w in widths))] + [fmt.format(*r) for r in rows]


def _matrix(out: Path) -> tuple[Path, list[str]]:
    """Similarity matrix of the prototypes of the 26 instantiations, drawn as a heatmap; summary lines."""
    import numpy as np

    from ..ontology import access as ontology
    from ..recognition.classification import instantiation_matrix
    from ..core.drawing import render_matrix

    names, goals, m = instantiation_matrix()
    letters = {g.name: g.letter for g in ontology.goal_categories()}
    labels = [f"{n} ({letters.get(g, '?')})" for n, g in zip(names, goals)]
    path = out / "instantiations-matrix.png"
    render_matrix(m, labels, path, title="similarity of the 26 instantiations' prototypes", groups=goals)
    lines = []
    for g in dict.fromkeys(goals):
        idx = [k for k, x in enumerate(goals) if x == g]
        rest = [k for k, x in enumerate(goals) if x != g]
        inside = [m[a, b] for a in idx for b in idx if a != b]
        outside = [m[a, b] for a in idx for b in rest]
        lines.append(f"  {g:10s} inside {np.mean(inside) if inside else 1.0:.2f}  outside {np.mean(outside):.2f}")
    return path, lines


@click.command(epilog=epilog("sec demo", "sec demo /tmp/sec-demo --no-pictures"))
@click.argument("directory", default="sec-demo", type=click.Path(file_okay=False))
@click.option("--color/--no-color", "colour", default=None, help="Colour the tables (default: on a terminal).")
@click.option("--no-pictures", is_flag=True, help="Skip the similarity matrix and the rendered SEC.")
@handle_errors
def demo(directory: str, colour: bool | None, no_pictures: bool) -> None:
    """Write the ontology's prototype SECs to DIRECTORY, validate and classify them, draw the matrix."""
    from ..recognition.classification import classify
    from ..core.document import dump, load
    from ..core.validation import iter_errors

    out = output_folder(directory)
    use_colour = sys.stdout.isatty() if colour is None else colour
    protos = _prototype_secs()
    if protos is None:
        sys.exit(1 if _fundamental_demo(out, use_colour) else 0)
    failures = 0
    rows: list[list[str]] = []
    for stem, sec in protos:
        path = out / f"{stem}.json"
        dump(sec, path)
        back = load(path)
        errors = [d for d in iter_errors(back, file=str(path)) if d.is_error]
        result = classify(back)
        proto = result.methods.get("prototype")
        ok = not errors and result.goal_category == back.manipulation
        failures += not ok
        rows.append([path.name, "yes" if not errors else f"NO ({len(errors)})", str(back.manipulation),
                     result.goal_category or "-", f"{proto.goal_category} {proto.score:.0%}" if proto else "-",
                     ", ".join(result.instantiations) or "-"])
        echo_diagnostics(errors)
    for line in _table(rows, ["file", "valid", "claims", "exact", "prototypes", "instantiations"]):
        click.echo(line)
    click.echo(f"\nwrote {len(protos)} prototype SECs of the ontology to {out}/; "
               f"{len(protos) - failures} valid and classified as claimed")
    if not no_pictures:
        from ..core.drawing import render
        from ..recognition.similarity import THRESHOLD

        matrix_path, summary = _matrix(out)
        click.echo(f"similarity matrix of the 26 instantiations -> {matrix_path} "
                   f"(same manipulation from {THRESHOLD:.0%}); mean similarity per goal category:")
        for line in summary:
            click.echo(line)
        name = next((stem for stem, _ in protos if stem == "construct-with-background"), protos[0][0])
        picture = out / f"{name}.png"
        render(load(out / f"{name}.json"), picture)
        click.echo(f"rendered {name} as in Fig. 1 -> {picture}")
    sys.exit(1 if failures else 0)
