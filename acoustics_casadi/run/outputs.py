"""The ``figures`` and ``writing`` stages: the results folder of a run.

The folder (written completely or not at all, :func:`acoustics_casadi.persistence.files.atomic_output`):

``results.json``
    :class:`~acoustics_casadi.persistence.results.RunResult`.
``model.toml``, ``resolved.json``
    The model file as given and the fully resolved configuration (every default filled in), so
    the run can be repeated from its folder: ``acoustics-casadi run DIR/model.toml --out NEW``.
    A mesh file named by a relative path below the model file's folder is copied along (to the
    same relative path); one named by an absolute path or a path with ``..`` is not, and
    ``model.toml`` then finds it only from where the model file was (``resolved.json`` holds the
    path the run used).
``spectra.csv``, ``impulse.csv``
    The spectra (dB) and ``E(t)`` of every loop (columns in ``results.json["files"]["columns"]``).
``systems/*.npz``
    The nominal and truth plants, every controller and every generalized plant
    (:mod:`acoustics_casadi.persistence.files`).
``*.png`` (and ``*.pdf``, ``*.svg``), ``report.md``, ``report.html``
    The figures (:mod:`acoustics_casadi.presentation.figureset`, PNG at 200 dpi plus the other
    ``[report] formats``), the report and the same as one self-contained web page
    (:func:`acoustics_casadi.presentation.html.write_html_report`).
``implementation/``
    With an ``[implementation]`` table: the DSP export of one controller
    (:mod:`acoustics_casadi.run.implementation`).
``.acoustics-casadi-run``
    The marker of a results folder (the version and the list of the files the run wrote), the
    only kind ``--force`` replaces, and only when it holds nothing else.
"""

from __future__ import annotations

import shutil

from acoustics_casadi.core.progress import Progress
from acoustics_casadi.persistence.files import atomic_output, save_system, write_csv, write_json, write_text
from acoustics_casadi.persistence.results import OutputFiles, Timings
from acoustics_casadi.presentation import html, report  # modules: their writers stay patchable
from acoustics_casadi.presentation.figureset import FigureEntry, make_figures
from acoustics_casadi.run.implementation import export_implementation
from acoustics_casadi.run.settings import ModelFiles

__all__ = ["FigureEntry", "write_outputs", "make_figures", "write_systems", "write_tables",
           "write_model_files"]


def _suffix(run, p) -> str:
    """Column suffix of a primary source after the first (``@name``)."""
    return "" if p == run.transducers.primary else f"@{p}"


def _labels(sys, attr, n, prefix):
    names = getattr(sys, attr, None)
    if names is None or len(names) != n:
        return [f"{prefix}[{k}]" for k in range(n)]
    return [str(s) for s in names]


def _save_statespace(path, sys, description, state_names=()):
    save_system(path, sys.A, sys.B, sys.C, sys.D, _labels(sys, "input_labels", sys.ninputs, "u"),
                _labels(sys, "output_labels", sys.noutputs, "y"), description=description,
                state_names=state_names)


def _io(plant) -> str:
    """What a controller of ``plant`` takes and gives, with the channel names."""
    sens = [o for o in plant.outputs if o.has("sensor")]
    ctrl = [i for i in plant.inputs if i.has("control")]
    return (f"inputs {sens[0].quantity} ({sens[0].unit}) {[o.name for o in sens]}, outputs "
            f"{ctrl[0].quantity} ({ctrl[0].unit}) {[i.name for i in ctrl]}")


def write_systems(run, folder) -> list:
    """``systems/*.npz``: both plants, every controller and generalized plant; returns the names.

    Parameters
    ----------
    run : RunData
    folder : Path
        The results folder (``systems/`` is made in it).
    """
    sysdir = folder / "systems"
    sysdir.mkdir()
    for key, plant in zip(("nominal_plant", "truth_plant"), run.plants):
        _save_statespace(sysdir / f"{key}.npz", plant.to_statespace(),
                         f"{key}: {plant.description}")
    io = _io(run.plants[0])
    for d in run.designs:
        _save_statespace(sysdir / f"{d.name}.npz", d.controller,
                         f"controller {d.name} ({d.kind.name}): {io}, u = K y")
        gp = d.generalized_plant
        if gp is not None:
            _save_statespace(sysdir / f"generalized_plant_{d.name}.npz", gp.sys,
                             f"generalized plant (Eq. 20) of {d.name}, {d.label}: inputs [w, u], "
                             f"outputs [z, y]; states x_a (W_a), x_s (W_s), x_p (the plant)",
                             gp.partition.state_names() if gp.partition is not None else ())
    return sorted(q.name for q in sysdir.iterdir())


def write_tables(run, folder):
    """``spectra.csv`` and ``impulse.csv`` (full float precision).

    Parameters
    ----------
    run : RunData
    folder : Path
    """
    tr, sp = run.transducers, run.spectra
    head, cols = ["frequency_hz"], [sp.f_hz]
    for p in tr.primaries:
        head += [f"{n}{_suffix(run, p)}_db" for n in sp.energy_db[p]]
        cols += list(sp.energy_db[p].values())
    for n, P in sp.pressure_db.items():
        head += [f"{n}_p_{mic}_db" for mic in tr.sensors]
        cols += list(P)
    write_csv(folder / "spectra.csv", head, cols)
    head, cols = ["time_s"], [run.simulation.responses[tr.primary]["open"].t]
    for p in tr.primaries:
        head += [f"E_{n}{_suffix(run, p)}" for n in run.simulation.responses[p]]
        cols += [r.energy for r in run.simulation.responses[p].values()]
    write_csv(folder / "impulse.csv", head, cols)


def write_model_files(files: ModelFiles, folder):
    """``model.toml`` (the model file as given), ``resolved.json`` (every default filled in) and
    the mesh files it names by a relative path below its folder (so ``model.toml`` finds them).

    Parameters
    ----------
    files : ModelFiles
        From :meth:`ModelFiles.of <acoustics_casadi.run.settings.ModelFiles.of>` (a run:
        ``run.settings.files``).
    folder : Path
    """
    write_text(folder / "model.toml", files.source_text)
    for src, rel in files.meshes:
        if src.is_file():
            (folder / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, folder / rel)
    write_json(folder / "resolved.json", files.resolved)


def write_outputs(run, out_dir, force: bool = False, progress: Progress | None = None,
                  figures: bool = True, setup=None):
    """Write the results folder of ``run`` (see the module docstring); returns its RunResult.

    Parameters
    ----------
    run : RunData
        From :func:`acoustics_casadi.run.pipeline.compute_run`.
    out_dir : str or Path
        The folder; see :func:`acoustics_casadi.persistence.files.check_output` for when an existing one
        is used or replaced.
    force : bool
        Replace an existing results folder.
    progress : Progress, optional
    figures : bool
        Make the figures.
    setup : Forked, optional
        The set-up figures started early (:mod:`acoustics_casadi.run.early_figures`), written
        here with the others.
    """
    progress = progress or Progress(quiet=True)
    res, settings = run.results, run.settings
    with atomic_output(out_dir, force, protect=[settings.model_file]) as tmp:
        written = {}

        def data_files():       # while a second process draws figures (see make_figures)
            if settings.implementation is not None:
                with progress.stage("implementation", "DSP export: discrete controller, SOS, C code"):
                    res.implementation = export_implementation(run, settings.implementation, tmp,
                                                               progress)
            with progress.stage("writing", "CSV, systems, model files"):
                written["systems"] = write_systems(run, tmp)
                write_tables(run, tmp)
                write_model_files(settings.files, tmp)

        figs = []
        if figures:
            opts = settings.figures
            with progress.stage("figures", f"figures ({', '.join(opts.formats)}), "
                                           f"the data files meanwhile"):
                figs = make_figures(run, tmp, opts, during=data_files,
                                    during_weight=1.5 + 6.0 * (settings.implementation is not None),
                                    setup=setup)
        else:
            data_files()
        systems = written["systems"]
        with progress.stage("writing", "results.json, report"):
            res.files = OutputFiles(figures=[n for f in figs for n in (f.files or (f.file,))],
                                    systems=systems)
            res.timings_s = Timings.of(progress.timings, res.timings_s.synthesis_per_controller,
                                       wall=progress.total)
            data = res.to_json()
            report.write_report(tmp / "report.md", data,
                                [{"file": f.file, "caption": f.caption, "paper": f.paper} for f in figs])
            write_json(tmp / "results.json", data)
            html.write_html_report(tmp)
    return res
