"""What `design check` prints, and the commented template `design new` writes."""

from __future__ import annotations

from studio.design.design import Design
from studio.design.space import EXHAUSTIVE_LIMIT, LayoutSpace


def _count(n: int, noun: str) -> str:
    return f"{n:,} {noun}{'' if n == 1 else 's'}"


def check_report(design: Design) -> tuple[dict, str]:
    """(JSON payload, text) describing what a designer needs to trust the file. A button's
    allowed cells are those it can hold in some feasible layout (``LayoutSpace.usable``:
    not forbidden, in its ``allowed`` list, and not pinned to another button)."""
    space = LayoutSpace(design)
    n_layouts = space.count()
    c = design.canvas
    counts = design.task.press_counts(design.n_buttons)
    never = [design.button_names[b] for b, k in enumerate(counts) if k == 0]
    payload = {
        "design": design.ident(),
        "canvas": {"width": c.width, "height": c.height, "distance": c.distance,
                   "right": c.right, "up": c.up, "tilt": c.tilt, "rows": c.rows, "cols": c.cols,
                   "cell_width": c.cell_width, "cell_height": c.cell_height},
        "buttons": [{"name": b.name, "size": b.size, "presses_per_trial": counts[i],
                     "cells_allowed": len(space.usable(i))}
                    for i, b in enumerate(design.buttons)],
        "presses_per_trial": design.task.presses_per_trial,
        "sequences": len(design.task.sequences),
        "rest_s": design.task.rest_s,
        "feasible_layouts": n_layouts,
        "exhaustive_fits": n_layouts <= EXHAUSTIVE_LIMIT,
        "people": [{"name": p.name, "arm": p.arm, "sex": p.sex, "percentile": p.percentile,
                    "strength": p.strength, "share": s}
                   for p, s in zip(design.people, design.shares)],
        "warnings": [f"button {n!r} is never pressed: its cell does not change any effort"
                     for n in never],
    }
    place = [f"{c.distance:.2f} m in front of the eyes"]
    if c.right:
        place.append(f"{abs(c.right):.2f} m to the user's {'right' if c.right > 0 else 'left'}")
    if c.up:
        place.append(f"{abs(c.up):.2f} m {'above' if c.up > 0 else 'below'} eye height")
    if c.tilt:
        place.append(f"tilted {c.tilt:g} degrees (top edge away)")
    lines = [f"design {design.name!r} (hash {design.hash}) is valid",
             f"canvas {c.width:.2f} x {c.height:.2f} m, " + ", ".join(place),
             f"grid {c.rows} x {c.cols} = {c.n_cells} cells of {c.cell_width:.3f} x "
             f"{c.cell_height:.3f} m (cell = row * {c.cols} + col, row 0 at the top)"]
    for i, b in enumerate(design.buttons):
        lines.append(f"  button {i + 1} {b.name!r}: {b.size:.3f} m, pressed "
                     f"{_count(counts[i], 'time')} per trial, "
                     f"{_count(len(space.usable(i)), 'allowed cell')}")
    seq_text = "; ".join(" -> ".join(design.button_names[b] for b in s.presses)
                         + (f" (x{s.count})" if s.count > 1 else "")
                         for s in design.task.sequences)
    lines.append(f"task: {seq_text}; {design.task.presses_per_trial} presses per trial"
                 + (f", {design.task.rest_s:g} s rest between sequences" if design.task.rest_s
                    else ""))
    k = design.constraints
    if not k.empty:
        names = design.button_names
        parts = [f"{names[b]} pinned to {cell}" for b, cell in k.pinned]
        if k.forbidden:
            parts.append("forbidden " + ",".join(map(str, k.forbidden)))
        parts += [f"{names[b]} only in {','.join(map(str, cells))}" for b, cells in k.allowed]
        lines.append("constraints: " + "; ".join(parts))
    lines.append(f"{n_layouts:,} layouts satisfy the constraints"
                 + ("" if n_layouts <= EXHAUSTIVE_LIMIT else
                    f" (too many for exhaustive search, limit {EXHAUSTIVE_LIMIT:,})"))
    people = ", ".join(f"{p.name} ({p.arm} arm"
                       + (f", {p.sex} P{p.percentile:g}" if p.sex else "")
                       + (f", strength x{p.strength:g}" if p.strength != 1 else "")
                       + f", share {s:.2f})" for p, s in zip(design.people, design.shares))
    lines.append(f"people: {people}")
    lines += [f"warning: {w}" for w in payload["warnings"]]
    return payload, "\n".join(lines)


TEMPLATE = '''\
# A Fatigue Studio design: everything about the interface except where the buttons go.
# Check it with:  python -m studio design check THIS_FILE
# Use it with:    python -m studio evaluate --design THIS_FILE --layout 12,3,5
# Units: metres, seconds, degrees. Keys left out take the defaults shown.

name = "my panel"

[canvas]            # a plane in front of the eyes, facing the user
width = 0.64        # metres
height = 0.36
distance = 0.58     # metres in front of the eyes, along the facing direction
right = 0.0         # canvas centre to the user's right of the eyes (negative: left)
up = 0.0            # canvas centre above the eyes (negative: below)
tilt = 0            # degrees, top edge leaning away from the user
rows = 3
cols = 6            # cell = row * cols + col, row 0 at the top, col 0 at the user's left

# Buttons in layout order: the layout 12,3,5 puts the first button in cell 12.
[[buttons]]
name = "ok"
size = 0.10         # side of the square button, metres; must fit inside its cell
[[buttons]]
name = "cancel"
size = 0.08
[[buttons]]
name = "menu"
size = 0.06

[task]              # what the user does, by button name
sequences = [
  { presses = ["menu", "ok"], count = 3 },          # count: times per trial
  { presses = ["menu", "cancel"], count = 1 },
]
rest_s = 0.0        # seconds of rest, arm lowered, between sequences

[constraints]       # every optimizer and the editor respect these
pinned = {}         # button -> the only cell it may use, e.g. { ok = 9 }
forbidden = []      # cells no button may use, e.g. [0, 5]
allowed = {}        # button -> the cells it may use, e.g. { menu = [0, 1, 2] }

# Who uses it. Without [[people]]: one right-handed person, the model as built.
# [[people]]
# name = "small, left-handed"
# arm = "left"        # "right" or "left"
# sex = "female"      # "female" or "male", together with percentile (1-99), or neither
# percentile = 5
# strength = 1.0      # multiplier on every muscle's maximum force
# share = 0.5         # share of the population (normalized)
'''
