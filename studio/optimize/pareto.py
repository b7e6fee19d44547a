"""Trade-offs between measures: objectives, weights, the Pareto front and its hypervolume.

Pure Python and numpy (no MuJoCo). The measures a layout can be judged by, all
minimized:

- ``effort``: the run's ``--effort`` measure (F by default); where higher is better
  (endurance, strength left) its negative is minimized and the front reports the
  measure itself;
- ``time``: the task's completion time, seconds (the same trials as effort);
- ``neck``: the largest neck excess over the buttons, degrees (pure geometry);
- ``reach``: the largest reach excess over the buttons and people, fraction of arm
  length (pure geometry).

``studio.evaluate.dominance.non_dominated`` keeps the points no other point dominates (no
worse in every objective and better in one; equal points are all kept). ``hypervolume`` is the
measure of the region the points dominate below a reference point (minimization),
exact, by slicing along the last objective. ``reference_point`` is the rule this
package uses to compare fronts: the reference front's worst value of each objective
plus a tenth of its range there (a zero range: a tenth of the value, or 1 for 0), so
the front's extreme points count too; every front compared with one is measured
against the same point.
"""

from __future__ import annotations

from typing import Mapping, Sequence

#: Objective name -> the key of its value in a layout's ``measures`` (and of the JSON).
OBJECTIVES = {"effort": "effort", "time": "time_s", "neck": "neck_excess_deg",
              "reach": "reach_excess"}
UNITS = {"effort": "the --effort measure's unit", "time": "s", "neck": "degrees",
         "reach": "fraction of arm length"}
REFERENCE_RULE = ("the exhaustive front's worst value of each objective plus a tenth of "
                  "its range on that front (a zero range: a tenth of the value, or 1 for 0)")


class ObjectivesError(ValueError):
    """A bad --objectives or --weights value (one line naming it)."""


def parse_objectives(text: str | Sequence[str]) -> tuple[str, ...]:
    """'effort,time' -> ('effort', 'time'): two or more distinct known measures."""
    names = [n.strip() for n in (text.split(",") if isinstance(text, str) else text)]
    for n in names:
        if n not in OBJECTIVES:
            raise ObjectivesError(f"--objectives: unknown measure {n!r}; expected two or more "
                                  f"of {', '.join(OBJECTIVES)}, e.g. effort,time")
    if len(set(names)) != len(names):
        raise ObjectivesError(f"--objectives {','.join(names)} names a measure twice; "
                              "expected distinct measures")
    if len(names) < 2:
        raise ObjectivesError(f"--objectives {','.join(names)}: one measure is no trade-off; "
                              f"expected two or more of {', '.join(OBJECTIVES)}")
    return tuple(names)


def parse_weights(text: str | Mapping[str, float]) -> dict[str, float]:
    """'effort=1,time=0.5' -> {'effort': 1.0, 'time': 0.5}: known measures, each named
    once, finite non-negative weights, at least one positive."""
    import math

    if isinstance(text, Mapping):
        pairs = [(str(k), v) for k, v in text.items()]
    else:
        pairs = []
        for item in text.split(","):
            key, eq, value = item.partition("=")
            if not eq:
                raise ObjectivesError(f"--weights: {item.strip()!r} is not MEASURE=WEIGHT; "
                                      "expected e.g. effort=1,time=0.5")
            pairs.append((key.strip(), value.strip()))
    out: dict[str, float] = {}
    for key, value in pairs:
        if key not in OBJECTIVES:
            raise ObjectivesError(f"--weights: unknown measure {key!r}; expected some of "
                                  f"{', '.join(OBJECTIVES)}, e.g. effort=1,time=0.5")
        if key in out:
            raise ObjectivesError(f"--weights names {key!r} twice; expected each measure once")
        try:
            w = float(value)
        except (TypeError, ValueError):
            raise ObjectivesError(f"--weights: {key}={value} is not a number; expected a "
                                  "weight of 0 or more") from None
        if isinstance(value, bool) or not math.isfinite(w) or w < 0:
            raise ObjectivesError(f"--weights: {key}={value} is not a finite weight of 0 or "
                                  "more")
        out[key] = w
    if not out or not any(w > 0 for w in out.values()):
        raise ObjectivesError("--weights: no positive weight; expected at least one, e.g. "
                              "effort=1")
    return out


def hypervolume(points: Sequence[Sequence[float]], reference: Sequence[float]) -> float:
    """The volume dominated by ``points`` and bounded by ``reference`` (minimization):
    the measure of the union of the boxes [p, reference]. Points not strictly better than
    the reference in every objective add nothing."""
    ref = tuple(float(r) for r in reference)
    pts = [tuple(float(x) for x in p) for p in points]
    pts = [p for p in pts if len(p) == len(ref) and all(x < r for x, r in zip(p, ref))]
    return _hv(pts, ref)


def _hv(pts: list[tuple[float, ...]], ref: tuple[float, ...]) -> float:
    if not pts:
        return 0.0
    if len(ref) == 1:
        return ref[0] - min(p[0] for p in pts)
    pts = sorted(pts, key=lambda p: p[-1])
    total = 0.0
    for i, p in enumerate(pts):          # slab from this point's last value to the next's
        top = pts[i + 1][-1] if i + 1 < len(pts) else ref[-1]
        if top > p[-1]:
            total += (top - p[-1]) * _hv([q[:-1] for q in pts[:i + 1]], ref[:-1])
    return total


def reference_point(front: Sequence[Sequence[float]]) -> tuple[float, ...]:
    """``REFERENCE_RULE``: each objective's worst value on ``front`` plus a tenth of its
    range there (a zero range: a tenth of the value's size, or 1 when it is 0)."""
    out = []
    for k in range(len(front[0])):
        col = [float(p[k]) for p in front]
        hi, lo = max(col), min(col)
        pad = 0.1 * (hi - lo) if hi > lo else (0.1 * abs(hi) if hi != 0 else 1.0)
        out.append(hi + pad)
    return tuple(out)
