"""One SQLite file for the studio: the per-trial evaluation cache, designs, saved layouts, jobs.

Default file: ``sessions/studio.sqlite`` (``$STUDIO_SESSIONS/studio.sqlite`` when that
variable is set). Every write is one short transaction in WAL mode, so a process
killed mid-write leaves the file readable with no half row, and several processes
(a job writing progress, the server reading it) can share the file. A file that is
not SQLite, or a SQLite file without this schema's marker (or of a newer schema),
is refused with a StoreError and never modified.

Tables: ``trials`` (the cache), ``designs`` (design files, keyed by the design's hash,
with their text as JSON), ``layouts`` (a designer's saved layouts, each naming its
design's hash) and ``jobs``.

Schema 3 adds design files. Older stores are upgraded when opened, in one transaction,
without losing a row:

- schema 2 -> 3: the table that held saved layouts (then called ``designs``) becomes
  ``layouts`` with a ``design`` column; its rows of the method's three- and five-button
  tasks name the built-in designs, which are written to the new ``designs`` table.
- schema 1 -> 2: every trial is keyed on its fingerprint (``studio.evaluate.fingerprint``);
  a schema 1 store's trials move, untouched, to the table ``trials_v1``, which nothing
  reads (they can never match again; drop it to free the space).
"""

from __future__ import annotations

import hashlib
import json
import os
import sqlite3
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Iterator, Sequence

from studio.design.design import TASK_BUILTINS, Design, builtin_design, parse_design
from studio.design.geometry import Layout
from studio.design.space import LayoutSpace
from studio.errors import StudioError
from studio.evaluate.names import NameRefused, design_name

APP_ID = "fatigue-studio"
SCHEMA_VERSION = 3
TRIAL_KEY_VERSION = 2               # part of every trial's digest: the trials of schema 2 still match
DEFAULT_FILE = "studio.sqlite"
CONNECT_TIMEOUT_S = 30.0            # how long a writer waits for another's lock
JOB_STATUSES = ("queued", "running", "done", "cancelled", "failed", "interrupted")
_SQLITE_HEADER = b"SQLite format 3\x00"
_CHUNK = 500                        # keys per SELECT (below SQLite's variable limit)

_TRIALS = """
CREATE TABLE trials (
    digest TEXT PRIMARY KEY, fingerprint TEXT NOT NULL, user TEXT NOT NULL, task TEXT NOT NULL,
    layout TEXT NOT NULL, seed INTEGER NOT NULL, value TEXT NOT NULL, created REAL NOT NULL)
"""
_DESIGNS = """
CREATE TABLE designs (
    hash TEXT PRIMARY KEY, name TEXT NOT NULL, text TEXT NOT NULL, created REAL NOT NULL,
    updated REAL NOT NULL)
"""
_SCHEMA = """
CREATE TABLE studio_meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
""" + _TRIALS + """;
""" + _DESIGNS + """;
CREATE TABLE layouts (
    name TEXT PRIMARY KEY, layout TEXT NOT NULL, task TEXT NOT NULL, notes TEXT NOT NULL,
    created REAL NOT NULL, updated REAL NOT NULL, design TEXT NOT NULL DEFAULT '');
CREATE TABLE jobs (
    id INTEGER PRIMARY KEY AUTOINCREMENT, kind TEXT NOT NULL, config TEXT NOT NULL,
    status TEXT NOT NULL, progress REAL NOT NULL, best_effort REAL, best_layout TEXT,
    result TEXT, error TEXT, created REAL NOT NULL, updated REAL NOT NULL);
"""


class StoreError(StudioError):
    """The store cannot be used as asked (bad file, bad name, missing layout, design or job)."""


def default_path() -> Path:
    """``$STUDIO_SESSIONS/studio.sqlite`` if the variable is set, else ``sessions/studio.sqlite``."""
    return Path(os.environ.get("STUDIO_SESSIONS") or "sessions") / DEFAULT_FILE


def sanitize_name(name: str) -> str:
    """A design's name (``studio.evaluate.names.design_name``): StoreError naming what is wrong."""
    try:
        return design_name(name)
    except NameRefused as exc:
        raise StoreError(str(exc)) from None


@contextmanager
def _transaction(con: sqlite3.Connection) -> Iterator[sqlite3.Connection]:
    """One IMMEDIATE transaction on ``con``: committed if the block ends, rolled back if it raises."""
    con.execute("BEGIN IMMEDIATE")
    try:
        yield con
        con.execute("COMMIT")
    except BaseException:
        if con.in_transaction:
            con.execute("ROLLBACK")
        raise


def _layout_text(cells: Iterable[int]) -> str:
    return ",".join(str(int(c)) for c in cells)


def _parse_layout(text: str | None) -> tuple[int, ...] | None:
    return None if text is None else tuple(int(c) for c in text.split(","))


@dataclass(frozen=True)
class TrialKey:
    """What one evaluated trial means: the same key always gives the same numbers.

    fingerprint: ``fingerprint.trial_fingerprint`` (scene, user, task, model constants,
    code, model version). layout: cells in button order. seed: the trial seed. user
    and task: names, kept beside the row for people reading the file (the fingerprint
    already covers them).
    """

    fingerprint: str
    user: str
    task: str
    layout: tuple[int, ...]
    seed: int

    def digest(self) -> str:
        """A stable hex digest of the fingerprint, layout and seed (and the key's version)."""
        fields = [TRIAL_KEY_VERSION, self.fingerprint, [int(c) for c in self.layout],
                  int(self.seed)]
        return hashlib.sha256(json.dumps(fields).encode()).hexdigest()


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
    return SavedLayout(name, _parse_layout(layout), task, notes, created, updated, design)


def _row_job(row: tuple) -> Job:
    (jid, kind, config, status, progress, best_effort, best_layout, result, error,
     created, updated) = row
    return Job(jid, kind, json.loads(config), status, progress, best_effort,
               _parse_layout(best_layout), None if result is None else json.loads(result),
               error, created, updated)


_LAYOUT_COLS = "name, layout, task, notes, created, updated, design"
_DESIGN_COLS = "hash, name, text, created, updated"
_JOB_COLS = ("id, kind, config, status, progress, best_effort, best_layout, result, error, "
             "created, updated")


class Store:
    """The studio's SQLite file. One connection per instance (and per process); thread-safe."""

    def __init__(self, path: str | os.PathLike | None = None):
        self.path = Path(path) if path is not None else default_path()
        self._lock = threading.RLock()
        self._db: sqlite3.Connection | None = None
        self._pid = -1
        self._check_existing()
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise StoreError(f"cannot create the sessions folder {str(self.path.parent)!r}: "
                             f"{exc.strerror}; expected a writable folder") from None
        self._connect()

    # -- opening -----------------------------------------------------------------------
    def _refuse(self, why: str) -> StoreError:
        return StoreError(f"{str(self.path)!r} {why}; move it away (or set STUDIO_SESSIONS "
                          "to another folder) and the studio will start a new store there")

    def _check_existing(self) -> None:
        """Refuse, without writing anything, a file that is not one of our stores."""
        p = self.path
        if not p.exists():
            return
        if not p.is_file():
            raise self._refuse("is not a file")
        try:
            with open(p, "rb") as f:
                head = f.read(len(_SQLITE_HEADER))
        except OSError as exc:
            raise StoreError(f"cannot read {str(p)!r}: {exc.strerror}") from None
        if not head:
            return                      # an empty file is an empty database
        if head != _SQLITE_HEADER:
            raise self._refuse("is not an SQLite database")
        try:
            con = sqlite3.connect(f"{p.resolve().as_uri()}?mode=ro", uri=True,
                                  timeout=CONNECT_TIMEOUT_S)
            try:
                self._verify(con)
            finally:
                con.close()
        except sqlite3.DatabaseError as exc:
            raise self._refuse(f"cannot be read as a database ({exc})") from None

    def _verify(self, con: sqlite3.Connection) -> int | None:
        """The schema version ``con`` holds (SCHEMA_VERSION or an older one this code
        upgrades), None if it is empty; else StoreError."""
        tables = {r[0] for r in con.execute(
            "SELECT name FROM sqlite_master WHERE type='table' AND name NOT LIKE 'sqlite_%'")}
        if not tables:
            return None
        if "studio_meta" not in tables:
            raise self._refuse("is an SQLite database of another program (no studio_meta table)")
        meta = dict(con.execute("SELECT key, value FROM studio_meta"))
        if meta.get("app") != APP_ID:
            raise self._refuse(f"is not a {APP_ID} store (app marker {meta.get('app')!r})")
        version = meta.get("schema_version")
        if version not in {str(v) for v in _UPGRADES} | {str(SCHEMA_VERSION)}:
            raise self._refuse(f"has schema version {version!r}; this "
                               f"version of the studio reads version {SCHEMA_VERSION}")
        return int(version)

    def _connect(self) -> None:
        try:
            con = sqlite3.connect(self.path, timeout=CONNECT_TIMEOUT_S, isolation_level=None,
                                  check_same_thread=False)
        except sqlite3.Error as exc:
            raise StoreError(f"cannot open {str(self.path)!r}: {exc}") from None
        try:
            with _transaction(con):
                version = self._verify(con)
                if version is None:
                    for stmt in filter(str.strip, _SCHEMA.split(";")):
                        con.execute(stmt)
                    con.executemany("INSERT INTO studio_meta VALUES (?, ?)",
                                    [("app", APP_ID), ("schema_version", str(SCHEMA_VERSION))])
                else:
                    while version < SCHEMA_VERSION:     # one step at a time, all or nothing
                        _UPGRADES[version](con)
                        version += 1
            self._use_wal(con)
            con.execute("PRAGMA synchronous=NORMAL")   # atomic in WAL; durable past a crash
        except sqlite3.OperationalError as exc:
            con.close()
            raise StoreError(f"cannot open {str(self.path)!r}: {exc}; is another program "
                             "holding it locked?") from None
        except sqlite3.DatabaseError as exc:
            con.close()
            raise self._refuse(f"cannot be used as a store ({exc})") from None
        except BaseException:
            con.close()
            raise
        self._db, self._pid = con, os.getpid()

    @staticmethod
    def _use_wal(con: sqlite3.Connection) -> None:
        """Switch to WAL (persistent in the file); a brief lock race is retried."""
        for attempt in range(50):
            try:
                if con.execute("PRAGMA journal_mode").fetchone()[0].lower() == "wal":
                    return
                con.execute("PRAGMA journal_mode=WAL")
            except sqlite3.OperationalError:
                if attempt == 49:
                    raise
                time.sleep(0.05)

    def _con(self) -> sqlite3.Connection:
        """The connection, reopened in a forked child (SQLite connections must not cross forks)."""
        if self._db is None:
            raise StoreError(f"store {str(self.path)!r} is closed")
        if self._pid != os.getpid():
            self._connect()
        return self._db

    def close(self) -> None:
        with self._lock:
            if self._db is not None and self._pid == os.getpid():
                self._db.close()
            self._db = None

    def __enter__(self) -> "Store":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        """This process's connection inside one IMMEDIATE transaction: all or nothing."""
        with self._lock, _transaction(self._con()) as con:
            yield con

    def _write(self, sql_batches: Iterable[tuple[str, Sequence]]) -> int:
        """Run statements in one transaction: all or nothing. Returns rows changed."""
        with self._transaction() as con:
            return sum(con.execute(sql, params).rowcount for sql, params in sql_batches)

    def _read(self, sql: str, params: Sequence = ()) -> list[tuple]:
        with self._lock:
            return self._con().execute(sql, params).fetchall()

    # -- evaluation cache --------------------------------------------------------------
    def get_trials(self, keys: list[TrialKey]) -> dict[TrialKey, dict]:
        """The stored value of each key that is present (missing keys are left out)."""
        by_digest = {k.digest(): k for k in keys}
        digests = list(by_digest)
        out: dict[TrialKey, dict] = {}
        for i in range(0, len(digests), _CHUNK):
            part = digests[i:i + _CHUNK]
            rows = self._read(f"SELECT digest, value FROM trials WHERE digest IN "
                              f"({','.join('?' * len(part))})", part)
            for digest, value in rows:
                out[by_digest[digest]] = json.loads(value)
        return out

    def put_trials(self, items: dict[TrialKey, dict]) -> None:
        """Store (or replace) trial values in one transaction: all rows or none."""
        now = time.time()
        rows = [(k.digest(), k.fingerprint, k.user, k.task, _layout_text(k.layout), int(k.seed),
                 json.dumps(v, allow_nan=False), now) for k, v in items.items()]
        if not rows:
            return
        with self._transaction() as con:
            con.executemany("INSERT OR REPLACE INTO trials VALUES (?,?,?,?,?,?,?,?)", rows)

    def count_trials(self) -> int:
        return self._read("SELECT COUNT(*) FROM trials")[0][0]

    # -- designs ---------------------------------------------------------------------
    def save_design(self, design: Design) -> StoredDesign:
        """Keep a design under its hash; a design kept before (the same content, whatever
        its name) keeps its creation time and takes the new name."""
        with self._transaction() as con:
            _put_design(con, design, time.time())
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
            _put_design(con, design, now)
            con.execute(
                f"INSERT INTO layouts ({_LAYOUT_COLS}) VALUES (?,?,?,?,?,?,?) ON CONFLICT(name) "
                "DO UPDATE SET layout=excluded.layout, task=excluded.task, notes=excluded.notes, "
                "design=excluded.design, updated=excluded.updated",
                (name, _layout_text(cells), _task_name(design), notes, now, now, design.hash))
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
                      (name, _layout_text(saved.layout), saved.task, saved.notes,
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
            sets["best_layout"] = _layout_text(cells)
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


def _put_design(con: sqlite3.Connection, design: Design, now: float) -> None:
    con.execute(f"INSERT INTO designs ({_DESIGN_COLS}) VALUES (?,?,?,?,?) ON CONFLICT(hash) "
                "DO UPDATE SET name=excluded.name, text=excluded.text, updated=excluded.updated",
                (design.hash, design.name, design.to_json_text(), now, now))


def _set_version(con: sqlite3.Connection, version: int) -> None:
    con.execute("UPDATE studio_meta SET value=? WHERE key='schema_version'", (str(version),))


def _upgrade_1(con: sqlite3.Connection) -> None:
    """Schema 1 -> 2, inside the opening transaction: the old trials (keyed without the
    fingerprint) move, untouched, to ``trials_v1``; saved layouts and jobs stay."""
    con.execute("ALTER TABLE trials RENAME TO trials_v1")
    con.execute(_TRIALS)
    _set_version(con, 2)


def _upgrade_2(con: sqlite3.Connection) -> None:
    """Schema 2 -> 3, inside the opening transaction: the saved layouts' table (called
    ``designs`` then) becomes ``layouts`` with each row's design hash; the method's
    designs, which its rows ('three', 'five') were made on, go into a new ``designs``."""
    con.execute("ALTER TABLE designs RENAME TO layouts")
    con.execute("ALTER TABLE layouts ADD COLUMN design TEXT NOT NULL DEFAULT ''")
    con.execute(_DESIGNS)
    now = time.time()
    for short, name in TASK_BUILTINS.items():
        design = builtin_design(name)
        if con.execute("SELECT 1 FROM layouts WHERE task=?", (short,)).fetchone():
            _put_design(con, design, now)
            con.execute("UPDATE layouts SET design=? WHERE task=?", (design.hash, short))
    _set_version(con, 3)


#: Older schema versions this code upgrades when it opens them, and how (one step each).
_UPGRADES = {1: _upgrade_1, 2: _upgrade_2}


def _dumps(what: str, value: object) -> str:
    if not isinstance(value, dict):
        raise StoreError(f"job {what} {value!r} is not a dict")
    try:
        return json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise StoreError(f"job {what} cannot be stored as JSON: {exc}") from None
