"""The store, a stage of its own: one SQLite file for what must persist.

- ``database``: the file (refused if not ours, created, upgraded one schema at a time),
  its connection and transactions; ``Database``.
- ``trials``: the evaluation cache, one row per simulated trial (``TrialKey``,
  ``TrialCache``), which the evaluation stage reads and writes (``studio.evaluate.cached``).
- ``workspace``: the studio's designs, saved layouts and jobs (``Workspace``).
- ``names``: what a design or layout may be called; ``saved``: saved layouts by name.

``Store`` is the file with all its tables. The store imports only the design stage.
"""

from __future__ import annotations

from studio.store.database import DEFAULT_FILE, SCHEMA_VERSION, Database, StoreError, default_path
from studio.store.trials import TrialCache, TrialKey
from studio.store.workspace import (
    JOB_STATUSES,
    Job,
    SavedLayout,
    StoredDesign,
    Workspace,
    sanitize_name,
)


class Store(TrialCache, Workspace, Database):
    """The studio's SQLite file with every table: the trial cache and the studio's own
    (``Database`` opens it; one connection per instance and per process; thread-safe)."""


__all__ = ["DEFAULT_FILE", "JOB_STATUSES", "SCHEMA_VERSION", "Database", "Job", "SavedLayout",
           "Store", "StoreError", "StoredDesign", "TrialCache", "TrialKey", "Workspace",
           "default_path", "sanitize_name"]
