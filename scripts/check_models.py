"""Run every model in models/ (or the ones named) through the whole method and print the issue-5
targets per model: H-inf closed loop stable with the truth model and >= 6 dB less energy at the
first mode for the default alpha.

Usage::

    .venv/bin/python scripts/check_models.py [models/lshape2d.toml ...] [--all-alphas]

Prints one table row per model: nominal and truth model sizes, the default alpha, stability with
the truth model, the mode-1 reduction (dB), the largest increase in the residual band (from truth
mode n + 1 up, n the nominal model's modes; dB) and the run time (s). No files are written (``compute_run``, figures skipped). Exit status 1 when a
model misses a target.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def check(path, all_alphas=False):
    """Run one model file (no files written); its table rows, LQG row, warnings and timings.

    Parameters
    ----------
    path : str
        The model file.
    all_alphas : bool
        A row for every alpha of ``[hinf] alphas``, not only the default one.
    """
    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.core.threads import blas_threads
    from acoustics_casadi.run.pipeline import compute_run

    cfg = load_model(path)
    t = time.perf_counter()
    with blas_threads(1), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        run = compute_run(cfg)
    dt = time.perf_counter() - t
    res = run.results
    rows = []
    for c in res.controllers:
        if c.kind != "hinf" or not (all_alphas or c.alpha == cfg.hinf.default_alpha):
            continue
        ok = bool(c.stable_with_truth) and (c.reduction_db_at_mode1 or 0) >= 6.0
        rows.append((cfg.name, run.nominal, run.truth, c, dt, ok))
    lqg = next((c for c in res.controllers if c.kind == "lqg"), None)
    return rows, lqg, [str(w.message) for w in caught], res.timings_s.to_json()


def _fmt(v, spec):
    return "-" if v is None else format(v, spec)


def parse_args(argv=None) -> argparse.Namespace:
    """The command line: model files (default: every model in models/) and --all-alphas."""
    ap = argparse.ArgumentParser(
        description="Run model files through the whole method (no files written) and check the "
                    "targets: H-inf closed loop stable with the truth model and >= 6 dB less "
                    "energy at the first mode for the default alpha. Exit status 1 when a model "
                    "misses a target.")
    ap.add_argument("models", nargs="*", metavar="MODEL.toml",
                    help="model files (default: every models/*.toml)")
    ap.add_argument("--all-alphas", action="store_true",
                    help="check every alpha of [hinf] alphas, not only the default one")
    return ap.parse_args(argv)


def _at(db, hz) -> str:
    """``+1.66 @ 87.5`` (dB at Hz), or a dash."""
    return f"{'-':>14}" if db is None or hz is None else f"{db:+7.2f} @{hz:6.1f}"


def _worst_mic(c):
    """The largest pressure increase over every microphone: (dB, Hz)."""
    mics = [m for m in (c.microphones or {}).values() if m.max_increase_db_any is not None]
    if not mics:
        return None, None
    m = max(mics, key=lambda m: m.max_increase_db_any)
    return m.max_increase_db_any, m.max_increase_hz_any


def main(argv=None):
    args = parse_args(argv)
    all_alphas = args.all_alphas
    paths = args.models or sorted(str(p) for p in (ROOT / "models").glob("*.toml"))
    print(f"{'model':<12} {'nominal':<34} {'truth':<40} {'alpha':>6} {'stable':>6} "
          f"{'mode1 dB':>8} {'>m8 dB':>7} {'<m1 dB @ Hz':>14} {'mic dB @ Hz':>14} {'run s':>6}  ok")
    bad = 0
    for path in paths:
        rows, lqg, warns, timings = check(path, all_alphas)
        for name, nom, truth, c, dt, ok in rows:
            nl = f"{nom.n_modes} modes, {nom.frequencies_hz[-1]:.0f} Hz top"
            kind = "analytic" if "analytic" in truth.label else \
                f"FEM {truth.extra.get('n_nodes', '?')} nodes"
            tl = f"{kind}, {truth.n_modes} modes to {truth.frequencies_hz[-1]:.0f} Hz"
            print(f"{name:<12} {nl:<34} {tl:<40} {c.alpha:>6g} {str(c.stable_with_truth):>6} "
                  f"{_fmt(c.reduction_db_at_mode1, '8.2f')} "
                  f"{_fmt(c.max_increase_db_residual, '7.2f')} "
                  f"{_at(c.max_increase_db_below_mode1, c.max_increase_hz_below_mode1)} "
                  f"{_at(*_worst_mic(c))} {dt:6.1f}  "
                  f"{'yes' if ok else 'NO'}")
            bad += not ok
        if lqg is not None:
            print(f"{'':<12} LQG: stable {lqg.stable_with_truth}, mode 1 "
                  f"{_fmt(lqg.reduction_db_at_mode1, '.2f')} dB, residual band (truth mode "
                  f"{rows[0][1].n_modes + 1} and above) "
                  f"{_fmt(lqg.max_increase_db_residual, '+.2f')} dB")
        print(f"{'':<12} stages (s): " + ", ".join(f"{k} {v:.1f}" for k, v in timings.items()
                                                   if isinstance(v, float)))
        for w in sorted(set(warns)):
            print(f"{'':<12} warning: {w[:160]}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
