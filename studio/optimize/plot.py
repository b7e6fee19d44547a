"""History curves of optimization runs: effort gap to the optimum vs evaluations.

``python -m studio.cli.optimizer_plot RESULT.json ... [--png FILE] [--optimum F]`` draws the
saved ``python -m studio optimize --json`` outputs into one PNG (default
``static/optimizer_curves.png``). Exit status 2 and one line on bad input.
"""

from __future__ import annotations

import json

import numpy as np

from studio.errors import StudioError

COLOURS = {"exhaustive": "#444444", "rl": "#d62728", "bo": "#1f77b4", "random": "#2ca02c",
           "heuristic": "#9467bd", "static": "#8c564b"}


def _label(r: dict) -> str:
    return f"{r.get('label', r['method'])}: {r['wall_s']:.0f} s wall"


def history_png(results: list[dict], path: str, optimum: float | None = None,
                title: str | None = None) -> None:
    """One panel per run, side by side, sharing the y axis: gap = best / optimum - 1 (%).

    results: ``OptimizeResult.to_json()`` dicts (an optional ``label`` key names a panel). A ``static`` result is drawn as a
    dotted reference line in every panel instead of a panel of its own. optimum:
    default the exhaustive run's best effort if one is among the results, else the
    best of all results.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    static = [r for r in results if r["method"] == "static"]
    runs = [r for r in results if r["method"] != "static"]
    if optimum is None:
        ex = [r for r in runs if r["method"] == "exhaustive"]
        optimum = ex[0]["best_effort"] if ex else min(r["best_effort"] for r in results)
    fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 3.5), dpi=120,
                             sharey=True, squeeze=False)
    for ax, r in zip(axes[0], runs):
        h = np.asarray(r["history"], dtype=float)
        gap = 100.0 * (h / optimum - 1.0)
        x = np.arange(1, len(h) + 1)
        ax.step(x, gap, where="post", color=COLOURS.get(r["method"], "#333333"), lw=1.8,
                label=_label(r))
        ax.axhline(2.0, color="#999999", lw=0.8, ls="--", label="2 % of the optimum")
        for s in static:
            ax.axhline(100.0 * (s["best_effort"] / optimum - 1.0), color=COLOURS["static"],
                       lw=1.0, ls=":", label=f"static {','.join(map(str, s['best_layout']))}")
        ax.set_xscale("log")
        ax.set_yscale("symlog", linthresh=1.0)
        ax.set_ylim(bottom=0)
        ax.set_xlabel("evaluations (distinct layouts)")
        final = 100.0 * (r["best_effort"] / optimum - 1.0)
        ax.set_title(f"{r.get('label', r['method'])}: {final:.1f} % after {r['evaluations']:,}",
                     fontsize=9)
        ax.legend(loc="lower left", fontsize=7, frameon=False)
        ax.grid(True, which="both", alpha=0.2)
    axes[0][0].set_ylabel("best effort so far: gap to the optimum (%)")
    fig.suptitle(title or f"Effort gap vs evaluations (optimum F = {optimum:.3f})", fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def load_results(paths: list[str]) -> list[dict]:
    """Saved ``optimize --json`` outputs; StudioError naming a file that is not one."""
    out = []
    for path in paths:
        try:
            with open(path) as f:
                r = json.load(f)
        except OSError as exc:
            raise StudioError(f"cannot read {path!r} ({exc.strerror}); expected a saved "
                              "`python -m studio optimize --json` output") from None
        except ValueError:
            raise StudioError(f"{path!r} is not JSON; expected a saved "
                              "`python -m studio optimize --json` output") from None
        missing = [k for k in ("method", "best_effort", "history", "evaluations", "wall_s")
                   if not isinstance(r, dict) or k not in r]
        if missing:
            raise StudioError(f"{path!r} lacks {', '.join(missing)}; expected a saved "
                              "`python -m studio optimize --json` output")
        out.append(r)
    return out
