"""core.parallel.fork_split: the same results forked or not, a failing child's half redone here,
and Ctrl-C (an exception in this process) ending the child."""

import os

import numpy as np
import pytest

from acoustics_casadi.core import parallel


def _work(seed):
    return np.linalg.eigvalsh(np.random.default_rng(seed).standard_normal((30, 30)))


def test_forked_equals_serial(monkeypatch):
    forked = parallel.fork_split(lambda: _work(1), lambda: (_work(2), os.getpid()))
    monkeypatch.setenv("ACOUSTICS_CASADI_PROCESSES", "1")
    assert not parallel.parallel_enabled()
    serial = parallel.fork_split(lambda: _work(1), lambda: (_work(2), os.getpid()))
    np.testing.assert_array_equal(forked[0], serial[0])
    np.testing.assert_array_equal(forked[1][0], serial[1][0])
    if hasattr(os, "fork") and (os.cpu_count() or 1) >= 2:
        assert forked[1][1] != os.getpid()          # computed by the child
    assert serial[1][1] == os.getpid()


def test_failing_child_is_redone_here():
    parent = os.getpid()

    def second():
        if os.getpid() != parent:
            raise RuntimeError("child fails")
        return "done here"

    assert parallel.fork_split(lambda: 1, second) == (1, "done here")


def test_exception_here_ends_the_child():
    with pytest.raises(KeyboardInterrupt):
        parallel.fork_split(lambda: (_ for _ in ()).throw(KeyboardInterrupt()),
                            lambda: __import__("time").sleep(30))
