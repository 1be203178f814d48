"""The set-up figures of a run, started as soon as the designs exist (``run_model`` with figures).

The geometry, the mode shapes, the frequencies and the controllers figure need no simulation:
right after the ``synthesis`` stage :class:`EarlyFigures` forks a child that draws them into
memory (:func:`acoustics_casadi.presentation.setup_figures.start_setup_figures`) while this
process runs ``simulation`` and ``spectra``; the ``figures`` stage writes them into the partial
results folder beside the others (:func:`acoustics_casadi.run.outputs.write_outputs`). The child
writes no file, so the results folder stays complete or absent as before; any exception or
interrupt of the run ends the child (:meth:`EarlyFigures.__exit__`), and a failing child's
figures are drawn again in this process, which then raises its error. ``compute_run`` (no
folder) starts nothing.
"""

from __future__ import annotations

from acoustics_casadi.presentation.setup_figures import SetupData, start_setup_figures
from acoustics_casadi.run.settings import figure_options
from acoustics_casadi.run.summary import design_colors
from acoustics_casadi.run.truths import Designed, truth_kind

__all__ = ["EarlyFigures", "designed_setup"]


def designed_setup(ctx: Designed, f_max_hz: float) -> SetupData:
    """The :class:`SetupData` of a run up to its designs (what the summary will report: the
    frequencies of both plants' models, each design's colour).

    Parameters
    ----------
    ctx : Designed
    f_max_hz : float
        The top of the controllers figure, Hz.
    """
    nominal, truth = ctx.plants
    return SetupData(fem=ctx.fem, modes=ctx.modes, designs=ctx.designs, weights=ctx.weights,
                     truth=truth, nominal_hz=nominal.model.frequencies_hz.tolist(),
                     truth_hz=truth.model.frequencies_hz.tolist(),
                     colors=design_colors(ctx.designs), f_max_hz=f_max_hz)


class EarlyFigures:
    """The early set-up figures of one run: :meth:`start` after the synthesis, ``job`` for the
    ``figures`` stage; a context manager around the run that ends the child when it leaves.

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
        self.enabled, self.job = enabled, None

    def start(self, ctx: Designed):
        """Fork the child of the set-up figures (the hook after the synthesis), when the run
        makes them: figures on, ``[report] figures = "all"``, a truth model."""
        options = figure_options(ctx.cfg)
        if (self.enabled and options.setup and options.f_max_hz is not None
                and truth_kind(ctx.cfg).early_figures):
            self.job = start_setup_figures(designed_setup(ctx, options.f_max_hz), options)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if self.job is not None:
            self.job.cancel()      # after an error; a job already taken has no child left
        return False
