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


# ------------------------------------------------------------------ issue 24.1: calibration belongs to learning
def _count_calibrations(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts the calls of the (expensive) calibration behind :func:`modelsets.calibrated`."""
    from sec_format.recognition import modelsets

    calls: list[int] = []
    real = modelsets.calibrate

    def counted(*a: object, **kw: object) -> object:
        calls.append(1)
        return real(*a, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(modelsets, "calibrate", counted)
    return calls


def test_learn_a_data_set_writes_a_model_set_whose_calibration_classify_reads(runner: CliRunner, tmp_path: Path,
                                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    from sec_format.commands._shared import _load_models
    from sec_format.recognition.models import calibrate, match
    from sec_format.recognition.modelsets import CALIBRATION_FILE, model_set_key

    out = tmp_path / "set"
    r = runner.invoke(cli, ["learn", str(SMALL), "-o", str(out)])
    assert r.exit_code == 0, r.output + r.stderr
    assert sorted(p.name for p in out.iterdir()) == [CALIBRATION_FILE, "chopping.json", "cutting.json", "hiding.json"]
    assert f"{out / CALIBRATION_FILE}: calibration of the 3 models (logit" in r.stdout
    models = _load_models((str(out),))  # the calibration file is not read as a model
    stored = json.loads((out / CALIBRATION_FILE).read_text())
    assert stored["format"] == "sec-calibration" and [e["key"] for e in stored["sets"]] == [model_set_key(models)]

    calls = _count_calibrations(monkeypatch)
    r = runner.invoke(cli, ["classify", "--models", str(out), str(CUT), "--no-prototypes", "--format", "json"])
    assert r.exit_code == 0, r.output + r.stderr
    assert calls == []  # read, not fitted again
    fresh = calibrate(models)
    assert fresh is not None
    from sec_format.recognition.classification import zero_shot_goal

    cut = read_maniac(CUT)  # classify passes its zero-shot decision to the models (match: as given)
    want = match(cut, models, fresh[0], zero_shot={(True, True): zero_shot_goal(cut)})
    assert want is not None
    assert json.loads(r.stdout)[0]["match"]["scores"] == {k: round(v, 4) for k, v in
                                                          sorted(want.scores.items(), key=lambda kv: -kv[1])}


def test_a_changed_model_set_is_recalibrated_never_reused_stale(runner: CliRunner, tmp_path: Path,
                                                               monkeypatch: pytest.MonkeyPatch) -> None:
    from sec_format.commands._shared import _load_models
    from sec_format.recognition.models import calibrate
    from sec_format.recognition.modelsets import CALIBRATION_FILE, calibrated, model_set_key

    out = tmp_path / "set"
    assert runner.invoke(cli, ["learn", str(SMALL), "-o", str(out), "-q"]).exit_code == 0
    old_key = json.loads((out / CALIBRATION_FILE).read_text())["sets"][0]["key"]
    # the cutting model relearned by the paper's step 5B alone: same files, other content
    three = sorted((SMALL / "CUTTING_SECs").iterdir())
    r = runner.invoke(cli, ["learn", *map(str, three), "--label", "cutting", "--paper", "-o", str(out / "cutting.json"),
                            "-q"])
    assert r.exit_code == 0, r.output + r.stderr
    models = _load_models((str(out),))
    assert model_set_key(models) != old_key
    calls = _count_calibrations(monkeypatch)
    r = runner.invoke(cli, ["classify", "--models", str(out), str(CUT), "--no-prototypes", "--format", "json"])
    assert r.exit_code == 0, r.output + r.stderr
    assert calls == [1]  # the stale entry was not used
    keys = [e["key"] for e in json.loads((out / CALIBRATION_FILE).read_text())["sets"]]
    assert keys == [model_set_key(models), old_key]  # both sets keep their calibration
    again = calibrated(models)
    fresh = calibrate(models)
    assert again.origin == "stored", again.note
    assert calls == [1] and fresh is not None
    assert again.combiner == fresh[0]  # stored at full precision: the same combination


def test_learn_takes_a_folder_of_one_classes_recordings(runner: CliRunner, tmp_path: Path) -> None:
    f = tmp_path / "hiding.json"
    r = runner.invoke(cli, ["learn", str(SMALL / "HIDING_SECs"), "--label", "hiding", "-o", str(f), "--format", "json"])
    assert r.exit_code == 0, r.output + r.stderr
    assert json.loads(r.stdout)["observations"] == 3
    r = runner.invoke(cli, ["learn", str(SMALL), "--label", "x", "-o", str(tmp_path / "set")])
    assert r.exit_code == 64 and "--label does not apply to a model set" in r.stderr
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "other.json").write_text("{}")
    r = runner.invoke(cli, ["learn", str(SMALL), "-o", str(tmp_path / "busy")])
    assert r.exit_code == 64 and "holds other model files (other.json)" in r.stderr


# ------------------------------------------------------------------ issue 21.5: calibrated confidence
def test_reliability_bins_and_expected_calibration_error() -> None:
    from sec_format.recognition.evaluation import Prediction, reliability

    def p(conf: float, ok: bool) -> Prediction:
        return Prediction("x", "a", "a" if ok else "b", (("a" if ok else "b", conf), ("c", 1 - conf)))

    preds = [p(0.95, i < 9) for i in range(10)] + [p(0.55, i < 2) for i in range(4)]
    r = reliability(preds)
    assert r["predictions"] == 14 and len(r["bins"]) == 10
    b9, b5 = r["bins"][9], r["bins"][5]
    assert (b9["count"], b9["confidence"], b9["accuracy"]) == (10, 0.95, 0.9)
    assert (b5["count"], b5["confidence"], b5["accuracy"]) == (4, 0.55, 0.5)
    assert r["expected_calibration_error"] == pytest.approx(10 / 14 * 0.05 + 4 / 14 * 0.05, abs=1e-4)
    assert reliability([p(1.0, True)])["bins"][9]["count"] == 1  # a top probability of 1 is in the last bin


def test_evaluate_reports_the_reliability_diagram(runner: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "ev"
    r = runner.invoke(cli, ["evaluate", str(SMALL), "--folds", "3", "--repeats", "1", "-o", str(out), "--workers", "1",
                            "--format", "json"])
    assert r.exit_code == 0, r.output + r.stderr
    cal = json.loads(r.stdout)["calibration"]
    assert cal["predictions"] == 9 and sum(b["count"] for b in cal["bins"]) == 9
    ece = sum(b["count"] / 9 * abs(b["accuracy"] - b["confidence"]) for b in cal["bins"] if b["count"])
    assert cal["expected_calibration_error"] == pytest.approx(ece, abs=1e-3)
    png = out / "reliability-learned.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and str(png) in json.loads(r.stdout)["files_written"]
    r = runner.invoke(cli, ["evaluate", str(SMALL), "--folds", "3", "--repeats", "1", "-o", str(out), "--workers", "1"])
    assert "calibration (learned models): expected calibration error " in r.stdout
    assert f"reliability diagram: {out}/reliability-learned.png" in r.stdout


def test_classify_says_unsure_below_the_threshold(runner: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "set"
    assert runner.invoke(cli, ["learn", str(SMALL), "-o", str(out), "-q"]).exit_code == 0
    inputs = [str(p) for p in sorted((SMALL / "CUTTING_SECs").iterdir())]
    base = ["classify", "--models", str(out), *inputs, "--no-prototypes"]
    r = runner.invoke(cli, base + ["--format", "json"])
    scores = [rec["match"]["score"] for rec in json.loads(r.stdout)]
    cut = sorted(scores)[1]  # one input below, the others at or above
    r = runner.invoke(cli, base + ["--format", "json", "--unsure-below", str(cut)])
    assert r.exit_code == 0, r.output + r.stderr
    assert [rec["match"]["unsure"] for rec in json.loads(r.stdout)] == [s < cut for s in scores]
    r = runner.invoke(cli, base + ["--unsure-below", "1"])
    assert r.stdout.count("  model: unsure (") == 3
    r = runner.invoke(cli, base + ["--unsure-below", "0"])
    assert "unsure" not in r.stdout and r.stdout.count("  model: ") == 3
    r = runner.invoke(cli, base + ["--unsure-below", "1", "--no-calibrate"])
    assert r.exit_code == 0 and "unsure" not in r.stdout and "[unsure-uncalibrated]" in r.stderr
