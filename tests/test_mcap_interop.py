"""Our MCAP files read in an independent implementation: the TypeScript ``@mcap/core`` run by node.

The npm packages (``@mcap/core``, ``fzstd`` for zstd chunks) are installed
once into ``$SEC_INTEROP_DIR`` (default ``~/.cache/sec/mcap-interop``); the
test skips cleanly when node or npm is missing or the install fails (e.g.
offline). Set ``SEC_NO_NPM=1`` to forbid installing.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from mcap_helpers import make_log_module
from sec_format import loads
from sec_format.converters.mcap import write_mcap

HERE = Path(__file__).parent
SCRIPT = HERE / "interop" / "read_mcap.mjs"
PACKAGES = ("@mcap/core@2", "fzstd@0.1")


@pytest.fixture(scope="module")
def node_modules() -> Path:
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    home = Path(os.environ.get("SEC_INTEROP_DIR", Path.home() / ".cache" / "sec" / "mcap-interop"))
    modules = home / "node_modules"
    if not (modules / "@mcap" / "core").is_dir() or not (modules / "fzstd").is_dir():
        npm = shutil.which("npm")
        if npm is None or os.environ.get("SEC_NO_NPM"):
            pytest.skip("@mcap/core is not installed and npm is unavailable or disabled")
        home.mkdir(parents=True, exist_ok=True)
        try:
            out = subprocess.run([npm, "install", "--no-audit", "--no-fund", "--silent", "--prefix", str(home),
                                  *PACKAGES], capture_output=True, text=True, timeout=300)
        except (OSError, subprocess.TimeoutExpired) as exc:
            pytest.skip(f"npm install failed: {exc}")
        if out.returncode != 0 or not (modules / "@mcap" / "core").is_dir():
            pytest.skip(f"npm install failed: {out.stderr.strip()[-300:]}")
    return modules


def ts_read(path: Path, modules: Path) -> dict:
    out = subprocess.run(["node", str(SCRIPT), str(path)], capture_output=True, text=True, timeout=120,
                         env={**os.environ, "SEC_INTEROP_MODULES": str(modules)})
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def test_sec_log_reads_in_typescript(node_modules: Path, tmp_path: Path) -> None:
    sec = loads((HERE / "data" / "mcap" / "stir.json").read_text())
    path = tmp_path / "stir.mcap"
    write_mcap(sec, path)
    got = ts_read(path, node_modules)
    chans = {c["topic"]: c for c in got["channels"]}
    assert set(chans) == {"/sec/key_events", "/sec/annotations", "/sec/poses/hand", "/sec/tf"}
    assert {(c["schemaName"], c["schemaEncoding"], c["messageEncoding"]) for c in chans.values()} == {
        ("sec.KeyEvent", "jsonschema", "json"), ("sec.Annotation", "jsonschema", "json"),
        ("foxglove.PoseInFrame", "jsonschema", "json"), ("foxglove.FrameTransforms", "jsonschema", "json")}
    assert chans["/sec/poses/hand"]["schema"]["title"] == "foxglove.PoseInFrame"
    assert got["messages"]["/sec/key_events"]["count"] == 3
    assert got["messages"]["/sec/key_events"]["logTimes"] == ["0", "1250000000", "4800000000"]
    assert got["messages"]["/sec/poses/hand"]["first"]["frame_id"] == "cup"
    assert {m["name"] for m in got["metadata"]} == {"sec.header", "sec.roles"}
    (att,) = got["attachments"]
    assert att["name"] == "sec.json" and att["mediaType"] == "application/json"
    assert loads(att["text"]) == sec  # the TypeScript reader's bytes restore the identical SEC
    assert got["streamDone"] and got["records"]["Message"] == 6  # the CRC-checking stream pass too


def test_raw_logs_read_in_typescript(node_modules: Path, tmp_path: Path) -> None:
    ml = make_log_module()
    contacts, poses = tmp_path / "c.mcap", tmp_path / "p.mcap"
    ml.write_contact_log(contacts, frames=2000, chunk_size=8192)
    ml.write_pose_log(poses, frames=200)
    got = ts_read(contacts, node_modules)
    assert got["channels"][0]["schemaName"] == "sec.ContactFrame"
    assert got["messages"]["/contacts"]["count"] == 2000 and got["records"]["Message"] == 2000
    assert set(got["messages"]["/contacts"]["first"]) == {"timestamp", "present", "touching"}
    assert int(got["statistics"]["chunkCount"]) > 1
    got = ts_read(poses, node_modules)
    assert got["channels"][0]["schemaName"] == "foxglove.FrameTransform"
    assert got["messages"]["/tf"]["count"] == 800
    first = got["messages"]["/tf"]["first"]
    assert set(first) == {"timestamp", "parent_frame_id", "child_frame_id", "translation", "rotation"}
    assert {m["name"] for m in got["metadata"]} == {"sec.roles", "sec.geometry"}
