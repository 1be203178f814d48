"""The generated references of the documentation (docs/_ext/refgen.py).

The committed pages docs/reference/model-file.md and results-file.md are what the code generates
now; every key used in any shipped model file (models/*.toml, examples/*/*.toml) appears in the
model-file reference under its table; every field and key has a description; the dataclass
documenter lists every field of a dataclass with its type as a reader writes it, its default and
the description from metadata or the docstring.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import re
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def refgen():
    spec = importlib.util.spec_from_file_location("refgen", ROOT / "docs" / "_ext" / "refgen.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _sections(md):
    """heading text -> body of a level-2 section."""
    parts = re.split(r"(?m)^## ", md)
    return {p.split("\n", 1)[0].strip(): p.split("\n", 1)[1] if "\n" in p else "" for p in parts[1:]}


def _keys(d, prefix=""):
    """(table, key) of a parsed TOML file; arrays of tables as [[name]]."""
    for k, v in d.items():
        if isinstance(v, dict) and not prefix:
            if k == "weights":
                for w, sub in v.items():
                    yield from ((f"weights.{w}", kk) for kk in sub)
            else:
                yield from ((k, kk) for kk in v)
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            yield from ((f"[{k}]", kk) for item in v for kk in item)


def test_every_key_of_every_shipped_model_file_is_documented(refgen):
    md = refgen.model_file_markdown()
    sections = _sections(md)
    # the rows of the reference table: | [table] (kind = ...) | key | ...; "[[sources]]" for arrays
    rows = set()
    for line in md.splitlines():
        cells = [c.strip().strip("`") for c in line.strip().strip("|").split("|")]
        if len(cells) > 2 and cells[0].startswith("["):
            head = cells[0].split("]")[0].lstrip("[")
            rows.add((f"[{head}]" if cells[0].startswith("[[") else head, cells[1]))
    files = sorted((ROOT / "models").glob("*.toml")) + sorted((ROOT / "examples").glob("*/*.toml"))
    assert len(files) >= 8
    missing = []
    for f in files:
        for table, key in _keys(tomllib.loads(f.read_text())):
            # the key under a heading naming its table, or on one line with the table's name
            heads = [h for h in sections if f"[{table}]" in h.replace("`", "")]
            in_section = any(f"`{key}`" in sections[h] for h in heads)
            on_a_line = any(f"`{key}`" in line and table in line for line in md.splitlines())
            in_a_row = (table, key) in rows
            if not (in_section or on_a_line or in_a_row):
                missing.append(f"{f.name}: [{table}] {key}")
    assert not missing, "keys missing from the model-file reference:\n" + "\n".join(sorted(set(missing)))


@dataclasses.dataclass
class Inner:
    """A nested result.

    Attributes
    ----------
    hz : float
        A frequency, Hz.
    """

    hz: float = 1.0

@dataclasses.dataclass
class Outer:
    """The outer result.

    Attributes
    ----------
    name : str
        Its name.
    items : list of Inner
        The nested ones, one per thing
        (a second line of text).
    """

    name: str
    items: list[Inner] = dataclasses.field(default_factory=list)
    flag: bool = dataclasses.field(default=False, metadata={"doc": "from metadata, s"})



def test_dataclass_reference_lists_every_field(refgen):
    md = refgen.dataclass_reference_markdown([Outer], "Results")
    sec = _sections(md)
    assert set(sec) == {"`Outer`", "`Inner`"}                 # the nested dataclass followed
    rows = {m.group(1): m.group(0) for m in re.finditer(r"(?m)^\| `(\w+)` \|.*$", sec["`Outer`"])}
    assert set(rows) == {"name", "items", "flag"}
    assert "required" in rows["name"] and "Its name." in rows["name"]
    assert "(a second line of text)" in rows["items"] and "`[]`" in rows["items"]
    assert "from metadata, s" in rows["flag"] and "`False`" in rows["flag"]
    assert "A frequency, Hz." in sec["`Inner`"]


def test_committed_references_are_what_the_code_generates(refgen):
    stale = refgen.stale_pages(ROOT / "docs")
    assert not stale, (f"{', '.join('docs/' + s for s in stale)} out of date: regenerate with "
                       f"`python scripts/make_references.py` and commit")


def _empty_descriptions(md):
    """``section: field`` of every table row of ``md`` whose last cell (the description) is empty."""
    out, section = [], ""
    for line in md.splitlines():
        if line.startswith("## "):
            section = line[3:].strip()
        m = re.match(r"^\| `([\w.]+)` \|.*\|\s*\|$", line)
        if m:
            out.append(f"{section}: {m.group(1)}")
    return out


def test_every_results_field_is_described(refgen):
    empty = _empty_descriptions(refgen.results_file_markdown())
    assert not empty, f"{len(empty)} fields without a description:\n" + "\n".join(empty)


def test_every_model_key_is_described():
    from acoustics_casadi.config.reference import reference_rows     # the page adds "allowed: ..."

    empty = [f"{r[0]}: {r[1]}" for r in reference_rows() if not str(r[6]).strip()]
    assert not empty, f"{len(empty)} keys without a description:\n" + "\n".join(empty)


def test_empty_description_found(refgen):
    md = refgen.dataclass_reference_markdown([Outer], "Results")
    assert _empty_descriptions(md) == []
    assert _empty_descriptions("## `A`\n| `x` | float | |\n") == ["`A`: x"]


def test_types_read_as_a_reader_writes_them(refgen):
    import typing

    assert refgen._type_name(float | None) == "float or None"
    assert refgen._type_name(typing.Optional[int]) == "int or None"
    assert refgen._type_name(list[Inner]) == "list of Inner"
    assert refgen._type_name(dict[str, float]) == "dict of str to float"
    assert refgen._type_name(Inner) == "Inner"
    assert refgen._type_name("Signals | None") == "Signals or None"
