"""Property test: any valid SEC, annotations and event metadata included, survives GraphML sheets unchanged."""

from __future__ import annotations

import json
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from strategies import documents

from sec_format.converters.graphml import from_graphml_bytes, read_graphml, to_graphml_bytes, write_graphml
from sec_format.core.document import dumps, loads
from sec_format.core.model import SEC


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents())
def test_single_file_round_trip_is_lossless(sec: SEC) -> None:
    back = from_graphml_bytes(to_graphml_bytes(sec))
    assert back == sec
    assert back.presence() == sec.presence()
    # and the canonical JSON of both is the same document
    assert json.loads(dumps(back)) == json.loads(dumps(sec))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(documents())
def test_split_folder_round_trip_is_lossless(tmp_path_factory: object, sec: SEC) -> None:
    folder = Path(tmp_path_factory.mktemp("sheets")) / "out"  # type: ignore[attr-defined]
    write_graphml(sec, folder, split=True)
    assert len(list(folder.glob("event-*.graphml"))) == sec.n_events
    assert read_graphml(folder) == sec


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(documents())
def test_streamed_read_is_lossless_too(sec: SEC) -> None:
    """Large files are streamed by iterparse instead of parsed whole: the same SEC either way."""
    from sec_format.converters import graphml_read

    data = to_graphml_bytes(sec)
    old = graphml_read.STREAM_FROM
    graphml_read.STREAM_FROM = 0
    try:
        assert from_graphml_bytes(data) == sec
    finally:
        graphml_read.STREAM_FROM = old


def test_json_document_round_trip_through_sheets(data_dir: Path) -> None:
    """The SPEC 8.1 example document: JSON -> sheets -> JSON gives the same text."""
    text = (data_dir / "graphml" / "stir.json").read_text()
    sec = loads(text)
    assert dumps(from_graphml_bytes(to_graphml_bytes(sec))) == dumps(sec)
