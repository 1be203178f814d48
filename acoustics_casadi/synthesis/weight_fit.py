"""A weighting filter fitted over a measured magnitude: the cover ``|W(jw)| >= margin |D(jw)|``.

:func:`covering_weight` turns a magnitude sampled on a frequency grid (e.g. the additive
uncertainty ``|Delta|`` of the paper's Eq. 6) into a stable, minimum-phase, biproper SISO filter
``W(s)`` of a given order whose magnitude lies above ``margin`` times the data at every grid
frequency, and as little above it as the order allows.

The filter is a gain times first- and second-order sections with equal numerator and
denominator degree::

    W(s) = k  prod_i (s^2 + 2 zz_i wz_i s + wz_i^2) / (s^2 + 2 zp_i wp_i s + wp_i^2)
              [ (s + az) / (s + ap) ]          (odd orders)

with every ``k, wz, zz, wp, zp, az, ap > 0`` (fitted as logarithms): every pole and zero lies in
the open left half plane (a damping ``zeta >= 1`` gives a real pair), so the filter is stable and
minimum phase, and ``D = k != 0`` (the ``D12`` full-rank assumption of the H-infinity problem).

The fit:

1. *upper envelope*: the data's running maximum over ``+-envelope_octaves`` in frequency (narrow
   notches between peaks do not pull the fit down), floored at ``floor``;
2. *asymmetric least squares* on ``log|W| - log(envelope)``, each grid point weighted by its share
   of ``log f`` (a fit uniform over log frequency whatever the grid), residuals where ``W`` lies
   below the envelope weighted ``undercover_weight`` times more (scipy.optimize.least_squares
   with the analytic Jacobian, from a few starting points);
3. *cover*: ``|W|`` of the realised state-space filter evaluated on the grid and the gain
   multiplied by the constant factor that puts the worst grid point exactly onto the bound
   ``margin max(|data|, floor)`` (raised where the fit dips below it, lowered where it stays
   above: the tightest cover of that shape).

Frequencies in Hz at the interface, rad/s inside (the poles and zeros reported are rad/s).
"""

from __future__ import annotations

import numpy as np

from acoustics_casadi.core.checks import finite_array, positive, real_number
from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.core.freqresp import FreqResp
from acoustics_casadi.synthesis.errors import SynthesisError

__all__ = ["covering_weight", "frequency_magnitude"]


#: Poles and zeros are kept within this factor below and above the grid's frequency range.
BAND_FACTOR = 10.0
#: Damping ratios of the second-order sections (above 1: a real pair, spread by at most
#: ``(zeta + sqrt(zeta^2 - 1))^2``, about 100 at the upper end). The lower end keeps the zeros
#: off the imaginary axis: a zero of ``W_a`` is an invariant zero of the generalized plant.
ZETA_RANGE = (1e-2, 5.0)
#: Function evaluations per start of the least-squares fit (the best start is kept).
MAX_NFEV = 300


# ----------------------------------------------------------------------------- data
def _check_data(f_hz, magnitude, order, margin, floor, envelope_octaves):
    f = finite_array(f_hz, "f_hz (frequencies, Hz)", error=SynthesisError).ravel()
    try:
        mag = np.abs(np.asarray(magnitude, dtype=complex)).ravel()
    except (TypeError, ValueError) as exc:
        raise SynthesisError(f"magnitude must be an array of numbers: {exc}") from exc
    if not np.all(np.isfinite(mag)):
        raise SynthesisError("magnitude holds NaN or inf values; give the finite |Delta| on the "
                             "grid (drop the frequencies where it is undefined)")
    if mag.size != f.size:
        raise SynthesisError(f"f_hz has {f.size} points but magnitude {mag.size}; give one "
                             "magnitude per frequency")
    if np.any(f <= 0):
        raise SynthesisError("f_hz must be > 0 Hz (the fit is over log frequency); drop f = 0 "
                             "and start the grid at a small positive frequency")
    if isinstance(order, (bool, np.bool_)) or not isinstance(order, (int, np.integer)):
        raise SynthesisError(f"order must be an integer >= 0, got {order!r}")
    if order < 0:
        raise SynthesisError(f"order must be >= 0 (number of poles = number of zeros), got {order}")
    n_par = 1 + 2 * int(order)
    order_f = np.argsort(f, kind="stable")
    f, mag = f[order_f], mag[order_f]
    if np.any(np.diff(f) == 0):
        raise SynthesisError("f_hz holds repeated frequencies; give each frequency once")
    if f.size < n_par:
        raise SynthesisError(f"an order-{order} weight has {n_par} parameters but the grid only "
                             f"{f.size} frequencies; give more points or a lower order")
    margin = positive(margin, "margin (of the cover |W| >= margin |data|)", error=SynthesisError)
    floor = positive(floor, "floor (smallest magnitude fitted)", allow_zero=True,
                     error=SynthesisError)
    env_oct = positive(envelope_octaves, "envelope_octaves (half-width of the running maximum)",
                       "octaves", allow_zero=True, error=SynthesisError)
    return f, mag, int(order), margin, floor, env_oct


def _upper_envelope(f, mag, half_octaves):
    """Running maximum of ``mag`` over ``|log2 f' - log2 f| <= half_octaves`` (f sorted)."""
    if half_octaves == 0:
        return mag.copy()
    lf = np.log2(f)
    lo = np.searchsorted(lf, lf - half_octaves * (1 + 1e-12), side="left")
    hi = np.searchsorted(lf, lf + half_octaves * (1 + 1e-12), side="right")
    padded = np.append(mag, -np.inf)                  # reduceat needs indices < len
    return np.maximum.reduceat(padded, np.ravel(np.column_stack([lo, hi])))[::2]


def _log_weights(f):
    """Each point's share of the grid's extent in log f (trapezoid weights), summing to 1."""
    lf = np.log(f)
    if lf.size == 1:
        return np.ones(1)
    w = np.gradient(lf)
    return w / w.sum()


# ----------------------------------------------------------------------------- the model
def _split(p, order):
    """Log-parameters -> gain, pair rows ``(wz, zz, wp, zp)``, single ``(az, ap)`` or None."""
    e = np.exp(p)
    n2 = order // 2
    pairs = e[1:1 + 4 * n2].reshape(n2, 4)
    single = e[1 + 4 * n2:] if order % 2 else None
    return e[0], pairs, single


def _log_mag_and_jac(p, w, order):
    """``log|W(jw)|`` on the normalised grid ``w`` and its Jacobian w.r.t. the log-parameters."""
    k, pairs, single = _split(p, order)
    J = np.empty((w.size, p.size))
    J[:, 0] = 1.0
    val = np.full(w.size, np.log(k))
    w2 = (w * w)[:, None]
    if pairs.shape[0]:
        for col, sign in ((0, 1.0), (2, -1.0)):       # numerator (zeros), denominator (poles)
            wn, z = pairs[:, col][None, :], pairs[:, col + 1][None, :]
            wn2 = wn * wn
            q = (wn2 - w2) ** 2 + 4.0 * z * z * wn2 * w2
            damp = 4.0 * z * z * wn2 * w2 / q
            val += sign * 0.5 * np.log(q).sum(axis=1)
            J[:, 1 + col:1 + 4 * pairs.shape[0]:4] = sign * (2.0 * wn2 * (wn2 - w2) / q + damp)
            J[:, 2 + col:1 + 4 * pairs.shape[0]:4] = sign * damp
    if single is not None:
        for j, sign in ((0, 1.0), (1, -1.0)):
            a2 = single[j] ** 2
            val += sign * 0.5 * np.log(a2 + w * w)
            J[:, -2 + j] = sign * a2 / (a2 + w * w)
    return val, J


def _starts(order, w_lo, w_hi, log_gain):
    """Starting points: poles and zeros spread over the band, zeros below / at / above the poles."""
    n2, n1 = order // 2, order % 2
    centres = np.geomspace(w_lo, w_hi, order + 2)[1:-1] if order else np.empty(0)
    starts = []
    for shift in (1.0 / 3.0, 1.0, 3.0):
        p = [log_gain]
        for i in range(n2):
            wc = np.sqrt(centres[2 * i] * centres[2 * i + 1])
            p += [np.log(wc * shift), np.log(0.7), np.log(wc), np.log(0.7)]
        if n1:
            p += [np.log(centres[-1] * shift), np.log(centres[-1])]
        starts.append(np.array(p, dtype=float))
    return starts if order else starts[:1]


def _fit(w, target_log, weights, order, undercover):
    """Asymmetric weighted least squares of log|W| against the target (normalised frequency)."""
    from scipy import optimize  # deferred: heavy (scipy.optimize); only when fitting

    sw = np.sqrt(weights)
    w_lo, w_hi = w[0], w[-1]
    lo_w, hi_w = np.log(w_lo / BAND_FACTOR), np.log(w_hi * BAND_FACTOR)
    n2 = order // 2
    z_lo, z_hi = np.log(ZETA_RANGE[0]), np.log(ZETA_RANGE[1])
    lb = [-np.inf] + [lo_w, z_lo, lo_w, z_lo] * n2 + [lo_w, lo_w] * (order % 2)
    ub = [np.inf] + [hi_w, z_hi, hi_w, z_hi] * n2 + [hi_w, hi_w] * (order % 2)

    def scale(r):
        return sw * np.where(r < 0.0, undercover, 1.0)

    def fun(p):
        r = _log_mag_and_jac(p, w, order)[0] - target_log
        return scale(r) * r

    def jac(p):
        v, J = _log_mag_and_jac(p, w, order)
        return scale(v - target_log)[:, None] * J

    best = None
    for p0 in _starts(order, w_lo, w_hi, float(np.mean(target_log))):
        p0 = np.clip(p0, np.array(lb) + 1e-9, np.array(ub) - 1e-9)
        try:
            res = optimize.least_squares(fun, p0, jac=jac, bounds=(lb, ub), method="trf",
                                         x_scale="jac", max_nfev=MAX_NFEV)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise NumericalError(f"the weight fit of order {order} failed: {exc}; try a lower "
                                 "order or a coarser envelope") from exc
        if best is None or res.cost < best.cost:
            best = res
    return best.x, float(best.cost)


# ----------------------------------------------------------------------------- realisation
def _realise(p, order, w_ref, name):
    """The fitted filter as a ``control.StateSpace`` (sections in series, entries ~ their w)."""
    k, pairs, single = _split(p, order)
    A = np.zeros((order, order))
    B = np.zeros((order, 1))
    C = np.zeros((1, order))
    # Section j maps its input v to y_j = v + c_j x_j and the next section takes y_j as input,
    # so the cascade's output after j sections is u + sum_l c_l x_l (feedthrough 1).
    blocks = []
    for wz, zz, wp, zp in pairs * np.array([w_ref, 1.0, w_ref, 1.0]):
        blocks.append((wp * np.array([[0.0, 1.0], [-1.0, -2.0 * zp]]), np.array([0.0, wp]),
                       np.array([(wz / wp) ** 2 - 1.0, 2.0 * (zz * wz - zp * wp) / wp])))
    if single is not None:
        az, ap = single * w_ref
        blocks.append((np.array([[-ap]]), np.array([ap]), np.array([(az - ap) / ap])))
    i = 0
    for Aj, bj, cj in blocks:
        m = Aj.shape[0]
        sl = slice(i, i + m)
        A[sl, sl] = Aj
        A[sl, :i] = np.outer(bj, C[0, :i])
        B[sl, 0] = bj
        C[0, sl] = cj
        i += m
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~2 s); only when fitting
    return control.ss(A, B, k * C, [[k]], inputs=["in"], outputs=["out"], name=name)


def frequency_magnitude(sys, f_hz) -> np.ndarray:
    """``|G(j 2 pi f)|`` of a SISO state-space system on a grid (:class:`FreqResp`).

    Parameters
    ----------
    sys : control.StateSpace
        SISO, continuous time.
    f_hz : array_like
        Frequencies, Hz.
    """
    f = np.asarray(f_hz, dtype=float).ravel()
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if A.size == 0:
        return np.full(f.size, abs(D[0, 0]))
    return np.abs(FreqResp(A, B[:, :1], C[:1], D[:1, :1])(2.0 * np.pi * f)[:, 0, 0])


# ----------------------------------------------------------------------------- public
def covering_weight(f_hz, magnitude, order=2, margin=1.0, floor=0.0, envelope_octaves=1.0 / 6.0,
                    undercover_weight=10.0, name="W", full_output=False):
    """A stable, minimum-phase, biproper filter whose magnitude covers ``margin`` times the data.

    Parameters
    ----------
    f_hz : array_like
        Grid frequencies, Hz, > 0, distinct (any order, any spacing).
    magnitude : array_like
        The magnitude to cover at each frequency (complex values: their modulus), in the units
        the filter is to have (e.g. Pa per unit source strength for the additive uncertainty).
    order : int
        Number of poles (= number of zeros), >= 0; order 0 is a constant.
    margin : float
        The cover factor, > 0: ``|W| >= margin |magnitude|`` at every grid frequency.
    floor : float
        Smallest magnitude covered (same units as ``magnitude``), >= 0: the fit follows
        ``max(envelope, floor)`` and the cover is ``|W| >= margin max(|magnitude|, floor)``, so
        that W stays away from zero where the data vanish.
    envelope_octaves : float
        Half-width, octaves, >= 0, of the running maximum the fit follows (0: the data).
    undercover_weight : float
        How much more a point below the envelope costs than one above it (>= 1).
    name : str
        Name of the returned system.
    full_output : bool
        Return ``(W, info)`` instead of ``W``.

    Returns
    -------
    control.StateSpace
        SISO, ``order`` states, continuous time; with ``full_output`` also ``info``: ``order``,
        ``margin``, ``floor``, ``gain`` (``D``), ``zeros_rad_s`` and ``poles_rad_s``,
        ``gain_factor`` (the constant the fitted gain was multiplied by to touch the bound;
        > 1 where the least-squares fit dipped below it), ``cover_ratio`` (min over the grid of
        ``|W| / (margin max(|magnitude|, floor))``, 1 to round-off), ``overbound_db_median`` and
        ``overbound_db_max`` (of ``20 log10`` of that ratio over the grid: how far above the
        bound W lies), ``fit_cost`` (of the least squares), ``envelope_octaves``.

    Raises
    ------
    SynthesisError
        Non-finite or mismatched data, a frequency <= 0, order < 0, fewer points than the
        ``1 + 2 order`` parameters, a margin <= 0, or data that are zero everywhere with no floor.
    """
    f, mag, order, margin, floor, env_oct = _check_data(f_hz, magnitude, order, margin,
                                                        floor, envelope_octaves)
    undercover = real_number(undercover_weight, "undercover_weight", error=SynthesisError)
    if undercover < 1.0:
        raise SynthesisError(f"undercover_weight must be >= 1, got {undercover}")
    target = np.maximum(_upper_envelope(f, mag, env_oct), floor)
    if np.any(target <= 0):
        raise SynthesisError("the magnitude is zero at some frequencies of the grid and there is "
                             "no floor; give floor > 0 (the smallest magnitude W may have)")
    w = 2.0 * np.pi * f
    w_ref = float(np.sqrt(w[0] * w[-1]))
    t_ref = float(np.exp(np.mean(np.log(target))))
    p, cost = _fit(w / w_ref, np.log(target / t_ref), _log_weights(f), order, undercover)
    p[0] += np.log(t_ref)
    W = _realise(p, order, w_ref, name)
    bound = margin * np.maximum(mag, floor)
    got = frequency_magnitude(W, f)
    with np.errstate(divide="ignore"):
        ratio = np.where(bound > 0, got / np.where(bound > 0, bound, 1.0), np.inf)
    worst = float(ratio.min())
    if worst <= 0:
        raise NumericalError("the fitted weight has zero gain on the grid; try a lower order")
    # onto the bound at the worst point, no higher (data zero everywhere: the floor's fit as is)
    factor = (1.0 + 1e-12) / worst if np.isfinite(worst) else 1.0
    import control  # deferred: heavy (scipy.signal, matplotlib.pyplot, ~2 s); only when fitting
    W = control.ss(W.A, W.B, W.C * factor, W.D * factor, inputs=["in"], outputs=["out"],
                   name=name)
    got, ratio = got * factor, ratio * factor
    if not full_output:
        return W
    over = 20.0 * np.log10(got / np.where(bound > 0, bound, np.nan))
    k = float(np.asarray(W.D)[0, 0])
    info = {"order": order, "margin": margin, "floor": floor, "gain": k,
            "zeros_rad_s": np.asarray(control.zeros(W)) if order else np.empty(0),
            "poles_rad_s": np.asarray(control.poles(W)) if order else np.empty(0),
            "gain_factor": factor, "cover_ratio": float(ratio.min()),
            "overbound_db_median": float(np.nanmedian(over)),
            "overbound_db_max": float(np.nanmax(over)),
            "fit_cost": cost, "envelope_octaves": env_oct}
    return W, info
