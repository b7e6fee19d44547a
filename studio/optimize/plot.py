"""History curves of optimization runs: effort gap to the optimum vs evaluations."""

from __future__ import annotations

import numpy as np

COLOURS = {"exhaustive": "#444444", "rl": "#d62728", "bo": "#1f77b4", "random": "#2ca02c",
           "heuristic": "#9467bd", "static": "#8c564b"}


def history_png(results: list[dict], path: str, optimum: float | None = None,
                title: str | None = None) -> None:
    """One panel per run, side by side, sharing the y axis: gap = best/optimum - 1 (%).

    results: ``OptimizeResult.to_json()`` dicts. optimum: default the exhaustive
    run's best effort if one is among the results, else the best of all results.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if optimum is None:
        ex = [r for r in results if r["method"] == "exhaustive"]
        optimum = ex[0]["best_effort"] if ex else min(r["best_effort"] for r in results)
    fig, axes = plt.subplots(1, len(results), figsize=(3.3 * len(results), 3.4), dpi=120,
                             sharey=True, squeeze=False)
    for ax, r in zip(axes[0], results):
        h = np.asarray(r["history"], dtype=float)
        gap = 100.0 * (h / optimum - 1.0)
        x = np.arange(1, len(h) + 1)
        colour = COLOURS.get(r["method"], "#333333")
        ax.step(x, np.maximum(gap, 1e-3), where="post", color=colour, lw=1.8,
                label=f"{r['method']}: {r['wall_s']:.0f} s wall")
        ax.axhline(2.0, color="#999999", lw=0.8, ls="--")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("evaluations (distinct layouts)")
        final = 100.0 * (r["best_effort"] / optimum - 1.0)
        ax.set_title(f"{r['method']}: gap {final:.1f} % after {r['evaluations']}", fontsize=9)
        ax.legend(loc="upper right", fontsize=8, frameon=False)
        ax.grid(True, which="both", alpha=0.2)
    axes[0][0].set_ylabel("gap to the optimum (%) [2 % dashed]")
    fig.suptitle(title or f"Best effort so far vs evaluations (optimum F = {optimum:.3f})",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
