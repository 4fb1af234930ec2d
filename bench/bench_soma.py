"""Classification of SOMA + DUL alone against SOMA + DUL + sec + the alignment (issue 23 item 5).

The two sides alternate (A B A B ...), one JVM per run, loading excluded; printed: every
run (JVM CPU seconds, which the ratios use, and wall seconds), the min and median of the per-round ratios, the load average before and after.
``--without KIND`` (repeatable) drops sec's axioms of that kind from side B (an OWL API
AxiomType name such as ``DisjointClasses``, or ``ABox``, ``HasValue``, ``OneOf``,
``Nominals``): how the profile in ontology/README.md ("Classification time") was made.
Run: ``nice -n 5 python bench/bench_soma.py --reasoner hermit --rounds 2``. Exit 1 when
the median ratio exceeds 1.5, 2 when SOMA, Java or Maven is missing.
"""

from __future__ import annotations

import argparse
import os
import sys

from sec_format.ontology import access as O
from sec_format.ontology import checks as C


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reasoner", choices=["elk", "hermit"], default="elk")
    parser.add_argument("--rounds", type=int, default=3, help="alternating rounds (A B per round)")
    parser.add_argument("--soma", help="folder with SOMA.owl and DUL.owl (default: the catalog's local copy)")
    parser.add_argument("--without", action="append", default=[], help="drop sec axioms of this kind (side B)")
    args = parser.parse_args()
    before = os.getloadavg()
    try:
        t = C.soma_classification(args.soma, reasoner=args.reasoner, rounds=args.rounds, without=args.without)
    except O.OntologyError as exc:
        print(f"bench_soma: {exc}", file=sys.stderr)
        return 2
    after = os.getloadavg()
    print(f"{t.reasoner}, SOMA from {t.directory}, {len(t.soma)} rounds, side B adds {' + '.join(t.sec_files)}"
          + (f" without {', '.join(args.without)}" if args.without else ""))
    for i, (a, b, wa, wb) in enumerate(zip(t.soma, t.with_sec, t.soma_wall, t.with_sec_wall), 1):
        print(f"  round {i}: SOMA + DUL {a:8.2f} s CPU ({wa:.2f} s wall)   + sec + alignment {b:8.2f} s CPU "
              f"({wb:.2f} s wall)   ratio {b / max(a, 1e-9):5.2f}")
    print(f"  ratio min {t.ratio_min:.2f}x median {t.ratio_median:.2f}x (limit {C.SOMA_RATIO_LIMIT}x); consistent "
          f"{t.consistent}; unsatisfiable classes {t.unsatisfiable_soma} -> {t.unsatisfiable_with_sec}")
    print(f"  load average before {before[0]:.2f} {before[1]:.2f} {before[2]:.2f}, "
          f"after {after[0]:.2f} {after[1]:.2f} {after[2]:.2f}")
    return 0 if t.ratio_median <= C.SOMA_RATIO_LIMIT else 1


if __name__ == "__main__":
    sys.exit(main())
