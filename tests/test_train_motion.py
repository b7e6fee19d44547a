"""A tiny training run through the command line, its outputs, and --resume."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys

import pytest

from studio.sim.scene import get_scene
from studio.users.rl_user import load_rl_user


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "studio", *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"}, timeout=600)


def test_tiny_training_run_writes_policy_card_curve_and_resumes(tmp_path):
    out = tmp_path / "m"
    r = _cli("train-motion", "--steps", "120", "--bc-steps", "240", "--seed", "3",
             "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)                       # --json: one JSON object on stdout
    assert summary["training_steps"] == {"bc": 240, "ppo": 120, "total": 360,
                                         "shipped_at": summary["training_steps"]["shipped_at"]}
    for name in ("motion_policy.zip", "motion_policy.json", "learning_curve.csv",
                 "learning_curve.png", "checkpoints/motion_ppo_last.zip"):
        assert (out / name).is_file(), name
    card = json.loads((out / "motion_policy.json").read_text())
    assert card["scene_hash"] == get_scene().hash and card["seed"] == 3
    assert len(card["per_cell_success"]) == 18 + 32 + 18       # the three evaluation designs
    assert set(card["per_design_success"]) == {"method canvas", "4 x 8 panel",
                                               "unseen canvas, 0.45 m away and 0.20 m below the eyes"}
    rows = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert [r["phase"] for r in rows] == ["bc", "ppo"]
    assert [int(r["steps"]) for r in rows] == [240, 360]
    assert all(float(r["wall_s"]) > 0 for r in rows)
    assert "behaviour cloning" in r.stderr and "PPO" in r.stderr   # progress on stderr

    # The policy written there is a working RL user for this scene.
    user = load_rl_user(get_scene(), models_dir=out)
    assert user.card["policy_sha"] == user.cache_id

    r2 = _cli("train-motion", "--resume", "--steps", "240", "--out", str(out))
    assert r2.returncode == 0, r2.stderr
    assert "resuming" in r2.stderr
    assert "cost-map success" in r2.stdout and "{" not in r2.stdout   # text without --json
    card2 = json.loads((out / "motion_policy.json").read_text())
    assert card2["training_steps"]["ppo"] == 240 and card2["seed"] == 3
    rows2 = list(csv.DictReader((out / "learning_curve.csv").open()))
    assert rows2[:2] == rows and rows2[-1]["phase"] == "ppo" and int(rows2[-1]["steps"]) == 480


def test_resume_without_a_checkpoint_is_one_line(tmp_path):
    r = _cli("train-motion", "--resume", "--out", str(tmp_path))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "train-motion" in lines[0] and "resume" in lines[0]


def test_negative_bc_steps_is_one_line(tmp_path):
    r = _cli("train-motion", "--bc-steps", "-5", "--out", str(tmp_path))
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1


def test_closing_success_is_the_learning_curves_number_at_the_shipped_step(tmp_path):
    """One definition, one number: the card (and the closing line) report the shipped
    policy's cost-map success exactly as the learning curve has it at that step. A short
    behaviour-cloning warm start gives a policy that presses some cells, not all."""
    out = tmp_path / "m"
    r = _cli("train-motion", "--steps", "120", "--bc-steps", "4000", "--out", str(out),
             "--json")
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    card = json.loads((out / "motion_policy.json").read_text())
    step = card["training_steps"]["shipped_at"]
    rows = [row for row in csv.DictReader((out / "learning_curve.csv").open())
            if int(row["steps"]) == step and row["eval_success"]]
    assert rows, f"no cost-map point on the curve at the shipped step {step}"
    assert 0.0 < card["mean_success"] < 1.0                     # a policy in between
    assert card["mean_success"] == pytest.approx(float(rows[-1]["eval_success"]), abs=5e-5)
    assert summary["mean_success"] == card["mean_success"]
    assert card["success_definition"] in card["competence_definition"]
    text = _cli("train-motion", "--resume", "--out", str(out))     # nothing left to train
    assert text.returncode == 0, text.stderr
    assert f"cost-map success {card['mean_success']:.2f}" in text.stdout
