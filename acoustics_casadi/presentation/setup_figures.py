"""The set-up and design figures of a run, which need no simulation: drawn early.

``geometry`` (the room, its sources, loudspeakers and microphones), ``mode_shapes`` (every
nominal mode), ``frequencies`` (nominal against truth) and ``controllers`` (every H∞
controller's ``|K|`` against ``1/|W_a|`` and the sensitivity of its loop with the truth model),
drawn by :mod:`acoustics_casadi.presentation.figures_extra` from a :class:`SetupData`.

They come in two parts (:data:`PARTS`): the ``"room"`` figures (the first three) are known once
the models are built, the ``"design"`` figure (``controllers``) once the designs are made. A
run draws each part in a forked child as soon as its data exist (:func:`start_setup_figures`):
the room's while this process imports python-control and synthesises, the design's while it
simulates. A child keeps its files in memory and sends them back, and :func:`take_setup_figures`
writes them into the results folder once the run has one. No child touches a folder, so what a
failed or interrupted run leaves is decided by the run alone (see
:mod:`acoustics_casadi.core.parallel` for a child's life). Each part starts on a new figure, so
the files do not depend on which process drew which part.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from acoustics_casadi.core.parallel import CancelOnError, Forked, fork_start
from acoustics_casadi.presentation import figures_extra as fx
from acoustics_casadi.presentation.style import figure_bytes, pyplot, save_figure

__all__ = ["SetupData", "SetupJobs", "PARTS", "setup_data", "draw_setup", "start_setup_figures",
           "take_setup_figures"]

#: The parts of the set-up figures, in report order: the room's (known with the models) and the
#: design's (known with the designs).
PARTS = ("room", "design")


@dataclass(frozen=True)
class SetupData:
    """What the set-up figures draw (the room part needs only ``fem``, ``modes``, ``truth`` and
    the frequencies; the design part all of it).

    Attributes
    ----------
    fem : AcousticFEM or None
        The room's FEM (None: no geometry and no mode shapes).
    modes : ModeSet or None
        The nominal FEM modes.
    truth : Plant
        The truth plant the loops are closed with.
    nominal_hz, truth_hz : list of float
        Natural frequencies of the nominal and the truth model, Hz.
    designs : list of Design
        Every design; the weighted ones (with a generalized plant) are in ``controllers``
        (empty: the room part only).
    weights : Weights or None
        ``(W_a, W_s)`` of the H∞ designs.
    colors : dict
        Design name -> its colour (the same in every figure of the run).
    f_max_hz : float or None
        The top of the controllers figure, Hz (None: the room part only).
    """

    fem: object
    modes: object
    truth: object
    nominal_hz: list
    truth_hz: list
    designs: list = field(default_factory=list)
    weights: object = None
    colors: dict = field(default_factory=dict)
    f_max_hz: float | None = None


def setup_data(run, options) -> SetupData:
    """The :class:`SetupData` of a computed run.

    Parameters
    ----------
    run : RunData
        Every stage done (its results give the frequencies and the colours).
    options : FigureOptions
        Its ``f_max_hz`` (None: the top of the run's spectra).
    """
    res = run.results
    f_max = options.f_max_hz if options.f_max_hz is not None else float(np.max(run.spectra.f_hz))
    return SetupData(fem=run.fem, modes=run.modes, truth=run.plants[1],
                     nominal_hz=res.nominal_frequencies_hz, truth_hz=res.truth_frequencies_hz,
                     designs=run.designs, weights=run.weights,
                     colors={c.name: c.color for c in res.controllers}, f_max_hz=f_max)


def _gain_unit(out_unit: str, in_unit: str) -> str:
    """The dB reference of a controller's gain: ``"1 V/V"``, ``"1 (1/s)/Pa"``."""
    wrap = lambda u: f"({u})" if "/" in u else u          # noqa: E731
    return f"1 {wrap(out_unit)}/{wrap(in_unit)}" if out_unit != in_unit else f"1 {out_unit}/{in_unit}"


def _controllers(S: SetupData):
    """The controllers figure, or None without weighted designs."""
    weighted = [d for d in S.designs if d.generalized_plant is not None]
    if S.weights is None or not weighted or S.f_max_hz is None:
        return None
    f = np.geomspace(S.f_max_hz / 100, S.f_max_hz, 600)
    G = S.truth.freqresp(f)                          # controls -> sensors of the truth plant
    items = [(fx.loop_responses(None, d.controller, S.weights.W_a, f, plant=G), d.value,
              S.colors[d.name]) for d in weighted]
    return fx.controllers_figure(items, S.truth_hz, S.nominal_hz,
                                 k_unit=_gain_unit(S.truth.unit(S.truth.controls[0]),
                                                   S.truth.unit(S.truth.sensors[0])))


def _room(S: SetupData, options, add):
    """The room part: geometry and mode shapes (with a FEM), frequencies; returns the last
    figure (each reuses the one before)."""
    fig = None
    if S.fem is not None:
        fig = fx.geometry_figure(S.fem.mesh, dict(options.sources), dict(options.sensors),
                                 walls=dict(options.walls))
        add(fig, "geometry", "the room with its primary sources, loudspeakers and microphones")
        if S.modes is not None:
            fig = fx.mode_shapes_figure(S.fem.mesh, S.modes.shapes, S.modes.frequencies_hz,
                                        fig=fig)
            add(fig, "mode_shapes", "every nominal mode shape")
    fig = fx.frequencies_figure(S.nominal_hz, S.truth_hz, fig=fig)
    add(fig, "frequencies", "natural frequencies: nominal against truth model")
    return fig


def _design(S: SetupData, options, add):
    """The design part: the controllers figure (none without weighted designs)."""
    fig = _controllers(S)
    if fig is not None:
        add(fig, "controllers", "|K| of every H∞ controller against 1/|W_a|, and the sensitivity "
                                "of each loop with the truth model")
    return fig


_DRAW = {"room": _room, "design": _design}


def draw_setup(S: SetupData, options, save, parts=PARTS) -> list:
    """Draw the set-up figures of ``parts`` in report order; returns
    ``[(stem, caption, file names)]``.

    Parameters
    ----------
    S : SetupData
    options : FigureOptions
        The sources, microphones and walls of the geometry.
    save : callable
        ``save(fig, stem)`` writes (or keeps) one figure and returns its file names.
    parts : tuple of str
        Of :data:`PARTS`; each starts on a new figure.
    """
    unknown = [p for p in parts if p not in _DRAW]
    if unknown:
        raise ValueError(f"unknown set-up figure part {unknown[0]!r}: use one of {PARTS}")
    entries = []

    def add(fig, stem, caption):
        entries.append((stem, caption, tuple(save(fig, stem))))

    for part in parts:
        fig = _DRAW[part](S, options, add)
        if fig is not None:
            pyplot().close(fig)
    return entries


def to_folder(folder, formats):
    """The ``save`` of :func:`draw_setup` that writes ``folder/stem.*`` (the figure's own
    margins)."""
    return lambda fig, stem: [p.name for p in save_figure(fig, Path(folder) / stem, formats,
                                                          close=False, tight=False)]


def _in_memory(S: SetupData, options, parts) -> tuple:
    """``(entries, {file name: bytes})``: the set-up figures of ``parts`` drawn, nothing
    written."""
    files = {}

    def keep(fig, stem):
        out = figure_bytes(fig, stem, options.formats, tight=False)
        files.update(out)
        return list(out)

    return draw_setup(S, options, keep, parts), files


def start_setup_figures(S: SetupData, options, parts=PARTS) -> Forked:
    """Start drawing the set-up figures of ``parts`` in a forked child (into memory); returns
    the job for :func:`take_setup_figures`. Without a second process
    (``ACOUSTICS_CASADI_PROCESSES=1``, one core) nothing happens here and the figures are drawn
    when taken.

    Parameters
    ----------
    S : SetupData
    options : FigureOptions
    parts : tuple of str
        Of :data:`PARTS` (default: all).
    """
    return fork_start(lambda: _in_memory(S, options, parts))


class SetupJobs(CancelOnError):
    """The set-up figures' jobs of a run (:func:`start_setup_figures`), in report order, taken
    as one: :meth:`result` joins their entries and files, :meth:`cancel` (and leaving a ``with``
    block by an exception) ends every child.

    Examples
    --------
    >>> from acoustics_casadi.core.parallel import Forked
    >>> jobs = SetupJobs()
    >>> jobs.add(Forked(lambda: ([("a", "first", ("a.png",))], {"a.png": b"1"})))
    >>> jobs.add(Forked(lambda: ([("b", "second", ("b.png",))], {"b.png": b"2"})))
    >>> entries, files = jobs.result()
    >>> [e[0] for e in entries], sorted(files)
    (['a', 'b'], ['a.png', 'b.png'])
    """

    def __init__(self):
        self.jobs = []

    def add(self, job: Forked):
        self.jobs.append(job)

    def __bool__(self):
        return bool(self.jobs)

    def result(self) -> tuple:
        entries, files = [], {}
        try:
            for job in self.jobs:
                e, f = job.result()
                entries += e
                files.update(f)
        except BaseException:
            self.cancel()
            raise
        return entries, files

    def cancel(self):
        for job in self.jobs:
            job.cancel()


def take_setup_figures(job, folder) -> list:
    """Wait for the job of :func:`start_setup_figures` (or the :class:`SetupJobs` of a run) and
    write its files into ``folder`` (a failed child's figures are drawn here instead).

    Parameters
    ----------
    job : Forked or SetupJobs
    folder : Path
        The results folder (its partial folder while the run writes it).

    Returns
    -------
    list of (str, str, tuple)
        As :func:`draw_setup`.
    """
    entries, files = job.result()
    for name, data in files.items():
        (Path(folder) / name).write_bytes(data)
    return entries
