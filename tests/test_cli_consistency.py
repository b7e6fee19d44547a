"""The command line says one thing one way (issue 20 item 4): an HTML report may be named
.html or .htm wherever it is written, check's thresholds refuse nan and inf, and the
method's built-in designs have one spelling, ``--task three|five``, on every command that
scores them (optimize's older ``--buttons 3|5`` still accepted, marked deprecated)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def studio(*args, tmp_path: Path, timeout: int = 600) -> subprocess.CompletedProcess:
    env = {**os.environ, "STUDIO_SESSIONS": str(tmp_path / "sessions")}
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True,
                          text=True, timeout=timeout, cwd=ROOT, env=env)


def test_report_writes_an_htm_file_as_the_python_api_does(tmp_path):
    from studio.outputs import check_output

    out = tmp_path / "report.htm"
    assert check_output(str(out), ".html") == out
    r = studio("report", "--layout", "8,9,10", "--trials", "1", "--costmap-trials", "1",
               "--out", str(out), tmp_path=tmp_path)
    assert r.returncode == 0, r.stderr
    assert out.read_text().lstrip().lower().startswith("<!doctype html")


def test_report_refuses_another_suffix_naming_both_html_suffixes(tmp_path):
    r = studio("report", "--layout", "8,9,10", "--out", str(tmp_path / "r.txt"),
               tmp_path=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1
    assert "does not end in .html or .htm; expected an HTML file name" in r.stderr


@pytest.mark.parametrize("flag, value", [
    ("--max-effort", "nan"), ("--max-worst", "inf"), ("--min-success", "-inf"),
    ("--min-endurance", "nan"), ("--min-strength-left", "inf"), ("--max-time", "-inf"),
    ("--max-neck-excess", "nan")])
def test_check_thresholds_refuse_nan_and_inf_in_one_line(tmp_path, flag, value):
    r = studio("check", "--layout", "8,9,10", f"{flag}={value}", tmp_path=tmp_path,
               timeout=120)
    assert r.returncode == 2, r.stderr
    (line,) = r.stderr.strip().splitlines()
    assert line.startswith("studio check: error: ") and value in line and "Traceback" not in line


@pytest.mark.parametrize("command", ["evaluate", "costmap", "optimize", "compare", "check",
                                     "report", "export"])
def test_every_command_that_scores_a_built_in_design_takes_task(tmp_path, command):
    r = studio(command, "--help", tmp_path=tmp_path, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "--task three|five" in r.stdout
    if command == "optimize":
        assert "deprecated, the same as --task three|five" in " ".join(r.stdout.split())


def test_optimize_task_five_is_the_old_buttons_5_and_not_both(tmp_path):
    runs = [studio("optimize", "--method", "static", *flag, "--json", tmp_path=tmp_path)
            for flag in (("--task", "five"), ("--buttons", "5"))]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    a, b = (json.loads(r.stdout) for r in runs)
    assert a["design"]["name"] == b["design"]["name"] == "method-five"
    assert a["best_layout"] == b["best_layout"]
    r = studio("optimize", "--method", "static", "--task", "five", "--buttons", "5",
               tmp_path=tmp_path)
    assert r.returncode == 2 and "not allowed with" in r.stderr


def test_check_takes_task(tmp_path):
    r = studio("check", "--layout", "8,9,10,11,12", "--task", "five", "--max-effort", "1000",
               "--trials", "1", "--json", tmp_path=tmp_path)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["design"]["name"] == "method-five"
