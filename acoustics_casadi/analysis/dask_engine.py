"""The Dask side of :class:`~acoustics_casadi.analysis.sweep_engine.SampleRunner`: samples on
workers that may die.

* A local cluster's workers ignore SIGINT (:mod:`acoustics_casadi.analysis.dask_worker`, a
  worker preload): Ctrl-C reaches only the client, which shuts them down, so no worker prints a
  traceback.
* Every task is submitted with ``retries``; a task whose worker died is run again elsewhere by
  the scheduler, and one cancelled because every copy of the evaluator was lost is submitted
  again after the evaluator is sent (scattered) once more.
* Workers that leave are counted (``workers_lost``, noted in ``robustness.json``); the local
  cluster's nannies start new ones.
* When no worker is there for ``worker_timeout_s``, :class:`WorkersLostError` says how many
  samples are finished (each is cached as soon as it arrives): the same command run again
  resumes from them.
"""

from __future__ import annotations

import time

from acoustics_casadi.core.errors import AcousticsError

__all__ = ["WorkersLostError", "run_samples", "WORKER_PRELOAD", "POLL_S"]

#: The module every local worker imports at start (it makes the worker ignore SIGINT).
WORKER_PRELOAD = "acoustics_casadi.analysis.dask_worker"

#: Seconds between two looks at the cluster while samples are pending.
POLL_S = 0.1

#: Seconds between two looks at the workers while results arrive.
LOOK_S = 0.5

#: How often one sample is submitted again after its worker or the evaluator was lost.
MAX_RESUBMITS = 5


class WorkersLostError(AcousticsError, RuntimeError):
    """No Dask worker could be had (all died, none came back): the study stops, resumable."""


class _Cluster:
    """What the loop watches: the workers there now, and those that left."""

    def __init__(self, client):
        self.client = client
        self.seen = self.workers() or set()
        self.lost = set()
        self.idle_since = None
        self.last = time.monotonic()

    def workers(self):
        """The addresses of the workers now (None: the scheduler did not answer)."""
        try:
            return set(self.client.scheduler_info().get("workers", {}))
        except (OSError, TimeoutError):
            return None

    def look(self) -> set:
        self.last = time.monotonic()
        now = self.workers()
        if now is None:                               # no answer: nobody counted as lost
            now = set()
        else:
            self.lost |= self.seen - now
        self.seen |= now
        self.idle_since = None if now else (self.idle_since or time.monotonic())
        return now

    def idle_for(self) -> float:
        return 0.0 if self.idle_since is None else time.monotonic() - self.idle_since


def _lost_error(runner, done: int, total: int) -> WorkersLostError:
    where = f"the scheduler {runner.scheduler}" if runner.scheduler else "the local cluster"
    return WorkersLostError(
        f"no Dask worker of {where} for {runner.worker_timeout_s:g} s ({len(runner.lost)} "
        f"lost): the {done} finished samples are cached: rerun the same command to resume "
        f"({total - done} samples left)")


def _evaluator(runner, client, cluster: _Cluster, done, total):
    """The evaluator's future, scattered (again) when no worker holds a copy."""
    fut = runner._ev_future
    if fut is not None and fut.status == "finished":
        try:
            if any(client.who_has(fut).get(fut.key, ())):
                return fut
        except Exception:  # noqa: BLE001 - a lost or cancelled future: send it again
            pass
    while not cluster.look():
        if cluster.idle_for() > runner.worker_timeout_s:
            raise _lost_error(runner, done, total)
        time.sleep(POLL_S)
    runner._ev_future = client.scatter(runner.evaluator, broadcast=True, hash=False)
    return runner._ev_future


def run_samples(runner, client, samples, keys, todo, results, bar):
    """Compute ``samples[i]`` for ``i in todo`` on the cluster into ``results`` (cached at
    once); see the module docstring. ``runner``: the SampleRunner (its ``lost`` set grows)."""
    from distributed import as_completed

    from acoustics_casadi.analysis.sweep_engine import _run_one

    cluster = _Cluster(client)
    total, done = len(samples), len(samples) - len(todo)
    ev = _evaluator(runner, client, cluster, done, total)
    submit = lambda i, ev: client.submit(_run_one, ev, samples[i], pure=False,   # noqa: E731
                                         retries=runner.retries)
    futures = {submit(i, ev): i for i in todo}
    again = {i: 0 for i in todo}
    queue = as_completed(list(futures))
    try:
        while not queue.is_empty():
            batch = queue.next_batch(block=False)
            retry = []
            for fut in batch:
                i = futures.pop(fut)
                ok, value = _outcome(fut)
                if ok:
                    results[i] = value
                    runner._store(keys[i], samples[i], results[i])
                    runner.n_computed += 1
                    done += 1
                    if bar is not None:
                        bar.update(1)
                elif again[i] < MAX_RESUBMITS:
                    again[i] += 1
                    retry.append(i)
                else:
                    raise WorkersLostError(
                        f"sample {i} was lost with its Dask worker {again[i] + 1} times (does it "
                        f"kill the worker, e.g. out of memory?): the {done} finished samples are "
                        f"cached: rerun the same command to resume")
            if retry:
                ev = _evaluator(runner, client, cluster, done, total)
                for i in retry:
                    fut = submit(i, ev)
                    futures[fut] = i
                    queue.add(fut)
            if batch and time.monotonic() - cluster.last < LOOK_S:
                continue
            if not cluster.look() and cluster.idle_for() > runner.worker_timeout_s:
                raise _lost_error(runner, done, total)
            if not batch:
                time.sleep(POLL_S)
    finally:
        runner.lost |= cluster.lost
        for fut in futures:
            fut.cancel()


def _outcome(fut):
    """``(True, result)``, or ``(False, None)`` when the task or its result was lost with a
    worker (or with the evaluator's last copy); the evaluator's own error is raised."""
    from distributed.scheduler import KilledWorker

    if fut.status == "finished":
        try:
            return True, fut.result()
        except Exception:  # noqa: BLE001 - the result went with its worker: compute it again
            return False, None
    if fut.status in ("cancelled", "lost"):
        return False, None
    try:
        exc = fut.exception()
    except Exception:  # noqa: BLE001 - cancelled meanwhile
        return False, None
    if isinstance(exc, KilledWorker):
        return False, None
    return True, fut.result()                        # raises the evaluator's error here
