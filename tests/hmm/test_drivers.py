"""The drivers of keytraj.hmm._drivers: serial and threaded agree, and the fallback
is chosen per sequence."""
from __future__ import annotations

import numpy as np
import pytest

from keytraj.hmm import (
    band_to_dense,
    dense_to_band,
)
from keytraj.hmm._drivers import _accumulate_many
from keytraj.hmm._reference import _reference_accumulate

from .cases import (
    accumulate_many_parallel,
    hmmlearn_model,
    lost_mass_case,
    offsets_of,
    random_bakis,
    sample,
)

pytest.importorskip("hmmlearn.hmm")


def test_parallel_and_serial_drivers_agree():
    rng = np.random.default_rng(3)
    pi, A, B = random_bakis(6, 5, rng, first_state_start=True)
    seqs = [sample(pi, A, B, n, rng) for n in (30, 1, 17, 44)]
    concat = np.concatenate(seqs)
    offsets = np.concatenate([[0], np.cumsum([len(s) for s in seqs])]).astype(np.int64)
    band = dense_to_band(A)
    serial = _accumulate_many(pi, band, B, concat, offsets)
    parallel = accumulate_many_parallel(pi, band, B, concat, offsets)
    for x, y in zip(serial, parallel):
        np.testing.assert_array_equal(x, y)


def test_lost_mass_counts_and_posterior_match_references():
    pi, A, B, seq = lost_mass_case()
    band = dense_to_band(A)
    for drive in (_accumulate_many, accumulate_many_parallel):
        s_c, b_c, e_c, ll, used_ext = drive(pi, band, B, seq, offsets_of([seq]))
        assert used_ext[0]
        r_s, r_t, r_e, r_ll = _reference_accumulate(pi, A, B, seq)
        np.testing.assert_allclose(s_c[0], r_s, rtol=1e-9, atol=1e-13)
        np.testing.assert_allclose(band_to_dense(b_c[0]), r_t, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(e_c[0], r_e, rtol=1e-9, atol=1e-9)
        assert ll[0] == pytest.approx(r_ll, rel=1e-12)
    # posterior: the counts of symbol 1 are gamma_t summed over its frames; hmmlearn's
    # log-space posteriors say the same (state 0 all along)
    post = hmmlearn_model(pi, A, B, implementation="log").predict_proba(seq[:, None])
    expected = np.zeros_like(B)
    for t, o in enumerate(seq):
        expected[:, o] += post[t]
    np.testing.assert_allclose(e_c[0], expected, rtol=1e-8, atol=1e-9)
    assert post[:, 0].min() > 1 - 1e-9


def test_mixed_drivers_flag_per_sequence():
    pi, A, B, seq = lost_mass_case()
    ordinary = np.array([0, 2, 2, 1, 0, 2], dtype=np.int64)
    seqs = [ordinary, seq, ordinary[:3], seq[:40]]
    band = dense_to_band(A)
    serial = _accumulate_many(pi, band, B, np.concatenate(seqs), offsets_of(seqs))
    parallel = accumulate_many_parallel(pi, band, B, np.concatenate(seqs), offsets_of(seqs))
    np.testing.assert_array_equal(serial[4], [False, True, False, False])
    for x, y in zip(serial, parallel):
        np.testing.assert_array_equal(x, y)
    for m, s in enumerate(seqs):
        *_, r_e, r_ll = _reference_accumulate(pi, A, B, s)
        np.testing.assert_allclose(serial[2][m], r_e, rtol=1e-9, atol=1e-9)
        assert serial[3][m] == pytest.approx(r_ll, rel=1e-12)
