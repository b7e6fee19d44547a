"""`python -m studio check`: fatigue budgets against real planner evaluations, JUnit XML, exit codes.

Every test runs on one throw-away store (STUDIO_SESSIONS), so a layout simulated once is
read back from the store afterwards; trials are few to keep the file fast.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from dataclasses import FrozenInstanceError
from pathlib import Path

import pytest

from studio.design.design import builtin_design
from studio.design.geometry import Layout
from studio.evaluate.budget import BudgetError, Budgets, check_layout, judge
from studio.evaluate.cached import evaluate_cached
from studio.evaluate.population import PersonEvaluation, Population
from studio.store import Store

ROOT = Path(__file__).resolve().parents[1]
BO, LOW = "3,9,17", "15,16,17"      # the method's BO layout and a clearly cheaper one


@pytest.fixture(scope="module")
def sessions(tmp_path_factory):
    return tmp_path_factory.mktemp("check-sessions")


def studio(sessions: Path, *args, timeout=300):
    env = dict(os.environ, STUDIO_SESSIONS=str(sessions))
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=ROOT)


def test_a_layout_under_budget_passes_and_the_same_layout_over_budget_fails(sessions):
    p = studio(sessions, "check", "--layout", "8,9,10", "--trials", "3", "--max-effort", "50",
               "--min-success", "1", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    f = out["effort"]["mean"]
    assert out["passed"] is True and out["failed"] == []
    assert [b["name"] for b in out["budgets"]] == ["max_effort", "min_success"]
    assert out["budgets"][0]["value"] == pytest.approx(f) and out["budgets"][0]["margin"] < 0
    assert out["design"] == {"name": "method-three", "hash": builtin_design("method-three").hash}
    assert out["seeds"] == [0, 2] and len(out["effort"]["per_trial"]) == 3

    limit = round(f * 0.9, 3)
    p = studio(sessions, "check", "--layout", "8,9,10", "--trials", "3", "--max-effort",
               str(limit), "--min-success", "1")
    assert p.returncode == 1, (p.stdout, p.stderr)
    lines = p.stdout.splitlines()
    fail = [ln for ln in lines if ln.startswith("FAIL ")]
    assert len(fail) == 1 and "max_effort" in fail[0]
    assert f"over by {f - limit:.3f}" in fail[0]
    assert any(ln.startswith("PASS min_success") for ln in lines)
    assert "FAILED: 1 of 2" in lines[-1]


def test_baseline_fails_a_clearly_worse_layout_and_passes_the_reverse(sessions, tmp_path):
    xml = tmp_path / "fatigue.xml"
    p = studio(sessions, "check", "--layout", BO, "--baseline", LOW, "--trials", "10",
               "--junit", str(xml), "--json")
    assert p.returncode == 1, p.stderr
    out = json.loads(p.stdout)
    (b,) = out["budgets"]
    assert b["name"] == "baseline" and not b["passed"] and b["value"] < 0.05
    w = b["wilcoxon"]
    assert w["alternative"] == "greater" and w["median_diff"] > 0 and w["rank_biserial"] > 0.5
    assert out["baseline"]["layout"] == [15, 16, 17] and out["junit"] == str(xml)
    assert xml.exists()

    p = studio(sessions, "check", "--layout", LOW, "--baseline", BO, "--trials", "10")
    assert p.returncode == 0, (p.stdout, p.stderr)
    line = next(ln for ln in p.stdout.splitlines() if "baseline" in ln and ln.startswith("PASS"))
    assert "not significantly more tiring" in line and "rank-biserial" in line


def test_junit_xml_parses_and_lists_each_budget(sessions, tmp_path):
    xml = tmp_path / "out.xml"
    p = studio(sessions, "check", "--layout", BO, "--trials", "10", "--max-effort", "100",
               "--max-worst", "0.5", "--min-success", "0.5", "--baseline", LOW, "--alpha",
               "0.01", "--junit", str(xml))
    assert p.returncode == 1, p.stderr
    root = ET.parse(xml).getroot()
    suites = root.findall("testsuite")
    assert len(suites) == 1
    suite = suites[0]
    cases = {c.get("name"): c for c in suite.findall("testcase")}
    assert list(cases) == ["max_effort", "max_worst", "min_success", "baseline"]
    assert suite.get("tests") == "4" and suite.get("failures") == "2"
    assert cases["max_effort"].find("failure") is None
    assert cases["min_success"].find("failure") is None
    worst = cases["max_worst"].find("failure")
    assert worst is not None and "over by" in worst.get("message")
    assert "more tiring" in cases["baseline"].find("failure").get("message")
    props = {q.get("name"): q.get("value") for q in suite.find("properties")}
    assert props["layout"] == BO and props["baseline"] == LOW and props["trials"] == "10"
    assert props["seeds"] == "0-9" and props["design"] == "method-three"
    assert props["alpha"] == "0.01" and props["version.mujoco"]
    assert props["design_hash"] == builtin_design("method-three").hash
    assert "FAIL max_worst" in suite.find("system-out").text


def test_the_design_is_validated_and_named_in_the_output(sessions, tmp_path):
    renamed = tmp_path / "our-panel.toml"
    src = ROOT / "studio" / "design" / "builtin" / "method-three.toml"
    renamed.write_text(src.read_text().replace('name = "method-three"', 'name = "our panel"'))
    p = studio(sessions, "check", "--design", str(renamed), "--layout", "8,9,10", "--trials",
               "3", "--max-effort", "50", "--json")
    assert p.returncode == 0, p.stderr
    design = json.loads(p.stdout)["design"]
    assert design == {"name": "our panel", "hash": builtin_design("method-three").hash}


@pytest.mark.parametrize("args, fragment", [
    (["--layout", "8,9,10"], "no budget given"),
    (["--layout", "8,9,10", "--max-effort", "-1"], "--max-effort -1"),
    (["--layout", "8,9,10", "--max-effort", "lots"], "'lots'"),
    (["--layout", "8,9,10", "--max-worst", "0"], "--max-worst 0"),
    (["--layout", "8,9,10", "--min-success", "1.5"], "--min-success 1.5"),
    (["--layout", "8,9,10", "--baseline", "15,16,17", "--alpha", "0"], "--alpha 0"),
    (["--layout", "8,9,10", "--max-effort", "5", "--alpha", "0.1"], "without --baseline"),
    (["--layout", "8,9,10", "--baseline", "15,16,17", "--trials", "4"], "too few"),
    (["--layout", "8,9,10", "--baseline", "8,9,10"], "the layout itself"),
    (["--layout", "8,9,18", "--max-effort", "5"], "outside the grid"),
    (["--layout", "8,9", "--max-effort", "5"], "has 2 buttons"),
    (["--layout", "8,9,10", "--baseline", "8,8,9"], "used twice"),
    (["--layout", "8,9,10", "--max-effort", "5", "--user", "robot"], "'robot' is not a simulated user; expected planner or rl"),
    (["--layout", "8,9,10", "--max-effort", "5", "--design", "missing.toml"], "does not exist"),
    (["--layout", "1,2,3,4", "--max-effort", "5", "--design", "docs/designs/settings-panel.toml"],
     "pinned to cell 21"),
    (["--layout", "8,9,10", "--max-effort", "5", "--design", "docs/designs/settings-panel.toml"],
     "has 3 buttons; expected 4"),
    (["--layout", "8,9,10", "--max-effort", "5", "--junit", "no/such/folder/x.xml"],
     "does not exist"),
    (["--layout", "8,9,10", "--max-effort", "5", "--junit", "tests"], "is a directory"),
])
def test_bad_input_is_one_line_exit_2_and_simulates_nothing(tmp_path, args, fragment):
    sessions = tmp_path / "sessions"
    sessions.mkdir()
    p = studio(sessions, "check", *args, timeout=120)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and fragment in lines[0], p.stderr
    assert "Traceback" not in p.stderr and p.stdout == ""
    assert not (sessions / "studio.sqlite").exists()     # refused before any evaluation


def test_an_unwritable_junit_path_is_refused_before_any_simulation(tmp_path):
    locked = tmp_path / "fatigue.xml"
    locked.write_text("")
    locked.chmod(0o444)                 # read-only (judged by its mode bits, root included)
    sessions = tmp_path / "sessions"
    sessions.mkdir()
    p = studio(sessions, "check", "--layout", "8,9,10", "--max-effort", "5", "--junit",
               str(locked))
    assert p.returncode == 2 and "read-only" in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1
    assert not (sessions / "studio.sqlite").exists()


# -- the API -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def store(sessions):
    s = Store(sessions / "studio.sqlite")
    yield s
    s.close()


def test_check_layout_returns_frozen_entries_with_value_minus_limit(store):
    r = check_layout(Layout.parse("8,9,10"), Budgets(max_effort=50.0, max_worst=50.0,
                                                     min_success=1.0),
                     trials=3, store=store)
    assert r.passed and [x.name for x in r.results] == ["max_effort", "max_worst", "min_success"]
    mean, worst, success = r.results
    assert mean.value == pytest.approx(r.layout.people[0].evaluation.mean)
    assert worst.value == mean.value                         # one person: worst = mean
    assert success.value == 1.0 and success.margin == 0.0
    for x in r.results:
        assert x.margin == pytest.approx(x.value - x.limit)
    with pytest.raises(FrozenInstanceError):
        mean.value = 0.0


def test_a_population_takes_the_worst_person_and_share_weighted_means(store):
    # Two "people" from real evaluations (different seeds stand in for different bodies).
    a = evaluate_cached("8,9,10", trials=3, seed=0, store=store)
    b = evaluate_cached(BO, trials=3, seed=0, store=store)
    design = builtin_design("method-three")
    person = design.people[0]
    pop = Population((8, 9, 10), (PersonEvaluation(person, 0.75, a),
                                  PersonEvaluation(person, 0.25, b)))
    assert pop.mean == pytest.approx(0.75 * a.mean + 0.25 * b.mean)
    assert pop.worst.evaluation is b
    assert pop.per_trial == pytest.approx([0.75 * x + 0.25 * y
                                           for x, y in zip(a.per_trial, b.per_trial)])
    (worst,) = judge(pop, None, Budgets(max_worst=(a.mean + b.mean) / 2))
    assert not worst.passed and worst.value == pytest.approx(b.mean)


def test_budgets_refuse_a_baseline_test_that_could_never_fail():
    with pytest.raises(BudgetError, match="--trials 5 or more"):
        Budgets().check(with_baseline=True, trials=4)
    assert Budgets().check(with_baseline=True, trials=5).alpha == 0.05


# -- the documented CI job -----------------------------------------------------------------

def _commands(workflow: dict, prefix: str) -> list[list[str]]:
    """The `python -m studio ...` commands in the workflow's run steps, env substituted."""
    import shlex

    env = {k: str(v) for k, v in workflow.get("env", {}).items()}
    out = []
    for job in workflow["jobs"].values():
        for step in job["steps"]:
            script = step.get("run", "").replace("\\\n", " ")
            for line in script.splitlines():
                line = line.strip()
                if line.startswith(prefix):
                    words = [env.get(w[1:], w) if w.startswith("$") else w
                             for w in shlex.split(line)]
                    out.append(words[3:])
    return out


def test_the_documented_ci_job_runs_commands_the_cli_accepts():
    yaml = pytest.importorskip("yaml")
    from studio.cli.main import build_parser

    workflow = yaml.safe_load((ROOT / "docs" / "ci" / "fatigue-check.yml").read_text())
    checks = _commands(workflow, "python -m studio check")
    reports = _commands(workflow, "python -m studio report")
    assert len(checks) == 1 and len(reports) == 1
    args = build_parser().parse_args(checks[0])
    assert args.command == "check" and args.design == "ui/panel.toml"
    assert args.junit == "fatigue.xml" and args.baseline and args.max_effort
    Budgets(args.max_effort, args.max_worst, args.min_success, args.alpha).check(
        with_baseline=True, trials=args.trials)
    args = build_parser().parse_args(reports[0])
    assert args.command == "report" and args.out.endswith(".html") and len(args.layout) == 2
    steps = [s for job in workflow["jobs"].values() for s in job["steps"]]
    publish = next(s for s in steps if "junit-report" in s.get("uses", ""))
    assert publish["with"]["report_paths"] == "fatigue.xml"
