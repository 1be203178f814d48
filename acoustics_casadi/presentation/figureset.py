"""The ``figures`` stage: every figure of a run, with its caption (for ``report.md``).

The paper's figures (:mod:`acoustics_casadi.presentation.figures`, one reused Agg figure):

* ``impulse_hinf``: ``E(t)``, the open room and every α (Fig. 10); ``impulse_all`` with LQG;
* ``spectra_hinf``: the energy spectra of every α on one plot;
* ``spectrum_<controller>``: the energy spectrum with and without each controller (Figs. 11-14);
* ``pressure_<controller>``: the pressure spectrum at each microphone.

With ``[report] figures = "all"`` (the default) also the set-up and design figures
(:mod:`acoustics_casadi.presentation.figures_extra`): ``geometry``, ``mode_shapes`` (every nominal
mode), ``frequencies`` (nominal against truth) and ``controllers`` (every H∞ controller's Bode
magnitude against ``1/|W_a|`` and the sensitivity of its loop with the truth model, one colour
per controller as in the other figures).

A controller unstable with the truth model has no closed-loop curve: every figure it would
be in carries a note saying so, and its ``spectrum_<controller>`` shows the open room with that
note. Files: PNG at 200 dpi plus the other ``[report] formats``; the report embeds the PNG.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from acoustics_casadi.core.parallel import fork_split
from acoustics_casadi.presentation.figures import Curve, FigureWriter, metrics_text
from acoustics_casadi.presentation.style import (OPEN_COLOR, controller_colors, controller_label,
                                        spectrum_unit)

__all__ = ["FigureEntry", "make_figures"]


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

    def __init__(self, run, folder):
        self.run, self.folder = run, folder
        self.formats = tuple(run.cfg.report.formats)
        self.writer = FigureWriter(self.formats)
        res = run.results
        self.colors = controller_colors(res.controllers)
        self.unit = res.units.energy_symbol
        self.spec_unit = spectrum_unit(2 if self.unit == "J/m" else 3)
        self.truth_hz = np.asarray(res.truth_frequencies_hz)
        fr = self.truth_hz
        self.f_lines = [x for x in (fr[6] if fr.size > 6 else None, fr[7] if fr.size > 7 else None)
                        if x is not None]
        self.entries = []

    def add(self, stem, caption, paper, files):
        names = tuple(p.name for p in files)
        self.entries.append(FigureEntry(f"{stem}.png", caption, paper, names))

    def label(self, c) -> str:
        return controller_label(c.kind, c.alpha)

    def dropped(self, controllers) -> list:
        return [f"{self.label(c)}: UNSTABLE with the truth model (max Re p = "
                f"{c.max_real_pole:.3g} 1/s), not shown" for c in controllers
                if not c.stable_with_truth]


def _suffix(run, p) -> str:
    return "" if p == run.transducers.primary else f"@{p}"


def _impulse(F: _Figures):
    run, tr = F.run, F.run.transducers
    ctrls = run.results.controllers
    hinf = [c for c in ctrls if c.kind == "hinf"]
    for p in tr.primaries:
        resp, sx = run.simulation.responses[p], _suffix(run, p)
        src = f" of {p}" if len(tr.primaries) > 1 else ""
        t = resp["open"].t
        curves = [Curve("open room", resp["open"].energy, OPEN_COLOR)]
        curves += [Curve(F.label(c), resp[c.name].energy, F.colors[c.name]) for c in hinf
                   if c.name in resp]
        if hinf:
            files = F.writer.impulse(F.folder / f"impulse_hinf{sx}", t, curves, unit=F.unit,
                                     title=f"Energy after a unit impulse{src}, H∞ control, every α",
                                     dropped=F.dropped(hinf))
            F.add(f"impulse_hinf{sx}", f"E(t) after a unit impulse{src}, open room and every α",
                  "Fig. 10", files)
        others = [c for c in ctrls if c.kind != "hinf"]
        if others:
            curves += [Curve(F.label(c), resp[c.name].energy, F.colors[c.name]) for c in others
                       if c.name in resp]
            files = F.writer.impulse(F.folder / f"impulse_all{sx}", t, curves, unit=F.unit,
                                     title=f"Energy after a unit impulse{src}, H∞ and LQG",
                                     dropped=F.dropped(ctrls))
            F.add(f"impulse_all{sx}", f"E(t) after a unit impulse{src}, H∞ and LQG", "", files)


def _all_alpha(F: _Figures):
    run, sp, tr = F.run, F.run.spectra, F.run.transducers
    hinf = [c for c in run.results.controllers if c.kind == "hinf"]
    if len(hinf) < 2:
        return
    db = sp.energy_db[tr.primary]
    curves = [Curve("open room", db["open"], OPEN_COLOR)]
    curves += [Curve(F.label(c), db[c.name], F.colors[c.name]) for c in hinf if c.name in db]
    files = F.writer.spectrum(F.folder / "spectra_hinf", sp.f_hz, curves,
                              "Energy spectra, H∞ control, every α", F.spec_unit, F.truth_hz,
                              dropped=F.dropped(hinf), f_lines=F.f_lines)
    F.add("spectra_hinf", "energy spectra of the open room and of every α on one plot",
          "Figs. 11-13", files)


def _controller(F: _Figures, c):
    run, sp, tr = F.run, F.run.spectra, F.run.transducers
    label = F.label(c)
    paper = "Figs. 11-13" if c.kind == "hinf" else "Fig. 14"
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
    from acoustics_casadi.presentation import figures_extra as fx
    from acoustics_casadi.presentation.style import pyplot, save_figure

    run, cfg, res = F.run, F.run.cfg, F.run.results
    fig = None
    if run.fem is not None:
        sources = {s.name: {"role": s.role} | s.spec() for s in cfg.sources}
        sensors = {s.name: s.position for s in cfg.sensors}
        fig = fx.geometry_figure(run.fem.mesh, sources, sensors, walls=dict(cfg.damping.walls or {}))
        F.add("geometry", "the room with its primary sources, loudspeakers and microphones", "",
              save_figure(fig, F.folder / "geometry", F.formats, close=False, tight=False))
        if run.modes is not None:
            fig = fx.mode_shapes_figure(run.fem.mesh, run.modes.shapes, run.modes.frequencies_hz,
                                        fig=fig)
            F.add("mode_shapes", "every nominal mode shape", "",
                  save_figure(fig, F.folder / "mode_shapes", F.formats, close=False, tight=False))
    fig = fx.frequencies_figure(res.nominal_frequencies_hz, res.truth_frequencies_hz, fig=fig)
    F.add("frequencies", "natural frequencies: nominal against truth model", "",
          save_figure(fig, F.folder / "frequencies", F.formats, close=False, tight=False))
    hinf = [d for d in run.designs if d.kind == "hinf"]
    if run.weights is not None and hinf:
        W_a, tr = run.weights[0], run.transducers
        f = np.geomspace(cfg.spectra.f_max_hz / 100, cfg.spectra.f_max_hz, 600)
        items, G = [], None
        coupled = run.rooms is not None and run.rooms[1].coupled
        if coupled:                                            # volts to volts
            G = run.rooms[1].control_response(f, list(tr.controls), list(tr.sensors))
        for d in hinf:
            r = fx.loop_responses(run.truth, d.controller, W_a, f, list(tr.controls),
                                  list(tr.sensors), plant=G)
            G = r["G_complex"]
            items.append((r, d.alpha, F.colors[d.name]))
        fig = fx.controllers_figure(items, res.truth_frequencies_hz, res.nominal_frequencies_hz,
                                    fig=fig, k_unit="1 V/V" if coupled else "1 1/(Pa·s)")
        F.add("controllers", "|K| of every H∞ controller against 1/|W_a|, and the sensitivity "
              "of each loop with the truth model", "",
              save_figure(fig, F.folder / "controllers", F.formats, close=False, tight=False))
    if fig is not None:
        pyplot().close(fig)


def _tasks(run) -> list:
    """The figure jobs of a run in report order, each ``(weight, function of _Figures)``; the
    weight is the job's rough rendering cost (PNG files at 200 dpi)."""
    tasks = [(1, _impulse), (1, _all_alpha)]
    tasks += [(3, lambda F, c=c: _controller(F, c)) for c in run.results.controllers]
    if run.cfg.report.figures == "all":
        tasks.append((6, _setup))
    return tasks


def _split(tasks) -> int:
    """The index that splits ``tasks`` into two runs of about equal weight (order kept)."""
    total, acc = sum(w for w, _ in tasks), 0
    for i, (w, _) in enumerate(tasks):
        if acc + w / 2 >= total / 2:
            return max(i, 1)
        acc += w
    return len(tasks)


def _run_tasks(run, folder, tasks) -> list:
    F = _Figures(run, folder)
    for _, task in tasks:
        task(F)
    return F.entries


def make_figures(run, folder) -> list:
    """Write the figures of ``run`` into ``folder``; returns their :class:`FigureEntry` list.

    The jobs are split in two halves of about equal cost, the second drawn by a forked child
    process at the same time (:func:`acoustics_casadi.core.parallel.fork_split`); the figures
    are the same either way.

    Parameters
    ----------
    run : RunData
    folder : Path
    """
    tasks = _tasks(run)
    k = _split(tasks)
    first, second = fork_split(lambda: _run_tasks(run, folder, tasks[:k]),
                               lambda: _run_tasks(run, folder, tasks[k:]))
    return first + second
