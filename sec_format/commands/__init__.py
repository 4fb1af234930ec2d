"""The ``sec`` subcommands (one module per group), imported by :mod:`sec_format.cli` on first use.

Each public module holds click commands; the private ones hold what several
commands share (:mod:`._common`: options, error lines, exit codes;
:mod:`._batch`: batch mode; :mod:`._shared`: per-input records and helpers;
:mod:`._group`: the help of command groups) and import no public command module.

May import: every layer below (core, ontology, converters, scale, recognition, execution).
"""
