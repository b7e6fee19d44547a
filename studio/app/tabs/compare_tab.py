"""The Compare tab: saved layouts of the session's design over paired trials, and the report.

The layouts compared are the saved layouts of the session's task (its canvas, buttons,
sequences and constraints: ``Design.task_hash``, whoever they were saved with), run on
the session's design with its people: a design with several people is compared over its
population (every person on the same seeds, ``compare_layouts``) under the People
folder's objective, and the table names each layout's worst-off person.

Friedman over all layouts, Wilcoxon per pair (Holm-corrected), a table and a box plot
of F per trial. The comparison runs as a 'compare' job on the design (progress in the
Jobs tab); the latest finished one is shown again after a restart. "Make report" runs a
'report' job on the layouts of the comparison on screen (``studio.evaluate.report``: the same
page as ``python -m studio report``); once it is written, "Download report" sends it.
"""

from __future__ import annotations

from pathlib import Path

import viser

from studio.app import events
from studio.app.download import offer, where
from studio.app.jobs import FINAL, config_design, config_design_name, design_config
from studio.app.plots import PLOT_CONFIG, TOOLBAR_PX, empty_figure
from studio.app.tabs.tab import Tab, error_markdown
from studio.errors import StudioError
from studio.evaluate.result_plots import comparison_box_figure
from studio.glossary import COMPARABLE, DIRECTION, figure_note
from studio.store import Job, StoreError

DEFAULT_TRIALS = 10
COSTMAP_TRIALS = 3            # the report's cost map: trials per cell (as `studio report`)


class CompareTab(Tab):
    title = "Compare"
    icon = viser.Icon.CHART_BAR

    def __init__(self, app):
        super().__init__(app)
        app.events.on(events.LAYOUTS_SAVED, lambda select=None: self.redraw_layouts())
        app.events.on(events.DESIGN_REPLACED, self.redraw_layouts)
        app.events.on(events.OBJECTIVE_CHANGED, self.redraw_layouts)
        app.events.on(events.JOB_SHOWN, self._on_job)
        self.boxes: dict[str, object] = {}      # saved layout name -> its checkbox
        self.shown: int | None = None           # the comparison job on screen
        self.report: Job | None = None          # the last finished report job
        self._tasks: dict[str, str | None] = {}  # design hash -> its task_hash

    # -- GUI -------------------------------------------------------------------------------
    def build(self, gui) -> None:
        self.gui_intro = gui.add_markdown("")
        self.gui_layouts = gui.add_folder("Saved layouts of this design")
        self.gui_trials = gui.add_number("Trials", DEFAULT_TRIALS, min=2, max=200, step=1)
        self.gui_compare = gui.add_button("Compare", icon=viser.Icon.CHART_BAR)
        self.gui_compare.on_click(lambda ev: self.start_compare())
        self.gui_result = gui.add_markdown("")
        self.gui_box = gui.add_plotly(empty_figure("box plot appears after a comparison"),
                                      aspect=0.8, config=PLOT_CONFIG)
        with gui.add_folder("Report"):
            self.gui_make_report = gui.add_button(
                "Make report", icon=viser.Icon.FILE_DESCRIPTION, disabled=True,
                hint="one HTML file with the design, the layouts, the comparison, the box "
                     "plots, the cost map and how it was computed (python -m studio report)")
            self.gui_make_report.on_click(lambda ev: self.start_report())
            self.gui_download = gui.add_button("Download report", icon=viser.Icon.DOWNLOAD,
                                               visible=False)
            self.gui_download.on_click(lambda ev: self.download_report(ev.client))
            self.gui_report = gui.add_markdown("")

    def ready(self) -> None:
        done = [j for j in self.app.store.list_jobs() if j.kind == "compare" and j.status == "done"]
        if done:
            self.app.state.compare_job = done[0].id
            self.show(done[0])
        reports = [j for j in self.app.store.list_jobs() if j.kind == "report" and j.status == "done"]
        if reports:
            self.report_done(reports[0])
        self.redraw_layouts()

    def redraw_layouts(self) -> None:
        """One checkbox per saved layout of the session's design (called when saved layouts
        or the design change)."""
        app = self.app
        gui = app.server.gui
        with app.lock:
            design = app.state.design
            layouts = [d for d in app.store.list_layouts() if self._task_of(d) == design.task_hash]
            names = {d.name for d in layouts}
            for name in list(self.boxes):
                if name not in names:
                    self.boxes.pop(name).remove()
            for d in reversed(layouts):
                label = box_label(d)
                if d.name not in self.boxes:
                    with self.gui_layouts:
                        self.boxes[d.name] = gui.add_checkbox(label, False)
                elif self.boxes[d.name].label != label:      # replaced under its name
                    self.boxes[d.name].label = label
            n = len(design.people)
            who = (f" for its {n} people (objective {app.state.objective})" if n > 1 else "")
            self.gui_intro.content = (
                f"Tick two or more saved layouts of design **{design.name}** and compare them"
                f"{who} over paired trials: Friedman over all, Wilcoxon per pair (Holm).")

    def _task_of(self, saved) -> str | None:
        """The task_hash of a saved layout's design (None if the store cannot read it)."""
        if saved.design not in self._tasks:
            try:
                self._tasks[saved.design] = self.app.store.get_design(saved.design).design().task_hash
            except StudioError:
                self._tasks[saved.design] = None
        return self._tasks[saved.design]

    # -- comparing -------------------------------------------------------------------------
    def start_compare(self, names: list[str] | None = None, trials: int | None = None) -> int | None:
        """Compare the ticked (or named) saved layouts; the job's id, or None and a message."""
        app = self.app
        if names is None:
            names = [n for n, box in self.boxes.items() if box.value]
        trials = int(trials or self.gui_trials.value)
        try:
            saved = [app.store.get_layout(n) for n in names]
        except StoreError as exc:
            self.gui_result.content = f"**Could not compare:** {exc}"
            return None
        if len(saved) < 2:
            self.gui_result.content = "**Pick at least two saved layouts to compare.**"
            return None
        with app.lock:
            design, objective = app.state.design, app.state.objective
        if any(self._task_of(d) != design.task_hash for d in saved):
            self.gui_result.content = ("**The layouts are on different designs**; compare "
                                       f"layouts of the session's design '{design.name}'.")
            return None
        layouts = [list(d.layout) for d in saved]
        if len({tuple(x) for x in layouts}) < len(layouts):
            self.gui_result.content = ("**Two of the saved layouts are the same layout**; pick "
                                       "distinct layouts.")
            return None
        try:
            config = {"layouts": layouts, "names": [d.name for d in saved], "user": "planner",
                      "trials": trials, "seed": 0, "objective": objective,
                      **design_config(design)}
            job_id = app.job_manager.start("compare", config)
        except StudioError as exc:
            self.gui_result.content = f"**Could not compare:** {exc}"
            return None
        with app.lock:
            app.state.compare_job = job_id
        self.gui_result.content = (f"Comparing {', '.join(config['names'])} on design "
                                   f"'{design.name}' over {trials} trials (job {job_id}; "
                                   "progress in the Jobs tab)...")
        app.events.emit(events.JOB_STARTED)
        return job_id

    def _on_job(self, job: Job) -> None:
        """A job's row changed: a finished comparison or report is shown here."""
        if job.kind == "compare" and job.status == "done":
            self.job_done(job)
        if job.kind == "report" and job.status in FINAL:
            self.report_done(job)

    def job_done(self, job: Job) -> None:
        """A comparison job finished (the Jobs tab's poller): show it if it is the one asked for."""
        if job.id == self.app.state.compare_job and self.shown != job.id:
            self.show(job)

    def show(self, job: Job) -> None:
        res = job.result or {}
        layouts = res.get("layouts", [])
        names = res.get("names") or [",".join(map(str, x["layout"])) for x in layouts]
        lines = [f"**Comparison (job {job.id})**: {res.get('trials')} paired trials, "
                 f"{res.get('user')} user, design {config_design_name(job.config)}; lower F is better",
                 "", f"<small>F: {figure_note('F')}; {COMPARABLE} (here: every layout on the "
                 "same seeded trials). SD: the spread of F over the trials. Success: "
                 f"{figure_note('success')}.</small>"]
        people = "objective" in res            # compared over the design's people
        if people:
            who = ", ".join(res.get("sample", {}).get("people", []))
            lines.append(f"over its people ({who}); F is the population's, objective "
                         f"**{res['objective']}**")
        lines += ["", f"| Layout | Cells | Mean F ({DIRECTION['F']}) | SD | Success "
                  f"({DIRECTION['success']}) |" + (" Worst-off |" if people else ""),
                  "|---|---|---|---|---|" + ("---|" if people else "")]
        for n, x in zip(names, layouts):
            e = x["effort"]
            worst = x.get("population", {})
            lines.append(f"| {n} | {','.join(map(str, x['layout']))} | {e['mean']:.3f} | "
                         f"{e['std']:.3f} | {x['success_rate']:.0%} |"
                         + (f" {worst.get('worst_person')} ({worst.get('worst', 0):.3f}) |"
                            if people else ""))
        verdicts = [v["sentence"] for v in res.get("verdicts", [])]
        if verdicts:
            lines += ["", "**In words:** " + "; ".join(verdicts) + "."]
        f = res.get("friedman", {})
        lines.append("")
        if f.get("chi2") is None:
            lines.append(f"Friedman: not defined ({f.get('note')})")
        else:
            lines.append(f"Friedman chi2({f.get('df')}) = {f['chi2']:.3f}, p = {fmt_p(f.get('p'))}")
        lines += ["", "| A | B | mean A-B (F; below 0: A is less tiring) | p (Holm) | "
                  "significant |", "|---|---|---|---|---|"]
        for w in res.get("wilcoxon", []):
            lines.append(f"| {','.join(map(str, w['a']))} | {','.join(map(str, w['b']))} | "
                         f"{w['mean_diff']:.3f} | {fmt_p(w.get('p_holm'))} | "
                         f"{'yes' if w.get('significant') else 'no'} |")
        self.gui_result.content = "\n".join(lines)
        self.gui_box.figure = comparison_box_figure(res, names, top=TOOLBAR_PX + 60)
        self.shown = job.id
        self.gui_make_report.disabled = False

    # -- the report ------------------------------------------------------------------------
    def start_report(self, job_id: int | None = None,
                     costmap_trials: int = COSTMAP_TRIALS) -> int | None:
        """A report job on the layouts of a comparison (default: the one on screen), with
        its trials and seed; ``costmap_trials`` per cell of the cost map."""
        app = self.app
        job_id = self.shown if job_id is None else job_id
        if job_id is None:
            self.gui_report.content = error_markdown("Compare two or more layouts first; the "
                                                     "report shows that comparison.")
            return None
        try:
            job = app.store.get_job(job_id)
            cfg = job.config
            config = {"layouts": cfg["layouts"], "names": cfg.get("names"),
                      "user": cfg.get("user", "planner"), "trials": int(cfg.get("trials", 10)),
                      "seed": int(cfg.get("seed", 0)), "costmap_trials": int(costmap_trials),
                      "objective": cfg.get("objective", "mean"),
                      **design_config(config_design(cfg))}
            report_id = app.job_manager.start("report", config)
        except (StudioError, KeyError) as exc:
            self.gui_report.content = error_markdown(f"Could not make the report: {exc}")
            return None
        with app.lock:
            app.state.report_job = report_id
            self.gui_download.visible = False
        self.gui_report.content = (f"Making the report of comparison {job_id} (job {report_id}; "
                                   "progress in the Jobs tab)...")
        app.events.emit(events.JOB_STARTED)
        return report_id

    def report_done(self, job: Job) -> None:
        """A report job ended (the Jobs tab's poller)."""
        if self.report is not None and self.report.id == job.id:
            return
        if job.status != "done":
            if job.id == self.app.state.report_job:
                self.gui_report.content = error_markdown(
                    f"The report (job {job.id}) {job.status}" + (f": {job.error}" if job.error
                                                                  else "."))
            return
        path = Path((job.result or {}).get("path", ""))
        if not path.is_file():
            return
        self.report = job
        size = (job.result or {}).get("bytes", path.stat().st_size)
        self.gui_report.content = (f"Report of {', '.join(job.config.get('names') or [])} "
                                   f"(job {job.id}, {size / 1e6:.1f} MB): {path}")
        self.gui_download.visible = True

    def download_report(self, client=None) -> Path | None:
        """Send the last report to the browser that asked (its path, or None if none)."""
        if self.report is None:
            self.gui_report.content = error_markdown("No report yet: make one first.")
            return None
        path = Path(self.report.result["path"])
        offer(client, path)
        self.gui_report.content = (f"Report of {', '.join(self.report.config.get('names') or [])}"
                                   f" (job {self.report.id}): {where(path, client)}.")
        return path


def box_label(saved) -> str:
    """A saved layout's checkbox: its name and its cells as saved now."""
    return f"{saved.name} ({','.join(map(str, saved.layout))})"


def fmt_p(p) -> str:
    if p is None:
        return "-"
    return "<0.0001" if p < 1e-4 else f"{p:.4f}"
