"""Issue 10.11: a large valid SEC renders in bounded time and memory, says what it left out; validate stays light."""

from __future__ import annotations

import random
import subprocess
import sys
from pathlib import Path

from click.testing import CliRunner

from sec_format import SEC, dump
from sec_format.cli import cli
from sec_format.core.drawing import MAX_TABLE_ROWS, figure

MAX_PANELS = 24  # sec_format.core.drawing.MAX_PANELS

REC = Path(__file__).parent / "data" / "recognition"


def big_sec(n_nodes: int = 25, n_events: int = 2000) -> SEC:
    """300 rows x 2000 key events (25 nodes: every pair), random touching."""
    rng = random.Random(3)
    ids = ["hand"] + [f"o{i}" for i in range(n_nodes - 1)]
    rows = {(a, b): "".join(rng.choice("NNNT") for _ in range(n_events))
            for i, a in enumerate(ids) for b in ids[i + 1:]}
    return SEC.from_rows(rows, nodes={x: "hand" if x == "hand" else "object" for x in ids})


def test_panel_events() -> None:
    from sec_format.core.drawing import panel_events

    assert panel_events(5) == [0, 1, 2, 3, 4]
    ev = panel_events(2000)
    assert len(ev) == MAX_PANELS and ev[0] == 0 and ev[-1] == 1999 and ev == sorted(set(ev))


def test_large_sec_figure_is_bounded() -> None:
    sec = big_sec()
    assert sec.shape == (300, 2000)
    calls: list[tuple[int, int]] = []
    fig = figure(sec, progress=lambda done, total: calls.append((done, total)))
    assert len(fig.axes) == 1 + MAX_PANELS  # the table and 24 graph panels, not 2000
    table = fig.axes[0]
    assert len(table.images) == 1 and not table.collections  # one image, not 600,000 rectangles
    assert len(table.texts) <= MAX_TABLE_ROWS + 30
    assert calls[-1] == (MAX_PANELS + 1, MAX_PANELS + 1) and [d for d, _ in calls] == list(range(1, MAX_PANELS + 2))
    title = fig._suptitle.get_text()
    assert f"the {MAX_TABLE_ROWS} of 300 that change most" in title and "graphs: 24 of 2000 key events" in title


def test_cli_render_of_a_large_sec_says_what_it_drew(tmp_path: Path) -> None:
    src = tmp_path / "big.json"
    dump(big_sec(), src)
    out = tmp_path / "big.png"
    res = CliRunner().invoke(cli, ["render", str(src), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "graphs: 24 of 2000 key events" in res.output and "40 of 300" in res.output


def test_small_sec_is_drawn_whole() -> None:
    from sec_format import load

    from sec_format.core.drawing import omissions

    sec = load(REC / "put-on-top-variant.json")
    assert omissions(sec) == ""
    assert len(figure(sec).axes) == 1 + sec.n_events


def _modules_after_validate(path: Path) -> set[str]:
    code = ("import sys\nfrom sec_format.cli import main\nsys.argv = ['sec', 'validate', sys.argv[1]]\n"
            "try:\n    main()\nexcept SystemExit:\n    pass\nprint(' '.join(sorted(sys.modules)), file=sys.stderr)\n")
    res = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120)
    return set(res.stderr.strip().splitlines()[-1].split())


def test_validate_of_a_claimed_manipulation_imports_no_scipy() -> None:
    for name in ("claim-goal-category.json", "put-on-top-claim-ok.json", "stir-claim-ok.json"):
        path = REC / name
        assert '"manipulation"' in path.read_text()
        mods = _modules_after_validate(path)
        assert "sec_format.recognition.primitive_rules" in mods  # the claim was checked
        assert not {m for m in mods if m == "scipy" or m.startswith("scipy.")}, name
        assert "sec_format.recognition.similarity" not in mods, name
