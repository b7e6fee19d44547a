"""`python -m studio validate`: the fatigue models against published human data.

Every check has its band stated here, before anything runs (``BANDS``); a check outside
its band is reported as such, and bands are never widened to fit the model.

1. Sustained holds, 3CC-r against Frey-Law and Avin 2010: each parameter set of
   ``studio.sim.fatigue_sets`` holds a constant load of 10-90 % of maximum (quick: 20, 50,
   80 %) from fresh muscles; its endurance over the published power model's, per load.
   Band: a factor of 2 (0.5-2) at 20-80 %; 10 % and 90 % are reported, not banded (the
   meta-analysis has few holds there, and 3CC-r's hold threshold makes 10 % all or nothing).
   Compared: the method's rates with the shoulder and elbow curves, the 2012 shoulder
   rates with the shoulder curve, the 2012 elbow rates with the elbow curve, and the 2012
   wrist (hand/grip) rates with the general curve (not banded: no wrist curve is given).
2. Rohmert's curve (Consumed Endurance's endurance, ``fatigue.rohmert_endurance_time``)
   against 3CC-r's endurance at the same loads (the method's and the 2012 shoulder rates):
   an informational factor-2 band at 20-80 %, both models being models.
3. The method's three layouts and its study's Borg CR10 ratings (15,16,17: 1.9; 8,9,10:
   3.6; 3,9,17: 5.9): the planner's effort F and Consumed Endurance of each layout; ok when
   the layouts come in the same order as Borg's (all three pairs). The ratios to
   15,16,17 are shown beside Borg's, not banded (Borg CR10 is not a ratio scale of F).
4. Whole-arm isometric holds (``whole_arm_hold_checks``, ``studio.sim.hold``): the planner
   holds the arm raised forward to horizontal (90 deg shoulder flexion, elbow straight)
   with a vertical load at the grip making a demand of 10-90 % of the model's maximum
   flexion torque there (quick: 30, 50, 80 %), fatigue acting, until task failure (the
   tip 5 cm or the shoulder 10 deg below its start for 1 s; cap 20 min: "held"); its
   endurance over Frey-Law and Avin's shoulder curve at the same demand. Band: a factor
   of 2 at 20-80 %, as in 1. Reported without a band: the unloaded arm's demand for each
   person of docs/designs/three-people.toml.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from itertools import combinations
from pathlib import Path

import numpy as np

from studio.sim import fatigue_sets as fs
from studio.sim.fatigue import rohmert_endurance_time

FULL_LOADS = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9)
QUICK_LOADS = (0.2, 0.5, 0.8)
BANDED_LOADS = (0.2, 0.8)            # inclusive range of loads with a band
FACTOR = 2.0

#: The bands, stated before running.
BANDS = {"endurance": f"{1 / FACTOR:g}-{FACTOR:g}",
         "rohmert": f"{1 / FACTOR:g}-{FACTOR:g} (informational)",
         "order": "same order as Borg (3 of 3 pairs)",
         "shown": "not banded"}

#: The method's study: mean Borg CR10 of each layout.
BORG = (("15,16,17", 1.9), ("8,9,10", 3.6), ("3,9,17", 5.9))
QUICK_TRIALS = 1
FULL_TRIALS = 10

#: Whole-arm holds: the demands of quick mode (fractions of the maximum flexion torque),
#: the planner's noise seed, and the people whose unloaded share is reported.
HOLD_QUICK_LOADS = (0.3, 0.5, 0.8)
HOLD_SEED = 0
THREE_PEOPLE = str(Path(__file__).resolve().parents[2] / "docs" / "designs" / "three-people.toml")
HOLD_MODEL = ("studio.sim.hold: planner, arm forward at 90 deg flexion, elbow straight, "
              "3CC-r acting (frey-law-2012)")

FLA = "Frey-Law and Avin 2010, Ergonomics 53:109"
SETS = "studio.sim.fatigue_sets"
ROHMERT = "Rohmert 1960 (Consumed Endurance, Hincapie-Ramos et al. 2014, eq. 5)"
BORG_SOURCE = "the method's study: Borg CR10 1.9 / 3.6 / 5.9"


@dataclass(frozen=True)
class Check:
    """One comparison: the model's figure, the published one, their ratio and its band.

    ok: True inside the band, False outside, None where no band applies.
    """

    name: str
    source: str
    model: float | None
    published: float | None
    ratio: float | None
    band: str
    ok: bool | None

    def to_json(self) -> dict:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


def _ratio(model: float, published: float) -> float | None:
    if not (math.isfinite(model) and math.isfinite(published)) or published == 0:
        return None
    return model / published


def _banded(load: float) -> bool:
    lo, hi = BANDED_LOADS
    return lo - 1e-9 <= load <= hi + 1e-9


def _in_band(ratio: float | None) -> bool:
    return ratio is not None and 1 / FACTOR <= ratio <= FACTOR


# (label, rates, published joint curve or None for Rohmert, banded)
def _comparisons() -> list[tuple[str, object, str, bool]]:
    method = fs.params_for("method")
    return [("method", method, "shoulder", True),
            ("method", method, "elbow", True),
            ("frey-law-2012 shoulder", fs.region_params("shoulder"), "shoulder", True),
            ("frey-law-2012 elbow", fs.region_params("elbow"), "elbow", True),
            ("frey-law-2012 wrist (hand/grip)", fs.region_params("wrist"), "general", False)]


def endurance_checks(quick: bool) -> list[Check]:
    """3CC-r sustained holds against Frey-Law and Avin 2010, and against Rohmert's curve."""
    loads = np.array(QUICK_LOADS if quick else FULL_LOADS)
    comps = _comparisons()
    rates = {"method": fs.params_for("method"), "shoulder": fs.region_params("shoulder"),
             "elbow": fs.region_params("elbow"), "wrist": fs.region_params("wrist")}
    keys = list(rates)
    # One vectorized run: every (rates, load) pair at once.
    tl = np.tile(loads, len(keys))
    stack = {f: np.repeat([float(getattr(rates[k], f)) for k in keys], len(loads))
             for f in ("F", "R", "r", "LD", "LR")}
    et_all = fs.sustained_endurance_s(tl, fs.ThreeCCrParams(**stack)).reshape(len(keys), -1)
    et = {k: et_all[i] for i, k in enumerate(keys)}
    key_of = {"method": "method", "frey-law-2012 shoulder": "shoulder",
              "frey-law-2012 elbow": "elbow", "frey-law-2012 wrist (hand/grip)": "wrist"}
    out: list[Check] = []
    for label, _, joint, banded in comps:
        published = fs.frey_law_avin_2010(loads, joint)
        source = (f"{FLA}, {joint} curve; rates: " + (SETS + " 'method'" if label == "method"
                                                      else SETS + " 'frey-law-2012'"))
        for load, m, p in zip(loads, et[key_of[label]], published):
            r = _ratio(float(m), float(p))
            has_band = banded and _banded(load)
            out.append(Check(f"3CC-r {label}: {load:.0%} hold vs {joint} curve (s)", source,
                             float(m), float(p), r,
                             BANDS["endurance"] if has_band else BANDS["shown"],
                             _in_band(r) if has_band else None))
    rohmert = rohmert_endurance_time(loads)
    for label, key in (("method", "method"), ("frey-law-2012 shoulder", "shoulder")):
        for load, m, p in zip(loads, et[key], rohmert):
            r = _ratio(float(m), float(p))
            has_band = _banded(load)
            out.append(Check(f"Rohmert vs 3CC-r {label}: {load:.0%} hold (s)",
                             ROHMERT + "; model: 3CC-r", float(m), float(p), r,
                             BANDS["rohmert"] if has_band else BANDS["shown"],
                             _in_band(r) if has_band else None))
    return out


def _same_order_pairs(values: list[float], borg: list[float]) -> int:
    return sum((values[i] - values[j]) * (borg[i] - borg[j]) > 0
               for i, j in combinations(range(len(values)), 2))


def borg_checks(quick: bool, evaluate=None) -> list[Check]:
    """The planner's F and CE of the method's three layouts against the study's Borg CR10."""
    if evaluate is None:
        from studio.evaluate.evaluation import evaluate
    trials = QUICK_TRIALS if quick else FULL_TRIALS
    borg = [b for _, b in BORG]
    out: list[Check] = []
    for model, what in (("3cc-r", "F"), ("ce", "CE")):
        values = [evaluate(layout, "three", user="planner", trials=trials, seed=0,
                           effort_model=model).mean for layout, _ in BORG]
        source = f"{BORG_SOURCE}; model: planner, {trials} trial(s) per layout, seed 0"
        for (layout, b), v in zip(BORG, values):
            m, p = v / values[0], b / borg[0]
            out.append(Check(f"{what}({layout}) / {what}(15,16,17) vs Borg ratio", source,
                             m, p, _ratio(m, p), BANDS["shown"], None))
        pairs = _same_order_pairs(values, borg)
        n = len(borg) * (len(borg) - 1) // 2
        out.append(Check(f"{what} orders the three layouts as Borg does (pairs in order)",
                         source, float(pairs), float(n), pairs / n, BANDS["order"], pairs == n))
    return out


def whole_arm_holds(quick: bool, scene=None, controller=None) -> list:
    """The planner's holds at HOLD_POSTURE of the default arm, one per demand of
    HOLD_QUICK_LOADS or FULL_LOADS (``studio.sim.hold.HoldResult``, in that order)."""
    from studio.sim.hold import flexion_torques, run_hold
    from studio.sim.scene import get_scene
    from studio.users.planner import PlannerUser
    scene = get_scene() if scene is None else scene
    controller = PlannerUser(scene) if controller is None else controller
    torques = flexion_torques(scene)
    return [run_hold(scene, controller, torques.load_for(x), seed=HOLD_SEED)
            for x in (HOLD_QUICK_LOADS if quick else FULL_LOADS)]


def unloaded_shares(design: str = THREE_PEOPLE) -> list[tuple[str, float]]:
    """(person, the unloaded arm's demand at the hold posture) for each person of a design."""
    from studio.design.design import load_design
    from studio.design.task import costmap_task
    from studio.sim.hold import flexion_torques
    from studio.sim.scene import scene_for
    d = load_design(design)
    task = costmap_task(d)
    return [(p.name, flexion_torques(scene_for(task, p)).demand(0.0)) for p in d.people]


def whole_arm_hold_checks(quick: bool) -> list[Check]:
    """Whole-arm isometric holds (``studio.sim.hold``): the planner holds the arm raised
    forward to horizontal, elbow straight, a vertical load at the grip making each demand
    (quick: HOLD_QUICK_LOADS; full: FULL_LOADS), with fatigue acting, until task failure;
    its endurance against Frey-Law and Avin's shoulder curve at the same demand (band: a
    factor of 2 at 20-80 %). Then, not banded, the unloaded arm's demand for each person
    of docs/designs/three-people.toml."""
    from studio.sim.hold import HOLD_CAP_S, kg
    out: list[Check] = []
    for h in whole_arm_holds(quick):
        published = float(fs.frey_law_avin_2010(h.demand, "shoulder"))
        model = h.endurance_s if h.endurance_s is not None else math.inf
        r = _ratio(model, published)
        has_band = _banded(h.demand)
        how = "held to the cap" if h.held else f"failed by the {h.reason}"
        out.append(Check(
            f"whole arm: {h.demand:.0%} demand hold ({h.load_n:+.1f} N, {kg(h.load_n):+.2f} kg "
            f"at the grip; {how}) vs shoulder curve (s)",
            f"{FLA}, shoulder curve; model: {HOLD_MODEL}, cap {HOLD_CAP_S / 60:g} min",
            model, published, r, BANDS["endurance"] if has_band else BANDS["shown"],
            _in_band(r) if has_band else None))
    for name, share in unloaded_shares():
        out.append(Check(f"whole arm unloaded: {name}: share of maximum flexion torque at 90 deg",
                         f"{HOLD_MODEL}; people of docs/designs/three-people.toml", share, None,
                         None, BANDS["shown"], None))
    return out


def run_checks(quick: bool = False) -> list[Check]:
    """Every check (quick: 3 loads and 1 trial per layout; full: 9 loads and 10 trials)."""
    return [*endurance_checks(quick), *borg_checks(quick), *whole_arm_hold_checks(quick)]


def summary(checks: list[Check]) -> tuple[int, int]:
    """(checks inside their band, checks with a band)."""
    banded = [c for c in checks if c.ok is not None]
    return sum(bool(c.ok) for c in banded), len(banded)


def _num(x: float | None) -> str:
    if x is None:
        return "-"
    if not math.isfinite(x):
        return "inf"
    return f"{x:.3g}" if abs(x) < 1000 else f"{x:.0f}"


def text_table(checks: list[Check]) -> str:
    width = max(len(c.name) for c in checks)
    head = f"{'check':<{width}}  {'model':>8}  {'published':>9}  {'ratio':>6}  {'band':<34}  ok"
    lines = [head, "-" * len(head)]
    for c in checks:
        ok = "-" if c.ok is None else ("yes" if c.ok else "NO")
        lines.append(f"{c.name:<{width}}  {_num(c.model):>8}  {_num(c.published):>9}  "
                     f"{_num(c.ratio):>6}  {c.band:<34}  {ok}")
    inside, banded = summary(checks)
    lines.append(f"{inside} of {banded} checks inside their band "
                 f"({len(checks) - banded} more shown, not banded)")
    return "\n".join(lines)


