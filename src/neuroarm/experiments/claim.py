"""Claiming a run directory before writing into it: a marker, a lock, replacement only after commit.

Every command that writes a run directory (``evolve``, pick-and-place, ``rl-baseline``, ``sweep``,
``reproduce``) goes through :func:`claim`, so a mistyped ``--out`` never costs data:

- ``neuroarm-run.json`` marks a directory as a neuroarm run when it is created; ``--resume`` and
  ``--overwrite`` act only on a marked directory (or an older run's own files, ``legacy``); any
  other non-empty directory is refused, with nothing written.
- ``.neuroarm.lock`` holds the writer's process id: a second writer is refused and named; a lock
  whose process is gone (a SIGKILLed run) is taken over.
- ``--overwrite`` builds the new run in a hidden sibling and swaps it in at :meth:`RunDir.commit`
  (the new run's first checkpoint); a new run that fails before it leaves the old one as it was.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterable
from pathlib import Path

from neuroarm.errors import UserError

MARKER = "neuroarm-run.json"
LOCK = ".neuroarm.lock"


def is_run(path: Path, legacy: Iterable[str] = ()) -> bool:
    """Whether ``path`` is a neuroarm run directory: its marker, or one of an older run's files."""
    return (path / MARKER).is_file() or any((path / name).exists() for name in legacy)


def _holder(lock: Path) -> int | None:
    """The live process holding ``lock``, or ``None`` (no lock, unreadable, or its process is gone)."""
    try:
        pid = int(lock.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return None
    try:
        os.kill(pid, 0)  # signal 0: does the process exist
    except ProcessLookupError:
        return None
    except PermissionError:
        return pid  # exists, owned by another user
    return pid


def _lock(directory: Path, out: Path) -> Path:
    """Take ``directory``'s lock for this process (``out``: the name users see in the message)."""
    lock = directory / LOCK
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            pid = _holder(lock)
            if pid is not None:
                raise UserError(f"{out}: in use by process {pid} (lock {lock}); wait for it to end or stop it") from None
            lock.unlink(missing_ok=True)  # stale: its process is gone
            continue
        with os.fdopen(fd, "w") as fh:
            fh.write(f"{os.getpid()}\n")
        return lock
    raise UserError(f"{out}: could not take the lock {lock}")


def _unlock(lock: Path) -> None:
    if _holder(lock) == os.getpid():
        lock.unlink(missing_ok=True)


class RunDir:
    """A claimed run directory. ``path`` is where to write now: a hidden sibling of ``out`` while an
    ``--overwrite`` is pending, ``out`` after :meth:`commit`. Use it as a context manager: leaving
    releases the locks, and on an error before the commit removes the unfinished new run."""

    def __init__(self, out: Path, path: Path, locks: list[Path], existing: bool) -> None:
        self.out, self.path, self._locks, self.existing = out, path, locks, existing

    @property
    def pending(self) -> bool:
        return self.path != self.out

    def commit(self) -> None:
        """The new run holds its first checkpoint: swap it in for the old run (once)."""
        if not self.pending:
            return
        trash = Path(tempfile.mkdtemp(prefix=f".{self.out.name}.old-", dir=self.out.parent))
        os.replace(self.out, trash / "run")
        os.replace(self.path, self.out)
        self.path = self.out
        self._locks = [self.out / LOCK]
        shutil.rmtree(trash)

    def __enter__(self) -> "RunDir":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for lock in self._locks:
            _unlock(lock)
        if exc_type is not None and self.pending:
            shutil.rmtree(self.path, ignore_errors=True)


def _mark(path: Path, kind: str) -> None:
    (path / MARKER).write_text(json.dumps({"neuroarm_run": kind, "pid": os.getpid()}) + "\n")


def _remove_stale_staging(out: Path) -> None:
    """Remove the unfinished new runs of earlier ``--overwrite``s of ``out`` whose process was killed
    before their first checkpoint (marked, and no live lock holder)."""
    for d in out.parent.glob(f".{out.name}.new-*"):
        if d.is_dir() and (d / MARKER).is_file() and _holder(d / LOCK) is None:
            shutil.rmtree(d, ignore_errors=True)


def claim(out: str | Path, kind: str, *, resume: bool, overwrite: bool, legacy: Iterable[str] = ()) -> RunDir:
    """Claim ``out`` for a ``kind`` run (``evolve``, ``pick-place``, ``rl-baseline``, ``sweep``,
    ``reproduce``). A new or empty directory is created and marked; an existing run is locked and
    continued (``resume``) or replaced after commit (``overwrite``); anything else is refused.
    ``RunDir.existing`` says whether ``out`` already held a run that is being continued."""
    shown, out = Path(out), Path(out).resolve()  # resolved: "." and symlinks name the real directory
    if out.exists() and not out.is_dir():
        raise UserError(f"{shown}: exists and is not a directory")
    if out.is_dir() and (pid := _holder(out / LOCK)) is not None:
        raise UserError(f"{shown}: in use by process {pid} (lock {out / LOCK}); wait for it to end or stop it")
    if not out.is_dir() or not any(out.iterdir()):
        out.mkdir(parents=True, exist_ok=True)
        lock = _lock(out, shown)
        _mark(out, kind)
        return RunDir(out, out, [lock], existing=False)
    if not is_run(out, legacy):
        raise UserError(f"{shown}: not a neuroarm run directory (no {MARKER}); nothing was changed there, "
                        f"choose another directory")
    if not (resume or overwrite):
        raise UserError(f"{shown}: run directory exists; pass --resume to continue it or --overwrite to replace it")
    marked = json.loads((out / MARKER).read_text()).get("neuroarm_run") if (out / MARKER).is_file() else None
    if resume and marked not in (None, kind):
        raise UserError(f"{shown}: holds a {marked} run, not a {kind} run; nothing was changed there")
    old_lock = _lock(out, shown)
    if resume:
        return RunDir(out, out, [old_lock], existing=True)
    _remove_stale_staging(out)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.new-", dir=out.parent))
    _mark(staging, kind)
    return RunDir(out, staging, [old_lock, _lock(staging, shown)], existing=False)
