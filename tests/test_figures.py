"""The figures of a run (issue 12): symbols, units, dB references, formats, resolution, colours,
the set-up figures, report.md and report.html.

The SVG files keep their text as text (``svg.fonttype = none``), so what a figure says is read
back from them.
"""

import json
import re

import pytest
from PIL import Image

from acoustics_casadi.run.pipeline import run_model
from helpers import load_edited


@pytest.fixture(scope="module")
def fig_run(tmp_path_factory):
    cfg = load_edited("paper2d", set={"hinf.alphas": [0.25, 0.5], "simulation.duration_s": 0.3,
                                      "simulation.n_samples": 600},
                      add={"report": {"formats": ["png", "pdf", "svg"]}})
    out = tmp_path_factory.mktemp("fig") / "paper2d"
    run_model(cfg, out, quiet=True)
    return out, json.loads((out / "results.json").read_text())


def _svg(out, stem):
    return (out / f"{stem}.svg").read_text(encoding="utf-8")


def test_every_figure_in_every_format_at_200_dpi(fig_run):
    out, res = fig_run
    pngs = sorted(f for f in res["files"]["figures"] if f.endswith(".png"))
    assert {"impulse_hinf.png", "impulse_all.png", "spectra_hinf.png", "spectrum_lqg.png",
            "pressure_hinf_alpha0.5.png", "geometry.png", "mode_shapes.png", "frequencies.png",
            "controllers.png"} <= set(pngs)
    for png in pngs:
        stem = png[:-4]
        assert {f"{stem}.pdf", f"{stem}.svg"} <= set(res["files"]["figures"])
        assert (out / f"{stem}.pdf").read_bytes()[:5] == b"%PDF-"
        with Image.open(out / png) as im:
            assert im.info["dpi"] == pytest.approx((200, 200), abs=0.01)
            assert min(im.size) >= 600                      # at least 3 inches at 200 dpi
    on_disk = {p.name for p in out.iterdir() if p.suffix in (".png", ".pdf", ".svg")}
    assert on_disk == set(res["files"]["figures"])


def test_symbols_units_and_references_are_written_out(fig_run):
    out, _ = fig_run
    spec = _svg(out, "spectrum_hinf_alpha0.5")
    assert "H∞, α = 0.5" in spec and "alpha" not in spec and "H-inf" not in spec
    assert "dB re 1 J·s²/m" in spec                          # 2-D: per metre of depth
    assert "truth-model mode number" in spec                 # modes on the secondary axis
    imp = _svg(out, "impulse_hinf")
    assert "dB re the open-room peak" in imp and "J/m" in imp and "−60 dB" in imp
    assert "H∞, α = 0.25" in imp and "H∞, α = 0.5" in imp   # every α on one impulse plot
    both = _svg(out, "spectra_hinf")
    assert "H∞, α = 0.25" in both and "H∞, α = 0.5" in both  # every α on one spectrum plot
    assert "dB re 1 (Pa·s)²" in _svg(out, "pressure_lqg")
    ctrl = _svg(out, "controllers")
    assert "1/|W_a|" in ctrl and "truth model" in ctrl
    assert "|K|, H∞ α = 0.25" in ctrl and "|K|, H∞ α = 0.5" in ctrl


def test_a_controller_has_one_colour_in_every_figure(fig_run):
    out, res = fig_run
    colors = {c["name"]: c["color"] for c in res["controllers"]}
    assert len(set(colors.values())) == len(colors)
    for name in ("hinf_alpha0.25", "hinf_alpha0.5"):
        hexcol = colors[name].lower()
        for stem in ("impulse_hinf", "spectra_hinf", f"spectrum_{name}", "controllers"):
            assert hexcol in _svg(out, stem).lower(), (name, stem)
    # two α, two different colours, and neither is the open room's black
    assert colors["hinf_alpha0.25"] != colors["hinf_alpha0.5"] != "#000000"


def test_report_embeds_every_png_and_report_html_is_listed(fig_run):
    out, res = fig_run
    md = (out / "report.md").read_text()
    for f in res["files"]["figures"]:
        if f.endswith(".png"):
            assert f"]({f})" in md
    assert res["files"]["html"] == "report.html"
    html = (out / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= len([f for f in res["files"]["figures"]
                                                         if f.endswith(".png")])
    assert "Largest increase over the open room" in md and "below mode 1" in md
    assert re.search(r"\| hinf_alpha0\.5 \| pressure at mic \| \+9\.\d\d @ 8\d\.\d Hz", md)
