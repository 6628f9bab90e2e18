"""Data shared by the tests of keytraj.baselines: a known smooth curve, small learner settings."""
from __future__ import annotations

import numpy as np

#: Small codebooks, fixed (the Q adaptation to small data is tested with the learner).
LEARNER_PARAMS = dict(n_clusters=16, n_symbols=32, min_frames_per_symbol=1)


def curve(s):
    """The known 2-D path ``(sin 2 pi s, cos pi s)`` at the path parameters ``s`` (n,)."""
    return np.column_stack([np.sin(2 * np.pi * s), np.cos(np.pi * s)])
