"""The ``keytraj robot`` command as one library call: parse, read, solve (or place), write.

:func:`run_robot` takes the command's options as given on the command line
(strings for poses and lists, degrees), checks every output target first, and
returns a :class:`RobotRun` whose :meth:`~RobotRun.lines` are what the command
prints and whose :attr:`~RobotRun.error` is its one-line error, if any.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from .._runtime.files import check_output_targets, staged_outputs
from ._io import read_cartesian_path, summary_dict, write_joint_trajectory, write_summary
from ._models import load_robot
from ._poses import parse_numbers, parse_pose, parse_region, pose_text

__all__ = ["RobotRun", "run_robot", "solve_file"]


@dataclass
class RobotRun:
    """What ``keytraj robot`` did.

    Attributes
    ----------
    joints : JointTrajectory
    feasibility : Feasibility
    placement : Placement or None
        The base found with ``region``.
    source, output : str
        The input file, and the joint trajectory written (when feasible).
    json_to_stdout : bool
        The summary goes to the terminal (``--json -``).
    """

    joints: object
    feasibility: object
    placement: object
    source: str
    output: str
    json_to_stdout: bool = False

    @property
    def error(self) -> str | None:
        """``<input>: <first violation>`` when the path is infeasible, else None."""
        if self.feasibility.feasible:
            return None
        return f"{self.source}: {self.feasibility.error_line()}"

    def lines(self, quiet=False) -> list[str]:
        """The lines the command prints.

        The JSON summary, or the base found, the feasibility summary and the file
        written (nothing but JSON or errors when ``quiet``).
        """
        if self.json_to_stdout:
            return [json.dumps(summary_dict(self.feasibility, self.placement), indent=2)]
        if quiet:
            return []
        out = []
        if self.placement is not None:
            out.append("base: " + pose_text(self.placement.base))
        out.append(self.feasibility.summary())
        if self.feasibility.feasible:
            out.append(f"wrote {self.output}")
        return out


def run_robot(input_path, output, *, robot="ur5", urdf=None, tool_frame=None, base=None,
              tcp=None, units=None, tool_orientation=None, free_tool_axis=False,
              tool_axis="z", retime=False, max_joint_acc=None, min_singular_value=0.01,
              region=None, output_format="csv", json_path=None, report_path=None,
              command=None) -> RobotRun:
    """``keytraj robot``: options as on the command line; returns what to print.

    ``base``, ``tcp`` (``"x,y,z,roll,pitch,yaw"``, degrees), ``tool_orientation``
    (``"roll,pitch,yaw"``), ``max_joint_acc`` (``"a"`` or ``"a1,...,an"``) and
    ``region`` (``"x0:x1,y0:y1,z0:z1[,yaw0:yaw1]"``) are strings, parsed here
    (:mod:`keytraj.robot._poses`); ``json_path`` ``"-"`` prints the summary.
    The option texts are parsed first, then every output target is checked, before
    anything is read or solved; the rest is :func:`solve_file`.

    Raises
    ------
    InputError
        Unwritable targets, bad input, or the ``robot`` extra missing (named).
    ValueError
        Malformed option text (the message names the option).
    """
    acc = None if max_joint_acc is None else parse_numbers(max_joint_acc, "--max-joint-acc")
    orient = None
    if tool_orientation is not None:
        orient = parse_pose("0,0,0," + tool_orientation, "--tool-orientation")[3:]
    base = None if base is None else parse_pose(base, "--base")
    tcp = None if tcp is None else parse_pose(tcp, "--tcp")
    region = None if region is None else parse_region(region)
    json_file = None if json_path in (None, "-") else Path(json_path)
    check_output_targets([(Path(output), "output", "bag" if output_format == "rosbag2"
                           else "file"), (json_file, "JSON summary", "file"),
                          (None if report_path is None else Path(report_path), "report",
                           "file")], inputs=[Path(input_path)])
    from .._runtime.extras import require

    require("pinocchio", "robot", "keytraj robot",
            path=str(input_path))
    joints, feas, placement = solve_file(
        input_path, output, robot=robot, urdf=urdf, tool_frame=tool_frame, base=base, tcp=tcp,
        units=units, tool_orientation=orient, free_tool_axis=free_tool_axis,
        tool_axis=tool_axis, retime=retime, max_joint_acc=acc,
        min_singular_value=min_singular_value, region=region, output_format=output_format,
        json_path=json_file, report_path=report_path, command=command)
    return RobotRun(joints, feas, placement, str(input_path), str(output),
                    json_to_stdout=json_path == "-")


def solve_file(input_path, output, *, robot="ur5", urdf=None, tool_frame=None, base=None,
               tcp=None, units=None, tool_orientation=None, free_tool_axis=False,
               tool_axis="z", retime=False, max_joint_acc=None, min_singular_value=0.01,
               region=None, output_format="csv", json_path=None, report_path=None,
               command=None):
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
    from ._poses import UNIT_TO_METRES
    from ._solve import _scaled, solve

    path = read_cartesian_path(input_path, units=units)
    model = load_robot(robot, urdf=urdf, tool_frame=tool_frame, max_joint_acc=max_joint_acc)
    options = dict(tcp=tcp, tool_orientation=tool_orientation, free_tool_axis=free_tool_axis,
                   tool_axis=tool_axis, retime=retime, min_singular_value=min_singular_value)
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

            solver = PoseSolver(model, _scaled(feas.tcp, UNIT_TO_METRES[path.units]),
                                free_axis=free_tool_axis, tool_axis=tool_axis)
            write_robot_report(report_path, solver, joints, feas, feas.tcp_path,
                               placement=placement, command=command)
        if feas.feasible:
            write_joint_trajectory(Path(output), joints, format=output_format,
                                   metadata={"robot": model.name, "source": str(input_path)})
    return joints, feas, placement
