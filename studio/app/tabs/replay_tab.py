"""The Replay tab: the chosen simulated user on the current layout, played back in 3D.

The replay is the selected person's (the People folder of the Layout tab), on their arm.
The replay of the planner comes with every evaluation of the Layout tab; another user
(the RL policy) is simulated on request by the side worker. A player thread advances
the playhead at ``PLAYER_HZ``; the arm, the muscle colours, the buttons' colours
(orange: being reached, green: pressed) and the figures follow it. While the
playhead is at the start and the replay is not playing, the buttons keep the editor's
neutral colour.

A long task's replay (``[task] minutes``, or fatigue acting: ``Replay.is_long``) is
minutes long: the speeds up to 60x play it as a time-lapse (each tick of the player moves
the playhead by the wall time since the last tick times the speed, ``tick``; the arm
shows the frame there, one frame per tick, the frames between are skipped). The muscles
are coloured by capacity (1 - MF) unless the designer chose another colouring, and the
Endurance folder shows how the task ended for the arm (the evaluation's endurance and
strength left at the end, with units and direction), the strength left at the playhead
and its course per region; the moment the arm gave out is a dashed line on every figure.
Figures of a long replay are sent binned (``figures.MAX_POINTS``).
"""

from __future__ import annotations

import time
import traceback

import viser

from studio.app.endurance_markdown import endurance_lines, strength_now
from studio.app.plots import (
    PLOT_CONFIG,
    effort_figure,
    empty_figure,
    heatmap_figure,
    strength_figure,
)
from studio.app.service import compute
from studio.app.tabs.tab import Tab
from studio.app.trial_replay import LONG_DEFAULT, QUANTITIES, SHORT_DEFAULT, Replay, legend_css
from studio.glossary import figure_note

#: Replay seconds per wall second; 5x and up are time-lapses of a long task (60x: a
#: minute of the task in a second).
SPEEDS = {"0.25x": 0.25, "0.5x": 0.5, "1x": 1.0, "2x": 2.0, "5x": 5.0, "15x": 15.0,
          "60x": 60.0}
USERS = ("planner", "rl")
PLAYER_HZ = 30.0
MAX_TICK_S = 0.25             # a tick late by more than this (a stall) moves the playhead less
FIGURE_EVERY_S = 0.25         # playhead refresh of the plotly figures while playing
BUTTON_LEGEND = "Buttons: orange is being reached, green was pressed."


class ReplayTab(Tab):
    title = "Replay"
    icon = viser.Icon.PLAYER_PLAY

    def __init__(self, app):
        super().__init__(app)
        self._fig_dirty = False
        self._fig_base: dict = {}

    # -- GUI -------------------------------------------------------------------------------
    def build(self, gui) -> None:
        st = self.app.state
        with gui.add_folder("Playback"):
            self.gui_user = gui.add_dropdown("Simulated user", USERS, initial_value=st.replay_user)
            self.gui_user.on_update(self._on_user)
            self.gui_summary = gui.add_markdown("No replay yet.")
            self.gui_play = gui.add_button_group("Playback", ("Play", "Pause", "Restart"))
            self.gui_play.on_click(self._on_play_button)
            self.gui_time = gui.add_slider("Time (s)", 0.0, 1.0, 0.05, 0.0)
            self.gui_time.on_update(self._on_scrub)
            self.gui_speed = gui.add_dropdown(
                "Speed", tuple(SPEEDS), initial_value=speed_label(st.speed),
                hint="replay seconds per second; 5x, 15x and 60x are time-lapses of a long "
                     "task (60x plays a minute in a second)")
            self.gui_speed.on_update(self._on_speed)
        with gui.add_folder("Endurance", visible=False) as self.gui_endurance_folder:
            self.gui_endurance = gui.add_markdown("")
            self.gui_strength_now = gui.add_markdown("")
            self.gui_strength = gui.add_plotly(empty_figure("strength left appears after a "
                                                            "long task's rollout"),
                                               aspect=0.75, config=PLOT_CONFIG)
        with gui.add_folder("Muscles"):
            self.gui_colour = gui.add_dropdown(
                "Colour muscles by", tuple(QUANTITIES), initial_value=st.colour_by,
                hint="activation: how strongly each muscle is driven (fraction of maximum); "
                     "MF: its fatigued fraction (lower is better); capacity: 1 - MF, strength "
                     "left (higher is better); share: its share of C_eff. Hover the heatmap "
                     "for each muscle's plain name; the Glossary folder lists them all")
            self.gui_colour.on_update(self._on_colour)
            self.gui_legend = gui.add_html(self.legend_html())
            self.gui_heat = gui.add_plotly(empty_figure("per-muscle heatmap appears after a "
                                                        "rollout"), aspect=1.3, config=PLOT_CONFIG)
        with gui.add_folder("Effort"):
            self.gui_effort = gui.add_plotly(empty_figure("C_eff(t) appears after a rollout"),
                                             aspect=0.75, config=PLOT_CONFIG)

    def watch_tabs(self, gui) -> None:
        """Two hidden buttons that the page presses when the designer leaves the Replay tab
        and comes back to it (``browser_fixes.tab_watch``: viser tells the server nothing
        of the page's tabs), so the replay's button colours show in the Replay tab only."""
        self.gui_left = gui.add_button("Replay tab left")
        self.gui_left.on_click(lambda ev: self.left())
        self.gui_shown = gui.add_button("Replay tab shown")
        self.gui_shown.on_click(lambda ev: self.shown())

    def left(self) -> None:
        """The page left the Replay tab: the buttons take the editor's colours (paused)."""
        with self.app.lock:
            st = self.app.state
            st.playing = False
            if self.app.view is not None:
                self.app.view.set_button_states(["idle"] * len(st.layout))

    def shown(self) -> None:
        """The page shows the Replay tab again: the frame at the playhead, its colours too."""
        with self.app.lock:
            self.draw_frame()

    # -- the replay on screen --------------------------------------------------------------
    def set_replay(self, replay: Replay | None) -> None:
        """Show a new replay from its start (call under the lock).

        The summary is written before ``state.replay`` changes, so whoever sees the new
        replay in the state also sees its summary.
        """
        st = self.app.state
        if replay is not None:
            pressed = len(replay.press_steps)
            need = len(replay.sequence)
            self.gui_summary.content = (
                f"**{replay.user}** user on layout {','.join(map(str, replay.layout))}: "
                f"{replay.duration:.2f} s, {pressed}/{need} presses, F = {replay.effort:.3f} "
                f"({figure_note('F')}; compare only with the same user's F)"
                f"\n\n{BUTTON_LEGEND}")
            self.gui_time.max = round(replay.duration, 2)
            self.gui_time.value = 0.0
            self.gui_endurance.content = "\n\n".join(endurance_lines(replay.endurance))
            self.gui_endurance_folder.visible = replay.is_long
            if not st.colour_chosen:
                st.colour_by = LONG_DEFAULT if replay.is_long else SHORT_DEFAULT
                self.gui_colour.value = st.colour_by
        st.replay = replay
        st.playing = False
        st.frame = 0
        st.play_t = 0.0
        self._fig_base = {}
        if replay is None:
            return
        self.gui_legend.content = self.legend_html()
        self.draw_frame()
        self.redraw_figures()

    def button_states(self) -> list[str]:
        """Each button's colour name: 'idle' while editing, else as reached in the replay."""
        st = self.app.state
        rp = st.replay
        states = ["idle"] * len(st.layout)
        editing = not st.playing and st.play_t <= 0.0
        if rp is None or rp.layout != st.layout.cells or editing:
            return states
        for p in rp.press_steps:
            if p <= st.frame:
                states[rp.step_button[p]] = "pressed"
        if st.frame not in rp.press_steps and rp.step_button[st.frame] >= 0:   # -1: a rest
            states[rp.step_button[st.frame]] = "active"
        return states

    def draw_frame(self) -> None:
        """Pose the arm, colour the muscles and buttons at the current frame (under the lock)."""
        app, st = self.app, self.app.state
        if app.view is None or st.replay is None:
            return
        rp = st.replay
        if rp.body and rp.body != app.drawing.scene.body_hash:
            return                 # another person's arm is drawn; theirs is on its way
        pose = app.drawing.pose(rp.qpos[st.frame])
        app.view.pose(pose, rp.muscle_colors(st.frame, st.colour_by))
        app.view.set_button_states(self.button_states())

    def redraw_figures(self) -> None:
        """The heatmap and C_eff(t) with the playhead at the current frame (under the lock)."""
        st = self.app.state
        rp = st.replay
        if rp is None:
            return
        t = (st.frame + 1) * rp.dt
        key = (id(rp), st.colour_by)
        if self._fig_base.get("key") != key:
            same = self._fig_base.get("key", (None,))[0] == id(rp)
            self._fig_base = {"key": key, "heat": heatmap_figure(rp, st.colour_by, t),
                              "effort": self._fig_base["effort"] if same else effort_figure(rp, t),
                              "strength": (self._fig_base["strength"] if same
                                           else strength_figure(rp, t) if rp.is_long else None)}
        heat, eff, strength = (self._fig_base[k] for k in ("heat", "effort", "strength"))
        for fig, handle in ((heat, self.gui_heat), (eff, self.gui_effort),
                            (strength, self.gui_strength)):
            if fig is not None:
                fig.layout.shapes[0].update(x0=t, x1=t)
                handle.figure = fig
        if rp.strength is not None:
            self.gui_strength_now.content = strength_now(t, rp.strength[st.frame])
        self._fig_dirty = False

    def legend_html(self) -> str:
        st = self.app.state
        top = st.replay.scale(st.colour_by) if st.replay is not None else 1.0
        return (f"<div style='font-size:0.8em'>Muscles coloured by {QUANTITIES[st.colour_by]}"
                f"<div style='height:10px;background:{legend_css()}'></div>"
                f"<div style='display:flex;justify-content:space-between'><span>0</span>"
                f"<span>{top:.3g}</span></div></div>")

    # -- playback --------------------------------------------------------------------------
    def seek(self, t: float) -> None:
        """Pause the replay at ``t`` seconds."""
        with self.app.lock:
            st = self.app.state
            if st.replay is None:
                return
            st.playing = False
            st.play_t = min(max(float(t), 0.0), st.replay.duration)
            st.frame = st.replay.frame_at(st.play_t)
            self.gui_time.value = round(st.play_t, 2)
            self.draw_frame()
            self.redraw_figures()

    def play(self) -> None:
        with self.app.lock:
            st = self.app.state
            if st.replay is not None:
                if st.frame >= st.replay.n - 1:
                    st.frame, st.play_t = 0, 0.0
                st.playing = True

    def _on_play_button(self, ev) -> None:
        with self.app.lock:
            st = self.app.state
            if st.replay is None:
                self.gui_summary.content = "No replay yet: wait for the evaluation."
                return
            if ev.target.value == "Play":
                if st.frame >= st.replay.n - 1:
                    st.frame, st.play_t = 0, 0.0
                st.playing = True
            elif ev.target.value == "Pause":
                st.playing = False
            else:                      # Restart: back to the start, paused
                self.seek(0.0)

    def _on_scrub(self, ev) -> None:
        if ev.client is None:
            return
        with self.app.lock:
            st = self.app.state
            if st.replay is None:
                return
            st.playing = False
            st.play_t = float(ev.target.value)
            frame = st.replay.frame_at(st.play_t)
            if frame != st.frame:
                st.frame = frame
                self._fig_dirty = True
            self.draw_frame()          # also when only the editing/replay colours change

    def _on_speed(self, ev) -> None:
        with self.app.lock:
            self.app.state.speed = SPEEDS[ev.target.value]

    def set_speed(self, label: str) -> None:
        """Play at one of ``SPEEDS`` ('60x')."""
        self.gui_speed.value = label           # -> _on_speed
        with self.app.lock:
            self.app.state.speed = SPEEDS[label]

    def _on_colour(self, ev) -> None:
        with self.app.lock:
            st = self.app.state
            if ev.client is not None:
                st.colour_chosen = True        # the designer's choice stays, long task or not
            elif ev.target.value == st.colour_by:
                return                         # our own update (set_replay), already drawn
            st.colour_by = ev.target.value
            self.gui_legend.content = self.legend_html()
            self.draw_frame()
            self.redraw_figures()

    def tick(self, dt: float) -> None:
        """One tick of the player (under the lock): while playing, the playhead moves by
        ``dt`` wall seconds (at most MAX_TICK_S) times the speed, and the arm shows the
        frame there."""
        st = self.app.state
        rp = st.replay
        if rp is None or not st.playing:
            return
        st.play_t = min(st.play_t + min(dt, MAX_TICK_S) * st.speed, rp.duration)
        frame = rp.frame_at(st.play_t)
        if frame != st.frame:
            st.frame = frame
            self.draw_frame()
            self._fig_dirty = True
        self.gui_time.value = round(st.play_t, 2)
        if st.play_t >= rp.duration:
            st.playing = False

    def player_loop(self) -> None:
        """The player thread: advance the playhead while playing, until the studio stops."""
        app = self.app
        last = time.monotonic()
        last_fig = 0.0
        while not app.stopping.wait(1.0 / PLAYER_HZ):
            now = time.monotonic()
            dt, last = now - last, now
            try:
                with app.lock:
                    st = app.state
                    if st.replay is None:
                        continue
                    self.tick(dt)
                    if self._fig_dirty and (now - last_fig > FIGURE_EVERY_S or not st.playing):
                        self.redraw_figures()
                        last_fig = now
            except Exception:
                traceback.print_exc()

    # -- other users -----------------------------------------------------------------------
    def _on_user(self, ev) -> None:
        app = self.app
        user = ev.target.value
        with app.lock:
            st = app.state
            st.replay_user = user
            if user == "planner":
                if st.evaluation_key == st.key:
                    app.editor.request_evaluation()
                return
        self.request_replay(user)

    def request_replay(self, user: str) -> None:
        """A rollout of ``user`` (not the planner) on the current layout, for the replay."""
        app = self.app
        with app.lock:
            key, design, person = app.state.key, app.state.design, app.state.selected
            self.gui_summary.content = f"Simulating the {user} user..."

        def job():
            return compute(design, key[1], key[2], user, scene=app.scenes.of(design, person),
                           person=person, blocks=app.blocks)

        def done(out):
            with app.lock:
                if isinstance(out, Exception):
                    self.gui_summary.content = f"**The {user} user is not available:** {out}"
                    return
                if out.key == app.state.key and app.state.replay_user == user \
                        and app.state.selected == person:
                    self.set_replay(out.replay)

        app.side_worker.submit(job, done)


def speed_label(speed: float) -> str:
    """The ``SPEEDS`` label of a speed (the nearest one)."""
    return min(SPEEDS, key=lambda k: abs(SPEEDS[k] - speed))
