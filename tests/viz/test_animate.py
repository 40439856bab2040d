"""Episode animations and ``neuroarm view``: frames per step, GIF output, one-line user errors."""

import re

import numpy as np
import pytest
from matplotlib import animation
from PIL import Image
from typer.testing import CliRunner

from neuroarm.arms import get_arm
from neuroarm.cli import app
from neuroarm.errors import UserError
from neuroarm.viz.animate import animate_episodes, chains, parse_numbers, scene_bounds


def test_animation_has_one_frame_per_step_taken_plus_the_hold(tmp_path):
    arm = get_arm("planar2")
    t = 6
    qs = np.stack([np.linspace([0.0, 1.5], [0.8, 0.4], t + 1), np.linspace([0.0, 1.5], [-0.8, 0.4], t + 1)], 1)
    tools = chains(arm, qs)[:, :, -1]
    targets = np.array([[0.6, 0.3, 0.0], [0.6, -0.3, 0.0]])
    obstacles = np.array([[[0.5, 0.0, 0.0, 0.05]], [[0.4, -0.2, 0.0, 0.05]]])
    n = animate_episodes(arm, qs, tools, targets, tmp_path / "a.gif", obstacles, steps=np.array([3, 6]), hold=2)
    assert n == (3 + 1 + 2) + (6 + 1 + 2)
    with Image.open(tmp_path / "a.gif") as im:
        assert 1 < im.n_frames <= n  # Pillow merges identical (held) frames into one


def test_chains_end_at_the_tool_and_bounds_pad_a_flat_scene():
    arm = get_arm("planar2")
    pts = chains(arm, np.zeros((1, 1, 2)))
    np.testing.assert_allclose(pts[0, 0, -1], [arm.reach(), 0, 0], atol=1e-6)  # straight arm along x
    lo, hi = scene_bounds(pts)
    assert (hi - lo)[2] > 0.05 and (lo <= pts.min((0, 1, 2))).all()


def test_mp4_without_ffmpeg_and_unknown_suffix_are_user_errors(tmp_path, monkeypatch):
    arm, qs = get_arm("planar2"), np.zeros((2, 1, 2))
    monkeypatch.setattr(animation.FFMpegWriter, "isAvailable", classmethod(lambda cls: False))
    with pytest.raises(UserError, match="needs ffmpeg"):
        animate_episodes(arm, qs, np.zeros((2, 1, 3)), np.zeros((1, 3)), tmp_path / "a.mp4")
    with pytest.raises(UserError, match="use .gif or .mp4"):
        animate_episodes(arm, qs, np.zeros((2, 1, 3)), np.zeros((1, 3)), tmp_path / "a.png")


@pytest.mark.parametrize("text, names, ok", [("0.5, 0.2,0", "x,y,z", True), ("1,2", "x,y,z", False),
                                             ("1,2,nan", "x,y,z", False), ("a,b,c", "x,y,z", False),
                                             ("0.3,0,0.5,0.1", "x,y,z,r", True), ("", "x,y,z", False)])
def test_parse_numbers(text, names, ok):
    if ok:
        assert parse_numbers(text, names, "--opt").shape == (len(names.split(",")),)
    else:
        with pytest.raises(UserError, match=f"--opt '{text}': expected {len(names.split(','))} finite numbers"):
            parse_numbers(text, names, "--opt")


@pytest.mark.parametrize("extra", [[], ["--obstacle", "0.35,0.15,0,0.05"]])
def test_view_writes_a_gif_of_the_episode(toy_run, tmp_path, extra):
    out = tmp_path / "ep.gif"
    res = CliRunner().invoke(app, ["view", str(toy_run), "--target", "0.5,0.2,0", *extra, "--out", str(out)])
    assert res.exit_code == 0, res.output
    frames = int(re.search(r"\((\d+) frames\)", res.stdout).group(1))
    steps = int(re.search(r"after (\d+) steps", res.stdout).group(1))
    assert frames == steps + 1 + 4  # one per step, the start, and the held last frame
    with Image.open(out) as im:
        assert im.n_frames > 1 and im.size[0] > 100


@pytest.mark.parametrize("args, match", [
    (["--target", "0.5,0.2"], "--target '0.5,0.2': expected 3 finite numbers"),
    (["--target", "x,0,0"], "expected 3 finite numbers"),
    (["--target", "0.5,0,0", "--obstacle", "0.3,0,0"], "--obstacle '0.3,0,0': expected 4 finite numbers"),
    (["--target", "0.5,0,0", "--obstacle", "0.3,0,0,-1"], "radius must be > 0"),
    (["--target", "5,0,0"], "outside the reach of arm 'planar2'"),
    (["--target", "0.5,0,0", "--out", "{tmp}/a.png"], "use .gif or .mp4"),
])
def test_view_bad_input_exits_2_with_one_line(toy_run, tmp_path, args, match):
    args = [a.format(tmp=tmp_path) for a in args]
    res = CliRunner().invoke(app, ["view", str(toy_run), *args])
    assert res.exit_code == 2 and "Traceback" not in res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and match in lines[0], res.stderr


def test_blitted_frames_equal_a_full_redraw(tmp_path, monkeypatch):
    """Each frame drawn onto the saved background equals the whole figure drawn again at that
    frame (savefig draws every artist: what the animation did before it blitted)."""
    import io

    import matplotlib.pyplot as plt

    from neuroarm.viz import frames

    arm = get_arm("planar2")
    t = 5
    qs = np.stack([np.linspace([0.0, 1.5], [0.8, 0.4], t + 1), np.linspace([0.0, 1.5], [-0.8, 0.4], t + 1)], 1)
    obstacles = np.array([[[0.5, 0.0, 0.0, 0.05]], [[0.4, -0.2, 0.0, 0.05]]])
    worst = []
    add = frames.FrameSink.add

    def check(sink, rgba):
        buf = io.BytesIO()
        plt.gcf().savefig(buf, format="rgba", dpi=80)
        full = np.frombuffer(buf.getvalue(), np.uint8).reshape(rgba.shape)
        worst.append((np.abs(full.astype(int) - rgba).max(-1) > 40).mean())
        add(sink, rgba)

    monkeypatch.setattr(frames.FrameSink, "add", check)
    n = animate_episodes(arm, qs, chains(arm, qs)[:, :, -1], np.array([[0.6, 0.3, 0.0], [0.6, -0.3, 0.0]]),
                         tmp_path / "a.gif", obstacles, hold=1)
    assert len(worst) == n == 2 * (t + 2)
    assert max(worst) < 1e-3  # measured 3e-4: a few pixels where the arm crosses a sphere's edge


def test_mp4_frames_are_piped_to_ffmpeg_as_raw_rgba(tmp_path, monkeypatch):
    """No ffmpeg on the CI box: a stand-in on PATH records what it is given; the frames arrive whole
    (bytes = frames x width x height x 4) at the size the arguments name, at the asked rate."""
    import json
    import os
    import sys

    fake = tmp_path / "bin" / "ffmpeg"
    fake.parent.mkdir()
    fake.write_text(f"#!{sys.executable}\nimport json, sys\nn = len(sys.stdin.buffer.read())\n"
                    "open(sys.argv[-1], 'w').write(json.dumps({'args': sys.argv[1:], 'bytes': n}))\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake.parent}{os.pathsep}{os.environ['PATH']}")
    arm, qs = get_arm("planar2"), np.linspace([0.0, 1.5], [0.8, 0.4], 4)[:, None]
    n = animate_episodes(arm, qs, chains(arm, qs)[:, :, -1], np.array([[0.6, 0.3, 0.0]]), tmp_path / "a.mp4",
                         fps=5, hold=1, size=(5.0, 4.2), dpi=80)
    got = json.loads((tmp_path / "a.mp4").read_text())
    args = got["args"]
    assert args[args.index("-s") + 1] == "400x336" and args[args.index("-framerate") + 1] == "5"
    assert got["bytes"] == n * 400 * 336 * 4 and n == 4 + 1
