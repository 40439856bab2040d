"""Writing a user's or a run's file so that it holds either the old or the new content, never a torn
or half-written one (temp file in the same directory + ``os.replace``). No JAX here: the listing
commands write through it too."""

from __future__ import annotations

import os
import secrets
from pathlib import Path

from neuroarm.errors import UserError


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write ``data`` so that ``path`` holds either the old or the new content, never a torn file.

    The temporary file is created with mode 0666 less the umask, as ``open(path, "w")`` creates
    every other run file (``tempfile.mkstemp`` would leave 0600); the umask itself is not touched.
    """
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        while True:
            tmp = path.parent / f".{path.name}.tmp-{secrets.token_hex(4)}"
            try:
                fd = os.open(tmp, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o666)
                break
            except FileExistsError:
                continue
    except OSError as exc:  # a read-only directory, a path under a file, a name too long: the user's to fix
        above = next((p for p in path.parents if p.exists()), None)
        why = f"{above} is not a directory" if above is not None and not above.is_dir() else exc.strerror or exc
        raise UserError(f"cannot write {path}: {why}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:  # the disk full, or path a directory
        tmp.unlink(missing_ok=True)
        raise UserError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    """:func:`atomic_write_bytes` of ``text`` in UTF-8."""
    atomic_write_bytes(Path(path), text.encode("utf-8"))
