"""``scripts/figures.py check`` fails when a section was measured on other simulation code.

Each test works on a copy of the documents, the saved figures, the scripts and the
simulation code in a temporary folder (no git there), never on the repository."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))
import figure_sections  # noqa: E402,F401  (registers the sections)
import figures  # noqa: E402


@pytest.fixture
def copy(tmp_path):
    """README, docs/, scripts/ and the simulation code, every saved section stamped with the
    copy's simulation code as a fresh run would stamp it."""
    root = tmp_path / "repo"
    root.mkdir()
    shutil.copy(ROOT / "README.md", root / "README.md")
    shutil.copytree(ROOT / "docs", root / "docs")
    shutil.copytree(ROOT / "scripts", root / "scripts",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for spec in figures.SIM_CODE:
        src = ROOT / spec
        (root / spec).parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, root / spec, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(src, root / spec)
    code = figures.sim_code(root)
    for path in (root / "docs" / "figures").glob("*.json"):
        saved = json.loads(path.read_text())
        saved["meta"]["sim_code"] = code
        path.write_text(json.dumps(saved))
    return root


def check(root: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(root / "scripts" / "figures.py"), "check"],
                          cwd=root, capture_output=True, text=True, timeout=120)


def test_a_changed_simulation_file_makes_check_fail_naming_each_section(copy):
    r = check(copy)
    assert r.returncode == 0, r.stderr
    fatigue = copy / "studio" / "sim" / "fatigue.py"
    fatigue.write_text(fatigue.read_text() + "\nEXTRA_RATE = 0.5\n")
    r = check(copy)
    assert r.returncode == 1
    lines = r.stderr.splitlines()
    assert len(lines) == len(list((copy / "docs" / "figures").glob("*.json")))
    line = next(x for x in lines if x.startswith("evaluate_default: "))
    assert "studio/sim/fatigue.py" in line
    assert line.endswith("rerun `python scripts/figures.py run evaluate_default`")


def test_comments_docstrings_and_code_outside_the_simulation_do_not_count(copy):
    before = figures.sim_code(copy)["hash"]
    sim = copy / "studio" / "sim" / "fatigue.py"
    text = sim.read_text()
    doc = text.index('"""', text.index('"""') + 3)      # the module docstring's end
    sim.write_text("# a comment\n" + text[:doc] + " More words." + text[doc:])
    (copy / "studio" / "cli.py").write_text("X = 1\n")   # not simulation code
    (copy / "studio" / "users" / "train_motion.py").write_text("X = 1\n")   # training only
    assert figures.sim_code(copy)["hash"] == before
    assert figures.stale_sections(copy) == []
    sim.write_text(text.replace("0.0146", "0.0147"))
    assert figures.sim_code(copy)["hash"] != before


def test_a_section_saved_without_a_hash_names_why_it_cannot_be_checked(copy):
    path = copy / "docs" / "figures" / "export.json"
    saved = json.loads(path.read_text())
    del saved["meta"]["sim_code"]
    saved["meta"]["commit"] = "3facab4"
    path.write_text(json.dumps(saved))
    assert figures.stale_sections(copy) == [
        "export: records no simulation-code hash and its commit 3facab4 is not in this "
        "clone's history; rerun `python scripts/figures.py run export`"]
    saved["meta"]["commit"] = "3facab4+dirty"
    path.write_text(json.dumps(saved))
    (line,) = figures.stale_sections(copy)
    assert line.startswith("export: measured on uncommitted changes to commit 3facab4")


def test_the_hash_read_from_git_is_the_hash_on_disk():
    """The old sections are checked through git: HEAD's files read from git hash as the
    checkout's do (where the checkout's simulation code is committed)."""
    dirty = subprocess.run(["git", "status", "--porcelain", "--", *figures.SIM_CODE], cwd=ROOT,
                           capture_output=True, text=True)
    if dirty.returncode != 0 or dirty.stdout.strip():
        pytest.skip("no git history here, or uncommitted simulation code")
    assert figures.sim_code_at("HEAD") == figures.sim_code()


def test_run_records_the_simulation_code_it_measured(tmp_path, monkeypatch):
    monkeypatch.setattr(figures, "DATA", tmp_path)
    monkeypatch.setitem(figures.SECTIONS, "demo", figures.Section(
        "demo", "a section that runs nothing", lambda r: {"value": 1}, lambda d: {}))
    figures.run_sections(["demo"])
    meta = json.loads((tmp_path / "demo.json").read_text())["meta"]
    assert meta["sim_code"] == figures.sim_code()
    assert set(meta["sim_code"]["files"]) >= {"studio/sim/fatigue.py", "studio/users/planner.py",
                                              "studio/evaluate/trial.py",
                                              "models/motion_policy.zip"}
    assert "studio/users/train_motion.py" not in meta["sim_code"]["files"]


def test_a_hash_made_by_another_python_is_not_taken_for_a_change(copy):
    path = copy / "docs" / "figures" / "export.json"
    saved = json.loads(path.read_text())
    saved["meta"]["sim_code"]["python"] = "2.7"
    saved["meta"]["sim_code"]["hash"] = "0" * 16
    path.write_text(json.dumps(saved))
    (line,) = figures.stale_sections(copy)      # no git in the copy: says why it cannot tell
    assert line.startswith("export: its simulation code was hashed with Python 2.7, this is "
                           "Python 3.")
    assert line.endswith("rerun `python scripts/figures.py run export`")
