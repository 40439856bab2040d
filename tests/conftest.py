import os
import shutil
import sys
import tempfile

import pytest

# Tests run on one XLA host device unless the caller chose otherwise (pytest-xdist already
# spreads tests over the cores); the multi-device path has its own test in a subprocess.
os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")
sys.path.insert(0, os.path.dirname(__file__))

# One compilation cache for the whole session, started empty (as on a clean CI machine) and
# shared by the xdist workers and the CLI subprocesses, which inherit the variable: tests build
# the same tasks again and again, and a program compiled once loads in a fraction of its compile
# time. The tests never write into the user's ~/.cache. NEUROARM_JAX_CACHE set by the caller
# (``off`` included) is kept.
if "NEUROARM_JAX_CACHE" not in os.environ:
    _CACHE = tempfile.mkdtemp(prefix="neuroarm-test-jax-")
    os.environ["NEUROARM_JAX_CACHE"] = _CACHE
else:
    _CACHE = None

from neuroarm._platform import enable_compilation_cache  # noqa: E402

enable_compilation_cache()


def pytest_unconfigure(config):
    if _CACHE is not None and not hasattr(config, "workerinput"):  # the process that made it
        shutil.rmtree(_CACHE, ignore_errors=True)


@pytest.fixture(scope="session")
def toy_run(tmp_path_factory):
    """A finished tiny toy-reach run (300 evaluations, no report), trained in-process. Modules
    that define their own ``toy_run`` (other budgets, or through the CLI) override this one."""
    from neuroarm.experiments.config import make_config
    from neuroarm.experiments.runner import run_evolution

    out = tmp_path_factory.mktemp("toy") / "run"
    cfg = make_config({"protocol": "toy-reach", "evals": 300, "popsize": 10, "sigma0": 0.5, "seed": 0, "chunk_evals": 300})
    run_evolution(cfg, out, progress=False)
    return out
