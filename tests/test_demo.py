"""``sec demo``: the main job, end to end, in a fresh directory."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import sec_format as sf
from sec_format.ontology import access as ontology


def test_demo_in_a_fresh_directory(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "sec_format.cli", "demo"], capture_output=True, text=True,
                         timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert "Traceback" not in out.stderr
    folder = tmp_path / "sec-demo"
    written = {p.stem for p in folder.glob("*.json")}
    assert len(written) == len(ontology.prototypes())
    assert {"construct", "take-down", "construct-with-background", "push-together"} <= written
    for p in folder.glob("*.json"):
        sec = sf.load(p)
        sf.validate(json.loads(p.read_text()))
        # the compact table shows each file with its claim and the classifier's verdict
        line = next(x for x in out.stdout.splitlines() if x.startswith(p.name + " "))
        assert f" {sec.manipulation} " in line
    assert (folder / "instantiations-matrix.png").read_bytes()[:4] == b"\x89PNG"
    assert (folder / "construct-with-background.png").read_bytes()[:4] == b"\x89PNG"
    assert "20 valid and classified as claimed" in out.stdout
    for goal in ("Rearrange", "Destroy", "Break", "TakeDown", "Hide", "Construct"):
        assert f"  {goal}" in out.stdout and "inside" in out.stdout


def test_demo_without_pictures(tmp_path: Path) -> None:
    out = subprocess.run([sys.executable, "-m", "sec_format.cli", "demo", "--no-pictures", str(tmp_path / "d")],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert not list((tmp_path / "d").glob("*.png"))
