"""Synthetic demonstrations whose truth is known.

Three families, one module each:

- :mod:`~keytraj.datasets.painting`: the paper's two painting experiments (Section V,
  Figs. 4 and 11), :func:`painting_panel` and :func:`nonplanar_panel`;
- :mod:`~keytraj.datasets.tasks`: task families with known waypoints for the quality
  benchmark (:data:`TASK_FAMILIES`);
- :mod:`~keytraj.datasets.manipulation`: pick-and-place and dispensing tasks whose
  rests, contacts and obstacle are known (part of :data:`TASK_FAMILIES`);
- :mod:`~keytraj.datasets.faults`: sets with known bad demonstrations for screening
  (:func:`faulty_panel`);
- :mod:`~keytraj.datasets.frames`: 6-D tasks in frames that move from one
  demonstration to the next, for adaptation (:data:`FRAME_FAMILIES`:
  :func:`seam_task`, :func:`pick_place_task`).

Units are millimetres, radians and seconds; every set but the frame families'
(:class:`FrameTask`) is a :class:`SyntheticSet`.
"""
from ._common import COLUMNS, STANDOFF, SyntheticSet, save_csv_set
from .frames import FRAME_FAMILIES, FrameTask, pick_place_task, scene_poses, seam_task
from .faults import FAULT_FREE_KINDS, FAULT_KINDS, SEVERITIES, FaultySet, faulty_panel
from .manipulation import (
                           MANIPULATION_FAMILIES,
                           ManipulationSet,
                           RestTruth,
                           glue_dots,
                           hesitation_task,
                           pick_and_place,
)
from .painting import nonplanar_panel, painting_panel
from .tasks import (
                    COLUMNS_2D,
                    TASK_FAMILIES,
                    dwell_task,
                    late_start_task,
                    serpentine_fill,
                    tempo_task,
                    yaw_task,
                    zigzag,
)

__all__ = [
    "SyntheticSet", "save_csv_set", "COLUMNS", "STANDOFF",
    "painting_panel", "nonplanar_panel",
    "serpentine_fill", "zigzag", "tempo_task", "dwell_task", "late_start_task", "yaw_task",
    "TASK_FAMILIES", "COLUMNS_2D",
    "pick_and_place", "glue_dots", "hesitation_task", "ManipulationSet", "RestTruth",
    "MANIPULATION_FAMILIES",
    "FaultySet", "faulty_panel", "FAULT_KINDS", "FAULT_FREE_KINDS", "SEVERITIES",
    "FrameTask", "seam_task", "pick_place_task", "scene_poses", "FRAME_FAMILIES",
]
