"""The tables of a model file about what a run reports and exports: ``[report]``, ``[implementation]``.

``[report]`` sets the warning threshold and the figure formats; ``[implementation]`` (optional)
makes ``run`` also export one controller for a DSP into ``<out>/implementation/``
(:func:`acoustics_casadi.implement.export.export_design`).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BeforeValidator, Field, model_validator

from acoustics_casadi.config.base import Number, Table, _f, _tupled
from acoustics_casadi.config.errors import FieldError

__all__ = ["ReportConfig", "ImplementationConfig", "FIGURE_FORMATS", "ROUTES"]

FIGURE_FORMATS = ("png", "pdf", "svg")
ROUTES = ("discretise", "design-discrete")


class ReportConfig(Table):
    max_increase_db: Number = _f(3.0, doc="a warning when a controller raises the energy, or the "
                                          "pressure at a microphone, by more than this over the "
                                          "open room at any frequency of the band", unit="dB",
                                 gt=0, range=(0.01, 100.0))
    formats: Annotated[tuple[Literal[FIGURE_FORMATS], ...],
                       BeforeValidator(_tupled), Field(min_length=1)] = _f(
        ("png",), doc="figure files: PNG (200 dpi, always written) plus any of pdf, svg")
    figures: Literal["all", "paper"] = _f("all", doc="all: the paper's figures and the set-up "
                                                     "figures (geometry, mode shapes, frequencies, "
                                                     "controllers); paper: the paper's only")

    @model_validator(mode="after")
    def _png_and_unique(self):
        if len(set(self.formats)) != len(self.formats):
            raise FieldError(("formats",), f"formats {list(self.formats)} names a format twice")
        if "png" not in self.formats:
            raise FieldError(("formats",), f"formats {list(self.formats)} lacks \"png\": the "
                                           f"report embeds the PNG files; add it")
        return self


class ImplementationConfig(Table):
    fs_hz: Number = _f(doc="sample rate of the DSP (at least twice the highest nominal mode and "
                           "twice W_s's cut-off)", unit="Hz", gt=0, range=(10.0, 1e7))
    latency_samples: int = _f(1, doc="loop delay: the output computed from microphone sample k "
                                     "reaches the loudspeaker's hold at sample k + latency",
                              unit="samples", ge=0, range=(0, 1000))
    order: int | None = _f(None, doc="controller order after balanced truncation (default: the "
                                     "full order; not with auto_order)", ge=1, range=(1, 1000))

    auto_order: bool = _f(False, doc="the lowest order keeping mode 1 within 0.5 dB and the "
                                     "increase above mode 8 within +0.5 dB of the full order")
    route: Literal[ROUTES] = _f("discretise", doc="discretise: continuous design with a Pade "
                                                  "delay, then Tustin; design-discrete: "
                                                  "discrete-time H-infinity design")
    controller: str | None = _f(None, doc="the H-infinity controller to export, e.g. "
                                          "\"hinf_alpha0.5\" (default: the [hinf] default_alpha "
                                          "design)", min_length=1)

    @model_validator(mode="after")
    def _order_or_auto(self):
        if self.order is not None and self.auto_order:
            raise FieldError(("auto_order",), "give either order or auto_order = true, not both")
        return self
