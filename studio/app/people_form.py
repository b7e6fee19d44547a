"""The People folder's logic, pure Python: who the design's people are, adding and removing
one, and the population's effort as markdown.

A person is added or removed by editing the design's own data (``Design.to_dict``'s
``people``) and reading it back with ``design_from_data``, so a bad value (a percentile
outside 1-99, a sex without a percentile, a taken name, a share that is not positive) is
refused with exactly the one ``DesignError`` line a design file with that person gives,
naming the field (``people[3].percentile``), and nothing changes. A valid edit is a new
design with a new hash, as a Design-tab edit is.

The fields are read as typed: a percentile is text (blank: neither sex nor percentile,
the model as built), a number typed there becomes a number, anything else stays text so
the design's reader names it.
"""

from __future__ import annotations

from dataclasses import dataclass

from studio.app.designform import number
from studio.app.endurance_markdown import F_UNIT
from studio.design.design import Design, DesignError, Person, design_from_data
from studio.evaluate.endurance_words import (
    ENDURANCE_UNIT,
    STRENGTH_UNIT,
    endurance_phrase,
    strength_phrase,
)
from studio.evaluate.population import Population
from studio.glossary import COMPARABLE, DIRECTION
from studio.sim.scene import person_scale

ARMS = ("right", "left")
NO_SEX = "(none)"
SEXES = (NO_SEX, "female", "male")
WORST_COLOR = "#c0392b"


def person_label(index: int, person: Person) -> str:
    """The People dropdown's option: '2: 50th-percentile man'."""
    return f"{index + 1}: {person.name}"


def person_options(design: Design) -> tuple[str, ...]:
    return tuple(person_label(i, p) for i, p in enumerate(design.people))


def person_index(option: str) -> int:
    """The 0-based index an option names ('2: x' -> 1); -1 for none."""
    try:
        return int(str(option).split(":", 1)[0]) - 1
    except ValueError:
        return -1


def body_text(person: Person) -> str:
    """'left arm, female 5th percentile (s = 0.889), strength 1'."""
    who = "the model as built" if person.sex is None else \
        f"{person.sex} {person.percentile:g}th percentile"
    s = person_scale(person)
    return (f"{person.arm} arm, {who} (arm length x {s:.3f})"
            + (f", strength {person.strength:g}" if person.strength != 1.0 else ""))


@dataclass
class NewPerson:
    """The add-a-person fields as typed."""

    name: str = ""
    arm: str = "right"
    sex: str = NO_SEX
    percentile: str = ""
    strength: object = 1.0
    share: object = 1.0

    def data(self) -> dict:
        """The ``[[people]]`` table these fields make (blank sex and percentile left out)."""
        out: dict = {"arm": self.arm, "strength": number(self.strength),
                     "share": number(self.share)}
        if str(self.name).strip():
            out["name"] = str(self.name).strip()
        if self.sex != NO_SEX:
            out["sex"] = self.sex
        if str(self.percentile).strip():
            out["percentile"] = number(self.percentile)
        return out


def with_people(design: Design, people: list[dict], source: str) -> Design:
    """``design`` with these ``[[people]]`` tables, validated as a design file would be
    (DesignError, one line, naming ``people[i].<key>``)."""
    data = design.to_dict()
    data["people"] = people
    return design_from_data(data, source=source, default_name=design.name)


def add_person(design: Design, new: NewPerson, source: str) -> Design:
    """``design`` with one more person (last); DesignError if a field is bad."""
    return with_people(design, design.to_dict()["people"] + [new.data()], source)


def remove_person(design: Design, index: int, source: str) -> Design:
    """``design`` without person ``index``; DesignError for the last person or no such one."""
    people = design.to_dict()["people"]
    if not 0 <= index < len(people):
        raise DesignError(f"design {source!r}: people[{index}] does not exist; expected one "
                          f"of the {len(people)} people")
    if len(people) == 1:
        raise DesignError(f"design {source!r}: people[0] is the only person; a design has at "
                          "least one (add another first)")
    return with_people(design, people[:index] + people[index + 1:], source)


def worst_index(population: Population) -> int:
    """The worst-off person's index (the largest mean F; the first on a tie)."""
    return population.people.index(population.worst)


def population_markdown(population: Population, objective: str, selected: int) -> str:
    """Each person's F beside the population figure; the worst-off person in red (only
    where there are several people: one person alone is nobody's worst-off), the
    selected one marked with an arrow. On a long task (or with fatigue acting) each
    person's endurance and strength left at the end follow, one line each, with units and
    which way is better (a list: the panel is too narrow for two more columns)."""
    worst = worst_index(population) if len(population.people) > 1 else -1   # nobody alone
    rows, lines = [], []
    for i, p in enumerate(population.people):
        ev = p.evaluation
        name = p.person.name
        if i == worst:
            name = f"<span style='color:{WORST_COLOR}'>**{name}** (worst-off)</span>"
        mark = "▶ " if i == selected else ""
        ok = "all" if ev.success_rate == 1 else f"**{ev.press_rate:.0%}**"
        rows.append(f"| {mark}{name} | {p.person.arm} | {p.share:.0%} | {ev.mean:.3f} | {ok} |")
        e = ev.endurance
        if e is not None:
            lines.append(f"- {mark}**{p.person.name}**: {endurance_phrase(e)} · "
                         f"{strength_phrase(e['strength_left'])}")
    figure = population.figure(objective)
    what = ("share-weighted mean of each person's F" if objective == "mean"
            else "the worst-off person's F")
    long = "" if not lines else (
        f"\n\nEndurance ({ENDURANCE_UNIT}) · strength left at the end ({STRENGTH_UNIT}):\n\n"
        + "\n".join(lines))
    return (f"**Population F = {figure:.3f}** ({objective}: {what}; F is the {F_UNIT}) · mean "
            f"{population.mean:.3f} · worst {population.worst.evaluation.mean:.3f}\n\n"
            f"<small>{COMPARABLE[0].upper()}{COMPARABLE[1:]}. Share: the person's weight in "
            "the population.</small>\n\n"
            f"| Person | Arm | Share | F ({DIRECTION['F']}) | Presses |\n|---|---|---|---|---|\n" + "\n".join(rows)
            + long)
