"""The package follows the flow of data: each stage imports only the stages below it."""

import ast
from pathlib import Path

import pytest

STUDIO = Path(__file__).resolve().parents[1] / "studio"
# Lowest first. errors and progress are shared utilities every stage may use.
LAYERS = ["design", "sim", "users", "evaluate", "optimize", "app"]
SHARED = {"errors", "progress", "cliargs", "lifetime", "glossary"}
# Top-level modules a layer may use besides the stages below it: the studio's Compare tab
# offers the report (studio/report.py, built over evaluate) as a download.
ALSO = {"app": {"report"}}


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level:
            raise AssertionError(f"{path}: relative import; the package uses absolute imports")
    return {m for m in out if m == "studio" or m.startswith("studio.")}


@pytest.mark.parametrize("layer", LAYERS)
def test_a_stage_imports_only_the_stages_below_it(layer):
    allowed = set(LAYERS[: LAYERS.index(layer) + 1]) | SHARED | ALSO.get(layer, set())
    bad = []
    for path in sorted((STUDIO / layer).rglob("*.py")):
        for mod in _imports(path):
            part = mod.split(".")[1] if "." in mod else ""
            if part not in allowed:
                bad.append(f"{path.relative_to(STUDIO.parent)} imports {mod}")
    assert not bad, "\n".join(bad)


def test_shared_utilities_import_no_stage():
    for name in SHARED:
        assert _imports(STUDIO / f"{name}.py") <= {"studio.errors", "studio.lifetime"}
