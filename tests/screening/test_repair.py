"""Tracking glitches: found (keytraj.preprocessing.spike_mask), interpolated over
(repair_spikes) and repaired per demonstration (keytraj.screening.repair_demonstrations)."""
import numpy as np
import pytest

from keytraj._validation import KeytrajWarning
from keytraj.datasets import faulty_panel
from keytraj.preprocessing import repair_spikes, spike_mask
from keytraj.screening import repair_demonstrations

from .cases import as_demonstrations


def test_spike_mask_finds_a_glitch_not_steps_or_curves():
    t = np.linspace(0, 10, 1001)
    x = np.c_[np.sin(t), np.cos(2 * t), 0.1 * t]
    assert not spike_mask(x, half_window=4)[0].any()
    stairs = np.floor(x * 20) / 20  # held samples: steps, no excursions
    assert not spike_mask(stairs, half_window=4)[0].any()
    bad = x.copy()
    bad[500:503] += [0.5, 0.0, 0.0]
    mask = spike_mask(bad, half_window=4)[0]
    assert np.flatnonzero(mask).tolist() == [500, 501, 502]


def test_repair_spikes_interpolates_and_keeps_the_rest():
    t = np.arange(100) / 100.0
    x = np.c_[t, t ** 2, np.full(100, 0.3)]
    bad = x.copy()
    bad[40:42, :2] += 25.0
    fixed, rows = repair_spikes(t, bad, [0, 1], half_window=3)
    assert np.flatnonzero(rows).tolist() == [39, 40, 41, 42]
    np.testing.assert_allclose(fixed[~rows], x[~rows])
    np.testing.assert_allclose(fixed[rows, 0], x[rows, 0], atol=1e-12)  # linear: exact
    np.testing.assert_allclose(fixed[rows, 1], x[rows, 1], atol=1e-3)
    with pytest.raises(ValueError, match="position should hold column indices"):
        repair_spikes(t, bad, [5], half_window=3)


def test_repair_demonstrations_warns_once_and_fixes_the_glitch():
    fs = faulty_panel("glitch", "severe", n_subjects=3, demos_per_subject=1,
                      duration_scale=0.3, random_state=2)
    s = fs.set
    demos = as_demonstrations(s, "d{}.csv")
    with pytest.warns(KeytrajWarning,
                      match=rf"repaired tracking glitches .*d{fs.bad[0]}\.csv") as rec:
        out = repair_demonstrations(demos)
    assert len(rec) == 1
    clean = faulty_panel("clean", n_subjects=3, demos_per_subject=1, duration_scale=0.3,
                         random_state=2).set.demonstrations[fs.bad[0]]
    err = np.abs(out[fs.bad[0]].data[:, :3] - clean[:, :3]).max()
    assert err < 5.0  # the jumps were 100 mm
    for i in set(range(3)) - set(fs.bad):
        assert out[i] is demos[i]
