"""meshcat viewer: scene building from the URDF visuals, live server lifecycle, static HTML."""

from bushing_pin.viz.player import show_run, static_page
from bushing_pin.viz.scene import SceneBuilder, bushing_poses
from bushing_pin.viz.server import MeshcatServer, termination_signals

__all__ = ["MeshcatServer", "SceneBuilder", "bushing_poses", "show_run", "static_page", "termination_signals"]
