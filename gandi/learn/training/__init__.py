"""The Lightning-style trainer, its callbacks, the TensorBoard logger, checkpoints, seed batches and the module fit."""
