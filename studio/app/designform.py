"""The Design tab's form, pure Python: what the designer has typed, and the design it means.

A ``Draft`` holds the form's values as typed (numbers, names, cell lists as text), one
row per button (its name, size, pinned cell and allowed cells) and per sequence (its
presses as button names separated by commas, and its count). ``Draft.data()`` turns
them into the plain data of a design file with the keys of ``studio.design.design``,
and ``Draft.check(source)`` validates that data with ``design_from_data``: a malformed
draft raises exactly the ``DesignError`` line the same file gives on the command line
(a value that is not a number or a cell stays as typed, so the message names it).

Cells are written "0, 7, 24" (commas or spaces) or as ranges "0-7".

The placement keys of the canvas (``distance``, ``up``, ``right``, ``tilt``) are each a
number or a range ``{"min": A, "max": B, "step": S}`` (each part as typed), as a design
file has them; ``make_range`` and ``make_fixed`` turn one into the other.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from typing import Any

from studio.design.design import (
    MAX_DISTANCE_M,
    PLACEMENT_KEYS,
    Design,
    design_from_data,
)

CANVAS_KEYS = ("width", "height", "distance", "right", "up", "tilt", "rows", "cols")
INTEGER_KEYS = ("rows", "cols")
NEW_BUTTON_SIZE = 0.06       # metres, or less when the cells are smaller
_INT = re.compile(r"^-?\d+$")
_RANGE = re.compile(r"^(\d+)-(\d+)$")
MAX_RANGE = 1000             # a range longer than this stays as typed (and is refused)
RANGE_PARTS = ("min", "max", "step")
# A fixed value turned into a range: value - d to value + d in steps of d (metres; tilt
# degrees), inside the key's limits where the value allows it.
NEW_RANGE_STEP = {"distance": 0.1, "up": 0.1, "right": 0.1, "tilt": 10.0}
PLACEMENT_DEFAULTS = {"distance": 0.58, "up": 0.0, "right": 0.0, "tilt": 0.0}
_LIMITS = {"distance": (0.0, MAX_DISTANCE_M), "up": (-MAX_DISTANCE_M, MAX_DISTANCE_M),
           "right": (-MAX_DISTANCE_M, MAX_DISTANCE_M), "tilt": (-80.0, 80.0)}


def number(v: Any) -> Any:
    """A form value as a design file holds it: text that reads as a number becomes that
    number; anything else stays as typed (so the design's reader names it)."""
    if isinstance(v, str):
        t = v.strip()
        try:
            return int(t) if _INT.match(t) else float(t)
        except ValueError:
            return v
    return v


def integer(v: Any) -> Any:
    """An integer field: 4.0 -> 4 (the number box sends floats); 2.5 stays 2.5."""
    v = number(v)
    if isinstance(v, float) and v.is_integer():
        return int(v)
    return v


def parse_cells(text: str) -> list:
    """'0, 7, 24-26' -> [0, 7, 24, 25, 26]; a token that is no cell stays as typed."""
    out: list = []
    for token in re.split(r"[,\s]+", str(text).strip()):
        if not token:
            continue
        m = _RANGE.match(token)
        if _INT.match(token):
            out.append(int(token))
        elif m and int(m[1]) <= int(m[2]) and int(m[2]) - int(m[1]) < MAX_RANGE:
            out.extend(range(int(m[1]), int(m[2]) + 1))
        else:
            out.append(token)
    return out


def cells_text(cells) -> str:
    """[0, 1, 2, 3, 7] -> '0-3, 7' (runs of three or more as ranges)."""
    cells = sorted(cells)
    parts, i = [], 0
    while i < len(cells):
        j = i
        while j + 1 < len(cells) and cells[j + 1] == cells[j] + 1:
            j += 1
        parts += [f"{cells[i]}-{cells[j]}"] if j - i >= 2 else [str(c) for c in cells[i:j + 1]]
        i = j + 1
    return ", ".join(parts)


def parse_cell(text: str) -> Any:
    """One cell ('21' -> 21); anything else stays as typed."""
    t = str(text).strip()
    return int(t) if _INT.match(t) else t


def press_names(text: str) -> list[str]:
    """'menu, ok' -> ['menu', 'ok'] (names may hold spaces; commas separate them)."""
    return [p.strip() for p in str(text).split(",") if p.strip()]


@dataclass
class ButtonRow:
    name: Any
    size: Any
    pinned: str = ""         # a cell, or blank: not pinned
    allowed: str = ""        # cells, or blank: every cell that is not forbidden


@dataclass
class SequenceRow:
    presses: str             # button names, comma-separated
    count: Any = 1


@dataclass
class Draft:
    """The Design tab's values as typed (see the module docstring)."""

    name: Any
    canvas: dict[str, Any]
    buttons: list[ButtonRow]
    sequences: list[SequenceRow]
    rest_s: Any = 0.0
    forbidden: str = ""
    people: list[dict] = field(default_factory=list)    # carried as the design has them

    @classmethod
    def of(cls, design: Design) -> "Draft":
        d = design.to_dict()
        pinned, allowed = d["constraints"]["pinned"], d["constraints"]["allowed"]
        buttons = [ButtonRow(b["name"], b["size"],
                             str(pinned[b["name"]]) if b["name"] in pinned else "",
                             cells_text(allowed[b["name"]]) if b["name"] in allowed else "")
                   for b in d["buttons"]]
        sequences = [SequenceRow(", ".join(s["presses"]), s["count"])
                     for s in d["task"]["sequences"]]
        canvas = {k: dict(v) if isinstance(v, dict) else v for k, v in d["canvas"].items()}
        return cls(d["name"], canvas, buttons, sequences, d["task"]["rest_s"],
                   cells_text(d["constraints"]["forbidden"]), copy.deepcopy(d["people"]))

    def copy(self) -> "Draft":
        return copy.deepcopy(self)

    # -- placement ranges ------------------------------------------------------------------
    def is_range(self, key: str) -> bool:
        return isinstance(self.canvas.get(key), dict)

    def make_range(self, key: str) -> None:
        """Turn the fixed placement value ``key`` into a range around it (three values:
        value - d, value, value + d; shifted to stay inside the key's limits); a range
        stays as it is."""
        if key not in PLACEMENT_KEYS:
            raise ValueError(f"{key!r} is not a placement key; expected one of "
                             f"{', '.join(PLACEMENT_KEYS)}")
        if self.is_range(key):
            return
        v = number(self.canvas.get(key, PLACEMENT_DEFAULTS[key]))
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            v = PLACEMENT_DEFAULTS[key]
        d = NEW_RANGE_STEP[key]
        lo_lim, hi_lim = _LIMITS[key]
        lo, hi = v - d, v + d
        if lo <= lo_lim if key == "distance" else lo < lo_lim:
            lo, hi = v, v + 2 * d
        elif hi > hi_lim:
            lo, hi = v - 2 * d, v
        self.canvas[key] = {"min": round(lo, 9) + 0.0, "max": round(hi, 9) + 0.0, "step": d}

    def make_fixed(self, key: str, value: Any = None) -> None:
        """Turn the range ``key`` into one value: ``value`` (the placement in use), or the
        range's middle grid value (its min where the range is malformed)."""
        r = self.canvas.get(key)
        if not isinstance(r, dict):
            return
        if value is None:
            lo, hi, step = (number(r.get(p)) for p in RANGE_PARTS)
            try:    # the grid's middle value (as Design.default_placement), not the grid
                n = int(round((float(hi) - float(lo)) / float(step)))
                value = round(lo + n // 2 * step, 9) + 0.0 if lo < hi and step > 0 else lo
            except (TypeError, ValueError, OverflowError, ZeroDivisionError):
                value = lo if isinstance(lo, (int, float)) else PLACEMENT_DEFAULTS[key]
        self.canvas[key] = value

    def set_range(self, key: str, part: str, value: Any) -> None:
        """One part (min, max or step) of the range ``key``, as typed."""
        if part not in RANGE_PARTS:
            raise ValueError(f"{part!r}; expected one of {', '.join(RANGE_PARTS)}")
        self.make_range(key)
        self.canvas[key][part] = value

    # -- the design it means -------------------------------------------------------------
    def data(self) -> dict:
        """The plain data of the design file these values make."""
        canvas = {k: {p: number(x) for p, x in v.items()} if isinstance(v, dict)
                  else integer(v) if k in INTEGER_KEYS else number(v)
                  for k, v in self.canvas.items()}
        constraints = {
            "pinned": {b.name: parse_cell(b.pinned) for b in self.buttons
                       if str(b.pinned).strip()},
            "forbidden": parse_cells(self.forbidden),
            "allowed": {b.name: parse_cells(b.allowed) for b in self.buttons
                        if str(b.allowed).strip()}}
        out = {"name": self.name, "canvas": canvas,
               "buttons": [{"name": b.name, "size": number(b.size)} for b in self.buttons],
               "task": {"sequences": [{"presses": press_names(s.presses),
                                       "count": integer(s.count)} for s in self.sequences],
                        "rest_s": number(self.rest_s)},
               "constraints": constraints}
        if self.people:
            out["people"] = copy.deepcopy(self.people)
        return out

    def check(self, source: str) -> Design:
        """The Design, or the DesignError (one line) a file with this data gives."""
        design = design_from_data(self.data(), source=source,
                                  default_name=str(self.name or "design"))
        return design

    # -- edits that touch more than one value --------------------------------------------
    def rename_button(self, index: int, new: str) -> None:
        """Rename a button and every press of it in the sequences."""
        old = self.buttons[index].name
        self.buttons[index].name = new
        if not isinstance(old, str) or not old.strip():
            return
        for s in self.sequences:
            names = press_names(s.presses)
            if old.strip() in names:
                s.presses = ", ".join(new if p == old.strip() else p for p in names)

    def add_button(self) -> int:
        """A new button (the next free name 'button N'); returns its index."""
        taken = {b.name for b in self.buttons}
        k = len(self.buttons) + 1
        while f"button {k}" in taken:
            k += 1
        size = NEW_BUTTON_SIZE
        try:
            cols, rows = integer(self.canvas["cols"]), integer(self.canvas["rows"])
            fit = min(float(self.canvas["width"]) / cols, float(self.canvas["height"]) / rows)
            size = min(size, round(0.8 * fit, 3)) if fit > 0 else size
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            pass
        self.buttons.append(ButtonRow(f"button {k}", size))
        return len(self.buttons) - 1

    def remove_button(self, index: int) -> None:
        """Remove a button and its presses (a sequence left empty goes too)."""
        gone = self.buttons.pop(index).name
        kept = []
        for s in self.sequences:
            names = [p for p in press_names(s.presses) if p != gone]
            names = [p for k, p in enumerate(names) if k == 0 or p != names[k - 1]]
            if names:
                s.presses = ", ".join(names)
                kept.append(s)
        self.sequences = kept or [SequenceRow(", ".join(str(b.name) for b in self.buttons))]

    def add_sequence(self) -> int:
        """A new sequence pressing every button once, in layout order; returns its index."""
        self.sequences.append(SequenceRow(", ".join(str(b.name) for b in self.buttons)))
        return len(self.sequences) - 1

    def remove_sequence(self, index: int) -> None:
        self.sequences.pop(index)


_DESIGN_PREFIX = re.compile(r"^design '((?:[^'\\]|\\.)*)': ")
_BUTTON = re.compile(r"\bbuttons\[(\d+)\]")
_SEQUENCE = re.compile(r"\btask\.sequences\[(\d+)\](?:\.presses\[(\d+)\])?")
_PERSON = re.compile(r"\bpeople\[(\d+)\]")


def form_words(message: str, name: str, buttons=(), people=()) -> str:
    """A design's one-line error as the form shows it: the design named ``name`` (its
    current name, not the file or name it started from) and its buttons, sequences and
    people 1-based, as the form lists them, before the design file's own key:
    "design 'kiosk', button 4 'menu': buttons[3].size = 0.2 is not allowed; ...".
    ``buttons`` and ``people``: their names, in order (where known)."""
    rest = _DESIGN_PREFIX.sub("", message, count=1)
    where = []
    for m in _BUTTON.finditer(rest):
        i = int(m.group(1))
        named = f" {str(buttons[i])!r}" if i < len(buttons) and str(buttons[i]).strip() else ""
        where.append(f"button {i + 1}{named}")
    for m in _SEQUENCE.finditer(rest):
        where.append(f"Sequence {int(m.group(1)) + 1}"
                     + (f", press {int(m.group(2)) + 1}" if m.group(2) is not None else ""))
    for m in _PERSON.finditer(rest):
        i = int(m.group(1))
        named = f" {str(people[i])!r}" if i < len(people) and str(people[i]).strip() else ""
        where.append(f"person {i + 1}{named}")
    head = ", ".join([f"design {name!r}", *dict.fromkeys(where)])
    return f"{head}: {rest}"
