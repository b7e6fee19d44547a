"""The sections of scripts/figures.py: what each runs and the text it renders.

Each ``run`` returns the parsed outputs it needs; each ``render`` turns them into the
text of the figures named ``SECTION.KEY`` in the documents.
"""

from __future__ import annotations

import json

from figures import ROOT, Runner, Section, register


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


# -- what the press rule and Fitts' law moved ------------------------------------------------

#: The last commit with the 2 cm press radius and the linear movement time (before designs).
BEFORE_PRESS_RULE = "c665177"
METHOD_LAYOUTS = ("8,9,10", "0,5,12", "2,3,4", "15,16,17", "3,9,17")


def run_press_rule(r: Runner) -> dict:
    before = {lay: r.studio_at(BEFORE_PRESS_RULE, "evaluate", "--layout", lay, "--trials", "10")
              for lay in METHOD_LAYOUTS}
    after = {lay: r.studio("evaluate", "--layout", lay, "--trials", "10") for lay in METHOD_LAYOUTS}
    return {"before_commit": BEFORE_PRESS_RULE, "before": before, "after": after}


def render_press_rule(d: dict) -> dict[str, str]:
    rows = ["| layout | F before (2 cm radius) | F now (touching the square) | change | "
            "completion before | now |", "| --- | --- | --- | --- | --- | --- |"]
    for lay in METHOD_LAYOUTS:
        b, a = d["before"][lay], d["after"][lay]
        fb, fa = b["effort"]["mean"], a["effort"]["mean"]
        rows.append(f"| {lay} | {fb:.2f} ± {b['effort']['std']:.2f} | {fa:.2f} ± "
                    f"{a['effort']['std']:.2f} | {100 * (fa / fb - 1):+.0f} % | "
                    f"{b['completion_time_s']:.2f} s | {a['completion_time_s']:.2f} s |")
    order_b = sorted(METHOD_LAYOUTS, key=lambda x: d["before"][x]["effort"]["mean"])
    order_a = sorted(METHOD_LAYOUTS, key=lambda x: d["after"][x]["effort"]["mean"])
    same = "the same" if order_a == order_b else "a different"
    return {"table": "\n".join(rows),
            "ranking": (f"{same} ranking of these layouts (cheapest first: before "
                        f"{', '.join(order_b)}; now {', '.join(order_a)})")}


register(Section("press_rule", "the method's layouts before and after the press rule and "
                 "Fitts' law (10 trials each, planner)", run_press_rule, render_press_rule))


# -- button size ------------------------------------------------------------------------------

SIZES = (0.10, 0.07, 0.04)


def _three_buttons(size: float) -> str:
    return "".join(f'[[buttons]]\nname = "{n}"\nsize = {size}\n' for n in ("1", "2", "3"))


def run_button_size(r: Runner) -> dict:
    out = {}
    for size in SIZES:
        path = r.file(f"size-{size}.toml", _three_buttons(size))
        out[str(size)] = {lay: r.studio("evaluate", "--design", path, "--layout", lay,
                                        "--trials", "10")
                          for lay in ("8,9,10", "0,5,12")}
    return out


def render_button_size(d: dict) -> dict[str, str]:
    rows = ["| button size | 8,9,10: F | time | 0,5,12: F | time |", "| --- | --- | --- | --- | --- |"]
    for size in SIZES:
        a, b = d[str(size)]["8,9,10"], d[str(size)]["0,5,12"]
        rows.append(f"| {size:.2f} m | {a['effort']['mean']:.2f} ± {a['effort']['std']:.2f} | "
                    f"{a['completion_time_s']:.2f} s | {b['effort']['mean']:.2f} ± "
                    f"{b['effort']['std']:.2f} | {b['completion_time_s']:.2f} s |")
    return {"table": "\n".join(rows)}


register(Section("button_size", "the same layouts with 0.10, 0.07 and 0.04 m buttons "
                 "(10 planner trials)", run_button_size, render_button_size))


# -- the planner's cost map -------------------------------------------------------------------

def run_costmap_planner(r: Runner) -> dict:
    return {"map": r.studio("costmap", "--trials", "3", "--png", "static/planner_costmap.png")}


def render_costmap_planner(d: dict) -> dict[str, str]:
    cells = d["map"]["cells"]
    f = [c["effort_mean"] for c in cells]
    cols = d["map"].get("cols", 6)
    rows = ["| | " + " | ".join(f"col {k}" for k in range(cols)) + " |",
            "| --- |" + " --- |" * cols]
    for r, name in enumerate(("top", "middle", "bottom")):
        rows.append(f"| {name} | " + " | ".join(f"{x:.2f}" for x in f[r * cols:(r + 1) * cols])
                    + " |")
    worst, best = max(range(len(f)), key=f.__getitem__), min(range(len(f)), key=f.__getitem__)
    return {"table": "\n".join(rows),
            "summary": (f"every cell pressed in every trial; the dearest cell is {worst} "
                        f"(F = {f[worst]:.2f}), the cheapest {best} (F = {f[best]:.2f}), "
                        f"{f[worst] / f[best]:.1f} times as much")}


register(Section("costmap_planner", "the planner's cost map, 3 trials per cell, and its PNG",
                 run_costmap_planner, render_costmap_planner))


# -- the RL motion agent ------------------------------------------------------------------------

UNSEEN = "[canvas]\ndistance = 0.45\nup = -0.20\n[[buttons]]\nname = 'a'\n"
LEFT = '[[buttons]]\nname = "1"\n[[buttons]]\nname = "2"\n[[buttons]]\nname = "3"\n' \
       '[[people]]\nname = "left-handed"\narm = "left"\n'


def run_rl_user(r: Runner) -> dict:
    panel = str(ROOT / "docs" / "designs" / "settings-panel.toml")
    unseen = r.file("unseen.toml", UNSEEN)
    out = {"planner_map": r.studio("costmap", "--trials", "1"),
           "rl_map": r.studio("costmap", "--user", "rl", "--trials", "3", "--png",
                              "models/rl_costmap.png"),
           "rl_panel": r.studio("costmap", "--user", "rl", "--trials", "3", "--design", panel),
           "rl_unseen": r.studio("costmap", "--user", "rl", "--trials", "3", "--design", unseen),
           "rl_eval": r.studio("evaluate", "--layout", "8,9,10", "--user", "rl", "--trials", "10"),
           "planner_eval": r.studio("evaluate", "--layout", "8,9,10", "--trials", "10")}
    try:
        out["rl_left"] = r.studio("costmap", "--user", "rl", "--trials", "3", "--design",
                                  r.file("left.toml", LEFT))
    except SystemExit:            # no left arm yet: the section says so
        out["rl_left"] = None
    out["card"] = json.loads((ROOT / "models" / "motion_policy.json").read_text())
    return out


def _success(m: dict) -> tuple[float, int, int]:
    cells = m["cells"]
    n = len(cells)
    return sum(c["success_rate"] for c in cells) / n, sum(c["success_rate"] == 1 for c in cells), n


def render_rl_user(d: dict) -> dict[str, str]:
    from scipy import stats

    pl = [c["effort_mean"] for c in d["planner_map"]["cells"]]
    rl = [c["effort_mean"] for c in d["rl_map"]["cells"]]
    both = [(a, b) for a, b in zip(pl, rl) if a is not None and b is not None]
    rho = stats.spearmanr([a for a, _ in both], [b for _, b in both]).statistic
    rows = ["| design | presses (3 trials per cell) | cells pressed every time |",
            "| --- | --- | --- |"]
    for label, key in (("method canvas, 18 cells", "rl_map"), ("4 x 8 panel, 32 cells", "rl_panel"),
                       ("unseen canvas 0.45 m away, 0.20 m below", "rl_unseen"),
                       ("method canvas, left arm", "rl_left")):
        if d.get(key) is None:
            rows.append(f"| {label} | not measured (no left arm in this run) | |")
            continue
        mean, full, n = _success(d[key])
        rows.append(f"| {label} | {mean:.1%} | {full} of {n} |")
    e, p = d["rl_eval"], d["planner_eval"]
    card = d["card"]
    return {"success": "\n".join(rows),
            "spearman": f"{rho:.2f}",
            "evaluate": (f"F = {e['effort']['mean']:.2f} ± {e['effort']['std']:.2f} "
                         f"(planner {p['effort']['mean']:.2f} ± {p['effort']['std']:.2f}, "
                         f"{e['effort']['mean'] / p['effort']['mean']:.1f} times as much), "
                         f"success {e['success_rate']:.0%}, completion {e['completion_time_s']:.2f} s "
                         f"(planner {p['completion_time_s']:.2f} s)"),
            "card": (f"{card['training_steps']['bc']:,} behaviour-cloning steps and "
                     f"{card['training_steps']['ppo']:,} PPO steps in "
                     f"{card['wall_s']['total'] / 60:.0f} min; shipped the policy of step "
                     f"{card['training_steps']['shipped_at']:,} (cost-map success "
                     f"{card['mean_success']:.1%} by the card's definition)")}


register(Section("rl_user", "the RL user: presses per design, cost map against the planner's",
                 run_rl_user, render_rl_user))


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
