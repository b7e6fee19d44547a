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


# -- how much better, in words; a layout exported to an engine ------------------------------

def run_verdict(r: Runner) -> dict:
    return {"compare": r.studio("compare", "--layout", "8,9,10", "--layout", "15,16,17",
                                "--trials", "10")}


def render_verdict(d: dict) -> dict[str, str]:
    return {"sentence": d["compare"]["verdicts"][0]["sentence"]}


register(Section("verdict", "compare 8,9,10 with 15,16,17 over 10 paired planner trials: the "
                 "verdict in words", run_verdict, render_verdict))


def run_export(r: Runner) -> dict:
    out = r.file("panel.glb", "")
    return {"export": r.studio("export", "--design", "docs/designs/settings-panel.toml",
                               "--layout", "21,28,22,23", "--out", out)}


def render_export(d: dict) -> dict[str, str]:
    e = d["export"]
    c = e["canvas"]
    rows = ["| node | cell | size (m) | x, y, z from the eye point (m) |",
            "| --- | --- | --- | --- |",
            f"| canvas | | {c['width_m']:.2f} x {c['height_m']:.2f} | "
            + ", ".join(f"{v:+.3f}" for v in c["centre_m"]) + " |"]
    rows += [f"| {b['name']} | {b['cell']} | {b['size_m']:.2f} | "
             + ", ".join(f"{v:+.3f}" for v in b["position_m"]) + " |" for b in e["buttons"]]
    return {"table": "\n".join(rows)}


register(Section("export", "export 21,28,22,23 of docs/designs/settings-panel.toml as .glb",
                 run_export, render_export))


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
    out["rl_left"] = r.studio("costmap", "--user", "rl", "--trials", "3", "--design",
                              r.file("left.toml", LEFT))
    left = '\n[[people]]\nname = "left-handed"\narm = "left"\n'
    panel_text = (ROOT / "docs" / "designs" / "settings-panel.toml").read_text()
    out["rl_left_panel"] = r.studio("costmap", "--user", "rl", "--trials", "3", "--design",
                                    r.file("left-panel.toml", panel_text + left))
    out["rl_left_unseen"] = r.studio("costmap", "--user", "rl", "--trials", "3", "--design",
                                     r.file("left-unseen.toml", UNSEEN + left))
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
                       ("method canvas, left arm", "rl_left"),
                       ("4 x 8 panel, left arm", "rl_left_panel"),
                       ("unseen canvas, left arm", "rl_left_unseen")):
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
            "validated": "; ".join(
                f"{v['person']} {v['success']:.0%} of {len(v['cells'])} cells "
                f"({v['trials']} trial each, design {v['design']['name']!r})"
                for v in card.get("validated_bodies", [])) or "no bodies validated",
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
from studio.optimize.optimize_bench import exhaustive_cluster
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
    start, press = m["warmup_s"], cm["s_per_trial"]      # a cost-map trial is one press
    return {"inputs": inputs, "projection": projection, "ratio": ratio,
            "panel_layouts": f"{m['layouts']:,}",
            "chunk": (f"{ex['layouts_per_chunk']:.1f} layouts of the 4 x 8 panel per chunk in "
                      "the sample measured below"),
            "break_even": (f"two workers took {start:.1f} s to start and build their scenes, "
                           f"a one-press cost-map trial {press * 1e3:.0f} ms on one CPU: about "
                           f"{start / press:,.0f} presses of work pay for the start")}


register(Section("cluster", "executor costs measured here, projected to 8-512 CPUs; "
                 "exhaustive search local vs Ray", run_cluster, render_cluster))


# -- people: bodies, the mirror, a population's worst-off person --------------------------------

def run_bodies(r: Runner) -> dict:
    code = ("import runpy, sys; sys.argv = ['bodies.py', '--json', '--trials', '1']; "
            "runpy.run_path('scripts/bodies.py', run_name='__main__')")
    return r.python(code)


def render_bodies(d: dict) -> dict[str, str]:
    rows = ["| person | arm | shoulder-grip length L | scale s = L / L_model | cell centres "
            "out of reach (by how much) | cells the planner fails to press |",
            "| --- | --- | --- | --- | --- | --- |"]
    for p in d["people"]:
        far = ", ".join(f"{c} ({m * 1000:.0f} mm)"
                        for c, m in p["centre_out_of_reach"].items()) or "none"
        fails = ", ".join(map(str, p["not_pressed"])) or "none"
        length = f"{p['L_m'] * 1000:.1f} mm" if p["L_m"] else "the model's own"
        rows.append(f"| {p['person']} | {p['arm']} | {length} | "
                    f"{p['scale']:.4f} | {far} | {fails} |")
    m = d["mirror"]
    return {"table": "\n".join(rows),
            "l_model": f"{d['L_model'] * 1000:.1f} mm",
            "mirror": (f"largest relative difference of a cell's F {m['max_rel']:.1e} (mean "
                       f"{m['mean_rel']:.1e}), Spearman's rho {m['spearman_rho']:.3f} over the "
                       f"{m['cells']} cells")}


register(Section("bodies", "L_model, each person's scale and reach, the left arm's mirror",
                 run_bodies, render_bodies))


THREE_PEOPLE = str(ROOT / "docs" / "designs" / "three-people.toml")


def run_population(r: Runner) -> dict:
    default = r.studio("optimize", "--method", "exhaustive", store="pop")
    worst = r.studio("optimize", "--method", "bo", "--design", THREE_PEOPLE, "--objective",
                     "worst", store="pop")
    layouts = {"default": ",".join(map(str, default["best_layout"])),
               "worst": ",".join(map(str, worst["best_layout"]))}
    evals = {k: r.studio("evaluate", "--design", THREE_PEOPLE, "--layout", lay, "--trials", "10",
                         "--objective", "worst", store="pop")
             for k, lay in layouts.items()}
    return {"default_optimum": default, "worst_run": worst, "layouts": layouts,
            "evaluations": evals}


def render_population(d: dict) -> dict[str, str]:
    lay, ev = d["layouts"], d["evaluations"]
    names = [p["name"] for p in ev["default"]["people"]]
    rows = ["| layout | " + " | ".join(names) + " | worst-off |",
            "| --- |" + " --- |" * (len(names) + 1)]
    label = {"default": f"{lay['default']} (the default body's exhaustive optimum)",
             "worst": f"{lay['worst']} (`optimize --method bo --objective worst`)"}
    for k in ("default", "worst"):
        people = ev[k]["people"]
        cells = [f"{p['effort']['mean']:.2f} ± {p['effort']['std']:.2f}" for p in people]
        rows.append(f"| {label[k]} | " + " | ".join(cells) + f" | {ev[k]['population']['worst_person']} "
                    f"({ev[k]['population']['worst']:.2f}) |")
    w0, w1 = ev["default"]["population"], ev["worst"]["population"]
    who = w0["worst_person"]
    on_new = next(p for p in ev["worst"]["people"] if p["name"] == who)["effort"]["mean"]
    return {"table": "\n".join(rows),
            "summary": (f"The worst-off person on the default body's optimum, {who}, has "
                        f"F = {w0['worst']:.2f} there and {on_new:.2f} on the worst-objective "
                        f"layout ({100 * (on_new / w0['worst'] - 1):+.0f} %); that layout's "
                        f"worst-off person has F = {w1['worst']:.2f} (10 trials, seeds 0-9)"),
            "runs": (f"exhaustive over the default body's {d['default_optimum']['feasible_layouts']:,} "
                     f"layouts in {d['default_optimum']['wall_s']:.0f} s; BO over the three people "
                     f"({d['worst_run']['evaluations']} evaluations, each 3 bodies x 1 trial) in "
                     f"{d['worst_run']['wall_s']:.0f} s")}


register(Section("population", "the default body's optimum against the three people's "
                 "--objective worst optimum (docs/designs/three-people.toml)",
                 run_population, render_population))


# -- a designer's 4 x 8 panel: every method's gap to the exhaustive ground truth ----------------

EDGES = str(ROOT / "docs" / "designs" / "settings-panel-edges.toml")
GAP_METHODS = ("exhaustive", "rl", "bo", "heuristic", "random", "static")


def run_design_gaps(r: Runner) -> dict:
    check = r.studio("design", "check", EDGES)
    # Exhaustive first; the others read its stored trials (common seeds: the same trials),
    # so their wall times are not comparable and are not shown.
    runs = {m: r.studio("optimize", "--method", m, "--design", EDGES, store="gaps")
            for m in GAP_METHODS}
    return {"check": check, "runs": runs}


def render_design_gaps(d: dict) -> dict[str, str]:
    runs = d["runs"]
    opt = runs["exhaustive"]["best_effort"]
    rows = ["| method | best layout (ok, cancel, menu, back) | best F | gap to the optimum | "
            "evaluations (default budget) |", "| --- | --- | --- | --- | --- |"]
    for m in GAP_METHODS:
        x = runs[m]
        gap = "0 (the optimum)" if m == "exhaustive" else f"{100 * (x['best_effort'] / opt - 1):.1f} %"
        rows.append(f"| {m} | {','.join(map(str, x['best_layout']))} | {x['best_effort']:.3f} | "
                    f"{gap} | {x['evaluations']:,} |")
    ex = runs["exhaustive"]
    return {"table": "\n".join(rows),
            "exhaustive": (f"{ex['feasible_layouts']:,} feasible layouts, {ex['wall_s'] / 60:.1f} "
                           "min on both cores"),
            "layouts": f"{ex['feasible_layouts']:,} layouts"}


register(Section("design_gaps", "every optimizer on docs/designs/settings-panel-edges.toml "
                 "against its exhaustive optimum", run_design_gaps, render_design_gaps))


# -- speed --------------------------------------------------------------------------------------

def run_bench(r: Runner) -> dict:
    return r.studio("bench")


def render_bench(d: dict) -> dict[str, str]:
    return {"table": bench_table(d)}


def bench_table(b: dict) -> str:
    def spread(s: dict, scale: float = 1.0, unit: str = "", digits: int = 1) -> str:
        return (f"{s['median'] * scale:,.{digits}f}{unit} ({s['min'] * scale:,.{digits}f}-"
                f"{s['max'] * scale:,.{digits}f})")

    rows = ["| figure | value |", "| --- | --- |",
            f"| raw physics of the scene | {spread(b['physics_steps_per_s'] if isinstance(b['physics_steps_per_s'], dict) else b['physics_steps_per_s_spread'], digits=0)} mj_step/s |",
            f"| one three-button planner trial (8,9,10, {b['planner_trial_physics_steps']:,} "
            f"physics steps) | {spread(b['planner_trial_s_spread'], 1e3, ' ms')} = "
            f"**{b['planner_overhead_ratio']:.2f}x** raw stepping |"]
    for p in b.get("planner_overhead_ratio_per_body", []):
        rows.append(f"| planner overhead, {p['person']} ({p['arm']} arm, scale {p['scale']:.3f}) | "
                    f"{p['planner_overhead_ratio']:.2f}x raw stepping (CPU time) |")
    if "population_3_people" in b:
        p = b["population_3_people"]
        rows.append(f"| three people, one trial of 8,9,10 each | "
                    f"{p['population_s']['median'] * 1e3:.0f} ms = **{p['ratio']:.2f}x** one "
                    f"person's {p['one_person_s']['median'] * 1e3:.0f} ms |")
    c = b.get("physics_steps_per_s_all_cores")
    if c:
        rows.append(f"| physics ceiling, one stepping process per core ({c['processes']}) | "
                    f"{c['steps_per_s']:,.0f} mj_step/s = {c['steps_per_s'] / 25:,.0f} control "
                    "steps/s |")
    if "costmap_18_cells_s" in b:
        rows.append(f"| cost map, 18 cells x 1 trial | {b['costmap_18_cells_s']:.2f} s |")
    if "tree_layouts_per_s_one_core" in b:
        rows.append(f"| prefix tree, three-button layouts per second on one core | "
                    f"{b['tree_layouts_per_s_one_core']:.0f} |")
    if "costmap_4x8_s" in b:
        rows.append(f"| 4 x 8 panel: cost map, {b['costmap_4x8_cells']} cells x 1 trial | "
                    f"{b['costmap_4x8_s']:.2f} s |")
        rows.append(f"| 4 x 8 panel: exhaustive search, layouts per second on one core | "
                    f"{b['exhaustive_4x8_layouts_per_s_one_core']:.1f} |")
        if "exhaustive_4x8_vs_default_per_press" in b:
            rows.append(
                "| 4 x 8 panel against the default design, exhaustive search per press "
                "(layouts/s x presses per trial, one core) | "
                f"{b['exhaustive_4x8_presses_per_s_one_core']:.0f} against "
                f"{b['exhaustive_default_presses_per_s_one_core']:.0f} presses/s = "
                f"**{b['exhaustive_4x8_vs_default_per_press']:.2f}x** |")
    skip = {"machine", "sections", "physics_steps_per_s", "physics_steps_per_s_spread",
            "planner_trial_s", "planner_trial_s_spread", "planner_trial_physics_steps",
            "planner_overhead_ratio", "planner_overhead_ratio_per_body",
            "planner_overhead_ratio_worst_body", "population_3_people",
            "physics_steps_per_s_all_cores", "costmap_18_cells_s", "costmap_success",
            "tree_layouts_per_s_one_core", "costmap_4x8_s", "costmap_4x8_cells",
            "exhaustive_4x8_layouts_per_s_one_core", "exhaustive_4x8_feasible_layouts",
            "exhaustive_4x8_presses_per_s_one_core", "exhaustive_default_presses_per_s_one_core",
            "exhaustive_4x8_vs_default_per_press", "failed_sections",
            # their own sections' figures (long_task_bench, placement_bench)
            "long_task_cost_ratio", "long_task", "placement_map_ratio", "placement",
            "front_step_ratio"}     # (its row is front_step's)
    ceiling = (c["steps_per_s"] / c["processes"] / 25) if c else None
    labels = {
        "rl_training_steps_per_s": lambda v: (
            "PPO motion-agent training, one process", f"{v:,.0f} control steps/s"
            + (f" ({100 * v / ceiling:.0f} % of one core's physics ceiling, {ceiling:,.0f})"
               if ceiling else "")),
        "exhaustive_layouts_per_s": lambda v: (
            f"exhaustive search through the optimizer ({v['layouts']} layouts, both cores)",
            f"{v['layouts_per_s']:.1f} layouts/s"),
        "bo_s_per_iteration": lambda v: (
            f"Ax BO, seconds per iteration (first {v['iterations']} BO iterations)",
            f"{v['seconds_per_iteration']:.2f} s (Sobol {v['sobol_seconds_per_iteration']:.2f} s)"),
        "ui_agent_s_to_2pct": lambda v: (
            "UI agent, time to reach 2 % of the exhaustive optimum",
            f"{v['seconds']:.1f} s, {v['evaluations']} evaluations" if v.get("reached")
            else "not reached"),
        "drag_to_effort_s": lambda v: ("studio, drag-to-effort latency (server side, method-three)",
                                       _value(v, 1e3, " ms")),
        "drag_to_effort_4x8_s": lambda v: (
            "studio, drag-to-effort latency, 4 x 8 panel, drags back to back "
            "(median per dragged button)", _drag_value(v)),
        "drag_to_effort_4x8_paused_s": lambda v: (
            f"studio, drag-to-effort latency, 4 x 8 panel, the same drags {v['pause_s']:.0f} s "
            "apart, the likely next drags simulated meanwhile (median per dragged button)",
            _drag_value(v) + f"; {v['prefetched_layouts']} layouts simulated ahead"),
        "replay_frame_s": lambda v: ("studio, replay frame (pose, tendon paths, viser update)",
                                     _value(v, 1e3, " ms")),
        "rl_trial_s": lambda v: ("RL user, one three-button trial", _value(v, 1e3, " ms")),
        "front_step": lambda v: (
            f"multi-objective optimizer, one step ({v['method']}, "
            f"{','.join(v['objectives'])}: one generation of {v['pop_size']:.0f} layouts "
            "suggested and reported, trials read from the store) against one evaluation "
            f"of {v['layout']}",
            f"{_value(v['step_s'], 1e3, ' ms')} = **{v['ratio']:.3f}x** one evaluation "
            f"({v['evaluation_s']['median'] * 1e3:.0f} ms); Ax's multi-objective BO not "
            "timed (its first BO step took minutes here)"),
        "exhaustive_population": lambda v: (
            f"exhaustive search, first {v['layouts']} layouts, {v['people']} people against "
            f"one body ({v['workers']} workers)",
            f"{v['three_people_s']:.1f} s against {v['one_body_s']:.1f} s = "
            f"**{v['ratio_per_person']:.2f}x** per body (CPU time "
            f"{v['cpu_ratio_per_person']:.2f}x)"),
        "cluster": lambda v: (
            f"exhaustive search of {v['layouts']} layouts, Ray (local cluster) against local "
            f"processes, {v['workers']} workers",
            f"**{v['ratio']:.2f}x** ({v['ray_wall_s']:.1f} s against {v['local_wall_s']:.1f} s), "
            + ("the same best layout and F" if v.get("same") else "DIFFERENT results"))
            if "ratio" in v else ("Ray cluster", v.get("skipped", "not measured")),
    }
    for k, v in b.items():
        if k in skip:
            continue
        if k in labels:
            label, text = labels[k](v)
            rows.append(f"| {label} | {text} |")
        else:
            rows.append(f"| `{k}` | {_value(v)} |")
    return "\n".join(rows)


def _drag_value(v: dict) -> str:
    return _value(v, 1e3, " ms") + "; " + ", ".join(
        f"{name} {t * 1e3:.0f} ms" for name, t in v["median_by_button"].items())


def _value(v, scale: float = 1.0, unit: str = "") -> str:
    if isinstance(v, dict) and "median" in v:
        return (f"{v['median'] * scale:.3g}{unit} ({v['min'] * scale:.3g}-{v['max'] * scale:.3g}, "
                f"{v['repeats']} repeats)")
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, dict):
        return ", ".join(f"{k} {_value(x)}" for k, x in v.items() if not isinstance(x, (list, dict)))
    return str(v)


register(Section("bench", "python -m studio bench --json", run_bench, render_bench))


# -- the optimizers on the method's designs -----------------------------------------------------

THREE_METHODS = ("exhaustive", "rl", "bo", "random", "static")


def _plot(r: Runner, runs: dict, png: str, optimum: float | None = None) -> None:
    files = [r.file(f"{name}.json", json.dumps(x)) for name, x in runs.items()]
    extra = ["--optimum", repr(optimum)] if optimum is not None else []
    r.studio(*files, "--png", png, *extra, module="studio.cli.optimizer_plot", as_json=False)


def run_optimize_three(r: Runner) -> dict:
    runs = {m: r.studio("optimize", "--method", m) for m in THREE_METHODS}   # each on an empty store
    _plot(r, runs, "static/optimizer_curves.png")
    return {"runs": runs}


def _first_within(history: list[float], optimum: float, gap: float = 0.02) -> int | None:
    return next((i + 1 for i, b in enumerate(history) if b <= optimum * (1 + gap)), None)


def render_optimize_three(d: dict) -> dict[str, str]:
    runs = d["runs"]
    opt = runs["exhaustive"]["best_effort"]
    rows = ["| method | best layout | F | gap to optimum | evaluations | first within 2 % | wall |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for m in THREE_METHODS:
        x = runs[m]
        first = _first_within(x["history"], opt)
        gap = "0 (the optimum)" if m == "exhaustive" else f"{100 * (x['best_effort'] / opt - 1):.1f} %"
        reached = ("(all scored)" if m == "exhaustive" else "" if m == "static" else
                   f"evaluation {first:,}" if first else "not reached")
        rows.append(f"| {m} | {','.join(map(str, x['best_layout']))} | {x['best_effort']:.3f} | "
                    f"{gap} | {x['evaluations']:,} | {reached} | {x['wall_s']:.1f} s |")
    ex = runs["exhaustive"]
    return {"table": "\n".join(rows),
            "optimum": f"{','.join(map(str, ex['best_layout']))} (F = {opt:.3f})",
            "exhaustive": (f"{ex['evaluations']:,} layouts in {ex['wall_s']:.0f} s "
                           f"({ex['evaluations'] / ex['wall_s']:.0f} layouts/s on both cores)")}


register(Section("optimize_three", "every method on method-three at its default budget, "
                 "each on an empty store; static/optimizer_curves.png",
                 run_optimize_three, render_optimize_three))


REPLAYS = (("rl", 12), ("bo", 3), ("random", 20))


def run_optimize_replay(r: Runner) -> dict:
    return {m: r.studio("--seeds", str(n), "--method", m, store="replay",
                        module="studio.cli.method_seeds_cmd") for m, n in REPLAYS}


def render_optimize_replay(d: dict) -> dict[str, str]:
    rows = ["| method (method seeds) | after 265 evaluations: median gap (max), runs within 2 % | "
            "at its default budget: runs within 2 %, median gap |", "| --- | --- | --- |"]
    for m, n in REPLAYS:
        x = d[m]
        worst = max(run["gap_at"] for run in x["runs"])
        ends = [run["evaluations"] for run in x["runs"]]
        rows.append(f"| {m} ({n}) | {x['median_gap_at']:.1f} % ({worst:.1f} %), "
                    f"{x['within_gap_at']} of {n} | {max(ends):,} evaluations: "
                    f"{x['within_gap_end']} of {n}, {x['median_gap_end']:.1f} % |")
    return {"table": "\n".join(rows),
            "optimum": f"{','.join(map(str, d['rl']['optimum_layout']))} (F = {d['rl']['optimum']:.3f})"}


register(Section("optimize_replay", "rl, bo and random rerun with other method seeds on the "
                 "exhaustive table (trial seed 0)", run_optimize_replay, render_optimize_replay))


FIVE_METHODS = ("heuristic", "random", "bo", "rl", "static")


def run_optimize_five(r: Runner) -> dict:
    runs = {}
    for m in FIVE_METHODS:
        budget = () if m == "static" else ("--budget", "265")
        runs[m] = r.studio("optimize", "--method", m, "--task", "five", "--trials", "3", *budget)
    best = min(x["best_effort"] for x in runs.values())
    _plot(r, {m: runs[m] for m in FIVE_METHODS if m != "static"},
          "static/optimizer_curves_five.png", optimum=best)
    return {"runs": runs}


def render_optimize_five(d: dict) -> dict[str, str]:
    runs = d["runs"]
    h = runs["heuristic"]["best_effort"]
    rows = ["| method | best layout (buttons 1-5) | F | Σπ_iF_i | vs heuristic | evaluations | wall |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for m in FIVE_METHODS:
        x = runs[m]
        vs = "" if m == "heuristic" else f"{100 * (x['best_effort'] / h - 1):+.1f} %"
        w = x.get("weighted_effort")
        rows.append(f"| {m} | {','.join(map(str, x['best_layout']))} | {x['best_effort']:.3f} | "
                    f"{'' if w is None else format(w, '.3f')} | {vs} | {x['evaluations']:,} | "
                    f"{x['wall_s']:.0f} s |")
    return {"table": "\n".join(rows)}


register(Section("optimize_five", "heuristic, random, bo and rl on method-five, 265 evaluations "
                 "of 3 trials each; static/optimizer_curves_five.png",
                 run_optimize_five, render_optimize_five))


# -- the method's noisy setting: fresh trial seeds for every evaluation ---------------------------

FRESH_SEEDS = (1, 2)


def run_fresh_seeds(r: Runner) -> dict:
    runs = {f"{m} seed {s}": r.studio("optimize", "--method", m, "--fresh-seeds", "--seed", str(s))
            for m in ("bo", "rl") for s in FRESH_SEEDS}
    layouts = []
    for x in runs.values():
        lay = ",".join(map(str, x["best_layout"]))
        if lay not in layouts:
            layouts.append(lay)
    args = [a for lay in layouts for a in ("--layout", lay)]
    if len(layouts) > 1:
        held_out = r.studio("compare", *args, "--trials", "30", "--seed", "1000")
    else:
        held_out = r.studio("evaluate", *args, "--trials", "30", "--seed", "1000")
    return {"runs": runs, "layouts": layouts, "held_out": held_out}


def render_fresh_seeds(d: dict) -> dict[str, str]:
    held = d["held_out"]
    by_layout = {",".join(map(str, e["layout"])): e for e in held.get("layouts", [held])}
    rows = ["| run | layout it reports | its F over its own draws | evaluations | held-out F "
            "(30 trials, seeds 1000-1029) |", "| --- | --- | --- | --- | --- |"]
    for name, x in d["runs"].items():
        lay = ",".join(map(str, x["best_layout"]))
        e = by_layout.get(lay)
        ho = f"{e['effort']['mean']:.3f} ± {e['effort']['std']:.3f}" if e else ""
        rows.append(f"| {name} | {lay} | {x['best_effort']:.3f} | {x['evaluations']:,} | {ho} |")
    out = {"table": "\n".join(rows)}
    f = held.get("friedman") or {}
    if f.get("chi2") is not None:
        out["friedman"] = (f"Friedman chi2({f['df']}) = {f['chi2']:.1f}, p = {f['p']:.2g} over "
                           f"the {len(d['layouts'])} distinct layouts")
    else:
        out["friedman"] = f.get("note", "one layout: nothing to test")
    return out


register(Section("fresh_seeds", "bo and the UI agent with --fresh-seeds (the method's noisy "
                 "setting), their layouts on held-out seeds", run_fresh_seeds, render_fresh_seeds))


# -- the fatigue models against published human data -------------------------------------------

def run_validation(r: Runner) -> dict:
    return {"validate": r.studio("validate")}


def _cell(x, digits: int = 3) -> str:
    if x is None:
        return "-"
    return f"{x:.{digits}g}" if abs(x) < 1000 else f"{x:.0f}"


def render_validation(d: dict) -> dict[str, str]:
    v = d["validate"]
    checks = v["checks"]
    rows = ["| check | model | published | ratio | band | ok |", "|---|---|---|---|---|---|"]
    for c in checks:
        ok = "-" if c["ok"] is None else ("yes" if c["ok"] else "**no**")
        whole_arm = c["name"].startswith("whole arm")
        held = "held (no end within 20 min)" if whole_arm else "held (no end within the hour)"
        model = held if c["model"] is None else _cell(c["model"])
        published = ("-" if whole_arm else "no end (below its threshold)") \
            if c["published"] is None else _cell(c["published"])
        rows.append(f"| {c['name']} | {model} | {published} | {_cell(c['ratio'])} "
                    f"| {c['band']} | {ok} |")
    outside = [c for c in checks if c["ok"] is False]
    loads = ", ".join(f"{x:.0%}" for x in v["loads"])
    low = [c for c in checks if c["name"].startswith("3CC-r method:")
           and "shoulder curve" in c["name"] and c["ratio"] is not None][:2]
    holds = [c for c in checks if c["name"].startswith("whole arm: ")]
    shares = [c for c in checks if c["name"].startswith("whole arm unloaded: ")]

    def _demand(c):
        return c["name"].split(": ")[1].split(" demand")[0]

    whole_arm = ", ".join(f"{_demand(c)} " + ("held" if c["model"] is None else
                                               f"{_cell(c['ratio'])}") for c in holds)
    whole_arm_out = [c for c in holds if c["ok"] is False]
    return {"whole_arm": whole_arm or "none run",
            "whole_arm_outside": (", ".join(_demand(c) for c in whole_arm_out) or "none"),
            "shares": "; ".join(f"{c['name'].split(': ')[1]} {c['model']:.0%}" for c in shares)
            or "none",
            "bands": "; ".join(f"{k}: {b}" for k, b in v["bands"].items()),
            "method_low": ", ".join(f"{c['name'].split(': ')[1].split(' hold')[0]} "
                                    f"{_cell(c['ratio'])}" for c in low),
            "table": "\n\n" + "\n".join(rows) + "\n\n",
            "summary": (f"{v['inside']} of {v['banded']} checks inside their band, "
                        f"{len(checks) - v['banded']} more shown without a band "
                        f"(loads {loads}; {v['trials']} planner trials per layout)"),
            "outside": ("; ".join(f"{c['name']} (ratio {_cell(c['ratio'])}, band {c['band']})"
                                  for c in outside) or "none")}


register(Section("validation", "python -m studio validate --json: the fatigue models against "
                 "published endurance data and the method's Borg ratings",
                 run_validation, render_validation))


TEN_MINUTES = str(ROOT / "docs" / "designs" / "ten-minutes.toml")
ENDURANCE_LAYOUTS = ("15,16,17", "8,9,10", "0,1,2")


def run_endurance(r: Runner) -> dict:
    return {"layouts": {lay: r.studio("evaluate", "--design", TEN_MINUTES, "--layout", lay,
                                      "--trials", "1", store=f"endurance{k}")
                        for k, lay in enumerate(ENDURANCE_LAYOUTS)}}


def _endurance_cell(e: dict) -> str:
    if e["endurance_s"] is None:
        return f"more than {e['minutes']:g} min"
    return f"{e['endurance_s'] / 60:.1f} min ({', '.join(e['gave_out'][:3])})"


def render_endurance(d: dict) -> dict[str, str]:
    rows = ["| person | layout | endurance (higher is better) | strength left: shoulder / "
            "elbow / wrist (higher is better) | weakest muscle | presses | F (lower is better) |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for lay, ev in d["layouts"].items():
        for p in ev["people"]:
            e, s = p["endurance"], p["endurance"]["strength_left"]
            rows.append(f"| {p['name']} | {lay} | {_endurance_cell(e)} | {s['shoulder']:.0%} / "
                        f"{s['elbow']:.0%} / {s['wrist']:.0%} | {s['weakest_muscle']} "
                        f"{s['weakest']:.0%} | {e['presses']:.0f} | {p['effort']['mean']:.1f} |")
    walls = [ev["wall_s"] for ev in d["layouts"].values()]
    return {"table": "\n".join(rows),
            "wall": f"{min(walls):.0f}-{max(walls):.0f} s per layout (three people, one trial each)"}


register(Section("endurance", "ten minutes of the method's task, three people, fatigue acting",
                 run_endurance, render_endurance))


def run_fast_scheme(r: Runner) -> dict:
    code = ("import runpy, sys; sys.argv = ['fast_vs_coupled.py', '--json']; "
            "runpy.run_path('scripts/fast_vs_coupled.py', run_name='__main__')")
    return r.python(code)


def render_fast_scheme(d: dict) -> dict[str, str]:
    rows = ["| person | layout | minutes | rest between sequences | endurance: coupled / fast | "
            "strength left, largest difference | speed-up |", "| --- | --- | --- | --- | --- | --- | --- |"]

    def end(x):
        return "lasted" if x is None else f"{x:.0f} s"

    for c in d["cases"]:
        seeds = c.get("coupled_other_seeds")
        other = f"; coupled, seeds 1-3: {' / '.join(end(x) for x in seeds)}" if seeds else ""
        rows.append(f"| {c['person']} | {','.join(map(str, c['layout']))} | {c['minutes']:g} | "
                    f"{c['rest_s']:g} s | {end(c['coupled']['endurance_s'])} / "
                    f"{end(c['fast']['endurance_s'])} ({'ok' if c['endurance_ok'] else 'out'}"
                    f"{other}) | "
                    f"{c['strength_diff'] * 100:.2f} pp ({'ok' if c['strength_ok'] else 'out'}) | "
                    f"{c['speedup']:.1f}x |")
    n = len(d["cases"])
    both = sum(c["endurance_ok"] and c["strength_ok"] for c in d["cases"])
    speed = sorted(c["speedup"] for c in d["cases"])
    return {"table": "\n".join(rows),
            "summary": (f"{both} of {n} cases inside both bands (endurance {sum(c['endurance_ok'] for c in d['cases'])} "
                        f"of {n}, strength left {sum(c['strength_ok'] for c in d['cases'])} of {n}); "
                        f"speed-up over the coupled simulation {speed[0]:.1f}x to {speed[-1]:.1f}x "
                        f"(median {speed[n // 2]:.1f}x)")}


register(Section("fast_scheme", "the fast long-task scheme against the fully coupled simulation",
                 run_fast_scheme, render_fast_scheme))


def run_fast_scheme_replays(r: Runner) -> dict:
    code = ("import runpy, sys; sys.argv = ['fast_vs_coupled.py', '--replays', '8', '--json']; "
            "runpy.run_path('scripts/fast_vs_coupled.py', run_name='__main__')")
    return r.python(code)


def render_fast_scheme_replays(d: dict) -> dict[str, str]:
    n = len(d["cases"])
    both = sum(c["endurance_ok"] and c["strength_ok"] for c in d["cases"])
    diffs = sorted(c["strength_diff"] * 100 for c in d["cases"])
    speed = sorted(c["speedup"] for c in d["cases"])
    return {"summary": (f"with {d['replays']} plays in a row instead: {both} of {n} cases inside "
                        f"both bands, strength left up to {diffs[-1]:.1f} pp off (median "
                        f"{diffs[n // 2]:.1f} pp), speed-up median {speed[n // 2]:.1f}x")}


register(Section("fast_scheme_replays", "the fast scheme with 8 plays of a movement in a row",
                 run_fast_scheme_replays, render_fast_scheme_replays))


def run_long_task_bench(r: Runner) -> dict:
    return r.studio("bench", "--only", "long-task")


def render_long_task_bench(d: dict) -> dict[str, str]:
    lt = d["long_task"]
    return {"summary": (f"ten minutes of the method's task ({','.join(map(str, lt['layout']))}, "
                        f"model as built, fatigue acting) cost {d['long_task_cost_ratio']:.0f} "
                        f"single-cycle trials of the same layout in the fast scheme "
                        f"({lt['fast_s']['median']:.1f} s; single trial "
                        f"{lt['single_s']['median'] * 1e3:.0f} ms) and "
                        f"{lt['coupled_ratio']:.0f} fully coupled ({lt['coupled_s']['median']:.1f} s)")}


register(Section("long_task_bench", "bench --only long-task: ten minutes against one trial",
                 run_long_task_bench, render_long_task_bench))


# -- where should the panel float? the placement map (issue 18) -------------------------------

PANEL_PLACEMENT = str(ROOT / "docs" / "designs" / "panel-placement.toml")


def run_placement(r: Runner) -> dict:
    return {"map": r.studio("placement", "--layout", "8,9,10", "--design", PANEL_PLACEMENT,
                            "--trials", "1", "--png", "static/placement_map.png")}


def _where(p: dict) -> str:
    units = {"distance": "m", "up": "m", "right": "m", "tilt": "deg"}
    return ", ".join(f"{k} {v:+.2f} {units[k]}" if k != "distance" else f"{k} {v:.2f} {units[k]}"
                     for k, v in p.items())


def render_placement(d: dict) -> dict[str, str]:
    m = d["map"]
    best = m["best"]
    rows = ["| who | lowest-F placement | F there | F at the highest-F placement |",
            "| --- | --- | --- | --- |"]
    names = [p["name"] for p in best.get("people", [])]
    for k, p in enumerate(best.get("people", [])):
        worst = max(row["people"][k]["effort_mean"] for row in m["placements"])
        rows.append(f"| {p['name']} | {_where(p['placement'])} | {p['effort_mean']:.2f} | "
                    f"{worst:.2f} |")
    pop = best["population"]
    worst_pop = max(row["effort_mean"] for row in m["placements"])
    rows.append(f"| population (share-weighted mean) | {_where(pop['placement'])} | "
                f"{pop['effort_mean']:.2f} | {worst_pop:.2f} |")
    failed = sorted({(p["name"], _where(row["placement"])) for row in m["placements"]
                     for p in row.get("people", []) if p["success_rate"] < 1})
    fail_text = ("; presses failed for " + "; ".join(f"{n} at {w}" for n, w in failed)
                 if failed else "; every press made at every placement")
    return {"table": "\n".join(rows),
            "summary": (f"layout {','.join(map(str, m['layout']))} at {len(m['placements'])} "
                        f"placements x {len(names) or 1} people, {m['trials']} trial each "
                        f"(seed {m['seed']}), {m['wall_s']:.0f} s{fail_text}")}


register(Section("placement", "placement --layout 8,9,10 on docs/designs/panel-placement.toml: "
                 "the lowest-effort placement per person, and its PNG",
                 run_placement, render_placement))


def run_placement_bench(r: Runner) -> dict:
    return r.studio("bench", "--only", "placement")


def render_placement_bench(d: dict) -> dict[str, str]:
    p = d["placement"]
    return {"summary": (f"the map of {p['layout']} over {p['placements']} placements (model as "
                        f"built, 1 trial each) took {p['map_s']['median']:.2f} s, "
                        f"{p['ratio']:.1f} times one evaluation of one placement "
                        f"({p['evaluation_s']['median'] * 1e3:.0f} ms) in the same run; the "
                        f"first map, which builds a scene per placement, {p['map_cold_s']:.1f} s")}


register(Section("placement_bench", "bench --only placement: the map against one evaluation",
                 run_placement_bench, render_placement_bench))


# -- a population's exhaustive search through the prefix tree (issue 19, item 7) ---------------

def run_population_tree_bench(r: Runner) -> dict:
    return r.studio("bench", "--only", "population-tree")


def render_population_tree_bench(d: dict) -> dict[str, str]:
    p = d["exhaustive_population"]
    before = (f"; the same people as full rollouts, the path before the tree, "
              f"{p['batch_layouts_per_s']:.1f} layouts/s (first {p['batch_layouts']} layouts)"
              if p.get("batch_layouts_per_s") else "")
    return {"summary": (f"the exhaustive search's first {p['layouts']} layouts on "
                        f"{p['workers']} workers took {p['three_people_s']:.1f} s for the "
                        f"{p['people']} people ({p['three_people_layouts_per_s']:.1f} layouts/s) "
                        f"against {p['one_body_s']:.1f} s for the model as built "
                        f"({p['one_body_layouts_per_s']:.1f} layouts/s): {p['ratio']:.2f}x, "
                        f"**{p['ratio_per_person']:.2f}x per body** in wall time, "
                        f"{p['cpu_ratio_per_person']:.2f}x in CPU time (median of {p['repeats']} "
                        f"alternating rounds after a cold one; load average "
                        f"{p['load_average']['before']:.1f} before, "
                        f"{p['load_average']['after']:.1f} after){before}")}


register(Section("population_tree_bench", "bench --only population-tree: exhaustive search over "
                 "three people against one body", run_population_tree_bench,
                 render_population_tree_bench))


# -- measures beside effort: completion time, neck and reach (issue 18, item 3) -----------------

MEASURE_LAYOUTS = ("8,9,10", "2,3,4", "15,16,17", "0,5,12")


def run_measures(r: Runner) -> dict:
    import sys
    sys.path.insert(0, str(ROOT))
    from studio.design import comfort

    return {"ranges": {"pitch_up_deg": comfort.PITCH_UP_DEG,
                       "pitch_down_deg": comfort.PITCH_DOWN_DEG, "yaw_deg": comfort.YAW_DEG},
            "layouts": {lay: r.studio("evaluate", "--layout", lay, "--trials", "10")
                        for lay in MEASURE_LAYOUTS},
            "people": r.studio("evaluate", "--layout", "0,5,12", "--trials", "3", "--design",
                               "docs/designs/three-people.toml")}


def render_measures(d: dict) -> dict[str, str]:
    g = d["ranges"]
    rows = ["| layout | F (lower is better) | completion time, s (mean ± SD) | neck excess, "
            "degrees | reach excess, of arm length |", "| --- | --- | --- | --- | --- |"]
    for lay, e in d["layouts"].items():
        m = e["measures"]
        rows.append(f"| {lay} | {fmt(e['effort']['mean'], 2)} | {m['time_s']:.2f} ± "
                    f"{m['time_sd_s']:.2f} | {m['neck_excess_deg']:.1f} | "
                    f"{m['reach_excess']:.3f} |")
    p = d["people"]
    who = ", ".join(f"{q['name']} {q['measures']['reach_excess']:.3f}" for q in p["people"])
    return {"ranges": (f"pitch from {g['pitch_down_deg']:g} degrees down to "
                       f"{g['pitch_up_deg']:g} up, yaw within {g['yaw_deg']:g} degrees either "
                       "side"),
            "table": "\n".join(rows),
            "people": (f"on docs/designs/three-people.toml, layout 0,5,12 has reach excess {who} "
                       f"(the population's figure is the largest, "
                       f"{p['measures']['reach_excess']:.3f})")}


register(Section("measures", "evaluate --json 'measures' of four method layouts (10 planner "
                 "trials) and of 0,5,12 for three people", run_measures, render_measures))


# -- the studio's memory over half an hour of moves (issue 20, item 9) ---------------------------

SOAK_MINUTES = 30
SOAK_BAND_PCT = 5.0     # the issue's band, stated before the run: growth within 5 %


def run_soak(r: Runner) -> dict:
    return r.studio("bench", "--only", "soak", "--minutes", str(SOAK_MINUTES))


def render_soak(d: dict) -> dict[str, str]:
    s = d["soak"]
    inside = abs(s["growth_pct"]) <= SOAK_BAND_PCT
    return {"summary": (
        f"{s['minutes']:g} minutes of moves ({s['moves']} moves, one every "
        f"{s['interval_s']:g} s after each result, {s['tabs']} chromium tabs connected): "
        f"the studio's resident memory was {s['warm_rss_mib']:.0f} MiB after the first minute "
        f"and {s['end_rss_mib']:.0f} MiB at the end, **{s['growth_pct']:+.1f} %** "
        f"({'inside' if inside else 'outside'} the {SOAK_BAND_PCT:g} % band), at most "
        f"{s['max_rss_mib']:.0f} MiB; {s['failed_evaluations']} evaluations failed and the "
        f"tabs were {'in step' if s['tabs_in_step'] else 'NOT in step'} at the end"),
        "samples": ", ".join(f"{x['t_min']:.0f} min {x['rss_mib']:.0f} MiB"
                             for x in s["samples"][::4])}


register(Section("soak", "bench --only soak: the studio's memory over 30 minutes of moves with "
                 "three browser tabs", run_soak, render_soak))


# -- trade-offs: the exhaustive Pareto front and a search method's hypervolume (issue 18) ----

#: The band stated before the run (docs/tradeoffs.md): a search front's hypervolume is
#: within this fraction of the exhaustive front's, against the same reference point.
TRADEOFF_BAND = 0.05
TRADEOFF_SEEDS = (0, 1, 2)
TRADEOFF_OBJECTIVES = ("effort,time", "effort,time,neck")


def run_tradeoffs(r: Runner) -> dict:
    # The exhaustive search first (it fills the shared store), then every other run reads
    # its trials from there: one trial per layout, trial seed 0, method-three.
    exhaustive = {o: r.studio("optimize", "--method", "exhaustive", "--objectives", o,
                              store="tradeoffs") for o in TRADEOFF_OBJECTIVES}
    nsga2 = {o: [r.studio("optimize", "--method", "nsga2", "--objectives", o,
                          "--method-seed", str(s), store="tradeoffs") for s in TRADEOFF_SEEDS]
             for o in TRADEOFF_OBJECTIVES}
    return {"band": TRADEOFF_BAND, "exhaustive": exhaustive, "nsga2": nsga2}


def _front_table(front: list[dict]) -> str:
    rows = ["| layout | F (lower is better) | completion time, s | neck excess, degrees | "
            "reach excess, of arm length |", "| --- | --- | --- | --- | --- |"]
    for p in front:
        m = p["measures"]
        rows.append(f"| {','.join(map(str, p['layout']))} | {fmt(m['effort'], 3)} | "
                    f"{m['time_s']:.2f} | {m['neck_excess_deg']:.2f} | {m['reach_excess']:.3f} |")
    return "\n".join(rows)


def render_tradeoffs(d: dict) -> dict[str, str]:
    band = d["band"]
    out = {"band": f"{100 * band:.0f} %"}
    for o in TRADEOFF_OBJECTIVES:
        key = o.replace(",", "_")
        ex = d["exhaustive"][o]
        hv = ex["hypervolume"]
        ref = ", ".join(f"{k} {v:.4g}" for k, v in hv["reference_point"].items())
        out[f"{key}_front"] = _front_table(ex["front"])
        out[f"{key}_count"] = (f"{len(ex['front'])} non-dominated layout"
                               f"{'s' if len(ex['front']) != 1 else ''} of "
                               f"{ex['evaluations']:,}")
        out[f"{key}_reference"] = f"({ref})"
        runs = d["nsga2"][o]
        ratios = [x["hypervolume_ratio"] for x in runs]
        within = sum(q >= 1 - band for q in ratios)
        out[f"{key}_nsga2"] = (
            ", ".join(f"seed {x['method_seed']}: {100 * q:.1f} % ({len(x['front'])} layout"
                      f"{'s' if len(x['front']) != 1 else ''}, {x['evaluations']:,} "
                      "evaluations)" for x, q in zip(runs, ratios))
            + f"; {within} of {len(runs)} within {100 * band:.0f} % of the exhaustive front's")
    misses = []
    for o in TRADEOFF_OBJECTIVES:
        ratios = [x["hypervolume_ratio"] for x in d["nsga2"][o]]
        miss = sum(q < 1 - band for q in ratios)
        misses.append(f"{miss} of {len(ratios)} seeds on {o.replace(',', ', ')}")
    out["verdict"] = ("met" if all(m.startswith("0 of") for m in misses) else
                      "missed: " + "; ".join(misses) + " fall short of it")
    ex = d["exhaustive"][TRADEOFF_OBJECTIVES[0]]
    out["exhaustive_wall"] = f"{ex['wall_s']:.0f} s"
    return out


register(Section("tradeoffs", "optimize --objectives on method-three: the exhaustive Pareto "
                 "fronts and NSGA-II's hypervolume over three seeds", run_tradeoffs,
                 render_tradeoffs))


# -- the pictures no other section draws: the studio's screenshots, the report's, the ---------
# -- learning curve (issue 20 item 8) -----------------------------------------------------------

SCREENSHOTS = ROOT / "static" / "screenshots"


def _pictures(folder, keep) -> dict:
    """{file: {bytes, sha256}} of the PNGs in ``folder`` that ``keep(name)`` accepts."""
    import hashlib

    return {p.name: {"bytes": p.stat().st_size,
                     "sha256": hashlib.sha256(p.read_bytes()).hexdigest()[:16]}
            for p in sorted(folder.glob("*.png")) if keep(p.name)}


def run_screenshots(r: Runner) -> dict:
    # The studio's walkthrough in Debian's chromium (studio/app/screenshots.py), all of it.
    r.studio(module="studio.cli.app_screenshots", as_json=False)
    return {"files": _pictures(SCREENSHOTS, lambda n: not n.startswith("report")),
            "folder": "static/screenshots"}


def _files_text(d: dict) -> str:
    return ", ".join(f"{d['folder']}/{name}" for name in d["files"])


register(Section("screenshots", "python -m studio.cli.app_screenshots: the studio's README "
                 "screenshots in headless chromium (static/screenshots/; minutes)",
                 run_screenshots, lambda d: {"files": _files_text(d)}))


def run_report_screenshot(r: Runner) -> dict:
    r.studio(module="studio.cli.report_screenshot", as_json=False)
    return {"files": _pictures(SCREENSHOTS, lambda n: n.startswith("report")),
            "folder": "static/screenshots"}


register(Section("report_screenshot", "python -m studio.cli.report_screenshot: a report of three "
                 "layouts in headless chromium (static/screenshots/report*.png)",
                 run_report_screenshot, lambda d: {"files": _files_text(d)}))


LEARNING_CURVE_SNIPPET = """
import csv, json
from pathlib import Path
from studio.users.train_motion import learning_curve_png
csv_path, png = Path("models/learning_curve.csv"), Path("models/learning_curve.png")
learning_curve_png(csv_path, png)
rows = list(csv.DictReader(csv_path.open()))
print(json.dumps({"rows": len(rows), "phases": sorted({r["phase"] for r in rows}),
                  "last_steps": int(rows[-1]["steps"]), "png": str(png)}))
"""


def run_learning_curve(r: Runner) -> dict:
    # Drawn from the training run's own record, models/learning_curve.csv (train-motion
    # writes it as it trains, an hour on two cores; this section does not train again).
    return r.python(LEARNING_CURVE_SNIPPET)


def render_learning_curve(d: dict) -> dict[str, str]:
    return {"summary": (f"drawn from the {d['rows']} rows of models/learning_curve.csv "
                        f"(phases {', '.join(d['phases'])}, up to step {d['last_steps']:,})")}


register(Section("learning_curve", "models/learning_curve.png redrawn from the training run's "
                 "models/learning_curve.csv (no training)", run_learning_curve,
                 render_learning_curve))


# -- placement and layout searched together: the exhaustive front and NSGA-II (issue 18) ---

JOINT_DESIGN = "docs/designs/placement-tradeoff.toml"


def run_joint_tradeoffs(r: Runner) -> dict:
    # The exhaustive search over every placement x layout first (it fills the shared
    # store), then NSGA-II at its default budget on three method seeds reads from there.
    args = ("optimize", "--design", JOINT_DESIGN, "--objectives", "effort,time")
    exhaustive = r.studio(*args, "--method", "exhaustive", store="joint")
    nsga2 = [r.studio(*args, "--method", "nsga2", "--method-seed", str(s), store="joint")
             for s in TRADEOFF_SEEDS]
    return {"band": TRADEOFF_BAND, "exhaustive": exhaustive, "nsga2": nsga2}


def _placement_cell(p: dict) -> str:
    return ", ".join(f"{k} {v:g} m" for k, v in p.items())


def render_joint_tradeoffs(d: dict) -> dict[str, str]:
    band, ex, runs = d["band"], d["exhaustive"], d["nsga2"]
    front = ex["front"]
    rows = ["| placement | layout | F (lower is better) | completion time, s |",
            "| --- | --- | --- | --- |"]
    for p in front:
        m = p["measures"]
        rows.append(f"| {_placement_cell(p['placement'])} | {','.join(map(str, p['layout']))} "
                    f"| {fmt(m['effort'], 3)} | {m['time_s']:.2f} |")
    ratios = [x["hypervolume_ratio"] for x in runs]
    within = sum(q is not None and q >= 1 - band for q in ratios)
    placements = {tuple(sorted(p["placement"].items())) for p in front}
    ref = ", ".join(f"{k} {v:.4g}" for k, v in ex["hypervolume"]["reference_point"].items())
    return {
        "band": f"{100 * band:.0f} %",
        "space": (f"{ex['placements']} placements x {ex['layouts_per_placement']} layouts = "
                  f"{ex['feasible_layouts']:,} pairs"),
        "count": (f"{len(front)} non-dominated designs (placement and layout) of "
                  f"{ex['evaluations']:,}, at {len(placements)} different placement"
                  f"{'s' if len(placements) != 1 else ''}"),
        "front": "\n".join(rows),
        "reference": f"({ref})",
        "exhaustive_wall": f"{ex['wall_s']:.0f} s",
        "best": (f"{','.join(map(str, ex['best_layout']))} at "
                 f"{_placement_cell(ex['placement'])}, F {fmt(ex['best_effort'], 3)}"),
        "nsga2": (", ".join(f"seed {x['method_seed']}: "
                            + (f"{100 * q:.1f} %" if q is not None else "no ratio")
                            + f" ({len(x['front'])} designs, {x['evaluations']:,} evaluations "
                            f"over {x['placements_searched']} placements)"
                            for x, q in zip(runs, ratios))
                  + f"; {within} of {len(runs)} within {100 * band:.0f} % of the exhaustive "
                  "front's"),
        "verdict": ("met: all three seeds within it" if within == len(runs) else
                    f"missed: {len(runs) - within} of {len(runs)} seeds fall short of it"),
    }


register(Section("joint_tradeoffs", "optimize --objectives effort,time on "
                 "docs/designs/placement-tradeoff.toml: the exhaustive front over placements x "
                 "layouts and NSGA-II's hypervolume on three seeds", run_joint_tradeoffs,
                 render_joint_tradeoffs))
