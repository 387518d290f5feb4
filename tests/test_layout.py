"""The package's layout: data flows one way between the rooms, the figures need no JAX, and
``import jax`` before ``import jaxarrival`` works."""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "jaxarrival"
# geo -> config -> model -> evaluate -> search -> io -> viz -> cli -> study: a room imports only rooms
# before it (a study runs the optimize command as its jobs)
# (geo: coordinates only, no model: the runway frame the config's scenario is placed in)
ORDER = ["geo", "config", "populations", "model", "evaluate", "search", "io", "viz", "cli", "study"]
# shared leaves any room may use (limits: the input size limits every reader checks)
LEAVES = {"errors", "limits", "units", "parsing", "registry", "conf", "data"}


def _room(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "jaxarrival" and len(parts) > 1 else None


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def test_no_room_reaches_back_up_the_chain():
    wrong = []
    for path in PACKAGE.rglob("*.py"):
        here = path.relative_to(PACKAGE).parts[0].removesuffix(".py")
        if here not in ORDER or path.name == "__main__.py":  # python -m entry points call the CLI
            continue
        for module in _imports(path):
            there = _room(module)
            if there in ORDER and ORDER.index(there) > ORDER.index(here):
                wrong.append(f"{path.relative_to(PACKAGE)} imports {module}")
    assert not wrong, wrong


def _module_imports(path: Path, name: str, modules: set[str]) -> set[str]:
    """The jaxarrival modules ``name`` imports anywhere in its file, except in a module-level
    ``__getattr__`` (an old name's lazy path) and except its own parent packages (a submodule
    importing a sibling through its package, ``from jaxarrival.model import fuel``)."""
    skip = set()
    tree = ast.parse(path.read_text())
    for node in tree.body:
        if isinstance(node, ast.FunctionDef) and node.name == "__getattr__":
            skip.update(id(n) for n in ast.walk(node))
    parents = {name.rsplit(".", k)[0] for k in range(1, name.count(".") + 1)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            found = {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found = {node.module} | {f"{node.module}.{a.name}" for a in node.names}
        else:
            continue
        out.update(m for m in found if m in modules and m != name and m not in parents)
    return out


def test_no_import_cycles():
    paths = {".".join(p.relative_to(PACKAGE.parent).with_suffix("").parts).removesuffix(".__init__"): p
             for p in PACKAGE.rglob("*.py")}
    graph = {m: _module_imports(p, m, set(paths)) for m, p in paths.items()}
    cycles = []

    def visit(module: str, chain: list[str], done: set[str]) -> None:
        for dep in sorted(graph[module]):
            if dep in chain:
                cycles.append(" -> ".join(chain[chain.index(dep):] + [dep]))
            elif dep not in done:
                visit(dep, chain + [dep], done)
        done.add(module)

    done: set[str] = set()
    for module in sorted(graph):
        if module not in done:
            visit(module, [module], done)
    assert not cycles, cycles


def test_every_module_is_in_a_room():
    top = {p.stem for p in PACKAGE.glob("*.py")} - {"__init__"}
    assert top <= set(ORDER) | LEAVES | {"optimize"}, top  # optimize: python -m jaxarrival.optimize
    for room in ORDER:
        assert (PACKAGE / room).is_dir() or (PACKAGE / f"{room}.py").is_file(), room


def _python(code: str, **env) -> subprocess.CompletedProcess:
    e = {k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAXARRIVAL_CPU_DEVICES")}
    e.update(env)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=e,
                          timeout=120)


def test_the_figures_need_no_jax():
    res = _python("import sys, jaxarrival.viz, jaxarrival.io.readers; print('jax' in sys.modules)")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "False"


@pytest.mark.slow
@pytest.mark.parametrize("code, warns", [
    ("import jaxarrival, jax; print(len(jax.devices()))", False),
    ("import jax; import jaxarrival; print(len(jax.devices()))", False),  # before JAX starts: fine
    ("import jax, jax.numpy as jnp; jnp.zeros(1); import jaxarrival; print(len(jax.devices()))", True),
])
def test_importing_jax_first(code, warns):
    res = _python(code, JAXARRIVAL_CPU_DEVICES="2")
    assert res.returncode == 0, res.stderr
    assert int(res.stdout.split()[-1]) == (1 if warns else 2)
    said = [line for line in res.stderr.splitlines() if "xla_force_host_platform_device_count=2" in line]
    assert len(said) == (1 if warns else 0), res.stderr


@pytest.mark.parametrize("before", [None, "", "--xla_cpu_enable_fast_math=false",
                                    "  --xla_force_host_platform_device_count=3  "])
def test_restore_xla_flags(before):
    """``import jaxarrival`` records what it changed in XLA_FLAGS, and the undo restores it exactly."""
    code = ("import json, os, jaxarrival\n"
            "after = os.environ.get('XLA_FLAGS')\n"
            "jaxarrival.restore_xla_flags()\n"
            "print(json.dumps([jaxarrival.XLA_FLAGS_BEFORE, list(jaxarrival.XLA_FLAGS_ADDED), after,"
            " os.environ.get('XLA_FLAGS')]))")
    env = {"JAXARRIVAL_CPU_DEVICES": "2", "JAXARRIVAL_CPU_VECTOR_WIDTH": "256"}
    if before is not None:
        env["XLA_FLAGS"] = before
    res = _python(code, **env)
    assert res.returncode == 0, res.stderr
    recorded, added, after, restored = json.loads(res.stdout)
    assert recorded == before
    assert restored == before  # unset stays unset, spaces and all
    want = [f for f in ("--xla_force_host_platform_device_count=2", "--xla_cpu_prefer_vector_width=256")
            if f.split("=")[0] not in (before or "")]
    assert added == want
    assert after == " ".join([before or ""] + want).strip()


@pytest.mark.slow
def test_restore_xla_flags_before_jax_starts():
    """Undone before the first computation, JAX starts on the one CPU device XLA shows by default."""
    res = _python("import jaxarrival, jax; jaxarrival.restore_xla_flags(); print(len(jax.devices()))",
                  JAXARRIVAL_CPU_DEVICES="2")
    assert res.returncode == 0, res.stderr
    assert res.stdout.split()[-1] == "1"
    res = _python("import jaxarrival, jax; print(len(jax.devices()))", JAXARRIVAL_CPU_DEVICES="2")
    assert res.stdout.split()[-1] == "2", res.stderr
