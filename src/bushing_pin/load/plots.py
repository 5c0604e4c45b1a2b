"""PNG of the commanded and loaded tracks and their distance from the axis along the insertion length.

Every curve is a quantity of the report, and every figure in a legend is the largest value of the
curve it labels (so the legend and the curves cannot tell two stories): the top panel shows
``hook_tcp``'s commanded and loaded offsets from its hole's axis line, the bottom panel the distance
of each hook's loaded track from its axis line (``deviation_from_target``) and the Eq. 44
line-to-line distance of ``hook_tcp`` (``line_distance``, whose maximum is ``max_line_distance``).

Rendered with matplotlib's Agg backend to bytes; the caller writes them with
:func:`bushing_pin.io.atomic_write_bytes`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from bushing_pin.load.repeatability import RepeatabilityReport
from bushing_pin.plotting import png_bytes

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _offsets(report: RepeatabilityReport, k: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (m) of ``points`` from the target line of hook ``k``: along ``up`` and along ``lateral``."""
    b = report.path.bushing
    up = b.up
    lateral = np.cross(b.direction, up)
    rel = points - report.path.targets[:, k]
    return rel @ up, rel @ lateral


def _max_mm(values: np.ndarray) -> str:
    """``"max 0.866 mm"`` of ``values`` (m)."""
    return f"max {float(np.max(values)) * 1e3:.3f} mm"


def repeatability_figure(
    reports: list[RepeatabilityReport], compensated: dict[str, np.ndarray] | None = None
) -> Figure:
    """Two panels: ``hook_tcp``'s track offsets (commanded, loaded, fitted loaded line) and the distances.

    Args:
        reports: one report per load case (same path).
        compensated: optional ``{ratio text: (N, 2) distances from the axis (m)}`` after elastic compensation.

    Returns:
        The matplotlib figure (not attached to pyplot).
    """
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    fig = Figure(figsize=(13, 8))
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    colours = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    if reports:
        rep = reports[0]
        cup, clat = _offsets(rep, 0, rep.tracks[0].commanded)
        ax1.plot(rep.path.s, cup * 1e3, "-", color="k", lw=1.5, label="commanded track, vertical offset")
        ax1.plot(rep.path.s, clat * 1e3, ":", color="k", lw=1.5, label="commanded track, lateral offset")
    for i, rep in enumerate(reports):
        c = colours[i % len(colours)]
        s, ratio = rep.path.s, rep.load.ratio_text
        tr, upper = rep.tracks
        up, lat = _offsets(rep, 0, tr.loaded)
        ax1.plot(s, up * 1e3, "-", color=c, label=f"{ratio} loaded, vertical offset")
        ax1.plot(s, lat * 1e3, ":", color=c, label=f"{ratio} loaded, lateral offset")
        fit_pts = tr.loaded_line.at(tr.loaded_line.project(tr.loaded))
        fup, _ = _offsets(rep, 0, fit_pts)
        ax1.plot(
            s,
            fup * 1e3,
            "--",
            color=c,
            lw=0.8,
            alpha=0.7,
            label=f"{ratio} Eq. 44 line fit of the loaded track, vertical",
        )
        for track, style in ((tr, "-"), (upper, ":")):
            dev = track.deviation_from_target
            ax2.plot(s, dev * 1e3, style, color=c, label=f"{ratio} {track.frame} loaded, off the axis ({_max_mm(dev)})")
        ax2.plot(
            s,
            tr.line_distance * 1e3,
            "--",
            color=c,
            lw=0.8,
            label=f"{ratio} hook_tcp Eq. 44 line distance ({_max_mm(tr.line_distance)})",
        )
        if compensated and ratio in compensated:
            dev = compensated[ratio][:, 0]
            ax2.plot(
                s,
                dev * 1e3,
                "-.",
                color=c,
                lw=2,
                label=f"{ratio} hook_tcp compensated, simulated robot ({_max_mm(dev)})",
            )
    ax1.set_ylabel("offset from the hole's axis line (mm)")
    ax1.set_title("Extraction tracks of hook_tcp: commanded vs loaded (dashed: Eq. 44 line fit)")
    ax1.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax1.grid(alpha=0.3)
    ax2.axhline(0.1, color="grey", lw=0.8, ls="--", label="0.1 mm target")
    ax2.set_xlabel("travel along the bushing axis from the installed position (m)")
    ax2.set_ylabel("distance (mm)")
    ax2.set_title("Distance from the axis line along the insertion length (dashed: commanded line to loaded line)")
    ax2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax2.grid(alpha=0.3)
    ax2.set_ylim(bottom=0.0)
    fig.tight_layout()
    return fig


def repeatability_png(
    reports: list[RepeatabilityReport], compensated: dict[str, np.ndarray] | None = None, *, dpi: int = 120
) -> bytes:
    """:func:`repeatability_figure` as PNG bytes at ``dpi``."""
    return png_bytes(repeatability_figure(reports, compensated), dpi=dpi)
