"""Batch outputs stay under ``--output-dir``, whatever the inputs' spelling (URL, ``..``, symlink, absolute)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

SEC = [sys.executable, "-m", "sec_format.cli"]


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SEC, *args], capture_output=True, text=True, cwd=cwd, stdin=subprocess.DEVNULL,
                          timeout=300)


def written(root: Path) -> set[str]:
    """Every file below ``root`` (relative), to compare before and after a batch."""
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}


@pytest.fixture()
def tree(tmp_path: Path, data_dir: Path) -> Path:
    """``src/PWNED.json`` and ``a/ok.json``: real documents, the first the target of the ``..``."""
    for sub, name in (("src", "PWNED.json"), ("a", "ok.json")):
        (tmp_path / sub).mkdir()
        shutil.copy(data_dir / "fundamental" / "construct.json", tmp_path / sub / name)
    return tmp_path


@pytest.mark.parametrize("spelling", [
    "file://{root}/a/../src/PWNED.json",                         # the case: out/../src/PWNED.ttl
    "file://{root}/a/" + "../" * 30 + "{rel}/src/PWNED.json",    # ..s past the root: out/../../.. went to /
    "file://{root}/a/./../a/../../{name}/src/PWNED.json",
])
def test_convert_outputs_stay_in_the_output_folder(tree: Path, spelling: str) -> None:
    source = spelling.format(root=tree, rel=str(tree).lstrip("/"), name=tree.name)
    (tree / "m.csv").write_text(f"path\n{source}\n{tree}/a/ok.json\n", encoding="utf-8")
    before = written(tree)
    r = run("convert", "--to", "turtle", "--output-dir", "out", "--manifest", "m.csv", cwd=tree)
    assert r.returncode == 0, r.stderr
    new = written(tree) - before
    assert new and all(p.startswith("out" + os.sep) for p in new), new
    assert len(new) == 2 and not (tree / "src" / "PWNED.ttl").exists()


def test_extract_outputs_stay_in_the_output_folder(tmp_path: Path, data_dir: Path) -> None:
    for sub in ("logs", "other"):
        (tmp_path / sub).mkdir()
    shutil.copy(data_dir / "mcap" / "contacts.mcap", tmp_path / "other" / "PWNED.mcap")
    shutil.copy(data_dir / "mcap" / "contacts.mcap", tmp_path / "logs" / "contacts.mcap")
    (tmp_path / "m.csv").write_text(f"path\nfile://{tmp_path}/logs/../other/PWNED.mcap\n"
                                    f"{tmp_path}/logs/contacts.mcap\n", encoding="utf-8")
    before = written(tmp_path)
    r = run("extract", "--manifest", "m.csv", "--output-dir", "secs", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    new = written(tmp_path) - before
    assert len(new) == 2 and all(p.startswith("secs" + os.sep) for p in new), new


def test_a_symlink_in_the_output_folder_is_not_followed_out(tree: Path) -> None:
    out = tree / "out"
    out.mkdir()
    (out / "src").symlink_to(tree / "src")  # out/src/PWNED.ttl would land in src/
    r = run("convert", "--to", "turtle", "--output-dir", "out", str(tree / "src" / "PWNED.json"),
            str(tree / "a" / "ok.json"), cwd=tree)
    assert r.returncode == 2, r.stderr
    assert "outside the output folder" in r.stderr and "PWNED.json" in r.stderr and "Traceback" not in r.stderr
    assert not (tree / "src" / "PWNED.ttl").exists()


def test_output_paths_api() -> None:
    from sec_format.scale.batch import Item, output_paths

    items = [Item("file:///x/../../y/a.json"), Item("/x/b.json"), Item("s3://bucket/../../c.json")]
    outs = [it.output for it in output_paths(items, "out", ".ttl")]
    assert all(o is not None and ".." not in Path(o).parts and o.startswith("out" + os.sep) for o in outs), outs
