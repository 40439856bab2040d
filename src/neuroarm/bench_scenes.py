"""``neuroarm bench --workload scenes``: one controller episode against one OMPL query, same scenarios.

For each shipped scene (``examples/scenes/table-boxes.yaml``, ``shelf.yaml``; looked up under the
working directory, then the source checkout) it draws ``N_SCENARIOS`` scenarios for the UR5
(seed ``SEED``, as ``neuroarm targets --scene`` does) and times, side by side in one process:

- ours: a 30-step episode of a network controller (MLP, random weights: the cost of an episode
  does not depend on them, the fixed-length scan runs every step) behind the safety filter, jitted,
  compile excluded; ``per_episode_batched_s`` = one rollout of all N scenarios / N (best of
  ``repeats``), ``per_episode_single_s`` = one rollout of one scenario (best of ``repeats``, over
  the scenarios in turn).
- the baseline: one OMPL RRT-Connect query per scenario (:mod:`neuroarm.baselines.ompl_planner`:
  solve + simplify, our check compiled beforehand), ``planning_s`` per query (mean and median).

``controller_world`` names what the controller's task sees: ``scene-task``, scene-reach's residual
Cartesian controller (its inputs, base step, DLS to joint deltas, safety filter with its halvings:
the protocol's own settings; since 582cfcd the ``straight-clear`` base and 3 halvings, before it the
cylindrical base of ``report-obstacles-improved`` without halvings) on the UR5 in a task with the
scenario's primitives (every kind, floor and table included) and self-collision
(:mod:`neuroarm.tasks.scene`, db318d3), its nearest primitive in ``obstacle_relative``. (Before
db318d3 the workload timed a ``spheres-stand-in``: the random boxes as bounding spheres, static
primitives left out.)

Both sides model every link as a capsule of the scene's ``link_radius`` (the arm's own capsules
dropped), as the scenario generator admits scenarios: with the UR5's own capsules (24a8845) the
shelf floor 4 cm below the base meets link 0 (radius 6 cm) in every start pose.

``ratio`` = OMPL seconds per query / our seconds per single unbatched episode (higher: ours faster).
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from neuroarm.arms import get_arm
from neuroarm.baselines.ompl_planner import SceneChecker, run_query, scenario_obstacles, summary, uniform_links
from neuroarm.bench_generation import best_time
from neuroarm.controllers.mlp import MLP
from neuroarm.evaluate.rollout import World, rollout
from neuroarm.experiments.protocol_table import PROTOCOL_SPECS
from neuroarm.experiments.scene_setup import shipped_scene
from neuroarm.scenes.generate import generate_scenarios
from neuroarm.scenes.scenarios import as_arrays
from neuroarm.scenes.mount import in_arm_frame
from neuroarm.scenes.schema import read_scene
from neuroarm.tasks import scene as scene_core
from neuroarm.tasks.reach import ReachTask

SCENES = ("table-boxes", "shelf")
ARM = "ur5"
N_SCENARIOS = 8
SEED = 0
N_STEPS = 30
OMPL_TIME_LIMIT_S = 5.0


def scene_task(arm, scene: dict, link_radius: float, approach=None) -> ReachTask:
    """scene-reach's controller on ``arm`` in a task with the primitives of ``scene``
    (:func:`neuroarm.tasks.scene.from_obstacle_set`), self-collision (module docstring) and the scene
    file's approach direction in the arm's base frame (``approach``, None: none)."""
    p = PROTOCOL_SPECS["scene-reach"]
    return ReachTask(arm, N_STEPS, math.radians(p.max_delta_deg), p.inputs, mode=p.mode, residual=p.residual,
                     residual_base=p.residual_base, max_cartesian=p.max_cartesian, safety_margin=p.safety_margin,
                     filter_retries=p.filter_retries, filter_slide=p.filter_slide, filter_links=p.filter_links,
                     link_radius=link_radius,
                     scene_slots=scene_core.slots_of(scene), self_collision=True, approach=approach)


def controller_times(scenarios, arm, repeats: int, link_radius: float, approach=None) -> dict:
    """Per-episode wall time of the scene-task controller, batched over all scenarios and single."""
    _, obstacles = as_arrays(scenarios)
    scene = scene_core.from_obstacle_set(obstacles)  # kind -> episode-first arrays
    task = scene_task(arm, scene, link_radius, approach)
    mlp = MLP(task.obs_size, (20,), task.action_size)
    theta = jax.random.normal(jax.random.PRNGKey(0), (1, mlp.n_params)) * 0.5
    targets = jnp.asarray([s.target for s in scenarios], jnp.float32)
    one = lambda i: {k: {n: a[i:i + 1] for n, a in v.items()} for k, v in scene.items()}  # noqa: E731
    run = lambda t, sc: rollout(task, mlp, theta, t, world=World(scene=sc))  # noqa: E731
    run(targets, scene).final_distance.block_until_ready()
    run(targets[:1], one(0)).final_distance.block_until_ready()  # compile both shapes before timing
    batched = best_time(lambda: run(targets, scene).final_distance.block_until_ready(), repeats) / len(scenarios)
    singles = [best_time(lambda i=i: run(targets[i:i + 1], one(i)).final_distance.block_until_ready(), repeats)
               for i in range(len(scenarios))]
    ep = run(targets, scene)
    return {"controller_world": "scene-task", "per_episode_batched_s": batched,
            "per_episode_single_s": float(np.median(singles)), "episode_steps": N_STEPS,
            "controller": f"MLP {task.obs_size}-20-{task.action_size} (random weights) + {task.residual_base} base step + "
                          f"safety filter {task.safety_margin * 100:g} cm, {task.filter_retries} halvings",
            "random_net_collisions": int(np.asarray(ep.collided).sum())}


def ompl_times(scenarios, arm, link_radius: float) -> dict:
    """One OMPL query per scenario (the check compiled first); planning time per query and outcome."""
    _, obstacles = as_arrays(scenarios)
    rows = []
    for i, sc in enumerate(scenarios):
        checker = SceneChecker(arm, scenario_obstacles(obstacles, i), link_radius)
        if i == 0:
            checker.warm_up()
        rows.append(run_query(arm, checker, sc, OMPL_TIME_LIMIT_S, 1 + i))
    s = summary(rows)
    return {"planning_s_mean": s["planning_s_mean"], "planning_s_median": s["planning_s_median"],
            "check_share": s["check_share"], "success_rate": s["success_rate"],
            "success_rate_budget": s["success_rate_budget"], "steps_mean": s["steps_mean"]}


def bench_scenes(repeats: int = 3) -> dict:
    """The workload (module docstring): per scene, ours and OMPL's seconds; the ratio of the means."""
    arm = uniform_links(get_arm(ARM))  # docstring: uniform capsules
    per_scene = {}
    for name in SCENES:
        scene = read_scene(shipped_scene(name))
        scenarios, _ = generate_scenarios(scene, arm, N_SCENARIOS, SEED)
        ours = controller_times(scenarios, arm, repeats, scene.link_radius, in_arm_frame(scene, ARM).target.approach_unit())
        base = ompl_times(scenarios, arm, scene.link_radius)
        per_scene[name] = {**ours, **{f"ompl_{k}": v for k, v in base.items()},
                           "ratio": base["planning_s_mean"] / ours["per_episode_single_s"]}
    single = float(np.mean([r["per_episode_single_s"] for r in per_scene.values()]))
    ompl = float(np.mean([r["ompl_planning_s_mean"] for r in per_scene.values()]))
    return {"workload": "scenes", "metric": "seconds_per_episode", "value": single,
            "baseline": "ompl-rrt-connect-per-query", "baseline_value": ompl, "ratio": ompl / single,
            "arm": ARM, "links": "uniform capsules of the scene's link_radius", "n_scenarios": N_SCENARIOS, "seed": SEED, "scenes": per_scene}
