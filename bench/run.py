"""Foundation benchmarks: each figure as a ratio against a baseline timed in the same run.

    python bench/run.py

- load/dump of a 300-row x 100-event SEC document vs json.load/json.dump of the same file (target <= 3x)
- validating 10,000 small documents in one process (target >= 2,000 documents/s)
- start time of ``sec --version`` vs ``python -c "import click"`` (target <= 2x)
"""

from __future__ import annotations

import json
import random
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import sec_format as sf
from sec_format.document import to_document
from sec_format.validation import iter_errors

from _common import best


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
    from sec_format.fundamental import fundamental_secs

    rng = random.Random(seed)
    base = list(fundamental_secs().values())[seed % 6]
    names = rng.sample(["cup", "saucer", "knife", "bread", "box", "lid", "spoon", "bowl"], 2)
    sec = base.relabeled({"H": "hand", "1": names[0], "2": names[1]} if "2" in base.node_ids else {"H": "hand", "1": names[0]})
    n = sec.n_events
    rows = list(sec.rows) + [sf.Row((names[0], "table"), "T" * n)]
    nodes = list(sec.nodes) + [sf.Node("table", "background")]
    events = [sf.Event(time=round(k * rng.uniform(0.5, 1.5), 3)) for k in range(n)]
    return sec.replace(rows=rows, nodes=nodes, events=events, id=f"small-{seed}", manipulation=None)


def report(name: str, ours: float, base: float, unit: str, target: str) -> None:
    print(f"{name:<46} ours {ours * 1e3:9.3f} ms  baseline {base * 1e3:9.3f} ms  ratio {ours / base:5.2f}x  ({target})")


def bench_load_dump(tmp: Path) -> None:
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

    t_load, t_raw_load = best(lambda: sf.load(path), number=5), best(raw_load, number=5)
    report("load (parse + validate + build)", t_load, t_raw_load, "ms", "target <= 3x json.load")
    t_dump = best(lambda: Path(tmp / "ours.json").write_text(sf.dumps(sec)), number=5)
    t_raw_dump = best(raw_dump, number=5)
    report("dump (canonical text, to file)", t_dump, t_raw_dump, "ms", "target <= 3x json.dump")


def bench_validate() -> None:
    docs = [to_document(small_manipulation(s)) for s in range(200)]
    texts = [json.dumps(d) for d in docs]
    n = 10_000
    t0 = time.perf_counter()
    for i in range(n):
        doc = json.loads(texts[i % len(texts)])
        errors = [d for d in iter_errors(doc) if d.is_error]
        assert not errors, errors
    dt = time.perf_counter() - t0
    t0 = time.perf_counter()
    for i in range(n):
        json.loads(texts[i % len(texts)])
    base = time.perf_counter() - t0
    print(f"{'validate 10,000 small documents (iter_errors)':<46} {n / dt:9.0f} documents/s "
          f"({dt:.2f} s; json.loads alone {base:.3f} s)  (target >= 2,000/s)")
    t0 = time.perf_counter()
    for i in range(n):
        sf.loads(texts[i % len(texts)])
    dt = time.perf_counter() - t0
    print(f"{'load 10,000 small documents (loads)':<46} {n / dt:9.0f} documents/s")


def bench_startup() -> None:
    sec_exe = shutil.which("sec") or str(Path(sys.executable).parent / "sec")

    def timed(cmd: list[str]) -> float:
        runs = []
        for _ in range(15):
            t0 = time.perf_counter()
            subprocess.run(cmd, check=True, capture_output=True)
            runs.append(time.perf_counter() - t0)
        return statistics.median(runs)

    ours = timed([sec_exe, "--version"])
    base = timed([sys.executable, "-c", "import click"])
    report("start-up: sec --version (median of 15)", ours, base, "ms", "target <= 2x python -c 'import click'")


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        bench_load_dump(Path(tmp))
    bench_validate()
    bench_startup()

if __name__ == "__main__":
    main()
