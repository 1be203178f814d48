"""The ``modes`` subcommand: room modes of a model file or a mesh file.

::

    acoustics-casadi modes models/paper2d.toml --n 7 --json
    acoustics-casadi modes --mesh room.msh --c 343 --n 20 --vtu modes.vtu

JSON output: ``{"frequencies_hz": [...], "rigid_mode": true, "dofs": 525, ...}``; without
``--json`` a table. ``--vtu FILE`` writes the mass-normalised mode shapes as point fields
``mode_01``, ``mode_02``, ... (open in ParaView).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys

from acoustics_casadi.cli.errors import CLIError
from acoustics_casadi.core.errors import InputError

__all__ = ["add_parser", "run", "METHODS"]

#: The eigensolver names ``--method`` offers, written out so that building the parser imports no
#: scientific library; checked against :data:`acoustics_casadi.modal.eigensolvers.METHODS` (the
#: registry) when the command runs and by the tests.
METHODS = ("auto", "eigsh", "cholmod", "splu", "scipy", "lobpcg", "pardiso", "slepc")


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Register ``modes`` on an ``argparse`` subparsers object."""
    p = subparsers.add_parser(
        "modes", help="room modes of a model file or a mesh",
        description="Lowest non-rigid room modes (Hz) of a model file (TOML) or a mesh file.")
    p.add_argument("model", nargs="?", help="model file (TOML), e.g. models/paper2d.toml")
    p.add_argument("--mesh", metavar="FILE", help="a mesh file meshio reads, instead of a model")
    p.add_argument("--c", type=float, default=None,
                   help="speed of sound, m/s (with --mesh; default 343, or the model's)")
    p.add_argument("--rho", type=float, default=None, help="density, kg/m^3 (default 1.21)")
    p.add_argument("--n", type=int, default=None,
                   help="number of non-rigid modes (default: the model's nominal n_modes, or 10)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--vtu", metavar="FILE", help="write the mode shapes to this file (.vtu)")
    p.add_argument("--method", "--eigensolver", dest="method", default=None, choices=METHODS,
                   help="eigensolver (default: SuperLU shift-invert for small models, the fastest "
                        "installed factorisation, MKL PARDISO, for large ones; slepc: PETSc/SLEPc "
                        "under mpiexec)")
    p.add_argument("--mpi-ranks", type=int, default=None, metavar="N",
                   help="with --eigensolver slepc: MPI ranks (mpiexec -n N; default 1)")
    p.add_argument("--hostfile", default=None, metavar="FILE",
                   help="with --eigensolver slepc: MPI host file for a run across nodes")
    p.set_defaults(func=run)
    return p


def _build(args):
    from acoustics_casadi.fem.model import AcousticFEM  # deferred: the parser starts without scientific imports
    from acoustics_casadi.fem.mesh import Mesh  # deferred: the parser starts without scientific imports

    if (args.model is None) == (args.mesh is None):
        raise CLIError("give either a model file (acoustics-casadi modes MODEL.toml) or "
                       "--mesh FILE, not both and not neither")
    if args.mesh is not None:
        mesh = Mesh.read(args.mesh)
        c = 343.0 if args.c is None else args.c
        rho = 1.21 if args.rho is None else args.rho
        return AcousticFEM(mesh, c=c, rho=rho), (10 if args.n is None else args.n), args.mesh
    from acoustics_casadi.config.schema import load_model  # deferred: the parser starts without scientific imports
    from acoustics_casadi.run.build import build_fem  # deferred: the parser starts without scientific imports

    cfg = load_model(args.model)
    fem = build_fem(cfg)
    if args.c is not None or args.rho is not None:
        fem = AcousticFEM(fem.mesh, c=fem.c if args.c is None else args.c,
                          rho=fem.rho if args.rho is None else args.rho, walls=fem.walls)
    return fem, (cfg.nominal.n_modes if args.n is None else args.n), args.model


def run(args) -> int:
    """Run the ``modes`` subcommand; returns the exit code (errors raise an AcousticsError)."""
    from acoustics_casadi.modal import eigensolvers
    from acoustics_casadi.modal.modes import room_modes

    if args.method is not None and args.method not in eigensolvers.METHODS:
        raise InputError(f"--eigensolver {args.method!r} is not available in this version; "
                         f"choose one of {', '.join(eigensolvers.METHODS)}")
    fem, n, source = _build(args)
    opts = {}
    if args.method == "slepc":
        opts = {"mpi_ranks": args.mpi_ranks or 1, "hostfile": args.hostfile}
    elif args.mpi_ranks is not None or args.hostfile is not None:
        raise CLIError("--mpi-ranks and --hostfile need --eigensolver slepc")

    log = logging.getLogger("acoustics_casadi.modal")  # which factorisation runs, on stderr
    handler, level = logging.StreamHandler(sys.stderr), log.level
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    try:
        modes = room_modes(fem, n, method=args.method, **opts)
    finally:
        log.removeHandler(handler)
        log.setLevel(level)
    if args.vtu:
        fields = {f"mode_{k + 1:02d}": modes.shapes[:, k] for k in range(modes.n)}
        if modes.rigid_shape is not None:
            fields["mode_00_rigid"] = modes.rigid_shape
        fem.mesh.write(args.vtu, point_data=fields)
    f = modes.frequencies_hz
    if args.json:
        out = {"frequencies_hz": [float(v) for v in f], "rigid_mode": modes.rigid_mode,
               "dofs": fem.ndof, "cells": fem.mesh.n_cells, "dim": fem.mesh.dim,
               "c": fem.c, "source": str(source)}
        if args.vtu:
            out["vtu"] = str(args.vtu)
        json.dump(out, sys.stdout)
        sys.stdout.write("\n")
        return 0
    kind = "triangles" if fem.mesh.dim == 2 else "tetrahedra"
    print(f"{source}: {fem.ndof} dofs, {fem.mesh.n_cells} {kind}, c = {fem.c:g} m/s")
    print(f"rigid (0 Hz) mode: {'found, excluded' if modes.rigid_mode else 'none'}")
    print(f"{'mode':>4}  {'f (Hz)':>10}  {'omega (rad/s)':>14}")
    for k, (fk, wk) in enumerate(zip(f, modes.omega), start=1):
        print(f"{k:>4}  {fk:>10.3f}  {wk:>14.3f}")
    if args.vtu:
        print(f"mode shapes written to {args.vtu}")
    return 0
