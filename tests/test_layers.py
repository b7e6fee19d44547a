"""The package follows the flow of data: each stage imports only the stages below it, the
shared utilities import no stage, and no stage imports command-line code."""

import ast
from pathlib import Path

import pytest

STUDIO = Path(__file__).resolve().parents[1] / "studio"
# Lowest first.
LAYERS = ["design", "sim", "users", "store", "evaluate", "optimize", "app"]
# Top-level modules every stage may use: they import no stage and no command-line code.
SHARED = {"errors", "progress", "lifetime", "glossary", "outputs", "provenance"}
# The rest of the top level: the command line over every stage (parsers, entry points,
# exit statuses, the bench, the report and JUnit writers). It may import any stage.
COMMAND_LINE = {"__init__", "__main__", "entry", "cli", "cliargs", "budget_cli", "bench",
                "junit", "report", "report_screenshot"}
# Top-level modules a stage may use besides the stages below it: the studio's Compare tab
# offers the report (studio/report.py, built over evaluate) as a download.
ALSO = {"app": {"report"}}
# Stage modules that are still command lines of their own (``python -m studio.optimize.X``,
# parsing with cliargs inside their ``main``): the command-line package of issue 20 item 4
# takes them in. Listed by path, so a new one fails, and each must still be one.
PENDING = {"optimize/method_seeds.py": {"cliargs"}, "optimize/plot.py": {"cliargs"}}


def _imports(path: Path) -> set[str]:
    """The studio modules ``path`` imports, anywhere in it (a function's lazy import too);
    ``from studio import x`` counts as ``studio.x``."""
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level:
            raise AssertionError(f"{path}: relative import; the package uses absolute imports")
        if isinstance(node, ast.ImportFrom) and node.module == "studio":
            out.update(f"studio.{a.name}" for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
    return {m for m in out if m == "studio" or m.startswith("studio.")}


def _part(mod: str) -> str:
    """The stage or top-level module that ``mod`` (``studio.x.y``) belongs to."""
    return mod.split(".")[1] if "." in mod else ""


def test_the_importer_sees_every_form_of_import(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import studio.sim.scene\nfrom studio import cliargs\n"
                 "def main():\n    from studio.cli import main\n")
    assert _imports(f) == {"studio.sim.scene", "studio.cliargs", "studio.cli"}


def test_every_top_level_module_is_shared_or_command_line():
    top = {p.stem for p in STUDIO.glob("*.py")}
    assert not SHARED & COMMAND_LINE
    assert top == SHARED | COMMAND_LINE, (f"unclassified: {sorted(top - SHARED - COMMAND_LINE)}; "
                                          f"gone: {sorted((SHARED | COMMAND_LINE) - top)}")
    stages = {p.name for p in STUDIO.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert stages == set(LAYERS)


@pytest.mark.parametrize("layer", LAYERS)
def test_a_stage_imports_only_the_stages_below_it(layer):
    """Nor command-line code (population and compare imported cliargs for OBJECTIVES and
    output_problem, now in design.objectives and the shared outputs)."""
    allowed = set(LAYERS[: LAYERS.index(layer) + 1]) | SHARED | ALSO.get(layer, set())
    bad = []
    for path in sorted((STUDIO / layer).rglob("*.py")):
        pending = PENDING.get(str(path.relative_to(STUDIO)), set())
        for mod in _imports(path):
            part = _part(mod)
            if part not in allowed and part not in pending:
                bad.append(f"{path.relative_to(STUDIO.parent)} imports {mod}")
    assert not bad, "\n".join(bad)


def test_the_pending_command_lines_are_still_there():
    """Each PENDING entry still imports what it is excused for (remove it once it does not)."""
    for rel, parts in PENDING.items():
        assert parts <= {_part(m) for m in _imports(STUDIO / rel)}, rel


@pytest.mark.parametrize("name", sorted(SHARED))
def test_shared_utilities_import_no_stage(name):
    assert {_part(m) for m in _imports(STUDIO / f"{name}.py")} <= SHARED


@pytest.mark.parametrize("name", sorted(set().union(*ALSO.values())))
def test_what_a_stage_may_use_from_the_top_imports_no_command_line_code(name):
    bad = {m for m in _imports(STUDIO / f"{name}.py") if _part(m) in COMMAND_LINE}
    assert not bad, f"studio/{name}.py imports {sorted(bad)}"

