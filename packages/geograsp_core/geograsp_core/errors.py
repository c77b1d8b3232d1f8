"""The errors geograsp raises for bad input or configuration: one base, :class:`GeograspError`.

Every module's own error type derives from it (``ScenarioError``, ``KinematicsError``,
``ParameterError``,
...), so that a node or a command catches one class, prints its message (which names the file, key
or
value at fault) and exits with a clear status instead of a traceback. All are ``ValueError``s too.
"""


class GeograspError(ValueError):
    """Bad input or configuration, with a message that names what is wrong and where."""


class ConfigError(GeograspError):
    """A configuration file is missing, malformed or has out-of-range values."""


class ScenarioError(GeograspError):
    """A scenario file is missing or malformed; the message names the file and the key."""


class CliError(GeograspError):
    """Bad command-line input; printed as one line, exit status 2."""
