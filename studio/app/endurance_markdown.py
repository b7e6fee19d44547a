"""Endurance and strength left as the Layout and Replay tabs show them (markdown; no
MuJoCo), in the command line's wording (``studio.evaluate.endurance_words``), which
gives every figure its unit and which way is better."""

from __future__ import annotations

from studio.evaluate.endurance_words import (
    ENDURANCE_UNIT,
    STRENGTH_UNIT,
    endurance_phrase,
    strength_phrase,
)
from studio.sim.fatigue_sets import REGIONS

F_UNIT = "sum of C_eff, lower is better"


def endurance_lines(e: dict | None) -> list[str]:
    """Two markdown lines, endurance then strength left at the end; [] without a summary."""
    if e is None:
        return []
    return [f"**Endurance ({ENDURANCE_UNIT}): {endurance_phrase(e)}**"
            + (f" · {e['fatigue']} fatigue" if e.get("fatigue") else ""),
            f"Strength left at the end ({STRENGTH_UNIT}): {strength_phrase(e['strength_left'])}"]


def strength_now(t: float, strength) -> str:
    """Strength left per region at the playhead: ``strength`` is (shoulder, elbow, wrist)."""
    return (f"At {t:.1f} s ({t / 60:.2f} min), strength left ({STRENGTH_UNIT}): "
            + ", ".join(f"{r} {v:.0%}" for r, v in zip(REGIONS, strength)))
