"""The ``figures`` stage: every figure of a run, with its caption (for ``report.md``).

The paper's figures (:mod:`acoustics_casadi.presentation.figures`, one reused Agg figure):

* ``impulse_hinf``: ``E(t)``, the open room and every α (Fig. 10); ``impulse_all`` with LQG;
* ``spectra_hinf``: the energy spectra of every α on one plot;
* ``spectrum_<controller>``: the energy spectrum with and without each controller (Figs. 11-14);
* ``pressure_<controller>``: the pressure spectrum at each microphone.

The spectra mark the bands of the metrics with two thin lines and their legend entries:
"controlled band ends (mode n)" (dashed, truth mode ``n``, ``n`` the nominal model's mode count)
and "residual band starts (mode n+1)" (dash-dotted, truth mode ``n + 1``).

With ``[report] figures = "all"`` (the default) also the set-up and design figures
(:mod:`acoustics_casadi.presentation.figures_extra`): ``geometry``, ``mode_shapes`` (every nominal
mode), ``frequencies`` (nominal against truth) and ``controllers`` (every H∞ controller's Bode
magnitude against ``1/|W_a|`` and the sensitivity of its loop with the truth model, one colour
per controller as in the other figures; :mod:`acoustics_casadi.presentation.setup_figures`, which
a run starts early, in a second process beside its simulation).

A controller unstable with the truth model has no closed-loop curve: every figure it would
be in carries a note saying so, and its ``spectrum_<controller>`` shows the open room with that
note. Files: PNG at 200 dpi plus the other ``[report] formats``; the report embeds the PNG.
"""

from __future__ import annotations

from contextlib import nullcontext
from dataclasses import dataclass, field

import numpy as np

from acoustics_casadi.core.parallel import fork_split
from acoustics_casadi.presentation.figures import Curve, FigureWriter, band_lines, metrics_text
from acoustics_casadi.presentation.setup_figures import (draw_setup, setup_data,
                                                         take_setup_figures, to_folder)
from acoustics_casadi.presentation.style import OPEN_COLOR, spectrum_unit
from acoustics_casadi.synthesis.designs import kind, kinds

__all__ = ["FigureEntry", "FigureOptions", "make_figures"]


@dataclass(frozen=True)
class FigureOptions:
    """What the figures take from the model file, unpacked by the run
    (:func:`acoustics_casadi.run.settings.figure_options`).

    Attributes
    ----------
    formats : tuple of str
        ``[report] formats``: PNG (200 dpi, always) plus any of ``"pdf"``, ``"svg"``.
    setup : bool
        ``[report] figures = "all"``: the set-up and design figures too (geometry, mode shapes,
        frequencies, controllers); False: the paper's only.
    f_max_hz : float or None
        ``[spectra] f_max_hz``, the top of the controllers figure, Hz (None: the spectra's top).
    sources : dict
        Source name -> ``{"role": ..., "point": [...]}`` (or its region), for the geometry.
    sensors : dict
        Microphone name -> position, m.
    walls : dict
        ``[damping] walls``: wall tag -> normal impedance (Pa·s/m), drawn on the geometry.

    Examples
    --------
    >>> FigureOptions(formats=("png", "pdf")).setup, FigureOptions().formats
    (False, ('png',))
    """

    formats: tuple = ("png",)
    setup: bool = False
    f_max_hz: float | None = None
    sources: dict = field(default_factory=dict)
    sensors: dict = field(default_factory=dict)
    walls: dict = field(default_factory=dict)


@dataclass(frozen=True)
class FigureEntry:
    """One figure of the report: PNG file name, caption, the paper's figure it follows and every
    file written for it (one per format)."""

    file: str
    caption: str
    paper: str = ""
    files: tuple = ()


class _Figures:
    """The state of the figures stage: the run, the folder, colours and the writer."""

    def __init__(self, run, folder, options: FigureOptions):
        self.run, self.folder, self.options = run, folder, options
        self.formats = tuple(options.formats)
        self.writer = FigureWriter(self.formats)
        res = run.results
        self.colors = {c.name: c.color for c in res.controllers}
        self.unit = res.units.energy_symbol
        self.spec_unit = spectrum_unit(2 if self.unit == "J/m" else 3)
        self.truth_hz = np.asarray(res.truth_frequencies_hz)
        n = res.bands.controlled.n_modes if res.bands is not None else res.nominal.n_modes
        self.f_lines = band_lines(self.truth_hz, n)     # truth modes n and n + 1
        self.entries = []

    def add(self, stem, caption, paper, files):
        names = tuple(p.name for p in files)
        self.entries.append(FigureEntry(f"{stem}.png", caption, paper, names))

    def label(self, c) -> str:
        return c.label

    def families(self) -> list:
        """``(DesignKind, [ControllerResult])`` per design kind with a design parameter (a family
        of designs), in registry order."""
        ctrls = self.run.results.controllers
        out = []
        for k in kinds():
            fam = [c for c in ctrls if c.kind == k.name]
            if fam and k.parameter is not None:
                out.append((k, fam))
        return out

    def dropped(self, controllers) -> list:
        return [f"{self.label(c)}: UNSTABLE with the truth model (max Re p = "
                f"{c.max_real_pole:.3g} 1/s), not shown" for c in controllers
                if not c.stable_with_truth]


def _suffix(run, p) -> str:
    return "" if p == run.transducers.primary else f"@{p}"


def _impulse(F: _Figures):
    run, tr = F.run, F.run.transducers
    ctrls = run.results.controllers
    for p in tr.primaries:
        resp, sx = run.simulation.responses[p], _suffix(run, p)
        src = f" of {p}" if len(tr.primaries) > 1 else ""
        t = resp["open"].t
        open_curve = Curve("open room", resp["open"].energy, OPEN_COLOR)
        shown = []
        for k, fam in F.families():
            curves = [open_curve] + [Curve(F.label(c), resp[c.name].energy, F.colors[c.name])
                                     for c in fam if c.name in resp]
            files = F.writer.impulse(F.folder / f"impulse_{k.name}{sx}", t, curves, unit=F.unit,
                                     title=f"Energy after a unit impulse{src}, {k.title} control, "
                                           f"every {k.symbol}", dropped=F.dropped(fam))
            F.add(f"impulse_{k.name}{sx}", f"E(t) after a unit impulse{src}, open room and every "
                  f"{k.symbol} ({k.title})", k.paper_impulse, files)
            shown += fam
        if len({c.kind for c in ctrls}) > 1:
            curves = [open_curve] + [Curve(F.label(c), resp[c.name].energy, F.colors[c.name])
                                     for c in ctrls if c.name in resp]
            titles = " and ".join(dict.fromkeys(kind(c.kind).title for c in ctrls))
            files = F.writer.impulse(F.folder / f"impulse_all{sx}", t, curves, unit=F.unit,
                                     title=f"Energy after a unit impulse{src}, {titles}",
                                     dropped=F.dropped(ctrls))
            F.add(f"impulse_all{sx}", f"E(t) after a unit impulse{src}, {titles}", "", files)


def _all_alpha(F: _Figures):
    sp, tr = F.run.spectra, F.run.transducers
    db = sp.energy_db[tr.primary]
    for k, fam in F.families():
        if len(fam) < 2:
            continue
        curves = [Curve("open room", db["open"], OPEN_COLOR)]
        curves += [Curve(F.label(c), db[c.name], F.colors[c.name]) for c in fam if c.name in db]
        files = F.writer.spectrum(F.folder / f"spectra_{k.name}", sp.f_hz, curves,
                                  f"Energy spectra, {k.title} control, every {k.symbol}",
                                  F.spec_unit, F.truth_hz, dropped=F.dropped(fam),
                                  f_lines=F.f_lines)
        F.add(f"spectra_{k.name}", f"energy spectra of the open room and of every {k.symbol} "
              f"({k.title}) on one plot", k.paper_spectra, files)


def _controller(F: _Figures, c):
    run, sp, tr = F.run, F.run.spectra, F.run.transducers
    label = F.label(c)
    paper = kind(c.kind).paper_spectra
    for p in tr.primaries:
        src = f" (primary source {p})" if len(tr.primaries) > 1 else ""
        mets = c if p == tr.primary else (c.per_primary or {}).get(p)
        stem = f"spectrum_{c.name}{_suffix(run, p)}"
        curves = [Curve("open room", sp.energy_db[p]["open"], OPEN_COLOR)]
        if c.name in sp.energy_db[p]:
            curves.append(Curve(label, sp.energy_db[p][c.name], F.colors[c.name]))
        files = F.writer.spectrum(F.folder / stem, sp.f_hz, curves,
                                  f"Energy spectrum with and without {label}{src}", F.spec_unit,
                                  F.truth_hz, metrics_text(mets), F.dropped([c]), F.f_lines)
        F.add(stem, f"energy spectrum with and without {label}{src}", paper, files)
    if c.name in sp.pressure_db:
        stem = f"pressure_{c.name}"
        curves = [Curve("open room", sp.pressure_db["open"], OPEN_COLOR),
                  Curve(label, sp.pressure_db[c.name], F.colors[c.name])]
        boxes = {m: metrics_text(v) for m, v in (c.microphones or {}).items()}
        files = F.writer.pressure(F.folder / stem, sp.f_hz, curves, list(tr.sensors),
                                  f"Pressure spectra at the microphones, {label}", F.truth_hz,
                                  boxes, f_lines=F.f_lines)
        F.add(stem, f"pressure spectrum at each microphone with and without {label}", "", files)


def _setup(F: _Figures):
    """Geometry, mode shapes, frequencies, each H∞ controller against its weights."""
    F.entries += _entries(draw_setup(setup_data(F.run, F.options), F.options,
                                     to_folder(F.folder, F.formats)))


def _entries(drawn) -> list:
    """The :class:`FigureEntry` list of the set-up figures drawn (``(stem, caption, files)``)."""
    return [FigureEntry(f"{stem}.png", caption, "", tuple(files)) for stem, caption, files in drawn]


def _tasks(run, options: FigureOptions, setup: bool = True) -> list:
    """The figure jobs of a run in report order, each ``(weight, function of _Figures)``; the
    weight is the job's rough rendering cost (PNG files at 200 dpi); ``setup``: with the
    set-up figures (when ``options.setup``)."""
    tasks = [(1, _impulse), (1, _all_alpha)]
    tasks += [(3, lambda F, c=c: _controller(F, c)) for c in run.results.controllers]
    if options.setup and setup:
        tasks.append((9, _setup))     # four figures, the mode shapes many panels (measured)
    return tasks


def _split(tasks, head: float = 0.0) -> int:
    """The index that splits ``tasks`` into two runs of about equal weight (order kept); the
    first run also carries ``head`` (work done before its figures)."""
    total, acc = sum(w for w, _ in tasks) + head, head
    for i, (w, _) in enumerate(tasks):
        if acc + w / 2 >= total / 2:
            return max(i, 1)
        acc += w
    return len(tasks)


def _run_tasks(run, folder, options, tasks) -> list:
    F = _Figures(run, folder, options)
    for _, task in tasks:
        task(F)
    return F.entries


def make_figures(run, folder, options: FigureOptions | None = None, during=None,
                 during_weight: float = 1.5, setup=None) -> list:
    """Write the figures of ``run`` into ``folder``; returns their :class:`FigureEntry` list.

    The jobs are split in two halves of about equal cost, the second drawn by a forked child
    process started first (:func:`acoustics_casadi.core.parallel.fork_split`); the figures
    are the same either way; set-up figures started early (``setup``) are written last. ``during()`` runs here while the child draws, before this
    process's half (the run writes its other files then); an exception of it ends the child
    and is raised.

    Parameters
    ----------
    run : RunData
    folder : Path
    options : FigureOptions, optional
        The formats, which figures, the set-up to draw (default: the paper's figures, PNG; a
        run gives its model file's, ``run.settings.figures``).
    during : callable, optional
        Work of no argument done in this process while the child draws.
    during_weight : float
        Its cost in the units of the figure jobs (a PNG at 200 dpi is about 1), for the split.
    setup : Forked, optional
        The set-up figures started early (:mod:`~acoustics_casadi.presentation.setup_figures`):
        taken from it instead of drawn here (an exception here ends its child).

    Examples
    --------
    The paper's figures (``[report] figures = "paper"``) of a tiny run, among them its Fig. 14:

    >>> import pathlib, tempfile
    >>> import acoustics_casadi as ac
    >>> from acoustics_casadi.config import parse_model
    >>> run = ac.compute_run(parse_model('''model.name = "tiny"
    ... geometry = {kind = "rectangle", lx = 1.40, ly = 1.17, nx = 8, ny = 7}
    ... sources = [{name = "primary", role = "primary", point = [0, 0]},
    ...            {name = "control", role = "control", point = [1.40, 1.17]}]
    ... sensors = [{name = "mic", position = [1.34, 1.11]}]
    ... nominal.n_modes = 3
    ... truth = {kind = "analytic", n_modes = 5, modal_ratio = 0.01}
    ... simulation = {duration_s = 0.05, n_samples = 50}
    ... report.figures = "paper"'''))
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> entries = make_figures(run, folder, run.settings.figures)
    >>> files = [e.file for e in entries]
    >>> all((folder / f).is_file() for f in files), "spectrum_lqg.png" in files
    (True, True)
    """
    options = options if options is not None else FigureOptions()
    tasks = _tasks(run, options, setup=setup is None)
    k = _split(tasks, during_weight if during is not None else 0.0)

    def first_half():
        if during is not None:
            during()
        return _run_tasks(run, folder, options, tasks[:k])

    with setup if setup is not None else nullcontext():
        first, second = fork_split(first_half, lambda: _run_tasks(run, folder, options, tasks[k:]))
        early = _entries(take_setup_figures(setup, folder)) if setup is not None else []
        return first + second + early
