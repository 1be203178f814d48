"""The ``run`` subcommand: ``acoustics-casadi run MODEL.toml --out DIR [--force] [--quiet] [--strict]``.

Before any work the model file's cost is estimated
(:func:`acoustics_casadi.config.cost.check_cost`): a model that would not fit this machine's
memory is refused (exit code 2), a long one is announced; the suspicious settings of the file
(:func:`acoustics_casadi.config.sanity.model_warnings`) are printed. ``--dry-run`` prints the
estimate and those warnings and stops (no ``--out`` needed).

Exit codes: 0 done; 2 a bad or too large model file; 3 with ``--strict`` when the run gave warnings
(``results.json["warnings"]``), with a last line naming them. ``--quiet`` hides the progress
lines, never a warning.
"""

from __future__ import annotations

import sys

__all__ = ["add_parser", "run"]


def add_parser(subparsers):
    """Register ``run`` on an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "run", help="the whole method on a model file: designs, truth model, responses, figures",
        description="FEM, nominal modes, H-infinity designs for every alpha and the LQG design, "
                    "closed loops with the truth model, impulse responses (CasADi CVODES), energy "
                    "spectra, figures, results.json and report.md in DIR, written completely or "
                    "not at all.")
    p.add_argument("model", help="model file (TOML), e.g. models/paper2d.toml")
    p.add_argument("--out", metavar="DIR",
                   help="results folder: new or empty (it also gets model.toml and resolved.json, "
                        "to repeat the run)")
    p.add_argument("--force", action="store_true",
                   help="replace DIR if it is a results folder of an earlier run (never another "
                        "folder, nor one holding the model file)")
    p.add_argument("--quiet", action="store_true",
                   help="no progress display (warnings are printed all the same)")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.add_argument("--strict", action="store_true",
                   help="exit with 3 when the run gives a warning (a loop unstable with the truth "
                        "model, a decay slower than the open room's, an increase above [report] "
                        "max_increase_db); the results folder is written all the same")
    p.add_argument("--dry-run", action="store_true",
                   help="print the estimated size, memory and time of the run and the model "
                        "file's warnings, then stop (exit 0) without running")
    p.set_defaults(func=run)
    return p


def _fmt(v, spec):
    return "n/a" if v is None else format(v, spec)


def _summary(res, out) -> list:
    """The lines the run prints of its results (a measured truth's result says its own)."""
    own = getattr(res, "console_lines", None)
    if own is not None:
        return own(out)
    lines = [f"wrote {out}: results.json, report.md, spectra.csv, impulse.csv, model.toml, "
             f"resolved.json, {len(res.files.figures)} figures, {len(res.files.systems)} systems "
             f"({res.timings_s.wall:.1f} s)"]
    for c in res.controllers:
        lines.append(f"  {c.name:>16}: stable {c.stable_with_truth}, mode 1 "
                     f"{_fmt(c.reduction_db_at_mode1, '.1f')} dB, residual band "
                     f"{_fmt(c.max_increase_db_residual, '+.2f')} dB, T60 "
                     f"{_fmt(c.decay_time_60db_s, '.3f')} s, anywhere "
                     f"{_fmt(c.max_increase_db_any, '+.2f')} dB")
    return lines


def _before(cfg, args) -> bool:
    """The cost check and the model file's warnings, before any work; True: stop (dry run).

    Raises ConfigError when the run would not fit this machine's memory (after printing the
    estimate with ``--dry-run``).
    """
    from acoustics_casadi.config.cost import check_cost, estimate, format_seconds
    from acoustics_casadi.config.sanity import model_warnings

    warns = model_warnings(cfg)
    if getattr(args, "dry_run", False):
        est = estimate(cfg)
        print(f"{args.model}: estimate of the run (rough, from the model file alone)")
        for line in est.lines():
            print(f"  {line}")
        for category, message in warns:
            print(f"  warning ({category}): {message}")
        if est.fits:
            if est.long:
                print(f"  a long run: about {format_seconds(est.seconds)}")
            return True
    est = check_cost(cfg)
    if not args.quiet:
        if est.long:
            print(f"note: this run will take about {format_seconds(est.seconds)} (estimate; "
                  f"acoustics-casadi run {args.model} --dry-run shows where)", file=sys.stderr)
        for category, message in warns:
            print(f"warning ({category}): {message}", file=sys.stderr)
    return False


def run(args) -> int:
    """Carry out ``run``; returns the exit code (0 on success)."""
    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.core.errors import InputError

    from acoustics_casadi.core.progress import Progress
    from acoustics_casadi.run.pipeline import run_model
    from acoustics_casadi.run.warn import STRICT_EXIT_CODE

    cfg = load_model(args.model)
    if _before(cfg, args):
        return 0
    if args.out is None:
        raise InputError("run needs --out DIR (the results folder), or --dry-run")
    progress = Progress(quiet=args.quiet)
    res = run_model(cfg, args.out, force=args.force, progress=progress,
                    figures=not args.no_figures)
    if not args.quiet:
        for line in _summary(res, args.out):
            print(line, file=sys.stderr)
    _print_warnings(res.warnings, progress, args.quiet)
    if args.strict and res.warnings:
        which = "; ".join(f"{w.category} ({w.controller})" for w in res.warnings)
        print(f"exit code {STRICT_EXIT_CODE} (--strict) for {len(res.warnings)} warning(s): "
              f"{which}", file=sys.stderr)
        return STRICT_EXIT_CODE
    return 0


def _print_warnings(warnings, progress, quiet: bool):
    """The summary of the warnings; when ``quiet``, only those not printed during the run."""
    if quiet:
        shown = set(progress.warnings)
        for w in warnings:
            if (w.category, w.message) not in shown:
                print(f"warning ({w.category}): {w.message}", file=sys.stderr)
        return
    if warnings:
        print(f"{len(warnings)} warning(s):", file=sys.stderr)
        for w in warnings:
            print(f"  warning ({w.category}): {w.message}", file=sys.stderr)
