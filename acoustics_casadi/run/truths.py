"""The truth kinds of a run: what the designs are judged against, and the stages that judge them.

Nothing above the designs switches on the truth's kind: :func:`truth_kind` gives the object of
``[truth] kind`` from :data:`TRUTH_KINDS`, and the run asks it

* :meth:`~TruthKind.build`: the truth (a modal model, or the measured room);
* :meth:`~TruthKind.plants`: the nominal and the truth plant the designs and loops use;
* :meth:`~TruthKind.evaluate`: the stages after the synthesis, from a :class:`Designed` run to
  the run's data (a model: ``simulation``, ``spectra``, ``leaks``, ``comparison``; measured
  data: ``verification``);
* :meth:`~TruthKind.write`: the results folder.
"""

from __future__ import annotations

from dataclasses import dataclass

from acoustics_casadi.run.build import build_truth
from acoustics_casadi.run.plants import build_plant, build_plants, build_transducers
from acoustics_casadi.run.settings import run_settings

__all__ = ["Designed", "TruthKind", "ModelTruth", "MeasuredTruth", "TRUTH_KINDS", "truth_kind"]


@dataclass
class Designed:
    """A run up to its designs: what every truth kind's evaluation starts from.

    Attributes
    ----------
    cfg : ModelConfig
    progress : Progress
    transducers : Transducers
    nominal : ModalModel
    truth : object
        What :meth:`TruthKind.build` made.
    plants : (Plant, object)
        Nominal and truth plant.
    requests : list of DesignRequest
    designs : list of Design
    weights : Weights or None
    weight_fit : dict or None
    fem, modes : object
    dim : int
    compare : bool or None
    """

    cfg: object
    progress: object
    transducers: object
    nominal: object
    truth: object
    plants: tuple
    requests: list
    designs: list
    weights: object
    weight_fit: dict | None
    fem: object
    modes: object
    dim: int
    compare: bool | None = None


class TruthKind:
    """The interface of a truth kind (see the module docstring)."""

    name = ""
    #: Whether a run draws its set-up figures while it evaluates (:mod:`acoustics_casadi.run.early_figures`).
    early_figures = False

    def build(self, cfg, measurements=None):
        raise NotImplementedError

    def plants(self, cfg, nominal, truth, fem=None) -> tuple:
        raise NotImplementedError

    def evaluate(self, ctx: Designed):
        raise NotImplementedError

    def write(self, run, out_dir, setup=None, **kwargs):
        """The results folder; ``setup``: the set-up figures' job started early, if any."""
        raise NotImplementedError


class ModelTruth(TruthKind):
    """A truth model (analytic or a finer FEM): closed loops, ``E(t)``, spectra, leaks."""

    name = "model"
    early_figures = True

    def build(self, cfg, measurements=None):
        return build_truth(cfg)

    def plants(self, cfg, nominal, truth, fem=None) -> tuple:
        return build_plants(cfg, nominal, truth, fem)

    def evaluate(self, ctx: Designed):
        from acoustics_casadi.run import pipeline      # the pipeline imports this registry
        return pipeline.evaluate_with_model(ctx)

    def write(self, run, out_dir, setup=None, **kwargs):
        from acoustics_casadi.run import pipeline
        return pipeline.write_outputs(run, out_dir, setup=setup, **kwargs)


class MeasuredTruth(TruthKind):
    """Measured responses: every design verified on the data (:mod:`acoustics_casadi.run.measured`)."""

    name = "measured"

    def build(self, cfg, measurements=None):
        from acoustics_casadi.run.measured import load_measurement_set, measured_plant  # deferred: a model's run does not load the measured room's modules

        data = measurements if measurements is not None else load_measurement_set(cfg)
        return measured_plant(cfg, data)

    def plants(self, cfg, nominal, truth, fem=None) -> tuple:
        return build_plant(cfg, nominal, build_transducers(cfg, fem), design=True), truth

    def evaluate(self, ctx: Designed):
        from acoustics_casadi.run.measured import evaluate_measured  # deferred: as in build

        return evaluate_measured(ctx, run_settings(ctx.cfg))

    def write(self, run, out_dir, setup=None, **kwargs):
        from acoustics_casadi.run.measured import write_measured_outputs  # deferred: as in build

        return write_measured_outputs(run, out_dir, **kwargs)      # no early figures (setup)


#: ``[truth] kind`` -> its truth kind.
TRUTH_KINDS = {"analytic": ModelTruth(), "fem": ModelTruth(), "measured": MeasuredTruth()}


def truth_kind(cfg) -> TruthKind:
    """The truth kind of a model file (``cfg.truth.kind``)."""
    return TRUTH_KINDS[cfg.truth.kind]
