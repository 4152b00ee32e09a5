"""The errors a user's input can cause: one base, so the command line has one error path.

Each message names the field, argument, file row or leg at fault, the value given and what is
allowed; the command line prints it without a traceback and exits with status 2. A value is
rendered into a message by `quoted` (or `clipped`, for text shown as it is), so that a huge
value (a multi-megabyte list, an expanded YAML alias) costs a line, not megabytes.
"""

import reprlib
from typing import Any

__all__ = ["QUOTE_LIMIT", "ConfigError", "InputError", "UnreachablePoseError", "clipped", "quoted"]

QUOTE_LIMIT = 200  # characters of a value that a message quotes, at most (and "…")

_REPR = reprlib.Repr()  # a bounded repr: it never renders more than a few hundred characters
_REPR.maxstring = _REPR.maxother = _REPR.maxlong = QUOTE_LIMIT
_REPR.maxlist = _REPR.maxtuple = _REPR.maxdict = _REPR.maxset = 20
_REPR.maxlevel = 4


class InputError(ValueError):
    """Input that hexjax cannot take: a config value, an argument, a file, a pose."""


class ConfigError(InputError):
    """A config value outside what is allowed; the message names field, value and range."""


class UnreachablePoseError(InputError):
    """A pose that one or more legs cannot reach; names the legs (1-based) and margins."""


def clipped(text: str) -> str:
    """`text` itself if at most `QUOTE_LIMIT` characters long, else its start, "…" and its
    length."""
    if len(text) <= QUOTE_LIMIT:
        return text
    return f"{text[:QUOTE_LIMIT]}… ({len(text):,} characters)"


def quoted(value: Any) -> str:
    """`repr(value)` for a message, at most `QUOTE_LIMIT` characters (and "…"); a long list or
    string is cut, its length said (`[1, 2, 3, ...] (1,000,000 items)`). The repr is bounded
    while it is made (`reprlib`), so even a value of shared, nested lists costs no memory."""
    text = _REPR.repr(value)
    if len(text) > QUOTE_LIMIT:
        text = text[:QUOTE_LIMIT] + "…"
    if isinstance(value, str) and len(value) > QUOTE_LIMIT:
        text += f" ({len(value):,} characters)"
    elif isinstance(value, (list, tuple, dict)) and len(value) > _REPR.maxlist:
        text += f" ({len(value):,} items)"
    return text
