"""The SQLite store: crash safety, refusing foreign files, designs, saved layouts, jobs, the
trial cache, and opening the stores of earlier schema versions."""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import sys
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from studio.design.design import builtin_design, load_design
from studio.design.geometry import Layout, LayoutError
from studio.design.task import get_task
from studio.evaluate.cached import evaluate_cached, trial_keys
from studio.evaluate.evaluation import evaluate, get_user
from studio.sim.scene import get_scene
from studio.store import Store, StoreError, TrialKey, sanitize_name

PANEL = Path(__file__).resolve().parents[1] / "docs" / "designs" / "settings-panel.toml"
BATCH = 25
PAYLOAD = 400   # floats per row: makes each transaction take a while, so the kill lands mid-write

WRITER = textwrap.dedent(f"""
    import sys
    from studio.store import Store, TrialKey
    store = Store(sys.argv[1])
    i = 0
    while True:
        items = {{}}
        for j in range({BATCH}):
            seed = i * {BATCH} + j
            key = TrialKey("fp", "writer", "three", (8, 9, 10), seed)
            items[key] = {{"batch": i, "seed": seed, "payload": [seed + k / 7 for k in range({PAYLOAD})]}}
        store.put_trials(items)
        i += 1
""")


def test_store_survives_a_process_killed_mid_write(tmp_path):
    path = tmp_path / "studio.sqlite"
    script = tmp_path / "writer.py"
    script.write_text(WRITER)
    reader = Store(path)
    proc = subprocess.Popen([sys.executable, str(script), str(path)], stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while reader.count_trials() < 4 * BATCH:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "writer made no progress"
            time.sleep(0.02)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    reader.close()

    store = Store(path)   # opens (and recovers) the file the killed writer left
    n = store.count_trials()
    assert n >= 4 * BATCH and n % BATCH == 0
    keys = [TrialKey("fp", "writer", "three", (8, 9, 10), s) for s in range(n + BATCH)]
    got = store.get_trials(keys)
    assert len(got) == n
    assert sorted(k.seed for k in got) == list(range(n))   # whole batches, in order
    for key, value in got.items():
        assert value == {"batch": key.seed // BATCH, "seed": key.seed,
                         "payload": [key.seed + k / 7 for k in range(PAYLOAD)]}
    con = sqlite3.connect(path)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    con.close()


def test_a_corrupt_file_is_refused_and_left_alone(tmp_path):
    path = tmp_path / "studio.sqlite"
    data = np.random.default_rng(1).bytes(8192)
    path.write_bytes(data)
    with pytest.raises(StoreError, match="not an SQLite database") as e:
        Store(path)
    assert str(path) in str(e.value) and "move it away" in str(e.value)
    assert path.read_bytes() == data
    assert sorted(p.name for p in tmp_path.iterdir()) == ["studio.sqlite"]


def test_a_foreign_sqlite_file_is_refused_and_left_alone(tmp_path):
    path = tmp_path / "studio.sqlite"
    con = sqlite3.connect(path)
    con.execute("CREATE TABLE photos (id INTEGER PRIMARY KEY, caption TEXT)")
    con.executemany("INSERT INTO photos (caption) VALUES (?)", [("cat",), ("dog",)])
    con.commit()
    con.close()
    before = path.read_bytes()
    with pytest.raises(StoreError, match="another program") as e:
        Store(path)
    assert str(path) in str(e.value)
    assert path.read_bytes() == before
    con = sqlite3.connect(path)
    assert con.execute("SELECT caption FROM photos ORDER BY id").fetchall() == [("cat",), ("dog",)]
    con.close()


def test_a_store_of_another_schema_version_is_refused(tmp_path):
    path = tmp_path / "studio.sqlite"
    Store(path).close()
    con = sqlite3.connect(path)
    con.execute("UPDATE studio_meta SET value='99' WHERE key='schema_version'")
    con.commit()
    con.close()
    before = path.read_bytes()
    with pytest.raises(StoreError, match="schema version '99'"):
        Store(path)
    assert path.read_bytes() == before


def test_store_creates_its_folder_and_reopens(tmp_path):
    path = tmp_path / "deep" / "er" / "studio.sqlite"
    with Store(path) as s:
        s.save_layout("kept", (1, 2, 3))
    assert Store(path).get_layout("kept").layout == (1, 2, 3)


def test_saved_layouts_save_get_rename_delete(tmp_path):
    s = Store(tmp_path / "s.sqlite")
    d = s.save_layout("My layout 1", Layout((8, 9, 10)), notes="baseline")
    three = builtin_design("method-three")
    assert (d.name, d.layout, d.task, d.notes, d.design) == ("My layout 1", (8, 9, 10), "three",
                                                             "baseline", three.hash)
    assert s.get_layout("My layout 1") == d
    d2 = s.save_layout("My layout 1", "2,3,4")           # update keeps created
    assert d2.layout == (2, 3, 4) and d2.created == d.created and d2.updated >= d.updated
    s.save_layout("five_a.v2", (0, 1, 2, 3, 4), builtin_design("method-five"))
    assert sorted(x.name for x in s.list_layouts()) == ["My layout 1", "five_a.v2"]
    assert [x.name for x in s.list_layouts(three.hash)] == ["My layout 1"]

    r = s.rename_layout("My layout 1", "renamed")
    assert r.layout == (2, 3, 4) and r.created == d.created
    with pytest.raises(StoreError, match="no saved layout named 'My layout 1'"):
        s.get_layout("My layout 1")
    with pytest.raises(StoreError, match="already exists"):
        s.rename_layout("renamed", "five_a.v2")
    with pytest.raises(StoreError, match="no saved layout named 'ghost'"):
        s.rename_layout("ghost", "new")

    s.delete_layout("renamed")
    assert [x.name for x in s.list_layouts()] == ["five_a.v2"]
    with pytest.raises(StoreError, match="no saved layout named 'renamed'"):
        s.delete_layout("renamed")
    assert Store(tmp_path / "s.sqlite").get_layout("five_a.v2").task == "five"


def test_saved_layouts_validate_their_layout(tmp_path):
    s = Store(tmp_path / "s.sqlite")
    with pytest.raises(LayoutError, match="cell 18"):
        s.save_layout("x", (1, 2, 18))
    with pytest.raises(LayoutError, match="expected 3"):
        s.save_layout("x", (1, 2, 3, 4))
    assert s.list_layouts() == []


def test_a_saved_layout_keeps_its_design_and_its_constraints(tmp_path):
    panel = load_design(PANEL)
    s = Store(tmp_path / "s.sqlite")
    with pytest.raises(LayoutError, match=r"cell 0 is forbidden \(constraints.forbidden\)"):
        s.save_layout("bad", (21, 0, 1, 2), panel)
    with pytest.raises(LayoutError, match=r"pinned to cell 21 \(constraints.pinned\)"):
        s.save_layout("bad", (20, 1, 2, 3), panel)
    assert s.list_layouts() == [] and s.list_designs() == []      # nothing half-written
    saved = s.save_layout("panel a", (21, 1, 2, 3), panel, "first")
    assert saved.design == panel.hash and saved.task == "settings panel"
    kept = Store(tmp_path / "s.sqlite").get_design(saved.design)
    assert kept.name == "settings panel" and kept.design() == panel
    assert kept.design().to_dict() == panel.to_dict()
    # The same design under a new name is the same row (the hash leaves the name out).
    renamed = replace(panel, name="renamed panel")
    s.save_layout("panel b", (21, 2, 3, 4), renamed)
    assert [(d.hash, d.name) for d in s.list_designs()] == [(panel.hash, "renamed panel")]
    assert s.get_design(panel.hash).design() == renamed
    # A deleted layout comes back with its design.
    s.delete_layout("panel a")
    assert s.restore_layout(saved) == saved


@pytest.mark.parametrize("bad", ["../x", "a/b", "a\\b", "", "   ", "x" * 200, ".hidden", "tab\there",
                                 "semi;colon", 5])
def test_bad_design_names_are_refused(tmp_path, bad):
    with pytest.raises(StoreError, match="design name"):
        sanitize_name(bad)
    with pytest.raises(StoreError, match="design name"):
        Store(tmp_path / "s.sqlite").save_layout(bad, (8, 9, 10))


def test_good_design_names_pass():
    assert sanitize_name("  Layout-2_b.final ") == "Layout-2_b.final"
    assert sanitize_name("x" * 64) == "x" * 64


def test_jobs_create_update_list_interrupt(tmp_path):
    s = Store(tmp_path / "s.sqlite")
    a = s.create_job("optimize", {"method": "bo", "budget": 20})
    b = s.create_job("compare", {"layouts": [[8, 9, 10], [0, 1, 2]]})
    c = s.create_job("optimize", {"method": "random"})
    job = s.get_job(a)
    assert (job.kind, job.config, job.status, job.progress) == ("optimize", {"method": "bo", "budget": 20},
                                                                 "queued", 0.0)
    assert job.best_layout is None and job.result is None and job.error is None

    s.update_job(a, status="running", progress=0.5, best_effort=1.25, best_layout=(2, 3, 4))
    s.update_job(b, status="done", progress=1.0, result={"best": [8, 9, 10]})
    s.update_job(c, status="running")
    job = s.get_job(a)
    assert (job.status, job.progress, job.best_effort, job.best_layout) == ("running", 0.5, 1.25, (2, 3, 4))
    assert s.get_job(b).result == {"best": [8, 9, 10]}
    assert [j.id for j in s.list_jobs()] == [c, b, a]

    other = Store(tmp_path / "s.sqlite")          # e.g. the server restarting
    assert other.mark_interrupted() == 2
    assert {j.id: j.status for j in s.list_jobs()} == {a: "interrupted", b: "done", c: "interrupted"}
    assert other.mark_interrupted() == 0

    with pytest.raises(StoreError, match="status 'paused'"):
        s.update_job(a, status="paused")
    with pytest.raises(StoreError, match="progress 1.5"):
        s.update_job(a, progress=1.5)
    with pytest.raises(StoreError, match="no job with id 999"):
        s.update_job(999, status="done")
    with pytest.raises(StoreError, match="no job with id 999"):
        s.get_job(999)


# -- the evaluation cache --------------------------------------------------------------

LAYOUT = Layout((8, 9, 10))


def test_cached_evaluation_equals_evaluate_and_is_reused(tmp_path):
    path = tmp_path / "s.sqlite"
    first = evaluate_cached(LAYOUT, trials=2, seed=3, store=Store(path))
    plain = evaluate(LAYOUT, trials=2, seed=3)
    assert replace(first, wall_s=0) == replace(plain, wall_s=0)

    store = Store(path)                                   # a second connection to the same file
    scene, user = get_scene(), get_user("planner")
    keys = trial_keys(LAYOUT, get_task("three"), user, scene, [3, 4])
    held = store.get_trials(keys)
    assert store.count_trials() == 2 and set(held) == set(keys)
    assert [sum(held[k]["efforts"]) for k in keys] == pytest.approx(list(plain.per_trial), abs=0)
    again = evaluate_cached(LAYOUT, trials=2, seed=3, store=store)
    assert replace(again, wall_s=0) == replace(plain, wall_s=0)

    # The numbers come from the store: a doctored row shows up in the result.
    doctored = dict(held[keys[0]], efforts=[1.0, 2.0, 3.0])
    store.put_trials({keys[0]: doctored})
    assert evaluate_cached(LAYOUT, trials=2, seed=3, store=Store(path)).per_trial[0] == 6.0


def test_changed_seed_misses_the_cache_and_both_effort_models_share_the_trials(tmp_path):
    store = Store(tmp_path / "s.sqlite")
    evaluate_cached(LAYOUT, trials=2, seed=0, store=store)
    assert store.count_trials() == 2
    shifted = evaluate_cached(LAYOUT, trials=2, seed=1, store=store)   # seed 1 cached, seed 2 new
    assert store.count_trials() == 3
    assert replace(shifted, wall_s=0) == replace(evaluate(LAYOUT, trials=2, seed=1), wall_s=0)
    ce = evaluate_cached(LAYOUT, trials=2, seed=0, effort_model="ce", store=store)
    assert store.count_trials() == 3            # a stored trial holds both effort models
    assert replace(ce, wall_s=0) == replace(evaluate(LAYOUT, trials=2, seed=0, effort_model="ce"),
                                            wall_s=0)


def test_a_trial_key_is_its_fingerprint_layout_and_seed():
    scene, user = get_scene(), get_user("planner")
    base = trial_keys(LAYOUT, get_task("three"), user, scene, [0])[0]
    variants = [replace(base, fingerprint="other"), replace(base, layout=(9, 8, 10)),
                replace(base, seed=1)]
    assert len({base.digest()} | {v.digest() for v in variants}) == len(variants) + 1
    assert base.digest() == trial_keys(LAYOUT, get_task("three"), user, scene, [0])[0].digest()
    five = trial_keys(Layout((8, 9, 10, 0, 1)), get_task("five"), user, scene, [0])[0]
    assert five.fingerprint != base.fingerprint          # the task is in the fingerprint


# -- a cache that cannot go stale: a change that moves the numbers misses the store ------

# A touching band that no tip can enter: every press fails after 1 s.
IMPOSSIBLE = replace(get_task("three"), press_depth=-0.5, press_behind=0.0, timeout_s=1.0)


def _patch_everywhere(monkeypatch, name: str, value) -> None:
    """Set ``name`` in every loaded studio module that binds it (as an edit of its source would)."""
    for mod_name, mod in list(sys.modules.items()):
        if mod_name.startswith("studio") and hasattr(mod, name):
            monkeypatch.setattr(mod, name, value)


def _change_penalty(monkeypatch):
    _patch_everywhere(monkeypatch, "FAIL_PENALTY", 250.0)


def _change_3ccr(monkeypatch):
    from studio.sim import fatigue
    monkeypatch.setattr(fatigue, "DEFAULT_PARAMS", replace(fatigue.DEFAULT_PARAMS, F=0.05, LD=5.0))


def _change_planner(monkeypatch):
    user = get_user("planner")
    monkeypatch.setattr(user, "config", replace(user.config, kp=150.0, noise=0.08))


def _change_rl_rule(monkeypatch):
    monkeypatch.setattr(get_user("rl"), "deterministic", False)     # sample, as in training


def _change_rl_noise(monkeypatch):
    monkeypatch.setattr(get_user("rl"), "noise", 0.0)


@pytest.mark.parametrize("change,user,task", [
    (_change_penalty, "planner", IMPOSSIBLE),
    (_change_3ccr, "planner", get_task("three")),
    (_change_planner, "planner", get_task("three")),
    (_change_rl_rule, "rl", get_task("three")),
    (_change_rl_noise, "rl", get_task("three")),
], ids=["failure penalty", "3CC-r rates", "planner gains", "RL deterministic flag",
        "RL motor noise"])
def test_a_change_that_moves_the_numbers_is_not_served_from_the_store(
        change, user, task, tmp_path, monkeypatch):
    store = Store(tmp_path / "s.sqlite")
    stored = evaluate_cached(LAYOUT, task, user=user, trials=1, seed=0, store=store)
    change(monkeypatch)
    fresh = evaluate(LAYOUT, task, user=user, trials=1, seed=0)
    assert fresh.per_trial != stored.per_trial                  # the change moves the numbers
    again = evaluate_cached(LAYOUT, task, user=user, trials=1, seed=0, store=store)
    assert again.per_trial == fresh.per_trial                   # ... so the store is not used
    assert store.count_trials() == 2


# -- stores of earlier versions ----------------------------------------------------------

V1_SCHEMA = """
CREATE TABLE studio_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE trials (
    digest TEXT PRIMARY KEY, scene_hash TEXT NOT NULL, user TEXT NOT NULL,
    user_hash TEXT NOT NULL, task TEXT NOT NULL, layout TEXT NOT NULL, seed INTEGER NOT NULL,
    effort_model TEXT NOT NULL, value TEXT NOT NULL, created REAL NOT NULL);
CREATE TABLE designs (
    name TEXT PRIMARY KEY, layout TEXT NOT NULL, task TEXT NOT NULL, notes TEXT NOT NULL,
    created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE jobs (
    id INTEGER PRIMARY KEY AUTOINCREMENT, kind TEXT NOT NULL, config TEXT NOT NULL,
    status TEXT NOT NULL, progress REAL NOT NULL, best_effort REAL, best_layout TEXT,
    result TEXT, error TEXT, created REAL NOT NULL, updated REAL NOT NULL);
"""


def test_a_version_1_store_opens_with_its_layouts_and_jobs_and_old_trials_set_aside(tmp_path):
    path = tmp_path / "studio.sqlite"
    con = sqlite3.connect(path)
    con.executescript(V1_SCHEMA)
    con.executemany("INSERT INTO studio_meta VALUES (?, ?)",
                    [("app", "fatigue-studio"), ("schema_version", "1")])
    con.execute("INSERT INTO designs VALUES ('kept', '1,2,3', 'three', 'n', 1.0, 2.0)")
    con.execute("INSERT INTO jobs (kind, config, status, progress, created, updated) "
                "VALUES ('optimize', '{\"method\": \"bo\"}', 'done', 1.0, 1.0, 2.0)")
    old = ("d" * 64, "scene", "planner", "h", "three", "8,9,10", 0, "3cc-r",
           '{"efforts": [1.0, 2.0, 3.0]}', 1.0)
    con.execute("INSERT INTO trials VALUES (?,?,?,?,?,?,?,?,?,?)", old)
    con.commit()
    con.close()

    store = Store(path)
    assert store.get_layout("kept").layout == (1, 2, 3)
    assert store.get_layout("kept").design == builtin_design("method-three").hash
    assert [(j.kind, j.config, j.status) for j in store.list_jobs()] == [
        ("optimize", {"method": "bo"}, "done")]
    assert store.count_trials() == 0                          # old trials never match
    ev = evaluate_cached(LAYOUT, trials=1, seed=0, store=store)
    assert ev.per_trial == evaluate(LAYOUT, trials=1, seed=0).per_trial
    store.close()
    con = sqlite3.connect(path)
    assert con.execute("SELECT value FROM studio_meta WHERE key='schema_version'").fetchone() == ("3",)
    assert con.execute("SELECT * FROM trials_v1").fetchall() == [old]   # kept, untouched
    con.close()
    assert Store(path).count_trials() == 1                    # and it reopens as version 3


# Schema 2 as the studio wrote it before design files (its "designs" held saved layouts).
V2_SCHEMA = """
CREATE TABLE studio_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE trials (
    digest TEXT PRIMARY KEY, fingerprint TEXT NOT NULL, user TEXT NOT NULL, task TEXT NOT NULL,
    layout TEXT NOT NULL, seed INTEGER NOT NULL, value TEXT NOT NULL, created REAL NOT NULL);
CREATE TABLE designs (
    name TEXT PRIMARY KEY, layout TEXT NOT NULL, task TEXT NOT NULL, notes TEXT NOT NULL,
    created REAL NOT NULL, updated REAL NOT NULL);
CREATE TABLE jobs (
    id INTEGER PRIMARY KEY AUTOINCREMENT, kind TEXT NOT NULL, config TEXT NOT NULL,
    status TEXT NOT NULL, progress REAL NOT NULL, best_effort REAL, best_layout TEXT,
    result TEXT, error TEXT, created REAL NOT NULL, updated REAL NOT NULL);
"""


def _v2_store(path: Path, trial_digest: str) -> tuple:
    con = sqlite3.connect(path)
    con.executescript(V2_SCHEMA)
    con.executemany("INSERT INTO studio_meta VALUES (?, ?)",
                    [("app", "fatigue-studio"), ("schema_version", "2")])
    rows = [("centre", "8,9,10", "three", "baseline", 1.0, 2.0),
            ("five wide", "0,1,2,3,4", "five", "", 3.0, 4.0)]
    con.executemany("INSERT INTO designs VALUES (?,?,?,?,?,?)", rows)
    con.execute("INSERT INTO jobs (kind, config, status, progress, created, updated) "
                "VALUES ('compare', '{\"task\": \"three\"}', 'done', 1.0, 1.0, 2.0)")
    trial = (trial_digest, "fp", "planner", "three", "8,9,10", 0, '{"efforts": [1.5]}', 1.0)
    con.execute("INSERT INTO trials VALUES (?,?,?,?,?,?,?,?)", trial)
    con.commit()
    con.close()
    return rows, trial


def test_a_version_2_store_keeps_every_row_and_its_layouts_name_their_designs(tmp_path):
    path = tmp_path / "studio.sqlite"
    key = TrialKey("fp", "planner", "three", (8, 9, 10), 0)
    rows, trial = _v2_store(path, key.digest())
    store = Store(path)
    three, five = builtin_design("method-three"), builtin_design("method-five")
    layouts = {d.name: d for d in store.list_layouts()}
    assert {n: (d.layout, d.task, d.notes, d.created, d.updated, d.design)
            for n, d in layouts.items()} == {
        "centre": ((8, 9, 10), "three", "baseline", 1.0, 2.0, three.hash),
        "five wide": ((0, 1, 2, 3, 4), "five", "", 3.0, 4.0, five.hash)}
    assert store.get_design(three.hash).design() == three
    assert store.get_design(five.hash).design() == five
    assert [j.config for j in store.list_jobs()] == [{"task": "three"}]
    # The cached trial still matches: its key did not change with the schema.
    assert store.get_trials([key]) == {key: {"efforts": [1.5]}}
    store.save_layout("new one", (1, 2, 3))
    store.close()
    con = sqlite3.connect(path)
    assert con.execute("SELECT value FROM studio_meta WHERE key='schema_version'").fetchone() == ("3",)
    assert con.execute("SELECT * FROM trials").fetchall() == [trial]
    con.close()
    reopened = Store(path)                                     # version 3 opens as it is
    assert sorted(d.name for d in reopened.list_layouts()) == ["centre", "five wide", "new one"]


def test_a_failed_upgrade_leaves_the_version_2_store_as_it_was(tmp_path, monkeypatch):
    from studio.store import database as store_module

    path = tmp_path / "studio.sqlite"
    _v2_store(path, "d" * 64)
    before = sqlite3.connect(path).execute("SELECT * FROM designs ORDER BY name").fetchall()

    def broken(con):                  # half-way through, the disk fails
        con.execute("ALTER TABLE designs RENAME TO layouts")
        raise sqlite3.OperationalError("disk I/O error (simulated)")

    monkeypatch.setitem(store_module._UPGRADES, 2, broken)
    with pytest.raises(StoreError, match="simulated"):
        Store(path)
    con = sqlite3.connect(path)
    assert con.execute("SELECT value FROM studio_meta WHERE key='schema_version'").fetchone() == ("2",)
    assert con.execute("SELECT * FROM designs ORDER BY name").fetchall() == before
    con.close()
