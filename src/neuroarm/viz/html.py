"""Self-contained HTML run report (``report.html``): the summary numbers, every figure as a base64
data URI, an interactive 3D plot of tool paths (plotly, its JavaScript inlined once so the page works
offline) and an animation of a few episodes. One file, no network access needed to view it."""

from __future__ import annotations

import base64
import html
from pathlib import Path

import numpy as np
import plotly.graph_objects as go
from plotly.offline import get_plotlyjs

from neuroarm.viz.episodes import scene_bounds, sphere_mesh

MIME = {".png": "image/png", ".gif": "image/gif"}
COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf")
STYLE = """body{font-family:system-ui,sans-serif;max-width:960px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #ccc;padding:.3em .6em;text-align:right}
th{background:#f3f3f3}img{max-width:100%;display:block;margin:.5em 0}figure{margin:1.5em 0}
figcaption{color:#555;font-size:.9em}"""


def data_uri(path: Path) -> str:
    """``path`` (.png or .gif) as a ``data:`` URI."""
    return f"data:{MIME[path.suffix.lower()]};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def paths_figure(arms: np.ndarray, tools: np.ndarray, targets: np.ndarray, obstacles: np.ndarray | None = None):
    """Plotly figure: tool paths (T+1, E, 3) m, targets (E, 3), the arm at its start and final poses
    (``arms`` (2, E, n_points, 3) m: :func:`neuroarm.viz.animate.chains` of the first and last joint
    positions) and obstacle spheres (E, K, 4), equal scale on all axes."""
    fig = go.Figure()
    fig.add_trace(go.Scatter3d(**_xyz(arms[0, 0]), mode="lines+markers", name="arm at start",
                               line=dict(color="gray", width=8), marker=dict(size=3, color="gray")))
    for e in range(tools.shape[1]):
        c, group = COLORS[e % len(COLORS)], f"episode {e + 1}"
        d = np.linalg.norm(tools[-1, e] - targets[e]) * 100
        fig.add_trace(go.Scatter3d(**_xyz(tools[:, e]), mode="lines", line=dict(color=c, width=4), legendgroup=group,
                                   name=f"{group}: {d:.1f} cm"))
        fig.add_trace(go.Scatter3d(**_xyz(targets[e][None]), mode="markers", marker=dict(symbol="diamond", size=5, color=c),
                                   legendgroup=group, showlegend=False, name=f"target {e + 1}"))
        fig.add_trace(go.Scatter3d(**_xyz(arms[1, e]), mode="lines", line=dict(color=c, width=6), opacity=0.35,
                                   legendgroup=group, showlegend=False, name=f"final pose {e + 1}"))
        for o in [] if obstacles is None else obstacles[e]:
            x, y, z = sphere_mesh(o[:3], float(o[3]))
            fig.add_trace(go.Surface(x=x, y=y, z=z, opacity=0.3, showscale=False, legendgroup=group,
                                     colorscale=[[0, c], [1, c]], name=f"obstacle {e + 1}", hoverinfo="name"))
    pts = [arms.reshape(-1, 3), tools.reshape(-1, 3), targets]
    lo, hi = scene_bounds(np.concatenate(pts), obstacles)
    span = hi - lo
    axes = {f"{k}axis": dict(range=[lo[i], hi[i]], title=f"{k} (m)") for i, k in enumerate("xyz")}
    fig.update_layout(scene=dict(**axes, aspectmode="manual", aspectratio=dict(zip("xyz", span / span.max()))),
                      height=620, margin=dict(l=0, r=0, t=30, b=0),
                      title="tool paths (diamonds: targets, faint: final arm pose; drag to rotate)")
    return fig


def _xyz(points: np.ndarray) -> dict:
    return dict(x=points[:, 0].tolist(), y=points[:, 1].tolist(), z=points[:, 2].tolist())


def table_html(header: list[str], rows: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def plotly_divs(figures: list[tuple[str, go.Figure]]) -> list[str]:
    """HTML of plotly ``figures`` ((div id, figure) pairs) for one page: plotly.js (4.8 MB) inline
    once, before the first, so the page works offline and stays as light as one copy allows."""
    js = f"<script>window.PlotlyConfig = {{MathJaxConfig: 'local'}};</script><script>{get_plotlyjs()}</script>"
    return [js] * bool(figures) + [
        fig.to_html(full_html=False, include_plotlyjs=False, div_id=div_id) for div_id, fig in figures]


def write_html(out: Path, title: str, intro: str, table: tuple[list[str], list[list[str]]],
               figures: list[tuple[str, Path]], fig3d, animation: Path | None,
               config: tuple[list[str], list[list[str]]] | None = None) -> Path:
    """Write the page to ``out``: ``figures`` are (caption, PNG path) pairs, ``fig3d`` a plotly
    figure, ``animation`` a GIF (all embedded), ``config`` the run's configuration table."""
    parts = [f"<h1>{html.escape(title)}</h1>", f"<p>{html.escape(intro)}</p>", table_html(*table),
             "<h2>Tool paths in 3D</h2>", *plotly_divs([("paths3d", fig3d)])]
    if animation is not None:
        parts += ["<h2>Episodes</h2>", f'<figure><img id="episodes" alt="episode animation" src="{data_uri(animation)}">'
                  "<figcaption>arm links, tool path, target (and obstacle), one frame per step</figcaption></figure>"]
    parts.append("<h2>Figures</h2>")
    for caption, path in figures:
        parts.append(f'<figure><img alt="{html.escape(caption)}" src="{data_uri(path)}">'
                     f"<figcaption>{html.escape(caption)}</figcaption></figure>")
    if config is not None:
        parts += ["<h2>Configuration</h2>", table_html(*config)]
    page = (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f"<style>{STYLE}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n")
    out.write_text(page, encoding="utf-8")
    return out
