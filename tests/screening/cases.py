"""Data shared by the tests of keytraj.screening: file-like synthetic sets, the peg folder."""
from __future__ import annotations

import os
from pathlib import Path

from keytraj.io import Demonstration

#: The real peg-on-hole recordings (data_demo_a_{1..7}.dat, data_demo_b_{1..5}.dat), read in
#: place from ``../shared/data/tool-demos/peg`` beside the repository, or ``$KEYTRAJ_PEG_DATA``.
PEG = Path(os.environ.get(
    "KEYTRAJ_PEG_DATA",
    Path(__file__).resolve().parents[3] / "shared" / "data" / "tool-demos" / "peg"))

#: The real contour recordings, as in tests/test_real_data.py (``$KEYTRAJ_CONTOUR_DATA``).
CONTOUR = Path(os.environ.get(
    "KEYTRAJ_CONTOUR_DATA",
    Path(__file__).resolve().parents[3] / "shared" / "data" / "tool-demos" / "contour"))

#: Why a peg test is skipped.
PEG_MISSING = (f"real peg recordings not found in {PEG} (set KEYTRAJ_PEG_DATA to the "
               "folder holding the data_demo_{a,b}_*.dat files)")


def peg_files() -> list[str]:
    """The peg recordings, sorted; empty when the folder is absent."""
    return sorted(str(p) for p in PEG.glob("data_demo_*.dat")) if PEG.is_dir() else []


def as_demonstrations(s, pattern):
    """The demonstrations of synthetic set ``s`` in mm, named ``pattern.format(i)``."""
    return [Demonstration(t, x, s.columns, pattern.format(i), "mm")
            for i, (t, x) in enumerate(zip(s.times, s.demonstrations))]
