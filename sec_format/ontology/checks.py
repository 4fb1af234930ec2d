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

* :func:`soma_classification` times (JVM CPU seconds) the classification of SOMA + DUL alone and
  of SOMA + DUL + the SEC ontology + the alignment (HermiT or ELK through the
  OWL API, ``ontology/profile/Classify.java``; Maven fetches the reasoners once
  into ``~/.cache/sec/reasoners-<version>``), alternating the two, and reports
  the ratio. SOMA is found through ``catalog-v001.xml`` (the local copy in
  ``ontology/imports/soma/``), ``SEC_SOMA_DIR`` or an explicit folder.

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
           "compare_query_engines", "owlapi_home", "SOMA_IRI", "DUL_IRI", "SOMA_RATIO_LIMIT", "SomaTiming",
           "catalog_targets", "find_soma", "soma_classification", "reasoners_home"]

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


def reasoners_home() -> Path:
    """Where the OWL API with HermiT and ELK (``profile/reasoners-pom.xml``) and ``Classify`` are cached."""
    return owlapi_home().with_name(f"reasoners-owlapi-{OWLAPI_VERSION}")


def _checker(timeout: float, *, program: str = "ProfileCheck", pom: str = "pom.xml", home: Path | None = None,
             what: str = "the OWL 2 DL profile check", marker: str = "owlapi-distribution-*.jar") -> Path:
    """The folder holding the compiled ``program`` and ``lib/`` (from ``pom``); fetched and built once.

    A lock file serialises concurrent first runs (parallel test workers, two shells).
    """
    import fcntl

    for tool in ("java", "javac"):
        if shutil.which(tool) is None:
            raise O.OntologyError(f"{what} needs a JDK, and no {tool!r} was found on PATH")
    home = home or owlapi_home()
    home.mkdir(parents=True, exist_ok=True)
    with open(home / ".lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            return _build_checker(home, timeout, program, pom, marker)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def _build_checker(home: Path, timeout: float, program: str = "ProfileCheck", pom: str = "pom.xml",
                   marker: str = "owlapi-distribution-*.jar") -> Path:
    src = O.files().joinpath("profile")
    java_src = src.joinpath(f"{program}.java").read_text(encoding="utf-8")
    lib = home / "lib"
    if not lib.is_dir() or not any(lib.glob(marker)):
        if shutil.which("mvn") is None:
            raise O.OntologyError(f"the OWL API is not cached in {lib} and no 'mvn' was found to fetch it")
        (home / "pom.xml").write_text(src.joinpath(pom).read_text(encoding="utf-8"), encoding="utf-8")
        done = _run(["mvn", "-q", "-B", "dependency:copy-dependencies", f"-DoutputDirectory={lib}"], home, timeout)
        if done.returncode != 0:
            tail = " ".join((done.stdout + done.stderr).split())[-300:]
            raise O.OntologyError(f"Maven could not fetch the OWL API: {tail}")
    cls = home / f"{program}.class"
    java = home / f"{program}.java"
    if not cls.exists() or not java.exists() or java.read_text(encoding="utf-8") != java_src:
        java.write_text(java_src, encoding="utf-8")
        done = _run(["javac", "-cp", str(lib / "*"), "-d", str(home), str(java)], home, timeout)
        if done.returncode != 0:
            raise O.OntologyError(f"javac failed: {' '.join(done.stderr.split())[:300]}")
    return home


def profile_check(alignment: bool = True, *, timeout: float = 600.0) -> ProfileReport:
    """Run the OWL API's OWL 2 DL profile checker on ``sec.owl``, ``sec-individuals.owl`` (and the alignment).

    Raises :class:`sec_format.ontology.access.OntologyError` when Java or Maven is
    missing or the checker cannot run.
    """
    import time

    home = _checker(timeout)
    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        names = ["owl", "individuals-owl"] + (["alignment-owl"] if alignment else [])  # an import before its importer
        paths = []
        for role in names:
            target = Path(tmp) / O.FILES[role]
            target.write_text(O.text(role), encoding="utf-8")
            paths.append(str(target))
        cp = os.pathsep.join([str(home / "lib" / "*"), str(home)])
        ignore = [f"--ignore-import={iri}" for iri in (SOMA_IRI, DUL_IRI)]  # SOMA: the soma check's business
        done = _run(["java", "-cp", cp, "ProfileCheck", *ignore, *paths], home, timeout)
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


# --------------------------------------------------------------------- SOMA classification
SOMA_IRI = "http://www.ease-crc.org/ont/SOMA.owl"
DUL_IRI = "http://www.ease-crc.org/ont/DUL.owl"
#: at most this many times SOMA's own classification time with the SEC ontology and the alignment added
SOMA_RATIO_LIMIT = 1.5
CLASSIFY_REASONERS = ("hermit", "elk")


@dataclass(frozen=True)
class SomaTiming:
    """Classification times of SOMA + DUL alone and with sec + the alignment, one entry per round.

    ``soma`` and ``with_sec`` are the JVM's CPU seconds (what the ratios use: load
    from other processes on a shared machine stretches wall time, not CPU time);
    ``soma_wall`` and ``with_sec_wall`` the wall seconds. Loading is excluded.
    ``sec_files`` are the shipped files of the side with sec (the alignment and what it
    imports of sec: ``sec.owl``, not the individuals module ``sec-individuals.owl``).
    """

    reasoner: str
    soma: tuple[float, ...]
    with_sec: tuple[float, ...]
    consistent: bool
    unsatisfiable_soma: int
    unsatisfiable_with_sec: int
    directory: str = ""
    soma_wall: tuple[float, ...] = ()
    with_sec_wall: tuple[float, ...] = ()
    sec_files: tuple[str, ...] = ()

    @property
    def ratios(self) -> list[float]:
        """Per round: the run with sec over the run without it just before (the sides alternate)."""
        return [b / max(a, 1e-9) for a, b in zip(self.soma, self.with_sec)]

    @property
    def ratio_min(self) -> float:
        """The smallest per-round ratio."""
        return min(self.ratios)

    @property
    def median_soma(self) -> float:
        """Median seconds of SOMA + DUL alone."""
        import statistics

        return statistics.median(self.soma)

    @property
    def median_with_sec(self) -> float:
        """Median seconds of SOMA + DUL + sec + the alignment."""
        import statistics

        return statistics.median(self.with_sec)

    @property
    def ratio_median(self) -> float:
        """The median per-round ratio (what :data:`SOMA_RATIO_LIMIT` bounds)."""
        import statistics

        return statistics.median(self.ratios)

    @property
    def ok(self) -> bool:
        """Consistent, no class made unsatisfiable by sec, and within :data:`SOMA_RATIO_LIMIT`."""
        return (self.consistent and self.unsatisfiable_with_sec == self.unsatisfiable_soma
                and self.ratio_median <= SOMA_RATIO_LIMIT)


def catalog_targets(catalog: Path | None = None) -> dict[str, Path]:
    """IRI -> local file of an OASIS XML catalog (``catalog-v001.xml``; by default the shipped one).

    Relative ``uri`` attributes are resolved against the catalog's folder, as
    Protégé and ROBOT do; entries whose file is absent are kept (callers check).
    """
    import xml.etree.ElementTree as ET

    path = catalog if catalog is not None else Path(str(O.files().joinpath("catalog-v001.xml")))
    try:
        root = ET.fromstring(path.read_text(encoding="utf-8"))
    except (OSError, ET.ParseError) as exc:
        raise O.OntologyError(f"{path}: cannot read the catalog: {exc}") from None
    out: dict[str, Path] = {}
    for el in root.iter():
        if el.tag.rsplit("}", 1)[-1] == "uri" and el.get("name") and el.get("uri"):
            out[str(el.get("name"))] = (path.parent / str(el.get("uri"))).resolve()
    return out


def find_soma(directory: str | os.PathLike[str] | None = None) -> Path | None:
    """The folder holding ``SOMA.owl`` and ``DUL.owl`` (RDF/XML), or None when SOMA is absent.

    Looked for in ``directory``, else ``$SEC_SOMA_DIR``, else where the shipped
    catalog resolves SOMA's IRI (``ontology/imports/soma/`` in a checkout; not in the wheel).
    An explicit folder without the two files raises :class:`OntologyError`.
    """
    explicit = directory if directory is not None else (os.environ.get("SEC_SOMA_DIR") or None)
    if explicit is not None:
        d = Path(explicit)
        missing = [n for n in ("SOMA.owl", "DUL.owl") if not (d / n).is_file()]
        if missing:
            raise O.OntologyError(f"{d}: no {' and no '.join(missing)} there (SOMA's published files, RDF/XML)")
        return d
    targets = catalog_targets()
    soma, dul = targets.get(SOMA_IRI), targets.get(DUL_IRI)
    if soma is None or dul is None or not soma.is_file() or not dul.is_file() or soma.parent != dul.parent:
        return None
    return soma.parent


def _soma_catalog(tmp: Path, soma_dir: Path) -> Path:
    """A catalog in ``tmp`` resolving SOMA and DUL to ``soma_dir`` and the SEC ontology to ``tmp/sec.owl``."""
    from xml.sax.saxutils import quoteattr

    entries = {SOMA_IRI: (soma_dir / "SOMA.owl").resolve().as_uri(), DUL_IRI: (soma_dir / "DUL.owl").resolve().as_uri(),
               O.ONTOLOGY_IRI: "sec.owl", O.VERSION_IRI: "sec.owl"}
    lines = ['<catalog prefer="public" xmlns="urn:oasis:names:tc:entity:xmlns:xml:catalog">']
    lines += [f"  <uri name={quoteattr(k)} uri={quoteattr(v)}/>" for k, v in entries.items()]
    path = tmp / "catalog-v001.xml"
    path.write_text("\n".join(lines + ["</catalog>", ""]), encoding="utf-8")
    return path


def _classify_once(home: Path, reasoner: str, catalog: Path, target: Path, timeout: float,
                   without: Iterable[str] = ()) -> tuple[float, float, bool, int]:
    """One JVM classifying ``target``'s import closure: (CPU s, wall s, consistent, unsatisfiable classes)."""
    cp = os.pathsep.join([str(home / "lib" / "*"), str(home)])
    extra = [a for kind in without for a in ("--without", kind)]
    done = _run(["java", "-Xss16m", "-cp", cp, "Classify", reasoner, str(catalog), *extra, str(target)], home, timeout)
    for line in done.stdout.splitlines():
        parts = line.split("\t")
        if parts[0] == "CLASSIFIED" and len(parts) == 5:
            return float(parts[4]), float(parts[1]), parts[2] == "true", int(parts[3])
    tail = " ".join((done.stdout + done.stderr).split())[-300:]
    raise O.OntologyError(f"{reasoner} could not classify {target.name}: {tail}")


def soma_classification(directory: str | os.PathLike[str] | None = None, *, reasoner: str = "elk", rounds: int = 1,
                        timeout: float = 1800.0, without: Iterable[str] = ()) -> SomaTiming:
    """Classify SOMA + DUL alone and with sec + the alignment, alternating (A B A B...) ``rounds`` times.

    ``reasoner`` is ``hermit`` or ``elk`` (through the OWL API; one JVM per run,
    loading excluded from the time). Raises :class:`OntologyError` when SOMA is
    absent (see :func:`find_soma`), Java or Maven is missing, or a run fails.
    """
    if reasoner not in CLASSIFY_REASONERS:
        raise O.OntologyError(f"unknown reasoner {reasoner!r} (one of {', '.join(CLASSIFY_REASONERS)})")
    soma_dir = find_soma(directory)
    if soma_dir is None:
        raise O.OntologyError("SOMA is not present: the catalog's local copy (ontology/imports/soma/) is missing; "
                              "pass a folder with SOMA.owl and DUL.owl (--soma DIR or SEC_SOMA_DIR)")
    home = _checker(timeout, program="Classify", pom="reasoners-pom.xml", home=reasoners_home(),
                    what="the SOMA classification", marker="org.semanticweb.hermit-*.jar")
    alone: list[float] = []
    added: list[float] = []
    walls: tuple[list[float], list[float]] = ([], [])
    consistent, unsat_alone, unsat_added = True, 0, 0
    with tempfile.TemporaryDirectory() as tmp:
        t = Path(tmp)
        sec_roles = ("owl", "alignment-owl")  # what the alignment imports of sec: not the individuals module
        for role in sec_roles:
            (t / O.FILES[role]).write_text(O.text(role), encoding="utf-8")
        catalog = _soma_catalog(t, soma_dir)
        for _ in range(max(1, rounds)):
            cpu, wall, ok, unsat_alone = _classify_once(home, reasoner, catalog, (soma_dir / "SOMA.owl").resolve(),
                                                        timeout)
            alone.append(cpu)
            walls[0].append(wall)
            consistent &= ok
            cpu, wall, ok, unsat_added = _classify_once(home, reasoner, catalog, t / O.FILES["alignment-owl"],
                                                        timeout, without)
            added.append(cpu)
            walls[1].append(wall)
            consistent &= ok
    return SomaTiming(reasoner, tuple(alone), tuple(added), consistent, unsat_alone, unsat_added, str(soma_dir),
                      tuple(walls[0]), tuple(walls[1]), tuple(O.FILES[r] for r in sec_roles))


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
