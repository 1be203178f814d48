"""Documentation that runs: every shell and Python block of README.md (docs/*.md: in
test_docs_run_guides.py, the same test on another xdist worker).

Each block runs in a private copy of the repository (one per document, so nothing is written into
the checkout), from the folder the text has reached by its ``cd`` lines, and must exit with 0.
Where the text shows the output (a ````text`` block right after, or ``$``/``>>>`` prompts with
output lines), the printed lines must be there, in order, with the same numbers to the printed
digits (timings aside). Blocks tagged ``<!-- no-run: why -->`` are skipped with that reason
(set-up, cluster and MPI commands), blocks tagged ``<!-- slow -->`` run under ``pytest -m slow``.
The conventions are in ``tests/docblocks.py``.
"""

from __future__ import annotations

import pytest

from docblocks import (ALL_DOCS, ROOT, blocks, check_block, compare_output, params,
                       repository_copies, run_block)

DOCS = ALL_DOCS[:1]            # the README; docs/*.md in test_docs_run_guides.py (another worker)


@pytest.fixture(scope="session")
def copies(tmp_path_factory):
    return repository_copies(tmp_path_factory)


@pytest.mark.parametrize("block", params(DOCS))
def test_block_runs_and_prints_what_the_text_shows(block, copies):
    check_block(block, copies(block.doc))


def test_every_document_has_its_blocks_classified():
    """Every fenced block is runnable, tagged no-run, or not a command (toml, text, an image...)."""
    seen = [b for doc in ALL_DOCS for b in blocks(doc)]
    assert sum(b.runnable for b in seen) >= 10
    for b in seen:
        if b.lang == "":
            assert not b.text.lstrip().startswith(("acoustics-casadi", "python", "pip", "$")), (
                f"{b.id}: a command in a block without a language; fence it as ```bash")


# ----------------------------------------------------------------------------- the comparison
def test_compare_ignores_timings_and_other_lines():
    printed = ("[   0.1 s] assembly\nwrote r: 15 figures (13.2 s)\n  factorised in 0.0 s\n"
               "  a: mode 1 7.2 dB, T60 0.203 s, anywhere +0.52 dB\n")
    assert compare_output("wrote r: 15 figures (35 s)\n  a: mode 1 7.2 dB, T60 0.203 s, "
                          "anywhere +0.52 dB", printed) == []


def test_compare_finds_changed_digits_missing_lines_and_order():
    printed = "mode 1 116.818\nmode 2 146.627\nT60 0.203 s, done\n"
    assert "numbers differ" in compare_output("mode 1 116.817", printed)[0]
    assert "numbers differ" in compare_output("T60 0.204 s, done", printed)[0]   # not a timing
    assert "not printed" in compare_output("wrote 10 figures", printed)[0]
    assert compare_output("mode 2 146.627\nmode 1 116.818", printed)       # out of order


def test_blocks_follow_cd_tags_and_output(tmp_path):
    md = tmp_path / "t.md"
    md.write_text("```bash\ncd examples/room\nls\n```\n\n```text\nroom.msh\n```\n\n"
                  "<!-- no-run: needs MPI -->\n```bash\nmpiexec x\n```\n\nprose\n\n```text\nnot output\n```\n"
                  "<!-- slow -->\n```pycon\n>>> 1 + 1\n2\n```\n")
    bs = blocks(md)
    assert [b.lang for b in bs] == ["bash", "text", "bash", "text", "pycon"]
    assert bs[0].cwd == "." and bs[2].cwd == "examples/room" and bs[4].cwd == "examples/room"
    assert bs[0].output is bs[1] and bs[2].output is None
    assert bs[2].tags == {"no-run": "needs MPI"} and "slow" in bs[4].tags
    assert bs[4].expected() == "2"
    proc = run_block(bs[4], ROOT)
    assert proc.returncode == 0 and compare_output(bs[4].expected(), proc.stdout) == []


def _contained(shown, actual, where=""):
    """Where the TOML the text shows differs from the model file (a string ending in "..." is
    a prefix; an array of tables is compared entry by entry)."""
    if isinstance(shown, dict):
        if not isinstance(actual, dict):
            return [f"{where}: a table in the text, {actual!r} in the file"]
        return [p for k, v in shown.items()
                for p in (_contained(v, actual[k], f"{where}.{k}".lstrip(".")) if k in actual
                          else [f"{where}.{k}: not in the file"])]
    if isinstance(shown, list) and shown and isinstance(shown[0], dict):
        return [p for k, (a, b) in enumerate(zip(shown, actual or [])) for p in _contained(a, b, f"{where}[{k}]")]
    if isinstance(shown, str) and shown.endswith("...") and isinstance(actual, str):
        return [] if actual.startswith(shown[:-3].rstrip(", ")) else [f"{where}: {shown!r} vs {actual!r}"]
    return [] if shown == actual else [f"{where}: the text shows {shown!r}, the file has {actual!r}"]


def test_the_tutorial_shows_its_model_file_as_it_is():
    """Every ```toml block of the tutorial is part of examples/room/room.toml, key by key."""
    import tomllib

    model = tomllib.loads((ROOT / "examples" / "room" / "room.toml").read_text())
    shown = [b for b in blocks(ROOT / "docs" / "tutorial.md") if b.lang == "toml"]
    assert len(shown) >= 5
    problems = [f"tutorial.md:{b.line}: {p}" for b in shown for p in _contained(tomllib.loads(b.text), model)]
    assert not problems, "\n".join(problems)
