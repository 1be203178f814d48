"""Model files: TOML descriptions of a room, its transducers and the control settings.

A model file (see ``models/paper2d.toml``) is parsed into a :class:`ModelConfig` of small frozen
dataclasses, one per TOML table. Every key is checked: an unknown key, a missing required key or a
value of the wrong type raises :class:`ConfigError` naming the file, the line and the key, and
listing the keys that are allowed.

Units are SI (m, s, kg/m^3, m/s, Pa*s/m for impedances) and frequencies are in Hz.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any
from acoustics_casadi.core.errors import InputError

__all__ = [
    "ConfigError", "ModelConfig", "load_model", "parse_model",
    "GeometryConfig", "MediumConfig", "DampingConfig", "SourceConfig", "SensorConfig",
    "NominalConfig", "FilterConfig", "WeightsConfig", "HinfConfig", "LQGConfig", "TruthConfig",
    "SimulationConfig", "SpectraConfig",
]


class ConfigError(InputError):
    """A model file that cannot be used; the message names the file, line and key."""


# ----------------------------------------------------------------------------- the schema
# Each dataclass field carries metadata: the accepted TOML types and whether it is required.

def _f(types, default=None, required=False, doc=""):
    return field(default=default, metadata={"types": types, "required": required, "doc": doc})


_NUM = (int, float)


@dataclass(frozen=True)
class ModelSection:
    name: str = _f((str,), required=True, doc="short identifier of the model")
    description: str = _f((str,), "", doc="one line for people")


@dataclass(frozen=True)
class GeometryConfig:
    kind: str = _f((str,), required=True,
                   doc="rectangle | box | polygon | extruded_polygon | mesh")
    lx: float | None = _f(_NUM, doc="m")
    ly: float | None = _f(_NUM, doc="m")
    lz: float | None = _f(_NUM, doc="m")
    nx: int | None = _f((int,), doc="elements along x")
    ny: int | None = _f((int,), doc="elements along y")
    nz: int | None = _f((int,), doc="elements along z")
    vertices: list | None = _f((list,), doc="polygon outline [[x, y], ...], m")
    height: float | None = _f(_NUM, doc="extrusion height, m")
    h: float | None = _f(_NUM, doc="element size, m (default: from f_max_hz)")
    f_max_hz: float | None = _f(_NUM, doc="highest frequency the mesh must resolve, Hz")
    elements_per_wavelength: float | None = _f(_NUM, doc="mesh rule, default 10")
    wall_names: dict | list | None = _f((dict, list), doc="one name per polygon edge, or wall group name -> list of edge indices")
    file: str | None = _f((str,), doc="mesh file (any format meshio reads), relative to the model file")

    _kinds = ("rectangle", "box", "polygon", "extruded_polygon", "mesh")


@dataclass(frozen=True)
class MediumConfig:
    c: float = _f(_NUM, 343.0, doc="speed of sound, m/s")
    rho: float = _f(_NUM, 1.21, doc="density, kg/m^3")


@dataclass(frozen=True)
class DampingConfig:
    modal_ratio: float | None = _f(_NUM, doc="modal damping ratio of every mode")
    walls: dict = _f((dict,), None, doc="wall tag -> normal impedance z, Pa*s/m (number or [re, im])")


@dataclass(frozen=True)
class SourceConfig:
    name: str = _f((str,), required=True)
    role: str = _f((str,), required=True, doc="primary | control")
    box: list | None = _f((list,), doc="[[xmin, xmax], [ymin, ymax](, [zmin, zmax])], m")
    point: list | None = _f((list,), doc="[x, y(, z)], m")
    region: str | None = _f((str,), doc="a named element region of the mesh file")

    def spec(self) -> dict:
        """The placement as the FEM and the truth models take it: ``{"box": ...}``,
        ``{"point": ...}`` or ``{"region": ...}``."""
        for key in ("box", "point", "region"):
            if getattr(self, key) is not None:
                return {key: getattr(self, key)}
        raise ConfigError(f"source {self.name!r} has no box, point or region")


@dataclass(frozen=True)
class SensorConfig:
    name: str = _f((str,), required=True)
    position: list = _f((list,), required=True, doc="[x, y(, z)], m")


@dataclass(frozen=True)
class NominalConfig:
    n_modes: int = _f((int,), 7, doc="retained non-rigid FEM modes")


@dataclass(frozen=True)
class FilterConfig:
    kind: str = _f((str,), required=True, doc="chebyshev1_highpass | butterworth_lowpass")
    order: int = _f((int,), required=True)
    cutoff_hz: float = _f(_NUM, required=True, doc="Hz")
    ripple_db: float | None = _f(_NUM, doc="passband ripple, dB (Chebyshev)")


@dataclass(frozen=True)
class WeightsConfig:
    actuator: FilterConfig | None = None
    performance: FilterConfig | None = None


@dataclass(frozen=True)
class HinfConfig:
    alphas: list = _f((list,), None, doc="weighting factors alpha")
    suboptimal: float = _f(_NUM, 1.05, doc="design gamma / optimal gamma")
    gamma_rtol: float = _f(_NUM, 1e-3, doc="relative tolerance of the gamma search")
    default_alpha: float | None = _f(_NUM, doc="the design the model is judged by (one of alphas; "
                                               "default: the largest)")


@dataclass(frozen=True)
class LQGConfig:
    control_weight: float = _f(_NUM, 1.0, doc="r in J = int (E + r u^2) dt")
    process_noise: float = _f(_NUM, 1.0, doc="intensity of w2 on every state")
    sensor_noise: float = _f(_NUM, 1.0, doc="intensity of w1 on each microphone")


@dataclass(frozen=True)
class TruthConfig:
    kind: str = _f((str,), "analytic", doc="analytic | fem")
    n_modes: int = _f((int,), 51, doc="non-rigid modes of the truth model")
    modal_ratio: float | None = _f(_NUM, doc="modal damping ratio (default: [damping])")
    refine: int = _f((int,), 2, doc="fem truth: resolution factor (>= 2): structured grids get "
                                     "refine x the cells per direction, gmsh geometries are "
                                     "re-meshed at h / refine")
    mesher: str = _f((str,), "delaunay", doc="fem truth of an extruded polygon: gmsh 3-D "
                                             "algorithm, delaunay | hxt (faster on large meshes)")
    eigensolver: str = _f((str,), "auto", doc="fem truth: method of "
                                              "eigensolvers.lowest_eigenpairs (auto | eigsh | "
                                              "cholmod | splu | lobpcg)")
    mesh_file: str | None = _f((str,), doc="fem truth of a [geometry] kind = mesh room: a finer "
                                           "mesh file of the same room, relative to the model file")


@dataclass(frozen=True)
class SimulationConfig:
    duration_s: float = _f(_NUM, 1.5, doc="impulse response horizon, s")
    n_samples: int = _f((int,), 3000, doc="points of the output time grid")


@dataclass(frozen=True)
class SpectraConfig:
    f_max_hz: float = _f(_NUM, 1000.0, doc="Hz")
    n_points: int = _f((int,), 4000, doc="uniform grid points (pole frequencies are added)")


@dataclass(frozen=True)
class ModelConfig:
    """A parsed, validated model file."""

    name: str
    description: str
    path: Path | None
    geometry: GeometryConfig
    medium: MediumConfig
    damping: DampingConfig
    sources: tuple
    sensors: tuple
    nominal: NominalConfig
    weights: WeightsConfig
    hinf: HinfConfig
    lqg: LQGConfig
    truth: TruthConfig
    simulation: SimulationConfig
    spectra: SpectraConfig
    raw: dict = field(default_factory=dict, compare=False, repr=False)
    source_text: str = field(default="", compare=False, repr=False)

    def resolved(self) -> dict:
        """The fully resolved configuration (every default filled in) as JSON-ready data.

        ``results/<run>/resolved.json`` holds it, beside the model file as given
        (``model.toml``, :attr:`source_text`), so a run can be repeated from its folder.
        """
        import dataclasses

        def clean(v):
            if isinstance(v, complex):
                return [v.real, v.imag]
            if isinstance(v, Path):
                return str(v)
            if isinstance(v, dict):
                return {str(k): clean(x) for k, x in v.items()}
            if isinstance(v, (list, tuple)):
                return [clean(x) for x in v]
            return v

        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)
             if f.name not in ("raw", "source_text")}
        return clean({k: (dataclasses.asdict(v) if dataclasses.is_dataclass(v) else
                          [dataclasses.asdict(x) if dataclasses.is_dataclass(x) else x for x in v]
                          if isinstance(v, tuple) else v) for k, v in d.items()})

    @property
    def primary_sources(self) -> list[str]:
        return [s.name for s in self.sources if s.role == "primary"]

    @property
    def control_sources(self) -> list[str]:
        return [s.name for s in self.sources if s.role == "control"]

    @property
    def sensor_names(self) -> list[str]:
        return [s.name for s in self.sensors]

    @property
    def base_dir(self) -> Path:
        return self.path.parent if self.path is not None else Path.cwd()


_TABLES = {
    "model": ModelSection, "geometry": GeometryConfig, "medium": MediumConfig,
    "damping": DampingConfig, "nominal": NominalConfig, "hinf": HinfConfig, "lqg": LQGConfig,
    "truth": TruthConfig, "simulation": SimulationConfig, "spectra": SpectraConfig,
}
_ARRAYS = {"sources": SourceConfig, "sensors": SensorConfig}
_EIGENSOLVERS = ("auto", "eigsh", "cholmod", "splu", "lobpcg", "scipy")
_WEIGHTS = ("actuator", "performance")


# ----------------------------------------------------------------------------- line lookup
class _Lines:
    """Finds the line of a key in the TOML text (for error messages)."""

    _header = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\s\"']+?)\s*\]\]?")
    _key = re.compile(r"^\s*([A-Za-z0-9_\-\"']+)\s*=")

    def __init__(self, text: str):
        self.where: dict[tuple, int] = {}
        counts: dict[str, int] = {}
        table: tuple = ()
        for lineno, line in enumerate(text.splitlines(), start=1):
            m = self._header.match(line)
            if m:
                name = m.group(2).replace('"', "").replace("'", "").strip()
                if m.group(1) == "[[":
                    k = counts.get(name, 0)
                    counts[name] = k + 1
                    table = (name, k)
                else:
                    table = (name,)
                self.where.setdefault(table, lineno)
                continue
            m = self._key.match(line)
            if m:
                key = m.group(1).strip("\"'")
                self.where.setdefault(table + (key,), lineno)

    def line(self, *path) -> int | None:
        while path:
            if path in self.where:
                return self.where[path]
            path = path[:-1]
        return None


# ----------------------------------------------------------------------------- parsing
def _type_name(types) -> str:
    names = {int: "integer", float: "number", str: "string", list: "array", dict: "table"}
    if types == _NUM:
        return "number"
    return " or ".join(names[t] for t in types)


def _article(noun: str) -> str:
    return ("an " if noun[0] in "aeiou" else "a ") + noun


class _Parser:
    def __init__(self, text: str, source: str):
        self.lines = _Lines(text)
        self.source = source

    def error(self, path: tuple, message: str) -> ConfigError:
        line = self.lines.line(*path)
        where = f"{self.source}" + (f", line {line}" if line else "")
        return ConfigError(f"{where}: {message}")

    def section(self, cls, data: Any, path: tuple, label: str):
        if not isinstance(data, dict):
            raise self.error(path, f"[{label}] must be a table")
        allowed = {f.name: f for f in fields(cls) if not f.name.startswith("_")}
        for key in data:
            if key not in allowed:
                raise self.error(path + (key,),
                                 f"unknown key {key!r} in [{label}]; allowed keys: "
                                 f"{', '.join(sorted(allowed))}")
        values = {}
        for name, f in allowed.items():
            types = f.metadata.get("types")
            if name not in data:
                if f.metadata.get("required"):
                    raise self.error(path, f"[{label}] needs the key {name!r} "
                                           f"({_type_name(types)}{', ' + f.metadata['doc'] if f.metadata.get('doc') else ''})")
                continue
            value = data[name]
            ok = isinstance(value, types) and not (isinstance(value, bool) and bool not in types)
            if not ok:
                raise self.error(path + (name,),
                                 f"key {name!r} in [{label}] must be {_article(_type_name(types))}, "
                                 f"got {type(value).__name__} {value!r}")
            if isinstance(value, float) and not math.isfinite(value):
                raise self.error(path + (name,), f"key {name!r} in [{label}] must be finite")
            if types == _NUM and isinstance(value, int):
                value = float(value)
            values[name] = value
        return cls(**values)


def _impedance(value, parser: _Parser, path: tuple) -> complex:
    if isinstance(value, bool):
        raise parser.error(path, "a wall impedance must be a number or [re, im]")
    if isinstance(value, (int, float)):
        return complex(value)
    if isinstance(value, list) and len(value) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        return complex(value[0], value[1])
    raise parser.error(path, f"wall impedance {value!r} must be a number (Pa*s/m) or [re, im]")


def parse_model(text: str, source: str = "<model>", path: Path | None = None) -> ModelConfig:
    """Parse and validate the text of a model file.

    Raises
    ------
    ConfigError
        With the file, the line and the key for every problem found.
    """
    p = _Parser(text, source)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML: {exc}") from None

    known = set(_TABLES) | set(_ARRAYS) | {"weights"}
    for key in data:
        if key not in known:
            raise p.error((key,), f"unknown table or key {key!r}; allowed: {', '.join(sorted(known))}")
    for key in ("model", "geometry"):
        if key not in data:
            raise ConfigError(f"{source}: the model file needs a [{key}] table")

    tables = {name: p.section(cls, data.get(name, {}), (name,), name) for name, cls in _TABLES.items()}

    wdata = data.get("weights", {})
    if not isinstance(wdata, dict):
        raise p.error(("weights",), "[weights] must be a table")
    for key in wdata:
        if key not in _WEIGHTS:
            raise p.error(("weights." + key,),
                          f"unknown table [weights.{key}]; allowed: {', '.join(_WEIGHTS)}")
    weights = WeightsConfig(**{k: p.section(FilterConfig, wdata[k], ("weights." + k,), "weights." + k)
                               for k in _WEIGHTS if k in wdata})

    arrays = {}
    for name, cls in _ARRAYS.items():
        items = data.get(name, [])
        if not isinstance(items, list):
            raise p.error((name,), f"{name} must be an array of tables: write [[{name}]]")
        arrays[name] = tuple(p.section(cls, item, (name, i), f"[{name}] #{i + 1}")
                             for i, item in enumerate(items))

    # -------- cross-field checks
    geo = tables["geometry"]
    if geo.kind not in GeometryConfig._kinds:
        raise p.error(("geometry", "kind"),
                      f"unknown geometry kind {geo.kind!r}; use one of {', '.join(GeometryConfig._kinds)}")
    needs = {"rectangle": ("lx", "ly", "nx", "ny"), "box": ("lx", "ly", "lz", "nx", "ny", "nz"),
             "polygon": ("vertices",), "extruded_polygon": ("vertices", "height"), "mesh": ("file",)}
    for key in needs[geo.kind]:
        if getattr(geo, key) is None:
            raise p.error(("geometry",), f"geometry kind {geo.kind!r} needs the key {key!r}")
    for key in ("lx", "ly", "lz", "height", "h", "f_max_hz", "elements_per_wavelength"):
        v = getattr(geo, key)
        if v is not None and v <= 0:
            raise p.error(("geometry", key), f"{key} must be > 0, got {v}")
    for key in ("nx", "ny", "nz"):
        v = getattr(geo, key)
        if v is not None and v < 1:
            raise p.error(("geometry", key), f"{key} must be >= 1, got {v}")

    med = tables["medium"]
    for key in ("c", "rho"):
        if getattr(med, key) <= 0:
            raise p.error(("medium", key), f"{key} must be > 0, got {getattr(med, key)}")

    dmp = tables["damping"]
    walls = {}
    for tag, z in (dmp.walls or {}).items():
        walls[tag] = _impedance(z, p, ("damping", "walls"))
    if dmp.modal_ratio is not None and dmp.modal_ratio < 0:
        raise p.error(("damping", "modal_ratio"), f"modal_ratio must be >= 0, got {dmp.modal_ratio}")
    tables["damping"] = DampingConfig(modal_ratio=dmp.modal_ratio, walls=walls)

    names = set()
    for i, s in enumerate(arrays["sources"]):
        if s.role not in ("primary", "control"):
            raise p.error(("sources", i, "role"), f"source {s.name!r}: role must be 'primary' or 'control', got {s.role!r}")
        given = [k for k in ("box", "point", "region") if getattr(s, k) is not None]
        if len(given) != 1:
            raise p.error(("sources", i), f"source {s.name!r} needs exactly one of box, point, region (got {given or 'none'})")
        if s.name in names:
            raise p.error(("sources", i, "name"), f"source name {s.name!r} is used twice")
        names.add(s.name)
    for i, s in enumerate(arrays["sensors"]):
        if s.name in names:
            raise p.error(("sensors", i, "name"), f"name {s.name!r} is used twice")
        names.add(s.name)
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in s.position):
            raise p.error(("sensors", i, "position"), f"sensor {s.name!r}: position must be numbers")

    if tables["nominal"].n_modes < 1:
        raise p.error(("nominal", "n_modes"), "n_modes must be >= 1")
    hinf = tables["hinf"]
    alphas = hinf.alphas if hinf.alphas is not None else []
    for a in alphas:
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not a > 0:
            raise p.error(("hinf", "alphas"), f"every alpha must be a number > 0, got {a!r}")
    if hinf.suboptimal < 1:
        raise p.error(("hinf", "suboptimal"), f"suboptimal must be >= 1 (gamma / optimal gamma), got {hinf.suboptimal}")
    alphas = [float(a) for a in alphas]
    default_alpha = hinf.default_alpha
    if default_alpha is not None and not any(math.isclose(default_alpha, a, rel_tol=1e-12)
                                             for a in alphas):
        raise p.error(("hinf", "default_alpha"),
                      f"default_alpha = {default_alpha:g} is not one of alphas = {alphas}: add it "
                      f"to alphas or pick one of them")
    if default_alpha is None and alphas:
        default_alpha = max(alphas)
    tables["hinf"] = replace(hinf, alphas=alphas, default_alpha=default_alpha)
    for key in ("control_weight", "process_noise", "sensor_noise"):
        if getattr(tables["lqg"], key) <= 0:
            raise p.error(("lqg", key), f"{key} must be > 0")
    truth = tables["truth"]
    if truth.kind not in ("analytic", "fem"):
        raise p.error(("truth", "kind"), f"truth kind must be 'analytic' or 'fem', got {truth.kind!r}")
    if truth.kind == "analytic" and geo.kind not in ("rectangle", "box"):
        raise p.error(("truth", "kind"),
                      f"an analytic truth model exists only for a rectangle or a box, not for geometry "
                      f"kind {geo.kind!r}: use kind = \"fem\" (a finer FEM plays the real room)")
    if truth.n_modes < tables["nominal"].n_modes:
        raise p.error(("truth", "n_modes"),
                      f"the truth model ({truth.n_modes} modes) must hold at least the nominal "
                      f"model's {tables['nominal'].n_modes} modes")
    if truth.kind == "analytic" and walls:
        raise p.error(("truth", "kind"),
                      f"the analytic truth model has rigid walls, but [damping] walls gives "
                      f"impedances for {sorted(walls)}: use kind = \"fem\" (a finer FEM with the "
                      f"same walls plays the real room)")
    if truth.kind == "fem":
        if truth.refine < 2:
            raise p.error(("truth", "refine"),
                          f"a FEM truth model needs at least twice the nominal resolution: "
                          f"refine must be >= 2, got {truth.refine}")
        if truth.n_modes < 2 * tables["nominal"].n_modes:
            raise p.error(("truth", "n_modes"),
                          f"a FEM truth model needs many more modes than the nominal model: "
                          f"n_modes must be >= 2 x {tables['nominal'].n_modes}, got {truth.n_modes} "
                          f"(e.g. every mode up to [spectra] f_max_hz)")
        if truth.mesher not in ("delaunay", "hxt"):
            raise p.error(("truth", "mesher"),
                          f"unknown 3-D mesher {truth.mesher!r}; use 'delaunay' or 'hxt'")
        if truth.eigensolver not in _EIGENSOLVERS:
            raise p.error(("truth", "eigensolver"),
                          f"unknown eigensolver {truth.eigensolver!r}; use one of "
                          f"{', '.join(_EIGENSOLVERS)}")
        if geo.kind == "mesh" and truth.mesh_file is None:
            raise p.error(("truth",),
                          "a FEM truth model of a [geometry] kind = \"mesh\" room needs a finer mesh "
                          "of the same room: set [truth] mesh_file")
    if truth.modal_ratio is None:
        tables["truth"] = replace(truth, modal_ratio=tables["damping"].modal_ratio)

    model = tables.pop("model")
    return ModelConfig(name=model.name, description=model.description, path=path,
                       sources=arrays["sources"], sensors=arrays["sensors"], weights=weights,
                       raw=data, source_text=text, **tables)


def load_model(path) -> ModelConfig:
    """Read and validate a model file.

    Parameters
    ----------
    path : str or Path
        A TOML model file (see ``models/``).

    Raises
    ------
    ConfigError
        The file is missing, not TOML, or has an unknown key or a wrong type (the message names
        the line and the key).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"model file {str(path)!r} not found") from None
    except OSError as exc:
        raise ConfigError(f"cannot read model file {str(path)!r}: {exc}") from None
    return parse_model(text, source=str(path), path=path.resolve())
