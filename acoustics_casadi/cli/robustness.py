"""The ``robustness`` subcommand:
``acoustics-casadi robustness MODEL.toml --out DIR [--samples N] [--scheduler ADDR] [--workers K]
[--quiet] [--force]``."""

from __future__ import annotations

import sys

__all__ = ["add_parser", "run"]


def add_parser(subparsers):
    """Register ``robustness`` on an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "robustness", help="the design fixed, the truth perturbed: sweeps, margins, Monte Carlo",
        description="Design the H-infinity controller of MODEL at one alpha, close it with "
                    "perturbed truth models (temperature, damping, room dimensions, transducer "
                    "positions), find the robust-stability margins by bisection, run a seeded "
                    "Monte Carlo and the small-gain check; write robustness.json, samples.csv, "
                    "figures and report.md in DIR, completely or not at all. An interrupted "
                    "study resumes from the samples already computed.")
    p.add_argument("model", help="model file (TOML), e.g. models/paper2d.toml")
    p.add_argument("--out", required=True, metavar="DIR", help="results folder (must not exist)")
    p.add_argument("--samples", type=int, default=None, metavar="N",
                   help="Monte Carlo samples (default 200)")
    p.add_argument("--scheduler", default=None, metavar="ADDR",
                   help="a dask.distributed scheduler, e.g. tcp://SCHEDULER-HOST:8786")
    p.add_argument("--workers", type=int, default=2, metavar="K",
                   help="local Dask worker processes when no --scheduler is given (0: serial in "
                        "this process; default 2)")
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.add_argument("--quiet", action="store_true", help="no progress display")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    """Carry out ``robustness``; returns the exit code (0 on success)."""
    from acoustics_casadi.config.schema import load_model
    from acoustics_casadi.core.progress import Progress
    from acoustics_casadi.studies.robustness import (RobustnessOptions, StudyError, margin_text,
                                                     monte_carlo_text, run_robustness)
    from acoustics_casadi.studies.robustness_text import small_gain_text

    cfg = load_model(args.model)
    opts = RobustnessOptions.from_mapping(getattr(cfg, "robustness", None))
    if args.samples is not None:
        if args.samples < 1:
            raise StudyError(f"--samples must be >= 1, got {args.samples}")
        opts = opts.replace(samples=args.samples)
    if args.workers < 0:
        raise StudyError(f"--workers must be >= 0, got {args.workers}")
    res = run_robustness(cfg, args.out, opts, scheduler=args.scheduler,
                         n_workers=0 if args.scheduler else args.workers, force=args.force,
                         quiet=args.quiet, figures=not args.no_figures,
                         progress=Progress(quiet=args.quiet))
    if not args.quiet:
        mc = res["monte_carlo"]
        print(f"wrote {args.out}: robustness.json, samples.csv, report.md, "
              f"{len(res['files']['figures'])} figures", file=sys.stderr)
        for name, m in res["margins"].items():
            sides = [margin_text(name, s, m) for s in ("below", "above")]
            print(f"  {name:>12}: " + ", ".join(s for s in sides if s != "n/a"), file=sys.stderr)
        print(f"  monte carlo: {monte_carlo_text(mc)}", file=sys.stderr)
        print(f"   small gain: {small_gain_text(res['small_gain'])}", file=sys.stderr)
    return 0
