"""A hostile ``--endpoint``: broken HTTP, malformed or huge SPARQL JSON results, a server that drips bytes.

Each server is a real socket server on 127.0.0.1 in a thread of the test: it reads
one request (head and body) and answers as scripted. Every case must end in a clean
error line naming the URL (exit 2, never 70 with a traceback), in bounded time.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from typing import Callable, Iterator

import pytest

from http_helpers import Answer, start_server

SEC = [sys.executable, "-m", "sec_format.cli"]

@pytest.fixture()
def serve() -> Iterator[Callable[[Answer], str]]:
    """``serve(answer)`` starts a server answering every request with ``answer(conn)``; its URL."""
    sockets: list[socket.socket] = []

    def start(answer: Answer) -> str:
        srv, url = start_server(answer)
        sockets.append(srv)
        return url

    yield start
    for srv in sockets:
        srv.close()


def results(body: bytes, extra: bytes = b"") -> Answer:
    """A 200 answer with ``body`` (and extra header lines)."""
    head = (b"HTTP/1.1 200 OK\r\nContent-Type: application/sparql-results+json\r\nContent-Length: %d\r\n"
            % len(body)) + extra + b"\r\n"
    return lambda conn: conn.sendall(head + body)


def drip(conn: socket.socket) -> None:
    """A status line, one byte every half second (bounded: 10 s in all)."""
    for byte in b"HTTP/1.1 200 OK\r\n\r\n":
        conn.sendall(bytes([byte]))
        time.sleep(0.5)


def drip_body(conn: socket.socket) -> None:
    """Headers at once, then a body of spaces one byte every half second (bounded: 10 s in all)."""
    conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Type: application/sparql-results+json\r\nContent-Length: 30\r\n\r\n{")
    for _ in range(20):
        conn.sendall(b" ")
        time.sleep(0.5)


HOSTILE: dict[str, tuple[Answer, str]] = {
    "deep JSON": (results(b'{"head":{"vars":["x"]},"results":{"bindings":' + b"[" * 200_000 + b"]" * 200_000
                          + b"}}"), "malformed SPARQL JSON results"),
    "bad status line": (lambda c: c.sendall(b"HTTQ/9 what\r\n\r\n"), "broken HTTP answer"),
    "101 headers": (results(b'{"boolean":true}', b"".join(b"X-%d: y\r\n" % i for i in range(101))),
                    "more than 100 headers"),
    "over-long header": (results(b'{"boolean":true}', b"X: " + b"y" * 70_000 + b"\r\n"), "broken HTTP answer"),
    "bad chunked body": (lambda c: c.sendall(b"HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\nabc\r\n"),
                         "broken HTTP answer"),
    "boolean not a boolean": (results(b'{"boolean":"no"}'), "malformed SPARQL JSON results"),
    "vars not a list": (results(b'{"head":{"vars":"abc"},"results":{"bindings":[]}}'), "malformed SPARQL JSON"),
    "binding not an object": (results(b'{"head":{"vars":["x"]},"results":{"bindings":[{"x":"abc"}]}}'),
                              "malformed SPARQL JSON"),
}


def query(url: str, *extra: str, timeout: str = "30") -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "SEC_HTTP_TIMEOUT": timeout}
    return subprocess.run([*SEC, "query", "--endpoint", url, *extra, "ASK { ?s ?p ?o }"], capture_output=True,
                          text=True, env=env, stdin=subprocess.DEVNULL, timeout=120)


@pytest.mark.parametrize("case", HOSTILE)
def test_a_hostile_answer_is_a_clean_error(serve: Callable[[Answer], str], case: str) -> None:
    answer, expected = HOSTILE[case]
    url = serve(answer)
    r = query(url)
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert expected in r.stderr and url in r.stderr and "Traceback" not in r.stderr and "internal" not in r.stderr
    assert r.stdout == ""  # neither "true" nor columns a b c


@pytest.mark.parametrize("answer", [drip, drip_body])
def test_a_server_dripping_bytes_meets_the_total_deadline(serve: Callable[[Answer], str], answer: Answer) -> None:
    url = serve(answer)
    t0 = time.monotonic()
    r = query(url, timeout="2")
    took = time.monotonic() - t0
    assert r.returncode == 2 and "no complete answer within 2 s" in r.stderr, r.stderr
    assert took < 8, took  # the drip alone lasts 10 s; each byte arrives well within any per-read timeout


def test_a_bad_deadline_is_a_clean_error(serve: Callable[[Answer], str]) -> None:
    r = query(serve(results(b'{"boolean":true}')), timeout="soon")
    assert r.returncode == 2 and "SEC_HTTP_TIMEOUT=soon" in r.stderr, r.stderr


def test_well_formed_answers_still_read(serve: Callable[[Answer], str]) -> None:
    from sec_format.scale import store as S

    url = serve(results(b'{"head":{"vars":["x","y"]},"results":{"bindings":[{"x":{"type":"literal","value":"3",'
                        b'"datatype":"http://www.w3.org/2001/XMLSchema#integer"}},{"y":{"type":"literal",'
                        b'"value":"a","xml:lang":"en"}}]}}'))
    assert S.query_endpoint(url, "SELECT * {}") == [{"x": 3, "y": None}, {"x": None, "y": "a"}]
    assert S.query_endpoint(serve(results(b'{"head":{},"boolean":false}')), "ASK {}") == [{"result": False}]


def test_a_large_answer_is_parsed_as_it_arrives(serve: Callable[[Answer], str]) -> None:
    """60 MB of results: the text is not kept beside its decoded JSON (which took 9 times the text before)."""
    row = b'{"x":{"type":"literal","value":"v%07d"},"y":{"type":"uri","value":"http://example.org/iri/%07d"}}'
    n = 600_000
    body = b'{"head":{"vars":["x","y"]},"results":{"bindings":[' + b",".join(row % (i, i) for i in range(n)) + b"]}}"
    url = serve(results(body))
    script = ("import resource, sys\nfrom sec_format.scale import store as S\n"
              "before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
              "rows = S.query_endpoint(sys.argv[1], 'SELECT * {}')\n"
              "print(len(rows), (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) * 1024)")
    r = subprocess.run([sys.executable, "-c", script, url], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows, grown = map(int, r.stdout.split())
    assert rows == n
    assert grown < 3 * len(body), (grown, len(body))
