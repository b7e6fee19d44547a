"""Export a layout as JSON in metres (for a VR app) and import it back with validation.

The file (``format`` "fatigue-studio-layout") carries, since version 2, the design the
layout was made on (``design``: the keys of a design file, ``Design.to_dict``) and its
``design_hash``, the canvas, the cells, and each button's name, size and centre in
metres relative to the canvas centre (x to the user's right, y up, on the canvas plane).
Version 1 files (the method's three- and five-button tasks, ``task`` "three" or "five")
are still read. Import accepts a file whose cells are given, or whose positions land in
cells (within ``POSITION_TOLERANCE_M`` of a cell centre), checks the design (its
one-line ``DesignError``) and the layout against the design's grid and constraints, and
raises ImportRefused with one clear line otherwise. Import never writes anything: the
caller decides whether to save.
"""

from __future__ import annotations

import json
import math
from typing import Any, NamedTuple

from studio.design.design import (
    TASK_BUILTINS,
    Design,
    DesignError,
    builtin_design,
    design_from_data,
)
from studio.design.geometry import CANVAS, Canvas, Layout, LayoutError
from studio.design.space import LayoutSpace
from studio.errors import StudioError
from studio.store.names import design_name

FORMAT = "fatigue-studio-layout"
VERSION = 2
READS = (1, 2)
POSITION_TOLERANCE_M = 0.005
MAX_FILE_BYTES = 256 * 1024


class ImportRefused(StudioError):
    """A layout file that cannot be imported; the message says what is wrong."""


class Imported(NamedTuple):
    """An imported layout: its name, design, notes and cells (feasible for the design)."""

    name: str
    design: Design
    notes: str
    layout: Layout


def _canvas_json_v1(c: Canvas) -> dict:
    return {"width_m": c.width, "height_m": c.height, "distance_m": c.distance,
            "rows": c.rows, "cols": c.cols, "button_size_m": c.button_size}


def _canvas_json(c: Canvas) -> dict:
    return {"width_m": c.width, "height_m": c.height, "distance_m": c.distance,
            "right_m": c.right, "up_m": c.up, "tilt_deg": c.tilt, "rows": c.rows, "cols": c.cols}


def export_layout(layout: Layout, design: Design, name: str = "layout", notes: str = "") -> dict:
    """A JSON-ready dict: the design, and the buttons in layout order with their names,
    sizes and centres in metres."""
    cells = LayoutSpace(design).check(layout.cells)
    c = design.canvas
    buttons = []
    for i, cell in enumerate(cells):
        u, v = c.cell_uv(cell)
        row, col = c.row_col(cell)
        size = design.buttons[i].size
        buttons.append({"button": i + 1, "name": design.buttons[i].name, "cell": cell,
                        "row": row, "col": col, "x_m": round(u, 6), "y_m": round(v, 6),
                        "size_m": size, "width_m": size, "height_m": size})
    return {"format": FORMAT, "version": VERSION, "name": name, "notes": notes,
            "frame": "metres from the canvas centre on the canvas plane; x to the user's "
                     "right, y up; buttons in layout order",
            "design": design.to_dict(), "design_hash": design.hash,
            "canvas": _canvas_json(c), "cells": list(cells), "buttons": buttons}


def export_text(layout: Layout, design: Design, name: str = "layout", notes: str = "") -> str:
    return json.dumps(export_layout(layout, design, name, notes), indent=2) + "\n"


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ImportRefused(f"{what} is {value!r}; expected a number in metres")
    return float(value)


def _design_of(doc: dict) -> Design:
    """The file's design: version 2 carries it; version 1 names the method's task."""
    if doc["version"] == 1:
        task = doc.get("task", "three")
        if task not in TASK_BUILTINS:
            raise ImportRefused(f"task is {task!r}; expected one of {', '.join(TASK_BUILTINS)}")
        design = builtin_design(TASK_BUILTINS[task])
        cv = doc.get("canvas")
        if cv is not None:
            if not isinstance(cv, dict):
                raise ImportRefused(f"canvas is {cv!r}; expected an object")
            for key, expected in _canvas_json_v1(CANVAS).items():
                if key in cv and not (isinstance(cv[key], (int, float))
                                      and not isinstance(cv[key], bool)
                                      and abs(float(cv[key]) - expected) < 1e-6):
                    raise ImportRefused(f"canvas {key} is {cv[key]!r}; this studio's canvas has "
                                        f"{expected} (re-export the layout from a matching canvas)")
        return design
    if "design" not in doc:
        raise ImportRefused("the file has no design; expected the design the layout was made "
                            "on (version 2 files carry it)")
    try:
        design = design_from_data(doc["design"], source="layout file")
    except DesignError as exc:
        raise ImportRefused(str(exc)) from None
    return design


def parse_layout(content: bytes | str) -> Imported:
    """The layout an exported file holds, on its design; ImportRefused when malformed."""
    if isinstance(content, bytes):
        if len(content) > MAX_FILE_BYTES:
            raise ImportRefused(f"the file is {len(content)} bytes; a layout file is at most "
                                f"{MAX_FILE_BYTES} bytes")
        try:
            content = content.decode("utf-8")
        except UnicodeDecodeError:
            raise ImportRefused("the file is not UTF-8 text; expected a layout JSON file") from None
    if not content.strip():
        raise ImportRefused("the file is empty; expected a layout JSON file (Export layout "
                            "JSON writes one)")
    try:
        doc = json.loads(content)
    except json.JSONDecodeError as exc:
        raise ImportRefused(f"the file is not valid JSON ({exc.msg} at line {exc.lineno}, "
                            f"column {exc.colno})") from None
    if not isinstance(doc, dict):
        raise ImportRefused(f"the file holds a JSON {type(doc).__name__}; expected an object "
                            f"with format {FORMAT!r}")
    if doc.get("format") != FORMAT:
        raise ImportRefused(f"format is {doc.get('format')!r}; expected {FORMAT!r}")
    if doc.get("version") not in READS:
        raise ImportRefused(f"version is {doc.get('version')!r}; this studio reads versions "
                            f"{', '.join(map(str, READS))}")
    design = _design_of(doc)
    name = doc.get("name", "imported")
    try:
        name = design_name(name)
    except StudioError as exc:
        raise ImportRefused(str(exc)) from None
    notes = doc.get("notes", "")
    if not isinstance(notes, str):
        raise ImportRefused(f"notes are {notes!r}; expected text")
    cells = _cells_from(doc, design.canvas)
    why = LayoutSpace(design).why_infeasible(cells)
    if why is not None:
        raise ImportRefused(why)
    try:
        layout = Layout(tuple(cells), design.canvas)
    except LayoutError as exc:
        raise ImportRefused(str(exc)) from None
    return Imported(name, design, notes, layout)


def _cells_from(doc: dict, canvas: Canvas) -> list[int]:
    buttons = doc.get("buttons")
    cells = doc.get("cells")
    from_positions = None
    if buttons is not None:
        if not isinstance(buttons, list) or not buttons:
            raise ImportRefused(f"buttons is {buttons!r}; expected a non-empty list")
        from_positions = []
        for k, b in enumerate(buttons):
            if not isinstance(b, dict):
                raise ImportRefused(f"button entry {k + 1} is {b!r}; expected an object")
            if "x_m" not in b or "y_m" not in b:
                raise ImportRefused(f"button entry {k + 1} has no x_m/y_m position")
            x, y = _number(b["x_m"], f"button {k + 1} x_m"), _number(b["y_m"], f"button {k + 1} y_m")
            cell = canvas.cell_at_uv(x, y)
            if cell is None:
                raise ImportRefused(f"button {k + 1} at ({x:.3f}, {y:.3f}) m is off the canvas "
                                    f"({canvas.width} x {canvas.height} m)")
            cu, cv = canvas.cell_uv(cell)
            if math.hypot(x - cu, y - cv) > POSITION_TOLERANCE_M:
                raise ImportRefused(f"button {k + 1} at ({x:.3f}, {y:.3f}) m is not at a cell centre "
                                    f"(nearest: cell {cell} at ({cu:.3f}, {cv:.3f}) m)")
            from_positions.append(cell)
    if cells is not None:
        if not isinstance(cells, list) or not all(
                isinstance(c, int) and not isinstance(c, bool) for c in cells):
            raise ImportRefused(f"cells is {cells!r}; expected a list of integers "
                                f"0-{canvas.n_cells - 1}")
        if from_positions is not None and from_positions != cells:
            raise ImportRefused(f"cells {cells} disagree with the button positions, which are in "
                                f"cells {from_positions}")
        return cells
    if from_positions is None:
        raise ImportRefused("the file has neither cells nor buttons; expected at least one")
    return from_positions
