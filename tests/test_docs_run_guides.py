"""Documentation that runs, docs/*.md: the test of test_docs_run.py on the guides (a file of
their own so that xdist's ``--dist loadfile`` gives them to another worker than the README's)."""

from __future__ import annotations

import pytest

from docblocks import ALL_DOCS, check_block, params, repository_copies


@pytest.fixture(scope="session")
def copies(tmp_path_factory):
    return repository_copies(tmp_path_factory)


@pytest.mark.parametrize("block", params(ALL_DOCS[1:]))
def test_block_runs_and_prints_what_the_text_shows(block, copies):
    check_block(block, copies(block.doc))
