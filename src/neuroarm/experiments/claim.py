"""Claiming a run directory before writing into it: a marker, a lock, replacement only after commit.

Every command that writes a run directory (``evolve``, pick-and-place, ``rl-baseline``, ``sweep``,
``reproduce``) goes through :func:`claim`, so a mistyped ``--out`` never costs data:

- ``neuroarm-run.json`` marks a directory as a neuroarm run when it is created; ``--resume`` and
  ``--overwrite`` act only on a marked directory (or an older run's own files, ``legacy``); any
  other non-empty directory is refused, with nothing written.
- ``.neuroarm.lock`` holds the writer's process id and start time (``/proc/PID/stat``): a second
  writer is refused and named; a lock whose process is gone (a SIGKILLed run), or whose process id
  now belongs to a process started at another time (pid reuse), is taken over.
- ``--overwrite`` builds the new run in a hidden sibling and swaps it in at :meth:`RunDir.commit`
  (the new run's first checkpoint); a new run that fails before it leaves the old one as it was.
- An ``--out`` that cannot be written (read-only, under a file, a name too long) is a one-line
  UserError, and a directory this claim created is removed again.
"""

from __future__ import annotations

import json
import os
import secrets
import shutil
from collections.abc import Iterable
from pathlib import Path

from neuroarm.errors import UserError

MARKER = "neuroarm-run.json"
LOCK = ".neuroarm.lock"


def is_run(path: Path, legacy: Iterable[str] = ()) -> bool:
    """Whether ``path`` is a neuroarm run directory: its marker, or one of an older run's files."""
    return (path / MARKER).is_file() or any((path / name).exists() for name in legacy)


def start_time(pid: int) -> int | None:
    """When process ``pid`` started, in clock ticks after boot (field 22 of ``/proc/PID/stat``), or
    ``None`` where there is no such file (no procfs, or no such process)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    try:  # the command name (field 2) may hold spaces and parentheses: count from the last ')'
        return int(stat[stat.rindex(")") + 2:].split()[19])
    except (ValueError, IndexError):
        return None


def _holder(lock: Path) -> int | None:
    """The live process holding ``lock``, or ``None`` (no lock, unreadable, its process is gone, or
    its process id was reused: the recorded start time is not the running process's)."""
    try:
        fields = lock.read_text().split()
        pid = int(fields[0])
        started = int(fields[1]) if len(fields) > 1 else None  # locks of older neuroarm: the pid alone
    except (OSError, ValueError, IndexError):
        return None
    try:
        os.kill(pid, 0)  # signal 0: does the process exist
    except ProcessLookupError:
        return None
    except PermissionError:
        pass  # exists, owned by another user
    now = start_time(pid)
    if started is not None and now is not None and now != started:
        return None  # another process has that id now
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
            started = start_time(os.getpid())
            fh.write(f"{os.getpid()}\n" if started is None else f"{os.getpid()} {started}\n")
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
        self._alias: Path | None = None

    @property
    def pending(self) -> bool:
        return self.path != self.out

    def commit(self) -> None:
        """The new run holds its first checkpoint: swap it in for the old run (once)."""
        if not self.pending:
            return
        trash = make_temp_dir(self.out.parent, f".{self.out.name}.old-")
        os.replace(self.out, trash / "run")
        os.replace(self.path, self.out)
        # the staging name stays a link to the run until the claim ends: a writer that reopens its
        # file by name (TensorBoard's event writer appends by path) keeps writing into the run
        os.symlink(self.out.name, self.path)
        self._alias, self.path = self.path, self.out
        self._locks = [self.out / LOCK]
        shutil.rmtree(trash)

    def __enter__(self) -> "RunDir":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        for lock in self._locks:
            _unlock(lock)
        if self._alias is not None:
            self._alias.unlink(missing_ok=True)
        if exc_type is not None and self.pending:
            shutil.rmtree(self.path, ignore_errors=True)


def make_temp_dir(parent: Path, prefix: str) -> Path:
    """A new, empty directory in ``parent`` named ``prefix`` + random hex, with mode 0777 less the
    umask like any ``mkdir`` (``tempfile.mkdtemp`` gives 0700, which a run renamed into place would keep)."""
    while True:
        path = parent / f"{prefix}{secrets.token_hex(4)}"
        try:
            path.mkdir()
            return path
        except FileExistsError:
            continue


def _mark(path: Path, kind: str) -> None:
    (path / MARKER).write_text(json.dumps({"neuroarm_run": kind, "pid": os.getpid()}) + "\n")


def _remove_stale_staging(out: Path) -> None:
    """Remove the unfinished new runs of earlier ``--overwrite``s of ``out`` whose process was killed
    before their first checkpoint (marked, and no live lock holder), and the links to ``out`` left by
    killed processes after their swap."""
    for d in out.parent.glob(f".{out.name}.new-*"):
        if d.is_symlink():  # we hold the lock of ``out`` now: the process that made the link is gone
            d.unlink()
        elif d.is_dir() and (d / MARKER).is_file() and _holder(d / LOCK) is None:
            shutil.rmtree(d, ignore_errors=True)


def claim(out: str | Path, kind: str, *, resume: bool, overwrite: bool, legacy: Iterable[str] = ()) -> RunDir:
    """Claim ``out`` for a ``kind`` run (``evolve``, ``pick-place``, ``rl-baseline``, ``sweep``,
    ``reproduce``). A new or empty directory is created and marked; an existing run is locked and
    continued (``resume``) or replaced after commit (``overwrite``); anything else is refused.
    ``RunDir.existing`` says whether ``out`` already held a run that is being continued."""
    shown = Path(out)
    try:
        out = Path(out).resolve()  # resolved: "." and symlinks name the real directory
    except (OSError, RuntimeError) as exc:  # a symlink loop, a name too long
        raise UserError(f"{shown}: not a usable --out ({exc})") from None
    made: list[Path] = []  # directories this claim creates, removed again on failure
    taken: list[Path] = []
    try:
        made += [p for p in [out, *out.parents] if not p.exists()]
        return _claim(shown, out, kind, resume, overwrite, legacy, taken)
    except OSError as exc:
        for lock in taken:
            _unlock(lock)
        for p in made:  # deepest first; only directories this claim created and left empty
            if p.is_dir() and not any(p.iterdir()):
                p.rmdir()
        raise UserError(f"{shown}: cannot write the run directory there ({exc.strerror or exc})") from None


def _claim(shown: Path, out: Path, kind: str, resume: bool, overwrite: bool, legacy: Iterable[str],
           taken: list[Path]) -> RunDir:
    if out.exists() and not out.is_dir():
        raise UserError(f"{shown}: exists and is not a directory")
    if out.is_dir() and (pid := _holder(out / LOCK)) is not None:
        raise UserError(f"{shown}: in use by process {pid} (lock {out / LOCK}); wait for it to end or stop it")
    if not out.is_dir() or not any(out.iterdir()):
        out.mkdir(parents=True, exist_ok=True)
        lock = _lock(out, shown)
        taken.append(lock)
        _mark(out, kind)
        return RunDir(out, out, [lock], existing=False)
    if not is_run(out, legacy):
        raise UserError(f"{shown}: not a neuroarm run directory (no {MARKER}); nothing was changed there, "
                        f"choose another directory")
    if not (resume or overwrite):
        raise UserError(f"{shown}: run directory exists; pass --resume to continue it or --overwrite to replace it")
    try:
        marked = json.loads((out / MARKER).read_text()).get("neuroarm_run") if (out / MARKER).is_file() else None
    except (ValueError, AttributeError):  # not JSON, or not an object
        raise UserError(f"{shown}: {MARKER} is not a neuroarm run marker; nothing was changed there") from None
    if resume and marked not in (None, kind):
        raise UserError(f"{shown}: holds a {marked} run, not a {kind} run; nothing was changed there")
    old_lock = _lock(out, shown)
    taken.append(old_lock)
    if resume:
        return RunDir(out, out, [old_lock], existing=True)
    _remove_stale_staging(out)
    staging = make_temp_dir(out.parent, f".{out.name}.new-")
    try:
        _mark(staging, kind)
        return RunDir(out, staging, [old_lock, _lock(staging, shown)], existing=False)
    except OSError:
        shutil.rmtree(staging, ignore_errors=True)
        raise
