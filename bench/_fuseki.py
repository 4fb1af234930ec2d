"""A real Apache Jena Fuseki for the tests and benches: fetched through Maven, run on loopback, in memory.

``fuseki()`` is a context manager yielding the dataset URL (``http://127.0.0.1:PORT/ds``:
SPARQL queries by POST, Graph Store protocol with ``?graph=``). The jars of
``org.apache.jena:jena-fuseki-main`` (plus log4j, which Fuseki's logging needs)
are copied once by ``mvn dependency:copy-dependencies`` into
``~/.cache/sec/fuseki`` (``SEC_FUSEKI_CACHE``). :class:`Unavailable` says why
when there is no Java 17 or Maven, so that tests can skip.

    python bench/_fuseki.py      # start one and print its URL until Ctrl-C
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import socket
import subprocess
import time
import urllib.request
from pathlib import Path
from typing import Iterator

VERSION = "5.6.0"
LOG4J = "2.24.3"
CACHE = Path(os.environ.get("SEC_FUSEKI_CACHE", Path.home() / ".cache" / "sec" / "fuseki"))

_POM = f"""<project xmlns="http://maven.apache.org/POM/4.0.0">
  <modelVersion>4.0.0</modelVersion>
  <groupId>sec.test</groupId><artifactId>fuseki-jars</artifactId><version>1</version><packaging>pom</packaging>
  <dependencies>
    <dependency><groupId>org.apache.jena</groupId><artifactId>jena-fuseki-main</artifactId><version>{VERSION}</version></dependency>
    <dependency><groupId>org.apache.logging.log4j</groupId><artifactId>log4j-core</artifactId><version>{LOG4J}</version></dependency>
    <dependency><groupId>org.apache.logging.log4j</groupId><artifactId>log4j-slf4j2-impl</artifactId><version>{LOG4J}</version></dependency>
  </dependencies>
</project>
"""


class Unavailable(RuntimeError):
    """No Java 17+, no Maven, or the jars could not be fetched."""


def _java() -> str:
    java = shutil.which("java")
    if java is None:
        raise Unavailable("no java on PATH (Fuseki needs Java 17)")
    out = subprocess.run([java, "-version"], capture_output=True, text=True, timeout=60).stderr
    m = re.search(r'version "(\d+)', out)
    if not m or int(m.group(1)) < 17:
        raise Unavailable(f"Fuseki {VERSION} needs Java 17 or later ({out.splitlines()[0] if out else 'unknown'})")
    return java


def classpath() -> str:
    """The Fuseki class path, fetching the jars through Maven the first time."""
    lib = CACHE / VERSION / "lib"
    done = CACHE / VERSION / ".complete"
    if not done.exists():
        mvn = shutil.which("mvn")
        if mvn is None:
            raise Unavailable("no mvn on PATH to fetch Fuseki")
        (CACHE / VERSION).mkdir(parents=True, exist_ok=True)
        (CACHE / VERSION / "pom.xml").write_text(_POM)
        r = subprocess.run([mvn, "-q", "-B", "dependency:copy-dependencies", f"-DoutputDirectory={lib}"],
                           cwd=CACHE / VERSION, capture_output=True, text=True, timeout=900, stdin=subprocess.DEVNULL)
        if r.returncode != 0 or not any(lib.glob("jena-fuseki-main-*.jar")):
            raise Unavailable(f"mvn could not fetch Fuseki: {(r.stdout + r.stderr)[-500:]}")
        done.write_text("ok\n")
    return str(lib / "*")


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@contextlib.contextmanager
def fuseki(startup: float = 120.0, memory: str = "2g") -> Iterator[str]:
    """A Fuseki with an in-memory dataset ``/ds`` on 127.0.0.1 (updates allowed); stopped at exit."""
    java = _java()
    cp = classpath()
    port = _free_port()
    log = open(CACHE / f"fuseki-{port}.log", "wb")
    proc = subprocess.Popen([java, f"-Xmx{memory}", "-cp", cp, "org.apache.jena.fuseki.main.cmds.FusekiMainCmd",
                             "--mem", "--update", "--localhost", "--ping", "--port", str(port), "/ds"],
                            stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + startup
        while True:
            if proc.poll() is not None:
                raise Unavailable(f"Fuseki exited with {proc.returncode}; see {log.name}")
            try:
                with urllib.request.build_opener(urllib.request.ProxyHandler({})).open(
                        f"http://127.0.0.1:{port}/$/ping", timeout=2) as resp:
                    if resp.status == 200:
                        break
            except OSError:
                pass
            if time.monotonic() > deadline:
                raise Unavailable(f"Fuseki did not answer within {startup:.0f} s; see {log.name}")
            time.sleep(0.3)
        yield f"http://127.0.0.1:{port}/ds"
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()
        with contextlib.suppress(OSError):
            os.unlink(log.name)


if __name__ == "__main__":  # pragma: no cover
    with fuseki() as url:
        print(url, flush=True)
        with contextlib.suppress(KeyboardInterrupt):
            while True:
                time.sleep(3600)
