"""acoustics_casadi: model-based active feedback control of sound fields.

Finite-element models of the acoustic wave equation (CasADi element kernels, scipy.sparse
assembly), room modes, reduced state-space plants, the total acoustic energy as an output,
H-infinity and LQG controllers, truth models, closed loops, impulse responses and energy spectra.

The names a user composes are importable from the package itself (``import acoustics_casadi as
ac``); each subpackage is a face of its layer with its own ``__all__`` and a workflow in its
docstring: ``core`` (errors, checks, the frequency-response engine), ``fem`` (meshes, assembly,
the FEM model), ``modal`` (eigensolvers, modes, modal and truth models), ``plant`` (the plant
type, transducers), ``synthesis`` (weights, the generalized plant, H-infinity, LQG, the design
kinds), ``analysis`` (loops, spectra, time responses, the small-gain check), ``implement`` (the
DSP controller), ``config`` (model files), ``persistence`` (typed results), ``presentation``
(figures, reports), ``run`` (the ``run`` job), ``studies`` (the robustness study) and ``cli``
(the command line). Every name loads its module on first use
(:func:`acoustics_casadi.core.lazy.lazy_exports`): ``import acoustics_casadi`` imports none of
numpy, scipy, python-control or CasADi.

Examples
--------
The three lowest room modes of a 1.40 m x 1.17 m rectangle against the analytic values
``c/2 sqrt((m/lx)^2 + (n/ly)^2)``:

>>> import numpy as np
>>> import acoustics_casadi as ac
>>> fem = ac.AcousticFEM(ac.Mesh.rectangle(1.40, 1.17, 24, 20), c=340.0, rho=1.21)
>>> modes = ac.room_modes(fem, 3)
>>> analytic = [340 / 2 / 1.40, 340 / 2 / 1.17, 340 / 2 * np.hypot(1 / 1.40, 1 / 1.17)]
>>> bool(np.allclose(modes.frequencies_hz, analytic, rtol=0.01))
True

A reduced model, the paper's generalized plant (Eq. 20) and an H-infinity controller:

>>> fem = ac.AcousticFEM(ac.Mesh.rectangle(1.40, 1.17, 24, 20), c=340.0, rho=1.21,
...                      sources={"primary": {"point": [0.0, 0.0]},
...                               "control": {"point": [1.40, 1.17]}},
...                      sensors={"mic": [1.34, 1.11]})
>>> nominal = ac.modal_plant(ac.modal_model(fem, 7, zeta=0.01), "primary", "control", "mic")
>>> weights = ac.Weights(ac.chebyshev1_highpass(3, 380.0, 0.5), ac.butterworth_lowpass(2, 500.0))
>>> gp = ac.generalized_plant(nominal, weights, alpha=0.5)
>>> design = ac.hinf_synthesis(gp)
>>> bool(np.all(ac.close_loop(nominal, design.controller).poles().real < 0))
True

A 6.5-inch woofer from its Thiele-Small parameters: free-air resonance ``1 / (2 pi sqrt(Mms Cms))``:

>>> spk = ac.Loudspeaker(Re=5.6, Le=0.5e-3, Bl=6.5, Mms=0.015, Cms=1.0e-3, Rms=1.0, Sd=0.0132)
>>> round(spk.fs_hz, 1)
41.1
"""

from acoustics_casadi.core.lazy import lazy_exports

__getattr__, __dir__, __all__ = lazy_exports(__name__, {
    "__version__": "acoustics_casadi.core.version",
    # errors
    "AcousticsError": "acoustics_casadi.core.errors",
    "InputError": "acoustics_casadi.core.errors",
    "NumericalError": "acoustics_casadi.core.errors",
    # physics
    "Mesh": "acoustics_casadi.fem.mesh",
    "AcousticFEM": "acoustics_casadi.fem.model",
    "ModalModel": "acoustics_casadi.modal.model",
    "room_modes": "acoustics_casadi.modal.modes",
    "modal_model": "acoustics_casadi.modal.modes",
    "rectangle_modal_model": "acoustics_casadi.modal.truth",
    "box_modal_model": "acoustics_casadi.modal.truth",
    # the plant
    "Plant": "acoustics_casadi.plant.plant",
    "Signal": "acoustics_casadi.plant.signals",
    "modal_plant": "acoustics_casadi.plant.modal",
    "Loudspeaker": "acoustics_casadi.plant.transducer_models",
    "Microphone": "acoustics_casadi.plant.transducer_models",
    "transducer_plant": "acoustics_casadi.plant.transducers",
    # control
    "chebyshev1_highpass": "acoustics_casadi.synthesis.weights",
    "butterworth_lowpass": "acoustics_casadi.synthesis.weights",
    "Weights": "acoustics_casadi.synthesis.generalized",
    "GeneralizedPlant": "acoustics_casadi.synthesis.generalized",
    "generalized_plant": "acoustics_casadi.synthesis.generalized",
    "check_assumptions": "acoustics_casadi.synthesis.assumptions",
    "hinf_synthesis": "acoustics_casadi.synthesis.hinf",
    "hinf_norm": "acoustics_casadi.synthesis.norms",
    "lqg_design": "acoustics_casadi.synthesis.lqg",
    "DesignKind": "acoustics_casadi.synthesis.designs",
    "Design": "acoustics_casadi.synthesis.designs",
    "design_kinds": "acoustics_casadi.synthesis.designs:kinds",
    "rate_feedback_controller": "acoustics_casadi.synthesis.designs.rate_feedback",
    # analysis
    "ClosedLoop": "acoustics_casadi.analysis.loops",
    "open_loop": "acoustics_casadi.analysis.loops",
    "close_loop": "acoustics_casadi.analysis.loops",
    "energy_spectrum": "acoustics_casadi.analysis.spectra",
    "impulse_energy": "acoustics_casadi.analysis.timeresponse",
    "impulse_energies": "acoustics_casadi.analysis.timeresponse",
    "shaped_actuator_weight": "acoustics_casadi.analysis.small_gain",
    "small_gain_check": "acoustics_casadi.analysis.small_gain",
    # the DSP controller
    "export_design": "acoustics_casadi.implement.export",
    # model files, the run job and the robustness study
    "ModelConfig": "acoustics_casadi.config.schema",
    "load_model": "acoustics_casadi.config.loading",
    "RunResult": "acoustics_casadi.persistence.results",
    "run_model": "acoustics_casadi.run.pipeline",
    "compute_run": "acoustics_casadi.run.pipeline",
    "run_robustness": "acoustics_casadi.studies.robustness",
    "compute_robustness": "acoustics_casadi.studies.robustness",
})
