"""Rule sets of a manipulation primitive and of a claimed manipulation (SPEC sections 2 and 8.1).

``primitive`` checks, per primitive of every hand (a hand that becomes free
and touches again starts a new one, SPEC 2 rule 4):

* the hand is free at the first and at the last key event
  (``hand-not-free-at-start`` / ``hand-not-free-at-end``);
* at the first touch it touches exactly one object (``first-touch-several``);
* during the contact it touches no other object except pieces split off the
  touched one, i.e. nodes that appear while it touches (``touches-other-object``);
* at most one other object is combined with the touched one (``combines-several``).

A recording of several primitives is valid: it gets one ``primitive-sequence``
warning listing them. A SEC without a hand node gets one ``no-hand`` warning.

``claim`` checks ``manipulation`` against the ontology: an unknown name is a
``claim-unknown`` error; the exact decision of :mod:`sec_format.recognition.classification` must
give the claimed goal category (``claim-mismatch``), or for a scratch or squash
that only deforms its object the goal category of the graph it then shows
(``sec:deformationGoalCategory``: rearrange, Table II caption); the annotations the
ontology requires at the instantiation's temporal anchors must be there
(``claim-missing-annotation``, naming the key event). The ontology is loaded
only when a document claims something.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterator

from ..core.errors import Diagnostic, Location, Severity
from ..core.model import SEC, Annotation
from ..core.rules import register

if TYPE_CHECKING:
    from ..ontology.access import Requirement

__all__ = ["primitive_rules", "claim_rules", "anchor_events"]

_E, _W = Severity.ERROR, Severity.WARNING


@register("primitive")
def primitive_rules(sec: SEC) -> Iterator[Diagnostic]:
    """The rules of a single-hand manipulation primitive, per primitive (SPEC section 2)."""
    hands = sec.hands
    if len(hands) > 1:
        from .classification import merge_hands

        sec = merge_hands(sec)  # segments of one hand (same label) count as one hand
        hands = sec.hands
    if not hands:
        yield Diagnostic("no-hand", "no node has the role hand: the rules of a manipulation primitive (and a "
                         "claimed manipulation) cannot be checked", _W, Location(path=("nodes",)))
        return
    hand_set = set(hands)
    background = {n.id for n in sec.nodes if n.role == "background"}
    n = sec.n_events
    pres = None
    for h in hands:
        rows = {}
        for r in sec.rows:
            if h in r.pair:
                x = r.pair[1] if r.pair[0] == h else r.pair[0]
                if x not in hand_set:
                    rows[x] = r.relations
        free = sec.hand_free(h)
        runs = sec.contact_runs(h)
        if not runs:
            yield Diagnostic("hand-never-touches", f"the hand {h} touches nothing: no manipulation", _W,
                             Location(node=h))
            continue
        if not free[0]:
            yield Diagnostic("hand-not-free-at-start", f"the hand {h} touches {', '.join(_touching(rows, 0))} at the "
                             "first key event: before a manipulation the hand is free", _E, Location(node=h, event=0))
        if not free[-1]:
            yield Diagnostic("hand-not-free-at-end", f"the hand {h} still touches {', '.join(_touching(rows, n - 1))} "
                             "at the last key event: a manipulation ends with the hand free", _E,
                             Location(node=h, event=n - 1))
        if len(runs) > 1:
            spans = ", ".join(f"key events {max(a - 1, 0)}-{min(b, n - 1)}" for a, b in runs)
            yield Diagnostic("primitive-sequence", f"the hand {h} performs a sequence of {len(runs)} primitives: {spans}",
                             _W, Location(node=h))
        if pres is None:
            pres = sec.presence()
        for i, (a, b) in enumerate(runs):
            at_first = _touching(rows, a)
            others = [x for x in at_first if x not in background] or at_first
            if len(others) > 1:
                yield Diagnostic("first-touch-several", f"at its first touch the hand {h} touches {len(others)} objects "
                                 f"({', '.join(others)}): a primitive starts on exactly one", _E,
                                 Location(node=h, event=a))
            touched = others[0]
            pieces = {x for x in sec.node_ids if pres[x][a] == "0" and "1" in pres[x][a:b]}
            reported: set[str] = set()
            for k in range(a + 1, b):
                for x in _touching(rows, k):
                    if x in (touched, *at_first) or x in pieces or x in background or x in reported:
                        continue
                    reported.add(x)
                    yield Diagnostic("touches-other-object", f"the hand {h} touches {x} at key event {k} while it "
                                     f"manipulates {touched}: a primitive touches one object (and pieces split off it)",
                                     _E, Location(node=h, pair=(h, x), event=k))
            stop = runs[i + 1][0] if i + 1 < len(runs) else n
            yield from _combined(sec, h, touched, pieces, hand_set | background, max(a - 1, 0), stop)


def _touching(rows: dict[str, str], k: int) -> list[str]:
    return [x for x, rel in rows.items() if rel[k] == "T"]


def _combined(sec: SEC, h: str, touched: str, pieces: set[str], skip: set[str], start: int, stop: int
              ) -> Iterator[Diagnostic]:
    """At most one other object may be combined with the touched one (an edge with it forms)."""
    own = {touched} | pieces
    partners: dict[str, int] = {}
    for r in sec.rows:
        a, b = r.pair
        if (a in own) == (b in own):
            continue
        other = b if a in own else a
        if other in skip:
            continue
        rel = r.relations[start:stop]
        k = rel.find("NT")
        if k >= 0 and other not in partners:
            partners[other] = start + k + 1
    if len(partners) > 1:
        names = sorted(partners, key=lambda x: partners[x])
        second = partners[names[1]]
        yield Diagnostic("combines-several", f"the hand {h} combines {touched} with {len(names)} objects "
                         f"({', '.join(names)}): a primitive combines it with at most one other", _E,
                         Location(node=h, pair=(touched, names[1]), event=second))


# ----------------------------------------------------------------- claims
def anchor_events(sec: SEC, hand: str, span: tuple[int, int] | None = None) -> dict[str, tuple[int, ...]]:
    """Key events of the temporal anchors of the ontology for ``hand`` in ``span``.

    ``first_touch`` is the first N->T of the hand, ``at_release`` the last
    T->N (the key event at which it is free again), ``continuous_contact``
    the key events in between at which it touches, ``before_touch`` the key
    events up to the first touch and ``just_before_release`` the last contact
    event and the release. Anchors that do not occur are left out.
    """
    lo, hi = span or (0, sec.n_events)
    free = sec.hand_free(hand)[lo:hi]
    touching = [lo + k for k, f in enumerate(free) if not f]
    if not touching:
        return {}
    first, last = touching[0], touching[-1]
    out: dict[str, tuple[int, ...]] = {
        "before_touch": tuple(range(lo, first + 1)),
        "first_touch": (first,),
        "continuous_contact": tuple(touching),
    }
    if last + 1 < hi:
        out["just_before_release"] = (last, last + 1)
        out["at_release"] = (last + 1,)
    return out


def _gives(ann: Annotation, kind: str) -> bool:
    if kind == "trajectory":
        return ann.trajectory is not None
    if kind == "pose":
        return ann.pose is not None
    if kind == "relative-pose":
        return ann.pose is not None and (ann.pose.frame is not None or ann.pair is not None)
    if kind == "hand_shape":
        return ann.hand_shape is not None
    return False


_ANCHOR_WORDS = {"before_touch": "before the touch", "first_touch": "at the first touch",
                 "continuous_contact": "during contact", "just_before_release": "just before release",
                 "at_release": "at release"}
_KIND_WORDS = {"trajectory": "a trajectory", "pose": "a pose", "relative-pose": "the relative pose of the objects",
               "hand_shape": "a hand shape"}


def _check_requirement(sec: SEC, name: str, req: "Requirement", anchors: dict[str, tuple[int, ...]],
                       hand: str) -> Iterator[Diagnostic]:
    events = anchors.get(req.anchor)
    if not events:
        return
    anns = [a for a in sec.annotations if a.event in events and _gives(a, req.kind)]
    where = (f"key event {events[0]}" if len(events) == 1 else f"key events {events[0]}-{events[-1]}")
    if not anns:
        # a requirement the reconstruction inferred ("(?)" in Table IV) is a warning with its own code
        code, severity, hedge = (("claim-uncertain-requirement", _W, "may require") if req.uncertain
                                 else ("claim-missing-annotation", _E, "requires"))
        yield Diagnostic(code,
                         f"{name} {hedge} {_KIND_WORDS.get(req.kind, req.kind)} {_ANCHOR_WORDS.get(req.anchor, req.anchor)} "
                         f"({where}), but no annotation there gives it"
                         + (" (an uncertain requirement of the reconstructed Table IV)" if req.uncertain else ""), severity,
                         Location(event=events[0] if req.anchor != "before_touch" else events[-1], node=hand,
                                  path=("annotations",)))
        return
    if req.kind == "trajectory":
        trajs = [a.trajectory for a in anns if a.trajectory is not None]
        if req.patterns and not any(t.pattern in req.patterns for t in trajs):
            got = ", ".join(sorted({t.pattern or "none" for t in trajs}))
            yield Diagnostic("claim-pattern", f"{name} expects a {' or '.join(req.patterns)} trajectory "
                             f"{_ANCHOR_WORDS.get(req.anchor, req.anchor)} ({where}), the annotation gives {got}", _W,
                             Location(event=anns[0].event, node=anns[0].node))
        if req.dynamic and all(t.dynamic is False for t in trajs):
            yield Diagnostic("claim-dynamic", f"{name} is a dynamic (ballistic) action, but the trajectory at {where} "
                             "is marked kinematic", _W, Location(event=anns[0].event, node=anns[0].node))


@register("claim")
def claim_rules(sec: SEC) -> Iterator[Diagnostic]:
    """A claimed ``manipulation`` must be in the ontology, fit the graph and carry the required annotations."""
    name = sec.manipulation
    if not name:
        return
    from ..ontology import access as ontology

    loc = Location(path=("manipulation",))
    inst = None
    try:  # a goal category first: "Break" is the category, not the instantiation "Break (rip off)"
        goal = ontology.goal_category(name).name
    except ontology.UnknownTermError:
        try:
            inst = ontology.instantiation(name)
            goal = inst.goal_category
        except ontology.UnknownTermError:
            yield Diagnostic("claim-unknown", f"the claimed manipulation {name!r} is no instantiation or goal category "
                             "of the ontology", _E, loc)
            return
    if not sec.hands:
        return  # the primitive rules already say, once, that nothing can be checked without a hand
    from .classification import classify

    result = classify(sec, prototypes=False)
    if result.hand is None:
        yield Diagnostic("claim-unchecked", f"the claim {name!r} cannot be checked: the hand touches nothing", _W, loc)
        return
    segments = result.segments or (result,)
    fitting = [s for s in segments if s.goal_category == goal]
    # a scratch or squash that only deforms its object keeps one graph node: the rearrange graph (Table II caption)
    deforms = inst.deformation_goal_categories if inst is not None else ()
    deformed = not fitting and bool(deforms)
    if deformed:
        fitting = [s for s in segments if s.goal_category in deforms]
    if not fitting:
        got = result.goal_category or "no manipulation"
        why = result.methods["exact"].detail if "exact" in result.methods else ""
        yield Diagnostic("claim-mismatch", f"the document claims {name} ({goal}), but its graph is {got}: {why}", _E, loc)
        return
    seg = fitting[0]
    if inst is not None and not deformed and seg.instantiations and inst.name not in seg.instantiations:
        yield Diagnostic("claim-instantiation", f"the graph fits {goal} but points to {', '.join(seg.instantiations)}, "
                         f"not {inst.name}", _W, loc)
    if inst is None or seg.hand is None:
        return
    anchors = anchor_events(_classified_sec(sec), seg.hand, seg.span)
    for req in inst.requirements:
        yield from _check_requirement(sec, inst.name, req, anchors, seg.hand)


def _classified_sec(sec: SEC) -> SEC:
    """The SEC the classifier used (hand segments merged), so spans and anchors line up."""
    from .classification import prepare

    return prepare(sec)
