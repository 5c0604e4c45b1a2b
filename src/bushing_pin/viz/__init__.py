"""meshcat viewer: scene building from the URDF visuals, live server lifecycle, static HTML.

The names are imported on first use (PEP 562): ``bushing_pin.viz.static`` and ``bushing_pin.viz.server`` do
not pay for meshcat, which only the scene builder and the player import.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from bushing_pin.viz.player import show_run, static_page
    from bushing_pin.viz.scene import SceneBuilder, bushing_poses
    from bushing_pin.viz.server import MeshcatServer, termination_signals

#: Public name -> the submodule that defines it.
_WHERE = {
    "MeshcatServer": "bushing_pin.viz.server",
    "SceneBuilder": "bushing_pin.viz.scene",
    "bushing_poses": "bushing_pin.viz.scene",
    "show_run": "bushing_pin.viz.player",
    "static_page": "bushing_pin.viz.player",
    "termination_signals": "bushing_pin.viz.server",
}

__all__ = ["MeshcatServer", "SceneBuilder", "bushing_poses", "show_run", "static_page", "termination_signals"]


def __getattr__(name: str) -> Any:
    """The public name ``name``, imported from its submodule on first access (then cached here)."""
    where = _WHERE.get(name)
    if where is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(where), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's names, the lazy ones included."""
    return sorted({*globals(), *__all__})
