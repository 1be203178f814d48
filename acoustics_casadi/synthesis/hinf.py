"""H-infinity synthesis: a gamma search on Riccati tests, one SLICOT SB10FD call, certified gamma.

Why not ``control.hinfsyn`` as is (python-control issues #152 and #367): it starts SLICOT's own
gamma search at 1e100 with no range or tolerance, does no scaling, checks no assumption and
reports SLICOT's gamma estimate rather than the achieved norm. Here:

1. the plant is scaled: time by ``omega0`` (:func:`acoustics_casadi.synthesis.scaling.default_omega0`: ``A~ = A / omega0``,
   ``B~ = B / omega0``), states
   balanced (SLICOT TB01ID on the whole system matrix), control and measurement channels
   normalised; the assumptions are checked
   (:func:`~acoustics_casadi.synthesis.assumptions.check_assumptions`, itself
   on a balanced copy);
2. gamma_opt is bracketed by cheap bounds: below by Parrott's frequency-wise bound
   (:func:`acoustics_casadi.synthesis.norms.parrott_lower_bound`, sampled off the imaginary-axis
   poles), optionally a ``gamma_hint``, above by steps up from the lower bound or the ``K = 0``
   norm; then shrunk to ``rtol`` with the Riccati conditions alone
   (:mod:`acoustics_casadi.synthesis.gamma_search`: interpolation of the failing condition's
   margin over every test, kept in the window that the monotonicity of ``rho(X Y)`` gives,
   bisection as the safeguard; no controller is formed, no SLICOT call);
3. the central controller is computed once, by SB10FD (SB10AD as a fallback) at
   ``gamma_d = max(hi, suboptimal * lo)`` for the final bracket ``lo < gamma_opt <= hi``, so
   ``gamma_d <= suboptimal * gamma_opt``; when that controller is ill-conditioned (fast poles,
   ill-conditioned Riccati solutions, or a closed loop that misses ``gamma_d``) the design backs
   off to a larger gamma, with a warning and ``HinfDesign.backoff`` saying why;
4. the closed loop ``w -> z`` is formed in physical units (:func:`closed_loop`, the one lower
   LFT) and its norm certified on the balanced closed loop of the scaled plant
   (:func:`acoustics_casadi.synthesis.certified.certified_norm`: SLICOT AB13DD, checked from below at
   its peak frequency, against the frequency sweep, and for small loops from above by a
   Hamiltonian test at ``gamma (1 + norm_rtol)``). That norm is ``.gamma``.

BLAS runs single-threaded inside (``threads=1``): on a busy machine a multi-threaded BLAS made
these small dense problems many times slower.

Sign convention: ``u = K y`` (positive feedback, SLICOT's convention), physical time, SI units.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from acoustics_casadi.core.checks import positive
from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.core.freqresp import FreqResp
from acoustics_casadi.core.threads import blas_threads
from acoustics_casadi.synthesis import assumptions
from acoustics_casadi.synthesis.central import SlicotDesign, Solver, lower_lft
from acoustics_casadi.synthesis.certified import certified_norm
from acoustics_casadi.synthesis.errors import HinfInfeasibleError, SynthesisError
from acoustics_casadi.synthesis.gamma_search import search
from acoustics_casadi.synthesis.generalized import GeneralizedPlant
from acoustics_casadi.synthesis.norms import hinf_norm
from acoustics_casadi.synthesis.riccati import riccati_solutions
from acoustics_casadi.synthesis.scaling import (OMEGA0, _scale, _Scaled, _unscale_controller,
                                               default_omega0)

if TYPE_CHECKING:
    import control

__all__ = ["OMEGA0", "HinfDesign",
           "hinf_synthesis", "hinf_norm", "riccati_solutions", "closed_loop", "lower_lft"]

#: The conditioning safeguard: a central controller with a Riccati reciprocal condition number
#: (SLICOT's estimates) below RCOND_MIN, or poles faster than POLE_RATIO_MAX times the plant's
#: fastest pole, is ill-conditioned; the design then backs off by BACKOFF_FACTORS.
RCOND_MIN = 1e-12
POLE_RATIO_MAX = 1e6
BACKOFF_FACTORS = (3.0, 10.0, 30.0)

# kept for scripts written against the earlier private engine
_FreqResp = FreqResp

@dataclass
class HinfDesign:
    """Result of :func:`hinf_synthesis`.

    Attributes
    ----------
    controller : control.StateSpace
        ``u = K y`` (input the measurements, output the controls); physical time.
    gamma : float
        Achieved closed-loop H-infinity norm from w to z, certified (``gamma_certified``) on
        the closed loop with the nominal generalized plant.
    gamma_opt : float
        Upper end of the final bracket of the optimal gamma (within ``rtol`` of it).
    gamma_design : float
        Gamma at which the central controller was computed.
    order : int
        Controller order.
    closed_loop_poles : ndarray
        Poles of the closed loop (generalized plant with controller), rad/s.
    alpha : float or None
        The weighting factor of the generalized plant.
    closed_loop : control.StateSpace
        w -> z, physical units.
    rcond : ndarray
        SLICOT's reciprocal condition numbers at the design gamma (control and measurement
        transformations, X and Y Riccati equations).
    n_solver_calls : int
        SB10FD / SB10AD calls.
    timings : dict
        ``"search"`` (bounds and Riccati tests), ``"solver"`` (SB10FD), ``"achieved_norm"``
        (closing the loop, certifying its norm), ``"total"`` (s).
    history : list
        ``(gamma, feasible, reason)`` of every test.
    gamma_lower : float
        Lower end of the final bracket (gamma_opt is above it).
    gamma_sweep : float
        The frequency sweep's value of the achieved norm (a lower bound; cross-check).
    gamma_certified : bool
        ``gamma (1 + norm_rtol)`` is a proven upper bound of the achieved norm.
    n_slicot_calls : int
        Every SLICOT call (TB01ID, SB10FD/SB10AD, AB13DD).
    n_riccati_tests : int
        Riccati feasibility tests of the gamma search.
    suboptimal : float
        ``gamma_design / gamma_lower`` as used (above the requested factor after a back-off).
    backoff : str or None
        Why the design backed off from the requested ``suboptimal`` (None when it did not).

    Examples
    --------
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
    >>> w = ac.Weights(ac.chebyshev1_highpass(3, 380.0, 0.5), ac.butterworth_lowpass(2, 500.0))
    >>> d = ac.hinf_synthesis(ac.generalized_plant(ac.modal_plant(room, "primary", "control",
    ...                                                           "mic"), w, alpha=0.5))
    >>> isinstance(d, HinfDesign), d.controller.nstates == d.order, d.alpha
    (True, True, 0.5)
    """

    controller: control.StateSpace
    gamma: float
    gamma_opt: float
    gamma_design: float
    order: int
    closed_loop_poles: np.ndarray
    alpha: float | None
    closed_loop: control.StateSpace
    rcond: np.ndarray
    n_solver_calls: int
    timings: dict = field(default_factory=dict)
    history: list = field(default_factory=list)
    gamma_lower: float = 0.0
    gamma_sweep: float = np.nan
    gamma_certified: bool = False
    n_slicot_calls: int = 0
    n_riccati_tests: int = 0
    suboptimal: float = 1.0
    backoff: str | None = None


def closed_loop(gp: GeneralizedPlant, K) -> control.StateSpace:
    """Closed loop w -> z of the generalized plant with ``u = K y`` (lower LFT), physical units.

    Parameters
    ----------
    gp : GeneralizedPlant
        The plant.
    K : control.StateSpace or array_like
        The controller (a static gain as an array).
    """
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~1.3 s); a run loads it at synthesis
    if isinstance(K, control.StateSpace):
        parts = (K.A, K.B, K.C, K.D)
    else:
        Dk = np.atleast_2d(np.asarray(K, dtype=float))
        parts = (np.zeros((0, 0)), np.zeros((0, gp.ny)), np.zeros((gp.nu, 0)), Dk)
    return control.ss(*lower_lft(gp, *parts))


# ------------------------------------------------------------------ final design
def _ill_conditioned(out: SlicotDesign, sc: _Scaled):
    """Why the central controller is ill-conditioned (None when it is not)."""
    rc = np.asarray(out.rcond, dtype=float).ravel()[2:4]
    rc = rc[rc > 0]                      # 0: not estimated (e.g. a Riccati solution Y = 0)
    if rc.size and np.min(rc) < RCOND_MIN:
        return f"the Riccati solutions are ill-conditioned (rcond {np.min(rc):.2g})"
    if out.Ak.size:
        lam_a = sc.eig()[0]
        ref = max(float(np.max(np.abs(lam_a))) if lam_a.size else 1.0, 1e-300)
        fast = float(np.max(np.abs(np.linalg.eigvals(out.Ak))))
        if not fast < POLE_RATIO_MAX * ref:
            return (f"the controller has a pole {fast / ref:.2g} times faster than the plant's "
                    "fastest pole")
    return None


def _evaluate(gp, sc, out, norm_rtol, verify):
    """``(K, closed loop, poles, NormCertificate or sweep value)``; K and the closed loop in
    physical units, the norm measured on the closed loop of the scaled plant (``SlicotDesign.Ac ..
    Dc``: balanced states, time scaled; the same norm from w to z)."""
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~1.3 s); a run loads it at synthesis
    K = _unscale_controller(out, sc, gp)
    cl = control.ss(*lower_lft(gp, K.A, K.B, K.C, K.D))
    As, Bs, Cs, Ds = out.Ac, out.Bc, out.Cc, out.Dc
    lam, V = np.linalg.eig(As) if As.size else (np.zeros(0, complex), None)
    # the physical closed loop is similar to the scaled one with time scaled by omega0
    poles = sc.omega0 * lam
    if lam.size and np.max(lam.real) >= 0:
        return K, cl, poles, None
    if verify == "sweep":
        g = hinf_norm(As, Bs, Cs, Ds, rtol=norm_rtol, eig=(lam, V), method="sweep")
        return K, cl, poles, g
    return K, cl, poles, certified_norm(As, Bs, Cs, Ds, rtol=norm_rtol, eig=(lam, V))


def hinf_synthesis(gp: GeneralizedPlant, gamma_range=None, rtol=1e-3, suboptimal=1.01, *,
                   gamma=None, gamma_max=None, gamma_hint=None, omega0=None, max_iter=60,
                   check_assumptions=True, norm_rtol=1e-6, verify="certify",
                   threads=1) -> HinfDesign:
    """H-infinity controller for a generalized plant, with the achieved norm certified.

    Parameters
    ----------
    gp : GeneralizedPlant
        From :func:`acoustics_casadi.synthesis.generalized.generalized_plant` or
        :meth:`GeneralizedPlant.from_statespace`.
    gamma_range : (float, float), optional
        Bracket ``(lo, hi)`` of the search (``hi`` must be feasible). Default: cheap bounds.
    rtol : float
        Relative tolerance of the gamma search (default 1e-3).
    suboptimal : float
        Design at ``suboptimal`` times the lower end of the final bracket (>= 1; default 1.01:
        at most 1 % above gamma_opt), backing off only when that controller is
        ill-conditioned (a :class:`RuntimeWarning` and ``HinfDesign.backoff``).
    gamma : float, optional
        Skip the search and design at this gamma (error if infeasible).
    gamma_max : float, optional
        Raise :class:`HinfInfeasibleError` when the achieved norm exceeds it.
    gamma_hint : float, optional
        A gamma near the optimum (e.g. the previous design's in a sweep of alpha): tested
        first, it narrows the bracket.
    omega0 : float, optional
        Time scale in rad/s; default
        :func:`acoustics_casadi.synthesis.scaling.default_omega0`.
    max_iter : int
        Bisection steps at most.
    check_assumptions : bool
        Run :func:`~acoustics_casadi.synthesis.assumptions.check_assumptions` first.
    norm_rtol : float
        Relative tolerance of the certified achieved norm.
    verify : {"certify", "sweep"}
        How the achieved norm is measured: ``"certify"`` (default): SLICOT AB13DD, checked
        against the frequency response at its peak and confirmed as an upper bound by a
        Hamiltonian test (:func:`acoustics_casadi.synthesis.certified.certified_norm`);
        ``"sweep"``: the frequency sweep alone (a lower bound, not certified; cheaper).
    threads : int or None
        BLAS threads inside the synthesis (default 1; None leaves the pool alone).

    Returns
    -------
    HinfDesign

    Raises
    ------
    AssumptionError, HinfInfeasibleError, NumericalError

    Examples
    --------
    The loop with the nominal plant is stable, the achieved norm at least the optimum, and the
    central controller has the order of the generalized plant (6 + 3 + 6 x 2 states):

    >>> import numpy as np
    >>> import acoustics_casadi as ac
    >>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
    ...                                 {"primary": {"point": [0.0, 0.0]},
    ...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
    >>> w = ac.Weights(ac.chebyshev1_highpass(3, 380.0, 0.5), ac.butterworth_lowpass(2, 500.0))
    >>> d = hinf_synthesis(ac.generalized_plant(ac.modal_plant(room, "primary", "control", "mic"),
    ...                                         w, alpha=0.5))
    >>> bool(np.all(d.closed_loop_poles.real < 0)), bool(d.gamma >= d.gamma_opt), d.order
    (True, True, 21)
    """
    t_start = time.perf_counter()
    rtol = positive(rtol, "rtol")
    if not rtol < 0.5:
        raise SynthesisError(f"rtol must be in (0, 0.5), got {rtol}")
    suboptimal = positive(suboptimal, "suboptimal")
    if suboptimal < 1.0:
        raise SynthesisError(f"suboptimal must be >= 1 (a factor on gamma_opt), got {suboptimal}")
    if verify not in ("certify", "sweep"):
        raise SynthesisError(f"verify must be 'certify' or 'sweep', got {verify!r}")
    norm_rtol = positive(norm_rtol, "norm_rtol")
    with blas_threads(threads):
        try:
            result, t_norm, solver, lo, hi = _run(gp, rtol, suboptimal, gamma, gamma_range,
                                                  gamma_hint, omega0, max_iter,
                                                  check_assumptions, norm_rtol, verify)
        except np.linalg.LinAlgError as exc:
            raise NumericalError(
                f"a linear-algebra step of the synthesis failed ({exc}); the plant is probably "
                "badly scaled or has non-finite entries: check its units, or pass omega0"
            ) from exc
    (K, cl, poles, cert, out, gamma_d, sub_used, backoff) = result
    achieved = cert.value if hasattr(cert, "value") else float(cert)
    if achieved > gamma_d * (1.0 + 1e-2):
        warnings.warn(f"the central controller at gamma = {gamma_d:.6g} achieves "
                      f"{achieved:.6g} (> gamma by {100 * (achieved / gamma_d - 1):.2f} %); "
                      "the reported gamma is the achieved norm", RuntimeWarning, stacklevel=2)
    if gamma_max is not None and achieved > gamma_max:
        raise HinfInfeasibleError(
            f"no controller reaches gamma <= {gamma_max:g}: the best found achieves "
            f"{achieved:.6g} (gamma_opt = {hi:.6g}). Lower alpha, or relax the weights.",
            best_gamma=achieved)
    t_total = time.perf_counter() - t_start
    n_ab13dd = getattr(cert, "n_slicot_calls", 0)
    return HinfDesign(
        controller=K, gamma=float(achieved), gamma_opt=float(hi), gamma_design=float(gamma_d),
        order=K.nstates, closed_loop_poles=poles, alpha=gp.alpha, closed_loop=cl,
        rcond=np.asarray(out.rcond), n_solver_calls=solver.calls,
        timings={"search": solver.t_search, "solver": solver.t_solver,
                 "achieved_norm": t_norm, "total": t_total},
        history=solver.history, gamma_lower=float(lo),
        gamma_sweep=float(getattr(cert, "sweep", achieved)),
        gamma_certified=bool(getattr(cert, "certified", False)),
        n_slicot_calls=solver.slicot + n_ab13dd, n_riccati_tests=solver.tests,
        suboptimal=float(sub_used), backoff=backoff)


def _run(gp, rtol, suboptimal, gamma, gamma_range, gamma_hint, omega0, max_iter,
         check_assumptions, norm_rtol, verify):
    """The synthesis proper (see :func:`hinf_synthesis`): scale, check, search, design."""
    omega0 = default_omega0(gp) if omega0 is None else positive(omega0, "omega0", "rad/s")
    if gamma_hint is not None:
        gamma_hint = positive(gamma_hint, "gamma_hint")
    sc = _scale(gp, omega0)
    if check_assumptions:
        assumptions.check_assumptions(gp, eigenvalues=omega0 * sc.eig()[0], balanced=(sc.blocks(), omega0))
    solver = Solver(sc, gp.ny, gp.nu)
    if gamma is not None:
        lo, hi = 0.0, positive(gamma, "gamma")
        if not solver.feasible(hi):
            solver.design(hi)                # a structural defect: SLICOT's INFO, translated
            raise HinfInfeasibleError(
                f"gamma = {hi:.6g} is infeasible: {solver.history[-1][2]}. Call "
                "hinf_synthesis without gamma= to find the lowest feasible gamma, or relax "
                "the weights.")
        factors, suboptimal = (1.0,), 1.0
    else:
        lo, hi = search(solver, sc, rtol, gamma_range, gamma_hint, max_iter)
        factors = (1.0,) + BACKOFF_FACTORS
    result, t_norm = _final_design(gp, sc, solver, lo, hi, suboptimal, factors, norm_rtol,
                                   verify)
    return result, t_norm, solver, lo, hi


def _final_design(gp, sc, solver, lo, hi, suboptimal, factors, norm_rtol, verify):
    """The central controller at ``max(hi, suboptimal lo)``, backing off when ill-conditioned.

    Returns ``((K, closed loop, poles, certificate, SlicotDesign, gamma_d, suboptimal used,
    back-off reason or None), seconds spent evaluating)``.
    """
    t_norm = 0.0
    first_why = None
    last = None
    base = lo if lo > 0 else hi
    for f in factors:
        sub = 1.0 + f * (suboptimal - 1.0) if suboptimal > 1.0 else 1.0 + (f - 1.0) * 0.01
        gamma_d = max(hi, sub * base)
        out, why = solver.design(gamma_d)
        if out is None:
            first_why = first_why or f"SLICOT fails at gamma = {gamma_d:.6g}: {why}"
            continue
        why = _ill_conditioned(out, sc) if f != factors[-1] else None
        t0 = time.perf_counter()
        K, cl, poles, cert = _evaluate(gp, sc, out, norm_rtol, verify)
        t_norm += time.perf_counter() - t0
        achieved = np.inf if cert is None else getattr(cert, "value", cert)
        if why is None and not achieved <= gamma_d * (1.0 + 1e-2):
            why = ("the closed loop is unstable after unscaling" if cert is None else
                   f"the controller achieves {achieved:.6g} > gamma_design = {gamma_d:.6g}")
        if cert is not None:
            last = (K, cl, poles, cert, out, gamma_d, gamma_d / base, None)
        if why is None or f == factors[-1]:
            break
        first_why = first_why or why
    if last is None:
        raise NumericalError(
            f"no stabilising central controller between gamma = {hi:.6g} and "
            f"{gamma_d:.6g}: {first_why}. The plant is probably badly scaled; check omega0.")
    if first_why is not None and len(factors) > 1:
        warnings.warn(f"H-infinity design backed off to gamma = {last[5]:.6g} "
                      f"({last[6]:.4g} x the lower bound {base:.6g}): {first_why}",
                      RuntimeWarning, stacklevel=3)
        last = last[:7] + (first_why,)
    return last, t_norm
