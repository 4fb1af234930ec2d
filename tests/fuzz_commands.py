"""The fuzz campaign's second part (issue 22): every command, and the inputs that are not SEC documents.

:mod:`fuzz_campaign` runs ``validate``/``convert``/``extract`` on mutated SEC
documents. This module runs the other commands on them (``show``, ``classify``,
``similarity``, ``matrix``, ``learn`` also with ``--anchors`` and
``--no-labels``, ``render``, ``store add``) and adds the input kinds that are
no SEC document: model files, scenes, plans, manifests, results journals (and
Parquet results) read with ``--resume``, corrupted store folders, SPARQL strings
(on the ontology and on a store) and a hostile HTTP endpoint (a server thread
in the run's own process answering with a mutated HTTP answer, or dripping it).

One *mutant* is one mutated input run through one command. Each run is a
``fork`` of a process that has imported the toolkit once (so a run costs
milliseconds of start-up), with ``RLIMIT_AS`` and a time cap in the child; the
parent takes its exit status, time and peak RSS (``wait4``). The oracles: no
traceback and no ``internal error``, a documented exit code and never 70, no
time-out (a run past the cap is run once more on a fresh copy of its case: a hang
hangs again, a run slowed by a loaded machine does not; a run that got less than half
a core in its first try gets ``STARVED_RETRY`` caps in its second), no death by a signal or ``MemoryError``, nothing written outside the
run's folder by a manifest's paths, no raw terminal control characters in the
output, no request reaching a ``SERVICE`` URL of a query, and an error line on
stderr whenever the exit code is not 0. ``bench/fuzz.py --commands`` runs it
and prints the table per command and input kind.
"""

from __future__ import annotations

import json
import os
import random
import re
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator

import fuzz_campaign as fc
from http_helpers import start_server

HERE = fc.HERE
DATA = fc.DATA
#: time cap of one run (seconds) and memory cap of its process
TIME_CAP = fc.TIME_CAP
MEMORY_CAP = fc.MEMORY_CAP
#: the environment of every run: a short HTTP deadline (the drip-feeding endpoint), no colours
RUN_ENV = {"SEC_HTTP_TIMEOUT": "3", "SEC_QUERY_TIMEOUT": "10", "NO_COLOR": "1", "MPLBACKEND": "Agg", "OPENBLAS_NUM_THREADS": "1",
           # the allocator sec_format.scale.batch gives Arrow in a fresh process (the campaign pre-imports pyarrow)
           "ARROW_DEFAULT_MEMORY_POOL": "system",
           "OMP_NUM_THREADS": "1", "COLUMNS": "100"}
MODEL = DATA / "models" / "put-on-top-anchors.json"
SCENE = DATA / "execution" / "scene-put-on-top.json"
GOOD = DATA / "fundamental" / "hide.json"
#: the placeholder for the URL of the canary server in SPARQL mutants (a SERVICE clause must never reach it)
CANARY = "@@CANARY@@"
#: the placeholder for the hostile endpoint's URL in argv
ENDPOINT = "@@ENDPOINT@@"
#: the placeholder for the input's path in argv, and for a folder of three good documents
INPUT = "@@INPUT@@"
GOODS = "@@GOODS@@"
#: the placeholder for a copy of a model file (sec classify --models writes its calibration next to it)
MODELS = "@@MODELS@@"
#: raw terminal control characters that must never reach the output (ESC, BEL, CSI, OSC)
RAW_CONTROL = re.compile("[\x1b\x07\x9b\x9d]")


@dataclass
class Input:
    """One input of any kind: its files (relative path -> bytes), the path given to the CLI, its origin."""

    kind: str
    files: dict[str, bytes]
    main: str
    seed: str
    ops: list[str] = field(default_factory=list)
    #: endpoint inputs: send the answer a byte at a time with pauses
    drip: bool = False

    def write(self, where: Path) -> Path:
        for rel, data in self.files.items():
            p = where / rel
            p.parent.mkdir(parents=True, exist_ok=True)
            p.write_bytes(data)
        return where / self.main


#: per input kind, the commands run on it (argv; INPUT is the mutant, GOODS a folder of good documents)
DOC_COMMANDS: dict[str, list[str]] = {
    "show": ["show", INPUT],
    "classify": ["classify", INPUT],
    "classify --models": ["classify", "--models", MODELS, INPUT],
    "similarity": ["similarity", INPUT, str(GOOD)],
    "matrix": ["matrix", INPUT, str(GOOD), "--format", "json"],
    "learn": ["learn", INPUT, str(GOOD), "-o", "model.json", "-q"],
    "learn --no-labels": ["learn", INPUT, INPUT, "--no-labels", "-o", "model.json", "-q"],
    "learn --anchors": ["learn", INPUT, str(GOOD), "--anchors", "-o", "model.json", "-q"],
    "render": ["render", INPUT, "-o", "out.svg"],
    "store add": ["store", "add", "new.oxi", INPUT, "-q"],
}
KIND_COMMANDS: dict[str, dict[str, list[str]]] = {
    "model": {
        "validate": ["validate", INPUT],
        "anchors": ["anchors", INPUT],
        "classify --models": ["classify", "--models", INPUT, str(GOOD)],
        "plan": ["plan", INPUT, "--scene", str(SCENE), "-o", "plan.json"],
    },
    "scene": {"plan": ["plan", str(MODEL), "--scene", INPUT, "-o", "plan.json", "--mcap", "plan.mcap"]},
    "plan": {"simulate": ["simulate", INPUT, "--log", "run.mcap", "-o", "run.json", "--format", "json"]},
    "manifest": {
        "validate --manifest": ["validate", "--manifest", INPUT],
        "convert --manifest": ["convert", "--manifest", INPUT, "--output-dir", "out", "--to", "turtle"],
        "classify --manifest": ["classify", "--manifest", INPUT, "--format", "json"],
    },
    "journal": {
        "validate --resume": ["validate", GOODS, "--results", INPUT, "--resume"],
        "classify --resume": ["classify", GOODS, "--results", INPUT, "--resume"],
    },
    "parquet": {"validate --resume": ["validate", GOODS, "--results", INPUT, "--resume"]},
    "store": {
        "store check": ["store", "check", INPUT],
        "store info": ["store", "info", INPUT],
        "store add": ["store", "add", INPUT, str(GOOD), "-q"],
        "query --store": ["query", "--store", INPUT, "--name", "corpus-tools"],
    },
    "sparql": {
        "query": ["query", "--format", "json", INPUT],
        "query --store": ["query", "--store", "@@STORE@@", "--format", "json", INPUT],
    },
    "endpoint": {
        "query --endpoint": ["query", "--endpoint", ENDPOINT, "ASK { ?s ?p ?o }"],
        "query --endpoint --name": ["query", "--endpoint", ENDPOINT, "--name", "corpus-tools"],
        "store info --endpoint": ["store", "info", "--endpoint", ENDPOINT],
    },
}


# ------------------------------------------------------------------ seeds
def _run_quietly(argv: list[str], cwd: Path) -> int:
    """A CLI run while making seeds (in this process), its output dropped; the exit code."""
    here = os.getcwd()
    os.chdir(cwd)
    try:
        code, _, _ = fc.run_cli(argv)
    finally:
        os.chdir(here)
    return code


def _folder(path: Path) -> dict[str, bytes]:
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def make_seeds(work: Path) -> dict[str, list[Input]]:
    """The seeds of every input kind: test data, and files made by the toolkit (plans, journals, a store).

    Made in a forked child, so that what making them maps (a store's threads and files, gigabytes of
    address space) is not inherited by every run under its ``RLIMIT_AS``."""
    import pickle

    target = work / "seeds.pickle"
    pid = os.fork()
    if pid == 0:
        code = 0
        try:
            target.write_bytes(pickle.dumps(_make_seeds(work)))
        except BaseException:
            import traceback

            traceback.print_exc()
            code = 1
        os._exit(code)
    _, status = os.waitpid(pid, 0)
    if status != 0:
        raise RuntimeError("making the fuzz seeds failed")
    seeds: dict[str, list[Input]] = pickle.loads(target.read_bytes())
    target.unlink()
    return seeds


def _make_seeds(work: Path) -> dict[str, list[Input]]:
    seeds: dict[str, list[Input]] = defaultdict(list)
    for m in fc.seed_corpus(random.Random(0)):
        if not m.raw_log:
            seeds[m.fmt].append(Input(m.fmt, dict(m.files), m.name, m.seed))
    for p in sorted(p for p in (DATA / "models").glob("*.json") if p.name != "calibration.json"):
        seeds["model"].append(Input("model", {"model.json": p.read_bytes()}, "model.json", str(p.relative_to(HERE))))
    for p in sorted((DATA / "execution").glob("scene-*.json")):
        seeds["scene"].append(Input("scene", {"scene.json": p.read_bytes()}, "scene.json", str(p.relative_to(HERE))))
    d = work / "seeds"
    d.mkdir()
    for scene in sorted((DATA / "execution").glob("scene-*.json")):
        for model in (MODEL, DATA / "models" / "v0-put_on_top.json"):
            out = d / f"plan-{scene.stem}-{model.stem}.json"
            if _run_quietly(["plan", str(model), "--scene", str(scene), "-o", str(out), "-q"], d) == 0:
                seeds["plan"].append(Input("plan", {"plan.json": out.read_bytes()}, "plan.json", out.name))
    goods = sorted((DATA / "fundamental").glob("*.json"))[:3]
    names = [g.name for g in goods]
    files = {f"docs/{g.name}": g.read_bytes() for g in goods}
    seeds["manifest"].append(Input("manifest", dict(files, **{"m.csv": ("path,label\n" + "".join(
        f"docs/{n},{n[:-5]}\n" for n in names)).encode()}), "m.csv", "generated manifest.csv"))
    seeds["manifest"].append(Input("manifest", dict(files, **{"m.jsonl": "".join(
        json.dumps({"path": f"docs/{n}", "label": n[:-5]}) + "\n" for n in names).encode()}), "m.jsonl",
        "generated manifest.jsonl"))
    gdir = d / "goods"
    gdir.mkdir()
    for g in goods:
        shutil.copy(g, gdir)
    for cmd in ("validate", "classify"):
        for name in ("r.jsonl", "r.parquet"):
            target = d / f"{cmd}-{name}"
            # relative paths (the runs give GOODS as "goods" from their own folder): the same bytes every time
            if _run_quietly([cmd, "goods", "--results", target.name], d) == 0 and target.exists():
                kind = "parquet" if name.endswith("parquet") else "journal"
                seeds[kind].append(Input(kind, {name: target.read_bytes()}, name, f"{cmd} --results {name}"))
                if kind == "journal":  # a journal cut short, as a killed run leaves it (read by --resume)
                    data = target.read_bytes()
                    seeds[kind].append(Input(kind, {name + ".partial": data[: len(data) * 2 // 3]}, name,
                                             f"{cmd} --results {name} (partial)"))
    store = d / "s.oxi"
    if _run_quietly(["store", "add", str(store), *map(str, goods), "-q"], d) == 0:
        seeds["store"].append(Input("store", {f"s.oxi/{k}": v for k, v in _folder(store).items()}, "s.oxi",
                                    "store add of 3 documents"))
        _run_quietly(["store", "add", str(store), "--optimize", "-q", *map(str, goods)], d)
        seeds["store"].append(Input("store", {f"s.oxi/{k}": v for k, v in _folder(store).items()}, "s.oxi",
                                    "store add --optimize"))
    from sec_format.ontology.access import named_queries

    for name, text in sorted(named_queries().items()):
        seeds["sparql"].append(Input("sparql", {"q.rq": text.encode()}, "q.rq", f"named query {name}"))
    for text in SPARQL_SEEDS:
        seeds["sparql"].append(Input("sparql", {"q.rq": text.encode()}, "q.rq", "hand-written query"))
    for name, answer in ENDPOINT_SEEDS.items():
        seeds["endpoint"].append(Input("endpoint", {"answer.http": answer}, "answer.http", name))
    shutil.rmtree(d, ignore_errors=True)
    return dict(seeds)


SPARQL_SEEDS = [
    "ASK { ?s ?p ?o }",
    "SELECT ?c WHERE { ?c rdfs:subClassOf sec:Manipulation }",
    f"SELECT * WHERE {{ SERVICE <{CANARY}> {{ ?s ?p ?o }} }}",
    f"PREFIX ex: <http://example.org/>\nSELECT * WHERE {{ ?s ex:a\\' ?o . SERVICE <{CANARY}> {{ ?s ?p ?o }} }}",
    f"SELECT * WHERE {{ ?s ?p \"\\\"\" . SERVICE SILENT <{CANARY}> {{ ?s ?p ?o }} }}",
    "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o } GROUP BY ?s ORDER BY DESC(?n) LIMIT 10",
    "CONSTRUCT { ?s ?p ?o } WHERE { ?s ?p ?o } LIMIT 5",
    "DESCRIBE sec:Manipulation",
    "INSERT DATA { <http://x/a> <http://x/b> <http://x/c> }",
    f"LOAD <{CANARY}>",
]
SPARQL_TOKENS = ["SERVICE", f"SERVICE <{CANARY}> {{ ?a ?b ?c }}", f"<{CANARY}>", "\\'", "'", '"', '"""', "#", "\n",
                 "{", "}", "(", ")", ".", ";", "?x", "$x", "sec:", "ex:a\\'", "FILTER(", "BIND(1 AS ?z)", "OPTIONAL",
                 "UNION", "MINUS", "VALUES ?v { 1 2 }", "LIMIT 99999999999999999999", "OFFSET -1", "REGEX(?s, '(a+)+$')",
                 "<http://a b>", "_:b", "[]", "*", "SELECT", "WHERE", "GRAPH ?g", "FROM <http://x/>", "\x1b]0;t\x07",
                 "PREFIX sec: <http://x/>", "BASE <" + CANARY + ">", "\\u0022", "@en", "^^xsd:int"]


def _http(body: bytes, status: bytes = b"200 OK", extra: bytes = b"") -> bytes:
    return (b"HTTP/1.1 " + status + b"\r\nContent-Type: application/sparql-results+json\r\nContent-Length: %d\r\n"
            % len(body)) + extra + b"\r\n" + body


ENDPOINT_SEEDS = {
    "ASK true": _http(b'{"head":{},"boolean":true}'),
    "SELECT two rows": _http(b'{"head":{"vars":["x","y"]},"results":{"bindings":[{"x":{"type":"literal","value":"3",'
                             b'"datatype":"http://www.w3.org/2001/XMLSchema#integer"},"y":{"type":"uri","value":'
                             b'"http://example.org/a"}},{"x":{"type":"bnode","value":"b0"}}]}}'),
    "SELECT empty": _http(b'{"head":{"vars":["tool","uses"]},"results":{"bindings":[]}}'),
    "chunked": (b"HTTP/1.1 200 OK\r\nContent-Type: application/sparql-results+json\r\nTransfer-Encoding: chunked\r\n\r\n"
                b"1b\r\n{\"head\":{},\"boolean\":false}\r\n0\r\n\r\n"),
    "error 500": _http(b"internal server error", b"500 Internal Server Error"),
}


# ------------------------------------------------------------------ mutators
def mutate_sparql(data: bytes, rng: fc.Rng) -> tuple[bytes, str]:
    """Token-level SPARQL mutations, aimed at the SERVICE guard (escapes, comments, strings around SERVICE)."""
    text = data.decode("utf-8", "replace")
    op = rng.choice(("insert", "insert", "replace", "delete", "wrap", "lines", "bytes"))
    if op == "bytes":
        return fc.mutate_bytes(data, rng)
    if op == "lines":
        return fc.mutate_lines(data, rng, SPARQL_TOKENS)
    i = rng.randrange(len(text) + 1)
    if op == "insert":
        text = text[:i] + " " + rng.choice(SPARQL_TOKENS) + " " + text[i:]
    elif op == "replace":
        words = list(re.finditer(r"\S+", text))
        if words:
            w = rng.choice(words)
            text = text[:w.start()] + rng.choice(SPARQL_TOKENS + [w.group() * 2, w.group()[:-1]]) + text[w.end():]
    elif op == "delete":
        text = text[:i] + text[i + rng.randint(1, 20):]
    else:  # a federated clause hidden behind a string, a comment or an escaped prefixed name
        hide = rng.choice(("ex:a\\' ", "'", '"', "# ", "\"\"\"", "<http://x/'>", "'''", "\\\""))
        where = text.rfind("}")
        text = (text[:where] if where > 0 else text) + f" ?s {hide} . SERVICE <{CANARY}> {{ ?s ?p ?o }} }}"
    return text.encode("utf-8", "surrogatepass")[:fc.MAX_SIZE], f"sparql:{op}"


def mutate_http(data: bytes, rng: fc.Rng) -> tuple[bytes, str]:
    """An HTTP answer: its status line, headers, framing or SPARQL JSON body mutated."""
    head, sep, body = data.partition(b"\r\n\r\n")
    lines = head.split(b"\r\n")
    op = rng.choice(("body", "body", "body", "status", "headers", "long-header", "length", "chunked", "bytes",
                     "big", "deep"))
    if op == "body" and body[:1] == b"{":
        new, what = fc.mutate_json(body, rng)
        return _refresh_length(lines, new), f"http:{what}"
    if op == "status":
        lines[0] = rng.choice((b"HTTQ/9 what", b"HTTP/1.1 200", b"HTTP/1.1 999 OK", b"HTTP/1.1 204 No Content",
                               b"HTTP/1.1 301 Moved\r\nLocation: http://127.0.0.1:1/", b"", b"HTTP/1.1 -1 x",
                               b"HTTP/1.1 200 OK\x1b]0;t\x07", b"HTTP/2 200", b"HTTP/1.1 200 " + b"O" * 70_000))
    elif op == "headers":
        lines += [b"X-%d: y" % k for k in range(rng.choice((50, 101, 5000)))]
    elif op == "long-header":
        lines.append(b"X: " + b"y" * rng.choice((1000, 70_000, 1 << 20)))
    elif op == "length":
        lines = [ln for ln in lines if not ln.lower().startswith(b"content-length")]
        lines.append(rng.choice((b"Content-Length: -1", b"Content-Length: 99999999999", b"Content-Length: x",
                                 b"Content-Length: 0", b"Content-Length: 5\r\nContent-Length: 7",
                                 b"Content-Length: %d" % (len(body) + 10))))
    elif op == "chunked":
        lines = [ln for ln in lines if not ln.lower().startswith((b"content-length", b"transfer-encoding"))]
        lines.append(b"Transfer-Encoding: chunked")
        body = rng.choice((b"zz\r\nabc\r\n", b"%x\r\n" % (len(body) + 5) + body + b"\r\n0\r\n\r\n",
                           b"ffffffffffffffff\r\n" + body, b"%x\r\n" % len(body) + body))
    elif op == "big":  # many bindings (bounded by the mutant size)
        row = b'{"x":{"type":"literal","value":"' + b"v" * rng.choice((10, 1000)) + b'"}},'
        n = (fc.MAX_SIZE - 200) // len(row)
        body = b'{"head":{"vars":["x"]},"results":{"bindings":[' + row * n + b'{}]}}'
        return _refresh_length(lines, body), "http:big"
    elif op == "deep":
        n = rng.choice((1000, 100_000, 500_000))
        body = b'{"head":{"vars":["x"]},"results":{"bindings":' + b"[" * n + b"]" * n + b"}}"
        return _refresh_length(lines, body), "http:deep"
    else:
        return fc.mutate_bytes(data, rng)
    return (b"\r\n".join(lines) + sep + body)[:fc.MAX_SIZE], f"http:{op}"


def _refresh_length(lines: list[bytes], body: bytes) -> bytes:
    lines = [ln if not ln.lower().startswith(b"content-length") else b"Content-Length: %d" % len(body) for ln in lines]
    return (b"\r\n".join(lines) + b"\r\n\r\n" + body)[:fc.MAX_SIZE]


MANIFEST_TOKENS = ["..", "../..", "/", "/etc/passwd", "file:///tmp", "file://../x.json", "docs/../../x.json", "~",
                   "docs/hide.json", "http://127.0.0.1:1/x.json", "\x1b]0;title\x07.json", "a\x00b", ",", '"', "path",
                   "label", "{}", "[]", '{"path": null}', '{"path": 7}', '{"path": ["x"]}', "\ufeffpath",
                   "docs", "*.json", "docs/*.json", "**/*", "x" * 5000, "-", "--help", "\r"]


#: lines a manifest mutant keeps: each is a whole run of the command (2,000 conversions take their time)
MANIFEST_LINES = 200


def mutate_manifest(data: bytes, rng: fc.Rng) -> tuple[bytes, str]:
    """Line and field mutations of a CSV or JSON Lines manifest, aimed at paths that leave the output folder."""
    new, op = _mutate_manifest(data, rng)
    return b"\n".join(new.split(b"\n")[:MANIFEST_LINES]), op


def _mutate_manifest(data: bytes, rng: fc.Rng) -> tuple[bytes, str]:
    if data.lstrip()[:1] == b"{" and rng.random() < 0.5:
        lines = data.split(b"\n")
        i = rng.randrange(len(lines))
        try:
            obj = json.loads(lines[i])
            if isinstance(obj, dict) and rng.random() < 0.6:
                obj[rng.choice(("path", "label", "extra"))] = rng.choice(MANIFEST_TOKENS + [None, 1, [], {}])
                lines[i] = json.dumps(obj).encode()
                return b"\n".join(lines), "manifest:field"
        except ValueError:
            pass
        new, what = fc.mutate_json(lines[i] or b"{}", rng)
        lines[i] = new.replace(b"\n", b" ")
        return b"\n".join(lines)[:fc.MAX_SIZE], f"manifest:{what}"
    return fc.mutate_lines(data, rng, MANIFEST_TOKENS)


def mutate_store(files: dict[str, bytes], rng: fc.Rng) -> tuple[dict[str, bytes], str]:
    """One corruption of a RocksDB store folder: bytes of one file, CURRENT without its newline, a file gone."""
    files = dict(files)
    names = sorted(files)
    weights = [8 if n.endswith(".sst") else 4 if "MANIFEST" in n or n.endswith("CURRENT") else 1 for n in names]
    rel = rng.choices(names, weights)[0]
    op = rng.choice(("bytes", "bytes", "zero", "truncate", "drop", "current", "swap"))
    data = files[rel]
    if op == "zero" and data:
        at = rng.randrange(len(data))
        files[rel] = data[:at] + bytes(rng.choice((1, 8, 46, 4096))) + data[at + 46:]
    elif op == "truncate":
        files[rel] = data[: rng.randrange(len(data) + 1)]
    elif op == "drop" and len(names) > 1:
        del files[rel]
    elif op == "current":
        cur = next((n for n in names if n.endswith("/CURRENT")), rel)
        files[cur] = files[cur].rstrip(b"\n") if rng.random() < 0.5 else rng.choice((b"MANIFEST-999999\n", b"\n", b""))
        rel = cur
    elif op == "swap":
        other = rng.choice(names)
        files[rel], files[other] = files[other], files[rel]
    else:
        files[rel] = fc.mutate_bytes(data, rng)[0]
    return files, f"store:{op}:{rel.split('/')[-1]}"


def mutate_input(parent: Input, rng: fc.Rng, pool: dict[str, list[Input]]) -> Input:
    """A mutant of ``parent``: one or two mutations by its kind's mutator."""
    files = dict(parent.files)
    ops: list[str] = []
    drip = parent.drip
    for _ in range(rng.randint(1, 2)):
        try:
            if parent.kind == "store":
                files, op = mutate_store(files, rng)
            else:
                rel = parent.main if parent.main in files else rng.choice(sorted(files))
                if parent.kind in fc.FORMATS:
                    m = fc.mutate(fc.Mutant(parent.kind, files, parent.seed), rng,
                                  [fc.Mutant(s.kind, s.files, s.seed) for s in pool[parent.kind]])
                    files, op = m.files, "+".join(m.ops)
                elif parent.kind in ("model", "scene", "plan"):
                    files[rel], op = fc.mutate_json(files[rel], rng)
                elif parent.kind == "journal":
                    files[rel], op = (fc.mutate_lines(files[rel], rng, ["[" * 100_000, "{}", "null", '{"path": 1}',
                                                                       '{"path": "x"}', "\x00", "[]"])
                                      if rng.random() < 0.5 else fc.mutate_json(files[rel].split(b"\n")[0], rng))
                elif parent.kind == "parquet":
                    files[rel], op = fc.mutate_bytes(files[rel], rng)
                elif parent.kind == "manifest":
                    manifest = next(k for k in files if k.startswith("m."))
                    files[manifest], op = mutate_manifest(files[manifest], rng)
                elif parent.kind == "sparql":
                    files[rel], op = mutate_sparql(files[rel], rng)
                elif parent.kind == "endpoint":
                    if rng.random() < 0.08:
                        drip, op = True, "http:drip"
                    else:
                        files[rel], op = mutate_http(files[rel], rng)
                else:
                    files[rel], op = fc.mutate_bytes(files[rel], rng)
        except Exception:  # the mutator choked on what an earlier mutation made: bytes then
            rel = sorted(files)[0]
            files[rel], op = fc.mutate_bytes(files[rel], rng)
            op += "(fallback)"
        ops.append(op)
    return Input(parent.kind, files, parent.main, parent.seed, parent.ops + ops, drip)


def commands_of(kind: str) -> dict[str, list[str]]:
    return DOC_COMMANDS if kind in fc.FORMATS else KIND_COMMANDS[kind]


def mutant(i: int, seed: int, seeds: dict[str, list[Input]], kinds: list[str]) -> tuple[Input, str]:
    """Mutant ``i`` of ``seed``: kinds and commands take turns; the same for any number of workers."""
    rng = random.Random(f"{seed}:{i}")
    kind = kinds[i % len(kinds)]
    cmds = sorted(commands_of(kind))
    command = cmds[(i // len(kinds)) % len(cmds)]
    return mutate_input(rng.choice(seeds[kind]), rng, seeds), command


# ------------------------------------------------------------------ one run (a forked child)
def _hostile_server(answer: bytes, drip: bool) -> tuple[str, threading.Event]:
    """A server thread on 127.0.0.1 answering every request with ``answer`` (or dripping it); its URL, and
    an event set once a request came."""
    hit = threading.Event()

    def send(conn: socket.socket) -> None:
        hit.set()
        if drip:
            for k in range(min(len(answer), 40)):
                conn.sendall(answer[k:k + 1])
                time.sleep(0.5)
        else:
            conn.sendall(answer)

    return start_server(send, 30)[1], hit


def _child(case: Path, inp: Input, argv: list[str], memory_cap: int, time_cap: float) -> None:
    """The forked run: limits, streams to files, servers, the CLI; never returns."""
    code = 0
    try:
        import resource

        os.setpgid(0, 0)
        resource.setrlimit(resource.RLIMIT_AS, (memory_cap, memory_cap))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.alarm(int(time_cap) + 10)  # a backstop; the parent kills the group at the time cap
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        for fd, name in ((1, ".stdout"), (2, ".stderr")):
            f = os.open(case / name, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            os.dup2(f, fd)
            os.close(f)
        # the streams of a fresh interpreter on fds 1 and 2 (under pytest sys.stderr is its capture, elsewhere)
        import io

        sys.stdout = sys.__stdout__ = io.TextIOWrapper(os.fdopen(1, "wb", closefd=False), encoding="utf-8")
        sys.stderr = sys.__stderr__ = io.TextIOWrapper(os.fdopen(2, "wb", closefd=False), encoding="utf-8",
                                                       errors="backslashreplace", line_buffering=True)
        os.chdir(case)
        os.environ.update(RUN_ENV)
        canary_url, canary = _hostile_server(b"HTTP/1.1 200 OK\r\nContent-Length: 0\r\n\r\n", False)
        endpoint = ""
        if inp.kind == "endpoint":
            endpoint, _ = _hostile_server(inp.files[inp.main], inp.drip)
        from sec_format import cli

        if os.environ.get("SEC_FUZZ_DEBUG"):
            import faulthandler

            faulthandler.dump_traceback_later(time_cap - 2, exit=False)
        try:
            cli.main([a.replace(CANARY, canary_url).replace(ENDPOINT, endpoint) for a in argv])
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:  # escaped even main()'s last line of defence
            import traceback

            sys.stderr.write("Traceback (most recent call last):\n" + traceback.format_exc())
            code = 99
        if canary.is_set():
            (case / ".canary").write_text("hit")
        sys.stdout.flush()
        sys.stderr.flush()
    except BaseException:
        code = 98
    os._exit(code if 0 <= code < 256 else 97)


@dataclass
class Run:
    """What one run did: exit code (or the signal that ended it), time, peak RSS and its streams."""

    code: int
    signal: str | None
    seconds: float
    cpu_seconds: float
    max_rss: int
    out: str
    err: str
    timed_out: bool


def run_one(case: Path, inp: Input, argv: list[str], memory_cap: int = MEMORY_CAP, time_cap: float = TIME_CAP) -> Run:
    """Fork, run ``argv`` in the child, wait (killing its process group at the time cap)."""
    t0 = time.monotonic()
    pid = os.fork()
    if pid == 0:
        _child(case, inp, argv, memory_cap, time_cap)
    timed_out = False
    while True:
        done, status, usage = os.wait4(pid, os.WNOHANG)
        if done:
            break
        if time.monotonic() - t0 > time_cap:
            timed_out = True
            try:
                os.killpg(pid, signal.SIGKILL)
            except OSError:
                os.kill(pid, signal.SIGKILL)
            _, status, usage = os.wait4(pid, 0)
            break
        time.sleep(0.005)
    seconds = time.monotonic() - t0
    try:  # strays of the run (a store reader): gone with it
        os.killpg(pid, signal.SIGKILL)
    except OSError:
        pass
    sig = signal.Signals(os.WTERMSIG(status)).name if os.WIFSIGNALED(status) else None

    def text(name: str) -> str:
        try:
            return (case / name).read_bytes()[: 1 << 20].decode("utf-8", "replace")
        except OSError:
            return ""

    return Run(os.WEXITSTATUS(status) if os.WIFEXITED(status) else -1, sig, seconds,
               usage.ru_utime + usage.ru_stime, usage.ru_maxrss * 1024,
               text(".stdout"), text(".stderr"), timed_out)


def judge(case: Path, inp: Input, argv: list[str], run: Run, before: set[str], allowed: set[int],
          root: Path | None = None) -> list[fc.Finding]:
    """The oracles of one run (see the module's docstring); ``case`` is its folder, ``root`` the folder it may
    write nothing else in (default: the case's parent), ``before`` what ``root`` held before."""
    cmd = " ".join(argv[:2])
    found = fc._judge(argv, run.code, run.out, run.err, allowed) if run.signal is None and not run.timed_out else []
    if run.timed_out:
        found.append(fc.Finding("timeout", cmd, f"no exit in {run.seconds:.0f} s ({run.cpu_seconds:.1f} s of CPU)"))
    elif run.signal is not None:
        kind = "memory" if run.signal in ("SIGKILL", "SIGABRT", "SIGSEGV", "SIGBUS") else "signal"
        found.append(fc.Finding(kind, cmd, f"ended by {run.signal} (peak RSS {run.max_rss >> 20} MiB)"))
    if run.code == 70 and not any(f.kind == "internal-error" for f in found):
        found.append(fc.Finding("exit-70", cmd, run.err.strip()[-300:]))
    if "MemoryError" in run.err:
        found.append(fc.Finding("memory", cmd, next(ln for ln in run.err.splitlines() if "MemoryError" in ln)[:300]))
    if run.code not in (0, -1) and not run.timed_out and not run.err.strip() and "--format" not in argv:
        found.append(fc.Finding("silent-failure", cmd, f"exit {run.code} with nothing on stderr"))
    bad = RAW_CONTROL.search(run.out + run.err)
    if bad:
        both = run.out + run.err
        found.append(fc.Finding("raw-control", cmd, repr(both[max(0, bad.start() - 80):bad.start() + 40])))
    if (case / ".canary").exists():
        found.append(fc.Finding("federation", cmd, "a SERVICE/LOAD URL of the query received a request"))
    escaped = sorted(_files_under(root or case.parent) - before - _files_under(case) - {str(case)})
    if escaped:
        found.append(fc.Finding("escaped-output", cmd, f"wrote outside the run's folder: {escaped[:3]}"))
    return found


def _files_under(folder: Path) -> set[str]:
    return {str(p) for p in folder.rglob("*")}


# ------------------------------------------------------------------ the campaign
@dataclass
class Cell:
    """The counts of one command on one input kind."""

    mutants: int = 0
    codes: Counter[str] = field(default_factory=Counter)
    max_seconds: float = 0.0
    max_cpu: float = 0.0
    max_rss: int = 0
    failures: int = 0
    known: int = 0


@dataclass
class Report:
    mutants: int = 0
    seconds: float = 0.0
    cells: dict[tuple[str, str], Cell] = field(default_factory=dict)
    failures: list[dict[str, Any]] = field(default_factory=list)
    known_seen: Counter[str] = field(default_factory=Counter)
    findings: Counter[str] = field(default_factory=Counter)
    retried: int = 0  # runs past the time cap once that exited in time when run again (load, not a hang)

    def add(self, rec: dict[str, Any]) -> None:
        cell = self.cells.setdefault((rec["command"], rec["kind"]), Cell())
        cell.mutants += 1
        self.mutants += 1
        cell.codes[rec["exit"]] += 1
        cell.max_seconds = max(cell.max_seconds, rec["seconds"])
        cell.max_cpu = max(cell.max_cpu, rec.get("cpu_seconds", 0.0))
        cell.max_rss = max(cell.max_rss, rec["max_rss"])
        for f in rec["findings"]:
            self.findings[f["kind"]] += 1
        if "first_timeout" in rec and rec["exit"] != "timeout":
            self.retried += 1
        if rec["label"].startswith("known:"):
            cell.known += 1
            self.known_seen[rec["label"][6:]] += 1
        elif rec["label"].startswith("FAIL"):
            cell.failures += 1
            self.failures.append(rec)

    def table(self) -> list[str]:
        """The table per command and input kind: mutants, exit codes, max time, max RSS, failures."""
        out = [f"{self.mutants} mutants in {self.seconds:.0f} s ({self.mutants / max(self.seconds, 1e-9):.1f}/s)",
               f"{'command':<26}{'input kind':<11}{'mutants':>8}  {'exit codes':<34}{'max s':>7}{'CPU s':>7}{'max MiB':>9}"
               f"{'FAIL':>6}{'known':>6}"]
        for (cmd, kind), c in sorted(self.cells.items()):
            codes = " ".join(f"{k}:{n}" for k, n in sorted(c.codes.items(), key=lambda kv: _code_key(kv[0])))
            out.append(f"{cmd:<26}{kind:<11}{c.mutants:>8}  {codes:<34}{c.max_seconds:>7.1f}{c.max_cpu:>7.1f}"
                       f"{c.max_rss / 2 ** 20:>9.0f}"
                       f"{c.failures:>6}{c.known:>6}")
        total: Counter[str] = Counter()
        for c in self.cells.values():
            total.update(c.codes)
        out.append(f"{'all':<37}{self.mutants:>8}  " + " ".join(f"{k}:{n}" for k, n in sorted(
            total.items(), key=lambda kv: _code_key(kv[0]))))
        out.append(f"tracebacks {self.findings['traceback']}, internal errors {self.findings['internal-error']}, "
                   f"exit 70 {total.get('70', 0)}, time-outs {self.findings['timeout']}, "
                   f"memory {self.findings['memory']}, unexplained failures {len(self.failures)}, "
                   f"past the time cap once but in time when run again {self.retried}")
        for k, n in sorted(self.known_seen.items()):
            out.append(f"known {k}: {n} mutants")
        return out

    def as_json(self) -> dict[str, Any]:
        return {"mutants": self.mutants, "seconds": self.seconds, "findings": dict(self.findings),
                "known": dict(self.known_seen), "failures": len(self.failures), "retried": self.retried,
                "cells": [{"command": cmd, "kind": kind, "mutants": c.mutants, "exit_codes": dict(c.codes),
                           "max_seconds": round(c.max_seconds, 2), "max_cpu_seconds": round(c.max_cpu, 2),
                           "max_rss_mib": round(c.max_rss / 2 ** 20),
                           "failures": c.failures, "known": c.known} for (cmd, kind), c in sorted(self.cells.items())]}


def _code_key(code: str) -> tuple[int, str]:
    return (int(code), "") if code.lstrip("-").isdigit() else (1000, code)


#: the second try's time cap, in time caps, for a run that got less than half a core in its first try (a machine
#: shared with other work): what it needs of its own time still fits the cap; a blocked run (waiting on a lock or a
#: socket) gets little CPU in both tries and fails the second
STARVED_RETRY = 3


def _starved(run: Run) -> bool:
    return run.cpu_seconds < 0.5 * run.seconds


def _stage(run_dir: Path, inp: Input, argv: list[str], store_seed: Input | None) -> list[str]:
    """Write the mutant and what its command needs beside it under ``run_dir``: the argv with its placeholders
    filled in."""
    run_dir.mkdir(parents=True)
    src = inp.write(run_dir)
    if GOODS in argv:
        (run_dir / "goods").mkdir()
        for g in sorted((DATA / "fundamental").glob("*.json"))[:3]:
            shutil.copy(g, run_dir / "goods")
    if MODELS in argv:
        (run_dir / "models").mkdir()
        shutil.copy(DATA / "models" / "v0-put_on_top.json", run_dir / "models")
    if "@@STORE@@" in argv and store_seed is not None:
        store_seed.write(run_dir)
    text = src.read_bytes().decode("utf-8", "replace").replace("\x00", "") if inp.kind == "sparql" else None
    given = {INPUT: text if text is not None else str(src), GOODS: "goods", MODELS: "models/v0-put_on_top.json",
             "@@STORE@@": str(run_dir / store_seed.main) if store_seed is not None else ""}
    return [given.get(a, a) for a in argv]


def run_mutant(i: int, inp: Input, command: str, work: Path, known: list[dict[str, Any]], allowed: set[int],
               memory_cap: int, time_cap: float, store_seed: Input | None) -> dict[str, Any]:
    """Materialise mutant ``i``, run its command in a forked child, judge it: one record."""
    case = Path(tempfile.mkdtemp(dir=work, prefix=f"{i}-"))
    try:
        run_dir = case / "a" / "b" / "run"  # three levels of ".." from the run stay in the case
        template = commands_of(inp.kind)[command]
        argv = _stage(run_dir, inp, template, store_seed)
        before = _files_under(case)
        run = run_one(run_dir, inp, argv, memory_cap, time_cap)
        first_timeout = None
        if run.timed_out:  # a loaded machine or a hang: a hang hangs again, run on a fresh copy of the case
            first_timeout = {"seconds": round(run.seconds, 3), "cpu_seconds": round(run.cpu_seconds, 3)}
            shutil.rmtree(case / "a", ignore_errors=True)
            _stage(run_dir, inp, template, store_seed)
            before = _files_under(case)
            run = run_one(run_dir, inp, argv, memory_cap, time_cap * (STARVED_RETRY if _starved(run) else 1))
        findings = judge(run_dir, inp, argv, run, before, allowed, case)
        record = {"i": i, "kind": inp.kind, "command": command, "seed": inp.seed, "ops": inp.ops,
                  "exit": "timeout" if run.timed_out else run.signal or str(run.code),
                  "seconds": round(run.seconds, 3), "cpu_seconds": round(run.cpu_seconds, 3), "max_rss": run.max_rss,
                  "findings": [f.__dict__ for f in findings], "stderr": run.err[-400:]}
        if first_timeout is not None:
            record["first_timeout"] = first_timeout
        bad, known_ids = [], []
        for f in record["findings"]:
            k = fc.classify(inp.kind, f, known)
            (known_ids.append(k) if k else bad.append(f))
        record["label"] = f"FAIL:{bad[0]['kind']}" if bad else f"known:{known_ids[0]}" if known_ids else "ok"
        return record
    finally:
        shutil.rmtree(case, ignore_errors=True)


def save_reproducer(folder: Path, rec: dict[str, Any], inp: Input) -> Path:
    """Write a failing mutant where a person can rerun it: ``FOLDER/I-KIND/`` with its files and the finding."""
    where = folder / f"{rec['i']:05d}-{inp.kind}"
    shutil.rmtree(where, ignore_errors=True)
    where.mkdir(parents=True)
    inp.write(where)
    (where / "finding.json").write_text(json.dumps({k: v for k, v in rec.items()}, indent=1, default=str))
    return where


def preimport() -> None:
    """Import what the commands use once, before forking (a run then starts in milliseconds)."""
    import sec_format.cli  # noqa: F401
    from sec_format.commands import compare, core, execution, ontology, recognition, store  # noqa: F401
    from sec_format.converters import graphml, maniac, mcap, rdf  # noqa: F401
    from sec_format.ontology import access  # noqa: F401
    from sec_format.scale import batch, store as _store  # noqa: F401

    for name in ("pyoxigraph", "matplotlib", "matplotlib.pyplot", "numpy", "mujoco", "pyarrow", "pyarrow.parquet",
                 "jsonschema", "rdflib"):
        try:
            __import__(name)
        except Exception:
            pass


#: commands not warmed up in the parent (they open stores: threads and gigabytes of address space)
COLD = ("store", "query --store", "classify --resume", "validate --resume")


def warm_up(seeds: dict[str, list[Input]], work: Path) -> None:
    """Run every command once on a good input in this process, so that what it caches (the ontology, the
    prototypes, compiled schemas, fonts) is inherited by every forked run instead of made again in each."""
    d = Path(tempfile.mkdtemp(dir=work, prefix="warm-"))
    try:
        for kind in ("json", "model", "scene", "plan", "manifest", "sparql"):
            for command, template in sorted(commands_of(kind).items()):
                if command.startswith(COLD) or not seeds.get(kind):
                    continue
                inp = seeds[kind][0]
                src = inp.write(d)
                arg = src.read_text(encoding="utf-8") if kind == "sparql" else str(src)
                if MODELS in template and not (d / "models").exists():
                    (d / "models").mkdir()
                    shutil.copy(DATA / "models" / "v0-put_on_top.json", d / "models")
                _run_quietly([arg if a == INPUT else "models/v0-put_on_top.json" if a == MODELS else a
                              for a in template], d)
    finally:
        shutil.rmtree(d, ignore_errors=True)


def campaign(n: int, seed: int, *, jobs: int = 1, memory_cap: int = MEMORY_CAP, time_cap: float = TIME_CAP,
             kinds: list[str] | None = None, commands: list[str] | None = None, save: Path | None = None,
             log: Path | None = None, progress: Callable[[int, Report], None] | None = None,
             known: list[dict[str, Any]] | None = None, warm: bool = True) -> Report:
    """Run ``n`` mutants (seeded by ``seed``) on ``jobs`` lanes; each lane forks one child per mutant."""
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MPLBACKEND", "ARROW_DEFAULT_MEMORY_POOL"):
        os.environ.setdefault(k, RUN_ENV[k])
    preimport()
    known = fc.load_known() if known is None else known
    allowed = fc.allowed_exit_codes()
    work = Path(tempfile.mkdtemp(prefix="sec-fuzz-commands-"))
    report = Report()
    t0 = time.monotonic()
    try:
        seeds = make_seeds(work)
        if warm:
            warm_up(seeds, work)
        all_kinds = sorted(seeds)
        kinds = [k for k in all_kinds if kinds is None or k in kinds]
        if commands is not None:
            kinds = [k for k in kinds if set(commands_of(k)) & set(commands)]
        store_seed = (seeds.get("store") or [None])[0]
        jobs = max(1, jobs)
        lanes: list[tuple[int, Path]] = []
        for lane in range(jobs):
            out = work / f"lane-{lane}.jsonl"
            pid = os.fork()
            if pid == 0:
                code = 0
                try:
                    with open(out, "w", encoding="utf-8") as fh:
                        for i in range(lane, n, jobs):
                            inp, command = mutant(i, seed, seeds, kinds)
                            if commands is not None and command not in commands:
                                command = next(c for c in sorted(commands_of(inp.kind)) if c in commands)
                            rec = run_mutant(i, inp, command, work, known, allowed, memory_cap, time_cap, store_seed)
                            if rec["label"].startswith("FAIL") and save is not None:
                                rec["reproducer"] = str(save_reproducer(save, rec, inp))
                            fh.write(json.dumps(rec, default=str) + "\n")
                            fh.flush()
                except BaseException:
                    import traceback

                    traceback.print_exc()
                    code = 1
                os._exit(code)
            lanes.append((pid, out))
        seen = 0
        offsets = {out: 0 for _, out in lanes}
        alive = {pid for pid, _ in lanes}
        log_fh = open(log, "w", encoding="utf-8") if log is not None else None
        try:
            while True:
                for pid in list(alive):
                    done, _ = os.waitpid(pid, os.WNOHANG)
                    if done:
                        alive.discard(pid)
                for _, out in lanes:
                    if not out.exists():
                        continue
                    with open(out, encoding="utf-8") as fh:
                        fh.seek(offsets[out])
                        while True:
                            line = fh.readline()
                            if not line.endswith("\n"):
                                break
                            offsets[out] = fh.tell()
                            rec = json.loads(line)
                            report.add(rec)
                            if log_fh is not None:
                                log_fh.write(line)
                            seen += 1
                            if progress is not None:
                                report.seconds = time.monotonic() - t0
                                progress(seen, report)
                if not alive:
                    break
                time.sleep(0.2)
        finally:
            if log_fh is not None:
                log_fh.close()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    report.seconds = time.monotonic() - t0
    return report


def replay(i: int, seed: int, folder: Path, kinds: list[str] | None = None) -> tuple[Path, str]:
    """Write mutant ``i`` of ``seed`` into ``folder`` (and say its command), to rerun it by hand."""
    work = Path(tempfile.mkdtemp(prefix="sec-fuzz-replay-"))
    try:
        seeds = make_seeds(work)
        inp, command = mutant(i, seed, seeds, [k for k in sorted(seeds) if kinds is None or k in kinds])
        folder.mkdir(parents=True, exist_ok=True)
        inp.write(folder)
        return folder / inp.main, command
    finally:
        shutil.rmtree(work, ignore_errors=True)


#: the path given to the CLI, per input kind that is no SEC format (a reproducer folder holds its files)
MAIN = {"model": "model.json", "scene": "scene.json", "plan": "plan.json", "journal": "r.jsonl",
        "parquet": "r.parquet", "store": "s.oxi", "sparql": "q.rq", "endpoint": "answer.http"}


def rerun(folders: list[Path], time_cap: float = TIME_CAP, memory_cap: int = MEMORY_CAP) -> list[dict[str, Any]]:
    """Run saved reproducers (``--save``'s ``I-KIND/`` folders) again with today's code: their new records."""
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MPLBACKEND", "ARROW_DEFAULT_MEMORY_POOL"):
        os.environ.setdefault(k, RUN_ENV[k])
    preimport()
    work = Path(tempfile.mkdtemp(prefix="sec-fuzz-rerun-"))
    try:
        seeds = make_seeds(work)
        out = []
        for folder in folders:
            finding = json.loads((folder / "finding.json").read_text(encoding="utf-8"))
            kind = finding["kind"]
            files = {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
                     if p.is_file() and p.name != "finding.json"}
            main = (fc.FORMATS.get(kind) or MAIN.get(kind)
                    or next(k for k in files if k.startswith("m.") and "/" not in k))
            inp = Input(kind, files, main, finding["seed"], finding["ops"], "http:drip" in finding["ops"])
            out.append(run_mutant(finding["i"], inp, finding["command"], work, fc.load_known(),
                                  fc.allowed_exit_codes(), memory_cap, time_cap, (seeds.get("store") or [None])[0]))
        return out
    finally:
        shutil.rmtree(work, ignore_errors=True)


def iter_records(path: Path) -> Iterator[dict[str, Any]]:
    """The records of a ``--log`` file, one per mutant (a line cut short by a stopped run is skipped)."""
    with open(path, encoding="utf-8") as fh:
        for line in fh:
            if line.endswith("\n"):
                yield json.loads(line)


def report_from_log(path: Path, known: list[dict[str, Any]] | None = None) -> Report:
    """The table of a campaign from its ``--log`` (also of a run stopped early), judged by today's known list."""
    known = fc.load_known() if known is None else known
    report = Report()
    for rec in iter_records(path):
        if any(f["kind"] == "timeout" for f in rec["findings"]):
            rec["exit"] = "timeout"  # killed at the time cap (older logs said SIGKILL)
        bad = [f for f in rec["findings"] if not fc.classify(rec["kind"], f, known)]
        kids = [k for k in (fc.classify(rec["kind"], f, known) for f in rec["findings"]) if k]
        rec["label"] = f"FAIL:{bad[0]['kind']}" if bad else f"known:{kids[0]}" if kids else "ok"
        report.add(rec)
    return report


