"""The studio session: one dataclass, shared by every browser tab.

Decision (issue 5, item 8): all tabs share one session. The GUI lives on the server
(viser's server-level GUI and scene), so an edit in one tab shows in every tab, and
every change goes through ``StudioApp`` under one lock, in order. Two tabs cannot
corrupt the state: their edits are serialized, the last one wins, and each tab sees
the result. (The page's tabs, Design, Layout, Replay, Jobs, Compare and Sessions, are
modules of ``studio.app.tabs``; this is the one state they all read and change.) Only
the camera is per tab. Designs, saved layouts and jobs live in the SQLite store, which
is safe across processes and server restarts.

The session works on one design (``design``: canvas, buttons, task, constraints); the
layout on screen is one of that design's feasible layouts. ``draft`` is what the Design
tab's form holds, which may be malformed (then ``design_error`` says why, and ``design``
stays the last valid design).

The design's people (``design.people``; one default person when it names none) each
evaluate the layout on screen (``population``: one planner trial each, seed ``seed``);
``person`` is the one selected in the People folder: the 3D view draws their arm, the
editor's F, the replay and the cost map are theirs, and ``objective`` (mean | worst)
gives the population figure, which jobs and comparisons optimize and test.

A long task (``[task] minutes``, or fatigue acting) also has each person's endurance and
strength left in their evaluation (``Evaluation.endurance``); its replay is minutes long
and plays as a time-lapse (``speed`` up to 60), coloured by capacity unless the designer
chose another colouring (``colour_chosen``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from studio.app.designform import Draft
from studio.app.editing import History, default_layout
from studio.app.trial_replay import Replay
from studio.design.design import Design, builtin_design
from studio.design.geometry import Layout
from studio.evaluate.evaluation import CellCost, Evaluation
from studio.evaluate.population import DEFAULT_OBJECTIVE, Population
from studio.store import SavedLayout


@dataclass
class Candidate:
    """A layout offered for loading (from a job's result), on its design."""

    label: str
    cells: tuple[int, ...]
    design: Design
    effort: float | None = None


@dataclass(frozen=True)
class PendingSave:
    """A save that waits for the designer's answer: the name is taken."""

    name: str
    notes: str
    design: Design
    cells: tuple[int, ...]


def _method_three() -> Design:
    return builtin_design("method-three")


@dataclass
class StudioState:
    """Everything one studio session shows. Mutated only under StudioApp.lock."""

    design: Design = field(default_factory=_method_three)
    design_source: str = "method-three"  # the file or name the design came from (messages)
    draft: Draft = field(default_factory=lambda: Draft.of(_method_three()))
    design_error: str = ""               # why the draft is not a design ("" when it is)
    # A design whose [canvas] has ranges: ``design`` is it at the chosen placement
    # (``tabs/placement_folder.py``) and ``draft`` is of it, ranges and all; None for a fixed canvas.
    ranged: Design | None = None
    show_placement_map: bool = False
    placement_map: object = None         # studio.evaluate.placement.PlacementMap of the layout
    placement_map_key: tuple | None = None   # (ranged design hash, cells, seed) it is of
    layout: Layout = field(default_factory=lambda: default_layout(_method_three()))
    history: History = field(default_factory=History)
    seed: int = 0
    last_moved: int | None = None        # the button the designer moved last (prefetched)
    # The people: who is selected (an index into design.people) and the population figure.
    person: int = 0
    objective: str = DEFAULT_OBJECTIVE   # mean | worst
    people_message: str = ""             # the last refusal or notice of the People folder
    # The effort of the layout on screen (planner, 1 trial), and whether it is pending:
    # ``population`` for every person, ``evaluation`` the selected person's.
    population: Population | None = None
    results: tuple = ()                  # service.Result per person (their F and replay)
    evaluation: Evaluation | None = None
    evaluation_key: tuple | None = None
    evaluation_error: str = ""
    evaluating: bool = False
    # The last refusal or notice, shown under the layout editor.
    message: str = ""
    message_level: str = "info"          # info | error
    show_costmap: bool = False
    costmap: list[CellCost] | None = None
    costmap_design: str | None = None    # the task_hash of the design the cost map is of
    costmap_body: object = None          # and the body (population.body_of a person) it is of
    costmap_error: str = ""
    # Replay of the chosen simulated user on the current layout.
    replay_user: str = "planner"
    replay: Replay | None = None
    replay_error: str = ""
    frame: int = 0
    play_t: float = 0.0                  # playhead, seconds into the replay
    playing: bool = False
    speed: float = 1.0                   # replay seconds per wall second (up to 60: time-lapse)
    colour_by: str = "activation"        # capacity for a long task's replay, until chosen
    colour_chosen: bool = False          # the designer picked a colouring: it stays
    # Saved layouts, jobs and comparisons.
    candidates: list[Candidate] = field(default_factory=list)
    compare_job: int | None = None
    report_job: int | None = None
    pending_save: PendingSave | None = None   # "replace or keep both?" is being asked
    pending_delete: str | None = None         # "delete this saved layout?" is being asked
    deleted: list[SavedLayout] = field(default_factory=list)   # undo stack, newest last
    version: int = 0                     # bumped on every layout or design change

    @property
    def selected(self):
        """The selected person (``studio.design.design.Person``)."""
        people = self.design.people
        return people[min(self.person, len(people) - 1)]

    @property
    def key(self) -> tuple:
        """What an evaluation of the current state must match."""
        return (self.design.hash, self.layout.cells, self.seed)
