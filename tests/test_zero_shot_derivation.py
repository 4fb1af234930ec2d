"""The zero-shot decision read from the ontology with the enriched relations (issue 21, items 3 and 4):
a new node that stays on what the hand acts on is a drawn line (Draw) only on a surface that stays in
place; synthetic SECs with positions, and the MANIAC recordings (skipped without ../shared)."""

from __future__ import annotations

from pathlib import Path

import sec_format as sf
from sec_format.core.model import SEC, Annotation, Event, Node, Pose, Row
from sec_format.recognition.classification import classify, decide
from sec_format.recognition.models import strip_labels


def _new_node_on(surface: list[tuple[float, float, float]] | None) -> SEC:
    """Hand H touches b (key events 1-3), a new node n appears on b at key event 3 and stays on it; ``surface``
    gives b's positions per key event (the hand beside it, n on it), None: no positions at all."""
    nodes = [Node("H", "hand", "Hand"), Node("b", "object"), Node("n", "object")]
    rows = [Row(("H", "b"), "NTTTN"), Row(("b", "n"), "AAATT"), Row(("H", "n"), "AAANN")]
    anns = []
    for k, p in enumerate(surface or []):
        anns.append(Annotation(k, "b", pose=Pose(p), extra={"position_units": "m"}))
        anns.append(Annotation(k, "H", pose=Pose((p[0] - 0.1 + 0.02 * (k % 2), p[1], p[2] - 0.05)),
                               extra={"position_units": "m"}))
        if k >= 3:
            anns.append(Annotation(k, "n", pose=Pose((p[0] + 0.02, p[1], p[2])), extra={"position_units": "m"}))
    return SEC(nodes, rows, events=[Event(frame=10 * k) for k in range(5)], annotations=anns)


def test_a_new_node_on_a_pushed_object_is_a_segment_of_it_on_a_still_surface_a_line() -> None:
    pushed = _new_node_on([(0.0, 0, 0.9), (0.0, 0, 0.9), (0.1, 0, 0.9), (0.2, 0, 0.9), (0.2, 0, 0.9)])
    d = decide(pushed)
    assert d.goal_category == "Rearrange"  # before: Destroy (read as a drawn line)
    assert any("move with it: segments of it" in r for r in d.reasons)
    still = _new_node_on([(0.0, 0, 0.9), (0.001, 0, 0.9), (0.0, 0, 0.9), (0.001, 0, 0.9), (0.0, 0, 0.9)])
    assert decide(still).goal_category == "Destroy"  # the hand moves on a surface that stays: Draw
    assert decide(_new_node_on(None)).goal_category == "Destroy"  # no positions: nothing judged, as before


def test_maniac_pushed_box_without_labels_is_rearranged(maniac_dir: Path) -> None:
    """Pushing_02 and Pushing_10 see the pushed box again under new ids that stay on it; the box moves while
    the hand pushes it, so without labels too they are Rearrange (before: Destroy, a drawn line)."""
    for name in ("Pushing_02", "Pushing_10"):
        sec = strip_labels(sf.read(maniac_dir / "PUSHING_SECs" / name, format="maniac"))
        assert classify(sec, prototypes=False).goal_category == "Rearrange", name
    # the one recording whose new segment stays on a moving object of another class: the knife, whose use
    # on the held cucumber still decides Destroy
    cut = strip_labels(sf.read(maniac_dir / "CUTTING_SECs" / "Cutting_03", format="maniac"))
    assert classify(cut, prototypes=False).goal_category == "Destroy"
