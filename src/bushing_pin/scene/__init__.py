"""Scene geometry in the robot's base frame: the bushing (and, later, the hall)."""

from bushing_pin.scene.bushing import Bushing, axis_angle_deg

__all__ = ["Bushing", "axis_angle_deg"]
