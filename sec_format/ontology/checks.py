"""Independent checks of the shipped ontology: OWL 2 DL profile, term report, query agreement.

These are the checks a reviewer runs with the field's own tools, kept runnable
from the project (``sec ontology check``, ``tests/test_ontology_release.py``):

* :func:`profile_check` runs the OWL API's ``OWL2DLProfile`` (the checker
  behind ROBOT ``validate-profile --profile DL``) on ``sec.owl`` and the
  alignment. It needs Java and, the first time, Maven to fetch the OWL API into
  ``~/.cache/sec/owlapi-<version>`` (``SEC_CACHE`` moves it); the Java program
  and the POM ship in ``ontology/profile/``.
* :func:`term_report` is a ROBOT ``report``-style pass over the terms of our
  namespace: missing or duplicate labels and definitions, missing
  ``rdfs:isDefinedBy``; pure Python over rdflib.
* :func:`compare_query_engines` runs every named query in pyoxigraph and in
  rdflib's SPARQL engine on the same data and lists the queries whose rows differ.

The reasoner check itself (HermiT through owlready2) is
:func:`sec_format.ontology.access.check_consistency`.
"""

from __future__ import annotations

import warnings

import os
import shutil
import subprocess
import tempfile
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

from . import access as O

__all__ = ["OWLAPI_VERSION", "IAO_DEFINITION", "ReportEntry", "ProfileReport", "term_report", "profile_check",
           "compare_query_engines", "owlapi_home"]

OWLAPI_VERSION = "5.5.1"
_RDFS = "http://www.w3.org/2000/01/rdf-schema#"
_OWL = "http://www.w3.org/2002/07/owl#"
_SKOS_DEF = "http://www.w3.org/2004/02/skos/core#definition"
#: the definition property ROBOT ``report`` and the OBO tools read (IAO "definition")
IAO_DEFINITION = "http://purl.obolibrary.org/obo/IAO_0000115"


@dataclass(frozen=True)
class ReportEntry:
    """One finding of :func:`term_report`, as ROBOT ``report`` names them."""

    level: str  # "ERROR" or "WARN"
    rule: str  # missing_label, duplicate_label, missing_definition, duplicate_definition, ...
    subject: str
    value: str = ""


@dataclass(frozen=True)
class ProfileReport:
    """What the OWL API's OWL 2 DL profile checker said."""

    violations: tuple[str, ...]
    axioms: int
    seconds: float = 0.0
    kinds: dict[str, int] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.violations


# --------------------------------------------------------------------- term report
def _terms(g: Any) -> list[str]:
    """IRIs of the sec namespace that are declared classes, properties or named individuals."""
    from rdflib import RDF, URIRef

    kinds = [URIRef(_OWL + k) for k in ("Class", "ObjectProperty", "DatatypeProperty", "AnnotationProperty",
                                        "NamedIndividual")]
    out = {str(s) for k in kinds for s in g.subjects(RDF.type, k)
           if isinstance(s, URIRef) and str(s).startswith(O.NAMESPACE)}
    return sorted(out)


def term_report(graph: Any | None = None) -> list[ReportEntry]:
    """ROBOT-``report``-style findings over the terms of the sec namespace (errors first).

    Errors: a term without an English ``rdfs:label``, two English labels on one
    term, one label shared by several terms, a term without ``rdfs:isDefinedBy``,
    a deprecated term whose label does not start with "obsolete" (ROBOT's
    ``missing_obsolete_label``). Warnings: a term without an ``IAO:0000115``
    definition (ROBOT's ``missing_definition``), a term without ``skos:definition``
    or whose two definitions differ (``missing_skos_definition``,
    ``definition_mismatch``), one definition shared by several terms.
    Deprecated terms are checked too (they must stay resolvable and described).
    """
    from rdflib import Literal, URIRef

    g = graph if graph is not None else O.graph()
    defined_by = URIRef(_RDFS + "isDefinedBy")
    label_p, def_p, iao_p = URIRef(_RDFS + "label"), URIRef(_SKOS_DEF), URIRef(IAO_DEFINITION)
    deprecated = URIRef(_OWL + "deprecated")
    out: list[ReportEntry] = []
    labels: dict[str, list[str]] = {}
    defs: dict[str, list[str]] = {}
    for term in _terms(g):
        s = URIRef(term)
        en = [str(v) for v in g.objects(s, label_p) if getattr(v, "language", None) in ("en", None)]
        if not en:
            out.append(ReportEntry("ERROR", "missing_label", term))
        elif len(en) > 1:
            out.append(ReportEntry("ERROR", "multiple_labels", term, " | ".join(sorted(en))))
        for v in en:
            labels.setdefault(v.casefold(), []).append(term)
        if any(isinstance(v, Literal) and v.toPython() is True for v in g.objects(s, deprecated)) and \
                not any(v.casefold().startswith("obsolete ") for v in en):
            out.append(ReportEntry("ERROR", "missing_obsolete_label", term, " | ".join(sorted(en))))
        ds = sorted(str(v) for v in g.objects(s, iao_p))
        skos = sorted(str(v) for v in g.objects(s, def_p))
        if not ds:
            out.append(ReportEntry("WARN", "missing_definition", term))
        if not skos:
            out.append(ReportEntry("WARN", "missing_skos_definition", term))
        elif ds and ds != skos:
            out.append(ReportEntry("WARN", "definition_mismatch", term))
        for d in ds:
            defs.setdefault(d, []).append(term)
        if (s, defined_by, None) not in g:
            out.append(ReportEntry("ERROR", "missing_isDefinedBy", term))
    for lab, terms in labels.items():
        if len(terms) > 1:
            out += [ReportEntry("ERROR", "duplicate_label", t, lab) for t in terms]
    for d, terms in defs.items():
        if len(terms) > 1:
            out += [ReportEntry("WARN", "duplicate_definition", t, d[:60]) for t in terms]
    return sorted(out, key=lambda e: (e.level != "ERROR", e.rule, e.subject))


# --------------------------------------------------------------------- OWL API profile
def owlapi_home() -> Path:
    """Where the OWL API jars and the compiled checker are cached."""
    base = Path(os.environ.get("SEC_CACHE") or Path.home() / ".cache" / "sec")
    return base / f"owlapi-{OWLAPI_VERSION}"


def _run(cmd: list[str], cwd: Path, timeout: float) -> subprocess.CompletedProcess[str]:
    try:
        return subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout, check=False)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise O.OntologyError(f"{cmd[0]} could not run: {exc}") from None


def _checker(timeout: float) -> Path:
    """The folder holding the compiled ``ProfileCheck`` and ``lib/``; fetched and built once.

    A lock file serialises concurrent first runs (parallel test workers, two shells).
    """
    import fcntl

    for tool in ("java", "javac"):
        if shutil.which(tool) is None:
            raise O.OntologyError(f"the OWL 2 DL profile check needs a JDK, and no {tool!r} was found on PATH")
    home = owlapi_home()
    home.mkdir(parents=True, exist_ok=True)
    with open(home / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            return _build_checker(home, timeout)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _build_checker(home: Path, timeout: float) -> Path:
    src = O.files().joinpath("profile")
    java_src = src.joinpath("ProfileCheck.java").read_text(encoding="utf-8")
    lib = home / "lib"
    if not lib.is_dir() or not any(lib.glob("owlapi-distribution-*.jar")):
        if shutil.which("mvn") is None:
            raise O.OntologyError(f"the OWL API is not cached in {lib} and no 'mvn' was found to fetch it")
        (home / "pom.xml").write_text(src.joinpath("pom.xml").read_text(encoding="utf-8"), encoding="utf-8")
        done = _run(["mvn", "-q", "-B", "dependency:copy-dependencies", f"-DoutputDirectory={lib}"], home, timeout)
        if done.returncode != 0:
            tail = " ".join((done.stdout + done.stderr).split())[-300:]
            raise O.OntologyError(f"Maven could not fetch the OWL API: {tail}")
    cls = home / "ProfileCheck.class"
    java = home / "ProfileCheck.java"
    if not cls.exists() or not java.exists() or java.read_text(encoding="utf-8") != java_src:
        java.write_text(java_src, encoding="utf-8")
        done = _run(["javac", "-cp", str(lib / "*"), "-d", str(home), str(java)], home, timeout)
        if done.returncode != 0:
            raise O.OntologyError(f"javac failed: {' '.join(done.stderr.split())[:300]}")
    return home


def profile_check(alignment: bool = True, *, timeout: float = 600.0) -> ProfileReport:
    """Run the OWL API's OWL 2 DL profile checker on ``sec.owl`` (and the alignment).

    Raises :class:`sec_format.ontology.access.OntologyError` when Java or Maven is
    missing or the checker cannot run.
    """
    import time

    home = _checker(timeout)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        names = ["owl"] + (["alignment-owl"] if alignment else [])
        paths = []
        for role in names:
            target = Path(tmp) / O.FILES[role]
            target.write_text(O.text(role), encoding="utf-8")
            paths.append(str(target))
        cp = os.pathsep.join([str(home / "lib" / "*"), str(home)])
        done = _run(["java", "-cp", cp, "ProfileCheck", *paths], home, timeout)
    if done.returncode not in (0, 1):
        raise O.OntologyError(f"the OWL API could not load the ontology: {' '.join(done.stdout.split())[:300]}")
    violations, axioms, kinds = [], 0, Counter[str]()
    for line in done.stdout.splitlines():
        parts = line.split("\t")
        if parts[0] == "VIOLATION" and len(parts) == 3:
            violations.append(f"{parts[1]}: {parts[2]}")
            kinds[parts[1]] += 1
        elif parts[0] == "AXIOMS" and len(parts) == 3:
            axioms += int(parts[2])
    return ProfileReport(tuple(violations), axioms, time.perf_counter() - start, dict(kinds))


# --------------------------------------------------------------------- query engines
def _rows_rdflib(g: Any, sparql: str) -> Counter[tuple[str, ...]]:
    from rdflib import Literal

    res = g.query(sparql, initNs=O._PREFIXES)
    if res.type == "ASK":
        return Counter([(str(bool(res.askAnswer)).lower(),)])
    out: Counter[tuple[str, ...]] = Counter()
    for row in res:
        out[tuple("" if v is None else (_lit_key(v) if isinstance(v, Literal) else str(v)) for v in row)] += 1
    return out


def _lit_key(lit: Any) -> str:
    """A literal as a comparable string: its value (so "1"^^xsd:double == "1.0E0"^^xsd:double)."""
    value = lit.toPython()
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(float(value)) if isinstance(value, float) else str(value)
    return str(lit)


def _rows_oxigraph(sparql: str, data: list[Any]) -> Counter[tuple[str, ...]]:
    rows = O.query(sparql, data=data)
    out: Counter[tuple[str, ...]] = Counter()
    for r in rows:
        key = []
        for v in r.values():
            if v is None:
                key.append("")
            elif isinstance(v, bool):
                key.append("true" if v else "false")
            elif isinstance(v, float):
                key.append(repr(v))
            else:
                key.append(str(v))
        out[tuple(key)] += 1
    return out


def compare_query_engines(data: Iterable[Any] = ()) -> dict[str, tuple[int, int]]:
    """Run every named query in pyoxigraph and in rdflib on the ontology plus ``data``.

    Returns ``{query name: (rows in pyoxigraph, rows in rdflib)}`` for the queries
    whose result multisets differ (empty when the engines agree).
    """
    import rdflib

    data = list(data)
    differ = {}
    with warnings.catch_warnings():  # rdflib's Dataset calls its own deprecated accessors
        warnings.simplefilter("ignore", DeprecationWarning)
        g = rdflib.Dataset()  # the corpus queries name graphs (GRAPH ?doc): rdflib answers those only on a dataset
        for t in O.graph():
            g.add(t)
        for item in data:
            if isinstance(item, (str, bytes)):
                g.parse(data=item, format="turtle")
            else:
                for t in item:
                    g.add(t)
        for name, sparql in O.named_queries().items():
            a, b = _rows_oxigraph(sparql, data), _rows_rdflib(g, sparql)
            if a != b:
                differ[name] = (sum(a.values()), sum(b.values()))
    return differ
