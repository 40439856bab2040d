"""Configuration, protocols, the runner and checkpoints."""
