"""Design files: the designer's canvas, buttons, task, constraints and people, as one value.

A design is everything about an interface except where its buttons go (that is a
layout). It is read from TOML (``tomllib``) or JSON with the same keys, validated
completely, and returned as a frozen ``Design`` with a content hash. Every problem is
a ``DesignError`` whose one-line message names the key and what was expected, e.g.::

    design 'panel.toml': canvas.width = -1 is not allowed; expected a positive number of metres

Units: metres, seconds, degrees. The keys, with their defaults (the method's design):

=====================  =========================================================
key                    meaning
=====================  =========================================================
name                   what the design is called (default: the file's stem)
canvas.width, height   metres (0.64 x 0.36)
canvas.distance        metres in front of the eyes along the facing direction (0.58)
canvas.right, up       canvas centre to the user's right of / above the eyes (0, 0)
canvas.tilt            degrees, the top edge leaning away from the user (0)
                       distance, up, right and tilt may each be a range
                       {min = A, max = B, step = S}: the placements a designer chooses
                       among (``--placement``); ``canvas`` is then the default placement
canvas.rows, cols      the grid (3 x 6); cell = row * cols + col, row 0 at the top
buttons[].name, size   in layout order; size: side of the square button (0.10 m)
task.sequences[]       {presses = [button names], count = times per trial (1)}
task.rest_s            seconds of rest, arm lowered, between sequences (0)
task.minutes           a long task: the sequences repeat, in the trial's seeded order,
                       until this many minutes have passed (0: one trial, as the method)
task.breaks            {every_min = E, rest_s = S}: in a long task, a rest of S seconds
                       after the sequence that passes each E minutes
task.fatigue           "method" (3CC-r as a cost, the method's rates) or "acting" (capacity
                       bounds the muscles, joint-specific rates); default: acting for a
                       long task, method otherwise (``--fatigue`` overrides)
constraints.pinned     {button = cell}: the only cell that button may use
constraints.forbidden  [cells] no button may use
constraints.allowed    {button = [cells]}: the cells that button may use
people[]               name, arm (right|left), sex (female|male) and percentile (1-99)
                       together or neither, strength (x max force, 1), share (1)
=====================  =========================================================

Without ``[task]`` the buttons are pressed once each, in layout order. Without
``[[people]]`` the user is one right-handed person, the model as built.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field, replace
from importlib import resources
from pathlib import Path
from typing import Any

from studio.design.geometry import Canvas
from studio.errors import StudioError

BUILTIN = ("method-three", "method-five")
TASK_BUILTINS = {"three": "method-three", "five": "method-five"}   # --task short names
ARMS = ("right", "left")
SEXES = ("female", "male")
MAX_BUTTONS = 12           # buttons one design may hold (each is a body in the scene)
MAX_CELLS = 400            # rows x cols
MAX_PRESSES = 200          # presses per trial
MAX_MINUTES = 120.0        # the longest long task
FATIGUE_MODELS = ("method", "acting")
MAX_DISTANCE_M = 2.0       # a canvas further away is out of any arm's reach
NAME_MAX = 64
PLACEMENT_KEYS = ("distance", "up", "right", "tilt")   # [canvas] keys that may be ranges
MAX_PLACEMENTS = 400       # placements (combinations of the ranges) one design may hold
_GRID_TOL = 1e-9           # (max - min) / step within this of a whole number; on-grid test
_RANGE_KEYS = {"min", "max", "step"}
_UNITS = {"distance": "m", "up": "m", "right": "m", "tilt": "deg"}

_TOP_KEYS = {"name", "canvas", "buttons", "task", "constraints", "people"}
_CANVAS_KEYS = {"width", "height", "distance", "right", "up", "tilt", "rows", "cols"}
_BUTTON_KEYS = {"name", "size"}
_TASK_KEYS = {"sequences", "rest_s", "minutes", "breaks", "fatigue"}
_BREAK_KEYS = {"every_min", "rest_s"}
_SEQUENCE_KEYS = {"presses", "count"}
_CONSTRAINT_KEYS = {"pinned", "forbidden", "allowed"}
_PERSON_KEYS = {"name", "arm", "sex", "percentile", "strength", "share"}


class DesignError(StudioError):
    """A design file that cannot be used; the message names the key and what was expected."""


@dataclass(frozen=True)
class Button:
    """A square button. size: side in metres."""

    name: str
    size: float = 0.10


@dataclass(frozen=True)
class Sequence:
    """Presses (button indices, layout order) played ``count`` times per trial."""

    presses: tuple[int, ...]
    count: int = 1


@dataclass(frozen=True)
class TaskSpec:
    """What the user does: every sequence ``count`` times per trial, in a seeded order.

    rest_s: seconds of rest with the arm lowered between two sequences.
    """

    sequences: tuple[Sequence, ...]
    rest_s: float = 0.0
    minutes: float = 0.0           # a long task's length (0: one trial of the sequences)
    break_every_min: float = 0.0   # a long task's breaks: after each this many minutes ...
    break_rest_s: float = 0.0      # ... a rest of this many seconds (0: no breaks)
    fatigue: str | None = None     # "method" | "acting" | None (by the task's length)

    @property
    def is_long(self) -> bool:
        return self.minutes > 0

    @property
    def fatigue_model(self) -> str:
        """The fatigue model trials use: as set, else acting for a long task, method otherwise."""
        return self.fatigue or ("acting" if self.is_long else "method")

    @property
    def presses_per_trial(self) -> int:
        return sum(len(s.presses) * s.count for s in self.sequences)

    def press_counts(self, n_buttons: int) -> tuple[int, ...]:
        """Presses of each button per trial."""
        counts = [0] * n_buttons
        for s in self.sequences:
            for b in s.presses:
                counts[b] += s.count
        return tuple(counts)

    def frequencies(self, n_buttons: int) -> tuple[float, ...]:
        """Share of a trial's presses that go to each button."""
        counts = self.press_counts(n_buttons)
        total = sum(counts)
        return tuple(c / total for c in counts)


@dataclass(frozen=True)
class Constraints:
    """pinned: (button, cell) pairs; forbidden: cells; allowed: (button, cells) pairs."""

    pinned: tuple[tuple[int, int], ...] = ()
    forbidden: tuple[int, ...] = ()
    allowed: tuple[tuple[int, tuple[int, ...]], ...] = ()

    def cells_for(self, button: int, n_cells: int) -> tuple[int, ...]:
        """The cells ``button`` may use, ascending."""
        pinned = dict(self.pinned)
        if button in pinned:
            return (pinned[button],)
        allowed = dict(self.allowed)
        cells = allowed.get(button, range(n_cells))
        forbidden = set(self.forbidden)
        return tuple(c for c in sorted(cells) if c not in forbidden)

    @property
    def empty(self) -> bool:
        return not (self.pinned or self.forbidden or self.allowed)


@dataclass(frozen=True)
class Person:
    """Who presses the buttons. sex and percentile: both or neither (None: the model as built).

    strength: multiplier on every muscle's maximum force. share: weight in the population
    (normalized over the design's people).
    """

    name: str = "default"
    arm: str = "right"
    sex: str | None = None
    percentile: float | None = None
    strength: float = 1.0
    share: float = 1.0

    @property
    def is_default_body(self) -> bool:
        return self.arm == "right" and self.sex is None and self.strength == 1.0


DEFAULT_PERSON = Person()


@dataclass(frozen=True)
class Design:
    """A validated design. ``hash`` fingerprints everything that changes the numbers."""

    name: str
    canvas: Canvas
    buttons: tuple[Button, ...]
    task: TaskSpec
    constraints: Constraints = Constraints()
    people: tuple[Person, ...] = (DEFAULT_PERSON,)
    source: str = field(default="", compare=False)   # where it was read from (for messages)
    # [canvas] ranges: (key, (min, max, step)) in PLACEMENT_KEYS order; () for a fixed canvas
    # (then ``canvas`` is the default placement, ``at({})``).
    ranges: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    # the placement ``at`` chose, (key, value) in PLACEMENT_KEYS order (not hashed: the
    # concrete canvas is); () for a design that was not placed
    placed: tuple[tuple[str, float], ...] = field(default=(), compare=False)

    # -- placement ranges ---------------------------------------------------------------

    @property
    def placement_ranges(self) -> dict[str, tuple[float, ...]]:
        """Each ranged [canvas] key -> its grid values, ascending (metres; tilt degrees)."""
        return {k: grid_values(*r) for k, r in self.ranges}

    def placements(self) -> list[dict[str, float]]:
        """Every combination of the ranges' values, as {key: value} (the last key fastest);
        [{}] for a design without ranges."""
        keys = list(self.placement_ranges)
        out: list[dict[str, float]] = [{}]
        for k in keys:
            out = [{**p, k: v} for p in out for v in self.placement_ranges[k]]
        return out

    @property
    def default_placement(self) -> dict[str, float]:
        """Each range's middle grid point (an even count: the lower of the two middle ones)."""
        return {k: v[(len(v) - 1) // 2] for k, v in self.placement_ranges.items()}

    @property
    def placement(self) -> dict[str, float]:
        """What ``--json`` outputs carry as ``placement``: the placement ``at`` chose, or
        for a design with ranges its default placement; {} for a fixed canvas."""
        return dict(self.placed) if self.placed else self.default_placement

    def at(self, placement: dict[str, float] | None = None, *, flag: str = "placement") -> "Design":
        """This design with the canvas at ``placement`` ({key: value}, each key a ranged key
        and each value on its grid; keys left out take the range's middle value) and no
        ranges. A design without ranges accepts only {}. Raises DesignError naming the key
        and the range."""
        placement = dict(placement or {})
        ranges = self.placement_ranges
        for k, v in placement.items():
            if k not in ranges:
                have = (", ".join(f"canvas.{r}" for r in ranges) if ranges
                        else "none: the canvas is fixed")
                raise DesignError(f"{flag} {k}: {k!r} is not a ranged key of design "
                                  f"{self.name!r}; expected one of its ranges ({have})")
            grid = ranges[k]
            lo, hi, step = dict(self.ranges)[k]
            try:
                x = float(v)
            except (TypeError, ValueError):
                x = math.nan
            hit = [g for g in grid if abs(g - x) <= _GRID_TOL * max(1.0, abs(step))]
            if not hit:
                raise DesignError(f"{flag} {k}={_show(v)} is not on canvas.{k}'s grid "
                                  f"{lo:g} to {hi:g} step {step:g}")
            placement[k] = hit[0]
        chosen = {**self.default_placement, **placement}
        if not self.ranges:
            return self
        ordered = tuple((k, chosen[k]) for k in PLACEMENT_KEYS if k in chosen)
        return replace(self, canvas=replace(self.canvas, **dict(ordered)), ranges=(),
                       placed=ordered)

    @property
    def n_buttons(self) -> int:
        return len(self.buttons)

    @property
    def n_cells(self) -> int:
        return self.canvas.n_cells

    @property
    def button_names(self) -> tuple[str, ...]:
        return tuple(b.name for b in self.buttons)

    @property
    def button_sizes(self) -> tuple[float, ...]:
        return tuple(b.size for b in self.buttons)

    def button_index(self, name: str) -> int:
        try:
            return self.button_names.index(name)
        except ValueError:
            raise DesignError(f"design {self.name!r} has no button {name!r}; expected one of "
                              f"{', '.join(map(repr, self.button_names))}") from None

    def cells_for(self, button: int) -> tuple[int, ...]:
        return self.constraints.cells_for(button, self.n_cells)

    @property
    def shares(self) -> tuple[float, ...]:
        """Each person's normalized share of the population."""
        total = sum(p.share for p in self.people)
        return tuple(p.share / total for p in self.people)

    def to_dict(self) -> dict[str, Any]:
        """The design as plain data with the keys of a design file (button names, not indices)."""
        names = self.button_names
        c = self.canvas
        canvas: dict[str, Any] = {"width": c.width, "height": c.height, "distance": c.distance,
                                  "right": c.right, "up": c.up, "tilt": c.tilt, "rows": c.rows,
                                  "cols": c.cols}
        for k, (lo, hi, step) in self.ranges:    # only a design with ranges: its hash moves
            canvas[k] = {"min": lo, "max": hi, "step": step}
        out: dict[str, Any] = {
            "name": self.name,
            "canvas": canvas,
            "buttons": [asdict(b) for b in self.buttons],
            "task": self._task_dict(),
            "constraints": {
                "pinned": {names[b]: cell for b, cell in self.constraints.pinned},
                "forbidden": list(self.constraints.forbidden),
                "allowed": {names[b]: list(cells) for b, cells in self.constraints.allowed}},
            "people": [{k: v for k, v in asdict(p).items() if v is not None}
                       for p in self.people],
        }
        return out

    def _task_dict(self) -> dict[str, Any]:
        """``[task]`` as plain data; the long-task keys only when set (so a design without
        them keeps the hash it always had)."""
        t, names = self.task, self.button_names
        out: dict[str, Any] = {
            "sequences": [{"presses": [names[b] for b in s.presses], "count": s.count}
                          for s in t.sequences],
            "rest_s": t.rest_s}
        if t.minutes:
            out["minutes"] = t.minutes
        if t.break_every_min:
            out["breaks"] = {"every_min": t.break_every_min, "rest_s": t.break_rest_s}
        if t.fatigue is not None:
            out["fatigue"] = t.fatigue
        return out

    def with_fatigue(self, fatigue: str | None) -> "Design":
        """This design with its trials under ``fatigue`` ('method' or 'acting'; None: as it is)."""
        if fatigue is None:
            return self
        if fatigue not in FATIGUE_MODELS:
            raise DesignError(f"fatigue {fatigue!r} is not one of {', '.join(FATIGUE_MODELS)}")
        return replace(self, task=replace(self.task, fatigue=fatigue))

    @property
    def hash(self) -> str:
        """16 hex digits over the canonical content, the name excluded (renaming changes no number)."""
        body = self.to_dict()
        body.pop("name")
        text = json.dumps(body, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def task_hash(self) -> str:
        """``hash`` without the people: equal for designs whose trials press the same task
        (people change who presses, not what is pressed)."""
        return replace(self, people=(DEFAULT_PERSON,)).hash

    def ident(self) -> dict[str, str]:
        """What JSON outputs carry as ``design``: its name and hash."""
        return {"name": self.name, "hash": self.hash}

    def to_json_text(self) -> str:
        return json.dumps(self.to_dict(), indent=2) + "\n"


# -- reading ------------------------------------------------------------------------------

class _Reader:
    """Validation with messages that name the design and the key."""

    def __init__(self, source: str):
        self.source = source

    def fail(self, key: str, value: Any, expected: str) -> DesignError:
        shown = _show(value)
        return DesignError(f"design {self.source!r}: {key} = {shown} is not allowed; "
                           f"expected {expected}")

    def keys(self, table: Any, allowed: set[str], where: str) -> dict:
        if not isinstance(table, dict):
            raise self.fail(where, table, "a table")
        for k in table:
            if k not in allowed:
                place = f"{where}.{k}" if where else k
                raise DesignError(f"design {self.source!r}: unknown key {place!r}; expected one "
                                  f"of {', '.join(sorted(allowed))}")
        return table

    def number(self, table: dict, key: str, where: str, default: float | None, *,
               lo: float | None = None, hi: float | None = None, positive: bool = False,
               unit: str = "") -> float:
        full = f"{where}.{key}" if where else key
        if key not in table:
            if default is None:
                raise DesignError(f"design {self.source!r}: {full} is missing; expected "
                                  f"{_range_text(lo, hi, positive, unit)}")
            return float(default)
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.fail(full, v, _range_text(lo, hi, positive, unit))
        if positive and v <= 0 or lo is not None and v < lo or hi is not None and v > hi:
            raise self.fail(full, v, _range_text(lo, hi, positive, unit))
        return float(v)

    def integer(self, table: dict, key: str, where: str, default: int | None, *,
                lo: int = 1, hi: int | None = None) -> int:
        full = f"{where}.{key}" if where else key
        expected = f"an integer {lo}-{hi}" if hi is not None else f"an integer >= {lo}"
        if key not in table:
            if default is None:
                raise DesignError(f"design {self.source!r}: {full} is missing; expected {expected}")
            return default
        v = table[key]
        if isinstance(v, bool) or not isinstance(v, int) or v < lo or hi is not None and v > hi:
            raise self.fail(full, v, expected)
        return v

    def name(self, value: Any, key: str) -> str:
        if not isinstance(value, str) or not value.strip() or len(value) > NAME_MAX:
            raise self.fail(key, value, f"a name of 1-{NAME_MAX} characters")
        return value.strip()

    def choice(self, table: dict, key: str, where: str, options: tuple[str, ...],
               default: str | None) -> str | None:
        if key not in table:
            return default
        v = table[key]
        if v not in options:
            raise self.fail(f"{where}.{key}", v, " or ".join(map(repr, options)))
        return v


def _show(value: Any) -> str:
    text = json.dumps(value) if isinstance(value, (str, list, dict)) else repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _range_text(lo, hi, positive, unit) -> str:
    u = f" {unit}" if unit else ""
    if positive and hi is not None:
        return f"a number > 0 and <= {hi:g}{u}"
    if positive:
        return f"a positive number{u}"
    if lo is not None and hi is not None:
        return f"a number {lo:g} to {hi:g}{u}"
    return f"a number{u}"


def grid_values(lo: float, hi: float, step: float) -> tuple[float, ...]:
    """A range's grid: lo, lo + step, ..., hi (rounded to 1e-9, so 0.05 steps print as such)."""
    n = int(round((hi - lo) / step))
    return tuple(round(lo + i * step, 9) + 0.0 for i in range(n + 1))


def _limits(key: str) -> dict[str, Any]:
    """Today's limits of a [canvas] placement key, as ``_Reader.number`` keywords."""
    if key == "distance":
        return {"positive": True, "hi": MAX_DISTANCE_M, "unit": "metres"}
    if key == "tilt":
        return {"lo": -80, "hi": 80, "unit": "degrees"}
    return {"lo": -MAX_DISTANCE_M, "hi": MAX_DISTANCE_M, "unit": "metres"}


def _placement_ranges(r: _Reader, raw: Any) -> tuple[tuple[str, tuple[float, float, float]], ...]:
    """The [canvas] keys given as {min, max, step}, validated (one line naming the key)."""
    if not isinstance(raw, dict):
        return ()
    out = []
    for key in PLACEMENT_KEYS:
        v = raw.get(key)
        if not isinstance(v, dict):
            continue
        where = f"canvas.{key}"
        t = r.keys(v, _RANGE_KEYS, where)
        lim = _limits(key)
        unit = lim["unit"]
        lo = r.number(t, "min", where, None, **lim)
        hi = r.number(t, "max", where, None, **lim)
        step = r.number(t, "step", where, None, positive=True, unit=unit)
        if not lo < hi:
            raise r.fail(where, v, f"a range with min < max ({unit})")
        n = (hi - lo) / step
        if abs(n - round(n)) > _GRID_TOL:
            raise r.fail(where, v, f"a step that divides max - min = {hi - lo:g} {unit} into a "
                         f"whole number of steps ({n:.6g} is not whole)")
        out.append((key, (lo, hi, step)))
    total = math.prod(int(round((hi - lo) / st)) + 1 for _, (lo, hi, st) in out) if out else 0
    if total > MAX_PLACEMENTS:
        keys = " x ".join(f"canvas.{k}" for k, _ in out)
        raise r.fail(keys, f"{total} placements", f"at most {MAX_PLACEMENTS} placements in all")
    return tuple(out)


def _canvas(r: _Reader, raw: Any,
            ranges: tuple[tuple[str, tuple[float, float, float]], ...] = ()) -> Canvas:
    t = r.keys(raw, _CANVAS_KEYS, "canvas")
    if ranges:   # the ranged keys read as their middle value (the default placement)
        t = {**t, **{k: grid_values(*rg)[(len(grid_values(*rg)) - 1) // 2] for k, rg in ranges}}
    d = Canvas()
    width = r.number(t, "width", "canvas", d.width, positive=True, hi=MAX_DISTANCE_M, unit="metres")
    height = r.number(t, "height", "canvas", d.height, positive=True, hi=MAX_DISTANCE_M,
                      unit="metres")
    distance = r.number(t, "distance", "canvas", d.distance, positive=True, hi=MAX_DISTANCE_M,
                        unit="metres")
    right = r.number(t, "right", "canvas", 0.0, lo=-MAX_DISTANCE_M, hi=MAX_DISTANCE_M, unit="metres")
    up = r.number(t, "up", "canvas", 0.0, lo=-MAX_DISTANCE_M, hi=MAX_DISTANCE_M, unit="metres")
    tilt = r.number(t, "tilt", "canvas", 0.0, lo=-80, hi=80, unit="degrees")
    rows = r.integer(t, "rows", "canvas", d.rows, lo=1, hi=MAX_CELLS)
    cols = r.integer(t, "cols", "canvas", d.cols, lo=1, hi=MAX_CELLS)
    if rows * cols > MAX_CELLS:
        raise r.fail("canvas.rows * canvas.cols", rows * cols, f"at most {MAX_CELLS} cells")
    return Canvas(width=width, height=height, distance=distance, rows=rows, cols=cols,
                  right=right, up=up, tilt=tilt)


def _buttons(r: _Reader, raw: Any, canvas: Canvas) -> tuple[Button, ...]:
    if raw is None:
        raise DesignError(f"design {r.source!r}: buttons is missing; expected [[buttons]] "
                          "tables with a name and a size")
    if not isinstance(raw, list) or not raw:
        raise r.fail("buttons", raw, "a list of [[buttons]] tables with a name and a size")
    if len(raw) > MAX_BUTTONS:
        raise r.fail("buttons", f"{len(raw)} buttons", f"at most {MAX_BUTTONS}")
    fit = min(canvas.cell_width, canvas.cell_height)
    out, seen = [], set()
    for i, b in enumerate(raw):
        where = f"buttons[{i}]"
        t = r.keys(b, _BUTTON_KEYS, where)
        if "name" not in t:
            raise DesignError(f"design {r.source!r}: {where}.name is missing; expected a name")
        name = r.name(t["name"], f"{where}.name")
        if name in seen:
            raise r.fail(f"{where}.name", name, "a name no other button has")
        seen.add(name)
        size = r.number(t, "size", where, 0.10, positive=True, unit="metres")
        if size > fit + 1e-9:
            raise r.fail(f"{where}.size", size, f"a button that fits inside its {canvas.cell_width:.3f} x "
                         f"{canvas.cell_height:.3f} m cell (size <= {fit:.3f} m)")
        out.append(Button(name, size))
    if len(out) > canvas.n_cells:
        raise r.fail("buttons", f"{len(out)} buttons", f"at most one per cell ({canvas.n_cells})")
    return tuple(out)


def _button_ref(r: _Reader, names: tuple[str, ...], value: Any, key: str) -> int:
    if value not in names:
        raise r.fail(key, value, "one of the buttons " + ", ".join(map(repr, names)))
    return names.index(value)


def _task(r: _Reader, raw: Any, names: tuple[str, ...]) -> TaskSpec:
    if raw is None:
        return TaskSpec((Sequence(tuple(range(len(names)))),))
    t = r.keys(raw, _TASK_KEYS, "task")
    rest = r.number(t, "rest_s", "task", 0.0, lo=0, hi=600, unit="seconds")
    seqs = t.get("sequences")
    if not isinstance(seqs, list) or not seqs:
        raise r.fail("task.sequences", seqs, "a list of {presses = [button names], count = N}")
    out = []
    for i, s in enumerate(seqs):
        where = f"task.sequences[{i}]"
        s = r.keys(s, _SEQUENCE_KEYS, where)
        presses = s.get("presses")
        if not isinstance(presses, list) or not presses:
            raise r.fail(f"{where}.presses", presses, "a non-empty list of button names")
        idx = tuple(_button_ref(r, names, p, f"{where}.presses[{k}]") for k, p in enumerate(presses))
        for k in range(1, len(idx)):
            if idx[k] == idx[k - 1]:
                raise r.fail(f"{where}.presses[{k}]", names[idx[k]],
                             "a different button from the press before it (a repeat is no movement)")
        count = r.integer(s, "count", where, 1, lo=1, hi=MAX_PRESSES)
        out.append(Sequence(idx, count))
    minutes = r.number(t, "minutes", "task", 0.0, lo=0, hi=MAX_MINUTES, unit="minutes")
    every, break_s = 0.0, 0.0
    if "breaks" in t:
        if not minutes:
            raise r.fail("task.breaks", t["breaks"], "breaks only in a long task (set "
                         "task.minutes)")
        b = r.keys(t["breaks"], _BREAK_KEYS, "task.breaks")
        every = r.number(b, "every_min", "task.breaks", None, positive=True, hi=MAX_MINUTES,
                         unit="minutes")
        break_s = r.number(b, "rest_s", "task.breaks", None, positive=True, hi=3600,
                           unit="seconds")
    fatigue = r.choice(t, "fatigue", "task", FATIGUE_MODELS, None)
    task = TaskSpec(tuple(out), rest, minutes, every, break_s, fatigue)
    if task.presses_per_trial > MAX_PRESSES:
        raise r.fail("task.sequences", f"{task.presses_per_trial} presses per trial",
                     f"at most {MAX_PRESSES}")
    return task


def _cell(r: _Reader, value: Any, key: str, n_cells: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < n_cells:
        raise r.fail(key, value, f"a cell number 0-{n_cells - 1}")
    return value


def _constraints(r: _Reader, raw: Any, names: tuple[str, ...], n_cells: int) -> Constraints:
    if raw is None:
        return Constraints()
    t = r.keys(raw, _CONSTRAINT_KEYS, "constraints")
    pinned_raw = t.get("pinned", {})
    if not isinstance(pinned_raw, dict):
        raise r.fail("constraints.pinned", pinned_raw, "a table {button = cell}")
    pinned = []
    for name, cell in pinned_raw.items():
        b = _button_ref(r, names, name, f"constraints.pinned key {name!r}")
        pinned.append((b, _cell(r, cell, f"constraints.pinned.{name}", n_cells)))
    forbidden_raw = t.get("forbidden", [])
    if not isinstance(forbidden_raw, list):
        raise r.fail("constraints.forbidden", forbidden_raw, "a list of cell numbers")
    forbidden = sorted({_cell(r, c, f"constraints.forbidden[{k}]", n_cells)
                        for k, c in enumerate(forbidden_raw)})
    allowed_raw = t.get("allowed", {})
    if not isinstance(allowed_raw, dict):
        raise r.fail("constraints.allowed", allowed_raw, "a table {button = [cells]}")
    allowed = []
    for name, cells in allowed_raw.items():
        b = _button_ref(r, names, name, f"constraints.allowed key {name!r}")
        if not isinstance(cells, list) or not cells:
            raise r.fail(f"constraints.allowed.{name}", cells, "a non-empty list of cell numbers")
        allowed.append((b, tuple(sorted({_cell(r, c, f"constraints.allowed.{name}[{k}]", n_cells)
                                         for k, c in enumerate(cells)}))))
    pinned.sort()
    allowed.sort()
    c = Constraints(tuple(pinned), tuple(forbidden), tuple(allowed))
    # Contradictions that name one key.
    seen: dict[int, int] = {}
    allowed_of = dict(allowed)
    for b, cell in pinned:
        if cell in forbidden:
            raise r.fail(f"constraints.pinned.{names[b]}", cell,
                         "a cell that constraints.forbidden does not list")
        if b in allowed_of and cell not in allowed_of[b]:
            raise r.fail(f"constraints.pinned.{names[b]}", cell,
                         f"one of the cells constraints.allowed.{names[b]} lists")
        if cell in seen:
            raise r.fail(f"constraints.pinned.{names[b]}", cell,
                         f"a cell other than button {names[seen[cell]]!r}'s pinned cell")
        seen[cell] = b
    for b in range(len(names)):
        if not c.cells_for(b, n_cells):
            raise r.fail(f"constraints.allowed.{names[b]}", list(allowed_of.get(b, [])),
                         "at least one cell that is not forbidden")
    if not _has_assignment([c.cells_for(b, n_cells) for b in range(len(names))]):
        raise DesignError(f"design {r.source!r}: constraints leave no layout; expected the "
                          f"{len(names)} buttons to fit in distinct allowed cells")
    return c


def _has_assignment(options: list[tuple[int, ...]]) -> bool:
    """Is there a way to give every button a distinct cell from its options (bipartite matching)?"""
    owner: dict[int, int] = {}

    def place(b: int, seen: set[int]) -> bool:
        for cell in options[b]:
            if cell in seen:
                continue
            seen.add(cell)
            if cell not in owner or place(owner[cell], seen):
                owner[cell] = b
                return True
        return False

    return all(place(b, set()) for b in range(len(options)))


def _people(r: _Reader, raw: Any) -> tuple[Person, ...]:
    if raw is None:
        return (DEFAULT_PERSON,)
    if not isinstance(raw, list) or not raw:
        raise r.fail("people", raw, "a list of [[people]] tables")
    out, seen = [], set()
    for i, p in enumerate(raw):
        where = f"people[{i}]"
        t = r.keys(p, _PERSON_KEYS, where)
        name = r.name(t.get("name", f"person {i + 1}"), f"{where}.name")
        if name in seen:
            raise r.fail(f"{where}.name", name, "a name no other person has")
        seen.add(name)
        arm = r.choice(t, "arm", where, ARMS, "right")
        sex = r.choice(t, "sex", where, SEXES, None)
        percentile = None
        if "percentile" in t:
            percentile = r.number(t, "percentile", where, None, lo=1, hi=99)
        if (sex is None) != (percentile is None):
            missing = "sex" if sex is None else "percentile"
            raise DesignError(f"design {r.source!r}: {where}.{missing} is missing; expected both "
                              "sex and percentile, or neither (the model as built)")
        strength = r.number(t, "strength", where, 1.0, positive=True, hi=5)
        share = r.number(t, "share", where, 1.0, positive=True)
        out.append(Person(name, arm, sex, percentile, strength, share))
    return tuple(out)


def design_from_data(data: Any, source: str = "<data>", default_name: str = "design") -> Design:
    """Validate parsed TOML/JSON data into a Design (raises DesignError naming the key)."""
    r = _Reader(source)
    t = r.keys(data, _TOP_KEYS, "")
    name = r.name(t.get("name", default_name), "name")
    ranges = _placement_ranges(r, t.get("canvas", {}))
    canvas = _canvas(r, t.get("canvas", {}), ranges)
    buttons = _buttons(r, t.get("buttons"), canvas)
    names = tuple(b.name for b in buttons)
    task = _task(r, t.get("task"), names)
    constraints = _constraints(r, t.get("constraints"), names, canvas.n_cells)
    people = _people(r, t.get("people"))
    return Design(name, canvas, buttons, task, constraints, people, source=source,
                  ranges=ranges)


def parse_design(text: str, source: str = "<text>", fmt: str | None = None,
                 default_name: str = "design") -> Design:
    """A Design from the text of a design file; ``fmt`` 'toml' or 'json' (default: guess)."""
    fmt = fmt or ("json" if text.lstrip().startswith("{") else "toml")
    try:
        data = json.loads(text) if fmt == "json" else tomllib.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as exc:
        detail = str(exc).splitlines()[0]
        raise DesignError(f"design {source!r} is not valid {fmt.upper()}: {detail}") from None
    return design_from_data(data, source, default_name)


def load_design(path_or_name: str | Path | None) -> Design:
    """A design file's Design, or a built-in design by name ('method-three', 'method-five').

    None gives the method's three-button design.
    """
    if path_or_name is None:
        return builtin_design("method-three")
    text_name = str(path_or_name)
    path = Path(text_name)
    if text_name in BUILTIN and not path.exists():
        return builtin_design(text_name)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise DesignError(f"design file {text_name!r} does not exist; expected a .toml or .json "
                          f"design file or a built-in design ({', '.join(BUILTIN)})") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError) as exc:
        raise DesignError(f"design file {text_name!r} cannot be read ({type(exc).__name__}); "
                          "expected a readable UTF-8 .toml or .json file") from None
    fmt = "json" if path.suffix.lower() == ".json" else "toml" if path.suffix.lower() == ".toml" else None
    return parse_design(text, source=text_name, fmt=fmt, default_name=path.stem)


_BUILTIN_CACHE: dict[str, Design] = {}


def builtin_design(name: str) -> Design:
    """The method's designs, shipped as package data (studio/design/builtin/NAME.toml)."""
    if name not in BUILTIN:
        raise DesignError(f"unknown built-in design {name!r}; expected one of {', '.join(BUILTIN)}")
    if name not in _BUILTIN_CACHE:
        text = resources.files("studio.design").joinpath("builtin", f"{name}.toml").read_text()
        _BUILTIN_CACHE[name] = parse_design(text, source=name, fmt="toml", default_name=name)
    return _BUILTIN_CACHE[name]


FATIGUE_HELP = ("method: 3CC-r as an effort cost with the method's rates (the method's "
                "numbers); acting: each muscle bounded by its residual capacity 1 - MF, "
                "joint-specific rates, the arm can give out (default: acting for a design "
                "with task.minutes, method otherwise)")


def resolve_design(design: str | Path | None = None, task: str | None = None,
                   buttons: int | None = None, default: str = "three",
                   fatigue: str | None = None,
                   placement: str | dict[str, float] | None = None) -> Design:
    """A command line's design: ``design`` (a file or built-in name), or the method's design
    that ``task`` ('three', 'five') or ``buttons`` (3, 5) names; never both. ``fatigue``
    ('method' or 'acting'; None: the design's own) sets its trials' fatigue model.
    ``placement`` (``--placement up=-0.20,distance=0.45``, or a dict): the design at that
    placement of its [canvas] ranges (``Design.at``); None: as it is (a design with ranges
    at its default placement)."""
    d = _resolve_design(design, task, buttons, default).with_fatigue(fatigue)
    if placement is None:
        return d
    return d.at(parse_placement(placement, d) if isinstance(placement, str) else placement,
                flag="--placement")


def parse_placement(text: str, design: Design) -> dict[str, float]:
    """``'up=-0.20,distance=0.45'`` -> {'up': -0.2, 'distance': 0.45}, checked against the
    design's ranges (DesignError naming the key, or the range a value is not on)."""
    ranged = ", ".join(design.placement_ranges)
    if not design.ranges:
        raise DesignError(f"--placement {text}: design {design.name!r} has no placement "
                          "ranges; expected [canvas] distance/up/right/tilt as { min, max, step }")
    out: dict[str, float] = {}
    for part in str(text).split(","):
        key, eq, value = (x.strip() for x in part.partition("="))
        if not eq or not key:
            raise DesignError(f"--placement {text!r}: {part.strip()!r} is not KEY=VALUE; "
                              f"expected e.g. {next(iter(design.placement_ranges))}=VALUE for "
                              f"the design's ranged keys ({ranged})")
        if key not in design.placement_ranges:
            raise DesignError(f"--placement {key}={value}: {key!r} is not a ranged key of design "
                              f"{design.name!r}; expected one of {ranged}")
        if key in out:
            raise DesignError(f"--placement {text!r}: {key} is given twice; expected each key once")
        try:
            x = float(value)
        except ValueError:
            raise DesignError(f"--placement {key}={value}: {value!r} is not a number; expected "
                              f"a value on canvas.{key}'s grid") from None
        if not math.isfinite(x):
            raise DesignError(f"--placement {key}={value}: expected a finite number")
        design.at({key: x}, flag="--placement")           # on the grid, else names the range
        out[key] = x
    return out


def _resolve_design(design, task, buttons, default) -> Design:
    if buttons is not None:
        if buttons not in (3, 5):
            raise DesignError(f"--buttons {buttons} is not 3 or 5; expected the method's "
                              "three- or five-button design, or --design FILE")
        task = task or {3: "three", 5: "five"}[buttons]
    if design is not None:
        if task is not None:
            raise DesignError(f"--design {design} and --task/--buttons ({task}) both say which "
                              "design to use; expected one of them")
        return load_design(design)
    task = task or default
    if task not in TASK_BUILTINS:
        raise DesignError(f"unknown task {task!r}; expected one of {', '.join(TASK_BUILTINS)} "
                          "(or --design FILE)")
    return builtin_design(TASK_BUILTINS[task])
