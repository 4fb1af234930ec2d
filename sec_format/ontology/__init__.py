"""The manipulation ontology: access and SPARQL, the RDF/XML build, the reviewers' checks, the fundamental SECs.

:mod:`.access` is the library (typed accessors, SPARQL over pyoxigraph); its
public names are also attributes of this package, so
``from sec_format import ontology; ontology.instantiation("put on top")`` reads
as before. :mod:`.build` regenerates the RDF/XML copies
(``python -m sec_format.ontology.build``), :mod:`.checks` runs the OWL 2 DL
profile, term and query checks, :mod:`.fundamental` gives the six SECs of Fig. 7a.

May import: :mod:`sec_format.core`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .access import *  # noqa: F403


def __getattr__(name: str) -> Any:
    """The public names of :mod:`.access`, loaded on first use (so ``import sec_format.ontology.build`` stays light)."""
    if name.startswith("_"):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    access = importlib.import_module(f"{__name__}.access")  # not `from . import`: that asks this hook again
    try:
        return getattr(access, name)
    except AttributeError:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
