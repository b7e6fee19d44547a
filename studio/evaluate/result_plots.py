"""Figures of evaluation results, shared by the report, the studio and the command line.

- ``box_plot``: the one box plot of a comparison, F per trial per layout, from
  ``Comparison.to_json()`` (the payload the studio's compare jobs keep); with several
  people, each layout's person x seed ``sample`` (what the tests pair). Drawn by
  ``comparison_box_figure`` (plotly: the report's box plots and the studio's Compare
  tab) and ``comparison_box_matplotlib`` (``compare --png``): same boxes, same words.
- ``costmap_figure``: the cost map (one press from rest per cell) on the canvas grid,
  row 0 at the top, the user's left on the left, the mean F and success in each cell.

``costmap --png``'s matplotlib PNG draws the cost map's data; ``costmap_figure`` is its
interactive version. Figures carry no template (plotly's
default template adds about 10 kB of JSON per figure to a saved page).
"""

from __future__ import annotations

from typing import NamedTuple, Sequence

from studio.design.geometry import CANVAS, Canvas
from studio.evaluate.compare import _p_eq
from studio.evaluate.evaluation import CellCost
from studio.glossary import better, measure_note

FONT = dict(family="system-ui, -apple-system, Segoe UI, sans-serif", size=12)


def _bare(fig, **layout):
    """No plotly template, a plain white background and the given layout keys."""
    fig.update_layout(template="none", font=FONT, paper_bgcolor="white", plot_bgcolor="white",
                      **layout)
    return fig


class BoxPlot(NamedTuple):
    """The comparison's box plot, whichever library draws it: its boxes and its words."""

    names: list[str]                  # one per layout, in layout order
    samples: list[list[float]]        # the values each box shows (what the tests pair)
    title: str
    subtitle: str                     # the Friedman test, or why there is none
    x_label: str                      # what the names are
    y_label: str                      # what F is, its unit and which way is better
    verdict: str                      # the best layout against the next, in words ("": none)


def box_plot(payload: dict, names: Sequence[str] | None = None) -> BoxPlot:
    """The box plot of ``Comparison.to_json()`` (the payload the studio's compare jobs
    keep): F per trial per layout, or with several people each layout's person x seed
    ``sample``. names: labels in layout order (default: the cells)."""
    layouts = payload.get("layouts", [])
    x_label = "layout" if names else "layout (cells in button order)"
    names = list(names) if names else [",".join(map(str, x["layout"])) for x in layouts]
    blocks = all("sample" in x for x in layouts) and bool(layouts)   # several people
    samples = [list(x["sample"] if blocks else x["effort"]["per_trial"]) for x in layouts]
    f = payload.get("friedman") or {}
    subtitle = (f"Friedman chi2({f.get('df')}) = {f['chi2']:.2f}, p {_p_eq(f.get('p'))}"
                if f.get("chi2") is not None else (f.get("note") or ""))
    title = (f"F per person x seed block ({len(samples[0])} paired blocks, "
             f"{payload.get('user')} user)" if blocks else
             f"F per trial ({payload.get('trials')} paired trials, {payload.get('user')} user)")
    verdicts = payload.get("verdicts") or []
    return BoxPlot(names, samples, title, subtitle, x_label,
                   f"F ({measure_note(payload.get('effort_model', '3cc-r'))})",
                   verdicts[0]["sentence"] if verdicts else "")


def comparison_box_figure(payload: dict, names: Sequence[str] | None = None,
                          height: int = 320, top: int = 60):
    """``box_plot`` in plotly (the report's and the Compare tab's): every trial drawn as a
    point beside its box (median: solid line, mean: dashed, as its legend says); the
    verdict is left to the page's text beside it.

    top: the margin above the plot, pixels (the studio leaves room for its toolbar).
    """
    import plotly.graph_objects as go

    bp = box_plot(payload, names)
    fig = go.Figure([go.Box(y=values, name=n, boxpoints="all", jitter=0.3, showlegend=False,
                            pointpos=-1.6, boxmean=True, marker=dict(size=5),
                            hovertemplate="%{y:.3f}<extra>" + n + "</extra>")
                     for n, values in zip(bp.names, bp.samples)])
    for label, dash in (("median", "solid"), ("mean", "dash")):
        fig.add_trace(go.Scatter(x=[None], y=[None], mode="lines", name=label,
                                 line=dict(color="#444", dash=dash)))
    return _bare(fig, height=height,
                 title=dict(text=bp.title + (f"<br><sub>{bp.subtitle}</sub>" if bp.subtitle
                                             else ""), font=dict(size=13)),
                 legend=dict(orientation="h", x=1.0, xanchor="right", y=1.0, yanchor="bottom",
                             font=dict(size=10)),
                 margin=dict(l=55, r=15, t=top, b=45),
                 xaxis=dict(title=dict(text=bp.x_label), type="category"),
                 yaxis=dict(title=dict(text=bp.y_label, font=dict(size=10)),
                            gridcolor="#e5e5e5", zeroline=False))


def comparison_box_matplotlib(payload: dict, names: Sequence[str] | None = None):
    """``box_plot`` as a matplotlib Figure (``compare --png``): the same boxes and words as
    the plotly figure, the mean as a marker, the trials as points, and the verdict at the
    bottom (a PNG has no page around it). Close it with ``plt.close(fig)``."""
    import textwrap

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    bp = box_plot(payload, names)
    fig, ax = plt.subplots(figsize=(1.6 + 1.4 * len(bp.samples), 4.2), dpi=120)
    ax.boxplot(bp.samples, showmeans=True)
    ax.set_xticks(range(1, len(bp.names) + 1), bp.names)
    rng = np.random.default_rng(0)       # the points' jitter only
    for i, d in enumerate(bp.samples, start=1):
        ax.scatter(i + rng.uniform(-0.12, 0.12, len(d)), d, s=10, alpha=0.5, color="tab:blue")
    ax.set_title(bp.title + (f"\n{bp.subtitle}" if bp.subtitle else ""), fontsize=9)
    ax.set_xlabel(bp.x_label)
    ax.set_ylabel("\n".join(textwrap.wrap(bp.y_label, 46)), fontsize=8)
    if bp.verdict:
        fig.text(0.5, 0.01, "\n".join(textwrap.wrap(bp.verdict, int(fig.get_figwidth() * 12))),
                 ha="center", va="bottom", fontsize=8)
        fig.tight_layout(rect=(0, 0.08, 1, 1))
    else:
        fig.tight_layout()
    return fig


def comparison_box_png(payload: dict, path, names: Sequence[str] | None = None) -> None:
    """``comparison_box_matplotlib`` written to ``path``."""
    import matplotlib.pyplot as plt

    fig = comparison_box_matplotlib(payload, names)
    try:
        fig.savefig(path)
    finally:
        plt.close(fig)


def costmap_figure(cells: Sequence[CellCost], canvas: Canvas = CANVAS, height: int = 300,
                   title: str = "Effort of one press from rest, per cell"):
    """Heatmap of the mean F of one press from rest in each cell (blank and "unreachable":
    no trial pressed)."""
    import plotly.graph_objects as go

    rows, cols = canvas.rows, canvas.cols
    z: list[list[float | None]] = [[None] * cols for _ in range(rows)]
    text = [[""] * cols for _ in range(rows)]
    for c in cells:
        r, k = divmod(c.cell, cols)
        z[r][k] = c.effort_mean
        label = f"{c.effort_mean:.2f}" if c.effort_mean is not None else "unreachable"
        if c.success_rate < 1:
            label += f"<br>{c.success_rate:.0%} ok"
        text[r][k] = f"<b>{c.cell}</b><br>{label}"
    fig = go.Figure(go.Heatmap(
        z=z, text=text, texttemplate="%{text}", colorscale="Magma", reversescale=True,
        x=[f"col {k}" for k in range(cols)], y=[f"row {r}" for r in range(rows)],
        colorbar=dict(title=dict(text="F<br>" + better()), thickness=12), xgap=2, ygap=2,
        hovertemplate="%{y}, %{x}: F = %{z:.3f}<extra></extra>"))
    return _bare(fig, height=height, margin=dict(l=55, r=15, t=55, b=35),
                 title=dict(text=f"{title} (user's view)<br><sub>F: {measure_note()}</sub>",
                            font=dict(size=13)),
                 yaxis=dict(autorange="reversed", scaleanchor="x",
                            scaleratio=canvas.cell_height / canvas.cell_width))
