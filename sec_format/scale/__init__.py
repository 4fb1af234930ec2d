"""Scale-out: many inputs at once, and corpora in a SPARQL store.

:mod:`.batch` runs a function over many inputs on this machine or a Dask
cluster (inputs from globs, folders, manifests, URLs; results as JSON Lines or
Parquet); :mod:`.store` keeps SEC corpora in Oxigraph or a SPARQL 1.1 server.

May import: :mod:`sec_format.core`, :mod:`sec_format.ontology` and the
converters (RDF). Nothing here knows a command or a recognition method.
"""
