"""The study file: what a study is (its jobs' overrides) and how it runs (``study:`` settings).

A study file is YAML (docs/howto/studies.md)::

    name: fleet_small
    overrides: [optimizer=small, figures=false]     # every job takes these
    axes:                                           # the jobs: the product of these lists
      aircraft.anp_id: [737800, A320-211]
      optimizer.seed: [0, 1]
    output: studies/fleet_small                     # optional (default studies/<name>)
    study: {engine: local, workers: 1}              # optional: StudySettings

The command line adds ``study.KEY=VALUE`` (a YAML value) to the ``study:`` settings. Anything
wrong is one :class:`jaxarrival.errors.InputError` ``<file>: <key>: <what is wrong>``.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import yaml

from jaxarrival.errors import InputError
from jaxarrival.parsing import is_finite_number

# libyaml's parser where PyYAML has it (the same safe constructor): the pure-Python one takes
# seconds over a few kB of unclosed brackets ("[[[[..."), libyaml refuses them at once
SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


@dataclass(frozen=True)
class StudySettings:
    """How a study runs: the ``study:`` section of a study file and ``study.KEY=VALUE``.

    The defaults live here and only here; an engine reads the fields it needs.
    """

    engine: str = "local"          # local (this machine), ray, submitit (jaxarrival.study.engines)
    workers: int = 1               # local: jobs at once (1: in this process; >1: spawned processes)
    retry_failed: bool = False     # run again the jobs that failed (error.txt) in an earlier start
    summary_only: bool = False     # only rebuild summary.csv, summary.md and summary.png
    resume_killed: bool = True     # a job killed mid-run continues from its checkpoint (resume=)
    address: Optional[str] = None  # ray: the cluster's address (None: a Ray on this machine)
    num_cpus_per_job: float = 1.0  # ray: CPUs Ray reserves for a job (also its JAX CPU devices)
    max_retries: int = 0           # ray: reruns of a job whose worker died (0: the study reruns it)
    cluster: str = "local"         # submitit: local (submitit's LocalExecutor), slurm or debug
    folder: Optional[str] = None   # submitit: its folder of pickles and logs (None: STUDY_DIR/submitit)
    slurm: Optional[dict] = None   # submitit: partition, timeout_min, cpus_per_task, mem_gb, ...
    poll_s: float = 1.0            # submitit: seconds between looks at the jobs' states


@dataclass(frozen=True)
class StudySpec:
    """A study file, read and checked (its jobs are :func:`jaxarrival.study.plan.plan_jobs`)."""

    path: Path                          # the study file
    name: str                           # the study's name (filesystem-safe)
    overrides: tuple[str, ...]          # the optimize overrides every job takes
    axes: tuple[tuple[str, tuple], ...]  # ((override key, (value, ...)), ...) in the file's order
    output: Path                        # the study directory
    settings: StudySettings = field(default_factory=StudySettings)


TOP_KEYS = ("name", "overrides", "axes", "output", "study")
NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")
KEY = re.compile(r"^[+~]?[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*$")
RESERVED = ("hydra.", "resume")  # the study sets each job's run directory and its resume


def _fail(path, key: str, what: str) -> InputError:
    return InputError(f"{path}: {key}: {what}")


def _scalar(value) -> bool:
    return value is None or isinstance(value, (str, int, float, bool))


def _check_key(path, where: str, key) -> str:
    if not isinstance(key, str) or not KEY.fullmatch(key):
        raise _fail(path, where, f"not an override key: {key!r}")
    if key.lstrip("+~").startswith(RESERVED):
        raise _fail(path, where, f"{key} is set by the study for each job")
    return key


def settings_from(path, data: Any, args: list[str]) -> StudySettings:
    """The :class:`StudySettings` of a file's ``study:`` mapping and ``study.KEY=VALUE`` args."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise _fail(path, "study", f"expected a mapping of settings, got {type(data).__name__}")
    values = dict(data)
    for arg in args:
        key, eq, text = arg.partition("=")
        if not eq or not key.startswith("study.") or key == "study.":
            raise _fail(path, arg, "expected study.KEY=VALUE on the command line")
        try:
            value = yaml.safe_load(text) if text else ""
        except yaml.YAMLError:
            raise _fail(path, key, f"not a YAML value: {text!r}") from None
        name = key.removeprefix("study.")
        if name.startswith("slurm."):  # study.slurm.partition=compute: one entry of the mapping
            slurm = values.get("slurm")
            values["slurm"] = {**(slurm if isinstance(slurm, dict) else {}), name.split(".", 1)[1]: value}
        else:
            values[name] = value
    fields = {f.name: f for f in dataclasses.fields(StudySettings)}
    defaults = StudySettings()
    out = {}
    for key, value in values.items():
        if key not in fields:
            raise _fail(path, f"study.{key}", f"unknown setting (known: {', '.join(fields)})")
        default = getattr(defaults, key)
        if key == "slurm":
            want, ok = "a mapping", value is None or isinstance(value, dict)
        elif default is None:
            want, ok = "str", value is None or isinstance(value, str)
        elif isinstance(default, bool):
            want, ok = "bool", isinstance(value, bool)
        elif isinstance(default, int):
            want, ok = "int", isinstance(value, int) and not isinstance(value, bool)
        elif isinstance(default, float):
            want, ok = "a number", is_finite_number(value) and isinstance(value, (int, float))
            value = float(value) if ok else value
        else:
            want, ok = type(default).__name__, isinstance(value, type(default))
        if not ok:
            raise _fail(path, f"study.{key}", f"expected {want}, got {value!r}")
        out[key] = value
    settings = StudySettings(**out)
    if settings.workers < 1:
        raise _fail(path, "study.workers", f"at least 1, got {settings.workers}")
    return settings


def load_spec(path: str | Path, args: list[str] = ()) -> StudySpec:
    """Read and check a study file and the command line's ``study.KEY=VALUE`` arguments.

    Raises:
        InputError: ``<file>: <key>: <what is wrong>`` (a missing or unreadable file, unknown
            keys, empty axes, a value that is not a scalar, ...).
    """
    path = Path(path)
    try:
        data = yaml.load(path.read_text(encoding="utf-8"), Loader=SAFE_LOADER)
    except FileNotFoundError:
        raise _fail(path, "file", "no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise _fail(path, "file", f"cannot read it ({getattr(err, 'strerror', None) or err})") from None
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "file"
        raise _fail(path, where, "not valid YAML: "
                    + " ".join(str(getattr(err, "problem", None) or err).split())) from None
    except RecursionError:
        raise _fail(path, "file", "not valid YAML: nested too deeply") from None
    except ValueError as err:  # a date like 2001-02-30, an integer of over 4300 digits
        raise _fail(path, "file", f"not valid YAML: {err}") from None
    if not isinstance(data, dict):
        raise _fail(path, "file", f"expected a mapping (name, overrides, axes), got {type(data).__name__}")
    unknown = [k for k in data if k not in TOP_KEYS]
    if unknown:
        raise _fail(path, str(unknown[0]), f"unknown key (known: {', '.join(TOP_KEYS)})")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not NAME.fullmatch(name):
        raise _fail(path, "name", f"letters, digits, '.', '_' and '-', got {name!r}")
    overrides = data.get("overrides") or []
    if not isinstance(overrides, list):
        raise _fail(path, "overrides", f"expected a list of key=value, got {type(overrides).__name__}")
    for i, ov in enumerate(overrides):
        if not isinstance(ov, str) or "=" not in ov:
            raise _fail(path, f"overrides[{i}]", f"expected key=value, got {ov!r}")
        _check_key(path, f"overrides[{i}]", ov.split("=", 1)[0])
    axes = data.get("axes")
    if not isinstance(axes, dict) or not axes:
        raise _fail(path, "axes", "expected a mapping of override key -> list of values, got "
                    + ("nothing" if not axes else type(axes).__name__))
    checked = []
    for key, values in axes.items():
        _check_key(path, f"axes.{key}", key)
        if not isinstance(values, list) or not values:
            raise _fail(path, f"axes.{key}", f"expected a non-empty list of values, got {values!r}")
        for v in values:
            if not _scalar(v):
                raise _fail(path, f"axes.{key}", f"a value is not a scalar: {v!r}")
        if len({override_value(v) for v in values}) != len(values):
            raise _fail(path, f"axes.{key}", f"a value is given twice: {values!r}")
        checked.append((key, tuple(values)))
    common = {ov.split("=", 1)[0].lstrip("+~") for ov in overrides}
    for key, _ in checked:
        if key.lstrip("+~") in common:
            raise _fail(path, f"axes.{key}", "also set in overrides")
    output = data.get("output", f"studies/{name}")
    if not isinstance(output, str) or not output or "\0" in output:
        raise _fail(path, "output", f"expected a directory, got {output!r}")
    settings = settings_from(path, data.get("study"), list(args))
    return StudySpec(path=path, name=name, overrides=tuple(overrides), axes=tuple(checked),
                     output=Path(output).absolute(), settings=settings)


def override_value(value) -> str:
    """A YAML scalar as the text of a Hydra override value (``true``, ``null``, ``0.5``, ``A320``)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    return str(value)
