"""The LQG design kind (the paper's comparison): :func:`acoustics_casadi.synthesis.lqg.lqg_design`
with the energy weight and the H-infinity design's noise model, ``[lqg]``."""

from __future__ import annotations

from acoustics_casadi.synthesis.designs import DesignKind, register
from acoustics_casadi.synthesis.lqg import lqg_design

__all__ = ["KIND"]


def _synthesize(plant, weights, table, value):
    d = lqg_design(plant, table.control_weight, table.process_noise, table.sensor_noise)
    return d.controller, None, None


#: LQG, one design.
KIND = register(DesignKind(name="lqg", title="LQG", synthesize=_synthesize,
                           points=lambda table: [None], color="#d62728",
                           paper_spectra="Fig. 14",
                           settings=("control_weight", "process_noise", "sensor_noise")))
