"""A scripted HTTP server on 127.0.0.1 in a thread, for hostile-endpoint tests and the fuzz campaign."""

from __future__ import annotations

import re
import socket
import threading
from typing import Callable

Answer = Callable[[socket.socket], None]


def read_request(conn: socket.socket) -> None:
    """Read one HTTP request, head and body (closing with the body unread would reset the connection)."""
    data = b""
    while b"\r\n\r\n" not in data and len(data) < 1 << 20:
        chunk = conn.recv(65536)
        if not chunk:
            return
        data += chunk
    head, _, rest = data.partition(b"\r\n\r\n")
    m = re.search(rb"(?i)content-length: *(\d+)", head)
    need = int(m.group(1)) if m else 0
    while len(rest) < need:
        chunk = conn.recv(65536)
        if not chunk:
            return
        rest += chunk


def start_server(answer: Answer, timeout: float = 60) -> tuple[socket.socket, str]:
    """A server answering every request (read first) with ``answer(conn)``, each in a thread; its socket
    (close it to stop accepting) and its SPARQL URL."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)

    def one(conn: socket.socket) -> None:
        try:
            conn.settimeout(timeout)
            read_request(conn)
            answer(conn)
        except OSError:
            pass
        finally:
            conn.close()

    def loop() -> None:
        while True:
            try:
                conn, _ = srv.accept()
            except OSError:
                return
            threading.Thread(target=one, args=(conn,), daemon=True).start()

    threading.Thread(target=loop, daemon=True).start()
    return srv, f"http://127.0.0.1:{srv.getsockname()[1]}/sparql"
