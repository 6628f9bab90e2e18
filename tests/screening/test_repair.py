"""Tracking glitches: found (keytraj.preprocessing.spike_mask), interpolated over
(repair_spikes) and repaired per demonstration (keytraj.screening.repair_demonstrations)."""
import warnings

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


def test_repair_demonstrations_window_frames_and_angles():
    """The running median spans SPIKE_HALF_WINDOW seconds at the file's own median step;
    the warning counts the repaired frames; an angle column is repaired on its
    continuous branch and wrapped back; files too short, or without positions, are kept."""
    from keytraj.io import Demonstration
    from keytraj.preprocessing import SPIKE_HALF_WINDOW

    rate = 250.0
    t = np.arange(1000) / rate
    yaw = np.angle(np.exp(1j * (3.0 + 0.5 * t)))          # wraps through +-pi
    x = np.c_[50 * np.sin(t), 50 * np.cos(t), 10 * t, yaw]
    bad = x.copy()              # a glitch where the yaw wraps (3 + 0.5 t = pi at row 70.8)
    bad[70:72, :3] += 80.0
    bad[70:72, 3] = np.angle(np.exp(1j * (bad[70:72, 3] + 1.0)))
    d = Demonstration(t, bad, ("x", "y", "z", "yaw"), "dir/w.csv", "mm")
    with pytest.warns(KeytrajWarning, match=r"^repaired tracking glitches by linear "
                                            r"interpolation: w\.csv \((\d+) frames\)$") as rec:
        (out,) = repair_demonstrations([d])
    expected_rows = repair_spikes(t, bad, [0, 1, 2],
                                  half_window=round(SPIKE_HALF_WINDOW * rate))[1]
    n = int(str(rec[0].message).split("(")[1].split()[0])
    assert n == int(expected_rows.sum()) >= 2
    np.testing.assert_allclose(out.data[~expected_rows], bad[~expected_rows])
    np.testing.assert_allclose(out.data[expected_rows, :3], x[expected_rows, :3], atol=0.5)
    assert np.all(np.abs(out.data[:, 3]) <= np.pi)
    np.testing.assert_allclose(np.angle(np.exp(1j * (out.data[expected_rows, 3]
                                                      - x[expected_rows, 3]))), 0.0,
                               atol=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert repair_demonstrations([d], warn=False)[0].data[70, 0] == pytest.approx(
            x[70, 0], abs=0.5)
        short = Demonstration(t[:2], bad[:2], d.columns, "s.csv", "mm")
        angles = Demonstration(t, bad[:, 3:], ("yaw",), "a.csv", None)
        kept = repair_demonstrations([short, angles])
    assert kept[0] is short and kept[1] is angles


def test_repair_warning_names_a_demonstration_without_a_source():
    from keytraj.io import Demonstration

    t = np.arange(400) / 100.0
    x = np.c_[50 * np.sin(t), 50 * np.cos(t), 10 * t]
    bad = x.copy()
    bad[200:202] += 80.0
    demos = [Demonstration(t, x, ("x", "y", "z"), "a.csv"),
             Demonstration(t, bad, ("x", "y", "z"), None)]
    with pytest.warns(KeytrajWarning, match=r"interpolation: demo 2 \(\d+ frames\)$"):
        repair_demonstrations(demos)
