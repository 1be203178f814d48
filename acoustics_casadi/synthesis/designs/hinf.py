"""The H-infinity design kind: the generalized plant of Eq. 20 at each ``[hinf] alphas`` and the
central controller of :func:`acoustics_casadi.synthesis.hinf.hinf_synthesis`."""

from __future__ import annotations

from acoustics_casadi.synthesis.designs import DesignKind, register
from acoustics_casadi.synthesis.generalized import generalized_plant
from acoustics_casadi.synthesis.hinf import hinf_synthesis

__all__ = ["KIND"]


def _synthesize(plant, weights, table, alpha):
    gp = generalized_plant(plant, weights, alpha)
    d = hinf_synthesis(gp, rtol=table.gamma_rtol, suboptimal=table.suboptimal)
    return d.controller, gp, float(d.gamma)


def _points(table) -> list:
    return [float(a) for a in (table.alphas or ())]


#: H-infinity, one design per alpha (a family drawn in the viridis map, dark: small alpha).
KIND = register(DesignKind(name="hinf", title="H∞", synthesize=_synthesize, points=_points,
                           parameter="alpha", symbol="α", colormap="viridis",
                           needs_weights=True, paper_impulse="Fig. 10",
                           paper_spectra="Figs. 11-13"))
