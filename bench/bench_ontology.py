"""Benchmark of the ontology: load time, named queries, ``sec query`` end to end, rdflib vs pyoxigraph.

Every figure is measured in this one run and printed with its budget (issue 3)
or its ratio. Run: ``python bench/bench_ontology.py [--reasoner] [--repeat N]``.
Exit status 1 when a budget is missed.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time


from _common import median, ratio

BUDGET_LOAD_S = 0.5
BUDGET_QUERY_S = 0.020
BUDGET_CLI_S = 1.0


def _line(name: str, seconds: float, budget: float | None = None, ratio: str = "") -> bool:
    ok = budget is None or seconds <= budget
    extra = f"budget {budget * 1000:8.1f} ms  {'ok' if ok else 'MISSED'}" if budget is not None else ratio
    print(f"  {name:<44} {seconds * 1000:9.2f} ms   {extra}")
    return ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=20, help="runs per in-process measurement (median)")
    parser.add_argument("--reasoner", action="store_true", help="also time HermiT (needs Java)")
    args = parser.parse_args()
    ok = True

    print("loading (fresh interpreter: import sec_format.ontology.access, build the store, index labels)")
    code = ("import time; t=time.perf_counter(); import sec_format.ontology.access as O; O.store(); O.label('Cut'); "
            "print(time.perf_counter()-t)")
    cold = statistics.median(float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                                  check=True).stdout) for _ in range(5))
    ok &= _line("import + load (cold, median of 5)", cold, BUDGET_LOAD_S)

    import rdflib

    import sec_format.ontology.access as O

    def warm_load() -> None:
        O.store.cache_clear()
        O._labels.cache_clear()
        O.store()
        O.label("Cut")

    load = ratio(warm_load, lambda: rdflib.Graph().parse(data=O.text("turtle"), format="turtle"),
                 rounds=max(3, args.repeat // 4), number=1)
    ok &= _line("load (in process, median)", statistics.median(load.ours), BUDGET_LOAD_S)
    _line("rdflib parse of sec.ttl (for comparison)", statistics.median(load.base))
    print(f"  {'':<44} load / rdflib parse: min {load.min:.2f}x median {load.median:.2f}x (alternating rounds)")
    t_accessors = time.perf_counter()
    O.instantiations(), O.goal_categories(), O.prototypes()
    _line("typed accessors, first call (26 + 6 + 20 objects)", time.perf_counter() - t_accessors)

    print("\nnamed queries after loading (pyoxigraph, values as labels; rdflib's engine for comparison)")
    graph = O._graph_cached(False)
    for name, text in O.named_queries().items():
        O.run_named(name)
        prefixed = "".join(f"PREFIX {p}: <{ns}>\n" for p, ns in O._PREFIXES.items()) + text
        # the two engines take turns (A B A B ...); min and median of the per-round ratios
        r = ratio(lambda: O.run_named(name), lambda: list(graph.query(prefixed)), rounds=5, number=1)
        t_ox = statistics.median(r.ours)
        ok &= _line(name, t_ox, BUDGET_QUERY_S)
        print(f"  {'':<44} {'':>9}      rdflib {statistics.median(r.base) * 1000:8.1f} ms: rdflib / ours min "
              f"{1 / r.max:.0f}x median {statistics.median(b / a for a, b in zip(r.ours, r.base)):.0f}x slower")

    print("\ncommand line, end to end (fresh process)")
    exe = shutil.which("sec")
    cmd = [exe] if exe else [sys.executable, "-m", "sec_format.cli"]
    runs = []
    for _ in range(5):
        t = time.perf_counter()
        subprocess.run(cmd + ["query", "--name", "instantiations", "--format", "json"], capture_output=True, check=True)
        runs.append(time.perf_counter() - t)
    ok &= _line("sec query --name instantiations (median of 5)", statistics.median(runs), BUDGET_CLI_S)

    print("\nSEC documents as RDF (stir example, 4 nodes, 3 events)")
    from sec_format.converters.rdf import dumps_rdf, loads_rdf
    from sec_format.core.model import SEC

    sec = SEC.from_rows({"hand,cup": "NTN", "cup,table": "TTT"},
                        nodes={"hand": "hand", "cup": "object", "table": "background"}, id="stir-01",
                        manipulation="Stir")
    text = dumps_rdf(sec, "turtle")
    _line("write Turtle", median(lambda: dumps_rdf(sec, "turtle"), args.repeat))
    _line("read Turtle", median(lambda: loads_rdf(text, "turtle"), args.repeat))
    try:
        import pyshacl

        shapes = rdflib.Graph().parse(data=O.text("shapes"), format="turtle")
        data = rdflib.Graph().parse(data=text, format="turtle")
        _line("SHACL validation (pyshacl)", median(lambda: pyshacl.validate(data, shacl_graph=shapes,
                                                                                 advanced=True), 3))
    except ImportError:
        print("  SHACL validation: pyshacl not installed")

    if args.reasoner:
        print("\nreasoner")
        try:
            report = O.check_consistency()
            _line(f"HermiT ({report.message})", report.seconds)
        except O.OntologyError as exc:
            print(f"  HermiT: {exc}")

    print("\nall budgets met" if ok else "\nSOME BUDGETS MISSED")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
