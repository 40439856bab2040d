"""Scenes (issue 17 part 1): a YAML scene file of static primitives and randomisation rules,
scenarios drawn from it (seeded, rejected where the start pose is hit, the target lies inside a
primitive or no collision-free IK pose reaches it) and the scenario file that holds them.

- :mod:`neuroarm.scenes.schema`: the scene file (``read_scene``), pydantic, docs/scenes.md;
- :mod:`neuroarm.scenes.scenarios`: the scenario file (JSON lines), ``read_scenarios``;
- :mod:`neuroarm.scenes.collision`: links against every primitive (``neuroarm.geometry``);
- :mod:`neuroarm.scenes.generate`: ``generate_scenarios(scene, arm, n, seed)``.
"""
