"""The store's SQLite file: opening, refusing, creating and upgrading it, and its
transactions (the tables' contents are ``trials.py`` and ``workspace.py``).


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

import os
import sqlite3
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterable, Iterator, Sequence

from studio.design.design import TASK_BUILTINS, Design, builtin_design
from studio.errors import StudioError

APP_ID = "fatigue-studio"
SCHEMA_VERSION = 3
DEFAULT_FILE = "studio.sqlite"
CONNECT_TIMEOUT_S = 30.0            # how long a writer waits for another's lock
_SQLITE_HEADER = b"SQLite format 3\x00"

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


def layout_text(cells: Iterable[int]) -> str:
    return ",".join(str(int(c)) for c in cells)


def parse_layout(text: str | None) -> tuple[int, ...] | None:
    return None if text is None else tuple(int(c) for c in text.split(","))


_DESIGN_COLS = "hash, name, text, created, updated"


def put_design_row(con: sqlite3.Connection, design: Design, now: float) -> None:
    con.execute(f"INSERT INTO designs ({_DESIGN_COLS}) VALUES (?,?,?,?,?) ON CONFLICT(hash) "
                "DO UPDATE SET name=excluded.name, text=excluded.text, updated=excluded.updated",
                (design.hash, design.name, design.to_json_text(), now, now))


class Database:
    """The studio's SQLite file: opened (refused, created or upgraded), one connection per
    instance (and per process), thread-safe; the tables are read and written by
    ``studio.store.trials.TrialCache`` and ``studio.store.workspace.Workspace``."""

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

    def __enter__(self):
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
            put_design_row(con, design, now)
            con.execute("UPDATE layouts SET design=? WHERE task=?", (design.hash, short))
    _set_version(con, 3)


#: Older schema versions this code upgrades when it opens them, and how (one step each).
_UPGRADES = {1: _upgrade_1, 2: _upgrade_2}
