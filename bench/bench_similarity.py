"""Speed of the similarity measure against its budgets and a plain-Python baseline, timed in the same run.

Targets (issue 5): small pairs (3 rows x 4 key events) >= 20,000 pairs/s; a
12-row x 20-event pair <= 5 ms; a 100-row x 70-event pair <= 50 ms; the 80 x 80
MANIAC matrix <= 15 s on 2 cores. The baseline is the same measure written as
plain loops with the row assignment found by enumerating permutations (what
the C++ port does); it also cross-checks the spatial score on small pairs.

    python bench/bench_similarity.py [--pairs 20000] [--maniac ../shared/data/maniac/training]
"""

from __future__ import annotations

import argparse
import itertools
import random
import statistics
import sys
import time
from pathlib import Path


from sec_format.core.model import SEC, Node, Row
from sec_format.recognition.similarity import clear_cache, encode, similarity, similarity_matrix, spatial_similarity

from _common import best, ratio, report as report_ratio

HERE = Path(__file__).resolve().parent
DEFAULT_MANIAC = HERE.parent.parent / "shared" / "data" / "maniac" / "training"


def random_sec(n_rows: int, n_events: int, rng: random.Random, n_nodes: int | None = None) -> SEC:
    """A consistent random SEC with a hand; objects may appear late or vanish early."""
    n_nodes = n_nodes or max(2, int((1 + (1 + 8 * n_rows) ** 0.5) / 2) + 1)
    ids = ["hand"] + [f"o{i}" for i in range(n_nodes - 1)]
    present = {}
    for i in ids:
        start = 0 if i == "hand" or rng.random() < 0.7 else rng.randrange(n_events)
        present[i] = [k >= start for k in range(n_events)]
    pairs = [(a, b) for x, a in enumerate(ids) for b in ids[x + 1:]]
    rng.shuffle(pairs)
    pairs = sorted(pairs[:n_rows], key=lambda p: ("hand" not in p, p))
    rows = []
    for a, b in pairs:
        rel = "".join(("T" if rng.random() < 0.35 else "N") if present[a][k] and present[b][k] else "A"
                      for k in range(n_events))
        rows.append(Row((a, b), rel))
    used = {n for p in pairs for n in p}
    nodes = [Node(i, "hand" if i == "hand" else "object") for i in ids if i in used]
    # rows not listed are N where both exist: fix absences so that every node's absence is written
    sec = SEC(nodes, rows, _check=False)
    try:
        return SEC(nodes, rows)
    except Exception:
        return SEC.from_rows({f"{r.pair[0]},{r.pair[1]}": r.relations.replace("A", "N") for r in sec.rows},
                             nodes=nodes)


# ------------------------------------------------------------------ the baseline
def _row_sim(r: str, s: str) -> float:
    if len(r) > len(s):
        r, s = s, r
    best_count = max(sum(x == y for x, y in zip(r, s[k:k + len(r)])) for k in range(len(s) - len(r) + 1))
    return best_count / len(s)


def _informative_compressed(sec: SEC) -> list[str]:
    rows = [r.relations for r in sec.rows if r.changes] or [r.relations for r in sec.rows]
    cols = list(zip(*rows))
    keep = [cols[0]] + [c for p, c in zip(cols, cols[1:]) if c != p]
    return ["".join(c[i] for c in keep) for i in range(len(rows))]


def baseline_spatial(a: SEC, b: SEC) -> float:
    """Spatial similarity by plain loops and enumeration of every row assignment (roles off)."""
    ra, rb = _informative_compressed(a), _informative_compressed(b)
    if len(ra) > len(rb):
        ra, rb = rb, ra
    sims = [[_row_sim(x, y) for y in rb] for x in ra]
    best_total = max(sum(sims[i][p[i]] for i in range(len(ra))) for p in itertools.permutations(range(len(rb)), len(ra)))
    x, y = len(ra), len(rb)
    return best_total * (x + y) / (2 * x * y)  # the mean of the two directional means, as ours


# ------------------------------------------------------------------ the C++ peer
#: relation letters as the peer's SEC files write them (Aksoy et al.: N 0, T 2, A 9)
PEER_TOKENS = {"N": "0", "T": "2", "A": "9"}


class Peer:
    """The C++ similarity of zengzhen/ros_sec (Aksoy's measure), built outside the repository by the driver
    docs/similarity.md describes: it reads the SECs once, then per command (``warm``: its prepared chains;
    ``cold``: each pair's chains prepared again, derivative and compression) times one round over all ordered
    pairs i != j and answers with its CPU seconds and the number of pairs."""

    def __init__(self, exe: Path, secs: list[SEC], folder: Path) -> None:
        import subprocess

        path = folder / "peer-secs.txt"
        lines = [str(len(secs))]
        for s in secs:
            lines.append(f"{len(s.rows)} {s.n_events}")
            lines.extend(" ".join(PEER_TOKENS[c] for c in r.relations) for r in s.rows)
        path.write_text("\n".join(lines) + "\n")
        self.proc = subprocess.Popen([str(exe), str(path)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)

    def round(self, command: str) -> tuple[float, int]:
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(command + "\n")
        self.proc.stdin.flush()
        seconds, pairs = self.proc.stdout.readline().split()
        return float(seconds), int(pairs)

    def close(self) -> None:
        assert self.proc.stdin is not None
        self.proc.stdin.write("quit\n")
        self.proc.stdin.close()
        self.proc.wait(timeout=10)


def peer_rows(exe: Path | None, rounds: int = 9) -> list[bool]:
    """Issue 24: the similarity of the 20 prototype SECs (380 ordered pairs) against the C++ peer, per pair
    warm (encodings cached) and cold (both encodings made again per pair), and as one block (the matrix):
    ours and the peer's in alternating rounds (the order flipping), CPU time of each side's own process;
    min and median of the per-round ratios. Returns per row whether the median meets its target."""
    import gc
    import tempfile

    from _common import Ratio

    from sec_format.recognition.classification import _prototypes

    if exe is None or not Path(exe).is_file():
        print(f"similarity vs the C++ peer: skipped (no peer built{'' if exe is None else ' at ' + str(exe)}; "
              "--peer PATH, see docs/similarity.md)")
        return []
    secs = [p_.sec for p_ in _prototypes()]
    pairs = [(a, b) for a in secs for b in secs if a is not b]

    def ours_warm() -> float:
        t = time.process_time()
        for a, b in pairs:
            similarity(a, b)
        return time.process_time() - t

    def ours_cold() -> float:
        t = time.process_time()
        for a, b in pairs:
            clear_cache()
            similarity(a, b)
        return time.process_time() - t

    def ours_block() -> float:
        clear_cache()
        for s in secs:
            encode(s)
        t = time.process_time()
        similarity_matrix(secs)
        return time.process_time() - t

    with tempfile.TemporaryDirectory() as tmp:
        peer = Peer(Path(exe), secs, Path(tmp))
        try:
            for _ in range(2):  # warm both: lazily built tables, caches, the peer's allocator
                ours_warm(), ours_cold(), peer.round("warm"), peer.round("cold")
            ours: dict[str, list[float]] = {"warm": [], "cold": [], "block": []}
            base: dict[str, list[float]] = {"warm": [], "cold": [], "block": []}
            for r in range(rounds):
                for kind, fn, command in (("warm", ours_warm, "warm"), ("cold", ours_cold, "cold"),
                                          ("block", ours_block, "warm")):
                    sides = [("ours", fn), ("peer", lambda c=command: peer.round(c)[0])]
                    for name, side in (sides if r % 2 == 0 else sides[::-1]):
                        gc.collect()
                        gc.disable()
                        try:
                            value = side()
                        finally:
                            gc.enable()
                        if name == "ours":
                            ours[kind].append(value / (len(pairs) if kind != "block" else 1.0))
                        else:
                            base[kind].append(value / (len(pairs) if kind != "block" else 1.0))
        finally:
            peer.close()
    n = len(secs)
    warm, cold, block = (Ratio(tuple(ours[k]), tuple(base[k])) for k in ("warm", "cold", "block"))
    print(f"similarity of the {n} prototype SECs ({len(pairs)} ordered pairs) vs the C++ peer (ros_sec, g++ -O2):")
    oks = [report_ratio(warm, "  per pair, warm (similarity(), encodings cached)", 1.0),
           report_ratio(cold, "  per pair, cold (both encodings made per pair)", 2.0),
           report_ratio(block, f"  as one block: similarity_matrix / the peer's {n}x{n}", 0.5)]
    per_pair = Ratio(tuple(x / (n * (n - 1) / 2) for x in block.ours), tuple(x / len(pairs) for x in block.base))
    report_ratio(per_pair, "    the block per pair computed (ours symmetric: half the pairs)")
    # the six fundamental SECs (SPEC 5), all 30 ordered pairs i != j, warm: the figure docs/similarity.md quoted
    from sec_format.ontology.fundamental import fundamental_secs

    six = list(fundamental_secs().values())
    six_pairs = [(a, b) for a in six for b in six if a is not b]
    with tempfile.TemporaryDirectory() as tmp:
        peer = Peer(Path(exe), six, Path(tmp))
        try:
            t_ours: list[float] = []
            t_peer: list[float] = []
            for r in range(rounds + 2):
                order = ("ours", "peer") if r % 2 == 0 else ("peer", "ours")
                for name in order:
                    if name == "ours":
                        t = time.process_time()
                        for _ in range(10):
                            for a, b in six_pairs:
                                similarity(a, b)
                        value = (time.process_time() - t) / (10 * len(six_pairs))
                    else:
                        value = sum(peer.round("warm")[0] for _ in range(10)) / (10 * len(six_pairs))
                    if r >= 2:  # two rounds of warming up
                        (t_ours if name == "ours" else t_peer).append(value)
        finally:
            peer.close()
    report_ratio(Ratio(tuple(t_ours), tuple(t_peer)), "  the six fundamental SECs (30 pairs), per pair, warm")
    return oks


# ------------------------------------------------------------------ figures
def report(name: str, value: float, unit: str, target: str, ok: bool) -> None:
    print(f"{name:<52} {value:>12,.3f} {unit:<9} target {target:<14} {'OK' if ok else 'MISSED'}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=20_000, help="small pairs to time")
    ap.add_argument("--maniac", type=Path, default=DEFAULT_MANIAC, help="MANIAC training folder (skipped if absent)")
    ap.add_argument("--peer", type=Path, help="the built C++ peer (docs/similarity.md); its rows are skipped without")
    args = ap.parse_args(argv)
    rng = random.Random(7)
    failures = 0
    failures += not all(peer_rows(args.peer))

    # --- correctness cross-check against the baseline (spatial part: the optimum is unique in value)
    sample = [(random_sec(rng.randint(1, 5), rng.randint(2, 6), rng), random_sec(rng.randint(1, 5), rng.randint(2, 6), rng))
              for _ in range(300)]
    mismatches = sum(abs(spatial_similarity(a, b, roles=False) - baseline_spatial(a, b)) > 1e-9 for a, b in sample)
    print(f"cross-check: spatial score equals the enumerating baseline on {len(sample) - mismatches}/{len(sample)} pairs")
    failures += mismatches > 0

    # --- small pairs, 3 rows x 4 key events
    small = [random_sec(3, 4, rng, n_nodes=3) for _ in range(400)]
    pairs = [(small[rng.randrange(400)], small[rng.randrange(400)]) for _ in range(args.pairs)]
    for s in small:
        encode(s)
    chunk = pairs[:2000]
    vs_base = ratio(lambda: [similarity(a, b) for a, b in chunk], lambda: [baseline_spatial(a, b) for a, b in chunk],
                    rounds=7, number=1)
    t_api = statistics.median(vs_base.ours) * len(pairs) / len(chunk)
    t_base = statistics.median(vs_base.base) * len(pairs) / len(chunk)
    n_mat = 150
    t_mat = best(lambda: similarity_matrix(small[:n_mat]), 7)
    mat_pairs = n_mat * (n_mat - 1) / 2
    rate_api = len(pairs) / t_api
    rate_mat = mat_pairs / t_mat
    report("small pairs, similarity() (3 rows x 4 events)", rate_api, "pairs/s", ">= 20,000", rate_api >= 20_000)
    report("small pairs, similarity_matrix() 1 process", rate_mat, "pairs/s", ">= 20,000", rate_mat >= 20_000)
    t_mat2 = best(lambda: similarity_matrix(small, workers=2), 3)
    rate_mat2 = len(small) * (len(small) - 1) / 2 / t_mat2
    report("small pairs, similarity_matrix() 2 processes", rate_mat2, "pairs/s", ">= 20,000", rate_mat2 >= 20_000)
    print(f"  baseline (plain Python, spatial only): {len(pairs) / t_base:,.0f} pairs/s; "
          f"similarity() runs at {t_base / t_api:.2f}x its rate while also computing the temporal part")
    report_ratio(vs_base, "  similarity() / plain-Python spatial baseline, small pairs")

    # --- issue 10 point 23: per pair on the six fundamental SECs (SPEC 5), all 36 ordered pairs
    from sec_format.ontology.fundamental import fundamental_secs

    six = list(fundamental_secs().values())
    six_pairs = [(a, b) for a in six for b in six]
    for s_ in six:
        encode(s_)
    fund = ratio(lambda: [similarity(a, b) for a, b in six_pairs],
                 lambda: [baseline_spatial(a, b) for a, b in six_pairs], rounds=15)
    per_pair = statistics.median(fund.ours) / len(six_pairs) * 1e6
    print(f"six fundamental SECs, 36 ordered pairs: similarity() {per_pair:.1f} us per pair (median round, CPU time; "
          f"min {min(fund.ours) / len(six_pairs) * 1e6:.1f} us); the C++ port of Aksoy et al. is measured outside")
    report_ratio(fund, "  fundamental pairs: similarity() / plain-Python spatial baseline")
    failures += rate_api < 20_000

    # --- 12 rows x 20 key events, with tied rows
    nodes = [Node("H", "hand")] + [Node(f"o{i}") for i in range(12)]
    pattern = ["NTNTNTNTNTNTNTNTNTNT", "NNTTNNTTNNTTNNTTNNTT", "NTTNNTTNNTTNNTTNNTTN"]
    tied_a = SEC.from_rows({f"H,o{i}": pattern[i % 3] for i in range(12)}, nodes=nodes)
    tied_b = SEC.from_rows({f"H,o{i}": pattern[(i + 1) % 3][::-1] for i in range(12)}, nodes=nodes)
    mid = [(random_sec(12, 20, rng), random_sec(12, 20, rng)) for _ in range(50)]

    def cold(pairs_: list[tuple[SEC, SEC]]) -> None:
        clear_cache()
        for a, b in pairs_:
            similarity(a, b)

    t_tied = best(lambda: cold([(tied_a, tied_b)]), 20)
    t_mid = best(lambda: cold(mid), 3) / len(mid)
    report("12 rows x 20 events, tied rows (cold, with encoding)", t_tied * 1e3, "ms", "<= 5 ms", t_tied <= 5e-3)
    report("12 rows x 20 events, random (cold, with encoding)", t_mid * 1e3, "ms", "<= 5 ms", t_mid <= 5e-3)
    small_tied = SEC.from_rows({f"H,o{i}": pattern[i % 3][:8] for i in range(8)}, nodes=nodes[:9])
    small_tied_b = SEC.from_rows({f"H,o{i}": pattern[(i + 1) % 3][:8][::-1] for i in range(8)}, nodes=nodes[:9])
    t_enum = best(lambda: baseline_spatial(small_tied, small_tied_b), 1)
    t_ours = best(lambda: cold([(small_tied, small_tied_b)]), 5)
    print(f"  baseline enumerates 8! = 40,320 assignments for an 8-row tied pair: {t_enum * 1e3:,.0f} ms, "
          f"ours {t_ours * 1e3:.2f} ms ({t_enum / t_ours:,.0f}x); for 12 rows it would need 12!/8! = 11,880 times longer")
    failures += t_tied > 5e-3 or t_mid > 5e-3

    # --- 100 rows x 70 key events
    big = [(random_sec(100, 70, rng, n_nodes=16), random_sec(100, 70, rng, n_nodes=16)) for _ in range(5)]
    t_big = best(lambda: cold(big), 3) / len(big)
    uneven = [(random_sec(100, 70, rng, n_nodes=16), random_sec(60, 25, rng, n_nodes=13)) for _ in range(5)]
    t_uneven = best(lambda: cold(uneven), 3) / len(uneven)
    report("100 rows x 70 events (cold, with encoding)", t_big * 1e3, "ms", "<= 50 ms", t_big <= 0.05)
    report("100x70 against 60x25 (shifted matches)", t_uneven * 1e3, "ms", "<= 50 ms", t_uneven <= 0.05)
    failures += t_big > 0.05
    clear_cache()
    t_ev = best(lambda: [similarity(a, b, mode="events") for a, b in big[:2]], 2) / 2
    t_ev_small = best(lambda: similarity_matrix(small[:n_mat], mode="events"), 3)
    print(f"  events mode (each row by its own changes; no target): 100x70 {t_ev * 1e3:.1f} ms, "
          f"small pairs {mat_pairs / t_ev_small:,.0f} pairs/s")

    # --- the MANIAC matrix
    if args.maniac.is_dir():
        try:
            from sec_format.converters.maniac import read_maniac_dataset
        except ImportError:
            print("MANIAC reader not available: matrix skipped")
        else:
            t = time.perf_counter()
            data = read_maniac_dataset(args.maniac)
            recs = [item[-1] if isinstance(item, tuple) else item for item in data]
            t_read = time.perf_counter() - t
            clear_cache()
            t = time.perf_counter()
            similarity_matrix(recs, workers=2)
            t_m = time.perf_counter() - t
            report(f"MANIAC {len(recs)}x{len(recs)} matrix, 2 processes", t_m, "s", "<= 15 s", t_m <= 15)
            print(f"  (reading the {len(recs)} recordings took {t_read:.2f} s, not counted)")
            failures += t_m > 15
    else:
        print(f"MANIAC data not found at {args.maniac}: matrix skipped")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
