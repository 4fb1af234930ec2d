"""Adapters at the edge: files of other formats turned into SECs and back.

Each module reads and/or writes one family of files (GraphML key-event
sheets, the MANIAC legacy files, MCAP logs, RDF); :mod:`.registry` maps file
names and format names to them. Converters import the model; the model never
imports a converter. (Execution's MuJoCo simulation and Foxglove scenes moved to
:mod:`sec_format.execution`: they are no format adapters.)

May import: :mod:`sec_format.core`, and :mod:`sec_format.ontology` (RDF, the
MANIAC tool names). Installed as ``sec_format.converters``.
"""
