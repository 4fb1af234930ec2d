"""The import graph of sec_format, its layers, and the picture of docs/architecture.md.

    python bench/import_graph.py [OUT.png]      (default: docs/architecture.png)

The graph is read from the source (every import statement of every module, at module level, under
``TYPE_CHECKING`` or inside a function; ``converters/`` counts as ``sec_format.converters``).
tests/test_import_layers.py checks the same graph against :data:`LAYERS`.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import networkx as nx

ROOT = Path(__file__).resolve().parent.parent
PKG = "sec_format"

#: layer -> the layers its modules may import (besides their own and ``_version``). Read bottom-up:
#: core, then the ontology, the converters at the edge (core and ontology only), scale (batch and store),
#: recognition (its evaluation runs folds through scale.batch), execution, the commands, the CLI.
LAYERS: dict[str, set[str]] = {
    "_version": set(),
    "_layout": set(),
    "core": set(),
    "ontology": {"core"},
    "converters": {"core", "ontology"},
    "scale": {"core", "ontology", "converters"},
    "recognition": {"core", "ontology", "scale"},
    "execution": {"core", "ontology", "converters", "scale", "recognition"},
    "commands": {"core", "ontology", "converters", "scale", "recognition", "execution"},
    "cli": {"core", "commands"},
}
#: the package itself: it re-exports the public API of every layer (lazily)
TOP = "(sec_format)"


def modules(root: Path = ROOT) -> dict[str, Path]:
    """Installed module name -> file, for every module of the package and of ``converters/``."""
    out = {}
    for f in sorted([*(root / PKG).rglob("*.py"), *(root / "converters").rglob("*.py")]):
        parts = list(f.relative_to(root).with_suffix("").parts)
        if parts[0] == "converters":
            parts.insert(0, PKG)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = f
    return out


def import_graph(root: Path = ROOT) -> "nx.DiGraph[str]":
    """Module -> the modules of the package it imports; each edge has the ``line`` of the first such import
    and ``lazy`` (True when every such import is inside a function or under ``TYPE_CHECKING``)."""
    mods = modules(root)
    g: nx.DiGraph[str] = nx.DiGraph()
    for name, f in mods.items():
        g.add_node(name)
        package = name if f.name == "__init__.py" else name.rpartition(".")[0]
        tree = ast.parse(f.read_text(encoding="utf-8"))
        top = {id(n) for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))}
        for n in ast.walk(tree):
            targets = []
            if isinstance(n, ast.ImportFrom):
                if n.level:
                    parts = package.split(".")
                    base = ".".join(parts[: len(parts) - n.level + 1] + ([n.module] if n.module else []))
                else:
                    base = n.module or ""
                if base.split(".")[0] == PKG:  # `from . import x`: the module x, when it is one
                    targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in mods else base for a in n.names]
            elif isinstance(n, ast.Import):
                targets = [a.name for a in n.names if a.name.split(".")[0] == PKG]
            for t in targets:
                lazy = id(n) not in top
                if g.has_edge(name, t):
                    g.edges[name, t]["lazy"] = g.edges[name, t]["lazy"] and lazy
                else:
                    g.add_edge(name, t, line=n.lineno, lazy=lazy)
    return g


def layer(module: str) -> str:
    """The layer of a module: the sub-package (or top-level module) of sec_format it is in."""
    parts = module.split(".")
    return TOP if len(parts) == 1 else parts[1]


#: rows of the picture, bottom-up, and each layer's colour
ROWS = [["core", "_version", "_layout"], ["ontology"], ["converters"], ["scale"], ["recognition"], ["execution"],
        ["commands"], ["cli", TOP]]
COLOURS = {"core": "#4e79a7", "ontology": "#59a14f", "converters": "#9c755f", "scale": "#edc948",
           "recognition": "#e15759", "execution": "#f28e2b", "commands": "#b07aa1", "cli": "#b07aa1",
           TOP: "#bab0ac", "_version": "#bab0ac", "_layout": "#bab0ac"}


def draw(g: "nx.DiGraph[str]", out: Path) -> None:
    """The graph with one row per layer (bottom-up), module-level imports solid, lazy ones dashed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pos: dict[str, tuple[float, float]] = {}
    width = max(sum(1 for m in g if layer(m) in row) for row in ROWS)
    for y, row in enumerate(ROWS):
        names = sorted((m for m in g if layer(m) in row), key=lambda m: (row.index(layer(m)), m))
        for i, m in enumerate(names):
            pos[m] = ((i + 0.5) * width / len(names), y * 1.0 + (0.18 if i % 2 else -0.18))
    fig, ax = plt.subplots(figsize=(24, 13))
    solid = [(a, b) for a, b, d in g.edges(data=True) if not d["lazy"]]
    dashed = [(a, b) for a, b, d in g.edges(data=True) if d["lazy"]]
    nx.draw_networkx_edges(g, pos, edgelist=dashed, ax=ax, edge_color="#c8c8c8", style="dashed", width=0.6,
                           arrowsize=6, alpha=0.7)
    nx.draw_networkx_edges(g, pos, edgelist=solid, ax=ax, edge_color="#7f7f7f", width=0.8, arrowsize=8, alpha=0.8)
    for m, (x, y) in pos.items():
        short = m.split(".", 1)[1].replace(f"{layer(m)}.", "", 1) if "." in m else m
        if m.count(".") == 1 and m.endswith(f".{layer(m)}") and (ROOT / PKG / layer(m)).is_dir() or m.endswith(".converters"):
            short = "__init__"
        ax.text(x, y, short if m != PKG else "sec_format", ha="center", va="center", fontsize=7.5,
                bbox={"boxstyle": "round,pad=0.25", "fc": COLOURS.get(layer(m), "white"), "ec": "none", "alpha": 0.9})
    for y, row in enumerate(ROWS):
        may = sorted(LAYERS.get(row[0], set()))
        ax.text(-0.4, y, f"{row[0]}\nmay import: {', '.join(may) if may else '-'}", ha="right", va="center",
                fontsize=9, fontweight="bold", color=COLOURS[row[0]])
    ax.set_xlim(-5.5, width + 0.5)
    ax.set_ylim(-0.6, len(ROWS) - 0.4)
    ax.axis("off")
    ax.set_title(f"sec_format: {g.number_of_nodes()} modules, {g.number_of_edges()} imports "
                 "(solid: module level; dashed: in a function or for type checking only)", fontsize=12)
    fig.tight_layout()
    fig.savefig(out, dpi=80)
    plt.close(fig)


def main(argv: list[str]) -> int:
    out = Path(argv[0]) if argv else ROOT / "docs" / "architecture.png"
    g = import_graph()
    draw(g, out)
    print(f"{out}: {g.number_of_nodes()} modules, {g.number_of_edges()} imports, "
          f"{sum(1 for _ in nx.simple_cycles(g))} circles")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
