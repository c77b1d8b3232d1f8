"""The scenario error type (its own module so the scenario parts can share it without import cycles)."""


class ScenarioError(ValueError):
    """A scenario file is missing or malformed; the message names the file and the key."""
