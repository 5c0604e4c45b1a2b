"""A self-contained HTML page of a meshcat scene, written without any server process.

:class:`RecordingWindow` stands in for meshcat's ZMQ window: a ``meshcat.Visualizer(window=...)``
drawing into it keeps the scene tree exactly as meshcat's server does (last object, transform and
properties per path, the animation), so nothing is started that could outlive the command.
:func:`page_html` packs the tree into one HTML file with meshcat's viewer JavaScript embedded (no
network use), a title, an overlay with the current state of the workflow and the plan clock (the
page's one clock: meshcat's own animation time, which counts animation seconds, stays a slider to seek
with but shows no number), a colour legend, the controls panel opened, and looping playback.
"""

from __future__ import annotations

import base64
import html
import json
from dataclasses import dataclass, field
from importlib import resources
from typing import Any, Protocol

import umsgpack
from meshcat.servers.tree import SceneTree, find_node, walk


class _Command(Protocol):
    """A meshcat command (``meshcat.commands``): ``lower()`` gives the message sent to the server."""

    def lower(self) -> dict[str, Any]: ...


class RecordingWindow:
    """A meshcat window that records the scene tree instead of sending it to a server."""

    web_url = "about:blank"
    zmq_url = ""

    def __init__(self) -> None:
        self.tree = SceneTree()

    def send(self, command: _Command) -> None:
        """Apply one meshcat command to the tree (what ``meshcat.servers.zmqserver`` does)."""
        data = command.lower()
        kind = data["type"]
        path = [p for p in data["path"].split("/") if p]
        packed = umsgpack.packb(data)
        if kind == "set_transform":
            find_node(self.tree, path).transform = packed
        elif kind == "set_object":
            node = find_node(self.tree, path)
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            find_node(self.tree, path).properties.append(packed)
        elif kind == "set_animation":
            find_node(self.tree, path).animation = packed
        elif kind == "delete":
            if path:
                parent = find_node(self.tree, path[:-1])
                parent.pop(path[-1], None)
            else:
                self.tree = SceneTree()

    def commands(self) -> list[bytes]:
        """The packed commands that rebuild the scene, in meshcat's order."""
        out: list[bytes] = []
        for node in walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                out.append(node.animation)
        return out

    def static_html(self) -> str:
        """A bare page of the scene (no overlay); :func:`page_html` adds the workflow's."""
        return page_html(self, Overlay(title="meshcat scene"))

    def get_scene(self) -> str:
        """The page of the scene (meshcat's ``Visualizer.static_html()`` calls this)."""
        return self.static_html()

    def close(self) -> None:
        """Nothing to close (kept for meshcat's interface)."""


@dataclass(frozen=True)
class LegendEntry:
    """One line of the colour legend: a label and its RGB colours (components in [0, 1]).

    Attributes:
        label: what the colours show.
        colors: one or more RGB colours (the robot's URDF materials share one line).
        style: ``"solid"``, ``"outline"`` (drawn as lines) or ``"points"``.
    """

    label: str
    colors: tuple[tuple[float, float, float], ...]
    style: str = "solid"


@dataclass(frozen=True)
class Overlay:
    """What the page shows over the 3-D view.

    Attributes:
        title: the page's title (also its heading).
        legend: colour legend entries.
        times: ``(N,)`` plan time of each animation frame (s).
        states: ``(N,)`` workflow state of each animation frame.
        fps: animation frames per second.
    """

    title: str
    legend: tuple[LegendEntry, ...] = ()
    times: tuple[float, ...] = ()
    states: tuple[str, ...] = ()
    fps: int = 30
    notes: tuple[str, ...] = field(default_factory=tuple)


def _css(rgb: tuple[float, float, float]) -> str:
    r, g, b = (max(0, min(255, round(255 * float(c)))) for c in rgb[:3])
    return f"#{r:02x}{g:02x}{b:02x}"


def _viewer_js() -> str:
    return (resources.files("meshcat") / "viewer" / "dist" / "main.min.js").read_text(encoding="utf-8")


_STYLE = """
body { margin: 0; font: 12px/1.3 system-ui, sans-serif; }
#meshcat-pane { width: 100vw; height: 100vh; overflow: hidden; }
.bp-box { position: fixed; left: 8px; z-index: 10; background: rgba(255, 255, 255, 0.85);
  border-radius: 5px; padding: 5px 8px; box-shadow: 0 1px 3px rgba(0, 0, 0, 0.25); }
#bp-status { top: 8px; pointer-events: none; }
#bp-status h1 { font-size: 13px; margin: 0 0 2px 0; font-weight: 600; }
#bp-state { font-size: 17px; font-weight: 700; }
#bp-clock { font-variant-numeric: tabular-nums; color: #333; }
#bp-legend-box { bottom: 8px; max-width: 46vw; }
#bp-legend-box summary { cursor: pointer; font-weight: 600; }
#bp-legend { list-style: none; margin: 3px 0 0 0; padding: 0; columns: 2; column-gap: 14px; font-size: 11px; }
#bp-legend li { margin: 1px 0; break-inside: avoid; }
.bp-swatch { display: inline-block; width: 10px; height: 10px; margin-right: 2px; vertical-align: -1px;
  border: 1px solid rgba(0, 0, 0, 0.35); }
.bp-swatch.outline { background: transparent !important; border: 2px solid; }
.bp-swatch.points { border-radius: 50%; }
.bp-note { color: #555; font-size: 10px; margin-top: 3px; }
"""

_SCRIPT = """
(function () {
  var info = JSON.parse(document.getElementById("bp-data").textContent);
  var stateEl = document.getElementById("bp-state"), clockEl = document.getElementById("bp-clock");
  var times = info.times, states = info.states, names = info.state_names, total = times.length ?
      times[times.length - 1] : 0;
  var commands = info.commands;
  for (var i = 0; i < commands.length; i++) {
    var raw = atob(commands[i]);
    var bytes = new Uint8Array(raw.length);
    for (var k = 0; k < raw.length; k++) bytes[k] = raw.charCodeAt(k);
    viewer.handle_command_bytearray(bytes);
  }
  try {  // the controls open, the animation folder shown, the long scene tree folded
    viewer.gui.open();
    viewer.animator.folder.open();
    var folders = viewer.gui.__folders || {};
    if (folders.Scene) folders.Scene.close();
  } catch (e) {}
  try {  // one clock: the plan's (overlay); meshcat's animation time stays a slider to seek with, without a number
    var scrub = viewer.animator.time_scrubber;
    if (scrub && times.length) {
      scrub.name("seek");
      var box = scrub.__li.querySelector("input[type=text]");
      if (box) box.parentElement.style.display = "none";
      if (scrub.__background) scrub.__background.style.width = "100%";
    }
  } catch (e) {}
  window.bushingPin = { frameAt: function () {
      var a = viewer.animator.actions;
      if (!a || !a.length || !times.length) return 0;
      var k = Math.round(a[0].time * info.fps);
      return Math.max(0, Math.min(times.length - 1, k));
  } };
  function fmt(t) {
    var m = Math.floor(t / 60), s = t - 60 * m;
    return m + ":" + (s < 10 ? "0" : "") + s.toFixed(1);
  }
  function update() {
    var a = viewer.animator;
    if (!a.playing && a.actions && a.actions.length) a.display_progress(a.actions[0].time);  // after a seek
    if (times.length) {
      var k = window.bushingPin.frameAt();
      stateEl.textContent = names[states[k]];
      clockEl.textContent = "t = " + fmt(times[k]) + " of " + fmt(total) + " (plan time)";
      document.body.dataset.state = names[states[k]];
    }
    requestAnimationFrame(update);
  }
  update();
})();
"""


def page_html(window: RecordingWindow, overlay: Overlay) -> str:
    """One self-contained HTML page: meshcat's viewer, the recorded scene, the overlay.

    The commands are decoded in order, synchronously, from base64 (no ``fetch``, no network).
    ``window.bushingPin.frameAt()`` gives the animation frame shown (for tests), and
    ``document.body.dataset.state`` the workflow state shown.
    """
    names = sorted(set(overlay.states), key=list(overlay.states).index)
    data = {
        "commands": [base64.b64encode(c).decode("ascii") for c in window.commands()],
        "times": [round(float(t), 3) for t in overlay.times],
        "states": [names.index(s) for s in overlay.states],
        "state_names": names,
        "fps": overlay.fps,
    }
    legend = "".join(
        "<li>"
        + "".join(
            f'<span class="bp-swatch {e.style}" style="background:{_css(c)};border-color:{_css(c)}"></span>'
            for c in e.colors
        )
        + f" {html.escape(e.label)}</li>"
        for e in overlay.legend
    )
    notes = "".join(f'<div class="bp-note">{html.escape(n)}</div>' for n in overlay.notes)
    title = html.escape(overlay.title)
    state = html.escape(names[0]) if names else ""
    legend_box = (
        f'<details id="bp-legend-box" class="bp-box" open><summary>colours</summary><ul id="bp-legend">{legend}</ul>'
        f"{notes}</details>\n"
        if legend or notes
        else ""
    )
    # "</" must not appear inside the JSON script element
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f"<title>{title}</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
        f'<div id="bp-status" class="bp-box"><h1>{title}</h1><div id="bp-state">{state}</div>'
        '<div id="bp-clock"></div></div>\n'
        f"{legend_box}"
        '<div id="meshcat-pane"></div>\n'
        f"<script>{_viewer_js()}</script>\n"
        '<script>var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));</script>\n'
        f'<script id="bp-data" type="application/json">{payload}</script>\n'
        f"<script>{_SCRIPT}</script>\n</body>\n</html>\n"
    )


__all__ = ["LegendEntry", "Overlay", "RecordingWindow", "page_html"]
