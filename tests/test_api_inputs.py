"""Issue 18.11, the Python API: every public function that takes a SEC takes a path to one too (read as
``sf.read`` reads it), anything else is a TypeError naming the accepted types; library errors do not
speak of CLI options (``--to``), the CLI still does."""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import Any, Callable

import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.cli import cli
from sec_format.core.errors import UsageError

DATA = Path(__file__).parent / "data"
HIDE = DATA / "fundamental" / "hide.json"
TAKE = DATA / "recognition" / "noisy-take-down.json"
SCENE = DATA / "execution"

#: name -> call with the SEC (or source of one) given as ``x``
CALLS: dict[str, Callable[[Any], Any]] = {
    "classify": lambda x: sf.classify(x).goal_category,
    "classify_many": lambda x: [c.goal_category for c in sf.classify_many([x, x])],
    "similarity": lambda x: sf.similarity.similarity(x, HIDE).similarity,
    "spatial_similarity": lambda x: sf.spatial_similarity(HIDE, x),
    "temporal_similarity": lambda x: sf.temporal_similarity(x, HIDE),
    "similarity_matrix": lambda x: sf.similarity_matrix([x, HIDE]).tolist(),
    "learn": lambda x: sf.dumps(sf.learn([x, x])),
    "learn_model": lambda x: sf.learn_model([x, x], "hide").label,
    "match": lambda x: sf.match(x, [sf.learn_model([HIDE], "hide")]).label,  # type: ignore[union-attr]
    "read_model": lambda x: sf.read_model(x).label,
    "enriched_relations": lambda x: sf.enriched_relations(x),
    "tool_uses": lambda x: sf.tool_uses(x),
    "to_graph": lambda x: len(sf.to_graph(x)),
    "dumps": lambda x: sf.dumps(x),
    "dumps_text": lambda x: sf.dumps_text(x),
}


@pytest.mark.parametrize("name", sorted(CALLS))
@pytest.mark.parametrize("kind", ["str", "Path", "bytes"])
def test_a_path_is_read_as_the_sec_it_names(name: str, kind: str) -> None:
    source: Any = {"str": str(HIDE), "Path": HIDE, "bytes": os.fsencode(HIDE)}[kind]
    assert CALLS[name](source) == CALLS[name](sf.read(HIDE))  # once: AttributeError 'str' object has no 'meta'


@pytest.mark.parametrize("name", sorted(CALLS))
def test_anything_else_is_a_type_error_naming_the_accepted_types(name: str) -> None:
    with pytest.raises(TypeError, match=r"takes .*a SEC or a path to a SEC file \(str, bytes or os.PathLike\)"
                                        r".*not (int|list)"):
        CALLS[name](42 if name not in ("classify_many", "learn", "learn_model", "similarity_matrix") else [42])


def test_several_secs_are_an_iterable_not_one_path() -> None:
    for fn in (sf.learn, sf.classify_many, sf.similarity_matrix):
        with pytest.raises(TypeError, match=r"takes an iterable of SECs or paths as secs .*not str"):
            fn(str(HIDE))  # its characters are no SECs
    assert sf.similarity_matrix(p for p in [HIDE, TAKE]).shape == (2, 2)


def test_render_and_the_writers_take_a_path(tmp_path: Path) -> None:
    assert sf.render(str(HIDE), tmp_path / "hide.svg").read_bytes().startswith(b"<?xml")
    sf.dump(HIDE, tmp_path / "a.json")
    sf.dump_text(str(HIDE), tmp_path / "a.sec")
    sf.write(HIDE, tmp_path / "a.ttl")
    assert sf.read(tmp_path / "a.json") == sf.read(tmp_path / "a.sec") == sf.read(tmp_path / "a.ttl") == sf.read(HIDE)
    with pytest.raises(TypeError, match=r"^render\(\) takes a SEC or a path"):
        sf.render(None, tmp_path / "x.png")  # type: ignore[arg-type]


def test_a_missing_path_is_the_read_error_naming_it(tmp_path: Path) -> None:
    with pytest.raises(sf.ReadError, match=re.escape(str(tmp_path / "nope.json"))):
        sf.classify(tmp_path / "nope.json")


def test_spatial_anchors_and_plan_take_paths() -> None:
    assert sf.spatial_anchors(str(HIDE), [HIDE]) == sf.spatial_anchors(sf.read(HIDE), [sf.read(HIDE)])
    scene = sf.load_scene(SCENE / "scene-put-on-top.json")
    messages = []
    for model in (str(HIDE), sf.read(HIDE)):  # hide.json has no anchors: the same PlanError either way
        with pytest.raises(sf.PlanError) as info:
            sf.plan(model, scene)
        messages.append(str(info.value))
    assert messages[0] == messages[1] and "no spatial anchors" in messages[0]
    with pytest.raises(TypeError, match=r"^plan\(\) takes a SEC or a path .* as model, not int"):
        sf.plan(7, scene)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^spatial_anchors\(\) takes an iterable of SECs or paths as observations"):
        sf.spatial_anchors(HIDE, HIDE)  # type: ignore[arg-type]


def test_library_errors_name_the_parameter_not_the_cli_option(tmp_path: Path) -> None:
    sec = sf.read(HIDE)
    for call in (lambda: sf.write(sec, tmp_path / "out.xyz"), lambda: sf.read(_odd(tmp_path))):
        with pytest.raises(UsageError) as info:
            call()
        message = str(info.value)
        assert "pass format=" in message and "--" not in message, message
    with pytest.raises(sf.InvalidSEC) as bad:
        sf.learn(sorted((DATA / "fundamental").glob("*.json")), threshold=1.0)  # six different manipulations
    assert "--" not in str(bad.value) and "lower the threshold" in str(bad.value)


def _odd(tmp_path: Path) -> Path:
    p = tmp_path / "hide.xyz"
    p.write_bytes(HIDE.read_bytes())
    return p


def test_the_cli_still_says_give_to_and_give_from(tmp_path: Path) -> None:
    runner = CliRunner()
    r = runner.invoke(cli, ["convert", str(HIDE), str(tmp_path / "out.xyz")])
    assert r.exit_code == 64 and "give --to (json" in r.stderr, r.stderr
    r = runner.invoke(cli, ["show", str(_odd(tmp_path))])
    assert r.exit_code == 64 and "give --from (json" in r.stderr, r.stderr
    r = runner.invoke(cli, ["learn", str(HIDE), "-o", str(tmp_path / "model.xyz")])
    assert r.exit_code == 64 and "give --to (json" in r.stderr, r.stderr
