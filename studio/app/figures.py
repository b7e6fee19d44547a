"""The studio's plotly figures: the replay's heatmap and C_eff(t), the comparison's box plot.

The heatmap and the C_eff curve share their time axis exactly: the same range (0 to the
rollout's duration, seconds), the same fixed margins, and the heatmap's cells span their
control step ([k dt, (k + 1) dt]), so the two playheads stand one above the other.
The (slim) plotly toolbar has the top ``TOOLBAR_PX`` of each figure to itself; titles
start below it, so the toolbar never covers a title, however wide either is.
"""

from __future__ import annotations

import numpy as np

from studio.app.replay import Replay
from studio.sim.scene import MUSCLES

#: Passed to viser's ``add_plotly(config=...)``: a slim toolbar without the logo.
PLOT_CONFIG = {"displaylogo": False,
               "modeBarButtonsToRemove": ["select2d", "lasso2d", "zoomIn2d", "zoomOut2d",
                                          "autoScale2d", "toggleSpikelines",
                                          "hoverClosestCartesian", "hoverCompareCartesian"]}
#: Fixed margins (pixels) shared by the replay's two figures: their time axes line up.
TOOLBAR_PX = 32
REPLAY_MARGIN = dict(l=72, r=84, t=TOOLBAR_PX + 24, b=40, autoexpand=False)
PLAYHEAD_COLOR = "#e4572e"
#: Colour-bar titles: each quantity with its unit.
COLORBAR_TITLES = {"activation": "activation<br>(fraction)", "MF": "MF<br>(fraction)",
                   "share": "share of<br>C_eff²"}
C_EFF_LABEL = "C_eff = ‖MA − TL‖ (fraction of MVC)"
F_LABEL = "F per trial (sum of C_eff)"
MUSCLE_FONT_PX = 10
TITLE_FONT_PX = 12


def _title(text: str) -> dict:
    return dict(text=text, font=dict(size=TITLE_FONT_PX), x=0.0, xref="container",
                xanchor="left", pad=dict(l=8, t=TOOLBAR_PX), y=1.0, yref="container",
                yanchor="top")


def _axis_title(text: str) -> dict:
    return dict(text=text, font=dict(size=10))


def _playhead(t: float) -> dict:
    return dict(type="line", xref="x", yref="paper", x0=t, x1=t, y0=0, y1=1,
                line=dict(color=PLAYHEAD_COLOR, width=2))


def time_range(replay: Replay) -> list[float]:
    """The x range (seconds) both replay figures show: the whole rollout."""
    return [0.0, replay.duration]


def heatmap_figure(replay: Replay, name: str, t: float):
    """Muscles x time heatmap of a quantity, with the playhead at ``t`` seconds."""
    import plotly.graph_objects as go

    z = replay.quantity(name).T
    fig = go.Figure(go.Heatmap(
        z=z, x=replay.times() - replay.dt / 2, y=list(MUSCLES), colorscale="Viridis", zmin=0,
        zmax=replay.scale(name),
        colorbar=dict(thickness=10, len=1.0, x=1.02, xpad=4,
                      title=dict(text=COLORBAR_TITLES[name], side="right", font=dict(size=10)))))
    fig.update_layout(
        title=_title(f"{name} per muscle"), margin=REPLAY_MARGIN, height=420,
        shapes=[_playhead(t)],
        xaxis=dict(title=_axis_title("time (s)"), range=time_range(replay)),
        yaxis=dict(tickfont=dict(size=MUSCLE_FONT_PX), autorange="reversed", dtick=1))
    return fig


def effort_figure(replay: Replay, t: float):
    """C_eff(t) with press markers and the playhead at ``t`` seconds."""
    import plotly.graph_objects as go

    times = replay.times()
    fig = go.Figure(go.Scatter(x=times, y=replay.c_eff, mode="lines", name="C_eff",
                               line=dict(color="#3366cc")))
    if replay.press_steps:
        ps = np.asarray(replay.press_steps)
        fig.add_trace(go.Scatter(
            x=times[ps], y=replay.c_eff[ps], mode="markers+text", name="press",
            text=[f"press {replay.name(replay.step_button[p])}" for p in ps],
            textposition="top center",
            cliponaxis=False, marker=dict(color=PLAYHEAD_COLOR, size=9, symbol="diamond")))
    fig.update_layout(
        title=_title(f"C_eff(t), F = {replay.effort:.3f} (sum over control steps)"),
        margin=REPLAY_MARGIN, height=260, showlegend=False, shapes=[_playhead(t)],
        xaxis=dict(title=_axis_title("time (s)"), range=time_range(replay)),
        yaxis=dict(title=_axis_title(C_EFF_LABEL), rangemode="tozero"))
    return fig


def box_figure(names: list[str], per_trial: list[list[float]]):
    """F per trial of each design: boxes (median: solid line, mean: dashed), every trial."""
    import plotly.graph_objects as go

    fig = go.Figure([go.Box(y=y, name=n, boxpoints="all", jitter=0.3, boxmean=True,
                            showlegend=False) for n, y in zip(names, per_trial)])
    for label, dash in (("median", "solid"), ("mean", "dash")):
        fig.add_trace(go.Scatter(x=[None], y=[None], mode="lines", name=label,
                                 line=dict(color="#444", dash=dash)))
    fig.update_layout(
        title=_title("F per trial: lower is better"), height=320,
        margin=dict(l=60, r=10, t=TOOLBAR_PX + 44, b=30),
        yaxis=dict(title=_axis_title(F_LABEL)),
        legend=dict(orientation="h", x=1.0, xanchor="right", y=1.0, yanchor="bottom",
                    font=dict(size=10)))   # between the title and the plot
    return fig


def empty_figure(text: str):
    """A placeholder with one line of text."""
    import plotly.graph_objects as go

    fig = go.Figure()
    fig.update_layout(height=160, margin=dict(l=10, r=10, t=10, b=10),
                      xaxis=dict(visible=False), yaxis=dict(visible=False),
                      annotations=[dict(text=text, showarrow=False, x=0.5, y=0.5,
                                        xref="paper", yref="paper")])
    return fig
