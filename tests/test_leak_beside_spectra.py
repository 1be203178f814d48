"""The leak sweep of a run computed by a second process beside the spectra (run.pipeline): the
same result as the sweep computed here on the same designs, the same with one process, and an
error in it the run's error."""

import os

import numpy as np
import pytest

from acoustics_casadi.core.parallel import parallel_enabled
from acoustics_casadi.run import pipeline
from acoustics_casadi.run.leaks import leak_stage
from helpers import load_edited

SMALL = dict(set={"hinf.alphas": [0.5], "simulation.duration_s": 0.3, "simulation.n_samples": 300,
                  "spectra.n_points": 400})


def _run(monkeypatch, processes: str):
    """The run with the leak stage's process and the designs it was given recorded."""
    seen = {}

    def recorded(truth, designs, nominal_has_mode):
        seen.update(pid=os.getpid(), args=(truth, designs, nominal_has_mode))
        return leak_stage(truth, designs, nominal_has_mode)

    monkeypatch.setenv("ACOUSTICS_CASADI_PROCESSES", processes)
    monkeypatch.setattr(pipeline, "leak_stage", recorded)
    return pipeline.compute_run(load_edited("paper2d", **SMALL)), seen


def _rows(leak):
    return [(r.name, r.stable, np.asarray(r.max_real_pole, dtype=float)) for r in leak.controllers]


@pytest.mark.skipif(not parallel_enabled(), reason="needs fork and two cores")
def test_the_sweep_beside_the_spectra_is_the_sweep_computed_here(monkeypatch):
    run, seen = _run(monkeypatch, "2")
    assert "pid" not in seen                      # it ran in the child: nothing recorded here
    truth, designs = run.plants[1], run.designs
    here, warnings = leak_stage(truth, designs, run.nominal.compliance is not None)
    assert run.results.leak.sweep_s == here.sweep_s
    for (n1, s1, p1), (n2, s2, p2) in zip(_rows(run.results.leak), _rows(here)):
        assert n1 == n2 and s1 == s2
        np.testing.assert_allclose(p1, p2, rtol=1e-12)
    leaks = [w for w in run.results.warnings if w.category == "leak"]
    assert [w.message for w in leaks] == [w.message for w in warnings]


def test_one_process_computes_it_here(monkeypatch):
    run, seen = _run(monkeypatch, "1")
    assert seen["pid"] == os.getpid() and run.results.leak is not None


def test_an_error_of_the_sweep_is_the_runs_error(monkeypatch):
    """A sweep that fails in the child is done again here (core.parallel), where it fails again:
    the run raises that error."""
    def failing(*args):
        raise ValueError("the leak sweep failed")

    monkeypatch.setattr(pipeline, "leak_stage", failing)
    with pytest.raises(ValueError, match="the leak sweep failed"):
        pipeline.compute_run(load_edited("paper2d", **SMALL))
