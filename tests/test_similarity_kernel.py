"""The fast similarity kernel (issue 24 item 3) gives what the reference paths give.

- encoding: :func:`similarity._encode_small` (plain Python, for SECs that reduce to the small path's size)
  against :func:`similarity._encode_arrays` (numpy), field by field, on every SEC in tests/data and on
  random SECs;
- comparison: the plain-Python path, now up to six informative rows (assignments by a dynamic programme
  over subsets, column similarities from bit masks beyond three corresponding rows), against the
  numpy/scipy path: bit-identical scores, the same row scores, the same row pairs up to rows of identical
  content (equally good either way), on pairs of tests/data SECs and on random SECs.
"""

from __future__ import annotations

import dataclasses
import itertools
import random
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sec_format as sf
from sec_format.core.model import SEC
from sec_format.recognition import similarity as simmod
from sec_format.recognition.similarity import GAP_PENALTY, _compare, encode, similarity
from strategies import chains

DATA = Path(__file__).parent / "data"


def _data_secs() -> list[tuple[str, SEC]]:
    """Every SEC a file in tests/data reads as (invalid and hostile files skipped), the ontology's prototypes."""
    out = []
    for path in sorted(DATA.rglob("*")):
        if not path.is_file() or path.suffix not in {".json", ".sec", ".graphml", ".txt"} or "bad" in path.parts:
            continue
        try:
            sec = sf.read(path)
        except Exception:  # not a SEC (models, manifests, broken on purpose): nothing to compare
            continue
        if isinstance(sec, SEC) and sec.rows and sec.n_events:
            out.append((str(path.relative_to(DATA)), sec))
    return out


@pytest.fixture(scope="module")
def data_secs() -> list[tuple[str, SEC]]:
    found = _data_secs()
    assert len(found) >= 40, "tests/data should hold many SECs"
    return found


def _fields(e: simmod.Encoded) -> tuple[object, ...]:
    py = e.py
    return (e.codes.dtype, e.codes.shape, e.codes.tobytes(), e.rows, e.columns, e.kinds.dtype, e.kinds.tobytes(),
            e.has_hand, e.distinct, e.tags.dtype, e.tags.tobytes(), e.mode, e.ev, e.ev_len,
            [x.flags.writeable for x in (e.codes, e.kinds, e.tags)],
            None if py is None else (py.rows, py.masks, py.kinds, py.tags, py.n, py.items))


def _assert_same_encoding(sec: SEC) -> None:
    for informative in (True, False):
        fast = simmod._encode_small(sec, informative)
        ref = simmod._encode_arrays(sec, informative)
        if fast is not None:
            assert ref.small, "the plain-Python encoder took a SEC too large for the small path"
            assert _fields(fast) == _fields(ref)
        else:
            assert not ref.small, "a SEC of the small path's size was left to the numpy encoder"


def test_plain_encoding_equals_the_numpy_encoding_on_tests_data(data_secs: list[tuple[str, SEC]]) -> None:
    small = 0
    for _, sec in data_secs:
        _assert_same_encoding(sec)
        small += simmod._encode_small(sec, True) is not None
    assert small >= 20, "the fast encoder should have taken many of the tests/data SECs"


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains(max_nodes=5, max_events=9))
def test_plain_encoding_equals_the_numpy_encoding_on_random_secs(a: SEC) -> None:
    _assert_same_encoding(a)


def _general(ea: simmod.Encoded, eb: simmod.Encoded, **kw: object) -> sf.Similarity:
    """The numpy/scipy path on the same encodings (their plain-Python copies hidden)."""
    ga, gb = dataclasses.replace(ea), dataclasses.replace(eb)
    object.__setattr__(ga, "py", None)
    object.__setattr__(gb, "py", None)
    weight, gap = kw.get("weight", 0.5), kw.get("gap", GAP_PENALTY)
    return _compare(ga, gb, weight, gap, kw.get("roles"))  # type: ignore[arg-type]


def _contents(e: simmod.Encoded) -> dict[int, bytes]:
    return {orig: bytes([int(e.kinds[k])]) + e.codes[k].tobytes() for k, orig in enumerate(e.rows)}


def _assert_same_comparison(a: SEC, b: SEC, **kw: object) -> None:
    ea, eb = encode(a), encode(b)
    fast = similarity(a, b, **kw)  # type: ignore[arg-type]
    slow = _general(ea, eb, **kw)
    as_bytes = [np.float64(x).tobytes() for x in (fast.spatial, fast.temporal, fast.similarity)]
    assert as_bytes == [np.float64(x).tobytes() for x in (slow.spatial, slow.temporal, slow.similarity)]
    assert sorted(fast.row_scores) == sorted(slow.row_scores)
    ca, cb = _contents(ea), _contents(eb)
    assert sorted((ca[i], cb[j]) for i, j in fast.row_map) == sorted((ca[i], cb[j]) for i, j in slow.row_map)
    if fast.row_map == slow.row_map:
        assert fast == slow


def test_prototypes_take_the_plain_path() -> None:
    """The 20 prototype SECs of the ontology (up to five informative rows) are all on the fast path."""
    from sec_format.recognition.classification import _prototypes

    protos = [p.sec for p in _prototypes()]
    assert len(protos) == 20
    assert all(encode(s).small for s in protos)
    assert max(encode(s).shape[0] for s in protos) >= 5
    for a, b in itertools.product(protos, repeat=2):
        _assert_same_comparison(a, b)
        _assert_same_comparison(a, b, roles=False)


def test_plain_path_equals_the_general_path_on_tests_data(data_secs: list[tuple[str, SEC]]) -> None:
    small = [s for _, s in data_secs if encode(s).small]
    rng = random.Random(24)
    pairs = list(itertools.combinations(small, 2))
    for a, b in rng.sample(pairs, min(len(pairs), 1500)):
        _assert_same_comparison(a, b)
        _assert_same_comparison(b, a)
    for a, b in rng.sample(pairs, min(len(pairs), 200)):
        _assert_same_comparison(a, b, roles=True, weight=0.3, gap=0.5)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains(max_nodes=4, max_events=8), chains(max_nodes=4, max_events=8),
       st.sampled_from([{}, {"roles": False}, {"roles": True}, {"weight": 0.3, "gap": 0.5}, {"gap": 0.0}]))
def test_plain_path_equals_the_general_path_on_random_secs(a: SEC, b: SEC, kw: dict[str, object]) -> None:
    if encode(a).small and encode(b).small:
        _assert_same_comparison(a, b, **kw)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 6), st.integers(1, 6), st.integers(0, 2**32 - 1))
def test_subset_assignment_is_optimal(ra: int, rb: int, seed: int) -> None:
    """:func:`similarity._assign` finds an assignment of the best total (what enumerating every one finds)."""
    rng = random.Random(seed)
    # few distinct values, so that ties between different assignments are common
    w = [[rng.choice((0.0, 0.25, 0.5, 1.0)) + rng.random() * 1e-6 for _ in range(rb)] for _ in range(ra)]
    ri, ci = simmod._assign(w, ra, rb)
    assert list(ri) == sorted(ri) and len(set(ri)) == len(ri) == len(set(ci)) == min(ra, rb)
    total = sum(w[i][j] for i, j in zip(ri, ci))
    if ra <= rb:
        best = max(sum(w[i][p[i]] for i in range(ra)) for p in itertools.permutations(range(rb), ra))
    else:
        best = max(sum(w[p[j]][j] for j in range(rb)) for p in itertools.permutations(range(ra), rb))
    assert total == pytest.approx(best, abs=1e-12)


def _assert_same_event_counts(a: SEC, b: SEC) -> None:
    ea, eb = encode(a, mode="events"), encode(b, mode="events")
    assert ea.ev is not None and eb.ev is not None and ea.ev_len is not None and eb.ev_len is not None
    A, B4 = ea.ev, np.where(eb.ev == 3, 4, eb.ev).astype(np.uint8)
    P, Q = A.shape[1], B4.shape[1]
    for shifts in (np.arange(-P, Q + 1), np.arange(min(0, int(eb.ev_len.min() - ea.ev_len.max())), 1),
                   np.arange(0, int(eb.ev_len.max()) + 1)):
        fast = simmod._event_counts(A, simmod._event_windows(B4, shifts, P))
        assert np.array_equal(fast, simmod._event_counts_reference(A, B4, shifts))


def test_event_counts_equal_the_reference_on_tests_data(data_secs: list[tuple[str, SEC]]) -> None:
    """Events mode: the shifted matches counted for all shifts at once equal the one-shift-at-a-time counts."""
    secs = [s for _, s in data_secs if s.shape[0] <= 400]
    rng = random.Random(3)
    for a in secs:
        _assert_same_event_counts(a, rng.choice(secs))


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains(max_nodes=5, max_events=9), chains(max_nodes=5, max_events=9))
def test_event_counts_equal_the_reference_on_random_secs(a: SEC, b: SEC) -> None:
    _assert_same_event_counts(a, b)


@settings(max_examples=300, deadline=None)
@given(st.integers(1, 16), st.integers(1, 16), st.integers(0, 2**32 - 1))
def test_plain_hungarian_equals_scipy(ra: int, rb: int, seed: int) -> None:
    """:func:`similarity._hungarian` finds the assignment scipy finds (a unique optimum: random weights)."""
    from scipy.optimize import linear_sum_assignment

    w = np.random.default_rng(seed).random((ra, rb))
    ours, ref = simmod._hungarian(w), linear_sum_assignment(w, maximize=True)
    assert ours[0].tolist() == ref[0].tolist() and ours[1].tolist() == ref[1].tolist()


@pytest.mark.parametrize("mode", ["relations", "events"])
def test_assignment_without_scipy_is_scipys_on_tests_data(data_secs: list[tuple[str, SEC]], mode: str) -> None:
    """Where no side has rows of identical content, the dynamic programme and the plain Hungarian method
    give the assignment scipy gives, on pairs of tests/data SECs of every size up to 40 rows."""
    from scipy.optimize import linear_sum_assignment

    secs = [s for _, s in data_secs if encode(s, mode=mode).shape[0] <= 40]
    rng = random.Random(5)
    checked = 0
    for a in secs:
        b = rng.choice(secs)
        ea, eb = encode(a, mode=mode), encode(b, mode=mode)
        if not (ea.distinct and eb.distinct):
            continue
        _, weights = simmod._row_similarities(ea, eb, None)
        ref = [x.tolist() for x in linear_sum_assignment(weights, maximize=True)]
        ra, rb = weights.shape
        if max(ra, rb) <= simmod._DP_ROWS:
            assert [list(x) for x in simmod._assign(weights.tolist(), ra, rb)] == ref
        assert [x.tolist() for x in simmod._hungarian(weights)] == ref
        checked += 1
    assert checked >= 20


def test_classify_with_models_does_not_import_scipy(tmp_path: Path) -> None:
    """``sec classify --models`` on MANIAC recordings imports no scipy (half a second of its start-up before)."""
    import subprocess
    import sys

    small = DATA / "maniac" / "small"
    models = tmp_path / "set"
    subprocess.run([sys.executable, "-m", "sec_format.cli", "learn", str(small), "-o", str(models), "-q"], check=True)
    for folder in sorted(small.iterdir()):
        one = sorted(p for p in folder.iterdir())[0]
        done = subprocess.run([sys.executable, "-X", "importtime", "-m", "sec_format.cli", "classify", "--models",
                               str(models), str(one), "--no-prototypes"], capture_output=True, text=True)
        assert done.returncode == 0, done.stderr[-2000:]
        imported = {line.split("|")[-1].strip() for line in done.stderr.splitlines() if line.startswith("import time")}
        assert not {m for m in imported if m.split(".")[0] == "scipy"}, one


def _assert_same_event_similarities(a: SEC, b: SEC, roles: bool | None) -> None:
    ea, eb = encode(a, mode="events"), encode(b, mode="events")
    plain = simmod._event_row_similarities_plain(ea, eb, roles)
    saved, simmod._EVENT_PLAIN_WORK = simmod._EVENT_PLAIN_WORK, -1  # the numpy path for every size
    try:
        ref = simmod._event_row_similarities(ea, eb, roles)
    finally:
        simmod._EVENT_PLAIN_WORK = saved
    for x, y in zip(plain, ref):
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()


def test_plain_event_similarities_are_bit_identical_on_tests_data(data_secs: list[tuple[str, SEC]]) -> None:
    """Events mode: the plain-Python row similarities and weights equal numpy's bit for bit."""
    secs = [s for _, s in data_secs if s.shape[0] <= 60]
    rng = random.Random(8)
    for a in secs:
        b = rng.choice(secs)
        for roles in (None, False, True):
            _assert_same_event_similarities(a, b, roles)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains(max_nodes=5, max_events=9), chains(max_nodes=5, max_events=9), st.sampled_from([None, False, True]))
def test_plain_event_similarities_are_bit_identical_on_random_secs(a: SEC, b: SEC, roles: bool | None) -> None:
    _assert_same_event_similarities(a, b, roles)


def _scores_by_scipy(ea: simmod.Encoded, eb: simmod.Encoded, monkeypatch: pytest.MonkeyPatch) -> tuple[float, ...]:
    import scipy.optimize  # noqa: F401  (imported: _optimal_assignment then hands larger problems to it)

    with monkeypatch.context() as m:
        m.setattr(simmod, "_DP_ROWS", 0)
        m.setattr(simmod, "_EVENT_PLAIN_WORK", -1)
        ga, gb = dataclasses.replace(ea), dataclasses.replace(eb)
        object.__setattr__(ga, "py", None)
        object.__setattr__(gb, "py", None)
        r = _compare(ga, gb, 0.5, GAP_PENALTY, None, detail=False)
    return r.spatial, r.temporal, r.similarity


@pytest.mark.parametrize("mode", ["relations", "events"])
def test_scores_without_scipy_equal_scipys_with_repeated_rows(data_secs: list[tuple[str, SEC]], mode: str,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """Scores alone (``similarity_score``, classification) take the assignment without scipy even where rows of
    identical content repeat: the scores are scipy's to the bit (which of the identical rows pairs with which
    changes none)."""
    secs = [s for _, s in data_secs if encode(s, mode=mode).shape[0] <= 30]
    repeated = [s for s in secs if not encode(s, mode=mode).distinct]
    assert len(repeated) >= 2, "tests/data should hold SECs with repeated rows"
    rng = random.Random(11)
    for a in repeated:
        for b in rng.sample(secs, 6):
            ea, eb = encode(a, mode=mode), encode(b, mode=mode)
            fast = _compare(ea, eb, 0.5, GAP_PENALTY, None, detail=False)
            ref = _scores_by_scipy(ea, eb, monkeypatch)
            assert [np.float64(x).tobytes() for x in (fast.spatial, fast.temporal, fast.similarity)] == \
                [np.float64(x).tobytes() for x in ref]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much,
                                                                  HealthCheck.function_scoped_fixture])
@given(a=chains(max_nodes=6, max_events=6), b=chains(max_nodes=6, max_events=6),
       mode=st.sampled_from(["relations", "events"]))
def test_scores_without_scipy_equal_scipys_on_random_secs(a: SEC, b: SEC, mode: str,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    ea, eb = encode(a, mode=mode), encode(b, mode=mode)
    fast = _compare(ea, eb, 0.5, GAP_PENALTY, None, detail=False)
    ref = _scores_by_scipy(ea, eb, monkeypatch)
    assert [np.float64(x).tobytes() for x in (fast.spatial, fast.temporal, fast.similarity)] == \
        [np.float64(x).tobytes() for x in ref]


# ---------------------------------------------------------------- the multi-pair kernel of similarity_matrix
def _assert_block_is_the_pure_path(secs: list[SEC], **kw: object) -> int:
    """Every ordered pair of ``secs`` by :func:`similarity._pair_similarities` (pairs of one shape a block at a
    time, from the first pair on) and by :func:`similarity._compare` one by one: the same bits. Returns how many
    pairs went through blocks."""
    weight, gap, roles = kw.get("weight", 0.5), kw.get("gap", GAP_PENALTY), kw.get("roles")
    enc = [encode(s) for s in secs]
    pairs = [(i, j) for i in range(len(enc)) for j in range(len(enc)) if i != j]
    saved, simmod._BLOCK_MIN = simmod._BLOCK_MIN, 1
    try:
        block = simmod._pair_similarities(enc, pairs, weight, gap, roles)  # type: ignore[arg-type]
    finally:
        simmod._BLOCK_MIN = saved
    pure = [_compare(enc[i], enc[j], weight, gap, roles, False).similarity  # type: ignore[arg-type]
            for i, j in pairs]
    assert [np.float64(x).tobytes() for x in block] == [np.float64(x).tobytes() for x in pure]
    return sum(1 for i, j in pairs if enc[i].small and enc[j].small)


@pytest.mark.parametrize("kw", [{}, {"roles": False}, {"roles": True}, {"weight": 0.3, "gap": 0.5}, {"gap": 0.0}],
                         ids=range(5))
def test_block_kernel_is_bit_identical_to_the_pure_path_on_tests_data(
        data_secs: list[tuple[str, SEC]], kw: dict[str, object]) -> None:
    from sec_format.recognition.classification import _prototypes

    small = [s for _, s in data_secs if encode(s).small]
    secs = small[:60] + [p.sec for p in _prototypes()]
    assert _assert_block_is_the_pure_path(secs, **kw) > 1000


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(chains(max_nodes=4, max_events=8), min_size=2, max_size=10),
       st.sampled_from([{}, {"roles": False}, {"roles": True}, {"weight": 0.3, "gap": 0.5}, {"gap": 0.0}]))
def test_block_kernel_is_bit_identical_to_the_pure_path_on_random_secs(secs: list[SEC], kw: dict[str, object]) -> None:
    # the same SECs twice over, so that every shape pairs with itself in a block of several
    _assert_block_is_the_pure_path(secs + [s.replace(id="copy") for s in secs], **kw)


def test_similarity_matrix_takes_blocks_and_gives_the_pairs_similarities(monkeypatch: pytest.MonkeyPatch) -> None:
    """The matrix of 40 small SECs of few shapes: its pairs of one shape go through the kernel, and every
    entry is the pair's :func:`similarity`."""
    from sec_format.recognition.classification import _prototypes

    secs = [p.sec for p in _prototypes()] * 2
    calls: list[int] = []
    real = simmod._small_block

    def counting(*args: object, **kwargs: object) -> list[float]:
        out = real(*args, **kwargs)  # type: ignore[arg-type]
        calls.append(len(out))
        return out

    monkeypatch.setattr(simmod, "_small_block", counting)
    m = simmod.similarity_matrix(secs)
    assert calls and sum(calls) >= 300
    for i, j in itertools.combinations(range(len(secs)), 2):
        assert m[i, j] == m[j, i] == similarity(secs[i], secs[j]).similarity


def test_similarity_matrix_reports_progress_row_by_row_with_the_same_values() -> None:
    """With a progress callable the matrix is computed a row at a time (blocks within a row), each row reported
    when done; the values are those of the matrix computed all at once."""
    from sec_format.recognition.classification import _prototypes

    secs = [p.sec for p in _prototypes()] * 2
    seen: list[int] = []
    with_progress = simmod.similarity_matrix(secs, progress=seen.append)
    assert seen == [1] * len(secs)
    assert (with_progress == simmod.similarity_matrix(secs)).all()
