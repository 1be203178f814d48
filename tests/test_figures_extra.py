"""The set-up and design figures (presentation/figures_extra.py) and the figure conventions (presentation/style.py).

The figures are inspected as matplotlib objects, not as pixels: the plotted data against values
computed independently (the analytic nodal line of a rectangle's first mode, the sensitivity of a
loop from python-control's own interconnection), the axis labels with their units and dB
references, the symbols, and labels of the mode axis that never overlap.
"""

from __future__ import annotations

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")

import control  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402

from acoustics_casadi.fem.mesh import Mesh  # noqa: E402
from acoustics_casadi.modal.truth import rectangle_modal_model  # noqa: E402
from acoustics_casadi.plant.modal import modal_plant  # noqa: E402
from acoustics_casadi.presentation import figures_extra as fx  # noqa: E402
from acoustics_casadi.presentation import style  # noqa: E402
from acoustics_casadi.synthesis import weights  # noqa: E402

LX, LY = 1.40, 1.17
SOURCES = {"primary": {"role": "primary", "box": [[0.0, 0.1167], [0.0, 0.117]]},
           "control": {"role": "control", "box": [[1.2833, 1.40], [1.053, 1.17]]}}
SENSORS = {"mic": [1.3417, 1.1115]}


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def mesh():
    return Mesh.rectangle(LX, LY, 24, 20)


def _labels(fig):
    return [t.get_text() for ax in fig.axes for t in (ax.xaxis.label, ax.yaxis.label)]


# ----------------------------------------------------------------------------- style
def test_symbols_and_units():
    from acoustics_casadi.synthesis.designs import kind

    assert kind("hinf").label(0.5) == "H∞, α = 0.5"
    assert kind("lqg").label(None) == "LQG"
    assert style.energy_unit(2) == "J/m" and style.energy_unit(3) == "J"
    assert style.db_label("E(t)", "1 J/m") == "E(t) (dB re 1 J/m)"
    with pytest.raises(ValueError):
        style.energy_unit(1)


def test_controller_colours_distinct_and_stable():
    """A family's colours are distinct, ordered by the design point whatever the order of the
    designs, and none is the open room's black."""
    from matplotlib.colors import to_rgb

    from acoustics_casadi.run.summary import design_colors
    from acoustics_casadi.synthesis.designs import Design, kind

    hinf, lqg = kind("hinf"), kind("lqg")
    ds = [Design(hinf.design_name(a), hinf, a, None) for a in (0.5, 0.1, 0.25)]
    ds.append(Design("lqg", lqg, None, None))
    c1, c2 = design_colors(ds), design_colors(list(reversed(ds)))
    assert c1 == c2                                         # independent of the order given
    assert len(set(c1.values())) == len(c1) == 4            # 3 H-inf + LQG
    assert c1["lqg"] == lqg.color
    dark = [sum(to_rgb(c)) for c in c1.values()]
    assert min(dark) > 3 * 0.15                             # none close to black


def _luminance(colour):
    from matplotlib.colors import to_rgb

    c = np.array(to_rgb(colour))
    c = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    return float(c @ [0.2126, 0.7152, 0.0722])


@pytest.mark.parametrize("n", [1, 2, 3, 6])
def test_no_controller_colour_looks_like_the_black_open_room(n):
    from acoustics_casadi.synthesis.designs import kinds

    for k in kinds():
        for colour in k.colors(n):
            # WCAG contrast ratio against black (1 = black itself); 3 tells lines apart at a glance
            assert (_luminance(colour) + 0.05) / 0.05 >= 3.0, (k.name, colour)


def test_save_figure_formats_and_dpi(tmp_path):
    import matplotlib.image as mpimg

    fig, ax = plt.subplots(figsize=(4.0, 3.0))
    ax.plot([0, 1], [0, 1])
    paths = style.save_figure(fig, tmp_path / "f.png", ["png", "pdf", "svg"])
    assert [p.name for p in paths] == ["f.png", "f.pdf", "f.svg"]
    assert paths[1].read_bytes()[:5] == b"%PDF-" and b"<svg" in paths[2].read_bytes()[:2000]
    h, w = mpimg.imread(paths[0]).shape[:2]
    # 200 dpi: a 4 x 3 inch figure is 800 x 600 pixels less the trimmed margins
    assert 0.85 * 800 <= w <= 800 and 0.85 * 600 <= h <= 600
    with pytest.raises(ValueError, match="unknown figure format"):
        style.save_figure(plt.figure(), tmp_path / "g", ["jpg"])


@pytest.mark.parametrize("xscale", ["linear", "log"])
def test_mode_axis_labels_never_overlap(xscale):
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.set_xscale(xscale)
    ax.set_xlim(20, 1000)
    modes = np.sort(np.concatenate([np.linspace(100, 1000, 60), [101, 102, 103]]))
    fig.tight_layout()
    sec = style.mode_axis(ax, modes, min_gap_pt=11.0)
    fig.canvas.draw()
    major = np.asarray(sec.get_xticks())
    minor = np.asarray(sec.xaxis.get_minorticklocs())
    assert np.allclose(np.sort(np.concatenate([major, minor])), modes)    # every mode a tick
    labels = [t.get_text() for t in sec.get_xticklabels()]
    numbers = np.searchsorted(modes, major) + 1
    assert [s.strip() for s in labels] == [str(n) for n in numbers]   # mode numbers, not tick indices
    one_row = style.mode_axis(ax, modes, min_gap_pt=11.0, rows=1)
    assert len(major) > len(one_row.get_xticks())           # the second row numbers more modes
    # the rendered labels (their visible line) do not intersect, in either row
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    boxes = []
    for t in sec.get_xticklabels():
        b = t.get_window_extent(r)
        lines = t.get_text().count("\n") + 1
        boxes.append((b.x0, b.x1, b.y1 - b.height / lines, b.y1))      # the top line holds the digits
    for i, (a0, a1, ay0, ay1) in enumerate(boxes):
        for b0, b1, by0, by1 in boxes[i + 1:]:
            assert a1 <= b0 + 0.5 or b1 <= a0 + 0.5 or ay1 <= by0 + 0.5 or by1 <= ay0 + 0.5


# ----------------------------------------------------------------------------- figures
def test_geometry_2d(mesh):
    walls = {"ymax": 2075.0}
    fig = fx.geometry_figure(mesh, SOURCES, SENSORS, walls=walls)
    ax = fig.axes[0]
    assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    polys = [c for c in ax.collections if isinstance(c, PolyCollection)]
    n_cells = sorted(len(p.get_paths()) for p in polys)
    assert n_cells == sorted(len(mesh.cells_in_box(s["box"])) for s in SOURCES.values())
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert "wall 'ymax': z = 2075 Pa·s/m" in legend
    assert "control: loudspeaker" in legend and "primary: primary source" in legend
    assert "microphone" in legend
    mic = [l for l in ax.lines if l.get_marker() == "o"][0]
    assert np.allclose(np.column_stack(mic.get_data()), [SENSORS["mic"]])


def test_geometry_3d_three_views():
    m = Mesh.box(1.0, 0.8, 0.6, 5, 4, 3)
    src = {"p": {"role": "primary", "point": [0.1, 0.1, 0.1]}, "c": {"role": "control", "box": [[0.8, 1], [0.6, 0.8], [0.4, 0.6]]}}
    fig = fx.geometry_figure(m, src, {"mic": [0.9, 0.7, 0.5]})
    assert len(fig.axes) == 3
    assert [(a.get_xlabel(), a.get_ylabel()) for a in fig.axes] == [("x (m)", "y (m)"), ("x (m)", "z (m)"),
                                                                     ("y (m)", "z (m)")]


def test_mode_shapes_nodal_line_of_the_first_rectangle_mode(mesh):
    x, y = mesh.points.T
    # analytic shapes of the rigid rectangle: cos(m pi x / lx) cos(n pi y / ly)
    idx = [(1, 0), (0, 1), (1, 1), (2, 0), (0, 2), (2, 1)]
    shapes = np.column_stack([np.cos(m * np.pi * x / LX) * np.cos(n * np.pi * y / LY) for m, n in idx])
    f = np.array([340 / 2 * np.hypot(m / LX, n / LY) for m, n in idx])
    fig = fx.mode_shapes_figure(mesh, shapes, f)
    panels = [a for a in fig.axes if a.get_title().startswith("mode")]
    assert len(panels) == 6
    assert panels[0].get_title() == f"mode 1: {f[0]:.1f} Hz"
    assert all(a.get_xlabel() == "x (m)" for a in panels)
    # the black zero contour of mode (1, 0) is the line x = lx / 2
    zero = [c for c in panels[0].collections if hasattr(c, "levels") and list(c.levels) == [0.0]][0]
    verts = np.vstack([p.vertices for p in zero.get_paths() if len(p.vertices)])
    assert np.allclose(verts[:, 0], LX / 2, atol=1e-9)
    assert np.ptp(verts[:, 1]) == pytest.approx(LY, rel=1e-9)
    cbar = [a for a in fig.axes if a not in panels][0]
    assert "normalised" in cbar.get_ylabel()
    with pytest.raises(ValueError, match="n_nodes"):
        fx.mode_shapes_figure(mesh, shapes[:-1], f)


def test_frequencies_figure_data():
    fn = np.array([121.4, 145.3, 189.6])
    ft = np.array([121.0, 145.0, 189.0, 240.0, 260.0])
    fig = fx.frequencies_figure(fn, ft)
    top, bottom = fig.axes
    assert top.get_ylabel() == "natural frequency f (Hz)" and bottom.get_xlabel() == "mode number"
    rel = bottom.lines[-1].get_ydata()
    assert np.allclose(rel, 100 * (fn / ft[:3] - 1))
    assert "(%)" in bottom.get_ylabel()


@pytest.fixture(scope="module")
def loop():
    srcs = {k: v["box"] for k, v in SOURCES.items()}
    truth = rectangle_modal_model(LX, LY, 340.0, 1.21, 20, 0.01, srcs, SENSORS)
    # a small stable dynamic controller (u = K y): a first-order low-pass, negative gain
    K = control.ss([[-2 * np.pi * 200.0]], [[1.0]], [[-2 * np.pi * 200.0 * 1e-3]], [[0.0]])
    W_a = weights.chebyshev1_highpass(3, 380.0, 0.5)
    return truth, K, W_a


def test_loop_responses_against_python_control(loop):
    truth, K, W_a = loop
    f = np.geomspace(20, 1000, 400)
    r = fx.loop_responses(modal_plant(truth, "primary", "control", "mic"), K, W_a, f)
    A, B, Cp, _ = truth.state_matrices()
    G = control.ss(A, B[:, [1]], Cp, 0)
    S_ref = control.feedback(control.ss([], [], [], [[1.0]]), G * K, sign=1)  # 1 / (1 - G K)
    w = 2 * np.pi * f
    assert np.allclose(r["S"], np.abs(S_ref(1j * w)).ravel(), rtol=1e-8)
    assert np.allclose(r["K"], np.abs(K(1j * w)).ravel(), rtol=1e-10)
    assert np.allclose(r["inv_Wa"], 1 / np.abs(W_a(1j * w)).ravel(), rtol=1e-10)
    assert np.allclose(r["G"], np.abs(G(1j * w)).ravel(), rtol=1e-8)


def test_controller_figure_labels(loop):
    truth, K, W_a = loop
    f = np.geomspace(20, 1000, 400)
    r = fx.loop_responses(modal_plant(truth, "primary", "control", "mic"), K, W_a, f)
    fig = fx.controller_figure(r, 0.5, truth_hz=truth.frequencies_hz, nominal_hz=truth.frequencies_hz[:7])
    ax1, ax2 = fig.axes[:2]
    assert ax1.get_ylabel() == "|K(j2πf)| (dB re 1 1/(Pa·s))"
    assert ax2.get_ylabel() == "sensitivity |S(j2πf)| (dB re 1)"
    assert ax2.get_xlabel() == "frequency f (Hz)"
    assert "H∞" in fig._suptitle.get_text() and "α = 0.5" in fig._suptitle.get_text()
    legend = [t.get_text() for t in ax1.get_legend().get_texts()]
    assert "1/|W_a| (actuator weight)" in legend and "|K, H∞ α = 0.5|" in legend
    assert np.allclose(ax2.lines[0].get_ydata(), 20 * np.log10(r["S"]))
    sec = [c for c in ax1.child_axes][0]
    assert sec.get_xlabel() == "truth mode number"
    # one figure object reused for the next controller
    fig2 = fx.controller_figure(r, 1.0, fig=fig)
    assert fig2 is fig and "α = 1" in fig._suptitle.get_text() and len(fig.axes) == 2


def test_spectrum_legend_and_box_beside_the_curves_and_band_edges_numbered(tmp_path):
    """The legend and the metrics box of a spectrum sit in the right margin, so no curve is
    under them, and the mode axis numbers the band's edges (truth modes 7 and 8 of paper2d,
    which on the log axis crowd modes 5 and 6 out of their row)."""
    from acoustics_casadi.presentation import figures as fg

    truth_hz = [121.4, 145.3, 189.4, 242.9, 283.0, 290.6, 314.9, 364.3, 378.7, 392.2]
    f = np.linspace(1.0, 1000.0, 4000)
    curves = [fg.Curve("open room", -20 - 0.01 * f, "k"), fg.Curve("H∞", -25 - 0.01 * f, "C0")]
    writer = fg.FigureWriter()
    writer.spectrum(tmp_path / "s", f, curves, truth_hz=truth_hz, box="mode 1: 5 dB less",
                    f_lines=fg.band_lines(truth_hz, 7))
    fig = writer._layouts._last["spectrum"][1]
    ax = fig.axes[0]
    fig.canvas.draw()
    inside = ax.get_window_extent()
    assert ax.get_legend().get_window_extent().x0 > inside.x1
    box = [t for t in ax.texts if t.get_text().startswith("mode 1")][0]
    assert box.get_window_extent().x0 > inside.x1
    sec = ax.child_axes[0]                           # the mode axis
    numbers = [t.get_text().strip() for t in sec.xaxis.get_majorticklabels()]
    assert {"7", "8"} <= set(numbers)
