"""Recognition with learned models that holds on unseen recordings: model files, evidence, matching.

A *model file* is a SEC document (the class's model SEC, learned by Fig. 8
step 5B) whose ``meta["recognition"]`` says how it was made and holds what
matching needs besides the chain (docs/learning.md, "Model files"):

* ``format``/``version``/``method``: :data:`MODEL_FORMAT`, :data:`MODEL_VERSION`, :data:`METHOD`;
* ``preparation``: whether the observations were cleaned (:func:`sec_format.recognition.cleaning.prepare`)
  and with which parameters, the similarity mode of matching, and the label treatment (``labels``: false
  when the object labels were stripped, ``sec learn --no-labels``). :func:`match` prepares
  what it classifies the same way;
* ``goal_category``: the class's goal category in the ontology;
* ``clusters``: further model SECs when the observations disagree (robust learning:
  a second group of at least two similar observations gets a model of its own);
* ``outliers``: observations far from the rest, set aside from the model SECs and reported;
* ``exemplars``: every observation as prepared (informative rows), with its object roles,
  durations and enriched spatial relations (:mod:`sec_format.recognition.enriched`; from version 3), for the
  nearest-neighbour and spatial evidence;
* ``roles``: per role of the model (``tool``, ``object``: the main object,
  ``second``: the object it is combined with) the eligible object labels
  with the number of observations they were seen in (Fig. 8 step 5A);
* ``durations``: per anchor interval, the log-duration mean and spread over the observations
  and whether they are consistent enough to be evidence.

Matching a SEC to a set of models computes, per class, the evidence (:class:`Evidence`): the best
model SEC's similarity, the similarities of the nearest exemplars, the log-probability of the input's
object labels per role, the log predictive probability of its durations (Student-t) and the
enriched-relation similarity. :func:`calibrate` learns how to combine them from the models' own
exemplars (leave-one-out: training data only): a conditional logit (:class:`Combination`, one
coefficient per feature shared by all classes, L2-regularised, its strength chosen by an inner
cross-validation of the held-out log-likelihood, robust to a few odd rows) whose scores are class
probabilities. The first method, a grid of linear weights picked by accuracy (:class:`Weights`,
:func:`choose_weights`, ``calibrate(..., method="grid")``), stays available; without calibration
:data:`DEFAULT_WEIGHTS` are used. Step 5B alone stays available: ``robust=False``
learns one model from all observations, seeded by the first (the paper).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .cleaning import DENOISE_DEFAULTS, LEARNING_DENOISE, is_vision_derived, main_hand, prepare
from ..core.errors import Diagnostic, InvalidSEC, Location, SecError, Severity
from ..core.model import SEC, Node, Row
from .roles import role_nodes as _role_nodes
from ..core.inputs import SecSource, as_sec, as_secs

__all__ = [
    "MODEL_FORMAT", "MODEL_VERSION", "METHOD", "ROLES", "DEFAULT_WEIGHTS", "WEIGHT_GRID",
    "Preparation", "Weights", "Evidence", "ModelMatch", "LearnedModel",
    "learn_model", "read_model", "match", "calibrate", "choose_weights", "object_roles", "durations",
    "strip_labels", "goal_category_of", "model_label", "label_stems", "spatial_of", "SPATIAL_GRID",
    "FEATURES", "REGULARISATION_GRID", "Combination", "Combiner", "features", "fit_combination",
    "merge_models", "by_class", "with_zero_shot", "TIME_WIDE",
]

MODEL_FORMAT = "sec-model"
#: version 1: files from before model files recorded their preparation (no ``meta["recognition"]``)
#: version 2: no enriched spatial relations in the exemplars (they load; the spatial evidence is then neutral)
MODEL_VERSION = 3
METHOD = "robust-exemplars-2"
#: the roles of a model SEC whose eligible object labels are learned
ROLES = ("tool", "object", "second")


# ------------------------------------------------------------------ preparation
@dataclass(frozen=True)
class Preparation:
    """How observations are prepared before learning and matching (recorded in every model file)."""

    #: None: clean what is vision-derived (:func:`sec_format.recognition.cleaning.is_vision_derived`)
    clean: bool | None = True
    params: Mapping[str, Any] = field(default_factory=lambda: dict(LEARNING_DENOISE))
    match_mode: str = "events"
    #: the label treatment: False strips the object labels first (:func:`strip_labels`; ``sec learn
    #: --no-labels``), so the model learns and matches on structure alone, its input stripped alike
    labels: bool = True

    def cleans(self, sec: SEC) -> bool:
        return is_vision_derived(sec) if self.clean is None else self.clean

    def apply(self, sec: SEC) -> SEC:
        if not self.labels:
            sec = strip_labels(sec)
        return prepare(sec, clean=True, **dict(self.params or DENOISE_DEFAULTS)) if self.cleans(sec) else prepare(sec)

    @property
    def key(self) -> str:
        import json

        return json.dumps(self.to_dict(), sort_keys=True)

    def to_dict(self) -> dict[str, Any]:
        return {"clean": self.clean, "denoise": dict(self.params) if self.clean is not False else None,
                "match_mode": self.match_mode, "labels": self.labels}

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Preparation":
        """A recorded preparation; files from before the label treatment was recorded used the labels."""
        clean = d.get("clean")
        labels = d.get("labels", True)
        if not isinstance(labels, bool):
            raise ValueError(f"labels must be true or false, not {labels!r}")
        params = dict(d.get("denoise") or DENOISE_DEFAULTS)
        if d.get("denoise"):
            params.setdefault("hold", False)  # recorded before contact losses were bridged: they were not
        return cls(None if clean is None else bool(clean), params, str(d.get("match_mode", "events")), labels)

    @classmethod
    def for_inputs(cls, secs: Sequence[SEC], clean: bool | None = None, match_mode: str = "events",
                   labels: bool = True) -> "Preparation":
        """Cleaning as asked, else on when any input is vision-derived (MANIAC); the label treatment as asked."""
        on = any(is_vision_derived(s) for s in secs) if clean is None else clean
        return cls(on, dict(LEARNING_DENOISE), match_mode, labels)


def strip_labels(sec: SEC) -> SEC:
    """``sec`` without object labels (labels of the body, Hand and Arm, stay; tools become objects): for
    figures without labels, as for users whose segments carry none."""
    from .cleaning import BODY_LABELS

    nodes = tuple(n if n.role == "hand" or (n.label or "").strip().lower() in BODY_LABELS
                  else Node(n.id, "object" if n.role == "tool" else n.role, None) for n in sec.nodes)
    return sec.replace(nodes=nodes)


# ------------------------------------------------------------------ objects, roles and durations
def object_roles(sec: SEC) -> dict[str, str | None]:
    """Role -> object label (None: the role is filled by an unlabelled node) in a prepared SEC
    (an exemplar's stored ``meta["roles"]``)."""
    stored = (sec.meta or {}).get("roles")
    if isinstance(stored, Mapping):
        return {str(k): (None if v is None else str(v)) for k, v in stored.items()}
    return {role: sec.node(x).label for role, x in _role_nodes(sec).items()}


def _times(sec: SEC) -> list[float] | None:
    if sec.events and all(e.time is not None for e in sec.events):
        return [float(e.time) for e in sec.events]  # type: ignore[arg-type]
    if sec.events and all(e.frame is not None for e in sec.events):
        return [float(e.frame) for e in sec.events]  # type: ignore[arg-type]
    return None


def _contact(rel: str, t: Sequence[float]) -> float:
    """Total time of the T cells of a row (a cell lasts until the next key event)."""
    n = len(rel)
    return sum(t[min(k + 1, n - 1)] - t[k] for k in range(n) if rel[k] == "T")


def durations(sec: SEC) -> dict[str, float]:
    """Durations between anchors (seconds, else frames): ``hand``, how long the hand touches the main
    actor (its tool, else the main object); ``contact``, how long the tool (or the main object) touches
    the object it acts on. Absent when the SEC has no times or the roles are not filled (an exemplar's
    stored ``meta["durations"]``)."""
    stored = (sec.meta or {}).get("durations")
    if isinstance(stored, Mapping):
        return {str(k): float(v) for k, v in stored.items()}
    t = _times(sec)
    hand = main_hand(sec)
    if t is None or hand is None:
        return {}
    roles = _role_nodes(sec)
    actor = roles.get("tool") or roles.get("object")
    out: dict[str, float] = {}
    if actor is not None and sec.has_row(hand, actor):
        out["hand"] = _contact(sec.row(hand, actor), t)
    target = roles.get("object") if "tool" in roles else roles.get("second")
    if actor is not None and target is not None and sec.has_row(actor, target):
        out["contact"] = _contact(sec.row(actor, target), t)
    if out.get("hand", 0) > 0 and out.get("contact", 0) > 0:
        # unit-free: the share of the holding time in which the tool touches what it acts on (chopping: short
        # strokes, cutting: a long stroke); the same in seconds or frames, whatever the frame rate
        out["share"] = out["contact"] / out["hand"]
    return {k: v for k, v in out.items() if v > 0}


def spatial_of(sec: SEC) -> dict[str, str]:
    """The enriched spatial relations of a prepared SEC between its role nodes
    (:func:`sec_format.recognition.enriched.enriched_relations`; an exemplar's stored ``meta["spatial"]``)."""
    stored = (sec.meta or {}).get("spatial")
    if isinstance(stored, Mapping):
        return {str(k): str(v) for k, v in stored.items()}
    from .enriched import enriched_relations

    return enriched_relations(sec, _role_nodes(sec))


# ------------------------------------------------------------------ learning
@dataclass
class LearnedModel:
    """A model file in memory: the model SECs of one class and what matching needs."""

    label: str
    models: list[SEC]
    exemplars: list[SEC]
    preparation: Preparation
    goal_category: str | None = None
    roles: dict[str, dict[str, int]] = field(default_factory=dict)
    role_counts: dict[str, int] = field(default_factory=dict)
    durations: dict[str, dict[str, float]] = field(default_factory=dict)
    outliers: list[dict[str, Any]] = field(default_factory=list)
    observations: int = 0
    version: int = MODEL_VERSION
    learning: dict[str, Any] = field(default_factory=dict)
    #: where the model was read from (``sec classify --models`` sets the file), named by ``--explain``
    source: str | None = None
    #: the model files of one class pooled into this one (:func:`merge_models`); empty for a single file
    parts: tuple["LearnedModel", ...] = ()
    _groups: list[tuple[SEC, list[str | None]]] | None = field(default=None, repr=False, compare=False)
    _grouped: tuple[int, ...] = field(default=(), repr=False, compare=False)

    def exemplar_groups(self) -> list[tuple[SEC, list[str | None]]]:
        """Exemplars with the same comparison form, grouped (one similarity serves the group): (one of them,
        the ids of all); computed once."""
        now = tuple(id(e) for e in self.exemplars)
        if self._groups is None or self._grouped != now:
            from .similarity import encode

            groups: dict[Any, tuple[SEC, list[str | None]]] = {}
            for e in self.exemplars:
                enc = encode(e, mode=self.preparation.match_mode)
                key = (enc.codes.shape, enc.codes.tobytes(), enc.kinds.tobytes(), enc.has_hand)
                groups.setdefault(key, (e, []))[1].append(e.id)
            self._groups, self._grouped = list(groups.values()), now
        return self._groups

    @property
    def sec(self) -> SEC:
        """The main model SEC (the file's chain)."""
        return self.models[0]

    def model_names(self) -> list[str | None]:
        """Per model SEC (:attr:`models`) the file it comes from, ``FILE (cluster K)`` for a file's further
        clusters; None where no file is known."""
        out: list[str | None] = []
        for p in self.parts or (self,):
            out.extend(None if p.source is None else p.source + (f" (cluster {j + 1})" if j else "")
                       for j in range(len(p.models)))
        return out

    def to_sec(self) -> SEC:
        """The model file: the main model SEC with ``meta["recognition"]``."""
        meta = dict(self.sec.meta or {})
        meta["recognition"] = {
            "format": MODEL_FORMAT, "version": MODEL_VERSION, "method": METHOD,
            "preparation": self.preparation.to_dict(), "goal_category": self.goal_category,
            "observations": self.observations, "learning": self.learning,
            "clusters": [_compact(m) for m in self.models[1:]],
            "outliers": self.outliers,
            "roles": {r: {"observations": self.role_counts.get(r, 0), "labels": dict(v)} for r, v in self.roles.items()},
            "durations": self.durations,
            "exemplars": [_compact(e, with_evidence=True) for e in self.exemplars],
        }
        return self.sec.replace(meta=meta)


def _compact(sec: SEC, with_evidence: bool = False) -> dict[str, Any]:
    """A small JSON form of a SEC (nodes, rows), with its roles and durations for exemplars."""
    d: dict[str, Any] = {"id": sec.id, "nodes": [[n.id, n.role, n.label] for n in sec.nodes],
                         "rows": [[r.pair[0], r.pair[1], r.relations] for r in sec.rows]}
    if with_evidence:
        d["roles"] = object_roles(sec)
        d["durations"] = {k: round(v, 6) for k, v in durations(sec).items()}
        d["spatial"] = spatial_of(sec)
        if "zero_shot" in (sec.meta or {}):
            d["zero_shot"] = sec.meta["zero_shot"]
    return d


def _from_compact(d: Mapping[str, Any], where: str) -> SEC:
    try:
        nodes = [Node(str(i), str(r), None if lab is None else str(lab)) for i, r, lab in d["nodes"]]
        rows = [Row((str(a), str(b)), str(rel)) for a, b, rel in d["rows"]]
        meta = {k: d[k] for k in ("roles", "durations", "spatial", "zero_shot") if k in d}
        if meta.get("zero_shot") is not None and not isinstance(meta["zero_shot"], str):
            raise TypeError("zero_shot must be a goal category name or null")
        if "spatial" in meta and not (isinstance(meta["spatial"], Mapping)
                                      and all(isinstance(v, str) for v in meta["spatial"].values())):
            raise TypeError("spatial must map relation names to strings")
        return SEC(nodes, rows, id=d.get("id"), meta=meta)
    except (KeyError, TypeError, ValueError, AttributeError, SecError) as exc:
        raise InvalidSEC([Diagnostic("model-file", f"{where}: not a compact SEC ({exc})", Severity.ERROR,
                                     Location(path=tuple(where.split("."))))]) from None


#: similarities of pairs of SEC objects still alive (the objects are kept, so ids cannot be reused)
_SIM_MEMO: dict[tuple[int, int, str], tuple[SEC, SEC, float | None]] = {}
_SIM_MEMO_MAX = 200_000


def _similarity(a: SEC, b: SEC, mode: str) -> float:
    """The combined similarity in ``mode``, memoised per pair of objects (exemplars meet every test SEC of every
    fold of an evaluation)."""
    from .similarity import similarity_score

    return _memo(a, b, mode, lambda: similarity_score(a, b, mode=mode))  # type: ignore[return-value]


def _memo(a: SEC, b: SEC, tag: str, compute: Any) -> float | None:
    """``compute()`` for the pair of live objects ``a``, ``b`` under ``tag``, remembered."""
    key = (id(a), id(b), tag)
    hit = _SIM_MEMO.get(key)
    if hit is not None and hit[0] is a and hit[1] is b:
        return hit[2]
    value = compute()
    if len(_SIM_MEMO) >= _SIM_MEMO_MAX:
        _SIM_MEMO.clear()
    _SIM_MEMO[key] = (a, b, value)
    return value


def _mad_outliers(sims: np.ndarray, floor: float = 0.5, k: float = 2.5) -> np.ndarray:
    """Which values lie far below the rest: under ``median - k * 1.4826 * MAD`` (robust z) and under
    ``floor + (median - floor) / 2``, so that a tight class does not lose observations over small gaps."""
    med = float(np.median(sims))
    mad = float(np.median(np.abs(sims - med))) * 1.4826
    cut = min(med - k * max(mad, 0.02), floor + (med - floor) / 2 if med > floor else floor)
    return sims < cut


def _learn_one(secs: Sequence[SEC], label: str, mode: str, seed: str, **kw: Any) -> SEC:
    """Step 5B; without an explicit ``threshold`` it is lowered until some row stays (very noisy groups)."""
    from .learning import DEFAULT_THRESHOLD, learn

    explicit = "threshold" in kw
    th0 = kw.pop("threshold", DEFAULT_THRESHOLD)
    for th in ((th0,) if explicit else dict.fromkeys((th0, 0.3, 0.1, 0.0))):
        try:
            return learn(secs, label=label, threshold=th, mode=mode, seed=seed, **kw)
        except InvalidSEC:
            if explicit:
                raise
            continue
    raise InvalidSEC([Diagnostic("empty-model", f"no model could be learned for {label}", Severity.ERROR,
                                 Location())])


def learn_model(secs: Iterable[SecSource], label: str, *, goal_category: str | None = None, clean: bool | None = None,
                robust: bool = True, match_mode: str = "events", prepared: bool = False, learn_mode: str = "relations",
                labels: bool = True, zero_shot: Sequence[str | None] | None = None, **learn_kw: Any) -> LearnedModel:
    """The model of one class from its observations, with what robust matching needs.

    ``clean``: prepare with cleaning (default: when an input is vision-derived);
    ``prepared=True`` says the inputs are prepared already (``clean`` is then
    only recorded). ``robust=False`` is the paper's step 5B alone: one model
    SEC from all observations, seeded by the first. ``robust=True``: the
    observations least similar to the class's medoid are set aside
    (:func:`_mad_outliers`) and reported; when at least two of them agree
    with each other they form a second model SEC; the main model is seeded by
    the medoid. ``goal_category`` defaults to the ontology's answer for the
    label (:func:`goal_category_of`). ``labels=False`` strips the object labels of the observations (and,
    recorded in the model file, of every input :func:`match` prepares for it): a model for unlabelled
    input. ``zero_shot``: per observation the zero-shot goal category of the raw recording (label treatment and
    cleaning as ``labels`` and ``clean`` say: :func:`sec_format.recognition.classification.zero_shot_goal`;
    ``sec learn`` and :func:`sec_format.recognition.modelsets.learn_set` pass it), recorded in the exemplars for
    the ``zero_shot`` feature (None: not recorded, the feature is then neutral). ``match_mode`` is the similarity mode of matching (and of the
    outlier test), ``learn_mode`` the correspondence of step 5B (``relations``: the timeline keeps an
    observation's rows in step when its key events are merged into the model). ``learn_kw`` go to
    :func:`sec_format.recognition.learning.learn`.
    """
    secs = as_secs(secs, "learn_model", "secs")
    raw = list(secs)
    if not raw:
        raise ValueError("learning a model needs at least one SEC")
    prep = Preparation.for_inputs(raw, clean, match_mode, labels)
    if zero_shot is not None and len(zero_shot) != len(raw):
        raise ValueError(f"zero_shot has {len(zero_shot)} goal categories for {len(raw)} observations")
    obs = raw if prepared else [prep.apply(s) for s in raw]
    if zero_shot is not None:
        obs = [with_zero_shot(s, g) for s, g in zip(obs, zero_shot)]
    n = len(obs)
    outliers: list[dict[str, Any]] = []
    models: list[SEC]
    if robust and n >= 3:
        from .similarity import similarity_matrix

        m = similarity_matrix(obs, mode=match_mode)
        medoid = int(m.sum(axis=1).argmax())
        to_medoid = m[medoid]
        far = _mad_outliers(np.delete(to_medoid, medoid))
        far = np.insert(far, medoid, False)
        inliers = [i for i in range(n) if not far[i]]
        away = [i for i in range(n) if far[i]]
        kw = {k: v for k, v in learn_kw.items() if k != "seed"}
        models = [_learn_one([obs[i] for i in [medoid] + [j for j in inliers if j != medoid]], label, learn_mode,
                             "medoid", **kw)]
        if len(away) >= 2:
            sub = m[np.ix_(away, away)]
            c = away[int(sub.sum(axis=1).argmax())]
            group = [i for i in away if i == c or m[c, i] >= float(np.median(to_medoid[inliers]))]
            if len(group) >= 2:
                models.append(_learn_one([obs[c]] + [obs[i] for i in group if i != c], label, learn_mode, "medoid",
                                         **kw))
                away = [i for i in away if i not in group]
        outliers = [{"id": obs[i].id or f"#{i}", "similarity_to_medoid": round(float(to_medoid[i]), 4)} for i in away]
        learning = {"robust": True, "medoid": obs[medoid].id or f"#{medoid}", "inliers": len(inliers),
                    "mode": learn_mode}
    else:
        kw = {k: v for k, v in learn_kw.items() if k != "seed"}
        models = [_learn_one(obs, label, learn_mode, learn_kw.get("seed", "first"), **kw)]
        learning = {"robust": False, "mode": learn_mode}
    roles, role_counts, dur_stats = _class_statistics(obs)
    goal = goal_category if goal_category is not None else goal_category_of(label)
    exemplars = [_exemplar(s) for s in obs]
    return LearnedModel(label, models, exemplars, prep, goal, roles, role_counts, dur_stats, outliers, n,
                        MODEL_VERSION, learning)


def _class_statistics(obs: Sequence[SEC]) -> tuple[dict[str, dict[str, int]], dict[str, int],
                                                     dict[str, dict[str, Any]]]:
    """What a class's observations (prepared SECs or exemplars) say about objects and durations: per role the
    eligible labels with counts, per role the number of observations with it, per anchor interval the robust
    log-duration statistics (docs/learning.md, "Model files")."""
    roles: dict[str, Counter[str]] = {r: Counter() for r in ROLES}
    role_counts: Counter[str] = Counter()
    for s in obs:
        for r, lab in object_roles(s).items():
            role_counts[r] += 1
            if lab:
                roles[r][lab.strip().lower()] += 1
    durs: dict[str, list[float]] = {}
    for s in obs:
        for k, v in durations(s).items():
            durs.setdefault(k, []).append(math.log(v))
    dur_stats = {}
    for k, logs in durs.items():
        a = np.asarray(logs)
        # robust: the median and the scaled median absolute deviation, so that one odd recording (a 15-frame
        # cut among 340-560) neither shifts the centre nor makes a consistent class look inconsistent
        centre = float(np.median(a))
        sd = 1.4826 * float(np.median(np.abs(a - centre))) if len(a) > 1 else 0.0
        dur_stats[k] = {"observations": len(a), "mean_log": round(centre, 6), "sd_log": round(sd, 6),
                        "share": round(len(a) / len(obs), 6), "consistent": bool(len(a) >= 3 and sd <= 0.75),
                        "robust": True}
    return {r: dict(c) for r, c in roles.items() if role_counts[r]}, dict(role_counts), dur_stats


def _exemplar(sec: SEC) -> SEC:
    """What an exemplar keeps: the prepared SEC's informative rows (what the similarity compares), its object
    roles and durations (computed on the whole prepared SEC) in ``meta``."""
    if isinstance((sec.meta or {}).get("roles"), Mapping):
        return sec
    inf = sec.informative() if any(r.changes for r in sec.rows) else sec
    used = {x for r in inf.rows for x in r.pair}
    small = SEC([n for n in sec.nodes if n.id in used], [Row(r.pair, r.relations) for r in inf.rows],
                id=sec.id).compressed()
    meta = {"roles": object_roles(sec), "durations": durations(sec), "spatial": spatial_of(sec)}
    if "zero_shot" in (sec.meta or {}):
        meta["zero_shot"] = sec.meta["zero_shot"]
    return small.replace(meta=meta)


def _key(s: str) -> str:
    return "".join(ch for ch in s.lower() if ch.isalnum())


def label_stems(label: str) -> set[str]:
    """Lookup keys of a class label as a verb: ``chopping`` -> chopping, chopp, chop, chope, ... (letters only)."""
    want = _key(label)
    stems = {want, want[:-3] if want.endswith("ing") else want}
    stems |= {s[:-1] for s in list(stems) if len(s) > 3 and s[-1] == s[-2]}  # chopp -> chop
    stems |= {s + "e" for s in list(stems)}  # hid -> hide
    return stems


def goal_category_of(label: str | None) -> str | None:
    """The ontology's goal category for a class label: a goal category or instantiation named like it
    (``put_on_top`` -> PutOnTop -> Construct, ``chopping`` -> Chop -> Destroy), else None."""
    if not label:
        return None
    from ..ontology import access as ontology

    stems = label_stems(label)
    try:
        for g in ontology.goal_categories():
            if _key(g.name) in stems:
                return str(g.name)
        for i in ontology.instantiations():
            names = {_key(i.name), _key(i.label)} | {_key(x) for x in i.alt_labels}
            if names & stems:
                return str(i.goal_category)
    except (ImportError, OSError, ValueError, KeyError):
        return None
    return None


def read_model(sec: SecSource, fallback_label: str = "model") -> LearnedModel:
    """A model file (a SEC document) as a :class:`LearnedModel`.

    Files from before model files recorded their preparation (version 1: no
    ``meta["recognition"]``) load as one model SEC and no exemplars, roles or
    durations: matching then uses the model SEC alone, in events mode, and
    cleans what is vision-derived (how the observations were prepared was not
    recorded). A file of a newer
    version than :data:`MODEL_VERSION` is refused, naming both versions.
    """
    from .model_file import check_model_file

    sec = check_model_file(as_sec(sec, "read_model", "sec"))  # the meta against schemas/model.schema.json
    meta = sec.meta if isinstance(sec.meta, Mapping) else {}
    label = model_label(sec, fallback_label)
    rec = meta.get("recognition")
    if rec is None:
        learning = dict(meta.get("learning") or {})
        prep = Preparation(None, dict(DENOISE_DEFAULTS), "events")
        return LearnedModel(label, [sec], [], prep, goal_category_of(label), observations=int(learning.get("observations", 0)),
                            version=1, learning={"robust": False, "from_version": 1})
    if not isinstance(rec, Mapping) or rec.get("format") != MODEL_FORMAT:
        raise InvalidSEC([Diagnostic("model-file", f"meta.recognition is not a {MODEL_FORMAT} record", Severity.ERROR,
                                     Location(path=("meta", "recognition")))])
    version = rec.get("version")
    if not isinstance(version, int) or isinstance(version, bool) or version > MODEL_VERSION or version < 2:
        raise InvalidSEC([Diagnostic("model-version", f"model file version {version!r} is not supported: this sec "
                                     f"reads versions 1-{MODEL_VERSION}; learn the model again with sec learn",
                                     Severity.ERROR, Location(path=("meta", "recognition", "version")))])
    try:
        prep = _checked_preparation(rec.get("preparation") or {})
        clusters = [_from_compact(d, f"meta.recognition.clusters.{i}") for i, d in enumerate(rec.get("clusters") or [])]
        exemplars = [_from_compact(d, f"meta.recognition.exemplars.{i}")
                     for i, d in enumerate(rec.get("exemplars") or [])]
        roles_in = rec.get("roles") or {}
        roles = {str(r): {str(k): int(v) for k, v in (d.get("labels") or {}).items()} for r, d in roles_in.items()}
        counts = {str(r): int(d.get("observations", 0)) for r, d in roles_in.items()}
        durs = {str(k): {"observations": int(st["observations"]), "mean_log": float(st["mean_log"]),
                         "sd_log": float(st["sd_log"]), "share": float(st.get("share", 1.0)),
                         "consistent": bool(st.get("consistent")), "robust": bool(st.get("robust", False))} for k, st in (rec.get("durations") or {}).items()}
        goal = rec.get("goal_category")
        if goal is not None and not isinstance(goal, str):
            raise TypeError("goal_category must be a string")
        outliers = [dict(o) for o in rec.get("outliers") or []]
        observations, learning = int(rec.get("observations", 0)), dict(rec.get("learning") or {})
    except InvalidSEC:
        raise
    except (TypeError, ValueError, AttributeError, KeyError) as exc:
        raise InvalidSEC([Diagnostic("model-file", f"meta.recognition is malformed: {exc}", Severity.ERROR,
                                     Location(path=("meta", "recognition")))]) from None
    main = sec.replace(meta={k: v for k, v in meta.items() if k != "recognition"})
    return LearnedModel(label, [main] + clusters, exemplars, prep, goal, roles, counts, durs, outliers,
                        observations, int(version), learning)


def _checked_preparation(d: Mapping[str, Any]) -> Preparation:
    """A recorded preparation, refused when it names a cleaning parameter or match mode this sec lacks."""
    from .similarity import MODES

    prep = Preparation.from_dict(d)
    unknown = set(prep.params) - set(DENOISE_DEFAULTS)
    if unknown:
        raise ValueError(f"unknown cleaning parameter(s) {', '.join(sorted(map(str, unknown)))}")
    for k in ("gap", "min_run", "flicker"):
        if not isinstance(prep.params.get(k, 0), int) or isinstance(prep.params.get(k), bool):
            raise ValueError(f"cleaning parameter {k} must be an integer")
    for k in ("gap_seconds", "fps"):
        if not isinstance(prep.params.get(k, 0.0), (int, float)) or isinstance(prep.params.get(k), bool):
            raise ValueError(f"cleaning parameter {k} must be a number")
    for k in ("segments", "same_label", "two_hands", "hold"):
        if not isinstance(prep.params.get(k, False), bool):
            raise ValueError(f"cleaning parameter {k} must be true or false")
    if prep.match_mode not in MODES:
        raise ValueError(f"match mode {prep.match_mode!r} is not one of {', '.join(MODES)}")
    return prep


def model_label(model: SEC, fallback: str) -> str:
    """A model's class label: ``meta["label"]``, else its label, claimed manipulation or id, else ``fallback``."""
    meta = model.meta or {}
    for value in (meta.get("label") if isinstance(meta, Mapping) else None, model.label, model.manipulation, model.id):
        if isinstance(value, str) and value:
            return value
    return fallback


# ------------------------------------------------------------------ several model files of one class
def _part_name(p: LearnedModel, i: int) -> str:
    return p.source or f"model {i + 1} of class {p.label}"


def _exemplar_key(e: SEC) -> tuple[Any, ...]:
    """What makes two exemplars the same observation: its id, its prepared chain and what it records."""
    return (e.id, tuple((n.id, n.role, n.label) for n in e.nodes), tuple((r.pair, r.relations) for r in e.rows),
            tuple(sorted(object_roles(e).items())), tuple(sorted(durations(e).items())),
            tuple(sorted(spatial_of(e).items())), (e.meta or {}).get("zero_shot"))


def _refuse(code: str, later: LearnedModel, j: int, message: str) -> InvalidSEC:
    """The refusal to merge ``later`` (part ``j``) into its class: the error line names its file."""
    text = message if later.source else f"{_part_name(later, j)}: {message}"
    return InvalidSEC([Diagnostic(code, text, Severity.ERROR, Location(file=later.source))])


def _preparation_text(p: Preparation) -> str:
    clean = {True: "cleaning on", False: "cleaning off", None: "cleaning what is vision-derived"}[p.clean]
    params = ", ".join(f"{k} {v}" for k, v in sorted(p.params.items())) if p.clean is not False else ""
    return (f"{clean}{f' ({params})' if params else ''}, match mode {p.match_mode}"
            + ("" if p.labels else ", object labels stripped"))


def merge_models(parts: Sequence[LearnedModel]) -> LearnedModel:
    """Several models of one class (e.g. two model files with the same label) as one class: its clusters.

    The model SECs of all parts are the class's model SECs (the ``model`` evidence is the best of them, as
    for the clusters of one file); the exemplars are pooled, an observation that several parts hold counted
    once, and the object and duration statistics are recomputed from the pooled exemplars, so the class is
    one entry of the combination and of the probabilities (nothing counted twice). Refused (``InvalidSEC``
    naming both parts): two parts that are the same model file (a copy: ``model-duplicate``; two files learned
    otherwise that happen to hold the same chain are merged, which adds nothing), or preparing their inputs
    differently (``model-preparation``: their exemplars could not be pooled), or naming different goal
    categories (``model-goal-category``)."""
    if len(parts) == 1:
        return parts[0]
    _check_parts(parts)
    return _pool(parts)


def _check_parts(parts: Sequence[LearnedModel]) -> None:
    """The refusals of :func:`merge_models`."""
    label = parts[0].label
    seen: dict[Any, int] = {}
    for j, p in enumerate(parts):
        first = _part_name(parts[0], 0)
        if p.preparation.key != parts[0].preparation.key:
            raise _refuse("model-preparation", p, j,
                          f"model of class {label} prepares its inputs otherwise than {first} "
                          f"({_preparation_text(p.preparation)}; {_preparation_text(parts[0].preparation)}): "
                          "learn both with the same options, or give them different labels")
        goal = parts[0].goal_category
        if p.goal_category and goal and p.goal_category != goal:
            raise _refuse("model-goal-category", p, j,
                          f"model of class {label} has the goal category {p.goal_category}, {first} has {goal}: "
                          "learn them with the same --goal-category, or give them different labels")
        key = _file_text(p)
        if key in seen:
            raise _refuse("model-duplicate", p, j,
                          f"holds the same model of class {label} as {_part_name(parts[seen[key]], seen[key])}: "
                          "remove one of the two")
        seen[key] = j


def _file_text(m: LearnedModel) -> str:
    """The model file ``m`` would be written as (two parts with the same text are one file twice)."""
    from ..core.document import dumps

    return dumps(m.to_sec())


def _pool(parts: Sequence[LearnedModel]) -> LearnedModel:
    """The class whose clusters are ``parts`` (:func:`merge_models`, unchecked)."""
    if len(parts) == 1:
        return parts[0]
    label = parts[0].label
    pooled: dict[Any, SEC] = {}
    for p in parts:
        for e in p.exemplars:
            pooled.setdefault(_exemplar_key(e), e)
    exemplars = list(pooled.values())
    if exemplars:
        roles, role_counts, dur_stats = _class_statistics(exemplars)
        observations = len(exemplars)
    else:  # version-1 files: model SECs alone
        roles, role_counts, dur_stats, observations = {}, {}, {}, sum(p.observations for p in parts)
    goal = next((p.goal_category for p in parts if p.goal_category), None)
    learning = {"robust": all(bool(p.learning.get("robust", True)) for p in parts),
                "mode": parts[0].learning.get("mode", "relations"),
                "parts": [_part_name(p, i) for i, p in enumerate(parts)]}
    return LearnedModel(label, [m for p in parts for m in p.models], exemplars, parts[0].preparation, goal, roles,
                        role_counts, dur_stats, [o for p in parts for o in p.outliers], observations,
                        min(p.version for p in parts), learning, parts=tuple(parts))


#: merged classes of live model objects (the parts are kept, so their ids cannot be reused)
_MERGED: dict[tuple[int, ...], tuple[tuple[LearnedModel, ...], LearnedModel]] = {}


def by_class(models: Sequence[LearnedModel]) -> list[LearnedModel]:
    """One model per class: the models of one label merged (:func:`merge_models`), in the order of their first
    appearance; a class of one model is that model. Computed once per set of model objects."""
    groups: dict[str, list[LearnedModel]] = {}
    for m in models:
        groups.setdefault(m.label, []).append(m)
    out = []
    for parts in groups.values():
        if len(parts) == 1:
            out.append(parts[0])
            continue
        key = tuple(id(p) for p in parts)
        hit = _MERGED.get(key)
        if hit is None or any(a is not b for a, b in zip(hit[0], parts)):
            if len(_MERGED) >= 256:
                _MERGED.clear()
            hit = _MERGED[key] = (tuple(parts), merge_models(parts))
        out.append(hit[1])
    return out


# ------------------------------------------------------------------ evidence and matching
@dataclass(frozen=True)
class Weights:
    """How the evidence is combined: ``structure = model * S_model + (1 - model) * S_nearest``, plus
    ``objects * (E_objects - 1) + time * (E_time - 1)``; ``nearest`` exemplars are averaged."""

    model: float = 0.5
    objects: float = 0.2
    time: float = 0.2
    nearest: int = 1
    #: the weight of the enriched spatial relations (``spatial * (E_spatial - 1)``; 0: not used)
    spatial: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        return {"model": self.model, "objects": self.objects, "time": self.time, "nearest": self.nearest,
                "spatial": self.spatial}

    def utility(self, e: "Evidence") -> float:
        """The class's combined score (:meth:`Evidence.score`)."""
        return e.score(self)

    def scores(self, ev: Mapping[str, "Evidence"]) -> dict[str, float]:
        """Per class the combined score (linear: not a probability)."""
        return {c: e.score(self) for c, e in ev.items()}

    def summary(self) -> str:
        """A short name of this choice, for counting the choices of many folds."""
        return str(self.to_dict())


#: the weights when none are chosen by cross-validation (equal model and nearest-exemplar shares)
DEFAULT_WEIGHTS = Weights()
#: the spatial weights tried (0 = the relations are not used)
SPATIAL_GRID = (0.0, 0.1, 0.2, 0.4, 0.8)
#: the candidates :func:`choose_weights` picks from (inside training data only)
WEIGHT_GRID: tuple[Weights, ...] = tuple(
    Weights(m, o, t, k, sp) for m in (0.0, 0.25, 0.5, 0.75, 1.0) for o in (0.0, 0.1, 0.2, 0.4, 0.8)
    for t in (0.0, 0.1, 0.2, 0.4, 0.8) for k in (1, 2) for sp in SPATIAL_GRID)


@dataclass(frozen=True)
class Evidence:
    """Per class: best model-SEC similarity, exemplar similarities (sorted), object, time and spatial evidence."""

    model: float
    exemplars: tuple[float, ...]
    objects: float
    time: float
    #: spatial-relation similarities of the class's most similar exemplars (sorted; empty: nothing to judge by)
    spatial: tuple[float, ...] = ()
    #: the object evidence per role (``tool``, ``object``, ``second``) and the time evidence per anchor interval
    #: (``hand``, ``contact``, ``share``) that ``objects`` and ``time`` aggregate; absent: nothing to judge by
    object_parts: tuple[tuple[str, float], ...] = ()
    time_parts: tuple[tuple[str, float], ...] = ()
    #: the log predictive probability of the input's durations under the class (:func:`_time_loglik`)
    time_loglik: float = 0.0
    #: the model file whose model SEC matched best (:meth:`LearnedModel.model_names`; None: not known)
    matched: str | None = None
    #: 1.0 when the zero-shot decision on the input (:func:`zero_shot_goal`) names the class's goal category,
    #: else 0.0 (also when either is unknown: nothing to judge by)
    zero_shot: float = 0.0

    def spatial_score(self, k: int) -> float:
        """The mean spatial similarity of the ``k`` nearest exemplars in spatial relations (1: nothing known)."""
        return float(np.mean(self.spatial[:max(k, 1)])) if self.spatial else 1.0

    def structure(self, w: Weights) -> float:
        ex = self.exemplars[: w.nearest]
        near = float(np.mean(ex)) if ex else self.model
        return w.model * self.model + (1.0 - w.model) * near

    def score(self, w: Weights) -> float:
        return (self.structure(w) + w.objects * (self.objects - 1.0) + w.time * (self.time - 1.0)
                + w.spatial * (self.spatial_score(w.nearest) - 1.0))

    def to_dict(self, combiner: "Combiner | None" = None) -> dict[str, Any]:
        """The values ``combiner`` scored: a :class:`Combination`'s :data:`FEATURES` and the class's utility
        (``sum coef_f * x_f``, the log-odds the probabilities come from), else the grid weights' inputs."""
        src = {} if self.matched is None else {"matched": self.matched}
        if isinstance(combiner, Combination):
            return {**{f: round(float(v), 4) for f, v in zip(combiner.features, features(self))},
                    "utility": round(combiner.utility(self), 4), **src}
        return {"model": round(self.model, 4), "nearest": round(self.exemplars[0], 4) if self.exemplars else None,
                "objects": round(self.objects, 4), "time": round(self.time, 4),
                "spatial": round(self.spatial_score(1), 4), **src}


def _object_parts(roles: Mapping[str, str | None], m: LearnedModel) -> dict[str, float]:
    """Per role with a label on either side, the smoothed share of the model's observations with that label
    in that role (or without the role, when the input lacks it): Fig. 8 step 5A's eligible labels as evidence.
    Roles with nothing to judge by are absent."""
    out: dict[str, float] = {}
    if not m.observations or not m.role_counts:
        return out
    for r in ROLES:
        lab = roles.get(r)
        seen = m.role_counts.get(r, 0)
        labels = m.roles.get(r, {})
        if r in roles and lab:
            out[r] = (labels.get(lab.strip().lower(), 0) + 0.5) / (m.observations + 1.0)
        elif r not in roles and labels:
            out[r] = (m.observations - seen + 0.5) / (m.observations + 1.0)
    return out


def _geometric_mean(parts: Mapping[str, float]) -> float:
    """The geometric mean of per-role fits (1: no labels to judge by), in [0, 1]."""
    return float(math.exp(sum(math.log(v) for v in parts.values()) / len(parts))) if parts else 1.0


def _time_parts(durs: Mapping[str, float], m: LearnedModel) -> dict[str, float]:
    """Per anchor interval the model learned as consistent, how well the input's duration fits it: a Gaussian
    kernel on the log duration (robust centre and spread) for the share of observations that had the
    interval, 0.5 for the rest; the share that lacked it when the input lacks it too."""
    out: dict[str, float] = {}
    for k, st in m.durations.items():
        if not st.get("consistent"):
            continue
        share = float(st.get("share", 1.0))
        if k in durs:
            z = (math.log(durs[k]) - float(st["mean_log"])) / max(float(st["sd_log"]), 0.15)
            out[k] = math.exp(-0.5 * z * z) * share + 0.5 * (1 - share)
        else:
            out[k] = 1.0 - share
    return out


def _time_loglik(durs: Mapping[str, float], m: LearnedModel) -> float:
    """The log predictive probability of the input's anchor durations under the model (a likelihood, so that
    classes compare on one scale): per interval seen in at least 3 observations, the smoothed probability
    that the interval is there (or not) and, when it is, the Student-t predictive density of its log
    duration (the posterior predictive of a normal sample of n observations with unknown mean and spread:
    n - 1 degrees of freedom, scale ``sd * sqrt(1 + 1/n)``; robust centre and spread, floored at 0.15).
    Heavy tails: one odd duration costs a bounded, slowly growing amount. Robust as the combination is
    (:data:`CONTAMINATION`): with that probability a duration is odd (a tracking glitch: a 15-frame contact
    among 340-560) and follows a wide log-normal around the class's centre (spread :data:`TIME_WIDE`, nearly
    flat over the durations seen), so one glitch costs at most about ``-log(contamination)`` more than a
    typical duration. 0 when nothing is learned."""
    total = 0.0
    n_obs = max(m.observations, 1)
    for k, st in m.durations.items():
        n = int(st.get("observations", 0))
        if n < 3:
            continue
        present = (n + 0.5) / (n_obs + 1.0)
        if k not in durs:
            total += math.log(max(1.0 - present, 0.5 / (n_obs + 1.0)))
            continue
        nu = n - 1.0
        scale = max(float(st["sd_log"]), 0.15) * math.sqrt(1.0 + 1.0 / n)
        offset = math.log(durs[k]) - float(st["mean_log"])
        z = offset / scale
        typical = (math.lgamma((nu + 1) / 2) - math.lgamma(nu / 2) - 0.5 * math.log(nu * math.pi) - math.log(scale)
                   - (nu + 1) / 2 * math.log1p(z * z / nu))
        odd = -0.5 * (offset / TIME_WIDE) ** 2 - math.log(TIME_WIDE * math.sqrt(2 * math.pi))
        top = max(typical, odd)
        total += math.log(present) + top + math.log((1 - CONTAMINATION) * math.exp(typical - top)
                                                     + CONTAMINATION * math.exp(odd - top))
    return total


#: the spread (in log duration) of the odd durations of :func:`_time_loglik`: a factor e^4 (about 55) either way
TIME_WIDE = 4.0


def evidence(sec: SEC, m: LearnedModel, *, prepared: bool = False, exclude: str | None = None,
             k: int = 2) -> Evidence:
    """The evidence that ``sec`` is of ``m``'s class (``sec`` prepared as the model says unless ``prepared``).

    ``exclude`` leaves the exemplar of that id out (leave-one-out)."""
    work = sec if prepared else m.preparation.apply(sec)
    mode = m.preparation.match_mode
    # already informative (every row changes, or none does): the same object, so its encoding is reused
    changing = [r.changes for r in work.rows]
    target = work.informative() if any(changing) and not all(changing) else work
    to_models = [_similarity(target, s, mode) for s in m.models]
    best = int(np.argmax(to_models))
    sims: list[float] = []
    for rep, ids in m.exemplar_groups():
        count = len(ids) - (ids.count(exclude) if exclude is not None else 0)
        if count > 0:
            sims.extend([_similarity(target, rep, mode)] * count)
    ex = sorted(sims, reverse=True)[:k]
    objects = _object_parts(object_roles(work), m)
    durs = durations(work)
    times = _time_parts(durs, m)
    return Evidence(to_models[best], tuple(ex), _geometric_mean(objects),
                    float(np.mean(list(times.values()))) if times else 1.0,
                    _spatial_evidence(work, m, exclude, k), tuple(sorted(objects.items())), tuple(sorted(times.items())),
                    _time_loglik(durs, m), m.model_names()[best], _zero_shot_agrees(work, m))


def _zero_shot_agrees(work: SEC, m: LearnedModel) -> float:
    """1.0 when the zero-shot goal category recorded for the prepared input (``meta["zero_shot"]``) is the
    class's goal category."""
    goal = (work.meta or {}).get("zero_shot")
    return 1.0 if goal and m.goal_category and goal == m.goal_category else 0.0


def _decided(sec: SEC, prep: Preparation, known: Mapping[tuple[bool, bool], str | None] | None) -> str | None:
    """The zero-shot goal category of ``sec`` treated as ``prep`` says, from ``known`` (None: not decided, the
    ``zero_shot`` feature is then 0 for every class)."""
    return None if known is None else known.get((prep.labels, prep.cleans(sec)))


def with_zero_shot(prepared: SEC, goal: str | None) -> SEC:
    """``prepared`` with the zero-shot goal category of its raw input recorded (``meta["zero_shot"]``)."""
    return prepared.replace(meta={**dict(prepared.meta or {}), "zero_shot": goal})


def _spatial_evidence(work: SEC, m: LearnedModel, exclude: str | None, k: int) -> tuple[float, ...]:
    """The ``k`` best spatial-relation similarities of the input to the model's exemplars (empty when either
    side has no positions: the evidence is then neutral)."""
    rel = spatial_of(work)
    if not rel:
        return ()
    from .enriched import enriched_similarity

    sims = []
    for e in m.exemplars:
        if exclude is not None and e.id == exclude:
            continue
        v = _memo(work, e, "enriched", lambda: enriched_similarity(rel, spatial_of(e)))  # noqa: B023 (called now)
        if v is not None:
            sims.append(v)
    return tuple(sorted(sims, reverse=True)[:k])


@dataclass(frozen=True)
class ModelMatch:
    """The best class, its combined score, every class's score and evidence, the weights used."""

    label: str
    score: float
    scores: Mapping[str, float]
    evidence: Mapping[str, Evidence]
    weights: "Combiner"
    goal_category: str | None = None

    @property
    def matched(self) -> str | None:
        """The model file of the best class whose model SEC matched best (None: not known)."""
        e = self.evidence.get(self.label)
        return e.matched if e is not None else None

    def to_dict(self) -> dict[str, Any]:
        ranked = sorted(self.scores.items(), key=lambda kv: -kv[1])
        src = {} if self.matched is None else {"matched": self.matched}
        return {"label": self.label, "score": round(self.score, 4), "goal_category": self.goal_category, **src,
                "scores": {k: round(v, 4) for k, v in ranked},
                "evidence": {k: self.evidence[k].to_dict(self.weights) for k, _ in ranked[:2]},
                "weights": self.weights.to_dict()}


def match(sec: SecSource, models: Sequence[LearnedModel], weights: "Combiner | None" = None, *,
          prepared: bool = False, zero_shot: Mapping[tuple[bool, bool], str | None] | None = None
          ) -> ModelMatch | None:
    """The class of ``sec`` among ``models`` (each applies its own preparation to ``sec``), its evidence combined
    by ``weights``: a :class:`Combination` (from :func:`calibrate`; the scores are then class probabilities)
    or grid :class:`Weights` (default :data:`DEFAULT_WEIGHTS`). Several models of one label are one class
    (:func:`by_class`). ``zero_shot``: the zero-shot goal categories of ``sec`` (the ``zero_shot`` feature),
    keyed by (labels kept, cleaned) as the models prepare it; ``classify`` passes them; a treatment not given
    leaves the feature neutral."""
    sec = as_sec(sec, "match", "sec")
    if not models:
        return None
    models = by_class(models)
    w: Combiner = weights or DEFAULT_WEIGHTS
    ev: dict[str, Evidence] = {}
    cache: dict[str, SEC] = {}
    for m in models:
        if prepared:
            work = sec
        else:
            key = m.preparation.key
            if key not in cache:
                prepped = m.preparation.apply(sec)
                cache[key] = prepped.informative() if any(r.changes for r in prepped.rows) else prepped
                cache[key] = cache[key].replace(meta={"roles": object_roles(prepped), "durations": durations(prepped),
                                                      "spatial": spatial_of(prepped),
                                                      "zero_shot": _decided(sec, m.preparation, zero_shot)})
            work = cache[key]
        ev[m.label] = evidence(work, m, prepared=True, k=max(w.nearest, 1))
    scores = w.scores(ev)
    best = min(scores, key=lambda k: (-scores[k], k))  # ties: the first label, as in choose_weights
    goal = next((m.goal_category for m in models if m.label == best), None)
    return ModelMatch(best, scores[best], scores, ev, w, goal)


def choose_weights(table: Sequence[tuple[str, Mapping[str, Evidence]]],
                   grid: Sequence[Weights] = WEIGHT_GRID) -> tuple[Weights, float]:
    """The weights of ``grid`` that classify most of ``table`` (true label, evidence per class) right.

    Ties go to the weights nearest :data:`DEFAULT_WEIGHTS` (smallest change
    from equal shares and moderate evidence weights), so that a choice is made
    only when the data shows it helps. Returns the weights and their accuracy."""
    if not table:
        return DEFAULT_WEIGHTS, float("nan")
    classes = sorted({c for _, ev in table for c in ev})
    col = {c: j for j, c in enumerate(classes)}
    shape = (len(table), len(classes))
    model, ex1, ex2, obj, tim, sp1, sp2 = (np.full(shape, -np.inf) for _ in range(7))
    truth = np.array([col.get(t, -1) for t, _ in table])
    for i, (_, ev) in enumerate(table):
        for c, e in ev.items():
            j = col[c]
            model[i, j] = e.model
            ex1[i, j] = e.exemplars[0] if e.exemplars else e.model
            ex2[i, j] = float(np.mean(e.exemplars[:2])) if e.exemplars else e.model
            obj[i, j], tim[i, j] = e.objects, e.time
            sp1[i, j], sp2[i, j] = e.spatial_score(1), e.spatial_score(2)

    def dist(w: Weights) -> float:
        d = DEFAULT_WEIGHTS
        return (abs(w.model - d.model) + abs(w.objects - d.objects) + abs(w.time - d.time) + 0.01 * (w.nearest - 1)
                + abs(w.spatial - d.spatial))

    best, best_acc = DEFAULT_WEIGHTS, -1.0
    for w in sorted(grid, key=dist):
        near, sp = (ex1, sp1) if w.nearest <= 1 else (ex2, sp2)
        score = (w.model * model + (1.0 - w.model) * near + w.objects * (obj - 1.0) + w.time * (tim - 1.0)
                 + w.spatial * (sp - 1.0))
        acc = float(np.mean(score.argmax(axis=1) == truth))
        if acc > best_acc + 1e-12:
            best, best_acc = w, acc
    return best, best_acc


# ------------------------------------------------------------------ the fitted combination (conditional logit)
#: the per-class features :class:`Combination` weighs, each computed from one class's :class:`Evidence`:
#: ``model`` the best model SEC's similarity, ``nearest`` the nearest exemplar's, ``nearest2`` the mean of the
#: two nearest, ``objects`` the log-probability of the input's role labels (:func:`_object_parts`, summed over
#: roles), ``time`` the log predictive probability of its durations (:func:`_time_loglik`), ``spatial`` the mean
#: enriched-relation similarity of the two nearest exemplars in those relations, ``zero_shot`` 1 when the
#: ontology's exact decision on the input (the zero-shot method, no training) names the class's goal category
FEATURES = ("model", "nearest", "nearest2", "objects", "time", "spatial", "zero_shot")
#: the L2 strengths (on standardised features) the inner cross-validation of :func:`fit_combination` chooses from
REGULARISATION_GRID = (0.3, 1.0, 3.0, 10.0, 30.0)


def features(e: Evidence) -> np.ndarray:
    """The :data:`FEATURES` of one class's evidence."""
    ex = e.exemplars or (e.model,)
    objects = sum(math.log(v) for _, v in e.object_parts) if e.object_parts else (
        math.log(max(e.objects, 1e-12)) if e.objects < 1.0 else 0.0)
    return np.array([e.model, ex[0], float(np.mean(ex[:2])), objects, e.time_loglik, e.spatial_score(2),
                     e.zero_shot])


@dataclass(frozen=True)
class Combination:
    """The evidence combined by a conditional logit: class ``c`` has the utility ``sum_f coef_f * x_cf`` over
    :data:`FEATURES` and the probability ``softmax_c(utility)``; the coefficients are shared by all classes and
    fitted by :func:`fit_combination` (maximum likelihood, L2-regularised). Deterministic and smooth: one
    unusual training observation moves the coefficients a little, it cannot switch a rule on or off."""

    coefficients: tuple[float, ...]
    regularisation: float
    features: tuple[str, ...] = FEATURES
    #: the exemplars per class the features read (``nearest2``)
    nearest: int = 2

    def utility(self, e: Evidence) -> float:
        return float(features(e) @ np.asarray(self.coefficients))

    def scores(self, ev: Mapping[str, Evidence]) -> dict[str, float]:
        """Per class the probability that the input is of it (softmax of the utilities)."""
        keys = list(ev)
        u = np.array([self.utility(ev[c]) for c in keys])
        p = np.exp(u - u.max())
        p /= p.sum()
        return {c: float(v) for c, v in zip(keys, p)}

    def to_dict(self) -> dict[str, Any]:
        return {"method": "logit", "coefficients": {f: round(c, 4) for f, c in zip(self.features, self.coefficients)},
                "regularisation": self.regularisation}

    def summary(self) -> str:
        return f"logit, regularisation {self.regularisation:g}"


#: what :func:`match` combines evidence with
Combiner = Weights | Combination


def _design(table: Sequence[tuple[str, Mapping[str, Evidence]]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Features (rows x classes x features), which classes each row has evidence for, the true class index."""
    classes = sorted({c for _, ev in table for c in ev})
    col = {c: j for j, c in enumerate(classes)}
    rows = [(t, ev) for t, ev in table if t in col and t in ev]
    x = np.zeros((len(rows), len(classes), len(FEATURES)))
    mask = np.zeros((len(rows), len(classes)), dtype=bool)
    y = np.zeros(len(rows), dtype=int)
    for i, (t, ev) in enumerate(rows):
        y[i] = col[t]
        for c, e in ev.items():
            x[i, col[c]] = features(e)
            mask[i, col[c]] = True
    return x, mask, y


def _newton(z: np.ndarray, mask: np.ndarray, y: np.ndarray, lam: float, w: np.ndarray,
            b0: np.ndarray | None = None) -> np.ndarray:
    """Coefficients maximising the ``w``-weighted conditional-logit log-likelihood minus ``lam / 2 * |b|^2``
    (Newton's method with backtracking; strictly convex, so the optimum is unique and the fit deterministic)."""
    n, _, d = z.shape
    b = np.zeros(d) if b0 is None else b0.copy()
    rows = np.arange(n)
    off = np.where(mask, 0.0, -np.inf)

    def parts(b: np.ndarray) -> tuple[float, np.ndarray]:
        u = z @ b + off
        u = u - u.max(axis=1, keepdims=True)
        e = np.exp(u)
        tot = e.sum(axis=1)
        return float(-(w * (u[rows, y] - np.log(tot))).sum() + 0.5 * lam * b @ b), e / tot[:, None]

    f, p = parts(b)
    for _ in range(100):
        zbar = np.einsum("nc,ncd->nd", p, z)
        g = -(w[:, None] * (z[rows, y] - zbar)).sum(axis=0) + lam * b
        h = (np.einsum("n,nc,ncd,nce->de", w, p, z, z) - (w[:, None] * zbar).T @ zbar + lam * np.eye(d))
        step = np.linalg.solve(h, g)
        t = 1.0
        while True:
            nb = b - t * step
            nf, np_ = parts(nb)
            if nf <= f - 1e-4 * t * float(g @ step) or t < 1e-10:
                break
            t /= 2
        converged = f - nf <= 1e-10 * max(1.0, abs(f))
        b, f, p = nb, nf, np_
        if converged:
            break
    return b


#: the share of training rows the fit assumes may be mislabelled or odd (:func:`_logit_fit`)
CONTAMINATION = 0.05


def _logit_fit(z: np.ndarray, mask: np.ndarray, y: np.ndarray, lam: float,
               contamination: float = CONTAMINATION) -> np.ndarray:
    """The regularised maximum-likelihood coefficients of a conditional logit whose rows are, with probability
    ``contamination``, of a uniformly random class instead (a robust logit for label noise: one row's loss is
    bounded by ``-log(contamination / classes)``, so one odd training row cannot pull the fit far). Fitted by
    EM: each row's weight is the posterior that it follows the logit, then a weighted Newton fit; from zero,
    deterministic, each step raising the penalised likelihood."""
    n, c, _ = z.shape
    w = np.ones(n)
    b = _newton(z, mask, y, lam, w)
    if contamination <= 0 or n == 0:
        return b
    uniform = contamination / np.maximum(mask.sum(axis=1), 1)
    for _ in range(50):
        py = np.exp(_row_loglik(z, mask, y, b))
        w = (1 - contamination) * py / ((1 - contamination) * py + uniform)
        nb = _newton(z, mask, y, lam, w, b)
        done = float(np.abs(nb - b).max()) < 1e-8
        b = nb
        if done:
            break
    return b


def _row_loglik(z: np.ndarray, mask: np.ndarray, y: np.ndarray, b: np.ndarray) -> np.ndarray:
    u = z @ b + np.where(mask, 0.0, -np.inf)
    u = u - u.max(axis=1, keepdims=True)
    return u[np.arange(len(y)), y] - np.log(np.exp(u).sum(axis=1))


def _loglik(z: np.ndarray, mask: np.ndarray, y: np.ndarray, b: np.ndarray, contamination: float) -> float:
    """The held-out log-likelihood under the fitted model (the same contaminated logit)."""
    py = np.exp(_row_loglik(z, mask, y, b))
    uniform = contamination / np.maximum(mask.sum(axis=1), 1)
    return float(np.log((1 - contamination) * py + uniform).sum())


def fit_combination(table: Sequence[tuple[str, Mapping[str, Evidence]]], regularisation: float | None = None, *,
                    grid: Sequence[float] = REGULARISATION_GRID, folds: int = 5,
                    contamination: float = CONTAMINATION) -> tuple[Combination, float]:
    """The :class:`Combination` fitted to ``table`` (true label, evidence per class: held-out training items).

    Features are standardised (centred per row, which the softmax ignores, and scaled by their spread over
    the table), so that one regularisation strength fits all; ``regularisation`` None chooses it from
    ``grid`` by the held-out log-likelihood of a class-stratified ``folds``-fold split of the table (a proper
    score, smoother than accuracy; ties go to the stronger regularisation). Returns the combination and its
    accuracy on the table."""
    x, mask, y = _design(table)
    if not len(y):
        return Combination(tuple(0.0 for _ in FEATURES), float("nan")), float("nan")
    centre = np.where(mask[..., None], x, 0.0).sum(axis=1, keepdims=True) / np.maximum(mask.sum(axis=1), 1)[:, None, None]
    xc = np.where(mask[..., None], x - centre, 0.0)
    scale = np.sqrt((xc ** 2).sum(axis=(0, 1)) / max(int(mask.sum()), 1))
    used = scale > 1e-9
    z = xc[..., used] / scale[used]
    if regularisation is None and not used.any():  # nothing varies between classes (e.g. a single class)
        regularisation = max(grid)
    if regularisation is None:
        order = sorted(range(len(y)), key=lambda i: (y[i], i))
        part = np.zeros(len(y), dtype=int)
        for r, i in enumerate(order):
            part[i] = r % folds
        best = (-math.inf, max(grid))
        for lam in sorted(grid, reverse=True):
            ll = 0.0
            for f in range(folds):
                tr, te = part != f, part == f
                if te.any() and tr.any():
                    b = _logit_fit(z[tr], mask[tr], y[tr], lam, contamination)
                    ll += _loglik(z[te], mask[te], y[te], b, contamination)
            if ll > best[0] + 1e-9:
                best = (ll, lam)
        regularisation = best[1]
    b = np.zeros(len(FEATURES))
    if used.any():
        b[used] = _logit_fit(z, mask, y, regularisation, contamination) / scale[used]
    comb = Combination(tuple(float(v) for v in b), float(regularisation))
    u = x @ b + np.where(mask, 0.0, -np.inf)
    return comb, float(np.mean(u.argmax(axis=1) == y))


def calibrate(models: Sequence[LearnedModel], grid: Sequence[Weights] = WEIGHT_GRID, *,
              method: str = "logit") -> tuple[Combiner, float] | None:
    """How to combine the evidence, learned by leave-one-out over the models' own exemplars (training data only).

    Each exemplar is scored against every class, its own class relearned
    without it (the stored, prepared exemplars, the model's learning
    settings); on that table ``method="logit"`` (default) fits a
    :class:`Combination` (:func:`fit_combination`), ``method="grid"`` picks the
    :class:`Weights` of ``grid`` with the best accuracy (:func:`choose_weights`,
    the first method). Several models of one label are one class (:func:`by_class`): each pooled exemplar
    is one row, its class relearned without it in every part that holds it. Returns the combiner and its
    accuracy on the table; None when there are fewer than two classes or a class carries too few
    exemplars (version-1 files)."""
    if method not in ("logit", "grid"):
        raise ValueError(f"method must be 'logit' or 'grid', not {method!r}")
    models = by_class(models)
    if len(models) < 2 or any(len(m.exemplars) < 3 for m in models):
        return None
    table: list[tuple[str, dict[str, Evidence]]] = []
    for m in models:
        for ex in m.exemplars:
            own = _left_out(m, ex)
            row = {o.label: evidence(ex, own if o is m else o, prepared=True, exclude=ex.id if o is m else None)
                   for o in models}
            table.append((m.label, row))
    return fit_combination(table) if method == "logit" else choose_weights(table, grid)


def _left_out(m: LearnedModel, ex: SEC) -> LearnedModel:
    """``m`` relearned from its exemplars without ``ex`` (its learning settings), for leave-one-out; a merged
    class relearns the parts that hold ``ex`` and keeps the others (a part left empty is dropped)."""
    key = _exemplar_key(ex)
    if m.parts:
        # not checked again: two parts may become the same model once the observation is left out
        return _pool([_left_out(p, ex) if any(_exemplar_key(e) == key for e in p.exemplars) else p
                      for p in m.parts if not p.exemplars or any(_exemplar_key(e) != key for e in p.exemplars)])
    i = next((i for i, e in enumerate(m.exemplars) if e is ex),
             next(i for i, e in enumerate(m.exemplars) if _exemplar_key(e) == key))
    rest = m.exemplars[:i] + m.exemplars[i + 1:]
    own = learn_model(rest, m.label, goal_category=m.goal_category, clean=m.preparation.clean,
                      robust=bool(m.learning.get("robust", True)), match_mode=m.preparation.match_mode,
                      prepared=True, learn_mode=str(m.learning.get("mode", "relations")),
                      labels=m.preparation.labels)
    own.exemplars = rest
    own.source = m.source
    return own
