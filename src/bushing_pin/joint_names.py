"""The manipulator's seven joints: names and types in chain order (the Pinocchio model's joint order)."""

from __future__ import annotations

#: Joint names in chain order (the Pinocchio model's joint order).
JOINT_NAMES: tuple[str, ...] = (
    "longitudinal_slide",
    "horizontal_slide",
    "vertical_lift",
    "turntable",
    "luffing",
    "boom_translation",
    "hook_telescope",
)

#: Joint types in chain order: ``"prismatic"`` or ``"revolute"``.
JOINT_TYPES: dict[str, str] = {
    "longitudinal_slide": "prismatic",
    "horizontal_slide": "prismatic",
    "vertical_lift": "prismatic",
    "turntable": "revolute",
    "luffing": "revolute",
    "boom_translation": "prismatic",
    "hook_telescope": "prismatic",
}
