"""The errors of :mod:`acoustics_casadi.synthesis`: one class for the subpackage and the few a
user catches on purpose.

:class:`SynthesisError` is bad input to a synthesis: a weighting filter or fit, an LQG noise
model, a generalized plant (an :class:`~acoustics_casadi.core.errors.InputError`, so also a
``ValueError``). A solver that fails on well-formed input (SLICOT, a Riccati solve) raises
:class:`~acoustics_casadi.core.errors.NumericalError`.
"""

from __future__ import annotations

from acoustics_casadi.core.errors import InputError

__all__ = ["SynthesisError", "AssumptionError", "HinfInfeasibleError"]


class SynthesisError(InputError):
    """Weights, a noise model, data to fit or a generalized plant a synthesis cannot use."""


class AssumptionError(SynthesisError):
    """A standard H-infinity assumption fails; the message says which and how to fix it."""


class HinfInfeasibleError(SynthesisError):
    """No controller reaches the requested gamma; ``.best_gamma`` is the lowest feasible one found
    (or None)."""

    def __init__(self, msg, best_gamma=None):
        super().__init__(msg)
        self.best_gamma = best_gamma
