"""PNG of a point cloud with its fitted cylinder (matplotlib, Agg backend, atomic write).

Left: the cloud in 3-D (base frame, mm), coloured by profile, with the fitted
cylinder's wireframe and axis. Right: the radial residuals unrolled on the
cylinder (axial coordinate vs arc angle), which shows profile structure,
outliers and any systematic misfit at a glance.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from bushing_pin.io import atomic_write_bytes
from bushing_pin.plotting import png_bytes
from bushing_pin.scan.cylinder import CylinderFit

if TYPE_CHECKING:
    from matplotlib.figure import Figure

_MAX_SCATTER = 5000
#: Subplot margins (figure fractions) for the 13 x 5.5 in figure: its labels inside, the panels apart.
_MARGINS = {"left": 0.02, "right": 0.97, "bottom": 0.1, "top": 0.9, "wspace": 0.15}


def render_fit_png(
    points: np.ndarray,
    fit: CylinderFit,
    profile: np.ndarray | None = None,
    title: str = "bushing scan and cylinder fit",
) -> bytes:
    """Render the figure of :func:`fit_figure` and return the PNG bytes.

    Args:
        points: ``(N, 3)`` cloud (m).
        fit: its cylinder fit.
        profile: ``(N,)`` optional profile index for colouring.
        title: figure title.
    """
    return png_bytes(fit_figure(points, fit, profile, title))


def fit_figure(
    points: np.ndarray,
    fit: CylinderFit,
    profile: np.ndarray | None = None,
    title: str = "bushing scan and cylinder fit",
) -> Figure:
    """The cloud with the fitted cylinder (3-D, mm) and the radial residuals over the unrolled surface.

    Args:
        points: ``(N, 3)`` cloud (m).
        fit: its cylinder fit.
        profile: ``(N,)`` optional profile index for colouring.
        title: figure title.

    Returns:
        A matplotlib figure (Agg canvas, not attached to pyplot), 13 x 5.5 in at 110 dpi.
    """
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    pts = np.asarray(points, dtype=float)
    step = max(1, len(pts) // _MAX_SCATTER)
    sub = pts[::step]
    colour = profile[::step] if profile is not None else np.zeros(len(sub))
    d, p, R = fit.direction, fit.point, fit.radius
    e1, e2 = fit.basis
    y = pts - p
    s = y @ d
    u, v = y @ e1, y @ e2
    res = np.hypot(u, v) - R
    mid = np.arctan2(np.mean(v / np.maximum(np.hypot(u, v), 1e-300)), np.mean(u / np.maximum(np.hypot(u, v), 1e-300)))
    ang = np.degrees(np.angle(np.exp(1j * (np.arctan2(v, u) - mid))))  # centred on the seen arc

    fig = Figure(figsize=(13, 5.5), dpi=110)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    sc3 = ax.scatter(*(sub.T * 1e3), c=colour, s=1.0, cmap="viridis", label="scanned points")
    s_lo, s_hi = float(s.min()), float(s.max())
    span = s_hi - s_lo
    ss = np.linspace(s_lo - 0.1 * span, s_hi + 0.1 * span, 12)
    tt = np.linspace(-np.pi, np.pi, 37)
    for i, t in enumerate(tt[::3]):
        line = p + np.outer(ss, d) + R * (np.cos(t) * e1 + np.sin(t) * e2)
        ax.plot(*(line.T * 1e3), color="tab:red", lw=0.4, alpha=0.5, label="fitted cylinder" if i == 0 else None)
    for sv in ss[::2]:
        ring = p + sv * d + R * (np.outer(np.cos(tt), e1) + np.outer(np.sin(tt), e2))
        ax.plot(*(ring.T * 1e3), color="tab:red", lw=0.4, alpha=0.5)
    axis = p + np.outer([ss[0], ss[-1]], d)
    ax.plot(*(axis.T * 1e3), color="k", lw=1.2, label="fitted axis")
    # equal scale on the three axes, so the cylinder looks round
    lo, hi = sub.min(axis=0) * 1e3, sub.max(axis=0) * 1e3
    half = 0.5 * max(float(np.max(hi - lo)), 2e3 * R)
    for setter, mid in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), 0.5 * (lo + hi)):
        setter(mid - half, mid + half)
    ax.set_box_aspect((1.0, 1.0, 1.0))
    if profile is not None:
        fig.colorbar(sc3, ax=ax, label="profile index", shrink=0.6, pad=0.1)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    ax.set_zlabel("z (mm)")
    ax.set_title(f"{len(pts)} points, R = {R * 1e3:.3f} mm")
    ax.legend(loc="upper left", fontsize=8)

    ax2 = fig.add_subplot(1, 2, 2)
    lim = max(float(np.percentile(np.abs(res[fit.inliers]), 99)) * 1e3, 1e-6) if fit.n_inliers else 1.0
    sc = ax2.scatter(s[::step] * 1e3, ang[::step], c=res[::step] * 1e3, s=1.5, cmap="coolwarm", vmin=-lim, vmax=lim)
    if not fit.inliers.all():
        out = ~fit.inliers
        ax2.scatter(s[out] * 1e3, ang[out], marker="x", s=8, color="k", lw=0.5, label="rejected")
        ax2.legend(loc="upper right", fontsize=8)
    fig.colorbar(sc, ax=ax2, label="radial residual (mm)")
    ax2.set_xlabel("axial coordinate from the fitted point (mm)")
    ax2.set_ylabel("arc angle about the axis, from the arc middle (deg)")
    ax2.set_title(f"RMS {fit.rms * 1e3:.4f} mm, {fit.n_inliers}/{fit.n_points} inliers")
    fig.suptitle(title)
    # fixed margins for this fixed size (tight_layout measured every label: most of the figure's time)
    fig.subplots_adjust(**_MARGINS)
    return fig


def save_fit_png(
    path: str | os.PathLike[str],
    points: np.ndarray,
    fit: CylinderFit,
    profile: np.ndarray | None = None,
    title: str = "bushing scan and cylinder fit",
) -> Path:
    """Render and write the PNG atomically."""
    return atomic_write_bytes(path, render_fit_png(points, fit, profile, title))
