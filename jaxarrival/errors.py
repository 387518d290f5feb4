"""The one error type that jaxarrival raises for bad input."""


class InputError(ValueError):
    """Bad configuration or input data.

    The message is one line that names the setting (or file) and the value it got. The command-line
    entry points print it as ``error: <message>`` and exit with status 2.
    """
