"""Data package: the OWL ontology, its SHACL shapes and named SPARQL queries (read with importlib.resources)."""
