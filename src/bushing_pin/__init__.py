"""bushing-pin: the UHV valve-side bushing replacement manipulator in Pinocchio.

Data flows one way: :mod:`~bushing_pin.dimensions` -> ``xacro/`` ->
``urdf/`` -> :class:`~bushing_pin.model.Manipulator` (Pinocchio) ->
:mod:`~bushing_pin.poe` and the analyses built on it -> CLI and viewer.

The names below are imported on first use (PEP 562), so that ``import
bushing_pin.cli`` stays light: the command line installs its signal handlers
before Pinocchio is loaded.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_LAZY = {
    "JOINT_NAMES": "bushing_pin.dimensions",
    "Dimensions": "bushing_pin.dimensions",
    "JointLimits": "bushing_pin.dimensions",
    "ManipulatorSpec": "bushing_pin.dimensions",
    "BushingPinError": "bushing_pin.errors",
    "TOOL_FRAME": "bushing_pin.model",
    "Manipulator": "bushing_pin.model",
    "ScrewModel": "bushing_pin.poe",
}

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

if TYPE_CHECKING:
    from bushing_pin.dimensions import JOINT_NAMES, Dimensions, JointLimits, ManipulatorSpec
    from bushing_pin.errors import BushingPinError
    from bushing_pin.model import TOOL_FRAME, Manipulator
    from bushing_pin.poe import ScrewModel


def __getattr__(name: str) -> Any:
    if name == "commission":  # a callable package: ``bushing_pin.commission(...)`` runs the commissioning
        return importlib.import_module("bushing_pin.commission")
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'bushing_pin' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_LAZY, "commission"])
