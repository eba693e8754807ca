"""Errors that name what the user got wrong."""


class ConfigError(ValueError):
    """A configuration value is invalid; the message names the key."""


class CheckpointError(RuntimeError):
    """A checkpoint file is truncated, corrupt or not one of ours; the message names the file."""
