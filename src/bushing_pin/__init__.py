"""bushing-pin: the UHV valve-side bushing replacement manipulator in Pinocchio.

Data flows one way: :mod:`~bushing_pin.dimensions` -> ``xacro/`` ->
``urdf/`` -> :class:`~bushing_pin.model.Manipulator` (Pinocchio) ->
:mod:`~bushing_pin.poe` and the analyses built on it -> CLI and viewer.
"""

from bushing_pin.dimensions import JOINT_NAMES, Dimensions, JointLimits, ManipulatorSpec
from bushing_pin.errors import BushingPinError
from bushing_pin.model import TOOL_FRAME, Manipulator
from bushing_pin.poe import ScrewModel

__all__ = [
    "JOINT_NAMES",
    "TOOL_FRAME",
    "BushingPinError",
    "Dimensions",
    "JointLimits",
    "Manipulator",
    "ManipulatorSpec",
    "ScrewModel",
]

__version__ = "0.1.0"
