"""The command line says one thing one way (issue 20 item 4): an HTML report may be named
.html or .htm wherever it is written, check's thresholds refuse nan and inf, and the
method's built-in designs have one spelling, ``--task three|five``, on every command that
scores them (optimize's older ``--buttons 3|5`` still accepted, marked deprecated)."""

from __future__ import annotations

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
    from studio.report import check_out_path

    out = tmp_path / "report.htm"
    assert check_out_path(str(out)) == out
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
