"""Mutation fuzzing of every reader through the real CLI entry point (issue 10, "A fuzz campaign").

Seeds (the repository's test data and documents generated in every format by
the toolkit's own writers) are mutated by structure-aware mutators (a JSON
tree, text-table lines and tokens, an XML tree for GraphML and MANIAC, MCAP
records rewritten with the ``mcap`` library, RDF lines and literals) and by
byte-level ones. Each mutant is run through ``sec_format.cli.main`` with a
fresh argv, in a worker process that has a memory cap (``RLIMIT_AS``) and is
killed at a time cap, and judged by these oracles:

* no Python traceback and no ``internal error`` on either stream;
* an exit code from the documented table (the ``EXIT_*`` constants of
  :mod:`sec_format.commands._common`, read at run time);
* no output left half-written: after a failed ``convert`` the output folder is
  empty, after a successful one it holds the target and nothing else;
* every mutant that ``sec validate`` accepts round-trips through every
  writer: ``sec convert`` to each format succeeds (or refuses with a clean
  error) and the file reads back equal (the text table: where
  :func:`~sec_format.core.textformat.text_losses` says it is lossless).

Failures that belong to an open point of issue 10 are listed, as data, in
``tests/fuzz_known.json`` (one entry per point: delete it once fixed); they
are counted as ``known:<id>``; anything else is a failure. Used by
``tests/test_fuzz.py`` (a short run; a long one with ``--runslow``) and by
``bench/fuzz.py --mutants N --seed S``.
"""

from __future__ import annotations

import copy
import io
import json
import os
import pickle
import random
import re
import select
import shutil
import struct
import subprocess
import sys
import tempfile
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
KNOWN_FILE = HERE / "fuzz_known.json"

#: formats fuzzed, with the file name a mutant gets (MANIAC mutants are folders)
FORMATS = {"json": "doc.json", "text": "doc.sec", "graphml": "doc.graphml", "maniac": "rec",
           "mcap": "doc.mcap", "turtle": "doc.ttl", "nt": "doc.nt", "json-ld": "doc.jsonld"}
#: every writer a valid document must survive, with the extension of its output
WRITERS = {"json": ".json", "text": ".sec", "graphml": ".graphml", "mcap": ".mcap", "turtle": ".ttl",
           "nt": ".nt", "json-ld": ".jsonld"}
#: memory cap of a worker process, and time cap of one CLI run (seconds)
MEMORY_CAP = 2 << 30
TIME_CAP = 20.0
#: largest mutant (bytes); growth mutators stop there
MAX_SIZE = 2 << 20

INTERESTING_STRINGS = [
    "", " ", "\x00", "a\x00b", "\x1b]0;title\x07", "\x1b[31mred", "\x9b2J", "\r", "\b", "\u202e", "\ufeff",
    "é", "\U0001f600", "\udc80"[:0] + "\ud7ff", "x" * 5000, "NaN", "Infinity", "-Infinity", "1e999", "-0",
    "0x1F", "1_000", "  1  ", "true", "null", "[]", "{}", "#", "=", "hand", "background", "A", "N", "T", "X",
    "9", "0", "2", "ANT", "NTN", "a b", "http://example.org/x y", "<", ">", "&amp;", "&ent;", "]]>", "\\",
    '"', "'", "\n", "\t", "%", "{{", "..", "/", "../../etc/passwd",
]
INTERESTING_NUMBERS = [0, -1, 1, 2, 3, 9, 255, 256, 65535, 2 ** 31, 2 ** 63, -(2 ** 63), 10 ** 30, 10 ** 400,
                       0.5, -0.0, 1e308, 1e-320, 3.0, 2.5]


# ------------------------------------------------------------------ mutants
@dataclass
class Mutant:
    """One input: its format, its files (a single file, or the files of a folder) and how it was made."""

    fmt: str
    files: dict[str, bytes]
    seed: str
    ops: list[str] = field(default_factory=list)
    #: a raw MCAP log (contacts): read with ``sec extract`` instead of as a SEC log
    raw_log: bool = False

    @property
    def name(self) -> str:
        return FORMATS[self.fmt]

    @property
    def size(self) -> int:
        return sum(map(len, self.files.values()))

    def write(self, where: Path) -> Path:
        """Materialise under ``where``; returns the path to give the CLI."""
        target = where / self.name
        if self.fmt == "maniac":
            target.mkdir()
            for rel, data in self.files.items():
                (target / rel).write_bytes(data)
        else:
            target.write_bytes(self.files[self.name])
        return target


# ------------------------------------------------------------------ mutators
Rng = random.Random


def _pick_string(rng: Rng) -> str:
    s = rng.choice(INTERESTING_STRINGS)
    return s * rng.choice((1, 1, 1, 2, 50)) if len(s) < 10 else s


def mutate_bytes(data: bytes, rng: Rng, other: bytes | None = None) -> tuple[bytes, str]:
    """One byte-level mutation (the format-blind fallback, and the binary parts of MCAP)."""
    b = bytearray(data)
    op = rng.choice(("flip", "set", "insert", "delete", "duplicate", "truncate", "splice", "magic"))
    n = len(b)
    if n == 0:
        return bytes(rng.randbytes(rng.randint(1, 16))), "random"
    i = rng.randrange(n)
    if op == "flip":
        for _ in range(rng.randint(1, 4)):
            j = rng.randrange(n)
            b[j] ^= 1 << rng.randrange(8)
    elif op == "set":
        b[i] = rng.choice((0, 0xFF, 0x7F, 0x80, ord("\n"), ord('"'), ord("<"), ord("9")))
    elif op == "insert":
        b[i:i] = rng.choice((b"\x00", b"\xff\xfe", "é".encode(), b"\r\n", b"<!--", b"9" * 40, rng.randbytes(8)))
    elif op == "delete":
        del b[i:i + rng.randint(1, max(1, n // 8))]
    elif op == "duplicate":
        j = min(n, i + rng.randint(1, 256))
        b[j:j] = b[i:j] * rng.choice((1, 2, 16))
    elif op == "truncate":
        del b[i:]
    elif op == "splice" and other:
        j = rng.randrange(len(other))
        b = b[:i] + bytearray(other[j:j + rng.randint(1, 512)]) + b[i:]
    else:  # little-endian length/opcode-like fields: the interesting integers
        k = rng.choice((1, 4, 8))
        v = rng.choice((0, 1, 0xFF, 0xFFFF, 0x7FFFFFFF, 0xFFFFFFFF, 2 ** 63 - 1))
        b[i:i + k] = (v & ((1 << (8 * k)) - 1)).to_bytes(k, "little")
    return bytes(b[:MAX_SIZE]), f"bytes:{op}"


def _walk(value: Any, path: tuple[Any, ...] = ()) -> Iterator[tuple[tuple[Any, ...], Any]]:
    yield path, value
    if isinstance(value, dict):
        for k, v in value.items():
            yield from _walk(v, path + (k,))
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from _walk(v, path + (i,))


def _set(doc: Any, path: tuple[Any, ...], value: Any) -> Any:
    if not path:
        return value
    parent = doc
    for p in path[:-1]:
        parent = parent[p]
    parent[path[-1]] = value
    return doc


def _relations_variant(rel: str, rng: Rng) -> str:
    ops = [lambda r: r[:-1], lambda r: r + rng.choice("ANTX"), lambda r: r.lower(), lambda r: r[::-1],
           lambda r: r.replace("N", "A", 1), lambda r: r.replace("T", "N"), lambda r: "",
           lambda r: r * 50, lambda r: r.replace("A", "N"), lambda r: " ".join(r), lambda r: r.translate({78: "0", 84: "2", 65: "9"})]
    return rng.choice(ops)(rel)


def _random_json_value(rng: Rng, depth: int = 0) -> Any:
    kind = rng.randrange(8 if depth < 3 else 5)
    if kind == 0:
        return None
    if kind == 1:
        return rng.choice((True, False))
    if kind == 2:
        return rng.choice(INTERESTING_NUMBERS)
    if kind == 3 or kind == 4:
        return _pick_string(rng)
    if kind == 5:
        return [_random_json_value(rng, depth + 1) for _ in range(rng.randint(0, 3))]
    return {_pick_string(rng)[:20]: _random_json_value(rng, depth + 1) for _ in range(rng.randint(0, 3))}


DEEP = "@@DEEP@@"


def mutate_json_value(doc: Any, rng: Rng) -> tuple[Any, str]:
    """One structure-aware mutation of parsed JSON (a SEC document, an MCAP message, JSON-LD)."""
    spots = list(_walk(doc))
    path, value = rng.choice(spots)
    op = rng.choice(("type", "delete", "add", "string", "number", "relations", "duplicate", "swap", "deep",
                     "empty", "nonfinite", "id", "long"))
    if op == "long":  # a long array of bad elements: rows of {}, relation lists of "X", @type lists
        lists = [(p, v) for p, v in spots if isinstance(v, list)]
        if lists:
            path, value = rng.choice(lists)
            bad = rng.choice(({}, "X", 7, f"https://example.org/type/{rng.randrange(10 ** 6)}"))
            value.extend([bad] * rng.choice((300, 20_000, 100_000)))
            return doc, "json:long"
        op = "type"
    if op == "relations":
        rels = [(p, v) for p, v in spots if p and p[-1] == "relations" and isinstance(v, str)]
        if rels:
            path, value = rng.choice(rels)
            return _set(doc, path, _relations_variant(value, rng)), "json:relations"
        op = "string"
    if op == "id":
        ids = [(p, v) for p, v in spots if p and p[-1] in ("id", "node", "frame") and isinstance(v, str)]
        if ids:
            path, value = rng.choice(ids)
            return _set(doc, path, rng.choice((value + _pick_string(rng), _pick_string(rng), value.upper()))), "json:id"
        op = "string"
    if op == "delete" and path:
        parent = doc
        for p in path[:-1]:
            parent = parent[p]
        del parent[path[-1]]
        return doc, "json:delete"
    if op == "add":
        containers = [(p, v) for p, v in spots if isinstance(v, (dict, list))]
        path, value = rng.choice(containers) if containers else ((), doc)
        if isinstance(value, dict):
            value[rng.choice(("extra", "confidence", "time", "frame", "role", "label", "pose", _pick_string(rng)[:10]))] = \
                _random_json_value(rng)
        elif isinstance(value, list):
            value.insert(rng.randint(0, len(value)), _random_json_value(rng) if not value or rng.random() < 0.5
                         else json.loads(json.dumps(rng.choice(value))))
        return doc, "json:add"
    if op == "duplicate":
        lists = [(p, v) for p, v in spots if isinstance(v, list) and v]
        if lists:
            path, value = rng.choice(lists)
            value.extend(json.loads(json.dumps(value[: rng.randint(1, len(value))])) * rng.choice((1, 1, 30)))
            return doc, "json:duplicate"
    if op == "swap":
        lists = [(p, v) for p, v in spots if isinstance(v, list) and len(v) > 1]
        if lists:
            path, value = rng.choice(lists)
            rng.shuffle(value)
            return doc, "json:swap"
    if op == "deep":
        return _set(doc, path, DEEP), "json:deep"
    if op == "empty":
        return _set(doc, path, type(value)() if isinstance(value, (dict, list, str)) else None), "json:empty"
    if op == "nonfinite":
        nums = [(p, v) for p, v in spots if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if nums:
            path, value = rng.choice(nums)
            return _set(doc, path, rng.choice((float("inf"), float("nan"), 1e308 * 10, 10 ** 400))), "json:nonfinite"
    if op == "number":
        return _set(doc, path, rng.choice(INTERESTING_NUMBERS)), "json:number"
    if op == "string":
        return _set(doc, path, _pick_string(rng)), "json:string"
    return _set(doc, path, _random_json_value(rng)), "json:type"


def dump_json(doc: Any, rng: Rng) -> bytes:
    """Text of a mutated JSON value; the DEEP marker becomes thousands of nested brackets."""
    text = json.dumps(doc, ensure_ascii=rng.random() < 0.5, allow_nan=True)
    if DEEP in text:
        n = rng.choice((200, 3000, 50_000))
        text = text.replace(json.dumps(DEEP), "[" * n + "]" * n, 1)
    return text.encode("utf-8", "surrogatepass")


def mutate_json(data: bytes, rng: Rng) -> tuple[bytes, str]:
    try:
        doc = json.loads(data)
    except (ValueError, RecursionError):
        return mutate_bytes(data, rng)
    ops = []
    for _ in range(rng.randint(1, 3)):
        doc, op = mutate_json_value(doc, rng)
        ops.append(op)
    return dump_json(doc, rng)[:MAX_SIZE], "+".join(ops)


def mutate_lines(data: bytes, rng: Rng, tokens: list[str]) -> tuple[bytes, str]:
    """Line and token mutations for the line-oriented formats (text table, SEC.dat, N-Triples, Turtle)."""
    text = data.decode("utf-8", "replace")
    lines = text.split("\n")
    op = rng.choice(("delete", "duplicate", "swap", "token", "token", "insert", "join", "long", "space"))
    i = rng.randrange(len(lines))
    if op == "delete":
        del lines[i]
    elif op == "duplicate":
        lines[i:i] = [lines[i]] * rng.choice((1, 1, 3, 2000))
    elif op == "swap":
        j = rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    elif op == "token":
        parts = re.split(r"(\s+)", lines[i])
        words = [k for k, p in enumerate(parts) if p and not p.isspace()]
        if words:
            k = rng.choice(words)
            parts[k] = rng.choice(tokens + [_pick_string(rng), parts[k] * 2, parts[k][:-1]])
        lines[i] = "".join(parts)
    elif op == "insert":
        lines.insert(i, rng.choice(tokens + [_pick_string(rng)]))
    elif op == "join" and i + 1 < len(lines):
        lines[i:i + 2] = [lines[i] + lines[i + 1]]
    elif op == "long":
        lines[i] = lines[i] + " " + rng.choice(tokens or ["x"]) * rng.choice((100, 10_000))
    else:
        lines[i] = lines[i].replace(" ", rng.choice(("\t", "  ", "\u00a0", "")), 1)
    return "\n".join(lines).encode("utf-8", "surrogatepass")[:MAX_SIZE], f"lines:{op}"


TEXT_TOKENS = ["N", "T", "A", "X", "NTN", "9", "0", "2", "1", "id:", "nodes:", "times:", "frames:", "label:",
               "manipulation:", "hand=hand", "cup=background", "x=alien", "#", "hand", "cup", "times: 0 1 nan",
               "frames: 1.5", "manipulation: Stir", "hand hand N T"]
DAT_TOKENS = ["0", "1", "9", "2", "-1", "", "\t", "1.0", "99999999999999999999", "a", "0\t0\t0"]
RDF_TOKENS = ['"four"^^<http://www.w3.org/2001/XMLSchema#nonNegativeInteger>', '"1e999"^^<http://www.w3.org/2001/XMLSchema#double>',
              '"NaN"^^<http://www.w3.org/2001/XMLSchema#double>', '<http://a b>', '<not an iri>', '"x"@en',
              '"-1"^^<http://www.w3.org/2001/XMLSchema#integer>', '"[[[[[[[[]]]]]]]]"^^<http://www.w3.org/1999/02/22-rdf-syntax-ns#JSON>',
              '"' + "[" * 3000 + "]" * 3000 + '"^^<http://www.w3.org/1999/02/22-rdf-syntax-ns#JSON>',
              '_:b0', '.', ';', ',', '(', ')', '[', ']', '@prefix x: <http://x/> .', 'a', '"\\u0000"', '"\\x"', '<>',
              '"' + "9" * 400 + '"^^<http://www.w3.org/2001/XMLSchema#integer>', '"2.5"^^<http://www.w3.org/2001/XMLSchema#int>']


def mutate_xml(data: bytes, rng: Rng) -> tuple[bytes, str]:
    """Structure-aware XML mutation (GraphML sheets, MANIAC GraphML.xml), or a textual hostile prefix."""
    from lxml import etree

    op = rng.choice(("tree", "tree", "tree", "tree", "prefix", "bytes"))
    if op == "bytes":
        return mutate_bytes(data, rng)
    if op == "prefix":
        decl = rng.choice((
            b'<?xml version="1.0"?>\n<!DOCTYPE g [<!ENTITY e "x">]>\n',
            b'<?xml version="1.0"?>\n<!DOCTYPE g [<!ENTITY a "aaaaaaaaaa"><!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>\n',
            b'<?xml version="1.0"?>\n<!DOCTYPE g SYSTEM "http://example.org/x.dtd">\n',
            b'<?xml version="1.0" encoding="latin-1"?>\n', b"\xef\xbb\xbf", b'<?xml version="1.1"?>\n',
        ))
        body = re.sub(rb"^\s*<\?xml[^>]*\?>\s*", b"", data, count=1)
        return decl + body, "xml:prefix"
    try:
        parser = etree.XMLParser(resolve_entities=False, no_network=True, huge_tree=False, remove_blank_text=False)
        root = etree.fromstring(data, parser)
    except etree.XMLSyntaxError:
        return mutate_bytes(data, rng)
    elems = [e for e in root.iter() if isinstance(e.tag, str)]
    embedded = [e for e in elems if (e.text or "").lstrip()[:1] in ("[", "{")]
    if embedded and rng.random() < 0.25:
        # JSON held in a <data> field (sec_nodes, sec_rows, event_extra, ...): mutated as JSON
        e = rng.choice(embedded)
        e.text = mutate_json(e.text.encode("utf-8"), rng)[0].decode("utf-8", "replace")
        return etree.tostring(root, xml_declaration=True, encoding="UTF-8")[:MAX_SIZE], "xml:embedded-json"
    events = [e for e in elems if e.get("key") == "g_event"]
    roles = [e for e in elems if e.get("key") == "role"]
    if (events or roles) and rng.random() < 0.15:  # our sheets contradicting themselves
        if events and (not roles or rng.random() < 0.6):
            a, b = rng.choice(events), rng.choice(events)
            a.text, b.text = (b.text, a.text) if rng.random() < 0.5 else (b.text, b.text)
            what = "g_event"
        else:
            e = rng.choice(roles)
            e.text = rng.choice(("hand", "object", "tool", "background", "Hand", ""))
            what = "role"
        return etree.tostring(root, xml_declaration=True, encoding="UTF-8")[:MAX_SIZE], f"xml:{what}"
    what = "none"
    for _ in range(rng.randint(1, 3)):
        e = rng.choice(elems)
        what = rng.choice(("delete", "duplicate", "attr", "attr", "text", "text", "delattr", "tag", "nest", "move"))
        parent = e.getparent()
        if what == "delete" and parent is not None:
            parent.remove(e)
            elems = [x for x in root.iter() if isinstance(x.tag, str)]
        elif what == "duplicate" and parent is not None:
            for _ in range(rng.choice((1, 1, 2, 500))):
                parent.insert(parent.index(e), copy.deepcopy(e))
        elif what == "attr" and e.attrib:
            k = rng.choice(list(e.attrib))
            e.set(k, rng.choice((_pick_string(rng).replace("\x00", ""), e.get(k) + "x", "", "-1", "1e999", "nan",
                                 "NoConnection", "Touching", "all", "node", "edge", "double", "string", "long")))
        elif what == "text":
            e.text = rng.choice(("1e999", "nan", "", "-0", "[" * 3000 + "]" * 3000, '{"a": ' * 2000 + "1" + "}" * 2000,
                                 "true", "maybe", "9" * 400, "[1, 2", '[{"id": "x"}]', "0x10",
                                 _pick_string(rng).replace("\x00", "")))
        elif what == "delattr" and e.attrib:
            del e.attrib[rng.choice(list(e.attrib))]
        elif what == "tag":
            e.tag = rng.choice(("node", "edge", "graph", "data", "key", "hyperedge", "KeyFrame", "Node", "Edge",
                                "{http://graphml.graphdrawing.org/xmlns}graph", "{http://x}node"))
        elif what == "nest":
            child = etree.SubElement(e, e.tag if rng.random() < 0.5 else "{http://graphml.graphdrawing.org/xmlns}graph")
            child.set("id", "nested")
        elif what == "move" and parent is not None:
            other = rng.choice(elems)
            if other is not e and e not in other.iterancestors():
                parent.remove(e)
                other.append(e)
                elems = [x for x in root.iter() if isinstance(x.tag, str)]
        if not elems:
            break
    return etree.tostring(root, xml_declaration=rng.random() < 0.7, encoding="UTF-8")[:MAX_SIZE], f"xml:{what}"


def mcap_bomb(rng: Rng) -> bytes:
    """A log of one hostile chunk: zstd or lz4 zeros declaring their size or less, or a frame without a size."""
    from mcap_helpers import one_chunk_log, zeros_compressed

    compression = rng.choice(("zstd", "lz4"))
    n = rng.choice((1 << 20, 16 << 20, 64 << 20))
    data = zeros_compressed(compression, n, store_size=rng.random() < 0.5)
    return one_chunk_log(data, compression, rng.choice((n, 1000, 0, n + 1)))[:MAX_SIZE]


def mutate_mcap(data: bytes, rng: Rng) -> tuple[bytes, str]:
    """Rewrite an MCAP file with mutated records (via the ``mcap`` library), or mutate its bytes, or a chunk bomb."""
    if rng.random() < 0.05:
        return mcap_bomb(rng), "mcap:bomb"
    if rng.random() < 0.35:
        return mutate_bytes(data, rng)
    try:
        from mcap.reader import make_reader
        from mcap.writer import Writer

        reader = make_reader(io.BytesIO(data))
        header = reader.get_header()
        schemas: dict[int, Any] = {}
        channels: dict[int, Any] = {}
        messages = []
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            if schema is not None:
                schemas[schema.id] = schema
            channels[channel.id] = channel
            messages.append(message)
        metadata = list(reader.iter_metadata())
        attachments = list(reader.iter_attachments())
    except Exception:  # not readable by the library: byte-level only
        return mutate_bytes(data, rng)
    op = rng.choice(("message", "message", "message", "drop", "duplicate", "time", "metadata", "metadata",
                     "channel", "schema", "attachment"))
    if op == "message" and messages:
        m = rng.choice(messages)
        new, _ = mutate_json(m.data, rng) if m.data[:1] in (b"{", b"[") else mutate_bytes(m.data, rng)
        m.data = new
    elif op == "drop" and messages:
        del messages[rng.randrange(len(messages))]
    elif op == "duplicate" and messages:
        messages.extend(messages[: rng.randint(1, len(messages))])
    elif op == "time" and messages:
        m = rng.choice(messages)
        m.log_time = rng.choice((0, 2 ** 64 - 1, m.log_time - 10 ** 9 if m.log_time > 10 ** 9 else 0, m.log_time))
        m.publish_time = m.log_time
    elif op == "metadata" and metadata:
        md = rng.choice(metadata)
        key = rng.choice(list(md.metadata) or ["x"])
        value = md.metadata.get(key, "")
        if value[:1] in ("{", "["):
            new, _ = mutate_json(value.encode(), rng)
            md.metadata[key] = new.decode("utf-8", "replace")
        else:
            md.metadata[key] = rng.choice((_pick_string(rng), value + "x", "-1", "1e999", "[" * 3000 + "]" * 3000))
    elif op == "channel" and channels:
        ch = rng.choice(list(channels.values()))
        setattr(ch, rng.choice(("topic", "message_encoding")), rng.choice(("/contacts", "/sec/key_events", "cdr",
                                                                          "protobuf", "", "json")))
    elif op == "schema" and schemas:
        sc = rng.choice(list(schemas.values()))
        sc.name = rng.choice(("sec.ContactFrame", "sec.KeyEvent", "foxglove.PoseInFrame", "x", ""))
    elif op == "attachment":
        attachments.append(None)
    out = io.BytesIO()
    w = Writer(out, chunk_size=rng.choice((1024, 1 << 20)), use_chunking=rng.random() < 0.8)
    w.start(profile=header.profile, library=header.library)
    sid: dict[int, int] = {}
    for k, sc in schemas.items():
        sid[k] = w.register_schema(sc.name, sc.encoding, sc.data)
    cid: dict[int, int] = {}
    for k, ch in channels.items():
        cid[k] = w.register_channel(ch.topic, ch.message_encoding, sid.get(ch.schema_id, 0), dict(ch.metadata))
    for m in messages:
        w.add_message(cid[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
    for md in metadata:
        w.add_metadata(md.name, dict(md.metadata))
    for a in attachments:
        if a is None:
            w.add_attachment(0, 0, "junk.bin", "application/octet-stream", rng.randbytes(64))
        else:
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
    w.finish()
    return out.getvalue()[:MAX_SIZE], f"mcap:{op}"


def mutate(m: Mutant, rng: Rng, pool: list[Mutant]) -> Mutant:
    """A mutant of ``m``: one to three mutations by the format's own mutators (and a byte-level one now and then)."""
    files = dict(m.files)
    ops = []
    for _ in range(rng.randint(1, 2)):
        rel = rng.choice(sorted(files))
        if m.fmt == "maniac" and rng.random() < 0.05 and len(files) > 1:
            del files[rel]
            ops.append(f"maniac:drop-{rel}")
            continue
        try:
            data, op = _format_mutation(m, rel, files[rel], rng, pool)
        except Exception:  # the mutator itself choked on what earlier mutations made: bytes then
            data, op = mutate_bytes(files[rel], rng)
            op += "(fallback)"
        files[rel] = data
        ops.append(op)
    return Mutant(m.fmt, files, m.seed, m.ops + ops, m.raw_log)


def _format_mutation(m: Mutant, rel: str, data: bytes, rng: Rng, pool: list[Mutant]) -> tuple[bytes, str]:
    """The format's own mutator for one file of a mutant (byte-level when the file no longer parses)."""
    if rng.random() < 0.12:
        other = rng.choice(pool).files
        return mutate_bytes(data, rng, other[rng.choice(sorted(other))])
    if m.fmt in ("json", "json-ld"):
        return mutate_json(data, rng)
    if m.fmt == "text":
        return mutate_lines(data, rng, TEXT_TOKENS)
    if m.fmt in ("turtle", "nt"):
        return mutate_lines(data, rng, RDF_TOKENS)
    if m.fmt == "graphml" or rel.endswith(".xml"):
        return mutate_xml(data, rng)
    if m.fmt == "maniac":
        return mutate_lines(data, rng, DAT_TOKENS)
    if m.fmt == "mcap":
        return mutate_mcap(data, rng)
    return mutate_bytes(data, rng)


# ------------------------------------------------------------------ seeds
def generated_secs(rng: Rng) -> list[Any]:
    """Valid documents made by the toolkit: the six fundamental SECs, renamed with a background, annotated."""
    import sec_format as sf
    from sec_format.ontology.fundamental import fundamental_secs

    out = []
    for k, base in enumerate(fundamental_secs().values()):
        names = rng.sample(["cup", "saucer", "knife", "bread", "box", "lid"], 2)
        mapping = {"H": "hand", "1": names[0], "2": names[1]} if "2" in base.node_ids else {"H": "hand", "1": names[0]}
        sec = base.relabeled(mapping)
        n = sec.n_events
        rows = list(sec.rows) + [sf.Row((names[0], "table"), "T" * n)]
        nodes = list(sec.nodes) + [sf.Node("table", "background")]
        events = [sf.Event(time=round(0.7 * i + 0.1 * k, 3), frame=10 * i) for i in range(n)]
        anns = [sf.Annotation(1, "hand", pose=sf.Pose((0.1, 0.2, 0.3), (0.0, 0.0, 0.0, 1.0), names[0]),
                              trajectory=sf.Trajectory("linear", False), hand_shape="grasp")]
        out.append(sec.replace(rows=rows, nodes=nodes, events=events, annotations=anns, id=f"gen-{k}",
                               label=f"generated {k}", manipulation=None))
    return out


def seed_corpus(rng: Rng | None = None) -> list[Mutant]:
    """The seeds: test data in every format plus generated documents written by every writer."""
    import sec_format as sf
    from sec_format.converters import registry
    from sec_format.core.errors import WriteError

    rng = rng or random.Random(0)
    seeds: list[Mutant] = []

    def add(fmt: str, path: Path, **kw: Any) -> None:
        seeds.append(Mutant(fmt, {FORMATS[fmt]: path.read_bytes()}, f"{path.relative_to(HERE)}", **kw))

    for p in sorted((DATA / "fundamental").glob("*.json")) + sorted((DATA / "recognition").glob("*.json")) \
            + [DATA / "graphml" / "stir.json", DATA / "mcap" / "stir.json", DATA / "similarity" / "put-on-top.json"] \
            + sorted((DATA / "bad").glob("*.json"))[:6]:
        add("json", p)
    for p in sorted((DATA / "text").glob("*.sec")) + sorted((DATA / "similarity").glob("*.sec")):
        add("text", p)
    for p in sorted((DATA / "graphml").glob("*.graphml")) + sorted((DATA / "graphml" / "hostile").glob("*.graphml"))[:6]:
        add("graphml", p)
    for rec in sorted(p for p in (DATA / "maniac" / "training").glob("*/*") if p.is_dir()):
        files = {c.name: c.read_bytes() for c in rec.iterdir() if c.name in ("SEC.dat", "GraphML.xml")}
        seeds.append(Mutant("maniac", files, str(rec.relative_to(HERE))))
    add("mcap", DATA / "mcap" / "stir.mcap")
    add("mcap", DATA / "mcap" / "contacts.mcap", raw_log=True)
    secs = [sf.load(DATA / "graphml" / "stir.json"), sf.load(DATA / "fundamental" / "construct.json")]
    secs += generated_secs(rng)
    with tempfile.TemporaryDirectory() as d:
        for i, sec in enumerate(secs):
            for fmt in ("json", "text", "graphml", "mcap", "turtle", "nt", "json-ld"):
                path = Path(d) / FORMATS[fmt]
                try:
                    registry.write(sec, path, fmt)
                except (ValueError, WriteError):
                    continue  # the text table cannot hold every id
                seeds.append(Mutant(fmt, {FORMATS[fmt]: _canonical(fmt, path.read_bytes())}, f"generated-{i}.{fmt}"))
    return seeds


def _canonical(fmt: str, data: bytes) -> bytes:
    """The same RDF in a fixed order (rdflib's order follows string hashing, which differs per process),
    so that a seed number makes the same mutants in any process."""
    if fmt == "nt":
        return b"\n".join(sorted(ln for ln in data.split(b"\n") if ln.strip())) + b"\n"
    if fmt == "json-ld":
        def order(v: Any, key: str = "") -> Any:
            if isinstance(v, dict):
                return {k: order(v[k], k) for k in sorted(v)}
            if isinstance(v, list):
                items = [order(x) for x in v]
                return items if key == "@list" else sorted(items, key=lambda x: json.dumps(x, sort_keys=True))
            return v
        return json.dumps(order(json.loads(data)), indent=1).encode()
    return data


# ------------------------------------------------------------------ running (in the worker process)
def allowed_exit_codes() -> set[int]:
    """The documented exit codes: every ``EXIT_*`` constant of the CLI plumbing (so a renumbering follows)."""
    from sec_format.commands import _common

    return {v for k, v in vars(_common).items() if k.startswith("EXIT_") and isinstance(v, int)} | {0}


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``sec_format.cli.main(argv)`` in this process: exit code, stdout, stderr."""
    from click.testing import CliRunner

    from sec_format import cli

    runner = CliRunner(mix_stderr=False) if "mix_stderr" in CliRunner.__init__.__code__.co_varnames else CliRunner()
    code = 0
    with runner.isolation() as streams:
        try:
            cli.main(list(argv))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException as exc:  # escaped even main()'s last line of defence
            import traceback

            sys.stderr.write("Traceback (most recent call last):\n" + "".join(traceback.format_exception(exc)))
            code = -1
        out, err = streams[0], streams[1]
        sys.stdout.flush()
        sys.stderr.flush()
        text_out = out.getvalue().decode("utf-8", "replace")
        text_err = err.getvalue().decode("utf-8", "replace") if err is not None else ""
    return code, text_out, text_err


@dataclass
class Finding:
    """One oracle violation: what kind, in which command, with an excerpt of the evidence."""

    kind: str
    command: str
    detail: str


def _judge(argv: list[str], code: int, out: str, err: str, allowed: set[int]) -> list[Finding]:
    cmd = " ".join(a if "/" not in a else Path(a).name for a in argv)
    found = []
    both = out + err
    if "Traceback (most recent call last)" in both:
        lines = both.splitlines()
        at = next(i for i, ln in enumerate(lines) if ln.startswith("Traceback (most recent call last)"))
        before = lines[at - 1] if at else ""
        exc = next((ln for ln in lines[at + 1:] if re.match(r"^[A-Za-z_][\w.]*(Error|Exception|Warning)\b", ln)), "")
        found.append(Finding("traceback", cmd, f"{before[:200]} | {exc[:200]}"))
    if "internal error" in err:
        line = next(ln for ln in err.splitlines() if "internal error" in ln)
        found.append(Finding("internal-error", cmd, line[:300]))
    if code not in allowed:
        found.append(Finding("exit-code", cmd, f"exit code {code}; {err.strip()[-200:]}"))
    return found


def _outputs(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def _same_sec(fmt: str, original: Any, back: Any) -> bool:
    if fmt == "text":
        from sec_format.core.textformat import text_losses

        if text_losses(original):
            return True  # lossy by design (documented): only readability is checked
    return bool(original == back)


def run_mutant(m: Mutant, work: Path, roundtrip: bool = True) -> dict[str, Any]:
    """Every command of a mutant, judged: the outcome and the findings."""
    from sec_format.converters import registry

    allowed = allowed_exit_codes()
    case = Path(tempfile.mkdtemp(dir=work))
    try:
        src = m.write(case)
        outdir = case / "out"
        outdir.mkdir()
        findings: list[Finding] = []
        if m.raw_log:
            argv = ["extract", str(src), "-o", str(outdir / "x.json")]
        else:
            argv = ["validate", str(src)]
        code, out, err = run_cli(argv)
        findings += _judge(argv, code, out, err, allowed)
        valid = code == 0
        conv = ["convert", str(src), str(outdir / "x.json")] if not m.raw_log else None
        if conv is not None:
            c2, o2, e2 = run_cli(conv)
            findings += _judge(conv, c2, o2, e2, allowed)
            left = _outputs(outdir)
            if c2 != 0 and left:
                findings.append(Finding("half-written", " ".join(conv[:1]), f"exit {c2} but the output folder holds {left}"))
            elif c2 == 0 and left != ["x.json"]:
                findings.append(Finding("half-written", "convert", f"exit 0 and the output folder holds {left}"))
            if c2 == 0 and not valid and not m.raw_log:
                pass  # convert checks only structure; validate also runs rule sets
        elif valid and _outputs(outdir) != ["x.json"]:
            findings.append(Finding("half-written", "extract", f"exit 0 and the output folder holds {_outputs(outdir)}"))
        outcome = "valid" if valid else "rejected"
        refused: list[str] = []
        if valid and roundtrip and not findings:
            try:
                original = registry.read(outdir / "x.json") if m.raw_log else registry.read(src)
            except Exception as exc:  # the CLI said valid, the API disagrees
                findings.append(Finding("api-disagrees", "read", f"{type(exc).__name__}: {exc}"[:300]))
                original = None
            for fmt, ext in WRITERS.items() if original is not None else ():
                rt = case / f"rt-{fmt}"
                rt.mkdir()
                target = rt / f"back{ext}"
                source = outdir / "x.json" if m.raw_log else src
                argv = ["convert", str(source), str(target)]
                c3, o3, e3 = run_cli(argv)
                found = _judge(argv, c3, o3, e3, allowed)
                findings += found
                if c3 != 0:
                    if _outputs(rt):
                        findings.append(Finding("half-written", f"convert to {fmt}", f"exit {c3}, left {_outputs(rt)}"))
                    if not found:
                        refused.append(fmt)
                        findings.append(Finding("writer-refused", f"convert to {fmt}",
                                                (e3.strip().splitlines() or [""])[-1][:300]))
                    continue
                try:
                    back = registry.read(target)
                except Exception as exc:
                    findings.append(Finding("roundtrip-unreadable", f"convert to {fmt}", f"{type(exc).__name__}: {exc}"[:300]))
                    continue
                if not _same_sec(fmt, original, back):
                    findings.append(Finding("roundtrip-differs", f"convert to {fmt}", _difference(original, back)))
        return {"outcome": outcome, "findings": [f.__dict__ for f in findings]}
    finally:
        shutil.rmtree(case, ignore_errors=True)


def _difference(a: Any, b: Any) -> str:
    import sec_format as sf

    try:
        da, db = json.loads(sf.dumps(a)), json.loads(sf.dumps(b))
    except Exception as exc:
        return f"cannot compare: {exc}"
    keys = [k for k in sorted(set(da) | set(db)) if da.get(k) != db.get(k)]
    k = keys[0] if keys else None
    return f"differs in {keys}: {json.dumps(da.get(k))[:120]} vs {json.dumps(db.get(k))[:120]}" if k else "differs"


def worker_main() -> None:
    """The worker: read pickled jobs on stdin, answer on the protocol fd; stray output goes to /dev/null."""
    proto_out = os.fdopen(os.dup(1), "wb")
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    inp = sys.stdin.buffer
    work = Path(tempfile.mkdtemp(prefix="sec-fuzz-"))
    import sec_format.cli  # noqa: F401  (imports paid once)
    from sec_format.converters import graphml, maniac, mcap, rdf  # noqa: F401
    from sec_format.commands import core  # noqa: F401

    _send(proto_out, {"ready": True})
    while True:
        job = _recv(inp)
        if job is None:
            break
        try:
            result = run_mutant(Mutant(**job["mutant"]), work, job.get("roundtrip", True))
        except MemoryError:
            result = {"outcome": "failed", "findings": [Finding("memory", "harness", "MemoryError").__dict__]}
        except BaseException as exc:  # the harness itself: report, keep going
            result = {"outcome": "failed", "findings": [Finding("harness", "harness", f"{type(exc).__name__}: {exc}").__dict__]}
        _send(proto_out, result)
    shutil.rmtree(work, ignore_errors=True)


def _send(fh: Any, obj: Any) -> None:
    data = pickle.dumps(obj)
    fh.write(struct.pack("<Q", len(data)) + data)
    fh.flush()


def _recv(fh: Any) -> Any:
    head = fh.read(8)
    if len(head) < 8:
        return None
    (n,) = struct.unpack("<Q", head)
    return pickle.loads(fh.read(n))


# ------------------------------------------------------------------ the campaign (parent side)
class Worker:
    """A worker process with a memory cap, restarted after a crash or a time-out."""

    def __init__(self, memory_cap: int = MEMORY_CAP) -> None:
        self.memory_cap = memory_cap
        self.proc: subprocess.Popen[bytes] | None = None
        self._buf = b""

    def start(self) -> None:
        import resource

        def limits() -> None:
            resource.setrlimit(resource.RLIMIT_AS, (self.memory_cap, self.memory_cap))
            resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

        env = dict(os.environ, SEC_FUZZ_WORKER="1", NO_COLOR="1", OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
        self.proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--worker"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, preexec_fn=limits, env=env,
                                     cwd=str(HERE.parent))
        ready = self._read(120.0)
        if not (isinstance(ready, dict) and ready.get("ready")):
            raise RuntimeError("fuzz worker did not start")

    def _read(self, timeout: float) -> Any:
        assert self.proc is not None and self.proc.stdout is not None
        fd = self.proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        while True:
            if len(self._buf) >= 8:
                (n,) = struct.unpack("<Q", self._buf[:8])
                if len(self._buf) >= 8 + n:
                    obj = pickle.loads(self._buf[8:8 + n])
                    self._buf = self._buf[8 + n:]
                    return obj
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError
            r, _, _ = select.select([fd], [], [], left)
            if r:
                chunk = os.read(fd, 1 << 20)
                if not chunk:
                    raise EOFError
                self._buf += chunk

    def run(self, m: Mutant, timeout: float, roundtrip: bool = True) -> dict[str, Any]:
        if self.proc is None or self.proc.poll() is not None:
            self.start()
        assert self.proc is not None and self.proc.stdin is not None
        try:
            _send(self.proc.stdin, {"mutant": dict(m.__dict__), "roundtrip": roundtrip})
            return self._read(timeout)
        except TimeoutError:
            self.stop()
            return {"outcome": "failed", "findings": [Finding("timeout", "worker", f"no answer in {timeout:.0f} s").__dict__]}
        except (EOFError, BrokenPipeError):
            rc = self.proc.wait()
            self.proc = None
            self._buf = b""
            return {"outcome": "failed", "findings": [Finding("crash", "worker", f"worker died (exit {rc})").__dict__]}

    def stop(self) -> None:
        if self.proc is not None:
            self.proc.kill()
            self.proc.wait()
            self.proc = None
            self._buf = b""


def load_known(path: Path = KNOWN_FILE) -> list[dict[str, Any]]:
    """The known failures: per open point of issue 10, which findings it explains (see the file)."""
    return json.loads(path.read_text(encoding="utf-8"))["known"]


def load_accepted(path: Path = KNOWN_FILE) -> list[dict[str, Any]]:
    """Refusals that are documented limits of a format (counted as ``accepted:<id>``, never failures)."""
    return json.loads(path.read_text(encoding="utf-8")).get("accepted", [])


def classify(fmt: str, finding: dict[str, Any], known: list[dict[str, Any]]) -> str | None:
    """The id of the known failure that explains ``finding``, or None."""
    for k in known:
        if fmt not in k.get("formats", [fmt]) or finding["kind"] not in k.get("kinds", [finding["kind"]]):
            continue
        if re.search(k["match"], f"{finding['command']}: {finding['detail']}"):
            return str(k["id"])
    return None


@dataclass
class Report:
    """What a campaign found: counts per format and outcome, the unexplained failures and their reproducers."""

    mutants: int = 0
    seconds: float = 0.0
    counts: Counter[tuple[str, str]] = field(default_factory=Counter)
    failures: list[tuple[Mutant, dict[str, Any]]] = field(default_factory=list)
    known_seen: Counter[str] = field(default_factory=Counter)
    examples: dict[str, Mutant] = field(default_factory=dict)

    def lines(self, known: list[dict[str, Any]]) -> list[str]:
        fmts = sorted({f for f, _ in self.counts})
        outcomes = sorted({o for _, o in self.counts}, key=lambda o: (o.startswith(("FAIL", "known")), o))
        out = [f"{self.mutants} mutants in {self.seconds:.0f} s"]
        width = max([len(o) for o in outcomes] + [8])
        out.append(" " * (width + 2) + "".join(f"{f:>9}" for f in fmts) + f"{'total':>9}")
        for o in outcomes:
            row = [self.counts[(f, o)] for f in fmts]
            out.append(f"{o:<{width}}  " + "".join(f"{n:>9}" for n in row) + f"{sum(row):>9}")
        for k in known:
            point = f"point {k['point']}" if k.get("point") else "no point"
            out.append(f"known {k['id']} ({point}): {self.known_seen[k['id']]} mutants")
        return out


def judge(m: Mutant, result: dict[str, Any], known: list[dict[str, Any]]) -> tuple[str, list[dict[str, Any]]]:
    """The mutant's outcome label (valid, rejected, known:<id>, FAIL:<kind>) and its unexplained findings."""
    bad, known_ids, accepted_ids = [], [], []
    for f in result["findings"]:
        k = classify(m.fmt, f, known)
        a = classify(m.fmt, f, _ACCEPTED) if k is None else None
        if k is not None:
            known_ids.append(k)
        elif a is not None:
            accepted_ids.append(a)
        else:
            bad.append(f)
    if bad:
        return f"FAIL:{bad[0]['kind']}", bad
    if known_ids:
        return f"known:{known_ids[0]}", []
    if accepted_ids:
        return f"{result['outcome']}, accepted:{accepted_ids[0]}", []
    return result["outcome"], []


_ACCEPTED = load_accepted()


def mutants(n: int, seed: int, formats: tuple[str, ...] | None = None) -> Iterator[Mutant]:
    """The campaign's ``n`` mutants for ``seed``, in order (formats take turns); the same every time."""
    rng = random.Random(seed)
    seeds = [s for s in seed_corpus(random.Random(seed)) if formats is None or s.fmt in formats]
    by_fmt: dict[str, list[Mutant]] = {}
    for s in seeds:
        by_fmt.setdefault(s.fmt, []).append(s)
    fmts = sorted(by_fmt)
    for i in range(n):
        parent = rng.choice(by_fmt[fmts[i % len(fmts)]])
        m = mutate(parent, rng, seeds)
        if rng.random() < 0.3:
            m = mutate(m, rng, seeds)  # stacked mutations reach deeper
        yield m


def campaign(n: int, seed: int, *, timeout: float = TIME_CAP, memory_cap: int = MEMORY_CAP,
             save: Path | None = None, known: list[dict[str, Any]] | None = None,
             progress: Callable[[int, Report], None] | None = None, roundtrip: bool = True,
             formats: tuple[str, ...] | None = None, log: Path | None = None, jobs: int = 1) -> Report:
    """Run ``n`` mutants (seeded by ``seed``) through the CLI; reproducers of unexplained failures go to ``save``.

    ``jobs`` workers run mutants side by side; the mutants and every count are the same for any ``jobs``
    (mutants are made in order by this thread; only the order in which results arrive differs).
    """
    from concurrent.futures import FIRST_COMPLETED, Future, ThreadPoolExecutor, wait
    import threading

    known = load_known() if known is None else known
    report = Report()
    idle = [Worker(memory_cap) for _ in range(max(1, jobs))]
    lock = threading.Lock()
    t0 = time.monotonic()
    log_fh = open(log, "w", encoding="utf-8") if log is not None else None
    done = 0

    def run(m: Mutant) -> dict[str, Any]:
        with lock:
            w = idle.pop()
        try:
            return w.run(m, timeout * (2 + len(WRITERS)), roundtrip)
        finally:
            with lock:
                idle.append(w)

    def record(i: int, m: Mutant, result: dict[str, Any]) -> None:
        nonlocal done
        label, bad = judge(m, result, known)
        if log_fh is not None:  # every result, so that a changed known list can be applied afterwards
            log_fh.write(json.dumps({"i": i, "format": m.fmt, "seed": m.seed, "ops": m.ops, "size": m.size,
                                     "outcome": result["outcome"], "label": label,
                                     "findings": result["findings"]}) + "\n")
        report.counts[(m.fmt, label)] += 1
        report.mutants += 1
        if label.startswith("known:"):
            report.known_seen[label[6:]] += 1
            report.examples.setdefault(label[6:], m)
        if bad:
            report.failures.append((m, {"findings": bad}))
            if save is not None:
                save_reproducer(save, f"{i:05d}", m, bad)
        done += 1
        if progress is not None:
            progress(done, report)

    workers = [w for w in idle]
    try:
        with ThreadPoolExecutor(max_workers=len(idle)) as pool:
            pending: dict[Future[dict[str, Any]], tuple[int, Mutant]] = {}
            for i, m in enumerate(mutants(n, seed, formats)):
                pending[pool.submit(run, m)] = (i, m)
                while len(pending) >= len(workers):
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for f in finished:
                        record(*pending.pop(f), f.result())
            for f in list(pending):
                record(*pending.pop(f), f.result())
    finally:
        for w in workers:
            w.stop()
        if log_fh is not None:
            log_fh.close()
    report.seconds = time.monotonic() - t0
    if save is not None:
        for kid, m in report.examples.items():
            save_reproducer(save / "known", kid, m, [])
    return report


def save_reproducer(folder: Path, name: Any, m: Mutant, findings: list[dict[str, Any]]) -> Path:
    """Write a mutant where a person can rerun it: ``FOLDER/NAME-FORMAT/`` with the input and what went wrong."""
    where = folder / f"{name}-{m.fmt}"
    if where.exists():
        shutil.rmtree(where)
    where.mkdir(parents=True)
    m.write(where)
    (where / "finding.json").write_text(json.dumps({"format": m.fmt, "seed": m.seed, "ops": m.ops,
                                                     "raw_log": m.raw_log, "findings": findings}, indent=1))
    return where


if __name__ == "__main__" and "--worker" in sys.argv:
    worker_main()
