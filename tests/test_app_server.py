"""The studio server without a browser: start-up, editing, jobs, sessions, restarts."""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from studio.app.server import StudioApp
from studio.design.design import builtin_design
from studio.store import Store

ROOT = Path(__file__).resolve().parents[1]
THREE, FIVE = builtin_design("method-three"), builtin_design("method-five")


from apphelpers import free_port, start_studio, wait_for  # noqa: E402


@pytest.fixture
def app(tmp_path):
    a = start_studio(tmp_path / "sessions")
    yield a
    a.stop()


def get(url: str) -> int:
    with urllib.request.urlopen(url, timeout=2) as r:
        return r.status


def test_cli_serve_answers_within_15_s_and_stops_cleanly(tmp_path):
    port = free_port()
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "studio", "serve", "--no-browser", "--port",
                             str(port), "--sessions", str(tmp_path / "s")], cwd=ROOT, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        t0 = time.monotonic()
        status = None
        while time.monotonic() - t0 < 15.0 and status is None:
            try:
                status = get(f"http://127.0.0.1:{port}/")
            except OSError:
                time.sleep(0.1)
        assert status == 200, "the studio did not answer on 127.0.0.1 within 15 s"
        first = proc.stdout.readline()
        assert first.startswith(f"Fatigue Studio: http://127.0.0.1:{port}"), first
    finally:
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "stopping the studio" in out
    assert (tmp_path / "s" / "studio.sqlite").is_file()


def test_taken_port_moves_to_the_next_free_one(tmp_path):
    with socket.socket() as blocker:
        blocker.bind(("127.0.0.1", 0))
        blocker.listen()
        port = blocker.getsockname()[1]
        a = StudioApp(port=port, sessions_dir=str(tmp_path))
        try:
            assert a.port > port
            assert get(a.url + "/") == 200
        finally:
            a.stop()


def test_remote_host_needs_the_flag_on_the_command_line():
    r = subprocess.run([sys.executable, "-m", "studio", "serve", "--no-browser", "--host",
                        "0.0.0.0"], cwd=ROOT, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "--allow-remote" in r.stderr


def test_edit_evaluate_refuse_undo(app):
    assert [dd.value for dd in app.tabs.layout.gui_cells[:3]] == ["8", "9", "10"]   # at start
    first = app.state.evaluation.mean
    assert "F = " in app.tabs.layout.gui_effort.content and f"{first:.3f}" in app.tabs.layout.gui_effort.content
    assert app.tabs.layout.move(0, 2)
    assert app.wait_idle()
    assert app.state.layout.cells == (2, 9, 10)
    assert app.state.evaluation.layout == (2, 9, 10) and app.state.evaluation.mean != first
    assert app.tabs.layout.gui_cells[0].value == "2"
    # Occupied and off-canvas drops are refused with a message; nothing changes.
    assert not app.tabs.layout.move(1, 2)
    assert "cell 2 is taken by button 1" in app.tabs.layout.gui_message.content
    assert not app.tabs.layout.move(2, None)
    assert "off the canvas" in app.tabs.layout.gui_message.content
    assert app.state.layout.cells == (2, 9, 10)
    # A refused drop through the drag path puts the button back on its cell.
    app.tabs.layout.on_drag(1, "end", (10.0, 10.0))
    assert app.state.layout.cells == (2, 9, 10)
    local = app.view._buttons[1].position
    assert abs(local[2] - app.scene.canvas.cell_uv(9)[1]) < 1e-9
    # A drag that ends inside cell 4 moves button 3 there.
    app.tabs.layout.on_drag(2, "end", app.scene.canvas.cell_uv(4))
    assert app.wait_idle() and app.state.layout.cells == (2, 9, 4)
    app.tabs.layout.undo()
    assert app.wait_idle() and app.state.layout.cells == (2, 9, 10)
    app.tabs.layout.undo()
    assert app.wait_idle() and app.state.layout.cells == (8, 9, 10)
    assert app.state.evaluation.mean == first
    assert app.tabs.layout.gui_undo.disabled


def test_five_button_design(app):
    app.tabs.design.open_design(FIVE, "method-five")
    assert app.wait_idle(60)
    assert len(app.state.layout) == 5 and app.state.layout.cells[:3] == (8, 9, 10)
    assert len(app.state.evaluation.per_button) == 5
    cells = app.tabs.layout.gui_cells
    assert all(dd.visible for dd in cells[:5]) and not any(dd.visible for dd in cells[5:])
    rp = app.state.replay
    assert rp.task == "five" and rp.layout == app.state.layout.cells
    assert len(rp.press_steps) == 9 and all(v.visible for v in app.view._buttons)
    # Half-way between two presses (not on one), some buttons are pressed, one is reached.
    frame = (rp.press_steps[3] + rp.press_steps[4]) // 2
    app.tabs.replay.seek((frame + 1) * rp.dt)
    states = app.tabs.replay.button_states()
    assert len(states) == 5 and "active" in states and "pressed" in states
    app.tabs.design.open_design(THREE, "method-three")
    assert app.wait_idle()
    assert not app.tabs.layout.gui_cells[3].visible and app.state.layout.cells == (8, 9, 10)
    assert sum(b.visible for b in app.view._buttons) == 3 and len(app.view._buttons) == 3
    # Undo goes back through the design switches too.
    app.tabs.layout.undo()
    assert app.wait_idle() and app.state.design == FIVE


def test_replay_advances_and_poses_the_arm(app):
    rp = app.state.replay
    assert rp is not None and rp.layout == (8, 9, 10)
    start = [tuple(f.position) for f in app.view._frames]
    app.tabs.replay.play()
    wait_for(lambda: not app.state.playing and app.state.frame == rp.n - 1, 30, "the replay to end")
    end = [tuple(f.position) for f in app.view._frames]
    assert start != end
    assert app.tabs.replay.gui_time.value == pytest.approx(rp.duration, abs=0.051)
    assert app.view._buttons[2].color == (60, 170, 90)      # the last button was pressed


def test_sessions_in_the_app(app, tmp_path):
    assert app.tabs.sessions.save_layout("first try", "my notes")
    assert app.tabs.sessions.gui_layouts.value == "first try"
    assert app.store.get_layout("first try").design == THREE.hash
    assert not app.tabs.sessions.save_layout("../evil")
    assert "not allowed" in app.tabs.sessions.gui_message.content
    assert app.tabs.layout.move(0, 1) and app.wait_idle()
    assert app.tabs.sessions.load_layout("first try") and app.wait_idle()
    assert app.state.layout.cells == (8, 9, 10)
    assert app.tabs.sessions.rename_layout("first try", "second try")
    assert [d.name for d in app.store.list_layouts()] == ["second try"]
    # Export writes metres; import validates and changes nothing on a bad file.
    path = app.tabs.sessions.export_layout("second try")
    doc = json.loads(path.read_text())
    assert path.parent == Path(app.store.path).parent / "exports" and doc["cells"] == [8, 9, 10]
    assert doc["design"] == THREE.to_dict()
    before = [(d.name, d.layout) for d in app.store.list_layouts()]
    assert not app.tabs.sessions.import_layout(b"{broken")
    assert "Import refused" in app.tabs.sessions.gui_message.content
    assert app.state.layout.cells == (8, 9, 10)
    doc["cells"], doc["name"] = [0, 1, 2], "imported one"
    del doc["buttons"]
    assert app.tabs.sessions.import_layout(json.dumps(doc).encode()) and app.wait_idle()
    assert app.state.layout.cells == (0, 1, 2) and app.tabs.sessions.gui_name.value == "imported one"
    assert [(d.name, d.layout) for d in app.store.list_layouts()] == before
    assert app.tabs.sessions.ask_delete("second try")
    assert app.tabs.sessions.confirm_delete("Yes, delete")
    assert app.store.list_layouts() == []


def test_saved_layouts_survive_a_restart_and_cut_off_jobs_are_interrupted(tmp_path):
    sessions = str(tmp_path / "sessions")
    a = StudioApp(port=free_port(), sessions_dir=sessions)
    try:
        assert a.scene_ready.wait(60)
        a.tabs.sessions.save_layout("keep me", "through a restart")
        # A long comparison, cut off by the stop.
        a.store.save_layout("a", (8, 9, 10))
        a.store.save_layout("b", (0, 1, 2))
        job = a.tabs.compare.start_compare(["a", "b"], trials=200)
        wait_for(lambda: a.store.get_job(job).status == "running", 60, "the job to run")
    finally:
        a.stop()
    assert Store(Path(sessions) / "studio.sqlite").get_job(job).status == "interrupted"
    # A job row left running by a killed server is marked interrupted at the next start.
    st = Store(Path(sessions) / "studio.sqlite")
    ghost = st.create_job("optimize", {"method": "random", "budget": 5})
    st.update_job(ghost, status="running", progress=0.4)
    st.close()
    b = StudioApp(port=free_port(), sessions_dir=sessions)
    try:
        assert b.interrupted_at_start == 1
        assert b.store.get_job(ghost).status == "interrupted"
        assert "keep me" in b.tabs.sessions.gui_layouts.options
        assert b.tabs.sessions.load_layout("keep me")
        wait_for(lambda: ghost in b.tabs.jobs.rows and "interrupted" in b.tabs.jobs.rows[ghost]["md"].content,
                 10, "the interrupted job row")
    finally:
        b.stop()


def test_compare_job_runs_in_the_background(app):
    app.store.save_layout("centre", (8, 9, 10))
    app.store.save_layout("top", (1, 2, 3))
    app.tabs.sessions.refresh_layouts()
    assert set(app.tabs.compare.boxes) == {"centre", "top"}
    assert app.tabs.compare.start_compare([]) is None and "at least two" in app.tabs.compare.gui_result.content
    for box in app.tabs.compare.boxes.values():
        box.value = True
    job = app.tabs.compare.start_compare(trials=3)
    assert job is not None
    wait_for(lambda: app.tabs.compare.shown == job, 120, "the comparison result")
    assert app.store.get_job(job).status == "done"
    assert "| centre | 8,9,10 |" in app.tabs.compare.gui_result.content
    assert "Friedman" in app.tabs.compare.gui_result.content
    # The verdict in words, the layouts by their saved names (issue 21 item 2).
    words = re.search(r"\*\*In words:\*\* (.*)\.", app.tabs.compare.gui_result.content)
    assert words and re.match(r"(centre|top) is \d+ % (less|more) tiring than (top|centre) "
                              r"\(95 % CI .*, p .*, 3 paired trials", words.group(1)), words
    fig = app.tabs.compare.gui_box.figure
    boxes = [t for t in fig.data if t.type == "box"]
    assert len(boxes) == 2 and len(boxes[0].y) == 3 and all(b.boxmean for b in boxes)
    # Readable: a y label with the unit and "lower is better", a legend for the median and
    # the mean lines; the report's figure (one box plot for both).
    assert fig.layout.yaxis.title.text.startswith("F (3CC-r: sum of C_eff")
    assert "lower is better" in fig.layout.yaxis.title.text
    assert fig.layout.title.text.startswith("F per trial (3 paired trials, planner user)")
    assert [t.name for t in fig.data if t.showlegend is not False] == ["median", "mean"]


def test_optimization_job_progress_cancel_and_load(app):
    job = app.tabs.jobs.start_job("random", 5)
    wait_for(lambda: app.store.get_job(job).status in ("done", "failed"), 180, "the job to end")
    j = app.store.get_job(job)
    assert j.status == "done", j.error
    assert j.progress == 1.0 and j.best_layout is not None and j.result["evaluations"] == 5
    wait_for(lambda: "done" in app.tabs.jobs.rows[job]["md"].content, 10, "the job row")
    assert app.tabs.jobs.rows[job]["bar"].value == 100.0
    app.tabs.jobs.load_job_result(job)
    assert app.wait_idle()
    assert app.state.layout.cells == tuple(j.best_layout)
    # The result is also offered as a candidate in the Layout tab.
    label = wait_for(lambda: next((c for c in app.tabs.layout.gui_candidates.options
                                   if c.startswith(f"job {job} random on method-three: ")), None),
                     10, "candidate")
    assert app.tabs.layout.move(0, next(c for c in range(18) if c not in j.best_layout)) and app.wait_idle()
    assert app.tabs.layout.load_candidate(label) and app.wait_idle()
    assert app.state.layout.cells == tuple(j.best_layout)
    assert app.state.evaluation.mean == pytest.approx(j.best_effort, rel=1e-9)
    # A long job can be cancelled and keeps its best-so-far.
    long_job = app.tabs.jobs.start_job("random", 4000)
    wait_for(lambda: app.store.get_job(long_job).progress > 0, 120, "progress")
    app.tabs.jobs.cancel_job(long_job)
    wait_for(lambda: app.store.get_job(long_job).status == "cancelled", 60, "the cancel")
    assert app.store.get_job(long_job).progress < 1.0


def test_rl_replay_with_the_shipped_policy(app):
    """The RL user (the policy shipped in models/) replays and follows layout changes."""
    app.tabs.replay.gui_user.value = "rl"
    wait_for(lambda: app.state.replay is not None and app.state.replay.user == "rl", 120,
             "the RL replay")
    assert "**rl** user on layout 8,9,10" in app.tabs.replay.gui_summary.content
    # With the RL user chosen, a layout change replays the RL user on the new layout.
    assert app.tabs.layout.move(0, 2)
    wait_for(lambda: app.state.replay.layout == (2, 9, 10), 120, "the new RL replay")
    assert app.state.replay.user == "rl"
    app.tabs.replay.gui_user.value = "planner"
    wait_for(lambda: app.state.replay.user == "planner", 60, "the planner replay")


KILLED_SERVER = """
import sys, time
from studio.app.server import StudioApp
app = StudioApp(port=int(sys.argv[1]), sessions_dir=sys.argv[2])
# One evaluation of 1000 planner trials: minutes without a chance to see a cancel flag.
print(app.tabs.jobs.start_job("random", 2, trials=1000), flush=True)
time.sleep(600)
"""


def test_job_processes_die_with_a_killed_server(tmp_path):
    """kill -9 of the server: its job process, in the middle of a long evaluation, ends too."""
    from apphelpers import alive, in_session, job_processes

    sessions = tmp_path / "sessions"
    proc = subprocess.Popen([sys.executable, "-c", KILLED_SERVER, str(free_port()), str(sessions)],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        job = int(proc.stdout.readline())
        store = Store(sessions / "studio.sqlite")
        wait_for(lambda: store.get_job(job).status == "running", 120, "the job to run")
        # Trials are stored as they finish: the job is inside its 1000-trial evaluation.
        wait_for(lambda: store.count_trials() > 0, 120, "the evaluation to start")
        store.close()
        workers = wait_for(lambda: job_processes(proc.pid), 30, "the job process")
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(30)
        wait_for(lambda: not any(alive(p) for p in workers), 30,
                 "the job process to end after its server was killed")
    finally:
        for pid in in_session(proc.pid):
            os.kill(pid, signal.SIGKILL)


def test_the_jobs_tab_offers_what_runs_on_the_design(app):
    jobs = app.tabs.jobs
    three = jobs.gui_method.options
    assert "exhaustive" in three and "heuristic" in three and "static" not in three
    assert "method-three" in jobs.gui_design.content
    jobs.gui_method.value = "exhaustive"
    app.tabs.design.open_design(FIVE, "method-five")
    assert app.wait_idle(60)                      # the design worker finds its methods
    five = jobs.gui_method.options
    assert "exhaustive" not in five and {"heuristic", "random", "bo", "rl"} <= set(five)
    assert jobs.gui_method.value == five[0] and "method-five" in jobs.gui_design.content
    # What can only fail is refused before any process starts, with the reason.
    assert jobs.start_job("exhaustive", 10) is None
    assert "exhaustive" in jobs.gui_message.content and "Could not start" in jobs.gui_message.content
    assert app.store.list_jobs() == []
    app.tabs.design.open_design(THREE, "method-three")
    assert app.wait_idle(60) and "exhaustive" in jobs.gui_method.options


def test_saving_under_a_taken_name_asks_first(app):
    s = app.tabs.sessions
    assert s.save_layout("centre", "first")
    assert app.tabs.layout.move(0, 2) and app.wait_idle()
    # The name is taken: nothing is written, the designer is asked.
    assert not s.save_layout("centre", "second")
    assert s.gui_save_confirm.visible and "already exists" in s.gui_message.content
    assert app.store.get_layout("centre").layout == (8, 9, 10)
    assert not s.confirm_save("Cancel")
    assert not s.gui_save_confirm.visible and app.store.get_layout("centre").layout == (8, 9, 10)
    # Keep both: the new one gets the next free name.
    assert not s.save_layout("centre", "second")
    assert s.confirm_save("Keep both")
    assert app.store.get_layout("centre 2").layout == (2, 9, 10)
    assert app.store.get_layout("centre").layout == (8, 9, 10)
    # Replace: the layout and notes change, the name stays.
    assert not s.save_layout("centre", "third")
    assert s.confirm_save("Replace")
    d = app.store.get_layout("centre")
    assert d.layout == (2, 9, 10) and d.notes == "third"
    assert sorted(x.name for x in app.store.list_layouts()) == ["centre", "centre 2"]


def test_delete_asks_first_and_can_be_undone(app):
    s = app.tabs.sessions
    app.store.save_layout("keep", (0, 1, 2), THREE, "notes that must survive")
    before = app.store.get_layout("keep")
    s.refresh_layouts()
    assert s.ask_delete("keep") and s.gui_delete_confirm.visible
    assert app.store.get_layout("keep") == before          # only asked
    assert not s.confirm_delete("Cancel") and app.store.get_layout("keep") == before
    assert s.ask_delete("keep") and s.confirm_delete("Yes, delete")
    assert app.store.list_layouts() == [] and s.gui_undo_delete.visible
    assert s.gui_layouts.options == ("(none)",)
    assert s.undo_delete()
    assert app.store.get_layout("keep") == before          # notes and both times as they were
    assert not s.gui_undo_delete.visible and s.gui_layouts.value == "keep"
    assert "keep (0,1,2)" in [box.label for box in app.tabs.compare.boxes.values()]
    # A name taken again in between is not overwritten by the undo.
    assert s.ask_delete("keep") and s.confirm_delete("Yes, delete")
    app.store.save_layout("keep", (5, 6, 7))
    assert not s.undo_delete() and "exists again" in s.gui_message.content
    assert app.store.get_layout("keep").layout == (5, 6, 7)


def test_export_writes_the_selected_layout(app):
    s = app.tabs.sessions
    app.store.save_layout("left", (0, 6, 12), THREE, "left column")
    s.refresh_layouts(select="left")
    assert app.tabs.layout.move(0, 2) and app.wait_idle()       # the editor shows 2,9,10
    s.gui_name.value = "something else"
    path = s.export_layout()
    doc = json.loads(path.read_text())
    assert path.name == "left.layout.json"
    assert doc["name"] == "left" and doc["cells"] == [0, 6, 12] and doc["notes"] == "left column"
    assert "Exported saved layout 'left' (layout 0,6,12" in s.gui_message.content


@pytest.mark.parametrize("name, message", [
    ("x" * 65, "is too long: 65 characters; at most 64"),
    ("a/b", "contains '/'"),
    (".hidden", "starts with '.'"),
    ("tab\there", "contains '\\t'"),
    ("   ", "is empty"),
])
def test_a_refused_name_says_why(app, name, message):
    assert not app.tabs.sessions.save_layout(name)
    assert message in app.tabs.sessions.gui_message.content
    assert app.store.list_layouts() == []


def test_a_name_with_unicode_letters_is_saved(app):
    assert app.tabs.sessions.save_layout("Büro 2", "Umlaut")
    assert app.store.get_layout("Büro 2").notes == "Umlaut"


def test_the_canvas_shows_cell_numbers_and_editing_is_neutral(app):
    from studio.app.view import BUTTON_COLORS

    view = app.view
    assert [lab.text for lab in view._cell_labels] == [str(c) for c in range(18)]
    canvas = app.scene.canvas
    for c in (0, 7, 17):
        local = np.asarray(view._cell_labels[c].position)
        u, v = canvas.cell_uv(c)
        lu, lv = np.dot(local, app.scene.canvas_right), np.dot(local, app.scene.canvas_up)
        assert u - canvas.cell_width / 2 < lu < u and v < lv < v + canvas.cell_height / 2
    # Editing: every button has the neutral colour (orange means "being reached").
    assert [b.color for b in view._buttons[:3]] == [BUTTON_COLORS["idle"]] * 3
    assert app.tabs.layout.move(0, 2) and app.wait_idle()
    assert [b.color for b in view._buttons[:3]] == [BUTTON_COLORS["idle"]] * 3
    # In the replay, the colours say what is being reached and what was pressed.
    app.tabs.replay.seek(app.state.replay.duration / 2)
    assert BUTTON_COLORS["active"] in [b.color for b in view._buttons[:3]]
    app.tabs.replay.seek(0.0)
    assert [b.color for b in view._buttons[:3]] == [BUTTON_COLORS["idle"]] * 3


def test_the_compare_tab_makes_the_report_as_a_download(app):
    """The report of the comparison on screen: the same page as `python -m studio report`,
    built in a job process, then offered as a download."""
    from studio.evaluate.report import SECTIONS

    app.store.save_layout("centre", (8, 9, 10))
    app.store.save_layout("top", (1, 2, 3))
    app.tabs.sessions.refresh_layouts()
    assert app.tabs.compare.start_report() is None                  # nothing compared yet
    assert "Compare two or more layouts first" in app.tabs.compare.gui_report.content
    job = app.tabs.compare.start_compare(["centre", "top"], trials=2)
    wait_for(lambda: app.tabs.compare.shown == job, 120, "the comparison")
    assert not app.tabs.compare.gui_make_report.disabled
    report = app.tabs.compare.start_report(costmap_trials=1)
    wait_for(lambda: app.store.get_job(report).status in ("done", "failed"), 300, "the report")
    done = app.store.get_job(report)
    assert done.status == "done", done.error
    wait_for(lambda: app.tabs.compare.gui_download.visible, 30, "the download button")
    path = app.tabs.compare.download_report()
    assert path == Path(app.store.path).parent / "reports" / f"report-{report}.html"
    text = path.read_text()
    assert all(f'id="{s}"' in text for s in SECTIONS) and len(text.encode()) < 5_000_000
    assert "centre" in text and "top" in text and "<script src=" not in text
    assert done.result["summary"]["trials"] == 2


def test_the_layout_tab_shows_time_neck_and_reach(app):
    """The 'Time, neck and reach' folder beside F: each measure with its unit and direction,
    and a layout whose buttons sit on the top row needs the neck to look up."""
    from studio.design.comfort import cell_comfort

    text = app.tabs.layout.gui_measures.content
    assert "completion time" in text and "neck excess 0.0°" in text and "reach excess 0.000" in text
    assert text.count("lower is better") >= 3 and "RULA" in text and "NUREG-0700" in text
    assert f"{app.state.evaluation.completion_time_s:.2f} s" in text
    assert app.tabs.layout.move(0, 2)
    assert app.wait_idle() and app.state.layout.cells == (2, 9, 10)
    text = app.tabs.layout.gui_measures.content
    up = cell_comfort(app.state.design.canvas, 2)
    assert f"neck excess {up.neck_excess_deg:.1f}°" in text and up.neck_excess_deg > 10
    assert f"| 2 | {up.neck_pitch_deg:+.1f} |" in text
