"""Learning an archetypal model SEC from several observations (Fig. 8 step 5B, SPEC section 6).

The model starts as the first observation (columns compressed) with weight 0
on every row and column. Each further observation is put in correspondence
with the current model by the similarity measure's row assignment and column
alignment (:func:`sec_format.recognition.similarity.correspond`); rows and columns that
match (similarity at least ``match``) gain ``increment``; rows and columns
of the observation without a counterpart are added to the model with weight
0. At the end a row's or column's *confidence* is its normalised weight,
``(weight + increment) / (increment * observations)``, i.e. the fraction of
observations it was seen in (1.0 for a single observation), and rows and
columns below ``threshold`` are dropped. The model records its temporal
anchors (every N->T and T->N transition) in ``meta["anchors"]``.
See docs/learning.md.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..core.errors import Diagnostic, InvalidSEC, Location, Severity
from ..core.model import SEC, Event, Node, Row
from .similarity import GAP_PENALTY, correspond, encode_codes, relation_codes, row_kinds
from ..core.inputs import SecSource, as_sec, as_secs

__all__ = ["learn", "anchors", "DEFAULT_THRESHOLD", "DEFAULT_INCREMENT", "DEFAULT_MATCH"]

#: rows and columns seen in fewer than half of the observations are dropped
DEFAULT_THRESHOLD = 0.5
#: the "small amount" a matched row or column gains per observation
DEFAULT_INCREMENT = 0.1
#: minimum row / column similarity for a correspondence to count as a match
DEFAULT_MATCH = 0.5

_LETTER = "ANT"


@dataclass
class _Model:
    """The model being learned: nodes, rows (pairs) with votes per key event and relation, weights.

    ``votes[i, k, c]`` counts the observations in which row ``i`` had relation
    ``c`` (A=0, N=1, T=2) at model key event ``k``; the model's relation is the
    most voted one, so a glitch in one observation (the first included) does
    not stick. A cell nobody voted on keeps the relation before it.
    """

    nodes: list[Node]
    pairs: list[tuple[str, str]]
    votes: np.ndarray
    row_weight: list[float]
    col_weight: list[float]
    kinds: list[int] = field(default_factory=list)

    @property
    def n_cols(self) -> int:
        return len(self.col_weight)

    def codes(self) -> np.ndarray:
        """The current relations (rows x key events, A=0 N=1 T=2)."""
        best = self.votes.argmax(axis=2).astype(np.uint8)
        empty = self.votes.sum(axis=2) == 0
        if empty.any():
            for i in np.unique(np.nonzero(empty)[0]):
                best[i] = _fill([None if empty[i, k] else int(best[i, k]) for k in range(best.shape[1])])
        return best


def _votes(codes: np.ndarray) -> np.ndarray:
    return (codes[:, :, None] == np.arange(3, dtype=np.uint8)).astype(np.int32)


def _start(sec: SEC) -> _Model:
    codes = relation_codes(sec)
    return _Model(nodes=list(sec.nodes), pairs=[r.pair for r in sec.rows], votes=_votes(codes),
                  row_weight=[0.0] * len(sec.rows), col_weight=[0.0] * sec.n_events,
                  kinds=row_kinds(sec).tolist())


def _node_map(model: _Model, obs: SEC, matched_rows: list[tuple[int, int]]) -> dict[str, str]:
    """Observation node -> model node, by votes of the matched rows (and agreeing roles), one-to-one."""
    m_ids = [n.id for n in model.nodes]
    o_ids = list(obs.node_ids)
    m_index = {n: i for i, n in enumerate(m_ids)}
    o_index = {n: i for i, n in enumerate(o_ids)}
    votes = np.zeros((len(o_ids), len(m_ids)))
    for mi, oi in matched_rows:
        ma, mb = model.pairs[mi]
        oa, ob = obs.rows[oi].pair
        for o in (oa, ob):
            for m in (ma, mb):
                votes[o_index[o], m_index[m]] += 1.0
    roles_equal = np.array([[obs.node(o).role == n.role for n in model.nodes] for o in o_ids], dtype=float)
    weights = votes + 0.25 * roles_equal * (votes > 0)
    ri, ci = linear_sum_assignment(weights, maximize=True)
    return {o_ids[i]: m_ids[j] for i, j in zip(ri.tolist(), ci.tolist()) if votes[i, j] > 0}


def _merge_columns(n_model: int, n_obs: int, aligned: Sequence[tuple[int, int]]) -> list[tuple[int | None, int | None]]:
    """The merged column order of an alignment: (model column or None, observation column or None)."""
    out: list[tuple[int | None, int | None]] = []
    mi = oi = 0
    for a, b in list(aligned) + [(n_model, n_obs)]:
        while mi < a:
            out.append((mi, None))
            mi += 1
        while oi < b:
            out.append((None, oi))
            oi += 1
        if a < n_model and b < n_obs:
            out.append((a, b))
        mi, oi = a + 1, b + 1
    return out


def _fill(values: list[int | None]) -> list[int]:
    """Gaps take the last known value before them (a relation persists), else the first after."""
    out: list[int] = []
    last: int | None = None
    for v in values:
        last = v if v is not None else last
        out.append(-1 if last is None else last)
    first = next((v for v in out if v >= 0), 1)
    return [first if v < 0 else v for v in out]


def _update(model: _Model, obs: SEC, increment: float, match: float, gap: float, roles: bool | None,
            mode: str = "relations") -> None:
    """Match one observation to the model, raise the weights of what matched, append what did not."""
    obs_codes = relation_codes(obs)
    has_hand_m = any(n.role == "hand" for n in model.nodes)
    current = model.codes()
    enc_m = encode_codes(current, model.kinds, has_hand_m, mode=mode)
    enc_o = encode_codes(obs_codes, row_kinds(obs), bool(obs.hands), mode=mode)
    corr = correspond(enc_m, enc_o, gap=gap, roles=roles)
    # a row matches when the shorter of the two is found in the longer at ``match`` or better: recordings of
    # one manipulation differ much in length, and the similarity proper divides by the longer row
    matched_rows = [(i, j) for (i, j, _), c in zip(corr.rows, corr.containment) if c >= match - 1e-12]
    matched_cols = [(k, l) for k, l, s in corr.columns if s >= match]
    for i, _ in matched_rows:
        model.row_weight[i] += increment
    for k, _ in matched_cols:
        model.col_weight[k] += increment
    # merge the column sequences: aligned columns are shared, the others inserted in order
    merged = _merge_columns(model.n_cols, obs.n_events, [(k, l) for k, l, _ in corr.columns])
    n_rows = len(model.pairs)
    votes = np.zeros((n_rows, len(merged), 3), dtype=np.int32)
    for p, (mk, ok) in enumerate(merged):
        if mk is not None:
            votes[:, p] = model.votes[:, mk]
        else:
            # an event the model has not seen: its rows keep the relation they had before it
            before = current[:, merged[p - 1][0]] if p > 0 and merged[p - 1][0] is not None else None
            if before is None:
                prev = [q for q in range(p - 1, -1, -1) if merged[q][0] is not None]
                nxt = [q for q in range(p + 1, len(merged)) if merged[q][0] is not None]
                src = merged[prev[0]][0] if prev else (merged[nxt[0]][0] if nxt else None)
                before = current[:, src] if src is not None else np.ones(n_rows, dtype=np.uint8)
            votes[np.arange(n_rows), p, before] = 1
    for i, j in matched_rows:
        for p, (mk, ok) in enumerate(merged):
            if mk is not None and ok is not None:
                votes[i, p, obs_codes[j, ok]] += 1
    model.votes = votes
    model.col_weight = [model.col_weight[mk] if mk is not None else 0.0 for mk, _ in merged]
    # observation rows without a match become model rows (weight 0), over nodes mapped into the model
    nmap = _node_map(model, obs, matched_rows)
    taken = {n.id for n in model.nodes}
    for node in obs.nodes:
        if node.id not in nmap:
            new_id = node.id
            k = 2
            while new_id in taken:
                new_id, k = f"{node.id}#{k}", k + 1
            taken.add(new_id)
            nmap[node.id] = new_id
            model.nodes.append(Node(new_id, node.role, node.label))
    existing = {frozenset(p) for p in model.pairs}
    matched_obs = {j for _, j in matched_rows}
    obs_kinds = row_kinds(obs).tolist()
    new_rows = []
    for j, row in enumerate(obs.rows):
        if j in matched_obs:
            continue
        pair = (nmap[row.pair[0]], nmap[row.pair[1]])
        if frozenset(pair) in existing:
            continue  # the model already has this pair, matched to something else: observation noise
        existing.add(frozenset(pair))
        cells = np.zeros((len(merged), 3), dtype=np.int32)
        for p, (_, ok) in enumerate(merged):
            if ok is not None:
                cells[p, obs_codes[j, ok]] = 1
        new_rows.append(cells)
        model.pairs.append(pair)
        model.row_weight.append(0.0)
        model.kinds.append(obs_kinds[j])
    if new_rows:
        model.votes = np.concatenate([model.votes, np.stack(new_rows)], axis=0)


def anchors(sec: SEC) -> list[dict[str, Any]]:
    """The temporal anchors of a SEC: every N->T and T->N transition (row, key event, kind)."""
    out = []
    for row in sec.rows:
        rel = row.relations
        for k in range(1, len(rel)):
            kind = rel[k - 1] + "->" + rel[k]
            if kind in ("N->T", "T->N"):
                out.append({"row": list(row.pair), "event": k, "kind": kind})
    out.sort(key=lambda a: (a["event"], a["row"]))
    return out


def _consistent(rows: list[list[int]], pairs: list[tuple[str, str]]) -> list[list[int]]:
    """Repair absences that merging made contradictory: A where both nodes are present elsewhere becomes N."""
    n = len(rows[0]) if rows else 0
    present: dict[str, list[bool]] = {}
    for codes, (a, b) in zip(rows, pairs):
        for node in (a, b):
            p = present.setdefault(node, [False] * n)
            for k, c in enumerate(codes):
                if c != 0:
                    p[k] = True
    out = []
    for codes, (a, b) in zip(rows, pairs):
        out.append([1 if c == 0 and present[a][k] and present[b][k] else c for k, c in enumerate(codes)])
    return out


def learn(secs: Iterable[SecSource], label: str | None = None, threshold: float = DEFAULT_THRESHOLD,
          increment: float = DEFAULT_INCREMENT, *, match: float = DEFAULT_MATCH, gap: float = GAP_PENALTY,
          roles: bool | None = None, id: str | None = None, seed: str = "first",
          mode: str = "relations", column_threshold: float | None = None) -> SEC:
    """The model SEC of several observations of one manipulation (Fig. 8, step 5B).

    ``threshold`` (0..1) is the least confidence a row or column must reach to
    stay; ``increment`` (> 0) what a match adds to a weight; ``match`` the
    least similarity that counts as a match: for rows, equal entries at the
    best shift over the length of the shorter row (a short recording's row
    found in a long one matches); for columns, the column similarity. The result carries
    ``Row.confidence`` and ``Event.confidence`` in [0, 1], ``label``, and
    ``meta["learning"]`` (observations, parameters, raw weights) and
    ``meta["anchors"]`` (the N->T / T->N transitions).

    ``seed`` says which observation the model starts from: ``"first"`` (as in
    the paper) or ``"medoid"``, the one most similar to all others, so that a
    glitchy first recording cannot set the model's frame (the rest follow in
    their order). ``mode`` is the similarity measure's row comparison
    (``"relations"`` or ``"events"``, see :func:`sec_format.recognition.similarity.similarity`)
    used to match observations to the model. ``column_threshold`` (default:
    ``threshold``) applies to key events instead.
    """
    secs = as_secs(secs, "learn", "secs")
    observations = [s for s in secs]
    if not observations:
        raise ValueError("learning a model needs at least one SEC")
    if not 0.0 <= threshold <= 1.0:
        raise ValueError(f"threshold must be in [0, 1], not {threshold}")
    if not increment > 0:
        raise ValueError(f"increment must be positive, not {increment}")
    if column_threshold is not None and not 0.0 <= column_threshold <= 1.0:
        raise ValueError(f"column_threshold must be in [0, 1], not {column_threshold}")
    if not 0.0 <= match <= 1.0:
        raise ValueError(f"match must be in [0, 1], not {match}")
    if mode not in ("relations", "events"):
        raise ValueError(f"mode must be 'relations' or 'events', not {mode!r}")
    if seed not in ("first", "medoid"):
        raise ValueError(f"seed must be 'first' or 'medoid', not {seed!r}")
    compressed = [s.compressed() for s in observations]
    if seed == "medoid" and len(compressed) > 2:
        from .similarity import similarity_matrix

        totals = similarity_matrix(compressed, roles=roles, mode=mode).sum(axis=1)
        best = int(totals.argmax())
        order = [best] + [i for i in range(len(compressed)) if i != best]
        compressed = [compressed[i] for i in order]
        observations = [observations[i] for i in order]
    model = _start(compressed[0])
    for obs in compressed[1:]:
        _update(model, obs, increment, match, gap, roles, mode)
    n = len(compressed)
    row_conf = [min(1.0, (w + increment) / (increment * n)) for w in model.row_weight]
    col_conf = [min(1.0, (w + increment) / (increment * n)) for w in model.col_weight]
    keep_r = [i for i, c in enumerate(row_conf) if c >= threshold]
    col_threshold = threshold if column_threshold is None else column_threshold
    keep_c = [k for k, c in enumerate(col_conf) if c >= col_threshold]
    if not keep_r or not keep_c:
        what = "row" if not keep_r else "key event"
        raise InvalidSEC([Diagnostic("empty-model", f"no {what} of the model reaches the threshold {threshold} "
                                     f"over {n} observations; lower the threshold", Severity.ERROR, Location())])
    final = model.codes()
    codes = [[int(final[i, k]) for k in keep_c] for i in keep_r]
    pairs = [model.pairs[i] for i in keep_r]
    rconf = [row_conf[i] for i in keep_r]
    cconf = [col_conf[k] for k in keep_c]
    codes = _consistent(codes, pairs)
    # columns that became equal to their predecessor are no key events: merge, keeping the higher confidence
    cols: list[int] = []
    for k in range(len(cconf)):
        if cols and all(row[k] == row[cols[-1]] for row in codes):
            cconf[cols[-1]] = max(cconf[cols[-1]], cconf[k])
            continue
        cols.append(k)
    codes = [[row[k] for k in cols] for row in codes]
    cconf = [cconf[k] for k in cols]
    used = {x for p in pairs for x in p}
    nodes = [nd for nd in model.nodes if nd.id in used]
    rows = [Row(p, "".join(_LETTER[c] for c in r), round(conf, 6)) for p, r, conf in zip(pairs, codes, rconf)]
    events = [Event(confidence=round(c, 6)) for c in cconf]
    first = observations[0]
    claims = {s.manipulation for s in observations}
    name = label if label is not None else first.label
    sec = SEC(nodes, rows, events, id=id if id is not None else first.id, label=name,
              manipulation=first.manipulation if len(claims) == 1 else None)
    meta = {
        "learning": {
            "observations": n, "threshold": threshold, "column_threshold": col_threshold, "increment": increment, "match": match, "seed": seed, "mode": mode,
            "row_weights": [round(model.row_weight[i], 9) for i in keep_r],
            "column_weights": [round(model.col_weight[k], 9) for k in [keep_c[c] for c in cols]],
            "dropped_rows": len(model.pairs) - len(keep_r), "dropped_columns": model.n_cols - len(keep_c),
        },
        "anchors": anchors(sec),
    }
    return sec.replace(meta=meta)
