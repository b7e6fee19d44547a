"""The studio's plotly figures: the replay's heatmap, C_eff(t) and strength left, the
comparison's box plot.

The replay's figures share their time axis exactly: the same range (0 to the rollout's
duration, seconds), the same fixed margins, and the heatmap's cells span their control
step ([k dt, (k + 1) dt]), so the playheads stand one above the other. A long replay
(a ten-minute trial is 12,000 steps) is sent as at most ``MAX_POINTS`` bins per series,
the mean of each bin's steps (a cell then spans its bin); a figure is sent whole each time
the playhead moves, so this keeps every update a few hundred kilobytes at most. The moment
the arm gave out (``Replay.endurance_s``) is a dashed vertical line on every replay figure
(``shapes[1]``; ``shapes[0]`` is the playhead).
The (slim) plotly toolbar has the top ``TOOLBAR_PX`` of each figure to itself; titles
start below it, so the toolbar never covers a title, however wide either is.
"""

from __future__ import annotations

import numpy as np

from studio.app.trial_replay import Replay, bin_size, binned
from studio.evaluate.endurance_words import STRENGTH_UNIT, minutes_text
from studio.glossary import muscle_label
from studio.sim.fatigue_sets import REGIONS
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
                   "capacity": "capacity<br>1 − MF<br>(fraction)", "share": "share of<br>C_eff²"}
#: The most time bins a replay figure sends per series (and heatmap row).
MAX_POINTS = 600
#: The dtype the replay's series are sent as (plotly sends arrays as binary: float32
#: halves every update, and carries fractions to 7 digits).
SENT = np.float32
#: The strength-left plot's lines, one per region.
REGION_COLORS = {"shoulder": "#3366cc", "elbow": "#dc9a1f", "wrist": "#2ca02c"}
GAVE_OUT_COLOR = "#8e44ad"
C_EFF_LABEL = "C_eff = ‖MA − TL‖ (fraction of MVC)"
C_EFF_NOTE = "lower is better"
F_LABEL = "F per trial (sum of C_eff)"
MAX_LABELLED_PRESSES = 12     # more presses than this: markers without their text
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


def _gave_out(replay: Replay) -> list[dict]:
    """The dashed line where the arm gave out ([] when it lasted or for a short task)."""
    t = replay.endurance_s
    if t is None:
        return []
    return [dict(type="line", xref="x", yref="paper", x0=t, x1=t, y0=0, y1=1,
                 line=dict(color=GAVE_OUT_COLOR, width=2, dash="dash"))]


def _gave_out_label(replay: Replay) -> list[dict]:
    t = replay.endurance_s
    if t is None:
        return []
    return [dict(x=t, y=1.0, xref="x", yref="paper", text=f"gave out, {minutes_text(t)}",
                 showarrow=False, xanchor="left", yanchor="top", xshift=3,
                 font=dict(size=10, color=GAVE_OUT_COLOR))]


def time_range(replay: Replay) -> list[float]:
    """The x range (seconds) every replay figure shows: the whole rollout."""
    return [0.0, replay.duration]


def replay_bins(replay: Replay) -> tuple[int, np.ndarray]:
    """(steps per bin, each bin's centre in seconds) of a replay's figures: one bin per
    control step up to ``MAX_POINTS`` steps."""
    k = bin_size(replay.n, MAX_POINTS)
    start = np.arange(0, replay.n, k)
    end = np.minimum(start + k, replay.n)
    return k, (start + end) * replay.dt / 2


def _per(k: int) -> str:
    """What a title adds when each point is a bin of ``k`` steps."""
    return "" if k == 1 else f" (mean of every {k} steps)"


def heatmap_figure(replay: Replay, name: str, t: float):
    """Muscles x time heatmap of a quantity, with the playhead at ``t`` seconds."""
    import plotly.graph_objects as go

    k, x = replay_bins(replay)
    z = binned(replay.quantity(name), k).T.astype(SENT)
    labels = [muscle_label(m) for m in MUSCLES]      # hover: the code and its plain name
    fig = go.Figure(go.Heatmap(
        z=z, x=x, y=labels, colorscale="Viridis", zmin=0,
        hovertemplate=f"%{{y}}<br>t = %{{x:.2f}} s<br>{name} = %{{z:.3f}}<extra></extra>",
        zmax=replay.scale(name),
        colorbar=dict(thickness=10, len=1.0, x=1.02, xpad=4,
                      title=dict(text=COLORBAR_TITLES[name], side="right", font=dict(size=10)))))
    fig.update_layout(
        title=_title(f"{name} per muscle{_per(k)}"), margin=REPLAY_MARGIN, height=420,
        shapes=[_playhead(t), *_gave_out(replay)], annotations=_gave_out_label(replay),
        xaxis=dict(title=_axis_title("time (s)"), range=time_range(replay)),
        yaxis=dict(tickfont=dict(size=MUSCLE_FONT_PX), autorange="reversed", dtick=1,
                   tickmode="array", tickvals=labels, ticktext=list(MUSCLES)))
    return fig


def effort_figure(replay: Replay, t: float):
    """C_eff(t) with press markers and the playhead at ``t`` seconds."""
    import plotly.graph_objects as go

    times = replay.times()
    k, x = replay_bins(replay)
    fig = go.Figure(go.Scatter(x=x if k > 1 else times, y=binned(replay.c_eff, k).astype(SENT),
                               mode="lines", name="C_eff", line=dict(color="#3366cc")))
    if replay.press_steps:
        ps = np.asarray(replay.press_steps)
        labelled = len(ps) <= MAX_LABELLED_PRESSES
        fig.add_trace(go.Scatter(
            x=times[ps], y=replay.c_eff[ps], mode="markers+text" if labelled else "markers",
            name="press", text=[f"press {replay.name(replay.step_button[p])}" for p in ps],
            textposition="top center", hoverinfo="x+text",
            cliponaxis=False, marker=dict(color=PLAYHEAD_COLOR, size=9 if labelled else 5,
                                          symbol="diamond")))
    fig.update_layout(
        title=_title(f"C_eff(t), F = {replay.effort:.3f} (sum over control steps; "
                     f"{C_EFF_NOTE}){_per(k)}"),
        margin=REPLAY_MARGIN, height=260, showlegend=False,
        shapes=[_playhead(t), *_gave_out(replay)], annotations=_gave_out_label(replay),
        xaxis=dict(title=_axis_title("time (s)"), range=time_range(replay)),
        yaxis=dict(title=_axis_title(C_EFF_LABEL), rangemode="tozero"))
    return fig


def strength_figure(replay: Replay, t: float):
    """Strength left per region over the replay (percent of maximum, one line per region),
    the playhead at ``t`` seconds and the moment the arm gave out. A replay without
    strength (not a long task) gives an empty figure."""
    import plotly.graph_objects as go

    if replay.strength is None:
        return empty_figure("strength left is shown for long tasks ([task] minutes)")
    k, x = replay_bins(replay)
    y = (binned(replay.strength, k) * 100.0).astype(SENT)
    fig = go.Figure([go.Scatter(x=x, y=y[:, j], mode="lines", name=region,
                                line=dict(color=REGION_COLORS[region]))
                     for j, region in enumerate(REGIONS)])
    low = float(np.floor(min(float(y.min()), 90.0) / 5.0) * 5.0)
    fig.update_layout(
        title=_title(f"Strength left per region ({STRENGTH_UNIT}){_per(k)}".replace(
            "% of maximum", "%")),
        margin=REPLAY_MARGIN, height=260, shapes=[_playhead(t), *_gave_out(replay)],
        annotations=_gave_out_label(replay),
        xaxis=dict(title=_axis_title("time (s)"), range=time_range(replay)),
        yaxis=dict(title=_axis_title("strength left (% of maximum)"), range=[low, 100.5]),
        legend=dict(orientation="h", x=0.01, xanchor="left", y=0.02, yanchor="bottom",
                    bgcolor="rgba(255,255,255,0.7)", font=dict(size=10)))   # inside, low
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
