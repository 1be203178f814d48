"""The ``"slepc"`` eigensolver: PETSc/SLEPc in a separate ``mpiexec -n N`` process.

For models that outgrow one process (or one machine), the lowest eigenpairs of
``K x = lam M x`` are computed by SLEPc's Krylov-Schur in shift-and-invert around ``sigma``,
``K - sigma M`` factorised in parallel by MUMPS (Cholesky), or, with ``solver="gamg"``, solved
by conjugate gradients with PETSc's algebraic multigrid (GAMG) to near round-off where no
factorisation fits (slower, far less memory). The run is
a separate MPI job because petsc4py/slepc4py live in the Python that has PETSc (on Debian the
system ``/usr/bin/python3``, packages ``python3-slepc4py python3-petsc4py mpi-default-bin``),
not necessarily in the project's environment:

1. :func:`write_petsc_binary` writes ``K`` and ``M`` in PETSc's binary matrix format (big-endian:
   ``int32`` header ``[1211216, rows, cols, nnz]``, ``int32`` row lengths, ``int32`` column
   indices, ``float64`` values) into a work folder, with ``job.json`` (``n``, ``sigma``, ``tol``,
   ``solver``);
2. ``mpiexec -n mpi_ranks [--hostfile FILE] PYTHON slepc_worker.py FOLDER`` runs
   :mod:`acoustics_casadi.modal.slepc_worker` (its progress lines are passed to ``log``);
3. the eigenvalues and the eigenvectors (gathered on rank 0) are read back as ``.npy``.

:func:`slepc_available` tells whether the pieces are there. On a cluster the work folder and
the worker file must be on a file system every node sees (``workdir``), and ``hostfile`` names
the nodes (OpenMPI: ``node01 slots=32`` per line); see ``docs/scale.md``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from acoustics_casadi.core.errors import NumericalError
from acoustics_casadi.modal.errors import ModalError, SlepcUnavailableError

__all__ = ["slepc_eigenpairs", "slepc_available", "write_petsc_binary", "read_petsc_binary",
           "find_python", "WORKER", "SOLVERS"]

#: The worker script run under ``mpiexec``.
WORKER = Path(__file__).with_name("slepc_worker.py")

#: ``solver`` values: a PETSc factorisation package for shift-invert, or ``"gamg"`` (CG + AMG).
SOLVERS = ("mumps", "superlu_dist", "petsc", "gamg")

_MAT_FILE_CLASSID = 1211216

#: Debian's PETSc/SLEPc locations, used when ``PETSC_DIR``/``SLEPC_DIR`` are not set and the
#: ``/usr/lib/petsc`` links (from petsc-dev) are missing.
_DEBIAN_DIRS = {"PETSC_DIR": "/usr/lib/petscdir", "SLEPC_DIR": "/usr/lib/slepcdir"}


def write_petsc_binary(path, A) -> None:
    """Write a sparse matrix in PETSc's binary format (``MatLoad`` reads it).

    Parameters
    ----------
    path : str or Path
        Output file.
    A : scipy.sparse matrix
        Real matrix; written as CSR with sorted column indices, ``int32`` indices.
    """
    A = sp.csr_matrix(A, dtype=np.float64)
    A.sort_indices()
    if A.nnz >= 2 ** 31:
        raise ModalError(f"{A.nnz} non-zeros do not fit PETSc's 32-bit binary format")
    header = np.array([_MAT_FILE_CLASSID, A.shape[0], A.shape[1], A.nnz], dtype=">i4")
    with open(path, "wb") as fh:
        header.tofile(fh)
        np.diff(A.indptr).astype(">i4").tofile(fh)
        A.indices.astype(">i4").tofile(fh)
        A.data.astype(">f8").tofile(fh)


def read_petsc_binary(path) -> sp.csr_matrix:
    """Read a matrix written by :func:`write_petsc_binary` (or PETSc's ``MatView``)."""
    with open(path, "rb") as fh:
        cid, rows, cols, nnz = np.fromfile(fh, dtype=">i4", count=4)
        if cid != _MAT_FILE_CLASSID:
            raise ModalError(f"{path} is not a PETSc binary matrix (class id {cid})")
        lengths = np.fromfile(fh, dtype=">i4", count=rows)
        indices = np.fromfile(fh, dtype=">i4", count=nnz).astype(np.int32)
        data = np.fromfile(fh, dtype=">f8", count=nnz).astype(np.float64)
    indptr = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    return sp.csr_matrix((data, indices, indptr), shape=(int(rows), int(cols)))


def _environment():
    env = dict(os.environ)
    for var, root in _DEBIAN_DIRS.items():
        link = "/usr/lib/" + ("petsc" if var == "PETSC_DIR" else "slepc")
        if var not in env and not os.path.isdir(link) and os.path.isdir(root):
            # e.g. /usr/lib/petscdir/petsc3.18/x86_64-linux-gnu-real
            found = sorted(Path(root).glob("*/*-real"))
            if found:
                env[var] = str(found[-1])
    if hasattr(os, "geteuid") and os.geteuid() == 0:  # OpenMPI refuses root without these
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT", "1")
        env.setdefault("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1")
    env.setdefault("OMP_NUM_THREADS", "1")  # one thread per rank: the ranks are the parallelism
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env.setdefault("OMPI_MCA_rmaps_base_oversubscribe", "1")
    env.setdefault("OMPI_MCA_mpi_yield_when_idle", "1")  # waiting ranks yield their core
    return env


def find_python(python=None):
    """A Python that imports slepc4py: ``python``, ``$ACOUSTICS_CASADI_SLEPC_PYTHON``, the
    current interpreter or ``/usr/bin/python3``; None if there is none."""
    candidates = [python, os.environ.get("ACOUSTICS_CASADI_SLEPC_PYTHON"), sys.executable,
                  "/usr/bin/python3"]
    env = _environment()
    for exe in candidates:
        if not exe or not shutil.which(exe):
            continue
        try:
            ok = subprocess.run([exe, "-c", "import slepc4py, petsc4py"], env=env,
                                capture_output=True, timeout=60).returncode == 0
        except (OSError, subprocess.TimeoutExpired):
            ok = False
        if ok:
            return exe
    return None


def slepc_available(python=None, mpiexec="mpiexec") -> bool:
    """True when ``mpiexec`` and a Python with slepc4py are there."""
    return shutil.which(mpiexec) is not None and find_python(python) is not None


def _command(mpiexec, ranks, hostfile, python, workdir):
    cmd = [mpiexec, "-n", str(ranks)]
    if hostfile is not None:
        cmd += ["--hostfile", str(hostfile)]
    return cmd + [python, str(WORKER), str(workdir)]


def slepc_eigenpairs(K, M, n, sigma, tol=None, mpi_ranks=1, hostfile=None, mpiexec="mpiexec",
                     python=None, workdir=None, solver="mumps", log=None, timeout=None,
                     keep=False, ncv=None, petsc_options=None):
    """The ``n`` eigenpairs of ``K x = lam M x`` nearest ``sigma``, by SLEPc under MPI.

    Parameters
    ----------
    K, M : scipy.sparse matrix (ndof, ndof)
        Stiffness (symmetric positive semidefinite) and mass (symmetric positive definite).
    n : int
        Number of pairs (the ~0 rigid mode included, as in
        :func:`acoustics_casadi.modal.eigensolvers.lowest_eigenpairs`).
    sigma : float
        Shift below the lowest eigenvalue, rad^2/s^2.
    tol : float, optional
        SLEPc's relative residual tolerance, default ``1e-12``.
    mpi_ranks : int
        MPI processes (``mpiexec -n``).
    hostfile : str or Path, optional
        MPI host file (``mpiexec --hostfile``), for runs across nodes.
    mpiexec : str
        The MPI launcher.
    python : str, optional
        The Python with slepc4py (see :func:`find_python`).
    workdir : str or Path, optional
        Where the matrices and results go (a temporary folder by default; on a cluster a folder
        every node sees). Removed afterwards unless ``keep``.
    solver : {"mumps", "superlu_dist", "petsc", "gamg"}
        Factorisation of ``K - sigma M`` (Cholesky), or ``"gamg"``: conjugate gradients with
        algebraic multigrid to ``1e-13`` relative, no factorisation.
    log : callable, optional
        Receives the progress lines of the MPI job.
    timeout : float, optional
        Seconds before the job is killed.
    keep : bool
        Keep ``workdir``.
    ncv : int, optional
        Krylov subspace size (default ``max(2 n + 1, n + 20)``).
    petsc_options : dict, optional
        Extra PETSc options database entries for the worker, e.g.
        ``{"mat_mumps_icntl_14": 50}`` (MUMPS workspace +50 %). By default MUMPS orders with
        METIS (``mat_mumps_icntl_7 = 5``).

    Returns
    -------
    lam : (n,) ndarray
        Eigenvalues, rad^2/s^2, ascending.
    vecs : (ndof, n) ndarray
        Eigenvectors.
    info : dict
        ``ranks``, ``solver``, ``iterations``, ``times`` (load/setup/solve/gather, s),
        ``peak_kib`` (per rank), ``seconds_setup`` (writing + launching + loading +
        factorising), ``seconds_mpi`` (the whole job), ``command``.

    Raises
    ------
    SlepcUnavailableError
        No ``mpiexec`` or no Python with slepc4py.
    NumericalError
        The job failed, timed out or converged fewer than ``n`` pairs.
    """
    exe = _checked_request(mpi_ranks, solver, hostfile, mpiexec, python)
    t0 = time.perf_counter()
    own = workdir is None
    work = Path(tempfile.mkdtemp(prefix="acoustics_slepc_") if own else workdir)
    work.mkdir(parents=True, exist_ok=True)
    try:
        write_petsc_binary(work / "K.petsc", K)
        write_petsc_binary(work / "M.petsc", M)
        with open(work / "job.json", "w") as fh:
            json.dump(dict(n=int(n), sigma=float(sigma), tol=tol, solver=solver, ncv=ncv,
                           petsc_options=dict(petsc_options or {})), fh)
        cmd = _command(mpiexec, int(mpi_ranks), hostfile, exe, work)
        if log is not None:
            log("modal extraction: SLEPc Krylov-Schur shift-invert, " +
                ("CG + GAMG inner solves" if solver == "gamg" else f"{solver} Cholesky") +
                f", {mpi_ranks} MPI rank(s): {' '.join(cmd)}")
        t1 = time.perf_counter()
        code, lines = _run_job(cmd, timeout, log, t1)
        t2 = time.perf_counter()
        res, lam, vecs = _read_result(work, n, code, lines, cmd)
    finally:
        if own and not keep:
            shutil.rmtree(work, ignore_errors=True)
    order = np.argsort(lam)[:n]
    info = dict(res, command=cmd, seconds_mpi=t2 - t1,
                seconds_setup=(t1 - t0) + res["times"]["load"] + res["times"]["setup"])
    info["workdir"] = str(work) if keep or not own else None
    return lam[order], vecs[:, order], info


def _checked_request(mpi_ranks, solver, hostfile, mpiexec, python) -> str:
    """The Python with slepc4py to run the worker, once the request is checked."""
    if int(mpi_ranks) != mpi_ranks or mpi_ranks < 1:
        raise ModalError(f"mpi_ranks must be a whole number >= 1, got {mpi_ranks!r}")
    if solver not in SOLVERS:
        raise ModalError(f"unknown SLEPc solver {solver!r}; choose one of {SOLVERS}")
    if hostfile is not None and not Path(hostfile).is_file():
        raise ModalError(f"MPI hostfile {hostfile} does not exist")
    if shutil.which(mpiexec) is None:
        raise SlepcUnavailableError(
            f"{mpiexec!r} not found: install an MPI (Debian: apt-get install mpi-default-bin "
            f"python3-slepc4py python3-petsc4py) or use another eigensolver")
    exe = find_python(python)
    if exe is None:
        raise SlepcUnavailableError(
            "no Python with slepc4py/petsc4py found (Debian: apt-get install python3-slepc4py "
            "python3-petsc4py; or set ACOUSTICS_CASADI_SLEPC_PYTHON); use another eigensolver")
    return exe


def _run_job(cmd, timeout, log, t1):
    """Run the MPI job: ``(exit code, its output lines)``; the ``slepc:`` progress lines go to
    ``log``; killed after ``timeout`` s from ``t1`` (a ``perf_counter`` time)."""
    lines = []
    with subprocess.Popen(cmd, env=_environment(), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True) as proc:
        try:
            for line in proc.stdout:
                lines.append(line.rstrip())
                if log is not None and line.startswith("slepc:"):
                    log("  " + line.rstrip())
                if timeout is not None and time.perf_counter() - t1 > timeout:
                    proc.kill()
                    raise NumericalError(f"the SLEPc job exceeded {timeout} s and was killed")
            code = proc.wait()
        except BaseException:
            proc.kill()
            raise
    return code, lines


def _read_result(work, n, code, lines, cmd):
    """``(result.json, eigenvalues, eigenvectors)`` of a finished job in ``work``."""
    if code != 0 or not (work / "result.json").is_file():
        tail = "\n".join(lines[-20:])
        raise NumericalError(f"the SLEPc job failed (exit code {code}): {' '.join(cmd)}\n"
                             f"{tail}")
    with open(work / "result.json") as fh:
        res = json.load(fh)
    if res["nconv"] < n:
        raise NumericalError(f"SLEPc converged {res['nconv']} of {n} eigenpairs in "
                             f"{res['iterations']} iterations; raise ncv or tol")
    lam = np.load(work / "eigenvalues.npy")
    vecs = np.array(np.load(work / "eigenvectors.npy", mmap_mode="r"))
    return res, lam, vecs
