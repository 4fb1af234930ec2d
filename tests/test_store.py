"""Corpora in a SPARQL store: sec store add/info, sec query --store/--endpoint, against a real Fuseki."""

from __future__ import annotations

import csv
import importlib.util
import io
import json
import re
import subprocess
import sys
from pathlib import Path

import pyoxigraph as ox
import pytest

from sec_format.ontology import access as O
from sec_format.scale import store as S

ROOT = Path(__file__).resolve().parent.parent
SEC = [sys.executable, "-m", "sec_format.cli"]


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*SEC, *args], capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=600)


def rows_of(r: subprocess.CompletedProcess[str]) -> list[dict[str, str]]:
    assert r.returncode == 0, r.stderr
    return list(csv.DictReader(io.StringIO(r.stdout)))


@pytest.fixture(scope="module")
def recordings(maniac_dir: Path) -> list[Path]:
    """Three recordings each of put-on-top, stirring and chopping."""
    return [maniac_dir / cat / f"{stem}_0{i}" for cat, stem in (
        ("PUT_ON_TOP_SECs", "Put_on_Top"), ("STIRRING_SECs", "Stirring"), ("CHOPPING_SECs", "Chopping"))
        for i in (1, 2, 3)]


@pytest.fixture(scope="module")
def corpus(recordings: list[Path], tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("store") / "corpus.oxi"
    r = run("store", "add", str(path), *map(str, recordings), "--workers", "2")
    assert r.returncode == 0, r.stderr
    assert "added 9 documents" in r.stderr
    return path


def test_info_counts_documents_and_ontology(corpus: Path) -> None:
    data = json.loads(run("store", "info", str(corpus), "--format", "json").stdout)
    assert data["documents"] == 9 and data["graphs"] == 9 and data["ontology_version"] == O.VERSION
    assert data["ontology_triples"] == len(O.store())
    assert data["triples"] > 9 * 1000 + data["ontology_triples"]


def test_corpus_queries_answer_from_the_data(corpus: Path, recordings: list[Path]) -> None:
    goals = rows_of(run("query", "--store", str(corpus), "--name", "corpus-goal-categories", "--format", "csv"))
    # put on top -> construct, stir -> rearrange, chop -> destroy: three recordings each
    assert sorted((r["goal_category"], r["recordings"]) for r in goals) == [
        ("construct", "3"), ("destroy", "3"), ("rearrange", "3")]
    insts = rows_of(run("query", "--store", str(corpus), "--name", "corpus-instantiations", "--format", "csv"))
    assert sorted(r["instantiation"] for r in insts) == ["chop", "put on top", "stir"]
    tools = rows_of(run("query", "--store", str(corpus), "--name", "corpus-tools", "--format", "csv"))
    stirring = [r for r in tools if r["recording"].startswith("Stirring") and r["tool"] == "spoon"]
    assert {r["recording"] for r in stirring} == {"Stirring_01", "Stirring_02", "Stirring_03"}
    # the spoons of Stirring_01 are its nodes 8 and 10 (GraphML labels "Spoon")
    assert {r["node"] for r in stirring if r["recording"] == "Stirring_01"} == {"8", "10"}
    assert any(r["touched"] == "true" for r in stirring)
    poses = rows_of(run("query", "--store", str(corpus), "--name", "corpus-pose-at-release", "--format", "csv"))
    assert poses and {r["recording"] for r in poses} <= {"Put_on_Top_01", "Put_on_Top_02", "Put_on_Top_03"}
    assert all(r["manipulation"] == "put on top" for r in poses)


def test_releases_agree_with_the_model(corpus: Path, recordings: list[Path]) -> None:
    """corpus-pose-at-release finds exactly the hand-object T -> N changes of the SECs themselves."""
    from sec_format.converters.registry import read

    expected = set()
    for path in recordings[:3]:
        sec = read(path)
        hands = {n.id for n in sec.nodes if n.role == "hand"}
        for r in sec.rows:
            a, b = r.pair
            if (a in hands) != (b in hands) or (a in hands and b in hands):
                for k in range(1, sec.n_events):
                    if r.relations[k - 1] == "T" and r.relations[k] == "N":
                        for obj in (x for x in (a, b) if x not in hands or (a in hands and b in hands)):
                            expected.add((sec.id, obj, k))
    found = {(r["recording"], r["released"], int(r["release_event"])) for r in S.query_store(
        str(corpus), O.named_query("corpus-pose-at-release"), labels=True)}
    assert found == expected


def test_graphs_are_distinct_per_source_and_readding_replaces(tmp_path: Path, recordings: list[Path]) -> None:
    doc = tmp_path / "a" / "x.json"
    doc.parent.mkdir()
    run("convert", str(recordings[0]), str(doc))
    (tmp_path / "b").mkdir()
    copy = tmp_path / "b" / "x.json"
    copy.write_bytes(doc.read_bytes())  # the same document (same id) from another path
    store = str(tmp_path / "s.oxi")
    assert run("store", "add", store, str(doc), str(copy)).returncode == 0
    st = ox.Store.read_only(store)
    graphs = sorted(g.value for g in st.named_graphs())
    assert graphs == sorted([S.graph_iri(str(doc)), S.graph_iri(str(copy))]) and graphs[0] != graphs[1]
    subjects = [{q.subject for q in st.quads_for_pattern(None, None, None, ox.NamedNode(g))} for g in graphs]
    assert not (subjects[0] & subjects[1])  # no node shared between the two documents
    before = len(st)
    del st
    r = run("store", "add", store, str(doc))
    assert r.returncode == 0 and "(1 replaced)" in r.stderr
    assert len(ox.Store.read_only(store)) == before


def test_optimize_keeps_the_answers(tmp_path: Path, recordings: list[Path], corpus: Path) -> None:
    store = str(tmp_path / "opt.oxi")
    r = run("store", "add", store, *map(str, recordings), "--optimize")
    assert r.returncode == 0 and "added 9 documents" in r.stderr, r.stderr
    for name in S.named_corpus_queries():
        assert S.query_store(store, O.named_query(name)) == S.query_store(str(corpus), O.named_query(name)), name
    r = run("store", "add", "--endpoint", "http://127.0.0.1:9/ds", str(recordings[0]), "--optimize")
    assert r.returncode == 64


def test_concurrent_bulk_loads_give_the_same_store(tmp_path: Path, recordings: list[Path],
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    items = [S.Item(str(p)) for p in recordings]
    monkeypatch.setattr(S, "BLOCK_TRIPLES", 3000)  # a block per document or two: many loads at once
    stores = {}
    for threads in (1, 3):
        path = str(tmp_path / f"t{threads}.oxi")
        report = S.add(path, items, load_threads=threads)
        assert report.documents == 9 and not report.failed and 0 < report.load_seconds <= report.seconds
        st = ox.Store.read_only(path)
        stores[threads] = {str(q) for q in st if not isinstance(q.graph_name, ox.DefaultGraph)}  # the documents
        assert len(stores[threads]) == report.triples
    assert stores[1] == stores[3]


def test_load_threads_from_the_cli(tmp_path: Path, recordings: list[Path]) -> None:
    store = tmp_path / "t.oxi"
    r = run("store", "add", str(store), *map(str, recordings[:3]), "--load-threads", "3")
    assert r.returncode == 0 and "added 3 documents" in r.stderr, r.stderr
    bad = run("store", "add", str(tmp_path / "n.oxi"), str(recordings[0]), "--load-threads", "0")
    assert bad.returncode == 64 and "--load-threads" in bad.stderr and "Traceback" not in bad.stderr
    assert not (tmp_path / "n.oxi").exists()  # refused before anything is created


def test_a_failing_bulk_load_is_raised(tmp_path: Path) -> None:
    st = ox.Store(str(tmp_path / "s.oxi"))
    loader = S._Loader(st, 2)
    loader.submit(b'<http://a/s> <http://a/p> "o" <http://a/g> .\n')
    loader.submit(b"<http://a/s> <http://a/p> not n-quads .\n")
    with pytest.raises(SyntaxError):
        loader.close()
    assert loader.pool._shutdown  # the threads are stopped even so


def test_failing_input_is_reported_and_the_rest_loaded(tmp_path: Path, recordings: list[Path]) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "sec", "version": "1.0", "nodes": [')
    store = str(tmp_path / "s.oxi")
    r = run("store", "add", store, str(recordings[0]), str(bad), str(recordings[1]))
    assert r.returncode == 2 and "bad.json" in r.stderr and "Traceback" not in r.stderr
    assert "added 2 documents" in r.stderr and "1 failed" in r.stderr
    assert json.loads(run("store", "info", store, "--format", "json").stdout)["documents"] == 2


def test_query_file_and_python_api(corpus: Path, tmp_path: Path) -> None:
    rq = tmp_path / "chains.rq"
    rq.write_text("SELECT (COUNT(DISTINCT ?c) AS ?n) WHERE { GRAPH ?g { ?c a sec:EventChain } }\n")
    assert rows_of(run("query", "--store", str(corpus), str(rq), "--format", "csv")) == [{"n": "9"}]
    # ontology and data together: the ontology's own named queries still answer from the default graph
    assert S.query_store(str(corpus), O.named_query("instantiations")) == O.query(O.named_query("instantiations"))


def test_bad_store_and_endpoints_exit_2(tmp_path: Path) -> None:
    r = run("query", "--store", str(tmp_path / "none.oxi"), "--name", "corpus-tools")
    assert r.returncode == 2 and "no such store" in r.stderr
    r = run("query", "--endpoint", "http://127.0.0.1:9/ds", "--name", "corpus-tools")
    assert r.returncode == 2 and "cannot reach the SPARQL endpoint http://127.0.0.1:9/ds" in r.stderr
    assert "Traceback" not in r.stderr
    r = run("query", "--endpoint", "file:///etc/passwd", "--name", "corpus-tools")
    assert r.returncode == 2 and "http:// or https://" in r.stderr
    doc = tmp_path / "keep.json"
    doc.write_text("{}")
    r = run("store", "add", "--endpoint", "http://127.0.0.1:9/ds", str(doc))
    assert r.returncode == 2 and "cannot reach the SPARQL endpoint" in r.stderr and doc.read_text() == "{}"
    r = run("query", "--store", str(tmp_path), "--name", "corpus-tools", "--data", str(doc))
    assert r.returncode == 2


def _as_if_loaded_with(store: str, version: str) -> None:
    """Make ``store`` look like one loaded by an earlier sec: its ontology header says ``version``."""
    st = ox.Store(store)
    owl = "http://www.w3.org/2002/07/owl#"
    st.update(f"""DELETE {{ <{O.ONTOLOGY_IRI}> <{owl}versionIRI> ?i ; <{owl}versionInfo> ?v }}
                  INSERT {{ <{O.ONTOLOGY_IRI}> <{owl}versionIRI> <{O.ONTOLOGY_IRI}/{version}> ; <{owl}versionInfo> "{version}" }}
                  WHERE {{ <{O.ONTOLOGY_IRI}> <{owl}versionIRI> ?i ; <{owl}versionInfo> ?v }}""")
    del st


def test_store_with_older_summaries_is_told_to_be_added_again(tmp_path: Path, recordings: list[Path]) -> None:
    """Summaries follow the ontology version: documents loaded with 1.1.0 lack the 1.2.0 terms the queries read."""
    store = str(tmp_path / "old.oxi")
    assert run("store", "add", store, str(recordings[0])).returncode == 0
    _as_if_loaded_with(store, "1.1.0")
    info = json.loads(run("store", "info", store, "--format", "json").stdout)
    assert info["ontology_version"] == "1.1.0" and info["summaries_current"] is False
    for r in (run("query", "--store", store, "--name", "corpus-tools"), run("store", "add", store, str(recordings[1]))):
        assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
        assert f"{store}: its documents were loaded with ontology 1.1.0" in r.stderr and "add them again" in r.stderr
    assert json.loads(run("store", "info", store, "--format", "json").stdout)["documents"] == 1  # nothing loaded
    # a store that holds an older ontology but no documents just gets the current one
    empty = str(tmp_path / "empty.oxi")
    st = ox.Store(empty)
    st.bulk_load(input=O.text("turtle").encode("utf-8"), format=ox.RdfFormat.TURTLE, base_iri=O.ONTOLOGY_IRI,
                 to_graph=ox.DefaultGraph())
    del st
    _as_if_loaded_with(empty, "1.1.0")
    assert run("store", "add", empty, str(recordings[1])).returncode == 0
    info = json.loads(run("store", "info", empty, "--format", "json").stdout)
    assert info["ontology_version"] == O.VERSION and info["summaries_current"] and info["documents"] == 1
    rows = rows_of(run("query", "--store", empty, "--name", "corpus-pose-at-release", "--format", "csv"))
    assert rows and {r["manipulation"] for r in rows} == {"put on top"}


def test_claimed_class_from_labels() -> None:
    assert S.claimed_class("stirring") == O.NAMESPACE + "Stir"
    assert S.claimed_class("hiding") == O.NAMESPACE + "Hide"
    assert S.claimed_class("put_on_top") == O.NAMESPACE + "PutOnTop"
    assert S.claimed_class("juggling") is None and S.claimed_class(None) is None


# ------------------------------------------------------------------ a real Fuseki
def _fuseki_module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("sec_bench_fuseki", ROOT / "bench" / "_fuseki.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def fuseki():  # type: ignore[no-untyped-def]
    mod = _fuseki_module()
    try:
        with mod.fuseki() as url:
            yield url
    except mod.Unavailable as exc:
        pytest.skip(f"no Fuseki: {exc}")


def test_fuseki_answers_like_oxigraph(fuseki: str, corpus: Path, recordings: list[Path]) -> None:
    r = run("store", "add", "--endpoint", fuseki, *map(str, recordings))
    assert r.returncode == 0 and "added 9 documents" in r.stderr, r.stderr
    info = json.loads(run("store", "info", "--endpoint", fuseki, "--format", "json").stdout)
    assert info["documents"] == 9
    assert info["triples"] == len(ox.Store.read_only(str(corpus)))
    for name in S.named_corpus_queries():
        here = run("query", "--store", str(corpus), "--name", name, "--format", "json")
        there = run("query", "--endpoint", fuseki, "--name", name, "--format", "json")
        assert there.returncode == 0, there.stderr
        key = lambda row: json.dumps(row, sort_keys=True)  # noqa: E731 - ties may come in either order
        assert sorted(json.loads(there.stdout), key=key) == sorted(json.loads(here.stdout), key=key), name
    # the ontology's named queries run there too (the ontology is the default graph)
    assert S.query_endpoint(fuseki, O.named_query("instantiations")) == O.query(O.named_query("instantiations"))
    # a query the server rejects: its message, exit 2
    bad = run("query", "--endpoint", fuseki, "SELECT ?x WHERE { ?x ?y }")
    assert bad.returncode == 2 and "HTTP 400" in bad.stderr


def test_manifest_labels_claim_the_manipulation(tmp_path: Path) -> None:
    import sec_format as sf

    sec = sf.SEC.from_rows({"H,1": "NTTN", "H,2": "NNNN", "1,2": "NNTT"},
                           nodes={"H": "hand", "1": "object", "2": "object"})
    sf.dump(sec, tmp_path / "a.json")
    sf.dump(sec, tmp_path / "b.json")
    (tmp_path / "m.csv").write_text("path,label\na.json,put on top\nb.json,juggling\n")
    store = str(tmp_path / "s.oxi")
    r = run("store", "add", store, "--manifest", str(tmp_path / "m.csv"))
    assert r.returncode == 0, r.stderr
    claimed = S.query_store(store, "SELECT ?source ?m WHERE { GRAPH ?g { ?c dcterms:source ?source . "
                                   "OPTIONAL { ?c sec:claimedManipulation ?m } } } ORDER BY ?source", labels=True)
    assert [(Path(r["source"]).name, r["m"]) for r in claimed] == [("a.json", "put on top"), ("b.json", None)]


# ------------------------------------------------------------------ summaries: look-ups that answer like the cell-level joins
CELL_LEVEL = ROOT / "tests" / "data" / "corpus-cell-level"


def _canon(rows: list[dict]) -> list[str]:
    return sorted(json.dumps(r, sort_keys=True) for r in rows)


@pytest.fixture(scope="module")
def maniac_store(maniac_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> str:
    """All 80 MANIAC training recordings, loaded through the Python API."""
    path = str(tmp_path_factory.mktemp("maniac") / "maniac.oxi")
    report = S.add(path, S.items_of(sorted(str(p) for p in maniac_dir.glob("*/*") if p.is_dir())), workers=2)
    assert report.documents == 80 and not report.failed
    return path


@pytest.mark.parametrize("name", ["corpus-goal-categories", "corpus-instantiations", "corpus-pose-at-release",
                                  "corpus-tools"])
def test_summaries_answer_like_the_cell_level_queries(maniac_store: str, name: str) -> None:
    """Each named corpus query (a look-up of summaries) gives the answer of the join over rows, cells and annotations."""
    fast = S.query_store(maniac_store, O.named_query(name), labels=True)
    slow = S.query_store(maniac_store, (CELL_LEVEL / f"{name}.rq").read_text(), labels=True)
    assert fast and _canon(fast) == _canon(slow)
    text = O.named_query(name)
    assert not re.search(r":(firstNode|secondNode|relation|hasRequirement)\b", text), \
        "a named corpus query looks summaries up: no rows, cells or requirements"


def test_maniac_answers_are_the_documented_ones(maniac_store: str) -> None:
    """The figures docs/scale.md gives for the 80 MANIAC recordings."""
    goals = S.query_store(maniac_store, O.named_query("corpus-goal-categories"), labels=True)
    assert [(r["goal_category"], r["recordings"]) for r in goals] == [
        ("destroy", 20), ("rearrange", 20), ("break", 10), ("construct", 10), ("hide", 10), ("take down", 10)]
    insts = S.query_store(maniac_store, O.named_query("corpus-instantiations"), labels=True)
    assert sorted((r["instantiation"], r["goal_category"], r["recordings"]) for r in insts) == [
        ("chop", "destroy", 10), ("cut", "destroy", 10), ("push / pull", "rearrange", 10),
        ("put on top", "construct", 10), ("stir", "rearrange", 10), ("uncover (pick and place)", "break", 10)]
    poses = S.query_store(maniac_store, O.named_query("corpus-pose-at-release"), labels=True)
    assert len(poses) == 28 and {r["manipulation"] for r in poses} == {"put on top"}
    assert all(r["position"] and r["orientation"] is None for r in poses)
    assert (poses[0]["recording"], poses[0]["released"], poses[0]["release_event"]) == ("Put_on_Top_01", "5", 5)
    tools = S.query_store(maniac_store, O.named_query("corpus-tools"), labels=True)
    assert len(tools) == 136
    stir = [r for r in tools if r["manipulation"] == "stir"]
    shown = {r["recording"] for r in stir if r["node"] is not None}
    touched = {r["recording"] for r in stir if r["touched"]}
    assert len({r["recording"] for r in stir}) == 10 and len(shown) == 7 and len(touched) == 6
    assert shown - touched == {"Stirring_10"}


def test_summaries_of_a_small_chain() -> None:
    """Releases (both hands of a hand-hand row), their poses, tools shown or not, touched or not."""
    from sec_format.converters import rdf
    from sec_format.core.document import from_document

    sec = from_document({
        "format": "sec", "version": "1.0", "id": "small", "manipulation": "stir",
        "nodes": [{"id": "H", "role": "hand"}, {"id": "G", "role": "hand"}, {"id": "1", "role": "object"},
                  {"id": "K", "role": "object", "label": "Spoon"}],
        "rows": [{"pair": ["H", "1"], "relations": "TTN"}, {"pair": ["H", "K"], "relations": "NNN"},
                 {"pair": ["H", "G"], "relations": "TNT"}],
        "annotations": [{"event": 2, "node": "1", "pose": {"position": [1, 2, 3]}}]})
    base = "https://example.org/d/"
    out = list(rdf.summary_triples(sec, base=base, claimed=O.NAMESPACE + "Stir"))
    released = sorted((o.rsplit("/", 1)[1], s.split("/")[-2]) for s, p, o in out if p.endswith("#releasedNode"))
    assert released == [("1", "2"), ("G", "1"), ("H", "1")]  # (node, event): 1 at 2, each hand at 1
    assert [o for s, p, o in out if p.endswith("#releasePose")] == [base + "annotation/0/pose"]
    assert (base, O.NAMESPACE + "claimedGoalCategory", O.NAMESPACE + "Rearrange") in out
    spoon = [s for s, p, o in out if o == O.NAMESPACE + "SpoonTool"]
    assert len(spoon) == 1 and (spoon[0], O.NAMESPACE + "toolNode", base + "node/K") in out
    assert (spoon[0], O.NAMESPACE + "touchedByHand", ("false", "http://www.w3.org/2001/XMLSchema#boolean")) in out
    # 1.2.0: what a query reports is on the summary itself, and the literals agree with the links
    S_, XSD = O.NAMESPACE, "http://www.w3.org/2001/XMLSchema#"
    for r in {s for s, p, o in out if p == S_ + "releasedNode"}:
        props = {p: o for s, p, o in out if s == r}
        assert props[S_ + "releasedNodeId"] == (props[S_ + "releasedNode"].rsplit("/", 1)[1], None)
        assert props[S_ + "releaseEventIndex"] == (props[S_ + "atEvent"].rsplit("/", 1)[1], XSD + "integer")
        assert props[S_ + "recordingName"] == ("small", None) and props[S_ + "summaryOfClaim"] == S_ + "Stir"
    assert (spoon[0], S_ + "toolNodeId", ("K", None)) in out and (spoon[0], S_ + "recordingName", ("small", None)) in out
    assert not any(o == S_ + "PoseCriticalRelease" for s, p, o in out)  # stir asks no pose at release
    doc = {"format": "sec", "version": "1.0", "nodes": [{"id": "H", "role": "hand"}, {"id": "1", "role": "object"}],
           "rows": [{"pair": ["H", "1"], "relations": "TN"}]}
    put = list(rdf.summary_triples(from_document(doc), base=base, claimed=S_ + "PutOnTop", recording="a/b.json"))
    assert {(p, o) for s, p, o in put if p in (S_ + "recordingName", "http://www.w3.org/1999/02/22-rdf-syntax-ns#type")} == {
        (S_ + "recordingName", ("a/b.json", None)), ("http://www.w3.org/1999/02/22-rdf-syntax-ns#type", S_ + "Release"),
        ("http://www.w3.org/1999/02/22-rdf-syntax-ns#type", S_ + "PoseCriticalRelease")}  # no id: the source names it


def test_ntriples_writer_equals_the_rdflib_mapping(data_dir: Path) -> None:
    """to_ntriples (for bulk loading) writes exactly the triples of to_graph, on real files and annotated ones."""
    from sec_format.converters import rdf
    from sec_format.converters.registry import read

    from conftest import SHARED

    maniac = SHARED / "data" / "maniac" / "training"  # real recordings when ../shared is there
    paths = sorted(p for p in maniac.glob("*/*") if p.is_dir())[::8] + sorted((data_dir / "fundamental").glob("*.json"))
    annotated = [p for p in sorted(data_dir.rglob("*.json")) if '"annotations"' in p.read_text(errors="replace")][:10]
    checked = 0
    for path in paths + annotated:
        try:
            sec = read(path)
        except Exception:  # noqa: BLE001 - files of tests/data that are bad input on purpose
            continue
        data, n = rdf.to_ntriples(sec)
        mine = set(ox.parse(data, format=ox.RdfFormat.N_TRIPLES))
        theirs = set(ox.parse(rdf.to_graph(sec).serialize(format="nt").encode(), format=ox.RdfFormat.N_TRIPLES))
        assert mine == theirs and n == len(mine), path
        checked += 1
    assert checked >= len(paths)
