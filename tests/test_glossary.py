"""The glossary (studio.glossary): every muscle code of the arm by plain name, every term
in one sentence, and no MuJoCo behind it (the command line reads it too)."""

import ast
from pathlib import Path

from studio import glossary
from studio.sim.body import MUSCLES

ROOT = Path(__file__).resolve().parents[1]


def test_every_muscle_of_the_arm_has_a_plain_name_in_the_arms_order():
    assert glossary.MUSCLE_CODES == MUSCLES
    assert set(glossary.MUSCLE_NAMES) == set(MUSCLES)
    assert glossary.MUSCLE_NAMES["DELT1"] == "front of the shoulder (anterior deltoid)"
    assert glossary.muscle_name("DELT1_l") == glossary.muscle_name("DELT1")
    assert glossary.muscle_label("SUBSC").startswith("SUBSC: front of the shoulder blade")
    for code, name in glossary.MUSCLE_NAMES.items():
        assert "(" in name and name.endswith(")"), (code, name)   # where, then the anatomy


def test_every_term_the_figures_use_is_explained_in_one_sentence():
    for term in ("F", "C_eff", "MVC", "3CC-r", "share", "objective", "endurance",
                 "strength left"):
        text = glossary.TERMS[term]
        assert text.endswith(".") and "\n" not in text, term
    assert "same simulated user" in glossary.TERMS["F"]
    assert glossary.figure_note("F") == "sum of C_eff over the trial, lower is better"
    assert glossary.figure_note("endurance") == "min, higher is better"
    md = glossary.glossary_markdown()
    assert "| DELT1 | front of the shoulder (anterior deltoid) |" in md and "**3CC-r**" in md


def test_the_glossary_imports_nothing_heavy():
    tree = ast.parse((ROOT / "studio" / "glossary.py").read_text())
    imported = {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    imported |= {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    assert imported <= {"__future__"}, imported
