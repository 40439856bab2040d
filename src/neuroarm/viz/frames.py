"""Movie files from frames: matplotlib's writers (:func:`movie_writer`) for code that grabs whole
figures, and :class:`FrameSink` for frames already drawn (RGBA arrays of a blitted canvas), so
an animation redraws only what changes from one frame to the next instead of the whole figure."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
from matplotlib import animation
from PIL import Image

from neuroarm.errors import UserError

FORMATS = (".gif", ".mp4")


def movie_writer(path: Path, fps: int) -> animation.AbstractMovieWriter:
    """matplotlib's writer for ``path``: Pillow for .gif, ffmpeg for .mp4 (a UserError if it is missing)."""
    if path.suffix.lower() not in FORMATS:
        raise UserError(f"{path}: unknown animation format {path.suffix!r}; use .gif or .mp4")
    if path.suffix.lower() == ".gif":
        return animation.PillowWriter(fps=fps)
    if not animation.FFMpegWriter.isAvailable():
        raise UserError(f"{path}: writing .mp4 needs ffmpeg on PATH (not found); write a .gif instead")
    return animation.FFMpegWriter(fps=fps)


class FrameSink:
    """Write RGBA frames (H, W, 4) uint8 to ``path`` at ``fps``: a GIF through Pillow (as
    matplotlib's PillowWriter writes it: opaque frames as RGB, looping), an MP4 through the ffmpeg
    matplotlib finds (H.264, yuv420p, as its FFMpegWriter). Checks the suffix (and ffmpeg) first.
    Use as a context manager; the file is written on a clean exit."""

    def __init__(self, path: str | Path, fps: int) -> None:
        self.path, self.fps = Path(path), fps
        movie_writer(self.path, fps)  # a bad suffix or a missing ffmpeg is a UserError before any drawing
        self.gif = self.path.suffix.lower() == ".gif"
        self.frames: list[Image.Image] = []
        self.proc: subprocess.Popen | None = None
        self.n = 0

    def add(self, rgba: np.ndarray) -> None:
        self.n += 1
        if self.gif:
            im = Image.fromarray(np.ascontiguousarray(rgba), "RGBA")
            self.frames.append(im if im.getextrema()[3][0] < 255 else im.convert("RGB"))
            return
        if self.proc is None:
            h, w = rgba.shape[:2]
            self.proc = subprocess.Popen(
                [animation.FFMpegWriter.bin_path(), "-f", "rawvideo", "-vcodec", "rawvideo", "-s", f"{w}x{h}",
                 "-pix_fmt", "rgba", "-framerate", str(self.fps), "-loglevel", "error", "-i", "pipe:",
                 "-vcodec", "h264", "-pix_fmt", "yuv420p", "-vf", "scale=trunc(iw/2)*2:trunc(ih/2)*2", "-y",
                 str(self.path)], stdin=subprocess.PIPE)
        assert self.proc.stdin is not None
        self.proc.stdin.write(np.ascontiguousarray(rgba).tobytes())

    def __enter__(self) -> FrameSink:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.proc is not None:
            assert self.proc.stdin is not None
            self.proc.stdin.close()
            if self.proc.wait() and exc_type is None:
                raise RuntimeError(f"ffmpeg exited with status {self.proc.returncode} writing {self.path}")
        elif self.frames and exc_type is None:
            frames = self.frames
            if all(f.mode == "RGB" for f in frames):
                pal = shared_palette(frames)
                frames = [f.quantize(palette=pal, dither=Image.Dither.NONE) for f in frames]
            frames[0].save(self.path, save_all=True, append_images=frames[1:], duration=int(1000 / self.fps), loop=0)


def shared_palette(frames: list[Image.Image], every: int = 6) -> Image.Image:
    """One 256-colour palette (a "P" image) for every frame of an animation: median cut over every
    ``every``-th frame and the last (an animation's colours are its first frame's and those of the
    paths it draws). Mapping each frame onto it is about 4x faster than Pillow's own quantisation of
    each frame (measured on 75 report frames of 400 x 336 px: 0.26 s against 1.06 s; mean colour
    error 3.9 against 1.4 of 255)."""
    sample = frames[::every] + [frames[-1]]
    w, h = sample[0].size
    montage = Image.new("RGB", (w, h * len(sample)))
    for i, f in enumerate(sample):
        montage.paste(f, (0, h * i))
    return montage.quantize(colors=256, method=Image.Quantize.MEDIANCUT)
