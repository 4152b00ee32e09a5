"""The errors a user's input can cause: one base, so the command line has one error path.

Each message names the field, argument, file row or leg at fault, the value given and what is
allowed; the command line prints it without a traceback and exits with status 2.
"""

__all__ = ["ConfigError", "InputError", "UnreachablePoseError"]


class InputError(ValueError):
    """Input that hexjax cannot take: a config value, an argument, a file, a pose."""


class ConfigError(InputError):
    """A config value outside what is allowed; the message names field, value and range."""


class UnreachablePoseError(InputError):
    """A pose that one or more legs cannot reach; names the legs (1-based) and margins."""
