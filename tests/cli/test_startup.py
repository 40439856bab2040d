"""Commands that compute nothing start without JAX (issue 21 part 2: --help, arms, protocols, algos,
targets without --scene); the others import it once.

Each command runs through ``neuroarm.cli.main`` in a fresh interpreter, which then reports the
modules loaded; an in-process check would see JAX imported by other tests.
"""

from __future__ import annotations

import pytest

from cli_probe import probe

@pytest.mark.parametrize("args", [("--help",), ("arms",), ("evolve", "--help"), ("report", "--help"),
                                  ("bench", "--help"), ("targets", "--help")])
def test_listing_and_help_do_not_import_jax(args):
    r = probe(*args)
    assert r["code"] in (0, None), r["err"]
    assert "Usage" in r["out"] or "oscar6" in r["out"]  # the command did its work
    assert r["jax"] is False


@pytest.mark.parametrize("args, shows", [(("protocols",), "arm-reach                arm=ur5           net=12-20-7"),
                                         (("algos", "--n-params", "5"), "cr_fm_nes              popsize=8    sigma0=0.1, "
                                                                        "h_inv=1.043")])
def test_protocols_and_algos_do_not_import_jax(args, shows):
    r = probe(*args)
    assert r["code"] in (0, None), r["err"]
    assert shows in r["out"]  # the listing itself, its sizes and defaults computed without JAX
    assert r["jax"] is False


@pytest.mark.parametrize("args", [("--protocol", "report-obstacles"), ("--arm", "puma560")])
def test_targets_do_not_import_jax(args, tmp_path):
    # report-obstacles: FK and the sphere check of the rejection sampler; --arm: FK of any arm (NumPy twins)
    r = probe("targets", *args, "--n", "20", "--out", str(tmp_path / "t.csv"))
    assert r["code"] in (0, None), r["err"]
    assert len((tmp_path / "t.csv").read_text().splitlines()) == 21
    assert r["jax"] is False


def test_a_command_that_computes_imports_jax(tmp_path):
    # evaluate of a missing run fails as a user error after the command started: JAX was loaded for it
    r = probe("evaluate", str(tmp_path / "missing"))
    assert r["code"] == 2, r["err"]
    assert r["jax"] is True
