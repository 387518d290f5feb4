"""The README's Python examples run as written (README examples that drift are worse than none),
and the files and commands it names exist."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

README = (Path(__file__).resolve().parent.parent / "README.md").read_text()
REPO = Path(__file__).resolve().parent.parent


@pytest.mark.slow
def test_python_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert blocks, "no python example in the README"
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


def test_named_paths_exist():
    named = set(re.findall(r"`((?:jaxarrival|scripts|tests|notebooks|docs)/[\w./-]+)`", README))
    missing = sorted(p for p in named if "<" not in p and not (REPO / p).exists())
    assert not missing, missing


def test_layout_section_matches_the_tree():
    section = README.split("## Layout", 1)[1].split("\n## ", 1)[0]
    rooms = re.findall(r"^  (\w+)/ ", section, re.M)
    on_disk = sorted(p.name for p in (REPO / "jaxarrival").iterdir()
                     if p.is_dir() and not p.name.startswith(("__", ".")))
    assert sorted(rooms) == on_disk
