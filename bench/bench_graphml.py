"""Throughput of the GraphML key-event sheets against networkx and bare lxml, timed in the same run.

Targets (issue 4): reading our sheets >= 3x networkx reading the same file and
within 2x of a bare ``lxml.etree.parse``; writing >= 3x ``networkx.write_graphml``
on the same graphs. Measured on a generated file of >= 50 MB and on the MANIAC
training recordings (both legacy formats, and the sheets converted from them).

    python bench/bench_graphml.py [--mb 55] [--repeat 3] [--maniac ../shared/data/maniac/training]
"""

from __future__ import annotations

import argparse
import io
import statistics
import random
import sys
import tempfile
from pathlib import Path
from typing import Any, Callable

import networkx as nx
from lxml import etree

from sec_format.converters.graphml import read_graphml, to_graphml_bytes, write_graphml
from sec_format.converters import xmlsafe
from sec_format.converters.graphml_keys import _T_GRAPH, NS
from sec_format.converters.maniac import read_keyframe_xml, read_maniac, read_sec_dat
from sec_format.core.model import SEC, Annotation, Event, Node, Pose, Row, Trajectory

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _common import Ratio, alternate, report  # noqa: E402

DEFAULT_MANIAC = HERE.parent.parent / "shared" / "data" / "maniac" / "training"


def race(fns: dict[str, Callable[[], Any]], repeat: int) -> dict[str, list[float]]:
    """CPU time of each function in each of ``repeat`` rounds, the functions taking turns (``_common.alternate``)."""
    return alternate(fns, rounds=repeat, number=1)


def ratio_of(t: dict[str, list[float]], ours: str, base: str) -> Ratio:
    """The per-round ratios ``ours / base`` of two sides timed in the same rounds."""
    return Ratio(tuple(t[ours]), tuple(t[base]))


def iterparse_only(path: Path) -> None:
    """The floor of any streaming lxml reader: the hardened iterparse of every <graph>, nothing extracted."""
    for event, elem in xmlsafe.iterparse(path, ("end",), tag=_T_GRAPH, remove_comments=True, remove_pis=True):
        elem.clear()
        parent = elem.getparent()
        if parent is not None:
            del parent[0]


def hardened_parse_only(path: Path) -> None:
    """The floor of the whole-tree path: the file read and parsed by the hardened parser, nothing extracted."""
    xmlsafe.parse(path.read_bytes(), str(path), remove_comments=True, remove_pis=True)


def values_only(path: Path) -> int:
    """The floor of any reader that takes every value out of the tree as a Python string: the hardened parse of
    the whole file and, per node and edge, one dict of its data keys and texts (nothing converted, no SEC)."""
    root = xmlsafe.parse(path.read_bytes(), str(path), remove_comments=True, remove_pis=True).getroot()
    data, n = f"{{{NS}}}data", 0
    for g in root.iterchildren(_T_GRAPH):
        for c in g.iterchildren(f"{{{NS}}}node", f"{{{NS}}}edge"):
            n += len({d.get("key"): d.text for d in c.iterchildren(data)})
    return n


def generated_sec(n_nodes: int, n_events: int, seed: int = 1) -> SEC:
    """A MANIAC-like recording: nodes coming and going, random contacts, a pose for every present node."""
    rnd = random.Random(seed)
    ids = ["hand", "left_hand"] + [f"obj{i}" for i in range(n_nodes - 2)]
    roles = ["hand", "hand"] + ["object"] * (n_nodes - 2)
    nodes = [Node(i, r, "Hand" if r == "hand" else rnd.choice(["Bowl", "Cup", "Knife", None])) for i, r in zip(ids, roles)]
    present = [[rnd.random() > 0.15 or i < 2 for _ in range(n_events)] for i in range(n_nodes)]
    rows = []
    for i in range(n_nodes):
        for j in range(i + 1, n_nodes):
            rel = "".join(("T" if rnd.random() < 0.1 else "N") if present[i][k] and present[j][k] else "A"
                          for k in range(n_events))
            rows.append(Row((ids[i], ids[j]), rel))
    events = [Event(time=k * 0.04, frame=k) for k in range(n_events)]
    anns = []
    for k in range(n_events):
        for i in range(n_nodes):
            if present[i][k]:
                anns.append(Annotation(k, ids[i], pose=Pose((rnd.uniform(-1, 1), rnd.uniform(-1, 1), rnd.uniform(0, 2)),
                                                            (0.0, 0.0, 0.0, 1.0)),
                                       trajectory=Trajectory("linear", False) if i < 2 else None))
    return SEC(nodes, rows, events, anns, id="generated")


def nx_graphs(sec: SEC) -> list[nx.Graph]:
    """The same sheets as networkx graphs with the same flattened attributes (built outside the timing)."""
    from sec_format.converters.graphml import _ann_fields, _prepare

    prep = _prepare(sec)
    xid, present, plan = prep.xid, prep.present, prep.plan
    out = []
    types = {"ann_index": int, "traj_dynamic": lambda t: t == "true"}
    for k in range(sec.n_events):
        g = nx.Graph(event=k, time=sec.events[k].time or 0.0, frame=sec.events[k].frame or 0)
        for node in sec.nodes:
            if node.id in present[k]:
                attrs: dict[str, Any] = {"role": node.role}
                if node.label is not None:
                    attrs["label"] = node.label
                i = plan.on_node.get((k, node.id))
                if i is not None:
                    for name, text in _ann_fields(sec.annotations[i], i, xid, True):
                        conv = types.get(name, float if name.startswith(("pose_", "traj_v", "traj_a", "traj_s", "traj_e")) and name != "pose_frame" else str)
                        attrs[name] = conv(text)
                g.add_node(xid[node.id], **attrs)
        for r in sec.rows:
            if r.relations[k] == "T":
                g.add_edge(xid[r.pair[0]], xid[r.pair[1]])
        out.append(g)
    return out


def nx_write_all(graphs: list[nx.Graph]) -> None:
    for g in graphs:
        nx.write_graphml(g, io.BytesIO())


def nx_read_all(path: Path) -> int:
    return sum(1 for _ in nx.readwrite.graphml.GraphMLReader()(path=str(path)))


def lxml_parse_all(paths: list[Path]) -> None:
    for p in paths:
        etree.parse(str(p))


def show(title: str, t: dict[str, list[float]], labels: dict[str, str]) -> None:
    print(f"\n== {title} (CPU time, sides alternating, {len(next(iter(t.values())))} rounds)")
    for name, label in labels.items():
        print(f"  {label:<50} median {statistics.median(t[name]) * 1000:10.1f} ms  min {min(t[name]) * 1000:10.1f} ms")


def bench_large(mb: float, repeat: int, tmp: Path) -> None:
    n_events = 100
    sec = generated_sec(40, n_events)
    size = len(to_graphml_bytes(sec))
    n_events = max(100, int(n_events * mb * 1e6 / size) + 1)
    sec = generated_sec(40, n_events)
    path = tmp / "large.graphml"
    write_graphml(sec, path)
    mbytes = path.stat().st_size / 1e6
    print(f"generated: {len(sec.nodes)} nodes, {len(sec.rows)} rows, {sec.n_events} key events, "
          f"{len(sec.annotations)} annotations -> {mbytes:.1f} MB")
    assert read_graphml(path) == sec, "round trip of the generated file failed"
    t = race({"ours": lambda: read_graphml(path), "lxml": lambda: etree.parse(str(path)),
              "iter": lambda: iterparse_only(path), "nx": lambda: nx_read_all(path)}, repeat)
    graphs = nx_graphs(sec)
    w = race({"ours": lambda: to_graphml_bytes(sec), "file": lambda: write_graphml(sec, tmp / "w.graphml"),
              "nx": lambda: nx_write_all(graphs)}, max(1, repeat - 1))
    show(f"generated file, {mbytes:.1f} MB", t | {f"w_{k}": v for k, v in w.items()}, {
        "ours": "read_graphml (ours -> SEC)", "lxml": "lxml.etree.parse (bare)",
        "iter": "hardened iterparse alone (no extraction)", "nx": "networkx GraphMLReader (all graphs)",
        "w_ours": "to_graphml_bytes (ours, SEC -> bytes)", "w_file": "write_graphml (ours, atomic file + fsync)",
        "w_nx": "networkx.write_graphml (same graphs, to memory)"})
    report(ratio_of(t, "ours", "nx"), "  read: networkx / ours", 3.0, higher_is_better=True)
    report(ratio_of(t, "ours", "iter"), "  read: ours / hardened iterparse alone", 1.5)
    report(ratio_of(t, "ours", "lxml"), "  read: ours / bare lxml.parse", 2.0)
    report(ratio_of(w, "ours", "nx"), "  write: networkx / ours", 3.0, higher_is_better=True)
    t_ours = statistics.median(t["ours"])
    t_w_ours = statistics.median(w["ours"])
    print(f"  throughput: read {mbytes / t_ours:.0f} MB/s, write {mbytes / t_w_ours:.0f} MB/s")


def bench_maniac(root: Path, repeat: int, tmp: Path) -> None:
    recs = sorted(p for p in root.glob("*/*") if p.is_dir())
    xmls = [r / "GraphML.xml" for r in recs if (r / "GraphML.xml").is_file()]
    dats = [r / "SEC.dat" for r in recs if (r / "SEC.dat").is_file()]
    secs = [read_maniac(r) for r in recs]
    sheets = []
    for r, s in zip(recs, secs):
        p = tmp / f"{r.name}.graphml"
        write_graphml(s, p)
        sheets.append(p)
    mb = sum(p.stat().st_size for p in sheets) / 1e6
    legacy_mb = sum(p.stat().st_size for p in xmls + dats) / 1e6
    print(f"\nMANIAC: {len(recs)} recordings, {len(xmls)} GraphML.xml + {len(dats)} SEC.dat ({legacy_mb:.1f} MB); "
          f"as our sheets {mb:.1f} MB")
    legacy = race({"maniac": lambda: [read_maniac(r) for r in recs], "kf": lambda: [read_keyframe_xml(p) for p in xmls],
                   "kf_lxml": lambda: lxml_parse_all(xmls), "dat": lambda: [read_sec_dat(p) for p in dats]}, repeat)
    t = race({"ours": lambda: [read_graphml(p) for p in sheets], "lxml": lambda: lxml_parse_all(sheets),
              "iter": lambda: [iterparse_only(p) for p in sheets], "nx": lambda: [nx_read_all(p) for p in sheets],
              "hparse": lambda: [hardened_parse_only(p) for p in sheets]}, repeat)
    graphs = [nx_graphs(s) for s in secs]
    w = race({"ours": lambda: [to_graphml_bytes(s) for s in secs], "nx": lambda: [nx_write_all(g) for g in graphs]},
             repeat)
    show("MANIAC training set (80 recordings)", legacy | t | {f"w_{k}": v for k, v in w.items()}, {
        "maniac": "read_maniac (folders: xml + dat cross-check)", "kf": "read_keyframe_xml (80 GraphML.xml)",
        "kf_lxml": "lxml.etree.parse (80 GraphML.xml, bare)", "dat": f"read_sec_dat ({len(dats)} SEC.dat)",
        "ours": "read_graphml (80 sheet files, ours)", "lxml": "lxml.etree.parse (80 sheet files, bare)",
        "iter": "hardened iterparse alone (80 sheet files)",
        "hparse": "hardened whole-tree parse alone (as read_graphml does for small files)", "nx": "networkx GraphMLReader (80 sheet files)",
        "w_ours": "to_graphml_bytes (80 recordings)", "w_nx": "networkx.write_graphml (same graphs, to memory)"})
    report(ratio_of(t, "ours", "nx"), "  sheets read: networkx / ours", 3.0, higher_is_better=True)
    report(ratio_of(t, "ours", "iter"), "  sheets read: ours / hardened iterparse alone", 1.5)
    report(ratio_of(t, "ours", "hparse"), "  sheets read: ours / hardened whole-tree parse alone", 1.5)
    report(ratio_of(t, "ours", "lxml"), "  sheets read: ours / bare lxml.parse", 2.0)
    report(ratio_of(w, "ours", "nx"), "  write: networkx / ours", 3.0, higher_is_better=True)
    report(ratio_of(legacy, "kf", "kf_lxml"), "  legacy GraphML.xml: ours / bare lxml.parse")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=float, default=55.0, help="size of the generated file (default 55 MB)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--maniac", type=Path, default=DEFAULT_MANIAC)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        bench_large(args.mb, args.repeat, tmp)
        if args.maniac.is_dir():
            bench_maniac(args.maniac, max(args.repeat, 7), tmp)  # small files: more runs for a stable best
        else:
            print(f"\nMANIAC data not found at {args.maniac}: skipped")
    return 0


if __name__ == "__main__":
    sys.exit(main())
