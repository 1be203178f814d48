"""MPI worker of the ``"slepc"`` eigensolver: run as ``mpiexec -n N python3 slepc_worker.py DIR``.

This file is executed by its path under the Python that has ``petsc4py``/``slepc4py`` (on Debian
the system ``/usr/bin/python3``), not imported by the package: it needs only NumPy, petsc4py and
slepc4py. ``DIR`` holds ``job.json`` (``n``, ``sigma``, ``tol``, ``solver``, ``ncv``) and the
matrices ``K.petsc``, ``M.petsc`` in PETSc's binary format (written by
:func:`acoustics_casadi.modal.slepc.write_petsc_binary`). The worker loads both row-distributed,
solves the generalized Hermitian problem ``K x = lam M x`` with SLEPc's Krylov-Schur in
shift-and-invert around ``sigma`` (``K - sigma M`` factorised by the parallel direct solver
``solver``, Cholesky for the SPD shifted matrix) or, with ``solver = "gamg"``, solved by
conjugate gradients preconditioned with PETSc's algebraic multigrid to near round-off (no
factorisation: for sizes where a factor does not fit), and writes into ``DIR``

* ``eigenvalues.npy`` (``nconv``,) and ``eigenvectors.npy`` (``ndof``, ``nconv``) (rank 0),
* ``result.json``: times of the stages (s), iterations, the peak resident memory of every rank
  (KiB), the number of ranks, the residual norms SLEPc computes.

Progress lines (converged pairs per outer iteration) go to standard output, flushed.
"""

from __future__ import annotations

import json
import os
import sys
import time

import numpy as np


def _peak_kib():
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def _load(PETSc, comm, workdir, name):
    """The row-distributed AIJ matrix of the PETSc binary file ``workdir/name``."""
    viewer = PETSc.Viewer().createBinary(os.path.join(workdir, name), "r", comm=comm)
    A = PETSc.Mat().create(comm=comm)
    A.setType(PETSc.Mat.Type.AIJ)
    A.load(viewer)
    viewer.destroy()
    return A


def _make_eps(PETSc, SLEPc, comm, K, M, job):
    """Krylov-Schur for the ``n`` eigenpairs of ``K x = lam M x`` nearest ``sigma``, in
    shift-and-invert: a Cholesky factorisation by ``solver``, or CG + GAMG (``"gamg"``)."""
    eps = SLEPc.EPS().create(comm=comm)
    eps.setOperators(K, M)
    eps.setProblemType(SLEPc.EPS.ProblemType.GHEP)
    n = int(job["n"])
    sigma = float(job["sigma"])
    solver = job.get("solver", "mumps")
    ncv = job.get("ncv") or max(2 * n + 1, n + 20)
    eps.setType(SLEPc.EPS.Type.KRYLOVSCHUR)
    eps.setDimensions(nev=n, ncv=min(ncv, K.getSize()[0]))
    eps.setTarget(sigma)
    eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_MAGNITUDE)
    st = eps.getST()
    st.setType(SLEPc.ST.Type.SINVERT)
    st.setShift(sigma)
    ksp = st.getKSP()
    pc = ksp.getPC()
    if solver == "gamg":  # no factorisation: CG + algebraic multigrid, solved to near round-off
        ksp.setType(PETSc.KSP.Type.CG)
        pc.setType(PETSc.PC.Type.GAMG)
        ksp.setTolerances(rtol=float(job.get("ksp_rtol") or 1e-13), max_it=5000)
    else:
        ksp.setType(PETSc.KSP.Type.PREONLY)
        pc.setType(PETSc.PC.Type.CHOLESKY)
        pc.setFactorSolverType(solver)
    opts = PETSc.Options()
    if solver == "mumps":
        opts.setValue("mat_mumps_icntl_7", 5)  # METIS ordering (nested dissection) of the front
    for key, value in (job.get("petsc_options") or {}).items():
        opts.setValue(key, value)
    eps.setTolerances(tol=float(job.get("tol") or 1e-12), max_it=int(job.get("max_it", 1000)))
    eps.setFromOptions()
    return eps


def _monitor(rank, n, t0):
    """The EPS monitor: on rank 0 a progress line when the converged count changes (or 10 s)."""
    last = [0.0, -1]

    def monitor(eps_, its, nconv, eig, err):
        now = time.perf_counter()
        if rank == 0 and (nconv != last[1] or now - last[0] > 10.0):
            last[0], last[1] = now, nconv
            print(f"slepc: iteration {its}, {nconv} of {n} pairs converged, "
                  f"{time.perf_counter() - t0:.1f} s", flush=True)

    return monitor


def _gather(PETSc, eps, K, nconv, rank, workdir):
    """``(lam, errors, vecs)`` of the ``nconv`` pairs; the vectors gathered on rank 0 into the
    memory map ``eigenvectors.tmp.npy`` (None on the other ranks)."""
    vr = K.createVecRight()
    scatter, v0 = PETSc.Scatter.toZero(vr)
    lam = np.empty(nconv)
    errors = np.empty(nconv)
    vecs = None
    if rank == 0:
        vecs = np.lib.format.open_memmap(os.path.join(workdir, "eigenvectors.tmp.npy"), mode="w+",
                                         dtype=np.float64, shape=(K.getSize()[0], nconv),
                                         fortran_order=True)
    for i in range(nconv):
        lam[i] = eps.getEigenpair(i, vr).real
        errors[i] = eps.computeError(i)
        scatter.scatter(vr, v0, addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        if rank == 0:
            vecs[:, i] = v0.getArray()
    return lam, errors, vecs


def _write_result(PETSc, SLEPc, eps, workdir, size, lam, errors, times, job):
    """Rank 0, the vectors flushed: the eigenpairs as ``.npy`` and ``result.json`` (with every
    rank's peak memory)."""
    peaks = []
    for r in range(size):
        with open(os.path.join(workdir, f"peak_{r}.txt")) as fh:
            peaks.append(int(fh.read()))
    os.replace(os.path.join(workdir, "eigenvectors.tmp.npy"),
               os.path.join(workdir, "eigenvectors.npy"))
    np.save(os.path.join(workdir, "eigenvalues.npy"), lam)
    its = eps.getIterationNumber()
    result = dict(ranks=size, nconv=int(len(lam)), requested=int(job["n"]), iterations=int(its),
                  times=times, peak_kib=peaks, errors=errors.tolist(),
                  solver=job.get("solver", "mumps"), eps_type=eps.getType(),
                  petsc=".".join(map(str, PETSc.Sys.getVersion())),
                  slepc=".".join(map(str, SLEPc.Sys.getVersion())))
    with open(os.path.join(workdir, "result.json"), "w") as fh:
        json.dump(result, fh)


def main(workdir):
    import petsc4py  # optional: petsc4py, imported only where used
    import slepc4py  # optional: slepc4py, imported only where used

    slepc4py.init([sys.argv[0]])
    del petsc4py
    from petsc4py import PETSc  # optional: petsc4py, imported only where used
    from slepc4py import SLEPc  # optional: slepc4py, imported only where used

    comm = PETSc.COMM_WORLD
    rank, size = comm.getRank(), comm.getSize()
    with open(os.path.join(workdir, "job.json")) as fh:
        job = json.load(fh)
    times = {}
    t0 = time.perf_counter()
    K = _load(PETSc, comm, workdir, "K.petsc")
    M = _load(PETSc, comm, workdir, "M.petsc")
    times["load"] = time.perf_counter() - t0

    n = int(job["n"])
    eps = _make_eps(PETSc, SLEPc, comm, K, M, job)
    eps.setMonitor(_monitor(rank, n, t0))
    t1 = time.perf_counter()
    eps.setUp()  # shift-invert: the factorisation of K - sigma M happens here
    times["setup"] = time.perf_counter() - t1
    if rank == 0:
        print(f"slepc: {size} rank(s), {job.get('solver', 'mumps')} set-up (factorisation) in "
              f"{times['setup']:.1f} s", flush=True)
    t2 = time.perf_counter()
    eps.solve()
    times["solve"] = time.perf_counter() - t2
    nconv = min(eps.getConverged(), n)

    t3 = time.perf_counter()
    lam, errors, vecs = _gather(PETSc, eps, K, nconv, rank, workdir)
    times["gather"] = time.perf_counter() - t3
    with open(os.path.join(workdir, f"peak_{rank}.txt"), "w") as fh:
        fh.write(str(_peak_kib()))
    comm.barrier()
    if rank == 0:
        vecs.flush()
        del vecs
        _write_result(PETSc, SLEPc, eps, workdir, size, lam, errors, times, job)
    comm.barrier()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
