"""The People folder of the Layout tab: choose, add and remove the design's people, the
objective, and each person's F beside the population figure.

It sits in the Layout tab, not a tab of its own, because what it changes is shown there:
the editor's F (the selected person's), the 3D view (their arm: side and length) and the
cost-map overlay (theirs); a separate tab would hide all three while choosing. Adding or
removing a person makes a new design (``studio.app.people_form``: validated by the design's
own reader, a bad value refused with its one line and nothing changed) that the Layout
tab's ``set_design`` takes, as a Design-tab edit. The objective (mean | worst) is the
session's: the population figure here, and what the Jobs tab optimizes and the Compare
tab reports.
"""

from __future__ import annotations

from studio.app import events
from studio.app.designform import form_words
from studio.app.people_form import (
    ARMS,
    SEXES,
    NewPerson,
    add_person,
    body_text,
    person_index,
    person_label,
    person_options,
    population_markdown,
    remove_person,
)
from studio.app.tabs.tab import error_markdown
from studio.design.design import DesignError
from studio.evaluate.population import OBJECTIVES
from studio.evaluate.population import body_of as same_body

PEOPLE_ACTIONS = ("Add person", "Remove person")


class PeopleFolder:
    """The People folder's handles, inside the Layout tab (``tab``)."""

    def __init__(self, tab):
        self.tab = tab
        self.app = tab.app

    def build(self, gui) -> None:
        with gui.add_folder("People"):
            self.gui_person = gui.add_dropdown(
                "Person", ("1: default",), hint="whose arm the 3D view, the editor's F, the "
                                                "replay and the cost map show")
            self.gui_person.on_update(self._on(lambda v: self.select(person_index(v))))
            self.gui_body = gui.add_markdown("")
            self.gui_objective = gui.add_dropdown(
                "Objective", OBJECTIVES, initial_value=self.app.state.objective,
                hint="the population figure: mean (share-weighted mean of each person's F) "
                     "or worst (the worst-off person's F); jobs and comparisons use it")
            self.gui_objective.on_update(self._on(lambda v: self.set_objective(v)))
            self.gui_population = gui.add_markdown("")
            with gui.add_folder("Add a person", expand_by_default=False):
                self.gui_name = gui.add_text("Person name", "", hint="blank: 'person N'")
                self.gui_arm = gui.add_dropdown("Arm", ARMS, initial_value="right")
                self.gui_sex = gui.add_dropdown("Sex", SEXES, initial_value=SEXES[0],
                                                hint="(none): the model as built; else give "
                                                     "a percentile too")
                self.gui_percentile = gui.add_text("Percentile", "",
                                                   hint="1-99 of the sex's shoulder-grip "
                                                        "length (Pheasant); blank with (none)")
                self.gui_strength = gui.add_number("Strength", 1.0, step=0.05,
                                                   hint="multiplier on every muscle's maximum "
                                                        "force")
                self.gui_share = gui.add_number("Share", 1.0, step=0.05,
                                                hint="weight in the population (normalized)")
            self.gui_actions = gui.add_button_group("People", PEOPLE_ACTIONS)
            self.gui_actions.on_click(lambda ev: self.add(self.fields()) if ev.target.value ==
                                      PEOPLE_ACTIONS[0] else self.remove(self.app.state.person))
            self.gui_message = gui.add_markdown("")
        self.redraw()

    @staticmethod
    def _on(action):
        def cb(ev) -> None:
            if ev.client is not None:      # the designer's own choice, not our update
                action(ev.target.value)
        return cb

    def fields(self) -> NewPerson:
        """The add-a-person fields as typed."""
        return NewPerson(self.gui_name.value, self.gui_arm.value, self.gui_sex.value,
                         self.gui_percentile.value, self.gui_strength.value,
                         self.gui_share.value)

    # -- showing ---------------------------------------------------------------------------
    def say(self, text: str, level: str = "info") -> None:
        """The folder's notice (under the lock)."""
        self.app.state.people_message = text
        self.gui_message.content = error_markdown(text) if level == "error" else text

    def redraw(self) -> None:
        """The dropdown, the selected body and the population (under the lock)."""
        st = self.app.state
        self.gui_person.options = person_options(st.design)
        self.gui_person.value = person_label(st.person, st.selected)
        self.gui_body.content = f"<small>{body_text(st.selected)}</small>"
        self.gui_objective.value = st.objective
        self.redraw_population()

    def redraw_population(self) -> None:
        st = self.app.state
        pop = st.population
        if pop is None or st.evaluation_key != st.key:
            self.gui_population.content = (f"Evaluating {len(st.design.people)} "
                                           f"{'people' if len(st.design.people) > 1 else 'person'}...")
            return
        self.gui_population.content = population_markdown(pop, st.objective, st.person)

    # -- the designer's choices ------------------------------------------------------------
    def select(self, index: int) -> bool:
        """Show person ``index``: their arm, F, replay and cost map."""
        app = self.app
        with app.lock:
            st = app.state
            if not 0 <= index < len(st.design.people):
                return False
            if index == st.person:
                return True
            st.person = index
            st.playing = False
            self.redraw()
            self.tab.show_person()
            app.show_body()
            return True

    def set_objective(self, objective: str) -> bool:
        with self.app.lock:
            if objective not in OBJECTIVES:
                return False
            self.app.state.objective = objective
            self.redraw_population()
            self.app.events.emit(events.OBJECTIVE_CHANGED)
            return True

    def add(self, new: NewPerson) -> bool:
        """Add a person (selected afterwards); False and one line naming the field if refused."""
        with self.app.lock:
            st = self.app.state
            try:
                design = add_person(st.ranged or st.design, new, st.design_source)
            except DesignError as exc:        # named as the People list shows them
                names = [p.name for p in st.design.people] + [str(new.name).strip()]
                self.say(f"Not added: {form_words(str(exc), st.design.name, people=names)}",
                         "error")
                return False
            self.tab.set_design(design, keep_placement=True)
            self.select(len(design.people) - 1)
            self.say(f"Added {design.people[-1].name!r}: design hash {design.hash}.")
            return True

    def remove(self, index: int) -> bool:
        with self.app.lock:
            st = self.app.state
            try:
                design = remove_person(st.ranged or st.design, index, st.design_source)
            except DesignError as exc:
                names = [p.name for p in st.design.people]
                self.say(f"Not removed: {form_words(str(exc), st.design.name, people=names)}",
                         "error")
                return False
            gone = st.design.people[index].name
            self.tab.set_design(design, keep_placement=True)
            self.say(f"Removed {gone!r}: design hash {design.hash}.")
            return True

    def follow_design(self, old, new) -> None:
        """Keep the selected person across a design change where the new design has them
        (by name and body), else select the first (under the lock, before the redraw)."""
        st = self.app.state
        person = old.people[min(st.person, len(old.people) - 1)]
        same = [i for i, p in enumerate(new.people)
                if p.name == person.name and same_body(p) == same_body(person)]
        if same:
            st.person = same[0]
        elif st.person >= len(new.people):
            st.person = 0
