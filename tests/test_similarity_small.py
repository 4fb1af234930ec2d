"""The small-SEC path of the similarity (issue 10, point 23) gives bit-identical results to the general one."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sec_format.ontology.fundamental import fundamental_secs
from sec_format.recognition.similarity import GAP_PENALTY, _compare, encode, similarity, similarity_matrix
from strategies import chains

HERE = Path(__file__).parent


def _rows(sec):  # type: ignore[no-untyped-def]
    """Per original row index, what the comparison sees of it: its kind-free relations on the compressed columns."""
    enc = encode(sec)
    return {orig: bytes(enc.codes[k]) for k, orig in enumerate(enc.rows)}


def _general(a, b, **kw):  # type: ignore[no-untyped-def]
    """The same comparison through the numpy/scipy path: the encodings without their plain-Python copy."""
    ea = dataclasses.replace(encode(a, mode="relations"))
    eb = dataclasses.replace(encode(b, mode="relations"))
    object.__setattr__(ea, "py", None)
    object.__setattr__(eb, "py", None)
    return _compare(ea, eb, kw.get("weight", 0.5), kw.get("gap", GAP_PENALTY), kw.get("roles"))


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chains(max_nodes=3, max_events=6), chains(max_nodes=3, max_events=6),
       st.sampled_from([{}, {"roles": False}, {"roles": True}, {"weight": 0.3, "gap": 0.5}, {"gap": 0.0}]))
def test_small_path_is_bit_identical_to_the_general_path(a, b, kw) -> None:  # type: ignore[no-untyped-def]
    ea, eb = encode(a), encode(b)
    fast = similarity(a, b, **kw)
    if ea.small and eb.small:
        slow = _general(a, b, **kw)
        assert [np.float64(x).tobytes() for x in (fast.spatial, fast.temporal, fast.similarity)] == \
            [np.float64(x).tobytes() for x in (slow.spatial, slow.temporal, slow.similarity)]
        assert sorted(fast.row_scores) == sorted(slow.row_scores)
        # rows of identical content may be paired either way (equal weights, both optimal); anything else is equal
        content = [_rows(a), _rows(b)]
        assert sorted((content[0][i], content[1][j]) for i, j in fast.row_map) == \
            sorted((content[0][i], content[1][j]) for i, j in slow.row_map)
        if fast.row_map == slow.row_map:
            assert fast == slow


def test_fundamental_pairs_take_the_small_path_and_agree() -> None:
    six = list(fundamental_secs().values())
    assert all(encode(s).small for s in six)
    for a in six:
        for b in six:
            assert similarity(a, b) == _general(a, b)
            assert similarity(a, b, roles=False) == _general(a, b, roles=False)


def test_maniac_matrix_unchanged(maniac_dir: Path) -> None:
    """The full 80 x 80 MANIAC matrix, both modes, equals the one computed before the small path was rewritten."""
    from sec_format.converters.maniac import read_maniac_dataset

    recs = [item[-1] if isinstance(item, tuple) else item for item in read_maniac_dataset(maniac_dir)]
    ref = np.load(HERE / "data" / "similarity" / "maniac-matrix.npz")
    if len(recs) != ref["relations"].shape[0]:
        pytest.skip("a different MANIAC training set")
    assert np.array_equal(similarity_matrix(recs), ref["relations"])
    assert np.array_equal(similarity_matrix(recs, mode="events"), ref["events"])
