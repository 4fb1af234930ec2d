"""Several model files of one class in ``sec classify --models`` (issue 18, item 4): they are that class's clusters."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.cli import cli
from sec_format.converters.maniac import read_maniac_dataset
from sec_format.core.errors import InvalidSEC
from sec_format.recognition.models import (by_class, calibrate, evidence, fit_combination, learn_model, match, merge_models,
                                    read_model)

DATA = Path(__file__).parent / "data"
SIM = DATA / "similarity"
SMALL = DATA / "maniac" / "small"
PUT = [SIM / "put-on-top.json", SIM / "put-on-top-renamed.sec", *sorted(SIM.glob("put-noisy-*.sec"))]


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def _learn(runner: CliRunner, out: Path, label: str, files: list[Path], *options: str) -> None:
    r = runner.invoke(cli, ["learn", "-q", "--label", label, "-o", str(out), *options, *map(str, files)])
    assert r.exit_code == 0, r.output


def _docs_models(runner: CliRunner, tmp_path: Path) -> Path:
    """The models folder docs/learning.md then docs/recognition.md leave in a clone without ../shared."""
    models = tmp_path / "models"
    models.mkdir()
    _learn(runner, models / "put-model.json", "put-on-top", PUT, "--paper")                  # docs/learning.md
    _learn(runner, models / "put-on-top.json", "put-on-top", sorted(SIM.glob("put-noisy-*.sec")))  # recognition.md
    return models


def _small_models(runner: CliRunner, tmp_path: Path) -> Path:
    """Two model files of chopping (robust from the three recordings, the paper's step 5B from two of them), one
    each of cutting and hiding, from the MANIAC recordings the repository ships."""
    models = tmp_path / "models"
    models.mkdir()
    for cls in ("chopping", "cutting", "hiding"):
        _learn(runner, models / f"{cls}.json", cls, sorted((SMALL / f"{cls.upper()}_SECs").iterdir()))
    _learn(runner, models / "chopping-paper.json", "chopping",
           [SMALL / "CHOPPING_SECs" / "Chopping_01", SMALL / "CHOPPING_SECs" / "Chopping_10"], "--paper")
    return models


def _read(folder: Path) -> list:
    out = []
    for p in sorted(folder.glob("*.json")):
        if p.name == "calibration.json":  # sec classify --models stored the set's calibration there
            continue
        m = read_model(sf.load(p))
        m.source = str(p)
        out.append(m)
    return out


def test_the_docs_models_folder_classifies(runner: CliRunner, tmp_path: Path) -> None:
    """Two models of one label and nothing else: exit 2 ("zero-size array ...") before; now one class."""
    models = _docs_models(runner, tmp_path)
    files = [str(p) for p in sorted((DATA / "fundamental").glob("*.json"))]
    r = runner.invoke(cli, ["classify", "--format", "json", "--models", str(models), "--workers", "2", *files])
    assert r.exit_code == 0, r.output
    recs = json.loads(r.stdout)
    assert len(recs) == len(files)
    for rec in recs:
        assert set(rec["match"]["scores"]) == {"put-on-top"}  # one class, counted once
        assert rec["match"]["label"] == "put-on-top" and rec["match"]["goal_category"] == "Construct"
        assert rec["match"]["matched"] in {str(models / "put-model.json"), str(models / "put-on-top.json")}
    r = runner.invoke(cli, ["classify", "--explain", "--models", str(models), str(SIM / "put-noisy-2.sec")])
    assert r.exit_code == 0, r.output
    assert "model: put-on-top" in r.stdout
    why = next(line for line in r.stdout.splitlines() if "learned model put-on-top matches best" in line)
    assert f"model file {models / 'put-model.json'}" in why or f"model file {models / 'put-on-top.json'}" in why


def test_two_files_of_one_class_are_one_class(runner: CliRunner, tmp_path: Path) -> None:
    models = _small_models(runner, tmp_path)
    recordings = sorted(p for d in sorted(SMALL.iterdir()) for p in sorted(d.iterdir()))
    r = runner.invoke(cli, ["classify", "--format", "json", "--models", str(models), *map(str, recordings)])
    assert r.exit_code == 0, r.output
    for path, rec in zip(recordings, json.loads(r.stdout)):
        truth = path.parent.name.split("_")[0].lower()
        assert rec["match"]["label"] == truth, (path.name, rec["match"])
        scores = rec["match"]["scores"]
        assert set(scores) == {"chopping", "cutting", "hiding"}  # chopping once, not once per file
        assert sum(scores.values()) == pytest.approx(1.0, abs=1e-3)  # calibrated: class probabilities
        assert rec["match"]["weights"]["method"] == "logit"
        if truth == "chopping":
            assert Path(rec["match"]["matched"]).name in {"chopping.json", "chopping-paper.json"}

    learned = _read(models)
    classes = by_class(learned)
    assert [m.label for m in classes] == ["chopping", "cutting", "hiding"]
    chop = classes[0]
    assert len(chop.parts) == 2 and len(chop.models) == sum(len(p.models) for p in chop.parts)
    # two recordings in both files: pooled once, and the object and duration statistics are those of the three
    # observations (not counted twice)
    single = next(m for m in learned if Path(str(m.source)).name == "chopping.json")
    assert len(chop.exemplars) == 3 and chop.observations == 3
    assert chop.roles == single.roles and chop.role_counts == single.role_counts
    assert set(chop.durations) == set(single.durations)
    for k, st in single.durations.items():  # from the exemplars' stored durations (6 digits)
        assert chop.durations[k] == {f: pytest.approx(v, abs=1e-5) if isinstance(v, float) else v
                                     for f, v in st.items()}
    # matching takes the best of the class's model SECs, whichever file holds it
    sec = sf.read(SMALL / "CHOPPING_SECs" / "Chopping_07")
    found = match(sec, learned)
    assert found is not None and found.label == "chopping"
    best = max(evidence(sec, p).model for p in chop.parts)
    assert found.evidence["chopping"].model == pytest.approx(best)
    assert calibrate(learned) is not None


def test_identical_model_files_are_refused_naming_both(runner: CliRunner, tmp_path: Path) -> None:
    models = _small_models(runner, tmp_path)
    shutil.copy(models / "hiding.json", models / "hiding-copy.json")
    r = runner.invoke(cli, ["classify", "--models", str(models), str(SMALL / "HIDING_SECs" / "Hiding_02")])
    assert r.exit_code == 1, r.output
    line = r.stderr.strip()
    assert "hiding.json" in line and "hiding-copy.json" in line and "[model-duplicate]" in line
    assert line.startswith(str(models)) and ": error: " in line and "Traceback" not in r.output
    os.remove(models / "hiding-copy.json")  # one file named twice (by itself and by its folder) is one file
    r = runner.invoke(cli, ["classify", "--models", str(models), "--models", str(models / "hiding.json"),
                            str(SMALL / "HIDING_SECs" / "Hiding_02")])
    assert r.exit_code == 0, r.output
    shutil.copy(models / "hiding.json", models / "hiding-copy.json")
    with pytest.raises(InvalidSEC, match="same model of class hiding"):
        merge_models([m for m in _read(models) if m.label == "hiding"])


def test_files_of_one_class_preparing_otherwise_are_refused(runner: CliRunner, tmp_path: Path) -> None:
    models = _small_models(runner, tmp_path)
    _learn(runner, models / "hiding-raw.json", "hiding", sorted((SMALL / "HIDING_SECs").iterdir()), "--no-denoise")
    r = runner.invoke(cli, ["classify", "--models", str(models), str(SMALL / "HIDING_SECs" / "Hiding_02")])
    assert r.exit_code == 1, r.output
    assert "hiding-raw.json" in r.stderr and "hiding.json" in r.stderr and "[model-preparation]" in r.stderr
    assert "cleaning off" in r.stderr and "Traceback" not in r.output


def test_fit_combination_of_a_single_class() -> None:
    """A table of one class has nothing to fit (every feature centres to 0); it raised on an empty array."""
    m = learn_model([sf.read(p) for p in PUT], "put-on-top")
    table = [("put-on-top", {"put-on-top": evidence(ex, m, prepared=True, exclude=ex.id)}) for ex in m.exemplars]
    comb, acc = fit_combination(table)
    assert comb.coefficients == tuple(0.0 for _ in comb.coefficients) and acc == 1.0


def test_several_model_files_per_class_on_maniac(runner: CliRunner, tmp_path: Path, maniac_dir: Path) -> None:
    """Each class learned twice (robust and the paper's step 5B) from recordings 02-10, recordings 01 held out:
    at least as many of them right as with one file per class."""
    items = list(read_maniac_dataset(maniac_dir))
    held = [(lab, p, s) for lab, p, s in items if str(p).endswith("_01")]
    models = tmp_path / "models"
    models.mkdir()
    single = []
    for lab in sorted({lab for lab, _, _ in items}):
        train = [s for l2, p, s in items if l2 == lab and not str(p).endswith("_01")]
        one = learn_model(train, lab)
        single.append(one)
        sf.dump(one.to_sec(), models / f"{lab}.json")
        sf.dump(learn_model(train, lab, robust=False).to_sec(), models / f"{lab}-paper.json")
    r = runner.invoke(cli, ["classify", "--format", "json", "--no-prototypes", "--models", str(models),
                            *(str(p) for _, p, _ in held)])
    assert r.exit_code == 0, r.output
    recs = json.loads(r.stdout)
    several = sum(rec["match"]["label"] == lab for rec, (lab, _, _) in zip(recs, held))
    for rec in recs:
        assert len(rec["match"]["scores"]) == 8
        assert Path(rec["match"]["matched"]).stem in {rec["match"]["label"], rec["match"]["label"] + "-paper"}
    chosen = calibrate(single)
    assert chosen is not None
    one_file = sum(sf.classify(s, single, prototypes=False, weights=chosen[0]).match.label == lab  # type: ignore
                   for lab, _, s in held)
    assert several >= one_file and several >= 7
