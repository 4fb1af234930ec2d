"""Foundation benchmarks: each figure as a ratio against a baseline timed in the same run.

    python bench/run.py

- load/dump of a 300-row x 100-event SEC document vs json.load/json.dump of the same file (target <= 3x)
- validating 10,000 small documents in one process (target >= 2,000 documents/s)
- start time of ``sec --version`` vs ``python -c "import click"`` (target <= 2x)

The rows of issue 24 ("speed where users feel it"):

- reading an 8 MB GraphML sheet file vs ``networkx`` reading it (target >= 3x faster) and vs a bare
  ``lxml.etree.parse`` of it (target <= 2x); what bounds both (networkx against the parse, the floor of a reader
  taking every value out of the tree as a string) and the same SEC written without rotation matrices
- ``sf.load`` of 1.8 MB and 9.7 MB SEC JSON documents (MANIAC-like, with poses) vs ``json.load`` (target <= 1.5x)
- start time of ``sec --help`` vs ``--help`` of a minimal click program (target <= 1.2x)
- the similarity of the 20 prototype SECs (380 pairs) vs the C++ peer (``--peer``, docs/similarity.md): per pair
  warm (target <= 1.0x) and cold (<= 2x), as one block (``similarity_matrix``, <= 0.5x); ``similarity_matrix``
  with its multi-pair kernel vs one pair at a time (the prototypes, 120 random small SECs)
- classifying one MANIAC recording against the 8 learned models after start-up (<= 20 ms CPU), and
  ``sec classify --models DIR one`` as a fresh process (< 0.5 s wall); skipped without the MANIAC data
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import subprocess
import sys
import statistics
import tempfile
import time
from pathlib import Path
from typing import Callable

import sec_format as sf
from sec_format.converters.graphml import read_graphml, write_graphml
from sec_format.core.document import to_document
from sec_format.core.validation import iter_errors

from _common import Ratio, ratio, ratios, report


def random_sec(n_nodes: int, n_rows: int, n_events: int, seed: int) -> sf.SEC:
    """A consistent random SEC: nodes appear/disappear, A exactly where a node is absent."""
    rng = random.Random(seed)
    ids = [f"n{i}" for i in range(n_nodes)]
    presence = {}
    for n in ids:
        start = rng.randrange(0, n_events // 4 + 1) if rng.random() < 0.2 else 0
        stop = n_events - (rng.randrange(0, n_events // 4 + 1) if rng.random() < 0.2 else 0)
        presence[n] = [start <= k < stop for k in range(n_events)]
    pairs = set()
    while len(pairs) < n_rows:
        a, b = rng.sample(ids, 2)
        pairs.add(tuple(sorted((a, b))))
    rows = {}
    for a, b in sorted(pairs):
        rel, state = [], rng.choice("NT")
        for k in range(n_events):
            if not (presence[a][k] and presence[b][k]):
                rel.append("A")
                continue
            if rng.random() < 0.15:
                state = "T" if state == "N" else "N"
            rel.append(state)
        rows[(a, b)] = "".join(rel)
    nodes = [sf.Node(n, "hand" if n == "n0" else "object") for n in ids]
    events = [sf.Event(time=round(0.04 * k, 3), frame=k) for k in range(n_events)]
    return sf.SEC.from_rows(rows, nodes=nodes, events=events, id=f"random-{seed}")


def small_manipulation(seed: int) -> sf.SEC:
    """A valid small document: a fundamental SEC renamed, with a table under the objects and event times."""
    from sec_format.ontology.fundamental import fundamental_secs

    rng = random.Random(seed)
    base = list(fundamental_secs().values())[seed % 6]
    names = rng.sample(["cup", "saucer", "knife", "bread", "box", "lid", "spoon", "bowl"], 2)
    sec = base.relabeled({"H": "hand", "1": names[0], "2": names[1]} if "2" in base.node_ids else {"H": "hand", "1": names[0]})
    n = sec.n_events
    rows = list(sec.rows) + [sf.Row((names[0], "table"), "T" * n)]
    nodes = list(sec.nodes) + [sf.Node("table", "background")]
    events = [sf.Event(time=round(k * rng.uniform(0.5, 1.5), 3)) for k in range(n)]
    return sec.replace(rows=rows, nodes=nodes, events=events, id=f"small-{seed}", manipulation=None)


def bench_load_dump(tmp: Path, rounds: int = 9) -> None:
    sec = random_sec(60, 300, 100, seed=1)
    path = tmp / "big.json"
    sf.dump(sec, path)
    size = path.stat().st_size
    print(f"document: {sec.shape[0]} rows x {sec.shape[1]} key events, {size / 1024:.0f} KiB")
    text = path.read_text()
    data = json.loads(text)

    def raw_load() -> object:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)

    def raw_dump() -> None:
        with open(tmp / "raw.json", "w", encoding="utf-8") as fh:
            json.dump(data, fh)

    report(ratio(lambda: sf.load(path), raw_load, rounds=rounds), "load (parse + validate + build) / json.load", 3.0)
    report(ratio(lambda: Path(tmp / "ours.json").write_text(sf.dumps(sec)), raw_dump, rounds=rounds),
           "dump (canonical text, to file) / json.dump", 3.0)


def bench_validate(rounds: int = 5) -> None:
    docs = [to_document(small_manipulation(s)) for s in range(200)]
    texts = [json.dumps(d) for d in docs]
    n = 10_000

    def validate_all() -> None:
        for i in range(n):
            doc = json.loads(texts[i % len(texts)])
            errors = [d for d in iter_errors(doc) if d.is_error]
            assert not errors, errors

    def parse_all() -> None:
        for i in range(n):
            json.loads(texts[i % len(texts)])

    def load_all() -> None:
        for i in range(n):
            sf.loads(texts[i % len(texts)])

    r = ratios({"validate": validate_all, "load": load_all, "json": parse_all}, "json", rounds=rounds, number=1)
    for name, label in (("validate", "validate 10,000 small documents (iter_errors)"),
                        ("load", "load 10,000 small documents (loads)")):
        rate = n / statistics.median(r[name].ours)
        print(f"{label:<52} {rate:9.0f} documents/s (median round; target >= 2,000/s: "
              f"{'ok' if rate >= 2000 else 'MISSED'})")
        report(r[name], f"  {name} / json.loads of the same texts")


def bench_startup(rounds: int = 15) -> None:
    sec_exe = shutil.which("sec") or str(Path(sys.executable).parent / "sec")
    ours = [sec_exe, "--version"]
    base = [sys.executable, "-c", "import click"]
    report(ratio(lambda: subprocess.run(ours, check=True, capture_output=True),
                 lambda: subprocess.run(base, check=True, capture_output=True), rounds=rounds, number=1,
                 clock=time.perf_counter),
           "start-up: sec --version / python -c 'import click'", 2.0)


def _generated(mb: float, size: Callable[[sf.SEC], int]) -> sf.SEC:
    """A MANIAC-like recording (``bench_graphml.generated_sec``: 40 nodes, poses) of about ``mb`` MB by ``size``."""
    from bench_graphml import generated_sec

    small, large = size(generated_sec(40, 20)), size(generated_sec(40, 60))
    return generated_sec(40, max(20, 20 + round((mb * 1e6 - small) * 40 / (large - small))))


def bench_graphml_read(tmp: Path, rounds: int) -> None:
    """Issue 24: the hardened GraphML read of an 8 MB sheet file vs networkx and a bare lxml parse."""
    from lxml import etree

    from bench_graphml import nx_read_all, values_only
    from sec_format.converters.graphml import to_graphml_bytes

    sec = _generated(8.0, lambda s: len(to_graphml_bytes(s)))
    path = tmp / "sheet.graphml"
    write_graphml(sec, path)
    print(f"GraphML sheet file: {sec.n_events} key events, {len(sec.annotations)} annotations, "
          f"{path.stat().st_size / 1e6:.1f} MB")
    assert read_graphml(path) == sec, "the sheet file does not read back"
    r = ratios({"ours": lambda: read_graphml(path), "nx": lambda: nx_read_all(path),
                "lxml": lambda: etree.parse(str(path)), "values": lambda: values_only(path)}, "lxml", rounds=rounds,
               number=1)
    ours, nx_t = r["ours"].ours, r["nx"].ours
    report(Ratio(ours, nx_t), "GraphML read: networkx.read_graphml / read_graphml", 3.0, higher_is_better=True)
    report(r["ours"], "GraphML read: read_graphml / bare lxml.etree.parse", 2.0)
    # what bounds both rows: networkx against the bare parse, and the floor of any reader that takes each value
    # out of the tree as a Python string (hardened parse, one key/text dict per element, nothing converted)
    report(r["nx"], "  networkx.read_graphml / bare lxml.etree.parse")
    report(Ratio(r["values"].ours, nx_t), "  networkx / values only (the floor)", higher_is_better=True)
    report(r["values"], "  values only (the floor) / bare lxml.etree.parse")
    # a sheets format writing the orientation compactly: the same SEC without its rotation matrices (9 of the 20
    # <data> of a posed node), each reader on the same smaller file
    lean = tmp / "sheet-lean.graphml"
    write_graphml(sec, lean, rotation_matrices=False)
    r = ratios({"ours": lambda: read_graphml(lean), "nx": lambda: nx_read_all(lean),
                "lxml": lambda: etree.parse(str(lean))}, "lxml", rounds=rounds, number=1)
    print(f"the same SEC without rotation matrices (rotation_matrices=False): {lean.stat().st_size / 1e6:.1f} MB")
    report(Ratio(r["ours"].ours, r["nx"].ours), "  networkx.read_graphml / read_graphml", higher_is_better=True)
    report(r["ours"], "  read_graphml / bare lxml.etree.parse")


def bench_json_load(tmp: Path, rounds: int) -> None:
    """Issue 24: ``sf.load`` of large SEC documents with poses vs ``json.load`` of the same files."""
    from sec_format.core import jsonsafe

    for mb in (1.8, 9.7):
        sec = _generated(mb, lambda s: len(sf.dumps(s)))
        path = tmp / f"doc-{mb}.json"
        sf.dump(sec, path)
        assert sf.load(path) == sec, "the document does not read back"

        def raw_load(path: Path = path) -> object:
            with open(path, encoding="utf-8") as fh:
                return json.load(fh)

        def load_by_json(path: Path = path) -> sf.SEC:
            """``sf.load`` decoding with ``json`` (as without orjson): what the orjson dependency earns."""
            saved, jsonsafe._orjson = getattr(jsonsafe, "_orjson", None), None  # type: ignore[attr-defined]
            try:
                return sf.load(path)
            finally:
                jsonsafe._orjson = saved

        r = ratios({"ours": lambda path=path: sf.load(path), "by_json": load_by_json, "json": raw_load}, "json",
                   rounds=rounds, number=1)
        report(r["ours"], f"sf.load / json.load, {path.stat().st_size / 1e6:.1f} MB document", 1.5)
        report(r["by_json"], "  the same, decoding with json instead of orjson")


#: the baseline of the ``sec --help`` row: a click group with one command
MINIMAL_CLICK = '''import click


@click.group()
def cli() -> None:
    """A minimal click program."""


@cli.command()
def hello() -> None:
    """Say hello."""


cli()
'''


def bench_help(tmp: Path, rounds: int) -> None:
    """Issue 24: the start time of ``sec --help`` vs ``--help`` of a minimal click program."""
    sec_exe = shutil.which("sec") or str(Path(sys.executable).parent / "sec")
    prog = tmp / "minimal_click.py"
    prog.write_text(MINIMAL_CLICK)
    report(ratio(lambda: subprocess.run([sec_exe, "--help"], check=True, capture_output=True),
                 lambda: subprocess.run([sys.executable, str(prog), "--help"], check=True, capture_output=True),
                 rounds=rounds, number=1, clock=time.perf_counter),
           "start-up: sec --help / a minimal click program's --help", 1.2)


def bench_similarity_peer(peer: Path | None, rounds: int) -> None:
    """Issue 24: the prototypes' similarity against the C++ peer (bench_similarity.peer_rows)."""
    from bench_similarity import peer_rows

    peer_rows(peer, rounds)


def small_secs(n: int, seed: int = 1) -> list[sf.SEC]:
    """``n`` random small SECs (a hand and three objects, two to four rows of 4 to 9 key events): the sizes of
    the prototypes and of a recording's primitives, a handful of shapes after reduction."""
    rng = random.Random(seed)
    pairs = [("h", "a"), ("h", "b"), ("a", "b"), ("b", "c")]
    nodes = [sf.Node("h", "hand")] + [sf.Node(x, "object") for x in "abc"]
    out = []
    while len(out) < n:
        k = rng.randint(4, 9)
        rows = {p: "".join(rng.choice("NT") for _ in range(k)) for p in pairs[: rng.randint(2, 4)]}
        out.append(sf.SEC.from_rows(rows, nodes=nodes, id=f"small-{len(out)}"))
    return out


def bench_similarity_block(rounds: int) -> None:
    """Issue 24: ``similarity_matrix`` with pairs of one shape a block at a time (``similarity._small_block``)
    against the pure path one pair at a time, on the prototypes and on random small SECs."""
    from sec_format.ontology.access import prototypes
    from sec_format.recognition import similarity as simmod

    def pure(secs: list[sf.SEC]) -> None:
        saved, simmod._BLOCK_MIN = simmod._BLOCK_MIN, sys.maxsize
        try:
            simmod.similarity_matrix(secs)
        finally:
            simmod._BLOCK_MIN = saved

    for label, secs in (("the 20 prototypes", [p.sec for p in prototypes()]),
                        ("120 random small SECs", small_secs(120))):
        for s in secs:
            simmod.encode(s)
        assert (simmod.similarity_matrix(secs) == (pure(secs) or simmod.similarity_matrix(secs))).all()
        r = ratio(lambda secs=secs: simmod.similarity_matrix(secs), lambda secs=secs: pure(secs), rounds=rounds)
        report(r, f"similarity_matrix, {label}: blocks / one pair at a time")


#: the MANIAC training recordings (the classification rows are skipped without them)
MANIAC = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "maniac" / "training"


def bench_classify(tmp: Path, rounds: int, data: Path) -> None:
    """Issue 24: classification after start-up (bench_recognition.classify_row) and ``sec classify --models``
    as a user runs it (bench/classify_models.py's runs), alternating with ``python -c 'import click'``."""
    if not data.is_dir():
        print(f"classification rows: skipped (no MANIAC data at {data})")
        return
    from bench_recognition import classify_row
    from classify_models import run_once

    classify_row(data, rounds)
    sec_exe = shutil.which("sec") or str(Path(sys.executable).parent / "sec")
    models = tmp / "maniac-set"
    subprocess.run([sec_exe, "learn", str(data), "-o", str(models), "-q"], check=True)
    one = str(sorted(p for p in sorted(data.iterdir())[0].iterdir())[0])
    base = [sys.executable, "-c", "import click"]
    run_once(str(models), one, None, [])  # byte code cached, files in the page cache
    walls, cpus, base_walls, codes = [], [], [], set()
    for r in range(rounds):
        for side in (("ours", "base") if r % 2 == 0 else ("base", "ours")):
            if side == "ours":
                wall, cpu, rc = run_once(str(models), one, None, [])
                walls.append(wall)
                cpus.append(cpu)
                codes.add(rc)
            else:
                t0 = time.perf_counter()
                subprocess.run(base, check=True, capture_output=True)
                base_walls.append(time.perf_counter() - t0)
    med = statistics.median(walls)
    print(f"sec classify --models DIR one (8 models, {Path(one).name}; fresh process, {rounds} rounds alternating with "
          f"python -c 'import click'): wall min {min(walls):.3f} s, median {med:.3f} s; CPU min {min(cpus):.3f} s, "
          f"median {statistics.median(cpus):.3f} s (exit {', '.join(map(str, sorted(codes)))}; target < 0.5 s wall: "
          f"{'ok' if med < 0.5 else 'MISSED'})")
    report(Ratio(tuple(walls), tuple(base_walls)), "  its wall time / python -c 'import click'")


#: the groups of rows, in the order they run
ROWS = ("foundation", "graphml", "json", "help", "similarity", "classify")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=9, help="alternating rounds per ratio (min and median reported)")
    ap.add_argument("--only", action="append", choices=ROWS, help="run only these rows (repeatable; default all)")
    ap.add_argument("--peer", type=Path, help="the built C++ peer (docs/similarity.md); its rows are skipped without")
    ap.add_argument("--maniac", type=Path, default=MANIAC, help="the MANIAC training folder (classification rows)")
    args = ap.parse_args(argv)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())}; each ratio: ours and the baseline timed "
          f"alternately over {args.rounds} rounds; min and median of the per-round ratios")
    only = set(args.only or ROWS)
    with tempfile.TemporaryDirectory() as tmp:
        if "foundation" in only:
            bench_load_dump(Path(tmp), args.rounds)
            bench_validate(max(3, args.rounds // 2))
            bench_startup(max(args.rounds, 15))
        if "graphml" in only:
            bench_graphml_read(Path(tmp), args.rounds)
        if "json" in only:
            bench_json_load(Path(tmp), args.rounds)
        if "help" in only:
            bench_help(Path(tmp), max(args.rounds, 15))
        if "similarity" in only:
            bench_similarity_peer(args.peer, args.rounds)
            bench_similarity_block(args.rounds)
        if "classify" in only:
            bench_classify(Path(tmp), args.rounds, args.maniac)
    print(f"load average {' '.join(f'{x:.2f}' for x in os.getloadavg())} at the end")


if __name__ == "__main__":
    main()
