"""Classification of a SEC into the ontology: type, goal category, instantiations (SPEC sections 3-6).

Two methods run on every manipulation primitive and both are reported:

* **exact** (the zero-shot decision): a score over every instantiation the ontology defines
  (:mod:`sec_format.recognition.zero_shot`), on the informative SEC (rows that never change and the
  background do not decide it). What the primitive shows is read in the vocabulary of Table I (a node
  appears touched by the hand or apart from it, appears and stays on what the hand acts on,
  disappears; an edge between objects the hand handled forms or breaks) and with the hand's use of a
  tool (:func:`sec_format.recognition.roles.tool_uses`, the paper's grasp goal 1; no label needed);
  each instantiation's defining evidence is read from the ontology (its prototype SEC's changes, its
  typical tools, its container, its grasp goals), each term scored in [0, 1] with its source, and the
  best total decides; ties, near-ties and "unsure" are reported.
* **prototype**: similarity (:mod:`sec_format.recognition.similarity`) to the ontology's
  prototype SECs; the best one names a goal category, accepted from the
  papers' 65 % on.

The goal category comes from the exact decision when it can be made (a hand
touches something), otherwise from the prototypes. The candidate
instantiations are the goal category's, narrowed by the graph where a
background node makes air phases visible (equivalence to the ontology's
instantiation prototypes, else the most similar ones) and by annotations:
hand shape, trajectory pattern, dynamic.

Recordings of several primitives (the hand becomes free and touches again)
are classified per segment; the top-level result is the main segment's (the
one with the most hand contact among those whose decision rests on evidence). Several hand nodes with the same label
(a vision system splitting one hand into segments, as in MANIAC) are merged
into one hand first.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

from .cleaning import (BODY_LABELS, body_as_hand, denoise, is_vision_derived, main_hand, merge_hands,  # noqa: F401
                       prepare)
from ..core.model import SEC, Annotation
from ..core.inputs import SecSource, as_sec, as_secs

if TYPE_CHECKING:
    from ..ontology.access import Prototype

__all__ = [
    "THRESHOLD",
    "MATCH_MODE",
    "MethodResult",
    "Match",
    "Classification",
    "Decision",
    "classify",
    "classify_many",
    "decide",
    "merge_hands",
    "main_hand",
    "prepare",
    "denoise",
    "body_as_hand",
    "instantiation_matrix",
]

#: the papers' decision threshold on similarity (Aksoy et al. 2011): the same manipulation from 65 % on
THRESHOLD = 0.65
#: how a SEC is compared with learned model SECs: each row by its own sequence of changes, the derivative
#: rows of Aksoy et al. 2011 (see docs/recognition.md, "Learned models": 75 % against 61 % on MANIAC)
MATCH_MODE = "events"


# ----------------------------------------------------------------- results
@dataclass(frozen=True)
class MethodResult:
    """What one method concluded: goal category, its score and whether it is accepted."""

    method: str
    goal_category: str | None
    score: float
    accepted: bool
    detail: str = ""
    scores: Mapping[str, float] = field(default_factory=dict)
    #: the sources of the rules that decided (the exact method: :attr:`Decision.sources`)
    sources: tuple[str, ...] = ()
    #: the exact method: the score of every instantiation (:class:`~.zero_shot.Row`), best first
    table: tuple[Any, ...] = ()
    #: the exact method: no instantiation's prototype accounts for half of what changes
    unsure: bool = False
    #: the exact method: goal categories tied with the decided one or nearly so
    rivals: tuple[str, ...] = ()

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"goal_category": self.goal_category, "score": round(self.score, 4),
                             "accepted": self.accepted}
        if self.detail:
            d["detail"] = self.detail
        if self.sources:
            d["sources"] = list(self.sources)
        if self.table:
            d["unsure"] = self.unsure
            d["rivals"] = list(self.rivals)
            d["table"] = [r.to_dict() for r in self.table]
        if self.scores:
            d["scores"] = {k: round(v, 4) for k, v in self.scores.items()}
        return d


@dataclass(frozen=True)
class Match:
    """The learned model SEC that fits best: its label and similarity."""

    label: str
    score: float
    scores: Mapping[str, float] = field(default_factory=dict)
    goal_category: str | None = None
    detail: Mapping[str, Any] = field(default_factory=dict)
    #: the model file (and cluster) that matched best, when known (``sec classify --models`` knows it)
    matched: str | None = None

    def to_dict(self) -> dict[str, Any]:
        d = {"label": self.label, "score": round(self.score, 4), "goal_category": self.goal_category}
        d.update({k: v for k, v in self.detail.items() if k not in d})
        return d


@dataclass(frozen=True)
class Classification:
    """Type, goal category and candidate instantiations of a SEC, with the reasons.

    ``methods`` holds the ``exact`` and ``prototype`` results; ``segments`` one
    Classification per primitive (``hand`` and ``span`` say where it is);
    ``match`` the best learned model when models were given.
    """

    type: str | None
    goal_category: str | None
    instantiations: tuple[str, ...]
    score: float
    explanation: tuple[str, ...]
    methods: Mapping[str, MethodResult]
    segments: tuple["Classification", ...] = ()
    match: Match | None = None
    hand: str | None = None
    span: tuple[int, int] | None = None

    @property
    def method(self) -> str:
        """Which method decided the goal category (``model``: the accepted learned-model match, ``exact``,
        ``prototype`` or ``none``)."""
        if self.match is not None and self.match.goal_category and self.match.goal_category == self.goal_category:
            return "model"
        ex = self.methods.get("exact")
        if ex is not None and ex.goal_category is not None and ex.goal_category == self.goal_category:
            return "exact"
        return "prototype" if self.goal_category is not None else "none"

    def to_dict(self, segments: bool = True) -> dict[str, Any]:
        """JSON-ready form (the ``sec classify --format json`` record without ``path``)."""
        d: dict[str, Any] = {
            "type": self.type, "goal_category": self.goal_category,
            "instantiations": list(self.instantiations), "score": round(self.score, 4),
            "method": self.method,
            "explanation": list(self.explanation),
            "methods": {k: v.to_dict() for k, v in self.methods.items()},
        }
        if self.hand is not None:
            d["hand"] = self.hand
        if self.span is not None:
            d["span"] = list(self.span)
        if segments:
            d["segments"] = [s.to_dict(segments=False) for s in self.segments]
        if self.match is not None:
            d["match"] = self.match.to_dict()
        return d


@dataclass(frozen=True)
class Decision:
    """The exact decision on one primitive: goal category, confidence and the evidence in words."""

    goal_category: str | None
    score: float
    reasons: tuple[str, ...]
    touched: str | None = None
    evidence: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    #: the instantiations the evidence names (a tool's typical ones, those that need a container); empty: any of
    #: the goal category's
    instantiations: tuple[str, ...] = ()
    #: where each rule that decided comes from: the ontology's definitions it reads (prototype SEC,
    #: instantiation, goal category, ``sec:requiresContainer``, ``sec:typicalTool``) or the paper
    sources: tuple[str, ...] = ()
    #: the score of every instantiation of the ontology, best first (:class:`~.zero_shot.Row`)
    table: tuple[Any, ...] = ()
    #: no instantiation's prototype accounts for half of what the primitive changes
    unsure: bool = False
    #: goal categories tied with the decided one or within :data:`~.zero_shot.NEAR` of it
    rivals: tuple[str, ...] = ()


# ----------------------------------------------------------------- preparation (sec_format.recognition.cleaning)

# ----------------------------------------------------------------- the exact decision
def decide(sec: SEC, hand: str | None = None) -> Decision:
    """The zero-shot goal-category decision on one primitive of ``hand`` (the main hand by default).

    A derivation from the ontology (:mod:`sec_format.recognition.zero_shot`): what the primitive shows
    (:func:`~sec_format.recognition.zero_shot.observe`: the changes of Table I, the tools in use) is scored
    against every instantiation's defining evidence, read from the ontology (its prototype SEC's changes,
    typical tools, container, grasp goal); the best score decides. Returns a Decision whose
    ``goal_category`` is None when there is no hand or the hand touches nothing.
    """
    from . import zero_shot as zs

    seen = zs.observe(sec, hand)
    if isinstance(seen, str):
        return Decision(None, 0.0, (seen,))
    table = zs.score(seen, sec)
    goal = table.goal_category
    reasons = list(seen.reasons)
    if goal is None:
        return Decision(None, 0.0, (*reasons, "the ontology defines no instantiation"), seen.touched)
    best = next(r for r in table.rows if r.goal_category == goal)
    words = tuple(w for ws in seen.changes.values() for w in ws)
    lines = seen.changes.get("node-appears-on", ())
    if lines and len(words) > len(lines):
        reasons.append("new nodes that stay on what the hand acts on may be segments of it: they yield to the "
                       "other evidence")
    evidence: dict[str, tuple[str, ...]] = {}
    if words:
        head = "; ".join(words)
        evidence[goal] = words
    else:
        head = "no node appears or disappears and no edge between objects forms or breaks"
        box = next((u for u in seen.uses if u.container is not None), None)
        if box is not None:
            need = ", ".join(d.name for d in zs.definitions() if d.requires_container)
            head += (f", but the hand uses {box.tool} on {box.target} inside {box.container} (a substance in a "
                     f"container, as {need or 'nothing in the ontology'} need)")
            evidence[goal] = (f"tool {box.tool} works on {box.target} in the container {box.container}",)
        elif table.hidden:
            head += ", but " + table.notes[0]
            evidence[goal] = (table.notes[0],)
    rivals = table.ties + table.near
    reasons.append("zero-shot score: " + ", ".join(f"{r.name} {r.total:.2f}" for r in table.rows[:6] if r.total > 0)
                   + (f"; near-tie: {', '.join(f'{g} {v:.2f}' for g, v in table.near)}" if table.near else ""))
    if table.unsure:
        reasons.append(f"unsure: no instantiation's prototype accounts for half of what changes (best: {goal})")
    if table.ties:
        tied = [n for n in table.notes if n.startswith("tied: ")]
        reasons.append(f"conflicting evidence ({head}): {tied[0][6:] if tied else goal}")
    else:
        reasons.append(f"{head}: {goal}")
    cands = tuple(d.name for d in zs.definitions() if d.goal_category == goal and d.name != goal)
    named = tuple(n for n in table.best if n in cands)
    sources = tuple(x for t in best.terms for x in t.sources) + (zs.source(best.name),) + seen.sources
    return Decision(goal, table.score, tuple(reasons), seen.touched, evidence,
                    named if named and len(named) < len(cands) else (), tuple(dict.fromkeys(x for x in sources if x)),
                    table.rows, table.unsure, tuple(g for g, _ in rivals))


# ----------------------------------------------------------------- ontology and prototypes
def _onto() -> Any:
    from ..ontology import access as ontology

    return ontology


@lru_cache(maxsize=1)
def _prototypes() -> tuple["Prototype", ...]:
    return tuple(_onto().prototypes())


@lru_cache(maxsize=64)
def _goal_type(goal: str) -> str:
    return str(_onto().goal_category(goal).type)


@lru_cache(maxsize=64)
def _goal_instantiations(goal: str) -> tuple[str, ...]:
    return tuple(_onto().goal_category(goal).instantiations)


@lru_cache(maxsize=128)
def _instantiation(name: str) -> Any:
    try:
        return _onto().instantiation(name)
    except KeyError:
        return None


def _has_background(sec: SEC) -> bool:
    return any(n.role == "background" for n in sec.nodes)


def _similarity(a: SEC, b: SEC, mode: str = "relations") -> float:
    from .similarity import similarity

    return float(similarity(a, b, mode=mode).similarity)


#: prototype-method results by comparison form (the similarity depends on nothing else)
_PROTO_MEMO: dict[tuple[Any, ...], MethodResult] = {}
_PROTO_MEMO_MAX = 50_000


def _comparison_key(sec: SEC) -> tuple[Any, ...] | None:
    """The exact form the similarity measure sees (informative, compressed, canonical rows), as a hashable key."""
    try:
        from .similarity import encode

        e = encode(sec)
    except (ImportError, ValueError):
        return None
    return (e.codes.shape, e.codes.tobytes(), e.kinds.tobytes(), e.has_hand)


def _prototype_method(seg: SEC, key: tuple[Any, ...] | None = None) -> MethodResult:
    """Best similarity to the prototypes (those with a background node when the SEC has one), memoised."""
    bg = _has_background(seg)
    key = key if key is not None else _comparison_key(seg)
    if key is not None:
        key = key + (bg,)
        hit = _PROTO_MEMO.get(key)
        if hit is not None:
            return hit
    result = _prototype_method_uncached(seg, bg)
    if key is not None:
        if len(_PROTO_MEMO) >= _PROTO_MEMO_MAX:
            _PROTO_MEMO.clear()
        _PROTO_MEMO[key] = result
    return result


def _prototype_method_uncached(seg: SEC, bg: bool) -> MethodResult:
    per_goal: dict[str, float] = {}
    best_name, best = "", -1.0
    for p in _prototypes():
        if p.with_background != bg:
            continue
        s = _similarity(seg, p.sec)
        if s > per_goal.get(p.goal_category, -1.0):
            per_goal[p.goal_category] = s
        if s > best + 1e-12:
            best, best_name = s, p.name
    if best < 0:
        return MethodResult("prototype", None, 0.0, False, "no prototypes in the ontology")
    goal = next(p.goal_category for p in _prototypes() if p.name == best_name)
    return MethodResult("prototype", goal, best, best >= THRESHOLD, f"most similar prototype: {best_name}", per_goal)


def _core(sec: SEC) -> SEC | None:
    try:
        return sec.informative().compressed()
    except ValueError:
        return None


@lru_cache(maxsize=64)
def _prototype_core(name: str) -> SEC | None:
    """A prototype's informative, compressed SEC (computed once)."""
    return _core(next(p for p in _prototypes() if p.name == name).sec)


@lru_cache(maxsize=64)
def _prototype_key(name: str) -> tuple[Any, ...] | None:
    """The comparison key of a prototype's core (computed once, only where a key is compared)."""
    core = _prototype_core(name)
    return _comparison_key(core) if core is not None else None


def _narrow_by_graph(seg: SEC, goal: str, cands: tuple[str, ...], key: tuple[Any, ...] | None = None
                     ) -> tuple[tuple[str, ...], str | None]:
    """Instantiations whose background prototype is the graph of ``seg`` (air phases), with the reason."""
    if not _has_background(seg):
        return cands, None
    protos = [p for p in _prototypes() if p.goal_category == goal and p.with_background and p.instantiations]
    if len(protos) < 2:
        return cands, None
    core = _core(seg)
    if core is None:
        return cands, None
    same = []
    for p in protos:
        pc = _prototype_core(p.name)
        # equivalent SECs have the same comparison form: a cheap necessary test before the isomorphism, where
        # the key is at hand (without the prototype method the similarity module is not even imported)
        if pc is not None and (key is None or key == _prototype_key(p.name)) and core.equivalent(pc):
            same.append(p)
    if same:
        names = tuple(dict.fromkeys(i for p in same for i in p.instantiations))
        return names, f"the graph is that of {', '.join(p.name for p in same)}"
    scored = sorted(((_similarity(seg, p.sec), p) for p in protos), key=lambda t: -t[0])
    top = scored[0][0]
    if top < THRESHOLD:
        return cands, None
    best = [p for s, p in scored if s >= top - 1e-9]
    names = tuple(dict.fromkeys(i for p in best for i in p.instantiations))
    return names, f"the graph is closest to {', '.join(p.name for p in best)} ({top:.0%})"


def _hand_annotations(seg: SEC, hand: str | None) -> list[Annotation]:
    return [a for a in seg.annotations if hand is not None and (a.node == hand or (a.pair and hand in a.pair))] or \
        list(seg.annotations)


def _narrow_by_annotations(seg: SEC, hand: str | None, cands: tuple[str, ...]) -> tuple[tuple[str, ...], list[str]]:
    """Candidates kept by the annotated hand shape, trajectory pattern and dynamic (each only if some fit)."""
    notes: list[str] = []
    anns = _hand_annotations(seg, hand)
    shapes = {a.hand_shape for a in anns if a.hand_shape}
    patterns = {a.trajectory.pattern for a in seg.annotations if a.trajectory and a.trajectory.pattern}
    dyn = {a.trajectory.dynamic for a in seg.annotations if a.trajectory and a.trajectory.dynamic is not None}

    def step(what: str, keep: tuple[str, ...]) -> None:
        nonlocal cands
        if keep and keep != cands:
            notes.append(f"{what}: {', '.join(keep)}")
            cands = keep
        elif not keep:
            notes.append(f"{what} fits none of {', '.join(cands)}: not used")

    if shapes:
        keep = tuple(c for c in cands if (i := _instantiation(c)) is not None and shapes & set(i.hand_shapes))
        step(f"hand shape {', '.join(sorted(shapes))}", keep)
    if patterns:
        def fits(c: str) -> bool:
            i = _instantiation(c)
            if i is None:
                return False
            pats = {p for r in i.requirements for p in r.patterns}
            return not pats or bool(pats & patterns)
        has_pat = [c for c in cands if (i := _instantiation(c)) is not None and any(r.patterns for r in i.requirements)]
        if has_pat:
            step(f"trajectory {', '.join(sorted(patterns))}", tuple(c for c in cands if fits(c)))
    if dyn == {True}:
        step("dynamic trajectory", tuple(c for c in cands if (i := _instantiation(c)) is not None and i.dynamic))
    elif dyn == {False}:
        step("kinematic trajectory", tuple(c for c in cands if (i := _instantiation(c)) is None or not i.dynamic))
    return cands, notes


def _classify_segment(seg: SEC, hand: str | None, span: tuple[int, int] | None,
                      prototypes: bool = True) -> Classification:
    return _classify_segment_decided(seg, hand, span, prototypes)[0]


def _classify_segment_decided(seg: SEC, hand: str | None, span: tuple[int, int] | None,
                              prototypes: bool = True) -> tuple[Classification, Decision]:
    """The classification of one primitive and the exact decision it rests on."""
    exact = decide(seg, hand)
    ex = MethodResult("exact", exact.goal_category, exact.score, exact.goal_category is not None and not exact.unsure,
                      exact.reasons[-1] if exact.reasons else "", {r.name: r.total for r in exact.table},
                      exact.sources, exact.table, exact.unsure, exact.rivals)
    methods: dict[str, MethodResult] = {"exact": ex}
    key = _comparison_key(seg) if prototypes else None  # the exact decision alone needs no similarity module
    proto = _prototype_method(seg, key) if prototypes else None
    if proto is not None:
        methods["prototype"] = proto
    goal = exact.goal_category
    if goal is None and proto is not None and proto.accepted:
        goal = proto.goal_category
    explanation = list(exact.reasons)
    if exact.sources:
        explanation.append("sources: " + "; ".join(exact.sources))
    if proto is not None:
        verdict = "agrees" if proto.goal_category == goal else "differs"
        explanation.append(f"prototypes: {proto.detail} ({proto.score:.0%}, {proto.goal_category}; {verdict})")
    if goal is None:
        return Classification(None, None, (), proto.score if proto else 0.0, tuple(explanation), methods,
                              hand=hand, span=span), exact
    if proto is not None and proto.scores:
        typical = proto.scores.get(goal, 0.0)
        score = typical * (exact.score if exact.goal_category == goal else 1.0)
    else:
        score = exact.score
    cands = _goal_instantiations(goal)
    if exact.goal_category == goal and exact.instantiations:
        named = tuple(c for c in cands if c in exact.instantiations)
        if named and named != cands:
            explanation.append(f"the evidence names {', '.join(named)}")
            cands = named
    cands, why = _narrow_by_graph(seg, goal, cands, key)
    if why:
        explanation.append(why)
    cands, notes = _narrow_by_annotations(seg, hand, cands)
    explanation.extend(notes)
    return (Classification(_goal_type(goal), goal, cands, score, tuple(explanation), methods, hand=hand, span=span),
            exact)


# ----------------------------------------------------------------- public API
def _learned_models(models: Mapping[str, SEC] | Sequence[Any], denoise: bool | None) -> list[Any]:
    """Models as :class:`~sec_format.recognition.models.LearnedModel` (model files read, labels given by a mapping);
    an explicit ``denoise`` overrides each model's recorded cleaning."""
    from dataclasses import replace

    from .models import LearnedModel, Preparation, model_label, read_model

    pairs: Iterable[tuple[str | None, Any]]
    pairs = models.items() if isinstance(models, Mapping) else ((None, m) for m in models)
    out = []
    for i, (label, m) in enumerate(pairs):
        lm = m if isinstance(m, LearnedModel) else read_model(m, label or model_label(m, f"model-{i}"))
        if label is not None and lm.label != label:
            lm = replace(lm, label=label)
        if denoise is not None and lm.preparation.clean != denoise:
            p = lm.preparation
            lm = replace(lm, preparation=Preparation(denoise, p.params, p.match_mode))
        out.append(lm)
    return out


def _match(sec: SEC, models: Mapping[str, SEC] | Sequence[Any], denoise: bool | None = None,
           weights: Any = None, mode: str | None = None,
           zero_shot: Mapping[tuple[bool, bool], str | None] | None = None) -> Match | None:
    from dataclasses import replace

    from .models import Preparation, match

    learned = _learned_models(models, denoise)
    if mode is not None:
        learned = [replace(m, preparation=Preparation(m.preparation.clean, m.preparation.params, mode))
                   if m.preparation.match_mode != mode else m for m in learned]
    decided = dict(zero_shot or {})
    for m in learned:  # the zero-shot evidence as each model treats the input (labels stripped or not)
        key = (m.preparation.labels, m.preparation.cleans(sec))
        if key not in decided:
            decided[key] = zero_shot_goal(sec, key[0], key[1])
    found = match(sec, learned, weights, zero_shot=decided)
    if found is None:
        return None
    return Match(found.label, found.score, found.scores, found.goal_category, found.to_dict(), found.matched)


def classify(sec: SecSource, models: Mapping[str, SEC] | Sequence[Any] | None = None, *,
             prototypes: bool = True, denoise: bool | None = None, match_mode: str | None = None,
             weights: Any = None) -> Classification:
    """Type, goal category and instantiations of ``sec`` by the exact decision and by prototype similarity.

    ``models``: model files (SECs written by ``sec learn``, a sequence labelled
    by their ``label`` / ``meta["label"]`` / ``id``, or a mapping label -> SEC)
    or :class:`~sec_format.recognition.models.LearnedModel` objects. The best one is
    reported in ``match`` (:func:`sec_format.recognition.models.match`: each model
    prepares ``sec`` as its observations were prepared, and its SECs,
    exemplars, object roles and durations are the evidence, combined with
    ``weights``); when it names a goal category, the top-level type, goal
    category and instantiations are the match's, and the zero-shot methods
    stay under ``methods``. ``match_mode`` overrides the models' similarity
    mode. ``prototypes=False`` skips the similarity method; ``denoise``
    cleans first (:func:`sec_format.recognition.cleaning.prepare`); None (default) cleans
    what is vision-derived and lets each model apply its own preparation.
    """
    sec = as_sec(sec, "classify", "sec")
    if models:  # the similarity module (numpy, scipy) is imported only where a similarity is computed
        from .similarity import MODES

        if match_mode is not None and match_mode not in MODES:
            raise ValueError(f"match_mode must be one of {', '.join(MODES)}, not {match_mode!r}")
    work = prepare(sec, is_vision_derived(sec) if denoise is None else denoise)
    hand = main_hand(work)
    segs: list[Classification] = []
    found: list[bool] = []  # per segment: whether its exact decision rests on evidence (a change, a tool's use)
    spans: list[tuple[int, int]] = []  # the span of each of segs (when they come from the hand's primitives)
    if hand is not None:
        # the other hands stay: their rows decide nothing, but what one holds while the main hand's tool works
        # on it is held (:func:`~sec_format.recognition.roles.tool_uses`)
        base = work
        for start, stop in base.primitive_spans(hand):
            part = base[start:stop]
            seg, exact = _classify_segment_decided(part, hand, (start, stop), prototypes)
            segs.append(seg)
            found.append(bool(exact.evidence))
            spans.append((start, stop))
    if not segs:
        top = _classify_segment(work, hand, (0, work.n_events), prototypes)
        segs = [top]
    if len(segs) == 1:
        main = segs[0]
        lead: tuple[str, ...] = ()
    else:
        assert hand is not None  # several segments come only from the hand's primitive spans
        contact = [sum(work[a:b].row(hand, x).count("T") for x in work.node_ids if x not in work.hands)
                   for a, b in spans]
        # the recording's goal is what it achieves: a primitive in which the hand only touches and withdraws
        # (nothing changes, no tool is used) is the main one only when every primitive is such
        i = max(range(len(segs)), key=lambda j: (found[j], contact[j], -j))
        main = segs[i]
        chosen = "most contact among those with evidence" if found[i] and not all(found) else "most contact"
        lead = (f"a sequence of {len(segs)} primitives: "
                + ", ".join(f"#{j} key events {a}-{b - 1} {s.goal_category or '?'}"
                            for j, (s, (a, b)) in enumerate(zip(segs, spans)))
                + f"; the main one ({chosen}) is #{i}",)
    # the exact decision made here is the learned models' zero-shot evidence (labels kept, cleaned as here)
    decided = {(True, is_vision_derived(sec) if denoise is None else bool(denoise)): main.methods["exact"].goal_category}
    match = _match(sec, models, denoise, weights, match_mode, decided) if models else None
    if match is not None and match.goal_category:
        goal = match.goal_category
        insts = _label_instantiations(match.label, goal)
        via = f"; model file {match.matched}" if match.matched else ""
        why = (f"learned model {match.label} matches best ({match.score:.3f}; goal category {goal}{via}); "
               f"zero-shot: {main.goal_category or 'none'}",)
        return Classification(_goal_type(goal), goal, insts, match.score, why + lead + main.explanation,
                              main.methods, tuple(segs), match, main.hand, main.span)
    return Classification(main.type, main.goal_category, main.instantiations, main.score,
                          lead + main.explanation, main.methods, tuple(segs), match, main.hand, main.span)


def zero_shot_goal(sec: SEC, labels: bool = True, clean: bool | None = None) -> str | None:
    """The goal category the ontology's exact decision gives ``sec`` (the zero-shot method, :func:`classify`
    without prototypes), its object labels stripped first when ``labels`` is False; ``clean`` as
    ``classify``'s ``denoise``. The learned models' ``zero_shot`` evidence: it needs no training."""
    from .models import strip_labels

    return classify(sec if labels else strip_labels(sec), prototypes=False, denoise=clean).methods["exact"].goal_category


def _label_instantiations(label: str, goal: str) -> tuple[str, ...]:
    """The instantiations a model label names (``chopping`` -> Chop), else all of the goal category's."""
    from .models import label_stems

    cands = _goal_instantiations(goal)
    stems = label_stems(label)
    hit = tuple(c for c in cands if (i := _instantiation(c)) is not None and
                stems & {"".join(ch for ch in x.lower() if ch.isalnum()) for x in (i.name, i.label, *i.alt_labels)})
    return hit or cands


def _informative_ok(sec: SEC) -> bool:
    return any(r.changes for r in sec.rows)


def _classify_text(args: tuple[str, Any, bool, bool | None, str | None, Any]) -> Classification:
    """Worker (spawn): classify a SEC sent as its canonical JSON text (SEC values do not pickle: Event.extra)."""
    from ..core.document import loads

    text, models, protos, clean, mode, weights = args
    if models is not None:
        models = {k: loads(v) for k, v in models.items()} if isinstance(models, dict) else [loads(m) for m in models]
    return classify(loads(text), models, prototypes=protos, denoise=clean, match_mode=mode, weights=weights)


#: average cells (rows x key events) up to which classify_many stays in one process
SMALL_CELLS = 64

#: the batch a forked worker reads (inherited from the parent, never pickled)
_BATCH: tuple[list[SEC], Any, bool, bool | None, str | None, Any] = ([], None, True, None, None, None)


def _classify_range(bounds: tuple[int, int]) -> list[Classification]:
    """Worker (fork): classify items [a, b) of the inherited batch."""
    items, models, protos, clean, mode, weights = _BATCH
    return [classify(s, models, prototypes=protos, denoise=clean, match_mode=mode, weights=weights)
            for s in items[bounds[0]:bounds[1]]]


def classify_many(secs: Iterable[SecSource], models: Mapping[str, SEC] | Sequence[Any] | None = None, *,
                  workers: int = 1, prototypes: bool = True, denoise: bool | None = None,
                  chunksize: int | None = None, match_mode: str | None = None, weights: Any = None
                  ) -> list[Classification]:
    """:func:`classify` over many SECs, in order; ``workers > 1`` uses that many processes.

    Worth it for large SECs (MANIAC recordings: about 2x on 2 cores); for
    tiny ones (on average at most :data:`SMALL_CELLS` cells) shipping the
    results back costs more than classifying them, so they are done in this
    process whatever ``workers`` says. Models are read once
    (:func:`sec_format.recognition.models.read_model`), not per SEC.
    """
    secs = as_secs(secs, "classify_many", "secs")
    global _BATCH
    items = list(secs)
    if models is not None:
        models = _learned_models(models, None)
    if workers is None or workers < 1:
        workers = os.cpu_count() or 1
    small = sum(len(s.rows) * s.n_events for s in items) <= SMALL_CELLS * len(items)
    if workers == 1 or len(items) < 16 or small:
        return [classify(s, models, prototypes=prototypes, denoise=denoise, match_mode=match_mode, weights=weights)
                for s in items]
    import multiprocessing as mp

    from ..core.pools import pool as make_pool

    _prototypes()  # load the ontology once, before the workers fork
    chunk = chunksize or max(1, len(items) // (workers * 4))
    if "fork" in mp.get_all_start_methods():
        _BATCH = (items, models, prototypes, denoise, match_mode, weights)
        try:
            with make_pool(mp.get_context("fork"), workers) as pool:
                parts = pool.map(_classify_range, [(a, min(a + chunk, len(items))) for a in range(0, len(items), chunk)])
        finally:
            _BATCH = ([], None, True, None, None, None)
        return [c for part in parts for c in part]
    from ..core.document import dumps

    sent: Any = None
    if models is not None:
        sent = [dumps(m.to_sec()) for m in models]
    with make_pool(mp.get_context("spawn"), workers) as pool:
        return pool.map(_classify_text, [(dumps(s), sent, prototypes, denoise, match_mode, weights) for s in items],
                        chunksize=chunk)


def instantiation_matrix(workers: int = 1) -> tuple[list[str], list[str], Any]:
    """Similarity matrix of the prototypes of the ontology's instantiations (the paper's Fig. 9).

    Returns (instantiation names, their goal categories, matrix), ordered by
    goal category (r, d, b, t, h, c) and then by table order.
    """
    from .similarity import similarity_matrix

    onto = _onto()
    order = {g.name: k for k, g in enumerate(onto.goal_categories())}
    insts = sorted(onto.instantiations(), key=lambda i: (order.get(i.goal_category, 9), i.index))
    secs = [onto.prototype(i.name).sec for i in insts]
    return [i.name for i in insts], [i.goal_category for i in insts], similarity_matrix(secs, workers)
