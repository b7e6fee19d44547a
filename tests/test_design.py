"""Design files: parsing, validation messages, content hash, the feasible-layout space."""

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from studio.design.design import (
    DesignError,
    builtin_design,
    load_design,
    parse_design,
)
from studio.design.geometry import LayoutError
from studio.design.space import LayoutSpace

ROOT = Path(__file__).resolve().parents[1]
PANEL = ROOT / "docs" / "designs" / "settings-panel.toml"

BASE = """
name = "t"
[canvas]
width = 0.8
height = 0.4
distance = 0.5
rows = 4
cols = 8
[[buttons]]
name = "ok"
size = 0.06
[[buttons]]
name = "cancel"
size = 0.06
[[buttons]]
name = "menu"
size = 0.04
[task]
sequences = [{ presses = ["menu", "ok"], count = 3 }, { presses = ["menu", "cancel", "ok"] }]
"""


def test_the_method_designs_are_built_in_and_match_the_method():
    three = builtin_design("method-three")
    assert (three.canvas.width, three.canvas.height, three.canvas.distance) == (0.64, 0.36, 0.58)
    assert (three.canvas.rows, three.canvas.cols) == (3, 6)
    assert three.button_sizes == (0.10, 0.10, 0.10)
    assert [s.presses for s in three.task.sequences] == [(0, 1, 2)]
    five = builtin_design("method-five")
    assert five.task.press_counts(5) == (3, 2, 2, 1, 1)     # every button pressed
    assert load_design(None) == three and load_design("method-five") == five


def test_the_example_panel_reads_with_its_constraints():
    d = load_design(PANEL)
    assert d.name == "settings panel" and d.n_buttons == 4 and d.n_cells == 32
    assert d.canvas.up == -0.15 and d.task.rest_s == 2.0
    assert d.task.presses_per_trial == 3 * 2 + 3
    assert d.cells_for(d.button_index("ok")) == (21,)
    assert 0 not in d.cells_for(d.button_index("menu"))


def test_hash_follows_content_not_name_or_format(tmp_path):
    a = parse_design(BASE)
    assert parse_design(BASE.replace('name = "t"', 'name = "other"')).hash == a.hash
    assert parse_design(BASE.replace("size = 0.04", "size = 0.05")).hash != a.hash
    as_json = json.dumps(a.to_dict())
    assert parse_design(as_json, fmt="json").hash == a.hash       # JSON with the same keys
    f = tmp_path / "d.json"
    f.write_text(as_json)
    assert load_design(f) == a


def test_without_a_task_every_button_is_pressed_once_in_layout_order():
    text = BASE.split("[task]")[0]
    assert [s.presses for s in parse_design(text).task.sequences] == [(0, 1, 2)]


BAD = [
    # (description, edit of BASE, words the message must contain)
    ("unknown top key", lambda t: "colour = 1\n" + t, ["unknown key 'colour'"]),
    ("unknown canvas key", lambda t: t.replace("rows = 4", "rows = 4\nwidht = 1"), ["canvas.widht"]),
    ("button larger than its cell", lambda t: t.replace("size = 0.04", "size = 0.2"),
     ["buttons[2].size", "fits inside"]),
    ("sequence names an unknown button", lambda t: t.replace('["menu", "ok"]', '["menu", "okay"]'),
     ["task.sequences[0].presses[1]", '"okay"']),
    ("pinned cell forbidden", lambda t: t + "[constraints]\npinned = { ok = 3 }\nforbidden = [3]\n",
     ["constraints.pinned.ok", "forbidden"]),
    ("no layout satisfies", lambda t: t + "[constraints]\nallowed = { ok = [1], cancel = [1, 2], "
     "menu = [2] }\n", ["no layout"]),
    ("percentile outside 1-99", lambda t: t + '[[people]]\nsex = "male"\npercentile = 100\n',
     ["people[0].percentile", "1 to 99"]),
    ("canvas with no area", lambda t: t.replace("width = 0.8", "width = 0"), ["canvas.width"]),
    ("negative height", lambda t: t.replace("height = 0.4", "height = -1"), ["canvas.height"]),
    ("not TOML", lambda t: t + "\n[[[\n", ["not valid TOML"]),
    ("two buttons with one name", lambda t: t.replace('name = "cancel"', 'name = "ok"'),
     ["buttons[1].name"]),
    ("a press repeated", lambda t: t.replace('["menu", "ok"]', '["ok", "ok"]'),
     ["presses[1]", "different button"]),
    ("count zero", lambda t: t.replace("count = 3", "count = 0"), ["task.sequences[0].count"]),
    ("cell outside the grid", lambda t: t + "[constraints]\nforbidden = [32]\n",
     ["constraints.forbidden[0]", "0-31"]),
    ("sex without percentile", lambda t: t + '[[people]]\nsex = "female"\n',
     ["people[0].percentile is missing"]),
    ("unknown arm", lambda t: t + '[[people]]\narm = "both"\n', ["people[0].arm"]),
    ("rows not an integer", lambda t: t.replace("rows = 4", "rows = 4.5"), ["canvas.rows"]),
    ("no buttons", lambda t: t.split("[[buttons]]")[0], ["buttons is missing"]),
    ("two pinned to one cell", lambda t: t + "[constraints]\npinned = { ok = 3, menu = 3 }\n",
     ["constraints.pinned.menu"]),
    ("allowed only forbidden cells", lambda t: t + "[constraints]\nforbidden = [1]\n"
     "allowed = { ok = [1] }\n", ["constraints.allowed.ok"]),
]


@pytest.mark.parametrize("case, edit, words", BAD, ids=[b[0] for b in BAD])
def test_a_malformed_design_is_refused_with_one_line_naming_the_key(case, edit, words):
    with pytest.raises(DesignError) as err:
        parse_design(edit(BASE), source="d.toml")
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith("design 'd.toml'")
    for w in words:
        assert w in msg, msg


def test_missing_file_and_unknown_builtin(tmp_path):
    with pytest.raises(DesignError, match="does not exist"):
        load_design(tmp_path / "nope.toml")
    with pytest.raises(DesignError, match="cannot be read"):
        load_design(tmp_path)


# -- the feasible-layout space ---------------------------------------------------------------

def _brute(design):
    space = LayoutSpace(design)
    return [lay for lay in itertools.permutations(range(design.n_cells), design.n_buttons)
            if space.is_feasible(lay)]


SMALL = """
[canvas]
rows = 2
cols = 4
[[buttons]]
name = "a"
[[buttons]]
name = "b"
[[buttons]]
name = "c"
[constraints]
forbidden = [0]
allowed = { b = [1, 2, 5] }
"""


@pytest.mark.parametrize("text", [SMALL, SMALL + "pinned = { c = 7 }\n",
                                  SMALL.split("[constraints]")[0]])
def test_count_and_enumerate_agree_with_brute_force(text):
    d = parse_design(text)
    space = LayoutSpace(d)
    brute = _brute(d)
    assert space.count() == len(brute)
    assert list(space.enumerate()) == brute          # lexicographic, feasible only


def test_the_method_spaces_have_the_known_sizes():
    assert LayoutSpace(builtin_design("method-three")).count() == 18 * 17 * 16
    assert LayoutSpace(builtin_design("method-five")).count() == 18 * 17 * 16 * 15 * 14
    assert LayoutSpace(load_design(PANEL)).count() == 27 * 26 * 25
    edges = load_design(PANEL.with_name("settings-panel-edges.toml"))   # cancel, back: 8 cells
    assert LayoutSpace(edges).count() == 8 * 7 * 25


def test_sampling_is_uniform_over_feasible_layouts():
    d = parse_design(SMALL)
    space = LayoutSpace(d)
    layouts = _brute(d)
    rng = np.random.default_rng(0)
    n = 200 * len(layouts)
    counts = {lay: 0 for lay in layouts}
    for _ in range(n):
        lay = space.sample(rng)
        counts[lay] += 1                       # KeyError if an infeasible one were drawn
    from scipy import stats
    chi2 = stats.chisquare(list(counts.values()))
    assert chi2.pvalue > 1e-3, chi2


def test_check_names_the_constraint():
    d = load_design(PANEL)
    space = LayoutSpace(d)
    with pytest.raises(LayoutError, match=r"'ok' is pinned to cell 21 \(constraints.pinned\)"):
        space.check((20, 1, 2, 3))
    with pytest.raises(LayoutError, match=r"cell 0 is forbidden \(constraints.forbidden\)"):
        space.check((21, 0, 2, 3))
    with pytest.raises(LayoutError, match="used twice"):
        space.check((21, 2, 2, 3))
    with pytest.raises(LayoutError, match="has 3 buttons"):
        space.check((21, 2, 3))
    assert space.check((21, 1, 2, 3)) == (21, 1, 2, 3)


def test_repair_keeps_a_feasible_layout_and_moves_only_what_breaks_a_rule():
    d = load_design(PANEL)
    space = LayoutSpace(d)
    assert space.repair((21, 1, 2, 3)) == (21, 1, 2, 3)
    fixed = space.repair((20, 0, 2, 3))          # ok not on its pin, cancel on a forbidden cell
    assert space.is_feasible(fixed) and fixed[0] == 21 and fixed[2:] == (2, 3)
    assert space.is_feasible(space.default_layout())


def test_the_method_designs_start_from_their_static_layouts():
    assert LayoutSpace(builtin_design("method-three")).default_layout() == (8, 9, 10)
    assert LayoutSpace(builtin_design("method-five")).default_layout() == (8, 9, 10, 14, 15)


def test_usable_cells_leave_out_what_other_buttons_take():
    space = LayoutSpace(load_design(PANEL))
    assert space.usable(0) == (21,)                      # ok's pin
    assert 21 not in space.usable(1) and 0 not in space.usable(1)
    assert len(space.usable(1)) == 27                    # 32 - 4 forbidden - ok's cell
    three = LayoutSpace(builtin_design("method-three"))
    assert all(three.usable(b) == tuple(range(18)) for b in range(3))


def test_sampling_without_pins_or_allowed_lists_is_one_draw_of_distinct_cells():
    space = LayoutSpace(builtin_design("method-five"))   # the method's random search's draw
    a, b = np.random.default_rng(3), np.random.default_rng(3)
    for _ in range(5):
        assert space.sample(a) == tuple(int(c) for c in b.choice(18, 5, replace=False))
