"""The set-up figures drawn early (issue 21): a forked child started once the models are built
draws geometry, mode shapes and frequencies while the run imports python-control and
synthesises, a second one started right after the synthesis the controllers while it simulates.

* the same figure files, the same FigureEntry list (file, caption, order) and the same pixels
  as one process (``ACOUSTICS_CASADI_PROCESSES=1``) and as the figures drawn from the finished
  run (``make_figures`` without an early job);
* an exception inside the early child: the figures drawn again here (a child-only failure) or
  the parent's one-line error, no partial folder, no child left; Ctrl-C during the simulation
  ends the child;
* ``compute_run`` starts nothing.
"""

import json
import os
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from acoustics_casadi.cli.main import main
from acoustics_casadi.core.parallel import parallel_enabled
from acoustics_casadi.presentation import figures_extra, setup_figures
from acoustics_casadi.presentation.errors import PresentationError
from acoustics_casadi.presentation.figureset import make_figures
from acoustics_casadi.run import early_figures, pipeline
from helpers import edited_text, load_edited

CHANGES = dict(set={"hinf.alphas": [0.5], "simulation.duration_s": 0.3,
                    "simulation.n_samples": 300, "spectra.n_points": 400})
SETUP = ["geometry.png", "mode_shapes.png", "frequencies.png", "controllers.png"]


@pytest.fixture
def same_modes(monkeypatch):
    """Every run of the test reduces with the same mode arrays (the eigensolver's signs and
    last digits may differ from one call to the next, and the mode shapes figure with them)."""
    cache = {}
    compute = pipeline.compute_modes

    def cached(fem, n):
        if n not in cache:
            cache[n] = compute(fem, n)
        return cache[n]

    monkeypatch.setattr(pipeline, "compute_modes", cached)


@pytest.fixture(autouse=True)
def _earlier_children():
    """The children this worker already had (another test's server, say): not this test's."""
    global _BEFORE
    _BEFORE = set(_all_children())
    yield


_BEFORE = set()


def _children() -> list:
    """This test's processes (zombies included) whose parent is this process: those it did not
    have before the test."""
    return [p for p in _all_children() if p not in _BEFORE]


def _all_children() -> list:
    """The processes (zombies included) whose parent is this process."""
    me, out = os.getpid(), []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue                                   # ended meanwhile
        if int(fields[1]) == me:
            out.append(int(stat.parent.name))
    return out


def _figures(out: Path) -> tuple:
    """``(figure files, report.md's figure lines, results.json's figure list)`` of a folder."""
    files = sorted(p.name for p in out.iterdir() if p.suffix == ".png")
    report = [line for line in (out / "report.md").read_text().splitlines() if ".png" in line]
    return files, report, json.loads((out / "results.json").read_text())["files"]["figures"]


def _same_pixels(a: Path, b: Path, names):
    for n in names:
        x, y = np.asarray(Image.open(a / n)), np.asarray(Image.open(b / n))
        assert x.shape == y.shape and np.array_equal(x, y), n


def _partials(tmp_path) -> list:
    return [p.name for p in tmp_path.rglob("*") if ".partial-" in p.name]


def _record_order(monkeypatch) -> list:
    """What a run starts, in order: each set-up figures job (its parts, how many designs it
    has) and the loading of the design kinds (which imports python-control)."""
    order = []
    start, requests = early_figures.start_setup_figures, pipeline.design_requests

    def recorded(S, options, parts):
        order.append(("figures", tuple(parts), len(S.designs)))
        return start(S, options, parts)

    def designs(*args, **kwargs):
        order.append(("designs",))
        return requests(*args, **kwargs)

    monkeypatch.setattr(early_figures, "start_setup_figures", recorded)
    monkeypatch.setattr(pipeline, "design_requests", designs)
    return order


@pytest.mark.skipif(not parallel_enabled(), reason="needs fork and two cores")
def test_forked_and_one_process_give_the_same_figures(tmp_path, monkeypatch, same_modes):
    """The figures of the two children (the room's forked once the models exist, before the
    design kinds and python-control are loaded; the design's after the synthesis) are those of
    one process."""
    cfg = load_edited("paper2d", **CHANGES)
    order = _record_order(monkeypatch)
    pipeline.run_model(cfg, tmp_path / "two", quiet=True)
    assert order == [("figures", ("room",), 0), ("designs",), ("figures", ("design",), 2)]
    assert _children() == []
    monkeypatch.setenv("ACOUSTICS_CASADI_PROCESSES", "1")
    pipeline.run_model(cfg, tmp_path / "one", quiet=True)
    two, one = _figures(tmp_path / "two"), _figures(tmp_path / "one")
    assert two == one
    assert two[2][-4:] == SETUP                        # the set-up figures last, in this order
    _same_pixels(tmp_path / "two", tmp_path / "one", one[0])


def test_early_setup_equals_the_setup_of_the_finished_run(tmp_path):
    """What the child draws from (known after the synthesis) is what the finished run holds, and
    make_figures with the early job writes the files and entries it writes without one."""
    cfg = load_edited("paper2d", **CHANGES)
    seen = {}
    run = pipeline._compute(cfg, None, on_designed=lambda ctx: seen.setdefault("ctx", ctx))
    opts = run.settings.figures
    early = early_figures.designed_setup(seen["ctx"], opts.f_max_hz)
    late = setup_figures.setup_data(run, opts)
    for field in ("nominal_hz", "truth_hz", "colors", "f_max_hz"):
        assert getattr(early, field) == getattr(late, field), field
    room = early_figures.room_setup(seen["ctx"].fem, seen["ctx"].modes, seen["ctx"].plants)
    assert (room.nominal_hz, room.truth_hz) == (late.nominal_hz, late.truth_hz)
    assert (early.fem, early.modes, early.designs, early.weights, early.truth) == \
           (late.fem, late.modes, late.designs, late.weights, late.truth)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    without = make_figures(run, tmp_path / "a", opts)
    with_job = make_figures(run, tmp_path / "b", opts,
                            setup=setup_figures.start_setup_figures(early, opts))
    assert with_job == without                         # FigureEntry: file, caption, paper, files
    names = sorted(p.name for p in (tmp_path / "a").iterdir())
    assert names == sorted(p.name for p in (tmp_path / "b").iterdir())
    assert all((tmp_path / "a" / n).read_bytes() == (tmp_path / "b" / n).read_bytes()
               for n in names)
    assert _children() == []


def _fail_controllers_figure(monkeypatch, only_in_child: bool):
    parent, real = os.getpid(), figures_extra.controllers_figure

    def failing(*args, **kwargs):
        if only_in_child and os.getpid() == parent:
            return real(*args, **kwargs)
        raise PresentationError("the controllers figure cannot be drawn")

    monkeypatch.setattr(figures_extra, "controllers_figure", failing)


def test_a_child_only_failure_is_drawn_again_here(tmp_path, monkeypatch):
    _fail_controllers_figure(monkeypatch, only_in_child=True)
    pipeline.run_model(load_edited("paper2d", **CHANGES), tmp_path / "out", quiet=True)
    files, _, listed = _figures(tmp_path / "out")
    assert listed[-4:] == SETUP and set(SETUP) <= set(files)
    assert _children() == [] and _partials(tmp_path) == []


def test_an_error_of_the_early_figures_is_one_line_and_leaves_nothing(tmp_path, monkeypatch,
                                                                    capsys):
    _fail_controllers_figure(monkeypatch, only_in_child=False)
    model = tmp_path / "small.toml"
    model.write_text(edited_text("paper2d", **CHANGES))
    out = tmp_path / "out"
    assert main(["run", str(model), "--out", str(out), "--quiet"]) == 2
    err = [line for line in capsys.readouterr().err.splitlines() if " WARNING (" not in line]
    assert err == ["acoustics-casadi: error: the controllers figure cannot be drawn"]
    assert not out.exists() and _partials(tmp_path) == []
    assert _children() == []


def test_ctrl_c_during_the_simulation_ends_the_early_child(tmp_path, monkeypatch):
    started = []
    start = early_figures.start_setup_figures

    def recorded(*args):
        job = start(*args)
        started.append(job)
        return job

    def interrupted(*args, **kwargs):
        assert len(started) == 2                     # the children draw while this simulates
        raise KeyboardInterrupt

    monkeypatch.setattr(early_figures, "start_setup_figures", recorded)
    monkeypatch.setattr(pipeline, "simulate", interrupted)
    with pytest.raises(KeyboardInterrupt):
        pipeline.run_model(load_edited("paper2d", **CHANGES), tmp_path / "out", quiet=True)
    assert _children() == [] and not (tmp_path / "out").exists() and _partials(tmp_path) == []


def test_a_failed_synthesis_ends_the_room_child(tmp_path, monkeypatch, capsys):
    """The room's child draws while the designs are made: a synthesis error is the run's one
    line, and the child, the folder and its partial folder are gone."""
    from acoustics_casadi.synthesis.errors import SynthesisError

    started = []
    start = early_figures.start_setup_figures

    def recorded(*args):
        started.append(start(*args))
        return started[-1]

    def failing(*args, **kwargs):
        assert len(started) == 1                     # the room's child draws meanwhile
        raise SynthesisError("no controller: the weights cannot be met")

    monkeypatch.setattr(early_figures, "start_setup_figures", recorded)
    monkeypatch.setattr(pipeline, "design_controllers", failing)
    model = tmp_path / "small.toml"
    model.write_text(edited_text("paper2d", **CHANGES))
    out = tmp_path / "out"
    assert main(["run", str(model), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["acoustics-casadi: error: no controller: the weights cannot be met"]
    assert not out.exists() and _partials(tmp_path) == [] and _children() == []


def test_an_unknown_part_is_refused():
    with pytest.raises(ValueError, match="unknown set-up figure part 'walls'"):
        setup_figures.draw_setup(None, None, None, parts=("room", "walls"))


def test_compute_run_starts_no_figures(monkeypatch):
    def refuse(*args):
        raise AssertionError("compute_run started figures")

    monkeypatch.setattr(early_figures, "start_setup_figures", refuse)
    run = pipeline.compute_run(load_edited("paper2d", **CHANGES))
    assert [c.name for c in run.results.controllers] == ["hinf_alpha0.5", "lqg"]
