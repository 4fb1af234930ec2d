"""Issues 10.30 and 19: the modules of sec_format import each other in layers, never in a circle.

Every module counts: the sub-packages, the commands, the CLI and the converters (installed as
``sec_format.converters``), and every import in it, at module level, under ``TYPE_CHECKING`` or
inside a function. The graph and the layers are bench/import_graph.py's, which draws docs/architecture.md.
"""

from __future__ import annotations

import ast
import importlib.util
from pathlib import Path
from typing import Any

import networkx as nx

ROOT = Path(__file__).parent.parent


def _graph_module() -> Any:
    """bench/import_graph.py: the graph, the layers and the picture of docs/architecture.md, in one place."""
    spec = importlib.util.spec_from_file_location("sec_import_graph", ROOT / "bench" / "import_graph.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


G = _graph_module()
PKG, LAYERS, TOP, layer, modules, import_graph = G.PKG, G.LAYERS, G.TOP, G.layer, G.modules, G.import_graph


def test_every_module_is_in_a_layer() -> None:
    outside = sorted(m for m in modules() if layer(m) not in LAYERS and layer(m) != TOP)
    assert outside == [], f"modules in no layer (move them into a sub-package, or add the layer): {outside}"


def test_no_module_imports_a_layer_above_it() -> None:
    g = import_graph()
    wrong = []
    for a, b, data in g.edges(data=True):
        la, lb = layer(a), layer(b)
        if la == TOP or la == lb or lb == "_version":
            continue
        if la not in LAYERS or lb not in LAYERS[la]:
            wrong.append(f"{a}:{data['line']} imports {b} ({la} may import {sorted(LAYERS.get(la, ()))})")
    assert wrong == [], "\n".join(wrong)


def test_no_import_cycle_anywhere() -> None:
    cycles = sorted(" -> ".join([*c, c[0]]) for c in nx.simple_cycles(import_graph()))
    assert cycles == [], "import circles:\n" + "\n".join(cycles)


def test_the_commands_share_batch_helpers_through_modules_that_import_no_command() -> None:
    g = import_graph()
    shared = [m for m in g if m.startswith(f"{PKG}.commands._")]
    assert f"{PKG}.commands._batch" in shared
    wrong = [(m, t) for m in shared for t in g.successors(m)
             if t.startswith(f"{PKG}.commands.") and not t.rpartition(".")[2].startswith("_")]
    assert wrong == []


def test_the_model_imports_no_format() -> None:
    g = import_graph()
    core = f"{PKG}.core"
    assert set(g.successors(f"{core}.model")) <= {f"{core}.{m}" for m in ("errors", "limits", "relations", "terminal")}
    assert f"{core}.validation" not in nx.descendants(g, f"{core}.document")
    assert {f"{core}.document", f"{core}.schema"} <= set(g.successors(f"{core}.validation"))


def test_every_sub_package_says_what_it_holds_and_may_import() -> None:
    for name, f in modules().items():
        if f.name == "__init__.py" and name.count(".") == 1 and layer(name) in LAYERS:
            doc = ast.get_docstring(ast.parse(f.read_text(encoding="utf-8"))) or ""
            assert "May import" in doc, f"{f}: the docstring says what the sub-package may import"
            assert len(doc.splitlines()) >= 3, f"{f}: the docstring says what the sub-package holds"
