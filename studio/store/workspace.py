"""The studio's own tables: design files (``designs``), a designer's saved layouts
(``layouts``) and background jobs (``jobs``)."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass
from typing import Sequence

from studio.design.design import TASK_BUILTINS, Design, builtin_design, parse_design
from studio.design.geometry import Layout
from studio.design.space import LayoutSpace
from studio.store.database import (
    _DESIGN_COLS,
    StoreError,
    layout_text,
    parse_layout,
    put_design_row,
)
from studio.store.names import NameRefused, design_name

JOB_STATUSES = ("queued", "running", "done", "cancelled", "failed", "interrupted")


def sanitize_name(name: str) -> str:
    """A design's name (``studio.store.names.design_name``): StoreError naming what is wrong."""
    try:
        return design_name(name)
    except NameRefused as exc:
        raise StoreError(str(exc)) from None


@dataclass(frozen=True)
class SavedLayout:
    """A designer's saved layout on one design. design: the design's hash (its text is in
    the store's ``designs`` table); task: the design's short name ('three', 'five' for the
    method's designs, else the design's name), for people reading the file. created,
    updated: Unix seconds."""

    name: str
    layout: tuple[int, ...]
    task: str
    notes: str
    created: float
    updated: float
    design: str

    def to_json(self) -> dict:
        return {"name": self.name, "layout": list(self.layout), "task": self.task,
                "design": self.design, "notes": self.notes, "created": self.created,
                "updated": self.updated}


@dataclass(frozen=True)
class StoredDesign:
    """A design file kept in the store. hash: ``Design.hash``; text: its JSON
    (``Design.to_json_text``); created, updated: Unix seconds."""

    hash: str
    name: str
    text: str
    created: float
    updated: float

    def design(self) -> Design:
        """The stored text as a validated Design."""
        return parse_design(self.text, source=f"stored design {self.name}", fmt="json")


@dataclass(frozen=True)
class Job:
    """A background optimization or comparison. progress: fraction in [0, 1]."""

    id: int
    kind: str
    config: dict
    status: str
    progress: float
    best_effort: float | None
    best_layout: tuple[int, ...] | None
    result: dict | None
    error: str | None
    created: float
    updated: float

    def to_json(self) -> dict:
        return {"id": self.id, "kind": self.kind, "config": self.config, "status": self.status,
                "progress": self.progress, "best_effort": self.best_effort,
                "best_layout": None if self.best_layout is None else list(self.best_layout),
                "result": self.result, "error": self.error, "created": self.created,
                "updated": self.updated}


def _row_layout(row: tuple) -> SavedLayout:
    name, layout, task, notes, created, updated, design = row
    return SavedLayout(name, parse_layout(layout), task, notes, created, updated, design)


def _row_job(row: tuple) -> Job:
    (jid, kind, config, status, progress, best_effort, best_layout, result, error,
     created, updated) = row
    return Job(jid, kind, json.loads(config), status, progress, best_effort,
               parse_layout(best_layout), None if result is None else json.loads(result),
               error, created, updated)


_LAYOUT_COLS = "name, layout, task, notes, created, updated, design"
_JOB_COLS = ("id, kind, config, status, progress, best_effort, best_layout, result, error, "
             "created, updated")


class Workspace:
    """The ``designs``, ``layouts`` and ``jobs`` tables of a ``Database`` (a mixin of
    ``studio.store.Store``)."""

    # -- designs ---------------------------------------------------------------------
    def save_design(self, design: Design) -> StoredDesign:
        """Keep a design under its hash; a design kept before (the same content, whatever
        its name) keeps its creation time and takes the new name."""
        with self._transaction() as con:
            put_design_row(con, design, time.time())
        return self.get_design(design.hash)

    def get_design(self, design_hash: str) -> StoredDesign:
        rows = self._read(f"SELECT {_DESIGN_COLS} FROM designs WHERE hash=?", (str(design_hash),))
        if not rows:
            raise StoreError(f"no design with hash {design_hash!r} in the store; expected the "
                             "hash of a saved design")
        return StoredDesign(*rows[0])

    def list_designs(self) -> list[StoredDesign]:
        """All kept designs, most recently updated first."""
        return [StoredDesign(*r) for r in self._read(
            f"SELECT {_DESIGN_COLS} FROM designs ORDER BY updated DESC, name")]

    # -- saved layouts -----------------------------------------------------------------
    def save_layout(self, name: str, layout: Layout | Sequence[int] | str,
                    design: Design | None = None, notes: str = "") -> SavedLayout:
        """Insert a saved layout, or update the layout, design and notes of the one with that
        name. ``design``: its Design (default: the method's three-button design), kept in the designs table in the same transaction; the
        layout must satisfy the design's constraints."""
        design = _design_or_default(design)
        name = sanitize_name(name)
        cells = _checked_cells(layout, design)
        if not isinstance(notes, str):
            raise StoreError(f"notes {notes!r} are not text; expected a string")
        now = time.time()
        with self._transaction() as con:
            put_design_row(con, design, now)
            con.execute(
                f"INSERT INTO layouts ({_LAYOUT_COLS}) VALUES (?,?,?,?,?,?,?) ON CONFLICT(name) "
                "DO UPDATE SET layout=excluded.layout, task=excluded.task, notes=excluded.notes, "
                "design=excluded.design, updated=excluded.updated",
                (name, layout_text(cells), _task_name(design), notes, now, now, design.hash))
        return self.get_layout(name)

    def get_layout(self, name: str) -> SavedLayout:
        name = sanitize_name(name)
        rows = self._read(f"SELECT {_LAYOUT_COLS} FROM layouts WHERE name=?", (name,))
        if not rows:
            raise StoreError(f"no saved layout named {name!r}; expected one of the saved layouts")
        return _row_layout(rows[0])

    def list_layouts(self, design_hash: str | None = None) -> list[SavedLayout]:
        """Saved layouts (of one design, if given), most recently updated first."""
        where, params = ("WHERE design=? ", (design_hash,)) if design_hash is not None else ("", ())
        return [_row_layout(r) for r in self._read(
            f"SELECT {_LAYOUT_COLS} FROM layouts {where}ORDER BY updated DESC, name", params)]

    def rename_layout(self, old: str, new: str) -> SavedLayout:
        old, new = sanitize_name(old), sanitize_name(new)
        if old == new:
            return self.get_layout(old)
        with self._transaction() as con:
            if not con.execute("SELECT 1 FROM layouts WHERE name=?", (old,)).fetchone():
                raise StoreError(f"no saved layout named {old!r} to rename")
            if con.execute("SELECT 1 FROM layouts WHERE name=?", (new,)).fetchone():
                raise StoreError(f"a saved layout named {new!r} already exists; expected a new name")
            con.execute("UPDATE layouts SET name=?, updated=? WHERE name=?",
                        (new, time.time(), old))
        return self.get_layout(new)

    def restore_layout(self, saved: SavedLayout) -> SavedLayout:
        """Put a deleted layout back exactly as it was (name, layout, design, notes, times)."""
        name = sanitize_name(saved.name)
        if self._read("SELECT 1 FROM layouts WHERE name=?", (name,)):
            raise StoreError(f"a saved layout named {name!r} exists again; rename or delete it "
                             "before undoing the delete")
        self.get_design(saved.design)            # its design is still kept (designs are never deleted)
        self._write([(f"INSERT INTO layouts ({_LAYOUT_COLS}) VALUES (?,?,?,?,?,?,?)",
                      (name, layout_text(saved.layout), saved.task, saved.notes,
                       saved.created, saved.updated, saved.design))])
        return self.get_layout(name)

    def delete_layout(self, name: str) -> None:
        name = sanitize_name(name)
        if not self._write([("DELETE FROM layouts WHERE name=?", (name,))]):
            raise StoreError(f"no saved layout named {name!r} to delete")

    # -- jobs --------------------------------------------------------------------------
    def create_job(self, kind: str, config: dict) -> int:
        """A new 'queued' job; returns its id."""
        if not isinstance(kind, str) or not kind:
            raise StoreError(f"job kind {kind!r} is not a non-empty string")
        now = time.time()
        with self._transaction() as con:
            cur = con.execute(
                "INSERT INTO jobs (kind, config, status, progress, created, updated) "
                "VALUES (?,?,?,?,?,?)", (kind, _dumps("config", config), "queued", 0.0, now, now))
            return int(cur.lastrowid)

    def update_job(self, job_id: int, *, status: str | None = None, progress: float | None = None,
                   best_effort: float | None = None,
                   best_layout: Layout | Sequence[int] | None = None,
                   result: dict | None = None, error: str | None = None) -> None:
        """Set the given fields of a job (None leaves a field as it is)."""
        sets: dict[str, object] = {}
        if status is not None:
            if status not in JOB_STATUSES:
                raise StoreError(f"job status {status!r} is unknown; expected one of "
                                 f"{', '.join(JOB_STATUSES)}")
            sets["status"] = status
        if progress is not None:
            p = float(progress)
            if not 0.0 <= p <= 1.0:
                raise StoreError(f"job progress {progress!r} is outside [0, 1]")
            sets["progress"] = p
        if best_effort is not None:
            sets["best_effort"] = float(best_effort)
        if best_layout is not None:
            # On the job's design, whose grid need not be the method's: cells as given.
            cells = best_layout.cells if isinstance(best_layout, Layout) else best_layout
            sets["best_layout"] = layout_text(cells)
        if result is not None:
            sets["result"] = _dumps("result", result)
        if error is not None:
            sets["error"] = str(error)
        sets["updated"] = time.time()
        cols = ", ".join(f"{k}=?" for k in sets)
        if not self._write([(f"UPDATE jobs SET {cols} WHERE id=?", (*sets.values(), int(job_id)))]):
            raise StoreError(f"no job with id {job_id!r}")

    def get_job(self, job_id: int) -> Job:
        rows = self._read(f"SELECT {_JOB_COLS} FROM jobs WHERE id=?", (int(job_id),))
        if not rows:
            raise StoreError(f"no job with id {job_id!r}")
        return _row_job(rows[0])

    def list_jobs(self) -> list[Job]:
        """All jobs, newest first."""
        return [_row_job(r) for r in self._read(f"SELECT {_JOB_COLS} FROM jobs ORDER BY id DESC")]

    def mark_interrupted(self) -> int:
        """On server start: jobs left 'queued' or 'running' become 'interrupted'. Returns how many."""
        return self._write([("UPDATE jobs SET status='interrupted', updated=? "
                             "WHERE status IN ('queued', 'running')", (time.time(),))])


def _design_or_default(design: Design | None) -> Design:
    return builtin_design("method-three") if design is None else design


def _task_name(design: Design) -> str:
    """'three' or 'five' for the method's designs (by content), else the design's name."""
    for short, name in TASK_BUILTINS.items():
        if design.hash == builtin_design(name).hash:
            return short
    return design.name


def _checked_cells(layout, design: Design) -> tuple[int, ...]:
    """The layout's cells, checked against the design's grid and constraints (LayoutError)."""
    space = LayoutSpace(design)
    if isinstance(layout, str):
        return space.parse(layout)
    return space.check(layout.cells if isinstance(layout, Layout) else tuple(layout))


def _dumps(what: str, value: object) -> str:
    if not isinstance(value, dict):
        raise StoreError(f"job {what} {value!r} is not a dict")
    try:
        return json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise StoreError(f"job {what} cannot be stored as JSON: {exc}") from None
