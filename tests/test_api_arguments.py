"""The Python API's argument checks: a number given as a string, a bool, NaN or a negative number
is refused at the public entry point with a TypeError or ValueError that is an error of this
package (InputError) and names the argument; nothing is converted silently, no raw numpy error.
"""

import functools
import math

import numpy as np
import pytest

from acoustics_casadi.core.errors import InputError
from acoustics_casadi.fem import geometry
from acoustics_casadi.fem.mesh import Mesh
from acoustics_casadi.fem.model import AcousticFEM
from acoustics_casadi.modal.model import ModalModel
from acoustics_casadi.modal.modes import modal_model, room_modes
from acoustics_casadi.modal.truth import box_modal_model, cuboid_modes, rectangle_modal_model
from acoustics_casadi.plant.energy import energy_expression
from acoustics_casadi.plant.modal import modal_plant
from acoustics_casadi.synthesis import weights
from acoustics_casadi.synthesis.lqg import lqg_design

SQUARE = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
SOURCES = {"primary": {"box": [[0.0, 0.2], [0.0, 0.2]]}, "control": {"box": [[0.8, 1.0], [0.8, 1.0]]}}
SENSORS = {"mic": [0.9, 0.9]}


@functools.lru_cache(maxsize=None)
def _mesh():
    return Mesh.rectangle(1.0, 0.8, 10, 8)


@functools.lru_cache(maxsize=None)
def _fem():
    return AcousticFEM(_mesh())


@functools.lru_cache(maxsize=None)
def _nominal():
    return rectangle_modal_model(1.0, 1.0, 340.0, 1.21, 4, 0.01, SOURCES, SENSORS)


@functools.lru_cache(maxsize=None)
def _nominal_plant():
    return modal_plant(_nominal(), controls="control", sensors="mic")


def _modal_model(**kw):
    nom = _nominal()
    args = dict(omega=nom.omega, damping=nom.damping, source_coupling=nom.source_coupling,
                source_names=nom.source_names, sensor_shapes=nom.sensor_shapes,
                sensor_names=nom.sensor_names, rho=nom.rho, c=nom.c)
    return ModalModel(**(args | kw))


def _call(fn, defaults):
    """A factory ``f(**override)`` calling ``fn`` with ``defaults`` updated by the override."""
    return lambda **kw: fn(**(defaults | kw))


# (entry point, call with one argument replaced, argument name, kind of argument)
REAL, INT, RATIO = "real", "int", "ratio"   # ratio: >= 0 (zeta)
ENTRY_POINTS = [
    ("Mesh.rectangle", _call(Mesh.rectangle, dict(lx=1.4, ly=1.17, nx=4, ny=3)), "lx", REAL),
    ("Mesh.rectangle", _call(Mesh.rectangle, dict(lx=1.4, ly=1.17, nx=4, ny=3)), "ly", REAL),
    ("Mesh.rectangle", _call(Mesh.rectangle, dict(lx=1.4, ly=1.17, nx=4, ny=3)), "nx", INT),
    ("Mesh.rectangle", _call(Mesh.rectangle, dict(lx=1.4, ly=1.17, nx=4, ny=3)), "ny", INT),
    ("Mesh.box", _call(Mesh.box, dict(lx=1, ly=1, lz=1, nx=1, ny=1, nz=1)), "lz", REAL),
    ("Mesh.box", _call(Mesh.box, dict(lx=1, ly=1, lz=1, nx=1, ny=1, nz=1)), "nz", INT),
    ("AcousticFEM", _call(lambda **kw: AcousticFEM(_mesh(), **kw), dict(c=340.0, rho=1.21)),
     "c", REAL),
    ("AcousticFEM", _call(lambda **kw: AcousticFEM(_mesh(), **kw), dict(c=340.0, rho=1.21)),
     "rho", REAL),
    ("element_size", _call(geometry.element_size, dict(f_max_hz=500.0, c=343.0)), "f_max_hz",
     REAL),
    ("element_size", _call(geometry.element_size, dict(f_max_hz=500.0, c=343.0)), "c", REAL),
    ("element_size", _call(geometry.element_size, dict(f_max_hz=500.0, elements_per_wavelength=10)),
     "elements_per_wavelength", REAL),
    ("check_resolution", _call(geometry.check_resolution, dict(mesh_h=0.01, f_max_hz=100.0)),
     "mesh_h", REAL),
    ("dispersion_error", _call(geometry.dispersion_error, dict(h=0.1, f_hz=100.0)), "h", REAL),
    ("dispersion_error", _call(geometry.dispersion_error, dict(h=0.1, f_hz=100.0)), "f_hz", REAL),
    ("mesh_polygon", _call(geometry.mesh_polygon, dict(vertices=SQUARE, h=0.2)), "h", REAL),
    ("mesh_polygon", _call(geometry.mesh_polygon, dict(vertices=SQUARE, f_max_hz=300.0)),
     "f_max_hz", REAL),
    ("mesh_polygon", _call(geometry.mesh_polygon, dict(vertices=SQUARE, h=0.2)), "c", REAL),
    ("mesh_extruded_polygon", _call(geometry.mesh_extruded_polygon,
                                    dict(vertices=SQUARE, height=2.5, h=0.5)), "height", REAL),
    ("mesh_box", _call(geometry.mesh_box, dict(lx=1.0, ly=1.0, lz=1.0, h=0.5)), "ly", REAL),
    ("mesh_box", _call(geometry.mesh_box, dict(lx=1.0, ly=1.0, lz=1.0, h=0.5)), "h", REAL),
    ("mesh_file", _call(geometry.mesh_file, dict(path="never-read.msh", f_max_hz=100.0)),
     "f_max_hz", REAL),
    ("mesh_file", _call(geometry.mesh_file, dict(path="never-read.msh")), "c", REAL),
    ("room_modes", _call(lambda **kw: room_modes(_fem(), **kw), dict(n=3)), "n", INT),
    ("modal_model", _call(lambda **kw: modal_model(_fem(), **kw), dict(n=3)), "n", INT),
    ("modal_model", _call(lambda **kw: modal_model(_fem(), **kw), dict(n=3, zeta=0.01)), "zeta",
     RATIO),
    ("ModalModel", _modal_model, "rho", REAL),
    ("ModalModel", _modal_model, "c", REAL),
    ("rectangle_modal_model", _call(rectangle_modal_model, dict(
        lx=1.0, ly=1.0, c=340.0, rho=1.21, n_modes=4, zeta=0.01, sources=SOURCES,
        sensors=SENSORS)), "lx", REAL),
    ("rectangle_modal_model", _call(rectangle_modal_model, dict(
        lx=1.0, ly=1.0, c=340.0, rho=1.21, n_modes=4, zeta=0.01, sources=SOURCES,
        sensors=SENSORS)), "c", REAL),
    ("rectangle_modal_model", _call(rectangle_modal_model, dict(
        lx=1.0, ly=1.0, c=340.0, rho=1.21, n_modes=4, zeta=0.01, sources=SOURCES,
        sensors=SENSORS)), "rho", REAL),
    ("rectangle_modal_model", _call(rectangle_modal_model, dict(
        lx=1.0, ly=1.0, c=340.0, rho=1.21, n_modes=4, zeta=0.01, sources=SOURCES,
        sensors=SENSORS)), "n_modes", INT),
    ("rectangle_modal_model", _call(rectangle_modal_model, dict(
        lx=1.0, ly=1.0, c=340.0, rho=1.21, n_modes=4, zeta=0.01, sources=SOURCES,
        sensors=SENSORS)), "zeta", RATIO),
    ("box_modal_model", _call(box_modal_model, dict(
        lx=1.0, ly=1.0, lz=1.0, c=340.0, rho=1.21, n_modes=4, zeta=0.01,
        sources={"s": {"point": [0.1, 0.1, 0.1]}}, sensors={"m": [0.9, 0.9, 0.9]})), "lz", REAL),
    ("box_modal_model", _call(box_modal_model, dict(
        lx=1.0, ly=1.0, lz=1.0, c=340.0, rho=1.21, n_modes=4, zeta=0.01,
        sources={"s": {"point": [0.1, 0.1, 0.1]}}, sensors={"m": [0.9, 0.9, 0.9]})), "n_modes",
     INT),
    ("cuboid_modes", _call(cuboid_modes, dict(lengths=(1.0, 1.0), c=340.0, n_modes=3)), "c",
     REAL),
    ("cuboid_modes", _call(cuboid_modes, dict(lengths=(1.0, 1.0), c=340.0, n_modes=3)),
     "n_modes", INT),
    ("chebyshev1_highpass", _call(weights.chebyshev1_highpass, dict(
        order=3, cutoff_hz=380.0, ripple_db=0.5)), "order", INT),
    ("chebyshev1_highpass", _call(weights.chebyshev1_highpass, dict(
        order=3, cutoff_hz=380.0, ripple_db=0.5)), "cutoff_hz", REAL),
    ("chebyshev1_highpass", _call(weights.chebyshev1_highpass, dict(
        order=3, cutoff_hz=380.0, ripple_db=0.5)), "ripple_db", REAL),
    ("butterworth_lowpass", _call(weights.butterworth_lowpass, dict(order=2, cutoff_hz=300.0)),
     "order", INT),
    ("butterworth_lowpass", _call(weights.butterworth_lowpass, dict(order=2, cutoff_hz=300.0)),
     "cutoff_hz", REAL),
    ("lqg_design", _call(lambda **kw: lqg_design(_nominal_plant(), **kw), {}),
     "control_weight", REAL),
    ("lqg_design", _call(lambda **kw: lqg_design(_nominal_plant(), **kw), {}),
     "process_noise", REAL),
    ("lqg_design", _call(lambda **kw: lqg_design(_nominal_plant(), **kw), {}),
     "sensor_noise", REAL),
    ("energy_expression", _call(energy_expression, dict(K=_fem().K, M=_fem().M, rho=1.21)), "rho",
     REAL),
]

BAD = {
    REAL: [("string", "0.5"), ("bool", True), ("nan", math.nan), ("negative", -1.0)],
    INT: [("string", "3"), ("bool", True), ("nan", math.nan), ("negative", -2), ("float", 3.0)],
    RATIO: [("string", "0.01"), ("bool", False), ("nan", math.nan), ("negative", -0.01)],
}

CASES = [pytest.param(call, arg, value, id=f"{name}-{arg}-{what}")
         for name, call, arg, kind in ENTRY_POINTS for what, value in BAD[kind]]


@pytest.mark.parametrize("call, arg, value", CASES)
def test_bad_argument_is_refused_naming_it(call, arg, value):
    with pytest.raises((TypeError, ValueError)) as info:
        call(**{arg: value})
    assert isinstance(info.value, InputError), f"{type(info.value).__name__}: {info.value}"
    assert arg in str(info.value)
    if isinstance(value, (str, bool)):  # the wrong type: a TypeError as well
        assert isinstance(info.value, TypeError)


@pytest.mark.parametrize("name, call, arg, kind", ENTRY_POINTS,
                         ids=[f"{e[0]}-{e[2]}" for e in ENTRY_POINTS])
def test_the_good_call_works(name, call, arg, kind):
    """The defaults of every case above are valid: each refusal is the argument's alone.
    (mesh_file is only called with a file that does not exist: a MeshFileNotFoundError.)"""
    if name == "mesh_file":
        with pytest.raises(FileNotFoundError, match="never-read.msh"):
            call()
        return
    if name == "mesh_extruded_polygon" or name == "mesh_polygon":
        pytest.importorskip("gmsh")
    call()


def test_a_string_for_a_number_is_not_converted():
    """The strings "340" and "1.40" are refused rather than read as numbers (issue 8)."""
    with pytest.raises(TypeError, match=r"c \(speed of sound\) must be a real number"):
        AcousticFEM(_mesh(), c="340")
    with pytest.raises(TypeError, match="lx must be a real number"):
        Mesh.rectangle("1.40", 1.17, 24, 20)
    with pytest.raises(TypeError, match="impedance of wall 'xmin'"):
        AcousticFEM(_mesh(), walls={"xmin": "400"})
    with pytest.raises(TypeError, match="points must be an array of numbers"):
        Mesh([["0", "0"], ["1", "0"], ["0", "1"]], [[0, 1, 2]])
    with pytest.raises(TypeError, match="sensor 'mic'"):
        AcousticFEM(_mesh(), sensors={"mic": ["0.5", "0.5"]})
    with pytest.raises(TypeError, match="polygon vertices"):
        geometry.mesh_polygon([["0", "0"], ["1", "0"], ["1", "1"]], h=0.2)


def test_module_errors_keep_their_class():
    """A wrong type is both the module's error class and a TypeError (``except FEMError`` and
    ``except TypeError`` both catch it)."""
    from acoustics_casadi.fem.errors import FEMError
    from acoustics_casadi.synthesis.errors import SynthesisError
    with pytest.raises(FEMError) as info:
        AcousticFEM(_mesh(), rho="1.21")
    assert isinstance(info.value, TypeError)
    with pytest.raises(SynthesisError) as info:
        weights.butterworth_lowpass(np.float64(2.0), 300.0)
    assert isinstance(info.value, TypeError)
