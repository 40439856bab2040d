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
import math
import zipfile
import zlib
from pathlib import Path
from typing import Any

import jax
import numpy as np

from neuroarm.atomic import atomic_write_bytes

FORMAT_VERSION = 2  # 1: checkpoint.pkl, a pickle (never loaded now)


class CorruptCheckpoint(ValueError):
    """A checkpoint file that is not one neuroarm wrote: empty, truncated, foreign, or edited."""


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
    """The checkpoint's meta fields and ``carry``, the list of its leaves (no pickle is read).
    Raises :class:`CorruptCheckpoint` naming what is wrong with a file neuroarm did not write."""
    try:
        z = np.load(path, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise CorruptCheckpoint("a single .npy array, not an .npz archive")
        with z:
            if "meta" not in z.files:
                raise CorruptCheckpoint("no 'meta' entry (not a neuroarm checkpoint)")
            meta = json.loads(z["meta"].tobytes().decode("utf-8"))
            _check_meta(meta)
            names = [f"carry_{i:04d}" for i in range(meta["n_leaves"])]
            missing = [n for n in names if n not in z.files]
            if missing:
                raise CorruptCheckpoint(f"no {missing[0]!r} entry ({meta['n_leaves']} carry leaves announced)")
            carry = [z[n] for n in names]
    except CorruptCheckpoint:
        raise
    except EOFError:
        raise CorruptCheckpoint("the file is empty") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, zlib.error) as exc:  # object arrays: refused, not unpickled
        raise CorruptCheckpoint(f"{type(exc).__name__}: {exc}") from None
    return {**meta, "carry": carry}


def _check_meta(meta) -> None:
    if not isinstance(meta, dict):
        raise CorruptCheckpoint(f"meta is a JSON {type(meta).__name__}, not an object")
    if meta.get("format_version") != FORMAT_VERSION:
        raise CorruptCheckpoint(f"checkpoint format {meta.get('format_version')!r}, expected {FORMAT_VERSION}")
    for key, ok in (("generation", lambda v: type(v) is int and v >= 0),
                    ("n_leaves", lambda v: type(v) is int and v >= 0),
                    ("wall_s", lambda v: type(v) in (int, float) and math.isfinite(v) and v >= 0),
                    ("config", lambda v: isinstance(v, dict))):
        if key not in meta or not ok(meta[key]):
            raise CorruptCheckpoint(f"meta field {key!r} is {meta.get(key, 'missing')!r}")
