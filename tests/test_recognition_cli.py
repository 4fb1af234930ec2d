"""``sec classify`` and ``sec render`` on real files: JSON records, models, bad input, exit codes."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import sec_format as sf
from sec_format.cli import cli

DATA = Path(__file__).parent / "data"
REC = DATA / "recognition"
FUND = DATA / "fundamental"


@pytest.fixture()
def runner() -> CliRunner:
    return CliRunner()


def classify_json(runner: CliRunner, *args: str) -> list[dict[str, object]]:
    res = runner.invoke(cli, ["classify", "--format", "json", *args])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_json_records(runner: CliRunner) -> None:
    out = classify_json(runner, str(REC / "two-primitives.json"), str(REC / "put-on-top-variant.json"))
    assert [r["path"] for r in out] == [str(REC / "two-primitives.json"), str(REC / "put-on-top-variant.json")]
    two, pot = out
    for key in ("type", "goal_category", "instantiations", "score", "segments"):
        assert key in two and key in pot
    assert "match" not in two
    assert [s["goal_category"] for s in two["segments"]] == ["Construct", "TakeDown"]
    assert two["segments"][1]["span"] == [3, 7]
    assert pot["goal_category"] == "Construct" and pot["type"] == "ReleaseDeterminedAction"
    assert pot["instantiations"] == ["PutOnTop", "PutInside"] and pot["score"] == 1.0


def test_models_file_and_folder(runner: CliRunner, tmp_path: Path) -> None:
    models = tmp_path / "models"
    models.mkdir()
    for name in ("construct", "take-down", "hide"):
        shutil.copy(FUND / f"{name}.json", models / f"{name}.json")
    out = classify_json(runner, "--models", str(models), str(REC / "construct-reversed.json"))
    assert out[0]["match"]["label"] == "fundamental TakeDown (Fig. 7a)" and out[0]["match"]["score"] == 1.0
    out = classify_json(runner, "--models", str(models / "hide.json"), "--models", str(models / "construct.json"),
                        str(REC / "hide-reversed.json"))
    assert out[0]["match"]["label"] in {"fundamental Hide (Fig. 7a)", "fundamental Construct (Fig. 7a)"}


def test_text_output_and_explain(runner: CliRunner) -> None:
    res = runner.invoke(cli, ["classify", "--explain", str(REC / "hide-reversed.json")])
    assert res.exit_code == 0
    assert "Break (SeparationAction)" in res.stdout and "appears apart from the hand" in res.stdout


def test_workers_give_the_same_answer(runner: CliRunner) -> None:
    files = sorted(str(p) for p in REC.glob("*.json") if "bad" not in p.name) * 2
    one = classify_json(runner, "--workers", "1", *files)
    two = classify_json(runner, "--workers", "2", *files)
    assert one == two


def test_bad_input_is_reported_and_the_rest_classified(runner: CliRunner) -> None:
    res = runner.invoke(cli, ["classify", "--format", "json", str(REC / "bad-truncated.json"), str(FUND / "hide.json")])
    assert res.exit_code == 2
    assert "bad-truncated.json:1:" in res.stderr and "invalid JSON" in res.stderr
    records = json.loads(res.stdout)  # the unreadable file is listed too, with its error (issue 10.28)
    assert records[0]["error"]["code"] == "bad-json" and [r.get("goal_category") for r in records] == [None, "Hide"]
    assert "Traceback" not in res.output


def test_missing_file_and_empty_models_folder(runner: CliRunner, tmp_path: Path) -> None:
    res = runner.invoke(cli, ["classify", str(tmp_path / "nope.json")])
    assert res.exit_code == 2 and "nope.json" in res.stderr
    res = runner.invoke(cli, ["classify", "--models", str(tmp_path), str(FUND / "hide.json")])
    assert res.exit_code == 2 and "holds no .json model SECs" in res.stderr


def test_render_command(runner: CliRunner, tmp_path: Path) -> None:
    res = runner.invoke(cli, ["render", str(REC / "two-primitives.json"), "-o", str(tmp_path / "t.png")])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
    res = runner.invoke(cli, ["render", str(REC / "two-primitives.json"), "-o", str(tmp_path / "t.bmp")])
    assert res.exit_code == 64 and "t.bmp" in res.stderr and "use .png, .svg or .pdf" in res.stderr
    res = runner.invoke(cli, ["render", str(REC / "bad-truncated.json"), "-o", str(tmp_path / "t.svg")])
    assert res.exit_code == 2 and "bad-truncated.json" in res.stderr and not (tmp_path / "t.svg").exists()


def test_subprocess_no_traceback(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "sec_format.cli", "classify", str(DATA / "bad" / "not-text__binary.json")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and "not-text__binary.json" in out.stderr and "Traceback" not in out.stderr


def test_denoise_on_a_maniac_recording(runner: CliRunner, maniac_dir: Path) -> None:
    folder = maniac_dir / "TAKE_DOWN_SECs" / "Take_Down_01"
    out = classify_json(runner, "--denoise", str(folder))
    assert out[0]["goal_category"] == "TakeDown" and out[0]["type"] == "SeparationAction"


def test_match_mode_option(runner: CliRunner) -> None:
    sim = DATA / "similarity"
    args = ["--models", str(sim / "put-on-top.json"), "--models", str(sim / "take-down.sec"),
            str(sim / "put-noisy-3.sec")]
    ev = classify_json(runner, *args)[0]["match"]
    rel = classify_json(runner, "--match-mode", "relations", *args)[0]["match"]
    assert ev["score"] > rel["score"] and ev["score"] == pytest.approx(0.8194, abs=1e-3)
    res = runner.invoke(cli, ["classify", "--match-mode", "timeline", *args])
    assert res.exit_code == 64 and "Traceback" not in res.output and "--match-mode" in res.output


def test_learn_denoise_then_classify_with_models(runner: CliRunner, tmp_path: Path) -> None:
    """The CLI path of the MANIAC evaluation: models learned from cleaned recordings, recordings cleaned
    and matched against them (events mode)."""
    hiding = str(DATA / "maniac" / "training" / "HIDING_SECs" / "Hiding_01")
    pushing = str(DATA / "maniac" / "training" / "PUSHING_SECs" / "Pushing_01")
    noisy = str(REC / "noisy-hide.json")
    for name, args in (("raw", ["--no-denoise", hiding, noisy, "--label", "hiding"]),
                       ("clean", ["--denoise", hiding, noisy, "--label", "hiding"]),
                       ("push", ["--denoise", pushing, "--label", "pushing"])):
        res = runner.invoke(cli, ["learn", *args, "-o", str(tmp_path / f"{name}.json")])
        assert res.exit_code == 0, res.output
    raw, clean = sf.load(tmp_path / "raw.json"), sf.load(tmp_path / "clean.json")
    assert len(clean.nodes) < len(raw.nodes)
    assert sorted(r.relations for r in clean.informative().rows) == ["NNAA", "NNAA", "NTTN"]  # the Hide chain
    out = classify_json(runner, "--denoise", "--models", str(tmp_path / "clean.json"),
                        "--models", str(tmp_path / "push.json"), hiding, noisy, pushing)
    assert [o["match"]["label"] for o in out] == ["hiding", "hiding", "pushing"]
