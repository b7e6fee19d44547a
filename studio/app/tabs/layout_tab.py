"""The Layout tab: move buttons (drag or cell picker), see F and each F_i, people, cost map, candidates.

The tab works on the session's design (the Design tab edits it, and opens others). Every
layout change (a drag, a picker, undo, a design change, a loaded saved layout or job
result) goes through ``_set_layout`` under the app's lock: the state changes, the
pickers and the scene follow, and the evaluation worker is asked for the new layout's
effort (one planner trial of the design's task, ``service.compute``), whose result also
feeds the Replay tab. A drop the design's constraints do not allow is refused with the
constraint's line (``LayoutSpace.why_infeasible``); a pinned button's picker is locked.
Every person of the design is evaluated (``service.compute_people``); the People folder
(``tabs/people_folder.py``) chooses whose F, replay, arm and cost map are shown.
"""

from __future__ import annotations

import viser

from studio.app import events
from studio.app.designform import Draft
from studio.app.editing import DropRefused, cell_at, layout_for_design, move_button
from studio.app.endurance_markdown import F_UNIT, endurance_lines
from studio.app.jobs import config_design
from studio.app.service import PeopleResult, Result, compute_people, prefetch_jobs
from studio.app.state import Candidate
from studio.app.tabs.people_folder import PeopleFolder
from studio.app.tabs.placement_folder import PlacementFolder, placed
from studio.app.tabs.tab import Tab, error_markdown
from studio.app.trial_replay import legend_css
from studio.app.view import VIEWS
from studio.design.comfort import NECK_SOURCE, REACH_SOURCE
from studio.design.design import MAX_BUTTONS, Design
from studio.design.geometry import Layout
from studio.design.space import LayoutSpace
from studio.errors import StudioError
from studio.evaluate.comfort_measures import button_measures, measures
from studio.evaluate.evaluation import costmap, costmap_task
from studio.evaluate.population import body_of
from studio.glossary import DIRECTION, figure_note
from studio.store import Job

NO_CANDIDATES = "(none yet)"


def picker_label(design: Design, k: int) -> str:
    """'Button 1 cell' for the method's numbered buttons, else "'ok' cell"."""
    name = design.button_names[k]
    return f"Button {k + 1} cell" if name == str(k + 1) else f"{name} cell"


def design_line(design: Design) -> str:
    c = design.canvas
    return (f"Design **{design.name}** · {design.n_buttons} buttons · {c.rows} x {c.cols} grid "
            f"({c.width:.2f} x {c.height:.2f} m, {c.distance:.2f} m away) · edit it in the "
            "Design tab")


class LayoutTab(Tab):
    title = "Layout"
    icon = viser.Icon.LAYOUT_GRID

    # -- GUI -------------------------------------------------------------------------------

    def __init__(self, app):
        super().__init__(app)
        app.events.on(events.JOB_SHOWN, self._on_job)

    def build(self, gui) -> None:
        st = self.app.state
        with gui.add_folder("Buttons"):
            self.gui_design = gui.add_markdown(design_line(st.design))
            self.gui_cells = []
            for k in range(MAX_BUTTONS):
                dd = gui.add_dropdown(f"Button {k + 1} cell", ("0",), initial_value="0",
                                      visible=False)
                dd.on_update(self._cell_callback(k))
                self.gui_cells.append(dd)
            self.gui_undo = gui.add_button("Undo", icon=viser.Icon.ARROW_BACK_UP, disabled=True)
            self.gui_undo.on_click(lambda ev: self.undo())
            self.gui_message = gui.add_markdown("")
        self.placement = PlacementFolder(self)
        self.placement.build(gui)
        self.people = PeopleFolder(self)
        self.people.build(gui)
        with gui.add_folder("Effort"):
            self.gui_effort = gui.add_markdown("Effort: waiting for the scene...")
        with gui.add_folder("Time, neck and reach"):
            self.gui_measures = gui.add_markdown("Measures: waiting for the scene...")
        with gui.add_folder("Cost map"):
            self.gui_costmap = gui.add_checkbox("Cost map overlay", False,
                                                hint="F of one press from rest in each cell (sum of C_eff; lower "
                                                     "is better)")
            self.gui_costmap.on_update(self._on_costmap_toggle)
            self.gui_costmap_legend = gui.add_html("")
        with gui.add_folder("Candidates"):
            self.gui_candidates = gui.add_dropdown(
                "Candidates", (NO_CANDIDATES,),
                hint="best layouts of finished optimization jobs (Jobs tab)")
            self.gui_load_candidate = gui.add_button("Load candidate", disabled=True)
            self.gui_load_candidate.on_click(lambda ev: self.load_candidate(self.gui_candidates.value))
        self.gui_view = gui.add_button_group("View", tuple(VIEWS))
        self.gui_view.on_click(lambda ev: self.app.set_view(ev.client, ev.target.value))
        self.redraw_pickers()
        self.redraw_editor()
        self.placement.redraw()

    def on_scene_ready(self) -> None:
        with self.app.lock:
            self.app.view.set_layout(self.app.state.layout)
        self.request_evaluation()

    def _cell_callback(self, k: int):
        def cb(ev) -> None:
            if ev.client is None:   # our own update of the dropdown
                return
            self.move(k, int(ev.target.value))
        return cb

    def redraw_pickers(self) -> None:
        """The pickers' labels, cells and locks for the design (call under the lock)."""
        d = self.app.state.design
        cells = tuple(str(c) for c in range(d.n_cells))
        pinned = dict(d.constraints.pinned)
        cols = d.canvas.cols
        for k, dd in enumerate(self.gui_cells):
            if k >= d.n_buttons:
                dd.visible = False
                continue
            dd.label = picker_label(d, k)
            dd.options = cells
            dd.disabled = k in pinned
            dd.hint = (f"pinned to cell {pinned[k]} (constraints.pinned): locked" if k in pinned
                       else f"cell = row * {cols} + col, as numbered on the canvas; row 0 at "
                            "the top, col 0 at the user's left")
            dd.visible = True
        self.gui_design.content = design_line(d)

    def redraw_editor(self) -> None:
        """The pickers and Undo as the state has them (call under the lock)."""
        st = self.app.state
        for k, dd in enumerate(self.gui_cells):
            if k < len(st.layout):
                dd.value = str(st.layout.cells[k])
        self.gui_undo.disabled = len(st.history) == 0

    def say(self, text: str, level: str = "info") -> None:
        """The notice under the editor (call under the lock)."""
        self.app.state.message, self.app.state.message_level = text, level
        self.gui_message.content = error_markdown(text) if level == "error" else text

    # -- editing ---------------------------------------------------------------------------
    def move(self, button: int, cell: int | None) -> bool:
        """Move a button to a cell (None: off the canvas). False (and a message) if refused:
        off the canvas, an occupied cell, or a cell the design's constraints forbid it."""
        app = self.app
        with app.lock:
            st = app.state
            try:
                new = move_button(st.layout, button, cell, st.design)
            except DropRefused as exc:
                self.say(f"Refused: {exc}.", "error")
                self.redraw_editor()
                if app.view is not None:
                    app.view.set_layout(st.layout, app.player.button_states())
                return False
            st.last_moved = button
            self._set_layout(new, st.design)
            return True

    def on_drag(self, button: int, phase: str, uv) -> None:
        """A drag of button ``button`` in the 3D view (``SceneView.on_drag``)."""
        app = self.app
        with app.lock:
            pinned = dict(app.state.design.constraints.pinned)
            if button in pinned:
                if phase == "start":
                    d = app.state.design
                    self.say(f"Refused: button '{d.button_names[button]}' is pinned to cell "
                             f"{pinned[button]} (constraints.pinned) and cannot be moved; "
                             "unpin it in the Design tab's constraints to move it.", "error")
                return
        if phase == "start":
            with app.lock:
                app.state.playing = False
            return
        if phase != "end":
            return
        with app.lock:
            cell = cell_at(app.view.canvas, uv) if app.view is not None else None
            if cell is not None and button < len(app.state.layout) \
                    and cell == app.state.layout.cells[button]:
                app.view.set_layout(app.state.layout, app.player.button_states())  # snap back
                return
            self.move(button, cell)

    def set_design(self, design: Design, cells=None, source: str | None = None,
                   message: str = "", from_form: bool = False, push: bool = True,
                   keep_placement: bool = False) -> None:
        """Work on another design (or an edited one): the scene, the pickers and the layout
        follow; ``cells`` (feasible for it) or the current layout carried over
        (``layout_for_design``). ``from_form``: the edit came from the Design tab's form,
        which keeps what is typed; otherwise the form shows the new design. A ranged design
        edited in the form, or with ``keep_placement`` (an edit of its people), stays at the
        placement in use where its ranges hold it."""
        app = self.app
        with app.lock:
            st = app.state
            old_ranged = st.ranged
            keep = (st.design.placement if (from_form or keep_placement) and old_ranged is not None
                    else None)
            design, st.ranged = placed(design, st.ranged, keep)   # a ranged design: placed
            layout = (Layout(tuple(LayoutSpace(design).check(cells)), design.canvas)
                      if cells is not None else layout_for_design(st.layout, design))
            if source is not None:
                st.design_source = source
            if not from_form:   # the form holds the ranged design where there is one
                st.draft = Draft.of(st.ranged if st.ranged is not None else design)
            st.design_error = ""
            same = design == st.design
            ranges_changed = st.ranged != old_ranged
            if push and (not same or ranges_changed):
                # Undo goes back to the ranges as they were where they changed.
                st.history.push(old_ranged if ranges_changed and old_ranged is not None
                                else st.design, st.layout.cells)
            if same and design.placed != st.design.placed:
                st.design = design       # the same canvas, now a placement of the ranges
            if not same:
                self.people.follow_design(st.design, design)
                st.design, st.layout = design, layout
                if st.costmap_design != design.task_hash:
                    st.costmap, st.costmap_error = None, ""
                app.show_design()
                self.redraw_pickers()
                self.people.redraw()
            self.placement.redraw()
            app.events.emit(events.DESIGN_SHOWN, from_form=from_form)
            self._set_layout(layout, design, push=False, force=not same)
            if message:
                self.say(message)
            app.check_design()
            if not same:
                app.events.emit(events.DESIGN_REPLACED)
                if st.show_costmap:
                    self._start_costmap()

    def load_layout(self, cells, design: Design | None = None, message: str = "") -> None:
        """Show a layout (a saved layout, a job's result, an import) of ``design`` (default:
        the current one) in the editor; its design becomes the session's."""
        with self.app.lock:
            design = design or self.app.state.design
            if design != self.app.state.design:
                self.set_design(design, cells, message=message)
                return
            layout = Layout(tuple(LayoutSpace(design).check(tuple(cells))), design.canvas)
            self._set_layout(layout, design)
            if message:
                self.say(message)

    def undo(self) -> None:
        with self.app.lock:
            entry = self.app.state.history.pop()
            if entry is None:
                self.say("Nothing to undo.")
                return
            design, cells = entry
            text = ",".join(map(str, cells))
            if design != self.app.state.design:
                self.set_design(design, cells, push=False,
                                message=f"Undid the last change: design '{design.name}', "
                                        f"layout {text}.")
                return
            self._set_layout(Layout(cells, design.canvas), design, push=False)
            self.say(f"Undid the last change: layout {text}.")

    def _set_layout(self, layout: Layout, design: Design, push: bool = True,
                    force: bool = False) -> None:
        st = self.app.state
        if layout.cells == st.layout.cells and design == st.design and not force:
            self.redraw_editor()
            return
        if push:
            st.history.push(st.design, st.layout.cells)
        st.layout = layout
        st.version += 1
        st.playing = False
        st.message = ""
        self.gui_message.content = ""
        self.redraw_editor()
        if self.app.view is not None:
            self.app.view.set_layout(layout)
        self.request_evaluation()
        self.placement.follow_layout()

    # -- evaluation ------------------------------------------------------------------------
    def request_evaluation(self) -> None:
        """Every person's F on the layout (one planner trial each, in the evaluation worker)."""
        app = self.app
        with app.lock:
            st = app.state
            st.evaluating = True
            key, design = st.key, st.design
            self.gui_effort.content = (f"Evaluating layout {','.join(map(str, st.layout.cells))}..."
                                       + (f"\n\nprevious: F = {st.evaluation.mean:.3f}"
                                          if st.evaluation is not None else ""))
            self.gui_measures.content = "Measures: evaluating the layout..."
            self.people.redraw_population()

        def job():
            return compute_people(design, key[1], key[2],
                                  scene_of=lambda person: app.scenes.of(design, person),
                                  blocks=app.blocks)

        app.eval_worker.submit(job, self._evaluation_done)

    def _evaluation_done(self, out: PeopleResult | Exception) -> None:
        app = self.app
        with app.lock:
            st = app.state
            if isinstance(out, Exception):
                st.evaluating = False
                st.evaluation_error = str(out)
                self.gui_effort.content = f"**Evaluation failed:** {out}"
                return
            if out.key != st.key:
                return             # a newer request is on its way
            st.evaluating = False
            st.population, st.results = out.population, out.results
            st.evaluation_key, st.evaluation_error = out.key, ""
            self.show_person()
            self._prefetch()

    def _prefetch(self) -> None:
        """While the designer looks at the result, the layouts of their likely next drags
        are simulated in the evaluation worker's idle time (``service.prefetch_jobs``); the
        next edit stops them within one segment, and so does a job, the cost map or the
        placement map, which they never run beside (under the lock)."""
        app, st = self.app, self.app.state
        if app.stopping.is_set() or app.job_manager.has_live() or not app.maps_idle():
            return
        design = st.design
        app.eval_worker.submit_idle(prefetch_jobs(
            design, st.layout, st.last_moved, st.seed, app.blocks,
            scene_of=lambda person: app.scenes.of(design, person),
            busy=lambda: app.job_manager.has_live() or not app.maps_idle()))

    def show_person(self) -> None:
        """The selected person's F, replay and cost map (under the lock)."""
        app, st = self.app, self.app.state
        self.people.redraw_population()
        if st.evaluation_key == st.key and st.results:
            out = st.results[min(st.person, len(st.results) - 1)]
            who = st.selected.name if len(st.design.people) > 1 else None
            self.gui_effort.content = effort_markdown(out, who)
            self.gui_measures.content = measures_markdown(out, st.design, st.selected, who)
            st.evaluation = out.evaluation
            if st.replay_user == "planner":
                app.player.set_replay(out.replay)
            else:
                app.player.request_replay(st.replay_user)
        if st.show_costmap and not self._costmap_shown():
            self._start_costmap()
        else:
            self.redraw_costmap()
        self.placement.redraw_map()

    # -- cost map --------------------------------------------------------------------------
    def _on_costmap_toggle(self, ev) -> None:
        app = self.app
        with app.lock:
            app.state.show_costmap = bool(ev.target.value)
            if app.state.show_costmap and not self._costmap_shown():
                self._start_costmap()
                return
            self.redraw_costmap()

    def _costmap_shown(self) -> bool:
        """Whether the cost map in the state is the design's for the selected person."""
        st = self.app.state
        return st.costmap is not None and st.costmap_design == st.design.task_hash \
            and st.costmap_body == body_of(st.selected)

    def _start_costmap(self) -> None:
        """Compute the selected person's cost map of the current design (under the lock)."""
        app = self.app
        design, seed, person = app.state.design, app.state.seed, app.state.selected
        self.gui_costmap_legend.content = (f"<small>Computing the cost map ({design.n_cells} "
                                           f"cells) for {person.name}...</small>")
        self.redraw_costmap()

        def job():
            return design.task_hash, body_of(person), costmap(
                "planner", trials=1, seed=seed, design=design, person=person,
                scene=app.scenes.of_costmap(design, person))

        app.costmap_worker.submit(job, self._costmap_done)

    def _costmap_done(self, out) -> None:
        with self.app.lock:
            st = self.app.state
            if isinstance(out, Exception):
                st.costmap_error = str(out)
                self.gui_costmap_legend.content = f"<small>Cost map failed: {out}</small>"
                return
            design_hash, body, cells = out
            if design_hash != st.design.task_hash or body != body_of(st.selected):
                return                 # the design or person changed; their map is on its way
            st.costmap, st.costmap_design, st.costmap_body = cells, design_hash, body
            self.redraw_costmap()

    def redraw_costmap(self) -> None:
        st, view = self.app.state, self.app.view
        if view is None:
            return
        cells = st.costmap if self._costmap_shown() else None
        rng = view.set_costmap(cells, st.show_costmap)
        if st.show_costmap and cells is not None:
            size = costmap_task(st.design).button_sizes[0]
            out = [c.cell for c in cells if c.effort_mean is None]
            who = f" for {st.selected.name}" if len(st.design.people) > 1 else ""
            reach = (f"<div>out of reach{who} (dark): {', '.join(map(str, out))}</div>"
                     if out else "")
            scale = "" if rng is None else (
                f"<div style='height:10px;background:{legend_css()}'></div>"
                f"<div style='display:flex;justify-content:space-between'><span>{rng[0]:.2f}"
                f"</span><span>{rng[1]:.2f}</span></div>")
            self.gui_costmap_legend.content = (
                f"<div style='font-size:0.8em'>F of one press from rest of a {size:.2f} m "
                f"button{who} (planner, 1 trial; {figure_note('F')}){scale}{reach}</div>")
        elif not st.show_costmap:
            self.gui_costmap_legend.content = ""

    # -- candidates (best layouts of finished jobs) ---------------------------------------
    def _on_job(self, job: Job) -> None:
        """A finished optimization's best layout joins the candidates."""
        if job.kind == "optimize" and job.status == "done" and job.best_layout is not None:
            try:
                self.add_candidate(job, config_design(job.config))
            except StudioError:
                pass                   # a row whose design cannot be read: no candidate

    def add_candidate(self, job: Job, design: Design) -> None:
        """Offer a finished optimization job's best layout (call under the lock)."""
        st = self.app.state
        cells = ",".join(map(str, job.best_layout))
        label = (f"job {job.id} {job.config.get('method')} on {design.name}: {cells} "
                 f"(F {job.best_effort:.3f})")
        if any(c.label == label for c in st.candidates):
            return
        st.candidates.insert(0, Candidate(label, tuple(job.best_layout), design, job.best_effort))
        self.gui_candidates.options = tuple(c.label for c in st.candidates)
        self.gui_candidates.value = label
        self.gui_load_candidate.disabled = False

    def load_candidate(self, label: str) -> bool:
        with self.app.lock:
            found = next((c for c in self.app.state.candidates if c.label == label), None)
            if found is None:
                self.say("No candidate layouts yet: run a job in the Jobs tab.")
                return False
        try:
            self.load_layout(found.cells, found.design, f"Loaded candidate {found.label}.")
        except StudioError as exc:
            with self.app.lock:
                self.say(f"Not loaded: {exc}", "error")
            return False
        return True


def effort_markdown(out: Result, person: str | None = None) -> str:
    """The editor's F (``person``: whose, when the design has several people): its unit,
    which way is better and what it can be compared with, then each F_i and time."""
    ev = out.evaluation
    rows = "\n".join(f"| {b.name} | {b.cell} | {b.mean:.3f} | "
                     + (f"{b.time_s:.2f} |" if b.time_s is not None else "- |")
                     for b in ev.per_button)
    ok = "every button pressed" if ev.success_rate == 1 else \
        f"**not every button was pressed** ({ev.press_rate:.0%} of presses)"
    rest = f" · rests {ev.rest_effort:.3f}" if ev.rest_effort else ""
    long = "".join(f"\n\n{line}" for line in endurance_lines(ev.endurance))
    return (f"### F = {ev.mean:.3f}\n"
            + (f"**{person}** · " if person else "") + f"F: {F_UNIT} · " +
            f"layout {','.join(map(str, ev.layout))} · {ev.user} user · 1 trial · seed {ev.seed} · "
            f"{ok} · {ev.completion_time_s:.2f} s{rest} (computed in {out.wall_s * 1e3:.0f} ms)"
            f"\n\n<small>{comparable_note(ev.user)}</small>"
            f"{long}\n\n| Button | Cell | F_i ({DIRECTION['F_i']}) | time (s, "
            f"{DIRECTION['time']}) |\n|---|---|---|---|\n{rows}")


def measures_markdown(out: Result, design: Design, person=None, who: str | None = None) -> str:
    """The measures beside F for the selected person (``studio.evaluate.comfort_measures``): the
    completion time of the trial, the neck excess and the reach excess, each with its unit
    and direction, then per button its neck pitch and yaw, their excess and its reach."""
    ev = out.evaluation
    m = measures(ev, design.canvas, person)
    rows = "\n".join(f"| {b.name} | {b.cell} | {c['neck_pitch_deg']:+.1f} | "
                     f"{c['neck_yaw_deg']:+.1f} | {c['neck_excess_deg']:.1f} | "
                     f"{c['reach_excess']:.3f} |"
                     for b, c in zip(ev.per_button, button_measures(design.canvas, ev.layout,
                                                                    person)))
    return ((f"**{who}** · " if who else "")
            + f"**completion time {m['time_s']:.2f} s** ({figure_note('completion time')}; "
            f"{ev.trials} trial{'s' if ev.trials != 1 else ''}) · "
            f"**neck excess {m['neck_excess_deg']:.1f}°** ({figure_note('neck excess')}) · "
            f"**reach excess {m['reach_excess']:.3f}** ({figure_note('reach excess')})"
            f"\n\n<small>0 inside the comfortable range. Neck: {NECK_SOURCE}. Reach: "
            f"{REACH_SOURCE}.</small>"
            "\n\n| Button | Cell | pitch (°, up +) | yaw (°, right +) | neck excess (°) | "
            f"reach excess |\n|---|---|---|---|---|---|\n{rows}")


def comparable_note(user: str) -> str:
    """What the F shown can be compared with."""
    return (f"F is comparable only with other layouts' F scored by the same simulated user "
            f"({user}), design and person; it is no absolute prediction of human fatigue. "
            "Terms: the Glossary folder at the bottom of the page.")
