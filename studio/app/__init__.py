"""Fatigue Studio in the browser: a thin viser layer over the headless core.

The page (``server`` wires it, ``tabs/`` draws it; only these and ``view``, ``upload``
and ``browser_fixes`` import viser):

- ``server``: ``StudioApp`` (shared state, lock, store, workers, scene) and ``serve()``.
- ``tabs/``: one module per tab of the page: ``layout_tab``, ``design_tab``,
  ``replay_tab``, ``jobs_tab``, ``compare_tab``, ``sessions_tab`` (``tabs/__init__.py``:
  how to add a tab); ``tabs/people_folder`` and ``tabs/placement_folder``: the Layout
  tab's People and Placement folders.
- ``view``: the viser scene (the selected person's arm, the design's canvas with
  numbered cells, forbidden cells shaded, buttons with names and sizes, muscles).
- ``plots``: the studio's plotly figures (heatmap, C_eff(t), strength left); the box
  plot is the report's (``studio.evaluate.result_plots``).

The core the tabs draw on (pure Python or numpy/MuJoCo, testable without a browser):

- ``state``: the one dataclass that holds a studio session (shared by every tab).
- ``designform``: the Design tab's form and the design it means (validated as a file);
  ``designfile``: design files written (TOML, JSON) and read (uploads).
- ``scenes``: the scenes of the designs worked on (the last few kept).
- ``editing``: layout edits (move, refuse by the design's constraints, snap, undo).
- ``arm``: what to draw from the MuJoCo scene (bone meshes per body, tendon paths).
- ``trial_replay``: a rollout turned into frames and muscle colours.
- ``people_form``: the design's people chosen, added and removed (validated by the design's
  reader), and the population's F as markdown.
- ``service``: the evaluation worker (layout change -> every person's F, F_i and a
  replayable rollout).
- ``jobs``: optimization, comparison and report jobs in spawned processes, kept in the
  store, each on its design.
- ``sessions``: layout export/import as JSON in metres, with the design (format version 2).
- ``stopping``: SIGINT/SIGTERM only request the stop; ``upload``: no "uploaded" toast for
  a refused file (nor in other tabs); ``browser_fixes``: JavaScript fixes for viser's
  client (and the page's tab changes told to the server).
- ``studio.glossary`` (outside the app: no MuJoCo, the CLI reads it too): each term and
  muscle code in a sentence, each figure's unit and direction.
- ``studio_bench``: server-side latencies for ``python -m studio bench``;
  ``screenshots``: the README's screenshots.
"""
