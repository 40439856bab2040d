"""Side by side, one process: a scene rollout (thesis6, one primitive of each named kind on the path,
obstacle sensors) against a spheres rollout (one sphere at the same place), 19 networks x 200
episodes x 20 steps, best of 7, with and without the safety filter; and the floor alone.

    python tests/data/scene_rollout_ratio.py box cylinder sphere halfspace
"""
import time, sys, numpy as np, jax, jax.numpy as jnp
from neuroarm.arms import get_arm
from neuroarm.tasks import ReachTask, scene as sc
from neuroarm.scenes.scenarios import obstacle_set
from neuroarm.evaluate.rollout import World, rollout
from neuroarm.controllers import MLP


def main(kinds: list[str]) -> None:
    # not at import: pytest's --doctest-modules imports this file in every worker
    arm = get_arm("thesis6")
    prims = {"box": {"kind": "box", "centre": [0.45, 0.0, 0.1], "half_extents": [0.1, 0.2, 0.1], "quat_wxyz": [1, 0, 0, 0]},
             "sphere": {"kind": "sphere", "centre": [0.45, 0.0, 0.1], "radius": 0.1},
             "cylinder": {"kind": "cylinder", "centre": [0.45, 0.0, 0.1], "axis": [0, 0, 1], "radius": 0.1, "half_length": 0.1},
             "capsule": {"kind": "capsule", "p0": [0.45, 0.0, 0.1], "p1": [0.45, 0.1, 0.1], "radius": 0.1},
             "halfspace": {"kind": "halfspace", "point": [0.0, 0.0, 0.0], "normal": [0, 0, 1]}}
    E, P = 200, 19
    rng = np.random.default_rng(0)
    tg = jnp.asarray(rng.uniform(0.2, 0.5, (E, 3)), jnp.float32)
    inputs = ("joints", "target_xy", "relative", "obstacle_sensors")
    def timed(task, **kw):
        mlp = MLP(task.obs_size, (20,), task.action_size)
        theta = jnp.asarray(rng.normal(0, 1, (P, mlp.n_params)), jnp.float32)
        f = lambda: jax.block_until_ready(rollout(task, mlp, theta, tg, **kw).final_distance)
        f()
        best = min((lambda t0: (f(), time.perf_counter() - t0)[1])(time.perf_counter()) for _ in range(7))
        return best
    spheres = jnp.asarray(np.tile([[0.45, 0.0, 0.1, 0.1]], (E, 1, 1)), jnp.float32)
    base = timed(ReachTask(arm, inputs=inputs, n_obstacles=1), obstacles=spheres)
    base_f = timed(ReachTask(arm, inputs=inputs, n_obstacles=1, safety_margin=0.01, mode="delta"), obstacles=spheres)
    print(f"spheres: {base*1e3:.1f} ms; with the filter {base_f*1e3:.1f} ms")
    for kind in kinds:
        scene = sc.from_obstacle_set(obstacle_set([[prims[kind]]] * E))
        t = timed(ReachTask(arm, inputs=inputs, scene_slots=sc.slots_of(scene)), world=World(scene=scene))
        tf = timed(ReachTask(arm, inputs=inputs, scene_slots=sc.slots_of(scene), safety_margin=0.01), world=World(scene=scene))
        print(f"{kind}: {t*1e3:.1f} ms = {t/base:.2f}x spheres; with the filter {tf*1e3:.1f} ms = {tf/base_f:.2f}x")
    fl = timed(ReachTask(arm, inputs=inputs[:3], floor_z=0.0, floor_link_radius=0.0))
    nf = timed(ReachTask(arm, inputs=inputs[:3]))
    print(f"floor only: {fl/nf:.2f}x no floor ({fl*1e3:.1f} vs {nf*1e3:.1f} ms)")


if __name__ == "__main__":
    main(sys.argv[1:] or ["box"])
