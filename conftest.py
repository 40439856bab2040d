"""Doctest collection of src/ (``pytest src``): skip modules whose optional dependency is missing."""

import importlib.util

collect_ignore = []
if importlib.util.find_spec("stable_baselines3") is None:  # the optional extra [rl]
    collect_ignore.append("src/neuroarm/rl/sb3.py")
