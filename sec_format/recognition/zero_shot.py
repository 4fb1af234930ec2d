"""The zero-shot decision as a derivation from the ontology (issue 21, item 4).

Two halves, neither holding a table of its own:

* :func:`observe` reads what a primitive shows, in the vocabulary of the paper's Table I (SPEC section 3):
  which *changes* of the graph happen (a node appears touched by the hand, appears apart from it, appears
  and stays on what the hand acts on, disappears; an edge between objects forms or breaks), and how the
  hand uses a tool (:func:`sec_format.recognition.roles.tool_uses`: grasp goal 1 of the paper's section
  IV-D; a labelled tool is looked up among the ontology's primary tools).
* :func:`definitions` reads, for every instantiation the ontology defines, its *defining evidence*: the
  changes of its prototype SEC (found by running :func:`observe` on the prototype itself, so a new
  prototype needs no code), its typical tools (``sec:typicalTool``, Table III), whether it needs a
  container (``sec:requiresContainer``) and its grasp goals (``sec:graspGoal``; a hand-only action done with
  a tool has the grasp goal the ontology gives ``sec:HandToolAction``).

:func:`score` gives each instantiation a score from terms in [0, 1], each with the ontology statement (or
the paper's section) it reads; the decision is the best score, ties between goal categories broken by the
similarity of the primitive to the tied prototypes, near-ties reported, and a primitive whose changes no
prototype accounts for at least half of is *unsure*. docs/recognition.md ("The zero-shot score") has the
derivation and the figures.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

from ..core.model import SEC
from .cleaning import main_hand
from .motion import displaced, positions
from .roles import ToolUse, tool_uses

if TYPE_CHECKING:
    from ..ontology.access import Instantiation

__all__ = ["CHANGES", "Observation", "Definition", "Term", "Row", "Scores", "observe", "definitions", "score"]

#: the changes of a graph that decide a goal category (Table I, SPEC section 3), as :func:`observe` names them
CHANGES = ("node-appears-touched", "node-appears-apart", "node-appears-on", "node-disappears", "edge-forms",
           "edge-breaks")
#: the credit of a reading that is one of two (a new node staying on an object: a drawn line or a segment of
#: it, the binding problem of the paper's section II-A; an edge between objects the hand never touched; a
#: change the tool makes that the tracker cannot segment): half of a change seen for certain
HALF = 0.5
#: a score within this of the best is a near-tie
NEAR = 0.05
TABLE_I = "Table I of the paper (SPEC section 3)"


@dataclass(frozen=True)
class Observation:
    """What one primitive shows: per change (:data:`CHANGES`) the words for each instance and its credit
    (1, or :data:`HALF` for an uncertain reading), the tools in use and the sentences that say why."""

    hand: str
    touched: str
    first: int
    changes: Mapping[str, tuple[str, ...]]
    credit: Mapping[str, float]
    uses: tuple[ToolUse, ...] = ()
    #: the tools in use (by id) -> the ontology's primary tool their label names, None when it names none
    tools: Mapping[str, str | None] = field(default_factory=dict)
    #: whether a tool works on something in a container (:attr:`ToolUse.container`)
    container: str | None = None
    #: whether the hand (or another) holds the object a tool is brought to (:attr:`ToolUse.held`)
    held: ToolUse | None = None
    reasons: tuple[str, ...] = ()
    sources: tuple[str, ...] = ()


def _stays_on(x: str, sec: SEC, pres: Mapping[str, str], start: int, candidates: Iterable[str]) -> str | None:
    """The object among ``candidates``, there before ``x`` appears, that ``x`` touches at every key event at
    which both are present from its appearance to the end; None if there is none.

    Such a new node is either a line drawn on that object (the ontology's Draw: the new node stays on the
    surface, unlike the pieces of a destroy, which come apart: row ``1-2: A A N N`` of the fundamental
    Destroy and Break graphs) or the same object seen as two segments (the binding problem, paper section
    II-A: whether two touching entities are one node or two rests on the observer).
    """
    p = pres[x]
    at = p.find("1", start)
    for y in candidates:
        if y == x or "1" not in pres[y][start:at] or not sec.has_row(x, y):
            continue
        rel = sec.row(x, y)
        both = [rel[k] for k in range(at, len(p)) if rel[k] != "A"]
        if both and all(c == "T" for c in both):
            return y
    return None


def _arrows(rel: str) -> str:
    """A row as its sequence of distinct relations: ``NTTN`` -> ``N→T→N``."""
    out = [rel[0]]
    for c in rel[1:]:
        if c != out[-1]:
            out.append(c)
    return "→".join(out)


def observe(sec: SEC, hand: str | None = None) -> Observation | str:
    """What the primitive of ``hand`` (the main hand by default) shows, or why nothing can be read (no hand,
    or the hand touches nothing: a sentence).

    Rows of other hands, background rows and rows that never change show nothing. A node *appears* when it
    is first seen between the hand's first touch and the key event after its release (presence read from
    the first key event the hand is in view), touched when the hand or a tool it holds touches it; it
    *disappears* when the hand never touched it and it is last seen between the first touch and the release
    (a segment the hand held is lost, not hidden). A new node that stays on an object the hand acts on is a
    drawn line or a segment of that object (credit :data:`HALF`); where positions exist and that object
    moves with the hand, it is a segment (common fate) and no change. Nodes that appear and vanish again
    and edges that form and break again (flicker) are no change.
    """
    hand = hand or main_hand(sec)
    if hand is None:
        return "no node has the role hand: the rules of a primitive cannot apply"
    hands = set(sec.hands)
    background = {x.id for x in sec.nodes if x.role == "background"}
    hand_rows = {(r.pair[1] if r.pair[0] == hand else r.pair[0]): r.relations
                 for r in sec.rows if hand in r.pair and not (set(r.pair) - {hand}) & hands}
    first = min((rel.find("T") for rel in hand_rows.values() if "T" in rel), default=-1)
    if first < 0:
        return f"the hand {hand} touches nothing"
    at_first = [x for x, rel in hand_rows.items() if rel[first] == "T"]
    touched = max(at_first, key=lambda x: (hand_rows[x].count("T"), -at_first.index(x)))
    handled = {x for x, rel in hand_rows.items() if "T" in rel}
    uses = tool_uses(sec, hand)
    # a primary tool in the hand takes the hand's place (SPEC 2): what it touches while held counts as touched.
    # A tool by its label that the hand never uses as one (grasp goal 1) but puts somewhere or lifts off
    # something is the object moved (grasp goals 3 and 2): its edges decide like any object's
    # (when the hand holds both objects of a use, either may be the tool: the label says which)
    used = {u.tool for u in uses} | {u.target for u in uses if u.held}
    tools = {x for x in tool_ids(sec) if x in handled
             and (x in used or not any(r.changes for r in sec.rows if x in r.pair and not set(r.pair) & hands))}
    reach: set[str] = set()
    for r in sec.rows:
        for t in tools:
            if t in r.pair:
                y = r.pair[1] if r.pair[0] == t else r.pair[0]
                held = hand_rows[t]
                if y not in hands and any(c == "T" and held[k] == "T" for k, c in enumerate(r.relations)):
                    reach.add(y)
    # a tool found by its use (no label) reaches what it touches while held from its first use on: a node that
    # appears then, touching it, is a piece of what it works on (in the fundamental Destroy graph the pieces
    # appear after the touch; a node uncovered before the held object touches anything is not one)
    since: dict[str, int] = {}
    for u in uses:
        since[u.tool] = min(since.get(u.tool, u.start), u.start)
    for r in sec.rows:
        for t, k0 in since.items():
            if t in r.pair and t not in tools:
                y = r.pair[1] if r.pair[0] == t else r.pair[0]
                if y not in hands and any(c == "T" and hand_rows[t][k] == "T" for k, c in enumerate(r.relations)
                                          if k >= k0):
                    reach.add(y)
    pres = sec.presence()
    objects = [x.id for x in sec.nodes if x.id not in hands and x.id not in background]
    start = max(pres[hand].find("1"), 0) if hand in pres else 0
    last = max((rel.rfind("T") for rel in hand_rows.values()), default=first)
    acted_on = [x for x in objects if x in handled or x in reach]
    appear = tuple(x for x in objects if pres[x][start] == "0" and pres[x][-1] == "1"
                   and first <= pres[x].find("1", start) <= last + 1)
    vanish = tuple(x for x in objects if pres[x][start] == "1" and pres[x][-1] == "0" and x not in handled
                   and first <= pres[x].rfind("1") <= last)
    lines: dict[str, str] = {}
    parts: dict[str, str] = {}
    pos: list[dict[str, tuple[float, float, float]]] | None = None
    for x in appear:
        on = _stays_on(x, sec, pres, start, acted_on)
        if on is None:
            continue
        if pos is None:
            pos = positions(sec)[0] if sec.annotations else []
        # Draw moves the hand (or a pen) *on* a surface (the ontology's definition): the surface stays in
        # place. A new node that stays on an object the hand carries or pushes moves with it (common fate,
        # the moving-together reading of the enriched relations): a segment of that object, not a line
        if pos and displaced(pos, on, hand, first, pres[x].find("1", start)):
            parts[x] = on
        else:
            lines[x] = on
    appear = tuple(x for x in appear if x not in lines and x not in parts)
    pieces = tuple(x for x in appear if (x in handled or x in reach))
    formed: list[str] = []
    broken: list[str] = []
    unrelated: list[str] = []
    for r in sec.rows:
        a, b = r.pair
        if a in hands or b in hands or a in background or b in background or a in tools or b in tools:
            continue
        s, e = r.relations[0], r.relations[-1]
        if s == e or "A" in (s, e):
            continue
        name = f"{a}-{b}"
        if not ({a, b} & (handled | reach)):
            unrelated.append(name)
            continue
        (formed if e == "T" else broken).append(name)
    changes: dict[str, tuple[str, ...]] = {
        "node-appears-touched": tuple(f"node {x} appears and the hand touches it" for x in pieces),
        "node-appears-apart": tuple(f"node {x} appears apart from the hand" for x in appear if x not in pieces),
        "node-appears-on": tuple(f"node {x} appears on {y} and stays on it (a drawn line, or {y} seen as two "
                                 "segments)" for x, y in sorted(lines.items())),
        "node-disappears": tuple(f"node {x} disappears" for x in vanish),
        "edge-forms": tuple(f"edge {p} forms" for p in formed),
        "edge-breaks": tuple(f"edge {p} breaks" for p in broken),
    }
    # a new node staying on an object is one of two readings (Draw's line, or a segment of that object): alone
    # it is what Draw's prototype shows; beside another change it counts half (it may be no change at all)
    alone = [k for k, v in changes.items() if v] == ["node-appears-on"]
    credit = {k: (HALF if k == "node-appears-on" and not alone else 1.0) for k, v in changes.items() if v}
    if not credit and unrelated:
        # edges changed only between objects the hand never touched: a weaker reading
        for p in unrelated:
            kind = "edge-forms" if sec.row(*p.split("-", 1))[-1] == "T" else "edge-breaks"
            changes[kind] += (f"edge {p} {kind.split('-')[1]} (objects the hand did not touch)",)
            credit[kind] = HALF
    reasons = [f"the hand {hand} first touches {touched} at key event {first}"]
    reasons += [f"row {r.pair[0]}-{r.pair[1]}: {_arrows(r.relations)}" for r in sec.rows if r.changes]
    cited: tuple[str, ...] = ()
    if parts:
        reasons.append("new nodes that stay on an object the hand moves (" + "; ".join(
            f"{x} on {y}" for x, y in sorted(parts.items())) + ") move with it: segments of it, no drawn line "
            "(Draw's surface stays in place)")
        cited = (source("Draw"), "moving together: Ziaeetabar et al. 2017")
    # a labelled tool counts as in use when it touches something while held (or is used as a tool)
    named = {t: tool_name(sec.node(t).label) for t in sorted(tools)} if reach else {}
    named.update({u.tool: tool_name(sec.node(u.tool).label) for u in uses if u.tool not in named})
    container = next((u.container for u in uses if u.container is not None), None)
    on_held = next((u for u in uses if u.held), None)
    return Observation(hand, touched, first, {k: v for k, v in changes.items() if v}, credit, tuple(uses),
                       named, container, on_held, tuple(reasons), cited)


# ----------------------------------------------------------------- what the ontology defines
@dataclass(frozen=True)
class Definition:
    """What the ontology says an instantiation shows (or a goal category, when it has none): the changes of
    its prototype SEC, its typical tools, whether it needs a container, its grasp goals."""

    name: str
    goal_category: str
    prototype: str
    changes: frozenset[str]
    tools: frozenset[str] = frozenset()
    requires_container: bool = False
    grasp_goals: frozenset[str] = frozenset()
    #: the ontology's definition of the instantiation (the explanation quotes it)
    definition: str = ""
    #: ``prototype: its definition``, the source of the ``changes`` term
    prototype_source: str = ""


def _onto() -> Any:
    from ..ontology import access

    return access


#: (the ontology store the cache was read from, what was read): a reloaded ontology is read again
_READ: dict[str, tuple[Any, Any]] = {}


def _cached(key: str, build: Any) -> Any:
    """``build()`` once per loaded ontology (:func:`sec_format.ontology.access.store`), so that an ontology
    extended at run time (a test's temporary instantiation) is read afresh."""
    st = _onto().store()
    hit = _READ.get(key)
    if hit is not None and hit[0] is st:
        return hit[1]
    value = build()
    _READ[key] = (st, value)
    return value


def source(name: str) -> str:
    """``name: definition`` of a prototype, instantiation or goal category of the ontology ('' without it)."""
    def build() -> dict[str, str]:
        o = _onto()
        out = {p.name: p.definition for p in o.prototypes()}
        out.update({g.name: g.definition for g in o.goal_categories()})
        out.update({i.name: i.definition for i in o.instantiations()})
        return out

    try:
        defs = _cached("sources", build)
    except (ImportError, OSError, ValueError):
        return ""
    return f"{name}: {defs[name]}" if name in defs else ""


def tool_name(label: str | None) -> str | None:
    """The ontology's primary tool a node label names (``Chopper`` -> ``cleaver``), None if none."""
    if not label:
        return None
    try:
        names = _cached("tools", lambda: dict(_onto().tool_names()))
    except (ImportError, OSError, ValueError, KeyError):
        return None
    return names.get(label.strip().lower())


def tool_ids(sec: SEC) -> set[str]:
    """Nodes that are tools: role ``tool``, or an object labelled with a primary tool of the ontology."""
    out = {x.id for x in sec.nodes if x.role == "tool"}
    out.update(x.id for x in sec.nodes if x.role == "object" and tool_name(x.label) is not None)
    return out


def _hand_tool_grasps() -> dict[str, frozenset[str]]:
    """Type -> the grasp goals of a class the ontology defines as that type with a tool (``sec:HandToolAction``
    = HandOnlyAction and usesTool some PrimaryTool, grasp goal 1): what a hand-only action done with a tool
    grasps for."""
    rows = _onto().query("""SELECT ?t ?g WHERE { ?c sec:graspGoal ?g ;
                                owl:equivalentClass/owl:intersectionOf/rdf:rest*/rdf:first ?t .
                                ?t sec:taxonomyLevel sec:TypeLevel }""")
    out: dict[str, set[str]] = {}
    for r in rows:
        out.setdefault(_onto().local_name(r["t"]), set()).add(_onto().local_name(r["g"]))
    return {k: frozenset(v) for k, v in out.items()}


def _build_definitions() -> tuple[Definition, ...]:
    o = _onto()
    protos = o.prototypes()
    by_inst: dict[str, Any] = {}
    for p in protos:
        for i in p.instantiations:
            by_inst.setdefault(i, p)
    generic = {p.goal_category: p for p in protos if not p.instantiations and not p.with_background}
    changes: dict[str, frozenset[str]] = {}
    for p in protos:
        seen = observe(p.sec)
        changes[p.name] = frozenset(seen.changes) if isinstance(seen, Observation) else frozenset()
    grasps = _hand_tool_grasps()
    out = []
    insts: list[Instantiation] = o.instantiations()
    for i in insts:
        p = by_inst.get(i.name) or generic.get(i.goal_category)
        if p is None:
            continue
        gg = set(grasps.get(i.type, ())) if i.tools else set()
        if i.grasp_goal:
            gg.add(i.grasp_goal)
        out.append(Definition(i.name, i.goal_category, p.name, changes[p.name], frozenset(i.tools),
                              bool(i.requires_container), frozenset(gg), i.definition,
                              f"{p.name}: {p.definition}" if p.definition else p.name))
    have = {d.goal_category for d in out}
    for g, p in generic.items():  # a goal category without instantiations is scored by its own prototype
        if g not in have:
            out.append(Definition(g, g, p.name, changes[p.name],
                                  prototype_source=f"{p.name}: {p.definition}" if p.definition else p.name))
    return tuple(out)


def definitions() -> tuple[Definition, ...]:
    """The defining evidence of every instantiation of the ontology (read once per loaded ontology)."""
    return _cached("definitions", _build_definitions)  # type: ignore[no-any-return]


def _tool_grasp() -> str:
    """The grasp goal of grasping a tool to use it (grasp goal 1: ``sec:HandToolAction``'s ``sec:graspGoal``)."""
    found = sorted({g for gs in _cached("grasps", _hand_tool_grasps).values() for g in gs})
    return found[0] if found else "ToolUseGrasp"


# ----------------------------------------------------------------- the score
@dataclass(frozen=True)
class Term:
    """One term of a score: its name, value in [0, 1] and the ontology statement (or paper) it reads."""

    name: str
    value: float
    sources: tuple[str, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"term": self.name, "value": round(self.value, 4), "sources": list(self.sources)}


@dataclass(frozen=True)
class Row:
    """The score of one instantiation: its terms and the total (see :func:`score`)."""

    name: str
    goal_category: str
    prototype: str
    terms: tuple[Term, ...]
    total: float

    def to_dict(self) -> dict[str, Any]:
        return {"instantiation": self.name, "goal_category": self.goal_category, "prototype": self.prototype,
                "score": round(self.total, 4), "terms": [t.to_dict() for t in self.terms]}


@dataclass(frozen=True)
class Scores:
    """The score table of one primitive, best first, and what it decides."""

    rows: tuple[Row, ...]
    goal_category: str | None
    score: float
    #: the best rows of the decided goal category (all of its instantiations when they tie)
    best: tuple[str, ...]
    #: goal categories tied with the decided one (broken by the similarity to their prototypes) or within
    #: :data:`NEAR` of it, with their best score
    ties: tuple[tuple[str, float], ...] = ()
    near: tuple[tuple[str, float], ...] = ()
    unsure: bool = False
    #: the changes the hidden reading adds (a tool's change the tracker cannot segment) and its source
    hidden: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()


def _hidden(seen: Observation, defs: Sequence[Definition]) -> tuple[dict[str, float], tuple[str, ...], str, str]:
    """Changes a tool in use makes that the tracker may not segment (credit :data:`HALF`), when the graph
    shows none: (changes, sources, the reason in words, what it rests on).

    Pieces that stay where the tool works are seen as one segment with the object (the binding problem,
    paper section II-A), so the change that defines the tool's typical instantiations (their prototype's) may
    be there unseen. A tool named by its label: the changes of its typical instantiations' prototypes
    (``sec:typicalTool``), unless it works in a container (what needs one is a change of place). A tool of no
    known label brought to an object held in place, in no container: the change of a tool on what it is
    brought to, a new node it touches (the pieces; goal category r, which changes the touched object's place,
    cannot be one held in place).
    """
    if seen.changes or not seen.uses and not seen.tools or seen.container is not None:
        return {}, (), "", ""
    named = sorted({t for t in seen.tools.values() if t})
    if named:
        typical = [d for d in defs if d.tools & set(named)]
        got = sorted({c for d in typical for c in d.changes})
        if not got:
            return {}, (), "", ""
        which = ", ".join(dict.fromkeys(d.name for d in typical))
        return ({c: HALF for c in got}, (f"sec:typicalTool of {which} (Table III)",
                                         "the binding problem: paper section II-A"),
                f"the hand uses {', '.join(t for t in seen.tools if seen.tools[t])} ({', '.join(named)}), the "
                f"typical tool of {which}: their prototype's change may be there unseen ({', '.join(got)})",
                f"tool {', '.join(named)}")
    u = seen.held
    if u is None:
        return {}, (), "", ""
    return ({"node-appears-touched": HALF},
            ("grasp goal 1, grasp a tool to use it: paper section IV-D", source("Rearrange"), source("Destroy"),
             "the binding problem: paper section II-A"),
            f"the hand holds {u.target} while it brings {u.tool} to it and takes it away (key events "
            f"{u.start}-{u.stop}), in no container: a tool working on a held object; its pieces may be there "
            "unseen (node-appears-touched)", f"{u.tool} used on the held {u.target}")


def _changes_term(observed: Mapping[str, float], d: Definition) -> float:
    """How well the prototype's changes account for the observed ones: the credit of the observed changes
    the prototype has, over the prototype's changes plus the credit of the observed ones it lacks (1 when
    neither changes anything: the rearrange graph)."""
    if not observed and not d.changes:
        return 1.0
    matched = sum(w for c, w in observed.items() if c in d.changes)
    return matched / (len(d.changes) + sum(w for c, w in observed.items() if c not in d.changes))


def score(seen: Observation, sec: SEC | None = None) -> Scores:
    """Every instantiation of the ontology scored on the observation, best first.

    Terms (each in [0, 1], with its source):

    * ``changes``: how well the changes of the instantiation's prototype SEC account for the observed
      changes (:func:`_changes_term`; the prototype, Table I);
    * ``tool`` (when a tool is in use): 1 when the instantiation's typical tools (``sec:typicalTool``)
      include the tool's, or the tool has no known label and the instantiation has typical tools, else 0;
    * ``container`` (when a tool is in use): 1 when a container is seen and the instantiation needs one
      (``sec:requiresContainer``) or none is seen and it needs none, else 0;
    * ``grasp`` (when a tool is in use): 1 when grasping a tool to use it (grasp goal 1) is among the
      instantiation's grasp goals (``sec:graspGoal``), else 0.

    The total is ``changes * (1 + mean(other terms)) / 2`` (only ``changes`` when no tool is in use): the
    prototype says what kind of manipulation it is, and a tool "changes the action in quantity, not in kind"
    (the ontology's definition of a primary tool), so the tool's terms order the instantiations of a kind
    and cannot make a kind of one whose changes are not seen; the three tool terms weigh the same. The best
    total decides; goal categories tied with it are told apart by the similarity of ``sec`` to their best
    rows' prototypes (:func:`sec_format.recognition.similarity.similarity`, when ``sec`` is given).
    """
    defs = definitions()
    observed = dict(seen.credit)
    hidden, hidden_src, why, _ = _hidden(seen, defs)
    notes: list[str] = [why] if why else []
    observed.update(hidden)
    named = frozenset(t for t in seen.tools.values() if t)
    tooled = bool(seen.uses or named)  # a tool of no known label that is used on nothing says nothing
    rows = _rows(defs, tuple(sorted(observed.items())), tuple(hidden_src), tooled, named, seen.container is not None)
    if not rows:
        return Scores((), None, 0.0, (), notes=tuple(notes))
    top = rows[0].total
    per_goal: dict[str, Row] = {}
    for r in rows:
        per_goal.setdefault(r.goal_category, r)
    tied = [g for g, r in per_goal.items() if r.total >= top - 1e-9]
    goal = tied[0]
    ties: tuple[tuple[str, float], ...] = ()
    if len(tied) > 1:
        sims = {g: _similarity(sec, per_goal[g].prototype) for g in tied} if sec is not None else {}
        goal = max(tied, key=lambda g: (sims.get(g, 0.0), -tied.index(g)))
        ties = tuple((g, per_goal[g].total) for g in tied if g != goal)
        listed = ", ".join(f"{g} ({per_goal[g].total:.2f}; prototype {per_goal[g].prototype}"
                           + (f", similarity {sims[g]:.0%}" if g in sims else "") + ")" for g in tied)
        how = f"the most similar prototype decides, {goal}" if sims else f"{goal}, the first in the ontology's order"
        notes.append(f"tied: {listed}: {how}")
    near = tuple((g, r.total) for g, r in per_goal.items() if g not in tied and r.total >= top - NEAR)
    best_changes = max(r.terms[0].value for r in rows if r.goal_category == goal)
    best = tuple(r.name for r in rows if r.goal_category == goal and r.total >= top - 1e-9)
    return Scores(tuple(rows), goal, top, best, ties, near, best_changes < HALF, tuple(hidden), tuple(notes))


#: the score rows by what they depend on (the observation's changes and tools), per loaded ontology
_ROWS: dict[tuple[Any, ...], list[Row]] = {}
_ROWS_FOR: list[Any] = [None]


def _rows(defs: tuple[Definition, ...], observed_items: tuple[tuple[str, float], ...], hidden_src: tuple[str, ...],
          tooled: bool, named: frozenset[str], boxed: bool) -> list[Row]:
    """The rows of :func:`score`, best first (memoised: many primitives show the same changes and tools)."""
    if _ROWS_FOR[0] is not defs:
        _ROWS.clear()
        _ROWS_FOR[0] = defs
    key = (observed_items, hidden_src, tooled, named, boxed)
    hit = _ROWS.get(key)
    if hit is not None:
        return hit
    observed = dict(observed_items)
    grasp = _tool_grasp() if tooled else ""
    rows: list[Row] = []
    for d in defs:
        terms = [Term("changes", _changes_term(observed, d), (d.prototype_source, TABLE_I, *hidden_src))]
        if tooled:
            if named:
                t = 1.0 if d.tools & named else 0.0
                why_t = f"sec:typicalTool of {d.name}: {', '.join(sorted(d.tools)) or 'none'} (Table III)"
            else:
                t = 1.0 if d.tools else 0.0
                why_t = (f"sec:typicalTool of {d.name}: {', '.join(sorted(d.tools)) or 'none'} (Table III; a tool "
                         "found by its use, grasp goal 1: paper section IV-D)")
            terms.append(Term("tool", t, (why_t,)))
            c = 1.0 if boxed == d.requires_container else 0.0
            terms.append(Term("container", c, (f"sec:requiresContainer of {d.name}: "
                                               f"{'true' if d.requires_container else 'false'}",)))
            g = 1.0 if grasp in d.grasp_goals else 0.0
            terms.append(Term("grasp", g, (f"sec:graspGoal of {d.name}: {', '.join(sorted(d.grasp_goals)) or 'none'}"
                                           f" (paper section IV-D; {grasp}: sec:HandToolAction)",)))
        others = [x.value for x in terms[1:]]
        total = terms[0].value * (1 + sum(others) / len(others)) / 2 if others else terms[0].value
        rows.append(Row(d.name, d.goal_category, d.prototype, tuple(terms), total))
    rows.sort(key=lambda r: -r.total)
    if len(_ROWS) > 4096:
        _ROWS.clear()
    _ROWS[key] = rows
    return rows


def _similarity(sec: SEC, prototype: str) -> float:
    """The similarity of ``sec`` to a prototype of the ontology (0 when the similarity cannot be computed)."""
    try:
        from .similarity import similarity

        p = _onto().prototype(prototype)
        return float(similarity(sec, p.sec, mode="relations").similarity)
    except (ImportError, ValueError, KeyError):
        return 0.0


def table_lines(rows: Sequence[Mapping[str, Any]], shown: int = 8) -> list[str]:
    """The score table (rows as :meth:`Row.to_dict` gives them, best first) as text: each scored row with its
    terms and the numbers of their sources, the rows scored 0 in one line, then the sources numbered
    (``sec classify --explain``)."""
    if not rows:
        return []
    numbers: dict[str, int] = {}

    def cite(sources: Sequence[str]) -> str:
        return ",".join(str(numbers.setdefault(s, len(numbers) + 1)) for s in sources)

    tooled = len(rows[0]["terms"]) > 1
    form = "changes x (1 + mean of tool, container, grasp) / 2" if tooled else "changes"
    out = [f"zero-shot score per instantiation (total = {form}; [n]: the sources below):"]
    scored = [r for r in rows if r["score"] > 0]
    for r in scored[:shown]:
        terms = ", ".join(f"{t['term']} {t['value']:.2f} [{cite(t['sources'])}]" for t in r["terms"])
        out.append(f"  {r['instantiation']} ({r['goal_category']}, {r['prototype']}) {r['score']:.2f}: {terms}")
    rest = [r for r in rows if r not in scored[:shown]]
    if rest:
        out.append(f"  {len(rest)} more" + (" scored 0" if all(r["score"] == 0 for r in rest) else
                                            f" scored {max(r['score'] for r in rest):.2f} or less")
                   + ": " + ", ".join(r["instantiation"] for r in rest))
    out.extend(f"  [{n}] {s}" for s, n in numbers.items())
    return out
