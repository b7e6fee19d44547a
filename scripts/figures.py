"""Every figure in the README and docs/, from real runs: run, render, check.

    python scripts/figures.py run [SECTION ...]   # run the commands, keep their results
    python scripts/figures.py render              # write the numbers into README.md, docs/*.md
    python scripts/figures.py check               # exit 1 if any document disagrees
    python scripts/figures.py list                # the sections and what they run

``run`` executes each section's commands (``python -m studio ... --json``, each on an
empty store so nothing is served from a cache) and writes ``docs/figures/SECTION.json``:
the parsed outputs plus provenance (machine, CPU, load before and after, date, git
commit, command lines, wall time). Pictures go where the documents show them.

``render`` fills every ``<!-- fig:NAME -->...<!-- /fig:NAME -->`` span in the documents
with text made from those JSON files only, so no number is typed by hand; ``check``
(run by the tests) fails when a span is stale, names a figure no section makes, or a
document holds a placeholder.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "docs" / "figures"
DOCUMENTS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
SPAN = re.compile(r"<!-- fig:([a-z0-9_.]+) -->(.*?)<!-- /fig:\1 -->", re.S)
PLACEHOLDER = re.compile(r"\b(TODO|TBD|XXX|FIXME)\b|\b[A-Z][A-Z0-9]*_[A-Z0-9_]{3,}\b")


# -- running ------------------------------------------------------------------------------

def machine() -> dict:
    model = ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": model or platform.processor(), "cores": os.cpu_count(),
            "python": platform.python_version(), "system": platform.platform(terse=True)}


def git_commit() -> str:
    r = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                       text=True)
    # "+dirty" when the code that ran differs from the commit (documents do not count).
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--",
                            "studio", "scripts", "pyproject.toml", "models"], cwd=ROOT,
                           capture_output=True, text=True).stdout.strip()
    return r.stdout.strip() + ("+dirty" if dirty else "")


class Runner:
    """Runs studio commands on an empty store and remembers what it ran."""

    def __init__(self):
        self.commands: list[dict] = []
        self._trees: list[Path] = []
        self._tmp = tempfile.TemporaryDirectory(prefix="figures-")

    def studio(self, *args: str, store: str | None = None, cwd: Path = ROOT,
               module: str = "studio", as_json: bool = True) -> dict:
        """``python -m studio ARGS --json`` -> its JSON; ``store`` names a shared store folder.
        module: another ``python -m`` entry point of the package; as_json=False: no --json,
        the output is returned as {"stdout": text}."""
        folder = Path(self._tmp.name) / (store or f"run{len(self.commands)}")
        folder.mkdir(exist_ok=True)
        env = {**os.environ, "STUDIO_SESSIONS": str(folder), "PYTHONUNBUFFERED": "1",
               "PYTHONPATH": str(cwd)}
        tail = ["--json"] if as_json else []
        cmd = [sys.executable, "-m", module, *args, *tail]
        shown = f"python -m {module} " + " ".join([*args, *tail])
        sys.stderr.write(f"figures: {shown}\n")
        t0 = time.perf_counter()
        r = subprocess.run(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, text=True)
        wall = time.perf_counter() - t0
        if r.returncode != 0:
            raise SystemExit(f"figures: {shown} exited {r.returncode}")
        self.commands.append({"command": shown, "wall_s": round(wall, 2),
                              **({"commit": cwd.name[5:]} if cwd != ROOT else {})})
        return json.loads(r.stdout) if as_json else {"stdout": r.stdout}

    def file(self, name: str, text: str) -> str:
        """Write a scratch file (a design, say) for the commands; returns its path."""
        path = Path(self._tmp.name) / name
        path.write_text(text)
        return str(path)

    def studio_at(self, commit: str, *args: str) -> dict:
        """``studio(...)`` in a checkout of an earlier ``commit`` (to show what a change moved)."""
        tree = Path(self._tmp.name) / f"tree-{commit}"
        if not tree.exists():
            subprocess.run(["git", "worktree", "add", "--detach", "-q", str(tree), commit],
                           cwd=ROOT, check=True)
            self._trees.append(tree)
        return self.studio(*args, cwd=tree)

    def close(self) -> None:
        for tree in self._trees:
            subprocess.run(["git", "worktree", "remove", "--force", str(tree)], cwd=ROOT)
        self._tmp.cleanup()

    def python(self, code: str) -> dict:
        """Run a Python snippet that prints one JSON object (for figures no command gives)."""
        env = {**os.environ, "STUDIO_SESSIONS": str(Path(self._tmp.name) / "py"),
               "PYTHONUNBUFFERED": "1"}
        t0 = time.perf_counter()
        r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env,
                           stdout=subprocess.PIPE, text=True)
        if r.returncode != 0:
            raise SystemExit("figures: a Python snippet failed")
        self.commands.append({"command": "python -c <snippet>", "code": code,
                              "wall_s": round(time.perf_counter() - t0, 2)})
        return json.loads(r.stdout)


@dataclass(frozen=True)
class Section:
    """run(runner) -> data (JSON-ready); render(data) -> {figure name: text}."""

    name: str
    about: str
    run: Callable[[Runner], dict]
    render: Callable[[dict], dict[str, str]]


SECTIONS: dict[str, Section] = {}


def register(s: Section) -> None:
    SECTIONS[s.name] = s


def run_sections(names: list[str]) -> None:
    DATA.mkdir(parents=True, exist_ok=True)
    for name in names:
        s = SECTIONS[name]
        runner = Runner()
        load0 = os.getloadavg()
        t0 = time.perf_counter()
        started = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        commit = git_commit()                   # the code as the run starts
        try:
            data = s.run(runner)
        finally:
            runner.close()
        meta = {"section": name, "started": started, "commit": commit,
                "machine": machine(), "load_before": [round(x, 2) for x in load0],
                "load_after": [round(x, 2) for x in os.getloadavg()],
                "wall_s": round(time.perf_counter() - t0, 1), "commands": runner.commands}
        (DATA / f"{name}.json").write_text(json.dumps({"meta": meta, "data": data}, indent=1)
                                           + "\n")
        sys.stderr.write(f"figures: {name} done in {meta['wall_s']} s\n")


# -- rendering ----------------------------------------------------------------------------

def figures() -> dict[str, str]:
    """Every figure's text, from the saved results."""
    out: dict[str, str] = {}
    for name, s in SECTIONS.items():
        path = DATA / f"{name}.json"
        if not path.exists():
            continue
        saved = json.loads(path.read_text())
        for key, text in s.render(saved["data"]).items():
            out[f"{name}.{key}"] = text
        out[f"{name}.provenance"] = provenance(saved["meta"])
    return out


def provenance(meta: dict) -> str:
    m = meta["machine"]
    load = meta["load_before"][0]
    return (f"measured {meta['started']} at commit {meta['commit']} on {m['cores']} cores "
            f"({m['cpu']}), load average {load:.1f} at the start, "
            f"{meta['wall_s']:.0f} s in all")


def render_text(text: str, figs: dict[str, str], missing: list[str]) -> str:
    def sub(match):
        name = match.group(1)
        if name not in figs:
            missing.append(name)
            return match.group(0)
        return f"<!-- fig:{name} -->{figs[name]}<!-- /fig:{name} -->"
    return SPAN.sub(sub, text)


def placeholders(text: str) -> list[str]:
    """Placeholder-looking words outside code blocks, inline code and figure names."""
    body = re.sub(r"```.*?```", "", text, flags=re.S)
    body = re.sub(r"`[^`\n]*`", "", body)
    body = re.sub(r"<!--.*?-->", "", body, flags=re.S)
    return sorted({m.group(0) for m in PLACEHOLDER.finditer(body)})


def render(write: bool) -> list[str]:
    """Render every document; return the problems (stale spans, unknown figures, placeholders)."""
    figs = figures()
    problems = []
    for doc in DOCUMENTS:
        text = doc.read_text()
        missing: list[str] = []
        new = render_text(text, figs, missing)
        rel = doc.relative_to(ROOT)
        problems += [f"{rel}: no section makes figure {m!r}" for m in missing]
        problems += [f"{rel}: placeholder {p!r}" for p in placeholders(new)]
        if new != text:
            if write:
                doc.write_text(new)
            else:
                problems.append(f"{rel}: figures are stale; run `python scripts/figures.py render`")
    return problems


def main(argv: list[str] | None = None) -> int:
    import figure_sections  # noqa: F401  (registers the sections)

    p = argparse.ArgumentParser(prog="python scripts/figures.py", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("sections", nargs="*", help="default: all")
    sub.add_parser("render")
    sub.add_parser("check")
    sub.add_parser("list")
    args = p.parse_args(argv)
    if args.cmd == "list":
        for s in SECTIONS.values():
            print(f"{s.name:24s} {s.about}")
        return 0
    if args.cmd == "run":
        names = args.sections or list(SECTIONS)
        unknown = [n for n in names if n not in SECTIONS]
        if unknown:
            p.error(f"unknown section(s) {', '.join(unknown)}; expected some of {', '.join(SECTIONS)}")
        run_sections(names)
        problems = render(write=True)
    else:
        problems = render(write=args.cmd == "render")
    for line in problems:
        print(line, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    # Run as the module ``figures`` so that the sections register where main() looks.
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import figures

    raise SystemExit(figures.main())
