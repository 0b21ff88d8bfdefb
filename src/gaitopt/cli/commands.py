"""Sub-commands beyond model and walk (registered onto the main parser)."""


def register(sub) -> None:
    """Add the optimization, verification and report sub-commands."""
