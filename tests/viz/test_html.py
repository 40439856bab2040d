"""``report.html``: self-contained (figures and animation as data URIs, plotly.js inline), the
summary numbers, and a 3D scene that plotly.js really builds in headless Chromium."""

import base64
import io
import json
import re
import shutil
import subprocess
from html.parser import HTMLParser

import numpy as np
import pytest
from PIL import Image
from typer.testing import CliRunner

from neuroarm.arms import get_arm
from neuroarm.cli import app
from neuroarm.viz.animate import chains
from neuroarm.viz.html import paths_figure

CHROMIUM = next((b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None)


class Elements(HTMLParser):
    """Start tags (tag, attributes) outside <script>: plotly.js's own source names the classes we look for."""

    def __init__(self):
        super().__init__()
        self.tags, self._script = [], 0

    def handle_starttag(self, tag, attrs):
        self._script += tag == "script"
        if not self._script:
            self.tags.append((tag, dict(attrs)))

    def handle_endtag(self, tag):
        self._script -= tag == "script" and self._script > 0


def elements(page: str) -> list[tuple[str, dict]]:
    parser = Elements()
    parser.feed(page)
    return parser.tags


@pytest.fixture(scope="module")
def report(toy_run):
    res = CliRunner().invoke(app, ["report", str(toy_run)])
    assert res.exit_code == 0, res.output
    assert "report.html" in res.stdout
    return toy_run / "report.html"


def test_report_html_is_self_contained_with_the_summary_numbers(report, toy_run):
    page = report.read_text()
    tags = elements(page)
    imgs = [a["src"] for t, a in tags if t == "img"]
    assert sum(s.startswith("data:image/png;base64,") for s in imgs) == 3
    gif = next(s for s in imgs if s.startswith("data:image/gif;base64,"))
    assert Image.open(io.BytesIO(base64.b64decode(gif.split(",", 1)[1]))).n_frames > 1
    assert not any(a.get("src", "").startswith(("http", "//")) for _, a in tags)  # works offline
    assert not re.search(r"<link[^>]+href=\"http", page)
    summary = json.loads((toy_run / "summary.json").read_text())
    for m in (summary["train"], summary["test"]):
        assert f"<td>{m['mean_distance_m'] * 100:.2f}</td>" in page and f"<td>{m['n_targets']}</td>" in page
    assert "episodes.gif" in (toy_run / "report.md").read_text()


def test_report_shows_the_runs_configuration(report, toy_run):
    """report.md and report.html list config.yaml: what was asked and what it resolved to."""
    import yaml

    config = yaml.safe_load((toy_run / "config.yaml").read_text())
    md, page = (toy_run / "report.md").read_text(), report.read_text()
    assert "## Configuration" in md and "<h2>Configuration</h2>" in page
    for key in ("protocol", "algo", "evals", "popsize", "seed"):
        assert f"| {key} | {config[key]} |" in md and f"<td>{key}</td><td>{config[key]}</td>" in page
    assert f"| resolved.arm | {config['resolved']['arm']} |" in md
    assert f"| resolved.n_params | {config['resolved']['n_params']} |" in md


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium binary on PATH (apt-get install chromium)")
def test_report_html_renders_the_3d_scene_in_headless_chromium(report):
    proc = subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                           "--virtual-time-budget=10000", "--dump-dom", report.as_uri()],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    tags = elements(proc.stdout)
    ids = [a.get("id") for _, a in tags]
    classes = [a.get("class") or "" for _, a in tags]
    # Only plotly.js, once it ran, adds these: the graph's container, the WebGL scene and its canvas.
    assert any("plot-container" in c for c in classes) and any("gl-container" in c for c in classes)
    scene = ids.index("scene")
    assert any(t == "canvas" for t, _ in tags[scene:])
    assert "episodes" in ids and "paths3d" in ids


def test_paths_figure_draws_one_sphere_per_obstacle_and_equal_axes():
    arm = get_arm("planar2")
    t, e = 4, 2
    qs = np.linspace([0.0, 1.5], [0.5, 0.5], t + 1)[:, None].repeat(e, 1)
    tools = np.zeros((t + 1, e, 3))
    tools[..., 0] = np.linspace(0, 0.6, t + 1)[:, None]
    targets = np.array([[0.5, 0.2, 0.0], [0.4, -0.3, 0.0]])
    obstacles = np.array([[[0.3, 0.1, 0.0, 0.05]], [[0.2, -0.2, 0.0, 0.1]]])
    arms = chains(arm, qs[[0, -1]])
    fig = paths_figure(arms, tools, targets, obstacles)
    assert [tr.type for tr in fig.data].count("surface") == 2
    spheres = [tr for tr in fig.data if tr.type == "surface"]
    np.testing.assert_allclose(np.ptp(np.asarray(spheres[1].z)), 0.2, atol=1e-9)  # diameter of the 10 cm sphere
    ratio = fig.layout.scene.aspectratio
    ranges = [fig.layout.scene[f"{k}axis"].range for k in "xyz"]
    spans = [hi - lo for lo, hi in ranges]
    assert ratio.x / ratio.y == pytest.approx(spans[0] / spans[1])  # 1 m is as long on every axis
    assert len(paths_figure(arms, tools, targets).data) == len(fig.data) - 2


def test_report_html_holds_plotly_js_once(report):
    """plotly.js (its licence banner opens the bundle) is inlined once, whatever the figure count."""
    page = report.read_text()
    assert len(re.findall(r"\* plotly\.js v\d", page)) == 1 and page.count("Plotly.newPlot(") == 1


def test_plotly_divs_inline_plotly_js_once_for_several_figures():
    import plotly.graph_objects as go

    from neuroarm.viz.html import plotly_divs

    figs = [(f"f{i}", go.Figure(go.Scatter(x=[0, 1], y=[i, i]))) for i in range(3)]
    page = "".join(plotly_divs(figs))
    assert len(re.findall(r"\* plotly\.js v\d", page)) == 1 and page.count("Plotly.newPlot(") == 3
    assert page.index("plotly.js v") < page.index('id="f0"')  # defined before the first figure uses it
    assert plotly_divs([]) == []
