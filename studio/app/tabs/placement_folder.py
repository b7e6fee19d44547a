"""The Placement folder of the Layout tab: where the panel floats, for a design whose
``[canvas]`` has ranges.

A design with ranges (``Design.ranges``: ``distance``, ``up``, ``right``, ``tilt`` as
``{min, max, step}``) is worked on at one placement at a time: the session's design is
the ranged design ``at`` the chosen placement (a canvas that is fixed), and the ranged
design is kept in ``StudioState.ranged``. One dropdown per ranged key picks its grid value;
a choice is a design change (``LayoutTab.set_design``): the canvas moves in the 3D view,
the layout is evaluated there, jobs and saved layouts take that placement, and Undo walks
back. The Design tab's form edits the ranged design itself (each placement key fixed or a
range): a form edit keeps the placement in use where the new ranges still hold it, turning
every key back to a fixed value ends the ranges, and the folder hides.

*Placement map overlay* answers "where should this panel float?" in the 3D view: the
layout's F at every placement (``studio.evaluate.placement.placement_map``: one planner
trial each, the session's seed, every person), drawn as a sphere at each candidate canvas
centre coloured by the selected person's F (grey where a press failed). It is computed in
its own worker when shown and again after a layout change.
"""

from __future__ import annotations

from studio.app.view import eye_point
from studio.design.design import PLACEMENT_KEYS, Design, DesignError
from studio.evaluate.placement import placement_map
from studio.glossary import PLACEMENT_UNITS, figure_note
from studio.sim.scene import canvas_frame

LABELS = {"distance": "Distance (m)", "up": "Up (m)", "right": "Right (m)",
          "tilt": "Tilt (deg)"}
HINTS = {"distance": "canvas centre in front of the eyes, metres",
         "up": "canvas centre above the eyes, metres (negative: below)",
         "right": "canvas centre to the user's right, metres (negative: left)",
         "tilt": "top edge away from the user, degrees"}


def placement_words(placement: dict[str, float]) -> str:
    """'distance 0.58 m, up -0.10 m'."""
    return ", ".join(f"{k} {v:+.2f} {PLACEMENT_UNITS[k]}" if k != "distance" else f"{k} {v:.2f} m"
                     for k, v in placement.items())


def placed(design: Design, ranged: Design | None,
           keep: dict[str, float] | None = None) -> tuple[Design, Design | None]:
    """(the design to work on, the ranged design it is a placement of, or None).

    A design with ranges is worked on at its default placement, or at ``keep`` (the
    placement in use, for an edit of the ranges in the Design tab) where its ranges hold
    it (a key no longer ranged is dropped, one off the new grid takes its middle); one that
    is a placement of ``ranged`` (the session's ranged design) keeps it; any other ends it."""
    if design.ranges:
        grids = design.placement_ranges
        kept = {k: v for k, v in (keep or {}).items()
                if k in grids and any(abs(g - v) <= 1e-9 for g in grids[k])}
        return design.at(kept), design
    if ranged is not None and design.placed:
        try:
            if ranged.at(dict(design.placed)) == design:
                return design, ranged
        except DesignError:
            pass
    return design, None


class PlacementFolder:
    """The Placement folder's handles, inside the Layout tab (``tab``)."""

    def __init__(self, tab):
        self.tab = tab
        self.app = tab.app
        self._drawn: tuple | None = None     # (map key, person, eye scene) on the view now

    def build(self, gui) -> None:
        self.gui_folder = gui.add_folder("Placement", visible=False)
        with self.gui_folder:
            self.gui_note = gui.add_markdown("")
            self.gui_keys = {}
            for key in PLACEMENT_KEYS:
                dd = gui.add_dropdown(LABELS[key], ("0",), hint=HINTS[key], visible=False)
                dd.on_update(self._on_choice)
                self.gui_keys[key] = dd
            self.gui_map = gui.add_checkbox(
                "Placement map overlay", False,
                hint="this layout's F at every placement (one planner trial each), a sphere "
                     f"at each canvas centre; {figure_note('F')}")
            self.gui_map.on_update(self._on_map_toggle)
            self.gui_map_legend = gui.add_markdown("")

    def _on_choice(self, ev) -> None:
        if ev.client is None:       # our own update of the dropdown
            return
        with self.app.lock:
            ranged = self.app.state.ranged
            if ranged is None:
                return
            chosen = {k: float(dd.value) for k, dd in self.gui_keys.items()
                      if k in ranged.placement_ranges}
        self.choose(chosen)

    def choose(self, placement: dict[str, float]) -> None:
        """Put the canvas at ``placement`` ({key: value} on the ranges' grids; keys left out
        keep their value); a value off the grid is refused with its one line."""
        app = self.app
        with app.lock:
            st = app.state
            if st.ranged is None:
                self.tab.say("Refused: this design's canvas is fixed; give [canvas] distance, "
                             "up, right or tilt as { min, max, step } to choose where it "
                             "floats.", "error")
                return
            try:
                design = st.ranged.at({**st.design.placement, **placement})
            except DesignError as exc:
                self.tab.say(f"Refused: {exc}.", "error")
                self.redraw()
                return
            self.tab.set_design(design, message="Canvas placed at "
                                f"{placement_words(design.placement)}.")

    def redraw(self) -> None:
        """The folder as the state has it: hidden for a fixed canvas (under the lock)."""
        st = self.app.state
        ranged = st.ranged
        self.gui_folder.visible = ranged is not None
        if ranged is None:
            return
        grids = ranged.placement_ranges
        now = st.design.placement
        n = len(ranged.placements())
        self.gui_note.content = (f"Where the panel floats: {n} placements of design "
                                 f"'{ranged.name}'; now {placement_words(now)}. F is compared "
                                 "between placements of the same layout and person.")
        for key, dd in self.gui_keys.items():
            dd.visible = key in grids
            if key in grids:
                dd.options = tuple(f"{v:g}" for v in grids[key])
                dd.value = f"{now[key]:g}"

    # -- the placement map overlay -----------------------------------------------------------
    def _map_key(self) -> tuple | None:
        st = self.app.state
        return None if st.ranged is None else (st.ranged.hash, st.layout.cells, st.seed)

    def _on_map_toggle(self, ev) -> None:
        with self.app.lock:
            self.app.state.show_placement_map = bool(ev.target.value)
            self.follow_layout()

    def follow_layout(self) -> None:
        """Map the layout on screen if the overlay is shown and its map is not there yet,
        then draw what there is (under the lock)."""
        st = self.app.state
        if st.show_placement_map and st.ranged is not None \
                and st.placement_map_key != self._map_key():
            self._start_map()
        self.redraw_map()

    def _start_map(self) -> None:
        app, st = self.app, self.app.state
        key, ranged, cells, seed = self._map_key(), st.ranged, st.layout.cells, st.seed
        self.gui_map_legend.content = (f"<small>Mapping layout {','.join(map(str, cells))} at "
                                       f"{len(ranged.placements())} placements...</small>")

        def job():
            return key, placement_map(cells, ranged, "planner", trials=1, seed=seed)

        app.placement_worker.submit(job, self._map_done)

    def _map_done(self, out) -> None:
        with self.app.lock:
            if isinstance(out, Exception):
                self.gui_map_legend.content = f"<small>Placement map failed: {out}</small>"
                return
            key, pmap = out
            if key != self._map_key():
                return                # the layout changed; its map is on its way
            st = self.app.state
            st.placement_map, st.placement_map_key = pmap, key
            self.redraw_map()

    def redraw_map(self) -> None:
        """The overlay for the selected person, or none (under the lock)."""
        app, st = self.app, self.app.state
        if app.view is None:
            return
        current = st.placement_map is not None and st.placement_map_key == self._map_key()
        if not (st.show_placement_map and current):
            app.view.set_placement_marks(None)
            self._drawn = None
            if not st.show_placement_map:
                self.gui_map_legend.content = ""
            return
        pmap, person = st.placement_map, st.person
        scene = app.drawing.scene if app.drawing is not None else app.scene
        drawn = (st.placement_map_key, person, scene.hash)
        if drawn == self._drawn:
            return                   # every evaluation redraws: the overlay is there already
        self._drawn = drawn
        eye = eye_point(scene)
        marks, rows = [], []
        for placement, pop in zip(pmap.placements, pmap.pops):
            ev = pop.people[min(person, len(pop.people) - 1)].evaluation
            f = ev.mean if ev.success_rate >= 1.0 else None
            centre = canvas_frame(eye, st.ranged.at(placement).canvas).centre
            marks.append((centre, f))
            rows.append((f, placement))
        app.view.set_placement_marks(marks)
        made = [r for r in rows if r[0] is not None]
        who = st.selected.name
        if not made:
            self.gui_map_legend.content = f"<small>{who}: a press failed at every placement.</small>"
            return
        lo, hi = min(made, key=lambda r: r[0]), max(made, key=lambda r: r[0])
        failed = len(rows) - len(made)
        self.gui_map_legend.content = (
            f"<small>F of layout {','.join(map(str, pmap.layout))} for {who} at "
            f"{len(rows)} placements ({figure_note('F')}; one trial each): lowest "
            f"{lo[0]:.2f} at {placement_words(lo[1])}, highest {hi[0]:.2f} at "
            f"{placement_words(hi[1])}" + (f"; a press failed at {failed} (grey)" if failed
                                            else "") + ".</small>")
