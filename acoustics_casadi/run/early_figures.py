"""The set-up figures of a run, started as soon as their data exist (``run_model`` with figures).

The geometry, the mode shapes, the frequencies (the ``"room"`` part) and the controllers figure
(the ``"design"`` part) need no simulation. :class:`EarlyFigures` forks a child for each part
(:func:`acoustics_casadi.presentation.setup_figures.start_setup_figures`): the room's right after
the models are built (:meth:`EarlyFigures.start_room`), while this process imports python-control
and synthesises, and the design's right after the ``synthesis`` stage (:meth:`EarlyFigures.start`),
while it runs ``simulation`` and ``spectra``. The ``figures`` stage writes them into the partial
results folder beside the others (:func:`acoustics_casadi.run.outputs.write_outputs`). No child
writes a file, so the results folder stays complete or absent as before; any exception or
interrupt of the run ends the children (:meth:`EarlyFigures.__exit__`), and a failing child's
figures are drawn again in this process, which then raises its error. ``compute_run`` (no
folder) starts nothing.
"""

from __future__ import annotations

from acoustics_casadi.core.signals import interrupts_deferred
from acoustics_casadi.presentation.setup_figures import SetupData, SetupJobs, start_setup_figures
from acoustics_casadi.presentation.style import pyplot
from acoustics_casadi.run.settings import figure_options
from acoustics_casadi.run.summary import design_colors
from acoustics_casadi.run.truths import Designed, truth_kind

__all__ = ["EarlyFigures", "designed_setup", "room_setup"]


def room_setup(fem, modes, plants) -> SetupData:
    """The :class:`SetupData` of the room part, known once the models are built (the
    frequencies of both plants' models, as the summary will report them).

    Parameters
    ----------
    fem : AcousticFEM or None
    modes : ModeSet or None
    plants : (Plant, Plant)
        Nominal and truth plant.
    """
    nominal, truth = plants
    return SetupData(fem=fem, modes=modes, truth=truth,
                     nominal_hz=nominal.model.frequencies_hz.tolist(),
                     truth_hz=truth.model.frequencies_hz.tolist())


def designed_setup(ctx: Designed, f_max_hz: float) -> SetupData:
    """The :class:`SetupData` of a run up to its designs (what the summary will report: the
    frequencies of both plants' models, each design's colour).

    Parameters
    ----------
    ctx : Designed
    f_max_hz : float
        The top of the controllers figure, Hz.
    """
    room = room_setup(ctx.fem, ctx.modes, ctx.plants)
    return SetupData(fem=room.fem, modes=room.modes, truth=room.truth,
                     nominal_hz=room.nominal_hz, truth_hz=room.truth_hz, designs=ctx.designs,
                     weights=ctx.weights, colors=design_colors(ctx.designs), f_max_hz=f_max_hz)


class EarlyFigures:
    """The early set-up figures of one run: :meth:`start_room` once the models are built,
    :meth:`start` after the synthesis, ``job`` (a :class:`SetupJobs`, None when nothing was
    started) for the ``figures`` stage; a context manager around the run that ends the children
    when it leaves.

    Parameters
    ----------
    enabled : bool
        The run makes figures.

    Examples
    --------
    >>> with EarlyFigures(enabled=False) as early:
    ...     early.job is None
    True
    """

    def __init__(self, enabled: bool):
        self.enabled, self._jobs = enabled, SetupJobs()

    @property
    def job(self) -> SetupJobs | None:
        return self._jobs if self._jobs else None

    def _options(self, cfg):
        """The figure options when the run draws set-up figures early (figures on, ``[report]
        figures = "all"``, a truth model), else None."""
        options = figure_options(cfg)
        if (self.enabled and options.setup and options.f_max_hz is not None
                and truth_kind(cfg).early_figures):
            return options
        return None

    def start_room(self, cfg, fem, modes, plants):
        """Fork the child of the room figures (the hook after the models)."""
        options = self._options(cfg)
        if options is not None:
            with interrupts_deferred():       # Ctrl-C inside an extension's import: held back
                pyplot()     # loaded before the fork (python-control loads it here next): shared
            self._jobs.add(start_setup_figures(room_setup(fem, modes, plants), options,
                                               ("room",)))

    def start(self, ctx: Designed):
        """Fork the child of the design figure (the hook after the synthesis); the room's too
        when :meth:`start_room` was not called."""
        options = self._options(ctx.cfg)
        if options is not None:
            parts = ("design",) if self._jobs else ("room", "design")
            self._jobs.add(start_setup_figures(designed_setup(ctx, options.f_max_hz), options,
                                               parts))

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self._jobs.cancel()        # after an error; a job already taken has no child left
        return False
