"""Cleaning of vision-derived SECs (MANIAC) before recognition: hands merged, tracking noise removed.

A vision system splits the manipulating body into several segments (some
labelled Arm), loses segments for a key event, lets segments flicker into
view and re-identifies objects under new ids. These functions turn such a SEC
into the chain a careful annotator would have written, so that the exact
decision, the similarity measure and learning see the manipulation and not
the tracker. :func:`prepare` is the one entry point recognition uses;
:data:`DENOISE_DEFAULTS` are the parameters it applies, recorded in model
files (:mod:`sec_format.recognition.models`) so that classification prepares its
input exactly as the model's observations were prepared.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping, Sequence

from ..core.model import SEC, Annotation, Node, Row

__all__ = ["BODY_LABELS", "DENOISE_DEFAULTS", "merge_hands", "main_hand", "body_as_hand", "prepare", "denoise",
           "is_vision_derived"]


def _merge_letters(rels: Sequence[str]) -> str:
    """Column-wise union of rows of hand segments: T if any touches, N if any is present, else A."""
    out = []
    for col in zip(*rels):
        out.append("T" if "T" in col else "N" if "N" in col else "A")
    return "".join(out)


def merge_hands(sec: SEC) -> SEC:
    """One hand node for every group of hand nodes sharing a label (a hand split into segments).

    Hands without a label, or with distinct labels, stay apart (two real hands).
    The merged node keeps the id of the group member with the most contact.
    """
    groups: dict[str, list[str]] = {}
    for n in sec.nodes:
        if n.role == "hand" and n.label:
            groups.setdefault(n.label.strip().lower(), []).append(n.id)
    groups = {k: v for k, v in groups.items() if len(v) > 1}
    if not groups:
        return sec
    contact = _contact_counts(sec)
    rename: dict[str, str] = {}
    for members in groups.values():
        rep = max(members, key=lambda h: (contact.get(h, 0), -members.index(h)))
        for m in members:
            rename[m] = rep
    ids = sec.node_ids
    reps = set(rename.values())
    rows: list[Row] = []
    done: set[frozenset[str]] = set()
    for r in sec.rows:
        a, b = (rename.get(r.pair[0], r.pair[0]), rename.get(r.pair[1], r.pair[1]))
        if a == b:
            continue  # a row between two segments of the same hand
        key = frozenset((a, b))
        if key in done:
            continue
        done.add(key)
        if r.pair[0] in rename or r.pair[1] in rename:
            ga = [m for m in ids if rename.get(m, m) == a]
            gb = [m for m in ids if rename.get(m, m) == b]
            rels = [sec.row(x, y) for x in ga for y in gb if x != y]
            rows.append(Row((a, b), _merge_letters(rels)))
        else:
            rows.append(r)
    nodes = tuple(n for n in sec.nodes if n.id not in rename or n.id in reps)

    def retarget(a: Annotation) -> Annotation:
        pair = None if a.pair is None else (rename.get(a.pair[0], a.pair[0]), rename.get(a.pair[1], a.pair[1]))
        if pair is not None and pair[0] == pair[1]:
            pair = None
        node = None if a.node is None else rename.get(a.node, a.node)
        return replace(a, node=node if node is not None or pair is not None else a.node, pair=pair)

    anns = tuple(retarget(a) for a in sec.annotations)
    anns = tuple(a for a in anns if a.node is not None or a.pair is not None)
    return sec.replace(nodes=nodes, rows=tuple(rows), annotations=anns)


def _contact_counts(sec: SEC) -> dict[str, int]:
    """Per hand, the number of touching cells in its rows."""
    hands = set(sec.hands)
    out: dict[str, int] = {h: 0 for h in hands}
    for r in sec.rows:
        for h in r.pair:
            if h in hands:
                out[h] += r.relations.count("T")
    return out


def main_hand(sec: SEC) -> str | None:
    """The hand with the most contact (first declared on ties); None without hands."""
    hands = sec.hands
    if not hands:
        return None
    contact = _contact_counts(sec)
    return max(hands, key=lambda h: (contact[h], -hands.index(h)))


#: labels of body segments a vision system reports besides the hand (cleaning merges them into it)
BODY_LABELS = ("hand", "arm")


def body_as_hand(sec: SEC) -> SEC:
    """Segments labelled Hand or Arm become parts of one hand (role hand, label ``Hand``), to be merged.

    Vision systems (MANIAC) split the manipulating body into segments and
    label some only Arm; the arm moves with the hand and touches what it holds.
    """
    nodes = tuple(Node(n.id, "hand", "Hand") if (n.label or "").strip().lower() in BODY_LABELS else n
                  for n in sec.nodes)
    if nodes == sec.nodes:
        return sec
    return sec.replace(nodes=nodes)


def prepare(sec: SEC, clean: bool = False, **params: Any) -> SEC:
    """The SEC as the classifier sees it: hand segments merged; with ``clean``, body segments
    merged into the hand and tracking noise removed (:func:`body_as_hand`, :func:`denoise` with
    ``params``, by default :data:`DENOISE_DEFAULTS`)."""
    if clean:
        return denoise(merge_hands(body_as_hand(sec)), **{**DENOISE_DEFAULTS, **params})
    return merge_hands(sec)


def is_vision_derived(sec: SEC) -> bool:
    """Whether ``sec`` comes from a vision system (``meta["source"]["vision"]``, set by the MANIAC reader).

    Recognition cleans such SECs by default (:func:`prepare` with ``clean``).
    """
    meta = sec.meta or {}
    src = meta.get("source") if isinstance(meta, Mapping) else None
    if isinstance(src, Mapping) and src.get("vision") is True:
        return True
    return isinstance(meta, Mapping) and isinstance(meta.get("maniac"), Mapping)


def _runs_of(s: str, ch: str) -> list[tuple[int, int]]:
    """Maximal runs [a, b) of the character ``ch`` in ``s``."""
    out: list[tuple[int, int]] = []
    k, n = 0, len(s)
    while k < n:
        if s[k] == ch:
            a = k
            while k < n and s[k] == ch:
                k += 1
            out.append((a, k))
        else:
            k += 1
    return out


def _changes_near(near: set[str], rows: Sequence[Row], presence: Mapping[str, str], sec: SEC) -> bool:
    """Whether the hand's neighbourhood shows a change of its own: one of its objects appears or
    disappears, or a row between two of its objects (not the hand, not the background) changes."""
    skip = set(sec.hands) | {x.id for x in sec.nodes if x.role == "background"}
    inner = near - skip
    if any(presence[x][0] != presence[x][-1] for x in inner):
        return True
    return any(r.changes and set(r.pair) <= inner for r in rows)


#: the parameters :func:`prepare` gives :func:`denoise` (recorded in model files)
DENOISE_DEFAULTS: dict[str, Any] = {"gap": 1, "min_run": 3, "flicker": 1, "focus": True, "appearing": None}


def denoise(sec: SEC, *, gap: int = 1, min_run: int = 3, flicker: int = 1, focus: bool = True,
            appearing: bool | None = None) -> SEC:
    """A vision-derived SEC (MANIAC) cleaned of tracking noise, for recognition.

    1. a node lost for at most ``gap`` key events between two sightings is
       taken as present (its rows keep the relation they had before);
    2. a node never present for ``min_run`` key events in a row (a segment
       that appears and vanishes) is dropped, unless it is there for two at
       the start or the end (a piece that stays, a node about to be hidden);
    3. a hand out of view touches nothing: its rows are N there, not A;
    4. contact flicker: a run of at most ``flicker`` N between two T becomes T;
    5. with ``focus``, only the main hand's neighbourhood is kept: the hand, what
       it touches, and what touches that (in rows that change): SPEC section 2,
       a primitive acts on the touched object and at most one other object it is
       combined with. Nodes that appear or disappear for good outside it are
       kept (``appearing=None``) only when the neighbourhood shows no change of
       its own (none of its objects appears or disappears, no row between them
       changes): then such a node is the only evidence of what the hand did (a
       piece broken off apart from the hand, a node uncovered). Otherwise they
       are tracking noise (a segment re-identified under a new id, a tool
       fragment, an object entering the view) and dropped. ``appearing=True``
       keeps them always, ``False`` never.

    Returns ``sec`` unchanged when nothing informative would be left.
    """
    n = sec.n_events
    hands = set(sec.hands)
    pres = sec.presence()
    fixed: dict[str, str] = {}
    for x, p in pres.items():
        q = list(p)
        for s_, e_ in _runs_of(p, "0"):
            if s_ > 0 and e_ < n and e_ - s_ <= gap:
                q[s_:e_] = "1" * (e_ - s_)
        fixed[x] = "1" * n if x in hands else "".join(q)

    def lasting(p: str) -> bool:
        """Present ``min_run`` key events in a row, or two at the start or end (a piece that stays)."""
        return any(b - a >= min_run or (b - a >= 2 and (a == 0 or b == n)) for a, b in _runs_of(p, "1"))

    drop = {x for x, p in fixed.items() if x not in hands and not lasting(p)}
    rows: list[Row] = []
    for r in sec.rows:
        a, b = r.pair
        if a in drop or b in drop:
            continue
        rel = list(r.relations)
        is_hand = a in hands or b in hands
        for k in range(n):
            if fixed[a][k] == "1" and fixed[b][k] == "1":
                if rel[k] == "A":
                    rel[k] = "N" if is_hand or k == 0 or rel[k - 1] == "A" else rel[k - 1]
            else:
                rel[k] = "A"
        if flicker:
            text = "".join(rel)
            for s_, e_ in _runs_of(text, "N"):
                if s_ > 0 and e_ < n and e_ - s_ <= flicker and text[s_ - 1] == "T" and text[e_] == "T":
                    rel[s_:e_] = "T" * (e_ - s_)
        rows.append(Row(r.pair, "".join(rel), r.confidence))
    keep = [x.id for x in sec.nodes if x.id not in drop]
    if focus:
        out_rows = rows
        h = main_hand(sec)
        if h is not None and h in keep:
            touched = {x for r in out_rows if h in r.pair and "T" in r.relations for x in r.pair}
            hop = {x for r in out_rows if set(r.pair) & touched and "T" in r.relations and r.changes
                   for x in r.pair}
            near = touched | hop | {h}
            stays = {x for x in keep if x not in hands and x not in near and fixed[x][0] != fixed[x][-1]}
            if stays and not (appearing or (appearing is None and not _changes_near(near, rows, fixed, sec))):
                stays = set()
            wanted = near | stays
            keep = [x for x in keep if x in wanted]
    kept = set(keep)
    rows = [r for r in rows if set(r.pair) <= kept]
    if not any(r.changes for r in rows):
        return sec
    nodes = tuple(x for x in sec.nodes if x.id in kept)
    anns = tuple(a for a in sec.annotations
                 if (a.node is None or a.node in kept) and (a.pair is None or set(a.pair) <= kept))
    return sec.replace(nodes=nodes, rows=tuple(rows), annotations=anns)
