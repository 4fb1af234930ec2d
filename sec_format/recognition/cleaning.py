"""Cleaning of vision-derived SECs (MANIAC) before recognition: hands merged, tracking noise removed.

A vision system splits the manipulating body into several segments (some
labelled Arm), loses segments for a key event, lets segments flicker into
view and re-identifies objects under new ids. These functions turn such a SEC
into the chain a careful annotator would have written, so that the exact
decision, the similarity measure and learning see the manipulation and not
the tracker: identity-level errors too (which entity is which: :func:`merge_segments`,
:func:`hand_by_behaviour`, a loss tolerated up to a duration, two hands kept apart with
``two_hands``; docs/recognition.md, "Identity-level cleaning"). :func:`prepare` is the one entry point recognition uses;
:data:`DENOISE_DEFAULTS` are the parameters it applies, recorded in model
files (:mod:`sec_format.recognition.models`) so that classification prepares its
input exactly as the model's observations were prepared.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any, Mapping, Sequence

from ..core.model import SEC, Annotation, Node, Row

__all__ = ["BODY_LABELS", "DENOISE_DEFAULTS", "LEARNING_DENOISE", "merge_hands", "main_hand", "body_as_hand", "prepare", "denoise",
           "is_vision_derived", "hand_by_behaviour", "merge_segments"]


def _merge_letters(rels: Sequence[str]) -> str:
    """Column-wise union of rows of hand segments: T if any touches, N if any is present, else A."""
    out = []
    for col in zip(*rels):
        out.append("T" if "T" in col else "N" if "N" in col else "A")
    return "".join(out)


def merge_hands(sec: SEC, apart: bool = False) -> SEC:
    """One hand node for every group of hand nodes sharing a label (a hand split into segments).

    Hands without a label, or with distinct labels, stay apart (two real hands). With ``apart``, two
    segments of one label that are seen at the same key event without touching each other are two
    hands and stay apart too (a body is one connected whole: segments of one hand or of hand and arm
    touch wherever both are seen; one hand re-identified under a new id is never seen twice at once).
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
    if apart:
        groups = {f"{k}/{i}": g for k, v in groups.items() for i, g in enumerate(_bodies(sec, v, contact))}
    rename: dict[str, str] = {}
    for members in groups.values():
        rep = max(members, key=lambda h: (contact.get(h, 0), -members.index(h)))
        for m in members:
            rename[m] = rep
    return _merge_nodes(sec, rename)


def _bodies(sec: SEC, members: Sequence[str], contact: Mapping[str, int]) -> list[list[str]]:
    """Hand segments grouped into bodies: a segment joins the first group (of those with the most contact
    first) none of whose members it is seen apart from (present at one key event and not touching)."""
    pres = sec.presence()

    def apart(x: str, y: str) -> bool:
        rel = sec.row(x, y)
        return any(pres[x][k] == "1" and pres[y][k] == "1" and rel[k] != "T" for k in range(sec.n_events))

    out: list[list[str]] = []
    for x in sorted(members, key=lambda h: (-contact.get(h, 0), members.index(h))):
        home = next((g for g in out if not any(apart(x, y) for y in g)), None)
        if home is None:
            out.append([x])
        else:
            home.append(x)
    return out


def _merge_nodes(sec: SEC, rename: Mapping[str, str]) -> SEC:
    """``sec`` with every node of ``rename`` merged into the node it maps to (its group's representative).

    A merged row is the column-wise union of the members' rows (T if any touches, N if any is present,
    else A); rows inside a group go; annotations move to the representative (positions then average,
    :func:`sec_format.recognition.motion.positions`).
    """
    rename = {m: r for m, r in rename.items() if m != r}
    if not rename:
        return sec
    ids = sec.node_ids
    reps = set(rename.values())
    rows: list[Row] = []
    done: set[frozenset[str]] = set()
    for r in sec.rows:
        a, b = (rename.get(r.pair[0], r.pair[0]), rename.get(r.pair[1], r.pair[1]))
        if a == b:
            continue  # a row between two segments of the same entity
        key = frozenset((a, b))
        if key in done:
            continue
        done.add(key)
        if r.pair[0] in rename or r.pair[1] in rename or a in reps or b in reps:
            ga = [m for m in ids if rename.get(m, m) == a]
            gb = [m for m in ids if rename.get(m, m) == b]
            rels = [sec.row(x, y) for x in ga for y in gb if x != y]
            rows.append(Row((a, b), _merge_letters(rels)))
        else:
            rows.append(r)
    nodes = tuple(n for n in sec.nodes if n.id not in rename)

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
    """The hand that manipulates: of several, the one that makes and breaks the most contacts (a
    primitive is a touch and its release, SPEC section 2; a hand that only holds an object in place
    throughout steadies it), then the one with the most contact, then the first declared; None without
    hands."""
    hands = sec.hands
    if not hands:
        return None
    contact = _contact_counts(sec)
    if len(hands) == 1:
        return hands[0]
    made = _episodes(sec, set(hands))
    return max(hands, key=lambda h: (made[h], contact[h], -hands.index(h)))


def _episodes(sec: SEC, nodes: set[str]) -> dict[str, int]:
    """Per node of ``nodes``, the contacts it makes and breaks again: runs of T in its rows with N before
    and after."""
    out = {x: 0 for x in nodes}
    for r in sec.rows:
        rel = r.relations
        made = sum(1 for a, b in _runs_of(rel, "T") if a > 0 and b < len(rel) and rel[a - 1] == "N" and rel[b] == "N")
        for x in r.pair:
            if x in out:
                out[x] += made
    return out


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


def hand_by_behaviour(sec: SEC) -> SEC:
    """When no node has the role hand, the node that acts as one becomes the hand (role ``hand``).

    A manipulation primitive is the hand touching an object and releasing it, free before and after
    (SPEC section 2; Aksoy et al. 2011, "Learning the semantics of object-action relations by
    observation", IJRR 30(10): the manipulator makes and breaks the contacts the event chain records).
    So the hand is found by what it does, with no label: the node (not background) with the most
    contacts it makes and breaks again (runs of T with N before and after), ties to the one free at the
    first and the last key event (an object rests on a support, the hand is free), then to the one
    present at more key events (the hand stays in the scene), then the first declared. When no node
    makes and breaks a contact there is no hand to find: ``sec`` is returned unchanged.
    """
    if sec.hands:
        return sec
    cand = {n.id for n in sec.nodes if n.role != "background"}
    episodes = _episodes(sec, cand)
    bound = {x for r in sec.rows if r.relations[:1] == "T" or r.relations[-1:] == "T" for x in r.pair}
    able = [x for x in cand if episodes[x] > 0]
    if not able:
        return sec
    pres = sec.presence()
    order = {n.id: i for i, n in enumerate(sec.nodes)}
    hand = max(able, key=lambda x: (episodes[x], x not in bound, pres[x].count("1"), -order[x]))
    return sec.replace(nodes=tuple(Node(n.id, "hand", n.label) if n.id == hand else n for n in sec.nodes))


def _moves_together(pos: Sequence[Mapping[str, tuple[float, float, float]]], a: str, b: str) -> bool | None:
    """Whether ``a`` and ``b`` move together (common fate): their distance never changes by more than
    :data:`~sec_format.recognition.motion.CHANGE` between key events at which both have a position while
    their midpoint moves (the enriched relation ``T``) at least once; None when they never have positions
    at two consecutive key events."""
    from .motion import pair_steps

    steps = [c for c in pair_steps(pos, a, b) if c != "-"]
    if not steps:
        return None
    return "T" in steps and not any(c in "GM" for c in steps)


def merge_segments(sec: SEC, min_run: int = 3, same_label: bool = True) -> SEC:
    """Segments of one object (a tracker's binding error) merged into one node.

    Two objects (not hands, not background; labels equal or missing, so the recogniser's distinction
    stands) that touch at every key event at which both are seen are one when

    * they move together where positions exist (common fate, Wertheimer 1923: parts of one rigid object
      keep their distance while it moves; Ziaeetabar et al. 2017's *moving together*, its 10 % threshold):
      at least once, and never getting close or moving apart; or
    * with ``same_label``, both carry the same label (the recogniser's own identity: two instances of one
      class never seen apart are one object split by the segmentation or re-identified under a new id); or
    * one, seen for ``min_run`` key events in a row, is seen only within the other's presence span and
      is lost while the other is still seen (a fragment split off and lost again: object permanence,
      Baillargeon 1987; the binding problem, paper section II-A), and it is such a fragment of one
      object only. A segment that appears and stays on an object is left to the decision (a drawn
      line, the ontology's Draw, or a piece: :func:`sec_format.recognition.classification.decide`).

    Objects resting on a support or a substance in its container touch throughout too, but without a
    shared label they are not merged unless carried together. A group never joins two labels; its
    representative is the member seen at the most key events (taking a member's label and role when it
    has none).
    """
    from .motion import positions

    hands = set(sec.hands)
    objects = [n for n in sec.nodes if n.id not in hands and n.role != "background"]
    if len(objects) < 2:
        return sec
    pres = sec.presence()
    pos = positions(sec)[0] if sec.annotations else []
    label = {n.id: (n.label or "").strip().lower() for n in objects}
    ids = {n.id for n in objects}
    parent = {x: x for x in ids}

    def root(x: str) -> str:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    kind = {x: label[x] for x in ids}  # a group's label: one object is not two labelled kinds
    hosts: dict[str, set[str]] = {}
    for r in sec.rows:
        a, b = r.pair
        if a not in ids or b not in ids or a == b or "T" not in r.relations:
            continue
        if label[a] and label[b] and label[a] != label[b]:
            continue
        both = [k for k in range(sec.n_events) if pres[a][k] == "1" and pres[b][k] == "1"]
        if not both or any(r.relations[k] != "T" for k in both):
            continue
        together = len(both) >= 2 and bool(pos) and _moves_together(pos, a, b) is True
        # the recogniser names both the same and they are never seen apart: one object in two segments
        named = same_label and bool(label[a]) and label[a] == label[b]
        if together or named:
            ra, rb = root(a), root(b)
            if ra != rb and not (kind[ra] and kind[rb] and kind[ra] != kind[rb]):
                parent[ra] = rb
                kind[rb] = kind[rb] or kind[ra]
            continue
        # a fragment seen for a while and lost while the object it belongs to is still seen (one that
        # appears and stays is a product, a piece or a drawn line: the decision reads it); a segment seen
        # for less than ``min_run`` key events is noise, dropped by :func:`denoise`, not part of anything
        spans = {x: (pres[x].find("1"), pres[x].rfind("1")) for x in (a, b)}
        for x, y in ((a, b), (b, a)):
            if spans[x][0] >= spans[y][0] and spans[x][1] < spans[y][1] and "1" * min_run in pres[x]:
                hosts.setdefault(x, set()).add(y)
    for x, ys in hosts.items():
        # only a fragment of one object: one touching two such objects throughout may join them
        tops = {root(y) for y in ys}
        rx = root(x)
        if len(tops) == 1 and rx not in tops:
            (ry,) = tops
            if not (kind[rx] and kind[ry] and kind[rx] != kind[ry]):
                parent[rx] = ry
                kind[ry] = kind[ry] or kind[rx]
    groups: dict[str, list[str]] = {}
    for n in objects:
        groups.setdefault(root(n.id), []).append(n.id)
    rename: dict[str, str] = {}
    inherit: dict[str, Node] = {}  # an unlabelled representative takes its group's label (and role)
    for members in groups.values():
        if len(members) < 2:
            continue
        rep = max(members, key=lambda x: (pres[x].count("1"), -members.index(x)))
        source = next((sec.node(x) for x in [rep, *members] if sec.node(x).label), sec.node(rep))
        inherit[rep] = Node(rep, source.role, source.label)
        for m in members:
            rename[m] = rep
    if not rename:
        return sec
    out = _merge_nodes(sec, rename)
    return out.replace(nodes=tuple(inherit.get(n.id, n) for n in out.nodes))


def _event_times(sec: SEC, fps: float) -> list[float] | None:
    """Per key event its time in seconds (``time``, else ``frame`` / ``fps``); None when a key event has neither."""
    out: list[float] = []
    for e in sec.events:
        if e.time is not None:
            out.append(float(e.time))
        elif e.frame is not None and fps > 0:
            out.append(e.frame / fps)
        else:
            return None
    return out



def prepare(sec: SEC, clean: bool = False, **params: Any) -> SEC:
    """The SEC as the classifier sees it: hand segments merged; with ``clean``, body segments
    merged into the hand and tracking noise removed (:func:`body_as_hand`, :func:`denoise` with
    ``params``, by default :data:`DENOISE_DEFAULTS`)."""
    if clean:
        return denoise(body_as_hand(sec), **{**DENOISE_DEFAULTS, **params})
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
DENOISE_DEFAULTS: dict[str, Any] = {"gap": 1, "min_run": 3, "flicker": 1, "focus": True, "appearing": None,
                                     "gap_seconds": 1.0, "fps": 30.0, "segments": True, "same_label": True,
                                     "two_hands": False, "hold": True}
#: the parameters learned models record (``sec learn``, ``sec evaluate``): the same but for the same-label
#: rule of :func:`merge_segments`, which helps the zero-shot decision and costs the learned models about a
#: point (docs/recognition.md, "Identity-level cleaning"); a model file applies what it records
LEARNING_DENOISE: dict[str, Any] = {**DENOISE_DEFAULTS, "same_label": False}


def _held_through(pos: Sequence[Mapping[str, tuple[float, float, float]]], pair: tuple[str, str], rel: str) -> str:
    """A hand's row with contact losses bridged where the hand never came back: a run of N between two T
    whose steps after the loss, up to the renewed touch, all keep the distance (the dynamic relations ``S``
    stable or ``T`` moving together: it changes by less than 10 %). To touch an object again after letting it
    go, a hand must approach it again (``G``, getting close); a hand that keeps its distance and touches again
    never left it (the tracker lost the contact), so it held the object throughout. The step at which the
    contact is lost is not judged; a step without positions keeps the loss."""
    from .motion import pair_steps

    steps = pair_steps(pos, pair[0], pair[1], aligned=True)
    out = list(rel)
    for s_, e_ in _runs_of(rel, "N"):
        if s_ > 0 and e_ < len(rel) and rel[s_ - 1] == "T" and rel[e_] == "T":
            gap = steps[s_ + 1:e_ + 1]
            if gap and all(c in "ST" for c in gap):
                out[s_:e_] = "T" * (e_ - s_)
    return "".join(out)


def denoise(sec: SEC, *, gap: int = 1, min_run: int = 3, flicker: int = 1, focus: bool = True,
            appearing: bool | None = None, gap_seconds: float = 1.0, fps: float = 30.0,
            segments: bool = True, same_label: bool = True, two_hands: bool = False, hold: bool = True) -> SEC:
    """A vision-derived SEC (MANIAC) cleaned of tracking noise, for recognition.

    0. hand segments are merged (:func:`merge_hands`; with ``two_hands``, two seen apart at once stay
       two hands); with no hand, the node that acts as one is the hand (:func:`hand_by_behaviour`); with
       ``segments``, segments of one object are merged (:func:`merge_segments`, its same-label rule
       with ``same_label``);
    1. a node lost between two sightings is taken as present (its rows keep the
       relation they had before) when the loss is short: at most ``gap`` key
       events, or, where the key events have times (``time``, else ``frame`` /
       ``fps``), at most ``gap_seconds`` from the first key event it is missed
       to the last. Object permanence: an object out of sight persists
       (Baillargeon 1987); trackers keep a lost track alive for a duration, not a
       number of observations (DeepSORT, Wojke et al. 2017: 30 frames; ByteTrack,
       Zhang et al. 2022: a 30-frame buffer, 1 s at 30 frames per second, the rate
       of the Kinect that recorded MANIAC, Aksoy et al. 2015);
    2. a node never present for ``min_run`` key events in a row (a segment
       that appears and vanishes) is dropped, unless it is there for two at
       the start or the end (a piece that stays, a node about to be hidden);
    3. a hand out of view touches nothing: its rows are N there, not A;
    4. contact flicker: a run of at most ``flicker`` N between two T becomes T; with ``hold``, a longer
       loss of a hand's contact during which, where positions exist, the hand keeps its distance to the
       object (:func:`_held_through`: no getting close before it touches again) is held through;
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
    sec = hand_by_behaviour(merge_hands(sec, apart=two_hands))
    if segments:
        sec = merge_segments(sec, min_run, same_label)
    n = sec.n_events
    hands = set(sec.hands)
    pres = sec.presence()
    times = _event_times(sec, fps)
    fixed: dict[str, str] = {}
    for x, p in pres.items():
        q = list(p)
        for s_, e_ in _runs_of(p, "0"):
            short = e_ - s_ <= gap or (times is not None and times[e_ - 1] - times[s_] <= gap_seconds)
            if s_ > 0 and e_ < n and short:
                q[s_:e_] = "1" * (e_ - s_)
        fixed[x] = "1" * n if x in hands else "".join(q)

    def lasting(p: str) -> bool:
        """Present ``min_run`` key events in a row, or two at the start or end (a piece that stays)."""
        return any(b - a >= min_run or (b - a >= 2 and (a == 0 or b == n)) for a, b in _runs_of(p, "1"))

    drop = {x for x, p in fixed.items() if x not in hands and not lasting(p)}
    pos = None
    if hold and sec.annotations:
        from .motion import positions

        pos = positions(sec)[0]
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
        if pos is not None and is_hand and not (a in hands and b in hands):
            rel = list(_held_through(pos, r.pair, "".join(rel)))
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
            # another hand that holds what the main hand's tool works on (one hand steadies, the other acts)
            near |= {x for r in out_rows if "T" in r.relations and set(r.pair) & near
                     for x in r.pair if x in hands}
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
