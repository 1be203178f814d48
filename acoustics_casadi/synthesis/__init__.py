"""synthesis: controllers from a plant. The weights ``W_a``, ``W_s``, the generalized plant of
Eq. 20 and its assumptions, H-infinity (the gamma iteration, norms) and LQG, and the registry
of design kinds (:mod:`.designs`: every kind is a plug-in).

>>> import acoustics_casadi as ac
>>> from acoustics_casadi import synthesis
>>> room = ac.rectangle_modal_model(1.40, 1.17, 340.0, 1.21, 3, 0.01,
...                                 {"primary": {"point": [0.0, 0.0]},
...                                  "control": {"point": [1.40, 1.17]}}, {"mic": [1.34, 1.11]})
>>> weights = synthesis.Weights(synthesis.chebyshev1_highpass(3, 380.0, 0.5),
...                             synthesis.butterworth_lowpass(2, 500.0))
>>> gp = synthesis.generalized_plant(ac.modal_plant(room, "primary", "control", "mic"), weights,
...                                  alpha=0.5)
>>> design = synthesis.hinf_synthesis(gp)
>>> bool(design.gamma >= design.gamma_opt > 0)
True
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "chebyshev1_highpass": "acoustics_casadi.synthesis.weights",
    "butterworth_lowpass": "acoustics_casadi.synthesis.weights",
    "Weights": "acoustics_casadi.synthesis.generalized",
    "GeneralizedPlant": "acoustics_casadi.synthesis.generalized",
    "generalized_plant": "acoustics_casadi.synthesis.generalized",
    "check_assumptions": "acoustics_casadi.synthesis.assumptions",
    "hinf_synthesis": "acoustics_casadi.synthesis.hinf",
    "HinfDesign": "acoustics_casadi.synthesis.hinf",
    "hinf_norm": "acoustics_casadi.synthesis.norms",
    "lqg_design": "acoustics_casadi.synthesis.lqg",
    "LQGDesign": "acoustics_casadi.synthesis.lqg",
    "DesignKind": "acoustics_casadi.synthesis.designs",
    "Design": "acoustics_casadi.synthesis.designs",
    "kinds": "acoustics_casadi.synthesis.designs",
    "rate_feedback_controller": "acoustics_casadi.synthesis.designs.rate_feedback",
})
