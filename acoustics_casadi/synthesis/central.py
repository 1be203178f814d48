"""The central H-infinity controller by SLICOT (SB10FD, SB10AD as a fallback), counted, with the
INFO codes translated into plain words; the lower LFT shared by the synthesis and its checks.

SB10FD computes the central controller at a given gamma by the same formulas as SB10AD's
``job=4`` (bit for bit the same controller on the plants tried) without SB10AD's closed loop
and its checks, at about half the cost; the closed loop is formed here (:func:`lower_lft`), its
stability and norm are checked by the synthesis anyway. When SB10FD refuses a gamma that the
Riccati test accepted (INFO 6 to 8), SB10AD, with its own tolerances, is asked once.

:class:`Solver` works on a scaled plant (:func:`acoustics_casadi.synthesis.scaling._scale`) and also
runs the Riccati feasibility tests of the gamma search
(:class:`acoustics_casadi.synthesis.riccati.RiccatiTest`), so that every test and every SLICOT
call of one design is counted in one place.
"""

from __future__ import annotations

import time
from collections import namedtuple

import numpy as np
import slycot
from slycot.exceptions import SlycotArithmeticError, SlycotParameterError

from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.synthesis.riccati import RiccatiTest

__all__ = ["SlicotDesign", "Solver",
           "lower_lft"]

#: SB10AD's outputs by name (SB10FD's are stored in the same layout, the closed loop formed here).
SlicotDesign = namedtuple("SlicotDesign", "gamma Ak Bk Ck Dk Ac Bc Cc Dc rcond")


# Plain-words translation of the SB10AD INFO codes (SB10FD's 1 to 9 mean the same), with the fix.
_SB10AD_INFO = {
    1: "P12 has a zero on the imaginary axis ([A - jwI, B2; C1, D12] loses column rank). "
       "Change the weights so that they have no zero on the imaginary axis.",
    2: "P21 has a zero on the imaginary axis ([A - jwI, B1; C2, D21] loses row rank): some "
       "undamped mode is not excited by w. Let w excite every lightly damped mode.",
    3: "D12 is not of full column rank: the control signal is not penalised at high frequency. "
       "Give every control input a non-zero high-frequency penalty in z.",
    4: "D21 is not of full row rank: a measurement is noise-free. Add noise to every "
       "measurement.",
    5: "the SVD inside SLICOT did not converge: the plant is badly scaled or holds huge entries. "
       "Check the model's units and omega0.",
    6: "gamma is too small: the controller is not admissible.",
    7: "the X-Riccati equation could not be solved (gamma too small or numerical difficulties).",
    8: "the Y-Riccati equation could not be solved (gamma too small or numerical difficulties).",
    9: "the determinant of Im2 + Tu*D11HAT*Ty*D22 is zero (singular loop transformation).",
    10: "numerical problems estimating singular values of D11 blocks.",
    11: "I - D22*DK or I - DK*D22 is singular to working precision (the loop is not well posed).",
    12: "no stabilising controller was found at this gamma.",
}
_INFEASIBLE_INFO = {6, 7, 8, 12}


# ---------------------------------------------------------------------------- LFT
def lower_lft(P, Ak, Bk, Ck, Dk):
    """Lower LFT ``F_l(P, K)`` with ``u = K y``: the closed loop ``(A, B, C, D)`` arrays.

    Parameters
    ----------
    P : GeneralizedPlant or object with the blocks ``A, B1, B2, C1, C2, D11, D12, D21, D22``
        The generalized plant.
    Ak, Bk, Ck, Dk : ndarray
        The controller (``Ak`` may be ``0 x 0`` for a static gain).
    """
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (Ak, Bk, Ck, Dk))
    nx, nk, nu, ny = P.A.shape[0], Ak.shape[0], P.B2.shape[1], P.C2.shape[0]
    Bk, Ck, Dk = Bk.reshape(nk, ny), Ck.reshape(nu, nk), Dk.reshape(nu, ny)
    # y = C2 x + D21 w + D22 u, u = Ck xk + Dk y  =>  (I - D22 Dk) y = C2 x + D22 Ck xk + D21 w
    nt = nx + nk
    Cy = np.empty((ny, nt))                      # y = Cy [x; xk] + Dy w
    if np.any(P.D22):
        Mi = np.linalg.inv(np.eye(ny) - P.D22 @ Dk)
        Cy[:, :nx], Cy[:, nx:] = Mi @ P.C2, Mi @ (P.D22 @ Ck)
        Dy = Mi @ P.D21
    else:
        Cy[:, :nx], Cy[:, nx:] = P.C2, 0.0
        Dy = P.D21
    Cu = Dk @ Cy                                 # u = Cu [x; xk] + Du w
    Cu[:, nx:] += Ck
    Du = Dk @ Dy
    Acl = np.zeros((nt, nt))
    Acl[:nx, :nx], Acl[nx:, nx:] = P.A, Ak
    Acl[:nx] += P.B2 @ Cu
    Acl[nx:] += Bk @ Cy
    Bcl = np.empty((nt, P.B1.shape[1]))
    Bcl[:nx], Bcl[nx:] = P.B1 + P.B2 @ Du, Bk @ Dy
    Ccl = P.D12 @ Cu
    Ccl[:, :nx] += P.C1
    Dcl = P.D11 + P.D12 @ Du
    return Acl, Bcl, Ccl, Dcl


class Solver:
    """Counted Riccati tests and SLICOT calls on the scaled plant."""

    def __init__(self, sc, nmeas, ncon):
        self.sc, self.nmeas, self.ncon = sc, nmeas, ncon
        self.blocks = sc.blocks()
        self.riccati = RiccatiTest(self.blocks)
        self.margin = None
        self.calls = self.tests = 0
        self.slicot = 1 if sc.A.size else 0           # TB01ID in _scale
        self.t_solver = self.t_search = 0.0
        self.use_sb10ad = False                       # SB10FD first (see the module notes)
        self.history = []
        self.points = []                              # (log gamma, margin) of every test

    def feasible(self, gamma):
        """Riccati test of ``gamma`` (no controller, no SLICOT call); sets ``self.margin``
        (:attr:`acoustics_casadi.synthesis.riccati.RiccatiResult.margin`)."""
        t0 = time.perf_counter()
        self.tests += 1
        try:
            r = self.riccati(gamma)
            ok, why = r.feasible, r.reason
            self.margin = None if r.margin is None else dict(r.margin, failed=r.failed)
        except (np.linalg.LinAlgError, ValueError) as exc:
            ok, why, self.margin = False, f"the Riccati test failed numerically ({exc})", None
        self.history.append((float(gamma), bool(ok), why))
        self.points.append((float(np.log(gamma)) if gamma > 0 else -np.inf, self.margin))
        self.t_search += time.perf_counter() - t0
        return ok

    def _sb10fd(self, gamma):
        sc = self.sc
        n, m, p = sc.A.shape[0], sc.B.shape[1], sc.C.shape[0]
        Ak, Bk, Ck, Dk, rcond = slycot.sb10fd(n, m, p, self.ncon, self.nmeas, gamma, sc.A, sc.B,
                                              sc.C, sc.D)
        A, B1, B2, C1, C2, D11, D12, D21 = self.blocks
        P = _Blocks(A, B1, B2, C1, C2, D11, D12, D21, sc.D22)
        Ac, Bc, Cc, Dc = lower_lft(P, Ak, Bk, Ck, Dk)
        return SlicotDesign(gamma, Ak, Bk, Ck, Dk, Ac, Bc, Cc, Dc, np.asarray(rcond))

    def _sb10ad(self, gamma):
        sc = self.sc
        n, m, p = sc.A.shape[0], sc.B.shape[1], sc.C.shape[0]
        return SlicotDesign(*slycot.sb10ad(n, m, p, self.ncon, self.nmeas, gamma, sc.A, sc.B,
                                           sc.C, sc.D, job=4))

    def design(self, gamma) -> tuple:
        """``(SlicotDesign or None, reason)``: the central controller at ``gamma``."""
        self.calls += 1
        self.slicot += 1
        name = "SB10AD" if self.use_sb10ad else "SB10FD"
        t0 = time.perf_counter()
        try:
            out = self._sb10ad(gamma) if self.use_sb10ad else self._sb10fd(gamma)
        except SlycotArithmeticError as e:
            info = getattr(e, "info", None)
            self.t_solver += time.perf_counter() - t0
            if info in _INFEASIBLE_INFO and not self.use_sb10ad:
                # refused by SB10FD: SB10AD (its own tolerances and checks) decides
                self.use_sb10ad = True
                return self.design(gamma)
            if info in _INFEASIBLE_INFO:
                self.history.append((float(gamma), False, f"{name} info={info}"))
                return None, _SB10AD_INFO[info]
            raise NumericalError(
                f"SLICOT {name} failed at gamma = {gamma:.6g} with INFO = {info}: "
                f"{_SB10AD_INFO.get(info, str(e))}") from e
        except SlycotParameterError as e:
            self.t_solver += time.perf_counter() - t0
            raise NumericalError(f"SLICOT {name} rejected its arguments: {e}") from e
        self.t_solver += time.perf_counter() - t0
        return out, "ok"


_Blocks = namedtuple("_Blocks", "A B1 B2 C1 C2 D11 D12 D21 D22")


