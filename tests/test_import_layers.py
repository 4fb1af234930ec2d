"""Issue 10.30: the modules of sec_format import each other in layers, never in a circle."""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

PKG = Path(__file__).parent.parent / "sec_format" / "core"


def import_graph() -> "nx.DiGraph[str]":
    """Module -> modules of the package it imports (function-level imports included)."""
    g: nx.DiGraph[str] = nx.DiGraph()
    for f in PKG.glob("*.py"):
        g.add_node(f.stem)
        for n in ast.walk(ast.parse(f.read_text(encoding="utf-8"))):
            if isinstance(n, ast.ImportFrom) and n.level == 1:
                targets = [n.module.split(".")[0]] if n.module else [a.name for a in n.names]
                g.add_edges_from((f.stem, t) for t in targets)
    return g


def test_no_import_cycle_in_the_package() -> None:
    assert list(nx.simple_cycles(import_graph())) == []


def test_the_model_imports_no_format() -> None:
    g = import_graph()
    assert set(g.successors("model")) <= {"errors", "limits", "relations", "terminal"}
    assert "validation" not in nx.descendants(g, "document")
    assert {"document", "schema"} <= set(g.successors("validation"))
