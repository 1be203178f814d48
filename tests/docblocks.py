"""The code blocks of the Markdown documentation, as things to run (used by test_docs_run.py).

:func:`blocks` reads a Markdown file into :class:`Block` s: every fenced block with its language,
its line, the folder it runs from and its tags; :func:`run_block` runs one in a copy of the
repository; :func:`compare_output` compares what it printed with the output the text shows.

Conventions of the documents (what a writer does):

* A ````bash`` / ````sh`` / ````console`` block is shell, a ````python`` / ````pycon`` block Python.
  In ````console`` blocks the lines after ``$ `` are commands and the lines after them their
  output; in ````pycon`` blocks ``>>>`` / ``...`` lines are code and the others its output.
* The folder: every block of a document starts in the repository's root, moved by the ``cd DIR``
  lines of the shell blocks before it (the reader's shell session).
* The output: a ````text`` block right after a runnable block (nothing but blank lines between),
  or one with ``<!-- output -->`` on the line before its fence, is what the block before it
  prints. Its lines must appear in that order in what the command prints (other printed lines
  may come between); their numbers must be equal to the printed digits, except timings (a
  number followed by `` s)`` or `` s]``, or after ``took`` / ``in`` and followed by `` s``).
* Tags, an HTML comment on the line right before the fence: ``<!-- no-run: why -->`` (set-up
  commands, cluster or MPI commands that cannot run here: skipped and reported),
  ``<!-- slow -->`` (more than about 20 s: run under ``pytest -m slow``).
"""

from __future__ import annotations

import os
import posixpath
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Block", "blocks", "run_block", "compare_output", "SHELL", "PYTHON", "ROOT", "ALL_DOCS",
           "params", "repository_copies", "check_block"]

SHELL = ("bash", "sh", "shell", "console")
PYTHON = ("python", "py", "pycon")
_FENCE = re.compile(r"^( {0,4})(```+|~~~+)\s*([\w{}.+-]*)")
_TAG = re.compile(r"^<!--\s*(no-run|slow|output)\s*:?\s*(.*?)\s*-->\s*$")
_NUM = r"[-+−]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?"
_TIMING = re.compile(rf"(?:(?<=took )|(?<=\bin ))({_NUM})(?= ?s\b)|({_NUM})(?= ?s[)\]])")
_NUMBER = re.compile(_NUM)


@dataclass
class Block:
    """One fenced code block of a Markdown file.

    Attributes
    ----------
    doc : Path
        The Markdown file.
    line : int
        Line of the opening fence (1-based).
    lang : str
        The fence's language (``""`` without one).
    text : str
        The block's content.
    cwd : str
        The folder the block runs from, relative to the repository's root (POSIX, ``"."``).
    tags : dict
        ``{"no-run": reason, "slow": "", "output": ""}``, the tags it carries.
    output : Block or None
        The ````text`` block showing what this block prints.
    """

    doc: Path
    line: int
    lang: str
    text: str
    cwd: str = "."
    tags: dict = field(default_factory=dict)
    output: "Block | None" = None

    @property
    def runnable(self) -> bool:
        """Shell or Python."""
        return self.lang in SHELL + PYTHON

    @property
    def id(self) -> str:
        """``file:line`` (the test id)."""
        return f"{self.doc.name}:{self.line}"

    def expected(self) -> str:
        """The output the text shows: the following ````text`` block and the prompt blocks'
        output lines."""
        parts = [self.output.text] if self.output is not None else []
        if self.lang in ("console", "pycon"):
            parts.insert(0, "\n".join(ln for ln in self.text.splitlines()
                                       if ln.strip() and not _is_prompt(self.lang, ln)))
        return "\n".join(p for p in parts if p.strip())


def _is_prompt(lang, line) -> bool:
    if lang == "console":
        return line.startswith("$ ")
    return line.startswith((">>> ", "... ")) or line.rstrip() in (">>>", "...")


def _cd(cwd: str, text: str, lang: str) -> str:
    """The folder after the ``cd`` lines of a shell block."""
    for line in text.splitlines():
        line = line[2:] if lang == "console" and line.startswith("$ ") else line
        for cmd in re.split(r"&&|;", line.split("#")[0]):
            words = shlex.split(cmd) if cmd.strip() else []
            if words[:1] == ["cd"] and len(words) == 2:
                cwd = posixpath.normpath(posixpath.join(cwd, words[1]))
    return cwd


def blocks(doc) -> list:
    """Every fenced block of the Markdown file ``doc``, in order (see the module docstring).

    Parameters
    ----------
    doc : str or Path

    Returns
    -------
    list of Block
    """
    doc = Path(doc)
    lines = doc.read_text(encoding="utf-8").splitlines()
    out, cwd, i, last_end = [], ".", 0, -10
    while i < len(lines):
        m = _FENCE.match(lines[i])
        if not m:
            i += 1
            continue
        indent, fence, lang = len(m.group(1)), m.group(2), m.group(3).lower()
        j = i + 1
        while j < len(lines) and not lines[j].strip().startswith(fence):
            j += 1
        tags, k = {}, i - 1
        while k >= 0 and (t := _TAG.match(lines[k].strip())):
            tags[t.group(1)] = t.group(2)
            k -= 1
        # a fence indented by `indent` (in a list item): strip that much, never the code's own
        body = [ln[indent:] if not indent or ln[:indent].isspace() else ln.lstrip()
                for ln in lines[i + 1:j]]
        b = Block(doc, i + 1, lang, "\n".join(body), cwd, tags)
        prev = out[-1] if out else None
        adjacent = all(not s.strip() for s in lines[last_end + 1:i]) and prev is not None
        if lang == "text" and prev is not None and prev.runnable and prev.output is None and (
                "output" in tags or adjacent):
            prev.output = b
        if lang in SHELL:
            cwd = _cd(cwd, b.text, lang)
        out.append(b)
        last_end, i = j, j + 1
    return out


def _pycon_driver(text: str) -> str:
    """A script that runs a ``pycon`` block statement by statement, printing values as the
    interpreter does."""
    chunks, cur = [], []
    for line in text.splitlines():
        if line.startswith(">>> ") or line.rstrip() == ">>>":
            if cur:
                chunks.append("\n".join(cur))
            cur = [line[4:]]
        elif line.startswith("... ") or line.rstrip() == "...":
            cur.append(line[4:])
    if cur:
        chunks.append("\n".join(cur))
    return ("import code, sys\n_i = code.InteractiveInterpreter()\n"
            f"for _src in {chunks!r}:\n"
            "    if _i.runsource(_src + '\\n', symbol='single') or getattr(sys, 'last_value', None):\n"
            "        sys.exit(1)\n")


def run_block(block: Block, root, timeout: float = 900.0) -> subprocess.CompletedProcess:
    """Run ``block`` from its folder in the copy ``root`` of the repository.

    The commands find ``python``, ``acoustics-casadi`` (and ``gmsh``) of the running
    interpreter's environment and the package of ``root``; matplotlib draws with Agg.

    Parameters
    ----------
    block : Block
    root : str or Path
        A copy of the repository (the block may write into it).
    timeout : float
        Seconds.

    Returns
    -------
    subprocess.CompletedProcess
        ``stdout`` holds stdout and stderr, interleaved.
    """
    root = Path(root)
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(root), PYTHONUNBUFFERED="1",
               PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    cwd = root / block.cwd
    if block.lang in SHELL:
        text = block.text
        if block.lang == "console":
            text = "\n".join(ln[2:] for ln in text.splitlines() if ln.startswith("$ "))
        cmd = ["bash", "-e", "-o", "pipefail", "-c", text]
    elif block.lang == "pycon":
        cmd = [sys.executable, "-c", _pycon_driver(block.text)]
    else:
        cmd = [sys.executable, "-c", block.text]
    return subprocess.run(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, timeout=timeout)


def _skeleton(line: str) -> str:
    line = _TIMING.sub("<t>", line)
    return " ".join(_NUMBER.sub("#", line).split())


def _numbers(line: str) -> list:
    return [n.replace("−", "-") for n in _NUMBER.findall(_TIMING.sub("<t>", line))]


def compare_output(expected: str, printed: str) -> list:
    """The differences between the output a document shows and what was printed.

    Parameters
    ----------
    expected : str
        The lines the document shows.
    printed : str
        What the command printed.

    Returns
    -------
    list of str
        One message per shown line that was not printed (in that order) or printed with other
        numbers (timings aside); empty when they agree.
    """
    got = printed.splitlines()
    problems, p = [], 0
    for e in (ln for ln in expected.splitlines() if ln.strip()):
        sk, nums = _skeleton(e), _numbers(e)
        same = [k for k in range(p, len(got)) if _skeleton(got[k]) == sk]
        if not same:
            problems.append(f"not printed: {e.strip()!r}")
            continue
        hit = next((k for k in same if _numbers(got[k]) == nums), None)
        if hit is None:
            problems.append(f"numbers differ:\n    the text shows {e.strip()!r}\n    printed        "
                            f"{got[same[0]].strip()!r}")
            p = same[0] + 1
        else:
            p = hit + 1
    return problems


# ----------------------------------------------------------------------------- the test's parts
ROOT = Path(__file__).resolve().parents[1]
#: Every document whose blocks run: the README and docs/*.md.
ALL_DOCS = [ROOT / "README.md"] + sorted((ROOT / "docs").glob("*.md"))
_IGNORE = (".git", ".venv", "out", "results", "_build", "_generated", "__pycache__",
           ".pytest_cache", "*.partial-*", "*.egg-info")


def params(docs) -> list:
    """One ``pytest.param`` per runnable block of ``docs``, marked skip (no-run) or slow."""
    import pytest
    out = []
    for doc in docs:
        for b in blocks(doc):
            if not b.runnable:
                continue
            marks = []
            if "no-run" in b.tags:
                marks.append(pytest.mark.skip(reason=f"no-run: {b.tags['no-run'] or 'no reason given'}"))
            if "slow" in b.tags:
                marks.append(pytest.mark.slow)
            out.append(pytest.param(b, id=b.id, marks=marks))
    return out


def repository_copies(tmp_path_factory):
    """``document -> a copy of the repository`` (made on first use, one per document)."""
    import shutil
    made = {}

    def get(doc: Path) -> Path:
        if doc not in made:
            dst = tmp_path_factory.mktemp(f"docs_{doc.stem}") / "repo"
            shutil.copytree(ROOT, dst, ignore=shutil.ignore_patterns(*_IGNORE), symlinks=True)
            made[doc] = dst
        return made[doc]

    return get


def check_block(block: Block, root: Path) -> None:
    """Run ``block`` in the copy ``root``: exit code 0, and the output the text shows printed."""
    (root / block.cwd).mkdir(parents=True, exist_ok=True)
    proc = run_block(block, root)
    where = f"{block.doc.relative_to(ROOT)}, line {block.line} (run from {block.cwd})"
    assert proc.returncode == 0, (f"{where}: exit code {proc.returncode}\n--- block\n{block.text}\n"
                                  f"--- output (last 3000 characters)\n{proc.stdout[-3000:]}")
    expected = block.expected()
    if expected:
        problems = compare_output(expected, proc.stdout)
        assert not problems, (f"{where}: the output the text shows is not what the block prints "
                              f"(run it, copy its output):\n" + "\n".join(problems)
                              + f"\n--- printed\n{proc.stdout[-4000:]}")
