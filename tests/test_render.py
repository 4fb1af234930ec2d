"""Pictures of a SEC (Fig. 1) and of a similarity matrix (Fig. 9): real PNG/SVG files, atomic writes."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import sec_format as sf
from sec_format.model import Node, Row
from sec_format.drawing import layout, render, render_matrix

REC = Path(__file__).parent / "data" / "recognition"


def test_png_and_svg(tmp_path: Path) -> None:
    sec = sf.load(REC / "put-on-top-variant.json")
    png = render(sec, tmp_path / "pot.png")
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000
    svg = render(sec, tmp_path / "pot.svg")
    root = ET.parse(svg).getroot()
    assert root.tag.endswith("svg")
    text = svg.read_text()
    # one panel per key event, titled, and the table's relations
    assert all(f"key event {k}" in text for k in range(sec.n_events))
    assert not list(tmp_path.glob(".*.tmp"))


def test_layout_is_fixed_and_layered() -> None:
    sec = sf.load(REC / "put-on-top-variant.json")
    pos = layout(sec)
    assert set(pos) == set(sec.node_ids)
    assert pos["h"][1] > pos["apple"][1] > pos["table"][1]  # hand above objects above background
    assert layout(sec) == pos


def test_unknown_extension_writes_nothing(tmp_path: Path) -> None:
    sec = sf.load(REC / "two-primitives.json")
    with pytest.raises(ValueError, match="use .png, .svg or .pdf"):
        render(sec, tmp_path / "x.gif")
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_old_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    target = tmp_path / "old.png"
    target.write_bytes(b"old")
    sec = sf.load(REC / "two-primitives.json")
    import matplotlib.figure

    def boom(*_a: object, **_k: object) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", boom)
    with pytest.raises(OSError):
        render(sec, target)
    assert target.read_bytes() == b"old"


def test_large_sec_draws_informative_rows(tmp_path: Path) -> None:
    nodes = [Node("H", "hand")] + [Node(f"o{i}") for i in range(12)]
    rows = [Row(("H", "o0"), "NTTN")] + [Row((f"o{i}", f"o{j}"), "NNNN") for i in range(12) for j in range(i + 1, 12)]
    sec = sf.SEC(nodes, rows)
    out = render(sec, tmp_path / "big.svg")
    assert "informative rows: 1 of 67" in out.read_text()


def test_matrix_heatmap(tmp_path: Path) -> None:
    m = np.array([[1.0, 0.5], [0.5, 1.0]])
    out = render_matrix(m, ["a", "b"], tmp_path / "m.png", title="t", groups=["x", "y"])
    assert out.read_bytes()[:4] == b"\x89PNG"
