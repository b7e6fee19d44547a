"""How well a left arm's cost map mirrors a right arm's.

The left arm is myo-sim's mirror of the right in x and the canvas is centred on the
head's midline, so the left arm's cell at (row r, column c) is the right arm's at
(r, cols - 1 - c). ``mirror_agreement`` pairs the cells so and compares their mean F.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.stats import spearmanr

from studio.design.geometry import Canvas


class MirrorAgreement(NamedTuple):
    """max_rel, mean_rel: largest and mean |F_left - F_right| / F_right over the paired
    cells (fractions). spearman_rho: rank correlation of the paired F. cells: how many
    pairs were compared (both arms pressed the cell)."""

    max_rel: float
    mean_rel: float
    spearman_rho: float
    cells: int


def mirrored_cell(cell: int, canvas: Canvas) -> int:
    """The cell at the same row and the mirrored column (cols - 1 - col)."""
    row, col = divmod(cell, canvas.cols)
    return row * canvas.cols + canvas.cols - 1 - col


def mirror_agreement(right: list, left: list, canvas: Canvas) -> MirrorAgreement:
    """Compare two cost maps (``costmap`` results, one entry per cell): the left arm's cell
    (r, c) against the right arm's (r, cols - 1 - c). Cells either arm did not press are
    left out."""
    f_right = {c.cell: c.effort_mean for c in right}
    pairs = [(f_right[mirrored_cell(c.cell, canvas)], c.effort_mean) for c in left]
    pairs = np.array([(a, b) for a, b in pairs if a is not None and b is not None], dtype=float)
    if len(pairs) < 2:
        raise ValueError("fewer than two cells were pressed by both arms")
    rel = np.abs(pairs[:, 1] - pairs[:, 0]) / pairs[:, 0]
    rho = float(spearmanr(pairs[:, 0], pairs[:, 1]).statistic)
    return MirrorAgreement(float(rel.max()), float(rel.mean()), rho, len(pairs))
