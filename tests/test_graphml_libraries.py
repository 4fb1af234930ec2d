"""Issue 23, items 1 and 2: the single-file GraphML as networkx, igraph, JGraphT and TinkerPop read it.

Real files (the repository's stir sheets, a MANIAC recording) through the real libraries: networkx and
igraph in this process; JGraphT (``GraphMLImporter``, ``SimpleGraphMLImporter``) and TinkerPop
(``GraphMLReader`` into a TinkerGraph) through ``tests/data/interop/GraphMLInterop.java``, its jars fetched
once by Maven (skipped cleanly without a JDK and Maven). Each must see every key event with its present
nodes and touching pairs, and the document-level data where it keeps graph attributes; the table
"What each library sees" in docs/graphml.md is compared with what each returns.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import warnings
from pathlib import Path
from typing import Any, Sequence

import networkx as nx
import pytest

from sec_format import SEC
from sec_format.converters.graphml import read_graphml, write_graphml
from sec_format.converters.graphml_keys import _FILE_KEYS
from sec_format.core.document import load

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
STIR = DATA / "graphml" / "stir.graphml"
DOC = ROOT / "docs" / "graphml.md"
DOCUMENT_NAMES = tuple(n for n, _ in _FILE_KEYS)
JGRAPHT, TINKERPOP = "1.5.3", "3.7.3"
CACHE = Path(os.environ.get("SEC_GRAPHML_JVM_CACHE", Path.home() / ".cache" / "sec" / "graphml-jvm"))

#: what a reader gave: per graph, the GraphML ids of its vertices with their attributes, its edges (GraphML ids
#: of the ends) and its graph attributes
Graph = tuple[dict[str, dict[str, Any]], list[tuple[str, str]], dict[str, Any]]


def _present(sec: SEC) -> list[set[str]]:
    return [set(sec.present(k)) for k in range(sec.n_events)]


def _touching(sec: SEC) -> list[set[frozenset[str]]]:
    return [set(map(frozenset, sec.touching(k))) for k in range(sec.n_events)]


def _assert_key_events(sec: SEC, graphs: Sequence[Graph], n_events: int | None = None) -> None:
    """One graph per key event, in order: its vertices are the nodes present there, its edges the touching pairs
    (of the first ``n_events`` key events, when the reader returns only these)."""
    assert len(graphs) == (sec.n_events if n_events is None else n_events)
    for k, (vertices, edges, _) in enumerate(graphs):
        assert {a["sec_id"] for a in vertices.values()} == _present(sec)[k], k
        assert len(vertices) == len(_present(sec)[k])
        assert {frozenset((vertices[s]["sec_id"], vertices[t]["sec_id"])) for s, t in edges} == _touching(sec)[k], k
        assert len(edges) == len(_touching(sec)[k])
        assert all(re.fullmatch(rf"e0*{k}:\S+", x) for x in vertices), list(vertices)  # unique in the file


def _split_merged(vertices: dict[str, dict[str, Any]], edges: Sequence[tuple[str, str]], n_events: int) -> list[Graph]:
    """A reader that merges every <graph> into one: the key events come apart by the prefix of the vertex ids."""
    out: list[Graph] = [({}, [], {}) for _ in range(n_events)]
    for x, attrs in vertices.items():
        out[int(x.split(":", 1)[0][1:])][0][x] = attrs
    for s, t in edges:
        k = int(s.split(":", 1)[0][1:])
        assert t.startswith(s.split(":", 1)[0] + ":"), (s, t)  # an edge never joins two key events
        out[k][1].append((s, t))
    return out


# ------------------------------------------------------------------ the files
@pytest.fixture(scope="module")
def stir() -> SEC:
    return load(DATA / "graphml" / "stir.json")


@pytest.fixture(scope="module")
def recordings(stir: SEC, tmp_path_factory: pytest.TempPathFactory) -> list[tuple[SEC, Path]]:
    """The committed stir sheets and, when ../shared is there, a real MANIAC recording, each as one file."""
    out = [(stir, STIR)]
    maniac = ROOT.parent / "shared" / "data" / "maniac" / "training" / "STIRRING_SECs" / "Stirring_01"
    if maniac.is_dir():
        from sec_format.converters.maniac import read_maniac

        sec = read_maniac(maniac)
        path = tmp_path_factory.mktemp("maniac") / "stirring_01.graphml"
        write_graphml(sec, path)
        out.append((sec, path))
    return out


# ------------------------------------------------------------------ networkx
def _networkx(path: Path) -> list[Graph]:
    return [({str(x): dict(a) for x, a in g.nodes(data=True)}, [(str(s), str(t)) for s, t in g.edges], dict(g.graph))
            for g in nx.readwrite.graphml.GraphMLReader()(path=str(path))]


def test_networkx_sees_one_graph_per_key_event_with_the_document_data(recordings: list[tuple[SEC, Path]]) -> None:
    for sec, path in recordings:
        graphs = _networkx(path)
        _assert_key_events(sec, graphs)
        for k, (_, _, data) in enumerate(graphs):
            assert data["event"] == k and data["sec_format"] == "sec-graphml-sheets/1.1"
            assert data["sec_n_events"] == sec.n_events and data.get("sec_manipulation") == sec.manipulation
            assert data.get("sec_id") == sec.id and data.get("sec_label") == sec.label
        first = graphs[0][2]
        assert [n["id"] for n in json.loads(first["sec_nodes"])] == list(sec.node_ids)
        assert [tuple(r[:2]) for r in json.loads(first["sec_rows"])] == [r.pair for r in sec.rows]
        assert nx.read_graphml(path).graph == first  # the first graph, as networkx's one-graph reader returns it


# ------------------------------------------------------------------ igraph
def _igraph(path: Path, index: int = 0) -> Graph:
    igraph = pytest.importorskip("igraph")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a key igraph does not handle would be a warning: there is none
        g = igraph.Graph.Read_GraphML(str(path), index=index)
    names = g.vs.attributes()
    vertices = {v["id"]: {n: v[n] for n in names} for v in g.vs}
    edges = [(g.vs[e.source]["id"], g.vs[e.target]["id"]) for e in g.es]

    def given(v: Any) -> bool:  # igraph gives a declared graph attribute the graph lacks as "" or NaN
        return not (v == "" or (isinstance(v, float) and math.isnan(v)))

    return vertices, edges, {n: g[n] for n in g.attributes() if given(g[n])}


def test_igraph_sees_the_first_key_event_of_a_file_and_every_split_sheet(
        recordings: list[tuple[SEC, Path]], tmp_path: Path) -> None:
    for sec, path in recordings:
        first = _igraph(path)
        _assert_key_events(sec, [first], n_events=1)
        assert set(first[2]) >= set(DOCUMENT_NAMES) - {"sec_meta", "sec_id", "sec_label", "sec_manipulation"}
        assert first[2].get("sec_manipulation") == sec.manipulation and first[2]["sec_n_events"] == sec.n_events
        folder = tmp_path / path.stem
        write_graphml(sec, folder, split=True)
        sheets = [_igraph(p) for p in sorted(folder.iterdir())]
        _assert_key_events(sec, sheets)
        for k, (_, _, data) in enumerate(sheets):
            assert data["event"] == k and json.loads(data["sec_nodes"]) == json.loads(first[2]["sec_nodes"])


# ------------------------------------------------------------------ JGraphT and TinkerPop, through Maven
_POM = f"""<project xmlns="http://maven.apache.org/POM/4.0.0">
  <modelVersion>4.0.0</modelVersion>
  <groupId>sec.test</groupId><artifactId>graphml-jvm</artifactId><version>1</version><packaging>pom</packaging>
  <dependencies>
    <dependency><groupId>org.jgrapht</groupId><artifactId>jgrapht-io</artifactId><version>{JGRAPHT}</version></dependency>
    <dependency><groupId>org.apache.tinkerpop</groupId><artifactId>tinkergraph-gremlin</artifactId><version>{TINKERPOP}</version></dependency>
  </dependencies>
</project>
"""


def _jvm_classpath() -> tuple[str, str]:
    """java and the class path of JGraphT's jgrapht-io and TinkerPop's tinkergraph-gremlin (fetched once by Maven)."""
    java = shutil.which("java")
    if java is None or shutil.which("javac") is None:
        pytest.skip("needs a JDK (java and javac)")
    home = CACHE / f"jgrapht-{JGRAPHT}-tinkerpop-{TINKERPOP}"
    lib, done = home / "lib", home / ".complete"
    if not done.exists():
        mvn = shutil.which("mvn")
        if mvn is None:
            pytest.skip(f"needs Maven to fetch JGraphT and TinkerPop (or the jars in {lib})")
        home.mkdir(parents=True, exist_ok=True)
        (home / "pom.xml").write_text(_POM)
        r = subprocess.run([mvn, "-q", "-B", "dependency:copy-dependencies", f"-DoutputDirectory={lib}"], cwd=home,
                           capture_output=True, text=True, timeout=900, stdin=subprocess.DEVNULL)
        if r.returncode != 0 or not any(lib.glob("jgrapht-io-*.jar")) or not any(lib.glob("tinkergraph-*.jar")):
            pytest.skip(f"mvn could not fetch JGraphT and TinkerPop: {(r.stdout + r.stderr)[-500:]}")
        done.write_text("ok\n")
    return java, str(lib / "*")


_JVM_SEEN: dict[Path, dict[str, dict[str, Any]]] = {}


def _jvm(path: Path) -> dict[str, dict[str, Any]]:
    """What each JVM reader made of ``path`` (one java run per file): reader name -> its JSON line."""
    if path not in _JVM_SEEN:
        java, cp = _jvm_classpath()
        r = subprocess.run([java, "-cp", cp, str(DATA / "interop" / "GraphMLInterop.java"), str(path)],
                           capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
        assert r.returncode == 0, r.stderr[-2000:]
        _JVM_SEEN[path] = {d["reader"]: d for d in map(json.loads, r.stdout.splitlines())}
    return _JVM_SEEN[path]


def _jvm_graphs(seen: dict[str, Any], n_events: int) -> list[Graph]:
    assert "error" not in seen, seen.get("error")
    graphs = _split_merged(seen["vertices"], [(s, t) for s, t, _ in seen["edges"]], n_events)
    # SimpleGraphMLImporter reports graph attributes graph by graph, each starting with the graph's id
    for name, value in seen["graph"]:
        if name == "id":
            k = int(value[1:])
        graphs[k][2][name] = value
    return graphs


@pytest.mark.parametrize("reader", ["jgrapht", "jgrapht-simple", "tinkerpop"])
def test_jvm_readers_keep_the_key_events_apart(recordings: list[tuple[SEC, Path]], reader: str) -> None:
    """JGraphT and TinkerPop merge every <graph> into one graph: with ids unique in the file that is the disjoint
    union of the key events (none refuses the file, none joins two key events' nodes)."""
    for sec, path in recordings:
        graphs = _jvm_graphs(_jvm(path)[reader], sec.n_events)
        _assert_key_events(sec, graphs)
        if reader == "jgrapht-simple":  # the graph attribute consumer gets each graph's data, the document's too
            for k, (_, _, data) in enumerate(graphs):
                assert data["event"] == str(k) and data["sec_format"] == "sec-graphml-sheets/1.1"
                assert data.get("sec_manipulation") == sec.manipulation
            assert [n["id"] for n in json.loads(graphs[0][2]["sec_nodes"])] == list(sec.node_ids)
        else:
            assert _jvm(path)[reader]["graph"] == []  # these two report no graph-level data at all


def test_jvm_readers_on_sheets_of_format_1_0(stir: SEC) -> None:
    """What issue 23 found with the old files (ids repeated in every graph): refused, or merged into one."""
    seen = _jvm(DATA / "graphml" / "v1.0" / "stir.graphml")
    assert "Node with id hand already exists" in seen["jgrapht"]["error"]
    for reader in ("jgrapht-simple", "tinkerpop"):
        assert (len(seen[reader]["vertices"]), len(seen[reader]["edges"])) == (5, 9)
    assert read_graphml(DATA / "graphml" / "v1.0" / "stir.graphml") == stir


def test_networkx_and_igraph_on_sheets_of_format_1_0(stir: SEC) -> None:
    """The old files kept the document data on <graphml>: networkx and igraph return none of it."""
    old = DATA / "graphml" / "v1.0" / "stir.graphml"
    assert all(not set(g[2]) & set(DOCUMENT_NAMES) for g in _networkx(old))
    igraph = pytest.importorskip("igraph")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        g = igraph.Graph.Read_GraphML(str(old))
    assert "Attribute target 'graphml' is not handled" in " ".join(str(w.message) for w in caught)
    assert not set(g.attributes()) & set(DOCUMENT_NAMES)


# ------------------------------------------------------------------ the table in docs/graphml.md
def _doc_table() -> dict[str, list[str]]:
    """The rows of "What each library sees": reader cell -> the other cells."""
    text = DOC.read_text(encoding="utf-8")
    section = text.split("## What each library sees", 1)[1].split("\n## ", 1)[0]
    rows = [ln for ln in section.splitlines() if ln.startswith("| ")]
    head, *body = rows
    assert [c.strip() for c in head.strip("|").split("|")] == [
        "reader", "graphs", "vertices", "edges", "each vertex has", "key-event data", "document data"]
    out = {}
    for ln in body:
        cells = [c.strip() for c in ln.strip().strip("|").split("|")]
        out[cells[0]] = cells[1:]
    return out


def _names(text: str) -> set[str]:
    return set(re.findall(r"`([a-z_]+)`", text))


def _document_cell(graphs: Sequence[Graph]) -> tuple[set[str], set[str]] | None:
    """(document data on every graph, on the first graph only), None when the reader returns none."""
    per = [{n for n in g[2] if n in DOCUMENT_NAMES} for g in graphs]
    if not per or not per[0]:
        return None
    every = set.intersection(*per)
    return every, per[0] - every


def _parse_document_cell(text: str) -> tuple[set[str], set[str]] | None:
    if text == "none":
        return None
    m = re.fullmatch(r"every graph: (.*?)(?:; the first also: (.*))?", text)
    assert m, text
    return _names(m.group(1)), _names(m.group(2) or "")


def _row(graphs: Sequence[Graph], events: str) -> list[Any]:
    """The cells a reader's result gives, in the table's order (the document data parsed)."""
    vertex_names = set.intersection(*(set(a) for g in graphs for a in g[0].values()))
    return [str(len(graphs)), " ".join(str(len(g[0])) for g in graphs), " ".join(str(len(g[1])) for g in graphs),
            {"sec_id", "role"} & vertex_names, events, _document_cell(graphs)]


def _expected(cells: list[str]) -> list[Any]:
    return cells[:3] + [_names(cells[3]), cells[4], _parse_document_cell(cells[5])]


def _events_of(graphs: Sequence[Graph], how: str) -> str:
    def is_k(v: Any, k: int) -> bool:  # networkx: int, igraph: float, JGraphT: the text
        try:
            return v is not None and float(v) == k
        except (TypeError, ValueError):
            return False

    ok = all(is_k(g[2].get("event"), k) for k, g in enumerate(graphs))
    return how if ok and graphs and graphs[0][2] else "none"


def _merged(graphs: list[Graph]) -> list[Graph]:
    """A merging reader's one graph (vertices and edges of all key events; graph attributes as reported)."""
    vertices = {x: a for g in graphs for x, a in g[0].items()}
    return [(vertices, [e for g in graphs for e in g[1]], graphs[0][2] if graphs[0][2] else {})]


def test_the_table_says_what_networkx_and_igraph_return(tmp_path: Path) -> None:
    table = _doc_table()
    graphs = _networkx(STIR)
    assert _row(graphs, _events_of(graphs, "each graph's")) == \
        _expected(table["networkx `GraphMLReader()(path=f)`"])
    first = nx.read_graphml(STIR)
    one = [({str(x): a for x, a in first.nodes(data=True)}, list(first.edges), dict(first.graph))]
    assert _row(one, _events_of(one, "each graph's")) == _expected(table["networkx `read_graphml(f)`"])
    ig = [_igraph(STIR)]
    assert _row(ig, _events_of(ig, "each graph's")) == _expected(table["igraph `Graph.Read_GraphML(f)`"])
    igraph = pytest.importorskip("igraph")
    try:
        second = [_igraph(STIR, index=1)]
        observed = _row(second, _events_of(second, "each graph's"))
    except igraph.InternalError as exc:  # igraph stops at the end of the first <graph> (0.11 and 1.0 alike)
        assert "Graph index was too large" in str(exc)
        observed = ['error "Graph index was too large"', "", "", set(), "", None]
    assert observed == _expected(table["igraph `Graph.Read_GraphML(f, index=1)`"])
    write_graphml(load(DATA / "graphml" / "stir.json"), tmp_path / "sheets", split=True)
    sheets = [_igraph(p) for p in sorted((tmp_path / "sheets").iterdir())]
    assert _row(sheets, _events_of(sheets, "each graph's")) == \
        _expected(table["igraph `Graph.Read_GraphML(sheet)`, each `--split` sheet"])


@pytest.mark.parametrize("reader, row", [
    ("jgrapht", "JGraphT `GraphMLImporter`"),
    ("jgrapht-simple", "JGraphT `SimpleGraphMLImporter`"),
    ("tinkerpop", "TinkerPop `GraphMLReader` (TinkerGraph)"),
])
def test_the_table_says_what_jgrapht_and_tinkerpop_return(stir: SEC, reader: str, row: str) -> None:
    seen = _jvm(STIR)[reader]
    graphs = _jvm_graphs(seen, stir.n_events)
    reported = _events_of(graphs, "each graph's, in turn")
    merged = _merged(graphs)
    cells = _row(merged, reported)
    cells[5] = _document_cell(graphs)  # reported graph by graph: the per-graph split says where each sits
    assert cells == _expected(_doc_table()[row])
