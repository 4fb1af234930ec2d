"""A plain-text table form of a SEC, for people who write SECs by hand.

::

    # put the cup on the saucer (comments start with #)
    id: put-01
    nodes: hand=hand cup saucer table=background
    times: 0 1.5 2.0 3.1
    hand  cup     N T T N
    cup   saucer  N N T T

One line per row: two node ids, then the relations (letters, separated by
spaces or written together; numeric codes 9/0/2 also read). Optional headers
before the rows: ``id:``, ``label:``, ``manipulation:``, ``nodes:`` (ids, each
optionally ``=role``), ``times:`` and ``frames:`` (one value per key event).
Without a ``nodes:`` header, ids ``H``/``hand`` are hands and ``G``/``background``
the background. Annotations and node labels have no place here.
"""

from __future__ import annotations

import os
import re
from typing import IO

from .errors import Diagnostic, InvalidSEC, Location, ReadError, Severity
from .model import ROLES, SEC, Event, Node, Row, infer_role
from .relations import parse_relations
from .inputs import SecSource, as_sec

__all__ = ["loads_text", "dumps_text", "load_text", "dump_text", "text_losses"]

_HEADERS = ("id", "label", "manipulation", "nodes", "times", "frames")
_TOKEN = re.compile(r"^[^\s#=]+$")


def loads_text(text: str, *, file: str | None = None) -> SEC:
    """A SEC from the text table; ReadError for lines that cannot be read, InvalidSEC for a bad chain."""
    headers: dict[str, tuple[int, str]] = {}
    rows: list[tuple[int, Row]] = []
    problems: list[Diagnostic] = []
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        m = re.match(r"^([A-Za-z_]+)\s*:\s*(.*)$", line)
        if m and m.group(1).lower() in _HEADERS:
            key = m.group(1).lower()
            if rows:
                problems.append(Diagnostic("text-syntax", f"header {key!r} after the first row", Severity.ERROR,
                                           Location(file=file, line=lineno)))
            elif key in headers:
                problems.append(Diagnostic("text-syntax", f"header {key!r} given twice", Severity.ERROR,
                                           Location(file=file, line=lineno)))
            headers[key] = (lineno, m.group(2).strip())
            continue
        parts = line.split()
        if len(parts) < 3:
            problems.append(Diagnostic("text-syntax", "a row needs two node ids and the relations", Severity.ERROR,
                                       Location(file=file, line=lineno)))
            continue
        a, b, rel_tokens = parts[0], parts[1], parts[2:]
        rel_text = rel_tokens[0] if len(rel_tokens) == 1 else rel_tokens
        try:
            rel = parse_relations(rel_text)
        except ValueError as exc:
            col = raw.find(rel_tokens[0]) + 1
            problems.append(Diagnostic("bad-relation", str(exc), Severity.ERROR,
                                       Location(file=file, line=lineno, column=col, pair=(a, b))))
            continue
        rows.append((lineno, Row((a, b), rel)))
    nodes: list[Node] = []
    if "nodes" in headers:
        lineno, value = headers["nodes"]
        for tok in value.split():
            nid, _, role = tok.partition("=")
            role = role or "object"
            if not nid or role not in ROLES:
                problems.append(Diagnostic("text-syntax", f"node {tok!r}: role must be one of {', '.join(ROLES)}",
                                           Severity.ERROR, Location(file=file, line=lineno)))
                continue
            nodes.append(Node(nid, role))
    declared = {n.id for n in nodes}
    for lineno, row in rows:
        for n in row.pair:
            if n not in declared:
                if "nodes" in headers:
                    problems.append(Diagnostic("undeclared-node", f"node {n!r} is not in the nodes: header",
                                               Severity.ERROR, Location(file=file, line=lineno, node=n)))
                declared.add(n)
                nodes.append(Node(n, infer_role(n)))
    n_events = len(rows[0][1].relations) if rows else 0
    times = _numbers(headers, "times", float, n_events, file, problems)
    frames = _numbers(headers, "frames", int, n_events, file, problems)
    events = None
    if times is not None or frames is not None:
        events = [Event(times[k] if times else None, frames[k] if frames else None) for k in range(n_events)]
    for lineno, row in rows:
        if len(row.relations) != n_events:
            problems.append(Diagnostic("row-length", f"row {row.pair[0]}-{row.pair[1]} has {len(row.relations)} key event{'s' if len(row.relations) != 1 else ''}, the first row has {n_events}",
                                       Severity.ERROR, Location(file=file, line=lineno, pair=row.pair)))
    if problems:
        raise ReadError(problems)
    try:
        return SEC(nodes, [r for _, r in rows], events, id=headers.get("id", (0, None))[1] or None,
                   label=headers.get("label", (0, None))[1] or None,
                   manipulation=headers.get("manipulation", (0, None))[1] or None)
    except InvalidSEC as exc:
        line_of = {frozenset(r.pair): ln for ln, r in rows}
        diags = []
        for d in exc.diagnostics:
            loc = d.location
            at = line_of.get(frozenset(loc.pair)) if loc.pair else None
            diags.append(Diagnostic(d.code, d.message, d.severity,
                                    Location(file=file, line=at, pair=loc.pair, event=loc.event, node=loc.node)))
        raise InvalidSEC(diags) from None


def _numbers(headers: dict[str, tuple[int, str]], key: str, kind: type, n: int, file: str | None,
             problems: list[Diagnostic]) -> list | None:
    if key not in headers:
        return None
    lineno, value = headers[key]
    try:
        nums = [kind(v) for v in value.split()]
    except ValueError:
        problems.append(Diagnostic("text-syntax", f"{key}: values must be {'integers' if kind is int else 'numbers'}",
                                   Severity.ERROR, Location(file=file, line=lineno)))
        return None
    if len(nums) != n:
        problems.append(Diagnostic("text-syntax", f"{key}: {len(nums)} value{'s' if len(nums) != 1 else ''} for {n} key event{'s' if n != 1 else ''}", Severity.ERROR,
                                   Location(file=file, line=lineno)))
        return None
    return nums


def text_losses(sec: SEC) -> list[str]:
    """What the text table cannot hold of ``sec`` (empty when it is lossless)."""
    lost = []
    if sec.annotations:
        lost.append(f"{len(sec.annotations)} annotations")
    if any(n.label is not None for n in sec.nodes):
        lost.append("node labels")
    if any(e.extra or e.confidence is not None for e in sec.events):
        lost.append("event metadata other than time and frame")
    if any(r.confidence is not None for r in sec.rows) or sec.meta:
        lost.append("confidences and metadata")
    if any(e.time is None for e in sec.events) and any(e.time is not None for e in sec.events):
        lost.append("times of some key events")
    if sec.label and "\n" in sec.label:
        lost.append("a multi-line label")
    return lost


def dumps_text(sec: SecSource) -> str:
    """The SEC as a text table (see :func:`text_losses` for what it leaves out)."""
    sec = as_sec(sec, "dumps_text", "sec")
    for n in sec.nodes:
        if not _TOKEN.match(n.id):
            raise ValueError(f"node id {n.id!r} cannot be written in the text table (spaces, '#' or '=')")
    out = ["# Semantic Event Chain (sec text table)"]
    for key in ("id", "label", "manipulation"):
        value = getattr(sec, key)
        if value:
            out.append(f"{key}: {value.splitlines()[0]}")
    out.append("nodes: " + " ".join(f"{n.id}={n.role}" for n in sec.nodes))
    if sec.events and all(e.time is not None for e in sec.events):
        out.append("times: " + " ".join(repr(e.time) if isinstance(e.time, float) else str(e.time) for e in sec.events))
    if sec.events and all(e.frame is not None for e in sec.events):
        out.append("frames: " + " ".join(str(e.frame) for e in sec.events))
    wa = max(len(r.pair[0]) for r in sec.rows)
    wb = max(len(r.pair[1]) for r in sec.rows)
    for r in sec.rows:
        out.append(f"{r.pair[0].ljust(wa)}  {r.pair[1].ljust(wb)}  {' '.join(r.relations)}")
    return "\n".join(out) + "\n"


def load_text(fp: str | os.PathLike[str] | IO[str]) -> SEC:
    from .document import read_text_file

    if isinstance(fp, (str, os.PathLike)):
        return loads_text(read_text_file(fp), file=str(fp))
    return loads_text(fp.read(), file=getattr(fp, "name", None))


def dump_text(sec: SecSource, fp: str | os.PathLike[str] | IO[str]) -> None:
    """Write the text table of ``sec`` to a path (atomically) or an open text file."""
    sec = as_sec(sec, "dump_text", "sec")
    from .document import write_text_to

    write_text_to(fp, dumps_text(sec))
