"""Rendering a matplotlib figure to PNG bytes (callers write them with :mod:`bushing_pin.io`)."""

from __future__ import annotations

import io
from typing import Any

from matplotlib.figure import Figure


def png_bytes(fig: Figure, **savefig: Any) -> bytes:
    """The figure as PNG bytes; ``savefig`` keywords (``dpi``, ``bbox_inches``) pass through."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", **savefig)
    return buf.getvalue()
