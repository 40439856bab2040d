import os
import sys

import pytest

# Tests run on one XLA host device unless the caller chose otherwise (pytest-xdist already
# spreads tests over the cores); the multi-device path has its own test in a subprocess.
os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=1")
sys.path.insert(0, os.path.dirname(__file__))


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
