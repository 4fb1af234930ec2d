"""Issue 22, second round: results journals (nesting, damaged Parquet, two runs at once), model files'
``meta``, and SEC stores (damage, kill -9 during a re-add, folders that are not stores)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sec_format.scale.batch import BatchError, Results

SEC = [sys.executable, "-m", "sec_format.cli"]
DATA = Path(__file__).parent / "data"
FUNDAMENTAL = DATA / "fundamental"


def run(*args: str, env: dict[str, str] | None = None, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SEC, *args], capture_output=True, text=True, env={**os.environ, **(env or {})},
                          stdin=subprocess.DEVNULL, timeout=timeout)


# ------------------------------------------------------------------ item 11: journals and Parquet results
def test_resume_skips_a_journal_line_nested_100000_deep(tmp_path: Path) -> None:
    results = tmp_path / "r.jsonl"
    (tmp_path / "r.jsonl.partial").write_text("[" * 100_000 + "\n")
    p = run("validate", str(FUNDAMENTAL), "--results", str(results), "--resume")
    assert p.returncode == 0, p.stderr
    assert "RecursionError" not in p.stderr and "internal" not in p.stderr
    lines = results.read_text().splitlines()
    assert len(lines) == len(list(FUNDAMENTAL.glob("*.json")))


def test_a_damaged_parquet_results_file_is_refused_naming_it(tmp_path: Path) -> None:
    pytest.importorskip("pyarrow")
    results = tmp_path / "r.parquet"
    assert run("validate", str(FUNDAMENTAL), "--results", str(results)).returncode == 0
    data = bytearray(results.read_bytes())
    data[4:12] = b"\xff" * 8  # the first page header
    results.write_bytes(bytes(data))
    p = run("validate", str(FUNDAMENTAL), "--results", str(results), "--resume")
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith(f"{results}: error: not a readable Parquet results file"), p.stderr
    assert results.read_bytes() == bytes(data)  # left as it was


def test_a_parquet_results_file_declaring_more_than_the_limit_is_refused_before_reading(tmp_path: Path) -> None:
    pytest.importorskip("pyarrow")
    results = tmp_path / "r.parquet"
    assert run("validate", str(FUNDAMENTAL), "--results", str(results)).returncode == 0
    p = run("validate", str(FUNDAMENTAL), "--results", str(results), "--resume", env={"SEC_MAX_BYTES": "500"})
    assert p.returncode == 2, p.stderr
    assert f"{results}: error: the results file declares" in p.stderr and "SEC_MAX_BYTES" in p.stderr


# ------------------------------------------------------------------ item 16: two runs, one --results
def test_a_second_run_on_the_same_results_is_refused_while_the_first_writes(tmp_path: Path) -> None:
    results = tmp_path / "r.jsonl"
    with Results(str(results)) as first:  # the first run, still writing
        first.write({"path": "x", "valid": True})
        p = run("validate", str(FUNDAMENTAL), "--results", str(results))
        assert p.returncode == 2, p.stderr
        assert f"{results}: error: another run is writing these results" in p.stderr
        with pytest.raises(BatchError, match="locked"):
            Results(str(results)).__enter__()
    assert results.read_text() == '{"path":"x","valid":true}\n'
    assert not (tmp_path / "r.jsonl.partial").exists()


def test_two_batches_at_once_on_one_results_file(tmp_path: Path) -> None:
    inputs = tmp_path / "in"
    inputs.mkdir()
    files = sorted(FUNDAMENTAL.glob("*.json"))
    for i in range(120):
        (inputs / f"{i:03d}-{files[i % len(files)].name}").write_bytes(files[i % len(files)].read_bytes())
    results = tmp_path / "r.jsonl"
    procs = [subprocess.Popen([*SEC, "validate", str(inputs), "--results", str(results)], stdout=subprocess.DEVNULL,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [(p.wait(timeout=300), p.stderr.read()) for p in procs]  # type: ignore[union-attr]
    ok = [o for o in outs if o[0] == 0]
    assert ok, outs
    for code, err in outs:
        assert code == 0 or (code == 2 and "another run is writing these results" in err), err
    assert len(results.read_text().splitlines()) == 120
    assert not (tmp_path / "r.jsonl.partial").exists()


# ------------------------------------------------------------------ stores
def _documents(tmp_path: Path, n: int) -> Path:
    """``n`` small SEC files (the fundamental chains, each under its own name: one graph each)."""
    folder = tmp_path / "docs"
    folder.mkdir()
    files = sorted(FUNDAMENTAL.glob("*.json"))
    for i in range(n):
        (folder / f"d{i:03d}.json").write_bytes(files[i % len(files)].read_bytes())
    return folder


_PER_GRAPH = "SELECT ?g (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } } GROUP BY ?g"


def _per_graph(store: Path) -> dict[str, int]:
    import pyoxigraph as ox

    st = ox.Store.read_only(str(store))
    return {sol["g"].value: int(sol["n"].value) for sol in st.query(_PER_GRAPH)}  # type: ignore[union-attr]


def test_kill_9_during_a_readd_leaves_every_document(tmp_path: Path) -> None:
    import signal
    import time

    docs = _documents(tmp_path, 200)
    store = tmp_path / "s.oxi"
    assert run("store", "add", str(store), str(docs)).returncode == 0
    before = _per_graph(store)
    assert len(before) == 200
    killed = 0
    for delay in (0.8, 1.2, 1.6, 2.0, 2.6):
        p = subprocess.Popen([*SEC, "store", "add", str(store), str(docs)], stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL)
        time.sleep(delay)
        if p.poll() is None:
            os.kill(p.pid, signal.SIGKILL)
            killed += 1
        p.wait()
        assert _per_graph(store) == before, f"killed after {delay} s"  # every document, each whole
    assert killed >= 2  # the kills did land mid-run
    check = run("store", "check", str(store), "--format", "json")
    assert check.returncode == 0, check.stderr
    assert json.loads(check.stdout)["graphs"] == 200


def test_store_add_refuses_a_folder_of_other_files(tmp_path: Path) -> None:
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "notes.txt").write_text("my own notes\n")
    p = run("store", "add", str(folder), str(FUNDAMENTAL / "break.json"))
    assert p.returncode == 2, p.stderr
    assert f"{folder}: not a SEC store: the folder holds other files (notes.txt)" in p.stderr
    assert sorted(os.listdir(folder)) == ["notes.txt"]  # nothing written among them


def test_store_add_creates_an_empty_folder_and_recognises_it(tmp_path: Path) -> None:
    from sec_format.scale.store import MARKER

    folder = tmp_path / "empty"
    folder.mkdir()
    assert run("store", "add", str(folder), str(FUNDAMENTAL / "break.json")).returncode == 0
    assert (folder / MARKER).is_file()
    p = run("store", "add", str(folder), str(FUNDAMENTAL / "break.json"))
    assert p.returncode == 0 and "1 replaced" in p.stderr
    # a store made before stores had a marker is recognised by its RocksDB files, and marked
    (folder / MARKER).unlink()
    assert run("store", "add", str(folder), str(FUNDAMENTAL / "hide.json")).returncode == 0
    assert (folder / MARKER).is_file()


@pytest.fixture(scope="module")
def small_store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A compacted store of 40 documents (its SST files hold data blocks, no write-ahead log left)."""
    import pyoxigraph as ox

    root = tmp_path_factory.mktemp("small")
    store = root / "s.oxi"
    assert run("store", "add", str(store), str(_documents(root, 40)), "--optimize").returncode == 0
    st = ox.Store(str(store))
    st.flush()
    del st
    return store


def _damaged_copy(store: Path, tmp_path: Path) -> Path:
    import shutil

    copy = tmp_path / "damaged.oxi"
    shutil.copytree(store, copy)
    return copy


def test_a_current_file_without_its_newline_is_a_damaged_store(small_store: Path, tmp_path: Path) -> None:
    copy = _damaged_copy(small_store, tmp_path)
    current = copy / "CURRENT"
    current.write_bytes(current.read_bytes().rstrip(b"\n"))
    for args in (["query", "--store", str(copy), "--name", "corpus-tools"], ["store", "info", str(copy)],
                 ["store", "add", str(copy), str(FUNDAMENTAL / "break.json")], ["store", "check", str(copy)]):
        p = run(*args)
        assert p.returncode == 2, (args, p.stderr)
        assert f"{copy}: the store is damaged or unreadable" in p.stderr and "internal" not in p.stderr, p.stderr


def test_store_check_finds_zeroed_bytes_in_the_data(small_store: Path, tmp_path: Path) -> None:
    assert run("store", "check", str(small_store)).returncode == 0
    copy = _damaged_copy(small_store, tmp_path)
    for sst in copy.glob("*.sst"):
        data = bytearray(sst.read_bytes())
        for k in range(1, 10):
            at = len(data) * k // 10
            data[at:at + 46] = bytes(46)
        sst.write_bytes(bytes(data))
    p = run("store", "check", str(copy))
    assert p.returncode == 2, p.stderr
    assert f"{copy}: the store is damaged or unreadable" in p.stderr and "Corruption" in p.stderr


def test_a_store_reader_runs_in_bounded_memory(small_store: Path) -> None:
    # the reader (a child process) may take SEC_STORE_MEMORY bytes; past that, exit 2 naming the store
    p = run("query", "--store", str(small_store), "--name", "corpus-tools", env={"SEC_STORE_MEMORY": "20000000"})
    assert p.returncode == 2, p.stderr
    assert f"{small_store}: the store is damaged or unreadable" in p.stderr and "SEC_STORE_MEMORY" in p.stderr
    assert run("query", "--store", str(small_store), "--name", "corpus-tools").returncode == 0


# ------------------------------------------------------------------ item 9: model files' meta
MODEL = DATA / "models" / "put-on-top-anchors.json"  # sec learn --anchors on 3 MuJoCo demonstrations
SCENE = DATA / "execution" / "scene-put-on-top.json"


def _model_with(tmp_path: Path, change: object) -> Path:
    doc = json.loads(MODEL.read_text())
    change(doc["meta"])  # type: ignore[operator]
    out = tmp_path / "model.json"
    out.write_text(json.dumps(doc))
    return out


def test_the_shipped_model_file_is_valid() -> None:
    p = run("validate", str(MODEL))
    assert p.returncode == 0, p.stderr


def test_a_null_anchor_mean_is_a_located_error(tmp_path: Path) -> None:
    model = _model_with(tmp_path, lambda m: m["spatial_anchors"]["events"][0]["positions"]["hand"].update(mean=None))
    where = f"{model}, $.meta.spatial_anchors.events[0].positions.hand.mean: error:"
    for args in (["anchors", str(model)], ["validate", str(model)]):
        p = run(*args)
        assert p.returncode == 1, p.stderr
        assert where in p.stderr and "[model-file]" in p.stderr and "internal" not in p.stderr, p.stderr


def test_a_background_role_naming_no_node_is_a_located_error(tmp_path: Path) -> None:
    model = _model_with(tmp_path, lambda m: m["spatial_anchors"]["roles"].update(background="nosuchnode"))
    p = run("plan", str(model), "--scene", str(SCENE), "-o", str(tmp_path / "plan.json"))
    assert p.returncode == 1, p.stderr
    assert (f"{model}, $.meta.spatial_anchors.roles.background: error: the background role names 'nosuchnode', "
            "which is no node of the model [model-file]") in p.stderr
    assert not (tmp_path / "plan.json").exists()


def test_a_learning_record_that_is_no_object_is_a_located_error(tmp_path: Path) -> None:
    doc = json.loads((DATA / "models" / "v0-put_on_top.json").read_text())  # a version-1 model file
    doc["meta"]["learning"] = [0]
    model = tmp_path / "v1.json"
    model.write_text(json.dumps(doc))
    p = run("classify", "--models", str(model), str(FUNDAMENTAL / "construct.json"))
    assert p.returncode == 1, p.stderr
    assert f"{model}, $.meta.learning: error: [0] is not of type 'object' [model-file]" in p.stderr


def test_the_model_schema_ships_with_the_package() -> None:
    from sec_format.core.schema import schema

    assert schema("model")["title"] == "model" and schema("model")["description"].startswith("The meta object of a learned model file")
