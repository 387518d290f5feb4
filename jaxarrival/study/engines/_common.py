"""What the distributed engines share: reading their settings, one-line reasons."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def setting(settings: Any, name: str, default: Any = None) -> Any:
    """``settings[name]`` or ``settings.name`` (a mapping, a dataclass or a DictConfig), else
    ``default``; None settings are all defaults."""
    if settings is None:
        return default
    if isinstance(settings, Mapping):
        value = settings.get(name, default)
    else:
        value = getattr(settings, name, default)
    return default if value is None and default is not None else value


def one_line(err: BaseException) -> str:
    """An exception as one line: its type and the last non-empty line of its message."""
    lines = [ln.strip() for ln in str(err).splitlines() if ln.strip()]
    return f"{type(err).__name__}: {lines[-1]}" if lines else type(err).__name__


def import_or_hint(name: str, hint: str):
    """The module ``name``, or the one-line InputError ``hint`` (which extra to install)."""
    import importlib

    from jaxarrival.errors import InputError
    try:
        return importlib.import_module(name)
    except ImportError:
        raise InputError(hint) from None
