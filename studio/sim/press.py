"""The press: the controller tip touching a button's square on the canvas.

The canvas plane has a touching band from ``depth`` metres in front of it to ``behind``
metres through it. The tip touches a button when it is in that band inside the
button's edges; between two control steps it moves along a segment, and a segment
that crosses into the band inside the square touches too (a fast pass is not missed).
A smaller button is a harder target: the test is the square itself, not a radius.
"""

from __future__ import annotations

import numpy as np

from studio.sim.scene import CanvasFrame


def touches(frame: CanvasFrame, centre_uv: tuple[float, float], size: float, depth: float,
            behind: float, tip: np.ndarray, previous: np.ndarray | None = None) -> bool:
    """Is the tip on the button (centre ``centre_uv``, side ``size``, metres) now, or did
    its path from ``previous`` cross into the touching band inside the square?"""
    half = size / 2
    u0, v0 = centre_uv
    u, v, d = _canvas_uvd(frame, tip)
    if -behind <= d <= depth and abs(u - u0) <= half and abs(v - v0) <= half:
        return True
    if previous is None:
        return False
    pu, pv, pd = _canvas_uvd(frame, previous)
    if pd > depth >= d:
        t = (pd - depth) / (pd - d)
        return abs(pu + t * (u - pu) - u0) <= half and abs(pv + t * (v - pv) - v0) <= half
    return False


def _canvas_uvd(frame: CanvasFrame, p: np.ndarray) -> tuple[float, float, float]:
    """``frame.to_canvas`` of one point, as three floats (the same values, less overhead)."""
    q = np.asarray(p, dtype=float) - frame.centre
    return float(q @ frame.right), float(q @ frame.up), float(q @ frame.normal)
