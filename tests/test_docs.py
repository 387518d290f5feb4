"""The front door holds together: every link in the README and the docs resolves, the README stays
short, the model page keeps its numbered sections, and the configuration reference covers every
option. The strict site build itself runs from the Makefile (make docs), not here."""

from __future__ import annotations

import importlib.util
import ipaddress
import re
from pathlib import Path
from urllib.parse import urlparse

import pytest

REPO = Path(__file__).resolve().parent.parent
PAGES = [REPO / "README.md", *sorted((REPO / "docs").rglob("*.md"))]
CONF = REPO / "jaxarrival" / "conf"

LINK = re.compile(r"!?\[(?:[^\]\[]|\[[^\]]*\])*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def _prose(text: str) -> str:
    """The text without fenced code blocks and inline code, where brackets are not links."""
    text = re.sub(r"^(```|~~~).*?^\1", "", text, flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def _links(path: Path) -> list[str]:
    return LINK.findall(_prose(path.read_text(encoding="utf-8")))


def _public_host(host: str) -> bool:
    if not host or host == "localhost" or host.endswith((".local", ".internal", ".localhost")):
        return False
    try:
        return ipaddress.ip_address(host).is_global
    except ValueError:
        return "." in host


def test_the_link_finder_sees_links():
    found = _links(REPO / "README.md")
    assert "docs/model.md" in found and "LICENSE" in found


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_link_resolves(page):
    bad = []
    for target in _links(page):
        url = urlparse(target)
        if url.scheme:
            if url.scheme not in ("http", "https") or not _public_host(url.hostname or ""):
                bad.append(f"{target}: not a public http(s) address")
            continue
        if not url.path:  # an anchor on the same page
            continue
        resolved = (page.parent / url.path).resolve()
        if REPO not in resolved.parents and resolved != REPO:
            bad.append(f"{target}: outside the repository")
        elif not resolved.exists():
            bad.append(f"{target}: no such file")
    assert not bad, bad


def test_readme_is_short():
    lines = (REPO / "README.md").read_text(encoding="utf-8").count("\n")
    assert lines <= 200, f"README.md has {lines} lines; measurements and details go to docs/"


def test_model_page_keeps_the_numbered_sections():
    """Code and tests cite 'docs/model.md section N': the numbering must not move."""
    text = (REPO / "docs" / "model.md").read_text(encoding="utf-8")
    numbers = [int(n) for n in re.findall(r"^## (\d+)\. ", text, re.M)]
    assert numbers == list(range(1, 13))


def _hook():
    spec = importlib.util.spec_from_file_location("config_reference",
                                                  REPO / "docs" / "hooks" / "config_reference.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_config_reference_has_every_option():
    hook = _hook()
    entries = hook.config_entries()
    groups = {p: p.parent.relative_to(CONF).as_posix() for p in CONF.rglob("*.yaml")}
    on_disk = {("" if g == "." else g, p.stem) for p, g in groups.items()}
    assert {(e.group, e.option) for e in entries} == on_disk
    markdown = hook.config_reference_markdown()
    for e in entries:
        heading = f"### `{e.option}.yaml`" if not e.group else f"### `{e.group}={e.option}`"
        assert heading in markdown
        assert e.rows, f"{e.path}: no keys listed"


def test_config_reference_finds_a_schema_for_every_option_of_ours():
    """Every group but Hydra's own launchers is typed by a schema dataclass; a key the reference
    lists with a type comes from that schema (so the hook's schema adapter works)."""
    for e in _hook().config_entries():
        if e.group.startswith("hydra"):
            continue
        assert e.schema, f"{e.path}: no schema found"
        assert any(r.type for r in e.rows), f"{e.path}: no key matched a schema field"


def test_config_reference_reads_inline_comments():
    text = "# head\na: 1  # one\nb:\n  c: [1, 2]   # two\n               # and more\n  d: x\n"
    header, comments = _hook().yaml_comments(text)
    assert header == "head"
    assert comments == {"a": "one", "b.c": "two and more"}
