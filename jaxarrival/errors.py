"""The one error type that jaxarrival raises for bad input."""


# every character str.splitlines() breaks a line at, and how a message shows it instead
_LINE_BREAKS = str.maketrans({c: repr(c)[1:-1] for c in "\n\r\x0b\x0c\x1c\x1d\x1e\x85\u2028\u2029"})


class InputError(ValueError):
    """Bad configuration or input data.

    The message is one line that names the setting (or file) and the value it got. The command-line
    entry points print it as ``error: <message>`` and exit with status 2. A line break that comes
    into a message from a damaged file (a CSV field, a YAML key) is shown escaped (``\\n``), so
    that the message stays one line whatever the file holds.
    """

    def __init__(self, *args):
        if len(args) == 1 and isinstance(args[0], str):
            args = (args[0].translate(_LINE_BREAKS),)
        super().__init__(*args)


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
