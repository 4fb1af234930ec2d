"""Evaluation on the real MANIAC training set: load all recordings and report what is in them.

For every recording: segments (nodes), key events, segments labelled Hand,
position units, and how SEC.dat relates to GraphML.xml (column offset,
differing cells). Ends with totals and the recordings that needed special
handling.

    python bench/maniac_load.py [../shared/data/maniac/training] [--json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections import defaultdict
from pathlib import Path

from sec_format.converters.maniac import read_maniac_dataset

DEFAULT = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "maniac" / "training"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", type=Path, default=DEFAULT)
    ap.add_argument("--json", action="store_true", help="print one JSON record per recording instead of a table")
    args = ap.parse_args(argv)
    if not args.root.is_dir():
        print(f"no MANIAC data at {args.root}", file=sys.stderr)
        return 2
    t = time.perf_counter()
    items = read_maniac_dataset(args.root)
    elapsed = time.perf_counter() - t
    records = []
    for label, path, sec in items:
        m = sec.meta["maniac"]
        cmp = m.get("sec_dat")
        records.append({
            "class": label, "recording": path.name, "nodes": len(sec.nodes), "rows": len(sec.rows),
            "key_events": sec.n_events, "hands": list(sec.hands), "annotations": len(sec.annotations),
            "units": m["position_units"], "sec_dat": cmp, "unseen_objects": m.get("unseen_objects", {}),
            "duplicate_objects": m.get("duplicate_objects", {}),
            "informative_rows": sum(1 for r in sec.rows if r.changes),
        })
    if args.json:
        for r in records:
            print(json.dumps(r))
        return 0
    print(f"{'recording':<16} {'class':<11} {'nodes':>5} {'events':>6} {'hands':>5} {'units':>5}  SEC.dat vs GraphML.xml")
    for r in records:
        c = r["sec_dat"]
        if c is None:
            rel = "(no SEC.dat)"
        else:
            rel = (f"{c['dat_columns']} vs {c['keyframe_columns']} columns, offset {c['offset']}, "
                   f"{c['disagreements']} differing cells" + ("" if c["same_row_order"] else ", other row order"))
        print(f"{r['recording']:<16} {r['class']:<11} {r['nodes']:>5} {r['key_events']:>6} {len(r['hands']):>5} "
              f"{r['units']:>5}  {rel}")
    by_class: dict[str, list[dict]] = defaultdict(list)
    for r in records:
        by_class[r["class"]].append(r)
    print(f"\nloaded {len(records)} recordings in {elapsed * 1000:.0f} ms")
    print(f"{'class':<11} {'recs':>4} {'nodes':>11} {'key events':>11} {'hands':>6} {'no hand':>7}")
    for label, rs in sorted(by_class.items()):
        ns = [r["nodes"] for r in rs]
        ks = [r["key_events"] for r in rs]
        print(f"{label:<11} {len(rs):>4} {min(ns):>4}-{max(ns):<3}{sum(ns) / len(ns):>4.0f} {min(ks):>4}-{max(ks):<3}"
              f"{sum(ks) / len(ks):>4.0f} {sum(len(r['hands']) for r in rs):>6} {sum(1 for r in rs if not r['hands']):>7}")
    with_dat = [r for r in records if r["sec_dat"]]
    agree = [r for r in with_dat if r["sec_dat"]["disagreements"] == 0
             and r["sec_dat"]["dat_columns"] == r["sec_dat"]["keyframe_columns"]]
    print(f"\ntotals: {sum(r['nodes'] for r in records)} nodes, {sum(r['key_events'] for r in records)} key events, "
          f"{sum(len(r['hands']) for r in records)} segments labelled Hand "
          f"({sum(1 for r in records if len(r['hands']) > 1)} recordings with several, "
          f"{sum(1 for r in records if not r['hands'])} with none), "
          f"{sum(r['annotations'] for r in records)} pose annotations")
    print(f"nodes {min(r['nodes'] for r in records)}-{max(r['nodes'] for r in records)}, "
          f"key events {min(r['key_events'] for r in records)}-{max(r['key_events'] for r in records)}; "
          f"units: {sum(1 for r in records if r['units'] == 'm')} metric (3-D), "
          f"{sum(1 for r in records if r['units'] == 'px')} pixel (2-D)")
    print(f"SEC.dat present in {len(with_dat)}; identical to the key frames in {len(agree)}; "
          f"cells that differ in total: {sum(r['sec_dat']['disagreements'] for r in with_dat)}")
    print("special handling:")
    for r in records:
        notes = []
        c = r["sec_dat"]
        if c and c["dat_columns"] != c["keyframe_columns"]:
            notes.append(f"SEC.dat has {c['dat_columns'] - c['keyframe_columns']} extra column(s) "
                         f"(key frame 0 = SEC.dat column {c['offset']})")
        if r["duplicate_objects"]:
            notes.append(f"ReplaceObject lists ids twice: {r['duplicate_objects']} (first kept)")
        if r["unseen_objects"]:
            notes.append(f"ReplaceObject names segments never in a key frame: {r['unseen_objects']} (left out)")
        if notes:
            print(f"  {r['recording']}: " + "; ".join(notes))
    return 0


if __name__ == "__main__":
    sys.exit(main())
