"""Every figure in the README and docs/, from real runs: run, render, check.

    python scripts/figures.py run [SECTION ...]   # run the commands, keep their results
    python scripts/figures.py render              # write the numbers into README.md, docs/*.md
    python scripts/figures.py check               # exit 1 if any document disagrees or a
                                                  # section ran on other simulation code
    python scripts/figures.py list                # the sections and what they run

``run`` executes each section's commands (``python -m studio ... --json``, each on an
empty store so nothing is served from a cache) and writes ``docs/figures/SECTION.json``:
the parsed outputs plus provenance (machine, CPU, load before and after, date, git
commit, command lines, wall time). Pictures go where the documents show them.

``render`` fills every ``<!-- fig:NAME -->...<!-- /fig:NAME -->`` span in the documents
with text made from those JSON files only, so no number is typed by hand; ``check``
(run by the tests) fails when a span is stale, names a figure no section makes, a
document holds a placeholder, or a section was measured on simulation code that differs
from this checkout's.

The simulation code is ``SIM_CODE``: the paths whose changes can move a simulated number
(the scene, physics, fatigue and press rule in ``studio/sim/``; designs, tasks and geometry
in ``studio/design/``; the simulated users, the planner and the RL motion agent, in
``studio/users/`` less its training code; a trial's reduction to F_i in
``studio/evaluate/trial.py`` and the prefix tree's shared simulation in
``studio/evaluate/prefix_tree.py``; the shipped policy ``models/motion_policy.zip``). The
optimizers, statistics, store, executors, command line and studio are not in it: they
change what is searched or shown, not what a trial measures. ``run`` records in each
``SECTION.json`` a content hash of those files (``meta.sim_code``: Python files hashed by
their syntax tree without docstrings, so a comment, docstring or formatting change does
not count; other files by their bytes), which ``check`` compares with this checkout's,
with no git history needed. A JSON measured before the hash was recorded is compared
through git (its commit's files against this checkout's), and fails with a line saying so
where the commit is not in the clone or was dirty.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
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


# -- the simulation code a section was measured on ---------------------------------------

#: The paths whose changes can move a simulated number (a folder: its Python files).
SIM_CODE = ("studio/sim", "studio/design", "studio/users", "studio/evaluate/trial.py",
            "studio/evaluate/prefix_tree.py", "models/motion_policy.zip")
#: Inside those, code that no measured number runs: training the motion agent.
SIM_CODE_EXCLUDED = ("studio/users/train_motion.py", "studio/users/bc.py")


def _sim_file(rel: str) -> bool:
    """Whether a repository path is simulation code (``SIM_CODE`` less its exclusions)."""
    if rel in SIM_CODE_EXCLUDED or "__pycache__" in rel:
        return False
    return any(rel == spec or (rel.startswith(spec + "/") and rel.endswith(".py"))
               for spec in SIM_CODE)


def canonical_code(rel: str, data: bytes) -> bytes:
    """What of a file counts: a Python file's syntax tree without its docstrings (comments
    and layout never reach the tree), any other file's bytes."""
    if not rel.endswith(".py"):
        return data
    try:
        tree = ast.parse(data)
    except SyntaxError:
        return data
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
                and body and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree, include_attributes=False).encode()


def _digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def code_hashes(files: dict[str, bytes]) -> dict:
    """{'paths', 'hash', 'files': {path: hash}} of the simulation files given as {path: bytes}."""
    per = {rel: _digest(canonical_code(rel, files[rel])) for rel in sorted(files)}
    whole = _digest("".join(f"{rel}\0{h}\n" for rel, h in per.items()).encode())
    return {"paths": list(SIM_CODE), "excluded": list(SIM_CODE_EXCLUDED), "hash": whole,
            "python": _python(), "files": per}


def _python() -> str:
    """The Python that hashed (a syntax tree's dump may differ between Python versions)."""
    return "%d.%d" % sys.version_info[:2]


def sim_code(root: Path = ROOT) -> dict:
    """The simulation code of the checkout at ``root``, as it is on disk."""
    files = {}
    for spec in SIM_CODE:
        path = root / spec
        found = sorted(path.rglob("*.py")) if path.is_dir() else [path] if path.exists() else []
        for f in found:
            rel = f.relative_to(root).as_posix()
            if _sim_file(rel):
                files[rel] = f.read_bytes()
    return code_hashes(files)


_AT: dict[tuple[str, str], dict | None] = {}


def sim_code_at(commit: str, root: Path = ROOT) -> dict | None:
    """The simulation code of ``commit`` read from git, or None where the clone lacks it."""
    key = (str(root), commit)
    if key not in _AT:
        _AT[key] = _sim_code_at(commit, root)
    return _AT[key]


def _sim_code_at(commit: str, root: Path) -> dict | None:
    ls = subprocess.run(["git", "ls-tree", "-r", commit, "--", *SIM_CODE], cwd=root,
                        capture_output=True, text=True)
    if ls.returncode != 0:
        return None
    blobs = {}                                  # "<mode> blob <id>\t<path>"
    for line in ls.stdout.splitlines():
        info, rel = line.split("\t", 1)
        if _sim_file(rel):
            blobs[rel] = info.split()[2]
    cat = subprocess.run(["git", "cat-file", "--batch"], cwd=root, capture_output=True,
                         input="".join(f"{b}\n" for b in blobs.values()).encode(), check=True)
    out, files, at = cat.stdout, {}, 0
    for rel in blobs:                           # "<id> blob <size>\n<bytes>\n", in order
        end = out.index(b"\n", at)
        size = int(out[at:end].split()[2])
        files[rel] = out[end + 1:end + 1 + size]
        at = end + 1 + size + 1
    return code_hashes(files)


def _changed(then: dict, now: dict) -> str:
    a, b = then["files"], now["files"]
    names = sorted(k for k in a.keys() | b.keys() if a.get(k) != b.get(k))
    shown = ", ".join(names[:4]) + (f" and {len(names) - 4} more" if len(names) > 4 else "")
    return shown or "the list of simulation paths"


def stale_sections(root: Path = ROOT, data: Path | None = None) -> list[str]:
    """One line per section measured on simulation code other than the checkout's."""
    data = data or root / "docs" / "figures"
    now = sim_code(root)
    out = []
    for path in sorted(data.glob("*.json")):
        name = path.stem
        if name not in SECTIONS:
            continue
        meta = json.loads(path.read_text()).get("meta", {})
        rerun = f"rerun `python scripts/figures.py run {name}`"
        commit = str(meta.get("commit", ""))
        then = meta.get("sim_code")
        if then is not None and then.get("python", _python()) != _python():
            clean = commit and not commit.endswith("+dirty")
            again = sim_code_at(commit, root) if clean else None   # hash it again here
            if again is None:
                out.append(f"{name}: its simulation code was hashed with Python "
                           f"{then['python']}, this is Python {_python()}, and its commit "
                           f"{commit} cannot be read from git here; run check with Python "
                           f"{then['python']} or {rerun}")
                continue
            then = again
        if then is None:                    # measured before the hash was recorded
            if commit.endswith("+dirty"):
                out.append(f"{name}: measured on uncommitted changes to commit {commit[:-6]} "
                           f"before figures.py recorded the simulation code's hash, so what "
                           f"it ran is unknown; {rerun}")
                continue
            then = sim_code_at(commit, root) if commit else None
            if then is None:
                out.append(f"{name}: records no simulation-code hash and its commit "
                           f"{commit or '(none)'} is not in this clone's history; {rerun}")
                continue
        if then["hash"] != now["hash"] or then.get("paths") != now["paths"]:
            out.append(f"{name}: measured at commit {commit} on other simulation code "
                       f"(changed since: {_changed(then, now)}); {rerun}")
    return out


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
        code = sim_code()
        try:
            data = s.run(runner)
        finally:
            runner.close()
        if sim_code() != code:
            raise SystemExit(f"figures: the simulation code changed while {name} ran; "
                             "run it again on code that stays put")
        meta = {"section": name, "started": started, "commit": commit, "sim_code": code,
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


def list_sections() -> None:
    """Each section, what it runs, and how long its last run took on which processor (from
    its JSON), then the sum: what rerunning every section after a change to ``SIM_CODE``
    costs."""
    total, unknown = 0.0, []
    for sec in SECTIONS.values():
        path = DATA / f"{sec.name}.json"
        meta = json.loads(path.read_text()).get("meta", {}) if path.exists() else {}
        wall = meta.get("wall_s")
        if wall is None:
            unknown.append(sec.name)
            last = "no timed run"
        else:
            total += wall
            last = f"{wall / 60:5.1f} min, {meta.get('machine', {}).get('cpu', '?')}"
        print(f"{sec.name:22s} {last:38s} {sec.about}")
    print(f"every section: {total / 60:.0f} min in their last runs, one after another"
          + (f" (not timed: {', '.join(unknown)})" if unknown else ""))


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
        list_sections()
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
    if args.cmd == "check":
        problems += stale_sections()
    for line in problems:
        print(line, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    # Run as the module ``figures`` so that the sections register where main() looks.
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import figures

    raise SystemExit(figures.main())
