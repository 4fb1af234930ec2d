"""``sec ontology info | check | export`` and ``sec query``.

Queries run on pyoxigraph (see :mod:`sec_format.ontology.access` for why); only
``export --format jsonld`` and ``--data`` files in RDF syntaxes need rdflib,
and only ``check`` starts Java (HermiT through owlready2).
"""

from __future__ import annotations

import csv
import io
import json
import os
import sys
from typing import Any, cast

import click

from ..core.terminal import escape, json_text
from ._group import group
from ._common import (EXIT_INVALID, EXIT_OK, EXIT_UNREADABLE, EXIT_USAGE, deprecated_option, epilog, fail,
                      format_option, handle_errors, note_input, read_sec)

_RDF_EXTENSIONS = {".ttl": "turtle", ".nt": "nt", ".jsonld": "json-ld", ".json-ld": "json-ld", ".rdf": "xml",
                   ".owl": "xml", ".n3": "n3", ".trig": "trig", ".nq": "nquads"}


@group(epilog=epilog("sec ontology info", "sec ontology check --only report", "sec ontology export --format nt -o sec.nt"))
def ontology() -> None:
    """The manipulation ontology: summary, reasoner check, export."""


@ontology.command(epilog=epilog("sec ontology info", "sec ontology info --format json"))
@format_option("text", "json")
@handle_errors
def info(out_format: str) -> None:
    """Print the ontology's IRI, version, files and what it contains."""
    from ..ontology import access as O

    counts = O.query("""SELECT
        (COUNT(DISTINCT ?c) AS ?classes) (COUNT(DISTINCT ?p) AS ?properties) (COUNT(DISTINCT ?i) AS ?individuals) WHERE {
          { ?c a owl:Class FILTER(isIRI(?c)) } UNION
          { ?p a ?pt FILTER(?pt IN (owl:ObjectProperty, owl:DatatypeProperty, owl:AnnotationProperty) && STRSTARTS(STR(?p), STR(sec:))) }
          UNION { ?i a owl:NamedIndividual } }""")[0]
    triples = O.query("SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }")[0]["n"]
    title = O.query(f"SELECT ?t WHERE {{ <{O.ONTOLOGY_IRI}> dcterms:title ?t }}")[0]["t"]
    data: dict[str, Any] = {
        "iri": O.ONTOLOGY_IRI,
        "version_iri": O.VERSION_IRI,
        "version": O.VERSION,
        "title": title,
        "triples": triples,
        **counts,
        "types": 3,
        "goal_categories": len(O.goal_categories()),
        "instantiations": len(O.instantiations()),
        "prototypes": len(O.prototypes()),
        "files": {role: str(O.path(role)) for role in O.FILES},
        "named_queries": list(O.named_queries()),
    }
    if out_format == "json":
        click.echo(json.dumps(data, indent=2, ensure_ascii=False))
        return
    click.echo(f"{data['title']}")
    click.echo(f"  IRI          {data['iri']}")
    click.echo(f"  version      {data['version']} ({data['version_iri']})")
    click.echo(f"  contents     {data['triples']} triples; {data['classes']} classes, {data['properties']} properties, "
               f"{data['individuals']} named individuals")
    click.echo(f"  tree         3 types, {data['goal_categories']} goal categories, "
               f"{data['instantiations']} instantiations, {data['prototypes']} prototype SECs")
    for role, p in data["files"].items():
        click.echo(f"  {role:<12} {p}")
    click.echo(f"  queries      {', '.join(data['named_queries'])}")


@ontology.command(epilog=epilog("sec ontology check", "sec ontology check --only report --only queries --format json"))
@click.option("--alignment/--no-alignment", default=True, show_default=True,
              help="Include the SOMA alignment module.")
@click.option("--only", "only", multiple=True, type=click.Choice(["reasoner", "profile", "report", "queries", "soma"]),
              help="Run only these checks (repeatable); default all.")
@click.option("--soma", "soma_dir", metavar="DIR", type=click.Path(file_okay=False),
              help="Folder with SOMA.owl and DUL.owl (RDF/XML) for the soma check; default: the catalog's local "
                   "copy, or $SEC_SOMA_DIR.")
@click.option("--soma-reasoner", type=click.Choice(["elk", "hermit"]), default="elk", show_default=True,
              help="Reasoner of the soma check (HermiT takes minutes on SOMA).")
@click.option("--soma-rounds", type=click.IntRange(1, 50), default=1, show_default=True,
              help="Alternating runs (SOMA alone, SOMA with sec) of the soma check.")
@format_option("text", "json")
@handle_errors
def check(alignment: bool, only: tuple[str, ...], soma_dir: str | None, soma_reasoner: str, soma_rounds: int,
          out_format: str) -> None:
    """Check the ontology as a release: HermiT, OWL 2 DL profile, term report, query engines, SOMA.

    reasoner: HermiT through owlready2 (consistency, unsatisfiable classes; needs Java).
    profile: the OWL API's OWL 2 DL profile checker (needs a JDK; Maven fetches
    the OWL API once into ~/.cache/sec). report: ROBOT-style missing or duplicate
    labels and definitions, missing rdfs:isDefinedBy. queries: every named query
    gives the same rows in pyoxigraph and rdflib. soma: classification time of
    SOMA + DUL + sec + the alignment over SOMA + DUL alone (at most 1.5), with ELK
    or HermiT through the OWL API; skipped when SOMA is absent and not asked for.
    Exits 1 when a check fails, 2 when a check cannot run.
    """
    from ..ontology import access as O
    from ..ontology import checks as C

    wanted = only or ("reasoner", "profile", "report", "queries", "soma")
    results: dict[str, dict[str, Any]] = {}
    failed = unavailable = False
    for name in wanted:
        try:
            if name == "soma" and soma_dir is None and "soma" not in only and C.find_soma() is None:
                results[name] = {"ok": None, "skipped": True,
                                 "summary": "SOMA classification: skipped, SOMA is not present (no local copy for "
                                            "the catalog; --soma DIR or SEC_SOMA_DIR)"}
                continue
            if name == "soma":
                t = C.soma_classification(soma_dir, reasoner=soma_reasoner, rounds=soma_rounds)
                unsat = (f"; {t.unsatisfiable_with_sec - t.unsatisfiable_soma} more unsatisfiable classes"
                         if t.unsatisfiable_with_sec != t.unsatisfiable_soma else "")
                results[name] = {"ok": t.ok, "reasoner": t.reasoner, "soma_cpu_seconds": [round(x, 3) for x in t.soma],
                                 "with_sec_cpu_seconds": [round(x, 3) for x in t.with_sec],
                                 "soma_wall_seconds": [round(x, 3) for x in t.soma_wall],
                                 "with_sec_wall_seconds": [round(x, 3) for x in t.with_sec_wall],
                                 "consistent": t.consistent,
                                 "ratio_median": round(t.ratio_median, 3), "ratio_min": round(t.ratio_min, 3),
                                 "limit": C.SOMA_RATIO_LIMIT, "directory": t.directory,
                                 "with_sec_files": list(t.sec_files),
                                 "summary": f"SOMA classification ({t.reasoner}): with sec {t.ratio_median:.2f}x SOMA "
                                            f"alone (limit {C.SOMA_RATIO_LIMIT}x; median of {len(t.soma)}: "
                                            f"{t.median_with_sec:.2f} s vs {t.median_soma:.2f} s CPU"
                                            + (f"; sec side: {' + '.join(t.sec_files)}" if t.sec_files else "")
                                            + f"){'' if t.consistent else '; INCONSISTENT'}{unsat}"}
            elif name == "reasoner":
                r = O.check_consistency(alignment=alignment)
                results[name] = {"ok": r.ok, "consistent": r.consistent, "unsatisfiable": list(r.unsatisfiable),
                                 "seconds": round(r.seconds, 2), "summary": f"HermiT: {r.message}"}
            elif name == "profile":
                p = C.profile_check(alignment=alignment)
                results[name] = {"ok": p.ok, "violations": list(p.violations), "kinds": p.kinds, "axioms": p.axioms,
                                 "summary": f"OWL API {C.OWLAPI_VERSION} OWL 2 DL profile: {len(p.violations)} "
                                            f"violations in {p.axioms} axioms"}
            elif name == "report":
                entries = C.term_report(O.graph(alignment=False))
                errors = [e for e in entries if e.level == "ERROR"]
                results[name] = {"ok": not errors, "errors": len(errors), "warnings": len(entries) - len(errors),
                                 "entries": [e.__dict__ for e in entries],
                                 "summary": f"term report: {len(errors)} errors, {len(entries) - len(errors)} warnings"}
            else:
                differ = C.compare_query_engines()
                results[name] = {"ok": not differ, "differ": {k: list(v) for k, v in differ.items()},
                                 "queries": len(O.named_queries()),
                                 "summary": f"named queries: {len(O.named_queries()) - len(differ)} of "
                                            f"{len(O.named_queries())} agree in pyoxigraph and rdflib"}
        except O.OntologyError as exc:
            results[name] = {"ok": None, "error": str(exc), "summary": f"{name}: could not run: {exc}"}
            unavailable = True
            continue
        failed |= not results[name]["ok"]
    if out_format == "json":
        click.echo(json.dumps({"ok": not failed and not unavailable, "checks": results}, indent=2, ensure_ascii=False))
    else:
        for name, res in results.items():
            mark = "ok  " if res["ok"] else ("FAIL" if res["ok"] is False else ("skip" if res.get("skipped") else "n/a "))
            click.echo(f"{mark} {res['summary']}")
            details = ([f"unsatisfiable class: {iri}" for iri in res.get("unsatisfiable", [])] or
                       res.get("violations") or
                       [f"{e['level']} {e['rule']} {e['subject']} {e['value']}".rstrip()
                        for e in res.get("entries", []) if e["level"] == "ERROR"] or
                       [f"{k}: {v[0]} rows in pyoxigraph, {v[1]} in rdflib" for k, v in res.get("differ", {}).items()])
            for line in details[:20]:
                click.echo(f"     {line}")
    sys.exit(EXIT_INVALID if failed else (EXIT_UNREADABLE if unavailable else EXIT_OK))


def _export_text(fmt: str, alignment: bool) -> str:
    """The ontology serialised as ``fmt`` (turtle, xml, nt, jsonld): sec.ttl and its individuals module as one graph."""
    from ..ontology import access as O

    if fmt == "turtle" and not alignment:
        return O.ontology_text()
    if fmt == "xml" and not alignment:
        from ..ontology.build import rdfxml_from_turtle

        return rdfxml_from_turtle(O.ontology_text())
    if fmt == "nt":
        import pyoxigraph as ox

        # pyoxigraph's stub types dump() as bytes | None; without an output it always returns the bytes
        raw = cast(bytes, O.store(alignment).dump(format=ox.RdfFormat.N_TRIPLES, from_graph=ox.DefaultGraph()))
        return "".join(sorted(raw.decode("utf-8").splitlines(keepends=True)))
    g = O.graph(alignment)
    if fmt == "jsonld":
        context = {p: ns for p, ns in O._PREFIXES.items()}
        out = g.serialize(format="json-ld", context=context, auto_compact=True)
    else:
        out = g.serialize(format={"turtle": "turtle", "xml": "xml"}[fmt])
    return out if isinstance(out, str) else out.decode("utf-8")


@ontology.command(epilog=epilog("sec ontology export -o sec.ttl", "sec ontology export --format jsonld --alignment > sec.jsonld"))
@click.option("--format", "fmt", type=click.Choice(["turtle", "xml", "nt", "jsonld"]), default="turtle",
              show_default=True, help="Serialisation.")
@click.option("-o", "--output", type=click.Path(dir_okay=False, writable=True), help="Write here instead of stdout.")
@click.option("--alignment", is_flag=True, help="Merge in the SOMA alignment module.")
@handle_errors
def export(fmt: str, output: str | None, alignment: bool) -> None:
    """Write the ontology as Turtle, RDF/XML, N-Triples or JSON-LD."""
    data = _export_text(fmt, alignment)
    if output:
        from ..core.document import atomic_write

        atomic_write(output, data)
    else:
        click.echo(data, nl=not data.endswith("\n"))


# ---------------------------------------------------------------------------- query
def _data_graphs(files: tuple[str, ...]) -> list[Any]:
    """Each --data file as query data: RDF files checked and passed as N-Triples, SEC documents converted."""
    from ..converters.rdf import rdf_text_to_ntriples, sec_to_graph
    from ..core.document import read_text_file

    graphs: list[Any] = []
    for path in files:
        ext = os.path.splitext(path)[1].lower()
        if ext in _RDF_EXTENSIONS:
            graphs.append(rdf_text_to_ntriples(read_text_file(path), _RDF_EXTENSIONS[ext], file=path))
        else:
            graphs.append(sec_to_graph(read_sec(path)))
    return graphs


def _cell(value: Any, terminal: bool = True) -> str:
    """A value as text; on a terminal with its control characters escaped."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return escape(value) if terminal else str(value)


def _render(rows: list[dict[str, Any]], fmt: str) -> str:
    if fmt == "json":
        return json_text(rows, indent=2) + "\n"
    columns = list(rows[0]) if rows else []
    if fmt == "csv":
        buf = io.StringIO()
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(columns)
        for r in rows:
            writer.writerow([_cell(r[c], sys.stdout.isatty()) for c in columns])
        return buf.getvalue()
    if not rows:
        return "(no results)\n"
    widths = {c: max(len(c), *(len(_cell(r[c])) for r in rows)) for c in columns}
    lines = ["  ".join(c.ljust(widths[c]) for c in columns).rstrip(),
             "  ".join("-" * widths[c] for c in columns)]
    lines += ["  ".join(_cell(r[c]).ljust(widths[c]) for c in columns).rstrip() for r in rows]
    return "\n".join(lines) + "\n"


def _complete_query_names(ctx: click.Context, param: click.Parameter, incomplete: str) -> list[Any]:
    """Shell completion of ``--name``: the named queries shipped with the ontology, with their first comment."""
    from click.shell_completion import CompletionItem

    from ..ontology import access as O

    return [CompletionItem(n, help=_first_comment(body)) for n, body in sorted(O.named_queries().items())
            if n.startswith(incomplete)]


def _first_comment(sparql: str) -> str:
    """What a named query says it does: its first ``#`` line."""
    return next((ln[1:].strip() for ln in sparql.splitlines() if ln.startswith("#")), "")


@click.command(epilog=epilog("sec query --list", "sec query --name time-inverses",
                             "sec query 'SELECT ?c WHERE { ?c rdfs:subClassOf sec:Manipulation }' --format csv",
                             "sec query --store corpus.oxi --name corpus-goal-categories"))
@click.argument("sparql", required=False)
@click.option("--name", help="Run a named query shipped with the ontology (see --list).",
              shell_complete=_complete_query_names)
@deprecated_option("-n", "--name", "name")
@click.option("--list", "list_queries", is_flag=True, help="List the named queries and exit.")
@click.option("-d", "--data", "data", multiple=True, type=click.Path(exists=True, dir_okay=False),
              help="Add a SEC document (any readable format) or an RDF file as instance data; repeatable.")
@format_option("text", "json", "csv", dest="fmt", deprecated={"table": "text"},
               help="Print a text table, JSON (a list of rows) or CSV.")
@click.option("--iris", is_flag=True, help="Print IRIs instead of labels.")
@click.option("--alignment", is_flag=True, help="Include the SOMA alignment module.")
@click.option("--store", "store_path", metavar="STORE", help="Query a corpus store (sec store add) with the ontology.")
@click.option("--endpoint", metavar="URL", help="Query a SPARQL 1.1 endpoint (JSON results) instead.")
@click.option("--timeout", type=click.FloatRange(min=0.0), default=None, metavar="SECONDS",
              help="Stop a query still running after SECONDS (default: SEC_QUERY_TIMEOUT, 60; 0: no limit).")
@handle_errors
def query(sparql: str | None, name: str | None, list_queries: bool, data: tuple[str, ...], fmt: str,
          iris: bool, alignment: bool, store_path: str | None, endpoint: str | None, timeout: float | None) -> None:
    """Run SPARQL on the ontology: a query string, a .rq file, or --name NAME.

    Prefixes sec (also as secmo), rdf, rdfs, owl, xsd, skos, dcterms, soma and dul are predeclared.
    Values are printed as labels (use --iris for IRIs).
    """
    from ..ontology import access as O

    if list_queries:
        for qname, body in O.named_queries().items():
            click.echo(f"{qname:<26} {_first_comment(body)}")
        return
    if (sparql is None) == (name is None):
        fail("give either a SPARQL query (text or .rq file) or --name NAME (see --list)", EXIT_USAGE)
    if name is not None:
        text = O.named_query(name)
    else:
        assert sparql is not None
        if sparql.endswith(".rq") or (os.path.isfile(sparql) and not sparql.lstrip().upper().startswith(
                ("SELECT", "ASK", "CONSTRUCT", "DESCRIBE", "PREFIX", "BASE"))):
            try:
                with open(sparql, encoding="utf-8") as fh:
                    text = fh.read()
            except OSError as exc:
                note_input(sparql)
                fail(f"cannot read: {exc.strerror or exc}", file=sparql, diag_code="unreadable")
                return
        else:
            text = sparql
    if timeout is None:
        from ..core.limits import query_timeout

        timeout = float(query_timeout())
    if store_path or endpoint:
        from ..scale.store import run_query

        rows = run_query(text, store=store_path, endpoint=endpoint, labels=not iris, data=data, alignment=alignment,
                         timeout=timeout)
        click.echo(_render(rows, fmt), nl=False)
        return
    graphs = _data_graphs(data) if data else []
    rows = O.query(text, labels=not iris, data=graphs, alignment=alignment, timeout=timeout)
    click.echo(_render(rows, fmt), nl=False)
