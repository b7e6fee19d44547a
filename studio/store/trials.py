"""The evaluation cache: one row per simulated trial, keyed by what it means (``TrialKey``).

A key's digest covers the trial's fingerprint (``studio.evaluate.fingerprint``), layout and
seed; the value is the trial's JSON (``studio.evaluate.trial.TrialResult``).
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass

from studio.store.database import layout_text

TRIAL_KEY_VERSION = 2               # part of every trial's digest: the trials of schema 2 still match
_CHUNK = 500                        # keys per SELECT (below SQLite's variable limit)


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


class TrialCache:
    """The ``trials`` table of a ``Database`` (a mixin of ``studio.store.Store``)."""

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
        rows = [(k.digest(), k.fingerprint, k.user, k.task, layout_text(k.layout), int(k.seed),
                 json.dumps(v, allow_nan=False), now) for k, v in items.items()]
        if not rows:
            return
        with self._transaction() as con:
            con.executemany("INSERT OR REPLACE INTO trials VALUES (?,?,?,?,?,?,?,?)", rows)

    def count_trials(self) -> int:
        return self._read("SELECT COUNT(*) FROM trials")[0][0]
