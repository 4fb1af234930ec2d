"""Fast path for sheets in our writer's own line layout (a strict line grammar instead of a tree)."""

from __future__ import annotations

import os
import re
from typing import Iterator

from ..errors import ReadError
from . import xmlsafe
from .graphml_keys import _KEYS, _T_DATA, _T_GRAPHML, _T_KEY, NS, _PROLOG, _PROLOG_LINES
from .graphml_read import _Key, _RawGraph, _Reader, _ann_fast, _convert

__all__ = ["_read_fast"]

# Our writer emits one element per line in a fixed layout. For such files a
# strict line grammar (regular expressions that accept only well-formed
# element lines: NMTOKEN ids, text without markup, control characters or
# entity references other than the five predefined ones and &#13;) reads the
# sheets several times faster than building an lxml tree. The header must be
# the writer's own key declarations word for word (else it is parsed by the
# hardened lxml parser and checked against the key table). Anything outside
# the grammar, or any semantic problem, sends the whole file to the careful
# iterparse path, which reports problems with their line.
_ID_RE = r"[A-Za-z0-9._-]+"
_TCHAR = "[^<&\x00-\x08\x0b\x0c\x0e-\x1f\r\ufffe\uffff]"
_TEXT_RE = rf"{_TCHAR}*(?:&(?:amp|lt|gt|quot|apos|#13);{_TCHAR}*)*"
_DATA_RE = re.compile(rf'<data key="([a-z0-9_]+)">({_TEXT_RE})</data>')
_FAST_NODE = re.compile(rf'    <node id="({_ID_RE})">((?:<data key="[a-z0-9_]+">{_TEXT_RE}</data>)*)</node>')
_FAST_EDGE = re.compile(rf'    <edge source="({_ID_RE})" target="({_ID_RE})"'
                        rf'(?:/>|>((?:<data key="[a-z0-9_]+">{_TEXT_RE}</data>)*)</edge>)')
_FAST_GDATA = re.compile(rf'    <data key="(g_[a-z0-9_]+)">({_TEXT_RE})</data>')
_FAST_FDATA = re.compile(rf'  <data key="(G_[a-z0-9_]+)">({_TEXT_RE})</data>')
_FAST_GRAPH = re.compile(rf'  <graph id="({_ID_RE})" edgedefault="undirected">')
_FAST_BLOCK = 4 << 20


def _unescape(text: str) -> str:
    return (text.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", '"').replace("&apos;", "'")
            .replace("&#13;", "\r").replace("&amp;", "&"))


class _Fallback(Exception):
    """The fast path cannot read this file; the careful path will (or will say why not)."""


def _blocks(source: "str | os.PathLike[str] | bytes") -> Iterator[bytes]:
    if isinstance(source, (bytes, bytearray, memoryview)):
        yield bytes(source)
        return
    with open(source, "rb") as fh:
        while True:
            b = fh.read(_FAST_BLOCK)
            if not b:
                return
            yield b


def _fast_lines(source: "str | os.PathLike[str] | bytes") -> Iterator[str]:
    """The file as text lines, decoded block by block (a block always ends at a newline byte)."""
    rest = b""
    for block in _blocks(source):
        data = rest + block
        cut = data.rfind(b"\n") + 1
        rest = data[cut:]
        if len(rest) > 4 * _FAST_BLOCK:
            raise _Fallback  # no line layout at all (e.g. everything on one line)
        if cut:
            try:
                text = data[:cut].decode("utf-8")
            except UnicodeDecodeError:
                raise _Fallback from None
            yield from text.split("\n")[:-1]
    if rest:
        try:
            yield rest.decode("utf-8")
        except UnicodeDecodeError:
            raise _Fallback from None


def _read_fast(reader: "_Reader", source: "str | os.PathLike[str] | bytes") -> bool:
    """Fill ``reader`` from our own sheets by the line grammar; False if the file is not in that layout."""
    try:
        _read_fast_or_raise(reader, source)
        return True
    except _Fallback:
        return False


def _read_fast_or_raise(reader: "_Reader", source: "str | os.PathLike[str] | bytes") -> None:
    lines = _fast_lines(source)
    header: list[str] = []
    for line in lines:
        if line.startswith("  <graph "):
            first_graph = line
            break
        header.append(line)
        if len(header) > len(_KEYS) + 64:
            raise _Fallback  # our header is the keys and a few data lines
    else:
        raise _Fallback
    if "\n".join(header[:_PROLOG_LINES]) + "\n" == _PROLOG:
        # the writer's own declarations, word for word: no need to parse them again
        reader.keys = {kid: _Key(kid, for_, name, typ) for kid, for_, name, typ in _KEYS}
        for line in header[_PROLOG_LINES:]:
            m = _FAST_FDATA.fullmatch(line)
            if m is None or m.group(1) not in reader.keys:
                raise _Fallback
            key = reader.keys[m.group(1)]
            try:
                reader.file_data[key.name] = _convert(_unescape(m.group(2)), key.type)
            except ValueError:
                raise _Fallback from None
    else:
        head = ("\n".join(header) + "\n</graphml>\n").encode("utf-8")
        if not head.lstrip().startswith(b"<?xml") or b"UTF-8" not in head[:60]:
            raise _Fallback
        try:
            root = xmlsafe.parse(head, reader.file).getroot()
        except ReadError:
            raise _Fallback from None
        if root.tag != _T_GRAPHML or any(isinstance(c.tag, str) and c.tag not in (_T_KEY, _T_DATA, f"{{{NS}}}desc")
                                         for c in root):
            raise _Fallback  # a graph (or anything else) in what looked like the header
        try:
            reader._pending(root, None)
        except ReadError:
            raise _Fallback from None
    if {(k.id, k.for_, k.name, k.type) for k in reader.keys.values()} != set(_KEYS) or len(reader.keys) != len(_KEYS):
        raise _Fallback
    reader._decide()
    if not reader.ours:
        raise _Fallback
    node_keys = frozenset(kid for kid, for_, _, _ in _KEYS if for_ in ("node", "all"))
    edge_keys = frozenset(kid for kid, for_, _, _ in _KEYS if for_ == "all")
    gk = {kid: reader.keys[kid] for kid, for_, _, _ in _KEYS if for_ == "graph"}
    to_id = reader.to_id
    lineno = len(header)
    raw: _RawGraph | None = None
    done = False
    node_re, edge_re, data_re = _FAST_NODE.fullmatch, _FAST_EDGE.fullmatch, _DATA_RE.findall
    seen: set[str] = set()

    def start(line: str, n: int) -> _RawGraph:
        m = _FAST_GRAPH.fullmatch(line)
        if m is None:
            raise _Fallback
        return _RawGraph(m.group(1), n, {}, [], {}, {}, [])

    raw = start(first_graph, lineno + 1)
    lineno += 1
    k = 0
    for line in lines:
        lineno += 1
        if done:
            if line:
                raise _Fallback
            continue
        tag = line[4:9]
        if raw is not None and tag == "<node":
            m = node_re(line)
            if m is None:
                raise _Fallback
            x, body = m.group(1), m.group(2)
            if x in seen:
                raise _Fallback
            seen.add(x)
            raw.nodes.append(x)
            raw.node_line[x] = lineno
            if body:
                vals = dict(data_re(body))  # key ids are the attribute names
                if not node_keys.issuperset(vals):
                    raise _Fallback  # an undeclared key: the careful path names it
                if "&" in body:
                    vals = {a: _unescape(b) for a, b in vals.items()}
                if "ann_index" in vals:
                    try:
                        raw.anns.append(_ann_fast(vals, k, to_id.get(x, x), None, to_id))
                    except (ValueError, TypeError, KeyError):
                        raise _Fallback from None
        elif raw is not None and tag == "<edge":
            m = edge_re(line)
            if m is None:
                raise _Fallback
            s_, t_, body = m.group(1), m.group(2), m.group(3)
            raw.edges.append((s_, t_, lineno, {}))
            if body:
                vals = dict(data_re(body))
                if not edge_keys.issuperset(vals):
                    raise _Fallback
                if "&" in body:
                    vals = {a: _unescape(b) for a, b in vals.items()}
                if "ann_index" in vals:
                    try:
                        raw.anns.append(_ann_fast(vals, k, None, (to_id.get(s_, s_), to_id.get(t_, t_)), to_id))
                    except (ValueError, TypeError, KeyError):
                        raise _Fallback from None
        elif raw is not None and tag == "<data":
            m = _FAST_GDATA.fullmatch(line)
            if m is None or m.group(1) not in gk:
                raise _Fallback
            key = gk[m.group(1)]
            try:
                raw.data[key.name] = _convert(_unescape(m.group(2)), key.type)
            except ValueError:
                raise _Fallback from None
        elif raw is not None and line == "  </graph>":
            if any(s_ not in seen or t_ not in seen for s_, t_, _, _ in raw.edges):
                raise _Fallback
            reader.graphs.append(raw)
            raw = None
            seen = set()
            k += 1
        elif raw is None and line.startswith("  <graph "):
            raw = start(line, lineno)
        elif raw is None and line == "</graphml>":
            done = True
        else:
            raise _Fallback
    if not done:
        raise _Fallback


