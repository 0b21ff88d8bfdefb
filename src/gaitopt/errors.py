"""The one error type for bad user input: the CLI prints its message on one line and exits 2."""


class InputError(ValueError):
    """Bad input from a user: a flag, config, params file or run directory. Message names the field."""
