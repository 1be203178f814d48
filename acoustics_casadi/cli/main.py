"""The ``acoustics-casadi`` command line.

Subcommands:

``modes``
    Room modes of a model file or a mesh (``acoustics-casadi modes MODEL.toml --n 10 --json``).
``run``
    The paper's method end to end on a model file: FEM, modes, H-infinity and LQG designs, truth
    model, closed loops, impulse responses, energy spectra, figures and ``results.json``
    (``acoustics-casadi run models/paper2d.toml --out results/paper2d``).

Errors: an error of this package (:class:`~acoustics_casadi.core.errors.AcousticsError`: a bad
model file, mesh or argument, a folder that cannot be written) prints one line
``acoustics-casadi: error: ...`` and exits with code 2, and so does an ``OSError`` of the
environment anywhere (a full disk, a read-only file system, no permission); Ctrl-C prints ``interrupted`` and exits with 130 (at any moment, start-up included), SIGTERM
prints ``terminated`` and exits with 143 (both after the same clean-up: no partial folder, no
lock is left). Any other exception is a bug: it is not
caught, so its traceback is shown (exit code 1). ``--debug`` shows the traceback for every error.
"""

from __future__ import annotations

import os
import sys

from acoustics_casadi.core.signals import exit_on_early_interrupt


def _launched_as_command() -> bool:
    """Whether this process is the ``acoustics-casadi`` command (or ``python -m`` of it), not a
    worker process that multiprocessing spawned from it (it gets the command's ``sys.argv``)."""
    if "multiprocessing.spawn" in sys.modules:
        return False
    return os.path.basename(sys.argv[0]).startswith("acoustics-casadi") or sys.argv[:1] == ["-m"]


if _launched_as_command():      # Ctrl-C before main() takes over: one line, exit 130
    exit_on_early_interrupt()

import argparse  # noqa: E402
import signal  # noqa: E402
import traceback  # noqa: E402

from acoustics_casadi.core import folderlock  # noqa: E402
from acoustics_casadi.core import signals  # noqa: E402
from acoustics_casadi.core.atomic import WRITE_ERRNOS, write_error  # noqa: E402
from acoustics_casadi.core.errors import AcousticsError  # noqa: E402
from acoustics_casadi.core.signals import (INTERRUPT_EXIT, TERMINATE_EXIT, Terminated,  # noqa: E402
                                           handle_sigterm)
from acoustics_casadi.core.version import __version__  # noqa: E402


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``acoustics-casadi`` with its subcommands (no scientific library
    is imported: ``acoustics-casadi --help`` answers at once)."""
    parser = argparse.ArgumentParser(
        prog="acoustics-casadi",
        description="Model-based active feedback control of sound fields (FEM + H-infinity).")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="print the traceback of any error, not only of unexpected ones")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    from acoustics_casadi.cli import calibrate as cli_calibrate
    from acoustics_casadi.cli import deconvolve as cli_deconvolve
    from acoustics_casadi.cli import export as cli_export
    from acoustics_casadi.cli import measurements as cli_measurements
    from acoustics_casadi.cli import modes as cli_modes
    from acoustics_casadi.cli import robustness as cli_robustness
    from acoustics_casadi.cli import run as cli_run
    from acoustics_casadi.cli import sweep as cli_sweep
    cli_modes.add_parser(sub)
    cli_run.add_parser(sub)
    cli_export.add_parser(sub)
    cli_robustness.add_parser(sub)
    cli_measurements.add_parser(sub)
    cli_calibrate.add_parser(sub)
    cli_sweep.add_parser(sub)
    cli_deconvolve.add_parser(sub)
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
        line), 130 for an interrupt (Ctrl-C), 143 for SIGTERM. Any other exception is a bug and
        propagates with its traceback (the interpreter then exits with code 1).
    """
    saved = (signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM),
             folderlock.keeping())
    args, since = None, signals.seen()
    try:
        signals.handle_sigint()
        handle_sigterm()
        folderlock.keep_locks(True)          # a second run on the same --out is refused at once
        args = build_parser().parse_args(argv)
        with signals.watching():             # an interrupt an extension swallowed is raised
            code = int(args.func(args) or 0)  # again at the next checkpoint (core.signals)
            lost = signals.swallowed()        # ... or after the last one
        return code if lost is None else _interrupted(args, lost)
    except KeyboardInterrupt as intr:
        return _interrupted(args, intr)
    except AcousticsError as exc:
        # An error raised on purpose: its message says what is wrong and how to mend it.
        _debug(args)
        print(f"acoustics-casadi: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.errno not in WRITE_ERRNOS:       # not the environment's fault: a bug, shown
            raise
        _debug(args)                            # a full disk, a read-only --vtu target, ...
        print(f"acoustics-casadi: error: {write_error(exc, exc.filename or '?')}",
              file=sys.stderr)
        return 2
    except Exception as exc:
        # Ctrl-C or SIGTERM inside an import (python-control and matplotlib are imported once
        # the run has begun) can arrive wrapped: "ImportError: initialization failed" of a C
        # extension, "RuntimeError: Error calling __set_name__" of a class body; any other
        # exception is a bug and keeps its traceback
        intr = _interrupt_of(exc) or signals.arrived(since)
        if intr is None:
            raise
        return _interrupted(args, intr)
    except (SystemExit, GeneratorExit):
        raise
    except BaseException as exc:
        # an interrupt inside a Rust extension's import surfaces as pyo3's PanicException (a
        # BaseException: "failed to import `datetime` C API"); without an interrupt: a bug
        intr = _interrupt_of(exc) or signals.arrived(since)
        if intr is None:
            raise
        return _interrupted(args, intr)
    finally:
        folderlock.release_all()
        folderlock.keep_locks(saved[2])
        signal.signal(signal.SIGINT, saved[0] if saved[0] is not None else signal.SIG_DFL)
        signal.signal(signal.SIGTERM, saved[1] if saved[1] is not None else signal.SIG_DFL)


def _interrupted(args, intr) -> int:
    """Say "interrupted" (Ctrl-C) or "terminated" (SIGTERM); the exit code."""
    _debug(args)
    term = isinstance(intr, Terminated)
    print("terminated" if term else "interrupted", file=sys.stderr)
    return TERMINATE_EXIT if term else INTERRUPT_EXIT


def _interrupt_of(exc: BaseException):
    """The KeyboardInterrupt (or Terminated) that caused ``exc``, or None."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def _debug(args):
    if getattr(args, "debug", False):
        traceback.print_exc()


def _one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (a multi-line message is joined with '; ')."""
    parts = [p.strip() for p in str(exc).splitlines() if p.strip()]
    return "; ".join(parts) if parts else type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
