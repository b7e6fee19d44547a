"""A long task's endurance and strength left in words: one wording for the command line,
the report and the studio (pure Python).

What is read is an evaluation's endurance summary (``Evaluation.endurance``, made by
``studio.evaluate.evaluation.summarize_endurance``): ``minutes``, ``fatigue``,
``endurance_s`` (None: the arm lasted the whole task), ``gave_out`` (muscle names),
``strength_left`` {``shoulder``, ``elbow``, ``wrist``, ``weakest``, ``weakest_muscle``}
(fractions of maximum, at the end), and over several trials ``per_trial`` and ``lasted``.
"""

from __future__ import annotations

from studio.sim.fatigue_sets import REGIONS

GAVE_OUT_SHOWN = 4            # muscles named after "gave out after ..."
ENDURANCE_UNIT = "min, higher is better"
STRENGTH_UNIT = "% of maximum, higher is better"


def task_words(e: dict) -> str:
    """'the 10-minute task' (or 'the trial' for a one-trial task with fatigue acting)."""
    minutes = e.get("minutes") or 0
    return f"the {minutes:g}-minute task" if minutes else "the trial"


def minutes_text(seconds: float) -> str:
    """'4.2 min', or under a minute '0.02 min = 1.3 s' (a tenth of a minute is 6 s)."""
    m = seconds / 60
    return f"{m:.1f} min" if m >= 1 else f"{m:.2f} min = {seconds:.1f} s"


def endurance_phrase(e: dict) -> str:
    """'gave out after 4.2 min (DELT1, DELT2)' or 'more than the 10-minute task'; over
    several trials the time is their median and the trials that gave out are counted."""
    trials = len(e.get("per_trial") or ())
    gave = trials - e.get("lasted", trials)
    if e.get("endurance_s") is None:
        return (f"more than {task_words(e)}"
                + (f"; the arm gave out in {gave} of {trials} trials" if gave else ""))
    muscles = ", ".join(e.get("gave_out", [])[:GAVE_OUT_SHOWN])
    return (f"gave out after {minutes_text(e['endurance_s'])}"
            + (f" ({muscles})" if muscles else "")
            + (f", the median of {trials} trials" if trials > 1 else ""))


def strength_phrase(s: dict) -> str:
    """'shoulder 84%, elbow 92%, wrist 91%; weakest DELT2 74%' (fractions shown as %)."""
    return (", ".join(f"{r} {s[r]:.0%}" for r in REGIONS)
            + f"; weakest {s['weakest_muscle']} {s['weakest']:.0%}")


def endurance_lines(e: dict | None, indent: str = "") -> list[str]:
    """Two plain lines, endurance then strength left at the end, each with its unit and
    which way is better; [] without a summary."""
    if e is None:
        return []
    return [f"{indent}endurance ({ENDURANCE_UNIT}): {endurance_phrase(e)}",
            f"{indent}strength left at the end ({STRENGTH_UNIT}): "
            f"{strength_phrase(e['strength_left'])}"
            + (f" ({e['fatigue']} fatigue model)" if e.get("fatigue") else "")]
