"""The error every ``geograsp`` subcommand raises for bad input (its own module, so that plugins in other
packages and ``python -m geograsp_controller.cli`` share one class)."""


class CliError(ValueError):
    """Bad command-line input; printed as one line, exit status 2."""
