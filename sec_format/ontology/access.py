"""The manipulation ontology as a library: typed accessors and SPARQL.

The ontology (``ontology/sec.ttl``, shipped as ``sec_format.ontology_files``)
is the single source of truth for the tree of manipulations, their hand
shapes, tools and requirements, and the prototype SECs; since 1.4.0 its
individuals (tools, hand shapes..., requirements, prototypes) are a module of
their own (``sec-individuals.ttl``, which imports ``sec.ttl``). This module loads both
once (cached) into one pyoxigraph store and answers from there.

Why pyoxigraph and not rdflib: parsing the Turtle takes about 6 ms in
pyoxigraph against about 90 ms in rdflib (plus rdflib's import time), and its
SPARQL engine answers the named queries in well under a millisecond; rdflib's
engine is one to two orders of magnitude slower on property paths and joins
and compares numeric literals of different datatypes wrongly. rdflib is used
only where a ``rdflib.Graph`` is asked for (:func:`graph`, export, SHACL).

Nothing here imports owlready2 or starts Java: the reasoner lives in
:func:`check_consistency`, called by ``sec ontology check`` and the tests.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from importlib.abc import Traversable
from typing import TYPE_CHECKING, Any, Iterable

import pyoxigraph as ox

if TYPE_CHECKING:  # heavy imports stay out of the import path
    import rdflib

    from ..core.child import ChildOutcome
    from ..core.model import SEC

__all__ = [
    "NAMESPACE",
    "ONTOLOGY_IRI",
    "VERSION_IRI",
    "VERSION",
    "ALIGNMENT_IRI",
    "INDIVIDUALS_IRI",
    "ontology_text",
    "without_imports",
    "load_with_soma",
    "FILES",
    "OntologyError",
    "UnknownTermError",
    "QueryError",
    "Requirement",
    "Instantiation",
    "GoalCategory",
    "Prototype",
    "ConsistencyReport",
    "files",
    "path",
    "text",
    "store",
    "graph",
    "query",
    "named_queries",
    "named_query",
    "run_named",
    "label",
    "local_name",
    "iri",
    "instantiations",
    "instantiation",
    "goal_categories",
    "goal_category",
    "manipulation_class",
    "requirements",
    "time_inverse",
    "topological_equivalent",
    "prototypes",
    "prototype",
    "hand_shapes",
    "tools",
    "check_consistency",
]

NAMESPACE = "https://w3id.org/sec/ontology#"
ONTOLOGY_IRI = "https://w3id.org/sec/ontology"
VERSION = "1.4.0"
VERSION_IRI = f"{ONTOLOGY_IRI}/{VERSION}"
ALIGNMENT_IRI = "https://w3id.org/sec/soma-alignment"
#: the module of the ontology's individuals (1.4.0); it imports the ontology, the SOMA alignment does not
INDIVIDUALS_IRI = "https://w3id.org/sec/individuals"

#: the shipped files, by role
FILES: dict[str, str] = {
    "turtle": "sec.ttl",
    "owl": "sec.owl",
    "individuals": "sec-individuals.ttl",
    "individuals-owl": "sec-individuals.owl",
    "alignment": "soma-alignment.ttl",
    "alignment-owl": "soma-alignment.owl",
    "shapes": "shapes.ttl",
}

_RDFS_LABEL = "http://www.w3.org/2000/01/rdf-schema#label"
_SKOS = "http://www.w3.org/2004/02/skos/core#"
_RDF_TYPE = "http://www.w3.org/1999/02/22-rdf-syntax-ns#type"

_PREFIXES = {
    "sec": NAMESPACE,
    "rdf": "http://www.w3.org/1999/02/22-rdf-syntax-ns#",
    "rdfs": "http://www.w3.org/2000/01/rdf-schema#",
    "owl": "http://www.w3.org/2002/07/owl#",
    "xsd": "http://www.w3.org/2001/XMLSchema#",
    "skos": _SKOS,
    "dcterms": "http://purl.org/dc/terms/",
    "soma": "http://www.ease-crc.org/ont/SOMA.owl#",
    "dul": "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#",
}


#: what queries may use: the prefixes above and the ontology's preferred prefix (vann), ``secmo``
_QUERY_PREFIXES = {**_PREFIXES, "secmo": NAMESPACE}


class OntologyError(Exception):
    """Base of the errors of this module; ``str()`` is a one-line message."""


class UnknownTermError(OntologyError, KeyError):
    """A name that is no instantiation, goal category or prototype of the ontology."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else "unknown term"


class QueryError(OntologyError, ValueError):
    """A SPARQL query that does not parse or cannot be evaluated, or an unknown named query."""


# --------------------------------------------------------------------- files
def files() -> Traversable:
    """The folder of the shipped ontology files (``sec_format.ontology_files``)."""
    return resources.files("sec_format.ontology_files")


def path(name: str = "turtle") -> Traversable:
    """A shipped file by role (``turtle``, ``owl``, ``alignment``, ``shapes``...) or by file name."""
    return files().joinpath(FILES.get(name, name))


def text(name: str = "turtle") -> str:
    """The text of a shipped file (see :func:`path`)."""
    return path(name).read_text(encoding="utf-8")


# --------------------------------------------------------------------- store
def ontology_text(alignment: bool = False) -> str:
    """The ontology as one Turtle text: ``sec.ttl`` and its individuals module (and the alignment if asked).

    What every reader loads: the classes and their annotation links are in
    ``sec.ttl``, the individuals they point at (tools, requirements...) and the prototypes in
    ``sec-individuals.ttl`` (Turtle allows the second file's prefixes after the
    first one's triples). Neither file uses relative IRIs.
    """
    return "\n".join(text(role) for role in ("turtle", "individuals", *(["alignment"] if alignment else [])))


@cache
def store(alignment: bool = False) -> ox.Store:
    """An in-memory pyoxigraph store holding the ontology (and the SOMA alignment if asked).

    Cached: treat it as read-only; :func:`query` with ``data`` copies it.
    """
    st = ox.Store()
    st.load(input=ontology_text(alignment).encode("utf-8"), format=ox.RdfFormat.TURTLE, base_iri=ONTOLOGY_IRI)
    return st


@cache
def _graph_cached(alignment: bool) -> "rdflib.Graph":
    import rdflib

    g = rdflib.Graph()
    g.parse(data=ontology_text(alignment), format="turtle")
    return g


def graph(alignment: bool = False) -> "rdflib.Graph":
    """The ontology as an ``rdflib.Graph`` (a fresh copy; the parse is cached)."""
    import rdflib

    g = rdflib.Graph()
    for prefix, ns in _PREFIXES.items():
        g.bind(prefix, ns)
    for triple in _graph_cached(alignment):
        g.add(triple)
    return g


# --------------------------------------------------------------------- labels
@cache
def _labels() -> dict[str, str]:
    """IRI -> rdfs:label (English preferred) for every labelled term of the ontology and alignment."""
    out: dict[str, str] = {}
    st = store(alignment=True)
    for quad in st.quads_for_pattern(None, ox.NamedNode(_RDFS_LABEL), None):
        lit = quad.object
        if isinstance(quad.subject, ox.NamedNode) and isinstance(lit, ox.Literal):
            key = quad.subject.value
            if key not in out or lit.language == "en":
                out[key] = lit.value
    return out


def label(term: str) -> str:
    """The label of an IRI (or ``sec:`` local name); the local name when it has none."""
    full = iri(term)
    return _labels().get(full, local_name(full))


def local_name(term: str) -> str:
    """The part of an IRI after ``#`` or the last ``/``."""
    trimmed = term.rstrip("/#")
    return re.split(r"[#/]", trimmed)[-1] if ("#" in trimmed or "/" in trimmed) else trimmed


def iri(term: str) -> str:
    """A full IRI from a full IRI, a ``prefix:name`` or a bare local name in the sec namespace."""
    if term.startswith(("http://", "https://", "urn:")):
        return term
    if ":" in term:
        prefix, _, rest = term.partition(":")
        if prefix in _PREFIXES:
            return _PREFIXES[prefix] + rest
    return NAMESPACE + term


# --------------------------------------------------------------------- SPARQL
_XSD = "http://www.w3.org/2001/XMLSchema#"
_XSD_STRING, _XSD_BOOLEAN = _XSD + "string", _XSD + "boolean"
_XSD_INTEGERS = frozenset(_XSD + t for t in ("integer", "int", "long", "short", "nonNegativeInteger", "positiveInteger",
                                             "nonPositiveInteger", "negativeInteger", "unsignedInt", "unsignedLong"))
_XSD_REALS = frozenset(_XSD + t for t in ("double", "float", "decimal"))


def _python(term: Any, labels: bool) -> Any:
    """A SPARQL result term as plain Python: IRIs as strings (or labels), literals as values."""
    if term is None:
        return None
    if isinstance(term, ox.NamedNode):
        return label(term.value) if labels else term.value
    if isinstance(term, ox.BlankNode):
        return f"_:{term.value}"
    if isinstance(term, ox.Literal):
        dt = term.datatype.value if term.datatype is not None else ""
        v = term.value
        if dt == _XSD_STRING:
            return v
        if dt == _XSD_BOOLEAN:
            return v in ("true", "1")
        if dt in _XSD_INTEGERS:
            try:
                return int(v)
            except ValueError:
                return v
        if dt in _XSD_REALS:
            try:
                return float(v)
            except ValueError:
                return v
        return v
    return str(term)


def _data_store(data: Iterable["rdflib.Graph | str | bytes"], alignment: bool) -> ox.Store:
    """A fresh store with the ontology plus instance data (N-Triples/Turtle text or rdflib graphs)."""
    st = ox.Store()
    st.load(input=ontology_text(alignment).encode("utf-8"), format=ox.RdfFormat.TURTLE, base_iri=ONTOLOGY_IRI)
    for item in data:
        if isinstance(item, (str, bytes)):
            payload = item.encode("utf-8") if isinstance(item, str) else item
        else:
            payload = item.serialize(format="nt", encoding="utf-8")
        try:
            st.load(input=payload, format=ox.RdfFormat.TURTLE)
        except SyntaxError as exc:
            raise QueryError(f"instance data does not parse as Turtle/N-Triples: {_one_line(exc)}") from None
    return st


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


# a string escape as the SPARQL grammar reads it: ``\\\\`` (kept), ``\\uXXXX`` / ``\\UXXXXXXXX`` (neutralised)
_ESCAPES = re.compile(r"\\(\\|u[0-9A-Fa-f]{4}|U[0-9A-Fa-f]{8})")


def _federates(node: Any, depth: int = 0) -> bool:
    """Whether a node of rdflib's parse tree of a query holds a ``SERVICE`` pattern (at any depth)."""
    from pyparsing import ParseResults
    from rdflib.plugins.sparql.parserutils import CompValue

    if depth > 400:  # deeper than any query the guard can vouch for
        raise RecursionError("query too deeply nested")
    if isinstance(node, CompValue):
        return node.name == "ServiceGraphPattern" or any(_federates(v, depth + 1) for v in node.values())
    if isinstance(node, dict):
        return any(_federates(v, depth + 1) for v in node.values())
    if isinstance(node, (list, tuple, ParseResults)):
        return any(_federates(v, depth + 1) for v in node)
    return False


def _refuse_service(sparql: str) -> None:
    """Queries run on local data only: a federated ``SERVICE`` clause would reach the network.

    Oxigraph runs a ``SERVICE`` clause by sending the query to its URL and offers
    no switch to turn federation off, so the query is parsed and its patterns
    searched. The keyword cannot occur without the letters ``service`` (Oxigraph
    reads no ``\\u`` escape outside strings and IRIs), so a text without them
    needs no parse. Otherwise rdflib's SPARQL parser reads the query; its
    ``\\u`` escapes (which rdflib expands before parsing, Oxigraph only inside
    strings) are neutralised first, so both see the same tokens. A query rdflib
    cannot parse (Oxigraph's extensions) is refused: the guard cannot vouch for it.
    """
    if "service" not in sparql.lower():
        return
    from rdflib.plugins.sparql.parser import parseQuery

    tokens = _ESCAPES.sub(lambda m: "\\t" if m.group(1) == "\\" else "_" + m.group(1), sparql)
    try:
        federated = _federates(parseQuery(tokens))
    except RecursionError:
        raise QueryError("the query is nested too deeply to check it for SERVICE clauses") from None
    except Exception as exc:  # pyparsing's ParseException, or whatever else the parser raises
        raise QueryError(f"bad SPARQL query (or one whose SERVICE clauses cannot be checked): {_one_line(exc)}"
                         ) from None
    if federated:
        raise QueryError("SERVICE (a federated query) would reach the network; queries run on the ontology "
                         "and local data only")


def query(
    sparql: str,
    *,
    labels: bool = False,
    data: Iterable["rdflib.Graph | str | bytes"] = (),
    alignment: bool = False,
    timeout: float | None = None,
) -> list[dict[str, Any]]:
    """Run a SPARQL SELECT (or ASK) on the ontology; one dict per solution, variables in query order.

    IRIs come back as strings, or as their labels with ``labels=True``;
    literals as Python values. ``data`` adds instance data (rdflib graphs or
    Turtle / N-Triples text) for this query only. ASK gives ``[{"result": bool}]``.
    Raises :class:`QueryError` with a one-line message for a bad query, and for
    one still running after ``timeout`` seconds (checked and evaluated in a child
    process then, since neither the parser nor Oxigraph can be interrupted).
    """
    data = list(data)
    st = _data_store(data, alignment) if data else store(alignment)
    from ..core.child import can_fork, run_in_child

    if not timeout or not can_fork():
        return _evaluate(st, sparql, labels)
    return _answer(run_in_child(_evaluate, st, sparql, labels, expected=(QueryError,), timeout=timeout),
                   timeout)


def _answer(out: ChildOutcome, timeout: float) -> Any:
    """The value of a query's child run, or its :class:`QueryError` (a time-out names the limit)."""
    if out.kind == "ok":
        return out.value
    if out.kind == "raise":
        raise out.value
    if out.kind == "timeout":
        raise QueryError(late_query(timeout))
    if out.kind == "memory":
        raise MemoryError
    raise QueryError(f"SPARQL query failed: {out.value}")


def refuse_service(sparql: str, timeout: float | None = None) -> None:
    """The SERVICE guard alone (for a query sent to an endpoint), its parse stopped after ``timeout`` seconds
    in a child process when given: rdflib's parser cannot be interrupted either."""
    from ..core.child import can_fork, run_in_child

    if not timeout or not can_fork() or "service" not in sparql.lower():
        _refuse_service(sparql)
        return
    _answer(run_in_child(_refuse_service, sparql, expected=(QueryError,), timeout=timeout), timeout)


def late_query(timeout: float) -> str:
    """The message for a query stopped at its time limit."""
    return (f"the query ran longer than {timeout:g} s and was stopped (set SEC_QUERY_TIMEOUT or --timeout to "
            "allow more)")


def _evaluate(st: ox.Store, sparql: str, labels: bool) -> list[dict[str, Any]]:
    """:func:`query`'s evaluation: the rows of ``sparql`` on ``st`` (after the SERVICE guard)."""
    _refuse_service(sparql)
    try:
        result = st.query(sparql, prefixes=_QUERY_PREFIXES)
    except SyntaxError as exc:
        raise QueryError(f"bad SPARQL query: {_one_line(exc)}") from None
    except (OSError, ValueError, TypeError, RuntimeError) as exc:
        raise QueryError(f"SPARQL query failed: {_one_line(exc)}") from None
    if isinstance(result, ox.QueryBoolean):
        return [{"result": bool(result)}]
    if isinstance(result, ox.QuerySolutions):
        names = [v.value for v in result.variables]
        try:
            return [{n: _python(sol[n], labels) for n in names} for sol in result]
        except (OSError, ValueError, TypeError, RuntimeError) as exc:
            raise QueryError(f"SPARQL query failed: {_one_line(exc)}") from None
    # CONSTRUCT / DESCRIBE: triples as rows
    return [{"subject": _python(t.subject, labels), "predicate": _python(t.predicate, labels),
             "object": _python(t.object, labels)} for t in result]


@cache
def named_queries() -> dict[str, str]:
    """The shipped named queries (``ontology/queries/*.rq``): name -> SPARQL text."""
    folder = files().joinpath("queries")
    out = {}
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".rq"):
            body = entry.read_text(encoding="utf-8")
            if body.strip():
                out[entry.name[:-3]] = body
    return out


def named_query(name: str) -> str:
    """The SPARQL text of a named query; :class:`QueryError` naming the known ones otherwise."""
    queries = named_queries()
    if name not in queries:
        raise QueryError(f"no named query {name!r}; known: {', '.join(queries)}")
    return queries[name]


def run_named(name: str, *, labels: bool = True, data: Iterable["rdflib.Graph | str | bytes"] = ()) -> list[dict[str, Any]]:
    """Run a named query; values as labels by default (as ``sec query --name`` prints them)."""
    return query(named_query(name), labels=labels, data=data)


# --------------------------------------------------------------------- typed accessors
@dataclass(frozen=True)
class Requirement:
    """Information a manipulation needs at a temporal anchor (Table IV, Fig. 6).

    ``anchor`` is one of ``before_touch``, ``first_touch``, ``continuous_contact``,
    ``just_before_release``, ``at_release``; ``kind`` one of ``pose``,
    ``relative-pose``, ``trajectory``, ``hand_shape``; ``patterns`` the
    trajectory patterns that satisfy it (any one; empty = any pattern).
    """

    anchor: str
    kind: str
    detail: str = ""
    patterns: tuple[str, ...] = ()
    dynamic: bool = False
    uncertain: bool = False
    iri: str = ""


@dataclass(frozen=True)
class Instantiation:
    """One of the 26 instantiations of Table II with what the ontology says about it.

    ``index`` is the position in the toolkit's list (1-26, ``sec:listIndex``);
    ``table_entry`` the Table II entry it belongs to (``sec:tableIndex``; the
    type 3 instantiations share entries 23-26). ``uncertain`` is true when its
    placement in the tree was inferred (an ``sec:uncertain`` axiom annotation);
    ``uncertain_tools`` names the tools whose attribution was inferred.
    ``grasp_goal`` is None for hand-only actions: grasp goal 1 belongs to their
    hand-tool variants (``sec:HandToolAction``).
    """

    name: str
    label: str
    type: str
    goal_category: str
    hand_shapes: tuple[str, ...]
    tools: tuple[str, ...]
    dynamic: bool
    requirements: tuple[Requirement, ...]
    index: int = 0
    alt_labels: tuple[str, ...] = ()
    air_phases: int | None = None
    grasp_goal: str | None = None
    uncertain: bool = False
    definition: str = ""
    iri: str = ""
    table_entry: int = 0
    requires_container: bool = False
    uncertain_tools: tuple[str, ...] = ()
    #: goal categories whose graph the instantiation also shows when it only deforms its object, so that
    #: one graph node remains (``sec:deformationGoalCategory``; Table II caption: scratch, squash / squeeze)
    deformation_goal_categories: tuple[str, ...] = ()


@dataclass(frozen=True)
class GoalCategory:
    """One of the six goal categories: its type, letter, time inverse and equivalent."""

    name: str
    label: str
    type: str
    letter: str
    time_inverse: str | None
    topological_equivalent: str | None
    instantiations: tuple[str, ...]
    definition: str = ""
    iri: str = ""


@dataclass(frozen=True)
class Prototype:
    """A prototype SEC stored in the ontology, built as a :class:`sec_format.core.model.SEC`."""

    name: str
    label: str
    goal_category: str
    instantiations: tuple[str, ...]
    with_background: bool
    sec: "SEC" = field(compare=False, repr=False)
    definition: str = ""
    iri: str = ""


def _select(sparql: str) -> list[dict[str, Any]]:
    return query(sparql)


def _names(values: Iterable[str]) -> tuple[str, ...]:
    return tuple(local_name(v) for v in values)


@cache
def _notations() -> dict[str, str]:
    return {r["t"]: r["n"] for r in _select("SELECT ?t ?n WHERE { ?t skos:notation ?n }")}


@cache
def _definitions() -> dict[str, str]:
    return {r["t"]: r["d"] for r in _select("SELECT ?t ?d WHERE { ?t skos:definition ?d FILTER(isIRI(?t)) }")}


def _annotation_values(prop: str) -> dict[str, list[str]]:
    """Class IRI -> the IRIs an annotation link (``sec:typicalTool``...) of the class points at, sorted."""
    rows = _select(f"""SELECT ?c ?v WHERE {{ ?c {prop} ?v FILTER (isIRI(?c) && isIRI(?v)) }} ORDER BY ?c ?v""")
    out: dict[str, list[str]] = {}
    for r in rows:
        out.setdefault(r["c"], []).append(r["v"])
    return out


@cache
def _uncertain_axioms() -> tuple[tuple[str, str, str], ...]:
    """(source class, property, target) of every axiom annotated ``sec:uncertain true``.

    A subclass axiom gives ``rdfs:subClassOf`` and the superclass IRI; an annotation
    link (``sec:typicalTool``, ``sec:hasRequirement``, 1.4.0) its property and value.
    """
    rows = _select("""SELECT ?c ?p ?t WHERE {
                          ?ax a owl:Axiom ; owl:annotatedSource ?c ; owl:annotatedProperty ?p ;
                              owl:annotatedTarget ?t ; sec:uncertain true . FILTER (isIRI(?t)) }""")
    return tuple((r["c"], r["p"], r["t"]) for r in rows)


@cache
def _requirements_by_iri() -> dict[str, Requirement]:
    rows = _select("""SELECT ?r ?anchor ?kind ?detail ?dyn (GROUP_CONCAT(STR(?p); separator=" ") AS ?patterns) WHERE {
                          ?r a sec:Requirement ; sec:atAnchor ?anchor ; sec:requiresAnnotation ?kind .
                          OPTIONAL { ?r sec:requirementDetail ?detail }
                          OPTIONAL { ?r sec:requiresDynamic ?dyn }
                          OPTIONAL { ?r sec:requiresPattern ?p }
                      } GROUP BY ?r ?anchor ?kind ?detail ?dyn""")
    uncertain = {t for _, p, t in _uncertain_axioms() if p == NAMESPACE + "hasRequirement"}
    notes = _notations()
    out = {}
    for r in rows:
        pats = tuple(sorted(notes[p] for p in (r["patterns"] or "").split()))
        out[r["r"]] = Requirement(notes[r["anchor"]], notes[r["kind"]], r["detail"] or "", pats,
                                  bool(r["dyn"]), r["r"] in uncertain, r["r"])
    return out


_ANCHOR_ORDER = ("before_touch", "first_touch", "continuous_contact", "just_before_release", "at_release")


@cache
def _instantiations() -> tuple[Instantiation, ...]:
    base = query(named_query("instantiations"))
    extra = {r["i"]: r for r in _select("""SELECT ?i ?index ?entry ?dyn ?box (GROUP_CONCAT(?alt; separator="|") AS ?alts) WHERE {
                    ?i sec:taxonomyLevel sec:InstantiationLevel ; sec:listIndex ?index ; sec:tableIndex ?entry .
                    OPTIONAL { ?i skos:altLabel ?alt }
                    BIND (EXISTS { ?i rdfs:subClassOf+ sec:DynamicManipulation } AS ?dyn)
                    BIND (EXISTS { ?i rdfs:subClassOf [ owl:onProperty sec:requiresContainer ; owl:hasValue true ] } AS ?box)
                 } GROUP BY ?i ?index ?entry ?dyn ?box""")}
    doubt = _uncertain_axioms()
    deform: dict[str, list[str]] = {}
    for r in _select("SELECT ?i ?g WHERE { ?i sec:deformationGoalCategory ?g } ORDER BY ?i ?g"):
        deform.setdefault(r["i"], []).append(local_name(r["g"]))
    air = {r["manipulation"]: r["air_phases"] for r in query(named_query("air-phases"))}
    shapes = _annotation_values("sec:typicalHandShape")
    tools_ = _annotation_values("sec:typicalTool")
    grasp = _annotation_values("sec:graspGoal")
    reqs = _annotation_values("sec:hasRequirement")
    by_iri = _requirements_by_iri()
    notes = _notations()
    defs = _definitions()
    out = []
    for row in base:
        i = row["instantiation"]
        x = extra[i]
        rq = sorted((by_iri[r] for r in reqs.get(i, [])),
                    key=lambda q: (_ANCHOR_ORDER.index(q.anchor), q.kind))
        out.append(Instantiation(
            name=local_name(i), label=label(i), type=local_name(row["type"]),
            goal_category=local_name(row["goal_category"]),
            hand_shapes=tuple(notes[s] for s in shapes.get(i, [])),
            tools=tuple(label(t) for t in tools_.get(i, [])),
            dynamic=bool(x["dyn"]), requirements=tuple(rq), index=int(x["index"]),
            alt_labels=tuple(a for a in (x["alts"] or "").split("|") if a),
            air_phases=air.get(i), grasp_goal=local_name(grasp[i][0]) if i in grasp else None,
            uncertain=any(c == i and p.endswith("#subClassOf") and t == row["goal_category"] for c, p, t in doubt),
            definition=defs.get(i, ""), iri=i, table_entry=int(x["entry"]), requires_container=bool(x["box"]),
            uncertain_tools=tuple(label(t) for c, p, t in doubt if c == i and p == NAMESPACE + "typicalTool"),
            deformation_goal_categories=tuple(deform.get(i, ()))))
    return tuple(out)


def instantiations() -> list[Instantiation]:
    """The 26 instantiations in table order."""
    return list(_instantiations())


def _key(s: str) -> str:
    """Lookup key: lower case, letters and digits only ("Put on top" == "PutOnTop" == "put-on-top")."""
    return re.sub(r"[^0-9a-z]", "", s.lower())


@cache
def _instantiation_index() -> dict[str, Instantiation]:
    index: dict[str, Instantiation] = {}
    # weakest first so that names and labels win over alternative labels
    for inst in _instantiations():
        for alt in inst.alt_labels:
            index.setdefault(_key(alt), inst)
    for inst in _instantiations():
        index[_key(inst.label)] = inst
    for inst in _instantiations():
        index[_key(inst.name)] = inst
    return index


def instantiation(name: str) -> Instantiation:
    """An instantiation by name, label or alternative label, ignoring case, spaces and punctuation."""
    found = _instantiation_index().get(_key(name))
    if found is None:
        raise UnknownTermError(f"no instantiation {name!r} in the ontology")
    return found


@cache
def _goal_categories() -> tuple[GoalCategory, ...]:
    rows = _select("""SELECT ?g ?t ?index WHERE { ?g sec:taxonomyLevel sec:GoalCategoryLevel ; rdfs:subClassOf ?t .
                        ?t sec:taxonomyLevel sec:TypeLevel ; skos:notation ?index } ORDER BY ?index ?g""")
    inv = {(r["a"], r["b"]) for r in query(named_query("time-inverses"))}
    eq = {(r["a"], r["b"]) for r in query(named_query("topological-equivalences"))}

    def partner(pairs: set[tuple[str, str]], g: str) -> str | None:
        for a, b in pairs:
            if a == g:
                return local_name(b)
            if b == g:
                return local_name(a)
        return None

    notes = _notations()
    defs = _definitions()
    order = {"r": 0, "d": 1, "b": 2, "t": 3, "h": 4, "c": 5}
    out = [GoalCategory(local_name(r["g"]), label(r["g"]), local_name(r["t"]), notes[r["g"]],
                        partner(inv, r["g"]), partner(eq, r["g"]),
                        tuple(i.name for i in _instantiations() if i.goal_category == local_name(r["g"])),
                        defs.get(r["g"], ""), r["g"]) for r in rows]
    return tuple(sorted(out, key=lambda g: order.get(g.letter, 9)))


def goal_categories() -> list[GoalCategory]:
    """The six goal categories in the paper's order (r, d, b, t, h, c)."""
    return list(_goal_categories())


def goal_category(name: str) -> GoalCategory:
    """A goal category by name, label or letter (``Construct``, ``take down``, ``c``)."""
    k = _key(name)
    for g in _goal_categories():
        if k in (_key(g.name), _key(g.label), g.letter):
            return g
    raise UnknownTermError(f"no goal category {name!r} in the ontology")


def manipulation_class(name: str) -> str | None:
    """The IRI of the goal category or instantiation a manipulation name names, or None.

    The goal category first: "Break" names the category, not its instantiation."""
    for lookup in (goal_category, instantiation):
        try:
            return lookup(name).iri
        except UnknownTermError:
            continue
    return None


def requirements(name: str) -> list[Requirement]:
    """The requirements of an instantiation (by any name :func:`instantiation` accepts)."""
    return list(instantiation(name).requirements)


def time_inverse(goal_category_name: str) -> str | None:
    """The goal category that is ``goal_category_name`` read backwards in time (None for type 1)."""
    return goal_category(goal_category_name).time_inverse


def topological_equivalent(goal_category_name: str) -> str | None:
    """The goal category topologically equivalent to ``goal_category_name`` (None if there is none)."""
    return goal_category(goal_category_name).topological_equivalent


@cache
def _prototypes() -> tuple[Prototype, ...]:
    from ..core.model import SEC, Node

    heads = _select("""SELECT ?p ?bg WHERE { ?p a sec:Prototype ; sec:withBackground ?bg } ORDER BY ?p""")
    links = _select("""SELECT ?p ?c ?level WHERE { ?p a sec:Prototype ; sec:prototypeOf ?c . ?c sec:taxonomyLevel ?level }""")
    rows = _select("""SELECT ?p ?index ?a ?ra ?b ?rb ?rel WHERE {
                        ?p a sec:Prototype ; sec:hasRow ?row .
                        ?row sec:rowIndex ?index ; sec:relations ?rel ;
                             sec:firstNode [ sec:nodeId ?a ; sec:hasRole ?ra ] ;
                             sec:secondNode [ sec:nodeId ?b ; sec:hasRole ?rb ] } ORDER BY ?p ?index""")
    notes = _notations()
    defs = _definitions()
    out = []
    order = {g.name: n for n, g in enumerate(_goal_categories())}
    for head in heads:
        p = head["p"]
        goal = next(local_name(x["c"]) for x in links
                    if x["p"] == p and x["level"] == NAMESPACE + "GoalCategoryLevel")
        insts = tuple(local_name(x["c"]) for x in links
                      if x["p"] == p and x["level"] != NAMESPACE + "GoalCategoryLevel")
        mine = [r for r in rows if r["p"] == p]
        nodes: dict[str, Node] = {}
        for r in mine:
            for nid, role in ((r["a"], r["ra"]), (r["b"], r["rb"])):
                nodes.setdefault(nid, Node(nid, notes[role]))
        sec = SEC.from_rows({f"{r['a']},{r['b']}": r["rel"] for r in mine}, nodes=list(nodes.values()),
                            id=local_name(p), label=label(p), manipulation=goal)
        inst_order = {i.name: i.index for i in _instantiations()}
        insts = tuple(sorted(insts, key=lambda n: (inst_order.get(n, 99), n)))
        out.append(Prototype(local_name(p), label(p), goal, insts, bool(head["bg"]), sec, defs.get(p, ""), p))
    out.sort(key=lambda pr: (order.get(pr.goal_category, 9), pr.with_background, bool(pr.instantiations), pr.name))
    return tuple(out)


def prototypes(goal_category_name: str | None = None, *, with_background: bool | None = None) -> list[Prototype]:
    """The prototype SECs, optionally only those of one goal category and/or with(out) background."""
    out = list(_prototypes())
    if goal_category_name is not None:
        g = goal_category(goal_category_name).name
        out = [p for p in out if p.goal_category == g]
    if with_background is not None:
        out = [p for p in out if p.with_background == with_background]
    return out


def prototype(name: str) -> Prototype:
    """A prototype by its name (``ConstructWithBackgroundPrototype``), its label, or an instantiation it is the graph of."""
    k = _key(name)
    for p in _prototypes():
        if k in (_key(p.name), _key(p.label)):
            return p
    try:
        inst = instantiation(name).name
    except UnknownTermError:
        inst = local_name(name)
    for p in _prototypes():
        if inst in p.instantiations:
            return p
    raise UnknownTermError(f"no prototype {name!r} in the ontology")


@cache
def _individual_labels(cls: str) -> tuple[tuple[str, str], ...]:
    rows = _select(f"SELECT ?x WHERE {{ ?x a {cls} }} ORDER BY ?x")
    return tuple((r["x"], label(r["x"])) for r in rows)


def hand_shapes() -> list[str]:
    """The eight hand shapes of Table IV as the tokens SEC documents use (``flat``, ``point``, ...)."""
    notes = _notations()
    return [notes[x] for x, _ in _individual_labels("sec:HandShape")]


def tools() -> list[str]:
    """The labels of the primary tools of Table III."""
    return sorted(lab for _, lab in _individual_labels("sec:PrimaryTool"))


@cache
def tool_names() -> dict[str, str]:
    """Every name of a primary tool (label or ``skos:altLabel``, lower case) -> the tool's label.

    What a vision system calls a tool (MANIAC's "Chopper" is the cleaver) is
    looked up here, so that readers give such nodes the role ``tool``.
    """
    rows = _select("SELECT ?x ?n WHERE { ?x a sec:PrimaryTool . { ?x rdfs:label ?n } UNION { ?x skos:altLabel ?n } }")
    return {str(r["n"]).strip().lower(): label(r["x"]) for r in rows}


# --------------------------------------------------------------------- reasoning
@dataclass(frozen=True)
class ConsistencyReport:
    """What HermiT said: consistent or not, and the unsatisfiable classes (IRIs)."""

    consistent: bool
    unsatisfiable: tuple[str, ...]
    message: str = ""
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.consistent and not self.unsatisfiable


_IMPORTS_RE = re.compile(r"[ \t]*<owl:imports rdf:resource=\"[^\"]*\"/>\n?")


def without_imports(rdfxml: str) -> str:
    """RDF/XML (as ``build`` writes it) without its ``owl:imports``: owlready2 follows imports by download."""
    return _IMPORTS_RE.sub("", rdfxml)


def load_with_soma(world: Any, soma_dir: Any, alignment: bool = True) -> list[Any]:
    """Load DUL, SOMA (RDF/XML files in ``soma_dir``), sec and the alignment into an owlready2 ``world``.

    Each is loaded under its own IRI first, so the imports the alignment and SOMA
    declare resolve to what is already there and nothing is downloaded.
    Returns the ontologies in that order.
    """
    import io
    from pathlib import Path

    d = Path(soma_dir)
    out = []
    for iri, data in (("http://www.ease-crc.org/ont/DUL.owl", (d / "DUL.owl").read_bytes()),
                      ("http://www.ease-crc.org/ont/SOMA.owl", (d / "SOMA.owl").read_bytes()),
                      (ONTOLOGY_IRI, text("owl").encode("utf-8")),
                      *([(ALIGNMENT_IRI, text("alignment-owl").encode("utf-8"))] if alignment else [])):
        out.append(world.get_ontology(iri).load(fileobj=io.BytesIO(data)))
    return out


def check_consistency(alignment: bool = True) -> ConsistencyReport:
    """Load the RDF/XML files into owlready2 and run HermiT (needs Java); a fresh World each call.

    Raises :class:`OntologyError` when Java or owlready2's reasoner cannot run.
    """
    import shutil
    import tempfile
    import time
    from pathlib import Path

    import owlready2

    if shutil.which(owlready2.JAVA_EXE) is None and shutil.which("java") is None:
        raise OntologyError("HermiT needs Java, and no 'java' was found on PATH")
    if shutil.which(owlready2.JAVA_EXE) is None:
        owlready2.JAVA_EXE = shutil.which("java") or "java"
    start = time.perf_counter()
    world = owlready2.World()
    with tempfile.TemporaryDirectory() as tmp:
        # the individuals module is checked too (the ontology is consistent with its ABox)
        names = ["owl", "individuals-owl"] + (["alignment-owl"] if alignment else [])
        for role in names:
            target = Path(tmp) / FILES[role]
            # the alignment imports SOMA (2.0.0), which owlready2 would try to download: this check is
            # sec + the alignment's own axioms; SOMA is checked by sec_format.ontology.checks.soma_classification
            target.write_text(without_imports(text(role)), encoding="utf-8")
            world.get_ontology(target.as_uri()).load()
        try:
            owlready2.sync_reasoner_hermit(world, infer_property_values=False, debug=0)
        except owlready2.OwlReadyInconsistentOntologyError:
            return ConsistencyReport(False, (), "the ontology is inconsistent", time.perf_counter() - start)
        except (owlready2.OwlReadyJavaError, OSError) as exc:
            raise OntologyError(f"HermiT could not run: {_one_line(exc)}") from None
        unsat = tuple(sorted(c.iri for c in world.inconsistent_classes() if c is not owlready2.Nothing))
    msg = "consistent" if not unsat else f"{len(unsat)} unsatisfiable classes: " + ", ".join(local_name(u) for u in unsat)
    return ConsistencyReport(True, unsat, msg, time.perf_counter() - start)
