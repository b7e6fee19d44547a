"""Placement and layout searched together (issue 18 item 1): a design with [canvas] ranges
optimized without --placement searches placements x layouts with every method."""

from __future__ import annotations

import json

import pytest

from studio.cli.main import main
from studio.design.design import parse_design
from studio.optimize import OptimizeConfig, OptimizeError, check_config, run_optimization
from studio.optimize.joint import JointObjective, JointSpace
from studio.store import Store

# Two buttons on a 2 x 2 grid, "a" pinned to cell 0: 3 layouts, at 2 heights: 6 pairs.
TINY = """
name = "tiny placement"
[canvas]
width = 0.30
height = 0.30
distance = 0.5
up = { min = -0.3, max = -0.1, step = 0.2 }
rows = 2
cols = 2
[[buttons]]
name = "a"
size = 0.08
[[buttons]]
name = "b"
size = 0.08
[task]
sequences = [{ presses = ["a", "b"] }]
[constraints]
pinned = { a = 0 }
"""

# Four buttons on the method's grid at 4 heights: 73,440 layouts per placement (fits the
# exhaustive limit alone), 293,760 pairs together (does not).
WIDE = """
name = "wide placement"
[canvas]
width = 0.64
height = 0.36
up = { min = -0.3, max = 0.0, step = 0.1 }
rows = 3
cols = 6
[[buttons]]
name = "1"
[[buttons]]
name = "2"
[[buttons]]
name = "3"
[[buttons]]
name = "4"
[task]
sequences = [{ presses = ["1", "2", "3", "4"] }]
"""


@pytest.fixture(scope="module")
def tiny():
    return parse_design(TINY, fmt="toml")


@pytest.fixture(scope="module")
def shared(tmp_path_factory):
    """One store for the module (a pair simulated once is read back by later tests), and
    the design file and sessions folder of the command-line tests."""
    root = tmp_path_factory.mktemp("joint")
    (root / "tiny.toml").write_text(TINY)
    store = Store(root / "sessions" / "store.sqlite")
    yield {"root": root, "store": store, "file": str(root / "tiny.toml"),
           "sessions": str(root / "sessions")}
    store.close()


def _cli(argv, capsys, monkeypatch, sessions):
    monkeypatch.setenv("STUDIO_SESSIONS", sessions)
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


# -- the joint space, no simulation ---------------------------------------------------------

def test_joint_space_is_the_product_of_placements_and_feasible_layouts(tiny):
    space = JointSpace(tiny)
    assert space.n_placements == 2 and space.layouts.count() == 3 and space.count() == 6
    pairs = list(space.enumerate())
    assert len(set(pairs)) == 6
    split = [space.split(c) for c in pairs]
    assert {p for p, _ in split} == {0, 1}
    assert all(lay[0] == 0 and lay[1] in (1, 2, 3) for _, lay in split)     # a pinned to 0
    assert all(space.is_feasible(c) for c in pairs)
    assert not space.is_feasible(space.join(0, (1, 0)))                     # a off its pin
    assert not space.is_feasible((0, 0, 1))                                 # no slot
    import numpy as np
    rng = np.random.default_rng(0)
    assert {space.sample(rng) for _ in range(200)} == set(pairs)
    assert space.split(space.default_layout())[0] == space.default_index
    assert space.exhaustive_refusal() is None
    line = space.exhaustive_refusal(limit=5)
    assert "2 placements x 3 feasible layouts = 6 candidates" in line and "--placement" in line


def test_bo_and_nsga2_encode_the_placement_key_by_key():
    two = parse_design(TINY.replace("distance = 0.5",
                                    "distance = { min = 0.4, max = 0.6, step = 0.1 }"),
                       fmt="toml")
    space = JointSpace(two)
    assert space.axes == (("distance", 3), ("up", 2)) and space.n_placements == 6
    for p, placement in enumerate(two.placements()):       # the last key fastest
        slot = space.join(p, (0, 1))[0]
        idx = space.axes_of_slot(slot)
        assert space.slot_of_axes(idx) == slot
        assert placement == {"distance": space.design.placement_ranges["distance"][idx[0]],
                             "up": space.design.placement_ranges["up"][idx[1]]}
    from studio.optimize.base import SearchSpace
    from studio.optimize.nsga import NSGA2
    ss = SearchSpace(design=two, layouts=space, task="t", user="planner", trials=1, seed=0,
                     frequencies=(0.5, 0.5))
    opt = NSGA2(("effort", "time"))
    opt.configure(ss, budget=6, seed=0)
    assert opt.algorithm.problem.n_var == 3                 # distance, up, b (a is pinned)
    for cand in space.enumerate():
        assert opt.decode(opt.encode(cand)) == cand
    from studio.optimize.bo import AxBO
    bo = AxBO()
    bo.configure(ss, budget=4, seed=0)
    names = set(bo.client._experiment.search_space.parameters)
    assert names == {"placement_distance", "placement_up", "button_2"}
    for cand in space.enumerate():
        d, u = space.axes_of_slot(cand[0])
        params = {"placement_distance": d, "placement_up": u,
                  "button_2": space.usable(2).index(cand[2])}
        assert bo.layout_of(params) == cand


def test_exhaustive_refuses_the_product_above_its_limit_and_fits_with_placement(
        tmp_path, capsys, monkeypatch):
    path = tmp_path / "wide.toml"
    path.write_text(WIDE)
    code, out, err = _cli(["optimize", "--method", "exhaustive", "--design", str(path)],
                          capsys, monkeypatch, str(tmp_path / "sessions"))
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and out == "" and len(lines) == 1, (code, err)
    assert "= 293,760 candidates" in lines[0] and "Traceback" not in err
    wide = parse_design(WIDE, fmt="toml")
    with pytest.raises(OptimizeError) as err:
        check_config(OptimizeConfig("exhaustive", design=wide))
    msg = str(err.value)
    assert "4 placements x 73,440 feasible layouts = 293,760 candidates" in msg
    assert "250,000" in msg and "\n" not in msg
    check_config(OptimizeConfig("exhaustive", design=wide.at({"up": -0.1})))   # one fits
    check_config(OptimizeConfig("random", design=wide))                        # others search


def test_rl_and_fresh_seeds_refuse_a_design_with_ranges_in_one_line(shared, capsys,
                                                                     monkeypatch):
    for argv, needle in [(["--method", "rl"], "--method rl searches layouts at one placement"),
                         (["--method", "random", "--fresh-seeds"], "--fresh-seeds over")]:
        code, out, err = _cli(["optimize", "--design", shared["file"], *argv], capsys,
                              monkeypatch, str(shared["root"] / "refused"))
        lines = [ln for ln in err.splitlines() if ln.strip()]
        assert code == 2 and out == "" and len(lines) == 1, (code, out, err)
        assert needle in lines[0] and "give --placement" in lines[0], lines[0]
        assert "Traceback" not in err
    assert not (shared["root"] / "refused").exists()                   # before any work


# -- real simulation -------------------------------------------------------------------------

def test_joint_exhaustive_finds_the_optimum_of_each_placement_searched_alone(tiny, shared,
                                                                             tmp_path):
    joint = run_optimization(OptimizeConfig("exhaustive", design=tiny), store=shared["store"])
    assert joint.evaluations == 6 and joint.extra["placements"] == 2
    assert joint.extra["placements_searched"] == 2 and joint.extra["feasible_layouts"] == 6
    assert list(joint.history) == sorted(joint.history, reverse=True)
    # Each placement alone, on a store of its own (simulated again, not read back).
    alone = Store(tmp_path / "alone.sqlite")
    try:
        each = {}
        for placement in tiny.placements():
            r = run_optimization(OptimizeConfig("exhaustive", design=tiny.at(placement)),
                                 store=alone)
            assert r.evaluations == 3 and "placements" not in r.extra
            assert r.extra["placement"] == placement
            each[tuple(placement.items())] = r
    finally:
        alone.close()
    best_key = min(each, key=lambda k: (each[k].best_effort, k))
    best = each[best_key]
    assert joint.best_effort == pytest.approx(best.best_effort, rel=1e-9)
    assert joint.best_layout == best.best_layout
    assert joint.extra["placement"] == dict(best_key)
    others = [r.best_effort for k, r in each.items() if k != best_key]
    assert all(e >= joint.best_effort for e in others)
    # The placements are kept apart in the store: a second joint run reads all six back.
    again = run_optimization(OptimizeConfig("exhaustive", design=tiny), store=shared["store"])
    assert again.extra["store_hits"] == 6 and again.extra["simulated_layouts"] == 0
    assert again.best_effort == joint.best_effort


@pytest.mark.parametrize("method, extra", [
    ("static", {}), ("random", {}), ("heuristic", {}), ("bo", {}),
    ("nsga2", {"objectives": ("effort", "time")}),
    ("bo", {"objectives": ("effort", "time")}),
    ("random", {"weights": {"effort": 1.0, "time": 0.5}}),
])
def test_every_method_proposes_only_feasible_pairs(method, extra, tiny, shared, monkeypatch):
    asked: list[tuple[int, ...]] = []
    original = JointObjective.score_many

    def spy(self, candidates):             # the real objective, its proposals written down
        candidates = [tuple(c) for c in candidates]
        asked.extend(candidates)
        return original(self, candidates)

    monkeypatch.setattr(JointObjective, "score_many", spy)
    budget = 1 if method == "static" else 6 if "objectives" in extra or method == "heuristic" else 4
    r = run_optimization(OptimizeConfig(method, design=tiny, budget=budget, **extra),
                         store=shared["store"])
    space = JointSpace(tiny)
    assert asked, "the method proposed nothing"
    for c in asked:                        # b's cells exclude a's pin: no repeat is possible
        assert space.is_feasible(c), c
    assert r.evaluations <= budget and r.best_layout is not None
    assert r.extra["placement"] in tiny.placements()
    assert space.layouts.is_feasible(r.best_layout)
    if method == "static":
        assert asked == [space.default_layout()]
    if method in ("random", "nsga2") and budget >= 6:
        assert {space.split(c)[0] for c in asked} == {0, 1}              # both placements
    if "objectives" in extra:
        for entry in r.extra["front"]:
            assert entry["placement"] in tiny.placements()
    assert method != "heuristic" or r.extra["local_optima"]
    for layout, _, placement in r.extra.get("local_optima", []):   # the heuristic's: split
        assert space.layouts.is_feasible(tuple(layout)) and placement in tiny.placements()


def test_placement_flag_keeps_the_single_placement_search(shared, capsys, monkeypatch):
    code, out, err = _cli(["optimize", "--method", "exhaustive", "--design", shared["file"],
                           "--placement", "up=-0.1", "--json"], capsys, monkeypatch,
                          shared["sessions"])
    assert code == 0, err
    x = json.loads(out)
    assert x["placement"] == {"up": -0.1} and x["feasible_layouts"] == 3
    assert x["evaluations"] == 3 and "placements" not in x
    # Without --placement: both heights; the text says where the best design floats.
    code, text, err = _cli(["optimize", "--method", "exhaustive", "--design", shared["file"]],
                           capsys, monkeypatch, shared["sessions"])
    assert code == 0, err
    assert "2 placements x 3 layouts" in text and "at placement up " in text


def test_json_carries_the_best_placement_and_each_front_entrys_own(tiny, shared, capsys,
                                                                   monkeypatch):
    code, out, err = _cli(["optimize", "--method", "exhaustive", "--design", shared["file"],
                           "--objectives", "effort,time", "--json"], capsys, monkeypatch,
                          shared["sessions"])
    assert code == 0, err
    x = json.loads(out)
    assert x["placement"] in tiny.placements() and x["evaluations"] == 6
    assert x["placements"] == 2 and x["layouts_per_placement"] == 3
    front = x["front"]
    assert front and all(e["placement"] in tiny.placements() for e in front)
    # The least effort is on the front, at the result's best placement and layout.
    least = min(front, key=lambda e: e["measures"]["effort"])
    assert least["layout"] == x["best_layout"] and least["placement"] == x["placement"]
    assert least["measures"]["effort"] == pytest.approx(x["best_effort"], rel=1e-12)
