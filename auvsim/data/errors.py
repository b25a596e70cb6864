"""The configuration error of dataset generation, in a module of its own so that code which only
checks paths or imports recordings does not load the simulator to name it."""


class ConfigError(ValueError):
    """A configuration that cannot be run; the message names the key."""
