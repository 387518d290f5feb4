"""The one error type that jaxarrival raises for bad input."""


class InputError(ValueError):
    """Bad configuration or input data.

    The message is one line that names the setting (or file) and the value it got. The command-line
    entry points print it as ``error: <message>`` and exit with status 2.
    """


def require(ok: bool, setting: str, value, why: str) -> None:
    """Raise the one-line :class:`InputError` ``"<setting>: <why>, got <value>"`` unless ``ok``.

    The value checks of every config section (the loader's and each kind's own) use it, so that
    all of them read alike.
    """
    if not ok:
        raise InputError(f"{setting}: {why}, got {value!r}")


def increasing(values) -> bool:
    """Whether ``values`` increase strictly."""
    return all(b > a for a, b in zip(values, values[1:]))
