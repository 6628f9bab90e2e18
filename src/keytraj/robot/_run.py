"""The ``keytraj robot`` command as one library call: read, solve (or place), write."""
from __future__ import annotations

from pathlib import Path

from .._runtime.files import staged_outputs
from ._io import read_cartesian_path, write_joint_trajectory, write_summary
from ._models import load_robot

__all__ = ["solve_file"]


def solve_file(input_path, output, *, robot="ur5", urdf=None, tool_frame=None, base=None,
               tcp=None, units=None, tool_orientation=None, free_tool_axis=False,
               retime=False, max_joint_acc=None, min_singular_value=0.01, region=None,
               output_format="csv", json_path=None, report_path=None, command=None):
    """Solve the trajectory in ``input_path`` for a robot and write the outputs.

    The joint trajectory is written to ``output`` only when the path is feasible;
    the JSON summary (``json_path``) and the report (``report_path``) are written
    in either case, all of them or none (:func:`keytraj._runtime.files.staged_outputs`).
    Arguments as :func:`keytraj.robot.solve` and :func:`keytraj.robot.place_base`
    (``region``: search the base there).

    Returns
    -------
    joints : JointTrajectory
    feasibility : Feasibility
    placement : Placement or None
    """
    from ._ik import PoseSolver
    from ._placement import place_base
    from ._poses import UNIT_TO_METRES, pose_matrix
    from ._solve import _scaled, solve

    path = read_cartesian_path(input_path, units=units)
    model = load_robot(robot, urdf=urdf, tool_frame=tool_frame, max_joint_acc=max_joint_acc)
    options = dict(tcp=tcp, tool_orientation=tool_orientation, free_tool_axis=free_tool_axis,
                   retime=retime, min_singular_value=min_singular_value)
    placement = None
    if region is not None:
        placement = place_base(path, model, region, base=base, **options)
        joints, feas = placement.joints, placement.feasibility
    else:
        joints, feas = solve(path, model, base=base, **options)
    with staged_outputs():
        if json_path is not None and str(json_path) != "-":
            write_summary(json_path, feas, placement)
        if report_path is not None:
            from ._report import write_robot_report

            tcp_T = pose_matrix(tcp) if tcp is not None else None
            solver = PoseSolver(model, _scaled(feas.tcp if tcp_T is None else tcp_T,
                                               UNIT_TO_METRES[path.units]),
                                free_axis=free_tool_axis)
            write_robot_report(report_path, solver, joints, feas, feas.tcp_path,
                               placement=placement, command=command)
        if feas.feasible:
            write_joint_trajectory(Path(output), joints, format=output_format,
                                   metadata={"robot": model.name, "source": str(input_path)})
    return joints, feas, placement
