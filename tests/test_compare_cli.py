"""``sec similarity``, ``sec learn`` and ``sec matrix`` on real files, bad input included."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from sec_format.cli import cli
from sec_format.core.document import load

DATA = Path(__file__).parent / "data" / "similarity"
PUT = str(DATA / "put-on-top.json")
PUT_RENAMED = str(DATA / "put-on-top-renamed.sec")
TAKE = str(DATA / "take-down.sec")
STIR = str(DATA / "stir.sec")
NOISY = [str(DATA / f"put-noisy-{k}.sec") for k in (1, 2, 3)]


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def assert_clean_failure(result, code: int, *names: str) -> None:
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output and "Traceback" not in result.stderr
    for name in names:
        assert name in result.stderr


def test_similarity_text(runner: CliRunner) -> None:
    r = runner.invoke(cli, ["similarity", PUT, PUT_RENAMED])
    assert r.exit_code == 0, r.output
    lines = r.stdout.splitlines()
    assert lines[0].split() == ["spatial", "1.000"]
    assert lines[1].split() == ["temporal", "1.000"]
    assert lines[2].startswith("similarity  1.000") and "the same manipulation" in lines[2]


def test_similarity_json_and_verbose(runner: CliRunner) -> None:
    r = runner.invoke(cli, ["similarity", PUT, STIR, "--format", "json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert set(doc) >= {"spatial", "temporal", "similarity", "same", "rows", "columns"}
    assert 0.0 <= doc["similarity"] < 0.65 and doc["same"] is False
    assert doc["similarity"] == pytest.approx(0.5 * doc["spatial"] + 0.5 * doc["temporal"])
    r = runner.invoke(cli, ["similarity", PUT, TAKE, "-v"])
    assert r.exit_code == 0
    assert "hand-cup ~ hand-cup" in r.stdout


def test_similarity_options(runner: CliRunner) -> None:
    with_roles = json.loads(runner.invoke(cli, ["similarity", PUT, TAKE, "--format", "json"]).stdout)
    without = json.loads(runner.invoke(cli, ["similarity", PUT, TAKE, "--format", "json", "--no-roles"]).stdout)
    assert without["similarity"] == 1.0 > with_roles["similarity"]
    spatial_only = json.loads(runner.invoke(cli, ["similarity", PUT, TAKE, "--format", "json", "--weight", "1"]).stdout)
    assert spatial_only["similarity"] == spatial_only["spatial"]
    r = runner.invoke(cli, ["similarity", PUT, TAKE, "--weight", "2"])
    assert r.exit_code == 64


@pytest.mark.parametrize("bad, code, where", [
    ("bad-relation.sec", 2, "bad-relation.sec:2"),
    ("truncated.json", 2, "truncated.json:1"),
    ("bad-chain.json", 1, "bad-chain.json"),
    ("missing.json", 2, "missing.json"),
])
def test_similarity_bad_input(runner: CliRunner, bad: str, code: int, where: str) -> None:
    r = runner.invoke(cli, ["similarity", PUT, str(DATA / bad)])
    assert_clean_failure(r, code, where)


def test_learn_writes_a_model(runner: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "put-model.json"
    r = runner.invoke(cli, ["learn", PUT, PUT_RENAMED, *NOISY, "--label", "put-on-top", "-o", str(out)])
    assert r.exit_code == 0, r.output
    assert str(out) in r.stdout and "5 observations" in r.stdout
    model = load(out)
    assert model.label == "put-on-top"
    assert model.equivalent(load(PUT).replace(annotations=()))
    assert all(0.5 <= row.confidence <= 1.0 for row in model.rows)
    assert model.meta["learning"]["observations"] == 5
    assert [a["kind"] for a in model.meta["anchors"]] == ["N->T", "T->N", "N->T", "T->N"]
    # the model is a SEC file like any other
    r = runner.invoke(cli, ["similarity", str(out), PUT])
    assert r.exit_code == 0 and "similarity  1.000" in r.stdout


def test_learn_options_and_text_output(runner: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "model.sec"
    r = runner.invoke(cli, ["learn", PUT, *NOISY, "-o", str(out), "--threshold", "0", "-q"])
    assert r.exit_code == 0, r.output
    assert r.stdout == "" and r.stderr == ""  # --quiet: no summary, no warnings (issue 10.13)
    r = runner.invoke(cli, ["learn", PUT, *NOISY, "-o", str(out), "--threshold", "0", "--force"])
    assert "does not keep" in r.stderr and "confidences" in r.stderr and "[text-loses]" in r.stderr
    from sec_format.core.textformat import load_text

    pairs = {frozenset(row.pair) for row in load_text(out).rows}
    # with threshold 0 the noise stays: the hand brushing the saucer, the spurious segment x
    assert {frozenset(("hand", "saucer")), frozenset(("x", "table"))} <= pairs
    r = runner.invoke(cli, ["learn", PUT, *NOISY, "-o", str(out), "-q"])
    assert {frozenset(row.pair) for row in load_text(out).rows} == {
        frozenset(p) for p in (("hand", "cup"), ("cup", "table"), ("cup", "saucer"), ("saucer", "table"))}


def test_learn_medoid_seed(runner: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "model.json"
    glitchy_first = [NOISY[2], NOISY[1], NOISY[0], PUT_RENAMED, PUT]
    r = runner.invoke(cli, ["learn", *glitchy_first, "-o", str(out), "--seed", "medoid"])
    assert r.exit_code == 0, r.output
    model = load(out)
    assert model.equivalent(load(PUT).replace(annotations=()))
    assert model.meta["learning"]["seed"] == "medoid"


def test_learn_bad_input_leaves_no_file(runner: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "model.json"
    r = runner.invoke(cli, ["learn", PUT, str(DATA / "bad-relation.sec"), "-o", str(out)])
    assert_clean_failure(r, 2, "bad-relation.sec:2")
    assert not out.exists()
    r = runner.invoke(cli, ["learn", PUT, "-o", str(tmp_path / "missing-dir" / "m.json")])
    assert r.exit_code == 73 and "Traceback" not in r.output
    assert list(tmp_path.iterdir()) == []
    r = runner.invoke(cli, ["learn", PUT, "-o", str(out), "--threshold", "1.5"])
    assert r.exit_code == 64
    r = runner.invoke(cli, ["learn", PUT, "-o", str(tmp_path / "model.unknown")])
    assert_clean_failure(r, 64, "model.unknown")


def test_learn_keeps_an_old_model_on_failure(runner: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "model.json"
    shutil.copy(PUT, out)
    before = out.read_bytes()
    other = tmp_path / "x.sec"
    other.write_text("nodes: H=hand c=object\nH c A A T T A\n")
    r = runner.invoke(cli, ["learn", str(DATA / "stir.sec"), str(other), "-o", str(out), "--threshold", "1"])
    assert r.exit_code == 1 and "threshold" in r.stderr
    assert out.read_bytes() == before


def test_matrix_csv_png_and_json(runner: CliRunner, tmp_path: Path) -> None:
    files = [PUT, PUT_RENAMED, TAKE, STIR, *NOISY]
    csv_path, png = tmp_path / "m.csv", tmp_path / "m.png"
    r = runner.invoke(cli, ["matrix", *files, "--csv", str(csv_path), "--png", str(png), "--workers", "2"])
    assert r.exit_code == 0, r.output
    rows = list(csv.reader(csv_path.open()))
    assert rows[0] == ["file", "label", *[str(f) for f in files]]
    labels = [row[1] for row in rows[1:]]
    assert labels == ["put-on-top", "put-on-top", "take-down", "stir", "put-on-top", "put-on-top", "put-on-top"]
    # repeated labels: the file column tells the rows apart (issue 10 point 28)
    assert [row[0] for row in rows[1:]] == [str(f) for f in files]
    values = [[float(v) for v in row[2:]] for row in rows[1:]]
    n = len(files)
    assert all(values[i][j] == values[j][i] for i in range(n) for j in range(n))
    assert all(values[i][i] == 1.0 for i in range(n))
    assert values[0][1] == 1.0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    r = runner.invoke(cli, ["matrix", *files[:4], "--format", "json"])
    doc = json.loads(r.stdout)
    assert doc["labels"][2] == "take-down" and len(doc["matrix"]) == 4
    assert doc["matrix"] == [[round(v, 6) for v in row[:4]] for row in values[:4]]


def test_matrix_table_and_labels_from_names(runner: CliRunner, tmp_path: Path) -> None:
    plain = tmp_path / "my-push.sec"
    plain.write_text("H c N T N\n")
    r = runner.invoke(cli, ["matrix", str(plain), STIR])
    assert r.exit_code == 0, r.output
    out = r.stdout.splitlines()
    assert out[1].split()[0] == "my-push" and out[2].split()[0] == "stir"
    assert out[1].split()[1] == "1.00"


def test_matrix_bad_input(runner: CliRunner, tmp_path: Path) -> None:
    png = tmp_path / "m.png"
    r = runner.invoke(cli, ["matrix", PUT, str(DATA / "truncated.json"), "--png", str(png)])
    assert_clean_failure(r, 2, "truncated.json")
    assert not png.exists()
    r = runner.invoke(cli, ["matrix", PUT, STIR, "--png", str(tmp_path / "m.bmp")])
    assert r.exit_code == 64 and "Traceback" not in r.output + r.stderr


def test_mode_option(runner: CliRunner, tmp_path: Path) -> None:
    rel = json.loads(runner.invoke(cli, ["similarity", PUT, NOISY[2], "--format", "json"]).stdout)
    ev = json.loads(runner.invoke(cli, ["similarity", PUT, NOISY[2], "--format", "json", "--mode", "events"]).stdout)
    assert ev["spatial"] > rel["spatial"]
    r = runner.invoke(cli, ["matrix", PUT, TAKE, STIR, "--mode", "events", "--format", "json"])
    assert r.exit_code == 0 and len(json.loads(r.stdout)["matrix"]) == 3
    r = runner.invoke(cli, ["learn", PUT, *NOISY, "-o", str(tmp_path / "m.json"), "--mode", "events", "-q"])
    assert r.exit_code == 0, r.output
    assert load(tmp_path / "m.json").meta["learning"]["mode"] == "events"
    r = runner.invoke(cli, ["similarity", PUT, TAKE, "--mode", "nonsense"])
    assert r.exit_code == 64 and "Traceback" not in r.output


def test_too_large_input_is_refused_cleanly(runner: CliRunner, tmp_path: Path) -> None:
    """6,000 changing rows: the pair matrices alone would need gigabytes; a clear error, exit 2."""
    ids = ["H"] + [f"o{i}" for i in range(109)]
    lines = ["nodes: H=hand " + " ".join(ids[1:])]
    lines += [f"{a} {b} N T" for x, a in enumerate(ids) for b in ids[x + 1:]]
    big = tmp_path / "big.sec"
    big.write_text("\n".join(lines) + "\n")
    r = runner.invoke(cli, ["similarity", str(big), str(big)])
    assert_clean_failure(r, 2, "too large to compare")
