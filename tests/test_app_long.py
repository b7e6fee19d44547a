"""The studio on a long task (issue 17 item 7): endurance and strength left in the Layout
tab, the time-lapse replay (speeds, capacity colouring, strength left per region, the
moment the arm gave out), and what a long replay costs the server.

A real viser server on docs/designs/ten-minutes.toml shortened to half a minute for two
people (``apphelpers.short_long_design``); every wait polls the state it asserts on."""

from __future__ import annotations

import gc
from types import SimpleNamespace

import numpy as np
import pytest
from apphelpers import short_long_design, start_studio, wait_for

from studio.app.endurance_markdown import endurance_lines
from studio.app.plots import MAX_POINTS, effort_figure, heatmap_figure, strength_figure
from studio.app.tabs.replay_tab import PLAYER_HZ, SPEEDS
from studio.app.trial_replay import Replay, binned
from studio.design.design import builtin_design
from studio.evaluate.endurance_words import endurance_phrase, strength_phrase
from studio.sim.fatigue_sets import REGIONS

LONG = short_long_design(0.5)
THREE = builtin_design("method-three")
WEAK, MAN = 0, 1


# -- pure: words and figures -----------------------------------------------------------------
SUMMARY = {"minutes": 10, "fatigue": "acting", "endurance_s": 252.0,
           "gave_out": ["DELT1", "DELT2"],
           "strength_left": {"shoulder": 0.84, "elbow": 0.92, "wrist": 0.91, "weakest": 0.74,
                             "weakest_muscle": "DELT2"}}


def test_endurance_and_strength_left_in_words_carry_units_and_direction():
    assert endurance_phrase(SUMMARY) == "gave out after 4.2 min (DELT1, DELT2)"
    assert endurance_phrase({**SUMMARY, "endurance_s": None}) == "more than the 10-minute task"
    assert endurance_phrase({**SUMMARY, "endurance_s": 1.3, "gave_out": []}) == \
        "gave out after 0.02 min = 1.3 s"
    assert strength_phrase(SUMMARY["strength_left"]) == \
        "shoulder 84%, elbow 92%, wrist 91%; weakest DELT2 74%"
    first, second = endurance_lines(SUMMARY)
    assert "(min, higher is better)" in first and "gave out after 4.2 min" in first
    assert "(% of maximum, higher is better)" in second and "shoulder 84%" in second
    assert endurance_lines(None) == []


def long_replay(n: int = 12_000, endurance_s: float | None = 252.0, presses: int = 700) -> Replay:
    """A replay of the shape of a ten-minute trial (12,000 control steps), made up."""
    rng = np.random.default_rng(0)
    mf = np.cumsum(rng.random((n, 32)), axis=0) / n * 0.3
    act = rng.random((n, 32))
    press = tuple(int(p) for p in np.linspace(10, n - 1, presses))
    return Replay(user="planner", task="long", layout=(8, 9, 10), seed=0, dt=0.05,
                  qpos=np.zeros((n, 18)), c_eff=rng.random(n), activation=act, MF=mf,
                  share=act / act.sum(axis=1, keepdims=True), press_steps=press,
                  step_button=np.arange(n) % 3, step_cell=np.full(n, 8), success=True,
                  effort=1.0, strength=1.0 - mf[:, :3],
                  endurance={**SUMMARY, "endurance_s": endurance_s})


def test_a_ten_minute_replay_is_sent_binned_with_the_moment_it_gave_out():
    rp = long_replay()
    heat, eff, strength = (heatmap_figure(rp, "capacity", 30.0), effort_figure(rp, 30.0),
                           strength_figure(rp, 30.0))
    z = np.asarray(heat.data[0].z)
    assert z.shape[0] == 32 and z.shape[1] <= MAX_POINTS
    # The bins are the means of their steps: the whole replay's mean is kept.
    assert z.mean() == pytest.approx((1.0 - rp.MF).mean(), rel=1e-5)
    assert len(eff.data[0].y) <= MAX_POINTS and len(strength.data) == 3
    assert all(len(t.y) <= MAX_POINTS for t in strength.data)
    assert [t.name for t in strength.data] == list(REGIONS)
    # Every figure: the playhead, then the dashed line where the arm gave out.
    for fig in (heat, eff, strength):
        assert fig.layout.shapes[0].x0 == 30.0
        assert fig.layout.shapes[1].x0 == 252.0 and fig.layout.shapes[1].line.dash == "dash"
        assert list(fig.layout.xaxis.range) == [0.0, rp.duration]
        assert len(fig.to_json()) < 400_000          # each playhead update stays small
    assert "higher is better" in strength.layout.title.text
    assert "capacity" in heat.layout.title.text
    # 700 presses: markers without their text.
    assert eff.data[1].mode == "markers"
    # A long task the arm lasted: no line.
    lasted = long_replay(endurance_s=None)
    assert len(strength_figure(lasted, 0.0).layout.shapes) == 1


def test_binned_means_every_k_rows_and_the_rest():
    x = np.arange(10.0)
    assert list(binned(x, 3)) == [1.0, 4.0, 7.0, 9.0]
    assert binned(x, 1) is x


# -- a real server on the half-minute task ----------------------------------------------------
@pytest.fixture(scope="module")
def server(tmp_path_factory):
    a = start_studio(tmp_path_factory.mktemp("long"), idle=False, design=LONG,
                     design_source="ten-minutes.toml (0.5 min)")
    yield a
    a.stop()


@pytest.fixture
def app(server):
    """The module's studio on the long design, the weak person selected, evaluated, the
    replay paused at its start at 1x, no colouring chosen."""
    if server.state.design != LONG:
        server.tabs.design.open_design(LONG, "ten-minutes.toml (0.5 min)")
    server.tabs.layout.people.select(WEAK)
    assert server.wait_idle(300)
    with server.lock:
        server.state.colour_chosen = False
        server.tabs.replay.set_speed("1x")
    wait_for(lambda: server.state.replay is not None
             and server.state.replay.body == server.drawing.scene.body_hash, 120,
             "the weak person's replay")
    server.tabs.replay.seek(0.0)
    return server


def test_the_layout_tab_shows_each_persons_endurance_and_strength_left(app):
    st = app.state
    pop = st.population
    text = app.tabs.layout.people.gui_population.content
    assert "F is the sum of C_eff, lower is better" in text
    assert "Endurance (min, higher is better)" in text
    assert "strength left at the end (% of maximum, higher is better)" in text
    rows = [line for line in text.splitlines() if line.startswith("| ") and "Person" not in line]
    lines = [line for line in text.splitlines() if line.startswith("- ")]
    assert len(rows) == len(lines) == 2
    for row, line, p in zip(rows, lines, pop.people):
        e = p.evaluation.endurance
        assert e is not None and e["minutes"] == 0.5
        assert f"| {p.evaluation.mean:.3f} |" in row
        assert f"**{p.person.name}**" in line
        assert endurance_phrase(e) in line and strength_phrase(e["strength_left"]) in line
    # A quarter of the strength gives out within the half minute, naming its muscles.
    weak = pop.people[WEAK].evaluation.endurance
    assert weak["endurance_s"] is not None and weak["gave_out"]
    assert "gave out after" in lines[WEAK]
    # The editor's F block carries the selected person's endurance and strength left.
    effort = app.tabs.layout.gui_effort.content
    assert "lower is better" in effort
    assert all(line in effort for line in endurance_lines(weak))
    assert app.tabs.layout.people.select(MAN) and app.wait_idle(300)
    man = pop.people[MAN].evaluation.endurance
    wait_for(lambda: endurance_lines(man)[0] in app.tabs.layout.gui_effort.content, 60,
             "the second person's endurance in the editor")


def test_a_long_replay_opens_coloured_by_capacity_with_strength_per_region(app):
    st, tab = app.state, app.tabs.replay
    rp = st.replay
    assert rp.is_long and rp.endurance == st.evaluation.endurance
    assert st.colour_by == "capacity" and tab.gui_colour.value == "capacity"
    heat = tab.gui_heat.figure
    assert heat.layout.title.text.startswith("capacity per muscle")
    k = -(-rp.n // MAX_POINTS)
    assert np.allclose(np.asarray(heat.data[0].z), binned(1.0 - rp.MF, k).T, atol=1e-6)
    assert "Muscles coloured by capacity 1 - MF" in tab.gui_legend.content
    # One line per region; the strength at the end is the evaluation's.
    fig = tab.gui_strength.figure
    assert [t.name for t in fig.data] == list(REGIONS)
    end = rp.endurance["strength_left"]
    assert rp.strength[-1] == pytest.approx([end[r] for r in REGIONS], abs=1e-9)
    # The moment the arm gave out: a line on every figure and the readout.
    t_out = rp.endurance_s
    assert t_out is not None
    for f in (heat, tab.gui_effort.figure, fig):
        assert f.layout.shapes[1].x0 == pytest.approx(t_out)
    assert tab.gui_endurance_folder.visible
    assert all(line in tab.gui_endurance.content for line in endurance_lines(rp.endurance))
    assert "strength left (% of maximum, higher is better)" in tab.gui_strength_now.content
    # Seeking moves the readout of the strength at the playhead.
    tab.seek(rp.duration)
    wait_for(lambda: f"At {rp.duration:.1f} s" in tab.gui_strength_now.content, 30,
             "the strength at the playhead")


def test_60x_moves_the_replay_clock_60_times_as_far_as_1x(app):
    st, tab = app.state, app.tabs.replay
    dt = 1.0 / PLAYER_HZ
    ticks = int(0.6 * st.replay.duration / (60 * dt))     # 60x stays short of the end
    assert ticks >= 3
    moved = {}
    with app.lock:              # the player thread waits: only these ticks move the clock
        for label in ("1x", "60x"):
            tab.set_speed(label)
            assert st.speed == SPEEDS[label]
            st.play_t, st.frame, st.playing = 0.0, 0, True
            for _ in range(ticks):
                tab.tick(dt)
            moved[label] = (st.play_t, st.frame)
            st.playing = False
    assert moved["1x"][0] == pytest.approx(ticks * dt)
    assert moved["60x"][0] == pytest.approx(60 * ticks * dt)
    assert 60 * ticks * dt < st.replay.duration          # not clamped at the end
    assert moved["60x"][1] == st.replay.frame_at(60 * ticks * dt) > moved["1x"][1]
    assert tuple(SPEEDS) == ("0.25x", "0.5x", "1x", "2x", "5x", "15x", "60x")


def test_the_player_plays_a_long_replay_to_its_end_at_60x(app):
    st, tab = app.state, app.tabs.replay
    rp = st.replay
    tab.set_speed("60x")
    tab.play()
    wait_for(lambda: not st.playing and st.frame == rp.n - 1, 120, "the replay to end")
    assert st.play_t == pytest.approx(rp.duration)
    assert tab.gui_time.value == pytest.approx(rp.duration, abs=0.01)
    # The figures' playheads follow (the last redraw comes with the end of playing).
    wait_for(lambda: tab.gui_strength.figure.layout.shapes[0].x0 == pytest.approx(
        rp.duration, abs=rp.dt), 30, "the playhead at the end")


def test_a_long_replay_is_kept_once(app):
    st = app.state
    gc.collect()
    mine = [o for o in gc.get_objects() if isinstance(o, Replay) and o.task == LONG.name]
    # One replay per person (each body's trial), the one shown being the selected person's.
    assert len(mine) == len({id(r.replay) for r in st.results}) == len(LONG.people)
    assert st.replay is st.results[st.person].replay
    # The figures hold at most MAX_POINTS bins of it, not another copy.
    for handle in (app.tabs.replay.gui_heat, app.tabs.replay.gui_effort,
                   app.tabs.replay.gui_strength):
        for trace in handle.figure.data:
            for name in ("x", "y", "z"):
                values = getattr(trace, name, None)
                if values is not None:
                    assert np.asarray(values).shape[-1] <= MAX_POINTS, (handle, name)

def test_a_chosen_colouring_stays_and_a_short_task_hides_the_endurance_folder(app):
    st, tab = app.state, app.tabs.replay
    # The designer's choice (a browser's event) stays for the next replay.
    tab._on_colour(SimpleNamespace(client=object(), target=SimpleNamespace(value="MF")))
    assert st.colour_chosen and st.colour_by == "MF"
    assert app.tabs.layout.people.select(MAN) and app.wait_idle(300)
    wait_for(lambda: st.replay.body == app.drawing.scene.body_hash, 120, "the man's replay")
    assert st.colour_by == "MF" and tab.gui_heat.figure.layout.title.text.startswith("MF")
    # Not chosen: a trial of the method's kind opens coloured by activation, without the
    # Endurance folder and with nothing said about endurance in the Layout tab.
    st.colour_chosen = False
    app.tabs.design.open_design(THREE, "method-three")
    assert app.wait_idle(300)
    wait_for(lambda: st.design == THREE and st.results
             and st.replay is st.results[st.person].replay, 60, "the short replay")
    assert not st.replay.is_long and st.colour_by == "activation"
    assert not tab.gui_endurance_folder.visible
    assert "Endurance" not in app.tabs.layout.people.gui_population.content
    assert "Endurance" not in app.tabs.layout.gui_effort.content
