"""Plotly figures of evaluation results, shared by the report and the studio.

- ``comparison_box_figure``: F per trial per layout, every trial drawn, from
  ``Comparison.to_json()`` (the payload the studio's compare jobs keep); with several
  people, each layout's person x seed ``sample`` (what the tests pair). The report's
  box plots and the studio's Compare tab.
- ``costmap_figure``: the cost map (one press from rest per cell) on the canvas grid,
  row 0 at the top, the user's left on the left, the mean F and success in each cell.

The matplotlib PNGs of the command line (``compare --png``, ``costmap --png``) draw
the same data; these are their interactive versions. Figures carry no template (plotly's
default template adds about 10 kB of JSON per figure to a saved page).
"""

from __future__ import annotations

from typing import Sequence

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


def comparison_box_figure(payload: dict, names: Sequence[str] | None = None,
                          height: int = 320, top: int = 60):
    """Box plot of F per trial per layout, every trial drawn as a point beside its box
    (median: solid line, mean: dashed, as its legend says).

    payload: ``Comparison.to_json()`` (its ``layouts``, ``trials``, ``user``,
    ``effort_model`` and ``friedman``). names: labels in layout order (default: the cells).
    top: the margin above the plot, pixels (the studio leaves room for its toolbar).
    """
    import plotly.graph_objects as go

    layouts = payload.get("layouts", [])
    names = list(names) if names else [",".join(map(str, x["layout"])) for x in layouts]
    blocks = all("sample" in x for x in layouts) and bool(layouts)   # several people
    fig = go.Figure([go.Box(y=x["sample"] if blocks else x["effort"]["per_trial"], name=n,
                            boxpoints="all", jitter=0.3, showlegend=False,
                            pointpos=-1.6, boxmean=True, marker=dict(size=5),
                            hovertemplate="%{y:.3f}<extra>" + n + "</extra>")
                     for n, x in zip(names, layouts)])
    for label, dash in (("median", "solid"), ("mean", "dash")):
        fig.add_trace(go.Scatter(x=[None], y=[None], mode="lines", name=label,
                                 line=dict(color="#444", dash=dash)))
    f = payload.get("friedman") or {}
    sub = (f"Friedman chi2({f.get('df')}) = {f['chi2']:.2f}, p {_p_eq(f.get('p'))}"
           if f.get("chi2") is not None else (f.get("note") or ""))
    title = (f"F per person x seed block ({len(layouts[0]['sample'])} paired blocks, "
             f"{payload.get('user')} user)" if blocks else
             f"F per trial ({payload.get('trials')} paired trials, {payload.get('user')} user)")
    return _bare(fig, height=height,
                 title=dict(text=title + (f"<br><sub>{sub}</sub>" if sub else ""),
                            font=dict(size=13)),
                 legend=dict(orientation="h", x=1.0, xanchor="right", y=1.0, yanchor="bottom",
                             font=dict(size=10)),
                 margin=dict(l=55, r=15, t=top, b=45),
                 xaxis=dict(title=dict(text="layout"), type="category"),
                 yaxis=dict(title=dict(text=f"F ({measure_note(payload.get('effort_model', '3cc-r'))})",
                                       font=dict(size=10)),
                            gridcolor="#e5e5e5", zeroline=False))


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
