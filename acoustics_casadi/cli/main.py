"""The ``acoustics-casadi`` command line.

Subcommands:

``modes``
    Room modes of a model file or a mesh (``acoustics-casadi modes MODEL.toml --n 10 --json``).
``run``
    The paper's method end to end on a model file: FEM, modes, H-infinity and LQG designs, truth
    model, closed loops, impulse responses, energy spectra, figures and ``results.json``
    (``acoustics-casadi run models/paper2d.toml --out results/paper2d``).

Errors: an error of this package (:class:`~acoustics_casadi.core.errors.AcousticsError`: a bad
model file, mesh or argument) prints one line ``acoustics-casadi: error: ...`` and exits with code
2; Ctrl-C prints ``interrupted`` and exits with 130. Any other exception is a bug: it is not
caught, so its traceback is shown (exit code 1). ``--debug`` shows the traceback for every error.
"""

from __future__ import annotations

import argparse
import sys
import traceback

from acoustics_casadi.core.errors import AcousticsError
from acoustics_casadi.core.version import __version__


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``acoustics-casadi`` with its subcommands."""
    parser = argparse.ArgumentParser(
        prog="acoustics-casadi",
        description="Model-based active feedback control of sound fields (FEM + H-infinity).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="print the traceback of any error, not only of unexpected ones")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    from acoustics_casadi.cli import modes as cli_modes
    from acoustics_casadi.cli import run as cli_run
    from acoustics_casadi.cli import export as cli_export
    cli_modes.add_parser(sub)
    cli_run.add_parser(sub)
    cli_export.add_parser(sub)
    from acoustics_casadi.cli import robustness as cli_robustness
    cli_robustness.add_parser(sub)
    return parser


def main(argv=None) -> int:
    """Entry point; returns the process exit code.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 for an error of this package (:class:`AcousticsError`, printed as one
        line), 130 for an interrupt. Any other exception is a bug and propagates with its
        traceback (the interpreter then exits with code 1).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        if args.debug:
            traceback.print_exc()
        print("interrupted", file=sys.stderr)
        return 130
    except AcousticsError as exc:
        # An error raised on purpose: its message says what is wrong and how to mend it.
        if args.debug:
            traceback.print_exc()
        print(f"acoustics-casadi: error: {_one_line(exc)}", file=sys.stderr)
        return 2


def _one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (a multi-line message is joined with '; ')."""
    parts = [p.strip() for p in str(exc).splitlines() if p.strip()]
    return "; ".join(parts) if parts else type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
