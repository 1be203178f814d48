"""The paper2d design objects shared by ``bench_export.py`` and ``dsp_tables.py`` (no output).

From the model file, as a run builds them: FEM, the nominal modes, the generalized plant of the
default alpha (the model's ``default_alpha`` or its largest alpha) and the 51-mode truth model.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def paper2d(model=ROOT / "models" / "paper2d.toml"):
    """``(cfg, gp, truth)`` of the model's default H-infinity design."""
    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.fem.model import AcousticFEM
    from acoustics_casadi.modal.modes import modal_model
    from acoustics_casadi.modal.truth import truth_from_config
    from acoustics_casadi.synthesis import weights
    from acoustics_casadi.synthesis.generalized import generalized_plant

    cfg = load_model(model)
    nominal = modal_model(AcousticFEM.from_config(cfg), cfg.nominal.n_modes,
                          cfg.damping.modal_ratio)
    alpha = getattr(cfg.hinf, "default_alpha", None) or max(cfg.hinf.alphas)
    gp = generalized_plant(nominal, cfg.control_sources[0], cfg.sensor_names[0],
                           weights.from_config(cfg.weights.actuator),
                           weights.from_config(cfg.weights.performance), alpha)
    return cfg, gp, truth_from_config(cfg)
