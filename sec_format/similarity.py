"""Similarity of two Semantic Event Chains (SPEC section 6; Aksoy et al. 2011).

The measure has two parts, both in [0, 1]:

* **spatial**: every row of one SEC is compared with every row of the other
  by a shifted sub-string match (slide the shorter row along the longer,
  count equal entries at the best shift, divide by the longer length). An
  optimal assignment (Hungarian method, :func:`scipy.optimize.linear_sum_assignment`)
  pairs the rows; rows left without partner count 0, so the mean is taken
  over the larger number of rows.
* **temporal**: with the rows in that correspondence, the columns are aligned
  in order (Needleman-Wunsch): an aligned pair scores the fraction of the
  corresponding rows that agree, every inserted or deleted column costs
  :data:`GAP_PENALTY`, and the total is divided by the longer number of columns.

The combined :attr:`Similarity.similarity` is ``weight * spatial + (1 - weight) * temporal``
(``weight`` 0.5 by default). Both SECs are first reduced to their informative
part (rows that never change are dropped, SPEC section 5) and compressed
(columns equal to their predecessor merged), so listing or leaving out
always-N rows, static background rows and repeated columns change nothing.
Rows are put in a canonical order (by role kind and content) before the
assignment, and the temporal score is taken as the better of the two
directions' assignments, so the measure is exactly symmetric and invariant to
row order and node renaming. See docs/similarity.md for the design.
"""

from __future__ import annotations

import functools
import math
import os
from dataclasses import dataclass
from typing import Iterable, Sequence

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy.optimize import linear_sum_assignment

from .model import SEC

__all__ = [
    "GAP_PENALTY",
    "ROLE_MISMATCH",
    "THRESHOLD",
    "Similarity",
    "Encoded",
    "encode",
    "similarity",
    "spatial_similarity",
    "temporal_similarity",
    "similarity_matrix",
]

#: cost of one inserted or deleted column in the temporal alignment (in units of one column)
GAP_PENALTY = 0.25
#: factor on the similarity of two rows whose pairs have different roles (hand-object vs object-object)
ROLE_MISMATCH = 0.5
#: the papers' decision threshold: two manipulations are the same from 65 % on
THRESHOLD = 0.65
#: weight of the tie-breaker in the row assignment (far below one entry's worth, 1/longest row)
_TIE = 1e-4

_CODE = {"A": 0, "N": 1, "T": 2}
_ROLE_CLASS = {"hand": 0, "background": 2}  # object and tool: 1 (a tool takes the hand's place in kind, not role)


@dataclass(frozen=True)
class Encoded:
    """A SEC prepared for comparison: informative rows, compressed columns, as a uint8 matrix.

    ``codes[i, k]`` is the relation (A=0, N=1, T=2) of row ``rows[i]`` (an index
    into the original ``SEC.rows``) at key event ``columns[k]`` (the first
    original column of each merged run). ``kinds`` holds the role kind of each
    row's pair; ``has_hand`` says whether any node is labelled a hand.
    Rows are sorted canonically (kind, then content), independent of node ids.
    """

    codes: np.ndarray
    rows: tuple[int, ...]
    columns: tuple[int, ...]
    kinds: np.ndarray
    has_hand: bool

    @property
    def shape(self) -> tuple[int, int]:
        return self.codes.shape  # type: ignore[return-value]


@dataclass(frozen=True)
class Similarity:
    """The result of comparing two SECs.

    ``row_map`` pairs original row indices ``(i, j)`` (``a.rows[i]`` with
    ``b.rows[j]``), ``row_scores`` gives each pair's row similarity, and
    ``column_map`` pairs original column indices of the aligned key events
    (for merged columns, the first of the run). Rows dropped as static and
    rows without partner do not appear.
    """

    spatial: float
    temporal: float
    similarity: float
    row_map: tuple[tuple[int, int], ...] = ()
    row_scores: tuple[float, ...] = ()
    column_map: tuple[tuple[int, int], ...] = ()

    def __float__(self) -> float:
        return self.similarity

    @property
    def same(self) -> bool:
        """Whether the papers would call the two the same manipulation (similarity >= 65 %)."""
        return self.similarity >= THRESHOLD

    def to_dict(self) -> dict[str, object]:
        return {"spatial": self.spatial, "temporal": self.temporal, "similarity": self.similarity,
                "row_map": [list(p) for p in self.row_map], "row_scores": list(self.row_scores),
                "column_map": [list(p) for p in self.column_map]}


# ------------------------------------------------------------------ encoding
def _role_class(role: str) -> int:
    return _ROLE_CLASS.get(role, 1)


def encode(sec: SEC, informative: bool = True) -> Encoded:
    """The comparison form of ``sec`` (cached): informative rows, compressed columns, canonical row order.

    With ``informative=False`` static rows are kept (model learning uses this).
    A SEC none of whose rows changes keeps all its rows, so every SEC has an encoding.
    """
    return _encode_cached(sec, informative)


@functools.lru_cache(maxsize=4096)
def _encode_cached(sec: SEC, informative: bool) -> Encoded:
    return _encode(sec, informative)


def _encode(sec: SEC, informative: bool) -> Encoded:
    table = np.frombuffer(b"".join(r.relations.encode("ascii") for r in sec.rows), dtype=np.uint8)
    lut = np.zeros(256, dtype=np.uint8)
    lut[ord("N")], lut[ord("T")] = 1, 2
    full = lut[table].reshape(len(sec.rows), sec.n_events)
    keep_rows = np.arange(full.shape[0])
    if informative:
        changing = np.flatnonzero((full != full[:, :1]).any(axis=1))
        if changing.size:
            keep_rows = changing
    codes = full[keep_rows]
    if codes.shape[1] > 1:
        differs = np.concatenate(([True], (codes[:, 1:] != codes[:, :-1]).any(axis=0)))
        keep_cols = np.flatnonzero(differs)
    else:
        keep_cols = np.arange(codes.shape[1])
    codes = codes[:, keep_cols]
    roles = {n.id: _role_class(n.role) for n in sec.nodes}
    kinds_all = []
    for i in keep_rows:
        x, y = sorted((roles[sec.rows[i].pair[0]], roles[sec.rows[i].pair[1]]))
        kinds_all.append(3 * x + y)
    kinds = np.asarray(kinds_all, dtype=np.int16)
    # canonical order: by kind, then by content (lexicographic over the codes)
    order = np.lexsort(tuple(codes[:, k] for k in range(codes.shape[1] - 1, -1, -1)) + (kinds,))
    codes = np.ascontiguousarray(codes[order])
    codes.setflags(write=False)
    kinds = kinds[order]
    kinds.setflags(write=False)
    return Encoded(codes, tuple(int(keep_rows[i]) for i in order), tuple(int(k) for k in keep_cols), kinds,
                   any(n.role == "hand" for n in sec.nodes))


# ------------------------------------------------------------------ the measure
def row_similarities(a: Encoded, b: Encoded, roles: bool | None = None) -> np.ndarray:
    """Matrix of shifted sub-string similarities of every row of ``a`` with every row of ``b``.

    ``roles``: weigh rows whose pairs differ in role kind by :data:`ROLE_MISMATCH`;
    ``None`` (default) does so when both SECs label a hand.
    """
    A, B = a.codes, b.codes
    la, lb = A.shape[1], B.shape[1]
    return _row_similarities(a, b, roles)[0]


def _row_similarities(a: Encoded, b: Encoded, roles: bool | None) -> tuple[np.ndarray, np.ndarray]:
    """Row similarities, and the assignment weights: the same plus a small tie-breaker.

    The tie-breaker is the mean match over all shifts: of two rows that match
    equally well at their best shift, the one that also agrees elsewhere (is
    more nearly in step) is preferred, which keeps the temporal part sound.
    """
    A, B = a.codes, b.codes
    la, lb = A.shape[1], B.shape[1]
    if la <= lb:
        windows = sliding_window_view(B, la, axis=1)  # (rb, shifts, la)
        counts = (A[:, None, None, :] == windows[None, :, :, :]).sum(axis=3)
    else:
        windows = sliding_window_view(A, lb, axis=1)  # (ra, shifts, lb)
        counts = (windows[:, None, :, :] == B[None, :, None, :]).sum(axis=3)
    longer = float(max(la, lb))
    sims = counts.max(axis=2) / longer
    if counts.shape[2] > 1:
        weights = sims + _TIE * counts.mean(axis=2) / longer
    else:
        weights = sims
    if roles is None:
        roles = a.has_hand and b.has_hand
    if roles:
        same = a.kinds[:, None] == b.kinds[None, :]
        sims = np.where(same, sims, sims * ROLE_MISMATCH)
        weights = np.where(same, weights, weights * ROLE_MISMATCH)
    return sims, weights


def _assign(sims: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Optimal row assignment (maximal total similarity), rows sorted."""
    ri, ci = linear_sum_assignment(sims, maximize=True)
    return ri, ci


def _align(cs: list[list[float]], gap: float) -> tuple[float, list[tuple[int, int]]]:
    """Needleman-Wunsch over columns: best total of aligned column similarities minus gap costs, and the alignment."""
    n, m = len(cs), len(cs[0])
    prev = [-gap * j for j in range(m + 1)]
    moves: list[bytearray] = [bytearray(m + 1)]
    for j in range(1, m + 1):
        moves[0][j] = 2
    for i in range(1, n + 1):
        row_c = cs[i - 1]
        cur = [-gap * i] + [0.0] * m
        mv = bytearray(m + 1)
        mv[0] = 1
        left = cur[0]
        for j in range(1, m + 1):
            diag = prev[j - 1] + row_c[j - 1]
            up = prev[j] - gap
            lf = left - gap
            if diag >= up and diag >= lf:
                best, move = diag, 0
            elif up >= lf:
                best, move = up, 1
            else:
                best, move = lf, 2
            cur[j] = best
            mv[j] = move
            left = best
        moves.append(mv)
        prev = cur
    total = prev[m]
    pairs: list[tuple[int, int]] = []
    i, j = n, m
    while i > 0 or j > 0:
        move = moves[i][j]
        if move == 0:
            pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif move == 1:
            i -= 1
        else:
            j -= 1
    pairs.reverse()
    return total, pairs


def _temporal(a: Encoded, b: Encoded, ri: np.ndarray, ci: np.ndarray, gap: float) -> tuple[float, list[tuple[int, int]]]:
    """Temporal similarity for a given row correspondence, and the column alignment."""
    ca = a.codes[ri].T  # (la, k)
    cb = b.codes[ci].T  # (lb, k)
    colsim = (ca[:, None, :] == cb[None, :, :]).mean(axis=2)
    total, pairs = _align(colsim.tolist(), gap)
    score = total / max(ca.shape[0], cb.shape[0])
    return min(1.0, max(0.0, score)), pairs


def _compare(a: Encoded, b: Encoded, weight: float, gap: float, roles: bool | None) -> Similarity:
    sims, weights = _row_similarities(a, b, roles)
    rows = max(sims.shape)
    ri, ci = _assign(weights)
    spatial = math.fsum(sims[ri, ci].tolist()) / rows
    temporal, cols = _temporal(a, b, ri, ci, gap)
    # on ties the assignment found from b's side may differ: keep the better one, so that a~b == b~a exactly
    cj, rj = _assign(weights.T)
    if set(zip(ri.tolist(), ci.tolist())) != set(zip(rj.tolist(), cj.tolist())):
        spatial = max(spatial, math.fsum(sims[rj, cj].tolist()) / rows)
        other, cols2 = _temporal(a, b, rj, cj, gap)
        if other > temporal:
            temporal, cols, ri, ci = other, cols2, rj, cj
    spatial = min(1.0, spatial)
    combined = weight * spatial + (1.0 - weight) * temporal
    pairs = sorted(zip((a.rows[i] for i in ri.tolist()), (b.rows[j] for j in ci.tolist()), sims[ri, ci].tolist()))
    return Similarity(
        spatial=spatial, temporal=temporal, similarity=combined,
        row_map=tuple((i, j) for i, j, _ in pairs),
        row_scores=tuple(float(s) for *_, s in pairs),
        column_map=tuple((a.columns[i], b.columns[j]) for i, j in cols),
    )


def _check_weight(weight: float) -> None:
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"weight must be in [0, 1], not {weight}")


def similarity(a: SEC, b: SEC, *, weight: float = 0.5, gap: float = GAP_PENALTY,
               roles: bool | None = None) -> Similarity:
    """Compare two SECs: spatial, temporal and combined similarity in [0, 1], with the correspondences.

    ``weight`` is the share of the spatial part in the combined score; ``gap``
    the cost of an inserted or deleted column; ``roles`` whether rows of
    different role kinds (hand-object vs object-object) are weighed down by
    :data:`ROLE_MISMATCH` (default: when both SECs label a hand).
    """
    _check_weight(weight)
    return _compare(encode(a), encode(b), weight, gap, roles)


def spatial_similarity(a: SEC, b: SEC, *, roles: bool | None = None) -> float:
    """The spatial part alone: mean shifted-match similarity of optimally assigned rows."""
    return similarity(a, b, roles=roles).spatial


def temporal_similarity(a: SEC, b: SEC, *, gap: float = GAP_PENALTY, roles: bool | None = None) -> float:
    """The temporal part alone: aligned columns under the optimal row correspondence."""
    return similarity(a, b, gap=gap, roles=roles).temporal


# ------------------------------------------------------------------ matrices
_WORKER_ENC: list[Encoded] = []
_WORKER_OPTS: tuple[float, float, bool | None] = (0.5, GAP_PENALTY, None)


def _init_worker(encoded: list[Encoded], opts: tuple[float, float, bool | None]) -> None:
    global _WORKER_ENC, _WORKER_OPTS
    _WORKER_ENC, _WORKER_OPTS = encoded, opts


def _matrix_row(i: int) -> tuple[int, list[float]]:
    w, g, r = _WORKER_OPTS
    enc = _WORKER_ENC
    return i, [_compare(enc[i], enc[j], w, g, r).similarity for j in range(i + 1, len(enc))]


def similarity_matrix(secs: Sequence[SEC] | Iterable[SEC], workers: int = 1, *, weight: float = 0.5,
                      gap: float = GAP_PENALTY, roles: bool | None = None,
                      progress: "object | None" = None) -> np.ndarray:
    """Symmetric matrix of combined similarities (1.0 on the diagonal).

    ``workers > 1`` spreads the rows over processes; ``progress`` is an
    optional callable called with the number of finished matrix rows.
    """
    _check_weight(weight)
    encoded = [encode(s) for s in secs]
    n = len(encoded)
    out = np.eye(n, dtype=float)
    opts = (weight, gap, roles)
    if workers is None or workers < 1:
        workers = os.cpu_count() or 1

    def put(i: int, values: list[float]) -> None:
        out[i, i + 1:] = values
        out[i + 1:, i] = values
        if callable(progress):
            progress(1)

    if workers == 1 or n < 8:
        _init_worker(encoded, opts)
        for i in range(n):
            put(*_matrix_row(i))
        return out
    import multiprocessing as mp

    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    # longest rows first so the work balances
    with ctx.Pool(workers, initializer=_init_worker, initargs=(encoded, opts)) as pool:
        for i, values in pool.imap_unordered(_matrix_row, range(n), chunksize=max(1, n // (8 * workers))):
            put(i, values)
    return out
