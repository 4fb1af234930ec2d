"""Pictures of a SEC as in the paper's Fig. 1: the event-chain table above the graph sequence.

One small graph per key event: present nodes coloured by role (hand, object,
tool, background), an edge for every touching pair. The node layout is fixed
across key events (hands on top, objects in the middle, the background at the
bottom), so nodes do not jump between panels. matplotlib (Agg backend) and
networkx are imported only when a picture is drawn. Files are written
atomically; the format follows the file name (``.png``, ``.svg``, ``.pdf``).
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

from .model import SEC
from .inputs import SecSource, as_sec

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FORMATS", "ROLE_COLOURS", "RELATION_COLOURS", "render", "figure", "layout", "save_figure",
           "matrix_figure", "render_matrix", "panel_events", "omissions", "node_names", "MAX_PANELS",
           "MAX_TABLE_ROWS", "MAX_ANNOTATED"]

FORMATS = ("png", "svg", "pdf")
ROLE_COLOURS = {"hand": "#d62728", "object": "#1f77b4", "tool": "#ff7f0e", "background": "#7f7f7f"}
RELATION_COLOURS = {"T": "#2ca02c", "N": "#e8e8e8", "A": "#ffffff"}
#: above this many rows the table shows the informative rows only
MAX_TABLE_ROWS = 40
#: above this many cells the table shows colours without letters
MAX_LETTERS = 1500
#: matrices up to this size get their values written in the cells; larger ones say so under the picture
MAX_ANNOTATED = 12
#: graph panels per line of the sequence
PANELS_PER_LINE = 8
#: at most this many graph panels; a longer SEC gets panels at evenly spaced key events, and the title says so
MAX_PANELS = 24


def _format_of(path: str | os.PathLike[str]) -> str:
    suffix = Path(path).suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        from .errors import UsageError

        raise UsageError("cannot tell the picture format from the name; use .png, .svg or .pdf", file=os.fspath(path),
                         code="unknown-format")
    return suffix


def layout(sec: SEC) -> dict[str, tuple[float, float]]:
    """Fixed node positions: hands in the top layer, objects and tools in the middle, background at the bottom."""
    layers: dict[int, list[str]] = {0: [], 1: [], 2: []}
    for n in sec.nodes:
        layers[0 if n.role == "hand" else 2 if n.role == "background" else 1].append(n.id)
    pos: dict[str, tuple[float, float]] = {}
    for depth, ids in layers.items():
        y = 1.0 - depth
        for i, nid in enumerate(ids):
            x = 0.0 if len(ids) == 1 else -1.0 + 2.0 * i / (len(ids) - 1)
            # stagger crowded middle layers so labels do not overlap
            dy = 0.18 * ((i % 2) * 2 - 1) if depth == 1 and len(ids) > 4 else 0.0
            pos[nid] = (x, y + dy)
    return pos


def node_names(sec: SEC) -> dict[str, str]:
    """What a picture calls each node: its label (MANIAC's ``Hand``, ``Cucumber``), with the id when
    several nodes share the label (``Hand 13``, ``Hand 16``); its id when it has no label."""
    from collections import Counter

    shared = Counter(n.label for n in sec.nodes if n.label)
    return {n.id: n.id if not n.label or n.label == n.id else n.label if shared[n.label] == 1 else f"{n.label} {n.id}"
            for n in sec.nodes}


def _table_rows(sec: SEC) -> tuple[list[Any], str]:
    """The rows the table shows: all up to MAX_TABLE_ROWS, else the informative ones, at most the
    MAX_TABLE_ROWS that change most (in the SEC's order); the note says what was left out."""
    rows = list(sec.rows)
    if len(rows) <= MAX_TABLE_ROWS:
        return rows, ""
    changing = [r for r in rows if r.changes]
    if not changing:
        return rows[:MAX_TABLE_ROWS], f" (rows: the first {MAX_TABLE_ROWS} of {len(rows)}, none changes)"
    if len(changing) <= MAX_TABLE_ROWS:
        return changing, f" (informative rows: {len(changing)} of {len(rows)})"
    def n_changes(r: Any) -> int:
        rel = r.relations
        return sum(1 for a, b in zip(rel, rel[1:]) if a != b)

    keep = set(sorted(range(len(changing)), key=lambda i: -n_changes(changing[i]))[:MAX_TABLE_ROWS])
    shown = [r for i, r in enumerate(changing) if i in keep]
    return shown, f" (rows: the {MAX_TABLE_ROWS} of {len(rows)} that change most)"


def omissions(sec: SEC) -> str:
    """What a picture of ``sec`` leaves out (empty when it shows everything), as the title says it."""
    note = _table_rows(sec)[1]
    panels = panel_events(sec.n_events)
    if len(panels) < sec.n_events:
        note += f" (graphs: {len(panels)} of {sec.n_events} key events, evenly spaced)"
    return note


def panel_events(n_events: int) -> list[int]:
    """The key events that get a graph panel: all, or MAX_PANELS evenly spaced ones (first and last included)."""
    if n_events <= MAX_PANELS:
        return list(range(n_events))
    step = (n_events - 1) / (MAX_PANELS - 1)
    return sorted({round(i * step) for i in range(MAX_PANELS)})


def figure(sec: SEC, title: str | None = None, progress: Callable[[int, int], None] | None = None) -> "Figure":
    """A matplotlib Figure with the SEC table and one graph per key event.

    Large SECs are drawn in bounded time and memory: the table shows at most
    MAX_TABLE_ROWS rows (as one image when it has too many cells for letters),
    and at most MAX_PANELS graph panels are drawn; the title says what was left
    out. ``progress(done, total)`` is called after the table and each panel.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import networkx as nx
    from matplotlib.figure import Figure
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Rectangle

    rows, note = _table_rows(sec)
    n = sec.n_events
    panels = panel_events(n)
    note = omissions(sec)
    total = len(panels) + 1
    names = node_names(sec)
    # short names (H, 1, 2) fit in the nodes; labels (Hand 13, Cucumber) go beside them, in panels twice as wide
    inside = all(len(x) <= 3 for x in names.values())
    per_panel_line = PANELS_PER_LINE if inside else PANELS_PER_LINE // 2
    panel_w = 1.7 if inside else 3.4
    lines = (len(panels) + per_panel_line - 1) // per_panel_line
    per_line = min(len(panels), per_panel_line)
    cell = 0.32
    row_names = [f"{names[r.pair[0]]}-{names[r.pair[1]]}" for r in rows]
    name_w = max((len(x) for x in row_names), default=4) * 0.09 + 0.3
    letters = len(rows) * n <= MAX_LETTERS  # beyond that the colours alone say it, and drawing stays fast
    table_w = name_w + cell * n + 0.4
    # a table too large for letters is one image: its cells need not be square, and a moderate width keeps
    # the picture (and the time to write it) bounded however many key events there are
    width = max(table_w, panel_w * per_line, 4.0) if letters else max(panel_w * per_line, 16.0)
    table_h = cell * (len(rows) + 1) + 0.6
    graph_h = 1.8 * lines
    fig = Figure(figsize=(min(width, 40.0), min(table_h + graph_h, 60.0)))
    heights = [table_h] + [graph_h / lines] * lines
    grid = fig.add_gridspec(1 + lines, per_line, height_ratios=heights, hspace=0.35)
    ax = fig.add_subplot(grid[0, :])
    ax.set_axis_off()
    ax.set_xlim(-name_w, cell * n + 0.1)
    ax.set_ylim(-cell * (len(rows) + 0.2), cell * 1.2)
    ax.set_aspect("equal" if letters else "auto", adjustable="box")
    every = 1 if n <= 60 else max(10, n // 20)  # key-event numbers: every one, or every tenth or so
    for k in range(0, n, every):
        ax.text(cell * (k + 0.5), cell * 0.5, str(k), ha="center", va="center", fontsize=7, color="#444444")
    for i, name in enumerate(row_names):
        y = -cell * (i + 1)
        ax.text(-0.08, y + cell / 2, name, ha="right", va="center", fontsize=8, family="monospace")
    if letters:
        boxes, colours = [], []
        for i, r in enumerate(rows):
            y = -cell * (i + 1)
            for k, c in enumerate(r.relations):
                boxes.append(Rectangle((cell * k, y), cell, cell))
                colours.append(RELATION_COLOURS[c])
                ax.text(cell * (k + 0.5), y + cell / 2, c, ha="center", va="center", fontsize=7,
                        color="white" if c == "T" else "#333333")
        ax.add_collection(PatchCollection(boxes, facecolors=colours, edgecolors="#bbbbbb", linewidths=0.5))
    elif rows:  # one image: a pixel block per cell, memory rows x key events x 3 bytes
        import numpy as np

        rgb = {c: tuple(int(v[j:j + 2], 16) for j in (1, 3, 5)) for c, v in RELATION_COLOURS.items()}
        lut = np.zeros((256, 3), dtype=np.uint8)
        for c, v in rgb.items():
            lut[ord(c)] = v
        codes = np.frombuffer("".join(r.relations for r in rows).encode("ascii"), dtype=np.uint8)
        ax.imshow(lut[codes].reshape(len(rows), n, 3), extent=(0, cell * n, -cell * len(rows), 0),
                  interpolation="nearest", aspect="auto")
    if progress is not None:
        progress(1, total)
    head = title or " ".join(x for x in (sec.id or "SEC", f"- {sec.label}" if sec.label else "") if x)
    fig.suptitle(head + note, fontsize=10)
    pos = layout(sec)
    roles = {x.id: x.role for x in sec.nodes}
    for p, k in enumerate(panels):
        g = sec.graph(k)
        gax = fig.add_subplot(grid[1 + p // per_panel_line, p % per_panel_line])
        gax.set_axis_off()
        gax.set_xlim(-1.4, 1.4)
        gax.set_ylim(-1.5, 1.5)
        gax.set_title(f"key event {k}", fontsize=7)
        nodes = list(g.nodes)
        if nodes:
            nx.draw_networkx_edges(g, pos, ax=gax, width=1.5, edge_color="#2ca02c")
            nx.draw_networkx_nodes(g, pos, ax=gax, nodelist=nodes, node_size=160,
                                   node_color=[ROLE_COLOURS.get(roles[x], "#1f77b4") for x in nodes])
            if inside and len(nodes) <= 12:
                nx.draw_networkx_labels(g, pos, labels={x: names[x] for x in nodes}, ax=gax, font_size=6,
                                        font_color="white")
            elif len(nodes) <= 12:
                for x in nodes:
                    px, py, up = *pos[x], roles[x] == "hand" or (roles[x] != "background" and pos[x][1] > 0.0)
                    gax.text(px, py + (0.3 if up else -0.3), names[x], ha="center", va="bottom" if up else "top",
                             fontsize=6, color="#222222")
        if progress is not None:
            progress(p + 2, total)
    handles = [Rectangle((0, 0), 1, 1, color=c) for c in ROLE_COLOURS.values()]
    fig.legend(handles, list(ROLE_COLOURS), loc="lower right", fontsize=7, ncol=4, frameon=False)
    return fig


def save_figure(fig: "Figure", path: str | os.PathLike[str], dpi: int = 120) -> None:
    """Write a Figure atomically in the format its name says."""
    from .document import atomic_write

    fmt = _format_of(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=fmt, dpi=dpi, bbox_inches="tight")
    atomic_write(path, buf.getvalue())


def render(sec: SecSource, path: str | os.PathLike[str], *, title: str | None = None, dpi: int = 120,
           progress: Callable[[int, int], None] | None = None) -> Path:
    """Draw ``sec`` (table and graph sequence) to ``path`` (.png, .svg or .pdf); returns the path.

    ``progress(done, total)`` reports the table and each graph panel (see :func:`figure`).
    """
    sec = as_sec(sec, "render", "sec")
    _format_of(path)
    fig = figure(sec, title, progress)
    save_figure(fig, path, dpi)
    return Path(path)


def _spans(groups: "list[str]") -> "list[tuple[str, int, int]]":
    """The runs of equal consecutive names: ``(name, start, stop)``."""
    spans: list[tuple[str, int, int]] = []
    for k, g in enumerate(groups):
        if spans and spans[-1][0] == g:
            spans[-1] = (g, spans[-1][1], k + 1)
        else:
            spans.append((g, k, k + 1))
    return spans


def matrix_figure(matrix: "Any", labels: "list[str]", title: str = "", groups: "list[str] | None" = None) -> "Figure":
    """A similarity or confusion matrix as a labelled heatmap (Fig. 9 of the paper).

    ``labels`` name the rows and columns (e.g. recording ids); ``groups`` (one name per label, e.g. the
    class or goal category) draws lines between the blocks and, when it is not the labels themselves,
    names each block once in a band above and right of the matrix. The values are written in the cells
    up to MAX_ANNOTATED x MAX_ANNOTATED, in a size that fits the cell; a larger matrix says under the
    picture that its values are read from the colour bar (and the CSV), not written.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    import numpy as np
    from matplotlib.figure import Figure

    m = np.asarray(matrix, dtype=float)
    n = len(labels)
    size = max(4.0, 0.32 * n + 2.5) if n > MAX_ANNOTATED else max(4.0, 0.55 * n + 2.5)
    fig = Figure(figsize=(size + 1.0, size))
    ax = fig.add_subplot(1, 1, 1)
    vmax = 1.0 if m.size and m.max() <= 1.0 else float(m.max() or 1.0)
    im = ax.imshow(m, cmap="viridis", vmin=0.0, vmax=vmax)
    ax.set_xticks(range(n), labels, rotation=90, fontsize=7)
    ax.set_yticks(range(n), labels, fontsize=7)
    if n <= MAX_ANNOTATED:
        cell_pt = 72.0 * 0.75 * size / max(n, 1)  # the axes take about three quarters of the figure
        font = max(6.0, min(11.0, 0.3 * cell_pt))
        for i in range(m.shape[0]):
            for j in range(m.shape[1]):
                v = m[i, j]
                text = f"{v:.0%}"[:-1] if vmax == 1.0 else f"{v:g}"
                ax.text(j, i, text, ha="center", va="center", fontsize=font,
                        color="black" if v > 0.6 * vmax else "white")
    elif n:
        ax.set_xlabel(f"values by colour: the cells of matrices up to {MAX_ANNOTATED} x {MAX_ANNOTATED} are numbered, "
                      f"sec matrix --csv writes the values", fontsize=8, color="#444444")
    band = 0.0  # how far (points) the group band reaches out of the axes
    if groups:
        spans = _spans(list(groups))
        for _, start, _stop in spans[1:]:
            ax.axhline(start - 0.5, color="white", linewidth=1.2)
            ax.axvline(start - 0.5, color="white", linewidth=1.2)
        if list(groups) != list(labels):
            band = _group_band(ax, spans, size)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04 + band / (72.0 * 0.75 * size))
    if title:
        ax.set_title(title, fontsize=10, pad=6.0 + band)
    return fig


def _group_band(ax: "Any", spans: "list[tuple[str, int, int]]", size: float) -> float:
    """Name each block of rows and columns once: a band of alternating shades above the matrix (columns)
    and right of it (rows), the name along the band where the block is long enough, across it otherwise.
    Returns how far (points) the band with its names reaches out of the axes."""
    from matplotlib.patches import Rectangle as rectangle
    from matplotlib.transforms import blended_transform_factory as blend

    per_cell = 72.0 * 0.75 * size / max(spans[-1][2], 1)  # points per cell along an axis
    thick = 12.0  # points
    longest = max(len(g) for g, _, _ in spans) * 4.6  # points of the longest name at 8 pt
    across = any((stop - start) * per_cell < len(g) * 4.6 + 4 for g, start, stop in spans)
    reach = thick + (longest if across else 0.0)
    axes_pt = 72.0 * 0.75 * size
    top, right = blend(ax.transData, ax.transAxes), blend(ax.transAxes, ax.transData)
    off, depth = 2.0 / axes_pt, thick / axes_pt
    for k, (g, start, stop) in enumerate(spans):
        shade = "#d9d9d9" if k % 2 == 0 else "#b3b3b3"
        mid = (start + stop - 1) / 2
        ax.add_patch(rectangle((start - 0.5, 1 + off), stop - start, depth, transform=top, facecolor=shade,
                               edgecolor="none", clip_on=False))
        ax.add_patch(rectangle((1 + off, start - 0.5), depth, stop - start, transform=right, facecolor=shade,
                               edgecolor="none", clip_on=False))
        if across:
            ax.text(mid, 1 + off + depth + 0.005, g, transform=top, rotation=90, ha="center", va="bottom",
                    fontsize=8, clip_on=False)
            ax.text(1 + off + depth + 0.005, mid, g, transform=right, ha="left", va="center", fontsize=8,
                    clip_on=False)
        else:
            ax.text(mid, 1 + off + depth / 2, g, transform=top, ha="center", va="center", fontsize=8, clip_on=False)
            ax.text(1 + off + depth / 2, mid, g, transform=right, rotation=-90, ha="center", va="center",
                    fontsize=8, clip_on=False)
    return reach + 2.0


def render_matrix(matrix: "Any", labels: "list[str]", path: "str | os.PathLike[str]", *, title: str = "",
                  groups: "list[str] | None" = None, dpi: int = 120) -> Path:
    """Draw a labelled matrix heatmap to ``path`` (.png, .svg or .pdf), atomically."""
    _format_of(path)
    save_figure(matrix_figure(matrix, labels, title, groups), path, dpi)
    return Path(path)
