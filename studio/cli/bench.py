"""`python -m studio bench`: speed as ratios against raw MuJoCo stepping in the same run.

Every figure is the median of ``repeats`` runs with its min-max spread, so a
reader can see how noisy the machine was. Sections from the other parts of the
studio (RL training, optimizers, the browser studio) are added when they exist.
``--only physics,planner`` runs only those sections (``SECTIONS``); each section
writes a progress line on stderr, and the command keeps stdout for its result (a
library's banner, e.g. viser's, goes to stderr).
"""

from __future__ import annotations

import importlib
import os
import platform
import statistics
import time
from typing import Callable

import mujoco
import numpy as np

from studio.cli.args import BENCH_SECTIONS, OPT_IN_SECTIONS
from studio.design.geometry import Layout
from studio.design.task import get_task
from studio.errors import StudioError
from studio.evaluate.evaluation import costmap, get_user
from studio.sim.scene import Scene, get_scene, scene_for
from studio.sim.simulate import frame_skip, run_rollout


def _stats(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values),
            "repeats": len(values)}


def physics_steps_per_s(steps: int = 5000, repeats: int = 5, scene: Scene | None = None) -> dict:
    """Raw ``mj_step`` of the scene (default: the default body's) at rest with constant
    mid-level excitation."""
    scene = scene or get_scene()
    data = scene.make_data()
    rates = []
    for _ in range(repeats):
        scene.set_posture(data, scene.rest_z)
        data.ctrl[:] = 0.1
        t0 = time.perf_counter()
        mujoco.mj_step(scene.model, data, nstep=steps)
        rates.append(steps / (time.perf_counter() - t0))
    return _stats(rates)


def _step_worker(steps: int) -> float:
    return physics_steps_per_s(steps=steps, repeats=1)["median"]


def physics_all_cores(steps: int = 20000) -> dict:
    """The physics ceiling of the machine: one stepping process per core, rates summed."""
    from studio.lifetime import spawn_pool

    n = os.cpu_count() or 1
    with spawn_pool(n) as pool:
        rates = pool.map(_step_worker, [steps] * n)
    return {"processes": n, "steps_per_s": float(sum(rates)), "per_process": rates}


def planner_trial(repeats: int = 5, scene: Scene | None = None) -> tuple[dict, int]:
    """Wall time of one three-button planner trial on 8,9,10 (default: the default body's
    scene), and its physics steps."""
    scene = scene or get_scene()
    user = get_user("planner", scene)
    task = get_task("three")
    layout = Layout((8, 9, 10))
    run_rollout(scene, user, layout, task, 0)  # warm the IK cache and the rest solution
    times, steps = [], 0
    for k in range(repeats):
        t0 = time.perf_counter()
        r = run_rollout(scene, user, layout, task, k)
        times.append(time.perf_counter() - t0)
        steps = sum(s.steps for s in r.segments) * 25
    return _stats(times), steps


def _raw_stepping_s(scene: Scene, steps: int) -> tuple[float, float]:
    """(thread CPU seconds, wall seconds) of ``steps`` raw ``mj_step`` of ``scene`` at rest
    with constant mid-level excitation."""
    data = scene.make_data()
    scene.set_posture(data, scene.rest_z)
    data.ctrl[:] = 0.1
    t0, w0 = time.thread_time(), time.perf_counter()
    mujoco.mj_step(scene.model, data, nstep=steps)
    return time.thread_time() - t0, time.perf_counter() - w0


def planner_ratio_per_body(repeats: int = 5) -> list[dict]:
    """The planner's overhead ratio on the default body and each body of ``EXAMPLE_PEOPLE``:
    one three-button trial (8,9,10) over raw stepping of as many physics steps (timed over
    5,000 steps, as the physics section does), both on that body's scene. ``planner_overhead_ratio`` divides this thread's CPU seconds
    (``time.thread_time``), which other processes on a loaded machine do not inflate;
    ``planner_overhead_ratio_wall`` divides wall seconds. The bodies take turns within each
    repeat (raw stepping, then a trial), and each ratio is the median over the repeats."""
    from studio.design.people import EXAMPLE_PEOPLE

    task, layout = get_task("three"), Layout((8, 9, 10))
    people = (None, *EXAMPLE_PEOPLE)
    scenes = [scene_for(task, p) for p in people]
    users = [get_user("planner", s) for s in scenes]
    steps = []
    for scene, user in zip(scenes, users):       # warm the IK caches and rest solutions
        r = run_rollout(scene, user, layout, task, 0)
        steps.append(sum(s.steps for s in r.segments) * frame_skip(scene))
    cpu, wall, raw_cpu = ([[] for _ in people] for _ in range(3))
    raw_steps = 5000                             # as the physics section steps
    for _ in range(repeats):
        for i, (scene, user) in enumerate(zip(scenes, users)):
            raw_c, raw_w = (x * steps[i] / raw_steps for x in _raw_stepping_s(scene, raw_steps))
            t0, w0 = time.thread_time(), time.perf_counter()
            run_rollout(scene, user, layout, task, 0)
            cpu[i].append((time.thread_time() - t0) / raw_c)
            wall[i].append((time.perf_counter() - w0) / raw_w)
            raw_cpu[i].append(raw_c)
    out = []
    for i, (person, scene) in enumerate(zip(people, scenes)):
        out.append({"person": "default" if person is None else person.name,
                    "arm": scene.body.arm, "scale": scene.body.scale,
                    "physics_steps_per_s": steps[i] / statistics.median(raw_cpu[i]),
                    "planner_trial_physics_steps": steps[i],
                    "planner_overhead_ratio": statistics.median(cpu[i]),
                    "planner_overhead_ratio_spread": _stats(cpu[i]),
                    "planner_overhead_ratio_wall": statistics.median(wall[i])})
    return out


def _optional(module: str, func: str) -> Callable | None:
    try:
        return getattr(importlib.import_module(module), func)
    except (ImportError, AttributeError):
        return None


SECTIONS = BENCH_SECTIONS      # in the order they run (listed in `bench --help`)

# Sections measured by the other parts of the studio, when they are present.
HOOKS = {
    "rl-training": ("rl_training_steps_per_s", "studio.users.train_motion",
                    "rl_training_throughput", "PPO training (control steps/s)"),
    "exhaustive": ("exhaustive_layouts_per_s", "studio.optimize.optimize_bench",
                   "exhaustive_layouts_per_s", "exhaustive search (layouts/s)"),
    "bo": ("bo_s_per_iteration", "studio.optimize.optimize_bench", "bo_seconds_per_iteration",
           "Ax BO (s per iteration)"),
    "ui-agent": ("ui_agent_s_to_2pct", "studio.optimize.optimize_bench", "ui_agent_time_to_gap",
                 "UI agent time to 2% of optimum (s)"),
    "drag": ("drag_to_effort_s", "studio.app.studio_bench", "drag_to_effort_latency",
             "studio drag-to-effort latency (s)"),
    "replay": ("replay_frame_s", "studio.app.studio_bench", "replay_frame_time",
               "studio replay frame (s)"),
}
# More hooks of a section, run after its own (same arguments as HOOKS).
MORE_HOOKS = {
    "drag": [("drag_to_effort_4x8_s", "studio.app.studio_bench", "drag_to_effort_latency_4x8",
              "studio drag-to-effort latency, 4 x 8 design (s)"),
             ("drag_to_effort_4x8_paused_s", "studio.app.studio_bench",
              "drag_to_effort_latency_4x8_paused",
              "studio drag-to-effort latency, 4 x 8 design, pausing after each result (s)")],
}


def _hook(key: str, module: str, func: str, label: str, out: dict, lines: list[str]) -> None:
    fn = _optional(module, func)
    if fn is None:
        return
    try:
        value = fn()
    except Exception as exc:  # a section that cannot run says why, the others still report
        out[key] = {"error": str(exc).splitlines()[0] if str(exc) else type(exc).__name__}
        lines.append(f"{label}: not measured ({out[key]['error']})")
        return
    out[key] = value
    if isinstance(value, dict):
        main = next((k for k in ("median", "layouts_per_s", "seconds_per_iteration", "seconds")
                     if k in value), None)
        shown = value[main] if main else value
    else:
        shown = value
    lines.append(f"{label}: {shown:.4g}" if isinstance(shown, (int, float)) else f"{label}: {shown}")


def cmd_bench(args) -> tuple[dict, str, int]:
    """``python -m studio bench``: (payload, text, exit status) of ``run_bench``."""
    return run_bench(repeats=args.repeats, only=args.only, design=args.design,
                     minutes=args.minutes)


def run_bench(repeats: int = 5, only: tuple[str, ...] | None = None,
              design: str | None = None, minutes: float = 30.0) -> tuple[dict, str]:
    """Every section (or the ``only`` ones, in ``SECTIONS`` order), one progress line per
    section on stderr. Returns (the JSON payload, its text, the exit status: 1 when a
    section could not be measured, listed in ``failed_sections`` and on stderr, else 0). ``planner_overhead_ratio``
    needs both the physics and the planner sections. design: a design file the
    ``design-4x8`` section times instead of the 4 x 8 examples of docs/designs.
    minutes: how long the ``soak`` section (run only when in ``only``) moves buttons."""
    from studio.progress import note

    chosen = [s for s in SECTIONS if (s in only if only is not None
                                      else s not in OPT_IN_SECTIONS)]
    unknown = sorted(set(only or ()) - set(SECTIONS))
    if unknown:
        raise StudioError(f"unknown bench section {unknown[0]!r}; expected one of "
                          + ", ".join(SECTIONS))
    out: dict = {
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "mujoco": mujoco.__version__, "processor": platform.processor() or platform.machine()},
        "sections": chosen,
    }
    if design is not None:
        from studio.design.design import load_design
        load_design(str(design))            # a bad file fails here, before any section
        out["design_file"] = str(design)
    lines: list[str] = []
    failed: list[str] = []
    t_all = time.perf_counter()
    for i, name in enumerate(chosen, 1):
        note(f"bench [{i}/{len(chosen)}] {name} ...")
        t0 = time.perf_counter()
        before = set(out)
        if name == "soak":
            _soak(minutes, out, lines)
        else:
            _SECTION_FUNCS[name](repeats, out, lines)
        errors = [f"{k}: {out[k]['error']}" for k in out if k not in before
                  and isinstance(out[k], dict) and "error" in out[k]]
        if errors:
            failed.append(name)
            note(f"bench: section {name} failed ({'; '.join(errors)})")
        note(f"bench [{i}/{len(chosen)}] {name}: {time.perf_counter() - t0:.1f} s "
             f"(total {time.perf_counter() - t_all:.0f} s)")
    out["failed_sections"] = failed
    if "physics_steps_per_s" in out and "planner_trial_s" in out:
        raw_s = out["planner_trial_physics_steps"] / out["physics_steps_per_s"]
        out["planner_overhead_ratio"] = out["planner_trial_s"] / raw_s
        lines.append(f"planner trial = {out['planner_overhead_ratio']:.2f}x raw stepping of its "
                     f"{out['planner_trial_physics_steps']:,} physics steps")
    if failed:
        lines.append(f"FAILED: {len(failed)} of {len(chosen)} section(s) could not be measured "
                     f"({', '.join(failed)}); exit status 1")
    return out, "\n".join(lines), 1 if failed else 0


def _physics(repeats: int, out: dict, lines: list[str]) -> None:
    physics = physics_steps_per_s(repeats=repeats)
    out["physics_steps_per_s"] = physics["median"]
    out["physics_steps_per_s_spread"] = physics
    lines.append(f"physics: {physics['median']:,.0f} mj_step/s (min {physics['min']:,.0f}, max "
                 f"{physics['max']:,.0f}, {physics['repeats']} repeats of 5,000 steps)")


def _planner(repeats: int, out: dict, lines: list[str]) -> None:
    trial, trial_steps = planner_trial(repeats)
    out["planner_trial_s"] = trial["median"]
    out["planner_trial_s_spread"] = trial
    out["planner_trial_physics_steps"] = trial_steps
    lines.append(f"planner trial (8,9,10): {trial['median'] * 1e3:.1f} ms (min "
                 f"{trial['min'] * 1e3:.1f}, max {trial['max'] * 1e3:.1f}) for {trial_steps:,} "
                 "physics steps")


def _bodies(repeats: int, out: dict, lines: list[str]) -> None:
    rows = planner_ratio_per_body(repeats)
    out["planner_overhead_ratio_per_body"] = rows
    out["planner_overhead_ratio_worst_body"] = max(r["planner_overhead_ratio"] for r in rows)
    for r in rows:
        spread = r["planner_overhead_ratio_spread"]
        lines.append(f"planner trial, {r['person']} ({r['arm']} arm, scale {r['scale']:.3f}): "
                     f"{r['planner_overhead_ratio']:.2f}x raw stepping in CPU time (min "
                     f"{spread['min']:.2f}, max {spread['max']:.2f}; wall "
                     f"{r['planner_overhead_ratio_wall']:.2f}x) of its "
                     f"{r['planner_trial_physics_steps']:,} physics steps "
                     f"({r['physics_steps_per_s']:,.0f} mj_step/s)")


def _all_cores(repeats: int, out: dict, lines: list[str]) -> None:
    ceiling = physics_all_cores()
    out["physics_steps_per_s_all_cores"] = ceiling
    lines.append(f"physics ceiling, {ceiling['processes']} processes: "
                 f"{ceiling['steps_per_s']:,.0f} mj_step/s in all "
                 f"(= {ceiling['steps_per_s'] / 25:,.0f} control steps/s of 50 ms)")


def _costmap(repeats: int, out: dict, lines: list[str]) -> None:
    t0 = time.perf_counter()
    cells = costmap("planner", trials=1)
    out["costmap_18_cells_s"] = time.perf_counter() - t0
    out["costmap_success"] = float(np.mean([c.success_rate for c in cells]))
    lines.append(f"cost map, 18 cells x 1 trial: {out['costmap_18_cells_s']:.2f} s")


def _tree(repeats: int, out: dict, lines: list[str]) -> None:
    tree = _optional("studio.evaluate.prefix_tree", "evaluate_tree")
    if tree is None:
        return
    from studio.evaluate.prefix_tree import all_three_button_layouts
    sub = [lay for lay in all_three_button_layouts() if lay[0] == 8][:120]
    t0 = time.perf_counter()
    tree(sub)
    rate = len(sub) / (time.perf_counter() - t0)
    out["tree_layouts_per_s_one_core"] = rate
    lines.append(f"prefix tree: {rate:.1f} three-button layouts/s on one core "
                 f"({len(sub)} layouts sharing a first button)")


def _rl_trial(repeats: int, out: dict, lines: list[str]) -> None:
    if _optional("studio.users.rl_user", "load_rl_user") is None:
        return
    try:
        scene = get_scene()
        user = get_user("rl", scene)
        times = []
        for k in range(max(2, repeats // 2)):
            t0 = time.perf_counter()
            run_rollout(scene, user, Layout((8, 9, 10)), get_task("three"), k)
            times.append(time.perf_counter() - t0)
        out["rl_trial_s"] = _stats(times)
        lines.append(f"RL user trial (8,9,10): {statistics.median(times) * 1e3:.1f} ms")
    except Exception as exc:
        out["rl_trial_s"] = {"error": str(exc).splitlines()[0]}
        lines.append(f"RL user trial: not measured ({out['rl_trial_s']['error']})")


def _cluster(repeats: int, out: dict, lines: list[str]) -> None:
    from studio.optimize.optimize_bench import exhaustive_cluster
    r = exhaustive_cluster()
    out["cluster"] = r
    if "skipped" in r:
        lines.append(f"cluster: skipped ({r['skipped']})")
        return
    same = ("the same best layout " + ",".join(map(str, r["best_layout"]))
            + f" and F {r['best_effort']:.4f}" if r["same"] else
            "DIFFERENT best layouts: " + ",".join(map(str, r["best_layout"])) + " locally, "
            + ",".join(map(str, r["ray_best_layout"])) + " on Ray")
    lines.append(f"cluster: exhaustive search of {r['layouts']:,} layouts on {r['workers']} "
                 f"workers: local processes {r['local_wall_s']:.1f} s, Ray (local cluster) "
                 f"{r['ray_wall_s']:.1f} s, ratio {r['ratio']:.2f}; {same}")


def population_ratio(repeats: int = 5) -> dict:
    """Wall time of one trial of 8,9,10 for the three people of docs/designs/three-people.toml
    (``evaluate_population``, no store) over one trial for the default body (``evaluate``),
    both on warm scenes; the median ratio over ``repeats`` alternating rounds."""
    from studio.design.design import builtin_design
    from studio.evaluate.evaluation import evaluate
    from studio.evaluate.population import evaluate_population

    one, three = builtin_design("method-three"), _design_file(THREE_PEOPLE)
    evaluate_population("8,9,10", three, trials=1)            # builds and warms the scenes
    evaluate("8,9,10", one, trials=1)
    pop_s, one_s = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        evaluate_population("8,9,10", three, trials=1)
        pop_s.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        evaluate("8,9,10", one, trials=1)
        one_s.append(time.perf_counter() - t0)
    return {"population_s": _stats(pop_s), "one_person_s": _stats(one_s),
            "people": len(three.people),
            "ratio": statistics.median(p / o for p, o in zip(pop_s, one_s))}


def _population(repeats: int, out: dict, lines: list[str]) -> None:
    r = population_ratio(repeats)
    out["population_3_people"] = r
    lines.append(f"population of {r['people']} people, one trial of 8,9,10: "
                 f"{r['population_s']['median'] * 1e3:.0f} ms against "
                 f"{r['one_person_s']['median'] * 1e3:.0f} ms for one person = "
                 f"{r['ratio']:.2f}x (median of {r['population_s']['repeats']} rounds)")


def _population_tree(repeats: int, out: dict, lines: list[str]) -> None:
    from studio.optimize.optimize_bench import exhaustive_population_ratio
    r = exhaustive_population_ratio(repeats=min(repeats, 3))
    out["exhaustive_population"] = r
    before = (f"; as full rollouts (the path before the tree, first {r['batch_layouts']} "
              f"layouts) {r['batch_layouts_per_s']:.1f} layouts/s"
              if r["batch_layouts_per_s"] else "")
    lines.append(f"exhaustive search, first {r['layouts']} layouts on {r['workers']} workers: "
                 f"{r['people']} people ({r['bodies']} bodies) {r['three_people_s']:.1f} s "
                 f"against one body {r['one_body_s']:.1f} s = {r['ratio']:.2f}x = "
                 f"{r['ratio_per_person']:.2f}x per body (CPU time {r['cpu_ratio']:.2f}x = "
                 f"{r['cpu_ratio_per_person']:.2f}x per body; "
                 f"{r['three_people_layouts_per_s']:.1f} against "
                 f"{r['one_body_layouts_per_s']:.1f} layouts/s; median of "
                 f"{r['repeats']} rounds after a first, cold one{before}; load average "
                 f"{r['load_average']['before']:.1f} before, {r['load_average']['after']:.1f} "
                 "after)")


#: The 4 x 8 examples of docs/designs (the bench times their cost map and exhaustive search).
PANEL = "settings-panel.toml"
PANEL_EDGES = "settings-panel-edges.toml"
THREE_PEOPLE = "three-people.toml"


def _design_file(name: str):
    from pathlib import Path

    from studio.design.design import load_design
    return load_design(str(Path(__file__).resolve().parents[2] / "docs" / "designs" / name))


def _tree_rate(layouts: list[tuple[int, ...]], task, n: int = 120) -> tuple[float, int]:
    """Layouts/s of the prefix tree on one core over (at most ``n`` of) the layouts whose
    first press (trial seed 0) is the first layout's: one worker's share of an exhaustive
    search."""
    from studio.evaluate.prefix_tree import evaluate_tree
    from studio.sim.simulate import path_of

    plan = get_task(task).plan(0)
    first = path_of(layouts[0], plan)[0]
    group = [lay for lay in layouts if path_of(lay, plan)[0] == first][:n]
    evaluate_tree(group[:2], task, "planner", 0)       # warm the scene and the IK
    t0 = time.perf_counter()
    evaluate_tree(group, task, "planner", 0)
    return len(group) / (time.perf_counter() - t0), len(group)


def _design_4x8(repeats: int, out: dict, lines: list[str]) -> None:
    from studio.design.space import LayoutSpace
    from studio.evaluate.prefix_tree import all_three_button_layouts

    if "design_file" in out:
        from studio.design.design import load_design
        panel = edges = load_design(out["design_file"])
    else:
        panel, edges = _design_file(PANEL), _design_file(PANEL_EDGES)
    t0 = time.perf_counter()
    cells = costmap("planner", trials=1, design=panel)
    out["costmap_4x8_s"] = time.perf_counter() - t0
    out["costmap_4x8_cells"] = len(cells)
    rate, n = _tree_rate(list(LayoutSpace(edges).enumerate()), get_task(edges))
    three, n3 = _tree_rate(all_three_button_layouts(), get_task("three"))
    presses, presses3 = get_task(edges).presses_per_trial, get_task("three").presses_per_trial
    out["exhaustive_4x8_layouts_per_s_one_core"] = rate
    out["exhaustive_4x8_presses_per_s_one_core"] = rate * presses
    out["exhaustive_default_presses_per_s_one_core"] = three * presses3
    out["exhaustive_4x8_vs_default_per_press"] = rate * presses / (three * presses3)
    feasible = LayoutSpace(panel).count()
    out["exhaustive_4x8_feasible_layouts"] = {panel.name: feasible,
                                              edges.name: LayoutSpace(edges).count()}
    lines.append(f"design {panel.name!r}: cost map of {len(cells)} cells x 1 trial in "
                 f"{out['costmap_4x8_s']:.2f} s; exhaustive search through the prefix tree "
                 f"{rate:.1f} layouts/s on one core ({n} layouts of {edges.name!r} sharing a "
                 f"first press, {presses} presses each) = {rate * presses:.0f} presses/s against "
                 f"{three * presses3:.0f} on the default design ({n3} layouts, {presses3} presses "
                 f"each): {out['exhaustive_4x8_vs_default_per_press']:.2f}x per press; all "
                 f"{feasible:,} feasible layouts of {panel.name!r} would take "
                 f"{feasible / rate / 60:.0f} min on one core")


def _timed(fn: Callable[[], object]) -> float:
    """Seconds one call of ``fn`` takes."""
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def long_task_cost(repeats: int = 3, layout: tuple[int, ...] = (8, 9, 10)) -> dict:
    """Ten minutes of the method's three-button task (``docs/designs/ten-minutes.toml``'s
    task for the model as built: the arm lowered 1 s between sequences, a 30 s break every
    3 min, fatigue acting), in the fast scheme and fully coupled, against one single-cycle
    trial of the same layout under fatigue acting, all in this run (medians)."""
    from dataclasses import replace

    task = replace(get_task("three"), minutes=10.0, rest_s=1.0, break_every_s=180.0,
                   break_s=30.0, fatigue="acting")
    single = replace(task, minutes=0.0)
    scene = scene_for(task)
    user = get_user("planner", scene)
    lay = Layout(layout, task.canvas)

    def trial(t, seed):
        return lambda: run_rollout(scene, user, lay, t, seed)

    _timed(trial(single, 0))
    one = _stats([_timed(trial(single, k)) for k in range(max(3, repeats))])
    fast = _stats([_timed(trial(task, k)) for k in range(repeats)])
    coupled = _stats([_timed(trial(replace(task, scheme="coupled"), 0))])
    return {"single_s": one, "fast_s": fast, "coupled_s": coupled,
            "ratio": fast["median"] / one["median"],
            "coupled_ratio": coupled["median"] / one["median"], "layout": list(layout)}


def _long_task(repeats: int, out: dict, lines: list[str]) -> None:
    r = long_task_cost(min(repeats, 3))
    out["long_task_cost_ratio"] = r["ratio"]
    out["long_task"] = r
    lines.append(f"long task (10 min of the method's task, {','.join(map(str, r['layout']))}, "
                 f"fatigue acting): fast {r['fast_s']['median']:.2f} s = {r['ratio']:.1f} "
                 f"single-cycle trials ({r['single_s']['median'] * 1e3:.0f} ms each); fully "
                 f"coupled {r['coupled_s']['median']:.1f} s = {r['coupled_ratio']:.0f} trials")


def placement_cost(repeats: int = 3, layout: str = "8,9,10") -> dict:
    """The placement map of one layout over the 15 placements of
    ``docs/designs/panel-placement.toml`` (the model as built, one trial per placement, in
    this process, its scenes built) against one evaluation of the same layout at its
    default placement, in the same run (medians); and the first map, which builds them."""
    from dataclasses import replace

    from studio.design.design import DEFAULT_PERSON
    from studio.evaluate.evaluation import evaluate
    from studio.evaluate.placement import placement_map

    design = replace(_design_file("panel-placement.toml"), people=(DEFAULT_PERSON,))

    evaluate(layout, design, trials=1)
    one = _stats([_timed(lambda: evaluate(layout, design, trials=1)) for _ in range(repeats)])
    cold = _timed(lambda: placement_map(layout, design, trials=1))   # builds 15 scenes
    pmap = _stats([_timed(lambda: placement_map(layout, design, trials=1))
                   for _ in range(max(1, repeats // 2))])
    n = len(design.placements())
    return {"placements": n, "evaluation_s": one, "map_s": pmap, "map_cold_s": cold,
            "ratio": pmap["median"] / one["median"], "layout": layout}


def _placement(repeats: int, out: dict, lines: list[str]) -> None:
    r = placement_cost(min(repeats, 3))
    out["placement_map_ratio"] = r["ratio"]
    out["placement"] = r
    lines.append(f"placement map ({r['layout']}, {r['placements']} placements, 1 trial each): "
                 f"{r['map_s']['median']:.2f} s = {r['ratio']:.1f} evaluations of one placement "
                 f"({r['evaluation_s']['median'] * 1e3:.0f} ms each); the first map, which "
                 f"builds a scene per placement, {r['map_cold_s']:.1f} s")


#: The multi-objective optimizer the ``front-step`` section times, and what it searches.
FRONT_STEP_OBJECTIVES = ("effort", "time")
FRONT_STEP_GENERATIONS = 3
#: Ax's multi-objective BO (``--method bo --objectives``) is not timed: its first BO step
#: (qLogNEHVI over one GP per measure) was measured at minutes on two shared cores
#: (studio/optimize/mobo.py), beyond a bench section's tens of seconds.
MOBO_NOT_TIMED = ("Ax's multi-objective BO (--method bo --objectives) not timed: its first "
                  "BO step was measured at minutes on two shared cores (optimize/mobo.py)")


def front_step_cost(repeats: int = 3, generations: int = FRONT_STEP_GENERATIONS,
                    layout: str = "8,9,10", seed: int = 0) -> dict:
    """One step of NSGA-II (``optimize --method nsga2 --objectives effort,time`` on the
    method's three-button design, one trial per layout): its ``suggest`` (pymoo's tell of
    the last generation and ask of the next) and its ``report`` of every layout of the
    generation, with the simulation excluded: a first run of ``generations`` generations
    fills a store of its own, and a second run with the same seeds (the same proposals)
    reads every trial from it; the steps of that second run are timed (``step_s``: one
    generation, median), beside one evaluation of ``layout`` in the same run (median), as
    ``ratio``. ``score_s``: the second run's reads of the store per generation, apart."""
    import tempfile
    from pathlib import Path

    from studio.design.design import builtin_design
    from studio.evaluate.evaluation import evaluate
    from studio.optimize.base import SearchSpace
    from studio.optimize.nsga import NSGA2
    from studio.optimize.objective import Objective
    from studio.store import Store

    design = builtin_design("method-three")

    def run(store) -> dict:
        objective = Objective(design, trials=1, seed=seed, store=store)
        opt = NSGA2(FRONT_STEP_OBJECTIVES)
        opt.measures = objective.measures
        space = SearchSpace(design=design, layouts=objective.space, task=objective.task.name,
                            user="planner", trials=1, seed=seed,
                            frequencies=objective.frequencies)
        opt.configure(space, generations * opt.pop_size, seed)
        steps, scores, layouts = [], [], 0
        try:
            for _ in range(generations):
                t0 = time.perf_counter()
                batch = opt.suggest(max_n=opt.pop_size)
                t_suggest = time.perf_counter() - t0
                if not batch:
                    break
                t0 = time.perf_counter()
                got = objective.score_many(batch)
                scores.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                for lay, sc in zip(batch, got):
                    opt.report(tuple(lay), sc)
                steps.append(t_suggest + time.perf_counter() - t0)
                layouts += len(batch)
        finally:
            opt.close()
        return {"steps": steps, "scores": scores, "layouts": layouts,
                "simulated": len(objective.simulated), "store_hits": objective.store_hits,
                "sim_s": objective.sim_seconds}

    evaluate(layout, design, trials=1)
    one = _stats([_timed(lambda: evaluate(layout, design, trials=1))
                  for _ in range(max(1, repeats))])
    with tempfile.TemporaryDirectory(prefix="bench-front-") as tmp:
        store = Store(Path(tmp) / "store.sqlite")
        t0 = time.perf_counter()
        cold = run(store)                    # simulates the generations' layouts
        cold_s = time.perf_counter() - t0
        warm = run(store)                    # the same proposals, read from the store
        store.close()
    if not warm["steps"]:
        raise StudioError("nsga2 proposed no layouts")
    step = _stats(warm["steps"])
    per_layout = warm["layouts"] / len(warm["steps"])
    return {"method": "nsga2", "objectives": list(FRONT_STEP_OBJECTIVES),
            "design": design.name, "pop_size": per_layout, "generations": len(warm["steps"]),
            "step_s": step, "score_s": _stats(warm["scores"]), "evaluation_s": one,
            "ratio": step["median"] / one["median"], "layout": layout,
            "warm_simulated_layouts": warm["simulated"], "warm_store_hits": warm["store_hits"],
            "cold_run_s": cold_s, "cold_simulated_layouts": cold["simulated"],
            "mobo": MOBO_NOT_TIMED}


def _front_step(repeats: int, out: dict, lines: list[str]) -> None:
    r = front_step_cost(min(repeats, 3))
    out["front_step_ratio"] = r["ratio"]
    out["front_step"] = r
    lines.append(f"multi-objective step (nsga2, {','.join(r['objectives'])}, "
                 f"{r['pop_size']:.0f} layouts a generation, trials from the store): "
                 f"{r['step_s']['median'] * 1e3:.1f} ms = {r['ratio']:.3f} evaluations of "
                 f"{r['layout']} ({r['evaluation_s']['median'] * 1e3:.0f} ms each); reading "
                 f"the generation's trials {r['score_s']['median'] * 1e3:.1f} ms; "
                 f"{r['mobo']}")


def _soak(minutes: float, out: dict, lines: list[str]) -> None:
    from studio.app.soak import soak
    from studio.progress import note

    r = soak(minutes, progress=note)
    out["soak"] = r
    lines.append(f"soak: {r['minutes']:g} min, {r['moves']} moves, {r['tabs']} browser tabs: "
                 f"resident memory {r['warm_rss_mib']:.0f} MiB after the first minute, "
                 f"{r['end_rss_mib']:.0f} MiB at the end ({r['growth_pct']:+.1f} %), "
                 f"{r['failed_evaluations']} failed evaluations, tabs "
                 + ("in step" if r["tabs_in_step"] else "NOT in step"))


_SECTION_FUNCS: dict[str, Callable] = {
    "physics": _physics, "planner": _planner, "bodies": _bodies, "population": _population,
    "population-tree": _population_tree,
    "all-cores": _all_cores, "costmap": _costmap, "tree": _tree, "design-4x8": _design_4x8,
    "rl-trial": _rl_trial, "cluster": _cluster, "long-task": _long_task,
    "placement": _placement, "front-step": _front_step,
    **{name: (lambda repeats, out, lines, name=name: [
        _hook(*spec, out, lines) for spec in [HOOKS[name], *MORE_HOOKS.get(name, [])]])
       for name in HOOKS},
}
