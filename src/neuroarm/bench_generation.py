"""``neuroarm bench --workload generation-breakdown``: where one generation of a run spends its time (issue 21).

For each protocol (``thesis-multistep``, ``report-obstacles-improved``: CMA-ES, seed 0, the run's own
chunk of ``chunk_evals // popsize`` generations) it times, per generation:

- ``rollout alone``: the jitted objective (population x training set x steps) of one generation
  called by itself, best of ``repeats`` x 10 calls: the reference, the simulation's own cost;
- ``rollout in a scan``: the same rollout repeated for a chunk's length inside one ``lax.scan``;
- ``ask/tell``: a chunk of generations whose objective is a sum of squares, so the optimizer's update
  (sampling, ranking, paths, the lazy factorisation) is all that runs;
- ``device chunk``: the run's own jitted chunk (ask -> rollout -> tell, best-so-far) per generation;
- ``host transfer``: :meth:`VectorSearch.advance` beyond its chunk (device-to-host copy, metric dicts);
- ``metrics file``: one chunk's ``metrics.jsonl`` lines written as the runner writes them;
- ``checkpoint``: one ``checkpoint.npz`` (each row: per checkpoint, and spread over the generations
  between two checkpoints at ``checkpoint_every_s``);
- ``run loop``: a real :func:`run_evolution`'s wall time per generation from its ``metrics.jsonl``
  (the first chunk, which compiles, left out).

``x rollout`` divides each row by the rollout alone; the workload's ``ratio`` is rollout alone /
run loop (the share of a generation that is simulation; issue 21's goal: >= 0.5).
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.experiments.config import EvolveConfig
from neuroarm.experiments.minimize import generation_step
from neuroarm.experiments.objectives import make_objective
from neuroarm.experiments.rundir import write_checkpoint
from neuroarm.experiments.runner import run_evolution
from neuroarm.experiments.setup import build
from neuroarm.experiments.vector_search import VectorSearch

PROTOCOLS = {"thesis-multistep": 8, "report-obstacles-improved": 3}  # protocol -> chunks of the timed run loop
PARTS = ("rollout alone", "rollout in a scan", "ask/tell", "device chunk", "host transfer", "metrics file",
         "checkpoint (each)", "checkpoint (spread)", "run loop")


def best_time(fn, repeats: int) -> float:
    """Best wall time of ``fn()`` over ``repeats`` calls, after one warm-up (compilation) call."""
    fn()
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _scan_rollout(objective, length: int):
    """Jitted ``x -> x'``: ``length`` rollouts in one scan, each on candidates nudged by the last costs
    (a data dependency, so XLA cannot hoist the rollout out of the loop)."""
    def body(x, _):
        cost = objective(x)
        return x + 1e-9 * cost[:, None], None
    return jax.jit(lambda x: jax.lax.scan(body, x, None, length=length)[0])


def _scan_optimizer(setup, length: int):
    """Jitted ``carry -> carry``: ``length`` generations of ask/tell on a sum of squares (no rollout)."""
    generation = generation_step(setup.optimizer, setup.opt_params, lambda x: jnp.sum(x * x, axis=1))
    return jax.jit(lambda c: jax.lax.scan(lambda c, _: (generation(c)[0], None), c, None, length=length)[0])


def _device_rows(setup, search: VectorSearch, repeats: int) -> dict[str, float]:
    """Seconds per generation of the jitted parts."""
    L = search.chunk_gens
    objective, _ = make_objective(setup, setup.optimizer.popsize)
    x, _ = setup.optimizer.ask(jax.random.PRNGKey(1), search.carry[1], setup.opt_params)
    alone = jax.jit(objective)
    scan_r, scan_o = _scan_rollout(objective, L), _scan_optimizer(setup, L)
    carry = search.carry
    return {
        "rollout alone": best_time(lambda: alone(x).block_until_ready(), 10 * repeats),
        "rollout in a scan": best_time(lambda: scan_r(x).block_until_ready(), repeats) / L,
        "ask/tell": best_time(lambda: jax.block_until_ready(scan_o(carry)), repeats) / L,
        "device chunk": best_time(lambda: jax.block_until_ready(search._chunk(carry, jnp.int32(0), L)), repeats) / L,
    }


def _host_rows(search: VectorSearch, config: EvolveConfig, chunk_s: float, repeats: int) -> dict[str, float]:
    """Seconds per generation of what the runner does on the host around a chunk; ``chunk_s``: the
    device chunk's seconds per generation (subtracted from :meth:`VectorSearch.advance`)."""
    L, lam = search.chunk_gens, search.popsize
    start = search.carry

    def advance():
        search.carry = start
        return search.advance(0)

    host = max(0.0, best_time(advance, repeats) / L - chunk_s)
    lines = advance()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp)
        with (path / "metrics.jsonl").open("a") as fh:
            def write_metrics():
                for k, stats in enumerate(lines):
                    fh.write(json.dumps({"generation": k + 1, "evals": (k + 1) * lam, **stats, "wall_s": 0.0}) + "\n")
                fh.flush()
            metrics = best_time(write_metrics, repeats) / L
        ckpt = best_time(lambda: write_checkpoint(path, L, search.snapshot(), 1.0, config), repeats)
    gens_between = L * max(1, math.ceil(config.checkpoint_every_s / (L * chunk_s)))
    return {"host transfer": host, "metrics file": metrics, "checkpoint (each)": ckpt,
            "checkpoint (spread)": ckpt / gens_between}


def _loop_row(config: EvolveConfig, chunks: int, chunk_gens: int, popsize: int) -> float:
    """Seconds per generation of a real run's loop (metrics.jsonl wall_s after the first chunk)."""
    config = config.model_copy(update={"evals": (chunks + 1) * chunk_gens * popsize})
    with tempfile.TemporaryDirectory() as tmp:
        run_evolution(config, Path(tmp) / "run", progress=False)
        walls = [json.loads(line)["wall_s"] for line in (Path(tmp) / "run" / "metrics.jsonl").read_text().splitlines()]
    return (walls[-1] - walls[chunk_gens - 1]) / (len(walls) - chunk_gens)


def breakdown(protocol: str, loop_chunks: int, repeats: int = 3, chunk_evals: int = 2000) -> list[dict]:
    """Rows ``{protocol, shape, part, ms_per_generation, x_rollout}`` of one protocol's generation
    (``loop_chunks``: chunks of the timed run loop after its first; ``chunk_evals``: the run's)."""
    config = EvolveConfig(protocol=protocol, seed=0, chunk_evals=chunk_evals)
    setup = build(config)
    search = VectorSearch(setup, config)
    sec = _device_rows(setup, search, repeats)
    sec.update(_host_rows(search, config, sec["device chunk"], repeats))
    sec["run loop"] = _loop_row(config, loop_chunks, search.chunk_gens, search.popsize)
    ref = sec["rollout alone"]
    shape = (f"{setup.optimizer.popsize} x {len(setup.train_targets)} x {setup.task.n_steps}, "
             f"{search.chunk_gens} generations per chunk")
    return [{"protocol": protocol, "shape": shape, "part": part, "ms_per_generation": 1e3 * s, "x_rollout": s / ref}
            for part, s in sec.items()]


def generation_breakdown(repeats: int = 3) -> dict:
    """The workload's result: every protocol's rows; ``value``/``ratio`` from ``thesis-multistep``."""
    rows = [row for name, chunks in PROTOCOLS.items() for row in breakdown(name, chunks, repeats)]
    thesis = {r["part"]: r["ms_per_generation"] for r in rows if r["protocol"] == "thesis-multistep"}
    return {"workload": "generation-breakdown", "metric": "run_loop_ms_per_generation", "value": thesis["run loop"],
            "baseline": "rollout-alone", "baseline_value": thesis["rollout alone"],
            "ratio": thesis["rollout alone"] / thesis["run loop"], "rows": rows}


def format_rows(rows: list[dict]) -> str:
    """The breakdown as a plain-text table (one block per protocol)."""
    out = []
    for protocol in dict.fromkeys(r["protocol"] for r in rows):
        mine = [r for r in rows if r["protocol"] == protocol]
        out.append(f"{protocol} ({mine[0]['shape']})")
        out += [f"  {r['part']:22s} {r['ms_per_generation']:9.3f} ms  {r['x_rollout']:7.2f} x rollout" for r in mine]
    return "\n".join(out)
