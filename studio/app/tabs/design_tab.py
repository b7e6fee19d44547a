"""The Design tab: edit the session's design, open design files and save them.

The form holds what the designer types (``designform.Draft``): the canvas (size,
distance, right, up, tilt, rows, cols; each of distance, right, up and tilt fixed or a
range of placements, min, max and step, which the Layout tab's Placement folder then
offers), the buttons (add, remove, rename, resize, and
each one's pinned cell and allowed cells), the sequences (presses by button name, and
counts), the rest between sequences, and the forbidden cells. Every edit is validated at
once as a design file with the same values would be (``Draft.check``): a valid edit
becomes the session's design (the 3D scene, the Layout tab and the evaluation follow;
the layout moves as little as the new constraints need), a malformed one shows
``studio.design.design``'s one-line ``DesignError`` inline and changes nothing else.

Open: a built-in design or a design kept in the store, or a design file (TOML or JSON)
from the computer. Save: the design goes into the store (keyed by its hash) and is
written as ``sessions/designs/<name>.toml`` (or ``.json``), offered as a download.
Saving a layout in the Sessions tab, or starting a job, keeps its design in the store too.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable

import viser

from studio.app import events
from studio.app.designfile import design_text, file_name, read_design
from studio.app.designform import CANVAS_KEYS, RANGE_PARTS, Draft, form_words
from studio.app.download import offer, where
from studio.app.tabs.tab import Tab, error_markdown
from studio.app.upload import CheckedUpload
from studio.design.design import (
    BUILTIN,
    MAX_BUTTONS,
    PLACEMENT_KEYS,
    Design,
    DesignError,
    builtin_design,
)
from studio.errors import StudioError
from studio.glossary import PLACEMENT_UNITS

CANVAS_FIELDS = {   # key: (label, step, hint)
    "width": ("Width (m)", 0.001, "the canvas's width, metres"),
    "height": ("Height (m)", 0.001, "the canvas's height, metres"),
    "distance": ("Distance (m)", 0.001, "metres in front of the eyes"),
    "right": ("Right (m)", 0.001, "canvas centre to the user's right of the eyes; negative: left"),
    "up": ("Up (m)", 0.001, "canvas centre above the eyes; negative: below"),
    "tilt": ("Tilt (degrees)", 0.1, "the top edge leaning away from the user"),
    "rows": ("Rows", 1, "cells top to bottom (cell = row * cols + col)"),
    "cols": ("Cols", 1, "cells from the user's left"),
}
PLACEMENT_MODES = ("fixed", "range")    # a placement key: one value, or {min, max, step}
MODE_LABELS = {"distance": "Distance is", "right": "Right is", "up": "Up is", "tilt": "Tilt is"}
RANGE_LABELS = {"distance": "Distance", "right": "Right", "up": "Up", "tilt": "Tilt"}
SAVE_FORMATS = ("Save TOML", "Save JSON")
BUTTON_ACTIONS = ("Add button", "Remove button")
SEQUENCE_ACTIONS = ("Add sequence", "Remove sequence")
BUILTIN_SUFFIX = " (built-in)"


def button_option(k: int, name) -> str:
    return f"{k + 1}: {name}"


def sequence_option(j: int) -> str:
    return f"Sequence {j + 1}"


def _index(option: str, sep: str, part: int = 0) -> int:
    """The 0-based index an option names ('2: ok' -> 1, 'Sequence 3' -> 2); -1 for none."""
    try:
        return int(option.split(sep)[part]) - 1
    except (ValueError, IndexError):
        return -1


class DesignTab(Tab):
    title = "Design"
    icon = viser.Icon.PENCIL

    def __init__(self, app):
        super().__init__(app)
        app.events.on(events.DESIGN_SHOWN, self._on_design_shown)
        app.events.on(events.LAYOUTS_SAVED, lambda select=None: self.refresh_designs())
        self.button = 0              # the button the Buttons folder shows
        self.sequence = 0            # the sequence the Task folder shows
        self.designs: dict[str, object] = {}   # label in the Designs list -> hash or built-in name
        self.gui_field_errors: dict[str, object] = {}   # field -> the error line under it
        self.error_field: str | None = None    # the field whose edit made the form's error

    # -- GUI -------------------------------------------------------------------------------
    def build(self, gui) -> None:
        self.gui_status = gui.add_markdown("")
        self.gui_error = gui.add_markdown("")
        with gui.add_folder("Open and save"):
            self.gui_designs = gui.add_dropdown(
                "Designs", ("(none)",), hint="the built-in designs and those kept in the store")
            self.gui_open = gui.add_button("Open design", icon=viser.Icon.FOLDER_OPEN)
            self.gui_open.on_click(lambda ev: self.open_listed(self.gui_designs.value))
            self.gui_upload = gui.add_upload_button("Open design file (TOML or JSON)",
                                                    icon=viser.Icon.UPLOAD,
                                                    mime_type=".toml,.json")
            self.gui_upload.on_upload(lambda ev: self.open_file(ev.target.value.content,
                                                                ev.target.value.name))
            self.upload = CheckedUpload(self.app.server, self.gui_upload, read_design)
            self.gui_save = gui.add_button_group("Save design", SAVE_FORMATS)
            self.gui_save.on_click(lambda ev: self.save_design(
                "json" if ev.target.value == SAVE_FORMATS[1] else "toml", ev.client))
            self.gui_file_message = gui.add_markdown("")
        with gui.add_folder("Canvas"):
            self.gui_name = gui.add_text("Design name", "")
            self.gui_name.on_update(self._on(lambda v: self.set_name(v)))
            self._slot(gui, "name")
            self.gui_canvas = {}
            self.gui_modes = {}      # placement key -> its fixed | range dropdown
            self.gui_ranges = {}     # placement key -> {min, max, step: number handle}
            for key in CANVAS_KEYS:
                label, step, hint = CANVAS_FIELDS[key]
                if key in PLACEMENT_KEYS:
                    mode = gui.add_dropdown(
                        MODE_LABELS[key], PLACEMENT_MODES, initial_value=PLACEMENT_MODES[0],
                        hint=f"fixed: one value; range: placements min to max in steps, "
                             f"which the Layout tab's Placement folder offers ({hint})")
                    mode.on_update(self._on(lambda v, key=key: self.set_canvas_mode(key, v)))
                    self.gui_modes[key] = mode
                h = gui.add_number(label, 0 if step == 1 else 0.0, step=step, hint=hint)
                h.on_update(self._on(lambda v, key=key: self.set_canvas(key, v)))
                self.gui_canvas[key] = h
                if key in PLACEMENT_KEYS:
                    parts = {}
                    for part in RANGE_PARTS:
                        ph = gui.add_number(f"{RANGE_LABELS[key]} {part} ({PLACEMENT_UNITS[key]})",
                                            0.0, step=step, visible=False,
                                            hint=f"the range's {part} ({hint})")
                        ph.on_update(self._on(
                            lambda v, key=key, part=part: self.set_canvas_range(key, part, v)))
                        parts[part] = ph
                    self.gui_ranges[key] = parts
                self._slot(gui, key)
        with gui.add_folder("Buttons"):
            self.gui_button = gui.add_dropdown("Button", (button_option(0, ""),),
                                               hint="the button edited below (layout order)")
            self.gui_button.on_update(self._on(lambda v: self.select_button(_index(v, ":"))))
            self.gui_button_name = gui.add_text("Button name", "")
            self.gui_button_name.on_update(self._on(lambda v: self.rename_button(self.button, v)))
            self._slot(gui, "button name")
            self.gui_button_size = gui.add_number("Size (m)", 0.0, step=0.001,
                                                  hint="side of the square button, metres; "
                                                       "it must fit inside its cell")
            self.gui_button_size.on_update(self._on(lambda v: self.resize_button(self.button, v)))
            self._slot(gui, "size")
            self.gui_pinned = gui.add_text("Pinned cell", "",
                                           hint="the only cell this button may use; blank: "
                                                "not pinned (constraints.pinned)")
            self.gui_pinned.on_update(self._on(lambda v: self.pin_button(self.button, v)))
            self._slot(gui, "pinned")
            self.gui_allowed = gui.add_text("Allowed cells", "",
                                            hint="e.g. 0-7, 12; blank: every cell that is not "
                                                 "forbidden (constraints.allowed)")
            self.gui_allowed.on_update(self._on(lambda v: self.allow_cells(self.button, v)))
            self._slot(gui, "allowed")
            self.gui_button_actions = gui.add_button_group("Buttons", BUTTON_ACTIONS)
            self.gui_button_actions.on_click(
                lambda ev: self.add_button() if ev.target.value == BUTTON_ACTIONS[0]
                else self.remove_button(self.button))
            self._slot(gui, "buttons")
        with gui.add_folder("Task"):
            self.gui_sequence = gui.add_dropdown("Sequence", (sequence_option(0),))
            self.gui_sequence.on_update(self._on(lambda v: self.select_sequence(_index(v, " ", -1))))
            self.gui_presses = gui.add_text("Presses", "",
                                            hint="button names in the order pressed, separated "
                                                 "by commas")
            self.gui_presses.on_update(self._on(lambda v: self.set_presses(self.sequence, v)))
            self._slot(gui, "presses")
            self.gui_count = gui.add_number("Count", 1, step=1, hint="times per trial")
            self.gui_count.on_update(self._on(lambda v: self.set_count(self.sequence, v)))
            self._slot(gui, "count")
            self.gui_sequence_actions = gui.add_button_group("Sequences", SEQUENCE_ACTIONS)
            self.gui_sequence_actions.on_click(
                lambda ev: self.add_sequence() if ev.target.value == SEQUENCE_ACTIONS[0]
                else self.remove_sequence(self.sequence))
            self._slot(gui, "sequences")
            self.gui_rest = gui.add_number("Rest between sequences (s)", 0.0, step=0.1,
                                           hint="seconds the arm rests, lowered, between two "
                                                "sequences")
            self.gui_rest.on_update(self._on(lambda v: self.set_rest(v)))
            self._slot(gui, "rest")
        with gui.add_folder("Constraints"):
            self.gui_forbidden = gui.add_text("Forbidden cells", "",
                                              hint="cells no button may use, e.g. 0, 7, 24-26")
            self.gui_forbidden.on_update(self._on(lambda v: self.forbid(v)))
            self._slot(gui, "forbidden")
            gui.add_markdown("<small>A button's pinned and allowed cells: Buttons, above.</small>")
        with gui.add_folder("Check"):
            self.gui_summary = gui.add_markdown("")
        self.redraw_form()
        self.redraw_summary()

    def _slot(self, gui, field: str) -> None:
        """An empty line under a field: its error goes there, in red, while it has one."""
        self.gui_field_errors[field] = gui.add_markdown("")

    def ready(self) -> None:
        self.refresh_designs()
        self.app.check_design()

    @staticmethod
    def _on(action: Callable[[object], object]):
        """A GUI callback for the designer's own edits (the server's updates have no client)."""
        def cb(ev) -> None:
            if ev.client is not None:
                action(ev.target.value)
        return cb

    # -- showing ---------------------------------------------------------------------------
    def _on_design_shown(self, from_form: bool) -> None:
        if not from_form:            # the form keeps what is typed there
            self.redraw_form()
        self.redraw_summary()

    def redraw_form(self) -> None:
        """Every field from the draft (after an open, a switch or an undo; under the lock)."""
        with self.app.lock:
            d = self.app.state.draft
            self.button = min(self.button, max(len(d.buttons) - 1, 0))
            self.sequence = min(self.sequence, max(len(d.sequences) - 1, 0))
            self.gui_name.value = str(d.name)
            self._redraw_canvas()
            self._redraw_button()
            self._redraw_sequence()
            self.gui_rest.value = d.rest_s if isinstance(d.rest_s, (int, float)) else 0.0
            self.gui_forbidden.value = d.forbidden
            self._show_error()

    def _redraw_canvas(self) -> None:
        """The canvas fields; a placement key shows its value or its range's three parts."""
        d, st = self.app.state.draft, self.app.state
        for key, h in self.gui_canvas.items():
            v = d.canvas.get(key, 0)
            if key not in PLACEMENT_KEYS:
                h.value = v
                continue
            ranged = d.is_range(key)
            self.gui_modes[key].value = PLACEMENT_MODES[ranged]
            h.visible = not ranged
            if not ranged:
                h.value = v
            else:     # (hidden) where the canvas floats now: the value "fixed" would keep
                h.value = getattr(st.design.canvas, key)
            for part, ph in self.gui_ranges[key].items():
                ph.visible = ranged
                x = v.get(part) if ranged else None
                if isinstance(x, (int, float)) and not isinstance(x, bool):
                    ph.value = x

    def _redraw_button(self) -> None:
        d = self.app.state.draft
        self.gui_button.options = tuple(button_option(k, b.name)
                                        for k, b in enumerate(d.buttons)) or ("(no buttons)",)
        if not d.buttons:
            return
        b = d.buttons[self.button]
        self.gui_button.value = button_option(self.button, b.name)
        self.gui_button_name.value = str(b.name)
        self.gui_button_size.value = b.size if isinstance(b.size, (int, float)) else 0.0
        self.gui_pinned.value = str(b.pinned)
        self.gui_allowed.value = str(b.allowed)

    def _redraw_sequence(self) -> None:
        d = self.app.state.draft
        self.gui_sequence.options = tuple(sequence_option(j) for j in range(len(d.sequences))) \
            or ("(no sequences)",)
        if not d.sequences:
            return
        s = d.sequences[self.sequence]
        self.gui_sequence.value = sequence_option(self.sequence)
        self.gui_presses.value = s.presses
        self.gui_count.value = s.count if isinstance(s.count, (int, float)) else 1

    def _show_error(self) -> None:
        """The form's error at the top, under the field whose edit made it, and in the
        Check folder (which then checks nothing: the design in use is the last valid one)."""
        st = self.app.state
        err = st.design_error
        self.gui_error.content = error_markdown(err) if err else ""
        for field, slot in self.gui_field_errors.items():
            slot.content = error_markdown(err) if err and field == self.error_field else ""
        if err:
            self.gui_summary.content = (
                error_markdown(f"Not valid: {err}") + f"\n\nThe studio still uses the last "
                f"valid design, '{st.design.name}'; fix the field to check the form again.")

    def redraw_summary(self) -> None:
        """The header of the session's design (under the lock); its check (``design
        check``'s text, which counts the feasible layouts) follows from the design worker."""
        with self.app.lock:
            st = self.app.state
            design = st.ranged if st.ranged is not None else st.design
            n = len(design.placements())
            where = (f"; {n} placements of its canvas (Layout tab, Placement)"
                     if design.ranges else "")
            self.gui_status.content = (f"Design **{design.name}** (hash {design.hash}), from "
                                       f"{st.design_source}: {design.n_buttons} buttons on a "
                                       f"{design.canvas.rows} x {design.canvas.cols} grid"
                                       f"{where}")
            self.gui_summary.content = "Checking the design (counting its feasible layouts)..."

    def show_check(self, text: str) -> None:
        """``design check``'s text for the session's design (under the lock); while the
        form has an error, the error stays instead (the check is of the last valid design)."""
        if self.app.state.design_error:
            return
        self.gui_summary.content = "\n".join(f"- {line}" for line in text.splitlines())

    def refresh_designs(self, select: str | None = None) -> None:
        """The Designs list: the built-ins, then the store's designs (newest first)."""
        labels: dict[str, object] = {f"{n}{BUILTIN_SUFFIX}": n for n in BUILTIN}
        kept = self.app.store.list_designs()
        names = [d.name for d in kept]
        for d in kept:
            label = d.name if names.count(d.name) == 1 and d.name not in BUILTIN \
                else f"{d.name} · {d.hash[:6]}"
            labels[label] = d.hash
        self.designs = labels
        self.gui_designs.options = tuple(labels)
        if select in labels:
            self.gui_designs.value = select
        elif self.gui_designs.value not in labels:
            self.gui_designs.value = next(iter(labels))

    def label_of(self, design: Design) -> str | None:
        """The Designs list's label of a kept or built-in design."""
        for label, ref in self.designs.items():
            if ref == design.hash or ref in BUILTIN and builtin_design(ref) == design:
                return label
        return None

    # -- the designer's edits --------------------------------------------------------------
    def edit(self, change: Callable[[Draft], object], field: str | None = None) -> bool:
        """Change the draft and validate it: True (and the session follows) when it is a
        design, else False with the DesignError line shown inline, under ``field`` (the
        field edited) as well as at the top."""
        with self.app.lock:
            change(self.app.state.draft)
            return self._apply(field)

    def _apply(self, field: str | None = None) -> bool:
        st = self.app.state
        try:
            design = st.draft.check(st.design_source)
        except DesignError as exc:
            d = st.draft
            name = str(d.name).strip() or st.design.name
            st.design_error = form_words(str(exc), name, [b.name for b in d.buttons],
                                         [p.get("name", "") for p in d.people])
            self.error_field = field
            self._show_error()
            return False
        had_error = bool(st.design_error)
        st.design_error = ""
        self.error_field = None
        self._show_error()
        current = st.ranged if st.ranged is not None else st.design   # what the form edits
        if had_error and design == current:       # back to the design in use: check it again
            self.redraw_summary()
            self.app.check_design()
        if design != current:
            self.app.editor.set_design(design, from_form=True)
        return True

    def set_name(self, name) -> bool:
        return self.edit(lambda d: setattr(d, "name", name), "name")

    def set_canvas(self, key: str, value) -> bool:
        return self.edit(lambda d: d.canvas.__setitem__(key, value), key)

    def set_canvas_mode(self, key: str, mode: str) -> bool:
        """A placement key fixed (at the value the canvas has now) or a range (around its
        value: three placements), as the designer chose; the fields follow."""
        if key not in PLACEMENT_KEYS or mode not in PLACEMENT_MODES:
            return False
        with self.app.lock:
            st = self.app.state

            def change(d: Draft) -> None:
                if mode == "range":
                    d.make_range(key)
                else:      # the value where the canvas floats now, if the ranges placed it
                    now = st.design.placement.get(key) if st.ranged is not None else None
                    d.make_fixed(key, now)
            ok = self.edit(change, key)
            self._redraw_canvas()
            return ok

    def set_canvas_range(self, key: str, part: str, value) -> bool:
        """One part (min, max or step) of the range of a placement key."""
        return self.edit(lambda d: d.set_range(key, part, value), key)

    def select_button(self, k: int) -> None:
        with self.app.lock:
            if 0 <= k < len(self.app.state.draft.buttons):
                self.button = k
                self._redraw_button()

    def rename_button(self, k: int, name) -> bool:
        def change(d: Draft) -> None:
            d.rename_button(k, name)
        ok = self.edit(change, "button name")
        with self.app.lock:
            self._redraw_button_list()
            self._redraw_sequence()
        return ok

    def _redraw_button_list(self) -> None:
        d = self.app.state.draft
        self.gui_button.options = tuple(button_option(i, b.name) for i, b in enumerate(d.buttons))
        if d.buttons:
            self.gui_button.value = button_option(self.button, d.buttons[self.button].name)

    def resize_button(self, k: int, size) -> bool:
        return self.edit(lambda d: setattr(d.buttons[k], "size", size), "size")

    def pin_button(self, k: int, cell_text: str) -> bool:
        return self.edit(lambda d: setattr(d.buttons[k], "pinned", cell_text), "pinned")

    def allow_cells(self, k: int, cells_text: str) -> bool:
        return self.edit(lambda d: setattr(d.buttons[k], "allowed", cells_text), "allowed")

    def add_button(self) -> bool:
        with self.app.lock:
            if len(self.app.state.draft.buttons) >= MAX_BUTTONS:
                self.gui_file_message.content = error_markdown(
                    f"A design has at most {MAX_BUTTONS} buttons.")
                return False
            ok = self.edit(lambda d: setattr(self, "button", d.add_button()), "buttons")
            self._redraw_button()
            return ok

    def remove_button(self, k: int) -> bool:
        with self.app.lock:
            if not 0 <= k < len(self.app.state.draft.buttons):
                return False
            ok = self.edit(lambda d: d.remove_button(k), "buttons")
            self.button = max(0, min(self.button, len(self.app.state.draft.buttons) - 1))
            self._redraw_button()
            self._redraw_sequence()
            return ok

    def select_sequence(self, j: int) -> None:
        with self.app.lock:
            if 0 <= j < len(self.app.state.draft.sequences):
                self.sequence = j
                self._redraw_sequence()

    def set_presses(self, j: int, text: str) -> bool:
        return self.edit(lambda d: setattr(d.sequences[j], "presses", text), "presses")

    def set_count(self, j: int, count) -> bool:
        return self.edit(lambda d: setattr(d.sequences[j], "count", count), "count")

    def add_sequence(self) -> bool:
        with self.app.lock:
            ok = self.edit(lambda d: setattr(self, "sequence", d.add_sequence()), "sequences")
            self._redraw_sequence()
            return ok

    def remove_sequence(self, j: int) -> bool:
        with self.app.lock:
            if not 0 <= j < len(self.app.state.draft.sequences):
                return False
            ok = self.edit(lambda d: d.remove_sequence(j), "sequences")
            self.sequence = max(0, min(self.sequence, len(self.app.state.draft.sequences) - 1))
            self._redraw_sequence()
            return ok

    def set_rest(self, rest_s) -> bool:
        return self.edit(lambda d: setattr(d, "rest_s", rest_s), "rest")

    def forbid(self, cells_text: str) -> bool:
        return self.edit(lambda d: setattr(d, "forbidden", cells_text), "forbidden")

    # -- open ------------------------------------------------------------------------------
    def open_design(self, design: Design, source: str, message: str = "") -> None:
        """Make ``design`` the session's (the form, the scene and the layout follow)."""
        with self.app.lock:
            self.button = self.sequence = 0
            self.app.editor.set_design(design, source=source)
            self.gui_file_message.content = message or f"Opened design '{design.name}'."
            label = self.label_of(design)
            if label is not None:
                self.gui_designs.value = label

    def open_listed(self, label: str) -> bool:
        """Open a design of the Designs list (a built-in or one kept in the store)."""
        ref = self.designs.get(label)
        try:
            if ref in BUILTIN:
                design, source = builtin_design(ref), ref
            elif ref is not None:
                kept = self.app.store.get_design(ref)
                design, source = kept.design(), kept.name
            else:
                raise StudioError(f"no design {label!r} in the list")
        except StudioError as exc:
            self.gui_file_message.content = error_markdown(f"Not opened: {exc}")
            return False
        self.open_design(design, source)
        return True

    def open_file(self, content: bytes, filename: str) -> bool:
        """Open an uploaded design file; a malformed one shows its DesignError line inline
        and changes nothing."""
        try:
            design = read_design(content, filename)
        except DesignError as exc:
            with self.app.lock:
                self.gui_file_message.content = error_markdown(f"Not opened: {exc}")
                self.gui_error.content = error_markdown(str(exc))
            return False
        self.open_design(design, filename, f"Opened design file '{filename}'.")
        return True

    # -- save ------------------------------------------------------------------------------
    def save_design(self, fmt: str = "toml", client=None) -> Path | None:
        """Keep the session's design in the store and write it as a design file
        (``sessions/designs/<name>.<fmt>``), offered as a download. Refused while the form
        holds an error (the design is the last valid one; fix the form first)."""
        app = self.app
        with app.lock:
            st = app.state
            if st.design_error:
                self.gui_file_message.content = error_markdown(
                    f"Not saved: the form has an error ({st.design_error}); fix it first.")
                return None
            design = st.ranged if st.ranged is not None else st.design   # with its ranges
        app.store.save_design(design)
        text = design_text(design, fmt)
        folder = app.store.path.parent / "designs"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / file_name(design, fmt)
        path.write_text(text, encoding="utf-8")
        offer(client, path)
        with app.lock:
            self.refresh_designs()
            label = self.label_of(design)
            if label is not None:
                self.gui_designs.value = label
            self.gui_file_message.content = (f"Saved design '{design.name}' (hash "
                                             f"{design.hash}) in the store; the file is "
                                             f"{where(path, client)}.")
        return path
