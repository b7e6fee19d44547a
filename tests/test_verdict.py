"""How much better, in words: the verdict sentence (studio.evaluate.verdict) and where the
command line prints it (compare, check --baseline, report), with saved layout names;
optimize names the best layout's buttons and counts evaluations in words."""

import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from studio.evaluate.verdict import bootstrap_ci, verdict
from studio.store import Store
from studio.store.saved import layout_names

ROOT = Path(__file__).resolve().parents[1]
SENTENCE = re.compile(r"(?P<a>.+) is (?P<x>\d+) % (?P<dir>less|more) tiring than (?P<b>.+) "
                      r"\(95 % CI (?P<lo>\d+)-(?P<hi>\d+) %, p (?P<p>[=<] [\d.]+)(?: [\w-]+)?, "
                      r"(?P<n>\d+) paired trials(?P<ns>; not significant at 0.05)?\)")


def studio(*args, env=None, timeout=300):
    import os
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT, env={**os.environ, **(env or {})})


def test_verdict_states_the_percentage_its_interval_p_and_the_pairs():
    rng = np.random.default_rng(3)
    base = 3.0 + 0.3 * rng.standard_normal(10)
    best = 0.65 * base + 0.05 * rng.standard_normal(10)
    v = verdict(best, base, "bo best", "baseline")
    assert v.percent == pytest.approx(100 * (base.mean() - best.mean()) / base.mean())
    assert v.ci[0] < v.percent < v.ci[1] and v.n == 10
    m = SENTENCE.fullmatch(v.sentence())
    assert m, v.sentence()
    assert (m["a"], m["dir"], m["b"], m["n"]) == ("bo best", "less", "baseline", "10")
    assert int(m["x"]) == round(v.percent) and m["ns"] is None
    # The other way round it is more tiring, by the percentage of the other mean.
    w = verdict(base, best, "baseline", "bo best")
    assert "% more tiring than bo best" in w.sentence() and w.percent < 0
    assert verdict(best, base, "x", "y").sentence() == v.sentence().replace(
        "bo best", "x").replace("baseline", "y")          # seeded bootstrap: same words
    # Higher is better: endurance lasts longer.
    assert "lasts" in verdict(base, best, "a", "b", "endurance").sentence()


def test_a_difference_within_the_noise_says_so():
    a = np.arange(1.0, 9.0)
    b = a + np.array([0.2, -0.1, 0.2, -0.2, 0.1, -0.1, 0.3, -0.3])
    s = verdict(a, b, "a", "b").sentence()
    assert "not significant at 0.05" in s and " to " in s    # the CI spans zero


def test_bootstrap_interval_is_none_for_one_pair():
    assert bootstrap_ci(np.array([1.0]), np.array([2.0])) is None


def test_layout_names_use_saved_names_of_the_same_design(tmp_path):
    from studio.design.design import builtin_design

    store = Store(tmp_path / "studio.sqlite")
    store.save_layout("baseline", "8,9,10")
    d = builtin_design("method-three")
    assert layout_names([(8, 9, 10), (15, 16, 17)], d, store) == ["baseline (8,9,10)",
                                                                   "15,16,17"]
    assert layout_names([(8, 9, 10)], builtin_design("method-five"), store) == ["8,9,10"]
    store.close()


@pytest.fixture()
def sessions(tmp_path):
    store = Store(tmp_path / "studio.sqlite")
    store.save_layout("baseline", "8,9,10")
    store.close()
    return {"STUDIO_SESSIONS": str(tmp_path)}


def test_compare_prints_the_verdict_with_saved_names(sessions):
    p = studio("compare", "--layout", "8,9,10", "--layout", "15,16,17", "--trials", "6",
               env=sessions)
    assert p.returncode == 0, p.stderr
    line = next(ln.strip() for ln in p.stdout.splitlines() if "tiring than" in ln)
    m = SENTENCE.fullmatch(line)
    assert m, line
    assert (m["a"], m["b"], m["dir"], m["n"]) == ("15,16,17", "baseline (8,9,10)", "less", "6")
    assert "baseline (8,9,10)" in p.stdout.split("Verdict")[0]     # in the table too
    out = json.loads(studio("compare", "--layout", "8,9,10", "--layout", "15,16,17",
                            "--trials", "6", "--json", env=sessions).stdout)
    assert out["verdicts"][0]["sentence"] == line
    assert out["verdicts"][0]["b"] == "baseline (8,9,10)"


def test_check_baseline_prints_the_verdict(sessions):
    p = studio("check", "--layout", "3,9,17", "--baseline", "8,9,10", "--trials", "6",
               env=sessions)
    assert p.returncode == 1, p.stderr       # 3,9,17 is significantly more tiring
    line = next(ln for ln in p.stdout.splitlines() if ln.startswith("in words: "))
    assert re.fullmatch(r"in words: 3,9,17 is \d+ % more tiring than baseline \(8,9,10\) "
                        r"\(95 % CI \d+-\d+ %, p = [\d.]+ two-sided, 6 paired trials\)", line), line


def test_report_states_the_verdict_in_the_page_and_on_stdout(sessions, tmp_path):
    out = tmp_path / "r.html"
    p = studio("report", "--layout", "8,9,10", "--layout", "15,16,17", "--trials", "5",
               "--costmap-trials", "1", "--out", str(out), env=sessions)
    assert p.returncode == 0, p.stderr
    assert "15,16,17 is " in p.stdout and "less tiring than baseline (8,9,10)" in p.stdout
    html = out.read_text()
    assert '<p class="verdict">In words: 15,16,17 is ' in html
    assert "less tiring than baseline (8,9,10)" in html


def test_optimize_names_the_buttons_and_counts_in_words():
    p = studio("optimize", "--method", "static", "--design", "docs/designs/settings-panel.toml")
    assert p.returncode == 0, p.stderr
    assert re.search(r"best layout 21,\d+,\d+,\d+ \(ok 21, cancel \d+, menu \d+, back \d+\)",
                     p.stdout), p.stdout
    assert "1 evaluation (distinct layouts)" in p.stdout and "1 trial per layout" in p.stdout
    assert "evaluations" not in p.stdout and "(s)" not in p.stdout


def test_a_saved_name_stands_for_its_cells_on_the_command_line(sessions, tmp_path):
    p = studio("check", "--layout", "3,9,17", "--baseline", "baseline", "--trials", "5",
               "--json", env=sessions)
    assert p.returncode in (0, 1), p.stderr
    out = json.loads(p.stdout)
    assert out["baseline"]["layout"] == [8, 9, 10]
    assert out["verdict"]["b"] == "baseline (8,9,10)"
    glb = tmp_path / "b.glb"
    assert studio("export", "--layout", "baseline", "--out", str(glb),
                  env=sessions).returncode == 0
    bad = studio("compare", "--layout", "baseline", "--layout", "best", env=sessions)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr.strip() == (
        "studio compare: error: --layout 'best' is neither cells nor a layout saved on design "
        "'method-three' ('baseline'); expected comma-separated cells, e.g. 8,9,10, or a saved "
        "layout's name")
