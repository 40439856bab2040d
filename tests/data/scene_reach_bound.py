"""How many scenarios of a scenario file can an episode of scene-reach reach at all? Not a test: run it
by hand (docs/results.md, "How many scenarios 30 steps can reach").

    python tests/data/scene_reach_bound.py ARM TEST.jsonl OUT.json [RUN]
    python tests/data/scene_reach_bound.py --pace RUN    # how RUN's test episodes close in over their steps

An episode moves each joint at most ``max_delta`` per step for ``n_steps`` steps (5 degrees x 30 on
scene-reach), so it can end only at a pose within ``n_steps x max_delta`` of the start pose on every
joint (Chebyshev distance). A scenario whose every collision-free pose at the target lies farther than
that is out of reach for any controller that runs the episode, whatever its path.

For each scenario this searches for the collision-free IK pose nearest the start on the largest joint:
damped least squares on the tool position (:func:`neuroarm.baselines.ik.ik_restarts`) from 48 starts: the
start pose, the scenario's stored ``ik_pose_rad``, 13 poses near the start (normal, 0.3 rad; 14 without RUN),
16 farther (0.8 rad) and 16 either uniform in the joint limits or, with RUN, the final poses of RUN's successful
test episodes (any scenario's: poses a controller found, as seeds for the search; with RUN, restart 2 is
where RUN's network ended in this scenario, a pose an episode reached). Each solution is
then pulled toward the start in the null space of the tool's position Jacobian (gradient of the
8-norm of q - start, 0.01 rad a step, each step followed by a Gauss-Newton return to the target),
300 steps; every 10th iterate is a candidate too. A candidate counts when it is within 1 cm of the
target and every link clears every primitive and every other checked link (signed distance >= 0).

The search can miss a nearer pose, so "no pose found within the budget" is an estimate of
"out of reach", not a proof; with RUN the script counts the network's successes it calls out of reach
(each one a miss of the search).
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

R = 48  # restarts per scenario
PULL_STEPS, EVERY, PULL = 300, 10, 0.01


def main(arm_name: str, path: str, out: str, run: str | None = None) -> dict:
    import jax
    import jax.numpy as jnp
    import numpy as np

    from neuroarm.arms import get_arm
    from neuroarm.arms.kinematics import tool_position
    from neuroarm.baselines.ik import ik_restarts
    from neuroarm.experiments.protocols import PROTOCOLS
    from neuroarm.scenes.collision import link_clearances
    from neuroarm.scenes.scenarios import as_arrays, read_scenario_file

    arm = get_arm(arm_name)
    task = PROTOCOLS["scene-reach"].make_task(arm)
    budget = task.n_steps * task.max_delta
    header, scenarios = read_scenario_file(path)
    targets = np.array([s.target for s in scenarios])
    n, nj = len(targets), arm.n_joints
    start = np.asarray(task.start_pose, np.float64)
    lo, hi = np.asarray(arm.lower, np.float64), np.asarray(arm.upper, np.float64)
    rng = np.random.default_rng(0)
    starts = np.empty((n, R, nj))
    for k in range(R):
        if k < 16:
            s = start + rng.normal(0.0, 0.3, (n, nj))
        elif k < 32:
            s = start + rng.normal(0.0, 0.8, (n, nj))
        else:
            s = rng.uniform(lo, hi, (n, nj))
        starts[:, k] = np.clip(s, lo, hi)
    success = None
    if run is not None:
        ev = np.load(Path(run) / "evaluation.npz")
        if ev["test_targets"].shape != (n, 3) or not np.allclose(ev["test_targets"], targets, atol=1e-6):
            raise SystemExit(f"{run}: its test targets are not those of {path}")
        success = (ev["test_final_distance"] <= 0.01) & ~ev["test_collided"]
        final = np.asarray(ev["test_qs"], np.float64)[-1]  # (steps + 1, E, J): the final poses
        library = final[success]
        for k in range(32, R):
            starts[:, k] = library[rng.integers(0, len(library), n)]
        starts[:, 2] = final  # where the network ended in this scenario: a pose the episode reached
    starts[:, 1] = np.array([s.ik_pose_rad for s in scenarios])  # restart 0 is the start pose
    qs, pe, _ = ik_restarts(arm, targets, q0=start, restarts=R, position_only=True, starts=starts)

    fk = lambda q: tool_position(arm, q)  # noqa: E731
    jac = jax.jacfwd(fk)
    active = jnp.asarray(np.asarray(arm.active, bool))
    s32, lo32, hi32 = (jnp.asarray(x, jnp.float32) for x in (start, lo, hi))

    def pull(q, target):
        def one(q, _):
            d = q - s32
            g = jnp.abs(d) ** 7 * jnp.sign(d)
            g = g / (jnp.linalg.norm(g) + 1e-9)
            jm = jac(q) * active
            pinv = jnp.linalg.pinv(jm)
            q = q - PULL * ((jnp.eye(nj) - pinv @ jm) @ g)
            q = jnp.clip(q + pinv @ (target - fk(q)), lo32, hi32)
            return q, None

        def block(q, _):
            q, _ = jax.lax.scan(one, q, None, length=EVERY)
            return q, q

        return jax.lax.scan(block, q, None, length=PULL_STEPS // EVERY)[1]

    pulled = jax.jit(jax.vmap(pull))(jnp.asarray(qs.reshape(n * R, nj), jnp.float32),
                                     jnp.asarray(np.repeat(targets, R, 0), jnp.float32))
    m = PULL_STEPS // EVERY
    pulled = np.asarray(pulled, np.float64).reshape(n, R, m, nj).reshape(n, R * m, nj)
    pulled_err = np.linalg.norm(np.asarray(jax.vmap(fk)(jnp.asarray(pulled.reshape(-1, nj), jnp.float32)),
                                           np.float64).reshape(n, R * m, 3) - targets[:, None], axis=-1)

    def clearance(poses):
        k = poses.shape[1]
        gaps = np.empty((n, k))
        for a in range(0, n, 50):
            b = min(n, a + 50)
            obstacles = as_arrays([s for s in scenarios[a:b] for _ in range(k)])[1]
            per = link_clearances(arm, poses[a:b].reshape(-1, nj), obstacles, header.link_radius)
            gaps[a:b] = np.min(np.stack([v.min(axis=0) for v in per.values()]), axis=0).reshape(b - a, k)
        return gaps

    def nearest(poses, err):  # each scenario's nearest candidate: (distance (n,), pose (n, J))
        ok = (err <= 0.01) & (clearance(poses) >= 0.0)
        d = np.where(ok, np.abs(poses - start).max(-1), np.inf)
        return d.min(axis=1), poses[np.arange(n), d.argmin(axis=1)]

    raw, raw_pose = nearest(qs, pe)
    best, pose = nearest(pulled, pulled_err)
    pose = np.where((raw < best)[:, None], raw_pose, pose)
    best = np.minimum(raw, best)
    deg = np.degrees(best)
    result = {"arm": arm_name, "scenarios": str(path), "n": n, "budget_deg": math.degrees(budget),
              "restarts": R, "run": run, "no_pose_found": int(np.isinf(best).sum()),
              "out_of_reach": float(np.mean(best > budget + 1e-9)),
              "out_of_reach_raw_ik": float(np.mean(raw > budget + 1e-9)),
              "median_nearest_deg": float(np.median(deg[np.isfinite(deg)])),
              "nearest_deg": [round(float(x), 3) for x in deg],
              "nearest_pose_rad": [[round(float(x), 5) for x in p] for p in pose]}
    far = best > budget + 1e-9
    # which joint would have to turn farthest, in the scenarios out of reach (joint index: count)
    result["out_of_reach_by_joint"] = {int(j): int(c) for j, c in zip(*np.unique(np.abs(pose - start)[far].argmax(-1),
                                                                                return_counts=True))}
    if success is not None:
        result["network_success"] = float(success.mean())
        result["network_successes_called_out_of_reach"] = int((success & far).sum())
        result["network_failures_out_of_reach"] = int((~success & far).sum())
        result["network_failures"] = int((~success).sum())
        result["bound_on_success"] = float(1.0 - np.mean(far & ~success))
    Path(out).write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: v for k, v in result.items() if not k.startswith("nearest_")}), flush=True)
    return result


def pace(run: str) -> dict:
    """From RUN's ``evaluation.npz``: its failures' median distance after 10 / 20 / 25 / 30 steps, how many
    of them were still closing in by more than 1 cm over their last 10 steps, and the step at which its
    successes first came within 1 cm (median, 90th percentile)."""
    import numpy as np

    ev = np.load(Path(run) / "evaluation.npz")
    success = (ev["test_final_distance"] <= 0.01) & ~ev["test_collided"]
    dist = np.linalg.norm(ev["test_tools"] - ev["test_targets"][None], axis=-1)  # (steps + 1, E)
    fail = ~success
    first = np.argmax(dist[:, success] <= 0.01, axis=0)
    out = {"run": run, "failures": int(fail.sum()),
           "failures_median_distance_cm_after": {k: round(float(np.median(dist[k, fail])) * 100, 1) for k in (10, 20, 25, 30)},
           "failures_closing_over_1cm_in_last_10": int((dist[-11, fail] - dist[-1, fail] > 0.01).sum()),
           "successes_first_within_1cm_median": float(np.median(first)),
           "successes_first_within_1cm_p90": float(np.percentile(first, 90))}
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--pace":
        pace(sys.argv[2])
    elif len(sys.argv) in (4, 5):
        main(*sys.argv[1:])
    else:
        raise SystemExit(__doc__.split("\n\n")[1])
