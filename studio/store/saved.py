"""Layouts by the names designers saved them under (the store's saved layouts of a design).

``layout_names`` is how output names layouts ('baseline (8,9,10)'); ``saved_cells`` lets a
command line take a saved name where it takes cells (``--layout baseline``). Both read the
default store (``$STUDIO_SESSIONS/studio.sqlite``, else ``sessions/studio.sqlite``) or the
one given, and match the design by its hash: a layout saved on another design is not found.
"""

from __future__ import annotations

from typing import Sequence

from studio.design.geometry import LayoutError
from studio.store import Store, default_path


def layout_names(layouts, design, store=None) -> list[str]:
    """How output names each layout: 'baseline (8,9,10)' when it is saved under a name on
    this design in ``store`` (``studio.store.Store``; the most recently updated
    name if several), else its cells '8,9,10'."""
    cells = [tuple(getattr(lay, "cells", lay)) for lay in layouts]
    saved: dict[tuple[int, ...], str] = {}
    if store is not None and design is not None:
        for s in reversed(store.list_layouts(design.hash)):   # oldest first: newest wins
            saved[tuple(s.layout)] = s.name
    text = [",".join(map(str, c)) for c in cells]
    return [f"{saved[c]} ({t})" if c in saved else t for c, t in zip(cells, text)]


def _is_cells(text: str) -> bool:
    return "," in text or text.strip().lstrip("-").isdigit()


def saved_cells(texts: Sequence[str], design, flag: str = "--layout") -> list[str]:
    """Each of ``texts`` as cells: cells stay as they are ('8,9,10'); a name ('baseline')
    becomes the cells it is saved with on ``design``; LayoutError naming the value and the
    design's saved names otherwise. Opens the default store only when a name is given and
    the store exists (nothing is created)."""
    names = [t for t in texts if not _is_cells(str(t))]
    if not names:
        return list(texts)
    saved: dict[str, tuple[int, ...]] = {}
    if default_path().exists():
        store = Store()
        try:
            saved = {s.name: tuple(s.layout) for s in store.list_layouts(design.hash)}
        finally:
            store.close()
    out = []
    for t in texts:
        if _is_cells(str(t)):
            out.append(t)
        elif t.strip() in saved:
            out.append(",".join(map(str, saved[t.strip()])))
        else:
            have = ", ".join(repr(n) for n in sorted(saved)) or "none saved"
            raise LayoutError(f"{flag} {t!r} is neither cells nor a layout saved on design "
                              f"{design.name!r} ({have}); expected comma-separated cells, "
                              "e.g. 8,9,10, or a saved layout's name")
    return out
