"""The one error type for bad user input (the CLI prints its message on one line and exits 2), and
the checks every user file's values go through: reading a file or a TOML file, and one number
(`check_number`: the CLI's flags, the run config's tables, params, frames, robot and servo.toml files,
a simulation setting, a foot, a ZMP plan, alike) and one choice among named ones (`check_choice`).
"""

import math
from numbers import Integral, Real


class InputError(ValueError):
    """Bad input from a user: a flag, config, params file or run directory. Message names the field."""


def read_user_file(path, field: str) -> str:
    """The text of a file a user named (a path, or a packaged resource); a missing or unreadable one
    is an InputError naming `field`."""
    from pathlib import Path

    path = path if hasattr(path, "read_text") else Path(path)
    try:
        return path.read_text()
    except FileNotFoundError:
        raise InputError(f"{field}: file '{path}' does not exist") from None
    except (IsADirectoryError, PermissionError, UnicodeDecodeError, OSError) as exc:
        raise InputError(f"{field}: cannot read '{path}': {exc.__class__.__name__}") from None


def parse_user_toml(text: str, path, field: str) -> dict:
    """TOML text of the file `path` as a dict; invalid TOML is an InputError naming `field`."""
    import tomllib

    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{field}: '{path}' is not valid TOML ({exc})") from None


def read_user_toml(path, field: str) -> dict:
    """A TOML file a user named, as a dict; every failure is an InputError naming `field`."""
    return parse_user_toml(read_user_file(path, field), path, field)


def check_choice(field: str, value, choices):
    """`value` when it is one of `choices`, else an InputError of one line naming `field`, the value
    and the choices (a string value quoted as Python writes it, so the message stays one line)."""
    if value not in choices:
        shown = repr(value) if isinstance(value, str) else value
        raise InputError(f"{field}: {shown} is not one of {', '.join(map(str, choices))}")
    return value


def _bound(v: float) -> str:
    return str(v) if isinstance(v, int) else f"{v:g}"


def _shown(v) -> str:
    """A number as a user would write it: 90 for 90.0, and every digit of 0.1234567."""
    if isinstance(v, Integral):
        return str(int(v))
    short = f"{float(v):g}"
    return short if float(short) == float(v) else repr(float(v))


def check_number(field: str, value, low: float = -math.inf, high: float = math.inf, integer: bool = False,
                 unit: str = ""):
    """`value` as a float (an int if `integer`) when it is a finite number in [low, high], else an
    InputError of one line naming `field`, the value and the allowed range (in `unit`).

    A bool is not a number; with `integer`, a whole float (3.0) is accepted as an int.
    """
    bounded = math.isfinite(low) or math.isfinite(high)
    allowed = f"allowed range {_bound(low)}..{_bound(high)}{' ' + unit if unit else ''}"
    if isinstance(value, bool) or not isinstance(value, Real):
        raise InputError(f"{field} = {value!r} is not a number" + (f" ({allowed})" if bounded else ""))
    if not math.isfinite(float(value)):
        raise InputError(f"{field} = {value} is not finite" + (f" ({allowed})" if bounded else ""))
    if integer and not float(value).is_integer():
        raise InputError(f"{field} = {value!r} is not a whole number" + (f" ({allowed})" if bounded else ""))
    if not low <= value <= high:
        raise InputError(f"{field} = {_shown(value)} is outside the {allowed}")
    return int(value) if integer else float(value)
