"""SEC corpora in a SPARQL store: a persistent Oxigraph store on disk, or any SPARQL 1.1 server.

Layout, the same in both: the ontology in the default graph, each document in
a named graph of its own, ``https://w3id.org/sec/corpus/<digest>/`` where the
digest is the SHA-256 of the document's source (its absolute path or URL).
The same IRI is the base of the document's terms, so two documents never
share a node, whatever their ids; adding a source again replaces its graph.
Each chain also carries ``dcterms:source`` (the path as given) and, when the
document has no ``manipulation`` but its label (or the manifest's label)
names a class of the ontology ("stirring" -> sec:Stir), ``sec:claimedManipulation``,
and the graph holds the document's corpus summaries (goal categories of the claim,
releases, tool occurrences: :func:`~sec_format.converters.rdf.summary_triples`), which
the named corpus queries look up instead of joining every row and cell. Summaries
follow the ontology version they were loaded with (the default graph's
``owl:versionInfo``): a store or server whose documents were loaded with another
version is refused (by ``add`` and by queries) with a message saying to add them
again, rather than answering without them.

Loading is bulk: documents are converted on the batch workers
(:func:`sec_format.scale.batch.map`) into N-Quads and handed to Oxigraph's bulk
loader in large blocks. Servers are reached over HTTP with :mod:`urllib`:
SPARQL 1.1 Protocol for queries (JSON results), SPARQL 1.1 Graph Store
Protocol (``PUT ?graph=``) for loading. Requests are bounded (timeout,
response size) and only ``http``/``https`` URLs are accepted, without redirects.
"""

from __future__ import annotations

import contextlib
import hashlib
import http.client
import json
import os
import re
import socket
import threading
import time
import urllib.error
import urllib.parse
import urllib.request
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator, Sequence, TypeVar

import pyoxigraph as ox

from ..ontology import access as O
from .batch import BatchError, Item, is_url

__all__ = ["CORPUS_BASE", "StoreError", "graph_iri", "claimed_class", "document_nquads", "add", "add_to_endpoint",
           "info", "check", "query_store", "query_endpoint", "run_query", "LoadReport", "MAX_RESPONSE_BYTES",
           "MARKER"]

CORPUS_BASE = "https://w3id.org/sec/corpus/"
_DCT_SOURCE = "http://purl.org/dc/terms/source"
_CLAIMED = O.NAMESPACE + "claimedManipulation"

#: the most a SPARQL server may send back for one request
MAX_RESPONSE_BYTES = 256 * 1024 * 1024
#: seconds one HTTP request may take in all, connecting to the last byte (environment: SEC_HTTP_TIMEOUT)
HTTP_TIMEOUT = 60.0
#: triples handed to Oxigraph's bulk loader at once
BLOCK_TRIPLES = 500_000
#: bulk loads run at once (:class:`_Loader`)
LOAD_THREADS = 2


class StoreError(Exception):
    """A store that cannot be opened or a server that cannot be reached; the message names it."""


# ------------------------------------------------------------------ store folders
#: the file that marks a folder as a SEC store (written into a new or empty folder by ``add``)
MARKER = "sec-store.json"
#: named graphs a re-added document is loaded into before it replaces its graph, when :func:`_replace` needs one
_LOADING = "https://w3id.org/sec/corpus-loading/"
#: the address space a store's reader (a child process) may take, unless SEC_STORE_MEMORY says otherwise
DEFAULT_STORE_MEMORY = 8 * 1024 ** 3
#: seconds ``check`` may take, unless told otherwise
CHECK_TIMEOUT = 600.0
_T = TypeVar("_T")


def _is_rocksdb(names: Iterable[str]) -> bool:
    """Whether folder entries are an Oxigraph (RocksDB) store's: a store made before stores had a marker."""
    names = set(names)
    return "CURRENT" in names and any(n.startswith("MANIFEST-") for n in names)


def _store_folder(path: str, create: bool) -> bool:
    """Check that ``path`` is a store folder: a marked or RocksDB one; True when it already held a store.

    With ``create`` a missing or empty folder becomes a new store (its marker
    written); a folder of other files (the user's own) is refused, so no RocksDB
    file is ever written among them. Without ``create`` the store must exist.
    """
    if os.path.lexists(path) and not os.path.isdir(path):
        raise StoreError(f"{path}: not a store: a file, not a folder")
    if not os.path.isdir(path):
        if not create:
            raise StoreError(f"{path}: no such store (create it with sec store add)")
        names: list[str] = []
    else:
        try:
            names = os.listdir(path)
        except OSError as exc:
            raise StoreError(f"{path}: cannot read the store folder: {exc.strerror or exc}") from None
    if MARKER in names or _is_rocksdb(names):
        if create and MARKER not in names:
            _write_marker(path)
        return True
    if names:
        shown = ", ".join(sorted(names)[:3]) + (f" and {len(names) - 3} more" if len(names) > 3 else "")
        raise StoreError(f"{path}: not a SEC store: the folder holds other files ({shown}); give a new or empty "
                         "folder, or a store made by sec store add")
    if not create:
        raise StoreError(f"{path}: no such store (an empty folder; create it with sec store add)")
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise StoreError(f"{path}: cannot create the store: {exc.strerror or exc}") from None
    _write_marker(path)
    return False


def _write_marker(path: str) -> None:
    from ..core.atomic import atomic_write

    atomic_write(os.path.join(path, MARKER), json.dumps({"format": "sec-store", "version": 1}) + "\n")


def _damaged(path: str, why: str) -> StoreError:
    return StoreError(f"{path}: the store is damaged or unreadable ({why}); check it with: sec store check {path}")


def _store_memory() -> int:
    from ..core.limits import _env_int

    return _env_int("SEC_STORE_MEMORY", DEFAULT_STORE_MEMORY)


def _one_line(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}"


def _guarded(path: str, fn: Callable[..., _T], *args: Any, timeout: float | None = None,
             late: Exception | None = None) -> _T:
    """``fn(*args)`` (reading the store at ``path``) in a child process, in bounded memory and time.

    A damaged RocksDB store can abort its reader (SIGABRT), or make it allocate
    gigabytes, inside the native library, where Python cannot catch it. The
    child's address space is limited to ``SEC_STORE_MEMORY`` bytes (default 8 GiB);
    however it ends, a failure is a :class:`StoreError` naming the store (or ``late``
    after ``timeout`` seconds, when given). Without ``os.fork`` (Windows) it runs here.
    """
    from ..core.child import can_fork, run_in_child

    if not can_fork():
        return fn(*args)
    limit = _store_memory()
    out = run_in_child(fn, *args, expected=(StoreError, O.OntologyError), memory=limit, timeout=timeout)
    mib = limit // 2 ** 20
    if out.kind == "ok":
        return out.value  # type: ignore[no-any-return]
    if out.kind == "raise":
        raise out.value
    if out.kind == "timeout":
        raise late or StoreError(f"{path}: reading the store took longer than {timeout:g} s")
    if out.kind == "signal":
        raise _damaged(path, f"its reader ended by {out.value}; or it needs more memory than SEC_STORE_MEMORY "
                             f"allows, {mib} MiB")
    if out.kind == "exit":
        raise _damaged(path, f"its reader ended with exit status {out.value}")
    if out.kind == "memory":
        raise _damaged(path, f"reading it needed more memory than SEC_STORE_MEMORY allows, {mib} MiB")
    raise _damaged(path, str(out.value))


def graph_iri(source: str) -> str:
    """The named graph (and base IRI) of the document read from ``source``: distinct per source."""
    ident = source if is_url(source) else os.path.abspath(source)
    return f"{CORPUS_BASE}{hashlib.sha256(ident.encode('utf-8')).hexdigest()[:32]}/"


def _stems(name: str) -> list[str]:
    """``name`` and its plain verb for an ``-ing`` form: stirring -> stir, hiding -> hide."""
    n = name.strip().replace("_", " ").lower()
    out = [n]
    if n.endswith("ing") and len(n) > 5:
        stem = n[:-3]
        out += [stem[:-1]] if len(stem) > 2 and stem[-1] == stem[-2] else []
        out += [stem, stem + "e"]
    return out


def claimed_class(name: str | None) -> str | None:
    """The IRI of the ontology class (goal category or instantiation) a name or label says, if any."""
    if not name:
        return None
    return next((iri for iri in map(O.manipulation_class, _stems(name)) if iri is not None), None)


def document_nquads(sec: Any, source: str, label: str | None = None) -> tuple[str, bytes, int]:
    """The document as N-Quads in its own named graph, with its corpus summaries: (graph IRI, data, number of quads).

    Written directly from the converter's mapping (:func:`~sec_format.converters.rdf.triples`),
    without rdflib; then ``dcterms:source``, the claim a label makes and the
    summaries of :func:`~sec_format.converters.rdf.summary_triples`.
    """
    from ..converters import rdf
    from ..core.document import to_document

    graph = graph_iri(source)
    doc = to_document(sec)
    claimed: str | None
    extra: list[tuple[str, str, Any]] = [(graph, _DCT_SOURCE, (source, None))]
    if sec.manipulation:
        claimed = O.manipulation_class(sec.manipulation)
    else:
        claimed = claimed_class(label or sec.label)
        if claimed is not None:
            extra.append((graph, _CLAIMED, claimed))
    extra.extend(rdf.summary_triples(sec, base=graph, claimed=claimed, doc=doc, recording=source))
    data, n = rdf.to_ntriples(sec, base=graph, graph=graph, extra=extra, doc=doc)
    return graph, data, n


def _convert(item: Item, in_format: str | None = None) -> tuple[str, bytes, int]:
    """Batch worker: one input file -> its N-Quads (read where it lands)."""
    from .batch import read_item

    return document_nquads(read_item(item, in_format), item.path, item.label)


@dataclass
class LoadReport:
    """What ``add`` did: documents and triples loaded, inputs that failed, seconds."""

    documents: int = 0
    triples: int = 0
    replaced: int = 0
    failed: list[tuple[str, str]] | None = None
    seconds: float = 0.0
    #: wall time during which at least one bulk load ran
    load_seconds: float = 0.0
    optimize_seconds: float = 0.0

    @property
    def triples_per_second(self) -> float:
        return self.triples / self.seconds if self.seconds else 0.0


def _open(path: str, read_only: bool = False) -> ox.Store:
    """The store at ``path`` (a folder :func:`_store_folder` accepted); damage is a :class:`StoreError`."""
    try:
        if read_only:
            if not os.path.isdir(path):
                raise StoreError(f"{path}: no such store (create it with sec store add)")
            return ox.Store.read_only(path)
        return ox.Store(path)
    except OSError as exc:
        raise StoreError(f"{path}: cannot open the store: {' '.join(str(exc).split())}") from None
    except RuntimeError as exc:  # RocksDB's "Corruption: ..."
        raise _damaged(path, _one_line(exc)) from None


def _has_ontology(st: ox.Store) -> bool:
    """Whether the default graph holds this version of the ontology."""
    return bool(st.query(f"ASK {{ <{O.ONTOLOGY_IRI}> <http://www.w3.org/2002/07/owl#versionIRI> <{O.VERSION_IRI}> }}"))


#: the ontology version a store or dataset was loaded with (its default graph), if any
_VERSION_QUERY = f"SELECT ?v WHERE {{ <{O.ONTOLOGY_IRI}> <http://www.w3.org/2002/07/owl#versionInfo> ?v }}"
_HAS_DOCUMENTS = "ASK { GRAPH ?g { ?s ?p ?o } }"


def _stale(where: str, version: str | None, has_documents: bool) -> str | None:
    """Why a store's documents cannot be used with this version, or None.

    The corpus summaries of a document are derived when it is loaded, by the
    rules of the ontology version loaded with it; the named corpus queries of
    another version read other summary terms, so their answers would silently
    leave those documents out. The documents have to be added again.
    """
    if version is None or version == O.VERSION or not has_documents:
        return None
    return (f"{where}: its documents were loaded with ontology {version}, whose corpus summaries this sec "
            f"(ontology {O.VERSION}) no longer reads; add them again into a new store "
            f"(or remove this one and add them again)")


def _solutions(st: ox.Store, query: str) -> ox.QuerySolutions:
    """The solutions of a SELECT query (typed: ``Store.query`` also returns booleans and triples)."""
    res = st.query(query)
    if not isinstance(res, ox.QuerySolutions):
        raise TypeError(f"not a SELECT query: {query[:60]!r}")
    return res


def _check_store(path: str, st: ox.Store) -> None:
    """Refuse a store whose documents carry another version's summaries (:func:`_stale`)."""
    if _has_ontology(st):
        return
    versions = [sol["v"].value for sol in _solutions(st, _VERSION_QUERY)]
    why = _stale(path, versions[0] if versions else None, bool(st.query(_HAS_DOCUMENTS)))
    if why:
        raise StoreError(why)


def _check_endpoint(url: str) -> None:
    """As :func:`_check_store`, for a server's dataset (two small queries)."""
    versions = [r["v"] for r in query_endpoint(url, _VERSION_QUERY) if r.get("v") is not None]
    if not versions or versions[0] == O.VERSION:
        return
    why = _stale(url, str(versions[0]), bool(_one(url, query_endpoint(url, _HAS_DOCUMENTS), "result")))
    if why:
        raise StoreError(why)


def _converted(items: Sequence[Item], in_format: str | None, map_options: dict[str, Any],
               failed: list[tuple[str, str]], on_error: Callable[[str, str], None] | None,
               on_diagnostics: Callable[[Sequence[Any]], None] | None = None) -> Iterator[tuple[str, bytes, int]]:
    from . import batch

    seen: set[str] = set()
    unique = [it for it in items if not (it.path in seen or seen.add(it.path))]  # type: ignore[func-returns-value]
    for outcome in batch.map(_convert, unique, shared={"in_format": in_format}, **map_options):
        if outcome.ok:
            yield outcome.value
        else:
            failed.append((outcome.path, str(outcome.error)))
            if on_error is not None:
                on_error(outcome.path, str(outcome.error))
            if on_diagnostics is not None:
                on_diagnostics(outcome.diagnostics)


class _Loader:
    """Oxigraph's bulk loader on ``threads`` blocks at once, one more waiting (memory stays bounded).

    One ``Store.bulk_load`` call parses its block and then writes it (sorting
    the quads into six indexes, one SST file each): about one core. Two calls
    at once on the same store (thread-safe; the GIL is released while they
    run) keep both cores busy: 1.6-1.9 times the rate of one on 2 cores
    (docs/scale.md). Each document is in one block, so no two loads
    touch the same graph. ``busy`` is the wall time during which a load ran.
    """

    def __init__(self, st: ox.Store, threads: int) -> None:
        self.st, self.threads = st, max(1, threads)
        self.pool = ThreadPoolExecutor(self.threads, thread_name_prefix="sec-bulk-load")
        self.pending: list[Future[None]] = []
        self.lock = threading.Lock()
        self.active = 0
        self.since = 0.0
        self.busy = 0.0

    def _load(self, data: bytes) -> None:
        with self.lock:
            if not self.active:
                self.since = time.perf_counter()
            self.active += 1
        try:
            self.st.bulk_load(input=data, format=ox.RdfFormat.N_QUADS)
        finally:
            with self.lock:
                self.active -= 1
                if not self.active:
                    self.busy += time.perf_counter() - self.since

    def submit(self, data: bytes) -> None:
        """Queue a block; waits (and raises what a load raised) while ``threads + 1`` are in flight."""
        while self.pending and (self.pending[0].done() or len(self.pending) > self.threads):
            self.pending.pop(0).result()
        self.pending.append(self.pool.submit(self._load, data))

    def close(self) -> None:
        """Wait for every block (raising what a load raised), then stop the threads."""
        try:
            for f in self.pending:
                f.result()
        finally:
            self.pool.shutdown(wait=True)


def add(path: str, items: Sequence[Item], *, in_format: str | None = None, workers: int = 1,
        scheduler: str = "local", address: str | None = None, chunk_size: int | None = None,
        on_error: Callable[[str, str], None] | None = None, optimize: bool = False,
        on_diagnostics: Callable[[Sequence[Any]], None] | None = None,
        load_threads: int = LOAD_THREADS) -> LoadReport:
    """Bulk-load SEC documents into the Oxigraph store at ``path`` (created if new), with the ontology.

    A failing input is reported (``on_error(path, message)``, ``on_diagnostics(its diagnostics)`` and the report)
    and loads nothing; the others go on. A source added again replaces its graph.
    ``load_threads``: blocks handed to Oxigraph's bulk loader at once (:class:`_Loader`).
    ``optimize``: compact the store afterwards (``Store.optimize``, which Oxigraph
    advises after a bulk load): on 10,000 SECs 90 s more, a third smaller and the
    largest corpus query more than twice as fast (docs/scale.md); its time is in
    ``optimize_seconds`` (and in ``seconds``).
    """
    report = LoadReport(failed=[])
    t0 = time.perf_counter()
    if _store_folder(path, create=True):
        _guarded(path, _check_readable, path)  # a damaged store is refused before it is written to
    try:
        return _add(path, items, report, t0, in_format=in_format, optimize=optimize, load_threads=load_threads,
                    on_error=on_error, on_diagnostics=on_diagnostics,
                    options={"workers": workers, "scheduler": scheduler, "address": address, "chunk_size": chunk_size})
    except RuntimeError as exc:  # RocksDB's "Corruption: ..." met while writing
        raise _damaged(path, _one_line(exc)) from None


def _check_readable(path: str) -> None:
    """In a child (:func:`_guarded`): the store opens, and its documents' summaries are this version's."""
    _check_store(path, _open(path, read_only=True))


def _add(path: str, items: Sequence[Item], report: LoadReport, t0: float, *, in_format: str | None,
         optimize: bool, load_threads: int, on_error: Callable[[str, str], None] | None,
         on_diagnostics: Callable[[Sequence[Any]], None] | None, options: dict[str, Any]) -> LoadReport:
    """:func:`add` on a folder checked to be a store; a re-added document replaces its graph in one
    transaction (:func:`_replace`)."""
    st = _open(path)
    _check_store(path, st)
    for g in [g for g in st.named_graphs() if isinstance(g, ox.NamedNode) and g.value.startswith(_LOADING)]:
        st.remove_graph(g)  # left by an interrupted re-add: its document still has its old graph
    if not _has_ontology(st):
        st.clear_graph(ox.DefaultGraph())  # another version, or none
        st.bulk_load(input=O.ontology_text().encode("utf-8"), format=ox.RdfFormat.TURTLE,
                     base_iri=O.ONTOLOGY_IRI, to_graph=ox.DefaultGraph())
    loader = _Loader(st, load_threads)
    block: list[bytes] = []
    size = 0
    try:
        for graph, data, n in _converted(items, in_format, options, report.failed, on_error,  # type: ignore[arg-type]
                                         on_diagnostics):
            report.documents += 1
            report.triples += n
            if st.contains_named_graph(ox.NamedNode(graph)):
                _replace(st, graph, data)
                report.replaced += 1
                continue
            block.append(data)
            size += n
            if size >= BLOCK_TRIPLES:
                loader.submit(b"".join(block))
                block, size = [], 0
        if block:
            loader.submit(b"".join(block))
    finally:
        loader.close()
    report.load_seconds = loader.busy
    st.flush()
    if optimize:
        t = time.perf_counter()
        st.optimize()
        report.optimize_seconds = time.perf_counter() - t
    report.seconds = time.perf_counter() - t0
    return report


def _replace(st: ox.Store, graph: str, data: bytes) -> None:
    """Replace a document's graph by its new quads in one transaction: a kill leaves it old or new, never gone.

    One SPARQL update, ``DROP GRAPH`` and ``INSERT DATA`` (its N-Triples are
    SPARQL triples): about as fast as removing the graph and bulk-loading it
    again. Should the update not parse the data, the new graph is bulk-loaded
    under a loading name first and moved over the old one (``MOVE``, also one
    transaction; slower).
    """
    suffix = f" <{graph}> .\n".encode("utf-8")
    triples = data.replace(suffix, b" .\n").decode("utf-8")
    try:
        st.update(f"DROP SILENT GRAPH <{graph}> ;\nINSERT DATA {{ GRAPH <{graph}> {{\n{triples}}} }}")
        return
    except SyntaxError:
        pass
    loading = _LOADING + graph[len(CORPUS_BASE):]
    st.remove_graph(ox.NamedNode(loading))
    st.bulk_load(input=data.replace(suffix, f" <{loading}> .\n".encode("utf-8")), format=ox.RdfFormat.N_QUADS)
    st.update(f"MOVE GRAPH <{loading}> TO <{graph}>")


_INFO_QUERY = """SELECT (COUNT(DISTINCT ?g) AS ?documents) WHERE { GRAPH ?g { ?c a <%sEventChain> } }""" % O.NAMESPACE


def info(path: str | None = None, *, endpoint: str | None = None) -> dict[str, Any]:
    """What a store (or a server's dataset) holds: documents, triples, ontology, size on disk."""
    if endpoint is not None:
        docs = _one(endpoint, query_endpoint(endpoint, _INFO_QUERY), "documents")
        triples = query_endpoint(endpoint, "SELECT (COUNT(*) AS ?n) WHERE { { ?s ?p ?o } UNION { GRAPH ?g { ?s ?p ?o } } }")
        return {"endpoint": endpoint, "documents": docs, "triples": _one(endpoint, triples, "n")}
    assert path is not None
    _store_folder(path, create=False)
    return _guarded(path, _info, path)


def _info(path: str) -> dict[str, Any]:
    """:func:`info` of a store, in the child :func:`_guarded` runs it in."""
    st = _open(path, read_only=True)
    docs = _rows(st.query(_INFO_QUERY), False)[0]["documents"]
    ontology_triples = len(list(st.quads_for_pattern(None, None, None, ox.DefaultGraph())))
    disk = sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(path) for f in fs)
    return {"store": os.path.abspath(path), "documents": docs, "triples": len(st),
            "ontology_triples": ontology_triples,
            "ontology_version": next((sol["v"].value for sol in _solutions(st, _VERSION_QUERY)), None),
            "summaries_current": _has_ontology(st) or not bool(st.query(_HAS_DOCUMENTS)),
            "graphs": sum(1 for _ in st.named_graphs()), "bytes_on_disk": disk}


# ------------------------------------------------------------------ queries
def _rows(result: Any, labels: bool) -> list[dict[str, Any]]:
    if isinstance(result, ox.QueryBoolean):
        return [{"result": bool(result)}]
    if isinstance(result, ox.QuerySolutions):
        names = [v.value for v in result.variables]
        convert = O._python
        return [dict(zip(names, [convert(t, labels) for t in sol])) for sol in result]  # by position: cheaper per value
    return [{"subject": O._python(t.subject, labels), "predicate": O._python(t.predicate, labels),
             "object": O._python(t.object, labels)} for t in result]


def query_store(path: str, sparql: str, *, labels: bool = False, timeout: float | None = None) -> list[dict[str, Any]]:
    """Run SPARQL over the ontology and every document of the store at ``path`` (as :func:`ontology.query`),
    stopped with a :class:`QueryError` after ``timeout`` seconds when given."""
    _store_folder(path, create=False)
    late = O.QueryError(O.late_query(timeout)) if timeout else None
    return _guarded(path, _query, path, sparql, labels, timeout=timeout or None, late=late)


def _query(path: str, sparql: str, labels: bool) -> list[dict[str, Any]]:
    """:func:`query_store` in the child :func:`_guarded` runs it in (the SERVICE guard first: its parse is
    bounded by the same time limit)."""
    O._refuse_service(sparql)
    st = _open(path, read_only=True)
    _check_store(path, st)
    try:
        return _rows(st.query(sparql, prefixes=O._PREFIXES), labels)
    except SyntaxError as exc:
        raise O.QueryError(f"bad SPARQL query: {O._one_line(exc)}") from None
    except (OSError, ValueError, TypeError, RuntimeError) as exc:
        if "Corruption" in str(exc):  # RocksDB found a damaged block while the query read it
            raise _damaged(path, _one_line(exc)) from None
        raise O.QueryError(f"SPARQL query failed: {O._one_line(exc)}") from None


#: the check's scans, counted inside Oxigraph (iterating 2 million quads in Python takes minutes)
_CHECK_GRAPHS = "SELECT ?g (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } } GROUP BY ?g"
_CHECK_PREDICATES = "SELECT ?p (COUNT(*) AS ?n) WHERE { GRAPH ?g { ?s ?p ?o } } GROUP BY ?p"
_CHECK_BY_PREDICATE = "SELECT (COUNT(*) AS ?n) WHERE { VALUES ?p { %s } GRAPH ?g { ?s ?p ?o } }"
_CHECK_DEFAULT = "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"


def check(path: str, *, timeout: float = CHECK_TIMEOUT) -> dict[str, Any]:
    """Verify the store at ``path``: every document quad read through two of its indexes, every graph listed.

    Runs in a child process in bounded memory and time (:func:`_guarded`); any
    damage, however the native library reacts to it, is a :class:`StoreError`
    naming the store. Returns what was read: quads, documents' graphs, graphs
    left by an interrupted re-add (the next ``add`` removes them), the ontology.
    """
    _store_folder(path, create=False)
    return _guarded(path, _check, path, timeout=timeout)


def _check(path: str) -> dict[str, Any]:
    """:func:`check` in the child :func:`_guarded` runs it in."""
    st = _open(path, read_only=True)

    def count(sol: Any) -> int:
        return int(sol["n"].value)

    try:
        per_graph = {sol["g"].value: count(sol) for sol in _solutions(st, _CHECK_GRAPHS)}  # graph order
        predicates = [(sol["p"], count(sol)) for sol in _solutions(st, _CHECK_PREDICATES)]
        terms = " ".join(str(p) for p, _ in predicates)
        by_predicate = sum(map(count, _solutions(st, _CHECK_BY_PREDICATE % terms))) if predicates else 0
        ontology = sum(map(count, _solutions(st, _CHECK_DEFAULT)))
        graphs = {g.value for g in st.named_graphs() if isinstance(g, ox.NamedNode)}
    except (OSError, RuntimeError, ValueError) as exc:
        raise _damaged(path, _one_line(exc)) from None
    quads = sum(per_graph.values())
    if by_predicate != quads:  # looked up by predicate: another index
        raise _damaged(path, f"its indexes disagree: {quads} quads in one order, {by_predicate} in another")
    named = set(per_graph)
    if named - graphs:
        raise _damaged(path, f"{len(named - graphs)} graphs hold quads but are not listed")
    loading = sorted(g for g in graphs if g.startswith(_LOADING))
    versions = [sol["v"].value for sol in _solutions(st, _VERSION_QUERY)]
    return {"store": os.path.abspath(path), "ok": True, "quads": quads + ontology, "ontology_triples": ontology,
            "graphs": len(graphs - set(loading)), "interrupted_loads": len(loading),
            "ontology_version": versions[0] if versions else None,
            "summaries_current": _has_ontology(st) or not named - set(loading)}


# ------------------------------------------------------------------ HTTP (SPARQL 1.1 Protocol, Graph Store)
class _NoRedirect(urllib.request.HTTPRedirectHandler):
    def redirect_request(self, req: Any, fp: Any, code: int, msg: str, headers: Any, newurl: str) -> None:
        raise urllib.error.HTTPError(req.full_url, code, f"redirect to {newurl} not followed", headers, fp)


def _check_url(url: str) -> urllib.parse.SplitResult:
    parts = urllib.parse.urlsplit(url)
    if parts.scheme not in ("http", "https") or not parts.hostname:
        raise StoreError(f"{url}: a SPARQL endpoint is an http:// or https:// URL")
    return parts


def http_timeout() -> float:
    """Seconds one HTTP request may take in all: ``SEC_HTTP_TIMEOUT`` (default :data:`HTTP_TIMEOUT`)."""
    raw = os.environ.get("SEC_HTTP_TIMEOUT", "").strip()
    if not raw:
        return HTTP_TIMEOUT
    try:
        seconds = float(raw)
    except ValueError:
        seconds = -1.0
    if not (0 < seconds < float("inf")):
        raise StoreError(f"SEC_HTTP_TIMEOUT={raw}: not a positive number of seconds")
    return seconds


class _Deadline:
    """A total time limit on one HTTP exchange: when it passes, the exchange's sockets are shut.

    A socket timeout bounds each read alone, so a server sending a byte every
    few seconds never trips it; this timer ends whatever is blocked on the
    socket (connecting, the status line, the headers, the body).
    """

    def __init__(self, seconds: float) -> None:
        self.seconds = seconds
        self.expired = False
        self._socks: list[socket.socket] = []
        self._lock = threading.Lock()
        self._timer = threading.Timer(seconds, self._expire)
        self._timer.daemon = True

    def __enter__(self) -> "_Deadline":
        self._timer.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._timer.cancel()

    def watch(self, sock: socket.socket) -> None:
        """Shut ``sock`` at the deadline (at once if it has passed)."""
        with self._lock:
            self._socks.append(sock)
            if self.expired:
                self._shut(sock)

    @staticmethod
    def _shut(sock: socket.socket) -> None:
        try:
            sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass

    def _expire(self) -> None:
        with self._lock:
            self.expired = True
            for sock in self._socks:
                self._shut(sock)


class _Watched:
    """A mixin of urllib's HTTP(S) handlers: each connection's socket is handed to the deadline."""

    deadline: _Deadline

    def do_open(self, http_class: Any, req: Any, **kwargs: Any) -> Any:
        deadline = self.deadline

        class Connection(http_class):  # type: ignore[misc, valid-type]
            def connect(self) -> None:
                super().connect()
                deadline.watch(self.sock)

        return super().do_open(Connection, req, **kwargs)  # type: ignore[misc]


class _HTTP(_Watched, urllib.request.HTTPHandler):
    pass


class _HTTPS(_Watched, urllib.request.HTTPSHandler):
    pass


class _Body:
    """The body of an answer, read through its cap (:data:`MAX_RESPONSE_BYTES`); a file for pyoxigraph's parser.

    A read past the cap raises :class:`StoreError`; the error is also kept in
    ``failure``, so that a parser which reports it in its own words is overruled.
    """

    def __init__(self, resp: Any, url: str, deadline: _Deadline) -> None:
        self.resp, self.url, self.deadline, self.total = resp, url, deadline, 0
        self.failure: StoreError | None = None

    def read(self, size: int = -1) -> bytes:
        want = MAX_RESPONSE_BYTES + 1 - self.total if size is None or size < 0 else min(size, MAX_RESPONSE_BYTES + 1)
        data = self.resp.read(max(want, 1))
        self.total += len(data)
        if self.deadline.expired:  # a shut socket reads as the end of the body
            self.failure = _late(self.url, self.deadline.seconds)
        elif self.total > MAX_RESPONSE_BYTES:
            self.failure = StoreError(f"{self.url}: the response is larger than {MAX_RESPONSE_BYTES} bytes")
        if self.failure is not None:
            raise self.failure
        return bytes(data)


def _late(url: str, seconds: float) -> StoreError:
    return StoreError(f"{url}: no complete answer within {seconds:g} s (SEC_HTTP_TIMEOUT)")


@contextlib.contextmanager
def _exchange(url: str, *, data: bytes | None = None, method: str = "GET", headers: dict[str, str] | None = None,
              timeout: float | None = None) -> Iterator[_Body]:
    """One bounded HTTP request, its answer's body to read inside the block.

    Bounded: ``timeout`` seconds in all (default :func:`http_timeout`), the
    body's size, no redirects. Anything but a complete success, a broken answer
    included (a bad status line, too many or too long headers, a bad chunked
    body), is a :class:`StoreError` naming the URL.
    """
    parts = _check_url(url)
    seconds = http_timeout() if timeout is None else timeout
    with _Deadline(seconds) as deadline:
        handlers: list[Any] = [_NoRedirect(), _HTTP(), _HTTPS()]
        handlers[1].deadline = handlers[2].deadline = deadline
        if parts.hostname in ("localhost", "127.0.0.1", "::1"):
            handlers.append(urllib.request.ProxyHandler({}))  # loopback never goes through a proxy
        opener = urllib.request.build_opener(*handlers)
        req = urllib.request.Request(url, data=data, method=method, headers=headers or {})
        try:
            with opener.open(req, timeout=seconds) as resp:
                yield _Body(resp, url, deadline)
        except StoreError:
            raise
        except urllib.error.HTTPError as exc:
            try:
                detail = " ".join(exc.read(500).decode("utf-8", "replace").split()) if exc.fp else ""
            except (OSError, http.client.HTTPException):
                detail = ""
            if deadline.expired:
                raise _late(url, seconds) from None
            raise StoreError(f"{url}: HTTP {exc.code} {exc.reason}" + (f": {detail[:300]}" if detail else "")) from None
        except (urllib.error.URLError, OSError, http.client.HTTPException) as exc:
            if deadline.expired:
                raise _late(url, seconds) from None
            if isinstance(exc, http.client.HTTPException):
                text = " ".join(str(exc).split())[:200]
                raise StoreError(f"{url}: a broken HTTP answer ({type(exc).__name__}"
                                 + (f": {text})" if text else ")")) from None
            reason = getattr(exc, "reason", exc)
            raise StoreError(f"cannot reach the SPARQL endpoint {url}: {reason}") from None


def _request(url: str, *, data: bytes | None = None, method: str = "GET", headers: dict[str, str] | None = None,
             timeout: float | None = None) -> bytes:
    """One bounded HTTP request (:func:`_exchange`): the whole body."""
    with _exchange(url, data=data, method=method, headers=headers, timeout=timeout) as body:
        return body.read()


_DECLARED = re.compile(r"^\s*PREFIX\s+([A-Za-z][\w.-]*)?:", re.IGNORECASE | re.MULTILINE)


def _with_prefixes(sparql: str) -> str:
    """The query with the predeclared prefixes it does not declare itself (servers know none)."""
    have = {m.group(1) or "" for m in _DECLARED.finditer(sparql)}
    lines = [f"PREFIX {p}: <{ns}>" for p, ns in O._PREFIXES.items() if p not in have]
    return "\n".join(lines + [sparql])


def query_endpoint(url: str, sparql: str, *, labels: bool = False, timeout: float | None = None,
                   check_timeout: float | None = None) -> list[dict[str, Any]]:
    """Run SPARQL on a SPARQL 1.1 endpoint (POST, JSON results); rows as :func:`ontology.query` gives them.

    ``timeout`` bounds each HTTP request (default ``SEC_HTTP_TIMEOUT``); ``check_timeout`` bounds the local
    SERVICE check of the query before it is sent (none by default).

    The answer is parsed as it arrives by pyoxigraph's SPARQL JSON results
    parser, which checks the format (``"boolean"`` a boolean, ``"vars"`` a list
    of names, each term well-formed) and keeps only the rows, not the text.
    """
    O.refuse_service(sparql, timeout=check_timeout)
    return _post_query(url, sparql, labels, timeout)


def _post_query(url: str, sparql: str, labels: bool, timeout: float | None) -> list[dict[str, Any]]:
    """:func:`query_endpoint` after its SERVICE check."""
    form = urllib.parse.urlencode({"query": _with_prefixes(sparql)}).encode("utf-8")
    with _exchange(url, data=form, method="POST", timeout=timeout, headers={
            "Content-Type": "application/x-www-form-urlencoded", "Accept": "application/sparql-results+json"}) as body:
        try:
            parsed = ox.parse_query_results(body, ox.QueryResultsFormat.JSON)  # type: ignore[arg-type]  # a file
            if isinstance(parsed, ox.QueryBoolean):
                return [{"result": bool(parsed)}]
            names = [v.value for v in parsed.variables]
            return [dict(zip(names, [None if t is None else O._python(t, labels) for t in sol])) for sol in parsed]
        except (SyntaxError, ValueError, OSError) as exc:
            if body.failure is not None:
                raise body.failure from None
            if isinstance(exc, SyntaxError):
                raise StoreError(f"{url}: malformed SPARQL JSON results: {O._one_line(exc)}") from None
            raise


def _one(url: str, rows: list[dict[str, Any]], key: str) -> Any:
    """The ``key`` of the only row a count or ASK query answers; :class:`StoreError` for any other answer."""
    if len(rows) != 1 or key not in rows[0]:
        raise StoreError(f"{url}: the answer has {len(rows)} rows without {key!r}, not the one row asked for")
    return rows[0][key]


def _gsp_url(url: str, graph: str | None) -> str:
    sep = "&" if "?" in url else "?"
    return f"{url}{sep}default" if graph is None else f"{url}{sep}{urllib.parse.urlencode({'graph': graph})}"


def add_to_endpoint(url: str, items: Sequence[Item], *, in_format: str | None = None, workers: int = 1,
                    scheduler: str = "local", address: str | None = None, chunk_size: int | None = None,
                    on_error: Callable[[str, str], None] | None = None, timeout: float | None = None,
                    on_diagnostics: Callable[[Sequence[Any]], None] | None = None) -> LoadReport:
    """Load documents into a server through the SPARQL 1.1 Graph Store Protocol (one ``PUT`` per graph).

    The ontology goes to the default graph (replacing it), each document to its named graph.
    """
    report = LoadReport(failed=[])
    t0 = time.perf_counter()
    _check_endpoint(url)
    _request(_gsp_url(url, None), data=O.ontology_text().encode("utf-8"), method="PUT", timeout=timeout,
             headers={"Content-Type": "text/turtle; charset=utf-8"})
    options = {"workers": workers, "scheduler": scheduler, "address": address, "chunk_size": chunk_size}
    for graph, data, n in _converted(items, in_format, options, report.failed, on_error,  # type: ignore[arg-type]
                                     on_diagnostics):
        triples = data.replace(f" <{graph}> .\n".encode("utf-8"), b" .\n")
        _request(_gsp_url(url, graph), data=triples, method="PUT", timeout=timeout,
                 headers={"Content-Type": "application/n-triples"})
        report.documents += 1
        report.triples += n
    report.seconds = time.perf_counter() - t0
    report.load_seconds = report.seconds
    return report


def run_query(sparql: str, *, store: str | None = None, endpoint: str | None = None, labels: bool = True,
              data: Sequence[str] = (), alignment: bool = False, timeout: float | None = None) -> list[dict[str, Any]]:
    """``sec query --store`` / ``--endpoint``: the query on one of them; errors as :class:`QueryError`.
    ``timeout`` bounds a store's query, and the SERVICE check of one sent to an endpoint (whose requests
    have their own limit, ``SEC_HTTP_TIMEOUT``)."""
    if (store is None) == (endpoint is None):
        raise O.QueryError("give either --store STORE or --endpoint URL")
    if data or alignment:
        raise O.QueryError("--data and --alignment query the shipped ontology; add documents with sec store add")
    try:
        if store:
            return query_store(store, sparql, labels=labels, timeout=timeout)
        O.refuse_service(sparql, timeout=timeout)  # before any request: a refused query reaches no server
        _check_endpoint(endpoint or "")
        return _post_query(endpoint or "", sparql, labels, None)
    except StoreError as exc:
        raise O.QueryError(str(exc)) from None


def named_corpus_queries() -> dict[str, str]:
    """The named queries that ask about a corpus (``corpus-*.rq``)."""
    return {k: v for k, v in O.named_queries().items() if k.startswith("corpus-")}


def items_of(paths: Iterable[str]) -> list[Item]:
    """Items from plain paths (Python callers that have no manifest)."""
    return [Item(p) for p in paths]


__all__ += ["named_corpus_queries", "items_of", "BatchError"]
