"""The sections of scripts/figures.py: what each runs and the text it renders.

Each ``run`` returns the parsed outputs it needs; each ``render`` turns them into the
text of the figures named ``SECTION.KEY`` in the documents.
"""

from __future__ import annotations

from figures import Runner, Section, register


def fmt(x: float, digits: int = 3) -> str:
    return f"{x:.{digits}f}"


# -- the default design's evaluation --------------------------------------------------------

def run_evaluate_default(r: Runner) -> dict:
    return {"planner": r.studio("evaluate", "--layout", "8,9,10", "--trials", "10")}


def render_evaluate_default(d: dict) -> dict[str, str]:
    e = d["planner"]
    per = ", ".join(fmt(b["mean"], 2) for b in e["per_button"])
    return {"summary": (f"F = {fmt(e['effort']['mean'], 2)} ± {fmt(e['effort']['std'], 2)} "
                        f"(per button {per}), all presses in {e['completion_time_s']:.2f} s on "
                        f"average, success {e['success_rate']:.0%}")}


register(Section("evaluate_default", "evaluate 8,9,10, 10 planner trials",
                 run_evaluate_default, render_evaluate_default))


# -- beyond one machine: docs/cluster.md ------------------------------------------------------

CLUSTER_SNIPPET = """
import json, os
out = os.dup(1)
os.dup2(2, 1)                 # whatever Ray prints goes to stderr; stdout holds the JSON
from studio.evaluate.scale import measure, project
from studio.optimize.bench_hooks import exhaustive_cluster
m = measure("docs/designs/settings-panel.toml")
data = {"measured": m, "projection": project(m), "exhaustive": exhaustive_cluster(repeats=2)}
os.dup2(out, 1)
print(json.dumps(data))
"""


def run_cluster(r: Runner) -> dict:
    return r.python(CLUSTER_SNIPPET)


def duration(s: float) -> str:
    if s < 1:
        return f"{s * 1e3:.0f} ms"
    if s < 100:
        return f"{s:.0f} s" if s >= 10 else f"{s:.1f} s"
    if s < 2 * 3600:
        return f"{s / 60:.0f} min"
    if s < 3 * 86400:
        return f"{s / 3600:.1f} h"
    return f"{s / 86400:.1f} days"


def render_cluster(d: dict) -> dict[str, str]:
    m, x = d["measured"], d["exhaustive"]
    ex, cm = m["exhaustive"], m["costmap"]
    rows = [
        ("per-task overhead o, Ray (no-op tasks, 2 CPUs)", f"{m['overhead_ms']['ray']:.2f} ms"),
        ("per-task overhead, local processes (2 workers)", f"{m['overhead_ms']['local']:.2f} ms"),
        (f"exhaustive search, {m['design']!r}: seconds per layout on one CPU "
         f"({m['sample_chunks']} chunks spread over the search, {m['sample_layouts']} layouts, "
         f"1 trial; median of {m['rounds']} rounds)", f"{ex['s_per_layout']:.3f} s"),
        ("exhaustive search: layouts per second on 1 / 2 CPUs",
         f"{ex['layouts_per_s']['1']:.2f} / {ex['layouts_per_s']['2']:.2f} "
         f"(e = {ex['efficiency']:.2f})"),
        (f"cost map: seconds per trial on one CPU ({m['costmap_cells']} cells x "
         f"{m['costmap_trials']} trials)", f"{cm['s_per_trial']:.3f} s"),
        ("cost map: trials per second on 1 / 2 CPUs",
         f"{cm['trials_per_s']['1']:.1f} / {cm['trials_per_s']['2']:.1f} "
         f"(e = {cm['efficiency']:.2f})"),
        ("exhaustive-search chunks of the design (layouts)",
         f"{m['chunks']:,} ({m['layouts']:,} layouts, {ex['layouts_per_chunk']:.1f} per chunk "
         "in the sample)"),
        ("start-up left out: two workers building their scenes", f"{m['warmup_s']:.1f} s"),
        ("load average before / after", f"{m['load_before'][0]:.1f} / {m['load_after'][0]:.1f}"),
    ]
    inputs = "\n".join(["", "| measured here | value |", "|---|---|",
                        *[f"| {a} | {b} |" for a, b in rows], ""])
    cpus = list(d["projection"][0]["wall_s"])
    lines = ["", "| job | tasks | " + " | ".join(f"{p} CPUs" for p in cpus) + " |",
             "|---|---|" + "---|" * len(cpus)]
    for row in d["projection"]:
        tasks = row["tasks"]
        shown = (f"{tasks:,}" if isinstance(tasks, int)
                 else " / ".join(f"{tasks[p]:,}" for p in cpus))
        lines.append(f"| {row['job']} | {shown} | "
                     + " | ".join(f"{duration(row['wall_s'][p])} "
                                  f"({duration(row['wall_s_e1'][p])})" for p in cpus) + " |")
    projection = "\n".join(lines + [""])
    if "skipped" in x:
        ratio = f"not measured ({x['skipped']})"
    else:
        same = (f"the same best layout {','.join(map(str, x['best_layout']))} and F "
                f"{x['best_effort']:.4f}" if x["same"] else "DIFFERENT best layouts")
        ratio = (f"{x['layouts']:,} layouts on {x['workers']} workers, median of "
                 f"{x['repeats']} alternating runs each: local processes "
                 f"{x['local_wall_s']:.1f} s, Ray {x['ray_wall_s']:.1f} s, ratio "
                 f"{x['ratio']:.2f}; {same}")
    return {"inputs": inputs, "projection": projection, "ratio": ratio}


register(Section("cluster", "executor costs measured here, projected to 8-512 CPUs; "
                 "exhaustive search local vs Ray", run_cluster, render_cluster))
