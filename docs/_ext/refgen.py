"""Sphinx extension: the model-file and results-file references, generated from the code.

At ``builder-inited`` it writes two MyST pages that the toctree of ``index.md`` lists:

``reference/model-file.md``
    ``acoustics_casadi.config.reference_markdown()`` (every key of every table: its type, unit,
    default and allowed range, from the schema).
``reference/results-file.md``
    The typed results of a run (``acoustics_casadi.persistence.results``: ``RunResult``,
    ``ControllerResult`` and the dataclasses they hold), one table of fields per dataclass
    (:func:`dataclass_reference_markdown`). Until that module exists, a page that says so and
    points to the outputs section of the README.

It also draws the tutorial's figures (:func:`tutorial_figures`) into ``_generated/tutorial/``
once. These functions are plain Python (no Sphinx) so tests can call them.
"""

from __future__ import annotations

import dataclasses
import importlib
import re
import typing
from pathlib import Path

__all__ = ["model_file_markdown", "results_file_markdown", "dataclass_reference_markdown",
           "tutorial_figures", "setup"]

_HEADER = ("<!-- generated at build time by docs/_ext/refgen.py: do not edit, edit the code -->\n\n")


# ----------------------------------------------------------------------------- dataclasses
def _docstring_fields(cls) -> dict:
    """``name -> text`` from the ``Attributes``/``Parameters`` sections of a numpydoc docstring."""
    doc = (cls.__doc__ or "").expandtabs()
    lines = doc.splitlines()
    out, cur, in_sec = {}, None, False
    indent = None
    for i, line in enumerate(lines):
        s = line.strip()
        nxt = lines[i + 1].strip() if i + 1 < len(lines) else ""
        if s in ("Attributes", "Parameters") and set(nxt) == {"-"}:
            in_sec, cur, indent = True, None, None
            continue
        if in_sec and s and set(s) == {"-"}:
            continue
        if in_sec and s and nxt and set(nxt) == {"-"}:          # next section starts
            in_sec = False
            continue
        if not in_sec:
            continue
        lead = len(line) - len(line.lstrip())
        if s and (indent is None or lead <= indent):
            indent = lead
            names = s.split(":")[0]
            cur = [n.strip() for n in names.split(",")]
            for n in cur:
                out.setdefault(n, "")
            typ = s.split(":", 1)[1].strip() if ":" in s else ""
            for n in cur:
                out[n] = f"({typ})" if typ else ""
        elif s and cur:
            for n in cur:
                out[n] = (out[n] + " " + s).strip()
    return out


def _type_name(tp) -> str:
    if isinstance(tp, str):
        return tp
    if getattr(tp, "__module__", "") == "builtins":
        return tp.__name__
    return re.sub(r"\b(typing|acoustics_casadi(\.\w+)*|numpy)\.", "", str(tp)).replace("NoneType", "None")


def _default(f) -> str:
    if f.default is not dataclasses.MISSING:
        return f"`{f.default!r}`"
    if f.default_factory is not dataclasses.MISSING:          # type: ignore[misc]
        try:
            return f"`{f.default_factory()!r}`"                  # type: ignore[misc]
        except Exception:  # noqa: BLE001 - shown as "factory" only
            return "(factory)"
    return "required"


def _nested(tp, seen) -> list:
    """Dataclasses named in a type annotation (``list[ControllerResult]``, ``X | None``)."""
    out = []
    for arg in (typing.get_args(tp) or ()):
        out += _nested(arg, seen)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type) and tp not in seen:
        out.append(tp)
    return out


def dataclass_reference_markdown(classes, title: str = "", intro: str = "") -> str:
    """A MyST page with one table per dataclass: field, type, default, description.

    Parameters
    ----------
    classes : sequence of type
        Dataclasses; dataclasses named in their field types are documented too (after them).
    title : str
        The page's heading.
    intro : str
        A paragraph under the heading.

    Returns
    -------
    str
        Markdown. A field's description comes from its ``metadata["doc"]``, else from the
        ``Attributes`` (or ``Parameters``) section of the class docstring.
    """
    todo, seen = list(classes), []
    parts = [_HEADER, f"# {title or 'Reference'}\n"]
    if intro:
        parts.append(intro.strip() + "\n")
    while todo:
        cls = todo.pop(0)
        if cls in seen:
            continue
        seen.append(cls)
        try:
            hints = typing.get_type_hints(cls)
        except Exception:  # noqa: BLE001 - unresolvable forward references: the annotation text
            hints = {}
        docs = _docstring_fields(cls)
        summary = (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " ")
        parts.append(f"## `{cls.__name__}`\n")
        if summary:
            parts.append(summary + "\n")
        parts.append("| field | type | default | description |\n|---|---|---|---|")
        for f in dataclasses.fields(cls):
            tp = hints.get(f.name, f.type)
            doc = f.metadata.get("doc") if f.metadata else None
            doc = doc or docs.get(f.name, "")
            cell = doc.replace("|", "\\|").replace("\n", " ")
            parts.append(f"| `{f.name}` | `{_type_name(tp)}` | {_default(f)} | {cell} |")
            todo += [c for c in _nested(tp, seen) if c not in todo]
        parts.append("")
    return "\n".join(parts) + "\n"


# ----------------------------------------------------------------------------- model file
def model_file_markdown() -> str:
    """The model-file reference: ``acoustics_casadi.config.reference_markdown()``."""
    from acoustics_casadi.config import reference_markdown

    intro = ("# Model-file reference\n\nA model file is TOML. Every key is checked when the file is "
             "loaded: an unknown key, a missing required key, a wrong type or a value out of range "
             "is an error naming the file, the line and the key. Units are SI; frequencies in Hz.\n\n")
    return _HEADER + intro + reference_markdown()


# ----------------------------------------------------------------------------- results file
_RESULTS_INTRO = """\
`results.json` in a results folder holds the typed results of the run below, as JSON (numbers
in SI units, frequencies in Hz, levels in dB with the reference stated in its `units` entry).
The other files of the folder: `report.md` and `report.html` (the same tables and figures for
people), `spectra.csv` and `impulse.csv` (the curves, with header rows), the figures (PNG at
200 dpi, and PDF/SVG when `[report] formats` asks), `model.toml` and `resolved.json` (the model
file as given and with every default filled in) and `systems/<name>.npz` (every state space the
run used: `A, B, C, D, input_names, output_names, description`; controllers follow `u = K y`).
"""


def results_file_markdown() -> str:
    """The results-file reference from ``acoustics_casadi.persistence.results`` (``RunResult`` and what it
    holds), or a placeholder page until that module exists."""
    try:
        mod = importlib.import_module("acoustics_casadi.persistence.results")
    except ImportError:
        mod = None
    roots = [getattr(mod, n) for n in ("RunResult", "ControllerResult") if mod is not None and hasattr(mod, n)]
    roots = [c for c in roots if dataclasses.is_dataclass(c)]
    if roots:
        return dataclass_reference_markdown(roots, "Results-file reference", _RESULTS_INTRO)
    return (_HEADER + "# Results-file reference\n\n" + _RESULTS_INTRO + "\n"
            "The typed results (`acoustics_casadi.persistence.results`) are not part of this build; the keys of "
            "`results.json` are described in the README, section *Outputs of `run`*.\n")


# ----------------------------------------------------------------------------- tutorial figures
def tutorial_figures(out_dir, model=None, alpha: float = 0.5) -> list:
    """The figures ``docs/tutorial.md`` shows, made from ``examples/room/room.toml``.

    Parameters
    ----------
    out_dir : str or Path
        Folder for ``geometry.png``, ``mode_shapes.png`` and ``controller_hinf_alpha<α>.png``.
    model : str or Path, optional
        The model file (default: the tutorial room).
    alpha : float
        The H∞ design shown in the controller figure.

    Returns
    -------
    list of Path
        The files written.
    """
    import numpy as np

    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.run.build import build_fem, build_truth, build_weights
    from acoustics_casadi.modal.modes import modal_model, room_modes
    from acoustics_casadi.presentation import figures_extra as fx
    from acoustics_casadi.presentation.style import save_figure
    from acoustics_casadi.synthesis import hinf
    from acoustics_casadi.synthesis.generalized import generalized_plant

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    model = Path(model) if model else Path(__file__).resolve().parents[2] / "examples" / "room" / "room.toml"
    cfg = load_model(model)
    fem = build_fem(cfg)
    modes = room_modes(fem, max(6, cfg.nominal.n_modes))
    sources = {s.name: {"role": s.role} | s.spec() for s in cfg.sources}
    sensors = {s.name: s.position for s in cfg.sensors}
    files = []
    fig = fx.geometry_figure(fem.mesh, sources, sensors, walls=dict(cfg.damping.walls or {}))
    files += save_figure(fig, out / "geometry", close=False)
    fig = fx.mode_shapes_figure(fem.mesh, modes.shapes, modes.frequencies_hz, fig=fig)
    files += save_figure(fig, out / "mode_shapes", close=False)
    nominal = modal_model(fem, cfg.nominal.n_modes, cfg.damping.modal_ratio, modes=modes)
    truth = build_truth(cfg)
    W_a, W_s = build_weights(cfg)
    ctrl, mics = cfg.control_sources[0], cfg.sensor_names[0]
    d = hinf.hinf_synthesis(generalized_plant(nominal, ctrl, mics, W_a, W_s, alpha),
                            rtol=cfg.hinf.gamma_rtol, suboptimal=cfg.hinf.suboptimal)
    r = fx.loop_responses(truth, d.controller, W_a, np.geomspace(10.0, cfg.spectra.f_max_hz, 2000), ctrl, mics)
    fig = fx.controller_figure(r, alpha, truth.frequencies_hz, nominal.frequencies_hz, fig=fig)
    files += save_figure(fig, out / f"controller_hinf_alpha{alpha:g}", close=True)
    return files


# ----------------------------------------------------------------------------- Sphinx
def _write(path: Path, text: str):
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.is_file() or path.read_text(encoding="utf-8") != text:   # no rebuild when unchanged
        path.write_text(text, encoding="utf-8")


def _generate(app):
    src = Path(app.srcdir)
    _write(src / "reference" / "model-file.md", model_file_markdown())
    _write(src / "reference" / "results-file.md", results_file_markdown())
    figs = src / "_generated" / "tutorial"
    if not (figs / "controller_hinf_alpha0.5.png").is_file():   # a few seconds, once per checkout
        import matplotlib

        matplotlib.use("Agg")
        tutorial_figures(figs)


def setup(app):
    app.connect("builder-inited", _generate)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
