"""MkDocs hook: the configuration reference, generated from jaxarrival/conf and the schemas.

Two jobs, both at build time and offline:

- ``on_page_markdown`` replaces the marker ``<!-- config-reference -->`` in
  ``docs/reference/config.md`` with :func:`config_reference_markdown`: for every Hydra config
  group (each folder under ``jaxarrival/conf``) and every option (each YAML file), the keys with
  their default values and the YAML's inline comments, beside the schema dataclass's field names
  and types.
- ``on_files`` adds ``notebooks/*.ipynb`` (outside ``docs/``) to the site, before
  mkdocs-jupyter looks for notebooks.

Where the schemas come from is decided in ONE place, :func:`schema_table`.
"""

from __future__ import annotations

import dataclasses
import json
import re
import typing
from pathlib import Path
from typing import Any, NamedTuple

import yaml

REPO = Path(__file__).resolve().parents[2]
CONF_DIR = REPO / "jaxarrival" / "conf"
MARKER = "<!-- config-reference -->"
ROOT_GROUP = ""  # the primary configs conf/config.yaml and conf/evaluate.yaml


# ---------------------------------------------------------------------------------------------
# Where the schemas come from


def schema_table() -> list[tuple[str, str, type]]:
    """Every (group, option_or_kind, schema dataclass) the configuration knows:
    :func:`jaxarrival.config.schemas` (the primary configs under group "", then every registered
    kind of each kind group). A group without kinds takes the schema its field of the primary
    config has."""
    import jaxarrival.config as config

    return [(str(g), str(o), s) for g, o, s in config.schemas()]


# ---------------------------------------------------------------------------------------------
# Reading a YAML option with its comments


class Row(NamedTuple):
    key: str        # dotted key inside the option's package ("box.x_min_m", "configurations[0].cd")
    value: str      # the default, as JSON ("???" for a required value); "" when only the schema has it
    type: str       # the schema field's type ("" when no schema holds the key)
    comment: str    # the YAML's inline comment (and the schema default when the YAML lacks the key)


class Entry(NamedTuple):
    group: str          # folder under jaxarrival/conf ("" for the primary configs)
    option: str         # the YAML file's stem
    path: str           # the file, relative to the repository
    description: str    # the file's leading comment
    schema: str         # the schema dataclass's qualified name ("" when none)
    rows: list          # [Row]


_KEY = re.compile(r"^(?P<indent>\s*)(?P<dash>-\s+)?(?P<key>[A-Za-z_][\w@/.-]*)\s*:(?:\s+|$)(?P<rest>.*)$")


def _split_comment(text: str) -> tuple[str, str, int]:
    """A YAML value, its inline comment (a '#' outside quotes, after whitespace) and where the
    '#' stands in ``text`` (-1: no comment)."""
    quote = None
    for i, ch in enumerate(text):
        if quote:
            quote = None if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or text[i - 1].isspace()):
            return text[:i].rstrip(), text[i + 1:].strip(), i
    return text.rstrip(), "", -1


def _join(names: list[str]) -> str:
    out = ""
    for n in names:
        out += n if n.startswith("[") or not out else f".{n}"
    return out


def yaml_comments(text: str) -> tuple[str, dict[str, str]]:
    """The leading comment of a YAML file and the comment of each dotted key.

    A comment line indented deeper than the previous key, when that key has an inline comment,
    continues it; any other comment line after the first key is kept for the next key. Items of
    a list of mappings are keyed ``key[i].sub``; the ``defaults`` list's comments go to
    ``defaults``.
    """
    header: list[str] = []
    comments: dict[str, str] = {}
    stack: list[tuple[int, str]] = []     # (indent, name) of the open mappings and list items
    index: dict[str, int] = {}            # the last item index of each open list
    pending: list[str] = []
    seen_key, last_key, last_indent = False, None, -1
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped:
            continue
        if stripped.startswith("#"):
            body = stripped[1:].strip()
            if body.startswith("@package"):
                continue
            if not seen_key:
                header.append(body)
            elif last_key is not None and line.index("#") > last_indent:
                comments[last_key] = f"{comments[last_key]} {body}"
            else:
                pending.append(body)
                last_key = None
            continue
        m = _KEY.match(line)
        if not m:  # a list item without a key ("- joblib") or a flow continuation
            last_key = None
            continue
        seen_key = True
        base = len(m["indent"])
        value, comment, _ = _split_comment(m["rest"])
        note = " ".join(pending + ([comment] if comment else []))
        pending = []
        if m["dash"]:
            while stack and stack[-1][0] > base:
                stack.pop()
            parent = _join([n for _, n in stack])
            if parent == "defaults":
                if note:
                    comments["defaults"] = f"{comments.get('defaults', '')} {m['key']}: {note}".strip()
                last_key = None
                continue
            index[parent] = index.get(parent, -1) + 1
            stack.append((base + 1, f"[{index[parent]}]"))
            indent = base + len(m["dash"])
        else:
            indent = base
            while stack and stack[-1][0] >= indent:
                stack.pop()
        key = _join([n for _, n in stack] + [m["key"]])
        if note:
            comments[key] = note
        last_key, last_indent = (key, indent) if comment else (None, -1)
        if value == "":
            stack.append((indent, m["key"]))
            index.pop(key, None)
    return " ".join(header), comments


def _flatten(data: Any, prefix: str = "") -> list[tuple[str, Any]]:
    """(dotted key, leaf value) pairs; lists of mappings become ``key[i].sub``."""
    if isinstance(data, dict):
        out = []
        for k, v in data.items():
            key = f"{prefix}.{k}" if prefix else str(k)
            if k == "defaults" and not prefix:
                out.append((key, v))
            elif isinstance(v, dict) and v:
                out += _flatten(v, key)
            elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
                for i, item in enumerate(v):
                    out += _flatten(item, f"{key}[{i}]")
            else:
                out.append((key, v))
        return out
    return [(prefix, data)]


def _show(value: Any) -> str:
    if value == "???":
        return "???"
    if isinstance(value, list) and value and all(isinstance(x, dict) and len(x) == 1 for x in value):
        return ", ".join(f"{k}: {v}" for item in value for k, v in item.items())
    if isinstance(value, list) and all(isinstance(x, str) for x in value):
        return "[" + ", ".join(value) + "]" if value else "[]"
    return json.dumps(value, ensure_ascii=False)


# ---------------------------------------------------------------------------------------------
# Schema fields


def _type_name(t: Any) -> str:
    if isinstance(t, type):
        return t.__name__
    return str(t).replace("typing.", "").replace("NoneType", "None")


def schema_fields(schema: type, prefix: str = "") -> dict[str, tuple[str, str]]:
    """{dotted field: (type, default)} of a dataclass, nested dataclasses (and lists of them,
    as ``key[]``) expanded."""
    try:
        hints = typing.get_type_hints(schema)
    except Exception:  # an annotation that does not resolve: show it as written
        hints = {}
    out: dict[str, tuple[str, str]] = {}
    for f in dataclasses.fields(schema):
        t = hints.get(f.name, f.type)
        key = f"{prefix}{f.name}"
        inner = [a for a in typing.get_args(t) if dataclasses.is_dataclass(a)]
        if f.default is not dataclasses.MISSING:
            default = "???" if f.default == "???" else _show(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            made = f.default_factory()
            default = "" if dataclasses.is_dataclass(made) else _show(made)
        else:
            default = "???"
        if dataclasses.is_dataclass(t):
            nested = t
            if f.default_factory is not dataclasses.MISSING:
                made = f.default_factory()
                nested = type(made) if dataclasses.is_dataclass(made) else t
            out.update(schema_fields(nested, key + "."))
        elif inner and typing.get_origin(t) in (list, typing.List):
            out[key] = (_type_name(t), default)
            out.update(schema_fields(inner[0], key + "[]."))
        elif inner:  # Optional[dataclass]
            out[key] = (_type_name(t), default)
            out.update(schema_fields(inner[0], key + "."))
        else:
            out[key] = (_type_name(t), default)
    return out


def _schema_for(group: str, option: str, data: dict, table) -> type | None:
    """The schema of one option: by its file name, else its kind, else the group's only one."""
    here = [(o, s) for g, o, s in table if g == group]
    by_name = dict(here)
    if group == "search" and "_" in option:  # conf/search/<operation>_<strategy>.yaml (package optimizer)
        return dict((o, s) for g, o, s in table if g == "optimizer").get(option.split("_", 1)[1])
    if option in by_name:
        return by_name[option]
    kind = data.get("kind", data.get("strategy")) if isinstance(data, dict) else None
    for entry in (data.get("defaults") or []) if isinstance(data, dict) else []:
        if isinstance(entry, str) and "@" in entry:   # e.g. "ga@optimizer" (optimizer=small)
            kind = kind or entry.split("@")[0]
    if kind in by_name:
        return by_name[kind]
    if "*" in by_name:
        return by_name["*"]
    if len(here) == 1:
        return here[0][1]
    root = dict((o, s) for g, o, s in table if g == ROOT_GROUP).get("config")
    for f in dataclasses.fields(root) if root is not None else ():
        if f.name == group and f.default_factory is not dataclasses.MISSING:
            made = f.default_factory()   # a group without registered kinds: its schema in the primary config
            return type(made) if dataclasses.is_dataclass(made) else None
    return None


def _qualname(schema: type | None) -> str:
    return f"{schema.__module__}.{schema.__qualname__}" if schema else ""


def option_entry(path: Path, table=None) -> Entry:
    """One YAML option of jaxarrival/conf, its keys beside its schema's fields."""
    table = schema_table() if table is None else table
    rel = path.relative_to(CONF_DIR)
    group = rel.parent.as_posix() if rel.parent.as_posix() != "." else ROOT_GROUP
    text = path.read_text(encoding="utf-8")
    data = yaml.safe_load(text) or {}
    description, comments = yaml_comments(text)
    schema = _schema_for(group, path.stem, data, table)
    glob = "@package _global_" in text
    fields: dict[str, tuple[str, str]] = {}
    if schema is not None:
        fields = schema_fields(schema, f"{group}." if glob and group else "")
    if glob and schema is not None:  # the other groups of a global option: the primary schema
        root = dict((o, s) for g, o, s in table if g == ROOT_GROUP).get("config")
        if root is not None:
            fields = {**{k: v for k, v in schema_fields(root).items()
                         if not k.startswith(f"{group}.")}, **fields}
    rows, seen = [], set()
    for key, value in _flatten(data):
        seen.add(key)
        generic = re.sub(r"\[\d+\]", "[]", key)
        ftype = fields.get(key, fields.get(generic, ("", "")))[0]
        parent = generic
        while not ftype and "." in parent:  # an entry of a mapping field (anchor_slots.fuel_kg)
            parent = parent.rsplit(".", 1)[0]
            if parent in fields:
                ftype = f"entry of {fields[parent][0]}"
        rows.append(Row(key, _show(value), ftype, comments.get(key, "")))
    yaml_keys = {re.sub(r"\[\d+\]", "[]", k) for k in seen}
    groups = {p.name for p in CONF_DIR.iterdir() if p.is_dir() and not p.name.startswith("_")}
    if not glob:
        for key, (ftype, default) in fields.items():
            if group == ROOT_GROUP and key.split(".")[0].split("[")[0] in groups:
                continue  # a group's own keys: listed under the group
            if key in yaml_keys or "[]" in key or any(k.startswith(key + ".") or k.startswith(key + "[")
                                                      for k in yaml_keys):
                continue
            note = f"not in this file; schema default {default}" if default else "not in this file"
            rows.append(Row(key, "", ftype, note))
    return Entry(group, path.stem, path.relative_to(REPO).as_posix(), description, _qualname(schema), rows)


def config_entries(conf_dir: Path | None = None) -> list[Entry]:
    """An :class:`Entry` for every YAML file under ``conf_dir`` (default jaxarrival/conf)."""
    conf_dir = CONF_DIR if conf_dir is None else Path(conf_dir)
    table = schema_table()
    paths = sorted(conf_dir.rglob("*.yaml"), key=lambda p: (p.parent != conf_dir, p.as_posix()))
    return [option_entry(p, table) for p in paths]


# ---------------------------------------------------------------------------------------------
# Markdown


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("<", "&lt;").replace(">", "&gt;")


def _code(text: str) -> str:
    return f"`{_cell(text)}`" if text else ""


def config_reference_markdown(conf_dir: Path | None = None) -> str:
    """The generated reference: one section per group, one table per option."""
    lines: list[str] = []
    current = None
    for e in config_entries(conf_dir):
        if e.group != current:
            current = e.group
            title = "Primary configs" if e.group == ROOT_GROUP else f"Group `{e.group}`"
            lines += ["", f"## {title}", ""]
            if e.group == ROOT_GROUP:
                lines += ["`config.yaml` is `python -m jaxarrival.optimize`'s, `evaluate.yaml` is "
                          "`python -m jaxarrival.evaluate`'s; each composes one option of every group.", ""]
            else:
                lines += [f"Choose an option with `{e.group}=<option>`; set a key with "
                          f"`{e.group.replace('/', '.')}.<key>=<value>`.", ""]
        pick = f"{e.option}.yaml" if e.group == ROOT_GROUP else f"{e.group}={e.option}"
        lines += [f"### `{pick}`", "", f"File: `{e.path}`." + (f" Schema: `{e.schema}`." if e.schema else
                                                                 " No schema: Hydra's own settings."), ""]
        if e.description:
            lines += [_cell(e.description), ""]
        lines += ["| key | default | type | comment |", "|---|---|---|---|"]
        for r in e.rows:
            lines.append(f"| `{_cell(r.key)}` | {_code(r.value)} | {_code(r.type)} | {_cell(r.comment)} |")
        lines.append("")
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------
# MkDocs events

try:
    from mkdocs.plugins import event_priority
except ImportError:  # the tests import this module without MkDocs' plugin machinery
    def event_priority(_priority):
        return lambda f: f


@event_priority(100)  # before mkdocs-jupyter turns .ipynb files into pages
def on_files(files, config):
    from mkdocs.structure.files import File

    for nb in sorted((REPO / "notebooks").glob("*.ipynb")):
        files.append(File(f"notebooks/{nb.name}", src_dir=str(REPO), dest_dir=config["site_dir"],
                          use_directory_urls=config["use_directory_urls"]))
    return files


def on_page_markdown(markdown, page, config, files):
    if MARKER in markdown:
        return markdown.replace(MARKER, config_reference_markdown())
    return markdown
