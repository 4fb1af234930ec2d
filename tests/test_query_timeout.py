"""A SPARQL query's evaluation is bounded in time (``SEC_QUERY_TIMEOUT``, ``sec query --timeout``).

Found by the command campaign (seed 26, mutant 2104): the named query ``prototypes``
with one triple pattern repeated 2,000 times (97 KB). Oxigraph's evaluation grows
exponentially with the repeats (100: 0.8 s, 200: 13 s of CPU), and a native query
cannot be interrupted from Python, so ``sec query`` and ``sec query --store`` ran on
for minutes. The query now runs in a child process stopped at the limit.
"""

from __future__ import annotations

import gzip
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sec_format.ontology import access as O

HERE = Path(__file__).parent
SEC = [sys.executable, "-m", "sec_format.cli"]


def _query() -> str:
    return gzip.decompress((HERE / "data" / "fuzz" / "query-repeated-patterns" / "q.rq.gz").read_bytes()).decode()


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> str:
    from sec_format.scale import store as S

    path = str(tmp_path_factory.mktemp("store") / "corpus.oxi")
    S.add(path, S.items_of([str(HERE / "data" / "fundamental" / "construct.json")]))
    return path


@pytest.mark.parametrize("where", ["ontology", "store"])
def test_a_runaway_query_is_stopped_at_the_limit(tmp_path: Path, corpus: str, where: str) -> None:
    rq = tmp_path / "q.rq"
    rq.write_text(_query(), encoding="utf-8")
    store = ["--store", corpus] if where == "store" else []
    t0 = time.monotonic()
    r = subprocess.run([*SEC, "query", *store, "--timeout", "2", str(rq)], capture_output=True, text=True,
                       stdin=subprocess.DEVNULL, timeout=300)
    assert time.monotonic() - t0 < 120  # stopped, not run to its end (minutes); no timing beyond that
    assert r.returncode == 2, r.stderr
    assert "ran longer than 2 s and was stopped" in r.stderr and "Traceback" not in r.stderr, r.stderr
    env = {**os.environ, "SEC_QUERY_TIMEOUT": "1"}
    r = subprocess.run([*SEC, "query", *store, str(rq)], capture_output=True, text=True, env=env,
                       stdin=subprocess.DEVNULL, timeout=300)
    assert r.returncode == 2 and "ran longer than 1 s" in r.stderr, r.stderr


def test_the_python_api_takes_a_timeout(corpus: str) -> None:
    from sec_format.scale import store as S

    with pytest.raises(O.QueryError, match="ran longer than 1 s"):
        O.query(_query(), timeout=1)
    with pytest.raises(O.QueryError, match="ran longer than 1 s"):
        S.query_store(corpus, _query(), timeout=1)


def test_queries_within_the_limit_answer_as_before(corpus: str) -> None:
    """The child process changes nothing in the answers, errors included."""
    from sec_format.scale import store as S

    sparql = O.named_query("prototypes")
    assert O.query(sparql, timeout=30) == O.query(sparql)
    assert S.query_store(corpus, sparql, timeout=30) == S.query_store(corpus, sparql)
    with pytest.raises(O.QueryError, match="bad SPARQL query"):
        O.query("SELECT ?x WHERE {", timeout=30)
    assert O.query("ASK { ?s ?p ?o }", timeout=30) == [{"result": True}]


def test_the_service_guard_is_bounded_by_the_same_limit(corpus: str) -> None:
    """Found by the command campaign (seed 27, mutant 6711): a 2 MB query holding SERVICE (a clause repeated
    80,000 times) kept rdflib's parser, which the SERVICE guard runs, busy for over a minute before the
    limit applied. The guard runs inside the time-limited child too."""
    from sec_format.scale import store as S

    sparql = 'SELECT * WHERE { ?s ?p "x" . SERVICE SILENT <http://127.0.0.1:9/> { ?s ?p ?o } } ' + \
        "LIMIT 99999999999999999999" * 80_000
    with pytest.raises(O.QueryError, match="ran longer than 1 s"):
        O.query(sparql, timeout=1)
    with pytest.raises(O.QueryError, match="ran longer than 1 s"):
        S.query_store(corpus, sparql, timeout=1)


def test_the_service_check_of_an_endpoint_query_is_bounded_too() -> None:
    """A query sent to ``--endpoint`` was checked for SERVICE in the parent with no limit (left open by the
    campaign of issue 22): the same 2 MB query kept the command for over a minute before any request. The
    check now runs under the query's time limit; nothing is sent (the endpoint below would refuse it)."""
    from sec_format.scale import store as S

    sparql = 'SELECT * WHERE { ?s ?p "x" . SERVICE SILENT <http://127.0.0.1:9/> { ?s ?p ?o } } ' + \
        "LIMIT 99999999999999999999" * 80_000
    t0 = time.monotonic()
    with pytest.raises(O.QueryError, match="ran longer than 1 s"):
        S.run_query(sparql, endpoint="http://127.0.0.1:9/sparql", timeout=1)
    assert time.monotonic() - t0 < 60
    with pytest.raises(O.QueryError, match="SERVICE"):  # within the limit the guard refuses as before
        S.run_query("SELECT * { SERVICE <http://127.0.0.1:9/> { ?s ?p ?o } }", endpoint="http://127.0.0.1:9/sparql",
                    timeout=30)


def test_sec_query_endpoint_bounds_its_service_check(tmp_path: Path) -> None:
    """The same from the command line: exit 2 with the time limit's message, no traceback, no request sent
    (nothing listens on the endpoint's port: a request would end in "cannot reach")."""
    rq = tmp_path / "q.rq"
    rq.write_text('SELECT * WHERE { ?s ?p "x" . SERVICE SILENT <http://127.0.0.1:9/> { ?s ?p ?o } } '
                  + "LIMIT 99999999999999999999" * 80_000, encoding="utf-8")
    r = subprocess.run([*SEC, "query", "--endpoint", "http://127.0.0.1:9/sparql", "--timeout", "1", str(rq)],
                       capture_output=True, text=True, stdin=subprocess.DEVNULL, timeout=300)
    assert r.returncode == 2, r.stderr
    assert "ran longer than 1 s" in r.stderr and "Traceback" not in r.stderr and "cannot reach" not in r.stderr, r.stderr
