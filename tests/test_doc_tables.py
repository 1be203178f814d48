"""Every generated table has as many cells in each row as in its header.

A ``|`` in a cell's text (``|K| of every H∞ controller``, a type ``float | None``) must be written
``\\|`` in Markdown, or the row splits into more cells than its header has (GitHub's tables drop
the extra cells, other viewers shift the row). Checked on the report of a real run (``report.md``
and the rows of ``report.html``) and on the two generated references.
"""

from __future__ import annotations

import importlib.util
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_SEP = re.compile(r"^\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*$")


def _cells(line: str) -> int:
    """The cells of a pipe-table row: split at every ``|`` not escaped by a backslash."""
    s = line.strip()
    s = s[1:] if s.startswith("|") else s
    s = s[:-1] if s.endswith("|") and not s.endswith("\\|") else s
    return len(re.split(r"(?<!\\)\|", s))


def table_problems(md: str) -> list:
    """``line: n cells, header m`` for every table row of ``md`` whose cell count is not its
    header's (fenced code blocks skipped)."""
    lines, out, fence, i = md.splitlines(), [], False, 0
    while i < len(lines):
        s = lines[i].strip()
        if s.startswith("```"):
            fence = not fence
        elif not fence and s.startswith("|") and i + 1 < len(lines) and _SEP.match(lines[i + 1].strip()):
            n = _cells(s)
            j = i + 2
            while j < len(lines) and lines[j].strip().startswith("|"):
                if _cells(lines[j]) != n:
                    out.append(f"line {j + 1}: {_cells(lines[j])} cells, header {n}: {lines[j][:120]}")
                j += 1
            i = j
            continue
        i += 1
    return out


class _Rows(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tables, self._cur = [], None

    def handle_starttag(self, tag, attrs):
        if tag == "table":
            self._cur = []
            self.tables.append(self._cur)
        elif tag == "tr" and self._cur is not None:
            self._cur.append(0)
        elif tag in ("td", "th") and self._cur:
            self._cur[-1] += 1


@pytest.fixture(scope="module")
def refgen():
    spec = importlib.util.spec_from_file_location("refgen", ROOT / "docs" / "_ext" / "refgen.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_checker_sees_a_split_row():
    md = "| a | b |\n|---|---|\n| \\|K\\| | x |\n| |K| | x |\n"
    assert len(table_problems(md)) == 1 and "line 4" in table_problems(md)[0]


def test_report_md_and_html_tables(paper_run_folder):
    from acoustics_casadi.presentation.html import render_html_report

    md = (paper_run_folder.out / "report.md").read_text(encoding="utf-8")
    assert md.count("|---") >= 3
    assert table_problems(md) == []
    p = _Rows()
    p.feed(render_html_report(paper_run_folder.out))
    assert len(p.tables) >= 3
    for rows in p.tables:
        assert rows and all(n == rows[0] for n in rows), rows


@pytest.mark.parametrize("which", ["model_file_markdown", "results_file_markdown"])
def test_reference_tables(refgen, which):
    md = getattr(refgen, which)()
    assert md.count("|") > 20
    assert table_problems(md) == []
