"""Run ``neuroarm ARGS...`` through ``neuroarm.cli.main`` in a fresh interpreter and report its exit
code and whether JAX got imported (an in-process check would see JAX imported by other tests)."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys

PROBE = """
import json, sys
sys.argv = ["neuroarm", *json.loads(sys.argv[1])]
from neuroarm.cli import main
try:
    main()
except SystemExit as exc:
    code = exc.code
else:
    code = 0
print("\\nPROBE " + json.dumps({"code": code, "jax": "jax" in sys.modules}))
"""


def probe(*args: str, cwd=None, timeout: float = 120) -> dict:
    """``{"code", "jax", "out", "err"}`` of one fresh ``neuroarm`` process."""
    proc = subprocess.run([sys.executable, "-c", PROBE, json.dumps(list(args))], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)
    line = [ln for ln in proc.stdout.splitlines() if ln.startswith("PROBE ")]
    assert line, proc.stdout[-2000:] + proc.stderr[-2000:]
    return {**json.loads(line[-1][6:]), "out": proc.stdout, "err": proc.stderr}


def run_in_process(*args) -> subprocess.CompletedProcess:
    """``neuroarm ARGS...`` in this interpreter, as :func:`neuroarm.cli.main` runs it but for the
    process setup (host devices, signal handlers, compilation cache: the test session's own), with
    its exit code and captured output. It spares a fresh interpreter's JAX import (about 2 s); checks
    of what a fresh process prints or imports use :func:`probe` or a subprocess."""
    from neuroarm.cli import _run_app

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = _run_app([str(a) for a in args])
    return subprocess.CompletedProcess(["neuroarm", *map(str, args)], code, out.getvalue(), err.getvalue())
