"""Model files that record their preparation, robust learning, roles and durations, evaluation (issue 9)."""

from __future__ import annotations

import csv
import json
import random
from pathlib import Path

import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.recognition.cleaning import LEARNING_DENOISE, is_vision_derived, prepare
from sec_format.cli import cli
from sec_format.converters.maniac import read_maniac, read_maniac_dataset
from sec_format.recognition.models import (MODEL_VERSION, Preparation, Weights, calibrate, choose_weights, durations,
                                    evidence, goal_category_of, learn_model, match, object_roles, read_model,
                                    strip_labels)

DATA = Path(__file__).parent / "data"
SMALL = DATA / "maniac" / "small"
OLD = DATA / "models"


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def small_items() -> list[tuple[str, str, sf.SEC]]:
    return [(str(p), lab, s) for lab, p, s in read_maniac_dataset(SMALL)]


# ------------------------------------------------------------------ the MANIAC reader
def test_maniac_is_vision_derived_and_tools_come_from_the_ontology() -> None:
    sec = read_maniac(SMALL / "CHOPPING_SECs" / "Chopping_01")
    assert sec.meta["source"] == {"vision": True, "system": "MANIAC"}
    assert is_vision_derived(sec)
    roles = {n.label: n.role for n in sec.nodes}
    assert roles["Chopper"] == "tool"  # skos:altLabel "chopper" of sec:CleaverTool
    assert roles["Carrot"] == "object"
    knife = read_maniac(SMALL / "CUTTING_SECs" / "Cutting_02")
    assert {n.role for n in knife.nodes if n.label == "Knife"} == {"tool"}
    assert "chopper" in sf.ontology.tool_names() and sf.ontology.tool_names()["chopper"] == "cleaver"
    assert not is_vision_derived(sf.load(DATA / "fundamental" / "construct.json"))


def test_cleaning_module_keeps_the_old_names() -> None:
    from sec_format.recognition import classification, cleaning

    for name in ("denoise", "merge_hands", "body_as_hand", "prepare", "main_hand", "BODY_LABELS"):
        assert getattr(classification, name) is getattr(cleaning, name)


# ------------------------------------------------------------------ learning and the model file
def test_model_file_records_preparation_roles_durations_and_exemplars(tmp_path: Path) -> None:
    secs = [s for lab, _, s in read_maniac_dataset(SMALL) if lab == "chopping"]
    learned = learn_model(secs, "chopping")
    assert learned.preparation.clean is True  # vision-derived: cleaned by default
    assert learned.goal_category == "Destroy"
    assert learned.roles["tool"] == {"chopper": 3}
    assert learned.durations["contact"]["observations"] == 3
    path = tmp_path / "chopping.json"
    sf.dump(learned.to_sec(), path)
    doc = json.loads(path.read_text())
    rec = doc["meta"]["recognition"]
    assert rec["format"] == "sec-model" and rec["version"] == MODEL_VERSION
    assert rec["preparation"] == {"clean": True, "denoise": LEARNING_DENOISE, "match_mode": "events",
                                 "labels": True}
    assert len(rec["exemplars"]) == 3 and rec["exemplars"][0]["roles"]["tool"] == "Chopper"
    back = read_model(sf.load(path))
    assert back.roles == learned.roles and len(back.exemplars) == 3 and back.version == MODEL_VERSION


def test_a_model_learned_with_cleaning_is_applied_with_cleaning() -> None:
    items = small_items()
    models = [learn_model([s for _, lab, s in items if lab == c], c) for c in ("chopping", "cutting", "hiding")]
    raw = items[0][2]
    got = match(raw, models)
    assert got is not None
    cleaned = match(prepare(raw, clean=True), models, prepared=False)
    by_hand = match(Preparation(True).apply(raw), models, prepared=True)
    assert got.scores == cleaned.scores  # cleaning twice is cleaning once
    assert pytest.approx(got.scores["chopping"], abs=1e-9) == by_hand.scores["chopping"]
    unclean = [learn_model([s for _, lab, s in items if lab == m.label], m.label, clean=False) for m in models]
    assert unclean[0].preparation.clean is False
    assert match(raw, unclean).scores != got.scores


def test_robust_learning_sets_an_outlier_aside() -> None:
    secs = [s for lab, _, s in read_maniac_dataset(SMALL) if lab == "hiding"]
    stranger = read_maniac(SMALL / "CUTTING_SECs" / "Cutting_02").replace(id="stranger")
    learned = learn_model(secs + [stranger], "hiding")
    assert [o["id"] for o in learned.outliers] == ["stranger"]
    paper = learn_model(secs + [stranger], "hiding", robust=False)
    assert paper.outliers == [] and paper.learning == {"robust": False, "mode": "relations"}


def test_old_model_files_still_load_and_classify(runner: CliRunner) -> None:
    """Files written by sec learn before model files recorded their preparation (main at c9dfcee)."""
    old = read_model(sf.load(OLD / "v0-chopping.json"))
    assert old.version == 1 and old.exemplars == [] and old.preparation.clean is None
    r = runner.invoke(cli, ["classify", "--models", str(OLD), "--format", "json",
                            str(SMALL / "CHOPPING_SECs" / "Chopping_01"), str(SMALL / "HIDING_SECs" / "Hiding_02")])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert out[0]["match"]["label"] == "chopping" and out[0]["goal_category"] == "Destroy"


def test_a_newer_model_version_is_refused_by_name(runner: CliRunner, tmp_path: Path) -> None:
    doc = json.loads((OLD / "v0-chopping.json").read_text())
    doc["meta"]["recognition"] = {"format": "sec-model", "version": 99}
    bad = tmp_path / "future.json"
    bad.write_text(json.dumps(doc))
    r = runner.invoke(cli, ["classify", "--models", str(bad), str(SMALL / "HIDING_SECs" / "Hiding_02")])
    assert r.exit_code == 1
    assert "future.json" in r.stderr and "version 99" in r.stderr and "model-version" in r.stderr


def test_learn_cli_prints_roles_and_classify_takes_the_models_goal(runner: CliRunner, tmp_path: Path) -> None:
    models = tmp_path / "models"
    models.mkdir()
    for cls in ("CHOPPING", "CUTTING", "HIDING"):
        files = sorted(str(p) for p in (SMALL / f"{cls}_SECs").iterdir())
        r = runner.invoke(cli, ["learn", "--label", cls.lower(), "-o", str(models / f"{cls.lower()}.json"), *files])
        assert r.exit_code == 0, r.output
        assert "cleaning on" in r.stdout and "role object" in r.stdout
    r = runner.invoke(cli, ["learn", "--label", "x", "--goal-category", "take down", "-o", str(tmp_path / "x.json"),
                            *sorted(str(p) for p in (SMALL / "HIDING_SECs").iterdir())])
    assert r.exit_code == 0 and read_model(sf.load(tmp_path / "x.json")).goal_category == "TakeDown"
    r = runner.invoke(cli, ["classify", "--models", str(models), "--format", "json",
                            str(SMALL / "HIDING_SECs" / "Hiding_03")])
    assert r.exit_code == 0, r.output
    rec = json.loads(r.stdout)[0]
    assert rec["match"]["label"] == "hiding"
    assert (rec["type"], rec["goal_category"]) == (str(sf.ontology.goal_category("Hide").type), "Hide")
    assert rec["explanation"][0].startswith("learned model hiding matches best")  # from the model, not zero-shot
    assert rec["match"]["goal_category"] == "Hide" and "exact" in rec["methods"] and rec["method"] == "model"


def test_goal_category_from_the_ontology() -> None:
    assert [goal_category_of(c) for c in ("chopping", "cutting", "hiding", "pushing", "put_on_top", "stirring",
                                          "take_down", "uncover", "nonsense")] == \
        ["Destroy", "Destroy", "Hide", "Rearrange", "Construct", "Rearrange", "TakeDown", "Break", None]


def test_roles_and_durations_and_stripping() -> None:
    chop = prepare(read_maniac(SMALL / "CHOPPING_SECs" / "Chopping_01"), clean=True)
    assert object_roles(chop) == {"tool": "Chopper", "object": "Carrot"}
    d = durations(chop)
    assert d["contact"] < d["hand"]  # the chopper touches the carrot only while it is held
    bare = strip_labels(read_maniac(SMALL / "CHOPPING_SECs" / "Chopping_01"))
    assert {n.label for n in bare.nodes if n.role != "hand"} <= {None, "Arm"}
    assert all(n.role != "tool" for n in bare.nodes)


def test_choose_weights_picks_what_the_table_supports() -> None:
    from sec_format.recognition.models import Evidence

    # structure says b, the object labels say a (the truth): only weights using objects get it right
    table = [("a", {"a": Evidence(0.6, (0.6,), 1.0, 1.0), "b": Evidence(0.7, (0.7,), 0.2, 1.0)})] * 3
    w, acc = choose_weights(table)
    assert acc == 1.0 and w.objects > 0
    w0, acc0 = choose_weights(table, [Weights(0.5, 0.0, 0.0)])
    assert acc0 == 0.0


def test_calibrate_uses_the_exemplars() -> None:
    items = small_items()
    models = [learn_model([s for _, lab, s in items if lab == c], c) for c in ("chopping", "cutting", "hiding")]
    chosen = calibrate(models)
    assert chosen is not None and 0.0 <= chosen[1] <= 1.0
    assert calibrate([read_model(sf.load(OLD / "v0-chopping.json"))]) is None


def test_evidence_leave_one_out_excludes_the_exemplar() -> None:
    items = small_items()
    chop = learn_model([s for _, lab, s in items if lab == "chopping"], "chopping")
    ex = chop.exemplars[0]
    assert evidence(ex, chop, prepared=True).exemplars[0] == pytest.approx(1.0)
    assert len(evidence(ex, chop, prepared=True, k=10).exemplars) == 3
    assert len(evidence(ex, chop, prepared=True, k=10, exclude=ex.id).exemplars) == 2


# ------------------------------------------------------------------ column_map symmetry (issue 10 point 29)
def test_column_map_does_not_depend_on_argument_order() -> None:
    from sec_format.recognition.similarity import similarity

    rng = random.Random(5)
    secs = []
    for i in range(70):
        p2 = rng.choice(["1111", "0011", "0111", "1100", "1110"])
        rows = {}
        for pair, pres in ((("H", "1"), "1111"), (("H", "2"), p2), (("1", "2"), p2)):
            rows[pair] = "".join(rng.choice("NT") if c == "1" else "A" for c in pres)
        secs.append(sf.SEC.from_rows(rows, nodes=[sf.Node("H", "hand"), sf.Node("1"), sf.Node("2")], id=f"r{i}"))
    for i in range(len(secs)):
        for j in range(i + 1, len(secs)):
            ab, ba = similarity(secs[i], secs[j]), similarity(secs[j], secs[i])
            assert ab.column_map == tuple((y, x) for x, y in ba.column_map), (i, j)


# ------------------------------------------------------------------ sec evaluate
def test_evaluate_small_data(runner: CliRunner, tmp_path: Path) -> None:
    out = tmp_path / "out"
    r = runner.invoke(cli, ["evaluate", str(SMALL), "--folds", "3", "--repeats", "2", "-o", str(out), "--workers", "1",
                            "--format", "json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["items"] == 9 and doc["protocol"] == "kfold" and doc["repeats"] == 2
    learned = doc["methods"]["learned"]
    assert learned["classes"] == ["chopping", "cutting", "hiding"]
    assert sum(map(sum, learned["confusion"])) == 18  # every item once per repeat
    lo, hi = learned["interval95"]
    assert lo <= learned["accuracy"] <= hi
    assert set(learned["per_class"]["hiding"]) == {"precision", "recall", "f1", "support"}
    for m in ("learned", "nearest", "zero-shot"):
        for ext in ("png", "csv", "json"):
            assert (out / f"confusion-{m}.{ext}").stat().st_size > 0
    rows = list(csv.reader((out / "confusion-learned.csv").open()))
    assert rows[0][1:] == ["chopping", "cutting", "hiding"]
    r = runner.invoke(cli, ["evaluate", str(SMALL), "--protocol", "loo", "--no-labels", "-o", str(out), "--workers", "1"])
    assert r.exit_code == 0, r.output
    assert "leave-one-out" in r.stdout and "object labels stripped" in r.stdout
    assert (out / "confusion-learned-no-labels.png").exists()


def test_evaluate_python_api_and_pure_fold() -> None:
    from sec_format.recognition.evaluation import EvalParams, prepare_items, run_fold, splits, wilson

    items = small_items()
    report = sf.evaluate(items, folds=3, repeats=1, zero_shot=False)
    assert report.methods["learned"].predictions == 9
    data = prepare_items(items, Preparation(True))
    _, tr, te = splits([lab for _, lab, _ in data], folds=3, repeats=1)[0]
    a = run_fold([data[i] for i in tr], [data[i] for i in te], EvalParams())
    b = run_fold([data[i] for i in tr], [data[i] for i in te], EvalParams())
    assert a.learned == b.learned and a.weights == b.weights
    raw = run_fold([items[i] for i in tr], [items[i] for i in te], EvalParams(prepared=False))
    assert [p.predicted for p in raw.learned] == [p.predicted for p in a.learned]
    lo, hi = wilson(8, 10)
    assert lo == pytest.approx(0.4902, abs=1e-4) and hi == pytest.approx(0.9433, abs=1e-4)


@pytest.mark.parametrize("case", ["empty", "one-class", "missing", "nothing", "too-few"])
def test_evaluate_bad_inputs_exit_2(runner: CliRunner, tmp_path: Path, case: str) -> None:
    if case == "empty":
        target = tmp_path / "empty"
        target.mkdir()
        want = "no class folders"
    elif case == "one-class":
        target = tmp_path / "one"
        (target / "HIDING_SECs").mkdir(parents=True)
        for p in (SMALL / "HIDING_SECs").iterdir():
            (target / "HIDING_SECs" / p.name).mkdir()
            (target / "HIDING_SECs" / p.name / "GraphML.xml").write_bytes((p / "GraphML.xml").read_bytes())
        want = "at least two classes"
    elif case == "missing":
        target = tmp_path / "list.csv"
        target.write_text(f"path,label\n{SMALL / 'HIDING_SECs' / 'Hiding_02'},hiding\nnot/there,cutting\n")
        want = "list.csv:3"
    elif case == "too-few":
        target = tmp_path / "few.csv"
        target.write_text(f"{SMALL / 'HIDING_SECs' / 'Hiding_02'},hiding\n{SMALL / 'CUTTING_SECs' / 'Cutting_02'},cutting\n")
        want = "fewer than --folds"
    else:
        target = tmp_path / "absent"
        want = "no such file"
    r = runner.invoke(cli, ["evaluate", str(target), "-o", str(tmp_path / "out"), "--workers", "1"])
    assert r.exit_code == 2, r.output
    assert want in r.stderr and "Traceback" not in r.output


# ------------------------------------------------------------------ the real data (../shared)
def test_roles_learned_on_real_recordings(maniac_dir: Path) -> None:
    ds = read_maniac_dataset(maniac_dir)
    by: dict[str, list[sf.SEC]] = {}
    for lab, _, s in ds:
        by.setdefault(lab, []).append(s)
    chop, cut, stir = (learn_model(by[c], c) for c in ("chopping", "cutting", "stirring"))
    assert max(chop.roles["tool"], key=chop.roles["tool"].get) == "chopper"
    assert max(cut.roles["tool"], key=cut.roles["tool"].get) == "knife"
    assert max(stir.roles["tool"], key=stir.roles["tool"].get) == "spoon"
    # the tool touches what it cuts far longer than a chopper touches what it chops
    assert cut.durations["contact"]["mean_log"] > chop.durations["contact"]["mean_log"] + 0.5


@pytest.mark.slow
def test_evaluate_real_data_meets_the_floor(maniac_dir: Path) -> None:
    items = [(str(p), lab, s) for lab, p, s in read_maniac_dataset(maniac_dir)]
    report = sf.evaluate(items, repeats=2, workers=2)
    assert report.methods["learned"].accuracy >= 0.85
    assert report.methods["learned"].goal_accuracy >= 0.9


def test_similarity_and_matrix_clean_vision_data_by_default(runner: CliRunner) -> None:
    a, b = str(SMALL / "CHOPPING_SECs" / "Chopping_01"), str(SMALL / "CUTTING_SECs" / "Cutting_02")
    out = {}
    for flag in ([], ["--denoise"], ["--no-denoise"]):
        r = runner.invoke(cli, ["similarity", a, b, "--format", "json", *flag])
        assert r.exit_code == 0, r.output
        out[tuple(flag)] = json.loads(r.stdout)["similarity"]
    assert out[()] == out[("--denoise",)] != out[("--no-denoise",)]
    r = runner.invoke(cli, ["matrix", a, b, "--format", "json", "--no-denoise"])
    raw = json.loads(r.stdout)["matrix"][0][1]
    r = runner.invoke(cli, ["matrix", a, b, "--format", "json"])
    assert json.loads(r.stdout)["matrix"][0][1] == pytest.approx(out[()], abs=1e-6) and raw == pytest.approx(
        out[("--no-denoise",)], abs=1e-6)


@pytest.mark.parametrize("bad", [
    {"preparation": {"clean": True, "denoise": {"nope": 1}}},
    {"preparation": {"clean": True, "match_mode": "sideways"}},
    {"roles": {"tool": {"labels": {"knife": "many"}}}},
    {"durations": {"contact": {"mean_log": 1.0}}},
    {"exemplars": [{"nodes": [["a", "wizard", None]], "rows": []}]},
    {"exemplars": ["not a dict"]},
    {"goal_category": 7},
])
def test_malformed_model_records_are_clear_errors(runner: CliRunner, tmp_path: Path, bad: dict) -> None:
    learned = learn_model([s for lab, _, s in read_maniac_dataset(SMALL) if lab == "hiding"], "hiding")
    doc = json.loads(sf.dumps(learned.to_sec()))
    doc["meta"]["recognition"].update(bad)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    r = runner.invoke(cli, ["classify", "--models", str(path), str(SMALL / "HIDING_SECs" / "Hiding_02")])
    assert r.exit_code == 1, r.output
    assert "bad.json" in r.stderr and "model-file" in r.stderr and "internal error" not in r.output


def test_evaluation_does_not_depend_on_how_the_paths_are_spelled(maniac_dir: Path) -> None:
    """The inner cross-validation is seeded by the data, not by its path prefix (../x and /abs/x alike):
    on the real recordings the two spellings used to choose other weights and differ by a point."""
    items = [(str(p), lab, s) for lab, p, s in read_maniac_dataset(maniac_dir)]
    other = [(str(Path(p).resolve().parent / ".." / Path(p).parent.name / Path(p).name), lab, s) for p, lab, s in items]
    runs = [sf.evaluate(x, folds=5, repeats=2, workers=2).to_dict() for x in (items, other)]
    acc = [{k: v["accuracy"] for k, v in r["methods"].items()} for r in runs]
    assert acc[0] == acc[1] and runs[0]["weights_chosen"] == runs[1]["weights_chosen"]
