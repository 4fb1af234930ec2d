"""Similarity of two Semantic Event Chains (SPEC section 6; Aksoy et al. 2011).

The measure has two parts, both in [0, 1]:

* **spatial**: every row of one SEC is compared with every row of the other
  by a shifted sub-string match (slide the shorter row along the longer,
  count equal entries at the best shift, divide by the longer length). An
  optimal assignment (Hungarian method, :func:`scipy.optimize.linear_sum_assignment`; for a few rows of
  distinct contents, the same assignment by a dynamic programme over subsets of rows)
  pairs the rows; rows left without partner count 0. The total is divided by
  ``2 ra rb / (ra + rb)``: the mean of the two directional means (total / ra,
  total / rb), symmetric and tolerant of extra rows on one side.
* **temporal**: with the rows in that correspondence, the columns are aligned
  in order (Needleman-Wunsch): an aligned pair scores the fraction of the
  corresponding rows that agree, every inserted or deleted column costs
  :data:`GAP_PENALTY`, and the total is divided by ``2 la lb / (la + lb)``.

The combined :attr:`Similarity.similarity` is ``weight * spatial + (1 - weight) * temporal``
(``weight`` 0.5 by default). Both SECs are first reduced to their informative
part (rows that never change are dropped, SPEC section 5) and compressed
(columns equal to their predecessor merged), so listing or leaving out
always-N rows, static background rows and repeated columns change nothing.
With ``mode="events"`` rows are compared by their own sequences of changes
instead of on the shared timeline. The assignment's tie-breakers depend only
on row content, so the measure is exactly symmetric and invariant to row
order and node renaming. See docs/similarity.md for the design.
"""

from __future__ import annotations

import functools
import itertools
import math
import operator
import os
import sys
import zlib
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from ..core.model import SEC
from ..core.inputs import SecSource, as_sec, as_secs

__all__ = [
    "GAP_PENALTY",
    "ROLE_MISMATCH",
    "THRESHOLD",
    "MAX_PAIRS",
    "MODES",
    "Similarity",
    "similarity_score",
    "Encoded",
    "Correspondence",
    "encode",
    "encode_codes",
    "clear_cache",
    "correspond",
    "relation_codes",
    "row_kinds",
    "row_similarities",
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

_CODE = {"A": 0, "N": 1, "T": 2}
#: how rows are compared (see :func:`similarity`)
MODES = ("relations", "events")
#: SECs up to this size (after reduction) take the plain-Python path: numpy's per-call cost dominates there
#: (up to 3 rows the assignments are tried unrolled, beyond by a dynamic programme over subsets of rows)
_SMALL_ROWS = 6
_SMALL_COLUMNS = 16
#: up to this many corresponding rows, column similarities are looked up in a table (3**k x 3**k entries)
_TABLE_ROWS = 3
_ROLE_CLASS = {"hand": 0, "background": 2}  # object and tool: 1 (a tool takes the hand's place in kind, not role)


#: codes (bytes 0, 1, 2) as the ASCII digits of the N mask, the T mask and a base-3 number
_AS_N = bytes.maketrans(b"\x00\x01\x02", b"010")
_AS_T = bytes.maketrans(b"\x00\x01\x02", b"001")
_AS_DIGIT = bytes.maketrans(b"\x00\x01\x02", b"012")


class _PyCopy:
    """The small-SEC path's plain-Python copy of an :class:`Encoded`, made once per encoding.

    ``masks`` holds per row the (N, T) bit masks of its codes (first column in
    the highest bit), ``kinds`` and ``tags`` as lists; :meth:`columns` gives,
    for a sequence of rows, each column's (N, T) bit masks over those rows
    (the first row in the lowest bit), cached since a small SEC has few such
    sequences. Comparing two columns is then two XORs and a popcount.
    """

    __slots__ = ("rows", "masks", "kinds", "tags", "n", "_columns", "_column_masks", "items")

    def __init__(self, rows: list[list[int]], kinds: list[int], tags: list[float],
                 raw: list[bytes] | None = None) -> None:
        n = len(rows[0])
        self.rows, self.kinds, self.tags, self.n = rows, kinds, tags, n
        # the codes as bytes (``raw``, when the caller has them) read as binary (N, T: first column in the
        # highest bit) and as base-3 numbers
        if raw is None:
            raw = [bytes(row) for row in rows]
        self.masks = [(int(b.translate(_AS_N), 2), int(b.translate(_AS_T), 2)) for b in raw]
        #: rows of at most _TABLE_COLUMNS key events: (base-3 code of the row, kind, tag), for _row_table
        self.items = ([(int(b[::-1].translate(_AS_DIGIT), 3), kind, tag)
                       for b, kind, tag in zip(raw, kinds, tags)] if n <= _TABLE_COLUMNS else None)
        self._columns: dict[tuple[int, ...], list[int]] = {}
        self._column_masks: dict[tuple[int, ...], list[tuple[int, int]]] = {}

    def column_masks(self, ri: tuple[int, ...]) -> list[tuple[int, int]]:
        """Per column, the (N, T) bit masks of rows ``ri`` (bit p for row ``ri[p]``): for more corresponding
        rows than a column table holds."""
        hit = self._column_masks.get(ri)
        if hit is None:
            picked = [self.rows[i] for i in ri]
            hit = [(sum(1 << p for p, row in enumerate(picked) if row[x] == 1),
                    sum(1 << p for p, row in enumerate(picked) if row[x] == 2)) for x in range(self.n)]
            self._column_masks[ri] = hit
        return hit

    def columns(self, ri: tuple[int, ...]) -> list[int]:
        """Per column, the codes of rows ``ri`` as one base-3 number (digit p for row ``ri[p]``)."""
        hit = self._columns.get(ri)
        if hit is None:
            picked = [self.rows[i] for i in ri]
            hit = [sum(row[x] * 3 ** p for p, row in enumerate(picked)) for x in range(self.n)]
            self._columns[ri] = hit
        return hit


#: rows up to this many key events are compared with an equally long row by one look-up (3**4 x 3**4 table)
_TABLE_COLUMNS = 4


def _row_table(n: int) -> list[list[float]]:
    """Similarity of every pair of equally long rows of ``n`` codes (base-3 numbers, digit x for column x),
    as the general path computes it: the equal entries counted, times ``1 / n``."""
    table = _ROW_TABLES.get(n)
    if table is None:
        digits = [[code // 3 ** x % 3 for x in range(n)] for code in range(3 ** n)]
        inv = 1.0 / n
        table = _ROW_TABLES[n] = [[sum(map(operator.eq, x, y)) * inv for y in digits] for x in digits]
    return table


_ROW_TABLES: dict[int, list[list[float]]] = {}


def _column_table(k: int, same: int) -> list[list[float]]:
    """Column similarities of every pair of base-3 column codes over ``k`` rows, as the general path computes
    them: the agreeing rows counted (weight 1, or :data:`ROLE_MISMATCH` for rows whose bit is not in
    ``same``), summed in row order, times ``1 / k``."""
    key = (k, same, ROLE_MISMATCH)
    table = _COLUMN_TABLES.get(key)
    if table is None:
        digits = [[code // 3 ** p % 3 for p in range(k)] for code in range(3 ** k)]
        invk = 1.0 / k
        full = (1 << k) - 1
        if same == full:
            table = [[sum(map(operator.eq, x, y)) * invk for y in digits] for x in digits]
        else:
            w = [1.0 if same >> p & 1 else ROLE_MISMATCH for p in range(k)]
            table = [[sum(wp for wp, xp, yp in zip(w, x, y) if xp == yp) * invk for y in digits] for x in digits]
        _COLUMN_TABLES[key] = table
    return table


_COLUMN_TABLES: dict[tuple[int, int, float], list[list[float]]] = {}


#: for each (rows of one side, rows of the other) of a small pair, the assignments in itertools order
_PERMS = {(x, y): list(itertools.permutations(range(y), x)) for x in range(1, 4) for y in range(1, 4) if x <= y}
_RANGES = {x: tuple(range(x)) for x in range(1, 4)}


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
    #: per row a number in (0, 1) fixed by its content and kind (breaks ties the same way from both sides)
    tags: np.ndarray = field(init=False, repr=False, compare=False)  # derived in __post_init__, never passed
    #: how rows are compared: "relations" (on the shared key-event timeline) or "events" (each row's own changes)
    mode: str = "relations"
    #: plain-Python copy for the small-SEC path (codes as lists, bit masks per row and per column, kinds, tags)
    py: _PyCopy | None = field(repr=False, compare=False, default=None)
    #: events mode: each row's relations with repeats collapsed (N N T T N -> N T N), padded with 3, and lengths
    ev: np.ndarray | None = field(repr=False, compare=False, default=None)
    ev_len: np.ndarray | None = field(repr=False, compare=False, default=None)
    #: whether no two rows have the same kind and codes (then the optimal row assignment is unique)
    distinct: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {', '.join(MODES)}, not {self.mode!r}")
        r, n = self.codes.shape
        tags = np.array([(zlib.crc32(bytes([int(k)]) + row.tobytes()) + 1) / 4294967298.0
                         for k, row in zip(self.kinds, self.codes)])
        tags.setflags(write=False)
        object.__setattr__(self, "tags", tags)
        object.__setattr__(self, "distinct", _distinct_rows(self.codes, self.kinds))
        if self.mode == "events":
            keep = np.ones((r, n), dtype=bool)
            keep[:, 1:] = self.codes[:, 1:] != self.codes[:, :-1]
            lengths = keep.sum(axis=1)
            ev = np.full((r, int(lengths.max())), 3, dtype=np.uint8)
            for i in range(r):
                ev[i, : lengths[i]] = self.codes[i, keep[i]]
            for name, value in (("ev", ev), ("ev_len", lengths.astype(np.int64))):
                value.setflags(write=False)
                object.__setattr__(self, name, value)
        elif r <= _SMALL_ROWS and n <= _SMALL_COLUMNS:
            object.__setattr__(self, "py", _PyCopy(self.codes.tolist(), self.kinds.tolist(), tags.tolist()))

    @property
    def shape(self) -> tuple[int, int]:
        return self.codes.shape  # type: ignore[return-value]

    @property
    def small(self) -> bool:
        return self.py is not None


def _distinct_rows(codes: np.ndarray, kinds: np.ndarray) -> bool:
    """Whether no two rows share kind and codes (rows sorted by kind, then content: such rows are adjacent)."""
    if codes.shape[0] < 2:
        return True
    return not bool(((codes[1:] == codes[:-1]).all(axis=1) & (kinds[1:] == kinds[:-1])).any())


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


def encode(sec: SEC, informative: bool = True, mode: str = "relations") -> Encoded:
    """The comparison form of ``sec`` (cached): informative rows, compressed columns, canonical row order.

    With ``informative=False`` static rows are kept (model learning uses this).
    A SEC none of whose rows changes keeps all its rows, so every SEC has an encoding.
    """
    key = (id(sec), informative, mode)
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is sec:
        return hit[1]
    enc = _encode(sec, informative, mode)
    _CACHE[key] = (sec, enc)  # holding the SEC keeps its id from being reused while cached
    if len(_CACHE) > _CACHE_SIZE:
        del _CACHE[next(iter(_CACHE))]
    return enc


#: encodings of recently compared SECs, keyed by identity (SECs are immutable); oldest dropped first
_CACHE: dict[tuple[int, bool, str], tuple[SEC, Encoded]] = {}
_CACHE_SIZE = 4096


def clear_cache() -> None:
    """Forget all cached encodings."""
    _CACHE.clear()


_LUT = np.zeros(256, dtype=np.uint8)
_LUT[ord("N")], _LUT[ord("T")] = 1, 2


def relation_codes(sec: SEC) -> np.ndarray:
    """The SEC's relations as a (rows, key events) uint8 matrix: A=0, N=1, T=2."""
    table = np.frombuffer(b"".join(r.relations.encode("ascii") for r in sec.rows), dtype=np.uint8)
    return _LUT[table].reshape(len(sec.rows), sec.n_events)


def row_kinds(sec: SEC) -> np.ndarray:
    """Per row the role kind of its pair (hand, object/tool, background: 3 x 3 sorted combinations)."""
    roles = {n.id: _role_class(n.role) for n in sec.nodes}
    kinds = []
    for r in sec.rows:
        x, y = sorted((roles[r.pair[0]], roles[r.pair[1]]))
        kinds.append(3 * x + y)
    return np.asarray(kinds, dtype=np.int16)


#: relation letters as code digits, for str.translate
_DIGITS = str.maketrans("ANT", "\x00\x01\x02")


def _encode_small(sec: SEC, informative: bool) -> Encoded | None:
    """:func:`_encode` in plain Python for a SEC that reduces to the small-SEC path's size (relations mode),
    else None: on a handful of short rows numpy's per-call cost is most of an encoding's (a cold comparison
    pays two). The same reduction, canonical order (a stable sort by kind, then content, as ``np.lexsort``),
    tags and plain-Python copy as the general encoding; tests compare the two on every SEC they read."""
    rels = [r.relations for r in sec.rows]
    n = sec.n_events
    if not rels or not n:
        return None
    keep = [i for i, r in enumerate(rels) if r.count(r[0]) != n] if informative else []
    if not keep:
        keep = list(range(len(rels)))
    if len(keep) > _SMALL_ROWS:
        return None
    picked = [rels[i].translate(_DIGITS).encode("latin-1") for i in keep]
    columns = list(zip(*picked))
    keep_cols = [0] + [k for k in range(1, n) if columns[k] != columns[k - 1]]
    if len(keep_cols) > _SMALL_COLUMNS:
        return None
    if len(keep_cols) == n:
        codes_all = picked
    elif len(keep_cols) == 1:
        codes_all = [row[:1] for row in picked]
    else:
        get = operator.itemgetter(*keep_cols)
        codes_all = [bytes(get(row)) for row in picked]
    roles: dict[str, int] = {}
    has_hand = False
    for node in sec.nodes:
        role = node.role
        roles[node.id] = _ROLE_CLASS.get(role, 1)
        has_hand = has_hand or role == "hand"
    kinds_all = []
    for i in keep:
        x, y = (roles[v] for v in sec.rows[i].pair)
        kinds_all.append(3 * x + y if x <= y else 3 * y + x)
    order = sorted(range(len(keep)), key=lambda i: (kinds_all[i], codes_all[i]))
    kinds = [kinds_all[i] for i in order]
    codes = [codes_all[i] for i in order]
    tag_list = [(zlib.crc32(bytes((k,)) + c) + 1) / 4294967298.0 for k, c in zip(kinds, codes)]
    codes_a = np.frombuffer(b"".join(codes), dtype=np.uint8).reshape(len(codes), len(keep_cols))
    kinds_a = np.array(kinds, dtype=np.int16)
    tags = np.array(tag_list)
    for arr in (kinds_a, tags):
        arr.setflags(write=False)
    out = object.__new__(Encoded)  # the fields __init__ and __post_init__ would set, without recomputing them
    out.__dict__.update(codes=codes_a, rows=tuple(keep[i] for i in order), columns=tuple(keep_cols), kinds=kinds_a,
                        has_hand=has_hand, tags=tags, mode="relations",
                        distinct=all(map(operator.ne, zip(kinds[1:], codes[1:]), zip(kinds, codes))),
                        py=_PyCopy([list(c) for c in codes], kinds, tag_list, codes), ev=None, ev_len=None)
    return out


def _encode(sec: SEC, informative: bool, mode: str = "relations") -> Encoded:
    if mode == "relations" and len(sec.rows) <= 4 * _SMALL_ROWS:
        small = _encode_small(sec, informative)
        if small is not None:
            return small
    return _encode_arrays(sec, informative, mode)


def _encode_arrays(sec: SEC, informative: bool, mode: str = "relations") -> Encoded:
    """The general encoding, with numpy (the reference :func:`_encode_small` is checked against)."""
    full = relation_codes(sec)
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
    return encode_codes(codes[:, keep_cols], row_kinds(sec)[keep_rows], any(n.role == "hand" for n in sec.nodes),
                        keep_rows.tolist(), keep_cols.tolist(), mode=mode)


def encode_codes(codes: np.ndarray, kinds: Sequence[int] | np.ndarray, has_hand: bool,
                 rows: Sequence[int] | None = None, columns: Sequence[int] | None = None,
                 mode: str = "relations") -> Encoded:
    """An :class:`Encoded` from a code matrix as it is (no rows dropped, no columns merged), rows sorted canonically.

    ``rows``/``columns`` name the original index of each row/column (default: 0, 1, ...).
    """
    codes = np.asarray(codes, dtype=np.uint8)
    kinds_a = np.asarray(kinds, dtype=np.int16)
    r, n = codes.shape
    if r == 0 or n == 0:
        raise ValueError("nothing to compare: a SEC needs at least one row and one key event")
    rows_t = list(range(r)) if rows is None else list(rows)
    cols_t = tuple(range(n)) if columns is None else tuple(int(c) for c in columns)
    # canonical order: by kind, then by content (lexicographic over the codes)
    order = np.lexsort(tuple(codes[:, k] for k in range(n - 1, -1, -1)) + (kinds_a,))
    codes = np.ascontiguousarray(codes[order])
    codes.setflags(write=False)
    kinds_a = np.ascontiguousarray(kinds_a[order])
    kinds_a.setflags(write=False)
    return Encoded(codes, tuple(int(rows_t[i]) for i in order), cols_t, kinds_a, bool(has_hand), mode=mode)


# ------------------------------------------------------------------ the measure
def row_similarities(a: Encoded, b: Encoded, roles: bool | None = None) -> np.ndarray:
    """Matrix of shifted sub-string similarities of every row of ``a`` with every row of ``b``.

    ``roles``: weigh rows whose pairs differ in role kind by :data:`ROLE_MISMATCH`;
    ``None`` (default) does so when both SECs label a hand.
    """
    return _row_similarities(a, b, roles)[0]


@functools.lru_cache(maxsize=1024)
def _windows(short: int, long: int) -> np.ndarray:
    """Column indices of every placement of a row of length ``short`` along one of length ``long``."""
    return np.arange(long - short + 1)[:, None] + np.arange(short)[None, :]


def _roles_on(a: Encoded, b: Encoded, roles: bool | None) -> bool:
    """Whether role kinds weigh in: as asked, or by default when both SECs label a hand."""
    return (a.has_hand and b.has_hand) if roles is None else bool(roles)


def _row_similarities(a: Encoded, b: Encoded, roles: bool | None) -> tuple[np.ndarray, np.ndarray]:
    """Row similarities, and the weights the assignment maximises: the same plus two tie-breakers.

    Equal entries are counted by broadcasting comparisons of the uint8 codes
    over all row pairs and shifts at once (no BLAS, whose thread pool costs
    more than it saves at these sizes). First tie-breaker: the mean match
    over all shifts, so that of two rows matching equally well at their best
    shift the one more nearly in step wins (this keeps the temporal part
    sound). Second: a tiny product of per-row content tags, which makes the
    optimum unique up to swapping rows of identical content, so that the
    assignment found from either side is the same (exact symmetry) and does not
    depend on row order. Both are scaled to stay below one entry's worth.
    """
    if a.mode != b.mode:
        raise ValueError(f"cannot compare encodings of different modes ({a.mode}, {b.mode})")
    if a.mode == "events":
        return _event_row_similarities(a, b, roles)
    A, B = a.codes, b.codes
    (ra, la), (rb, lb) = A.shape, B.shape
    longer = max(la, lb)
    inv = 1.0 / longer
    tie = 0.25 * inv / max(ra, rb)  # all rows' tie terms together stay below half an entry
    best, total, shifts = _shifted_counts(A, B)
    sims = best * inv
    weights = sims if shifts == 1 else sims + total * (tie * inv / shifts)
    if _roles_on(a, b, roles):
        same = a.kinds[:, None] == b.kinds[None, :]
        if not same.all():
            factor = np.where(same, 1.0, ROLE_MISMATCH)
            sims = sims * factor
            weights = sims if weights is sims else weights * factor
    # below the granularity of the first tie-breaker, summed over all rows
    scale = 0.25 * tie * inv / (shifts * max(ra, rb))
    weights = weights + np.multiply.outer(a.tags, b.tags) * scale
    return sims, weights


#: elements one broadcast comparison may hold; larger work is done in blocks of rows
_BLOCK = 1 << 22
#: most row pairs (or key-event pairs) a comparison takes on: beyond, the matrices alone need gigabytes
MAX_PAIRS = 16_000_000


def _check_size(a: Encoded, b: Encoded) -> None:
    """Refuse comparisons whose row or key-event pair matrices would not fit in memory (hostile input)."""
    (ra, la), (rb, lb) = a.codes.shape, b.codes.shape
    if ra * rb > MAX_PAIRS or la * lb > MAX_PAIRS:
        raise ValueError(f"SECs too large to compare: {ra} x {rb} informative rows, {la} x {lb} key events "
                         f"(at most {MAX_PAIRS:,} pairs of rows and of key events)")


def _shifted_counts(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """Per row pair the equal entries at the best placement of the shorter row in the longer, their sum
    over all placements, and the number of placements; computed in blocks of rows to bound memory."""
    (ra, la), (rb, lb) = A.shape, B.shape
    short = min(la, lb)
    shifts = abs(la - lb) + 1
    best = np.zeros((ra, rb), dtype=np.int64)
    total = np.zeros((ra, rb), dtype=np.int64)
    if la == lb:
        step = max(1, _BLOCK // max(1, rb * la))
        for i in range(0, ra, step):
            best[i:i + step] = np.count_nonzero(A[i:i + step, None, :] == B[None, :, :], axis=2)
        total = best
        return best, total, 1
    win = _windows(short, max(la, lb))
    step = max(1, _BLOCK // max(1, rb * shifts * short))
    b_win = B[:, win][None, :, :, :] if la < lb else None  # (1, rb, shifts, la), shared by all blocks
    for i in range(0, ra, step):
        if b_win is not None:
            counts = np.count_nonzero(A[i:i + step, None, None, :] == b_win, axis=3)
        else:
            counts = np.count_nonzero(A[i:i + step][:, win][:, None, :, :] == B[None, :, None, :], axis=3)
        best[i:i + step] = counts.max(axis=2)
        total[i:i + step] = counts.sum(axis=2)
    return best, total, shifts


#: events mode: up to this many (row pair x sequence length), the row similarities are counted in plain
#: Python (numpy's per-call cost is most of the work there; MANIAC's cleaned recordings are mostly so small)
_EVENT_PLAIN_WORK = 2048


def _event_row_similarities_plain(a: Encoded, b: Encoded, roles: bool | None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_event_row_similarities` for small encodings, by plain loops: the same counts, and every float
    by the same operations in the same order (so bit-identical arrays; tests compare the two)."""
    assert a.ev is not None and b.ev is not None and a.ev_len is not None and b.ev_len is not None
    seq_a = [row[:n] for row, n in zip(a.ev.tolist(), a.ev_len.tolist())]
    seq_b = [row[:n] for row, n in zip(b.ev.tolist(), b.ev_len.tolist())]
    ra, rb = len(seq_a), len(seq_b)
    counts: list[list[tuple[int, int, int, int]]] = []  # per pair: best, total, longer, placements
    top = top_places = 0
    for x in seq_a:
        p = len(x)
        row = []
        for y in seq_b:
            q = len(y)
            if p <= q:
                short, long_, span = x, y, q - p
            else:
                short, long_, span = y, x, p - q
            best = total = 0
            for shift in range(span + 1):
                c = sum(map(operator.eq, short, long_[shift:]))
                total += c
                if c > best:
                    best = c
            longer = q if q > p else p
            row.append((best, total, longer, span + 1))
            if longer > top:
                top = longer
            if span + 1 > top_places:
                top_places = span + 1
        counts.append(row)
    many = ra if ra > rb else rb
    topf = float(top)
    tie = 0.25 / (topf * topf * many)
    scale = 0.25 * tie / (topf * float(top_places) * many)
    on = _roles_on(a, b, roles)
    kinds_a, kinds_b = a.kinds.tolist(), b.kinds.tolist()
    mixed = on and any(ka != kb for ka in kinds_a for kb in kinds_b)
    tags_a, tags_b = a.tags.tolist(), b.tags.tolist()
    sims, weights = [], []
    for i, row in enumerate(counts):
        srow, wrow = [], []
        for j, (best, total, longer, places) in enumerate(row):
            lf = float(longer)
            sim = best / lf
            w = sim + total / (lf * float(places)) * tie
            if mixed:
                factor = 1.0 if kinds_a[i] == kinds_b[j] else ROLE_MISMATCH
                sim = sim * factor
                w = w * factor
            srow.append(sim)
            wrow.append(w + tags_a[i] * tags_b[j] * scale)
        sims.append(srow)
        weights.append(wrow)
    return np.array(sims), np.array(weights)


def _event_windows(B4: np.ndarray, shifts: np.ndarray, P: int) -> np.ndarray:
    """Per row of ``B4`` (b's sequences, padded with 4) and per shift, the ``P`` entries a's positions
    0..P-1 meet (b's position x + shift for a's x; 4, which matches nothing, outside b): shape (rb, shifts, P)."""
    rb, Q = B4.shape
    lo = int(shifts[0])
    left, right = max(0, -lo), max(0, int(shifts[-1]) + P - Q)
    padded = np.full((rb, left + Q + right), 4, dtype=np.uint8)
    padded[:, left:left + Q] = B4
    return padded[:, (shifts + left)[:, None] + np.arange(P)]


def _event_counts(A: np.ndarray, windows: np.ndarray) -> np.ndarray:
    """The entries of each row pair that agree at each shift: rows of ``A`` (a's sequences, padded with 3)
    against :func:`_event_windows`, all pairs and shifts in one broadcast comparison: (ra, rb, shifts)."""
    return np.count_nonzero(A[:, None, None, :] == windows[None], axis=3)


def _event_counts_reference(A: np.ndarray, B4: np.ndarray, shifts: np.ndarray) -> np.ndarray:
    """The entries of each row pair that agree at each shift, one shift at a time (the reference the
    vectorised counts of :func:`_event_row_similarities` are tested against)."""
    (ra, P), (rb, Q) = A.shape, B4.shape
    counts = np.zeros((ra, rb, len(shifts)), dtype=np.int64)
    for d, shift in enumerate(shifts.tolist()):
        x0, x1 = max(0, shift), min(Q, P + shift)  # b's columns x0..x1 meet a's x0-shift..x1-shift
        if x1 > x0:
            counts[:, :, d] = np.count_nonzero(A[:, None, x0 - shift:x1 - shift] == B4[None, :, x0:x1], axis=2)
    return counts


def _event_row_similarities(a: Encoded, b: Encoded, roles: bool | None) -> tuple[np.ndarray, np.ndarray]:
    """Events mode: rows compared by their own sequences of relations (repeats collapsed), each pair
    normalised by its longer sequence; otherwise as :func:`_row_similarities` (same tie-breakers)."""
    A, B = a.ev, b.ev
    pa, pb = a.ev_len, b.ev_len
    assert A is not None and B is not None and pa is not None and pb is not None
    (ra, P), (rb, Q) = A.shape, B.shape
    if ra * rb * (P if P > Q else Q) <= _EVENT_PLAIN_WORK:
        return _event_row_similarities_plain(a, b, roles)
    B4 = np.where(B == 3, 4, B).astype(np.uint8)  # a's padding (3) and b's (4) never match anything
    # a placement (b's row shifted by ``shift`` against a's) is valid when the shorter sequence lies wholly
    # inside the longer: lo <= shift <= hi per pair; only the shifts some pair needs are counted
    lo = np.minimum(0, pb[None, :] - pa[:, None])
    hi = np.maximum(0, pb[None, :] - pa[:, None])
    shifts = np.arange(int(lo.min()), int(hi.max()) + 1)
    best = np.zeros((ra, rb), dtype=np.int64)
    total = np.zeros((ra, rb), dtype=np.int64)
    step = max(1, _BLOCK // max(1, rb * len(shifts) * P))  # (block, rb, shifts, P) comparisons at once
    windows = _event_windows(B4, shifts, P)
    for i in range(0, ra, step):
        blk = A[i:i + step]
        counts = _event_counts(blk, windows)
        valid = (shifts[None, None, :] >= lo[i:i + step, :, None]) & (shifts[None, None, :] <= hi[i:i + step, :, None])
        masked = np.where(valid, counts, 0)
        best[i:i + step] = masked.max(axis=2)
        total[i:i + step] = masked.sum(axis=2)
    longer = np.maximum(pa[:, None], pb[None, :]).astype(np.float64)
    placements = (hi - lo + 1).astype(np.float64)
    sims = best / longer
    many = max(ra, rb)
    top = float(longer.max())
    tie = 0.25 / (top * top * many)  # per-pair denominators differ: stay below 1 / top**2
    weights = sims + total / (longer * placements) * tie
    if _roles_on(a, b, roles):
        same = a.kinds[:, None] == b.kinds[None, :]
        if not same.all():
            factor = np.where(same, 1.0, ROLE_MISMATCH)
            sims = sims * factor
            weights = weights * factor
    scale = 0.25 * tie / (top * float(placements.max()) * many)
    weights = weights + np.multiply.outer(a.tags, b.tags) * scale
    return sims, weights


def _align_table(colsim: np.ndarray | list[list[float]], gap: float) -> list[list[float]]:
    """Needleman-Wunsch table over columns: H[i][j] = best score aligning the first i and j columns.

    An aligned pair scores its column similarity, an inserted or deleted column
    costs ``gap``. Small tables run as plain loops; larger ones row by row with
    numpy, using H[i][j] = max_k<=j (D[k] + gap k) - gap j (a running maximum).
    """
    if isinstance(colsim, list):
        n, m = len(colsim), len(colsim[0])
    else:
        n, m = colsim.shape
    if n * m <= 256:
        return _align_rows(colsim if isinstance(colsim, list) else colsim.tolist(), gap,
                           [-gap * j for j in range(m + 1)])
    ramp = gap * np.arange(m + 1)
    prev_a = -ramp
    rows = [prev_a]
    for i in range(1, n + 1):
        d = np.empty(m + 1)
        d[0] = -gap * i
        np.maximum(prev_a[:-1] + colsim[i - 1], prev_a[1:] - gap, out=d[1:])
        cur_a = np.maximum.accumulate(d + ramp) - ramp
        rows.append(cur_a)
        prev_a = cur_a
    return np.vstack(rows).tolist()


def _align_rows(colsim: Sequence[Sequence[float]], gap: float, first: list[float]) -> list[list[float]]:
    """The plain-loop Needleman-Wunsch table (``first``: its row 0, ``-gap * j``; only read, so it may be shared).

    Per cell the best of the diagonal (aligned pair), up and left (a gap), in that order of preference.
    """
    prev = first
    table = [prev]
    for i, row_c in enumerate(colsim, 1):
        left = -gap * i
        cur = [left]
        diag = prev[0]
        for above, c in zip(prev[1:], row_c):
            best = diag + c
            up = above - gap
            left -= gap
            if up > best:
                best = up
            if left > best:
                best = left
            cur.append(best)
            left = best
            diag = above
        table.append(cur)
        prev = cur
    return table


def _traceback(table: list[list[float]], colsim: np.ndarray | Sequence[Sequence[float]], gap: float) -> list[tuple[int, int]]:
    """The aligned column pairs of an optimal alignment in ``table``."""
    i, j = len(table) - 1, len(table[0]) - 1
    pairs: list[tuple[int, int]] = []
    eps = 1e-9
    while i > 0 and j > 0:
        h = table[i][j]
        if abs(h - (table[i - 1][j - 1] + float(colsim[i - 1][j - 1]))) <= eps:
            pairs.append((i - 1, j - 1))
            i, j = i - 1, j - 1
        elif abs(h - (table[i - 1][j] - gap)) <= eps:
            i -= 1
        else:
            j -= 1
    pairs.reverse()
    return pairs


def _symmetric_traceback(table: list[list[float]], colsim: np.ndarray | Sequence[Sequence[float]], gap: float,
                         a: Encoded | None = None, b: Encoded | None = None) -> list[tuple[int, int]]:
    """An optimal alignment that does not depend on the order of the two SECs (issue 10 point 29).

    :func:`_traceback` prefers skipping a column of the first SEC on ties, so
    swapping the SECs could give another optimal alignment. Both directions'
    tracebacks are candidates (the same two for either order); the one whose
    pairs, as (i + j, |i - j|), sort first is taken: a key that swapping leaves unchanged; two mirror-image
    alignments are told apart by the contents of the columns they pair (as unordered pairs).
    """
    ab = _traceback(table, colsim, gap)
    t_table = [list(r) for r in zip(*table)]
    t_colsim = np.asarray(colsim).T if isinstance(colsim, np.ndarray) else [list(r) for r in zip(*colsim)]
    ba = [(i, j) for j, i in _traceback(t_table, t_colsim, gap)]
    if ab == ba:
        return ab

    ca = [a.codes[:, i].tobytes() for i in range(a.codes.shape[1])] if a is not None else None
    cb = [b.codes[:, j].tobytes() for j in range(b.codes.shape[1])] if b is not None else None

    def key(pairs: list[tuple[int, int]]) -> tuple[Any, ...]:
        shape = tuple(sorted((i + j, abs(i - j)) for i, j in pairs))
        if ca is None or cb is None:
            return (shape,)
        return (shape, tuple(sorted(tuple(sorted((ca[i], cb[j]))) for i, j in pairs)))

    ka, kb = key(ab), key(ba)
    if ka != kb:
        return ab if ka < kb else ba
    # mirror images with the same contents: the SEC whose codes sort first keeps its own traceback
    first = a is None or b is None or (a.codes.shape, a.codes.tobytes()) <= (b.codes.shape, b.codes.tobytes())
    return ab if first else ba


def _colsim(a: Encoded, b: Encoded, ri: np.ndarray, ci: np.ndarray, roles: bool) -> np.ndarray:
    """Column similarity: the fraction of corresponding rows whose relations agree.

    With roles on, a pair of rows of different role kinds counts only
    :data:`ROLE_MISMATCH` of an agreement, as in the spatial part.
    """
    k = len(ri)
    ca = a.codes[ri].T  # (la, k)
    cb = b.codes[ci].T  # (lb, k)
    w = None
    if roles:
        same = a.kinds[ri] == b.kinds[ci]
        if not same.all():
            w = np.where(same, 1.0, ROLE_MISMATCH)
    out = np.empty((ca.shape[0], cb.shape[0]))
    step = max(1, _BLOCK // max(1, cb.shape[0] * k))
    for x in range(0, ca.shape[0], step):
        eq = ca[x:x + step, None, :] == cb[None, :, :]
        out[x:x + step] = (eq * w).sum(axis=2) if w is not None else np.count_nonzero(eq, axis=2)
    return out * (1.0 / k)


def _temporal(a: Encoded, b: Encoded, ri: np.ndarray, ci: np.ndarray, gap: float, roles: bool,
              detail: bool) -> tuple[float, list[tuple[int, int]]]:
    """Temporal similarity for a given row correspondence, and (with ``detail``) the column alignment."""
    colsim = _colsim(a, b, ri, ci, roles)
    table = _align_table(colsim, gap)
    score = table[-1][-1] / _norm(*colsim.shape)
    pairs = _symmetric_traceback(table, colsim, gap, a, b) if detail else []
    return min(1.0, max(0.0, score)), pairs


def _small(a: Encoded, b: Encoded, pa: _PyCopy, pb: _PyCopy,
           roles: bool | None) -> tuple[tuple[int, ...], tuple[int, ...], list[float], list[Sequence[float]]]:
    """The small-SEC path: the same numbers as the numpy path, computed with ints, bit masks and tables.

    ``pa`` and ``pb`` are ``a.py`` and ``b.py``, checked present by the caller.
    Returns the assignment (rows of a, rows of b), the matched row
    similarities and the column-similarity table. Every float is computed by
    the same operations in the same order as the general path, so the results
    are bit-identical; only the bookkeeping differs (look-up tables, bit masks,
    the at most 3! = 6 assignments tried in itertools order with the first best
    kept). Written as plain loops: at these sizes a comprehension's own cost is
    more than its body's.
    """
    masks_a, kinds_a, tags_a = pa.masks, pa.kinds, pa.tags
    masks_b, kinds_b, tags_b = pb.masks, pb.kinds, pb.tags
    ra, rb = len(masks_a), len(masks_b)
    la, lb = pa.n, pb.n
    longer = la if la > lb else lb
    inv = 1.0 / longer
    many = ra if ra > rb else rb
    tie = 0.25 * inv / many
    shifts = abs(la - lb) + 1
    on = (a.has_hand and b.has_hand) if roles is None else bool(roles)
    scale = 0.25 * tie * inv / (shifts * many)
    items_a, items_b = pa.items, pb.items
    sims: list[list[float]] = []
    weights: list[list[float]] = []
    if la == lb and items_a is not None and items_b is not None:
        # equally long short rows: a similarity is one look-up; sim (* role factor) + tag term, as below
        rt = _ROW_TABLES.get(la) or _row_table(la)
        for ca, ka, ta in items_a:
            rta = rt[ca]
            srow: list[float] = []
            wrow: list[float] = []
            for cb, kb, tb in items_b:
                sim = rta[cb]
                if on:
                    sim = sim * (1.0 if ka == kb else ROLE_MISMATCH)
                srow.append(sim)
                wrow.append(sim + ta * tb * scale)
            sims.append(srow)
            weights.append(wrow)
    else:
        short = la if la < lb else lb
        keep = (1 << short) - 1
        spread = tie * inv / shifts
        for i in range(ra):
            an, at = masks_a[i]
            ka, ta = kinds_a[i], tags_a[i]
            srow = []
            wrow = []
            for j in range(rb):
                bn, bt = masks_b[j]
                if la == lb:
                    sim = (la - ((an ^ bn) | (at ^ bt)).bit_count()) * inv
                    w = sim
                else:
                    best = total = 0
                    for drop in range(shifts - 1, -1, -1):
                        if la < lb:
                            c = short - ((an ^ ((bn >> drop) & keep)) | (at ^ ((bt >> drop) & keep))).bit_count()
                        else:
                            c = short - ((((an >> drop) & keep) ^ bn) | (((at >> drop) & keep) ^ bt)).bit_count()
                        total += c
                        if c > best:
                            best = c
                    sim = best * inv
                    w = sim + total * spread
                if on:
                    factor = 1.0 if ka == kinds_b[j] else ROLE_MISMATCH
                    sim = sim * factor
                    w = w * factor
                srow.append(sim)
                wrow.append(w + ta * tags_b[j] * scale)
            sims.append(srow)
            weights.append(wrow)
    # the optimal assignment by trying every one (at most 3! = 6), each total summed in the order sum()
    # would; the first best in itertools order wins (max() keeps the first of equal totals)
    ri: tuple[int, ...]
    ci: tuple[int, ...]
    if many > 3:
        ri, ci = _assign(weights, ra, rb)
    elif ra <= rb:
        perms = _PERMS[(ra, rb)]
        if ra == 1:
            w0 = weights[0]
            totals = w0
        elif ra == 2:
            w0, w1 = weights
            totals = [w0[x] + w1[y] for x, y in perms]
        elif rb == 3:
            (w00, w01, w02), (w10, w11, w12), (w20, w21, w22) = weights
            totals = [w00 + w11 + w22, w00 + w12 + w21, w01 + w10 + w22,
                      w01 + w12 + w20, w02 + w10 + w21, w02 + w11 + w20]  # itertools order
        ri, ci = _RANGES[ra], perms[max(range(len(perms)), key=totals.__getitem__)]
    else:
        best_total = -1.0
        perm_best: tuple[int, ...] = ()
        for perm in _PERMS[(rb, ra)]:
            t = weights[perm[0]][0]
            for j in range(1, rb):
                t = t + weights[perm[j]][j]
            if t > best_total:
                best_total, perm_best = t, perm
        order = sorted(range(rb), key=perm_best.__getitem__)
        ri, ci = tuple(perm_best[x] for x in order), tuple(order)
    matched = list(map(list.__getitem__, map(sims.__getitem__, ri), ci))
    k = len(ri)
    if k > _TABLE_ROWS:
        return ri, ci, matched, _mask_colsim(pa, pb, ri, ci, on)
    cols_a = pa._columns.get(ri) or pa.columns(ri)
    cols_b = pb._columns.get(ci) or pb.columns(ci)
    same = (1 << k) - 1
    if on:
        for p in range(k):
            if kinds_a[ri[p]] != kinds_b[ci[p]]:
                same ^= 1 << p
    table = _COLUMN_TABLES.get((k, same, ROLE_MISMATCH)) or _column_table(k, same)
    if lb == 1:
        y = cols_b[0]
        colsim: list[Sequence[float]] = [(table[x][y],) for x in cols_a]
    else:
        colsim = list(map(operator.itemgetter(*cols_b), map(table.__getitem__, cols_a)))
    return ri, ci, matched, colsim


#: up to this many rows on the larger side, the general path finds the assignment by :func:`_assign`
#: (at most 8 * 2**8 steps) instead of importing scipy (half a second) for it
_DP_ROWS = 8


def _optimal_assignment(weights: np.ndarray, a: Encoded, b: Encoded,
                        pairs: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The row assignment maximising ``weights`` (row indices of ``a`` increasing, as scipy gives them).

    The tie-breakers in ``weights`` differ for every two assignments except those that swap rows of
    identical content, so where no side has such rows (:attr:`Encoded.distinct`) the optimum is unique and
    every exact method finds the assignment :func:`scipy.optimize.linear_sum_assignment` finds: the dynamic
    programme :func:`_assign` for a few rows, else scipy once imported, else :func:`_hungarian` (no half a
    second of import for one comparison). With rows of identical content the scores are the same whichever
    of them is paired with which; where the pairs themselves are reported (``pairs``), scipy decides, as before.
    """
    ra, rb = weights.shape
    if not pairs or (a.distinct and b.distinct):
        if (ra if ra > rb else rb) <= _DP_ROWS:
            ri, ci = _assign(weights.tolist(), ra, rb)
            return np.array(ri, dtype=np.intp), np.array(ci, dtype=np.intp)
        if "scipy.optimize" not in sys.modules:
            return _hungarian(weights)
    from scipy.optimize import linear_sum_assignment

    return linear_sum_assignment(weights, maximize=True)  # type: ignore[no-any-return]


def _hungarian(weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A maximum-weight assignment of the smaller side's rows by the Hungarian method with potentials
    (shortest augmenting paths, O(n^2 m)), in plain Python: what scipy's solver computes, without its import."""
    ra, rb = weights.shape
    flip = ra > rb
    cost = (-weights.T if flip else -weights).tolist()  # n rows <= m columns, minimised
    n, m = len(cost), len(cost[0])
    inf = math.inf
    u = [0.0] * (n + 1)
    v = [0.0] * (m + 1)
    owner = [0] * (m + 1)  # owner[j]: the row (1-based) assigned to column j, 0 for none
    way = [0] * (m + 1)
    for i in range(1, n + 1):
        owner[0] = i
        j0 = 0
        minv = [inf] * (m + 1)
        used = [False] * (m + 1)
        while True:
            used[j0] = True
            i0 = owner[j0]
            row = cost[i0 - 1]
            ui = u[i0]
            delta, j1 = inf, 0
            for j in range(1, m + 1):
                if not used[j]:
                    cur = row[j - 1] - ui - v[j]
                    if cur < minv[j]:
                        minv[j], way[j] = cur, j0
                    if minv[j] < delta:
                        delta, j1 = minv[j], j
            for j in range(m + 1):
                if used[j]:
                    u[owner[j]] += delta
                    v[j] -= delta
                else:
                    minv[j] -= delta
            j0 = j1
            if owner[j0] == 0:
                break
        while j0:
            j1 = way[j0]
            owner[j0] = owner[j1]
            j0 = j1
    pairs = sorted((owner[j] - 1, j - 1) for j in range(1, m + 1) if owner[j])
    if flip:
        pairs = sorted((j, i) for i, j in pairs)
    return np.array([p[0] for p in pairs], dtype=np.intp), np.array([p[1] for p in pairs], dtype=np.intp)


def _assign(weights: list[list[float]], ra: int, rb: int) -> tuple[tuple[int, ...], tuple[int, ...]]:
    """The assignment of the smaller side's rows to distinct rows of the other maximising the total weight,
    by a dynamic programme over the subsets of the larger side's rows (``ra * 2**rb`` steps at most, for the
    few rows of a small SEC; what :func:`scipy.optimize.linear_sum_assignment` finds on the general path).

    The tie-breakers in ``weights`` make the optimum unique up to rows of identical content, so the
    assignment is the general path's one up to swapping such rows (which changes no score). Returns the
    row indices of ``a`` in increasing order and their partners in ``b``, as scipy does.
    """
    if ra > rb:
        cols = [[weights[i][j] for i in range(ra)] for j in range(rb)]
        picked = _assign_rows(cols, ra)
        order = sorted(range(rb), key=picked.__getitem__)
        return tuple(picked[j] for j in order), tuple(order)
    return tuple(range(ra)), _assign_rows(weights, rb)


def _assign_rows(weights: list[list[float]], n: int) -> tuple[int, ...]:
    """Per row of ``weights`` (at most ``n`` rows) a distinct column in ``range(n)`` maximising the total:
    per subset of used columns, the best total and choice so far (the first found kept on equal totals)."""
    best: dict[int, tuple[float, tuple[int, ...]]] = {0: (0.0, ())}
    for row in weights:
        nxt: dict[int, tuple[float, tuple[int, ...]]] = {}
        for used, (total, chosen) in best.items():
            for j in range(n):
                bit = 1 << j
                if used & bit:
                    continue
                value = total + row[j]
                key = used | bit
                hit = nxt.get(key)
                if hit is None or value > hit[0]:
                    nxt[key] = (value, chosen + (j,))
        best = nxt
    top = None
    for total, chosen in best.values():
        if top is None or total > top[0]:
            top = (total, chosen)
    assert top is not None
    return top[1]


def _mask_colsim(pa: _PyCopy, pb: _PyCopy, ri: tuple[int, ...], ci: tuple[int, ...],
                 on: bool) -> list[Sequence[float]]:
    """Column similarities over more corresponding rows than a table holds, from per-column bit masks: the
    agreeing rows counted (weight 1, or :data:`ROLE_MISMATCH` for pairs of rows of different kinds, summed in
    row order as :func:`_column_table` does), times ``1 / k``; the general path's numbers exactly."""
    k = len(ri)
    invk = 1.0 / k
    full = (1 << k) - 1
    cols_a, cols_b = pa.column_masks(ri), pb.column_masks(ci)
    mixed = [p for p in range(k) if pa.kinds[ri[p]] != pb.kinds[ci[p]]] if on else []
    if not mixed:
        return [[(k - ((an ^ bn) | (at ^ bt)).bit_count()) * invk for bn, bt in cols_b] for an, at in cols_a]
    w = [ROLE_MISMATCH if p in mixed else 1.0 for p in range(k)]
    out: list[Sequence[float]] = []
    for an, at in cols_a:
        row = []
        for bn, bt in cols_b:
            agree = full & ~((an ^ bn) | (at ^ bt))
            row.append(sum(wp for p, wp in enumerate(w) if agree >> p & 1) * invk)
        out.append(row)
    return out


def _norm(x: int, y: int) -> float:
    """What a total over matched rows (or aligned columns) is divided by: ``2xy / (x + y)``.

    Dividing by it gives the mean of the two directional means (total / x and
    total / y): the papers average over the rows of the first SEC; averaging
    both directions keeps that tolerance to extra rows on the other side and
    makes the measure symmetric. It is at most ``max(x, y)`` and reaches 1.0
    only when every row (column) of both SECs is matched perfectly.
    """
    return 2.0 * x * y / (x + y)


def _compare_small(a: Encoded, b: Encoded, pa: _PyCopy, pb: _PyCopy, weight: float, gap: float,
                   roles: bool | None, detail: bool) -> Similarity:
    """:func:`_compare` for two small encodings: the same floating-point operations in the same order
    as the general path (so bit-identical results), with the alignment and its traceback inlined."""
    ri, ci, matched, colsim = _small(a, b, pa, pb, roles)
    ra, rb, la, lb = len(pa.masks), len(pb.masks), pa.n, pb.n
    spatial = min(1.0, math.fsum(matched) / (2.0 * ra * rb / (ra + rb)))  # _norm inlined, same operations
    # _align_table's plain-loop branch (la * lb <= 16 * 16), its first row cached
    prev = _FIRST_ROWS.get((gap, lb))
    if prev is None:
        prev = _FIRST_ROWS[(gap, lb)] = [-gap * j for j in range(lb + 1)]
    table = _align_rows(colsim, gap, prev)
    temporal = max(0.0, min(1.0, table[-1][-1] / (2.0 * la * lb / (la + lb))))
    spatial, temporal = _round12(spatial), _round12(temporal)
    combined = _round12(weight * spatial + (1.0 - weight) * temporal)
    if not detail:
        return _similarity(spatial, temporal, combined, (), (), ())
    rows_a, rows_b = a.rows, b.rows
    if len(ri) == 1:
        row_map: tuple[tuple[int, int], ...] = ((rows_a[ri[0]], rows_b[ci[0]]),)
        row_scores: tuple[float, ...] = (matched[0],)
    else:
        xs, ys, row_scores = zip(*sorted(zip(map(rows_a.__getitem__, ri), map(rows_b.__getitem__, ci), matched)))
        row_map = tuple(zip(xs, ys))
    cols_a, cols_b = a.columns, b.columns
    cols = [(cols_a[i], cols_b[j]) for i, j in _symmetric_traceback(table, colsim, gap, a, b)]
    return _similarity(spatial, temporal, combined, row_map, row_scores, tuple(cols))


#: first rows of the alignment table per (gap, columns): only ever read
_FIRST_ROWS: dict[tuple[float, int], list[float]] = {}
#: round(x, 12) of recently seen values: the scores of small SECs are few distinct rationals
_ROUNDED: dict[float, float] = {}


def _round12(x: float) -> float:
    """``round(x, 12)``, memoised (zero is never stored, so -0.0 keeps its sign as round would)."""
    r = _ROUNDED.get(x)
    if r is None:
        r = round(x, 12)
        if x and len(_ROUNDED) < 65536:
            _ROUNDED[x] = r
    return r


def _similarity(spatial: float, temporal: float, combined: float, row_map: tuple[tuple[int, int], ...],
                row_scores: tuple[float, ...], column_map: tuple[tuple[int, int], ...]) -> Similarity:
    """A :class:`Similarity` without the frozen dataclass's per-field ``object.__setattr__`` (a hot path)."""
    out = object.__new__(Similarity)
    out.__dict__.update(spatial=spatial, temporal=temporal, similarity=combined, row_map=row_map,
                        row_scores=row_scores, column_map=column_map)
    return out


def _compare(a: Encoded, b: Encoded, weight: float, gap: float, roles: bool | None,
             detail: bool = True) -> Similarity:
    pa, pb = a.py, b.py
    if pa is not None and pb is not None:
        return _compare_small(a, b, pa, pb, weight, gap, roles, detail)
    _check_size(a, b)
    sims, weights = _row_similarities(a, b, roles)
    ri_a, ci_a = _optimal_assignment(weights, a, b, detail)
    matched = sims[ri_a, ci_a].tolist()
    spatial = min(1.0, math.fsum(matched) / _norm(*sims.shape))
    temporal, cols = _temporal(a, b, ri_a, ci_a, gap, _roles_on(a, b, roles), detail)
    ri: Sequence[int] = ri_a.tolist()
    ci: Sequence[int] = ci_a.tolist()
    # rounded so that tiny float differences between the two directions cannot show
    spatial, temporal = round(spatial, 12), round(temporal, 12)
    combined = round(weight * spatial + (1.0 - weight) * temporal, 12)
    if not detail:
        return Similarity(spatial, temporal, combined)
    pairs = sorted(zip((a.rows[i] for i in ri), (b.rows[j] for j in ci), matched))
    return Similarity(
        spatial=spatial, temporal=temporal, similarity=combined,
        row_map=tuple((i, j) for i, j, _ in pairs),
        row_scores=tuple(float(s) for *_, s in pairs),
        column_map=tuple((a.columns[i], b.columns[j]) for i, j in cols),
    )


@dataclass(frozen=True)
class Correspondence:
    """Which rows and key events of two encodings correspond, with their similarities.

    ``rows``: ``(i, j, row similarity)`` over original row indices;
    ``columns``: ``(k, l, column similarity)`` over original column indices,
    in order (columns of either side missing from the list are insertions/deletions).
    """

    rows: tuple[tuple[int, int, float], ...]
    columns: tuple[tuple[int, int, float], ...]
    #: per entry of ``rows``: equal entries at the best shift over the *shorter* row's length (containment)
    containment: tuple[float, ...] = ()


def correspond(a: Encoded, b: Encoded, *, gap: float = GAP_PENALTY, roles: bool | None = None) -> Correspondence:
    """The optimal row assignment and column alignment behind :func:`similarity` (used by model learning)."""
    _check_size(a, b)
    sims, weights = _row_similarities(a, b, roles)
    ri, ci = _optimal_assignment(weights, a, b)
    colsim = _colsim(a, b, ri, ci, _roles_on(a, b, roles))
    table = _align_table(colsim, gap)
    cols = _traceback(table, colsim, gap)
    if a.mode == "events":
        la, lb = a.ev_len[ri], b.ev_len[ci]  # type: ignore[index]
    else:
        la, lb = np.full(len(ri), a.codes.shape[1]), np.full(len(ri), b.codes.shape[1])
    stretch = np.maximum(la, lb) / np.minimum(la, lb)
    found = sorted((a.rows[i], b.rows[j], float(sims[i, j]), min(1.0, float(sims[i, j] * f)))
                   for i, j, f in zip(ri.tolist(), ci.tolist(), stretch.tolist()))
    return Correspondence(
        rows=tuple((i, j, v) for i, j, v, _ in found),
        columns=tuple((a.columns[i], b.columns[j], float(colsim[i, j])) for i, j in cols),
        containment=tuple(c for *_, c in found),
    )


def _check_weight(weight: float) -> None:
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"weight must be in [0, 1], not {weight}")


def similarity(a: SecSource, b: SecSource, *, weight: float = 0.5, gap: float = GAP_PENALTY,
               roles: bool | None = None, mode: str = "relations") -> Similarity:
    """Compare two SECs: spatial, temporal and combined similarity in [0, 1], with the correspondences.

    ``weight`` is the share of the spatial part in the combined score; ``gap``
    the cost of an inserted or deleted column; ``roles`` whether rows of
    different role kinds (hand-object vs object-object) are weighed down by
    :data:`ROLE_MISMATCH` (default: when both SECs label a hand). ``mode``:
    ``"relations"`` compares rows entry by entry on the shared (compressed)
    key-event timeline; ``"events"`` compares each row's own sequence of
    relations with repeats collapsed (its changes, as the derivative rows of
    Aksoy et al.), which tolerates the extra key events of noisy recordings.
    """
    a = as_sec(a, "similarity", "a")
    b = as_sec(b, "similarity", "b")
    if not 0.0 <= weight <= 1.0:
        _check_weight(weight)
    # encode()'s cache look-up inlined: this is the per-pair hot path
    hit = _CACHE.get((id(a), True, mode))
    ea = hit[1] if hit is not None and hit[0] is a else encode(a, True, mode)
    hit = _CACHE.get((id(b), True, mode))
    eb = hit[1] if hit is not None and hit[0] is b else encode(b, True, mode)
    pa, pb = ea.py, eb.py
    if pa is not None and pb is not None:
        return _compare_small(ea, eb, pa, pb, weight, gap, roles, True)
    return _compare(ea, eb, weight, gap, roles)


def similarity_score(a: SEC, b: SEC, *, weight: float = 0.5, gap: float = GAP_PENALTY, roles: bool | None = None,
                     mode: str = "relations") -> float:
    """The combined similarity alone (no correspondences reported: faster), as :func:`similarity` gives it."""
    _check_weight(weight)
    return float(_compare(encode(a, mode=mode), encode(b, mode=mode), weight, gap, roles, detail=False).similarity)


def spatial_similarity(a: SecSource, b: SecSource, *, roles: bool | None = None, mode: str = "relations") -> float:
    """The spatial part alone: mean shifted-match similarity of optimally assigned rows."""
    a = as_sec(a, "spatial_similarity", "a")
    b = as_sec(b, "spatial_similarity", "b")
    return similarity(a, b, roles=roles, mode=mode).spatial


def temporal_similarity(a: SecSource, b: SecSource, *, gap: float = GAP_PENALTY, roles: bool | None = None,
                        mode: str = "relations") -> float:
    """The temporal part alone: aligned columns under the optimal row correspondence."""
    a = as_sec(a, "temporal_similarity", "a")
    b = as_sec(b, "temporal_similarity", "b")
    return similarity(a, b, gap=gap, roles=roles, mode=mode).temporal


# ------------------------------------------------------------------ matrices
_WORKER_ENC: list[Encoded] = []
#: pairs of small encodings of one shape from this many on are compared at once (:func:`_small_block`): below,
#: numpy's cost per call (a few hundred calls per block, whatever its size) is more than the pairs' own
_BLOCK_MIN = 8
#: per (smaller side's rows, larger side's rows): the assignments in itertools order, as an index array
_PERM_ARRAYS: dict[tuple[int, int], np.ndarray] = {}


def _perm_array(x: int, y: int) -> np.ndarray:
    hit = _PERM_ARRAYS.get((x, y))
    if hit is None:
        hit = _PERM_ARRAYS[(x, y)] = np.array(list(itertools.permutations(range(y), x)), dtype=np.intp).reshape(-1, x)
    return hit


def _small_block(a: "_Stack", ia: np.ndarray, b: "_Stack", ib: np.ndarray, weight: float, gap: float,
                 roles: bool | None) -> list[float]:
    """The combined similarities of the pairs ``(a[ia[x]], b[ib[x]])`` of small encodings of one shape per side
    (:class:`_Stack`), each step numpy over all pairs at once: what :func:`_compare_small` gives each pair,
    bit for bit (the same floating-point operations in the same order per pair; the pure path is the
    reference, tests/test_similarity_kernel.py compares the two).

    Row similarities (counts at the best shift, times ``1 / longer``, role factor, tag term), the assignment
    (every one tried, summed over the smaller side's rows in order; the first best in itertools order),
    column similarities (the agreeing rows' weights, 1 or :data:`ROLE_MISMATCH`: sums of halves are exact in
    any order), the Needleman-Wunsch table row by row (``np.maximum(y, x)`` keeps ``x`` on ties, as the loop
    keeps the earlier candidate); the exactly rounded sum, the norms and roundings per pair in Python.
    """
    A, ka, ta = a.codes[ia], a.kinds[ia], a.tags[ia]  # (P, ra, la), (P, ra), (P, ra)
    B, kb, tb = b.codes[ib], b.kinds[ib], b.tags[ib]
    on = a.hands[ia] & b.hands[ib] if roles is None else np.full(len(ia), bool(roles))
    ra, la = A.shape[1:]
    rb, lb = B.shape[1:]
    n_pairs = len(ia)
    longer = la if la > lb else lb
    inv = 1.0 / longer
    many = ra if ra > rb else rb
    tie = 0.25 * inv / many
    shifts = abs(la - lb) + 1
    scale = 0.25 * tie * inv / (shifts * many)
    # row similarities: equal entries at each shift of the shorter row along the longer one
    short = la if la < lb else lb
    if la == lb:
        count = (A[:, :, None, :] == B[:, None, :, :]).sum(axis=3)
        sims = count * inv
        w = sims
    else:
        counts = np.stack([(A[:, :, None, :] == B[:, None, :, d:d + short]).sum(axis=3) if la < lb else
                           (A[:, :, None, d:d + short] == B[:, None, :, :]).sum(axis=3) for d in range(shifts)])
        sims = counts.max(axis=0) * inv
        w = sims + counts.sum(axis=0) * (tie * inv / shifts)
    factor = np.where(on[:, None, None] & (ka[:, :, None] != kb[:, None, :]), ROLE_MISMATCH, 1.0)
    sims = sims * factor  # x * 1.0 is x: the pure path's "no factor" where roles are off or kinds agree
    w = w * factor
    weights = w + ta[:, :, None] * tb[:, None, :] * scale
    # the assignment: every one, its total summed over the smaller side's rows in order
    flip = ra > rb
    wt = weights.transpose(0, 2, 1) if flip else weights
    k = rb if flip else ra
    perms = _perm_array(k, ra if flip else rb)
    totals = wt[:, 0, perms[:, 0]]
    for q in range(1, k):
        totals = totals + wt[:, q, perms[:, q]]
    chosen = perms[totals.argmax(axis=1)]  # (P, k): the first best in itertools order
    rows_p = np.arange(n_pairs)[:, None]
    if flip:  # chosen[:, j] is the row of a for row j of b; in a's row order, as the pure path gives them
        order = chosen.argsort(axis=1)
        ri, ci = np.take_along_axis(chosen, order, axis=1), order
    else:
        ri, ci = np.broadcast_to(np.arange(k), (n_pairs, k)), chosen
    matched = sims[rows_p, ri, ci].tolist()
    # column similarities over the corresponding rows
    agree = A[rows_p, ri][:, :, :, None] == B[rows_p, ci][:, :, None, :]  # (P, k, la, lb)
    row_w = np.where(on[:, None] & (ka[rows_p, ri] != kb[rows_p, ci]), ROLE_MISMATCH, 1.0)
    colsim = (agree * row_w[:, :, None, None]).sum(axis=1) * (1.0 / k)
    # the alignment table, row by row over all pairs
    prev = np.broadcast_to(np.array([-gap * j for j in range(lb + 1)]), (n_pairs, lb + 1))
    for i in range(1, la + 1):
        d = np.maximum(prev[:, 1:] - gap, prev[:, :-1] + colsim[:, i - 1, :])
        cur = np.empty((n_pairs, lb + 1))
        cur[:, 0] = -gap * i
        left = cur[:, 0]
        for j in range(lb):
            left = cur[:, j + 1] = np.maximum(left - gap, d[:, j])
        prev = cur
    last = prev[:, lb].tolist()
    norm_rows, norm_cols = 2.0 * ra * rb / (ra + rb), 2.0 * la * lb / (la + lb)
    out = []
    for m, t in zip(matched, last):
        spatial = _round12(min(1.0, math.fsum(m) / norm_rows))
        temporal = _round12(max(0.0, min(1.0, t / norm_cols)))
        out.append(_round12(weight * spatial + (1.0 - weight) * temporal))
    return out


class _Stack:
    """Small encodings of one shape stacked for :func:`_small_block`: codes (as int16), kinds, tags, hands."""

    def __init__(self, encs: Sequence[Encoded]) -> None:
        self.codes = np.stack([e.codes for e in encs]).astype(np.int16)
        self.kinds = np.stack([e.kinds for e in encs])
        self.tags = np.stack([e.tags for e in encs])
        self.hands = np.array([e.has_hand for e in encs], dtype=bool)


def _pair_similarities(enc: Sequence[Encoded], pairs: Sequence[tuple[int, int]], weight: float, gap: float,
                       roles: bool | None) -> list[float]:
    """The combined similarity of each pair ``(i, j)`` of ``enc``: pairs of small encodings grouped by shape
    and compared a block at a time (:func:`_small_block`) where a group is large enough, the rest one by one."""
    out: list[float | None] = [None] * len(pairs)
    groups: dict[tuple[int, ...], list[int]] = {}
    for x, (i, j) in enumerate(pairs):
        a, b = enc[i], enc[j]
        if a.py is not None and b.py is not None:
            groups.setdefault(a.codes.shape + b.codes.shape, []).append(x)
    blocks = {key: members for key, members in groups.items() if len(members) >= _BLOCK_MIN}
    if blocks:
        # each encoding's place in the stack of its shape, the stacks made once
        used = {i for members in blocks.values() for x in members for i in pairs[x]}
        place: dict[int, int] = {}
        by_shape: dict[tuple[int, ...], list[int]] = {}
        for i in sorted(used):
            members_i = by_shape.setdefault(enc[i].codes.shape, [])
            place[i] = len(members_i)
            members_i.append(i)
        stacks = {shape: _Stack([enc[i] for i in idx]) for shape, idx in by_shape.items()}
        for key, members in blocks.items():
            ia = np.array([place[pairs[x][0]] for x in members], dtype=np.intp)
            ib = np.array([place[pairs[x][1]] for x in members], dtype=np.intp)
            values = _small_block(stacks[key[:2]], ia, stacks[key[2:]], ib, weight, gap, roles)
            for x, v in zip(members, values):
                out[x] = v
    return [v if v is not None else _compare(enc[i], enc[j], weight, gap, roles, False).similarity
            for v, (i, j) in zip(out, pairs)]


_WORKER_OPTS: tuple[float, float, bool | None] = (0.5, GAP_PENALTY, None)


def _init_worker(encoded: list[Encoded], opts: tuple[float, float, bool | None]) -> None:
    global _WORKER_ENC, _WORKER_OPTS
    _WORKER_ENC, _WORKER_OPTS = encoded, opts


def _matrix_row(i: int) -> tuple[int, list[float]]:
    w, g, r = _WORKER_OPTS
    enc = _WORKER_ENC
    return i, _pair_similarities(enc, [(i, j) for j in range(i + 1, len(enc))], w, g, r)


def similarity_matrix(secs: Iterable[SecSource], workers: int = 1, *, weight: float = 0.5,
                      gap: float = GAP_PENALTY, roles: bool | None = None, mode: str = "relations",
                      progress: Callable[[int], object] | None = None) -> np.ndarray:
    """Symmetric matrix of combined similarities (1.0 on the diagonal).

    ``workers > 1`` spreads the rows over processes; ``progress`` is an
    optional callable called with the number of finished matrix rows.
    """
    secs = as_secs(secs, "similarity_matrix", "secs")
    _check_weight(weight)
    encoded = [encode(s, mode=mode) for s in secs]
    n = len(encoded)
    out = np.eye(n, dtype=float)
    opts = (weight, gap, roles)
    if workers is None or workers < 1:
        workers = os.cpu_count() or 1

    def put(i: int, values: list[float]) -> None:
        out[i, i + 1:] = values
        out[i + 1:, i] = values
        if progress is not None:
            progress(1)

    if (workers == 1 or n < 8) and progress is not None:  # row by row, each reported as it is done
        _init_worker(encoded, opts)
        for i in range(n):
            put(*_matrix_row(i))
        return out
    if workers == 1 or n < 8:  # all pairs at once: the larger the groups of one shape, the more a block pays
        pairs = [(i, j) for i in range(n) for j in range(i + 1, n)]
        values = _pair_similarities(encoded, pairs, weight, gap, roles)
        at = 0
        for i in range(n):
            put(i, values[at:at + n - i - 1])
            at += n - i - 1
        return out
    import multiprocessing as mp

    from ..core.pools import pool as make_pool

    ctx = mp.get_context("fork" if "fork" in mp.get_all_start_methods() else "spawn")
    # matrix row i holds n - i - 1 pairs: handing them out in order, longest first, balances the work
    with make_pool(ctx, workers, initializer=_init_worker, initargs=(encoded, opts)) as pool:
        for i, values in pool.imap_unordered(_matrix_row, range(n), chunksize=max(1, n // (8 * workers))):
            put(i, values)
    return out
