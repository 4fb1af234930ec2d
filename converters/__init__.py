"""Adapters at the edge: files of other formats turned into SECs and back.

Each module reads and/or writes one family of files (GraphML key-event
sheets, the MANIAC legacy files, MCAP logs, RDF); :mod:`.registry` maps file
names and format names to them. Converters import the model; the model never
imports a converter.
"""
