"""Versioned checkpoints written atomically (temp file + rename; STYLE principle 10).

A checkpoint is data, never code: one ``.npz`` holding ``meta`` (UTF-8 JSON: format version,
generation, wall time, config, number of carry leaves) and the carry's leaves ``carry_0000``,
``carry_0001``, ... in ``jax.tree.leaves`` order, read back with ``allow_pickle=False``. A search
rebuilds its carry from the leaves with its own tree structure; NEAT's carry is one leaf, the
UTF-8 JSON of its population (:mod:`neuroarm.optimizers.neat_state`).
"""

from __future__ import annotations

import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import jax
import numpy as np

FORMAT_VERSION = 2  # 1: checkpoint.pkl, a pickle (never loaded now)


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
    leaves = [np.asarray(x) for x in jax.tree.leaves(carry)]
    if any(leaf.dtype.hasobject for leaf in leaves):
        raise TypeError("checkpoint carry leaves must be numeric arrays, not Python objects")
    meta = {"format_version": FORMAT_VERSION, "generation": int(generation), "wall_s": float(wall_s),
            "config": config, "n_leaves": len(leaves)}
    buf = io.BytesIO()
    np.savez(buf, meta=np.frombuffer(json.dumps(meta).encode(), np.uint8),
             **{f"carry_{i:04d}": leaf for i, leaf in enumerate(leaves)})
    atomic_write_bytes(path, buf.getvalue())


def load_checkpoint(path: Path) -> dict:
    """The checkpoint's meta fields and ``carry``, the list of its leaves (no pickle is read)."""
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(z["meta"].tobytes())
        if meta.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{path}: checkpoint format {meta.get('format_version')}, expected {FORMAT_VERSION}")
        carry = [z[f"carry_{i:04d}"] for i in range(meta["n_leaves"])]
    return {**meta, "carry": carry}
