"""Robustness of a fixed design: the truth model perturbed, the loop judged sample by sample.

A *perturbation* is a plain dict (JSON-able, so samples can be hashed, cached and sent to other
processes) with any of the keys

``temperature_degC``
    Air temperature, degC; the truth's speed of sound is
    ``c_truth = c_design c(T, h) / c(T_design, h_design)`` with ``c(T, 0) = 331.3 sqrt(1 + T /
    273.15)`` m/s (:func:`speed_of_sound`), the design at 20 degC in dry air.
``relative_humidity_pct``
    Relative humidity, % (0 ... 100; the design's is 0): ``c(T, h)`` gains the humid-air factor
    of :func:`acoustics_casadi.core.air.speed_of_sound` (+0.36 % at 20 degC, 100 %).
``damping_factor``
    Every modal damping ratio times this factor.
``dimension_factor``
    Every side length (and every transducer position, which stay where they are relative to the
    walls) times this factor.
``wall_factor``
    Every wall impedance times this factor (FEM truths with impedance walls).
``offsets``
    ``{name: [dx, dy(, dz)]}``: sources (their box or point) and microphones moved, m; clipped so
    that they stay inside the room.
``obstacle``
    A box ``[[xmin, xmax], ...]`` (m) of furniture removed from the mesh (FEM truths,
    :class:`acoustics_casadi.analysis.robustness_fem.FEMTruth`).
``leak_time_s``
    The time constant of the leak of the room's 0 Hz mode, s (``inf``: sealed; a truth built
    with the mode, :mod:`acoustics_casadi.modal.compliance`).

A *truth factory* is a callable ``truth(perturbation) -> ModalModel``
(:class:`CuboidTruth` for the analytic rectangle and box). :class:`LoopEvaluator` makes the
factory's truth a :class:`~acoustics_casadi.plant.plant.Plant` (the bare room, or coupled with
the design's transducers), closes a fixed controller with it and returns the sample's metrics
(a dict). The sweeps
(:mod:`acoustics_casadi.analysis.sweeps`: ``sweep``, ``stability_margin``,
``monte_carlo_perturbations``, ``monte_carlo_statistics``, re-exported here) take any ``evaluate(list_of_perturbations) -> list_of_dicts``,
serial or distributed (:mod:`acoustics_casadi.analysis.sweep_engine`).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field

import numpy as np

from acoustics_casadi.analysis import spectra as sp
from acoustics_casadi.analysis.loops import close_loop, controller_matrices, open_loop
from acoustics_casadi.analysis.metrics import (PAPER_N_CONTROLLED, frequency_bands,
                                               increase_metrics, largest_increase)
from acoustics_casadi.analysis.small_gain import small_gain_check
from acoustics_casadi.analysis.sweeps import (AnalysisError, direction_offsets,  # noqa: F401
                                              monte_carlo_perturbations, monte_carlo_statistics,
                                              stability_margin, sweep)
from acoustics_casadi.core import air
from acoustics_casadi.modal.truth import box_modal_model, rectangle_modal_model
from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.plant.transducers import transducer_plant

__all__ = ["AnalysisError", "T_DESIGN_DEGC", "RH_DESIGN_PCT", "speed_of_sound", "truth_c",
           "CuboidTruth", "LoopEvaluator", "sweep", "stability_margin", "monte_carlo_perturbations",
           "monte_carlo_statistics", "direction_offsets", "small_gain_check", "fingerprint"]

T_DESIGN_DEGC = air.T_DESIGN_DEGC
RH_DESIGN_PCT = air.RH_DESIGN_PCT

PERTURBATION_KEYS = ("temperature_degC", "relative_humidity_pct", "damping_factor",
                     "dimension_factor", "wall_factor", "offsets", "obstacle", "leak_time_s")


def speed_of_sound(T_degC, rh_percent=0.0) -> np.ndarray:
    """Speed of sound in air, m/s (:func:`acoustics_casadi.core.air.speed_of_sound`: dry
    ``331.3 sqrt(1 + T / 273.15)``, ``T`` in degC, times the humid-air factor of ``rh_percent``,
    % of 0 ... 100)."""
    return air.speed_of_sound(T_degC, rh_percent, error=AnalysisError)


def truth_c(c_design, perturbation, T_design=T_DESIGN_DEGC) -> float:
    """``c_design c(T, h) / c(T_design, RH_DESIGN_PCT)`` (m/s) with the perturbation's
    ``temperature_degC`` (default ``T_design``, degC) and ``relative_humidity_pct`` (default
    ``RH_DESIGN_PCT``, %); ``c_design`` (m/s) is taken as that of the design's air."""
    T = perturbation.get("temperature_degC", T_design)
    h = perturbation.get("relative_humidity_pct", RH_DESIGN_PCT)
    return c_design * float(speed_of_sound(T, h) / speed_of_sound(T_design, RH_DESIGN_PCT))


def fingerprint(obj) -> str:
    """A stable SHA-256 hex digest of a JSON-able object (arrays as lists, sorted keys)."""
    def clean(o):
        if isinstance(o, dict):
            return {str(k): clean(v) for k, v in sorted(o.items())}
        if isinstance(o, (list, tuple)):
            return [clean(v) for v in o]
        if isinstance(o, np.ndarray):
            return clean(o.tolist())
        if isinstance(o, (np.floating, float)):
            return repr(float(o))
        if isinstance(o, (np.integer,)):
            return int(o)
        return o
    return hashlib.sha256(json.dumps(clean(obj), sort_keys=True).encode()).hexdigest()


def _check_perturbation(p):
    if not isinstance(p, dict):
        raise AnalysisError(f"a perturbation is a dict, got {type(p).__name__}")
    unknown = sorted(set(p) - set(PERTURBATION_KEYS))
    if unknown:
        raise AnalysisError(f"unknown perturbation key(s) {unknown}; use {list(PERTURBATION_KEYS)}")
    for key in ("damping_factor", "dimension_factor", "wall_factor"):
        if key in p and not (np.isfinite(p[key]) and p[key] > 0):
            raise AnalysisError(f"{key} must be finite and > 0, got {p[key]!r}")
    if "leak_time_s" in p and not float(p["leak_time_s"]) > 0:
        raise AnalysisError(f"leak_time_s must be > 0 s (inf: sealed), got {p['leak_time_s']!r}")


def leak_of(truth, p) -> float | None:
    """The leak time constant of a perturbed truth: ``p["leak_time_s"]`` or the factory's own
    (None: a truth without the 0 Hz mode, which cannot take a leak perturbation)."""
    if "leak_time_s" not in p:
        return truth.leak_time_s
    if truth.leak_time_s is None:
        raise AnalysisError("the truth has no 0 Hz mode: a leak perturbation needs a truth built "
                            "with one ([truth] compliance_mode = true)")
    return float(p["leak_time_s"])


def _shift_inside(lo, hi, d, L):
    """Shift ``[lo, hi]`` by ``d``, clipped so that it stays inside ``[0, L]`` (vectorised)."""
    d = np.clip(d, -lo, L - hi)
    return lo + d, hi + d


@dataclass(frozen=True)
class CuboidTruth:
    """Analytic truth (rigid rectangle or box, paper appendix) as a factory of perturbed truths.

    Parameters
    ----------
    lengths : tuple of float
        ``(lx, ly)`` or ``(lx, ly, lz)``, m, at the design conditions.
    c : float
        Speed of sound at ``T_design`` (m/s).
    rho : float
        Density, kg/m^3 (kept: its change with temperature scales the plant, not its modes).
    n_modes : int
        Modes of the truth.
    zeta : float
        Modal damping ratio at the design.
    sources : dict
        name -> ``{"box": [[xmin, xmax], ...]}`` or ``{"point": [x, ...]}``.
    sensors : dict
        name -> ``[x, ...]``.
    T_design : float
        Temperature of the design, degC.
    leak_time_s : float, optional
        The 0 Hz mode's leak time constant, s (None: no 0 Hz mode).
    """

    lengths: tuple
    c: float
    rho: float
    n_modes: int
    zeta: float
    sources: dict
    sensors: dict
    T_design: float = T_DESIGN_DEGC
    leak_time_s: float | None = None

    def describe(self) -> dict:
        return {"kind": "analytic", "lengths": list(self.lengths), "c": self.c, "rho": self.rho,
                "n_modes": self.n_modes, "zeta": self.zeta, "sources": self.sources,
                "sensors": self.sensors, "T_design": self.T_design,
                "leak_time_s": self.leak_time_s}

    def __call__(self, perturbation: dict | None = None):
        p = dict(perturbation or {})
        _check_perturbation(p)
        if "wall_factor" in p and p["wall_factor"] != 1.0:
            raise AnalysisError("the analytic truth has rigid walls: a wall impedance "
                                  "perturbation needs a FEM truth")
        if p.get("obstacle") is not None:
            raise AnalysisError("the analytic truth is an empty room: an obstacle needs a FEM "
                                  "truth (robustness_fem.FEMTruth)")
        c = truth_c(self.c, p, self.T_design)
        zeta = self.zeta * p.get("damping_factor", 1.0)
        k = p.get("dimension_factor", 1.0)
        L = np.asarray(self.lengths, dtype=float) * k
        offsets = p.get("offsets", {}) or {}
        for name in offsets:
            if name not in self.sources and name not in self.sensors:
                raise AnalysisError(f"offset for unknown transducer {name!r}; the truth has "
                                      f"{sorted(self.sources) + sorted(self.sensors)}")
        sources = {}
        for name, spec in self.sources.items():
            d = np.asarray(offsets.get(name, np.zeros(L.size)), dtype=float)
            if "box" in spec:
                box = np.asarray(spec["box"], dtype=float) * k
                lo, hi = _shift_inside(box[:, 0], box[:, 1], d, L)
                sources[name] = {"box": np.stack([lo, hi], axis=1)}
            else:
                pt = np.asarray(spec["point"], dtype=float) * k
                sources[name] = {"point": np.clip(pt + d, 0.0, L)}
        sensors = {}
        for name, pos in self.sensors.items():
            d = np.asarray(offsets.get(name, np.zeros(L.size)), dtype=float)
            sensors[name] = np.clip(np.asarray(pos, dtype=float) * k + d, 0.0, L)
        tau = leak_of(self, p)
        if L.size == 2:
            return rectangle_modal_model(L[0], L[1], c, self.rho, self.n_modes, zeta, sources,
                                         sensors, leak_time_s=tau)
        return box_modal_model(L[0], L[1], L[2], c, self.rho, self.n_modes, zeta, sources, sensors,
                               leak_time_s=tau)


@dataclass(frozen=True)
class LoopEvaluator:
    """Close a fixed controller with a perturbed truth and measure the loop.

    Parameters
    ----------
    controller : (A, B, C, D) tuple of ndarray
        ``u = K y`` (:func:`~acoustics_casadi.analysis.loops.controller_matrices` of the design).
    truth : callable
        ``truth(perturbation) -> ModalModel``.
    primary, control, sensor : str or list of str
        Signal names in the truth model.
    f_max_hz : float
        Top of the spectra, Hz.
    n_points : int
        Uniform points of the grid (plus the open and closed-loop pole frequencies).
    design_id : str, optional
        Identifies the design for the cache (e.g. a hash of the model file and alpha); without
        it the controller's frequency response does (see :meth:`fingerprint`).
    transducers : dict, optional
        ``{"source_volume": ..., "speaker": Loudspeaker, "microphone": Microphone, "depth": ...}``
        (keywords of :func:`~acoustics_casadi.plant.transducers.transducer_plant`): every
        truth is coupled with the loudspeaker and the microphone, and the controller maps volts
        to volts (designed on the generalized plant of the coupled nominal plant).
    n_controlled : int
        The design's nominal mode count ``n``: ``max_increase_db_residual`` and
        ``max_increase_hz_residual`` of a sample are taken from the perturbed truth's mode
        ``n + 1`` to ``f_max_hz``. The default, the paper's 7, only for callers without a
        nominal model.
    """

    controller: tuple
    truth: object
    primary: object = "primary"
    control: object = "control"
    sensor: object = "mic"
    f_max_hz: float = 1000.0
    n_points: int = 2000
    design_id: str | None = None
    transducers: dict | None = None
    n_controlled: int = PAPER_N_CONTROLLED
    meta: dict = field(default_factory=dict, compare=False)

    @classmethod
    def for_design(cls, K, truth, **kwargs) -> "LoopEvaluator":
        """The evaluator of a controller (``control.StateSpace`` or ``(A, B, C, D)``)."""
        return cls(controller=tuple(np.array(m) for m in controller_matrices(K)), truth=truth,
                   **kwargs)

    def fingerprint(self) -> str:
        """Identifies the design, the truth factory and the options (cache key part).

        The design enters through ``design_id`` when given, else through the controller's
        frequency response (64 points, 1 Hz - 10 kHz, 6 significant digits), which does not
        depend on its state basis. A design computed again differs in round-off (1e-10 here)
        and may, rarely, round differently: give ``design_id`` for a cache that must hit.
        """
        desc = self.truth.describe() if hasattr(self.truth, "describe") else repr(self.truth)
        if self.design_id is not None:
            resp = self.design_id
        else:
            Ac, Bc, Cc, Dc = self.controller
            f = np.geomspace(1.0, 1e4, 64)
            G = sp.transfer_response(Ac, Bc, Cc, Dc, f) if Ac.size else np.repeat(
                np.asarray(Dc, dtype=complex)[:, :, None], f.size, axis=2)
            resp = [float(f"{v:.6g}") for v in np.concatenate([G.real.ravel(), G.imag.ravel()])]
        return fingerprint({"controller": resp, "truth": desc,
                            "signals": [self.primary, self.control, self.sensor],
                            "transducers": repr(sorted((self.transducers or {}).items())),
                            "f_max_hz": self.f_max_hz, "n_points": self.n_points,
                            "n_controlled": int(self.n_controlled)})

    def plant(self, truth):
        """The truth model as the :class:`~acoustics_casadi.plant.plant.Plant` the controller is
        closed with: the bare room, or the room coupled with :attr:`transducers`."""
        if self.transducers is not None:
            return transducer_plant(truth, self.primary, self.control, self.sensor,
                                    **self.transducers)
        return modal_plant(truth, self.primary, self.control, self.sensor)

    def __call__(self, perturbation: dict) -> dict:
        plant = self.plant(self.truth(perturbation))
        ol, cl = open_loop(plant), close_loop(plant, self.controller)
        s = cl.summary()
        fr = plant.modal_frequencies_hz
        out = {"stable": bool(s.stable), "max_real_pole": s.max_real,
               "least_damped_hz": s.least_damped_hz, "least_damped_zeta": s.least_damped_zeta,
               "truth_mode1_hz": float(fr[0])}
        keys = ("reduction_db_at_mode1", "max_increase_db", "max_increase_hz", "below_mode1_db",
                "max_increase_db_residual", "max_increase_hz_residual")
        if not s.stable:
            return out | {k: None for k in keys}
        f = sp.frequency_grid(self.f_max_hz, self.n_points, [ol.poles(), cl.poles()])
        od, cd = sp.to_db(sp.energy_spectrum(ol, f)), sp.to_db(sp.energy_spectrum(cl, f))
        f1 = sp.open_loop_peak_hz(ol, fr[0], fr[1] if fr.size > 1 else None)
        red1 = float(sp.to_db(sp.energy_spectrum(ol, [f1]))[0]
                     - sp.to_db(sp.energy_spectrum(cl, [f1]))[0])
        inc = increase_metrics(f, od, cd, fr, self.f_max_hz, self.n_controlled)
        residual = frequency_bands(fr, self.n_controlled, f_max_hz=self.f_max_hz).residual(f)
        d_res, _ = largest_increase(f, od, cd, residual)
        return out | {"reduction_db_at_mode1": red1, "max_increase_db": inc.max_increase_db_any,
                      "max_increase_hz": inc.max_increase_hz_any,
                      "below_mode1_db": inc.max_increase_db_below_mode1,
                      "max_increase_db_residual": float(d_res) if np.isfinite(d_res) else None,
                      "max_increase_hz_residual": inc.max_increase_hz_residual}
