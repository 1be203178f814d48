"""Warnings for a model file that loads but looks suspicious (each a likely typo or a run whose
results would be empty).

:func:`model_warnings` gives ``(category, message)`` pairs, computed from the configuration
alone (no FEM):

``weight_cutoff``
    A prototype weight's cut-off below a tenth of the room's first mode (kHz typed as Hz?) or
    above ten times ``[spectra] f_max_hz``.
``room_size``
    A room dimension over 100 m or under 1 cm (m typed for mm, or the other way round).
``physics_defaults``
    ``[medium]`` (or one of its keys) left out: the defaults used are named; a room without any
    damping (it never decays).
``humidity_range``
    A humidity correction (Cramer's formula, :mod:`acoustics_casadi.core.air`) applied at a
    temperature outside its 0 ... 30 degC range.
``short_response``
    ``[simulation] duration_s`` shorter than the open room's estimated 60 dB decay time
    ``T60 ~ 3 ln(10) / (zeta omega_1)`` (the decay times would be missing), or too few samples
    within that time to resolve the decay.

The first mode is estimated from the geometry: exact for a rectangle or a box (rigid walls),
``c / (2 L_max)`` with the largest extent otherwise, unknown for a mesh file.
"""

from __future__ import annotations

import math

from acoustics_casadi.config.checks import bounds, rigid_mode_hz
from acoustics_casadi.core.air import RH_DESIGN_PCT, T_DESIGN_DEGC

__all__ = ["model_warnings", "first_mode_hz", "room_extent", "decay_time_estimate_s",
           "CATEGORIES"]

CATEGORIES = ("weight_cutoff", "room_size", "physics_defaults", "humidity_range",
              "short_response")

#: Cramer's formula range, degC.
CRAMER_T_DEGC = (0.0, 30.0)
#: Samples the estimated decay time must span to be resolved.
MIN_DECAY_SAMPLES = 100


def _extents(cfg) -> list[float] | None:
    box = bounds(cfg.geometry)
    return None if box is None else [hi - lo for lo, hi in box]


def room_extent(cfg) -> tuple[int, float] | None:
    """``(d, size)``: the room's dimension and its area (2-D, m^2) or volume (3-D, m^3); None
    for a mesh file."""
    geo = cfg.geometry
    if geo.kind == "rectangle":
        return 2, geo.lx * geo.ly
    if geo.kind == "box":
        return 3, geo.lx * geo.ly * geo.lz
    if geo.kind in ("polygon", "extruded_polygon"):
        v = list(geo.vertices)
        area = abs(0.5 * sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(v, v[1:] + v[:1])))
        return (2, area) if geo.kind == "polygon" else (3, area * geo.height)
    return None


def first_mode_hz(cfg) -> float | None:
    """The room's first non-rigid natural frequency, Hz: exact for a rigid rectangle or box,
    ``c / (2 L_max)`` for an outline (the largest extent of its bounding box), None for a mesh
    file."""
    f = rigid_mode_hz(cfg.geometry, cfg.medium.c, 1)
    if f is not None:
        return f
    ext = _extents(cfg)
    return None if not ext else cfg.medium.c / (2.0 * max(ext))


def decay_time_estimate_s(cfg) -> float | None:
    """The open room's 60 dB energy decay time from the modal damping ratio and the leak, s.

    ``E ~ exp(-2 zeta omega_1 t)`` falls 60 dB in ``T60 = 3 ln(10) / (zeta omega_1)`` with the
    first mode's ``omega_1 = 2 pi f_1``; the 0 Hz mode's energy ``~ exp(-2 t / tau)`` in
    ``3 ln(10) tau`` (an upper bound: it starts below the peak). The longer of the two (the leak
    only in a room without absorbing walls, whose own leak is not known here, and not for a sealed
    room, which never decays); None without a modal damping ratio or a first mode.
    """
    zeta = cfg.truth.modal_ratio if cfg.truth.modal_ratio is not None else cfg.damping.modal_ratio
    f1 = first_mode_hz(cfg)
    if not zeta or f1 is None:
        return None
    t60 = 3.0 * math.log(10.0) / (zeta * 2.0 * math.pi * f1)
    tau = cfg.damping.leak_time_s
    if cfg.truth.compliance_mode and not cfg.damping.walls and math.isfinite(tau):
        t60 = max(t60, 3.0 * math.log(10.0) * tau)
    return t60


def _weights(cfg, f1) -> list[tuple[str, str]]:
    out = []
    f_max = cfg.spectra.f_max_hz
    for key, w in (("actuator", cfg.weights.actuator), ("performance", cfg.weights.performance)):
        if w is None or getattr(w, "cutoff_hz", None) is None:
            continue
        fc = w.cutoff_hz
        if f1 is not None and fc < 0.1 * f1:
            out.append(("weight_cutoff",
                        f"[weights.{key}] cutoff_hz = {fc:g} Hz is below a tenth of the room's "
                        f"first mode (about {f1:.1f} Hz): kHz typed as Hz? ({fc:g} kHz is "
                        f"{1000 * fc:g} Hz); the weight then acts on every mode"))
        if fc > 10.0 * f_max:
            out.append(("weight_cutoff",
                        f"[weights.{key}] cutoff_hz = {fc:g} Hz is above ten times [spectra] "
                        f"f_max_hz = {f_max:g} Hz: Hz typed as mHz, or kHz as Hz? The weight "
                        f"then acts on no frequency the run shows"))
    return out


def _room_size(cfg) -> list[tuple[str, str]]:
    ext = _extents(cfg)
    if not ext:
        return []
    names = {"rectangle": ("lx", "ly"), "box": ("lx", "ly", "lz"),
             "extruded_polygon": ("x extent", "y extent", "height")}.get(
        cfg.geometry.kind, ("x extent", "y extent"))
    out = []
    for name, L in zip(names, ext):
        if L > 100.0:
            out.append(("room_size", f"[geometry] {name} = {L:g} m is over 100 m: a room of that "
                                     f"size, or millimetres typed as metres?"))
        elif L < 0.01:
            out.append(("room_size", f"[geometry] {name} = {L:g} m is under 1 cm: metres typed "
                                     f"as kilometres, or a cavity smaller than a coin?"))
    return out


def _defaults(cfg) -> list[tuple[str, str]]:
    raw = cfg._raw
    med = raw.get("medium")
    out = []
    if not isinstance(med, dict):
        out.append(("physics_defaults", f"no [medium] table: the run uses the defaults c = "
                                        f"{cfg.medium.c:g} m/s and rho = {cfg.medium.rho:g} "
                                        f"kg/m^3 (air at about 20 degC); give [medium] c and rho "
                                        f"to make them explicit"))
    else:
        for key, unit in (("c", "m/s"), ("rho", "kg/m^3")):
            if key not in med:
                out.append(("physics_defaults", f"[medium] has no {key}: the run uses the default "
                                                f"{key} = {getattr(cfg.medium, key):g} {unit}"))
    zeta = cfg.truth.modal_ratio if cfg.truth.modal_ratio is not None else cfg.damping.modal_ratio
    if not zeta and not cfg.damping.walls:
        out.append(("physics_defaults", "the room has no damping ([damping] modal_ratio is 0 or "
                                        "missing and no wall has an impedance): its energy never "
                                        "decays, so no decay time can be measured"))
    return out


def _humidity(cfg) -> list[tuple[str, str]]:
    """The robustness command's humid states: the humidity sweep at the design temperature (the
    temperature sweeps are in the design's dry air, RH_DESIGN_PCT, which needs no correction)."""
    rob = cfg.robustness
    if rob is None or rob.humidity_pct is None:
        return []
    states = [((T_DESIGN_DEGC, T_DESIGN_DEGC), rob.humidity_pct)]
    if RH_DESIGN_PCT > 0:
        states += [(rob.temperature_degC, (RH_DESIGN_PCT, RH_DESIGN_PCT)),
                   (rob.mc_temperature_degC, (RH_DESIGN_PCT, RH_DESIGN_PCT))]
    lo, hi = CRAMER_T_DEGC
    out = []
    for (t0, t1), (h0, h1) in states:
        if h1 > 0 and (t0 < lo or t1 > hi):
            out.append(("humidity_range", f"a humidity correction ({h0:g}-{h1:g} % relative "
                                          f"humidity) is applied at {t0:g}-{t1:g} degC, outside "
                                          f"the {lo:g}-{hi:g} degC range of Cramer's formula: "
                                          f"the speed of sound there is extrapolated"))
    return out


def _response(cfg) -> list[tuple[str, str]]:
    t60 = decay_time_estimate_s(cfg)
    if t60 is None:
        return []
    sim = cfg.simulation
    out = []
    if sim.duration_s < t60:
        out.append(("short_response",
                    f"[simulation] duration_s = {sim.duration_s:g} s is shorter than the open "
                    f"room's estimated 60 dB decay time (about {t60:.2g} s from zeta and the first "
                    f"mode): the decay times will be missing; use duration_s >= {1.5 * t60:.2g}"))
    spanned = (sim.n_samples - 1) * min(t60, sim.duration_s) / sim.duration_s
    if spanned < MIN_DECAY_SAMPLES:
        want = math.ceil(MIN_DECAY_SAMPLES * sim.duration_s / min(t60, sim.duration_s)) + 1
        out.append(("short_response",
                    f"[simulation] n_samples = {sim.n_samples} puts only {spanned:.0f} samples "
                    f"within the estimated decay time (about {t60:.2g} s): too few to resolve "
                    f"it; use n_samples >= {want}"))
    return out


def model_warnings(cfg) -> list[tuple[str, str]]:
    """The suspicious settings of a model file (see the module docstring).

    Parameters
    ----------
    cfg : ModelConfig
        A validated model file.

    Returns
    -------
    list of (str, str)
        ``(category, message)``, category one of :data:`CATEGORIES`; empty for a sound model.
    """
    f1 = first_mode_hz(cfg)
    return (_weights(cfg, f1) + _room_size(cfg) + _defaults(cfg) + _humidity(cfg)
            + _response(cfg))
