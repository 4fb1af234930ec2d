"""Reading hostile RDF: rdflib's own parsers (the 1.0 reader) against parse_rdf_text (pyoxigraph).

Two inputs from issue 10 point 10: N-Triples whose one long line is malformed (an
unterminated literal), and one large RDF list in Turtle. Sizes are kept small
enough that rdflib finishes; the growth from size to size shows its quadratic
time. The two sides alternate (A B A B ...) and the per-round ratios are reported
as min and median. Run: python bench/bench_rdf.py
"""

from __future__ import annotations

import statistics
import time
from typing import Any, Callable

import rdflib

from sec_format.converters.rdf import parse_rdf_text
from sec_format.core.errors import ReadError


def long_line(n: int) -> str:
    return '<https://a/x> <https://b/p> "' + "x" * n + "\n"


def big_list(n: int) -> str:
    return "<https://a/x> <https://b/p> ( " + " ".join(f'"{i}"' for i in range(n)) + " ) .\n"


def old(text: str, fmt: str) -> None:
    try:
        rdflib.Graph().parse(data=text, format=fmt)
    except Exception:  # noqa: BLE001 - rdflib raises many types; the old reader caught them all
        pass


def new(text: str, fmt: str) -> None:
    try:
        parse_rdf_text(text, fmt)
    except ReadError:
        pass


def once(fn: Callable[[], Any]) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main() -> None:
    cases = [("nt", "malformed long line", long_line, (50_000, 100_000, 200_000)),
             ("turtle", "one RDF list", big_list, (5_000, 10_000, 20_000))]
    for fmt, what, make, sizes in cases:
        for n in sizes:
            text = make(n)
            ratios, a_s, b_s = [], [], []
            for _ in range(3):  # A B A B ...
                a = once(lambda: old(text, fmt))
                b = once(lambda: new(text, fmt))
                a_s.append(a)
                b_s.append(b)
                ratios.append(a / b)
            print(f"{what:<22} {len(text) / 1e3:8.0f} KB  rdflib {min(a_s):7.3f} s  ours {min(b_s):7.3f} s  "
                  f"ratio min {min(ratios):7.1f}x median {statistics.median(ratios):7.1f}x")


if __name__ == "__main__":
    main()
