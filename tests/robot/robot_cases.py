"""The robots, tools and base placements shared by the robot tests (see conftest.py).

Every base below was found with ``place_base`` over a large region around the
task and then rounded to 1 mm and 1 degree, as a cell would set it; the tests
check that each is feasible, and that moving it a few millimetres and a degree
keeps it so.
"""
import numpy as np

ROBOTS = ("ur5", "ur10", "panda", "xarm7")


def base(x, y, z, yaw_deg):
    """(x, y, z, roll, pitch, yaw) with yaw in degrees -> radians, floor mounted."""
    return (float(x), float(y), float(z), 0.0, 0.0, float(np.deg2rad(yaw_deg)))


#: The panel's tool: 100 mm along the flange's axis, its z the flange's z flipped
#: (the synthetic panel's tool frame points up, away from the part).
PANEL_TCP = (0.0, 0.0, 100.0, np.pi, 0.0, 0.0)
#: Where each robot stands for the painting panel (mm): beside the 500 x 350 mm
#: panel, which lies in z = 0 at 0 <= x <= 500, 0 <= y <= 350.
PANEL_BASES = {
    "ur5": base(230, 733, -2, 137),
    "ur10": base(184, 778, -141, -14),
    "panda": base(123, 644, -256, 162),
    "xarm7": base(306, 528, 219, 140),
}

#: The contour recordings' tool: its frame's y axis is the tool's axis (the four
#: letters hold it at four rotations about that axis), mounted along the flange's
#: axis 100 mm out: roll 90 deg turns the flange's z onto the TCP's y (metres).
CONTOUR_TCP = (0.0, 0.0, 0.1, np.pi / 2, 0.0, 0.0)
#: Where each robot stands for the contour (m, in the recordings' frame).
CONTOUR_BASES = {
    "ur5": base(-0.088, -1.328, -1.562, 73),
    "ur10": base(-0.026, -1.565, -2.074, 81),
    "panda": base(0.025, -1.078, -2.260, 77),
    "xarm7": base(0.013, -1.012, -2.202, 14),
}
