"""The package follows the flow of data: each stage imports only the stages below it, the
shared utilities import no stage, and no stage imports command-line code (``studio.cli``,
the top layer, may import every stage; only ``studio/__main__.py`` imports it)."""

import ast
from pathlib import Path

import pytest

STUDIO = Path(__file__).resolve().parents[1] / "studio"
# Lowest first; "cli" (studio/cli/: every command's parser and entry point, the bench,
# check's JUnit writer) is the top layer, over every stage.
LAYERS = ["design", "sim", "users", "store", "evaluate", "optimize", "app", "cli"]
# Top-level modules every stage may use: they import no stage and no command-line code.
SHARED = {"errors", "progress", "lifetime", "glossary", "outputs", "provenance"}
# The rest of the top level: the package's own ``__init__`` (the Python API) and
# ``__main__`` (``python -m studio``, which runs ``studio.cli.entry``).
TOP = {"__init__", "__main__"}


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


def _std_imports(path: Path) -> set[str]:
    """The top-level names of every module ``path`` imports."""
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module:
            out.add(node.module.split(".")[0])
        elif isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
    return out


def _part(mod: str) -> str:
    """The stage or top-level module that ``mod`` (``studio.x.y``) belongs to."""
    return mod.split(".")[1] if "." in mod else ""


def test_the_importer_sees_every_form_of_import(tmp_path):
    f = tmp_path / "m.py"
    f.write_text("import studio.sim.scene\nfrom studio import cli\n"
                 "def main():\n    from studio.cli.main import main\n")
    assert _imports(f) == {"studio.sim.scene", "studio.cli", "studio.cli.main"}


def test_every_top_level_module_is_shared_or_the_package_itself():
    top = {p.stem for p in STUDIO.glob("*.py")}
    assert not SHARED & TOP
    assert top == SHARED | TOP, (f"unclassified: {sorted(top - SHARED - TOP)}; "
                                 f"gone: {sorted((SHARED | TOP) - top)}")
    stages = {p.name for p in STUDIO.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert stages == set(LAYERS)


@pytest.mark.parametrize("layer", LAYERS)
def test_a_stage_imports_only_the_stages_below_it(layer):
    """Nor command-line code: no stage imports studio.cli (the argument parsing, the
    ``cli_*`` adapters and the executor's flags that lived in stages moved there)."""
    allowed = set(LAYERS[: LAYERS.index(layer) + 1]) | SHARED
    bad = []
    for path in sorted((STUDIO / layer).rglob("*.py")):
        for mod in _imports(path):
            if _part(mod) not in allowed:
                bad.append(f"{path.relative_to(STUDIO.parent)} imports {mod}")
    assert not bad, "\n".join(bad)


def test_nothing_but_python_m_studio_imports_the_command_line():
    bad = []
    for path in sorted(STUDIO.rglob("*.py")):
        rel = path.relative_to(STUDIO)
        if rel.parts[0] == "cli" or str(rel) == "__main__.py":
            continue
        bad += [f"studio/{rel} imports {m}" for m in _imports(path) if _part(m) == "cli"]
    assert not bad, "\n".join(bad)
    assert "studio.cli.entry" in _imports(STUDIO / "__main__.py")


def test_no_stage_parses_a_command_line():
    """argparse lives in studio/cli/ only (a stage's ``main`` would be a command line of its
    own outside the package)."""
    bad = [f"studio/{p.relative_to(STUDIO)}" for p in sorted(STUDIO.rglob("*.py"))
           if p.relative_to(STUDIO).parts[0] != "cli" and "argparse" in _std_imports(p)]
    assert not bad, bad


@pytest.mark.parametrize("name", sorted(SHARED))
def test_shared_utilities_import_no_stage(name):
    assert {_part(m) for m in _imports(STUDIO / f"{name}.py")} <= SHARED
