"""The MANIAC data set's legacy files: ``SEC.dat`` and the key-frame ``GraphML.xml`` (SPEC 8.3).

A recording folder holds a ``GraphML.xml`` (always) and often a ``SEC.dat``.
How they relate, checked on all 80 training recordings (``docs/maniac.md``):

* ``GraphML.xml`` has one ``<KeyFrame ID=frame>`` per key event. Each lists the
  segments present then (``<Node id pos_X pos_Y pos_Z type>``) and one
  ``<Edge relation="Touching|NoConnection">`` for *every* pair of present
  segments. ``<ReplaceObject>`` maps segment ids to object names (``Hand``,
  ``Bowl``, ``null`` = unnamed); it may name segments that never appear.
* ``SEC.dat`` is the same chain as a matrix: one line per pair of segments
  that appear in some key frame, ``segA segB r1..rK`` with 0 = N, 1 = T,
  9 = A, each line ending in a tab. Segments are ordered by first
  appearance in the key frames, pairs likewise, so SEC.dat's row order is the
  key frames' pair order. Its columns are the key frames: in 45 of the 46
  recordings with both files the column count and every cell agree; in
  ``Cutting_07`` SEC.dat has two extra leading columns (events before the
  first stored key frame) and the remaining 33 agree cell for cell.
* Positions come in two units: 52 recordings give 3-D points (camera frame,
  presumably metres), 28 give 2-D image pixels (integers, ``pos_Z`` = 0).
  Which one is recorded in ``meta["maniac"]["position_units"]`` and in each
  pose annotation's ``extra``.

A folder reads from ``GraphML.xml`` (it has frames, labels and positions) and
is cross-checked against ``SEC.dat``; ``source="dat"`` takes the relations
from ``SEC.dat`` instead, with key-frame metadata aligned to its columns.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from ..core.errors import Location, ReadError
from ..core.limits import check_expansion, check_size, max_bytes
from ..core.model import SEC, Annotation, Event, Node, Pose, Row
from ..core.relations import parse_relations
from . import xmlsafe

__all__ = [
    "read_maniac", "read_sec_dat", "read_keyframe_xml", "read_maniac_dataset", "compare_legacy",
    "LegacyComparison", "class_label", "SEC_DAT", "KEYFRAME_XML",
]

SEC_DAT = "SEC.dat"
KEYFRAME_XML = "GraphML.xml"
_RELATIONS = {"Touching": "T", "NoConnection": "N"}
#: ``meta["source"]`` of every SEC read here: derived by a vision system, so recognition cleans it by default
#: (``sec_format.recognition.cleaning.is_vision_derived``)
VISION: dict[str, Any] = {"vision": True, "system": "MANIAC"}


# ---------------------------------------------------------------------- SEC.dat
def read_sec_dat(path: str | os.PathLike[str], **_options: Any) -> SEC:
    """A SEC from a ``SEC.dat`` matrix (node ids are the segment numbers; no roles, labels or frames)."""
    file = os.fspath(path)
    limit = max_bytes()
    try:
        with open(file, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ReadError(f"cannot read: {exc.strerror or exc}", Location(file=file), "io") from None
    check_size(len(data), file, limit)
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError as exc:
        bad_line = data.count(b"\n", 0, exc.start) + 1
        raise ReadError("not a SEC.dat: non-ASCII bytes", Location(file=file, line=bad_line), "maniac-dat") from None
    order: list[str] = []
    seen_nodes: set[str] = set()
    rows: list[Row] = []
    pairs: dict[frozenset[str], int] = {}
    width = None
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        fields = [f.strip() for f in line.split("\t")] if "\t" in line else line.split()
        if "" in fields:
            raise ReadError(f"empty field {fields.index('') + 1} (two tabs in a row)", Location(file=file, line=n),
                            "maniac-dat")
        if len(fields) < 3:
            raise ReadError(f"expected 'segA segB r1 ... rK', got {len(fields)} field(s)", Location(file=file, line=n),
                            "maniac-dat")
        a, b, codes = fields[0], fields[1], fields[2:]
        if a == b:
            raise ReadError(f"segment {a} is paired with itself", Location(file=file, line=n), "maniac-dat")
        try:
            rel = parse_relations(codes, "maniac")
        except ValueError as exc:
            raise ReadError(f"{exc} (SEC.dat codes are 0 = N, 1 = T, 9 = A)", Location(file=file, line=n),
                            "maniac-dat") from None
        if width is None:
            width = len(rel)
        elif len(rel) != width:
            raise ReadError(f"row {a}-{b} has {len(rel)} key events, the first row has {width}",
                            Location(file=file, line=n), "maniac-dat")
        key = frozenset((a, b))
        if key in pairs:
            raise ReadError(f"pair {a}-{b} is listed twice (lines {pairs[key]} and {n})",
                            Location(file=file, line=n), "duplicate-pair")
        pairs[key] = n
        for s in (a, b):
            if s not in seen_nodes:
                seen_nodes.add(s)
                order.append(s)
        rows.append(Row((a, b), rel))
    if not rows:
        raise ReadError("SEC.dat holds no rows", Location(file=file), "maniac-dat")
    return SEC([Node(s) for s in order], rows, meta={"maniac": {"source": SEC_DAT}, "source": dict(VISION)})


# ------------------------------------------------------------------- GraphML.xml
@dataclass
class _KeyFrames:
    """The key-frame file as read: objects, frames, presence, touching pairs, positions."""

    objects: dict[str, str | None]
    frames: list[int]
    present: list[list[str]]
    touching: list[set[frozenset[str]]]
    positions: list[dict[str, tuple[float, float, float]]]
    types: list[dict[str, str]]
    order: list[str]
    #: object ids the ReplaceObject map lists more than once, with every label given
    duplicates: dict[str, list[str | None]] = field(default_factory=dict)


def _parse_keyframes(path: str | os.PathLike[str] | bytes, name: str | None = None) -> _KeyFrames:
    file = name or (os.fspath(path) if not isinstance(path, bytes) else None)
    root = xmlsafe.parse(path, file).getroot()

    def fail(msg: str, el: Any, code: str = "maniac-xml") -> ReadError:
        return ReadError(msg, Location(file=file, line=getattr(el, "sourceline", None)), code)

    if root.tag != "GraphML":
        raise fail(f"not a MANIAC key-frame file: the root element is <{root.tag}>, not <GraphML>", root,
                   "not-maniac")
    objects: dict[str, str | None] = {}
    kf = _KeyFrames(objects, [], [], [], [], [], [])
    seen: set[str] = set()
    for child in root:
        if not isinstance(child.tag, str):
            continue  # comments, processing instructions
        if child.tag == "ReplaceObject":
            for obj in child:
                if obj.tag != "Object":
                    continue
                oid = obj.get("id")
                if oid is None:
                    raise fail("<Object> without an id", obj)
                label = obj.get("obj")
                label = None if label in (None, "", "null") else label
                if oid in objects:  # real data does this (Chopping_08: 22 = Hand and Arm): keep the first
                    kf.duplicates.setdefault(oid, [objects[oid]]).append(label)
                    continue
                objects[oid] = label
        elif child.tag == "KeyFrame":
            fid = child.get("ID")
            try:
                frame = int(fid)  # type: ignore[arg-type]
            except (TypeError, ValueError):
                raise fail(f"<KeyFrame ID={fid!r}>: the ID must be a frame number", child) from None
            present: list[str] = []
            pos: dict[str, tuple[float, float, float]] = {}
            types: dict[str, str] = {}
            touch: set[frozenset[str]] = set()
            edges = []
            for el in child:
                if el.tag == "Node":
                    nid = el.get("id")
                    if nid is None:
                        raise fail("<Node> without an id", el)
                    if nid in pos:
                        raise fail(f"segment {nid} appears twice in key frame {frame}", el, "duplicate-id")
                    try:
                        xyz = tuple(float(el.get(a, "nan")) for a in ("pos_X", "pos_Y", "pos_Z"))
                    except ValueError:
                        raise fail(f"segment {nid}: pos_X/pos_Y/pos_Z must be numbers", el, "bad-value") from None
                    if any(v != v or v in (float("inf"), float("-inf")) for v in xyz):
                        raise fail(f"segment {nid}: pos_X, pos_Y and pos_Z must all be finite numbers", el,
                                   "bad-value")
                    pos[nid] = xyz  # type: ignore[assignment]
                    types[nid] = el.get("type", "")
                    present.append(nid)
                    if nid not in seen:
                        seen.add(nid)
                        kf.order.append(nid)
                elif el.tag == "Edge":
                    edges.append(el)
            for el in edges:
                s, t, rel = el.get("source"), el.get("target"), el.get("relation")
                for end in (s, t):
                    if end not in pos:
                        raise fail(f"edge {s}-{t} in key frame {frame} names segment {end}, which is not a <Node> "
                                   "of that key frame (dangling edge end)", el, "dangling-edge")
                if rel not in _RELATIONS:
                    raise fail(f"edge {s}-{t}: relation {rel!r} is not Touching or NoConnection", el, "bad-value")
                if s == t:
                    raise fail(f"edge {s}-{t} pairs a segment with itself", el, "maniac-xml")
                if _RELATIONS[rel] == "T":
                    touch.add(frozenset((s, t)))  # type: ignore[arg-type]
            kf.frames.append(frame)
            kf.present.append(present)
            kf.positions.append(pos)
            kf.types.append(types)
            kf.touching.append(touch)
    if not kf.frames:
        raise fail("the file holds no <KeyFrame>: no key events", root, "maniac-xml")
    return kf


def _units(kf: _KeyFrames) -> str:
    """``px`` for 2-D image positions (integers, z = 0), else ``m`` (3-D camera frame)."""
    pts = [p for frame in kf.positions for p in frame.values()]
    if pts and all(z == 0 and x == int(x) and y == int(y) for x, y, z in pts) and \
            any(abs(x) > 2 or abs(y) > 2 for x, y, _ in pts):
        return "px"
    return "m"


def _node_list(kf: _KeyFrames) -> list[Node]:
    out = []
    for nid in kf.order:
        label = kf.objects.get(nid)
        labels = [label] + kf.duplicates.get(nid, [])
        hand = any(x is not None and x.lower() == "hand" for x in labels)
        out.append(Node(nid, "hand" if hand else "tool" if _is_tool(label) else "object", label))
    return out


def _is_tool(label: str | None) -> bool:
    """Whether ``label`` names a primary tool of the ontology (its label or an alternative label: Knife,
    Chopper, Spoon ...); without the ontology nothing is a tool."""
    if not label:
        return False
    try:
        from ..ontology.access import tool_names

        return label.strip().lower() in tool_names()
    except (ImportError, OSError, ValueError, KeyError):
        return False


def read_keyframe_xml(path: str | os.PathLike[str], *, poses: bool = True, **_options: Any) -> SEC:
    """A SEC from a MANIAC ``GraphML.xml``: a row per pair of segments, frames as event metadata, poses."""
    kf = _parse_keyframes(path)
    nodes = _node_list(kf)
    ids = [n.id for n in nodes]
    rows = []
    K = len(kf.frames)
    # a row per pair of segments (as SEC.dat lists them): bounded before any row is built
    check_expansion(len(ids) * (len(ids) - 1) // 2, K, os.fspath(path), f"{len(ids)} segments")
    present_sets = [set(p) for p in kf.present]
    for i, a in enumerate(ids):
        for b in ids[i + 1:]:
            key = frozenset((a, b))
            rel = "".join(("T" if key in kf.touching[k] else "N") if a in present_sets[k] and b in present_sets[k]
                          else "A" for k in range(K))
            rows.append(Row((a, b), rel))
    if not rows:
        raise ReadError("fewer than two segments appear in the key frames: no relation to read",
                        Location(file=os.fspath(path)), "maniac-xml")
    units = _units(kf)
    anns = _pose_annotations(kf, units, range(K)) if poses else []
    unseen = [o for o in kf.objects if o not in set(ids)]
    meta: dict[str, Any] = {"source": KEYFRAME_XML, "position_units": units}
    if unseen:
        meta["unseen_objects"] = {o: kf.objects[o] for o in unseen}
    if kf.duplicates:
        meta["duplicate_objects"] = {o: v for o, v in kf.duplicates.items()}
    events = [Event(frame=f) for f in kf.frames]
    return SEC(nodes, rows, events, anns, meta={"maniac": meta, "source": dict(VISION)})


def _pose_annotations(kf: _KeyFrames, units: str, columns: Any, offset: int = 0) -> list[Annotation]:
    anns = []
    for k in columns:
        for nid in kf.present[k]:
            extra: dict[str, Any] = {"position_units": units}
            if kf.types[k].get(nid) not in ("Unknown", ""):
                extra["segment_type"] = kf.types[k][nid]
            anns.append(Annotation(k + offset, nid, pose=Pose(kf.positions[k][nid]), extra=extra))
    return anns


# ------------------------------------------------------------------- both files
@dataclass(frozen=True)
class LegacyComparison:
    """How a recording's SEC.dat relates to its GraphML.xml."""

    dat_columns: int
    keyframe_columns: int
    #: SEC.dat column of key frame 0 (2 means SEC.dat has two leading columns without a key frame)
    offset: int
    #: cells that differ over the aligned columns and the pairs both files list
    disagreements: int
    same_segments: bool
    same_pairs: bool
    same_row_order: bool

    @property
    def agree(self) -> bool:
        return self.disagreements == 0 and self.same_segments and self.same_pairs and \
            self.dat_columns == self.keyframe_columns

    def to_dict(self) -> dict[str, Any]:
        return {"dat_columns": self.dat_columns, "keyframe_columns": self.keyframe_columns, "offset": self.offset,
                "disagreements": self.disagreements, "same_segments": self.same_segments,
                "same_pairs": self.same_pairs, "same_row_order": self.same_row_order}


def compare_legacy(dat: SEC, keyframes: SEC) -> LegacyComparison:
    """Align the key frames with SEC.dat's columns (the shift with fewest differing cells) and count differences."""
    common = [r.pair for r in dat.rows if keyframes.has_row(*r.pair)]
    d_rows = {frozenset(p): dat.row(*p) for p in common}
    k_rows = {frozenset(p): keyframes.row(*p) for p in common}
    D, K = dat.n_events, keyframes.n_events
    best: tuple[int, int, int] | None = None
    for off in range(min(0, D - K), max(0, D - K) + 1):
        diff = 0
        for key, dr in d_rows.items():
            kr = k_rows[key]
            diff += sum(1 for k in range(K) if 0 <= k + off < D and dr[k + off] != kr[k])
        cand = (diff, abs(off), off)
        if best is None or cand < best:
            best = cand
    assert best is not None
    d_pairs = [frozenset(r.pair) for r in dat.rows]
    k_pairs = [frozenset(r.pair) for r in keyframes.rows]
    return LegacyComparison(D, K, best[2], best[0], set(dat.node_ids) == set(keyframes.node_ids),
                            set(d_pairs) == set(k_pairs), d_pairs == [p for p in k_pairs if p in set(d_pairs)])


def class_label(folder: Path) -> str | None:
    """``put_on_top`` for a recording under ``PUT_ON_TOP_SECs/``; None outside a MANIAC class folder."""
    name = folder.name
    if name.upper().endswith("_SECS"):
        return name[:-5].lower()
    return None


def read_maniac(path: str | os.PathLike[str], *, source: Literal["auto", "xml", "dat"] = "auto",
                poses: bool = True, **_options: Any) -> SEC:
    """A MANIAC recording: a folder (``GraphML.xml`` and/or ``SEC.dat``) or either file on its own.

    A folder is read from ``GraphML.xml`` and cross-checked against
    ``SEC.dat`` (result in ``meta["maniac"]["sec_dat"]``); ``source="dat"``
    takes the relations from ``SEC.dat`` and aligns the key frames' frames
    and poses to its columns. The SEC's id is the recording's folder name,
    its label the class (``chopping`` ...) when under ``CLASS_SECs/``.
    """
    p = Path(path)
    if not p.exists():
        raise ReadError("no such file or folder", Location(file=str(p)), "io")
    if p.is_dir():
        folder = p
        xml, dat = p / KEYFRAME_XML, p / SEC_DAT
        has_xml, has_dat = xml.is_file(), dat.is_file()
        if not has_xml and not has_dat:
            raise ReadError(f"folder holds neither {KEYFRAME_XML} nor {SEC_DAT}", Location(file=str(p)),
                            "maniac-missing")
    else:  # one file on its own: read just that file
        folder = p.parent
        is_dat = p.name.lower().endswith(".dat")
        xml, dat = p, p
        has_xml, has_dat = not is_dat, is_dat
        source = "dat" if is_dat else "xml"
    if source == "dat" and not has_dat:
        raise ReadError(f"source='dat' but there is no {SEC_DAT}", Location(file=str(p)), "maniac-missing")
    if source == "xml" and not has_xml:
        raise ReadError(f"source='xml' but there is no {KEYFRAME_XML}", Location(file=str(p)), "maniac-missing")
    use_dat = source == "dat" or (source == "auto" and not has_xml)
    kf_sec = read_keyframe_xml(xml, poses=poses) if has_xml else None
    dat_sec = read_sec_dat(dat) if has_dat else None
    meta: dict[str, Any]
    if use_dat:
        assert dat_sec is not None
        sec = dat_sec
        meta = {"source": SEC_DAT}
        if kf_sec is not None:
            cmp = compare_legacy(dat_sec, kf_sec)
            sec = _dat_with_keyframes(dat_sec, kf_sec, cmp.offset, poses)
            meta.update({k: v for k, v in kf_sec.meta["maniac"].items() if k != "source"})
            meta["keyframes"] = cmp.to_dict()
    else:
        assert kf_sec is not None
        sec = kf_sec
        meta = dict(kf_sec.meta["maniac"])
        if dat_sec is not None:
            meta["sec_dat"] = compare_legacy(dat_sec, kf_sec).to_dict()
    label = class_label(folder.parent)
    if p.is_dir() or label:
        meta["recording"] = folder.name
        return sec.replace(id=folder.name, label=label, meta={"maniac": meta, "source": dict(VISION)})
    return sec.replace(meta={"maniac": meta, "source": dict(VISION)})


def _dat_with_keyframes(dat: SEC, kf: SEC, offset: int, poses: bool) -> SEC:
    """SEC.dat's relations with the key frames' labels, roles, frames and poses moved to the aligned columns."""
    labels = {n.id: n for n in kf.nodes}
    nodes = [labels.get(n.id, n) for n in dat.nodes]
    events = list(dat.events)
    for k, ev in enumerate(kf.events):
        if 0 <= k + offset < len(events):
            events[k + offset] = ev
    anns = []
    if poses:
        ids = set(dat.node_ids)
        for a in kf.annotations:
            if 0 <= a.event + offset < len(events) and a.node in ids:
                anns.append(Annotation(a.event + offset, a.node, a.pair, a.pose, a.trajectory, a.hand_shape, a.extra))
    return dat.replace(nodes=nodes, events=events, annotations=anns)


def read_maniac_dataset(root: str | os.PathLike[str], *, poses: bool = True,
                        source: Literal["auto", "xml", "dat"] = "auto") -> list[tuple[str, Path, SEC]]:
    """Every recording under ``root`` (``CLASS_SECs/Name_NN/``) as ``(class label, folder, SEC)``, sorted."""
    base = Path(root)
    if not base.is_dir():
        raise ReadError("not a folder", Location(file=str(base)), "io")
    out: list[tuple[str, Path, SEC]] = []
    for cls in sorted(c for c in base.iterdir() if c.is_dir()):
        label = class_label(cls) or cls.name.lower()
        for rec in sorted(r for r in cls.iterdir() if r.is_dir()):
            if (rec / KEYFRAME_XML).is_file() or (rec / SEC_DAT).is_file():
                out.append((label, rec, read_maniac(rec, poses=poses, source=source)))
    if not out:
        raise ReadError("no MANIAC recordings (CLASS_SECs/Name_NN/ with GraphML.xml or SEC.dat) under this folder",
                        Location(file=str(base)), "maniac-missing")
    return out
