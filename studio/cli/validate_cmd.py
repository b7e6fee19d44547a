"""``python -m studio validate [--quick] [--json]``: the fatigue models against published
human data (``studio.evaluate.validation``)."""

from __future__ import annotations

from studio.evaluate.validation import (
    BANDS,
    FULL_LOADS,
    FULL_TRIALS,
    QUICK_LOADS,
    QUICK_TRIALS,
    run_checks,
    summary,
    text_table,
)


def cmd_validate(args):
    """(payload, text) for ``python -m studio validate [--quick] [--json]``."""
    quick = bool(args.quick)
    checks = run_checks(quick)
    inside, banded = summary(checks)
    payload = {"quick": quick, "checks": [c.to_json() for c in checks],
               "inside": inside, "banded": banded, "bands": BANDS,
               "loads": list(QUICK_LOADS if quick else FULL_LOADS),
               "trials": QUICK_TRIALS if quick else FULL_TRIALS}
    return payload, text_table(checks)
