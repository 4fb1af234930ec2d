"""Batch work: inputs from globs, trees, manifests and URLs; the local pool and a real Dask LocalCluster
give the same records input by input; failing inputs, --resume, Parquet, an unreachable scheduler."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sec_format.scale import batch
from sec_format.scale.batch import BatchError, Item

from mcap_helpers import make_log_module

SEC = [sys.executable, "-m", "sec_format.cli"]


def run(*args: str, env: dict[str, str] | None = None, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SEC, *args], capture_output=True, text=True, env={**os.environ, **(env or {})},
                          cwd=cwd, stdin=subprocess.DEVNULL, timeout=300)


def records(text: str) -> list[dict]:
    return [json.loads(line) for line in text.splitlines() if line.strip()]


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Seven contact logs in a tree (varied seeds, flicker and length) and one truncated log."""
    make_log = make_log_module()
    root = tmp_path_factory.mktemp("logs")
    for i in range(7):
        folder = root / ("a" if i < 4 else "b")
        folder.mkdir(exist_ok=True)
        make_log.write_contact_log(folder / f"run{i}.mcap", frames=300 + 40 * i, seed=i, flicker=0.02 * (i % 3))
    data = (root / "a" / "run0.mcap").read_bytes()
    (root / "b" / "broken.mcap").write_bytes(data[: len(data) // 3])
    return root


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  silence_logs=40) as c:
        yield c.scheduler_address


# ------------------------------------------------------------------ inputs
def test_collect_from_tree_glob_and_manifests(logs: Path, tmp_path: Path) -> None:
    tree = batch.collect([str(logs)], suffixes=(".mcap",))
    assert [Path(it.path).relative_to(logs).as_posix() for it in tree] == [
        "a/run0.mcap", "a/run1.mcap", "a/run2.mcap", "a/run3.mcap", "b/broken.mcap", "b/run4.mcap", "b/run5.mcap",
        "b/run6.mcap"]
    assert [it.path for it in batch.collect([str(logs / "*" / "run[45].mcap")])] == [
        str(logs / "b" / "run4.mcap"), str(logs / "b" / "run5.mcap")]
    (tmp_path / "m.csv").write_text(f"path,label\n{logs}/a/run0.mcap,put on top\nrel.mcap,\n")
    assert batch.read_manifest(str(tmp_path / "m.csv")) == [
        Item(f"{logs}/a/run0.mcap", "put on top"), Item(str(tmp_path / "rel.mcap"), None)]
    (tmp_path / "m.jsonl").write_text('{"path": "x.json", "label": "stir"}\n\n"y.json"\n')
    assert batch.read_manifest(str(tmp_path / "m.jsonl")) == [Item(str(tmp_path / "x.json"), "stir"),
                                                                Item(str(tmp_path / "y.json"))]


@pytest.mark.parametrize("text, where", [
    ("file,label\na,b\n", "m.csv:1: the CSV header has no 'path' column"),
    ("path,label\na,b,c\n", "m.csv:2: 3 columns"),
])
def test_bad_manifest_names_file_and_line(tmp_path: Path, text: str, where: str) -> None:
    (tmp_path / "m.csv").write_text(text)
    with pytest.raises(BatchError, match=where):
        batch.read_manifest(str(tmp_path / "m.csv"))


def test_bad_jsonl_manifest_names_the_line(tmp_path: Path) -> None:
    (tmp_path / "m.jsonl").write_text('{"path": "a"}\n{"path": \n')
    with pytest.raises(BatchError, match=r"m.jsonl:2: not JSON"):
        batch.read_manifest(str(tmp_path / "m.jsonl"))
    assert run("validate", "--manifest", str(tmp_path / "m.jsonl")).returncode == 2


def test_glob_matching_nothing_is_an_error(tmp_path: Path) -> None:
    r = run("validate", str(tmp_path / "*.json"))
    assert r.returncode == 2 and "matches nothing" in r.stderr and "Traceback" not in r.stderr


# ------------------------------------------------------------------ map
def _square(x: int, offset: int = 0) -> int:
    if x == 3:
        raise ValueError("three is refused")
    return x * x + offset


def test_map_in_order_with_failures_local_pool() -> None:
    here = list(batch.map(_square, range(20), shared={"offset": 1}))
    pool = list(batch.map(_square, range(20), workers=2, chunk_size=3, shared={"offset": 1}))
    assert [(o.index, o.value, o.error) for o in here] == [(o.index, o.value, o.error) for o in pool]
    assert [o.index for o in pool] == list(range(20))
    assert pool[3].error == "ValueError: three is refused" and pool[3].path == "3"
    assert pool[4].value == 17


def test_map_on_dask_matches_local(cluster: str) -> None:
    local = list(batch.map(_square, range(30), workers=2, shared={"offset": 2}))
    dask = list(batch.map(_square, range(30), scheduler="dask", address=cluster, chunk_size=4, shared={"offset": 2}))
    assert [(o.index, o.value, o.error) for o in dask] == [(o.index, o.value, o.error) for o in local]


def test_memory_and_file_urls() -> None:
    fsspec = pytest.importorskip("fsspec")
    text = (Path(__file__).parent / "data" / "text").glob("*.sec")
    first = sorted(text)[0]
    with fsspec.open("memory://sec-test/one.sec", "wb") as fh:
        fh.write(first.read_bytes())
    from sec_format.commands._batch import validate_one

    items = batch.collect(["memory://sec-test/*.sec", f"file://{first}"])
    assert items[0].path.startswith("memory://") and items[0].path.endswith("/sec-test/one.sec")
    assert items[1].path == f"file://{first}"
    out = list(batch.map(validate_one, items))
    assert [o.value["path"] for o in out] == [it.path for it in items]
    assert out[0].value["valid"] == out[1].value["valid"]
    missing = list(batch.map(validate_one, [Item("memory://sec-test/none.sec")]))
    assert missing[0].error and "none.sec" in missing[0].error


# ------------------------------------------------------------------ the commands, local against Dask
def _strip(recs: list[dict], root: Path) -> list[dict]:
    """Records without the output folder (it differs between the two runs)."""
    return [json.loads(json.dumps(r).replace(str(root), "OUT")) for r in recs]


def test_extract_classify_validate_dask_equals_local(logs: Path, tmp_path: Path, cluster: str) -> None:
    outs = {}
    for name, extra in (("local", ["--workers", "2"]), ("dask", ["--scheduler", "dask", "--address", cluster])):
        out = tmp_path / name
        r = run("extract", str(logs), "--output-dir", str(out), "--chunk-size", "2", "--format", "jsonl", *extra)
        assert r.returncode == 2, r.stderr  # the broken log
        assert "broken.mcap" in r.stderr and "truncated" in r.stderr and "8 inputs, 7 done, 1 failed" in r.stderr
        recs = records(r.stdout)
        assert len(recs) == 8 and "error" in recs[4] and recs[4]["path"].endswith("broken.mcap")
        c = run("classify", str(out), "--no-prototypes", "--format", "jsonl", *extra)
        v = run("validate", str(out), "--results", str(tmp_path / f"{name}.jsonl"), *extra)
        assert c.returncode == 0 and v.returncode == 0, c.stderr + v.stderr
        outs[name] = (_strip(recs, out), _strip(records(c.stdout), out),
                      _strip(records((tmp_path / f"{name}.jsonl").read_text()), out), out)
    local, dask = outs["local"], outs["dask"]
    assert local[0] == dask[0]  # extraction records, input by input
    for a, b in zip(sorted(local[3].rglob("*.json")), sorted(dask[3].rglob("*.json"))):
        assert a.relative_to(local[3]) == b.relative_to(dask[3]) and a.read_bytes() == b.read_bytes()
    assert local[1] == dask[1] and local[2] == dask[2]  # classification and validation records
    assert [r["goal_category"] for r in local[1]] == ["Construct"] * 7
    assert [r["valid"] for r in local[2]] == [True] * 7
    # and the batch records carry the fields of --format json
    single = json.loads(run("classify", str(next(local[3].rglob("run0.json"))), "--no-prototypes", "--format", "json").stdout)[0]
    assert set(single) == set(local[1][0])


def test_classify_records_match_format_json(tmp_path: Path, data_dir: Path) -> None:
    files = sorted(str(p) for p in (data_dir / "recognition").glob("*.json") if not p.name.startswith("bad"))[:4]
    assert files
    plain = json.loads(run("classify", *files, "--format", "json").stdout)
    batched = records(run("classify", *files, "--workers", "2", "--scheduler", "local").stdout)
    assert batched == plain


def test_matrix_batch_equals_matrix(data_dir: Path) -> None:
    files = sorted(str(p) for p in (data_dir / "recognition").glob("*.json") if not p.name.startswith("bad"))[:5]
    plain = json.loads(run("matrix", *files, "--format", "json").stdout)
    batched = records(run("matrix", *files, "--scheduler", "local", "--workers", "2").stdout)
    assert [r["path"] for r in batched] == plain["files"]
    assert [r["similarities"] for r in batched] == plain["matrix"]


def test_matrix_batch_csv_equals_matrix_csv(data_dir: Path, tmp_path: Path) -> None:
    files = sorted(str(p) for p in (data_dir / "recognition").glob("*.json") if not p.name.startswith("bad"))[:4]
    run("matrix", *files, "--csv", str(tmp_path / "plain.csv"))
    r = run("matrix", *files, "--csv", str(tmp_path / "batch.csv"), "--scheduler", "local", "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "batch.csv").read_text() == (tmp_path / "plain.csv").read_text()


def test_convert_batch_and_parquet(logs: Path, tmp_path: Path) -> None:
    pq = pytest.importorskip("pyarrow.parquet")
    secs = tmp_path / "secs"
    run("extract", str(logs / "a"), "--output-dir", str(secs))
    r = run("convert", str(secs / "*.json"), "--output-dir", str(tmp_path / "ttl"), "--to", "turtle",
            "--results", str(tmp_path / "c.parquet"))
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in (tmp_path / "ttl").iterdir()) == [f"run{i}.ttl" for i in range(4)]
    table = pq.read_table(tmp_path / "c.parquet").to_pylist()
    assert [Path(t["output"]).name for t in table] == [f"run{i}.ttl" for i in range(4)]
    assert run("convert", str(secs / "run0.json"), str(secs / "run1.json"), str(secs / "x.json")).returncode == 64
    # nested fields survive Parquet: the same records as JSON Lines
    run("validate", str(secs), "--results", str(tmp_path / "v.parquet"))
    run("validate", str(secs), "--results", str(tmp_path / "v.jsonl"))
    assert batch._read_records(str(tmp_path / "v.parquet")) == records((tmp_path / "v.jsonl").read_text())


# ------------------------------------------------------------------ resume and failures
def test_resume_skips_complete_outputs(logs: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    first = run("extract", str(logs), "--output-dir", str(out), "--results", str(tmp_path / "r.jsonl"))
    assert first.returncode == 2
    (out / "a" / "run2.json").unlink()
    stamp = {p: p.stat().st_mtime_ns for p in out.rglob("*.json")}
    again = run("extract", str(logs), "--output-dir", str(out), "--results", str(tmp_path / "r.jsonl"), "--resume")
    assert "8 inputs, 1 done, 1 failed, 6 skipped (complete)" in again.stderr, again.stderr
    assert (out / "a" / "run2.json").exists()
    assert all(p.stat().st_mtime_ns == t for p, t in stamp.items())
    recs = records((tmp_path / "r.jsonl").read_text())
    assert [Path(r["path"]).name for r in recs] == ["run0.mcap", "run1.mcap", "run2.mcap", "run3.mcap", "broken.mcap",
                                                    "run4.mcap", "run5.mcap", "run6.mcap"]
    assert "error" in recs[4] and recs[2]["key_events"] == recs[1]["key_events"]


def test_resume_after_a_crash_keeps_the_journal(logs: Path, tmp_path: Path) -> None:
    out = tmp_path / "secs"
    run("extract", str(logs / "a"), "--output-dir", str(out))
    results = tmp_path / "v.jsonl"
    full = run("validate", str(out), "--results", str(results))
    assert full.returncode == 0
    lines = results.read_text().splitlines(keepends=True)
    results.unlink()
    # what a run killed after two records leaves behind: the journal, its last line torn
    Path(f"{results}.partial").write_text("".join(lines[:2]) + lines[2][:25])
    again = run("validate", str(out), "--results", str(results), "--resume")
    assert "4 inputs, 2 done, 2 skipped (complete)" in again.stderr, again.stderr
    assert results.read_text() == "".join(lines)
    assert not Path(f"{results}.partial").exists()


def test_unreachable_scheduler_exits_2_and_loses_nothing(logs: Path, tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.json").write_text("{}")
    (tmp_path / "r.jsonl").write_text('{"path": "old"}\n')
    r = run("extract", str(logs / "a"), "--output-dir", str(out), "--results", str(tmp_path / "r.jsonl"),
            "--scheduler", "dask", "--address", "tcp://127.0.0.1:9", env={"SEC_DASK_TIMEOUT": "2"})
    assert r.returncode == 2
    assert "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in r.stderr and "Traceback" not in r.stderr
    assert [p.name for p in out.iterdir()] == ["keep.json"]
    assert (tmp_path / "r.jsonl").read_text() == '{"path": "old"}\n'
    assert not Path(f"{tmp_path / 'r.jsonl'}.partial").exists()
    r = run("validate", str(logs), "--scheduler", "dask")
    assert r.returncode == 2 and "needs the scheduler's --address" in r.stderr


def test_single_input_commands_still_work(logs: Path, tmp_path: Path) -> None:
    r = run("extract", str(logs / "a" / "run0.mcap"), "-o", str(tmp_path / "one.json"))
    assert r.returncode == 0 and (tmp_path / "one.json").exists()
    r = run("extract", str(logs / "a" / "run0.mcap"), str(logs / "a" / "run1.mcap"), "-o", str(tmp_path / "x.json"))
    assert r.returncode == 64 and "--output-dir" in r.stderr
    r = run("validate")
    assert r.returncode == 64 and "no inputs" in r.stderr


# ------------------------------------------------------------------ sec evaluate on a scheduler
def test_evaluate_folds_on_dask_equal_local(data_dir: Path, tmp_path: Path, cluster: str) -> None:
    """The folds of ``sec evaluate`` on a Dask cluster give the report of this machine's pool, field by field."""
    import sec_format as sf
    from sec_format.converters.maniac import read_maniac_dataset

    small = data_dir / "maniac" / "small"
    items = [(str(p), lab, s) for lab, p, s in read_maniac_dataset(small)]
    reports = [sf.evaluate(items, folds=3, repeats=2, **kw).to_dict()
               for kw in ({"workers": 1}, {"workers": 2}, {"scheduler": "dask", "address": cluster})]
    for r in reports:
        r.pop("seconds")
    assert reports[0] == reports[1] == reports[2]
    assert sum(map(sum, reports[2]["methods"]["learned"]["confusion"])) == 18  # 9 items, every one twice

    docs = []
    for name, extra in (("local", ["--workers", "2"]), ("dask", ["--scheduler", "dask", "--address", cluster])):
        r = run("evaluate", str(small), "--folds", "3", "--repeats", "2", "-o", str(tmp_path / name),
                "--format", "json", *extra)
        assert r.returncode == 0, r.stderr
        doc = json.loads(r.stdout)
        doc.pop("seconds")
        doc["files_written"] = [Path(f).name for f in doc["files_written"]]
        docs.append(doc)
    assert docs[0] == docs[1]
    assert {k: v for k, v in docs[0].items() if k != "files_written"} == reports[0]

    r = run("evaluate", str(small), "--folds", "3", "-o", str(tmp_path / "x"), "--scheduler", "dask", "--address",
            "tcp://127.0.0.1:9",
            env={"SEC_DASK_TIMEOUT": "2"})
    assert r.returncode == 2 and "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "x").exists()
    r = run("evaluate", str(small), "--folds", "3", "-o", str(tmp_path / "x"), "--scheduler", "dask")
    assert r.returncode == 2 and "needs the scheduler's --address" in r.stderr


def test_tapered_chunks_cover_every_item_once_in_order() -> None:
    """Automatic chunks shrink towards the end (the workers finish together); a given size is kept."""
    items = list(range(2000))
    chunks = list(batch._chunks(items, batch._auto_chunk(items, 2, "local"), 2))
    assert [i for c in chunks for i, _ in c] == items and [x for c in chunks for _, x in c] == items
    sizes = [len(c) for c in chunks]
    assert sizes[0] == 125 and sizes == sorted(sizes, reverse=True) and sizes[-1] < 10
    assert all(len(c) == 7 for c in list(batch._chunks(items, 7))[:-1])
    streamed = list(batch._chunks(iter(items), 125, 2))  # not a sequence: no length, no taper
    assert {len(c) for c in streamed} == {125}


def test_the_chunk_size_default_is_the_one_the_help_and_the_docs_give() -> None:
    """--chunk-size's help said about 16 tasks per worker while the code made 8 (docs/scale.md's figure)."""
    from click.testing import CliRunner

    from sec_format.cli import cli

    items = list(range(1600))
    assert batch._auto_chunk(items, 2, "local") == 1600 // (2 * batch.TASKS_PER_WORKER)
    assert batch._auto_chunk(list(range(10**6)), 2, "local") == batch.MAX_AUTO_CHUNK
    said = f"about {batch.TASKS_PER_WORKER} tasks per worker, at most {batch.MAX_AUTO_CHUNK}"
    helps = CliRunner().invoke(cli, ["validate", "--help"], terminal_width=200).output
    assert said in " ".join(helps.split())
    scale = (Path(__file__).parent.parent / "docs" / "scale.md").read_text(encoding="utf-8")
    assert said in " ".join(scale.split())
