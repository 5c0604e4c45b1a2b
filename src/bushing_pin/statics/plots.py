"""Top view of the supports and the centre of mass (PNG bytes; the caller writes them atomically)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin.plotting import png_bytes
from bushing_pin.statics.supports import SupportSet

if TYPE_CHECKING:
    from bushing_pin.model import Manipulator
    from bushing_pin.statics.analysis import Snapshot, Statics
    from bushing_pin.statics.payload import Payload


def top_view_png(
    supports: Mapping[str, SupportSet],
    active: str,
    points: Mapping[str, np.ndarray],
    *,
    track: np.ndarray | None = None,
    track_label: str = "centre of mass over the workflow",
    outline: np.ndarray | None = None,
    title: str = "",
    dpi: int = 120,
) -> bytes:
    """Support polygons (the active one filled), their contacts, centre-of-mass points and an optional track.

    Args:
        supports: support sets by state (``"deployed"``, ``"retracted"``).
        active: the state whose polygon is in use.
        points: labelled ``(3,)`` points to mark (m, ``base_link``), e.g. the machine's centre of mass.
        track: ``(N, 2)`` or ``(N, 3)`` x-y track of the centre of mass (m).
        track_label: legend text of the track.
        outline: ``(k, 2)`` corners of the chassis seen from above (m), drawn in grey.
        title: figure title.
        dpi: resolution.

    Returns:
        PNG bytes.
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Polygon

    fig = Figure(figsize=(6.4, 8.0))
    ax = fig.add_subplot(1, 1, 1)
    colours = {"deployed": "tab:blue", "retracted": "tab:orange"}
    if outline is not None:
        ax.add_patch(Polygon(outline, closed=True, facecolor="none", edgecolor="0.5", lw=1.0, label="chassis"))
    for state, support in supports.items():
        poly = support.polygon()
        on = state == active
        ax.add_patch(
            Polygon(
                poly.vertices,
                closed=True,
                facecolor=colours.get(state, "grey") if on else "none",
                alpha=0.18 if on else 1.0,
                edgecolor=colours.get(state, "grey"),
                linestyle="-" if on else "--",
                label=f"support polygon, legs {state}" + (" (in use)" if on else ""),
            )
        )
        marker = "s" if state == "deployed" else "o"
        ax.plot(support.points[:, 0], support.points[:, 1], marker, color=colours.get(state, "grey"), ms=7)
    if track is not None and len(track):
        xy = np.asarray(track, dtype=float)[:, :2]
        ax.plot(xy[:, 0], xy[:, 1], "-", color="tab:red", lw=1.2, label=track_label)
    for (label, p), style in zip(points.items(), ("kx", "r*", "g^", "mD", "c+")):
        ax.plot(p[0], p[1], style, ms=11, label=label)
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.margins(0.15)
    ax.set_xlabel("x (m, base_link, across the machine)")
    ax.set_ylabel("y (m, along the machine)")
    ax.grid(True, lw=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=2, fontsize=7)
    if title:
        ax.set_title(title, fontsize=9)
    return png_bytes(fig, dpi=dpi, bbox_inches="tight")


def snapshot_top_view_png(
    arm: Manipulator,
    statics: Statics,
    snap: Snapshot,
    payload: Payload,
    state: str,
    track: np.ndarray | None = None,
) -> bytes:
    """The top view of one statics snapshot: supports, chassis, the centres of mass and the suspension point.

    Args:
        arm: the manipulator (its chassis outline).
        statics: the statics model (its support sets).
        snap: the snapshot at one configuration (its figures in ``base_link``, m).
        payload: the payload (its mass, kg, and hook split in the title).
        state: the support state in use (``"deployed"`` or ``"retracted"``).
        track: ``(N, 2)`` or ``(N, 3)`` centre-of-mass track along a workflow (m), or None.

    Returns:
        PNG bytes.
    """
    from bushing_pin.statics.supports import chassis_outline

    s = snap.series  # the figure is in base_link, like the statics
    points = {
        "machine centre of mass": s.machine_com[0],
        "centre of mass with the payload": s.com[0],
        "payload suspension point": s.suspension[0],
    }
    title = f"{state} legs, {payload.mass:g} kg {payload.ratio_text}, margin {s.stability.margin[0]:.3f} m"
    return top_view_png(statics.supports, state, points, track=track, outline=chassis_outline(arm), title=title)
