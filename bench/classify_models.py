"""Wall time of ``sec classify --models DIR ONE`` as a user runs it (a fresh process each time).

    python bench/classify_models.py --models DIR --input one.json [--runs 5] [--baseline PYTHONPATH]

Each run is a new ``python -m sec_format.cli classify`` process, so the figure includes the start-up, reading
the model files and the calibration (computed, or read from the model set's calibration file). The runs keep
their byte code (as an installed package does; ``PYTHONDONTWRITEBYTECODE`` is dropped for them) in a folder
outside the tree, and one run per side before the timed ones fills it. With
``--baseline`` the runs alternate A (``PYTHONPATH=BASELINE``, e.g. an export of the main branch) and B (this
tree): A B A B ..., so that a burst of load on the shared machine slows both alike. Prints the min and the
median of each side's wall and CPU time (user + system of the process: less disturbed by the other users of a
shared machine), and each side's exit status.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: where the runs keep their byte code (a user's install has it; PYTHONDONTWRITEBYTECODE would recompile
#: every module on every run)
PYCACHE = os.path.join(tempfile.gettempdir(), "sec-bench-pycache")


def run_once(models: str, one: str, pythonpath: str | None, extra: list[str]) -> tuple[float, float, int]:
    """One ``sec classify --models`` process: its wall time, its CPU time (user + system) and exit status."""
    env = dict(os.environ)
    env["PYTHONPATH"] = pythonpath or str(HERE.parent)
    # as an installed package runs: byte code cached (pip compiles it), here in a folder outside the tree
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env.setdefault("PYTHONPYCACHEPREFIX", PYCACHE)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    # run from the root folder: ``python -m`` puts the working folder first on the path, before PYTHONPATH
    done = subprocess.run([sys.executable, "-m", "sec_format.cli", "classify", "--models", os.path.abspath(models),
                           os.path.abspath(one), "--no-prototypes", *extra], env=env, cwd="/",
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, done.returncode


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--models", required=True, help="The models folder (or file) given to --models.")
    ap.add_argument("--input", required=True, help="The recording to classify.")
    ap.add_argument("--runs", type=int, default=5, help="Runs per side.")
    ap.add_argument("--baseline", metavar="PYTHONPATH", help="Alternate with the sec found on this path (side A).")
    ap.add_argument("--baseline-models", help="The models folder side A reads [default: --models].")
    args, extra = ap.parse_known_args(argv)
    sides = [("B (this tree)", None, args.models)]
    if args.baseline:
        sides.insert(0, ("A (baseline)", args.baseline, args.baseline_models or args.models))
    times: dict[str, list[float]] = {name: [] for name, _, _ in sides}
    cpus: dict[str, list[float]] = {name: [] for name, _, _ in sides}
    codes: dict[str, set[int]] = {name: set() for name, _, _ in sides}
    for name, path, models in sides:  # one run each first: the byte code cached, the files in the page cache
        run_once(models, args.input, path, extra)
    for _ in range(args.runs):
        for name, path, models in sides:
            t, cpu, rc = run_once(models, args.input, path, extra)
            times[name].append(t)
            cpus[name].append(cpu)
            codes[name].add(rc)
    for name, _, _ in sides:
        ts, cs = times[name], cpus[name]
        print(f"{name}: wall min {min(ts):.3f} s, median {statistics.median(ts):.3f} s; CPU min {min(cs):.3f} s, "
              f"median {statistics.median(cs):.3f} s over {len(ts)} runs (exit {', '.join(map(str, sorted(codes[name])))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
