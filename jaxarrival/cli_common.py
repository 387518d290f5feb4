"""What the command-line entry points share: composing the config, one-line errors, atomic writes."""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path
from typing import Callable

from jaxarrival.errors import InputError

CONF_DIR = str(Path(__file__).resolve().parent.parent / "conf")


def compose_config(config_name: str, overrides: list[str]):
    """Compose ``conf/<config_name>.yaml`` with command-line overrides (Hydra's compose API).

    Raises:
        InputError: a malformed override, an unknown key or an unknown group option, in one line.
    """
    from hydra import compose, initialize_config_dir
    from hydra.errors import HydraException, MissingConfigException
    from omegaconf.errors import OmegaConfBaseException

    try:
        with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
            return compose(config_name, overrides=overrides)
    except MissingConfigException as err:
        raise InputError(_missing_option(err, overrides)) from None
    except (HydraException, OmegaConfBaseException) as err:
        raise InputError(" ".join(str(err).split())) from None


def _missing_option(err, overrides: list[str]) -> str:
    options = list(getattr(err, "options", None) or [])
    group = None
    for ov in overrides:
        key, _, value = ov.partition("=")
        key = key.lstrip("+~")
        if "." not in key and (Path(CONF_DIR) / key).is_dir():
            known = sorted(p.stem for p in (Path(CONF_DIR) / key).glob("*.yaml"))
            if value not in known:
                group, options = key, known
                return f"{group}: unknown option '{value}' (known: {', '.join(options)})"
    return " ".join(str(err).split())


def default_file_mode() -> int:
    """The mode ``open()`` would give a new file under the current umask (mkstemp gives 0o600)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write a file through a temporary file in the same folder and a rename: never half-written."""
    atomic_write_bytes(path, text.encode())


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """:func:`atomic_write_text` for bytes (hidden ``.<name>.<random>.tmp``, fsync, rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_json(path, data) -> None:
    """JSON (non-finite floats as Infinity / -Infinity, which Python's json reads back)."""
    atomic_write_text(path, json.dumps(data, indent=1) + "\n")


def run_cli(main: Callable[[list[str]], int], argv: list[str] | None = None) -> None:
    """Run ``main(argv)``: bad input is one line on stderr and exit status 2, never a traceback."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        code = main(argv)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        sys.exit(130)
    sys.exit(code or 0)
