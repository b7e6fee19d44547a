"""The Sessions tab: save, load, rename, delete (with undo), export and import layouts.

A saved layout is a named layout on its design, with notes, kept in the store (its
design too, keyed by the design's hash). Loading one opens its design (the scene, the
Design and Layout tabs follow) and its layout. Saving under a name that is taken asks
first (replace it, keep both, or cancel); deleting asks first and can be undone (the
layout comes back with its notes and times). Export writes the selected saved layout as
JSON in metres with its design (``sessions/exports/<name>.layout.json``, format version
2) and offers it as a download; import reads such a file (or a version 1 file of the
method's designs) into the editor, opening its design (nothing is saved until the
designer saves it), and a refused file gets no "uploaded" toast.
"""

from __future__ import annotations

import dataclasses
import re
from datetime import datetime
from pathlib import Path

import viser

from studio.app import events
from studio.app.download import offer, where
from studio.app.sessions import ImportRefused, export_text, parse_layout
from studio.app.state import PendingSave
from studio.app.tabs.tab import Tab, error_markdown
from studio.app.upload import CheckedUpload
from studio.design.geometry import Layout
from studio.errors import StudioError
from studio.store import SavedLayout, StoreError
from studio.store.names import design_name, second_name

NO_LAYOUTS = "(none)"
SAVE_CHOICES = ("Replace", "Keep both", "Cancel")
DELETE_CHOICES = ("Yes, delete", "Cancel")


EXPORT_NODE = "/export/layout"     # where the studio draws an exported .glb


def _layout_text(cells) -> str:
    return ",".join(map(str, cells))


class SessionsTab(Tab):
    title = "Sessions"
    icon = viser.Icon.DEVICE_FLOPPY
    export_preview = None          # the handle of the exported .glb drawn in the 3D view

    # -- GUI -------------------------------------------------------------------------------

    def __init__(self, app):
        super().__init__(app)
        app.events.on(events.LAYOUTS_SAVED, self._show_layouts)

    def build(self, gui) -> None:
        with gui.add_folder("Save the layout on screen"):
            self.gui_name = gui.add_text("Name", "my layout",
                                         hint="letters, digits, spaces, '-', '_' or '.'; at "
                                              "most 64 characters")
            self.gui_notes = gui.add_text("Notes", "", multiline=True)
            self.gui_save = gui.add_button("Save layout", icon=viser.Icon.DEVICE_FLOPPY,
                                           hint="the layout with its design")
            self.gui_save.on_click(lambda ev: self.save_layout())
            self.gui_save_confirm = gui.add_button_group("Name taken", SAVE_CHOICES, visible=False)
            self.gui_save_confirm.on_click(lambda ev: self.confirm_save(ev.target.value))
        with gui.add_folder("Saved layouts"):
            self.gui_layouts = gui.add_dropdown("Saved layouts", (NO_LAYOUTS,),
                                                hint="every saved layout, on its design")
            self.gui_layout_action = gui.add_button_group("Layout", ("Load", "Export", "Export .glb",
                                                                     "Delete"))
            self.gui_layout_action.on_click(self._on_layout_action)
            self.gui_delete_confirm = gui.add_button_group("Delete it?", DELETE_CHOICES,
                                                           visible=False)
            self.gui_delete_confirm.on_click(lambda ev: self.confirm_delete(ev.target.value))
            self.gui_undo_delete = gui.add_button("Undo delete", icon=viser.Icon.ARROW_BACK_UP,
                                                  visible=False)
            self.gui_undo_delete.on_click(lambda ev: self.undo_delete())
            self.gui_hide_export = gui.add_button("Hide the exported file", visible=False,
                                                  hint="the .glb drawn in the 3D view")
            self.gui_hide_export.on_click(lambda ev: self.hide_export())
            self.gui_rename_to = gui.add_text("Rename to", "")
            self.gui_rename = gui.add_button("Rename")
            self.gui_rename.on_click(lambda ev: self.rename_layout())
        self.gui_import = gui.add_upload_button("Import layout JSON", icon=viser.Icon.UPLOAD,
                                                mime_type="application/json")
        self.gui_import.on_upload(lambda ev: self.import_layout(ev.target.value.content))
        self.upload = CheckedUpload(self.app.server, self.gui_import,
                                    lambda content, name: parse_layout(content))
        self.gui_message = gui.add_markdown("")

    def ready(self) -> None:
        self.refresh_layouts()

    def say(self, text: str, error: bool = False) -> None:
        self.gui_message.content = error_markdown(text) if error else text

    def refresh_layouts(self, select: str | None = None) -> None:
        """Saved layouts changed: this tab's dropdown (showing ``select``) and every tab that
        lists them follow (``events.LAYOUTS_SAVED``)."""
        self.app.events.emit(events.LAYOUTS_SAVED, select=select)

    def _show_layouts(self, select: str | None = None) -> None:
        """The saved layouts in the dropdown."""
        layouts = self.app.store.list_layouts()
        names = tuple(d.name for d in layouts) or (NO_LAYOUTS,)
        self.gui_layouts.options = names
        if select in names:
            self.gui_layouts.value = select
        elif self.gui_layouts.value not in names:
            self.gui_layouts.value = names[0]

    def _on_layout_action(self, ev) -> None:
        name = self.gui_layouts.value
        if ev.target.value == "Load":
            self.load_layout(name)
        elif ev.target.value == "Export":
            self.export_layout(name, ev.client)
        elif ev.target.value == "Export .glb":
            self.export_glb(name, ev.client)
        else:
            self.ask_delete(name)

    def _design_of(self, saved: SavedLayout):
        """The design a saved layout was made on (StoreError if the store lost it)."""
        return self.app.store.get_design(saved.design).design()

    # -- save (asks before replacing) ------------------------------------------------------
    def save_layout(self, name: str | None = None, notes: str | None = None) -> bool:
        """Save the layout on screen with its design. True if saved; False if refused or if
        the name is taken (then the designer is asked: ``confirm_save``)."""
        app = self.app
        try:
            name = design_name(self.gui_name.value if name is None else name)
        except StudioError as exc:
            self.say(f"Not saved: {exc}", error=True)
            return False
        notes = self.gui_notes.value if notes is None else notes
        with app.lock:
            pending = PendingSave(name, notes, app.state.design, app.state.layout.cells)
            try:
                taken = app.store.get_layout(name)
            except StoreError:
                taken = None
            if taken is None:
                app.state.pending_save = None
                self.gui_save_confirm.visible = False
            else:
                app.state.pending_save = pending
                self.gui_save_confirm.visible = True
        if taken is None:
            return self._write(pending)
        other = second_name(name, {d.name for d in app.store.list_layouts()})
        self.say(f"A saved layout named '{name}' already exists (layout {_layout_text(taken.layout)}, "
                 f"saved {_when(taken.updated)}). **Replace** it with layout "
                 f"{_layout_text(pending.cells)}, **keep both** (the new one as '{other}'), "
                 "or **cancel**?")
        return False

    def confirm_save(self, choice: str) -> bool:
        """The answer to "the name is taken": Replace, Keep both or Cancel. True if saved."""
        with self.app.lock:
            pending, self.app.state.pending_save = self.app.state.pending_save, None
            self.gui_save_confirm.visible = False
        if pending is None:
            return False
        if choice == "Cancel":
            self.say(f"Not saved: '{pending.name}' is unchanged.")
            return False
        if choice == "Keep both":
            taken = {d.name for d in self.app.store.list_layouts()}
            pending = dataclasses.replace(pending, name=second_name(pending.name, taken))
        return self._write(pending)

    def _write(self, p: PendingSave) -> bool:
        try:
            d = self.app.store.save_layout(p.name, p.cells, p.design, p.notes)
        except StudioError as exc:
            self.say(f"Not saved: {exc}", error=True)
            return False
        self.say(f"Saved layout '{d.name}' (layout {_layout_text(d.layout)} on design "
                 f"'{p.design.name}').")
        self.gui_notes.value = ""          # the notes were this layout's, not the next one's
        self.refresh_layouts(select=d.name)
        return True

    # -- load, rename ----------------------------------------------------------------------
    def load_layout(self, name: str) -> bool:
        """Open a saved layout: its design becomes the session's, with this layout."""
        try:
            d = self.app.store.get_layout(name)
            design = self._design_of(d)
            self.app.editor.load_layout(d.layout, design, f"Loaded layout '{d.name}'.")
        except StudioError as exc:
            self.say(f"Not loaded: {exc}", error=True)
            return False
        self.gui_name.value = d.name
        self.gui_notes.value = d.notes
        self.say(f"Loaded layout '{d.name}' (layout {_layout_text(d.layout)} on design "
                 f"'{design.name}').")
        return True

    def rename_layout(self, old: str | None = None, new: str | None = None) -> bool:
        old = self.gui_layouts.value if old is None else old
        try:
            new = design_name(self.gui_rename_to.value if new is None else new)
            d = self.app.store.rename_layout(old, new)
        except StudioError as exc:
            self.say(f"Not renamed: {exc}", error=True)
            return False
        self.say(f"Renamed '{old}' to '{d.name}'.")
        self.refresh_layouts(select=d.name)
        return True

    # -- delete (asks first, can be undone) ------------------------------------------------
    def ask_delete(self, name: str | None = None) -> bool:
        """Ask whether to delete a saved layout; True if the question is shown."""
        name = self.gui_layouts.value if name is None else name
        try:
            d = self.app.store.get_layout(name)
        except StudioError as exc:
            self.say(f"Not deleted: {exc}", error=True)
            return False
        with self.app.lock:
            self.app.state.pending_delete = d.name
            self.gui_delete_confirm.visible = True
        self.say(f"Delete saved layout '{d.name}' (layout {_layout_text(d.layout)})? "
                 "Undo delete brings it back.")
        return True

    def confirm_delete(self, choice: str) -> bool:
        """The answer to "delete it?": 'Yes, delete' or 'Cancel'. True if deleted."""
        app = self.app
        with app.lock:
            name, app.state.pending_delete = app.state.pending_delete, None
            self.gui_delete_confirm.visible = False
        if name is None:
            return False
        if choice != DELETE_CHOICES[0]:
            self.say(f"Kept saved layout '{name}'.")
            return False
        try:
            d = app.store.get_layout(name)
            app.store.delete_layout(name)
        except StudioError as exc:
            self.say(f"Not deleted: {exc}", error=True)
            return False
        with app.lock:
            app.state.deleted.append(d)
            self.gui_undo_delete.visible = True
        self.say(f"Deleted saved layout '{name}' (layout {_layout_text(d.layout)}); Undo "
                 "delete brings it back.")
        self.refresh_layouts()
        return True

    def undo_delete(self) -> bool:
        """Bring back the last deleted layout, with its notes and times. True if restored."""
        app = self.app
        with app.lock:
            if not app.state.deleted:
                self.say("Nothing to undo: no saved layout was deleted.")
                return False
            d = app.state.deleted[-1]
        try:
            app.store.restore_layout(d)
        except StudioError as exc:
            self.say(f"Not restored: {exc}", error=True)
            return False
        with app.lock:
            app.state.deleted.pop()
            self.gui_undo_delete.visible = bool(app.state.deleted)
        self.say(f"Restored saved layout '{d.name}' (layout {_layout_text(d.layout)}).")
        self.refresh_layouts(select=d.name)
        return True

    # -- export, import --------------------------------------------------------------------
    def _export(self, name: str | None, suffix: str, content, client):
        """Write the saved layout ``name`` (default: the selected one) as
        ``sessions/exports/<name><suffix>``, ``content(saved, design)`` giving its bytes,
        and offer it as a download: (path, saved, design, bytes), or None (said why)."""
        name = self.gui_layouts.value if name is None else name
        if name == NO_LAYOUTS:
            self.say("Nothing to export: save a layout first (Save layout), then export it.",
                     error=True)
            return None
        try:
            d = self.app.store.get_layout(name)
            design = self._design_of(d)
            data = content(d, design)
        except StudioError as exc:
            self.say(f"Not exported: {exc}", error=True)
            return None
        folder = self.app.store.path.parent / "exports"
        folder.mkdir(parents=True, exist_ok=True)
        path = folder / (re.sub(r"\s+", "_", d.name) + suffix)
        path.write_bytes(data)
        offer(client, path, data)
        return path, d, design, data

    def export_layout(self, name: str | None = None, client=None) -> Path | None:
        """Write the saved layout ``name`` (default: the selected one) with its design as
        ``sessions/exports/<name>.layout.json`` and offer it as a download."""
        out = self._export(name, ".layout.json", lambda d, design: export_text(
            Layout(d.layout, design.canvas), design, d.name, d.notes).encode("utf-8"), client)
        if out is None:
            return None
        path, d, design, _ = out
        self.say(f"Exported saved layout '{d.name}' (layout {_layout_text(d.layout)} on design "
                 f"'{design.name}'): {where(path, client)}; button names, sizes and centres "
                 "in metres from the canvas centre, and the design.")
        return path

    def export_glb(self, name: str | None = None, client=None) -> Path | None:
        """Write the saved layout ``name`` (default: the selected one) as glTF 2.0 binary,
        ``sessions/exports/<name>.glb`` (``studio.design.export_glb``: named meshes in
        metres, the eye point at the origin), offer it as a download and draw the file
        itself in the 3D view at the eye point of the person on screen (``/export``), in
        place of the studio's canvas until ``hide_export``."""
        from studio.app.view import export_pose
        from studio.design.export_glb import layout_glb

        out = self._export(name, ".glb", lambda d, design: layout_glb(d.layout, design, d.name),
                           client)
        if out is None:
            return None
        path, d, design, data = out
        if self.app.drawing is not None:
            wxyz, position = export_pose(self.app.drawing.scene)
            self.export_preview = self.app.server.scene.add_glb(
                EXPORT_NODE, data, wxyz=tuple(wxyz), position=tuple(position),
                cast_shadow=False)
            self.gui_hide_export.visible = True
            if self.app.view is not None:
                self.app.view.show_canvas(False)      # the file's own canvas in its place
        self.say(f"Exported saved layout '{d.name}' (layout {_layout_text(d.layout)} on design "
                 f"'{design.name}'): {where(path, client)}; glTF 2.0 for Unity, Unreal, "
                 "Blender and WebXR, "
                 "the canvas and each button by name, in metres, with the user's eye point at "
                 "the origin (+X right, +Y up, -Z ahead). The 3D view shows the file itself in "
                 "place of the canvas (Hide the exported file brings the canvas back).")
        return path

    def hide_export(self) -> None:
        """Remove the exported file from the 3D view."""
        if self.export_preview is not None:
            self.export_preview.remove()
            self.export_preview = None
        if self.app.view is not None:
            self.app.view.show_canvas(True)
        self.gui_hide_export.visible = False

    def import_layout(self, content: bytes) -> bool:
        try:
            imp = parse_layout(content)
        except ImportRefused as exc:
            self.say(f"Import refused: {exc}. Nothing was changed.", error=True)
            return False
        self.app.editor.load_layout(imp.layout.cells, imp.design,
                                         f"Imported layout '{imp.name}'.")
        self.gui_name.value = imp.name
        self.gui_notes.value = imp.notes
        self.say(f"Imported '{imp.name}' (layout {imp.layout} on design '{imp.design.name}'); "
                 "save it to keep it.")
        return True


def _when(t: float) -> str:
    return datetime.fromtimestamp(t).strftime("%Y-%m-%d %H:%M")
