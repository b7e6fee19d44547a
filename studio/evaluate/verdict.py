"""How much better one layout is than another, in words a designer would say.

``verdict(a, b, ...)`` turns two paired samples (trial i of one with trial i of the other,
or the person x seed blocks of a population) into a ``Verdict``: the relative difference
of the means in percent of ``b``'s mean, a 95 % paired-bootstrap confidence interval of
it, the two-sided Wilcoxon signed-rank p (``studio.evaluate.stats``; or the p the caller
already has, e.g. Holm-corrected), and ``sentence()``:

    "bo best is 35 % less tiring than baseline (95 % CI 22-46 %, p = 0.006, 10 paired trials)"

The interval resamples the pairs with replacement (``BOOTSTRAP_RESAMPLES`` times, a fixed
seed, so the same samples give the same words) and takes the 2.5 and 97.5 percentiles of
the percentage; it is None for a single pair. Lower is better for F (3CC-r, Consumed
Endurance): "less tiring" / "more tiring"; higher is better for endurance ("lasts longer")
and strength left ("leaves more strength").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from studio.design.measures import HIGHER_IS_BETTER
from studio.evaluate.stats import check_samples, wilcoxon_pairs

BOOTSTRAP_RESAMPLES = 10_000
BOOTSTRAP_SEED = 0
ALPHA = 0.05
SAME_PCT = 0.05    # percent: a smaller difference reads "as tiring as"
#: (better, worse, same) wording per measure; {x} is the size of the difference in percent.
_WORDS = {"3cc-r": ("is {x} % less tiring than", "is {x} % more tiring than", "is as tiring as"),
          "ce": ("is {x} % less tiring than", "is {x} % more tiring than", "is as tiring as"),
          "endurance": ("lasts {x} % longer than", "gives out {x} % sooner than",
                        "lasts as long as"),
          "strength-left": ("leaves {x} % more strength than", "leaves {x} % less strength than",
                            "leaves as much strength as")}


@dataclass(frozen=True)
class Verdict:
    """``a`` against ``b``. percent: 100 (mean_b - mean_a) / mean_b where lower is better
    (positive: a is better), 100 (mean_a - mean_b) / mean_b where higher is better; None
    when mean_b is 0. ci: 95 % bootstrap interval of percent (None for one pair). p: the
    test's p (None: undefined). n: paired values; unit: what one is ('trial', ...)."""

    a: str
    b: str
    percent: float | None
    ci: tuple[float, float] | None
    p: float | None
    n: int
    effort_model: str = "3cc-r"
    unit: str = "trial"
    p_note: str = ""
    alpha: float = ALPHA

    @property
    def better(self) -> bool:
        return self.percent is not None and self.percent > 0

    def sentence(self) -> str:
        """E.g. 'bo best is 35 % less tiring than baseline (95 % CI 22-46 %, p = 0.006, 10
        paired trials)'; '; not significant at 0.05' ends the brackets when p >= alpha."""
        good, bad, same = _WORDS.get(self.effort_model, _WORDS["3cc-r"])
        worse = self.percent is not None and self.percent < 0 and abs(self.percent) >= SAME_PCT
        digits = _digits(self.percent, *(self.ci or ()))
        stats = []
        if self.ci is not None:
            lo, hi = (-self.ci[1], -self.ci[0]) if worse else self.ci
            stats.append(f"95 % CI {_range(lo, hi, digits)} %")
        stats.append("p undefined" if self.p is None else
                     f"p {_p(self.p)}" + (f" {self.p_note}" if self.p_note else ""))
        stats.append(f"{self.n} paired {self.unit}{'s' if self.n != 1 else ''}")
        paren = ", ".join(stats)
        if self.p is not None and self.p >= self.alpha:
            paren += f"; not significant at {self.alpha:g}"
        if self.percent is None:
            return f"{self.a} against {self.b}: no percentage, {self.b}'s mean is 0 ({paren})"
        size = abs(self.percent)
        if size < SAME_PCT:
            return f"{self.a} {same} {self.b} ({paren})"
        words = (bad if worse else good).format(x=_num(size, digits))
        return f"{self.a} {words} {self.b} ({paren})"


def _digits(*values: float | None) -> int:
    """Whole percent when any figure reaches 10 %, else one decimal (35 %; 3.4 %)."""
    return 0 if max((abs(v) for v in values if v is not None), default=0.0) >= 10 else 1


def _num(x: float, digits: int) -> str:
    text = f"{x:.{digits}f}"
    return text[1:] if text.startswith("-") and float(text) == 0 else text


def _range(lo: float, hi: float, digits: int) -> str:
    a, b = _num(lo, digits), _num(hi, digits)
    return f"{a} to {b}" if a.startswith("-") or b.startswith("-") else f"{a}-{b}"


def _p(p: float) -> str:
    if p < 0.001:
        return "< 0.001"
    return f"= {p:.3f}" if p < 0.1 else f"= {p:.2f}"


def percent_change(a: np.ndarray, b: np.ndarray, higher_is_better: bool) -> np.ndarray:
    """100 (mean b - mean a) / mean b along the last axis (sign flipped where higher is
    better), NaN where mean b is 0."""
    ma, mb = a.mean(axis=-1), b.mean(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        pct = 100.0 * (mb - ma) / mb
    return -pct if higher_is_better else pct


def bootstrap_ci(a: np.ndarray, b: np.ndarray, higher_is_better: bool = False,
                 resamples: int = BOOTSTRAP_RESAMPLES,
                 seed: int = BOOTSTRAP_SEED) -> tuple[float, float] | None:
    """95 % percentile interval of ``percent_change`` over paired resamples (None: n < 2)."""
    n = a.shape[-1]
    if n < 2:
        return None
    idx = np.random.default_rng(seed).integers(0, n, size=(resamples, n))
    pct = percent_change(a[idx], b[idx], higher_is_better)
    pct = pct[np.isfinite(pct)]
    if not len(pct):
        return None
    lo, hi = np.percentile(pct, [2.5, 97.5])
    return float(lo), float(hi)


def verdict(a: Sequence[float], b: Sequence[float], name_a: str, name_b: str,
            effort_model: str = "3cc-r", p: float | None = None, p_note: str = "",
            unit: str = "trial", alpha: float = ALPHA) -> Verdict:
    """``name_a`` against ``name_b`` over paired samples (see the module docstring).

    p: the caller's p (e.g. Holm-corrected; say so in ``p_note``); None: the two-sided
    Wilcoxon signed-rank p of these two samples."""
    x = check_samples([a, b])
    hib = effort_model in HIGHER_IS_BETTER
    pct = float(percent_change(x[0], x[1], hib))
    if p is None:
        p = wilcoxon_pairs(x)[0].p
    return Verdict(name_a, name_b, pct if np.isfinite(pct) else None,
                   bootstrap_ci(x[0], x[1], hib), p, x.shape[1], effort_model, unit, p_note,
                   alpha)

