"""Model files that carry their label treatment, model sets with their calibration, calibrated confidence
(issues 21 and 24)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.cli import cli
from sec_format.converters.maniac import read_maniac, read_maniac_dataset
from sec_format.recognition.models import durations, evidence, learn_model, read_model, strip_labels

DATA = Path(__file__).parent / "data"
SMALL = DATA / "maniac" / "small"
CUT = SMALL / "CUTTING_SECs" / "Cutting_02"


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def _learn_small(runner: CliRunner, out: Path, *extra: str) -> list[Path]:
    """One model file per class of tests/data/maniac/small, learned by ``sec learn`` with ``extra``."""
    out.mkdir()
    files = []
    for d in sorted(SMALL.iterdir()):
        label = d.name.removesuffix("_SECs").lower()
        f = out / f"{label}.json"
        r = runner.invoke(cli, ["learn", *map(str, sorted(d.iterdir())), "--label", label, "-o", str(f), "-q", *extra])
        assert r.exit_code == 0, r.output + r.stderr
        files.append(f)
    return files


# ------------------------------------------------------------------ issue 21.1: the label treatment
def test_learn_no_labels_records_the_treatment_and_learns_on_stripped_observations(runner: CliRunner,
                                                                                 tmp_path: Path) -> None:
    f = tmp_path / "cutting.json"
    r = runner.invoke(cli, ["learn", *map(str, sorted((SMALL / "CUTTING_SECs").iterdir())), "--label", "cutting",
                            "-o", str(f), "--no-labels", "--format", "json"])
    assert r.exit_code == 0, r.output + r.stderr
    assert json.loads(r.stdout)["labels"] is False
    rec = json.loads(f.read_text())["meta"]["recognition"]
    assert rec["preparation"]["labels"] is False
    assert rec["roles"] and all(not d["labels"] for d in rec["roles"].values())  # no object label was learned
    model = read_model(sf.load(f))
    assert model.preparation.labels is False
    # the durations of the input are measured as in learning: on the stripped recording (tool from structure)
    raw = read_maniac(CUT)
    assert model.preparation.apply(raw).nodes == model.preparation.apply(strip_labels(raw)).nodes
    assert evidence(raw, model) == evidence(strip_labels(raw), model)
    labelled = learn_model([read_maniac(p) for p in sorted((SMALL / "CUTTING_SECs").iterdir())], "cutting")
    assert labelled.preparation.labels is True
    assert durations(labelled.preparation.apply(raw)) != durations(model.preparation.apply(raw))


def test_classify_applies_the_models_treatment_and_warns_when_asked_otherwise(runner: CliRunner,
                                                                              tmp_path: Path) -> None:
    _learn_small(runner, tmp_path / "nl", "--no-labels")
    _learn_small(runner, tmp_path / "lab")
    base = ["classify", str(CUT), "--no-prototypes", "--format", "json"]

    def run(models: Path, *extra: str) -> tuple[dict, str]:
        r = runner.invoke(cli, base + ["--models", str(models), *extra])
        assert r.exit_code == 0, r.output + r.stderr
        return json.loads(r.stdout)[0], r.stderr

    default, err = run(tmp_path / "nl")
    assert err == ""
    stripped, err = run(tmp_path / "nl", "--no-labels")
    assert err == "" and stripped == default  # the model's own treatment is the default
    asked, err = run(tmp_path / "nl", "--labels")
    lines = err.splitlines()
    assert len(lines) == 3 and all(": warning: model " in ln and ln.endswith("[labels-mismatch]") for ln in lines)
    assert lines[0].startswith(str(tmp_path / "nl" / "chopping.json") + ": warning: model chopping was learned "
                               "without object labels")
    assert asked["match"]["scores"] == default["match"]["scores"]  # the model strips its input all the same
    labelled, err = run(tmp_path / "lab")
    assert err == ""
    unlabelled, err = run(tmp_path / "lab", "--no-labels")
    assert err.count("[labels-mismatch]") == 3 and "training and test do not match" in err
    assert unlabelled["match"]["scores"] != labelled["match"]["scores"]


def test_a_model_file_without_a_label_treatment_uses_the_labels(tmp_path: Path) -> None:
    secs = [s for lab, _, s in read_maniac_dataset(SMALL) if lab == "hiding"]
    doc = learn_model(secs, "hiding").to_sec()
    rec = dict(doc.meta["recognition"])
    prep = dict(rec["preparation"])
    del prep["labels"]  # a file written before the treatment was recorded
    old = read_model(doc.replace(meta={**doc.meta, "recognition": {**rec, "preparation": prep}}))
    assert old.preparation.labels is True
    bad = doc.replace(meta={**doc.meta, "recognition": {**rec, "preparation": {**prep, "labels": "no"}}})
    with pytest.raises(Exception, match="labels must be true or false"):
        read_model(bad)
