"""Run ``neuroarm ARGS...`` through ``neuroarm.cli.main`` in a fresh interpreter and report its exit
code and whether JAX got imported (an in-process check would see JAX imported by other tests)."""

from __future__ import annotations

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
