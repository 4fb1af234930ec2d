"""Pictures of a SEC (Fig. 1) and of a similarity matrix (Fig. 9): real PNG/SVG files, atomic writes."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import sec_format as sf
from sec_format.core.model import Node, Row
from sec_format.core.drawing import layout, render, render_matrix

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


MANIAC_SMALL = Path(__file__).parent / "data" / "maniac" / "small"


def test_render_names_maniac_nodes_by_their_labels(tmp_path: Path) -> None:
    """A MANIAC recording's nodes are segment numbers; the picture names them by label (Hand, Carrot),
    with the number only where labels repeat (three hands), in the table and in the graph panels."""
    from sec_format.core.drawing import node_names

    chop = sf.read(MANIAC_SMALL / "CHOPPING_SECs" / "Chopping_01", format="maniac")
    names = node_names(chop)
    assert names["9"] == "Carrot" and names["8"] == "Chopper" and names["13"] == "Hand 13" and names["3"] == "3"
    text = render(chop, tmp_path / "chop.svg").read_text()
    assert "Chopper-Carrot" in text  # a table row
    panels = text.split("key event 0", 1)[1]
    assert all(f"<!-- {n} -->" in panels for n in ("Hand 13", "Hand 16", "Carrot", "Chopper", "Cucumber"))
    assert "<!-- 13 -->" not in panels
    fundamental = Path(__file__).parent / "data" / "fundamental" / "construct.json"
    plain = render(sf.load(fundamental), tmp_path / "construct.svg").read_text()
    assert "<!-- H -->" in plain and "<!-- 1 -->" in plain  # short ids stay in the nodes


def test_matrix_of_labelled_recordings_names_them_by_id_and_the_class_once(tmp_path: Path) -> None:
    from click.testing import CliRunner

    from sec_format.cli import cli

    folders = sorted(str(p) for p in MANIAC_SMALL.glob("*/*"))
    out = tmp_path / "m.svg"
    r = CliRunner().invoke(cli, ["matrix", *folders, "--png", str(out)])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert "<!-- Chopping_01 -->" in text and "<!-- Hiding_04 -->" in text
    # the class in one band per axis (above and right), not once per recording on each axis (3 x 2)
    assert text.count("<!-- chopping -->") == 2 and text.count("<!-- hiding -->") == 2


def test_matrix_cell_numbers_fit_the_cell_or_the_picture_says_they_are_left_out() -> None:
    from sec_format.core.drawing import MAX_ANNOTATED, matrix_figure

    small = matrix_figure(np.eye(8), [f"c{i}" for i in range(8)], "t")
    sizes = [t.get_fontsize() for t in small.axes[0].texts]
    assert len(sizes) == 64 and min(sizes) >= 8  # 5 pt before: unreadable at 120 dpi
    big = matrix_figure(np.eye(MAX_ANNOTATED + 1), [f"r{i}" for i in range(MAX_ANNOTATED + 1)], "t")
    assert not big.axes[0].texts and "values by colour" in big.axes[0].get_xlabel()
