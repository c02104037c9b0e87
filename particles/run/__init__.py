"""The run layer: a configured simulation (warm-up, sampling, checkpoints) and its results."""
