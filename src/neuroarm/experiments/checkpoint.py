"""Versioned checkpoints written atomically (temp file + rename; STYLE principle 10)."""

from __future__ import annotations

import os
import pickle
import tempfile
from pathlib import Path
from typing import Any

import jax
import numpy as np

FORMAT_VERSION = 1


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` so that ``path`` holds either the old or the new content, never a torn file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o644)  # mkstemp creates 0600; run files are readable like those written with write_text
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def save_checkpoint(path: Path, *, generation: int, carry: Any, wall_s: float, config: dict) -> None:
    """Save the loop carry (PRNG key, optimizer state, best so far) as NumPy arrays."""
    payload = {
        "format_version": FORMAT_VERSION,
        "generation": int(generation),
        "wall_s": float(wall_s),
        "config": config,
        "carry": jax.tree.map(np.asarray, carry),
    }
    atomic_write_bytes(path, pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL))


def load_checkpoint(path: Path) -> dict:
    with path.open("rb") as fh:
        payload = pickle.load(fh)
    if payload.get("format_version") != FORMAT_VERSION:
        raise ValueError(f"{path}: checkpoint format {payload.get('format_version')}, expected {FORMAT_VERSION}")
    return payload
