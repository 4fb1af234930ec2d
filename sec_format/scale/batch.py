"""Batch work over many inputs: on this machine, or on an existing Dask cluster.

One function, :func:`map`, runs ``func(item, **shared)`` for every item and
yields an :class:`Outcome` per item **in input order**, whichever scheduler
runs it:

* ``scheduler="local"``: a process pool of ``workers`` on this machine
  (``workers=1``: in this process, lazily, nothing pickled);
* ``scheduler="dask"``: the workers of a running ``distributed`` scheduler at
  ``address`` (``tcp://HOST:8786``).

Items travel in chunks of ``chunk_size``; a worker reads its own inputs (only
paths go out and only results come back). A failing item becomes an outcome
with ``error`` set (the path and the message), and the rest go on. At most a
window of chunks is in flight, so memory stays flat in the number of inputs.

The rest of the module is what the ``sec`` batch commands share: inputs from
arguments, globs, folder trees, manifests and fsspec URLs (:func:`collect`),
a local copy of a remote input (:func:`local_input`), per-input output names
(:func:`output_paths`) and a results file that survives a crash and resumes
(:class:`Results`, JSON Lines or Parquet).
"""

from __future__ import annotations

import contextlib
import csv
import glob
import io
import json
import os
import posixpath
import re
import shutil
import sys
import tempfile
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator, Mapping, NamedTuple, Optional, Sequence

from ..core.terminal import json_text

__all__ = ["Item", "Outcome", "BatchError", "map", "collect", "read_manifest", "is_url", "local_input",
           "output_paths", "Results", "describe_error", "error_diagnostics", "connect", "check_scheduler", "DEFAULT_TIMEOUT"]

#: seconds to wait for a Dask scheduler to answer (environment: SEC_DASK_TIMEOUT)
DEFAULT_TIMEOUT = float(os.environ.get("SEC_DASK_TIMEOUT", "10"))

_URL = re.compile(r"^[A-Za-z][A-Za-z0-9+.-]*://")
_GLOB = re.compile(r"[*?\[]")


class BatchError(Exception):
    """A batch that cannot start: an unreachable scheduler, a bad manifest, a missing extra.

    ``file`` is the input it concerns, if one (a glob that matches nothing), ``message`` the rest.
    """

    def __init__(self, message: str, file: str | None = None) -> None:
        super().__init__(f"{file}: {message}" if file else message)
        self.message, self.file = message, file


class Item(NamedTuple):
    """One input of a batch: its path or URL, the label a manifest gives it, and its output path."""

    path: str
    label: str | None = None
    output: str | None = None


@dataclass(frozen=True)
class Outcome:
    """What became of one item: its ``value``, or ``error`` (a one-line message) if it failed."""

    index: int
    item: Any
    value: Any = None
    error: str | None = None
    #: the failure as :class:`~sec_format.core.errors.Diagnostic` objects (what the CLI prints as error lines)
    diagnostics: tuple[Any, ...] = ()

    @property
    def ok(self) -> bool:
        return self.error is None

    @property
    def path(self) -> str:
        return str(getattr(self.item, "path", self.item))


def is_url(spec: str) -> bool:
    """``scheme://...`` (an fsspec URL) rather than a local path."""
    return bool(_URL.match(spec))


# ------------------------------------------------------------------ errors
def describe_error(exc: BaseException) -> str:
    """A one-line message for a failed item: the diagnostics of a SecError, else the exception."""
    from ..core.errors import SecError

    if isinstance(exc, SecError):
        return "; ".join(f"{d.location}: {d.message} [{d.code}]" for d in exc.diagnostics) or str(exc)
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.filename + ': ' if exc.filename else ''}{exc.strerror}"
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def error_diagnostics(exc: BaseException, path: str | None = None) -> tuple[Any, ...]:
    """A failed item's exception as diagnostics naming ``path``: a SecError's own, else one ``failed`` error."""
    from ..core.errors import Diagnostic, Location, SecError, Severity

    if isinstance(exc, SecError) and exc.diagnostics:
        return tuple(d.with_file(path) for d in exc.diagnostics)
    if isinstance(exc, OSError) and exc.strerror:
        return (Diagnostic("io", exc.strerror, Severity.ERROR, Location(file=exc.filename or path)),)
    return (Diagnostic("failed", describe_error(exc), Severity.ERROR, Location(file=path)),)


_Done = tuple[int, Any, Optional[str], tuple[Any, ...]]


def _run_chunk(func: Callable[..., Any], chunk: list[tuple[int, Any]], shared: Mapping[str, Any] | None
               ) -> list[_Done]:
    """Run ``func`` over one chunk where it lands (a pool process or a Dask worker)."""
    kwargs = dict(shared or {})
    out: list[_Done] = []
    for index, item in chunk:
        try:
            out.append((index, func(item, **kwargs), None, ()))
        except Exception as exc:  # one bad input must not stop the others
            path = getattr(item, "path", None)
            out.append((index, None, describe_error(exc), error_diagnostics(exc, path if isinstance(path, str) else None)))
    return out


_POOL_SHARED: Mapping[str, Any] | None = None


def _pool_init(shared: Mapping[str, Any] | None) -> None:
    global _POOL_SHARED
    _POOL_SHARED = shared


def _run_pool_chunk(func: Callable[..., Any], chunk: list[tuple[int, Any]]) -> list[_Done]:
    return _run_chunk(func, chunk, _POOL_SHARED)


# ------------------------------------------------------------------ map
def _chunks(items: Iterable[Any], size: int, taper: int = 0) -> Iterator[list[tuple[int, Any]]]:
    """Chunks of ``size`` items; with ``taper`` (the number of workers, items a sized sequence) the last
    ones shrink so that the workers finish together: each chunk at most ``1 / (2 x taper)`` of what is
    left, and at least ``size / 16`` (guided self-scheduling, Polychronopoulos and Kuck 1987)."""
    n = len(items) if taper and isinstance(items, Sequence) else None
    floor = max(1, size // 16)
    chunk: list[tuple[int, Any]] = []
    want = size if n is None else max(1, min(size, max(floor, -(-n // (2 * taper)))))
    for i, item in enumerate(items):
        chunk.append((i, item))
        if len(chunk) == want:
            yield chunk
            chunk = []
            if n is not None:
                left = n - i - 1
                want = max(1, min(size, max(floor, -(-left // (2 * taper)))))
    if chunk:
        yield chunk


#: chunks per worker and the largest chunk when --chunk-size is not given (quoted by the help and docs/scale.md)
TASKS_PER_WORKER, MAX_AUTO_CHUNK = 8, 256


def _auto_chunk(items: Iterable[Any], workers: int, scheduler: str) -> int:
    """A chunk size: about TASKS_PER_WORKER chunks per worker, at most MAX_AUTO_CHUNK items (docs/scale.md). The local pool tapers
    the last ones (a task costs it 0.3 ms); Dask does not: at 5-15 ms of scheduler time per task, the
    small chunks of a taper over 100 workers would keep its scheduler busy (bench/simulate_scale.py)."""
    n = len(items) if isinstance(items, Sequence) else None
    if n is None:
        return 32 if scheduler == "dask" else 8
    return max(1, min(MAX_AUTO_CHUNK, -(-n // (max(1, workers) * TASKS_PER_WORKER))))


def check_scheduler(scheduler: str, address: str | None) -> None:
    """:class:`BatchError` for an unknown scheduler, or Dask without the scheduler's address."""
    if scheduler not in ("local", "dask"):
        raise BatchError(f"unknown scheduler {scheduler!r}; use 'local' or 'dask'")
    if scheduler == "dask" and not address:
        raise BatchError("--scheduler dask needs the scheduler's --address, e.g. tcp://HOST:8786")


def map(func: Callable[..., Any], items: Iterable[Any], *, scheduler: str = "local", workers: int = 1,
        address: str | None = None, chunk_size: int | None = None, shared: Mapping[str, Any] | None = None,
        timeout: float = DEFAULT_TIMEOUT, window: int | None = None) -> Iterator[Outcome]:
    """``func(item, **shared)`` for every item, as :class:`Outcome` objects in input order.

    ``func`` must be importable by name (a module-level function) for
    ``workers > 1`` and for Dask; ``shared`` is sent once per worker process
    (the pool's initializer, or one broadcast ``scatter`` on Dask), not per
    item. ``workers=0`` means one per CPU. Raises :class:`BatchError` when the
    Dask scheduler cannot be reached (naming it) before any work starts.
    """
    check_scheduler(scheduler, address)
    if scheduler == "dask":
        assert address is not None
        return _map_dask(func, items, address, chunk_size, shared, timeout, window)
    if workers is None or workers < 1:
        workers = os.cpu_count() or 1
    if workers == 1:
        return _map_here(func, items, shared)
    size = chunk_size or _auto_chunk(items, workers, scheduler)
    return _map_pool(func, items, workers, size, 0 if chunk_size else workers, shared, window or 4 * workers)


def _map_here(func: Callable[..., Any], items: Iterable[Any], shared: Mapping[str, Any] | None) -> Iterator[Outcome]:
    for chunk in _chunks(items, 1):
        for index, value, error, diags in _run_chunk(func, chunk, shared):
            yield Outcome(index, chunk[0][1], value, error, diags)


def _in_order(submit: Callable[[list[tuple[int, Any]]], Any], result: Callable[[Any], list[Any]],
              chunks: Iterator[list[tuple[int, Any]]], window: int) -> Iterator[Outcome]:
    """Keep ``window`` chunks in flight and yield their outcomes in submission order."""
    pending: deque[tuple[Any, list[tuple[int, Any]]]] = deque()
    for chunk in chunks:
        pending.append((submit(chunk), chunk))
        while len(pending) >= window:
            yield from _collect(*pending.popleft(), result)
    while pending:
        yield from _collect(*pending.popleft(), result)


def _collect(future: Any, chunk: list[tuple[int, Any]], result: Callable[[Any], list[Any]]) -> Iterator[Outcome]:
    items = dict(chunk)
    try:
        done = result(future)
    except Exception as exc:  # the task itself died (a worker lost, a value that does not pickle)
        message = f"task failed: {describe_error(exc)}"
        done = [(i, None, message, ()) for i, _ in chunk]
    for index, value, error, diags in done:
        if error is not None and not diags:
            from ..core.errors import Diagnostic, Location, Severity

            path = getattr(items[index], "path", None)
            diags = (Diagnostic("failed", error, Severity.ERROR, Location(file=path if isinstance(path, str) else None)),)
        yield Outcome(index, items[index], value, error, tuple(diags))


def _map_pool(func: Callable[..., Any], items: Iterable[Any], workers: int, size: int, taper: int,
              shared: Mapping[str, Any] | None, window: int) -> Iterator[Outcome]:
    from ..core.pools import process_pool

    with process_pool(workers, initializer=_pool_init, initargs=(shared,)) as pool:
        yield from _in_order(lambda c: pool.submit(_run_pool_chunk, func, c), lambda f: f.result(),
                             _chunks(items, size, taper), window)


def connect(address: str, timeout: float = DEFAULT_TIMEOUT) -> Any:
    """A ``distributed.Client`` of the scheduler at ``address``; :class:`BatchError` naming it otherwise."""
    try:
        from distributed import Client
    except ImportError:
        raise BatchError("--scheduler dask needs Dask: pip install 'sec-format[dask]'") from None
    if not re.match(r"^(tcp|tls|inproc|ucx|ws|wss)://", address):
        address = f"tcp://{address}"
    try:
        return Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise BatchError(f"cannot reach the Dask scheduler at {address}: {' '.join(str(exc).split())}") from None


def _map_dask(func: Callable[..., Any], items: Iterable[Any], address: str, chunk_size: int | None,
              shared: Mapping[str, Any] | None, timeout: float, window: int | None) -> Iterator[Outcome]:
    client = connect(address, timeout)  # before the generator starts: an unreachable scheduler fails at once

    def run() -> Iterator[Outcome]:
        try:
            threads = sum(w.get("nthreads", 1) for w in client.scheduler_info().get("workers", {}).values()) or 1
            size = chunk_size or _auto_chunk(items, threads, "dask")
            # one future for the whole mapping (a scattered dict would use its keys as cluster-wide names)
            sent = client.scatter([dict(shared)], broadcast=True, hash=False)[0] if shared else None
            yield from _in_order(lambda c: client.submit(_run_chunk, func, c, sent, pure=False),
                                 lambda f: f.result(), _chunks(items, size), window or 4 * threads)
        finally:
            client.close()

    return run()


# ------------------------------------------------------------------ inputs
def read_manifest(path: str) -> list[Item]:
    """The items of a manifest: CSV with a ``path`` column (and optionally ``label``), or JSON Lines.

    Relative paths are taken from the manifest's folder. Errors name the file and line.
    """
    from ..core.document import read_text_file
    from ..core.errors import ReadError
    from ..core.jsonsafe import decode_json

    text = _read_text(path) if is_url(path) else read_text_file(path)
    base = "" if is_url(path) else os.path.dirname(path)
    items: list[Item] = []

    def add(p: Any, label: Any, where: str) -> None:
        if not isinstance(p, str) or not p.strip():
            raise BatchError("no path", where)
        p = p.strip()
        if not is_url(p) and not os.path.isabs(p):
            p = os.path.join(base, p)
        items.append(Item(p, None if label in (None, "") else str(label)))

    if path.lower().endswith((".jsonl", ".ndjson", ".json")):
        for n, line in enumerate(text.splitlines(), 1):
            if not line.strip():
                continue
            try:  # guarded: a line nested 100,000 deep is a bad line, not a RecursionError
                row = decode_json(line)
            except ReadError as exc:
                raise BatchError(f"not JSON ({exc.diagnostics[0].message})", f"{path}:{n}") from None
            if isinstance(row, str):
                row = {"path": row}
            if not isinstance(row, dict):
                raise BatchError("expected an object with a \"path\"", f"{path}:{n}")
            add(row.get("path"), row.get("label"), f"{path}:{n}")
        return items
    reader = csv.reader(io.StringIO(text))
    try:  # the csv module's own errors (a field over its size limit, a NUL) are a bad line too
        header = next(reader, None)
        if header is None:
            return items
        names = [h.strip().lower() for h in header]
        if "path" not in names:
            raise BatchError(f"the CSV header has no 'path' column (found: {', '.join(header)})", f"{path}:1")
        pi, li = names.index("path"), (names.index("label") if "label" in names else None)
        for n, row in enumerate(reader, 2):
            if not row or not any(c.strip() for c in row):
                continue
            if len(row) != len(names):
                raise BatchError(f"{len(row)} columns, the header has {len(names)}", f"{path}:{n}")
            add(row[pi], row[li] if li is not None else None, f"{path}:{n}")
    except csv.Error as exc:
        raise BatchError(f"not a readable CSV manifest ({exc})", f"{path}:{reader.line_num}") from None
    return items


def _read_text(url: str) -> str:
    fsspec = _fsspec()
    with fsspec.open(url, "rt", encoding="utf-8") as fh:
        return str(fh.read())


def _fsspec() -> Any:
    try:
        import fsspec
    except ImportError:
        raise BatchError("URLs need fsspec: pip install 'sec-format[dask]'") from None
    return fsspec


def _is_input_folder(path: str) -> bool:
    """A folder that is one SEC (a MANIAC recording, a folder of GraphML sheets) rather than a tree."""
    names = set(os.listdir(path))
    return "SEC.dat" in names or "GraphML.xml" in names or any(n.endswith(".graphml") for n in names)


_DECLARED = re.compile(rb'^\s*\{\s*"format"\s*:\s*"([^"\\]{1,64})"')


def other_json_format(path: str) -> str | None:
    """The ``format`` a ``.json`` file declares first when it is not ``sec`` (a ``sec-scene``, a ``sec-plan``).

    Only the first bytes are read; a file that declares nothing (or is broken) is a SEC input, so its
    problems are reported rather than skipped.
    """
    if not path.lower().endswith(".json"):
        return None
    try:
        with open(path, "rb") as fh:
            head = fh.read(256)
    except OSError:
        return None
    m = _DECLARED.match(head)
    found = m.group(1).decode("utf-8", "replace") if m else None
    return found if found not in (None, "sec") else None


def _walk(root: str, suffixes: tuple[str, ...] | None, skipped: list[str] | None = None) -> list[str]:
    """Inputs under a folder tree, sorted: files with a known suffix and recording folders (the other
    files, but hidden ones, go into ``skipped``)."""
    out: list[str] = []
    for here, dirs, files in os.walk(root):
        dirs.sort()
        keep = []
        for d in dirs:
            full = os.path.join(here, d)
            if d.startswith("."):
                continue
            if _is_input_folder(full):
                out.append(full)
            else:
                keep.append(d)
        dirs[:] = keep
        for f in sorted(files):
            if f.startswith("."):
                continue
            full = os.path.join(here, f)
            if (suffixes is None or f.lower().endswith(suffixes)) and not other_json_format(full):
                out.append(full)
            elif skipped is not None:
                skipped.append(os.path.join(here, f))
    return sorted(out)


def collect(specs: Iterable[str], manifest: str | None = None, *,
            suffixes: Iterable[str] | None = None, skipped: dict[str, list[str]] | None = None) -> list[Item]:
    """The items named by ``specs`` (paths, globs, folder trees, fsspec URLs and URL globs) and a manifest.

    A folder that is itself a SEC (a MANIAC recording) is one input; any other
    folder contributes the files under it whose names end with ``suffixes``
    (all files if None) and the recording folders in it; ``skipped`` gets, per
    folder, the files it left out. A glob or tree that matches nothing is an
    error naming it.
    """
    ends = tuple(s.lower() for s in suffixes) if suffixes is not None else None
    items: list[Item] = []
    for spec in specs:
        if is_url(spec):
            if _GLOB.search(spec.split("://", 1)[1]):
                fsspec = _fsspec()
                fs, _, paths = fsspec.get_fs_token_paths(spec)
                found = sorted(fs.unstrip_protocol(p) for p in paths)
                if not found:
                    raise BatchError("matches nothing", spec)
                items.extend(Item(p) for p in found)
            else:
                items.append(Item(spec))
        elif _GLOB.search(spec) and not os.path.exists(spec):
            found = sorted(glob.glob(spec, recursive=True))
            if not found:
                raise BatchError("matches nothing", spec)
            items.extend(Item(p) for p in found)
        elif os.path.isdir(spec) and not _is_input_folder(spec):
            left: list[str] = []
            found = _walk(spec, ends, left)
            if left and skipped is not None:
                skipped.setdefault(spec, []).extend(left)
            if not found:
                raise BatchError("the folder holds no inputs" + (f" ({', '.join(ends)})" if ends else ""), spec)
            items.extend(Item(p) for p in found)
        else:
            items.append(Item(spec))
    if manifest:
        items.extend(read_manifest(manifest))
    return items


@contextlib.contextmanager
def local_input(path: str) -> Iterator[str]:
    """A local file for ``path``: itself, or a temporary copy of an fsspec URL (removed afterwards).

    The copy keeps the URL's file name, so formats are still told from names.
    """
    if not is_url(path):
        yield path
        return
    if path.startswith("file://"):
        yield path[len("file://"):]
        return
    fsspec = _fsspec()
    name = os.path.basename(path.rstrip("/").split("://", 1)[1]) or "input"
    with tempfile.TemporaryDirectory(prefix="sec-") as tmp:
        local = os.path.join(tmp, name)
        with fsspec.open(path, "rb") as src, open(local, "wb") as dst:
            while True:
                block = src.read(1 << 20)
                if not block:
                    break
                dst.write(block)
        yield local



def read_item(item: Item, fmt: str | None = None, read: Callable[[str, str | None], Any] | None = None) -> Any:
    """The SEC of one input, local or remote (``read``: the reader, by default the converters'), errors naming
    the input as given: a URL, not the temporary copy it was read from."""
    from ..core.errors import SecError

    if read is None:
        from ..converters.registry import read as read_any

        def read(path: str, f: str | None) -> Any:
            try:
                return read_any(path, f)
            except SecError as exc:
                raise exc.with_file(path) from None

    with local_input(item.path) as local:
        try:
            return read(local, fmt)
        except SecError as exc:
            raise _renamed(exc, local, item.path) from None


def _renamed(exc: Any, local: str, original: str) -> Any:
    """``exc`` with the temporary copy's name replaced by the URL it came from."""
    if local == original:
        return exc
    import dataclasses

    from ..core.errors import Diagnostic, SecError

    new = exc.__class__.__new__(exc.__class__)
    SecError.__init__(new, [Diagnostic(d.code, d.message, d.severity, dataclasses.replace(
        d.location, file=original if d.location.file in (None, local) else d.location.file)) for d in exc.diagnostics])
    return new

def _mirrored(spec: str) -> str:
    """The part of an input's name mirrored under the output folder: no scheme, no root, no ``..``.

    ``file:///a/../src/x.json`` is ``src/x.json`` (the ``..`` resolved as the
    reader does, none left above the root), ``/data/x.json`` is ``data/x.json``.
    """
    if is_url(spec):
        return posixpath.normpath("/" + spec.split("://", 1)[1]).lstrip("/")
    return os.path.abspath(spec).lstrip(os.sep)


def _confined(out_dir: str, output: str, source: str) -> str:
    """``output`` if it resolves (symbolic links followed) inside ``out_dir``; else a :class:`BatchError`."""
    root = os.path.realpath(out_dir)
    real = os.path.realpath(output)
    if os.path.commonpath([root, real]) != root:
        raise BatchError(f"its output {output} resolves to {real}, outside the output folder {out_dir}", file=source)
    return output


def output_paths(items: Sequence[Item], out_dir: str, suffix: str) -> list[Item]:
    """The items with ``output`` set: the input's path below the inputs' common folder, under ``out_dir``.

    Mirroring the tree keeps names unique (``a/x.mcap`` and ``b/x.mcap`` give
    ``a/x.json`` and ``b/x.json``), whichever way the inputs were named. Every
    output stays inside ``out_dir`` whatever the input's spelling (a URL, ``..``,
    an absolute path): one that would resolve outside it (through a symbolic
    link in ``out_dir``) is a :class:`BatchError` naming the input.
    """
    plain = [_mirrored(it.path) for it in items]
    parents = [os.path.dirname(p.rstrip("/")) for p in plain]
    root = os.path.commonpath(parents) if parents and all(parents) else ""
    out = []
    for it, p in zip(items, plain):
        rel = os.path.relpath(p.rstrip("/"), root) if root else p.rstrip("/")
        base, ext = os.path.splitext(rel)
        if ext.lower() not in (".mcap", ".json", ".txt", ".sec", ".graphml", ".ttl", ".nt", ".jsonld", ".xml", ".dat"):
            base = rel
        out.append(it._replace(output=_confined(out_dir, os.path.join(out_dir, base + suffix), it.path)))
    return out


# ------------------------------------------------------------------ results
class Results:
    """Records of a batch, one per input, into ``path`` (``.jsonl`` or ``.parquet``) or onto a stream.

    While the batch runs, records are appended and flushed to a journal beside
    the file (``PATH.partial``); when it ends the file is written in one piece
    through :func:`sec_format.core.document.atomic_file` and the journal removed. A
    crash leaves the journal: ``resume=True`` reads it (and a finished file)
    and :meth:`done` names the inputs whose records are complete (no error).
    """

    def __init__(self, path: str | None, *, resume: bool = False, stream: Any = None,
                 order: Sequence[str] | None = None) -> None:
        self.path = path
        self.order = {p: i for i, p in enumerate(order)} if order is not None else None
        self.stream = stream
        self.previous: dict[str, dict[str, Any]] = {}
        if path is not None and not path.lower().endswith((".jsonl", ".ndjson", ".parquet")):
            raise BatchError("results are written as .jsonl or .parquet", path)
        if path is not None and path.lower().endswith(".parquet"):
            import importlib.util

            if importlib.util.find_spec("pyarrow") is None:
                raise BatchError("Parquet needs pyarrow: pip install 'sec-format[parquet]'", path)
        self.journal = f"{path}.partial" if path else None
        if resume and path is not None:
            for source in (path, self.journal):
                if source and os.path.exists(source):
                    for record in _read_records(source):
                        if "error" not in record and isinstance(record.get("path"), str):
                            self.previous[record["path"]] = record
        self._fh: Any = None
        self._last = -1  # input position of the last record written: the journal is the file while it grows
        self._as_is = self.order is not None

    def done(self, path: str) -> dict[str, Any] | None:
        """The complete record of ``path`` from an earlier run, if any."""
        return self.previous.get(path)

    def remember(self, record: dict[str, Any]) -> None:
        """Count ``record`` as complete from an earlier run (an input skipped because its output exists)."""
        self.previous[str(record["path"])] = record

    def __enter__(self) -> "Results":
        if self.journal is not None:
            self._fh = _locked_journal(self.journal, self.path or "")
            _drop_torn_line(self.journal)
            self._as_is = self._as_is and os.path.getsize(self.journal) == 0
        return self

    def write(self, record: Mapping[str, Any]) -> None:
        line = json_text(record, separators=(",", ":"), allow_nan=False, default=str)
        if self._as_is:
            k = self.order.get(str(record.get("path")), -1)  # type: ignore[union-attr]
            self._as_is = k > self._last
            self._last = k
        if self._fh is not None:
            self._fh.write(line + "\n")
            self._fh.flush()
        elif self.stream is not None:
            self.stream.write(line + "\n")
            self.stream.flush()

    def __exit__(self, exc_type: Any, *_: Any) -> None:
        if self._fh is None:
            return
        self._fh.flush()
        try:  # the journal stays locked until the file is written and the journal removed
            self._finish(exc_type)
        finally:
            self._fh.close()

    def _finish(self, exc_type: Any) -> None:
        if exc_type is not None:  # keep the journal for --resume, unless nothing is in it
            if os.path.getsize(self.journal) == 0:  # type: ignore[arg-type]
                os.unlink(self.journal)  # type: ignore[arg-type]
            return
        assert self.path is not None and self.journal is not None
        from ..core.document import atomic_file

        if self._as_is and not self.previous and not self.path.lower().endswith(".parquet"):
            # one record per input, in input order, nothing from an earlier run: the journal is the file
            # (copied as bytes: decoding and re-encoding every record would cost the client a second pass)
            with open(self.journal, "rb") as src, atomic_file(self.path) as fh:
                shutil.copyfileobj(src, fh, 1 << 20)
            os.unlink(self.journal)
            return
        records = _latest(_read_records(self.journal), self.previous)
        if self.order is not None:
            last = len(self.order)
            records.sort(key=lambda r: self.order.get(str(r.get("path")), last))  # type: ignore[union-attr]

        with atomic_file(self.path) as fh:
            if self.path.lower().endswith(".parquet"):
                _write_parquet(records, fh)
            else:
                for r in records:
                    fh.write((json_text(r, separators=(",", ":"), default=str) + "\n").encode("utf-8"))
        os.unlink(self.journal)


def _locked_journal(journal: str, path: str) -> Any:
    """The journal opened for appending under an exclusive lock; a :class:`BatchError` while another run holds it.

    Two batches writing the same ``--results`` file would interleave their
    records and remove each other's journal. The lock (``flock``, released when
    the file is closed, also by a crash) is taken on the journal itself; a lock
    won on a journal that the other run has just finished and removed is
    dropped and taken again on the new file.
    """
    try:
        import fcntl
    except ImportError:  # Windows: no advisory locks here
        return open(journal, "a", encoding="utf-8")
    while True:
        fh = open(journal, "a", encoding="utf-8")
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            fh.close()
            raise BatchError(f"another run is writing these results (its journal {journal} is locked); "
                             "wait for it to end, or give another --results file", path) from None
        try:
            same = os.path.samestat(os.fstat(fh.fileno()), os.stat(journal))
        except FileNotFoundError:
            same = False
        if same:
            return fh
        fh.close()


def _drop_torn_line(path: str) -> None:
    """Cut a journal back to its last complete line (what a killed run was writing is dropped)."""
    with open(path, "rb+") as fh:
        data = fh.read()
        fh.truncate(data.rfind(b"\n") + 1)


def _read_records(path: str) -> list[dict[str, Any]]:
    """Complete records of a JSON Lines or Parquet results file (a torn last line is dropped)."""
    from ..core.jsonsafe import decode_json

    if path.lower().endswith(".parquet"):
        return _read_parquet(path)
    out = []
    with open(path, encoding="utf-8", errors="replace") as fh:
        for line in fh:
            if not line.endswith("\n"):
                break
            try:  # guarded: a line nested 100,000 deep is a bad line, not a RecursionError
                rec = decode_json(line)
            except ValueError:
                continue
            if isinstance(rec, dict):
                out.append(rec)
    return out


def _parquet() -> Any:
    """``pyarrow.parquet``, with Arrow's allocator set to the system's unless the user chose one.

    Arrow's default (mimalloc) reserves about 1 GiB of address space on first use: under a memory
    limit (``ulimit -v``, a batch worker's cap) that left too little for the inputs read after a
    ``--resume`` read the results file, and every input failed with MemoryError. Results files are
    small, so the system allocator costs nothing here.
    """
    if "pyarrow" not in sys.modules:
        os.environ.setdefault("ARROW_DEFAULT_MEMORY_POOL", "system")
    import pyarrow.parquet as pq

    return pq


def _read_parquet(path: str) -> list[dict[str, Any]]:
    """The records of a Parquet results file; a damaged or oversized one is a :class:`BatchError` naming it.

    The row groups' declared (uncompressed) size is checked against ``SEC_MAX_BYTES``
    before anything is decoded, so a damaged length field cannot make the reader
    claim the memory the batch's inputs need.
    """
    from ..core.jsonsafe import decode_json
    from ..core.limits import max_bytes

    try:
        pf = _parquet().ParquetFile(path)
        meta = pf.metadata
        size = sum(meta.row_group(i).total_byte_size for i in range(meta.num_row_groups))
        if size > max_bytes():
            raise BatchError(f"the results file declares {size} bytes of records, more than the limit of "
                             f"{max_bytes()} (set SEC_MAX_BYTES to raise it); damaged?", path)
        table = pf.read()
        nested = set(decode_json((table.schema.metadata or {}).get(_JSON_COLUMNS, b"[]")))
        return [{k: decode_json(v) if k in nested else _unescaped(v) for k, v in r.items() if v is not None}
                for r in table.to_pylist()]
    except BatchError:
        raise
    except Exception as exc:  # MemoryError too; pyarrow raises OSError, ArrowInvalid, UnicodeDecodeError, ...
        raise BatchError(f"not a readable Parquet results file ({' '.join(str(exc).split())[:200]}); "
                         "remove it or give another --results file", path) from None


def _latest(journal: list[dict[str, Any]], previous: Mapping[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """One record per path: the last one written, earlier complete records first where nothing newer came."""
    by_path: dict[str, dict[str, Any]] = dict(previous)
    order = list(previous)
    for r in journal:
        p = str(r.get("path"))
        if p not in by_path:
            order.append(p)
        if "error" not in r or "error" in by_path.get(p, {"error": 1}):
            by_path[p] = r
    return [by_path[p] for p in order]


#: Parquet schema metadata key: the columns that hold JSON text (nested fields)
_JSON_COLUMNS = b"sec.json_columns"
_SURROGATE = re.compile("[\ud800-\udfff]")
_SURROGATE_ESCAPE = re.compile(r"\\u(d[89a-f][0-9a-f]{2})")


def _escaped(value: Any) -> Any:
    """A string Parquet (UTF-8 only) can hold: the lone surrogates of a non-UTF-8 file name as ``\\udcNN``."""
    return _SURROGATE.sub(lambda m: f"\\u{ord(m.group()):04x}", value) if isinstance(value, str) else value


def _unescaped(value: Any) -> Any:
    """:func:`_escaped` undone: the path read back is the one the run was given (``--resume`` matches it)."""
    return _SURROGATE_ESCAPE.sub(lambda m: chr(int(m.group(1), 16)), value) if isinstance(value, str) else value


def _write_parquet(records: list[dict[str, Any]], fh: Any) -> None:
    """Records as a Parquet table: scalar fields as typed columns, nested ones as JSON text.

    The JSON columns are named in the schema metadata (``sec.json_columns``).
    """
    pq = _parquet()
    import pyarrow as pa

    names: dict[str, None] = {}
    for r in records:
        names.update(dict.fromkeys(r))
    columns = {}
    nested = []
    for name in names:
        values = [_escaped(r.get(name)) for r in records]
        if any(isinstance(v, (dict, list)) for v in values):
            columns[name] = pa.array([None if v is None else json_text(v)
                                      for v in values], pa.string())
            nested.append(name)
            continue
        try:
            columns[name] = pa.array(values)
        except (pa.ArrowInvalid, pa.ArrowTypeError):
            columns[name] = pa.array([None if v is None else str(v) for v in values], pa.string())
    table = pa.table(columns).replace_schema_metadata({_JSON_COLUMNS: json.dumps(nested).encode("utf-8")})
    pq.write_table(table, fh)

