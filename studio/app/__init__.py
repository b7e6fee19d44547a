"""Fatigue Studio in the browser: a thin viser layer over the headless core.

Modules (only ``server`` and ``view`` import viser):

- ``state``: the one dataclass that holds a studio session (shared by every tab).
- ``editing``: layout edits (move, refuse, snap, undo), pure Python.
- ``arm``: what to draw from the MuJoCo scene (bone meshes per body, tendon paths).
- ``replay``: a rollout turned into frames, muscle colours and plotly figures.
- ``service``: the evaluation worker (layout change -> F, F_i and a replayable rollout).
- ``jobs``: optimization and comparison jobs in spawned processes, kept in the store.
- ``sessions``: layout export/import as JSON in metres.
- ``view`` and ``server``: the viser scene and GUI, and ``serve()``.
- ``bench_hooks``: server-side latencies for ``python -m studio bench``.
"""
