"""Fixtures of the screening tests: a panel with one jerky subject, the peg recordings."""
import pytest

from .cases import PEG_MISSING, peg_files


@pytest.fixture(scope="module")
def jerky_set():
    """4 subjects x 4 short painting demonstrations; subject 4 is jerky all the time."""
    from keytraj.datasets import painting_panel

    return painting_panel(n_subjects=4, jerky_subjects=(4,), duration_scale=0.3,
                          random_state=0)


@pytest.fixture(scope="module")
def jerky_demos(jerky_set):
    """The set as Demonstration objects with file-like sources."""
    from keytraj.io import Demonstration

    s = jerky_set
    counts = {}
    demos = []
    for t, x, subj in zip(s.times, s.demonstrations, s.subjects):
        counts[subj] = counts.get(subj, 0) + 1
        demos.append(Demonstration(time=t, data=x, columns=s.columns,
                                   source=f"data/panel_s{subj}_d{counts[subj]}.csv"))
    return demos


@pytest.fixture(scope="module")
def peg():
    """The peg file names and their demonstrations, loaded once per module."""
    files = peg_files()
    if not files:
        pytest.skip(PEG_MISSING)
    from keytraj.io import load_demonstrations

    return files, load_demonstrations(files)
