"""The export folder of a DSP controller, written completely or not at all.

:func:`export_design` designs and verifies (:func:`acoustics_casadi.implement.design.implement_controller`)
and :func:`write_export` writes (both return an :class:`ExportResult`, the implementation with
the folder and its files; ``bode.png`` and ``report.md`` come from
:mod:`acoustics_casadi.implement.export_report`)::

    export.json               fs, latency, order, route, C functions, sampled-loop metrics, files
    controller_discrete.npz   A, B, C, D, dt (u = K y, SI units, dt in s)
    sos.csv                   one row per section: b0, b1, b2, a0, a1, a2 (gain in the first)
    controller.c, .h          CasADi step function and the plain C SOS routines
    bode.png                  full, reduced and discrete controller
    report.md                 the table of metrics

The folder is built next to the destination and renamed at the end
(:func:`acoustics_casadi.core.atomic.atomic_folder`, the writer of the run folders too). An
existing destination is replaced only when it is an earlier export (an ``export.json`` of this
kind and nothing but the files it lists), checked before the work and again before the swap;
anything else (a run's results folder included) is refused and never deleted.

The metrics in ``export.json`` carry results.json's keys, the band-named ones
(``max_increase_db_residual``, ``max_increase_hz_residual``, ``max_reduction_db_controlled``)
and, for one release, their deprecated aliases (``max_increase_db_above_mode8``, ...,
:data:`acoustics_casadi.analysis.metrics.DEPRECATED_ALIASES`), in the file only.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from acoustics_casadi.analysis.metrics import with_deprecated_aliases
from acoustics_casadi.core.atomic import atomic_folder, is_staging
from acoustics_casadi.core.version import __version__
from acoustics_casadi.implement.codegen import c_signatures, generate_c
from acoustics_casadi.implement.design import Implementation, implement_controller
from acoustics_casadi.implement.errors import ImplementError
from acoustics_casadi.implement.export_report import bode_figure, report_text
from acoustics_casadi.implement.sampled import SampledMetrics

__all__ = ["ExportResult", "export_design", "write_export", "plant_units", "EXPORT_KIND",
           "BARE_UNITS", "VOLT_UNITS"]

EXPORT_KIND = "acoustics_casadi DSP controller export"

#: What the controller connects: a bare room (pressure in, source strength out).
BARE_UNITS = {"input": "microphone pressure, Pa", "output": "control source strength, 1/s",
              "gain": "(1/s)/Pa"}
#: A room with ``[transducers]`` in the plant: volts to volts.
VOLT_UNITS = {"input": "microphone voltage, V", "output": "loudspeaker voltage, V", "gain": "V/V"}


def plant_units(plant) -> dict:
    """``input``, ``output``, ``gain`` of a controller ``u = K y`` of ``plant``, from its sensor and
    control channels (:data:`BARE_UNITS` for a bare room, :data:`VOLT_UNITS` with transducers).

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> from acoustics_casadi.implement.export import plant_units
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}},
    ...                                 {"mic": [1.34, 1.11]})
    >>> plant_units(ac.modal_plant(room, "primary", "control", "mic")) == BARE_UNITS
    True
    """
    y = next(s for s in plant.outputs if s.has("sensor"))
    u = next(s for s in plant.inputs if s.has("control"))
    gain = f"({u.unit})/{y.unit}" if "/" in u.unit else f"{u.unit}/{y.unit}"
    return {"input": f"{y.quantity or 'sensor'}, {y.unit}",
            "output": f"{u.quantity or 'control'}, {u.unit}", "gain": gain}


def _clean(obj):
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        v = float(obj)
        return v if np.isfinite(v) else None
    if isinstance(obj, (np.integer,)):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.ndarray):
        return _clean(obj.tolist())
    return obj


def _earlier_export(out: Path):
    """The files of an earlier export in ``out``, or None when ``out`` is something else."""
    meta = out / "export.json"
    try:
        info = json.loads(meta.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(info, dict) or info.get("kind") != EXPORT_KIND:
        return None
    listed = set(info.get("files", [])) | {"export.json"}
    present = {p.name for p in out.iterdir() if not is_staging(p.name)}   # not the writer's own
    if not present <= listed or any((out / n).is_dir() for n in present):
        return None
    return present


def _check_destination(out: Path):
    if out.exists() and not out.is_dir():
        raise ImplementError(f"{str(out)!r} exists and is not a folder: choose another --out")
    if (out.is_dir() and any(not is_staging(p.name) for p in out.iterdir())
            and _earlier_export(out) is None):
        raise ImplementError(f"the folder {str(out)!r} exists, is not empty and is not an "
                             f"earlier export: choose another --out (nothing was changed)")


@dataclass(frozen=True)
class ExportResult:
    """A DSP controller exported: its implementation, the folder and the files written, and
    ``export.json``'s contents (:meth:`to_json`).

    Attributes
    ----------
    implementation : Implementation
        The discrete controller, its sections and the sampled loop with the truth model.
    folder : Path
        The export folder (absolute).
    files : tuple of str
        The files in it, ``export.json`` included, sorted.
    controller : str
        The run's name of the controller.
    units : dict
        ``input``, ``output``, ``gain`` of ``u = K y`` (:data:`BARE_UNITS`, :data:`VOLT_UNITS`).
    prefix : str
        The C files' stem and symbol prefix.
    continuous_reference : dict or None
        The continuous run's metrics of this controller (results.json's entry).
    extra : dict
        More entries of ``export.json`` (e.g. ``run_dir``, ``model_file``).
    timings_s : dict
        Seconds per step: the implementation's, ``writing`` and, from :func:`export_design`,
        ``export_total`` (not in ``export.json``, written before it is known).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> import acoustics_casadi as ac
    >>> src = {"primary": {"point": [0.0, 0.0]}, "control": {"point": [1.40, 1.17]}}
    >>> nominal, truth = (ac.modal_plant(ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, n, 0.01,
    ...                   src, {"mic": [1.34, 1.11]}), "primary", "control", "mic") for n in (3, 7))
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "dsp"
    >>> result = export_design(None, truth, out, 8000.0, 1, nominal=nominal, duration_s=0.1,
    ...                        controller=ac.rate_feedback_controller(1e-4, cutoff_hz=1000.0))
    >>> isinstance(result, ExportResult), result.folder == out, result.metrics.stable_with_truth
    (True, True, True)
    >>> "export.json" in result.files, result.to_json()["order"] == result.order
    (True, True)
    """

    implementation: Implementation
    folder: Path
    files: tuple
    controller: str = "controller"
    units: dict = field(default_factory=lambda: dict(BARE_UNITS))
    prefix: str = "controller"
    continuous_reference: dict | None = None
    extra: dict = field(default_factory=dict)
    timings_s: dict = field(default_factory=dict)

    @property
    def metrics(self) -> SampledMetrics:
        """The sampled loop of the exported controller with the truth model."""
        return self.implementation.metrics

    @property
    def order(self) -> int:
        """States of the exported (reduced) discrete controller."""
        return self.implementation.controller.order

    @property
    def full_order(self) -> int:
        """States of the full-order controller of the route."""
        impl = self.implementation
        return (impl.full_continuous.nstates if impl.full_continuous is not None
                else impl.full_discrete.order)

    @property
    def sos_sections(self) -> int:
        """Number of second-order sections."""
        return int(self.implementation.sos.shape[0])

    def to_json(self) -> dict:
        """``export.json``'s contents, JSON-ready (without the deprecated aliases the file adds)."""
        impl, units = self.implementation, self.units
        data = {
            "kind": EXPORT_KIND, "acoustics_casadi_version": __version__,
            "controller": self.controller, "route": impl.route, "method": impl.method,
            "pade_order": impl.pade_order, "prewarp_hz": impl.prewarp_hz,
            "fs_hz": impl.fs_hz, "dt_s": 1.0 / impl.fs_hz, "latency_samples": impl.latency,
            "latency_s": impl.latency / impl.fs_hz,
            "latency_convention": "the output computed from microphone sample k reaches the "
                                  "loudspeaker's zero-order hold at sample k + latency",
            "order": self.order, "full_order": self.full_order,
            "sos_sections": self.sos_sections,
            "gamma_design": impl.gamma, "sign_convention": "u = K y",
            "units": {"input": units["input"], "output": units["output"],
                      "frequency": "Hz", "time": "s", "levels": "dB"},
            "c_functions": c_signatures(self.prefix),
            "c_files": [f"{self.prefix}.c", f"{self.prefix}.h"],
            "metrics": impl.metrics.as_dict(), "metrics_full_order": impl.metrics_full.as_dict(),
            "metrics_note": "sampled loop with the truth model (exact ZOH, the latency, the "
                            "discrete controller); spectra of the sampled impulse response; "
                            "keys as results.json's controllers",
            "continuous_reference": self.continuous_reference,
            "sos_check": dict(impl.sos_check.__dict__),
            "orders_tried": [{"order": o, **m} for o, m in impl.orders_tried],
            "timings_s": dict(self.timings_s),
        } | dict(self.extra)
        if self.files:
            data["files"] = list(self.files)
        return _clean(data)


def _write_files(tmp: Path, impl: Implementation, units: dict, prefix: str):
    """The controller's files: the state space, the sections, the C code and the Bode plot."""
    K = impl.controller
    np.savez(tmp / "controller_discrete.npz", A=K.A, B=K.B, C=K.C, D=K.D, dt=np.array(K.dt),
             input_names=np.array(list(impl.inputs)),
             output_names=np.array(list(impl.outputs)),
             description=np.array(f"discrete controller u = K y: x[k+1] = A x[k] + B y[k], "
                                  f"u[k] = C x[k] + D y[k]; y {units['input']}, u "
                                  f"{units['output']}, dt sample period (s)"))
    with open(tmp / "sos.csv", "w") as fh:
        fh.write(f"# b0,b1,b2,a0,a1,a2 -- one row per second-order section, overall gain "
                 f"folded into the first section; fs = {impl.fs_hz:g} Hz; u = K y\n")
        for row in impl.sos:
            fh.write(",".join("%.17g" % v for v in row) + "\n")
    generate_c(K, impl.sos, tmp, prefix, impl.fs_hz, impl.latency)
    fmax = impl.fs_hz / 2
    f = np.unique(np.concatenate([np.geomspace(1.0, fmax * 0.999, 1500)]))
    bode_figure(tmp / "bode.png", impl, f, units["gain"])


def write_export(impl: Implementation, out_dir, controller_name="controller",
                 continuous_reference=None, prefix="controller", extra=None,
                 units=None) -> ExportResult:
    """Write the export folder of ``impl`` (see the module docstring).

    Parameters
    ----------
    impl : Implementation
    out_dir : path-like
        Destination; must not exist, be empty, or hold an earlier export.
    controller_name : str
        The run's controller name (for the record).
    continuous_reference : dict, optional
        The continuous run's metrics of this controller (results.json's entry).
    prefix : str
        C file stem and symbol prefix.
    extra : dict, optional
        More entries for export.json (e.g. the run folder).
    units : dict, optional
        ``input``, ``output``, ``gain`` of the controller (default :data:`BARE_UNITS`;
        :data:`VOLT_UNITS` for a design with the transducers in the plant;
        :func:`export_design` gives :func:`plant_units` of the truth plant).

    Returns
    -------
    ExportResult
        What was written (``to_json()``: the contents of export.json).
    """
    units = dict(BARE_UNITS if units is None else units)
    t0 = time.perf_counter()
    out = Path(out_dir).absolute()
    with atomic_folder(out, _check_destination) as tmp:
        _write_files(tmp, impl, units, prefix)
        result = ExportResult(impl, out, (), controller_name, units, prefix,
                              continuous_reference, dict(extra or {}), dict(impl.timings))
        (tmp / "report.md").write_text(report_text(result))
        files = tuple(sorted({p.name for p in tmp.iterdir()} | {"export.json"}))
        result = replace(result, files=files, timings_s=result.timings_s
                         | {"writing": time.perf_counter() - t0})
        (tmp / "export.json").write_text(
            json.dumps(with_deprecated_aliases(result.to_json()), indent=2) + "\n")
    return result


def export_design(gp, truth, out_dir, fs_hz, latency, *, controller_name="controller",
                  continuous_reference=None, extra=None, units=None,
                  **kwargs) -> ExportResult:
    """Design (or take), verify and export a DSP controller (plain objects; no model file needed).

    Parameters
    ----------
    gp : GeneralizedPlant or None
        The continuous generalized plant of an H-infinity design (Eq. 20), or None for a design
        without one: then give ``controller=`` (and ``nominal=``) in ``kwargs``.
    truth : Plant
        The truth plant.
    out_dir : path-like
        Export folder.
    fs_hz : float
        Sample rate, Hz.
    latency : int
        Loop delay, samples.
    controller_name : str
        The run's name of the controller.
    continuous_reference : dict, optional
        The continuous run's metrics (for the report).
    extra : dict, optional
        More entries for export.json.
    units : dict, optional
        See :func:`write_export` (default :func:`plant_units` of ``truth``).
    **kwargs
        Passed to :func:`acoustics_casadi.implement.design.implement_controller` (``controller``,
        ``nominal``, ``route``, ``order``, ``auto_order``, ``pade_order``, ``method``, ...).

    Returns
    -------
    ExportResult
        The implementation, the folder and its files (``to_json()``: export.json's contents;
        ``timings_s["export_total"]``: the whole export, s).

    Examples
    --------
    The export folder of a DSP controller: the C code, its sections, the report:

    >>> import pathlib, tempfile
    >>> import acoustics_casadi as ac
    >>> src = {"primary": {"point": [0.0, 0.0]}, "control": {"point": [1.40, 1.17]}}
    >>> nominal, truth = (ac.modal_plant(ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, n, 0.01,
    ...                   src, {"mic": [1.34, 1.11]}), "primary", "control", "mic") for n in (3, 7))
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "dsp"
    >>> result = export_design(None, truth, out, 8000.0, 1, nominal=nominal, duration_s=0.1,
    ...                        controller=ac.rate_feedback_controller(1e-4, cutoff_hz=1000.0))
    >>> sorted(p.name for p in out.glob("controller.*")), result.implementation.fs_hz
    (['controller.c', 'controller.h'], 8000.0)
    """
    t = time.perf_counter()
    _check_destination(Path(out_dir).absolute())        # refuse before the work, again at the end
    impl = implement_controller(gp, truth, fs_hz, latency, **kwargs)
    result = write_export(impl, out_dir, controller_name, continuous_reference, extra=extra,
                          units=plant_units(truth) if units is None else units)
    return replace(result, timings_s=result.timings_s
                   | {"export_total": time.perf_counter() - t})
