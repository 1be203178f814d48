"""The ``acoustics-casadi`` command line.

Subcommands:

``modes``
    Room modes of a model file or a mesh (``acoustics-casadi modes MODEL.toml --n 10 --json``).
``run``
    The paper's method end to end on a model file: FEM, modes, H-infinity and LQG designs, truth
    model, closed loops, impulse responses, energy spectra, figures and ``results.json``
    (``acoustics-casadi run models/paper2d.toml --out results/paper2d``).
"""

from __future__ import annotations

import argparse
import sys

from acoustics_casadi.core.version import __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="acoustics-casadi",
        description="Model-based active feedback control of sound fields (FEM + H-infinity).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    from acoustics_casadi.cli import modes as cli_modes
    from acoustics_casadi.cli import run as cli_run
    cli_modes.add_parser(sub)
    cli_run.add_parser(sub)
    from acoustics_casadi.cli import robustness as cli_robustness
    cli_robustness.add_parser(sub)
    return parser


def main(argv=None) -> int:
    """Entry point; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, RuntimeError) as exc:
        # Every error of this package is a ValueError/RuntimeError subclass with a message that
        # says what is wrong and how to mend it: print that, not a traceback.
        print(f"acoustics-casadi: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
