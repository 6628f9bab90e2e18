"""The robots and panel placements shared by the robot tests (see conftest.py)."""
import numpy as np

ROBOTS = ("ur5", "ur10", "panda", "xarm7")
TCP = (0.0, 0.0, 100.0, np.pi, 0.0, 0.0)
#: (x, y, z mm, roll, pitch, yaw rad) per robot, and whether it needs the free tool axis.
PANEL_BASES = {
    "ur5": ((-29.3, -250.6, -83.0, 0.0, 0.0, np.deg2rad(174.75)), False),
    "ur10": ((-3.9, -621.0, 247.2, 0.0, 0.0, np.deg2rad(-60.35)), False),
    "panda": ((153.5, -238.3, -25.4, 0.0, 0.0, np.deg2rad(-140.12)), True),
    "xarm7": ((214.453125, -139.50617283950623, 89.76000000000010, 0.0, 0.0,
               np.deg2rad(36.209912536443134)), False),
}
