"""Bad input to every option of every command: exit status 2, one line, never a traceback.

The sweep runs in this process through ``studio.cli.main.main`` (every case fails before any
work, so it stays fast); a few cases run through a real ``python -m studio`` as well.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from studio.cli.main import main

NUMBERS_BAD = ["-1", "0", str(10**12), "1e308", "inf", "nan", "many"]
SEEDS_BAD = ["-1", str(2**32), str(10**12), "1e308", "inf", "nan", "x"]


def _cases() -> list[tuple[list[str], str]]:
    """(argv, text the one line must contain)."""
    cases: list[tuple[list[str], str]] = []

    def each(prefix: list[str], option: str, values: list) -> None:
        """values: the bad value, or (value, the part of it the line names)."""
        for v in values:
            v, needle = v if isinstance(v, tuple) else (v, v)
            cases.append(([*prefix, f"{option}={v}"], needle))

    ev = ["evaluate", "--layout=8,9,10"]
    each(["evaluate"], "--layout", ["8,8,10", ("8,9,18", "cell 18"), "8,9", "8,nine,10",
                                    ("-1,9,10", "cell -1"),
                                    "1e3,2,3", "8,9,10,11"])
    each(ev, "--user", ["robot"])
    each(ev, "--task", ["seven"])
    each(ev, "--trials", NUMBERS_BAD + ["10001"])
    each(ev, "--seed", SEEDS_BAD)
    each(ev, "--effort", ["cee", "3CC"])

    op = ["optimize", "--method=random"]
    each(["optimize"], "--method", ["magic", "Random"])
    each(op, "--buttons", ["-1", "0", "4", str(10**12), "nan", "x"])
    each(op, "--user", ["robot"])
    each(op, "--budget", NUMBERS_BAD + [str(10**7 + 1)])
    each(op, "--trials", NUMBERS_BAD + ["10001"])
    each(op, "--seed", SEEDS_BAD)
    cases.append((["optimize", "--method=exhaustive", "--buttons=5"], "1,028,160"))

    cp = ["compare", "--layout=8,9,10", "--layout=0,5,12"]
    cases.append((["compare", "--layout=8,9,10"], "expected 2 or more"))
    cases.append((["compare", "--layout=8,9,10", "--layout=8,9,10"], "twice"))
    each(["compare", "--layout=8,9,10"], "--layout", ["8,8,10", "0,5"])
    each(cp, "--user", ["robot"])
    each(cp, "--task", ["seven"])
    each(cp, "--trials", NUMBERS_BAD)
    each(cp, "--seed", SEEDS_BAD)
    each(cp, "--effort", ["cee"])

    cm = ["costmap"]
    each(cm, "--user", ["robot"])
    each(cm, "--trials", NUMBERS_BAD)
    each(cm, "--seed", SEEDS_BAD)

    tm = ["train-motion"]
    each(tm, "--steps", NUMBERS_BAD)
    each(tm, "--seed", SEEDS_BAD)
    each(tm, "--bc-steps", ["-1", str(10**12), "1e308", "inf", "nan", "x"])
    each(tm, "--episode-s", ["-1", "0", "601", "1e308", "inf", "nan", "x"])

    each(["bench"], "--repeats", NUMBERS_BAD)
    each(["bench"], "--only", ["nothing", ("physics,nothing", "'nothing'")])

    each(["serve"], "--port", ["-1", "65536", str(10**12), "inf", "nan", "x"])
    cases.append((["frobnicate"], "frobnicate"))
    return cases


def _path_cases(tmp) -> list[tuple[list[str], str]]:
    """Unwritable outputs: a missing folder, a directory, a read-only file, a wrong suffix."""
    (tmp / "d.png").mkdir()
    ro = tmp / "ro.png"
    ro.write_bytes(b"kept")
    ro.chmod(0o444)
    (tmp / "file").write_text("a file")
    pngs = [str(tmp / "missing" / "x.png"), str(tmp / "d.png"), str(ro), str(tmp / "x.txt")]
    dirs = [str(tmp / "file"), str(tmp / "file" / "sub")]
    cases = []
    for prefix in (["costmap"], ["compare", "--layout=8,9,10", "--layout=0,5,12"]):
        cases += [([*prefix, f"--png={p}"], p) for p in pngs]
    cases += [(["train-motion", f"--out={d}"], d) for d in dirs]
    cases += [(["serve", f"--sessions={d}"], d) for d in dirs]
    return cases


def _check(code: int, out: str, err: str, needle: str) -> None:
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2, (code, out, err)
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert needle in lines[0], lines[0]
    assert lines[0].startswith("studio"), lines[0]
    assert out == ""


def test_every_option_of_every_command_refuses_bad_values(tmp_path, capsys, monkeypatch):
    monkeypatch.setenv("STUDIO_SESSIONS", str(tmp_path / "sessions"))
    cases = _cases() + _path_cases(tmp_path)
    assert len(cases) >= 150
    failed = []
    for argv, needle in cases:
        code = main(argv)
        out, err = capsys.readouterr()
        try:
            _check(code, out, err, needle)
        except AssertionError as exc:
            failed.append(f"{' '.join(argv)}: {exc}")
    assert not failed, "\n".join(failed)
    assert (tmp_path / "ro.png").read_bytes() == b"kept"      # nothing saved was touched
    assert not (tmp_path / "sessions").exists()                # no command got to work


@pytest.mark.parametrize("argv, needle", [
    (["evaluate", "--layout", "8,9,10", "--seed", "-1"], "-1"),
    (["costmap", "--png", "/missing/dir/x.png"], "/missing/dir"),
    (["optimize", "--method", "exhaustive", "--buttons", "5"], "heuristic"),
    (["serve", "--host", "0.0.0.0", "--no-browser"], "0.0.0.0"),
    (["train-motion", "--episode-s", "nan"], "nan"),
])
def test_bad_input_through_a_real_process(argv, needle, tmp_path):
    env = dict(os.environ, STUDIO_SESSIONS=str(tmp_path / "sessions"))
    p = subprocess.run([sys.executable, "-m", "studio", *argv], capture_output=True, text=True,
                       env=env, timeout=120)
    _check(p.returncode, p.stdout, p.stderr, needle)
