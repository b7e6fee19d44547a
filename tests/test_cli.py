"""The command line: JSON contracts and one-line errors with exit status 2."""

import json
import os
import subprocess
import sys

import pytest


def studio(*args, timeout=300):
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True, text=True,
                          timeout=timeout)


def test_evaluate_json_presses_all_buttons_and_per_button_sums_to_mean():
    p = studio("evaluate", "--layout", "8,9,10", "--user", "planner", "--trials", "3", "--json")
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)
    assert out["success_rate"] == 1.0 and out["layout"] == [8, 9, 10]
    assert sum(b["mean"] for b in out["per_button"]) == pytest.approx(out["effort"]["mean"])
    assert len(out["effort"]["per_trial"]) == 3
    for key in ("user", "task", "trials", "completion_time_s", "wall_s"):
        assert key in out
    again = json.loads(studio("evaluate", "--layout", "8,9,10", "--trials", "3", "--json").stdout)
    assert again["effort"] == out["effort"]          # same seed, same numbers


def test_costmap_json_covers_the_grid_and_writes_a_png(tmp_path):
    png = tmp_path / "map.png"
    p = studio("costmap", "--user", "planner", "--trials", "1", "--json", "--png", str(png))
    assert p.returncode == 0, p.stderr
    cells = json.loads(p.stdout)["cells"]
    assert [c["cell"] for c in cells] == list(range(18))
    assert all(c["success_rate"] == 1.0 for c in cells)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize("args, fragment", [
    (["evaluate", "--layout", "8,8,10"], "used twice"),
    (["evaluate", "--layout", "8,9,18"], "outside the grid"),
    (["evaluate", "--layout", "8,9"], "expected 3"),
    (["evaluate", "--layout", "8,nine,10"], "'nine'"),
    (["evaluate", "--layout", "8,9,10", "--user", "robot"], "'robot' is not a simulated user; expected planner or rl"),
    (["evaluate", "--layout", "8,9,10", "--task", "seven"], "unknown task 'seven'"),
    (["evaluate", "--layout", "8,9,10", "--trials", "0"], "expected an integer from 1"),
    (["evaluate", "--layout", "8,9,10", "--trials", "many"], "'many'"),
    (["evaluate", "--layout", "8,9,10", "--seed", "x"], "'x'"),
    (["optimize", "--method", "magic"], "magic"),
    (["costmap", "--user", "robot"], "'robot' is not a simulated user; expected planner or rl"),
    (["frobnicate"], "frobnicate"),
])
def test_bad_input_is_one_line_and_exit_2(args, fragment):
    p = studio(*args, timeout=120)
    assert p.returncode == 2, (p.stdout, p.stderr)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, p.stderr
    assert fragment in lines[0]
    assert "Traceback" not in p.stderr
    assert p.stdout == ""


def test_bench_json_reports_ratios_against_raw_stepping():
    """The cheap sections that carry the contract's keys, plus the replay section, whose
    viser server prints a banner: stdout must still hold exactly one JSON object."""
    p = studio("bench", "--repeats", "2", "--only", "physics,planner,replay", "--json",
               timeout=600)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout)                  # raises if anything else is on stdout
    assert p.stdout.count("\n") == 1 and p.stdout.endswith("}\n")
    assert out["sections"] == ["physics", "planner", "replay"]
    assert out["physics_steps_per_s"] > 0
    assert out["planner_overhead_ratio"] == pytest.approx(
        out["planner_trial_s"] / (out["planner_trial_physics_steps"] / out["physics_steps_per_s"]))
    assert "replay_frame_s" in out and "costmap_18_cells_s" not in out
    for i, name in enumerate(out["sections"], 1):                # progress per section
        assert f"bench [{i}/3] {name}" in p.stderr


def _sessions(tmp_path) -> dict:
    return dict(os.environ, STUDIO_SESSIONS=str(tmp_path / "sessions"))


def test_optimize_accepts_every_method_on_one_command_line(tmp_path):
    p = subprocess.run([sys.executable, "-m", "studio", "optimize", "--method", "heuristic",
                        "--buttons", "5", "--budget", "2", "--json"], capture_output=True,
                       text=True, timeout=600, env=_sessions(tmp_path))
    assert p.returncode == 0, p.stderr[-2000:]
    out = json.loads(p.stdout)
    assert out["method"] == "heuristic" and out["evaluations"] == 2 and out["trials"] == 1
    assert len(set(out["best_layout"])) == 5
    for method in ("static", "random", "exhaustive", "bo", "rl", "heuristic"):
        assert method in studio("optimize", "--help").stdout


def test_runs_served_from_the_store_say_so_in_text_and_json(tmp_path):
    env = _sessions(tmp_path)

    def run(*args):
        p = subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                           text=True, timeout=300, env=env)
        assert p.returncode == 0, p.stderr[-2000:]
        return p.stdout

    opt = ["optimize", "--method", "random", "--budget", "3"]
    assert "3 simulated, 0 read from the store" in run(*opt)
    assert "0 simulated, 3 read from the store" in run(*opt)
    assert json.loads(run(*opt, "--json"))["store_hits"] == 3
    cmp_ = ["compare", "--layout", "8,9,10", "--layout", "0,5,12", "--trials", "2"]
    assert "4 trials: 0 read from the store, 4 simulated" in run(*cmp_)
    assert "4 trials: 4 read from the store, 0 simulated" in run(*cmp_)
    assert json.loads(run(*cmp_, "--json"))["store_hits"] == 4


def test_effort_is_labelled_by_its_model(tmp_path):
    env = _sessions(tmp_path)
    for args in (["evaluate", "--layout", "8,9,10", "--trials", "1"],
                 ["compare", "--layout", "8,9,10", "--layout", "0,5,12", "--trials", "1"]):
        ce = subprocess.run([sys.executable, "-m", "studio", *args, "--effort", "ce"],
                            capture_output=True, text=True, timeout=300, env=env)
        assert ce.returncode == 0, ce.stderr
        assert "Consumed Endurance" in ce.stdout and "C_eff" not in ce.stdout
        cc = subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                            text=True, timeout=300, env=env)
        assert "3CC-r: sum of C_eff" in cc.stdout and "Consumed" not in cc.stdout


def test_rl_reports_the_trained_policys_own_layout_beside_the_best_scored(tmp_path):
    env = _sessions(tmp_path)
    args = [sys.executable, "-m", "studio", "optimize", "--method", "rl", "--budget", "6"]
    p = subprocess.run([*args, "--json"], capture_output=True, text=True, timeout=600, env=env)
    assert p.returncode == 0, p.stderr[-2000:]
    out = json.loads(p.stdout)
    policy = out["policy_layout"]
    assert len(policy) == 3 and all(0 <= c < 18 for c in policy)
    assert out["runs"][-1]["policy_layout"] == policy          # the last run's final policy
    if len(set(policy)) == 3:
        from studio.evaluate.evaluation import evaluate
        assert out["policy_valid"] and out["policy_effort"] == pytest.approx(
            evaluate(tuple(policy), "three", trials=1, seed=0).mean, rel=1e-12)
    else:
        assert not out["policy_valid"] and out["policy_effort"] is None
    text = subprocess.run(args, capture_output=True, text=True, timeout=600, env=env).stdout
    assert f"best layout scored {','.join(map(str, out['best_layout']))}" in text
    assert f"trained policy's layout (its greedy action) {','.join(map(str, policy))}" in text


def test_plot_module_draws_saved_results_and_refuses_bad_files(tmp_path):
    runs = [{"method": "random", "best_layout": [1, 2, 3], "best_effort": 2.0, "evaluations": 3,
             "wall_s": 1.0, "history": [2.2, 2.0, 2.0]},
            {"method": "static", "best_layout": [8, 9, 10], "best_effort": 2.1, "evaluations": 1,
             "wall_s": 0.1, "history": [2.1]}]
    files = []
    for i, r in enumerate(runs):
        files.append(tmp_path / f"r{i}.json")
        files[-1].write_text(json.dumps(r))
    png = tmp_path / "curves.png"
    plot = [sys.executable, "-m", "studio.cli.optimizer_plot"]
    p = subprocess.run([*plot, *map(str, files), "--png", str(png)], capture_output=True,
                       text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (tmp_path / "bad.json").write_text("{not json")
    for bad in ([str(tmp_path / "missing.json")], [str(tmp_path / "bad.json")],
                [str(files[0]), "--png", str(tmp_path / "no" / "x.png")]):
        p = subprocess.run([*plot, *bad], capture_output=True, text=True, timeout=120)
        assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1, p.stderr
        assert "Traceback" not in p.stderr


@pytest.mark.parametrize("command", ["serve", "evaluate", "optimize", "compare", "costmap",
                                     "export",
                                     "train-motion", "bench", "design check", "design new",
                                     "check", "report"])
def test_every_command_explains_itself(command):
    """``--help`` of every command prints its usage and exits 0 (a '%' in a help text once
    made train-motion's help a traceback)."""
    r = studio(*command.split(), "--help")
    assert r.returncode == 0, r.stderr[-500:]
    assert r.stdout.startswith("usage: studio " + command) and "Traceback" not in r.stderr


def test_bench_refuses_a_bad_design_before_it_measures(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[canvas]\nrows = 0\n")
    r = studio("bench", "--only", "design-4x8", "--design", str(bad))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "rows" in r.stderr and "bench [" not in r.stderr


def test_version_names_the_physics_it_needs():
    from studio.sim.scene import physics_versions

    r = subprocess.run([sys.executable, "-m", "studio", "--version"], capture_output=True,
                       text=True, timeout=120)
    v = physics_versions()
    assert r.returncode == 0 and f"mujoco {v['mujoco']}" in r.stdout
    assert f"myo-sim {v['myo-sim']}" in r.stdout
