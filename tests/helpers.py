"""Shared test helpers: paths independent of the working directory, model files edited as data,
and session-wide caches of the expensive models and runs.

Every call into the model-file, FEM/truth-building and run APIs that the tests share goes through
the small adapters of the section "adapters" below, so a change of those APIs is made here once.
"""

from __future__ import annotations

import copy
import functools
import json
import tomllib
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping
from unittest import mock

import numpy as np
import tomli_w

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
TESTS = ROOT / "tests"
SEED = 20240611        # every seeded generator of the suite (conftest.py)


def model_path(name: str | Path) -> Path:
    """``models/<name>.toml`` of this repository (absolute), or ``name`` itself if it is a path."""
    if isinstance(name, Path) or str(name).endswith(".toml"):
        p = Path(name)
        return p if p.is_absolute() else ROOT / p
    return MODELS / f"{name}.toml"


def model_names() -> list[str]:
    """The names of every model file in ``models/``, sorted."""
    return sorted(p.stem for p in MODELS.glob("*.toml"))


# ----------------------------------------------------------------------------- adapters
# The only places the tests' shared code touches these APIs (adapt here after an API change).
def load(name: str | Path):
    """The validated configuration of a model file (a name in models/ or a path)."""
    from acoustics_casadi.config.schema import load_model

    return load_model(model_path(name))


def parse(text: str, path: str | Path | None = None):
    """Validate the text of a model file; ``path``: where it would live (relative files)."""
    from acoustics_casadi.config.schema import parse_model

    path = model_path(path) if path is not None else None
    return parse_model(text, source=str(path) if path else "<model>", path=path)


def build_fem(cfg):
    """The nominal FEM of a configuration."""
    from acoustics_casadi.run.build import build_fem as _build_fem

    return _build_fem(cfg)


def build_truth(cfg):
    """The truth model (analytic or FEM) of a configuration."""
    from acoustics_casadi.run.build import build_truth as _build_truth

    return _build_truth(cfg)


def compute(cfg, truth=None, **kwargs):
    """``compute_run(cfg, **kwargs)``; ``truth``: use this truth model instead of building it
    again (the run's own builder is replaced for the call: same function, same configuration)."""
    from acoustics_casadi.run import pipeline

    if truth is None:
        return pipeline.compute_run(cfg, **kwargs)
    with mock.patch.object(pipeline, "_truth", lambda _cfg: truth):
        return pipeline.compute_run(cfg, **kwargs)


def kinds_without(*names) -> list:
    """The registered design kinds except ``names`` (``compute_run(design_kinds=...)``)."""
    from acoustics_casadi.synthesis.designs import kinds

    return [k for k in kinds() if k.name not in names]


def kinds_replacing(name, synthesize) -> list:
    """The registered design kinds with kind ``name``'s synthesis function replaced."""
    import dataclasses

    from acoustics_casadi.synthesis.designs import kinds

    return [dataclasses.replace(k, synthesize=synthesize) if k.name == name else k
            for k in kinds()]


def run_controllers(run) -> list:
    """The per-controller metrics (``ControllerResult``) of a :func:`compute` result."""
    return run.results.controllers


@dataclass(frozen=True)
class RunFolder:
    """A results folder written by ``run_model``: where, what it returned, results.json parsed."""

    out: Path
    returned: Any
    results: dict


def run_folder(cfg, out: Path, **kwargs) -> RunFolder:
    """``run_model(cfg, out, quiet=True, **kwargs)`` and its results.json read back."""
    from acoustics_casadi.run.pipeline import run_model

    returned = run_model(cfg, out, quiet=True, **kwargs)
    return RunFolder(out, returned, json.loads((out / "results.json").read_text()))


# ----------------------------------------------------------------------------- model files as data
def model_data(name: str | Path) -> dict:
    """A model file parsed as TOML (a plain dict; no validation)."""
    with open(model_path(name), "rb") as f:
        return tomllib.load(f)


def _walk(data: dict, key: str):
    """The container holding the last part of a dotted ``key`` ("a.b.c", "sources.0.box") and
    that last part; every part before it must exist."""
    *parents, last = key.split(".")
    node = data
    for i, part in enumerate(parents):
        try:
            node = node[int(part)] if isinstance(node, list) else node[part]
        except (KeyError, IndexError, ValueError):
            raise KeyError(f"{'.'.join(parents[:i + 1])!r} is not in the model (editing {key!r})") from None
    if isinstance(node, list):
        return node, int(last)
    if not isinstance(node, dict):
        raise KeyError(f"{'.'.join(parents)!r} is not a table (editing {key!r})")
    return node, last


def edited(data: dict, set: Mapping[str, Any] | None = None, add: Mapping[str, Any] | None = None,
           remove: Iterable[str] = ()) -> dict:
    """A copy of a model dict with dotted keys changed; never silently a no-op.

    Parameters
    ----------
    data : dict
        A model file as TOML data (:func:`model_data`).
    set : mapping, optional
        ``{"geometry.kind": "mesh", "sources.0.box": ...}``: keys that must exist, new values.
    add : mapping, optional
        Keys that must not exist yet (in an existing table; ``"a.b"`` with ``a`` missing creates
        no table), with their values.
    remove : iterable of str, optional
        Keys that must exist, deleted.

    Raises
    ------
    KeyError
        A key to set or remove is missing, or a key to add is already there.
    """
    out = copy.deepcopy(data)
    for key, value in (set or {}).items():
        node, last = _walk(out, key)
        try:
            node[last]
        except (KeyError, IndexError):
            raise KeyError(f"{key!r} is not in the model: nothing to set") from None
        node[last] = value
    for key, value in (add or {}).items():
        node, last = _walk(out, key)
        if isinstance(node, list) or last in node:
            raise KeyError(f"{key!r} is already in the model: use set")
        node[last] = value
    for key in remove:
        node, last = _walk(out, key)
        try:
            del node[last]
        except (KeyError, IndexError):
            raise KeyError(f"{key!r} is not in the model: nothing to remove") from None
    return out


def toml_text(data: dict) -> str:
    """A model dict written as TOML text."""
    return tomli_w.dumps(data)


def write_model(path: Path, data: dict) -> Path:
    """Write a model dict as a TOML file; returns ``path``."""
    path = Path(path)
    path.write_text(toml_text(data), encoding="utf-8")
    return path


def edited_text(name: str | Path, **changes) -> str:
    """The TOML text of ``models/<name>.toml`` after :func:`edited` (comments and layout lost)."""
    return toml_text(edited(model_data(name), **changes))


def load_edited(name: str | Path, **changes):
    """The validated configuration of ``models/<name>.toml`` after :func:`edited` (relative file
    names resolved as for the original file)."""
    return parse(edited_text(name, **changes), path=model_path(name))


def replace_once(text: str, old: str, new: str, count: int = 1) -> str:
    """``text.replace(old, new)`` that insists ``old`` occurs exactly ``count`` times (for tests
    that must keep the file's layout, e.g. to check reported line numbers)."""
    found = text.count(old)
    if found != count:
        raise AssertionError(f"{old!r} occurs {found} times in the text, expected {count}")
    return text.replace(old, new)


# ----------------------------------------------------------------------------- session caches
@functools.cache
def model_fem(name: str):
    """The nominal FEM of ``models/<name>.toml``, built once per session (do not modify it)."""
    return build_fem(load(name))


@functools.cache
def _truth_and_warnings(name: str):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        truth = build_truth(load(name))
    return truth, tuple(caught)


def model_truth(name: str):
    """The truth model of ``models/<name>.toml``, built once per session (do not modify it)."""
    return _truth_and_warnings(name)[0]


def model_truth_warnings(name: str) -> tuple:
    """The warnings (``warnings.WarningMessage``) raised while :func:`model_truth` was built."""
    return _truth_and_warnings(name)[1]


def short_run_config(name: str):
    """``models/<name>.toml`` for a quick run: the default alpha only, a 0.05 s impulse response
    on 100 samples."""
    alpha = load(name).hinf.default_alpha
    return load_edited(name, set={"hinf.alphas": [alpha], "simulation.duration_s": 0.05,
                                  "simulation.n_samples": 100})


@functools.cache
def default_run(name: str):
    """The run of :func:`short_run_config` without LQG, on the cached :func:`model_truth`, once
    per session (do not modify it)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return compute(short_run_config(name), truth=model_truth(name),
                       design_kinds=kinds_without("lqg"))


# ----------------------------------------------------------------------------- independent references
def direct_siso_response(A, B, C, D, f_hz) -> np.ndarray:
    """``C (j 2 pi f I - A)^-1 B + D`` of a SISO system by one dense solve per frequency (the
    reference the package's frequency-response engine is checked against; B a column, C a row)."""
    A = np.asarray(A, dtype=float)
    b = np.asarray(B, dtype=float).reshape(-1)
    c = np.asarray(C, dtype=float).reshape(-1)
    d = float(np.asarray(D, dtype=float).reshape(-1)[0]) if np.size(D) else 0.0
    eye = np.eye(A.shape[0])
    return np.array([c @ np.linalg.solve(2j * np.pi * f * eye - A, b) + d for f in np.ravel(f_hz)])
