"""Generate the RDF/XML copies of the ontology from its Turtle source.

The Turtle files in ``ontology/`` are the source (reviewable diffs); owlready2
and Protégé read RDF/XML, so ``sec.owl``, ``sec-individuals.owl`` and
``soma-alignment.owl`` are generated from them. The output is deterministic (canonical blank-node labels,
sorted triples) so that regenerating an unchanged source changes no byte.

Run ``python -m sec_format.ontology.build`` after editing a ``.ttl`` file;
``--check`` exits 1 when a generated file is out of date (used by the tests).
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from importlib import resources
from pathlib import Path

import rdflib
from rdflib import RDF, RDFS, XSD, BNode, Literal, URIRef
from rdflib.compare import to_canonical_graph
from xml.sax.saxutils import escape, quoteattr

__all__ = ["SOURCES", "rdfxml_from_turtle", "build", "out_of_date", "main"]

#: Turtle source -> generated RDF/XML file, both in ``sec_format.ontology_files``
SOURCES: dict[str, str] = {"sec.ttl": "sec.owl", "sec-individuals.ttl": "sec-individuals.owl",
                           "soma-alignment.ttl": "soma-alignment.owl"}

_PREFIXES = {
    "secmo": "https://w3id.org/sec/ontology#",
    "skos": "http://www.w3.org/2004/02/skos/core#",
    "dcterms": "http://purl.org/dc/terms/",
    "owl": "http://www.w3.org/2002/07/owl#",
    "soma": "http://www.ease-crc.org/ont/SOMA.owl#",
    "dul": "http://www.ontologydesignpatterns.org/ont/dul/DUL.owl#",
    "vann": "http://purl.org/vocab/vann/",
    "foaf": "http://xmlns.com/foaf/0.1/",
    "obo": "http://purl.obolibrary.org/obo/",
}

# owl:Axiom annotations point back at the restriction they annotate; that edge does not make it shared
_BACK_EDGES = (URIRef("http://www.w3.org/2002/07/owl#annotatedTarget"),
               URIRef("http://www.w3.org/2002/07/owl#annotatedSource"))


def _ontology_dir() -> Path:
    """The folder of the installed data package (the repository's ``ontology/`` in an editable install)."""
    return Path(str(resources.files("sec_format.ontology_files")))


def _relabel_tree_bnodes(g: rdflib.Graph) -> rdflib.Graph | None:
    """``g`` with blank nodes named by a hash of where they hang and what they hold, or None.

    Turtle's ``[...]`` and ``(...)`` give blank nodes that are each the object
    of at most one triple (a tree); for those a Merkle-style hash of the
    parent's IRI, the predicate and the node's own content is a stable name,
    and much cheaper than full canonicalisation. Returns None (the caller then
    canonicalises) when some blank node is shared or two names collide.
    """
    parents: dict[BNode, tuple[rdflib.term.Node, rdflib.term.Node]] = {}
    for s_, p_, o_ in g:
        if isinstance(o_, BNode) and p_ not in _BACK_EDGES:
            if o_ in parents:
                return None
            parents[o_] = (s_, p_)
    content: dict[BNode, str] = {}

    def digest(b: BNode, depth: int = 0) -> str:
        if b in content:
            return content[b]
        if depth > 10_000:
            raise RecursionError
        parts = sorted(f"{p_.n3()} {digest(o_, depth + 1) if isinstance(o_, BNode) else o_.n3()}"
                       for p_, o_ in g.predicate_objects(b))
        content[b] = hashlib.sha256("\n".join(parts).encode("utf-8")).hexdigest()
        return content[b]

    names: dict[BNode, str] = {}

    def name(b: BNode) -> str:
        if b not in names:
            parent = parents.get(b)
            where = "" if parent is None else (name(parent[0]) if isinstance(parent[0], BNode) else parent[0].n3())
            where += "" if parent is None else parent[1].n3()
            names[b] = hashlib.sha256((where + digest(b)).encode("utf-8")).hexdigest()
        return names[b]

    try:
        bnodes = {t for triple in g for t in triple if isinstance(t, BNode)}
        mapped: dict[rdflib.term.Node, rdflib.term.Node] = {b: BNode(name(b)) for b in bnodes}
    except RecursionError:
        return None
    if len(set(mapped.values())) != len(mapped):
        return None
    out = rdflib.Graph()
    for s_, p_, o_ in g:
        out.add((mapped.get(s_, s_), mapped.get(p_, p_), mapped.get(o_, o_)))
    return out


def rdfxml_from_turtle(turtle: str) -> str:
    """RDF/XML text with the same triples as ``turtle``, byte-stable across runs.

    rdflib's own RDF/XML writer orders subjects differently from run to run,
    so this writes plain RDF/XML itself: canonical blank-node labels
    (renamed ``b1``, ``b2``, ... in sorted order), subjects and properties sorted.
    """
    src = rdflib.Graph()
    src.parse(data=turtle, format="turtle")
    canon = _relabel_tree_bnodes(src) or to_canonical_graph(src)
    labels = sorted({str(t) for triple in canon for t in triple if isinstance(t, BNode)})
    bnode = {label: f"b{i}" for i, label in enumerate(labels, 1)}
    prefixes = dict(_PREFIXES)
    prefixes.update({"rdf": str(RDF), "rdfs": str(RDFS), "xsd": str(XSD)})
    by_ns = sorted(prefixes.items(), key=lambda kv: -len(kv[1]))

    def qname(uri: URIRef) -> str:
        for prefix, ns in by_ns:
            if uri.startswith(ns) and uri[len(ns):].replace("_", "a").replace("-", "a").isalnum():
                return f"{prefix}:{uri[len(ns):]}"
        raise ValueError(f"no prefix for property {uri}")

    def node_attr(term: rdflib.term.Node, about: bool) -> str:
        if isinstance(term, BNode):
            return f'rdf:nodeID="{bnode[str(term)]}"'
        return f'rdf:{"about" if about else "resource"}={quoteattr(str(term))}'

    def sort_key(term: rdflib.term.Node) -> tuple[int, str]:
        return (1, bnode[str(term)].rjust(8)) if isinstance(term, BNode) else (0, str(term))

    lines = ['<?xml version="1.0" encoding="utf-8"?>', "<rdf:RDF"]
    lines += [f'   xmlns:{p}="{ns}"' for p, ns in sorted(prefixes.items())]
    lines[-1] += ">"
    for subject in sorted(set(canon.subjects()), key=sort_key):
        lines.append(f"  <rdf:Description {node_attr(subject, True)}>")
        for p, o in sorted(canon.predicate_objects(subject), key=lambda po: (str(po[0]), po[1].n3())):
            q = qname(URIRef(str(p)))
            if isinstance(o, Literal):
                attr = ""
                if o.language:
                    attr = f' xml:lang="{o.language}"'
                elif o.datatype is not None:
                    attr = f" rdf:datatype={quoteattr(str(o.datatype))}"
                lines.append(f"    <{q}{attr}>{escape(str(o))}</{q}>")
            else:
                lines.append(f"    <{q} {node_attr(o, False)}/>")
        lines.append("  </rdf:Description>")
    lines.append("</rdf:RDF>")
    return "\n".join(lines) + "\n"


def out_of_date(folder: Path | None = None) -> list[str]:
    """Names of generated files that are missing or differ from what their source gives."""
    folder = folder or _ontology_dir()
    stale = []
    for src, dst in SOURCES.items():
        target = folder / dst
        expected = rdfxml_from_turtle((folder / src).read_text(encoding="utf-8"))
        if not target.exists() or target.read_text(encoding="utf-8") != expected:
            stale.append(dst)
    return stale


def build(folder: Path | None = None) -> list[Path]:
    """Write every generated file; returns the paths written."""
    folder = folder or _ontology_dir()
    written = []
    for src, dst in SOURCES.items():
        text = rdfxml_from_turtle((folder / src).read_text(encoding="utf-8"))
        (folder / dst).write_text(text, encoding="utf-8")
        written.append(folder / dst)
    return written


def main(argv: list[str] | None = None) -> int:
    """Command-line entry: build, or with ``--check`` report stale files."""
    parser = argparse.ArgumentParser(prog="python -m sec_format.ontology.build", description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check that the generated files are up to date")
    args = parser.parse_args(argv)
    if args.check:
        stale = out_of_date()
        for name in stale:
            print(f"out of date: {name} (run python -m sec_format.ontology.build)", file=sys.stderr)
        return 1 if stale else 0
    for path in build():
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
