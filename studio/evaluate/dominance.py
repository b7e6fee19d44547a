"""Pareto dominance among points of several measures, all minimized (pure Python): which
layouts no other layout beats in every measure. The optimizers' fronts
(``studio.optimize.fronts``) and the report's trade-off table (``studio.evaluate.report``)
both use it."""

from __future__ import annotations

from typing import Sequence


def dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    """a is no worse than b in every objective and better in one (minimization)."""
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def non_dominated(points: Sequence[Sequence[float]]) -> list[int]:
    """Indices of the points no other point dominates, in the order given."""
    pts = [tuple(float(x) for x in p) for p in points]
    return [i for i, p in enumerate(pts)
            if not any(dominates(q, p) for j, q in enumerate(pts) if j != i)]
