"""The SERVICE guard reads the parsed query: no spelling of a query makes Oxigraph reach the network.

A real HTTP server on 127.0.0.1 records every request; each query names it in a
SERVICE clause that a text-level guard missed, and the server must not be contacted,
through ``sec query``, ``sec query --store`` and the Python API.
"""

from __future__ import annotations

import http.server
import subprocess
import sys
import threading
from pathlib import Path
from typing import Iterator

import pytest

from sec_format.ontology import access as O

SEC = [sys.executable, "-m", "sec_format.cli"]


class _Recorder(http.server.BaseHTTPRequestHandler):
    hits: list[str] = []

    def do_POST(self) -> None:  # noqa: N802 - the handler's name
        self.hits.append(self.path)
        body = b'{"head": {"vars": ["x"]}, "results": {"bindings": [{"x": {"type": "literal", "value": "1"}}]}}'
        self.send_response(200)
        self.send_header("Content-Type", "application/sparql-results+json")
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        self.wfile.write(body)

    do_GET = do_POST

    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture()
def server() -> Iterator[tuple[str, list[str]]]:
    hits: list[str] = []
    handler = type("Handler", (_Recorder,), {"hits": hits})
    srv = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=srv.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{srv.server_address[1]}/sparql", hits
    finally:
        srv.shutdown()
        srv.server_close()


def hidden_queries(url: str) -> list[str]:
    """SERVICE clauses that the text guard could not see (it took ``\\'`` of a prefixed name for a string)."""
    return [
        # the issue's case: ex:a\' opens a "string" that ends at the FILTER's quote
        f"PREFIX ex: <http://e/> SELECT * WHERE {{ {{ ?s ex:a\\' ?o }} UNION {{ SERVICE <{url}> {{ ?x ?y ?z }} }} "
        f"FILTER(?o != 'q') }}",
        f"PREFIX ex: <http://e/> SELECT * WHERE {{ {{ ?s ex:b\\'c ?o }} UNION {{ SERVICE SILENT <{url}> {{ ?x ?y ?z }} }}"
        f" BIND('q' AS ?q) }}",
        # a \\u0022 escape inside a string, which rdflib (not Oxigraph) would expand before parsing
        f'SELECT * WHERE {{ {{ BIND("\\u0022" AS ?q) }} UNION {{ SERVICE <{url}> {{ ?x ?y ?z }} }} }} #""" AS ?q) }} }}',
    ]


def test_the_server_is_contacted_without_the_guard(server: tuple[str, list[str]]) -> None:
    """The server is real and each query federates: Oxigraph alone sends it there (so the tests below can fail)."""
    import pyoxigraph as ox

    url, hits = server
    for n, sparql in enumerate(hidden_queries(url), 1):
        list(ox.Store().query(sparql))
        assert len(hits) == n


@pytest.mark.parametrize("which", range(3))
def test_hidden_service_is_refused_by_the_api(server: tuple[str, list[str]], which: int) -> None:
    url, hits = server
    with pytest.raises(O.QueryError, match="SERVICE"):
        O.query(hidden_queries(url)[which])
    assert hits == []


def test_hidden_service_from_a_query_file(server: tuple[str, list[str]], tmp_path: Path) -> None:
    url, hits = server
    rq = tmp_path / "federated.rq"
    rq.write_text(hidden_queries(url)[0], encoding="utf-8")
    r = subprocess.run([*SEC, "query", str(rq)], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "SERVICE" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
    assert hits == []


def test_hidden_service_on_a_store(server: tuple[str, list[str]], tmp_path: Path, data_dir: Path) -> None:
    from sec_format.scale import store as S

    url, hits = server
    path = str(tmp_path / "corpus.oxi")
    S.add(path, S.items_of([str(next((data_dir / "fundamental").glob("*.json")))]))
    rq = tmp_path / "federated.rq"
    rq.write_text(hidden_queries(url)[1], encoding="utf-8")
    r = subprocess.run([*SEC, "query", "--store", path, str(rq)], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "SERVICE" in r.stderr, r.stderr
    with pytest.raises(O.QueryError, match="SERVICE"):
        S.query_store(path, hidden_queries(url)[2])
    assert hits == []


def test_every_named_query_passes_the_guard() -> None:
    for name, body in O.named_queries().items():
        O._refuse_service(body)


@pytest.mark.parametrize("sparql", [
    "PREFIX ex: <http://e/> SELECT ?service WHERE { ?service ex:a\\' 'SERVICE <http://x/> {}' }",
    "SELECT * WHERE { ?s <http://e/service> ?o } # SERVICE <http://x/> { }",
    'SELECT * WHERE { ?s ?p """ SERVICE <http://x/> { } """ }',
])
def test_the_word_service_outside_a_clause_is_fine(sparql: str) -> None:
    assert O.query(sparql) == []
