"""``python -m studio``: ``studio.cli.entry.run`` (signals handled before anything slow loads)."""

from studio.cli.entry import run

raise SystemExit(run())
