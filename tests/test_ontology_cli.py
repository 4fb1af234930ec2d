"""``sec ontology`` and ``sec query``: output formats, instance data, exit codes and one-line errors."""

from __future__ import annotations

import csv
import io
import json
import re
import shutil
from pathlib import Path

import pytest
import rdflib
from click.testing import CliRunner

from sec_format.ontology import access as O
from sec_format.core.document import from_document
from sec_format.commands.ontology import ontology, query

STIR_DOC = {
    "format": "sec", "version": "1.0", "id": "stir-01",
    "nodes": [{"id": "hand", "role": "hand"}, {"id": "cup", "role": "object"}],
    "rows": [{"pair": ["hand", "cup"], "relations": "NTN"}],
    "annotations": [{"event": 1, "node": "hand", "hand_shape": "point"}],
    "manipulation": "Stir",
}


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def test_named_query_json(runner: CliRunner) -> None:
    res = runner.invoke(query, ["--name", "instantiations", "--format", "json"])
    assert res.exit_code == 0, res.output
    rows = json.loads(res.output)
    assert len(rows) == 26 and rows[0] == {"instantiation": "hit / flick", "entry": 1, "type": "hand-only action",
                                           "goal_category": "rearrange"}


def test_table_and_csv(runner: CliRunner) -> None:
    res = runner.invoke(query, ["--name", "time-inverses"])
    assert res.exit_code == 0
    lines = res.output.splitlines()
    assert lines[0].split() == ["a", "b"] and set(lines[1]) <= {"-", " "}
    assert {tuple(ln.split(None, 1)) for ln in lines[2:]} == {("construct", "take down"), ("hide", "break")}
    res = runner.invoke(query, ["--name", "dynamic", "--format", "csv"])
    assert list(csv.reader(io.StringIO(res.output))) == [["instantiation"], ["hit / flick"], ["chop"]]


def test_query_string_file_and_iris(runner: CliRunner, tmp_path: Path) -> None:
    res = runner.invoke(query, ["SELECT ?g WHERE { sec:Cut rdfs:subClassOf ?g FILTER(isIRI(?g)) }", "--iris", "--format", "json"])
    assert json.loads(res.output) == [{"g": O.NAMESPACE + "Destroy"}]
    rq = tmp_path / "mine.rq"
    rq.write_text("SELECT ?n WHERE { sec:Stir sec:tableIndex ?n }", encoding="utf-8")
    res = runner.invoke(query, [str(rq), "--format", "json"])
    assert json.loads(res.output) == [{"n": 7}]


def test_data_files(runner: CliRunner, tmp_path: Path) -> None:
    doc = tmp_path / "stir.json"
    doc.write_text(json.dumps(STIR_DOC), encoding="utf-8")
    q = "SELECT ?chain ?shape WHERE { ?chain sec:hasAnnotation/sec:handShape ?shape }"
    res = runner.invoke(query, [q, "--data", str(doc), "--format", "json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.output) == [{"chain": "stir-01", "shape": "point"}]
    # the same data given as Turtle
    from sec_format.converters.rdf import write_rdf

    ttl = tmp_path / "stir.ttl"
    write_rdf(from_document(STIR_DOC), ttl)
    res = runner.invoke(query, [q, "-d", str(ttl), "--format", "json"])
    assert json.loads(res.output) == [{"chain": "stir-01", "shape": "point"}]


def test_errors_are_one_line_exit_2(runner: CliRunner, tmp_path: Path) -> None:
    for args, code in ((["SELEC ?x WHERE {}"], 2), (["--name", "nope"], 2), ([], 64),
                       (["SELECT * {}", "--name", "dynamic"], 64)):
        res = runner.invoke(query, args)
        assert res.exit_code == code, (args, res.output)
        assert "Traceback" not in res.output
        assert len(res.output.strip().splitlines()) == 1, res.output
    assert "bad SPARQL query" in runner.invoke(query, ["SELEC ?x WHERE {}"]).output
    bad = tmp_path / "bad.ttl"
    bad.write_text("this is not turtle", encoding="utf-8")
    res = runner.invoke(query, ["SELECT * { ?s ?p ?o } LIMIT 1", "-d", str(bad)])
    assert res.exit_code == 2 and "not valid turtle RDF" in res.output and "Traceback" not in res.output


def test_list(runner: CliRunner) -> None:
    res = runner.invoke(query, ["--list"])
    names = [ln.split()[0] for ln in res.output.splitlines()]
    assert {"instantiations", "time-inverses", "hand-shapes", "tools", "pose-at-release", "dynamic",
            "prototypes", "trajectory-distinguished"} <= set(names)


def test_info(runner: CliRunner) -> None:
    res = runner.invoke(ontology, ["info", "--format", "json"])
    assert res.exit_code == 0, res.output
    info = json.loads(res.output)
    assert info["iri"] == O.ONTOLOGY_IRI and info["version"] == "1.4.0"
    assert info["instantiations"] == 26 and info["goal_categories"] == 6
    assert "instantiations" in runner.invoke(ontology, ["info"]).output


@pytest.mark.parametrize("fmt,parser", [("turtle", "turtle"), ("xml", "xml"), ("nt", "nt"), ("jsonld", "json-ld")])
def test_export(runner: CliRunner, tmp_path: Path, fmt: str, parser: str) -> None:
    out = tmp_path / f"onto.{fmt}"
    res = runner.invoke(ontology, ["export", "--format", fmt, "-o", str(out)])
    assert res.exit_code == 0, res.output
    g = rdflib.Graph().parse(out, format=parser)
    assert len(g) == len(O.store())


def test_export_with_alignment_to_stdout(runner: CliRunner) -> None:
    res = runner.invoke(ontology, ["export", "--format", "nt", "--alignment"])
    assert "http://www.ease-crc.org/ont/SOMA.owl#Cutting" in res.output


def test_check_reports_unsatisfiable_classes(runner: CliRunner, monkeypatch: pytest.MonkeyPatch) -> None:
    bad = O.ConsistencyReport(True, (O.NAMESPACE + "BadMix",), "1 unsatisfiable classes: BadMix")
    monkeypatch.setattr(O, "check_consistency", lambda alignment=True: bad)
    res = runner.invoke(ontology, ["check", "--only", "reasoner"])
    assert res.exit_code == 1 and "unsatisfiable class: " + O.NAMESPACE + "BadMix" in res.output
    monkeypatch.setattr(O, "check_consistency", lambda alignment=True: O.ConsistencyReport(False, ()))
    res = runner.invoke(ontology, ["check", "--only", "reasoner", "--format", "json"])
    assert res.exit_code == 1 and json.loads(res.output)["checks"]["reasoner"]["consistent"] is False


@pytest.mark.skipif(shutil.which("java") is None, reason="HermiT needs Java")
def test_check_with_hermit(runner: CliRunner) -> None:
    res = runner.invoke(ontology, ["check"])
    assert res.exit_code in (0, 2), res.output  # 2: the profile check could not run (no JDK/Maven)
    assert res.output.startswith("ok   HermiT: consistent")
    assert "term report: 0 errors" in res.output and re.search(r"named queries: (\d+) of \1 agree", res.output)


def test_convert_json_to_turtle_and_back(tmp_path: Path) -> None:
    """``sec convert x.json x.ttl`` through the lead's format registry."""
    cli = pytest.importorskip("sec_format.cli")
    src = tmp_path / "x.json"
    src.write_text(json.dumps(STIR_DOC), encoding="utf-8")
    runner = CliRunner()
    for ext in (".ttl", ".nt", ".jsonld"):
        res = runner.invoke(cli.cli, ["convert", str(src), str(tmp_path / f"x{ext}")])
        assert res.exit_code == 0, res.output
        back = tmp_path / f"back{ext}.json"
        res = runner.invoke(cli.cli, ["convert", str(tmp_path / f"x{ext}"), str(back)])
        assert res.exit_code == 0, res.output
        assert json.loads(back.read_text()) == STIR_DOC
