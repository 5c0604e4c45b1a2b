"""Peer robots from example-robot-data, for testing the generic POE code.

The pip wheel of example-robot-data ships the URDFs under
``cmeel.prefix/share/example-robot-data/robots``; this module finds them
without ROS and builds plain Pinocchio models (no meshes needed).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pinocchio as pin

from bushing_pin.errors import UnknownName

#: name -> (URDF path below robots/, tool frame)
ROBOTS: dict[str, tuple[str, str]] = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0"),
    "panda": ("panda_description/urdf/panda.urdf", "panda_hand"),
}


def robots_dir() -> Path:
    """Folder ``robots/`` of the installed example-robot-data wheel."""
    for entry in sys.path:
        candidate = Path(entry) / "cmeel.prefix" / "share" / "example-robot-data" / "robots"
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError("example-robot-data is not installed (pip install example-robot-data)")


def load(name: str) -> tuple[pin.Model, str]:
    """Pinocchio model and tool-frame name of a peer robot (``"ur5"`` or ``"panda"``).

    Raises:
        UnknownName: a robot not in :data:`ROBOTS`.
    """
    if name not in ROBOTS:
        raise UnknownName(f"unknown example robot {name!r}; choose from {', '.join(ROBOTS)}")
    rel, tool = ROBOTS[name]
    return pin.buildModelFromUrdf(str(robots_dir() / rel)), tool
