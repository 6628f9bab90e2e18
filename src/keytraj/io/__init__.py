"""Reading demonstration files and writing learned trajectories.

Every reader returns a :class:`Demonstration`; every problem with the data
raises :class:`keytraj._validation.InputError` with the file path and a
one-line reason (the CLI prints it and exits with status 2).

Readers (``load_demonstration(path, format=...)``, by default from the extension):

=========  ==========================  =============================================
format     extensions                  module (rules in its docstring)
=========  ==========================  =============================================
csv        ``.csv``                    :mod:`keytraj.io._table`, :mod:`._columns`
text       ``.dat``, ``.txt``          :mod:`keytraj.io._table`, :mod:`._columns`
npz        ``.npz``                    :mod:`keytraj.io._npz`
c3d        ``.c3d`` (needs ezc3d)      :mod:`keytraj.io._c3d`
rosbag     ``.bag``, ROS 2 bag folder  :mod:`keytraj.io._rosbag` (needs rosbags)
=========  ==========================  =============================================

Files are named to the user by :func:`short_names` (as much of the path as tells them
apart). Writers: :func:`write_trajectory` to ``.csv``, ``.json``, ``.npz`` or a ROS 2
bag folder (``format="rosbag2"``), see :mod:`keytraj.io._writers`.
"""
from ._demonstration import MIN_SAMPLES, Demonstration, convert_units
from ._load import FORMATS, guess_format, load_demonstration, load_demonstrations
from ._names import short_names
from ._writers import WRITE_FORMATS, write_trajectory

__all__ = [
    "Demonstration",
    "load_demonstration",
    "load_demonstrations",
    "write_trajectory",
    "convert_units",
    "guess_format",
    "FORMATS",
    "WRITE_FORMATS",
    "MIN_SAMPLES",
    "short_names",
]
