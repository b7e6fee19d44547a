"""`costmap --effort endurance|strength-left`: the cost map over a design's long task (one
button pressed over and over in each cell for the task's minutes, fatigue acting)."""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from studio.cli.main import main

DESIGN = """
name = "{name}"

[canvas]
width = 0.50
height = 0.50
distance = 0.50
up = -0.10
rows = 2
cols = 2

[[buttons]]
name = "a"

[task]
sequences = [{{ presses = ["a"] }}]
rest_s = 0.3
{minutes}
{people}
"""
TWO_PEOPLE = """
[[people]]
name = "strong"
strength = 1.0
[[people]]
name = "weak"
strength = 0.4
"""
REGIONS = ("shoulder", "elbow", "wrist")


def _design(tmp_path, name: str, minutes: str = "minutes = 0.5", people: str = "") -> str:
    path = tmp_path / f"{name.replace(' ', '-')}.toml"
    path.write_text(DESIGN.format(name=name, minutes=minutes, people=people))
    return str(path)


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _weakest_region(cell: dict) -> float:
    return min(cell["strength_left"][r] for r in REGIONS)


@pytest.fixture(scope="module")
def two_people(tmp_path_factory):
    """The strength-left map of a strong and a weak person (one trial, seed 0), its PNG."""
    tmp = tmp_path_factory.mktemp("emap")
    png = tmp / "map.png"
    path = _design(tmp, "two people", people=TWO_PEOPLE)
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        code = main(["costmap", "--design", path, "--effort", "strength-left", "--trials", "1",
                     "--json", "--png", str(png)])
    assert code == 0
    return json.loads(buf.getvalue()), png


def test_json_cells_keep_the_contract_and_carry_endurance_and_strength_left(two_people):
    out, png = two_people
    assert out["effort"] == "strength-left" and out["minutes"] == 0.5
    assert out["fatigue"] == "acting"
    assert len(out["cells"]) == out["rows"] * out["cols"] == 4
    for cell in out["cells"] + [c for p in out["people"] for c in p["cells"]]:
        assert {"cell", "effort_mean", "success_rate", "time_s", "endurance_s",
                "strength_left"} <= set(cell)
        assert set(cell["strength_left"]) == {*REGIONS, "weakest", "weakest_muscle"}
        assert cell["endurance_s"] is None or cell["endurance_s"] > 0
        assert cell["effort_mean"] > 0 and 0 < _weakest_region(cell) <= 1
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_high_cell_leaves_less_strength_than_a_low_one(two_people):
    """Row 0 is at eye level, row 1 30 cm lower, near the shoulder: holding the arm up over
    and over tires the shoulder more, for each person and each column."""
    out, _ = two_people
    for p in out["people"]:
        cells = p["cells"]
        for col in range(out["cols"]):
            high, low = cells[col], cells[out["cols"] + col]
            assert high["strength_left"]["shoulder"] < low["strength_left"]["shoulder"], p["name"]


def test_a_weaker_person_is_left_with_no_more_strength_in_any_cell(two_people):
    out, _ = two_people
    strong, weak = out["people"]
    assert (strong["name"], weak["name"]) == ("strong", "weak")
    for s, w in zip(strong["cells"], weak["cells"]):
        assert _weakest_region(w) <= _weakest_region(s), s["cell"]


def test_the_population_cell_is_the_person_who_fares_worst(two_people):
    out, _ = two_people
    for k, cell in enumerate(out["cells"]):
        values = {p["name"]: _weakest_region(p["cells"][k]) for p in out["people"]}
        assert _weakest_region(cell) == min(values.values())
        assert cell["person"] == min(values, key=values.get)


def test_endurance_text_names_the_unit_and_the_direction(tmp_path, capsys):
    path = _design(tmp_path, "one person")
    code, out, err = _run(capsys, "costmap", "--design", path, "--effort", "endurance",
                          "--trials", "1")
    assert code == 0, err
    assert "endurance (min, higher is better)" in out
    assert "more than the task" in out                  # half a minute with rests: it lasts
    assert "strength left there (% of maximum, higher is better)" in out
    assert "over and over for the 0.5-minute task" in out


def test_same_seed_same_map(tmp_path):
    from studio.design.design import load_design
    from studio.evaluate.endurance_map import endurance_map

    design = load_design(_design(tmp_path, "again", minutes="minutes = 0.2"))
    a = endurance_map(design, "strength-left", seed=3)
    b = endurance_map(design, "strength-left", seed=3)
    assert a.cells == b.cells
    assert all(c.reached and c.presses > 1 for c in a.cells)


@pytest.mark.parametrize("effort", ["endurance", "strength-left"])
def test_a_design_without_a_long_task_is_refused_in_one_line(effort, tmp_path, capsys,
                                                             monkeypatch):
    import studio.evaluate.endurance_map as emap

    def no_simulation(*a, **k):
        raise AssertionError("simulated before refusing")
    monkeypatch.setattr(emap, "stream_trials", no_simulation)
    path = _design(tmp_path, "short", minutes="")
    code, out, err = _run(capsys, "costmap", "--design", path, "--effort", effort)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and out == "" and len(lines) == 1, err
    assert f"--effort {effort}" in lines[0]
    assert "long task" in lines[0] and "--fatigue acting" in lines[0]


def test_objective_mean_is_refused_on_the_long_map_and_worst_is_taken(tmp_path, capsys,
                                                                       monkeypatch):
    """The long map's population is the person who fares worst: --objective mean would be
    silently another figure, so it is refused in one line before any simulation."""
    import studio.evaluate.endurance_map as emap

    def no_simulation(*a, **k):
        raise AssertionError("simulated before refusing")
    monkeypatch.setattr(emap, "stream_trials", no_simulation)
    path = _design(tmp_path, "two people", people=TWO_PEOPLE)
    code, out, err = _run(capsys, "costmap", "--design", path, "--effort", "endurance",
                          "--objective", "mean")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and out == "" and len(lines) == 1, err
    assert "--objective mean" in lines[0] and "worst" in lines[0]
    with pytest.raises(AssertionError, match="simulated before refusing"):
        main(["costmap", "--design", path, "--effort", "endurance", "--objective", "worst"])
