"""The Jobs tab: start optimizations, watch every job (this server's and earlier ones), use results.

Jobs run in their own processes (``studio.app.jobs.JobManager``) and write their rows in
the store; a poller thread reaps finished processes and redraws one folder per job (the
newest ``JOB_ROWS``) from those rows, so a reload or a restart shows every job again.
A new job optimizes the session's design (its config carries the design; for a design
with [canvas] ranges and *Search placements too* ticked, every placement of its ranges)
and, for a design with people, the population figure under the People folder's objective. The methods
offered follow the design (``jobs.job_methods``): what can only fail (exhaustive search
over more layouts than it may enumerate) is not offered. A job's best layout loads on
the job's design.
"""

from __future__ import annotations

import traceback

import viser

from studio.app import events
from studio.app.jobs import (
    FINAL,
    config_design,
    config_design_name,
    design_config,
    elapsed_s,
    job_methods,
)
from studio.app.plots import PLOT_CONFIG
from studio.app.tabs.tab import Tab
from studio.design.design import Design
from studio.errors import StudioError
from studio.store import Job

JOB_ROWS = 8                  # newest jobs shown
FRONT_POINTS = 12             # front points a job row offers to load
POLL_S = 0.5                  # job table refresh
DEFAULT_METHOD = "random"
NO_METHODS = "(none runs here)"
BAR_COLORS = {"done": "green", "failed": "red", "cancelled": "gray", "interrupted": "orange"}
#: Each method in a sentence (docs/optimization.md has the details and default budgets).
METHOD_HELP = {
    "random": "tries feasible layouts drawn at random, each once (default 265); a baseline "
              "to beat.",
    "exhaustive": "simulates every feasible layout, so its best is the true optimum; offered "
                  "only where the layouts are few enough.",
    "bo": "Bayesian optimization with Ax: 15 random (Sobol) layouts, then a model of F picks "
          "each next layout where it expects the most improvement (default 265).",
    "rl": "the UI agent: a PPO policy learns where to put each button from the F of the "
          "layouts it tries (default 2,500, or 800 on longer tasks).",
    "heuristic": "a cost map of one press per cell, then the most used button to the "
                 "cheapest cell, then local search among the allowed cells (default 265).",
}


class JobsTab(Tab):
    title = "Jobs"
    icon = viser.Icon.CPU

    def __init__(self, app):
        super().__init__(app)
        app.events.on(events.JOB_STARTED, self.refresh)
        app.events.on(events.OBJECTIVE_CHANGED, self.redraw_methods)
        self.rows: dict[int, dict] = {}          # job id -> its GUI handles
        self.shown: dict[int, tuple] = {}        # job id -> what its row shows now

    # -- GUI -------------------------------------------------------------------------------
    def build(self, gui) -> None:
        with gui.add_folder("New job"):
            self.gui_design = gui.add_markdown("")
            self.gui_method = gui.add_dropdown(
                "Method", (DEFAULT_METHOD,), initial_value=DEFAULT_METHOD,
                hint="the search methods that run on this design; each is explained below")
            self.gui_method.on_update(lambda ev: self.redraw_method_help())
            self.gui_method_help = gui.add_markdown("")
            self.gui_budget = gui.add_number("Budget (0 = default)", 0, min=0, step=1,
                                             hint="number of layout evaluations")
            self.gui_objectives = gui.add_text(
                "Front of (optional)", "",
                hint="e.g. effort,time or effort,time,neck: the job also finds the Pareto "
                     "front of these measures (exhaustive or bo; all lower is better)")
            self.gui_placements = gui.add_checkbox(
                "Search placements too", True, visible=False,
                hint="the design's [canvas] ranges leave the panel's placement open: search "
                     "where it floats and where its buttons go together (off: only the "
                     "placement in use)")
            self.gui_placements.on_update(lambda ev: self.redraw_methods())
            self.gui_start = gui.add_button("Start job", icon=viser.Icon.PLAYER_PLAY)
            self.gui_start.on_click(lambda ev: self.start_job())
            self.gui_message = gui.add_markdown("")
        self.gui_jobs = gui.add_folder("Jobs (newest first)")
        self.redraw_methods()

    def job_design(self) -> Design:
        """What a new job optimizes: the session's design, or, for a design with [canvas]
        ranges and *Search placements too* ticked, the ranged design (every placement)."""
        st = self.app.state
        return st.ranged if st.ranged is not None and self.gui_placements.value else st.design

    def redraw_methods(self, methods: tuple[str, ...] | None = None) -> None:
        """The design and its methods (``job_methods``, or as given: the design worker
        finds them for the session's design); keeps the chosen method if it runs on the
        design."""
        ranged = self.app.state.ranged is not None
        self.gui_placements.visible = ranged
        design = self.job_design()
        if design is not self.app.state.design:
            methods = None                   # the worker's are of the placed design
        methods = (job_methods(design) if methods is None else methods) or (NO_METHODS,)
        current = self.gui_method.value
        self.gui_method.options = methods
        self.gui_method.value = current if current in methods else methods[0]
        where = (f", over its {len(design.placements())} placements" if design.placement_ranges
                 else "")
        self.gui_design.content = (f"Optimizes design **{design.name}** ({design.n_buttons} "
                                   f"buttons{where}) with the planner user, seed 0"
                                   + population_line(design, self.app.state.objective) + ".")
        self.redraw_method_help()

    def redraw_method_help(self) -> None:
        """What the chosen method does, and the others in a line each."""
        chosen = self.gui_method.value
        others = [m for m in self.gui_method.options if m in METHOD_HELP and m != chosen]
        self.gui_method_help.content = (
            (f"**{chosen}**: {METHOD_HELP[chosen]}" if chosen in METHOD_HELP else "")
            + ("\n\n<small>" + " · ".join(f"**{m}**: {METHOD_HELP[m]}" for m in others)
               + "</small>" if others else ""))

    def ready(self) -> None:
        self.refresh()

    # -- starting --------------------------------------------------------------------------
    def start_job(self, method: str | None = None, budget: int | None = None,
                  trials: int = 1, design: Design | None = None,
                  objective: str | None = None, objectives: str | None = None) -> int | None:
        """Start an optimization job on ``design`` (default: the session's) with the planner
        user, seed 0, minimizing the population figure under ``objective`` (default: the
        People folder's); ``objectives`` (default: the *Front of* field), e.g.
        'effort,time': the job also finds their Pareto front. None (and a message) if
        refused."""
        from studio.optimize.pareto import ObjectivesError, parse_objectives
        method = method or self.gui_method.value
        design = design or self.job_design()
        objective = objective or self.app.state.objective
        if budget is None:
            budget = int(self.gui_budget.value) or None
        config = {"method": method, "user": "planner", "budget": budget, "trials": trials,
                  "seed": 0, "objective": objective, **design_config(design)}
        text = (self.gui_objectives.value if objectives is None else objectives).strip()
        if text:
            try:
                config["objectives"] = list(parse_objectives(text))
            except ObjectivesError as exc:
                self.gui_message.content = f"**Could not start:** {exc}"
                return None
        try:
            job_id = self.app.job_manager.start("optimize", config)
        except StudioError as exc:
            self.gui_message.content = f"**Could not start:** {exc}"
            return None
        self.gui_message.content = f"Started job {job_id}: {method} on design '{design.name}'" + \
            (f", budget {budget}" if budget else "") + "."
        self.refresh()
        return job_id

    # -- the job table ---------------------------------------------------------------------
    def poll_loop(self) -> None:
        """The poller thread: reap job processes and redraw the rows until the studio stops."""
        while not self.app.stopping.wait(POLL_S):
            try:
                self.app.job_manager.reap()
                self.refresh()
            except Exception:
                traceback.print_exc()

    def refresh(self) -> None:
        """Redraw the rows of the newest jobs from the store (only those that changed)."""
        app = self.app
        gui = app.server.gui
        with app.lock:
            jobs = app.store.list_jobs()[:JOB_ROWS]
            keep = {j.id for j in jobs}
            for jid in list(self.rows):
                if jid not in keep:
                    self.rows.pop(jid)["folder"].remove()
                    self.shown.pop(jid, None)
            for job in reversed(jobs):      # create oldest first so the newest ends on top
                row = self.rows.get(job.id)
                if row is None:
                    with self.gui_jobs:
                        folder = gui.add_folder(job_title(job), order=-job.id)
                    with folder:
                        bar = gui.add_progress_bar(0.0, animated=False)
                        md = gui.add_markdown("")
                        group = gui.add_button_group("Actions", ("Cancel", "Load best",
                                                                 "Save best"))
                    group.on_click(self._job_action(job.id))
                    row = {"folder": folder, "bar": bar, "md": md, "group": group}
                    self.rows[job.id] = row
                live = app.job_manager.is_live(job.id)
                snap = (job.status, round(job.progress, 3), job.best_effort, job.best_layout,
                        job.error, live, int(elapsed_s(job)))
                if self.shown.get(job.id) == snap:
                    continue
                row["folder"].label = job_title(job)
                row["bar"].value = 100.0 * job.progress
                row["bar"].animated = job.status == "running"
                row["bar"].color = BAR_COLORS.get(job.status, "blue")
                row["md"].content = job_markdown(job)
                actions = (("Cancel",) if live and job.status not in FINAL else ()) + \
                    (("Load best", "Save best") if job.best_layout is not None else ())
                if actions:
                    row["group"].options = actions
                row["group"].visible = bool(actions)
                self.shown[job.id] = snap       # after the row: whoever sees it sees the row
                app.events.emit(events.JOB_SHOWN, job=job)
                if (job.kind == "optimize" and job.status == "done"
                        and (job.result or {}).get("front") and "front" not in row):
                    self._add_front(row, job)

    def _add_front(self, row: dict, job: Job) -> None:
        """A done job with a Pareto front (``optimize --objectives``): its front plotted by
        its first two measures, and one button per point that loads the point's layout."""
        gui = self.app.server.gui
        front = job.result["front"][:FRONT_POINTS]
        labels = tuple(front_label(p, i) for i, p in enumerate(front))
        with row["folder"]:
            row["front_plot"] = gui.add_plotly(front_figure(job.result), aspect=0.8,
                                               config=PLOT_CONFIG)
            group = gui.add_button_group("Front", labels,
                                         hint="load this point of the front's layout into "
                                              "the Layout tab")
        group.on_click(lambda ev: self.load_front_point(job.id, labels.index(ev.target.value)))
        row["front"] = group

    def load_front_point(self, job_id: int, index: int) -> bool:
        """Show point ``index`` of a job's Pareto front (its layout, on the job's design at
        the point's placement) in the Layout tab."""
        job = self.app.store.get_job(job_id)
        front = (job.result or {}).get("front") or []
        if not 0 <= index < len(front):
            self.gui_message.content = f"Job {job_id} has no front point {index + 1}."
            return False
        p = front[index]
        cells = tuple(int(c) for c in p["layout"])
        try:
            design = config_design(job.config)
            if p.get("placement") and design.placement_ranges:
                design = design.at(p["placement"])
            text = ",".join(map(str, cells))
            self.app.editor.load_layout(cells, design, f"Loaded point {index + 1} of job "
                                                            f"{job_id}'s front: {text}.")
        except StudioError as exc:
            self.gui_message.content = f"**Not loaded:** {exc}"
            return False
        self.gui_message.content = (f"Loaded job {job_id}'s front point {index + 1}, layout "
                                    f"{text}, into the Layout tab.")
        return True

    def _job_action(self, job_id: int):
        def cb(ev) -> None:
            action = ev.target.value
            if action == "Cancel":
                self.cancel_job(job_id)
            elif action == "Load best":
                self.load_job_result(job_id)
            else:
                self.save_job_result(job_id)
        return cb

    # -- actions ---------------------------------------------------------------------------
    def cancel_job(self, job_id: int) -> None:
        if self.app.job_manager.cancel(job_id):
            self.gui_message.content = (f"Cancelling job {job_id} (it stops after the current "
                                        "evaluation).")
        else:
            self.gui_message.content = f"Job {job_id} is not running in this server."

    def _job_layout(self, job_id: int) -> tuple[tuple[int, ...], Design] | None:
        job = self.app.store.get_job(job_id)
        if job.best_layout is None:
            self.gui_message.content = f"Job {job_id} has no layout yet."
            return None
        try:
            design = config_design(job.config)
            placement = (job.result or {}).get("placement")
            if placement and design.placement_ranges:   # a search over placements: its best
                design = design.at(placement)
            return tuple(job.best_layout), design
        except StudioError as exc:
            self.gui_message.content = f"**Job {job_id}'s design cannot be read:** {exc}"
            return None

    def load_job_result(self, job_id: int) -> bool:
        """Show a job's best layout on its design in the Layout tab."""
        found = self._job_layout(job_id)
        if found is None:
            return False
        cells, design = found
        text = ",".join(map(str, cells))
        try:
            self.app.editor.load_layout(cells, design, f"Loaded the best layout of job "
                                                            f"{job_id}: {text}.")
        except StudioError as exc:
            self.gui_message.content = f"**Not loaded:** {exc}"
            return False
        self.gui_message.content = f"Loaded job {job_id}'s layout {text} into the Layout tab."
        return True

    def save_job_result(self, job_id: int) -> None:
        """Save a job's best layout, on its design, as 'job <id> <method>' (the same each time)."""
        found = self._job_layout(job_id)
        if found is None:
            return
        cells, design = found
        job = self.app.store.get_job(job_id)
        name = f"job {job_id} {job.config.get('method', job.kind)}"
        self.app.store.save_layout(name, cells, design, f"best layout of job {job_id}, "
                                                        f"F = {job.best_effort:.3f}")
        self.gui_message.content = f"Saved job {job_id}'s layout as '{name}' (Saved layouts)."
        self.app.events.emit(events.LAYOUTS_SAVED)


def population_line(design: Design, objective: str) -> str:
    """', for its 3 people (objective worst: the worst-off person's F)', or '' for one."""
    n = len(design.people)
    if n == 1 and design.people[0].is_default_body:
        return ""
    what = "the worst-off person's F" if objective == "worst" else "share-weighted mean F"
    return f", for its {n} {'people' if n > 1 else 'person'} (objective {objective}: {what})"


def job_title(job: Job) -> str:
    what = job.config.get("method", job.kind) if job.kind == "optimize" else job.kind
    return f"#{job.id} {what} · {job.status}"


def job_markdown(job: Job) -> str:
    parts = [f"**{job.status}** · {100 * job.progress:.0f}% · {elapsed_s(job):.1f} s"]
    stage = (job.result or {}).get("stage")
    if job.status == "running" and job.progress == 0 and stage:
        parts.append(f"{stage}...")         # what it does before its first evaluation
    cfg = job.config
    if job.kind == "optimize":
        parts.append(f"design {config_design_name(cfg)}, budget {cfg.get('budget') or 'default'}"
                     + (f", objective {cfg['objective']}" if "objective" in cfg else ""))
    else:
        parts.append(f"design {config_design_name(cfg)}, {len(cfg.get('layouts', []))} layouts, "
                     f"{cfg.get('trials')} trials")
    if job.best_layout is not None:
        parts.append(f"best F = {job.best_effort:.3f} at {','.join(map(str, job.best_layout))}")
    if job.result and job.kind == "optimize" and "evaluations" in job.result:
        parts.append(f"{job.result['evaluations']} evaluations in {job.result.get('wall_s', 0):.1f} s")
    if job.error:
        parts.append(f"error: {job.error}")
    if job.status == "interrupted":
        parts.append("cut off by a server stop; start it again to redo it")
    return " · ".join(parts)


_MEASURE_KEYS = {"effort": "effort", "time": "time_s", "neck": "neck_excess_deg",
                 "reach": "reach_excess"}
_AXIS_TITLES = {"effort": "effort (the job's --effort measure)", "time": "completion time (s)",
                "neck": "neck excess (degrees)", "reach": "reach excess (of arm length)"}


def front_label(point: dict, index: int) -> str:
    """A front point's button: its number and layout."""
    return f"{index + 1}: " + ",".join(map(str, point["layout"]))


def front_figure(result: dict):
    """The job's front by its first two objectives (all lower is better), each point
    numbered as its button."""
    import plotly.graph_objects as go

    x_key, y_key = (result.get("objectives") or ["effort", "time"])[:2]
    front = result["front"]
    xs = [p["measures"][_MEASURE_KEYS[x_key]] for p in front]
    ys = [p["measures"][_MEASURE_KEYS[y_key]] for p in front]
    fig = go.Figure(go.Scatter(x=xs, y=ys, mode="markers+text",
                               text=[str(i + 1) for i in range(len(front))],
                               textposition="top center",
                               hovertext=[",".join(map(str, p["layout"])) for p in front]))
    fig.update_layout(title=dict(text="Pareto front (lower is better on both axes)",
                                 font=dict(size=12)),
                      xaxis_title=_AXIS_TITLES[x_key], yaxis_title=_AXIS_TITLES[y_key],
                      margin=dict(l=60, r=20, t=56, b=44), showlegend=False)
    return fig
