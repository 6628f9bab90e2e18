"""How files are named to the user: as much of each path as tells it from the others."""
from __future__ import annotations

from pathlib import PurePath

__all__ = ["short_names"]


def short_names(paths) -> list:
    """The last part of each path, with as many folders as tell it from the others.

    Each name is the trailing part of its path with the fewest components that no
    other path ends with at the same depth: a file name alone where it is unique,
    ``folder/name`` where two folders hold the same name, and so on.  Paths that are
    the same throughout keep all of it.

    Parameters
    ----------
    paths : sequence of str or os.PathLike
        File paths, as given (relative or absolute).

    Returns
    -------
    list of str
        One per path, in order, with the platform's separator.

    Examples
    --------
    >>> short_names(["data/a/c_1.csv", "data/b/c_1.csv", "data/a/c_2.csv"])
    ['a/c_1.csv', 'b/c_1.csv', 'c_2.csv']
    """
    parts = [PurePath(p).parts for p in paths]
    out = []
    for i, own in enumerate(parts):
        others = [q for j, q in enumerate(parts) if j != i]
        k = 1
        while k < len(own) and any(q[-k:] == own[-k:] for q in others):
            k += 1
        out.append(str(PurePath(*own[-k:])))
    return out
