"""The dependency placo (imported only where a walk is planned): its pinned version, and a one-line error
when it is missing."""

from __future__ import annotations

from ..errors import InputError

#: The placo release the walk was written and tested against (its signatures change between versions).
PLACO_VERSION = "0.10.2"


def require_placo():
    """The `placo` module, or a one-line InputError saying how to install it."""
    try:
        import placo
    except ImportError:
        raise InputError("placo: not installed; the ZMP walk engine (the default design space) needs it: "
                         f"pip install placo=={PLACO_VERSION}") from None
    return placo
