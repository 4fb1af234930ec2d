"""``sec store add | info | check``: SEC corpora in an Oxigraph store on disk or on a SPARQL 1.1 server.

Queries over a store go through ``sec query --store STORE`` / ``--endpoint URL``
(:mod:`sec_format.commands.ontology`); all the work is in :mod:`sec_format.scale.store`.
"""

from __future__ import annotations

import sys
from typing import Any

import click

from ..core.terminal import escape, json_text
from ._group import group
from ._common import (EXIT_OK, EXIT_UNREADABLE, complete_formats, echo_diagnostics, epilog, fail, format_option,
                      handle_errors)
from .core import FORMAT_HELP


@group(epilog=epilog("sec store add corpus.oxi tests/data/fundamental", "sec store info corpus.oxi",
                    "sec store check corpus.oxi"))
def store() -> None:
    """Corpora of SECs in a SPARQL store: one named graph per document, the ontology beside them."""


@store.command("add", epilog=epilog("sec store add corpus.oxi 'runs/**/*.json'",
                                    "sec store add corpus.oxi --manifest recordings.csv --workers 0 --optimize",
                                    "sec store add --endpoint http://127.0.0.1:3030/ds runs/"))
@click.argument("paths", nargs=-1, metavar="[STORE] FILES...")
@click.option("--endpoint", metavar="URL",
              help="Load into a server through the SPARQL 1.1 Graph Store protocol (e.g. http://HOST:3030/ds) "
                   "instead of a STORE folder.")
@click.option("--manifest", metavar="FILE", help="Inputs from a CSV (path,label) or JSON Lines file; labels "
                                                "that name a manipulation become the claimed manipulation.")
@click.option("--from", "in_format", metavar="FORMAT", shell_complete=complete_formats("reader"),
              help=f"Input format: {FORMAT_HELP}.")
@click.option("--workers", type=click.IntRange(min=0), default=1, show_default=True,
              help="Processes converting documents (0: one per CPU).")
@click.option("--scheduler", type=click.Choice(["local", "dask"]), default="local", show_default=True,
              help="Convert on this machine or on a Dask cluster (--address).")
@click.option("--address", metavar="URL", help="The Dask scheduler, e.g. tcp://HOST:8786.")
@click.option("--load-threads", type=click.IntRange(min=1), default=2, show_default=True,
              help="Blocks Oxigraph's bulk loader writes at once (each about one core).")
@click.option("--optimize", is_flag=True, help="Compact the store after loading (Oxigraph's optimize): slower "
                                              "to load, faster and smaller to query (docs/scale.md).")
@click.option("-q", "--quiet", is_flag=True, help="No summary line.")
@handle_errors
def add(paths: tuple[str, ...], endpoint: str | None, manifest: str | None, in_format: str | None, workers: int,
        scheduler: str, address: str | None, load_threads: int, optimize: bool, quiet: bool) -> None:
    """Bulk-load SEC documents (files, globs, folders) and the ontology into STORE (created if new)."""
    from ..scale.batch import BatchError, collect
    from ._batch import sec_suffixes
    from ..scale import store as S

    target, files = (endpoint, list(paths)) if endpoint else (paths[0] if paths else None, list(paths[1:]))
    if target is None:
        raise click.UsageError("give the STORE folder (or --endpoint URL) and the files to add")
    try:
        items = collect(files, manifest, suffixes=sec_suffixes())
        if not items:
            raise click.UsageError("no files to add: give FILES, a glob, a folder or --manifest FILE")
        if endpoint and optimize:
            raise click.UsageError("--optimize compacts a STORE folder; a server manages its own storage")
        common: dict[str, Any] = {"in_format": in_format, "workers": workers, "scheduler": scheduler,
                                  "address": address, "on_diagnostics": echo_diagnostics}
        report = (S.add_to_endpoint(target, items, **common) if endpoint
                  else S.add(target, items, optimize=optimize, load_threads=load_threads, **common))
    except (S.StoreError, BatchError) as exc:
        fail(str(exc))
        return
    if not quiet:
        replaced = f" ({report.replaced} replaced)" if report.replaced else ""
        failed = f"; {len(report.failed or [])} failed" if report.failed else ""
        click.echo(f"{escape(target)}: added {report.documents} documents{replaced}, {report.triples} triples in "
                   f"{report.seconds:.2f} s ({report.triples_per_second:,.0f} triples/s){failed}", err=True)
    sys.exit(EXIT_UNREADABLE if report.failed else EXIT_OK)


@store.command("info", epilog=epilog("sec store info corpus.oxi", "sec store info --endpoint http://127.0.0.1:3030/ds --format json"))
@click.argument("path", required=False, metavar="STORE")
@click.option("--endpoint", metavar="URL", help="Ask a SPARQL 1.1 endpoint instead of a STORE folder.")
@format_option("text", "json")
@handle_errors
def info(path: str | None, endpoint: str | None, out_format: str) -> None:
    """What a store holds: documents, triples, the ontology's version, size on disk."""
    from ..scale import store as S

    if (path is None) == (endpoint is None):
        raise click.UsageError("give a STORE folder or --endpoint URL")
    _report(lambda: S.info(path, endpoint=endpoint), out_format)


def _report(ask: Any, out_format: str) -> None:
    """What ``ask()`` returns, as JSON or one ``key value`` line each; a :class:`StoreError` is exit 2."""
    from ..scale import store as S

    try:
        data = ask()
    except S.StoreError as exc:
        fail(str(exc))
        return
    if out_format == "json":
        click.echo(json_text(data, indent=2))
        return
    for key, value in data.items():
        click.echo(f"{key.replace('_', ' '):<18} {escape(value)}")


@store.command("check", epilog=epilog("sec store check corpus.oxi", "sec store check corpus.oxi --format json"))
@click.argument("path", metavar="STORE")
@click.option("--timeout", type=click.FloatRange(min=1.0), default=600.0, show_default=True,
              help="Seconds the verification may take.")
@format_option("text", "json")
@handle_errors
def check(path: str, timeout: float, out_format: str) -> None:
    """Verify a store: read every quad through two of its indexes, in a child process with a memory limit
    (SEC_STORE_MEMORY bytes); a damaged store exits with status 2, naming it."""
    from ..scale import store as S

    _report(lambda: S.check(path, timeout=timeout), out_format)
