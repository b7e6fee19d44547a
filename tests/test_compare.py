"""`compare`: paired trials across layouts, the statistics, the command line."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from studio.design.geometry import Layout, LayoutError
from studio.evaluate.compare import CompareError, compare_layouts
from studio.evaluate.evaluation import evaluate
from studio.evaluate.result_plots import comparison_box_png
from studio.store import Store

THREE = ["0,5,12", "8,9,10", "2,3,4"]


def run_cli(args: list[str], sessions) -> subprocess.CompletedProcess:
    env = dict(os.environ, STUDIO_SESSIONS=str(sessions))
    return subprocess.run([sys.executable, "-m", "studio", "compare", *args], env=env,
                          capture_output=True, text=True, timeout=300)


def without_wall(payload: dict) -> dict:
    """The numbers, without this call's wall time and store hits."""
    return {k: v for k, v in payload.items() if k not in ("wall_s", "store_hits")}


def test_compare_cli_json_table_png_and_cache(tmp_path):
    sessions, png = tmp_path / "sessions", tmp_path / "box.png"
    args = [a for lay in THREE for a in ("--layout", lay)] + ["--trials", "5"]
    r = run_cli(args + ["--json", "--png", str(png)], sessions)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)                         # one JSON object, nothing else on stdout
    assert [x["layout"] for x in out["layouts"]] == [[0, 5, 12], [8, 9, 10], [2, 3, 4]]
    for x in out["layouts"]:
        assert set(x["effort"]) >= {"mean", "std", "per_trial"} and len(x["effort"]["per_trial"]) == 5
        assert x["effort"]["mean"] == pytest.approx(sum(x["effort"]["per_trial"]) / 5)
        assert 0 <= x["success_rate"] <= 1
    assert out["friedman"]["chi2"] >= 0 and 0 <= out["friedman"]["p"] <= 1
    pairs = {(tuple(w["a"]), tuple(w["b"])) for w in out["wilcoxon"]}
    assert pairs == {((0, 5, 12), (8, 9, 10)), ((0, 5, 12), (2, 3, 4)), ((8, 9, 10), (2, 3, 4))}
    for w in out["wilcoxon"]:
        assert 0 <= w["p"] <= 1 and w["p"] <= w["p_holm"] <= 1 and w["statistic"] >= 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (sessions / "studio.sqlite").is_file()
    assert Store(sessions / "studio.sqlite").count_trials() == 15

    # Run again: the trials come from the store, and the numbers are identical.
    again = run_cli(args, sessions)
    assert again.returncode == 0, again.stderr
    assert Store(sessions / "studio.sqlite").count_trials() == 15
    text = again.stdout
    assert "Friedman chi2(2)" in text and "Holm" in text
    for lay in THREE:
        assert lay in text
    again_json = run_cli(args + ["--json"], sessions)
    assert without_wall(json.loads(again_json.stdout)) == without_wall(
        {k: v for k, v in out.items() if k != "png"})


@pytest.mark.parametrize("bad, message", [
    ("0,5,19", "cell 19 is outside the grid"),
    ("8,8,9", "cell 8 is used twice"),
    ("8,9", "has 2 buttons; expected 3"),
    ("a,b,c", "'a' is not a cell number"),
])
def test_compare_cli_bad_layout_is_exit_2_with_one_line(tmp_path, bad, message):
    r = run_cli(["--layout", "8,9,10", "--layout", bad, "--trials", "2"], tmp_path)
    assert r.returncode == 2
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in r.stderr
    assert r.stdout == ""


def test_compare_cli_refuses_a_repeated_or_lonely_layout(tmp_path):
    r = run_cli(["--layout", "8,9,10", "--layout", "8,9,10"], tmp_path)
    assert r.returncode == 2 and "given twice" in r.stderr
    r = run_cli(["--layout", "8,9,10"], tmp_path)
    assert r.returncode == 2 and "expected 2 or more" in r.stderr


def test_layouts_share_trial_seeds_and_two_layouts_have_no_friedman(tmp_path):
    seen = []
    c = compare_layouts([Layout((8, 9, 10)), Layout((2, 3, 4))], trials=2, seed=7,
                        store=Store(tmp_path / "s.sqlite"),
                        progress=lambda done, total: seen.append((done, total)))
    for e in c.evaluations:   # trial i of every layout is trial seed 7 + i, as in evaluate
        assert e.per_trial == evaluate(Layout(e.layout), trials=2, seed=7).per_trial
    assert seen[-1] == (4, 4) and [d for d, _ in seen] == sorted(d for d, _ in seen)
    assert c.friedman.chi2 is None and c.to_json()["friedman"] == {
        "chi2": None, "p": None, "df": 1, "note": c.friedman.note}
    assert "Friedman: not defined" in c.table()
    assert len(c.pairs) == 1 and c.pairs[0].p == c.pairs[0].p_holm
    comparison_box_png(c.to_json(), tmp_path / "two.png")
    assert (tmp_path / "two.png").stat().st_size > 1000


def test_compare_layouts_refuses_bad_input(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    with pytest.raises(CompareError):
        compare_layouts([Layout((8, 9, 10))], trials=2, store=store)
    with pytest.raises(LayoutError, match="expects 3"):
        compare_layouts([Layout((8, 9, 10)), Layout((1, 2))], trials=2, store=store)
    with pytest.raises(LayoutError, match="trials 0"):
        compare_layouts([Layout((8, 9, 10)), Layout((1, 2, 3))], trials=0, store=store)
    assert store.count_trials() == 0
